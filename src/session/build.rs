//! Building a session: checking the combination of options, compiling the task, deciding
//! who feeds each input, connecting or building the robot and wrapping it.

use super::feeds::Feeds;
use super::options::{RobotChoice, SessionParts, DEFAULT_DURATION};
use super::record::{Records, SummaryHead};
use super::{Notice, Session, SessionError, Sources};
use crate::backends::udp::{ClientSettings, LinkSession};
use crate::backends::KinematicArm;
use crate::control::{Controller, ControllerSettings};
use crate::expr::VarId;
use crate::lang::LoadedTask;
use crate::runtime::replay::InputReplay;
use crate::runtime::{Clock, Robot, Runner, SimClock, Stepper, StepperSettings, WallClock};
use crate::solver::{DefaultQp, QpBackend, SolverSettings};
use crate::support::suggest::did_you_mean;

/// Builds a [`Session`]: see [`Session::builder`].
pub struct SessionBuilder {
    loaded: LoadedTask,
    parts: SessionParts,
    robot: RobotChoice,
    notices: Box<dyn FnMut(Notice)>,
}

/// What was loaded besides the task itself, which the controller takes.
struct TaskInfo {
    path: std::path::PathBuf,
    robot: Option<crate::robot::RobotModel>,
    robots: Vec<crate::lang::TaskRobot>,
    joints: Vec<(String, VarId)>,
    features: Vec<(String, VarId)>,
    duration: Option<f64>,
    environment: Option<crate::task::environment::Environment>,
}

/// A session being assembled: the builder's parts, and what is learnt on the way.
struct Assembly {
    info: TaskInfo,
    parts: SessionParts,
    robot: RobotChoice,
    notices: Box<dyn FnMut(Notice)>,
    stream_map: Option<crate::stream::options::FieldMap>,
    follow_warnings: Vec<String>,
}

/// A task compiled for a run, with where its joints start.
struct Compiled<B: QpBackend> {
    ctrl: Controller<B>,
    joints: Vec<(String, VarId)>,
    features: Vec<(String, VarId)>,
    q_start: Vec<f64>,
    duration: f64,
    path: String,
}

impl SessionBuilder {
    pub(super) fn new(loaded: LoadedTask, parts: SessionParts) -> SessionBuilder {
        SessionBuilder {
            loaded,
            parts,
            robot: RobotChoice::Kinematic,
            notices: Box::new(|_| {}),
        }
    }

    /// The robot the run commands (default: the kinematic arm).
    pub fn robot(mut self, robot: RobotChoice) -> SessionBuilder {
        self.robot = robot;
        self
    }

    /// Where the session's notices go while it is built and runs (default: nowhere).
    pub fn notices(mut self, notices: impl FnMut(Notice) + 'static) -> SessionBuilder {
        self.notices = Box::new(notices);
        self
    }

    /// Builds the session with the default QP backend.
    pub fn build(self) -> Result<Session<DefaultQp>, SessionError> {
        self.build_with()
    }

    /// Builds the session with the QP backend `B`.
    pub fn build_with<B: QpBackend>(self) -> Result<Session<B>, SessionError> {
        let SessionBuilder {
            loaded,
            parts,
            robot,
            notices,
        } = self;
        let info = TaskInfo {
            path: loaded.path,
            robot: loaded.robot,
            robots: loaded.robots,
            joints: loaded.joints,
            features: loaded.features,
            duration: loaded.duration,
            environment: loaded.environment,
        };
        let mut a = Assembly {
            info,
            parts,
            robot,
            notices,
            stream_map: None,
            follow_warnings: Vec::new(),
        };
        let duration = a.duration()?;
        a.check_combination()?;
        let compiled = a.compile::<B>(loaded.task, duration)?;
        a.assemble(compiled)
    }
}

