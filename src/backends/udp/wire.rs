//! The wire format of the tasl robot protocol, version 1: `docs/robot-protocol.md` is the
//! definition, this module its encoder and decoder. Every layout here cites the table of the
//! document it implements; a change to either must change the other.
//!
//! Decoding never panics: a datagram that is too short, has the wrong magic, an unknown kind,
//! a string that is not UTF-8 or runs past the end gives a [`WireError`].

use thiserror::Error;

/// The four magic bytes that start every message.
pub const MAGIC: [u8; 4] = *b"TASL";
/// The protocol version of this implementation.
pub const VERSION: u16 = 1;
/// Length of the header (bytes).
pub(crate) const HEADER_LEN: usize = 32;
/// Largest message (bytes).
pub(crate) const MAX_MESSAGE: usize = 8192;
/// `STATE` flag bit 0: measured joint velocities are present.
pub const FLAG_QD: u32 = 1;
/// `STATE` flag bit 1: the robot is holding position.
pub const FLAG_HOLDING: u32 = 2;
/// `STATE` flag bit 2: the robot has a fault and cannot move.
pub const FLAG_FAULT: u32 = 4;
/// At most this many sensor channels (one bit each in `STATE`'s `valid`).
pub(crate) const MAX_CHANNELS: usize = 64;

/// A malformed or unexpected datagram.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WireError {
    /// Fewer bytes than the message needs.
    #[error("{what}: message too short ({got} bytes)")]
    TooShort {
        /// What was being read.
        what: &'static str,
        /// Bytes in the datagram.
        got: usize,
    },
    /// The first four bytes are not `TASL`.
    #[error("not a tasl robot protocol message (bad magic)")]
    BadMagic,
    /// A kind this version does not know.
    #[error("unknown message kind {0}")]
    UnknownKind(u16),
    /// A message of another kind than expected.
    #[error("expected a {expected} message, got {found}")]
    WrongKind {
        /// Kind expected.
        expected: Kind,
        /// Kind received.
        found: Kind,
    },
    /// A string that is not UTF-8.
    #[error("{what}: a string is not valid UTF-8")]
    BadString {
        /// What was being read.
        what: &'static str,
    },
    /// A channel type code this version does not know.
    #[error("unknown channel type {0}")]
    UnknownChannelType(u8),
    /// A reject code this version does not know.
    #[error("unknown reject code {0}")]
    UnknownRejectCode(u16),
    /// More joints or channels than a message can carry.
    #[error("{what}: {count} is more than the protocol allows ({max})")]
    TooMany {
        /// What was counted.
        what: &'static str,
        /// How many.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A message longer than its layout.
    #[error("{what}: {extra} bytes after the end of the message")]
    Trailing {
        /// What was being read.
        what: &'static str,
        /// Extra bytes.
        extra: usize,
    },
}

/// The kind of a message (the header's `kind`).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Kind {
    /// Controller → robot: start a session.
    Hello = 1,
    /// Robot → controller: session accepted.
    Welcome = 2,
    /// Either way: handshake refused.
    Reject = 3,
    /// Robot → controller: measured state.
    State = 4,
    /// Controller → robot: joint velocity command.
    Command = 5,
    /// Either way: end of session.
    Bye = 6,
}

impl Kind {
    fn from_code(code: u16) -> Result<Kind, WireError> {
        Ok(match code {
            1 => Kind::Hello,
            2 => Kind::Welcome,
            3 => Kind::Reject,
            4 => Kind::State,
            5 => Kind::Command,
            6 => Kind::Bye,
            other => return Err(WireError::UnknownKind(other)),
        })
    }
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Kind::Hello => "HELLO",
            Kind::Welcome => "WELCOME",
            Kind::Reject => "REJECT",
            Kind::State => "STATE",
            Kind::Command => "COMMAND",
            Kind::Bye => "BYE",
        })
    }
}

