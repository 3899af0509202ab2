//! What a run is given besides its task: the period and length, the robot, where inputs come
//! from, what is recorded.

use crate::backends::gripper::GripperConfig;
use crate::backends::mujoco::MujocoOptions;
use crate::runtime::trace::TraceFormat;
use crate::runtime::Robot;
use crate::solver::SolverKind;
use crate::stream::options::StreamOptions;
use std::path::PathBuf;

/// Run length when neither the options nor the task declare one (s).
pub const DEFAULT_DURATION: f64 = 10.0;
/// Default of [`RunOptions::max_failures`].
pub const DEFAULT_MAX_FAILURES: u64 = 10;
/// Default of [`NetworkOptions::watchdog_ms`].
pub const DEFAULT_WATCHDOG_MS: u32 = 50;

/// The run's period, length, start and solver, and what it records.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Control period (s).
    pub dt: f64,
    /// Stop after this much time (s); `None`: the task's declared duration, else
    /// [`DEFAULT_DURATION`].
    pub duration: Option<f64>,
    /// Initial joint positions by joint name; other joints start at the task's `initial`.
    pub q0: Vec<(String, f64)>,
    /// Stop after this many consecutive failed ticks (0: never stop for failures).
    pub max_failures: u64,
    /// The QP solver.
    pub solver: SolverKind,
    /// Replay recorded input channels from this CSV (`time`, then the inputs' columns).
    pub inputs: Option<PathBuf>,
    /// With [`RunOptions::inputs`]: a replayed input older than this (s) is stale.
    pub input_timeout: Option<f64>,
    /// Where trace, summary and the other records are written (created if missing); `None`
    /// writes no files and keeps the trace in memory ([`super::RunReport::trace`]).
    pub out: Option<PathBuf>,
    /// The trace's format.
    pub trace_format: TraceFormat,
    /// Folders searched for the URDF's meshes (`package://NAME/…` resolves in the folder
    /// holding NAME), before ROS_PACKAGE_PATH; the MuJoCo export uses them.
    pub package_path: Vec<PathBuf>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            dt: 0.001,
            duration: None,
            q0: Vec::new(),
            max_failures: DEFAULT_MAX_FAILURES,
            solver: SolverKind::Fast,
            inputs: None,
            input_timeout: None,
            out: None,
            trace_format: TraceFormat::Csv,
            package_path: Vec::new(),
        }
    }
}

/// The robot a run commands.
pub enum RobotChoice {
    /// The built-in kinematic arm (in the task's compliant `environment`, if it declares one),
    /// in simulated time.
    Kinematic,
    /// A robot side speaking the tasl robot protocol (docs/robot-protocol.md).
    Network(NetworkOptions),
    /// The task's robot in a MuJoCo scene ([`MujocoOptions`]; needs the `mujoco` feature).
    Mujoco,
    /// The caller's own robot, in simulated time; its joints must be the task's, in order.
    Custom(Box<dyn Robot>),
}

impl std::fmt::Debug for RobotChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RobotChoice::Kinematic => f.write_str("Kinematic"),
            RobotChoice::Network(n) => f.debug_tuple("Network").field(n).finish(),
            RobotChoice::Mujoco => f.write_str("Mujoco"),
            RobotChoice::Custom(_) => f.write_str("Custom(..)"),
        }
    }
}

/// A network robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetworkOptions {
    /// `HOST:PORT` of the robot side.
    pub address: String,
    /// Lock-step (the robot steps once per command; deterministic) instead of real time.
    pub lockstep: bool,
    /// Watchdog of both sides (ms): the robot holds after this long without a command, the
    /// run stops after this long without a state.
    pub watchdog_ms: u32,
}

impl NetworkOptions {
    /// The robot side at `address`, in real time, with the default watchdog.
    pub fn new(address: impl Into<String>) -> NetworkOptions {
        NetworkOptions {
            address: address.into(),
            lockstep: false,
            watchdog_ms: DEFAULT_WATCHDOG_MS,
        }
    }
}

/// Wrench inputs estimated from the robot's joint torques instead of an F/T sensor (seed
/// 000, eq. 9).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TorqueEstimate {
    /// `(input, link)`: the wrench at the URDF link, in its frame, with the convention of a
    /// wrist sensor there.
    pub channels: Vec<(String, String)>,
    /// Dynamics parameters identified by `tasl identify`, used instead of the URDF's
    /// inertials.
    pub params: Option<PathBuf>,
    /// The damping λ of the pseudo-inverse (Jᵀ)⁺ = (JJᵀ + λ²I)⁻¹J.
    pub damping: f64,
}

impl TorqueEstimate {
    /// No estimated inputs, the default damping.
    pub fn none() -> TorqueEstimate {
        TorqueEstimate {
            damping: crate::dynamics::DEFAULT_WRENCH_DAMPING,
            ..TorqueEstimate::default()
        }
    }

    /// Whether input `name` is estimated.
    pub fn feeds(&self, name: &str) -> bool {
        self.channels.iter().any(|(c, _)| c == name)
    }
}

/// Everything a session is built from besides the task and the robot.
#[derive(Debug)]
pub struct SessionParts {
    /// Period, length, start, solver, records.
    pub run: RunOptions,
    /// The MuJoCo world's options (with [`RobotChoice::Mujoco`] only).
    pub mujoco: MujocoOptions,
    /// A reference stream from a policy.
    pub stream: Option<StreamOptions>,
    /// A joint trajectory replayed into `q_ref_J` / `qd_ref_J` inputs.
    pub follow: Option<PathBuf>,
    /// Wrench inputs from joint torques.
    pub torque: TorqueEstimate,
    /// The dual-mode gripper on a joint.
    pub gripper: Option<GripperConfig>,
}

impl Default for SessionParts {
    fn default() -> Self {
        SessionParts {
            run: RunOptions::default(),
            mujoco: MujocoOptions::default(),
            stream: None,
            follow: None,
            torque: TorqueEstimate::none(),
            gripper: None,
        }
    }
}
