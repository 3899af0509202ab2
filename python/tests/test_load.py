"""tasl.load and tasl.check: what a task knows about itself, diagnostics, typed errors."""

import pathlib

import numpy as np
import pytest

import tasl
from conftest import run_cli

BAD = """robot arm = urdf("urdf/ur5e.urdf") initial [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
let tcp = arm.frame("tool0")
constraint reach: error tcp.origin - goal gain 2
"""

PANDA_ZERO = """robot arm = urdf("urdf/panda.urdf") initial [0, 0, 0, 0, 0, 0, 0]
constraint hold: error arm.frame("tcp").origin = vector(0.3, 0, 0.5) gain 1
"""


def test_a_task_describes_itself(root):
    t = tasl.load(root / "tasks" / "move_to_pose.task", set={"px": -0.3})
    assert t.joints == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                        "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    np.testing.assert_array_equal(t.initial, [0, -1.5708, 1.5708, -1.5708, -1.5708, 0])
    assert t.params["px"] == -0.3 and t.params["py"] == 0.15
    assert t.duration == 8.0
    assert [(o.name, o.type) for o in t.outputs] == [
        ("tcp_pose", "frame"), ("position_error", "scalar"), ("orientation_error", "scalar")]
    assert t.outputs[0].columns == ["tcp_pose." + s for s in ["x", "y", "z", "rx", "ry", "rz"]]
    assert t.inputs == [] and t.features == [] and t.phases is None
    assert t.robots == ["arm"]
    assert "reached" in t.monitors


def test_inputs_phases_and_features(root):
    f = tasl.load(root / "tasks" / "follow_ur5e.task")
    assert len(f.inputs) == 12
    assert all(i.type == "scalar" for i in f.inputs)
    defaults = {i.name: i.default for i in f.inputs}
    assert defaults["q_ref_elbow_joint"] == 1.5708 and defaults["qd_ref_wrist_3_joint"] == 0
    p = tasl.load(root / "tasks" / "press_phases.task")
    assert p.phases == ["approach", "press", "retract"]
    lit = tasl.load(root / "tasks" / "litmus_learned.task")
    assert lit.features == ["xi", "chi[0]", "chi[1]", "chi[2]", "chi[3]"]
    p_star = next(i for i in lit.inputs if i.name == "p_star")
    assert p_star.type == "vector"
    np.testing.assert_array_equal(p_star.default, [-0.62, 0.0, 0.12])
    hand = tasl.load(root / "tasks" / "avoid_hand.task").inputs[0]
    assert hand.type == "frame" and hand.with_velocity and hand.default.shape == (4, 4)


def test_columns_are_the_trace_header_of_tasl_run(root, tasl_bin, tmp_path):
    for name in ["press_phases", "litmus_learned", "move_to_pose"]:
        out = tmp_path / name
        r = run_cli(tasl_bin, "run", f"tasks/{name}.task", "--out", out, "--duration", "0.01", "-q")
        assert r.returncode == 0, r.stderr
        header = (out / "trace.csv").read_text().splitlines()[0].split(",")
        t = tasl.load(root / "tasks" / f"{name}.task")
        extra = ["phase"] if t.phases else []
        assert header == ["time", *t.columns, *extra, "event"]


def test_source_text_resolves_paths_against_base_dir(root):
    t = tasl.load(source=PANDA_ZERO, base_dir=root, name="panda_zero.task")
    assert t.path == "panda_zero.task" and len(t.joints) == 7
    # panda_joint4's limits are [-3.0718, -0.0698]: 0 is outside, a warning, not an error.
    assert [w.code for w in t.warnings] == ["tasl::bad_value"]
    w = t.warnings[0]
    assert w.severity == "warning" and w.line == 1 and "panda_joint4" in w.message
    assert "warning[tasl::bad_value]" in t.warnings_text


def test_a_task_that_does_not_check_raises_task_error_with_the_cli_text(root, tasl_bin, tmp_path):
    f = tmp_path / "bad.task"
    f.write_text(BAD.replace("urdf/ur5e.urdf", str(root / "urdf" / "ur5e.urdf")))
    with pytest.raises(tasl.TaskError) as e:
        tasl.load(f)
    cli = run_cli(tasl_bin, "check", f)
    assert cli.returncode == 1
    # `tasl check` prints the same rendering, then a newline.
    assert str(e.value) + "\n" == cli.stderr
    (d,) = e.value.diagnostics
    assert (d.code, d.severity, d.line, d.column) == ("tasl::unknown_name", "error", 3, 38)
    assert d.file == str(f) and "goal" in d.message
    assert str(d).startswith(f"{f}:3:38: error[tasl::unknown_name]")


def test_check_returns_the_diagnostics_without_raising(root):
    ds = tasl.check(source=BAD, base_dir=root, name="bad.task")
    assert [d.code for d in ds] == ["tasl::unknown_name"]
    assert tasl.check(root / "tasks" / "move_to_pose.task") == []
    ws = tasl.check(source=PANDA_ZERO, base_dir=root)
    assert [w.severity for w in ws] == ["warning"]


def test_a_suggestion_comes_as_help(root):
    src = BAD.replace("tcp.origin - goal", "tcp.orgin")
    (d,) = tasl.check(source=src, base_dir=root)
    assert d.code == "tasl::unknown_field" and "origin" in (d.help or d.message)


def test_a_missing_file_raises_file_error_as_the_cli_says(tmp_path, tasl_bin):
    missing = tmp_path / "nope.task"
    with pytest.raises(tasl.FileError) as e:
        tasl.load(missing)
    assert isinstance(e.value, OSError)
    assert "cannot read task file" in str(e.value) and str(missing) in str(e.value)
    cli = run_cli(tasl_bin, "check", missing)
    assert str(e.value) + "\n" == cli.stderr
    with pytest.raises(tasl.FileError):
        tasl.check(missing)


def test_a_missing_urdf_raises_urdf_error(root, tmp_path):
    src = BAD.replace("urdf/ur5e.urdf", "urdf/no_such_robot.urdf")
    with pytest.raises(tasl.UrdfError) as e:
        tasl.load(source=src, base_dir=root)
    assert isinstance(e.value, tasl.TaskError)
    assert e.value.diagnostics[0].code == "tasl::resource"
    assert "no_such_robot.urdf" in str(e.value)


def test_bad_overrides_and_arguments_raise_typed_errors(root):
    path = root / "tasks" / "move_to_pose.task"
    with pytest.raises(tasl.TaskError) as e:
        tasl.load(path, set={"no_such_param": 1.0})
    assert e.value.diagnostics[0].code == "tasl::unknown_parameter"
    with pytest.raises(tasl.OptionError, match="not finite"):
        tasl.load(path, set={"px": float("nan")})
    with pytest.raises(tasl.OptionError, match="must be a number"):
        tasl.load(path, set={"px": "far"})
    with pytest.raises(tasl.OptionError, match="not both"):
        tasl.load(path, source=BAD)
    with pytest.raises(tasl.OptionError):
        tasl.load()
    with pytest.raises(tasl.OptionError, match="tasl.Model"):
        tasl.load(path, models={"demos/model.json": 3})
    with pytest.raises(tasl.OptionError, match="solver"):
        tasl.load(path).controller(0.001, solver="osqp")
    for dt in [0.0, -1.0, float("nan"), float("inf")]:
        with pytest.raises(tasl.OptionError, match="dt"):
            tasl.load(path).controller(dt)


def test_path_like_objects_are_accepted(root):
    t = tasl.load(pathlib.Path(root) / "tasks" / "circle.task")
    assert t.features == ["s"]