impl Assembly {
    /// Everything after compiling, in the order `tasl run` has always done it (its notices
    /// and the files it leaves behind on an error depend on it).
    fn assemble<B: QpBackend>(mut self, compiled: Compiled<B>) -> Result<Session<B>, SessionError> {
        let (mut sources, feeds) = self.sources(&compiled)?;
        let link = self.connect(&compiled, &feeds)?;
        let mut stepper = Stepper::new(
            compiled.ctrl,
            compiled.joints.clone(),
            StepperSettings {
                max_consecutive_failures: self.parts.run.max_failures,
            },
        )?;
        self.set_timeouts(&mut stepper, &sources, &feeds, link.is_some())?;
        let runner = Runner::new(compiled.duration);
        let dt = self.parts.run.dt;
        let ticks = runner.ticks(dt).map_err(SessionError::Loop)?;
        let head = SummaryHead {
            task: compiled.path.clone(),
            dt,
            duration: compiled.duration,
            warnings: self.run_warnings(&stepper, &runner, compiled.duration)?,
        };
        let mut records = Records::open(
            self.parts.run.out.as_deref(),
            self.parts.run.trace_format,
            &stepper,
            &compiled.features,
            ticks,
            head,
        )?;
        self.open_streams(&mut sources, &stepper)?;
        let (robot, clock) = self.make_robot(
            &stepper,
            &compiled.joints,
            &compiled.q_start,
            link.as_ref(),
            &mut records,
        )?;
        let robot = self.wrap_robot(robot, &stepper, &mut records)?;
        Ok(Session {
            stepper,
            robot,
            clock,
            sources,
            link,
            records,
            runner,
            periods: None,
            stop: None,
            notices: self.notices,
        })
    }

    fn warn(&mut self, message: String) {
        (self.notices)(Notice::Warning(message));
    }

    /// Refuses options that do not fit the robot or the task.
    fn check_combination(&self) -> Result<(), SessionError> {
        if !matches!(self.robot, RobotChoice::Mujoco) {
            if let Some(option) = self.parts.mujoco.first_given() {
                return Err(SessionError::NeedsMujoco(option));
            }
        }
        let path = self.info.path.display().to_string();
        if !self.parts.run.q0.is_empty() && self.info.joints.is_empty() {
            return Err(SessionError::NoJoints(path));
        }
        Ok(())
    }

    /// The run's duration, checked against the period.
    fn duration(&self) -> Result<f64, SessionError> {
        let dt = self.parts.run.dt;
        let duration = self
            .parts
            .run
            .duration
            .or(self.info.duration)
            .unwrap_or(DEFAULT_DURATION);
        if !(duration.is_finite() && duration > 0.0) {
            return Err(SessionError::BadDuration(duration));
        }
        if dt > duration {
            return Err(SessionError::DtLongerThanDuration { dt, duration });
        }
        Ok(duration)
    }

    /// Resolves the start positions by joint name (before compiling, so a typo costs
    /// nothing), warning of any outside its limits.
    fn start_positions(
        &mut self,
        task: &crate::task::Task,
    ) -> Result<Vec<(VarId, f64)>, SessionError> {
        let joints = &self.info.joints;
        let mut over = Vec::new();
        let mut warnings = Vec::new();
        for (name, x) in &self.parts.run.q0 {
            let Some((_, v)) = joints.iter().find(|(n, _)| n == name) else {
                return Err(unknown_joint(name, joints));
            };
            if let Some((lo, hi)) = task.graph().variables()[v.index()].position_limits {
                if *x < lo || *x > hi {
                    warnings.push(format!(
                        "--q0 {name}={x} is outside the joint's limits [{lo}, {hi}]"
                    ));
                }
            }
            over.push((*v, *x));
        }
        for w in warnings {
            self.warn(w);
        }
        Ok(over)
    }

    /// Refuses what one robot model must serve (MuJoCo, the torque estimate) with several, or
    /// with a robot off the world's origin.
    fn check_robots(&self, path: &str) -> Result<(), SessionError> {
        let robots = &self.info.robots;
        let names: Vec<&str> = robots.iter().map(|r| r.name.as_str()).collect();
        let estimating = !self.parts.torque.channels.is_empty();
        if names.len() > 1 {
            let several = format!("{} robots ({})", names.len(), names.join(", "));
            if matches!(self.robot, RobotChoice::Mujoco) {
                return Err(SessionError::Mujoco(format!(
                    "the MuJoCo backend runs a task with one robot; {path} declares {several}; \
                     run it on the built-in arm (`--robot sim`) or a network robot"
                )));
            }
            if estimating {
                return Err(SessionError::TorqueWrench(format!(
                    "needs a task with one robot; {path} declares {several}"
                )));
            }
        }
        if let Some(r) = robots.first().filter(|r| !r.at_origin()) {
            if estimating {
                return Err(SessionError::TorqueWrench(format!(
                    "needs the robot at the world origin (its gravity and wrench frames are the \
                     URDF root's), but '{}' has a `base`",
                    r.name
                )));
            }
        }
        Ok(())
    }

