"""Type stubs of the extension module `tasl._tasl` (re-exported by `tasl`)."""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, "os.PathLike[str]"]
#: A float, or a numpy array of one of the task value layouts.
Value = Union[float, npt.NDArray[np.float64]]
#: What an input accepts: a float (scalar), or numbers: vector 3; rotation 3×3 or a
#: quaternion [qx, qy, qz, qw]; frame 4×4, [x, y, z, qx, qy, qz, qw] or a pair
#: (position, quaternion or 3×3); twist [vx, vy, vz, wx, wy, wz]; wrench [fx, fy, fz, tx, ty, tz].
InputValue = Union[
    float,
    npt.ArrayLike,
    Tuple[npt.ArrayLike, npt.ArrayLike],
]

class Diagnostic:
    """One problem (or remark) found in a task file."""

    code: str
    """A stable name of the kind of problem, e.g. ``tasl::unknown_name``."""
    severity: str
    """``error``, ``warning`` or ``note``."""
    file: str
    """The task file as named by the caller."""
    line: Optional[int]
    """1-based line, or None for a problem without a place in the file."""
    column: Optional[int]
    """1-based column in characters, or None."""
    message: str
    """What is wrong, in the task author's terms."""
    label: str
    """The text shown under the place (may be empty)."""
    notes: List[str]
    """Extra facts."""
    help: Optional[str]
    """A suggestion, or None."""

class InputInfo:
    """An input channel of a task."""

    name: str
    type: str
    """``scalar``, ``vector``, ``rotation``, ``frame``, ``twist`` or ``wrench``."""
    default: Value
    """The value used until a step gives one."""
    with_velocity: bool
    """Whether the task declares it ``with velocity``."""

class OutputInfo:
    """An output of a task."""

    name: str
    type: str
    columns: List[str]
    """Its trace columns (``name``, or ``name.x``, ``name.y``, ...)."""

class Failure:
    """Why a step failed."""

    code: str
    """A stable code: ``solver_status``, ``non_finite_value``, ``invalid_input``,
    ``input_dropout``, ``stale_input``, ``input_out_of_range``, ``bad_weight``,
    ``infeasible_bounds``, ``infeasible_hard``, ``non_finite_position``, ``non_finite_time``,
    ``non_finite_command``."""
    message: str
    """What happened, in words."""
    channel: Optional[str]
    """The input channel the failure is about, or None."""

class StepResult:
    """What one step did."""

    @property
    def command(self) -> npt.NDArray[np.float64]:
        """The joint velocity command (rad/s or m/s), in joint order; zero after a failure."""
    @property
    def time(self) -> float:
        """The time of the step (s)."""
    @property
    def ok(self) -> bool:
        """True when the step succeeded."""
    @property
    def failure(self) -> Optional[Failure]:
        """Why the step failed (the command is then zero), or None."""
    @property
    def stop(self) -> Optional[str]:
        """Why the loop should stop after this step (``monitor:NAME``, or the
        consecutive-failure stop), or None."""
    @property
    def features(self) -> Dict[str, float]:
        """Feature variable values after the step, by name."""
    @property
    def feature_velocities(self) -> Dict[str, float]:
        """Feature variable velocities commanded by the step, by name."""
    @property
    def outputs(self) -> Dict[str, Value]:
        """Output values by name (frame 4×4, rotation 3×3, vector 3, twist and wrench 6);
        NaN when not evaluated this step or of another phase."""
    @property
    def events(self) -> List[str]:
        """Events of the step (monitors that fired; ``solver_failure`` after a failure)."""
    @property
    def phase(self) -> Optional[str]:
        """The active phase, or None for a task without phases."""
    @property
    def tick_time(self) -> Optional[float]:
        """Wall time of the controller's tick (s), or None when it did not run."""

class Controller:
    """A controller stepped by your own loop, with tasl's safety policy: any failure commands
    exactly zero velocity and says why, inputs have watchdogs, and a run of failures asks to
    stop. Usable from any thread; steps release the GIL."""

    def step(
        self,
        t: float,
        q: npt.ArrayLike,
        inputs: Optional[Mapping[str, InputValue]] = None,
        *,
        stamps: Optional[Mapping[str, float]] = None,
        qd: Optional[npt.ArrayLike] = None,
    ) -> StepResult:
        """One control step at time ``t`` (s) with the measured joint positions ``q``.

        ``inputs`` maps input names to samples taken now (or at ``stamps[name]``, s); an
        input not given keeps its last sample. Each step after the first advances the feature variables by one period ``dt``.
        A failure (NaN or stale input, infeasible hard constraints, ...) does not raise: the
        command is zero and ``failure`` says why. Raises ``InputError`` for arguments that do
        not fit the task (unknown input, wrong shape or type, wrong number of joints)."""
    @property
    def joints(self) -> List[str]:
        """Joint names, in the order of ``q`` and of the command."""
    @property
    def features(self) -> List[str]: ...
    @property
    def inputs(self) -> List[str]: ...
    @property
    def outputs(self) -> List[str]: ...
    @property
    def dt(self) -> float:
        """The control period (s)."""
    @property
    def task(self) -> Task: ...
    @property
    def initial(self) -> npt.NDArray[np.float64]:
        """Joint positions the controller starts from (the task's ``initial``)."""
    def set_timeout(self, name: str, seconds: float) -> None:
        """Gives input ``name`` a watchdog: a step more than ``seconds`` after its newest
        sample fails as stale (zero command) until a fresh sample arrives."""
    def stats(self) -> Dict[str, object]:
        """Counters over all steps: ``ticks``, ``failures``, ``failures_by_reason``,
        ``first_failure``, ``events``, ``phases``."""
    def _rust_loop(self, steps: int, integrate: bool = True) -> float:
        """Benchmark helper: ``steps`` steps from Rust alone on a kinematic arm (or at a fixed
        ``q``); the wall time (s)."""

