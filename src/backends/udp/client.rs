//! The controller side of the protocol: the handshake, the per-cycle exchange and tasl's
//! watchdog (document sections 3–6).

use super::wire::{
    self, Channel, Command, Header, Hello, Kind, RejectCode, State, StateLayout, Welcome,
    WireError, FLAG_FAULT, MAX_MESSAGE, VERSION,
};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Settings of the controller side.
#[derive(Clone, Debug)]
pub struct ClientSettings {
    /// The control period (s).
    pub period: f64,
    /// Watchdog time (ms): the robot holds after this long without a valid command, and tasl
    /// stops after this long without a state.
    pub watchdog_ms: u32,
    /// Lock-step mode (deterministic, for tests) instead of real time.
    pub lockstep: bool,
    /// How long to repeat `HELLO` before giving up.
    pub connect_timeout: Duration,
    /// How far outside a joint's limits a measured position may be before tasl stops (rad or m).
    pub limit_tolerance: f64,
}

impl Default for ClientSettings {
    fn default() -> Self {
        ClientSettings {
            period: 0.001,
            watchdog_ms: 50,
            lockstep: false,
            connect_timeout: Duration::from_secs(5),
            limit_tolerance: 0.01,
        }
    }
}

/// The handshake failed; nothing moved.
#[derive(Debug, Error)]
pub enum ConnectError {
    /// The socket could not be set up.
    #[error("robot at {addr}: {source}")]
    Io {
        /// The robot's address.
        addr: String,
        /// The socket error.
        source: std::io::Error,
    },
    /// No `WELCOME` or `REJECT` came.
    #[error("robot at {addr} did not answer within {seconds} s (is the robot side running?)")]
    NoAnswer {
        /// The robot's address.
        addr: String,
        /// How long we tried.
        seconds: f64,
    },
    /// The robot side speaks another protocol version.
    #[error("robot at {addr} speaks protocol version {theirs}, tasl speaks {ours}: {reason}")]
    Version {
        /// The robot's address.
        addr: String,
        /// Our version.
        ours: u16,
        /// Theirs.
        theirs: u16,
        /// The robot's words.
        reason: String,
    },
    /// The robot side refused the task's joints or channels.
    #[error("robot at {addr} refused the task: {reason}")]
    Rejected {
        /// The robot's address.
        addr: String,
        /// Why, in the robot's words.
        reason: String,
    },
    /// The robot's `WELCOME` does not fit the task.
    #[error("robot at {addr} does not fit the task: {what}")]
    Mismatch {
        /// The robot's address.
        addr: String,
        /// What differs.
        what: String,
    },
}

/// Why the link stopped the run.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LinkError {
    /// The socket failed.
    #[error("robot link: {0}")]
    Io(String),
    /// No state within the watchdog time.
    #[error("no state from the robot for {ms} ms (watchdog)")]
    Timeout {
        /// The watchdog time.
        ms: u32,
    },
    /// The robot reported a non-finite joint value.
    #[error("robot state: joint '{joint}' {what} is not finite")]
    NonFinite {
        /// Joint.
        joint: String,
        /// Position or velocity.
        what: &'static str,
    },
    /// The robot reported a position outside the joint's limits.
    #[error("robot state: joint '{joint}' at {position} is outside its limits [{lower}, {upper}]")]
    OutOfLimits {
        /// Joint.
        joint: String,
        /// Measured position.
        position: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// The robot's sequence went back by more than the reorder window: it restarted.
    #[error("robot sequence jumped back from {newest} to {seq} (the robot side restarted)")]
    SequenceReset {
        /// The sequence received.
        seq: u32,
        /// The newest seen before.
        newest: u32,
    },
    /// The robot reported a fault.
    #[error("robot reported a fault")]
    Fault,
    /// The robot ended the session.
    #[error("robot ended the session: {reason}")]
    Bye {
        /// Its reason.
        reason: String,
    },
}