    /// Compiles the task for backend `B` and puts the joints where the run starts.
    fn compile<B: QpBackend>(
        &mut self,
        task: crate::task::Task,
        duration: f64,
    ) -> Result<Compiled<B>, SessionError> {
        let path = self.info.path.display().to_string();
        let over = self.start_positions(&task)?;
        self.check_robots(&path)?;
        let settings = ControllerSettings {
            solver: SolverSettings {
                backend: self.parts.run.solver,
                ..Default::default()
            },
            // The acceleration and braking rows of the first tick assume this period.
            period: self.parts.run.dt,
            ..ControllerSettings::default()
        };
        let mut ctrl = Controller::<B>::with_backend(task, &settings).map_err(|source| {
            SessionError::Compile {
                path: path.clone(),
                source,
            }
        })?;
        for (v, x) in &over {
            ctrl.set_position(*v, *x);
        }
        let joints = self.info.joints.clone();
        let q_start = ctrl.joint_positions(&joints);
        Ok(Compiled {
            ctrl,
            joints,
            features: self.info.features.clone(),
            q_start,
            duration,
            path,
        })
    }

    /// The replayed file, the stream's map and the followed trajectory (the stream itself is
    /// opened later), and who feeds what.
    fn sources<B: QpBackend>(
        &mut self,
        compiled: &Compiled<B>,
    ) -> Result<(Sources, Feeds), SessionError> {
        let inputs = compiled.ctrl.task().graph().inputs();
        let mut sources = Sources::default();
        let mut feeds = Feeds::default();
        if let Some(path) = &self.parts.run.inputs {
            let replay = InputReplay::from_file(path, &compiled.ctrl)?;
            feeds.replayed = replay.inputs().iter().map(|s| s.to_string()).collect();
            sources.replay = Some(replay);
        }
        if let Some(stream) = &self.parts.stream {
            let map = crate::stream::options::resolve_map(stream, inputs)?;
            feeds.streamed = map.iter().map(|(_, _, n)| n.clone()).collect();
            self.stream_map = Some(map);
        }
        feeds.estimated = self
            .parts
            .torque
            .channels
            .iter()
            .map(|(c, _)| c.clone())
            .collect();
        feeds.check_fed_once()?;
        if let Some(path) = &self.parts.follow {
            let (traj, warnings) = crate::stream::options::open_follow(
                path,
                inputs,
                &compiled.joints,
                &compiled.q_start,
            )?;
            feeds.followed = traj
                .inputs()
                .map(|i| inputs[i.index()].name.clone())
                .collect();
            feeds.check_fed_once()?;
            self.follow_warnings = warnings;
            sources.follow = Some(traj);
        }
        Ok((sources, feeds))
    }

    /// A network robot: connects, with every input the protocol carries that nothing else
    /// feeds as one of its channels.
    fn connect<B: QpBackend>(
        &mut self,
        compiled: &Compiled<B>,
        feeds: &Feeds,
    ) -> Result<Option<LinkSession>, SessionError> {
        let RobotChoice::Network(network) = &self.robot else {
            return Ok(None);
        };
        let network = network.clone();
        if !self.parts.run.q0.is_empty() {
            self.warn(
                "--q0 is ignored with a network robot: the run starts where the robot is".into(),
            );
        }
        let graph = compiled.ctrl.task().graph();
        let channels = feeds.robot_channels(graph.inputs());
        let limits: Vec<(String, (f64, f64))> = compiled
            .joints
            .iter()
            .map(|(n, v)| {
                let lim = graph.variables()[v.index()]
                    .position_limits
                    .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
                (n.clone(), lim)
            })
            .collect();
        let settings = ClientSettings {
            period: self.parts.run.dt,
            watchdog_ms: network.watchdog_ms,
            lockstep: network.lockstep,
            ..ClientSettings::default()
        };
        let torques = !self.parts.torque.channels.is_empty();
        let (session, warnings) =
            LinkSession::connect(&network.address, &limits, &channels, torques, settings)?;
        for w in warnings {
            self.warn(w);
        }
        Ok(Some(session))
    }
}

/// The error for a start position of a joint the task does not have.
fn unknown_joint(name: &str, joints: &[(String, VarId)]) -> SessionError {
    SessionError::UnknownJoint {
        name: name.to_string(),
        // With several robots, a bare URDF joint name is the robots' `NAME.joint`.
        suggestion: joints
            .iter()
            .find(|(n, _)| n.strip_suffix(name).is_some_and(|r| r.ends_with('.')))
            .map(|(n, _)| n.as_str())
            .or_else(|| did_you_mean(name, joints.iter().map(|(n, _)| n.as_str())))
            .map(String::from),
        known: joints.iter().map(|(n, _)| n.clone()).collect(),
    }
}

