//! The robot side of the protocol (`tasl robot-sim`): serves an arm over UDP, with the robot
//! side's watchdog (document sections 3–5). It is the test partner of [`super::UdpRobot`] and
//! the template for an adapter to a real robot: replace the [`ServedArm`].

use super::wire::{
    self, Channel, Command, Header, Hello, JointInfo, Kind, Reject, RejectCode, State, StateLayout,
    Welcome, FLAG_HOLDING, FLAG_QD, MAX_MESSAGE, VERSION,
};
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use thiserror::Error;

/// An arm the robot side serves.
pub trait ServedArm {
    /// Its joints, with limits.
    fn joints(&self) -> &[JointInfo];
    /// Measured joint positions, in [`ServedArm::joints`] order.
    fn positions(&self) -> &[f64];
    /// Measured joint velocities, if it measures them.
    fn velocities(&self) -> Option<&[f64]> {
        None
    }
    /// The sensor channels it offers.
    fn channels(&self) -> &[Channel] {
        &[]
    }
    /// Writes channel `index`'s current sample into `out`; false when it has none.
    fn read_channel(&mut self, _index: usize, _out: &mut [f64]) -> bool {
        false
    }
    /// Lets `dt` seconds pass with joint velocity command `qd` (zero while holding).
    fn step(&mut self, qd: &[f64], dt: f64);
}

/// The kinematic arm served by `tasl robot-sim`: joints follow the command exactly
/// (`q ← q + dt·q̇`, explicit Euler), as tasl's in-process simulated arm, and nothing is
/// clamped.
#[derive(Clone, Debug)]
pub struct KinematicServedArm {
    joints: Vec<JointInfo>,
    q: Vec<f64>,
    qd: Vec<f64>,
}

impl KinematicServedArm {
    /// An arm with `joints` at positions `q0`.
    pub fn new(joints: Vec<JointInfo>, q0: Vec<f64>) -> KinematicServedArm {
        let n = joints.len();
        KinematicServedArm {
            joints,
            q: q0,
            qd: vec![0.0; n],
        }
    }
}

impl ServedArm for KinematicServedArm {
    fn joints(&self) -> &[JointInfo] {
        &self.joints
    }
    fn positions(&self) -> &[f64] {
        &self.q
    }
    fn velocities(&self) -> Option<&[f64]> {
        Some(&self.qd)
    }
    fn step(&mut self, qd: &[f64], dt: f64) {
        for ((q, v), &c) in self.q.iter_mut().zip(&mut self.qd).zip(qd) {
            *q += dt * c;
            *v = c;
        }
    }
}

/// Settings of the robot side.
#[derive(Clone, Debug)]
pub struct ServerSettings {
    /// The robot's cycle in real-time mode (s).
    pub period: f64,
    /// The longest hold timeout it accepts (ms); a `HELLO` may ask for a shorter one.
    pub max_watchdog_ms: u32,
}

impl Default for ServerSettings {
    fn default() -> Self {
        ServerSettings {
            period: 0.001,
            max_watchdog_ms: 50,
        }
    }
}

/// Errors of the robot side.
#[derive(Debug, Error)]
pub enum ServerError {
    /// The socket failed.
    #[error("robot side socket: {0}")]
    Io(#[from] std::io::Error),
    /// The period is not positive and finite.
    #[error("robot period must be positive and finite, got {0}")]
    BadPeriod(f64),
}

/// Counters of the robot side.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ServerCounts {
    /// Commands applied.
    pub applied: u64,
    /// Commands discarded (late, duplicate, reordered, non-finite, stale answer).
    pub discarded: u64,
    /// Datagrams that could not be decoded.
    pub malformed: u64,
    /// Times the watchdog made the robot hold.
    pub watchdog_holds: u64,
    /// Sessions started.
    pub sessions: u64,
}

struct Session {
    peer: SocketAddr,
    id: u32,
    lockstep: bool,
    period: f64,
    watchdog: Duration,
    /// HELLO order → arm joint index.
    order: Vec<usize>,
    /// HELLO order → arm channel index.
    channels: Vec<usize>,
    layout: StateLayout,
    seq: u32,
    peer_seq: u32,
    peer_t: f64,
    last_command: Option<Instant>,
    last_heard: Instant,
    /// Sequence number and send time of recent STATEs (a small ring).
    sent: Vec<(u32, Instant)>,
    last_state: Instant,
}