impl LinkError {
    /// A stable snake_case code for the summary (document section 5).
    pub fn code(&self) -> &'static str {
        match self {
            LinkError::Io(_) => "robot_io",
            LinkError::Timeout { .. } => "robot_timeout",
            LinkError::NonFinite { .. } => "robot_state_non_finite",
            LinkError::OutOfLimits { .. } => "robot_state_out_of_limits",
            LinkError::SequenceReset { .. } => "robot_sequence_reset",
            LinkError::Fault => "robot_fault",
            LinkError::Bye { .. } => "robot_bye",
        }
    }
}

/// Counters of the link, for the summary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinkStats {
    /// States used.
    pub received: u64,
    /// States discarded as late, duplicated or reordered.
    pub late_or_duplicate: u64,
    /// Datagrams that could not be decoded, or from another session or address.
    pub malformed: u64,
    /// States never seen (gaps in the robot's sequence).
    pub missing: u64,
    /// States superseded by a newer one before they were used (real time).
    pub superseded: u64,
    /// Round-trip times (s), from the echoed timestamps.
    pub round_trips: Vec<f64>,
}

/// A sequence that is more than this far behind the newest is a restart, not a reordering.
const REORDER_WINDOW: u32 = 1000;

/// The controller side of a session with a robot.
#[derive(Debug)]
pub struct UdpRobot {
    socket: UdpSocket,
    peer: SocketAddr,
    addr: String,
    session: u32,
    seq: u32,
    peer_t: f64,
    settings: ClientSettings,
    joints: Vec<String>,
    limits: Vec<(f64, f64)>,
    warnings: Vec<String>,
    layout: StateLayout,
    welcome: Welcome,
    state: State,
    scratch: State,
    newest: u32,
    used: u32,
    last_state: Instant,
    start: Instant,
    stats: LinkStats,
    buf: Vec<u8>,
    out: Vec<u8>,
    command: Command,
    closed: bool,
}

fn io(addr: &str) -> impl Fn(std::io::Error) -> ConnectError + '_ {
    move |source| ConnectError::Io {
        addr: addr.to_string(),
        source,
    }
}