/// The 32-byte header of every message (document section 2).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Header {
    /// Protocol version of the sender.
    pub version: u16,
    /// Message kind.
    pub kind: Kind,
    /// Session id chosen by the controller side.
    pub session: u32,
    /// The sender's sequence number.
    pub seq: u32,
    /// The sender's monotonic clock when sending (s).
    pub t_send: f64,
    /// `t_send` of the newest message received from the peer.
    pub t_echo: f64,
}

/// The type of a sensor channel (document section 3).
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum ChannelType {
    /// One number.
    Scalar = 1,
    /// x, y, z.
    Vector = 2,
    /// fx, fy, fz, mx, my, mz.
    Wrench = 3,
    /// x, y, z, qx, qy, qz, qw.
    Frame = 4,
    /// One torque per joint.
    JointTorques = 5,
}

impl ChannelType {
    /// The type with wire code `code`.
    pub fn from_code(code: u8) -> Result<ChannelType, WireError> {
        Ok(match code {
            1 => ChannelType::Scalar,
            2 => ChannelType::Vector,
            3 => ChannelType::Wrench,
            4 => ChannelType::Frame,
            5 => ChannelType::JointTorques,
            other => return Err(WireError::UnknownChannelType(other)),
        })
    }

    /// Numbers in a `STATE` payload of this type, for a session with `n_joints` joints.
    pub(crate) fn payload_len(self, n_joints: usize) -> usize {
        match self {
            ChannelType::Scalar => 1,
            ChannelType::Vector => 3,
            ChannelType::Wrench => 6,
            ChannelType::Frame => 7,
            ChannelType::JointTorques => n_joints,
        }
    }

    /// The document's name of the type.
    pub fn name(self) -> &'static str {
        match self {
            ChannelType::Scalar => "scalar",
            ChannelType::Vector => "vector",
            ChannelType::Wrench => "wrench",
            ChannelType::Frame => "frame",
            ChannelType::JointTorques => "joint_torques",
        }
    }
}

impl std::fmt::Display for ChannelType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A named sensor channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Its name (the task's `input` name).
    pub name: String,
    /// Its type.
    pub ty: ChannelType,
}

/// `HELLO`: the controller's request (document section 3).
#[derive(Clone, Debug, PartialEq)]
pub struct Hello {
    /// The controller's period (s).
    pub period: f64,
    /// The hold timeout requested of the robot side (ms).
    pub watchdog_ms: u32,
    /// Lock-step mode (else real time).
    pub lockstep: bool,
    /// The task's joint names; the order of every joint array of the session.
    pub joints: Vec<String>,
    /// The sensor channels the task reads.
    pub channels: Vec<Channel>,
}

/// One joint as the robot side describes it in `WELCOME`.
#[derive(Clone, Debug, PartialEq)]
pub struct JointInfo {
    /// URDF joint name.
    pub name: String,
    /// Lower position limit (`-inf` if none).
    pub lower: f64,
    /// Upper position limit (`inf` if none).
    pub upper: f64,
    /// Velocity limit (`inf` if unknown).
    pub velocity: f64,
}

/// `WELCOME`: the robot side's answer (document section 3).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Welcome {
    /// The robot's own cycle (s).
    pub period: f64,
    /// The hold timeout it applies (ms).
    pub watchdog_ms: u32,
    /// Its joints.
    pub joints: Vec<JointInfo>,
    /// Every channel it offers.
    pub channels: Vec<Channel>,
}

/// Why a handshake was refused.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum RejectCode {
    /// Protocol versions differ.
    Version = 1,
    /// Joint names differ.
    Joints = 2,
    /// A channel is missing or has another type.
    Channels = 3,
    /// Another session is running.
    Busy = 4,
    /// Anything else.
    Other = 5,
}

impl RejectCode {
    fn from_code(code: u16) -> Result<RejectCode, WireError> {
        Ok(match code {
            1 => RejectCode::Version,
            2 => RejectCode::Joints,
            3 => RejectCode::Channels,
            4 => RejectCode::Busy,
            5 => RejectCode::Other,
            other => return Err(WireError::UnknownRejectCode(other)),
        })
    }
}