/// The robot side: one session at a time, real-time or lock-step as the `HELLO` asks.
pub struct RobotSide<A: ServedArm> {
    socket: UdpSocket,
    arm: A,
    settings: ServerSettings,
    session: Option<Session>,
    /// Velocity applied to the arm, arm joint order (zero while holding).
    qd: Vec<f64>,
    holding: bool,
    counts: ServerCounts,
    start: Instant,
    buf: Vec<u8>,
    out: Vec<u8>,
    command: Command,
    state: State,
    log: Box<dyn FnMut(&str) + Send>,
}

impl<A: ServedArm> std::fmt::Debug for RobotSide<A> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotSide")
            .field("local", &self.socket.local_addr().ok())
            .field("holding", &self.holding)
            .field("counts", &self.counts)
            .finish()
    }
}

const STATE_RING: usize = 64;

impl<A: ServedArm> RobotSide<A> {
    /// A robot side on a bound socket.
    pub fn new(
        socket: UdpSocket,
        arm: A,
        settings: ServerSettings,
    ) -> Result<RobotSide<A>, ServerError> {
        if !(settings.period.is_finite() && settings.period > 0.0) {
            return Err(ServerError::BadPeriod(settings.period));
        }
        let n = arm.joints().len();
        Ok(RobotSide {
            socket,
            arm,
            settings,
            session: None,
            qd: vec![0.0; n],
            holding: true,
            counts: ServerCounts::default(),
            start: Instant::now(),
            buf: vec![0; MAX_MESSAGE],
            out: Vec::with_capacity(MAX_MESSAGE),
            command: Command::default(),
            state: State::default(),
            log: Box::new(|_| {}),
        })
    }

    /// Sets where the robot side reports session events (start, watchdog, end).
    pub fn set_log(&mut self, log: impl FnMut(&str) + Send + 'static) {
        self.log = Box::new(log);
    }

    /// The served arm.
    pub fn arm(&self) -> &A {
        &self.arm
    }

    /// Whether the robot is holding position (no valid command within the watchdog time).
    pub fn holding(&self) -> bool {
        self.holding
    }

    /// Counters.
    pub fn counts(&self) -> &ServerCounts {
        &self.counts
    }

    /// Whether a session is running.
    pub fn in_session(&self) -> bool {
        self.session.is_some()
    }