/// A run's robot and the clock that paces it.
type RobotAndClock = (Box<dyn Robot>, Box<dyn Clock>);

/// A live stream paces the simulated robots in real time, as the policy runs.
fn sim_clock(live: bool, dt: f64) -> Box<dyn Clock> {
    if live {
        Box::new(WallClock::new(dt))
    } else {
        Box::new(SimClock::new(dt))
    }
}

impl Assembly {
    /// Watchdogs: replayed channels with the input timeout, robot channels with the link's.
    fn set_timeouts<B: QpBackend>(
        &self,
        stepper: &mut Stepper<B>,
        sources: &Sources,
        feeds: &Feeds,
        linked: bool,
    ) -> Result<(), SessionError> {
        if let (Some(replay), Some(timeout)) = (&sources.replay, self.parts.run.input_timeout) {
            for input in replay.channels() {
                stepper.set_timeout(input, timeout)?;
            }
        }
        if let (true, RobotChoice::Network(network)) = (linked, &self.robot) {
            // A robot channel without a fresh sample for the watchdog time is stale.
            let inputs = stepper.controller().task().graph().inputs().to_vec();
            for (input, _, _) in feeds.robot_channels(&inputs) {
                stepper.set_timeout(input, f64::from(network.watchdog_ms) * 1e-3)?;
            }
        }
        Ok(())
    }

    /// The warnings that go into the summary: a limit gain too high for the period, and a
    /// duration that is not whole periods.
    fn run_warnings<B: QpBackend>(
        &self,
        stepper: &Stepper<B>,
        runner: &Runner,
        duration: f64,
    ) -> Result<Vec<String>, SessionError> {
        let dt = self.parts.run.dt;
        let limits = stepper.controller().task().limits();
        let gain = (limits.position && limits.gain * dt > 1.0).then(|| {
            format!(
                "limits gain {} with --dt {dt} s: K·dt > 1 would step past the position limits; \
                 the limit rows act with the gain 1/dt = {}",
                limits.gain,
                1.0 / dt
            )
        });
        let end = runner.end_time(dt).map_err(SessionError::Loop)?;
        // The run keeps its period: a duration that is not a whole number of periods ends at
        // the last tick before it, and says so.
        let period = (duration - end > 1e-9 * duration.max(1.0)).then(|| {
            format!(
                "duration {duration} s is not a whole number of periods of --dt {dt} s: the last \
                 tick is at t = {} s",
                crate::runtime::trace::format_number(end)
            )
        });
        Ok(gain.into_iter().chain(period).collect())
    }

    /// Opens the stream (waiting for its client) and says where the followed trajectory does
    /// not start where the run does.
    fn open_streams<B: QpBackend>(
        &mut self,
        sources: &mut Sources,
        stepper: &Stepper<B>,
    ) -> Result<(), SessionError> {
        for w in std::mem::take(&mut self.follow_warnings) {
            self.warn(w);
        }
        let (Some(stream), Some(map)) = (&self.parts.stream, self.stream_map.take()) else {
            return Ok(());
        };
        let inputs = stepper.controller().task().graph().inputs();
        let notices = &mut self.notices;
        let source = crate::stream::options::open(stream, &map, inputs, &mut |addr| {
            notices(Notice::Status(format!("stream: listening on {addr}")))
        })?;
        sources.stream = Some((source, map));
        Ok(())
    }

    /// The robot and its clock.
    fn make_robot<B: QpBackend>(
        &mut self,
        stepper: &Stepper<B>,
        joints: &[(String, VarId)],
        q_start: &[f64],
        link: Option<&LinkSession>,
        records: &mut Records,
    ) -> Result<RobotAndClock, SessionError> {
        let dt = self.parts.run.dt;
        let live = self.parts.stream.as_ref().is_some_and(|s| s.live());
        let robot = std::mem::replace(&mut self.robot, RobotChoice::Kinematic);
        let robot: Box<dyn Robot> = match robot {
            RobotChoice::Network(_) => {
                let Some(session) = link else {
                    unreachable!("a network robot is connected before it is made")
                };
                if self.info.environment.is_some() {
                    self.warn(
                        "the task's `environment` is simulated only on the built-in arm; \
                         the network robot touches the real world"
                            .into(),
                    );
                }
                let (r, c) = session.split(dt);
                return Ok((Box::new(r), Box::new(c)));
            }
            RobotChoice::Mujoco => self.mujoco_robot(stepper, joints, q_start, records)?,
            RobotChoice::Kinematic => {
                let arm = KinematicArm::at(joints, q_start.to_vec())?;
                // A declared environment makes the simulated arm touch it (backends/contact).
                match (&self.info.environment, &self.info.robot) {
                    (Some(env), Some(model)) => Box::new(env.wrap(arm, model.clone())?),
                    _ => Box::new(arm),
                }
            }
            RobotChoice::Custom(robot) => robot,
        };
        Ok((robot, sim_clock(live, dt)))
    }