/// `REJECT` (document section 3).
#[derive(Clone, Debug, PartialEq)]
pub struct Reject {
    /// Why.
    pub code: RejectCode,
    /// The rejecting side's protocol version.
    pub robot_version: u16,
    /// One line naming what differs.
    pub reason: String,
}

/// `STATE` (document section 4). Decoded in place by [`decode_state`], so a cycle allocates
/// nothing once the buffers have their size.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State {
    /// Flag bits ([`FLAG_QD`], [`FLAG_HOLDING`], [`FLAG_FAULT`]).
    pub flags: u32,
    /// `seq` of the newest `COMMAND` applied.
    pub ack: u32,
    /// The robot's time of the measurement (s).
    pub t_robot: f64,
    /// Measured joint positions, `HELLO` order.
    pub q: Vec<f64>,
    /// Measured joint velocities (empty unless [`FLAG_QD`]).
    pub qd: Vec<f64>,
    /// Bit i: channel i has a fresh valid sample.
    pub valid: u64,
    /// The channels' payloads, concatenated in `HELLO` order.
    pub payload: Vec<f64>,
}

impl State {
    /// Whether measured velocities are present.
    pub(crate) fn has_velocities(&self) -> bool {
        self.flags & FLAG_QD != 0
    }
}

/// `COMMAND` (document section 4).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Command {
    /// `seq` of the `STATE` this answers.
    pub answers: u32,
    /// Hold (zero velocity) instead of the velocities.
    pub hold: bool,
    /// Joint velocities, `HELLO` order.
    pub qd: Vec<f64>,
}

/// `BYE` (document section 4).
#[derive(Clone, Debug, PartialEq)]
pub struct Bye {
    /// 0 normal end, 1 watchdog, 2 fault, 3 refused input.
    pub code: u16,
    /// Why.
    pub reason: String,
}

/// The shape of a session's `STATE`: joints and channel types, fixed by the handshake.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StateLayout {
    /// Joints in `HELLO` order.
    pub n_joints: usize,
    /// Channel types in `HELLO` order.
    pub channels: Vec<ChannelType>,
}

impl StateLayout {
    /// Offsets of each channel's payload in [`State::payload`], and the total length.
    pub(crate) fn payload_offsets(&self) -> (Vec<usize>, usize) {
        let mut offsets = Vec::with_capacity(self.channels.len());
        let mut total = 0;
        for ty in &self.channels {
            offsets.push(total);
            total += ty.payload_len(self.n_joints);
        }
        (offsets, total)
    }
}

// ---- writing -------------------------------------------------------------------------

/// Appends little-endian fields to a buffer.
struct Writer<'a>(&'a mut Vec<u8>);

impl Writer<'_> {
    fn u8(&mut self, x: u8) {
        self.0.push(x);
    }
    fn u16(&mut self, x: u16) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u32(&mut self, x: u32) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f64(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn f64s(&mut self, xs: &[f64]) {
        for &x in xs {
            self.f64(x);
        }
    }
    fn string(&mut self, s: &str) {
        // Longer strings are cut at a character boundary: a name this long is a user error
        // reported elsewhere, a reason this long is still readable.
        let mut end = s.len().min(u16::MAX as usize);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        self.u16(end as u16);
        self.0.extend_from_slice(&s.as_bytes()[..end]);
    }
    fn header(&mut self, h: &Header) {
        self.0.extend_from_slice(&MAGIC);
        self.u16(h.version);
        self.u16(h.kind as u16);
        self.u32(h.session);
        self.u32(h.seq);
        self.f64(h.t_send);
        self.f64(h.t_echo);
    }
    fn channels(&mut self, channels: &[Channel]) {
        self.u16(channels.len() as u16);
        for c in channels {
            self.string(&c.name);
            self.u8(c.ty as u8);
        }
    }
}

fn check_count(what: &'static str, count: usize, max: usize) -> Result<(), WireError> {
    if count > max {
        return Err(WireError::TooMany { what, count, max });
    }
    Ok(())
}

