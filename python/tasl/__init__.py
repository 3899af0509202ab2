"""tasl: constraint-based task specification for robots, from Python.

A task is a `.task` file: robot frames, feature variables, input channels and constraints on
expressions of them. tasl checks it, compiles it, and every control tick solves one weighted
quadratic program for the joint velocities.

    import tasl

    task = tasl.load("tasks/move_to_pose.task", set={"px": -0.3})
    ctrl = task.controller(dt=0.001)
    q = task.initial
    for k in range(3000):
        r = ctrl.step(k * ctrl.dt, q)
        if r.stop:
            break
        q = q + ctrl.dt * r.command      # your robot follows the command

* Loading: `load`, `check`, `Task`, `Diagnostic`.
* Your own loop: `Task.controller` gives a `Controller`; its `step` returns a `StepResult`
  (command, features, outputs, events, phase, failure).
* Whole runs: `run` makes the run `tasl run` makes (the library's Session), on the built-in
  arm, a network robot or MuJoCo, and returns a `RunResult` (trace by column, summary).
* Learning: `learn` gives a `Model` (save, load, generate, hand to a task with
  `load(..., models={...})`); `eval` gives the force-imitation metrics.
* The robot side of the network protocol: `tasl.robot_side`; the policy side of the stream
  protocol: `tasl.stream` (both standard-library modules, also usable on their own from
  bridges/python).
* Errors: every exception derives from `tasl.Error` (`TaskError`, `UrdfError`, `ModelError`,
  `FileError`, `RobotError`, `OptionError`, `InputError`).
"""

from __future__ import annotations

import ctypes
import glob
import importlib.util
import os

from ._errors import (
    Error,
    FileError,
    InputError,
    ModelError,
    OptionError,
    RobotError,
    TaskError,
    UrdfError,
)


def _preload_mujoco(cause: ImportError) -> None:
    """Loads libmujoco from the PyPI `mujoco` package, for a wheel built with MuJoCo when the
    package does not sit beside tasl (the wheel's rpath looks there first)."""
    spec = importlib.util.find_spec("mujoco")
    folders = list(spec.submodule_search_locations or []) if spec else []
    libraries = [p for d in folders for p in glob.glob(os.path.join(d, "libmujoco.so*"))]
    if not libraries:
        raise ImportError(
            "this tasl was built with MuJoCo and needs its library from the PyPI package "
            "mujoco==3.17.0: pip install 'tasl[mujoco]' (or mujoco==3.17.0)"
        ) from cause
    ctypes.CDLL(sorted(libraries)[0], mode=ctypes.RTLD_GLOBAL)


try:
    from . import _tasl
except ImportError as _e:
    if "libmujoco" not in str(_e):
        raise
    _preload_mujoco(_e)
    from . import _tasl

from ._tasl import (
    Controller,
    Diagnostic,
    Failure,
    Generated,
    InputInfo,
    Model,
    OutputInfo,
    RunResult,
    StepResult,
    Task,
    check,
    learn,
    load,
    run,
)
from ._tasl import eval as eval  # noqa: A001 - the command's name, as `tasl eval`
from . import robot_side, stream

__version__: str = _tasl.build_info()[0]

#: Whether this build runs MuJoCo worlds (`run(..., robot="mujoco")`).
HAS_MUJOCO: bool = _tasl.build_info()[1]

__all__ = [
    "Controller",
    "Diagnostic",
    "Error",
    "Failure",
    "FileError",
    "Generated",
    "HAS_MUJOCO",
    "InputError",
    "InputInfo",
    "Model",
    "ModelError",
    "OptionError",
    "OutputInfo",
    "RobotError",
    "RunResult",
    "StepResult",
    "Task",
    "TaskError",
    "UrdfError",
    "check",
    "eval",
    "learn",
    "load",
    "robot_side",
    "run",
    "stream",
]
