"""The installed package: where it comes from, what it exports, its stubs."""

import os
import pathlib

import tasl


def test_imported_from_the_installed_package():
    where = pathlib.Path(tasl.__file__).resolve()
    if os.environ.get("TASL_EXPECT_INSTALLED"):
        assert "site-packages" in where.parts, where
    # The extension module sits beside the package's Python files.
    assert pathlib.Path(tasl._tasl.__file__).parent == where.parent


def test_the_public_names_exist_and_are_documented():
    for name in tasl.__all__:
        obj = getattr(tasl, name)
        if callable(obj) and not isinstance(obj, type(tasl)):
            assert (obj.__doc__ or "").strip(), f"tasl.{name} has no docstring"


def test_type_stubs_and_marker_ship_with_the_package():
    folder = pathlib.Path(tasl.__file__).parent
    assert (folder / "py.typed").is_file()
    stubs = (folder / "_tasl.pyi").read_text()
    for name in ["def load(", "def check(", "def learn(", "def eval(", "class Controller",
                 "def step(", "class StepResult", "class Model", "class Task", "def run(",
                 "class RunResult"]:
        assert name in stubs, name


def test_every_error_is_a_tasl_error():
    for name in ["TaskError", "UrdfError", "ModelError", "FileError", "RobotError",
                 "OptionError", "InputError"]:
        assert issubclass(getattr(tasl, name), tasl.Error), name
    assert issubclass(tasl.FileError, OSError)
    assert issubclass(tasl.OptionError, ValueError)
    assert issubclass(tasl.InputError, ValueError)
    assert issubclass(tasl.UrdfError, tasl.TaskError)


def test_the_protocol_modules_are_the_bridge_files(root):
    """tasl.robot_side and tasl.stream are bridges/python's standard-library files, shipped in
    the package: one import for an adapter, and the same code as the standalone scripts."""
    bridges = root / "bridges" / "python"
    for module, file in [(tasl.robot_side, "tasl_robot.py"), (tasl.stream, "tasl_stream.py")]:
        assert pathlib.Path(module.__file__).read_bytes() == (bridges / file).read_bytes()
    assert hasattr(tasl.robot_side, "RobotSide") and hasattr(tasl.robot_side, "KinematicArm")
    assert hasattr(tasl.stream, "StreamClient") and hasattr(tasl.stream, "sample")