/// Encodes a `HELLO` into `out` (cleared first).
pub fn encode_hello(out: &mut Vec<u8>, h: &Header, m: &Hello) -> Result<(), WireError> {
    check_count("joints", m.joints.len(), u16::MAX as usize)?;
    check_count("channels", m.channels.len(), MAX_CHANNELS)?;
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::Hello,
        ..*h
    });
    w.f64(m.period);
    w.u32(m.watchdog_ms);
    w.u8(u8::from(m.lockstep));
    w.u16(m.joints.len() as u16);
    for j in &m.joints {
        w.string(j);
    }
    w.channels(&m.channels);
    Ok(())
}

/// Encodes a `WELCOME` into `out` (cleared first).
pub(crate) fn encode_welcome(out: &mut Vec<u8>, h: &Header, m: &Welcome) -> Result<(), WireError> {
    check_count("joints", m.joints.len(), u16::MAX as usize)?;
    check_count("channels", m.channels.len(), MAX_CHANNELS)?;
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::Welcome,
        ..*h
    });
    w.f64(m.period);
    w.u32(m.watchdog_ms);
    w.u16(m.joints.len() as u16);
    for j in &m.joints {
        w.string(&j.name);
        w.f64(j.lower);
        w.f64(j.upper);
        w.f64(j.velocity);
    }
    w.channels(&m.channels);
    Ok(())
}

/// Encodes a `REJECT` into `out` (cleared first).
pub fn encode_reject(out: &mut Vec<u8>, h: &Header, m: &Reject) {
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::Reject,
        ..*h
    });
    w.u16(m.code as u16);
    w.u16(m.robot_version);
    w.string(&m.reason);
}

/// Encodes a `STATE` into `out` (cleared first). `m.qd` is written when [`FLAG_QD`] is set.
pub(crate) fn encode_state(out: &mut Vec<u8>, h: &Header, m: &State) {
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::State,
        ..*h
    });
    w.u32(m.flags);
    w.u32(m.ack);
    w.f64(m.t_robot);
    w.f64s(&m.q);
    if m.has_velocities() {
        w.f64s(&m.qd);
    }
    w.u64(m.valid);
    w.f64s(&m.payload);
}

/// Encodes a `COMMAND` into `out` (cleared first).
pub(crate) fn encode_command(out: &mut Vec<u8>, h: &Header, m: &Command) {
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::Command,
        ..*h
    });
    w.u32(m.answers);
    w.u8(u8::from(m.hold));
    w.f64s(&m.qd);
}

/// Encodes a `BYE` into `out` (cleared first).
pub(crate) fn encode_bye(out: &mut Vec<u8>, h: &Header, m: &Bye) {
    out.clear();
    let mut w = Writer(out);
    w.header(&Header {
        kind: Kind::Bye,
        ..*h
    });
    w.u16(m.code);
    w.string(&m.reason);
}

// ---- reading -------------------------------------------------------------------------

/// Reads little-endian fields from a datagram.
struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> Reader<'a> {
    fn bytes(&mut self, n: usize) -> Result<&'a [u8], WireError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or(WireError::TooShort {
            what: self.what,
            got: self.data.len(),
        })?;
        let b = &self.data[self.pos..end];
        self.pos = end;
        Ok(b)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], WireError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.bytes(N)?);
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, WireError> {
        Ok(self.array::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16, WireError> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    fn u32(&mut self) -> Result<u32, WireError> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64, WireError> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn f64(&mut self) -> Result<f64, WireError> {
        Ok(f64::from_le_bytes(self.array()?))
    }
    fn f64s_into(&mut self, n: usize, out: &mut Vec<f64>) -> Result<(), WireError> {
        let bytes = self.bytes(n.checked_mul(8).ok_or(WireError::TooShort {
            what: self.what,
            got: self.data.len(),
        })?)?;
        out.clear();
        out.extend(
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))),
        );
        Ok(())
    }
    fn string(&mut self) -> Result<String, WireError> {
        let n = self.u16()? as usize;
        let b = self.bytes(n)?;
        std::str::from_utf8(b)
            .map(str::to_owned)
            .map_err(|_| WireError::BadString { what: self.what })
    }
    fn channels(&mut self) -> Result<Vec<Channel>, WireError> {
        let n = self.u16()? as usize;
        check_count("channels", n, MAX_CHANNELS)?;
        (0..n)
            .map(|_| {
                Ok(Channel {
                    name: self.string()?,
                    ty: ChannelType::from_code(self.u8()?)?,
                })
            })
            .collect()
    }
    fn finish(&self) -> Result<(), WireError> {
        match self.data.len() - self.pos {
            0 => Ok(()),
            extra => Err(WireError::Trailing {
                what: self.what,
                extra,
            }),
        }
    }
}