class Task:
    """A checked task (from ``tasl.load``): its description, and controllers compiled from it."""

    @property
    def path(self) -> str: ...
    @property
    def joints(self) -> List[str]:
        """Joint names, in the order of ``q`` and of the command."""
    @property
    def initial(self) -> npt.NDArray[np.float64]:
        """Initial joint positions (the task's ``initial``), in joint order."""
    @property
    def features(self) -> List[str]: ...
    @property
    def inputs(self) -> List[InputInfo]: ...
    @property
    def outputs(self) -> List[OutputInfo]: ...
    @property
    def params(self) -> Dict[str, float]:
        """Parameters with their values after ``set`` overrides."""
    @property
    def phases(self) -> Optional[List[str]]: ...
    @property
    def duration(self) -> Optional[float]:
        """The duration the task declares (s), or None."""
    @property
    def robots(self) -> List[str]: ...
    @property
    def constraints(self) -> List[str]: ...
    @property
    def monitors(self) -> List[str]: ...
    @property
    def columns(self) -> List[str]:
        """The trace columns ``tasl run`` writes (without ``time``, ``phase``, ``event``)."""
    @property
    def warnings(self) -> List[Diagnostic]: ...
    @property
    def warnings_text(self) -> Optional[str]:
        """The warnings as ``tasl check`` prints them, or None."""
    def controller(
        self,
        dt: float = 0.001,
        *,
        solver: str = "fast",
        max_failures: int = 10,
        timeouts: Optional[Mapping[str, float]] = None,
    ) -> Controller:
        """A controller for your own loop (see ``Controller.step``). ``solver`` is ``"fast"``
        or ``"clarabel"``; after ``max_failures`` consecutive failed steps a step asks to stop
        (0: never); ``timeouts`` gives input channels a watchdog (s)."""

class Generated:
    """Generated signals over a ξ grid."""

    xi: npt.NDArray[np.float64]
    position: npt.NDArray[np.float64]
    """p_f (m, relative to the initial pose), shape (N, 3)."""
    orientation: npt.NDArray[np.float64]
    """R_f as unit quaternions [qx, qy, qz, qw], shape (N, 4)."""
    force: npt.NDArray[np.float64]
    moment: npt.NDArray[np.float64]
    xidot: npt.NDArray[np.float64]
    chi: npt.NDArray[np.float64]
    """The latent vector χ used, shape (M,)."""
    warnings: List[str]

class Model:
    """A learned traPPCA model."""

    @staticmethod
    def load(path: PathLike) -> Model:
        """Reads a model file (JSON, as ``tasl learn`` writes it)."""
    @staticmethod
    def from_json(text: str, *, name: str = "<json>") -> Model: ...
    def save(self, path: PathLike) -> None: ...
    def to_json(self) -> str: ...
    @property
    def latent_dim(self) -> int: ...
    @property
    def xi_range(self) -> Tuple[float, float]: ...
    @property
    def position_drift(self) -> Tuple[float, float, float]: ...
    @property
    def report(self) -> Optional[Dict[str, object]]:
        """What ``learn`` reported, or None for a model read from a file."""
    def generate(
        self,
        xi: Optional[npt.ArrayLike] = None,
        *,
        samples: int = 201,
        chi: Optional[Sequence[float]] = None,
        at: Union[float, Sequence[float], None] = None,
        position: Optional[npt.ArrayLike] = None,
        drift: str = "learned",
        noise: Union[float, str, None] = None,
        max_latent: Optional[float] = None,
    ) -> Generated:
        """Samples the model over ξ, as ``tasl generate`` does; with ``at`` and ``position``
        conditioned to pass there (``drift="learned"`` or ``"none"``)."""

def load(
    path: Optional[PathLike] = None,
    *,
    source: Optional[str] = None,
    set: Optional[Mapping[str, float]] = None,
    package_path: Optional[Sequence[PathLike]] = None,
    models: Optional[Mapping[str, Model]] = None,
    name: Optional[str] = None,
    base_dir: Optional[PathLike] = None,
) -> Task:
    """Loads and checks a task from a file or from ``source=`` text. Raises ``TaskError``
    (with ``diagnostics``), ``UrdfError``, ``FileError`` or ``OptionError``."""