impl UdpRobot {
    /// Starts a session: sends `HELLO` with the task's joints (with their limits from the
    /// task's URDF) and channels, and checks the `WELCOME` against them. On success the robot
    /// has sent its first state, and nothing has moved.
    pub fn connect(
        addr: &str,
        joints: &[(String, (f64, f64))],
        channels: &[Channel],
        settings: ClientSettings,
    ) -> Result<UdpRobot, ConnectError> {
        let peer = addr
            .to_socket_addrs()
            .map_err(io(addr))?
            .next()
            .ok_or_else(|| ConnectError::Io {
                addr: addr.into(),
                source: std::io::Error::new(std::io::ErrorKind::NotFound, "no address"),
            })?;
        let local = if peer.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        };
        let socket = UdpSocket::bind(local).map_err(io(addr))?;
        let start = Instant::now();
        // Any non-zero id works; the clock's nanoseconds differ between runs.
        let session = (std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.subsec_nanos())
            | 1)
        .rotate_left(7);
        let hello = Hello {
            period: settings.period,
            watchdog_ms: settings.watchdog_ms,
            lockstep: settings.lockstep,
            joints: joints.iter().map(|(n, _)| n.clone()).collect(),
            channels: channels.to_vec(),
        };
        let mut robot = UdpRobot {
            socket,
            peer,
            addr: addr.into(),
            session,
            seq: 0,
            peer_t: 0.0,
            joints: hello.joints.clone(),
            limits: joints.iter().map(|(_, l)| *l).collect(),
            warnings: Vec::new(),
            layout: StateLayout {
                n_joints: joints.len(),
                channels: channels.iter().map(|c| c.ty).collect(),
            },
            welcome: Welcome {
                period: 0.0,
                watchdog_ms: 0,
                joints: Vec::new(),
                channels: Vec::new(),
            },
            state: State::default(),
            scratch: State::default(),
            newest: 0,
            used: 0,
            last_state: Instant::now(),
            start,
            stats: LinkStats::default(),
            buf: vec![0; MAX_MESSAGE],
            out: Vec::with_capacity(MAX_MESSAGE),
            command: Command::default(),
            closed: false,
            settings,
        };
        let welcome = robot.handshake(&hello)?;
        robot.check_welcome(&welcome, channels)?;
        robot.welcome = welcome;
        // The first state follows the WELCOME.
        robot.wait_state().map_err(|e| ConnectError::Mismatch {
            addr: robot.addr.clone(),
            what: format!("no first state: {e}"),
        })?;
        Ok(robot)
    }

    fn header(&mut self, kind: Kind) -> Header {
        self.seq += 1;
        Header {
            version: VERSION,
            kind,
            session: self.session,
            seq: self.seq,
            t_send: self.start.elapsed().as_secs_f64(),
            t_echo: self.peer_t,
        }
    }

    fn handshake(&mut self, hello: &Hello) -> Result<Welcome, ConnectError> {
        let deadline = Instant::now() + self.settings.connect_timeout;
        let addr = self.addr.clone();
        loop {
            let h = self.header(Kind::Hello);
            wire::encode_hello(&mut self.out, &h, hello).map_err(|e| ConnectError::Mismatch {
                addr: addr.clone(),
                what: e.to_string(),
            })?;
            // A refused send (nothing listens yet) is retried like a lost one.
            let _ = self.socket.send_to(&self.out, self.peer);
            let retry = (Instant::now() + Duration::from_millis(100)).min(deadline);
            while let Some(wait) = retry.checked_duration_since(Instant::now()) {
                if wait.is_zero() {
                    break;
                }
                self.socket
                    .set_read_timeout(Some(wait))
                    .map_err(io(&addr))?;
                let (n, from) = match self.socket.recv_from(&mut self.buf) {
                    Ok(x) => x,
                    Err(_) => break,
                };
                if from != self.peer {
                    continue;
                }
                let data = &self.buf[..n];
                let Ok(h) = wire::decode_header(data) else {
                    continue;
                };
                match h.kind {
                    Kind::Reject => {
                        let Ok(r) = wire::decode_reject(data) else {
                            continue;
                        };
                        return Err(if r.code == RejectCode::Version {
                            ConnectError::Version {
                                addr,
                                ours: VERSION,
                                theirs: r.robot_version,
                                reason: r.reason,
                            }
                        } else {
                            ConnectError::Rejected {
                                addr,
                                reason: r.reason,
                            }
                        });
                    }
                    Kind::Welcome if h.session == self.session => {
                        if h.version != VERSION {
                            return Err(ConnectError::Version {
                                addr,
                                ours: VERSION,
                                theirs: h.version,
                                reason: "the WELCOME carries another version".into(),
                            });
                        }
                        self.peer_t = h.t_send;
                        return wire::decode_welcome(data).map_err(|e| ConnectError::Mismatch {
                            addr,
                            what: format!("malformed WELCOME: {e}"),
                        });
                    }
                    _ => continue,
                }
            }
            if Instant::now() >= deadline {
                return Err(ConnectError::NoAnswer {
                    addr,
                    seconds: self.settings.connect_timeout.as_secs_f64(),
                });
            }
        }
    }

    fn check_welcome(&mut self, w: &Welcome, channels: &[Channel]) -> Result<(), ConnectError> {
        let mismatch = |what: String| ConnectError::Mismatch {
            addr: self.addr.clone(),
            what,
        };
        let theirs: Vec<&str> = w.joints.iter().map(|j| j.name.as_str()).collect();
        let ours: Vec<&str> = self.joints.iter().map(String::as_str).collect();
        let missing = super::lacking(ours.iter().copied(), &theirs);
        let extra = super::lacking(theirs.iter().copied(), &ours);
        if !missing.is_empty() || !extra.is_empty() {
            return Err(mismatch(format!(
                "the robot's joints are [{}], the task's [{}]",
                theirs.join(", "),
                self.joints.join(", ")
            )));
        }
        for c in channels {
            match w.channels.iter().find(|o| o.name == c.name) {
                None => {
                    return Err(mismatch(format!(
                        "the robot offers no channel '{}'",
                        c.name
                    )))
                }
                Some(o) if o.ty != c.ty => {
                    return Err(mismatch(format!(
                        "channel '{}' is a {} on the robot, the task expects a {}",
                        c.name, o.ty, c.ty
                    )))
                }
                Some(_) => {}
            }
        }
        if !self.settings.lockstep
            && (w.period - self.settings.period).abs() > 0.01 * self.settings.period
        {
            return Err(mismatch(format!(
                "the robot's period is {} s, the task runs at {} s",
                w.period, self.settings.period
            )));
        }
        for (k, name) in self.joints.iter().enumerate() {
            let Some(j) = w.joints.iter().find(|j| &j.name == name) else {
                continue;
            };
            let (lo, hi) = self.limits[k];
            if j.lower > lo || j.upper < hi {
                self.warnings.push(format!(
                    "joint '{name}': the robot's limits [{}, {}] are narrower than the task's [{lo}, {hi}]; using the robot's",
                    j.lower, j.upper
                ));
                self.limits[k] = (lo.max(j.lower), hi.min(j.upper));
            }
        }
        self.settings.watchdog_ms = self.settings.watchdog_ms.min(w.watchdog_ms.max(1));
        Ok(())
    }

    /// The robot's `WELCOME`.
    pub(crate) fn welcome(&self) -> &Welcome {
        &self.welcome
    }

    /// Remarks from the handshake (narrower robot limits).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The task's joint names, the order of every joint slice.
    pub fn joint_names(&self) -> &[String] {
        &self.joints
    }

    /// The newest state used.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Channel `k`'s payload in the newest state (`HELLO` order), if it is valid.
    pub fn channel(&self, k: usize) -> Option<&[f64]> {
        if self.state.valid & (1 << k) == 0 {
            return None;
        }
        let (offsets, total) = self.layout.payload_offsets();
        let end = offsets.get(k + 1).copied().unwrap_or(total);
        self.state.payload.get(offsets[k]..end)
    }

    /// Counters of the link.
    pub fn stats(&self) -> &LinkStats {
        &self.stats
    }

    /// Seconds since the session started, on the controller's monotonic clock.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Waits for a state newer than the last one used (in real time, the newest that has
    /// arrived), and checks it. Late, duplicated and reordered states are discarded and
    /// counted.
    pub fn wait_state(&mut self) -> Result<(), LinkError> {
        let watchdog = Duration::from_millis(u64::from(self.settings.watchdog_ms));
        let deadline = Instant::now() + watchdog;
        let mut got = false;
        loop {
            let wait = if got {
                // Drain what has already arrived, without waiting.
                Duration::from_micros(1)
            } else {
                match deadline.checked_duration_since(Instant::now()) {
                    Some(w) if !w.is_zero() => w,
                    _ => {
                        return Err(LinkError::Timeout {
                            ms: self.settings.watchdog_ms,
                        })
                    }
                }
            };
            if got {
                self.socket
                    .set_nonblocking(true)
                    .map_err(|e| LinkError::Io(e.to_string()))?;
            } else {
                self.socket
                    .set_nonblocking(false)
                    .map_err(|e| LinkError::Io(e.to_string()))?;
                self.socket
                    .set_read_timeout(Some(wait))
                    .map_err(|e| LinkError::Io(e.to_string()))?;
            }
            let received = self.socket.recv_from(&mut self.buf);
            let (n, from) = match received {
                Ok(x) => x,
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock
                            | std::io::ErrorKind::TimedOut
                            | std::io::ErrorKind::ConnectionRefused
                    ) =>
                {
                    if got {
                        break;
                    }
                    continue;
                }
                Err(e) => return Err(LinkError::Io(e.to_string())),
            };
            if self.accept(n, from)? {
                if got {
                    self.stats.superseded += 1;
                }
                got = true;
                std::mem::swap(&mut self.state, &mut self.scratch);
            }
        }
        self.socket
            .set_nonblocking(false)
            .map_err(|e| LinkError::Io(e.to_string()))?;
        self.used = self.newest;
        self.last_state = Instant::now();
        self.stats.received += 1;
        self.check_state()
    }

    /// Decodes one datagram into `scratch`; true when it is a new state of this session.
    fn accept(&mut self, n: usize, from: SocketAddr) -> Result<bool, LinkError> {
        let data = &self.buf[..n];
        let h = match wire::decode_header(data) {
            Ok(h) if from == self.peer && h.session == self.session && h.version == VERSION => h,
            _ => {
                self.stats.malformed += 1;
                return Ok(false);
            }
        };
        match h.kind {
            Kind::State => {}
            Kind::Bye => {
                let reason = wire::decode_bye(data)
                    .map(|b| b.reason)
                    .unwrap_or_else(|_| "no reason given".into());
                self.closed = true;
                return Err(LinkError::Bye { reason });
            }
            _ => {
                self.stats.malformed += 1;
                return Ok(false);
            }
        }
        if h.seq <= self.newest {
            if self.newest - h.seq > REORDER_WINDOW {
                return Err(LinkError::SequenceReset {
                    seq: h.seq,
                    newest: self.newest,
                });
            }
            self.stats.late_or_duplicate += 1;
            return Ok(false);
        }
        if let Err(e) = wire::decode_state(data, &self.layout, &mut self.scratch) {
            let _: WireError = e;
            self.stats.malformed += 1;
            return Ok(false);
        }
        if self.newest > 0 {
            self.stats.missing += u64::from(h.seq - self.newest - 1);
        }
        self.newest = h.seq;
        self.peer_t = h.t_send;
        if h.t_echo > 0.0 {
            let rtt = self.start.elapsed().as_secs_f64() - h.t_echo;
            if rtt.is_finite() && rtt >= 0.0 && self.stats.round_trips.len() < 10_000_000 {
                self.stats.round_trips.push(rtt);
            }
        }
        Ok(true)
    }

    fn check_state(&self) -> Result<(), LinkError> {
        if self.state.flags & FLAG_FAULT != 0 {
            return Err(LinkError::Fault);
        }
        for (k, name) in self.joints.iter().enumerate() {
            let q = self.state.q[k];
            if !q.is_finite() {
                return Err(LinkError::NonFinite {
                    joint: name.clone(),
                    what: "position",
                });
            }
            if self.state.has_velocities() && !self.state.qd[k].is_finite() {
                return Err(LinkError::NonFinite {
                    joint: name.clone(),
                    what: "velocity",
                });
            }
            let (lo, hi) = self.limits[k];
            let tol = self.settings.limit_tolerance;
            if q < lo - tol || q > hi + tol {
                return Err(LinkError::OutOfLimits {
                    joint: name.clone(),
                    position: q,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(())
    }

    /// Sends a joint velocity command answering the newest state used. Non-finite values are
    /// never sent: they become a hold.
    pub fn send_command(&mut self, qd: &[f64]) -> Result<(), LinkError> {
        let hold = qd.len() != self.joints.len() || qd.iter().any(|v| !v.is_finite());
        self.command.answers = self.used;
        self.command.hold = hold;
        self.command.qd.clear();
        if hold {
            self.command.qd.resize(self.joints.len(), 0.0);
        } else {
            self.command.qd.extend_from_slice(qd);
        }
        let h = self.header(Kind::Command);
        wire::encode_command(&mut self.out, &h, &self.command);
        match self.socket.send_to(&self.out, self.peer) {
            Ok(_) => Ok(()),
            // The robot side's port is closed: its STATEs stop, and the watchdog says so.
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => Ok(()),
            Err(e) => Err(LinkError::Io(e.to_string())),
        }
    }

    /// Ends the session: commands hold and sends `BYE` (three times, as UDP may drop one).
    pub fn close(&mut self, code: u16, reason: &str) {
        if self.closed {
            return;
        }
        self.closed = true;
        let _ = self.send_command(&[]);
        let h = self.header(Kind::Bye);
        wire::encode_bye(
            &mut self.out,
            &h,
            &wire::Bye {
                code,
                reason: reason.into(),
            },
        );
        for _ in 0..3 {
            let _ = self.socket.send_to(&self.out, self.peer);
        }
    }
}

impl Drop for UdpRobot {
    fn drop(&mut self) {
        self.close(0, "controller side ended");
    }
}