/// Decodes the header of a datagram. The version is returned as it is, not checked: the
/// caller answers another version as section 7 says.
pub fn decode_header(data: &[u8]) -> Result<Header, WireError> {
    let mut r = Reader {
        data,
        pos: 0,
        what: "header",
    };
    if r.array::<4>()? != MAGIC {
        return Err(WireError::BadMagic);
    }
    let version = r.u16()?;
    let kind = Kind::from_code(r.u16()?)?;
    Ok(Header {
        version,
        kind,
        session: r.u32()?,
        seq: r.u32()?,
        t_send: r.f64()?,
        t_echo: r.f64()?,
    })
}

fn body<'a>(data: &'a [u8], expected: Kind, what: &'static str) -> Result<Reader<'a>, WireError> {
    let h = decode_header(data)?;
    if h.kind != expected {
        return Err(WireError::WrongKind {
            expected,
            found: h.kind,
        });
    }
    Ok(Reader {
        data,
        pos: HEADER_LEN,
        what,
    })
}

/// Decodes a `HELLO`.
pub(crate) fn decode_hello(data: &[u8]) -> Result<Hello, WireError> {
    let mut r = body(data, Kind::Hello, "HELLO")?;
    let period = r.f64()?;
    let watchdog_ms = r.u32()?;
    let lockstep = r.u8()? == 1;
    let n = r.u16()? as usize;
    let joints = (0..n).map(|_| r.string()).collect::<Result<_, _>>()?;
    let channels = r.channels()?;
    r.finish()?;
    Ok(Hello {
        period,
        watchdog_ms,
        lockstep,
        joints,
        channels,
    })
}

/// Decodes a `WELCOME`.
pub(crate) fn decode_welcome(data: &[u8]) -> Result<Welcome, WireError> {
    let mut r = body(data, Kind::Welcome, "WELCOME")?;
    let period = r.f64()?;
    let watchdog_ms = r.u32()?;
    let n = r.u16()? as usize;
    let joints = (0..n)
        .map(|_| {
            Ok(JointInfo {
                name: r.string()?,
                lower: r.f64()?,
                upper: r.f64()?,
                velocity: r.f64()?,
            })
        })
        .collect::<Result<_, WireError>>()?;
    let channels = r.channels()?;
    r.finish()?;
    Ok(Welcome {
        period,
        watchdog_ms,
        joints,
        channels,
    })
}

/// Decodes a `REJECT`.
pub fn decode_reject(data: &[u8]) -> Result<Reject, WireError> {
    let mut r = body(data, Kind::Reject, "REJECT")?;
    let code = RejectCode::from_code(r.u16()?)?;
    let robot_version = r.u16()?;
    let reason = r.string()?;
    Ok(Reject {
        code,
        robot_version,
        reason,
    })
}