def check(
    path: Optional[PathLike] = None,
    *,
    source: Optional[str] = None,
    set: Optional[Mapping[str, float]] = None,
    package_path: Optional[Sequence[PathLike]] = None,
    models: Optional[Mapping[str, Model]] = None,
    name: Optional[str] = None,
    base_dir: Optional[PathLike] = None,
) -> List[Diagnostic]:
    """The diagnostics of a task (errors and warnings), without raising for a task that does
    not check; empty for a task without remarks."""

class RunResult:
    """What ``run`` gives back."""

    @property
    def trace(self) -> Dict[str, npt.NDArray[Any]]:
        """The trace by column name, as ``trace.csv`` has it: float64 arrays (``time``,
        ``q.J``, ``qdot.J``, features, outputs; NaN where the CSV cell is empty), then ``phase``
        (for a task with phases) and ``event`` as arrays of str."""
    @property
    def summary(self) -> Dict[str, Any]:
        """The fields of ``summary.json``."""
    @property
    def columns(self) -> List[str]:
        """The trace's numeric columns in order, ``time`` first."""
    @property
    def stop_reason(self) -> str:
        """``duration``, ``monitor:NAME``, ``error: ...`` or ``robot:...``."""
    @property
    def ok(self) -> bool:
        """True for a normal end (``tasl run`` exits 0): not stopped by failures, the robot or
        a stream's watchdog."""
    @property
    def ticks(self) -> int: ...
    @property
    def notices(self) -> List[str]:
        """What the session reported while it ran, in order."""
    @property
    def out(self) -> Optional[str]:
        """The folder the files were written to, or None."""

def run(
    path: PathLike,
    *,
    robot: str = "kinematic",
    scene: Optional[PathLike] = None,
    duration: Optional[float] = None,
    dt: float = 0.001,
    set: Optional[Mapping[str, float]] = None,
    q0: Optional[Mapping[str, float]] = None,
    inputs: Optional[PathLike] = None,
    input_timeout: Optional[float] = None,
    max_failures: int = 10,
    solver: str = "fast",
    out: Optional[PathLike] = None,
    trace_format: str = "csv",
    package_path: Optional[Sequence[PathLike]] = None,
    models: Optional[Mapping[str, Model]] = None,
    lockstep: bool = False,
    watchdog_ms: int = 50,
    ft_sites: Optional[Mapping[str, str]] = None,
    ft_noise: Optional[Sequence[float]] = None,
    ft_drift: Optional[Sequence[float]] = None,
    ft_seed: int = 0,
    record: Optional[Sequence[str]] = None,
    scene_set: Optional[Mapping[str, str]] = None,
    vision: Optional[Mapping[str, Union[str, Tuple[str, float]]]] = None,
    vision_seed: Optional[int] = None,
    follow: Optional[PathLike] = None,
    wrench_from_torques: Optional[Mapping[str, str]] = None,
    dynamics_params: Optional[PathLike] = None,
    torque_damping: Optional[float] = None,
    progress: Optional[Callable[[int, int], object]] = None,
    progress_interval: float = 0.1,
) -> RunResult:
    """Runs a task as ``tasl run`` does, through the library's ``Session``, on the built-in
    kinematic arm (``robot="kinematic"``), a network robot (``"udp://HOST:PORT"``) or MuJoCo
    (``"mujoco"`` with ``scene=``); writes trace.csv and summary.json into ``out`` when given.
    The options are ``tasl run``'s by the same names (docs/cli.md). The run releases the GIL;
    ``progress(ticks_done, max_ticks)`` is called every ``progress_interval`` seconds and at
    the end. Raises ``OptionError`` for options that do not fit, ``RobotError``,
    ``TaskError``, ``FileError``, ``InputError`` (a replayed inputs file that does not fit)."""

def learn(
    demos: Union[PathLike, Mapping[str, npt.ArrayLike], Sequence[Union[PathLike, Mapping[str, npt.ArrayLike]]]],
    *,
    latent: Union[int, str, None] = None,
    variance: Optional[float] = None,
    segments: int = 2,
    samples: int = 50,
    force_threshold: float = 0.9,
    moment_threshold: float = 0.01,
    debounce: int = 5,
    debounce_time: float = 0.02,
    tare: float = 0.0,
    xi_weight: float = 0.5,
    smooth: float = 0.2,
    scaling: str = "std",
    weights: Optional[Mapping[str, float]] = None,
) -> Model:
    """Learns a traPPCA model from demonstrations, as ``tasl learn`` does."""

def eval(
    demos: Union[PathLike, Sequence[Union[PathLike, npt.ArrayLike]]],
    runs: Union[PathLike, Sequence[Union[PathLike, npt.ArrayLike]]],
    *,
    column: Optional[str] = None,
    demo_column: Optional[str] = None,
    resamples: int = 1000,
    level: float = 0.95,
    seed: int = 0,
) -> Dict[str, object]:
    """Force-imitation metrics (equal-mass statistics, Wasserstein-1 with a bootstrap interval),
    as ``tasl eval --json`` writes them."""

def build_info() -> Tuple[str, bool]: ...
