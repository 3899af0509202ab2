//! A [`UdpRobot`] as a runtime robot and clock.
//!
//! The runtime's [`Runner`](crate::runtime::Runner) takes a robot and a clock; on the network
//! both are the one session: the next `STATE` paces the loop (real time: the robot's cycle;
//! lock-step: the robot steps once per command). [`LinkSession::split`] hands out a
//! [`LinkRobot`] and a [`LinkClock`] sharing the session. A link failure seen while waiting is
//! reported by the robot's next call as [`RobotError::Link`], which the runner turns into the
//! stop reason `robot:<code>`.

use super::client::{ClientSettings, ConnectError, LinkError, UdpRobot};
use super::wire::{Channel, ChannelType};
use crate::expr::{InputId, Type, Value};
use crate::runtime::stats::TimingStats;
use crate::runtime::summary::{LinkSummary, PacingSummary};
use crate::runtime::{Clock, InputSink, Robot, RobotError};
use std::cell::RefCell;
use std::rc::Rc;
use std::time::Instant;

/// The protocol's channel type for a task input of type `ty`, if the protocol carries it.
pub fn channel_type(ty: Type) -> Option<ChannelType> {
    match ty {
        Type::Scalar => Some(ChannelType::Scalar),
        Type::Vector => Some(ChannelType::Vector),
        Type::Wrench => Some(ChannelType::Wrench),
        Type::Frame => Some(ChannelType::Frame),
        Type::Rotation | Type::Twist => None,
    }
}

/// The task value of a channel payload (wire layouts in document section 4).
fn channel_value(ty: Type, p: &[f64]) -> Value {
    let mut flat = [0.0; 12];
    match ty {
        Type::Frame => {
            // x, y, z, qx, qy, qz, qw → column-major rotation, then origin.
            let q = nalgebra::Quaternion::new(p[6], p[3], p[4], p[5]);
            let norm = q.norm();
            if norm.is_finite() && norm > 0.0 {
                let r = nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix();
                flat[..9].copy_from_slice(r.matrix().as_slice());
            } else {
                flat[..9].fill(f64::NAN);
            }
            flat[9..12].copy_from_slice(&p[..3]);
        }
        _ => flat[..ty.value_len()].copy_from_slice(&p[..ty.value_len()]),
    }
    Value::read_from(ty, &flat)
}

struct Inner {
    robot: UdpRobot,
    lockstep: bool,
    period: f64,
    /// Input channel and type of each `HELLO` channel, in `HELLO` order.
    inputs: Vec<(InputId, Type)>,
    k: u64,
    pending: Option<LinkError>,
    first_arrival: Instant,
    arrival: Instant,
    commanded: bool,
    period_error_us: Vec<f64>,
    compute_us: Vec<f64>,
    deadline_misses: u64,
    scratch: Vec<f64>,
    /// The `HELLO` index of a `joint_torques` channel after the input channels, if asked for.
    torques: Option<usize>,
}

/// A network session shared by a [`LinkRobot`] and a [`LinkClock`].
#[derive(Clone)]
pub struct LinkSession(Rc<RefCell<Inner>>);

impl std::fmt::Debug for LinkSession {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LinkSession").finish_non_exhaustive()
    }
}

/// The runtime robot of a [`LinkSession`].
#[derive(Debug)]
pub struct LinkRobot {
    session: LinkSession,
    joints: Vec<String>,
}

/// The runtime clock of a [`LinkSession`]: waiting is waiting for the next state.
#[derive(Debug)]
pub struct LinkClock {
    session: LinkSession,
}

fn link(e: LinkError) -> RobotError {
    RobotError::Link {
        code: e.code(),
        message: e.to_string(),
    }
}

impl LinkSession {
    /// The `HELLO` channel `index` (after the input channels) carries the robot's measured
    /// joint torques, which [`Robot::read_torques`] then reports.
    pub fn set_torque_channel(&self, index: usize) {
        self.0.borrow_mut().torques = Some(index);
    }

    /// Wraps a connected robot. `inputs` gives, for each channel of the `HELLO` (same order),
    /// the task input it feeds and that input's type.
    pub fn new(robot: UdpRobot, lockstep: bool, inputs: Vec<(InputId, Type)>) -> LinkSession {
        let now = Instant::now();
        let period = robot.welcome().period;
        LinkSession(Rc::new(RefCell::new(Inner {
            robot,
            lockstep,
            period,
            inputs,
            k: 0,
            pending: None,
            first_arrival: now,
            arrival: now,
            commanded: false,
            period_error_us: Vec::new(),
            compute_us: Vec::new(),
            deadline_misses: 0,
            scratch: Vec::new(),
            torques: None,
        })))
    }

    /// Connects to the robot side at `address` for a task: `limits` by joint name, in
    /// command order; `feeds` the task inputs the robot's channels carry, in declaration
    /// order (each input's id, name and type, of a type the protocol carries: see
    /// [`channel_type`]); `torques` asks for the robot's joint torques after them. Returns the
    /// session and the robot side's warnings.
    pub fn connect(
        address: &str,
        limits: &[(String, (f64, f64))],
        feeds: &[(InputId, String, Type)],
        torques: bool,
        settings: ClientSettings,
    ) -> Result<(LinkSession, Vec<String>), ConnectError> {
        let mut channels: Vec<Channel> = feeds
            .iter()
            .filter_map(|(_, name, ty)| {
                channel_type(*ty).map(|ty| Channel {
                    name: name.clone(),
                    ty,
                })
            })
            .collect();
        // The joint torques come last, after the inputs' channels.
        let torque_channel = torques.then(|| {
            channels.push(Channel {
                name: "joint_torques".into(),
                ty: ChannelType::JointTorques,
            });
            channels.len() - 1
        });
        let lockstep = settings.lockstep;
        let robot = UdpRobot::connect(address, limits, &channels, settings)?;
        let warnings = robot.warnings().to_vec();
        let inputs = feeds.iter().map(|(id, _, ty)| (*id, *ty)).collect();
        let session = LinkSession::new(robot, lockstep, inputs);
        if let Some(k) = torque_channel {
            session.set_torque_channel(k);
        }
        Ok((session, warnings))
    }