/// Decodes a `STATE` of a session with `layout` into `out`, reusing its buffers.
pub(crate) fn decode_state(
    data: &[u8],
    layout: &StateLayout,
    out: &mut State,
) -> Result<(), WireError> {
    let mut r = body(data, Kind::State, "STATE")?;
    out.flags = r.u32()?;
    out.ack = r.u32()?;
    out.t_robot = r.f64()?;
    r.f64s_into(layout.n_joints, &mut out.q)?;
    if out.has_velocities() {
        r.f64s_into(layout.n_joints, &mut out.qd)?;
    } else {
        out.qd.clear();
    }
    out.valid = r.u64()?;
    let (_, total) = layout.payload_offsets();
    r.f64s_into(total, &mut out.payload)?;
    r.finish()
}

/// Decodes a `COMMAND` of a session with `n_joints` joints into `out`, reusing its buffer.
pub(crate) fn decode_command(
    data: &[u8],
    n_joints: usize,
    out: &mut Command,
) -> Result<(), WireError> {
    let mut r = body(data, Kind::Command, "COMMAND")?;
    out.answers = r.u32()?;
    out.hold = r.u8()? == 1;
    r.f64s_into(n_joints, &mut out.qd)?;
    r.finish()
}

/// Decodes a `BYE`.
pub(crate) fn decode_bye(data: &[u8]) -> Result<Bye, WireError> {
    let mut r = body(data, Kind::Bye, "BYE")?;
    Ok(Bye {
        code: r.u16()?,
        reason: r.string()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(kind: Kind) -> Header {
        Header {
            version: VERSION,
            kind,
            session: 0xDEAD_BEEF,
            seq: 7,
            t_send: 1.25,
            t_echo: 0.5,
        }
    }

    #[test]
    fn header_layout_is_the_documents() {
        let mut buf = Vec::new();
        encode_bye(
            &mut buf,
            &header(Kind::Bye),
            &Bye {
                code: 0,
                reason: String::new(),
            },
        );
        // Section 2's table, byte by byte.
        assert_eq!(&buf[0..4], b"TASL");
        assert_eq!(&buf[4..6], &1u16.to_le_bytes());
        assert_eq!(&buf[6..8], &6u16.to_le_bytes());
        assert_eq!(&buf[8..12], &0xDEAD_BEEFu32.to_le_bytes());
        assert_eq!(&buf[12..16], &7u32.to_le_bytes());
        assert_eq!(&buf[16..24], &1.25f64.to_le_bytes());
        assert_eq!(&buf[24..32], &0.5f64.to_le_bytes());
        assert_eq!(buf.len(), HEADER_LEN + 2 + 2);
        assert_eq!(decode_header(&buf).unwrap(), header(Kind::Bye));
    }

    #[test]
    fn every_message_round_trips() {
        let mut buf = Vec::new();
        let hello = Hello {
            period: 0.001,
            watchdog_ms: 50,
            lockstep: true,
            joints: vec!["a".into(), "ellbow_ü".into()],
            channels: vec![Channel {
                name: "ft".into(),
                ty: ChannelType::Wrench,
            }],
        };
        encode_hello(&mut buf, &header(Kind::Hello), &hello).unwrap();
        assert_eq!(decode_hello(&buf).unwrap(), hello);

        let welcome = Welcome {
            period: 0.002,
            watchdog_ms: 20,
            joints: vec![JointInfo {
                name: "a".into(),
                lower: -1.0,
                upper: f64::INFINITY,
                velocity: 2.0,
            }],
            channels: vec![Channel {
                name: "tau".into(),
                ty: ChannelType::JointTorques,
            }],
        };
        encode_welcome(&mut buf, &header(Kind::Welcome), &welcome).unwrap();
        assert_eq!(decode_welcome(&buf).unwrap(), welcome);

        let reject = Reject {
            code: RejectCode::Channels,
            robot_version: 1,
            reason: "channel 'ft' is a wrench here".into(),
        };
        encode_reject(&mut buf, &header(Kind::Reject), &reject);
        assert_eq!(decode_reject(&buf).unwrap(), reject);

        let layout = StateLayout {
            n_joints: 2,
            channels: vec![ChannelType::Scalar, ChannelType::JointTorques],
        };
        let state = State {
            flags: FLAG_QD | FLAG_HOLDING,
            ack: 3,
            t_robot: 10.5,
            q: vec![0.1, -0.2],
            qd: vec![0.0, 1.0],
            valid: 0b01,
            payload: vec![0.3, f64::NAN, f64::NAN],
        };
        encode_state(&mut buf, &header(Kind::State), &state);
        assert_eq!(buf.len(), HEADER_LEN + 16 + 16 + 16 + 8 + 24);
        let mut back = State::default();
        decode_state(&buf, &layout, &mut back).unwrap();
        assert_eq!(back.q, state.q);
        assert_eq!(back.qd, state.qd);
        assert_eq!((back.flags, back.ack, back.valid), (3, 3, 1));
        assert_eq!(back.payload[0], 0.3);
        assert!(back.payload[1].is_nan() && back.payload[2].is_nan());

        let command = Command {
            answers: 9,
            hold: false,
            qd: vec![0.5, -0.5],
        };
        encode_command(&mut buf, &header(Kind::Command), &command);
        let mut back = Command::default();
        decode_command(&buf, 2, &mut back).unwrap();
        assert_eq!(back, command);
    }

    #[test]
    fn malformed_datagrams_are_errors_not_panics() {
        let mut buf = Vec::new();
        let command = Command {
            answers: 9,
            hold: false,
            qd: vec![0.5, -0.5],
        };
        encode_command(&mut buf, &header(Kind::Command), &command);
        let mut out = Command::default();
        // Every truncation, and one byte too many.
        for n in 0..buf.len() {
            assert!(
                decode_command(&buf[..n], 2, &mut out).is_err(),
                "length {n}"
            );
        }
        let mut long = buf.clone();
        long.push(0);
        assert!(matches!(
            decode_command(&long, 2, &mut out),
            Err(WireError::Trailing { extra: 1, .. })
        ));
        // Wrong joint count for the session.
        assert!(decode_command(&buf, 3, &mut out).is_err());
        // Bad magic, unknown kind, wrong kind.
        let mut bad = buf.clone();
        bad[0] = b'X';
        assert_eq!(decode_header(&bad), Err(WireError::BadMagic));
        let mut bad = buf.clone();
        bad[6] = 99;
        assert_eq!(decode_header(&bad), Err(WireError::UnknownKind(99)));
        assert!(matches!(
            decode_hello(&buf),
            Err(WireError::WrongKind {
                expected: Kind::Hello,
                found: Kind::Command
            })
        ));
        // A string that is not UTF-8, and one whose length runs past the end.
        let mut bye = Vec::new();
        encode_bye(
            &mut bye,
            &header(Kind::Bye),
            &Bye {
                code: 0,
                reason: "ab".into(),
            },
        );
        let mut bad = bye.clone();
        bad[HEADER_LEN + 4] = 0xFF;
        assert!(matches!(decode_bye(&bad), Err(WireError::BadString { .. })));
        let mut bad = bye.clone();
        bad[HEADER_LEN + 2] = 200;
        assert!(matches!(decode_bye(&bad), Err(WireError::TooShort { .. })));
        // Random bytes never panic.
        let mut rng = crate::support::random::SplitMix64::new(1);
        let layout = StateLayout {
            n_joints: 7,
            channels: vec![ChannelType::Wrench],
        };
        let mut state = State::default();
        for _ in 0..20_000 {
            let x = rng.next_u64();
            let len = (x % 200) as usize;
            let mut data: Vec<u8> = (0..len).map(|i| (x >> (i % 56)) as u8).collect();
            if len >= 8 && x.is_multiple_of(3) {
                data[..4].copy_from_slice(&MAGIC);
                data[6] = (x % 7) as u8;
                data[7] = 0;
            }
            let _ = decode_header(&data);
            let _ = decode_hello(&data);
            let _ = decode_welcome(&data);
            let _ = decode_reject(&data);
            let _ = decode_state(&data, &layout, &mut state);
            let _ = decode_command(&data, 7, &mut out);
            let _ = decode_bye(&data);
        }
    }
}
