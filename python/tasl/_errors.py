"""The exceptions tasl raises. Every one derives from `tasl.Error`; some also from the built-in
exception a Python program already catches for that kind of problem (`OSError`, `ValueError`).
"""

from __future__ import annotations

from typing import Any, List, Sequence


class Error(Exception):
    """Base class of every exception tasl raises."""


class TaskError(Error):
    """The task does not check (or does not compile).

    `str(e)` is the rendered diagnostic that `tasl check` prints; `e.diagnostics` holds the
    same problems as `tasl.Diagnostic` objects (code, severity, file, line, column, message,
    help).
    """

    def __init__(self, message: str, diagnostics: Sequence[Any] = ()) -> None:
        super().__init__(message)
        self.diagnostics: List[Any] = list(diagnostics)

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class UrdfError(TaskError):
    """A URDF that the task names cannot be loaded (the diagnostics say where and why)."""


class ModelError(Error):
    """Demonstrations, a learned model or the metrics: a file that does not parse, a model
    that cannot be learned, a request the model cannot meet."""


class FileError(Error, OSError):
    """A file cannot be read or written (the message names it)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class RobotError(Error):
    """A robot, its link or a simulated world cannot be set up, or failed."""


class OptionError(Error, ValueError):
    """An option of a call is out of range or does not fit the others (the message says
    which and what it accepts)."""


class InputError(Error, ValueError):
    """A value given to `Controller.step` does not fit the task: an unknown input name, an
    array of the wrong shape or type, a joint vector of the wrong length. (A NaN or stale
    sample is not an error: the step fails with the zero command and says why.)"""


# Shown as `tasl.TaskError` in tracebacks and reprs, where users catch them.
for _cls in (Error, TaskError, UrdfError, ModelError, FileError, RobotError, OptionError,
             InputError):
    _cls.__module__ = "tasl"
del _cls

__all__ = [
    "Error",
    "TaskError",
    "UrdfError",
    "ModelError",
    "FileError",
    "RobotError",
    "OptionError",
    "InputError",
]