    /// The robot and the clock of the runtime loop, running at the task's `period` (s).
    pub fn split(&self, period: f64) -> (LinkRobot, LinkClock) {
        let joints = {
            let mut inner = self.0.borrow_mut();
            inner.period = period;
            inner.robot.joint_names().to_vec()
        };
        (
            LinkRobot {
                session: self.clone(),
                joints,
            },
            LinkClock {
                session: self.clone(),
            },
        )
    }

    /// The link counters for the summary.
    pub(crate) fn link_summary(&self) -> LinkSummary {
        let inner = self.0.borrow();
        let s = inner.robot.stats();
        let rtt: Vec<f64> = s.round_trips.iter().map(|t| t * 1e6).collect();
        LinkSummary {
            received: s.received,
            late_or_duplicate: s.late_or_duplicate,
            malformed: s.malformed,
            missing: s.missing,
            superseded: s.superseded,
            round_trip_us: TimingStats::from_samples(&rtt),
        }
    }

    /// The pacing statistics (real time only; `None` in lock-step).
    pub(crate) fn pacing_summary(&self) -> Option<PacingSummary> {
        let inner = self.0.borrow();
        (!inner.lockstep).then(|| PacingSummary {
            deadline_misses: inner.deadline_misses,
            period_error_us: TimingStats::from_samples(&inner.period_error_us),
            compute_us: TimingStats::from_samples(&inner.compute_us),
        })
    }

    /// Ends the session: hold, then `BYE` with `reason`.
    pub fn close(&self, code: u16, reason: &str) {
        self.0.borrow_mut().robot.close(code, reason);
    }
}

impl LinkRobot {
    fn pending(&self) -> Result<(), RobotError> {
        match self.session.0.borrow_mut().pending.take() {
            Some(e) => Err(link(e)),
            None => Ok(()),
        }
    }
}

impl Robot for LinkRobot {
    fn joint_names(&self) -> &[String] {
        &self.joints
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.pending()?;
        let inner = self.session.0.borrow();
        q.copy_from_slice(&inner.robot.state().q);
        Ok(())
    }
    fn read_velocities(&mut self, qdot: &mut [f64]) -> Result<bool, RobotError> {
        let inner = self.session.0.borrow();
        let s = inner.robot.state();
        if s.has_velocities() && s.qd.len() == qdot.len() {
            qdot.copy_from_slice(&s.qd);
            Ok(true)
        } else {
            Ok(false)
        }
    }
    fn read_torques(&mut self, tau: &mut [f64]) -> Result<bool, RobotError> {
        let inner = self.session.0.borrow();
        // A clear `valid` bit (a dropout) is no measurement this tick.
        match inner.torques.and_then(|k| inner.robot.channel(k)) {
            Some(p) if p.len() == tau.len() => {
                tau.copy_from_slice(p);
                Ok(true)
            }
            _ => Ok(false),
        }
    }
    fn read_sensors(&mut self, t: f64, inputs: &mut dyn InputSink) -> Result<(), RobotError> {
        let mut inner = self.session.0.borrow_mut();
        let inner = &mut *inner;
        for (k, &(id, ty)) in inner.inputs.iter().enumerate() {
            // A clear `valid` bit is a dropout: no sample, and the stepper's watchdog ages it.
            if let Some(p) = inner.robot.channel(k) {
                inner.scratch.clear();
                inner.scratch.extend_from_slice(p);
                inputs.set_input(id, t, channel_value(ty, &inner.scratch));
            }
        }
        Ok(())
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        let mut inner = self.session.0.borrow_mut();
        if !inner.commanded {
            inner.commanded = true;
            let compute = inner.arrival.elapsed().as_secs_f64();
            if !inner.lockstep {
                inner.compute_us.push(compute * 1e6);
                if compute > inner.period {
                    inner.deadline_misses += 1;
                }
            }
        }
        inner.robot.send_command(qdot).map_err(link)
    }
    fn advance(&mut self, _dt: f64) -> Result<(), RobotError> {
        // The robot moved by itself; the clock already waited for its new state.
        self.pending()
    }
}

impl Clock for LinkClock {
    fn period(&self) -> f64 {
        self.session.0.borrow().period
    }
    fn now(&mut self) -> f64 {
        let inner = self.session.0.borrow();
        if inner.lockstep {
            // Lock-step is simulated time: tick k at k·dt, exactly as the in-process arm.
            inner.k as f64 * inner.period
        } else {
            (inner.arrival - inner.first_arrival).as_secs_f64()
        }
    }
    fn wait_next(&mut self) {
        let mut inner = self.session.0.borrow_mut();
        let superseded = inner.robot.stats().superseded;
        match inner.robot.wait_state() {
            Ok(()) => {
                let now = Instant::now();
                if !inner.lockstep {
                    let interval = (now - inner.arrival).as_secs_f64();
                    let err = (interval - inner.period).abs();
                    inner.period_error_us.push(err * 1e6);
                    if inner.robot.stats().superseded > superseded {
                        inner.deadline_misses += 1;
                    }
                }
                inner.arrival = now;
                inner.commanded = false;
                inner.k += 1;
            }
            Err(e) => inner.pending = Some(e),
        }
    }
}