    fn now_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Serves until `stop` is set.
    pub fn serve(&mut self, stop: &AtomicBool) -> Result<(), ServerError> {
        let mut next_cycle = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let realtime = self.session.as_ref().is_some_and(|s| !s.lockstep);
            let timeout = if realtime {
                next_cycle.saturating_duration_since(Instant::now())
            } else {
                Duration::from_millis(5)
            };
            let applied = if realtime {
                self.receive_until(Instant::now() + timeout)?
            } else {
                self.receive(timeout.max(Duration::from_micros(20)))?
            };
            self.run_watchdog();
            let Some(s) = &self.session else {
                continue;
            };
            let (lockstep, period) = (s.lockstep, s.period);
            if lockstep {
                if applied {
                    self.arm.step(&self.qd, period);
                    self.send_state()?;
                } else if self
                    .session
                    .as_ref()
                    .is_some_and(|s| s.last_state.elapsed() > s.watchdog)
                {
                    // The answer was lost or discarded: offer the same state again, unstepped.
                    self.send_state()?;
                }
            } else if Instant::now() >= next_cycle {
                self.arm.step(&self.qd, period);
                self.send_state()?;
                next_cycle += Duration::from_secs_f64(period);
                if next_cycle < Instant::now() {
                    next_cycle = Instant::now() + Duration::from_secs_f64(period);
                }
            }
        }
        self.end_session(0, "robot side stopped")?;
        Ok(())
    }

    /// Holds when no valid command came within the watchdog time; ends a session whose
    /// controller has been silent for ten watchdog times.
    fn run_watchdog(&mut self) {
        let Some(s) = &self.session else {
            return;
        };
        let stale = s.last_command.is_none_or(|t| t.elapsed() > s.watchdog);
        let silent = s.last_heard.elapsed() > 10 * s.watchdog;
        if stale && !self.holding {
            self.hold();
            self.counts.watchdog_holds += 1;
            (self.log)("watchdog: no valid command, holding position");
        }
        if silent {
            let _ = self.end_session(1, "no message from the controller");
        }
    }

    fn hold(&mut self) {
        self.holding = true;
        self.qd.iter_mut().for_each(|v| *v = 0.0);
    }

    fn end_session(&mut self, code: u16, reason: &str) -> Result<(), ServerError> {
        if self.session.is_some() {
            let h = self.next_header(Kind::Bye);
            let peer = self.session.as_ref().map(|s| s.peer);
            wire::encode_bye(
                &mut self.out,
                &h,
                &wire::Bye {
                    code,
                    reason: reason.into(),
                },
            );
            if let Some(peer) = peer {
                for _ in 0..3 {
                    let _ = self.socket.send_to(&self.out, peer);
                }
            }
            (self.log)(&format!("session ended: {reason}"));
        }
        self.session = None;
        self.hold();
        Ok(())
    }

    fn next_header(&mut self, kind: Kind) -> Header {
        let t_send = self.now_s();
        let (session, seq, t_echo) = match &mut self.session {
            Some(s) => {
                s.seq += 1;
                (s.id, s.seq, s.peer_t)
            }
            None => (0, 1, 0.0),
        };
        Header {
            version: VERSION,
            kind,
            session,
            seq,
            t_send,
            t_echo,
        }
    }

    /// Waits up to `timeout` for one datagram and handles it; true when it was a valid
    /// command that was applied.
    /// Receives one message, waiting at most until `deadline` with short sleeps. A socket read
    /// timeout is rounded up to the kernel's tick (4 ms at HZ = 250), far too coarse for the
    /// robot's cycle; `thread::sleep` uses high-resolution timers.
    fn receive_until(&mut self, deadline: Instant) -> Result<bool, ServerError> {
        self.socket.set_nonblocking(true)?;
        let got = loop {
            match self.socket.recv_from(&mut self.buf) {
                Ok(x) => break Some(x),
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::ConnectionRefused
                    ) =>
                {
                    let now = Instant::now();
                    if now >= deadline {
                        break None;
                    }
                    std::thread::sleep((deadline - now).min(Duration::from_micros(100)));
                }
                Err(e) => {
                    self.socket.set_nonblocking(false)?;
                    return Err(e.into());
                }
            }
        };
        self.socket.set_nonblocking(false)?;
        match got {
            Some((n, from)) => {
                let data = self.buf[..n].to_vec();
                self.handle(&data, from)
            }
            None => Ok(false),
        }
    }

    fn receive(&mut self, timeout: Duration) -> Result<bool, ServerError> {
        self.socket.set_read_timeout(Some(timeout))?;
        let (n, from) = match self.socket.recv_from(&mut self.buf) {
            Ok(x) => x,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::ConnectionRefused
                ) =>
            {
                return Ok(false)
            }
            Err(e) => return Err(e.into()),
        };
        let data = self.buf[..n].to_vec();
        self.handle(&data, from)
    }

    fn handle(&mut self, data: &[u8], from: SocketAddr) -> Result<bool, ServerError> {
        let Ok(h) = wire::decode_header(data) else {
            self.counts.malformed += 1;
            return Ok(false);
        };
        if h.version != VERSION {
            if h.kind == Kind::Hello {
                self.reject(
                    from,
                    h.session,
                    RejectCode::Version,
                    format!(
                        "protocol version {} requested, this robot speaks {VERSION}",
                        h.version
                    ),
                )?;
            }
            return Ok(false);
        }
        if h.kind == Kind::Hello {
            match wire::decode_hello(data) {
                Ok(hello) => self.on_hello(&hello, h, from)?,
                Err(_) => self.counts.malformed += 1,
            }
            return Ok(false);
        }
        let Some(s) = &mut self.session else {
            // The repeats of a BYE that ended the session are expected, not discarded.
            if h.kind != Kind::Bye {
                self.counts.discarded += 1;
            }
            return Ok(false);
        };
        if from != s.peer || h.session != s.id {
            self.counts.discarded += 1;
            return Ok(false);
        }
        s.last_heard = Instant::now();
        s.peer_t = h.t_send;
        match h.kind {
            Kind::Command => {
                let n = s.order.len();
                if wire::decode_command(data, n, &mut self.command).is_err() {
                    self.counts.malformed += 1;
                    return Ok(false);
                }
                let answered = s
                    .sent
                    .iter()
                    .find(|(seq, _)| *seq == self.command.answers)
                    .map(|(_, t)| t.elapsed());
                let fresh = answered.is_some_and(|age| age <= s.watchdog);
                if h.seq <= s.peer_seq || !fresh || self.command.qd.iter().any(|v| !v.is_finite()) {
                    self.counts.discarded += 1;
                    return Ok(false);
                }
                s.peer_seq = h.seq;
                s.last_command = Some(Instant::now());
                let joints = self.arm.joints();
                let too_fast = s.order.iter().enumerate().find(|&(k, &i)| {
                    !self.command.hold && self.command.qd[k].abs() > joints[i].velocity
                });
                if let Some((k, &i)) = too_fast {
                    // A command beyond the limit is the controller's fault (document
                    // section 4): hold, and end the session saying why.
                    let reason = format!(
                        "joint '{}' commanded {} rad/s, beyond its limit of {}",
                        joints[i].name, self.command.qd[k], joints[i].velocity
                    );
                    self.end_session(2, &reason)?;
                    return Ok(false);
                }
                self.holding = self.command.hold;
                for (k, &i) in s.order.iter().enumerate() {
                    self.qd[i] = if self.holding {
                        0.0
                    } else {
                        self.command.qd[k]
                    };
                }
                self.counts.applied += 1;
                Ok(true)
            }
            Kind::Bye => {
                (self.log)("controller said bye");
                self.session = None;
                self.hold();
                Ok(false)
            }
            _ => {
                self.counts.discarded += 1;
                Ok(false)
            }
        }
    }

    fn reject(
        &mut self,
        to: SocketAddr,
        session: u32,
        code: RejectCode,
        reason: String,
    ) -> Result<(), ServerError> {
        (self.log)(&format!("rejected: {reason}"));
        let h = Header {
            version: VERSION,
            kind: Kind::Reject,
            session,
            seq: 1,
            t_send: self.now_s(),
            t_echo: 0.0,
        };
        wire::encode_reject(
            &mut self.out,
            &h,
            &Reject {
                code,
                robot_version: VERSION,
                reason,
            },
        );
        self.socket.send_to(&self.out, to)?;
        Ok(())
    }

    fn on_hello(&mut self, hello: &Hello, h: Header, from: SocketAddr) -> Result<(), ServerError> {
        if let Some(s) = &self.session {
            if s.peer != from {
                return self.reject(
                    from,
                    h.session,
                    RejectCode::Busy,
                    "another session is running".into(),
                );
            }
        }
        let names: Vec<&str> = self.arm.joints().iter().map(|j| j.name.as_str()).collect();
        let asked: Vec<&str> = hello.joints.iter().map(String::as_str).collect();
        let unknown = super::lacking(asked.iter().copied(), &names);
        let missing = super::lacking(names.iter().copied(), &asked);
        if !unknown.is_empty() || !missing.is_empty() || hello.joints.len() != names.len() {
            let mut what = Vec::new();
            if !unknown.is_empty() {
                what.push(format!(
                    "unknown joint(s) {}",
                    unknown
                        .iter()
                        .map(|n| format!("'{n}'"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
            }
            if !missing.is_empty() {
                what.push(format!("joint(s) not in the task: {}", missing.join(", ")));
            }
            if what.is_empty() {
                what.push("a joint is named twice".into());
            }
            let reason = format!("{} (robot has: {})", what.join("; "), names.join(", "));
            return self.reject(from, h.session, RejectCode::Joints, reason);
        }
        let mut channels = Vec::new();
        for c in &hello.channels {
            match self.arm.channels().iter().position(|a| a.name == c.name) {
                None => {
                    let have: Vec<&str> = self
                        .arm
                        .channels()
                        .iter()
                        .map(|a| a.name.as_str())
                        .collect();
                    let reason = format!(
                        "no sensor channel '{}' (robot has: {})",
                        c.name,
                        if have.is_empty() {
                            "none".to_string()
                        } else {
                            have.join(", ")
                        }
                    );
                    return self.reject(from, h.session, RejectCode::Channels, reason);
                }
                Some(i) if self.arm.channels()[i].ty != c.ty => {
                    let reason = format!(
                        "channel '{}' is a {} here, the task expects a {}",
                        c.name,
                        self.arm.channels()[i].ty,
                        c.ty
                    );
                    return self.reject(from, h.session, RejectCode::Channels, reason);
                }
                Some(i) => channels.push(i),
            }
        }
        let watchdog_ms = hello.watchdog_ms.min(self.settings.max_watchdog_ms).max(1);
        let period = if hello.lockstep {
            hello.period
        } else {
            self.settings.period
        };
        let order = hello
            .joints
            .iter()
            .map(|j| names.iter().position(|n| n == j).unwrap_or(0))
            .collect();
        let layout = StateLayout {
            n_joints: hello.joints.len(),
            channels: hello.channels.iter().map(|c| c.ty).collect(),
        };
        self.session = Some(Session {
            peer: from,
            id: h.session,
            lockstep: hello.lockstep,
            period,
            watchdog: Duration::from_millis(u64::from(watchdog_ms)),
            order,
            channels,
            layout,
            seq: 0,
            peer_seq: 0,
            peer_t: h.t_send,
            last_command: None,
            last_heard: Instant::now(),
            sent: Vec::with_capacity(STATE_RING),
            last_state: Instant::now(),
        });
        self.hold();
        self.counts.sessions += 1;
        let welcome = Welcome {
            period,
            watchdog_ms,
            joints: self.arm.joints().to_vec(),
            channels: self.arm.channels().to_vec(),
        };
        let hdr = self.next_header(Kind::Welcome);
        if wire::encode_welcome(&mut self.out, &hdr, &welcome).is_ok() {
            self.socket.send_to(&self.out, from)?;
        }
        (self.log)(&format!(
            "session {:#x} from {from}, {}",
            h.session,
            if hello.lockstep {
                "lock-step"
            } else {
                "real time"
            }
        ));
        self.send_state()
    }

    fn send_state(&mut self) -> Result<(), ServerError> {
        let t_robot = self.now_s();
        let hdr = self.next_header(Kind::State);
        let Some(s) = &mut self.session else {
            return Ok(());
        };
        let q = self.arm.positions();
        self.state.q.clear();
        self.state.q.extend(s.order.iter().map(|&i| q[i]));
        self.state.qd.clear();
        self.state.flags = if self.holding { FLAG_HOLDING } else { 0 };
        if let Some(qd) = self.arm.velocities() {
            self.state.flags |= FLAG_QD;
            self.state.qd.extend(s.order.iter().map(|&i| qd[i]));
        }
        self.state.ack = s.peer_seq;
        self.state.t_robot = t_robot;
        self.state.valid = 0;
        self.state.payload.clear();
        for (k, &ci) in s.channels.iter().enumerate() {
            let len = s.layout.channels[k].payload_len(s.layout.n_joints);
            let start = self.state.payload.len();
            self.state.payload.resize(start + len, f64::NAN);
            let slot = &mut self.state.payload[start..];
            if self.arm.read_channel(ci, slot) && slot.iter().all(|v| v.is_finite()) {
                self.state.valid |= 1 << k;
            } else {
                slot.iter_mut().for_each(|v| *v = f64::NAN);
            }
        }
        if s.sent.len() == STATE_RING {
            s.sent.remove(0);
        }
        s.sent.push((hdr.seq, Instant::now()));
        s.last_state = Instant::now();
        let peer = s.peer;
        wire::encode_state(&mut self.out, &hdr, &self.state);
        match self.socket.send_to(&self.out, peer) {
            Ok(_) => Ok(()),
            // The controller's port is gone (it was killed): the watchdog handles it.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(e.into()),
        }
    }
}

/// Joint descriptions of a URDF model for the robot side: its independent joints in URDF
/// column order, with their limits.
pub fn joints_of(model: &crate::robot::RobotModel) -> Vec<JointInfo> {
    model
        .independent_joints()
        .iter()
        .map(|&j| {
            let joint = &model.joints()[j];
            let limits = &joint.limits;
            JointInfo {
                name: joint.name.clone(),
                lower: limits.lower.unwrap_or(f64::NEG_INFINITY),
                upper: limits.upper.unwrap_or(f64::INFINITY),
                velocity: limits.velocity.unwrap_or(f64::INFINITY),
            }
        })
        .collect()
}