    /// Wraps the robot with the torque estimate and the gripper, as asked.
    fn wrap_robot<B: QpBackend>(
        &mut self,
        mut robot: Box<dyn Robot>,
        stepper: &Stepper<B>,
        records: &mut Records,
    ) -> Result<Box<dyn Robot>, SessionError> {
        let graph = stepper.controller().task().graph();
        let torque = &self.parts.torque;
        if !torque.channels.is_empty() {
            let model = self.info.robot.clone().ok_or_else(|| {
                SessionError::TorqueWrench(
                    "needs the task's robot (`robot NAME = urdf(...)`)".into(),
                )
            })?;
            robot = Box::new(
                crate::backends::torque_wrench::for_task(
                    robot,
                    model,
                    graph.inputs(),
                    &torque.channels,
                    torque.damping,
                    torque.params.as_deref(),
                )
                .map_err(SessionError::TorqueWrench)?,
            );
        }
        if let Some(config) = self.parts.gripper.clone() {
            let g = crate::backends::gripper::GripperJoint::new(
                robot,
                graph,
                stepper.joints(),
                config,
            )?;
            records.gripper = Some(g.records());
            robot = Box::new(g);
        }
        Ok(robot)
    }

    /// The task's robot in the MuJoCo scene.
    #[cfg(feature = "mujoco")]
    fn mujoco_robot<B: QpBackend>(
        &mut self,
        stepper: &Stepper<B>,
        joints: &[(String, VarId)],
        q_start: &[f64],
        records: &mut Records,
    ) -> Result<Box<dyn Robot>, SessionError> {
        use crate::backends::mujoco::{robot_in_scene, TaskInWorld};
        let err = SessionError::Mujoco;
        if self.parts.mujoco.scene.is_none() {
            return Err(err("needs --scene SCENE.xml".into()));
        }
        let model =
            self.info.robot.clone().ok_or_else(|| {
                err("the task declares no robot (`robot NAME = urdf(...)`)".into())
            })?;
        let base = self
            .info
            .robots
            .first()
            .map_or_else(nalgebra::Isometry3::identity, |r| r.base);
        let task = TaskInWorld {
            model,
            base,
            environment: self.info.environment.as_ref(),
            inputs: stepper.controller().task().graph().inputs(),
            joints,
            q: q_start,
            fed_elsewhere: &self
                .parts
                .torque
                .channels
                .iter()
                .map(|(c, _)| c.clone())
                .collect::<Vec<_>>(),
            mesh_search_path: self.mesh_search_path(),
            dt: self.parts.run.dt,
        };
        let (robot, record) = robot_in_scene(&self.parts.mujoco, task).map_err(err)?;
        records.scene = record;
        Ok(Box::new(robot))
    }

    /// Without the `mujoco` feature: a clear error.
    #[cfg(not(feature = "mujoco"))]
    fn mujoco_robot<B: QpBackend>(
        &mut self,
        _stepper: &Stepper<B>,
        _joints: &[(String, VarId)],
        _q_start: &[f64],
        _records: &mut Records,
    ) -> Result<Box<dyn Robot>, SessionError> {
        Err(SessionError::Mujoco(
            "this tasl was built without the `mujoco` feature: run `bash scripts/setup-mujoco.sh`, \
             then build with `cargo build --features mujoco`"
                .into(),
        ))
    }

    /// Where meshes are looked for: the package path, then ROS_PACKAGE_PATH's folders (ROS
    /// style, `:`-separated), then the task file's folder. (Paths relative to the URDF come
    /// first, in the exporter.)
    #[cfg(feature = "mujoco")]
    fn mesh_search_path(&self) -> Vec<std::path::PathBuf> {
        let mut dirs = self.parts.run.package_path.clone();
        if let Some(ros) = std::env::var_os("ROS_PACKAGE_PATH") {
            dirs.extend(std::env::split_paths(&ros).filter(|p| !p.as_os_str().is_empty()));
        }
        dirs.extend(self.info.path.parent().map(|p| p.to_path_buf()));
        dirs
    }
}
