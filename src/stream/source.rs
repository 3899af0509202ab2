//! The stream as an [`InputSource`]: chunks from a feed, the buffer's reference into the
//! task's input channels, and the stream watchdog.

use super::chunk::{Arrival, ArrivalCounts, BufferError, Chunk, ChunkBuffer, Lookup, Sample};
use super::wire::{self, Message, WireError};
use crate::expr::{InputId, InputInfo, Type, Value};
use crate::runtime::{InputSink, InputSource, StopReason};
use std::path::Path;
use std::sync::mpsc;
use thiserror::Error;

/// A field of the stream's samples, fed into one input channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// The reference pose X^r, into a `frame` input.
    Pose,
    /// The reference wrench F^r, into a `wrench` input.
    Wrench,
    /// The gripper width target, into a `scalar` input.
    GripWidth,
    /// The gripper force target, into a `scalar` input.
    GripForce,
}

impl Field {
    /// Every field.
    pub const ALL: [Field; 4] = [
        Field::Pose,
        Field::Wrench,
        Field::GripWidth,
        Field::GripForce,
    ];

    /// Its name in the protocol.
    pub fn name(self) -> &'static str {
        match self {
            Field::Pose => "pose",
            Field::Wrench => "wrench",
            Field::GripWidth => "grip_width",
            Field::GripForce => "grip_force",
        }
    }

    /// The field called `name`.
    pub fn from_name(name: &str) -> Option<Field> {
        Field::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The input type it feeds.
    pub(crate) fn input_type(self) -> Type {
        match self {
            Field::Pose => Type::Frame,
            Field::Wrench => Type::Wrench,
            Field::GripWidth | Field::GripForce => Type::Scalar,
        }
    }

    /// Its value in `s`, as an input value.
    pub fn value(self, s: &Sample) -> Option<Value> {
        match self {
            Field::Pose => s.pose.map(|p| Value::Frame {
                rotation: *p.rotation.to_rotation_matrix().matrix(),
                origin: p.position,
            }),
            Field::Wrench => s.wrench.map(|w| Value::Wrench {
                force: w.force,
                torque: w.torque,
            }),
            Field::GripWidth => s.grip_width.map(Value::Scalar),
            Field::GripForce => s.grip_force.map(Value::Scalar),
        }
    }
}

/// What a feed delivers.
#[derive(Debug, Clone, PartialEq)]
pub enum FeedEvent {
    /// A chunk.
    Chunk {
        /// The sender's sequence number.
        seq: Option<u64>,
        /// The chunk.
        chunk: Chunk,
    },
    /// A message that was refused.
    Refused {
        /// Its sequence number, if readable.
        seq: Option<u64>,
        /// Why.
        message: String,
    },
    /// The sender ended the stream.
    End,
}

/// A reply to the sender (a socket feed forwards them; other feeds ignore them).
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// The run has started; the stream's time is the run's time.
    Hello {
        /// Time of the first tick (s).
        time: f64,
    },
    /// A chunk was taken or dropped.
    Ack {
        /// Its sequence number.
        seq: Option<u64>,
        /// Time of the tick that took it.
        time: f64,
        /// What happened to it.
        arrival: Arrival,
    },
    /// A message was refused.
    Error {
        /// Its sequence number.
        seq: Option<u64>,
        /// Time of the tick.
        time: f64,
        /// Why.
        message: String,
    },
    /// The run stopped.
    Stop {
        /// Time of the tick.
        time: f64,
        /// The stop reason as `summary.json` writes it.
        reason: String,
    },
}

/// Where chunks come from: polled once per tick, never blocking.
pub trait ChunkFeed {
    /// Appends to `out` what arrived by time `t`.
    fn poll(&mut self, t: f64, out: &mut Vec<FeedEvent>);
    /// Sends a reply to the sender, if there is a way back.
    fn reply(&mut self, _reply: &Reply, _source: &StreamSettings) {}
}

/// Settings of a [`StreamSource`].
#[derive(Debug, Clone, PartialEq)]
pub struct StreamSettings {
    /// Watchdog: the run stops when no chunk arrived for this long (s), counted from the
    /// first tick.
    pub timeout: f64,
    /// Blend time of a late chunk (s), see [`ChunkBuffer`].
    pub blend: f64,
    /// The fields fed, for the `hello` message.
    pub fields: Vec<&'static str>,
}

/// Default stream watchdog timeout (s): a few periods of a policy at 5–10 Hz.
pub const DEFAULT_TIMEOUT: f64 = 0.5;

impl Default for StreamSettings {
    fn default() -> Self {
        StreamSettings {
            timeout: DEFAULT_TIMEOUT,
            blend: super::chunk::DEFAULT_BLEND,
            fields: Vec::new(),
        }
    }
}

/// Errors setting up a stream.
#[derive(Debug, Error)]
pub enum StreamError {
    /// A field mapped to an input of the wrong type.
    #[error("stream field `{field}` needs a {expected:?} input, but `{input}` is {found:?}")]
    WrongType {
        /// The field.
        field: &'static str,
        /// The input.
        input: String,
        /// The type the field needs.
        expected: Type,
        /// The input's type.
        found: Type,
    },
    /// Nothing mapped.
    #[error("the stream feeds no input")]
    NoFields,
    /// A field mapped twice.
    #[error("stream field `{0}` is mapped twice")]
    Duplicate(&'static str),
    /// The timeout is not positive and finite.
    #[error("the stream timeout must be positive and finite, got {0}")]
    BadTimeout(f64),
    /// Bad blend time.
    #[error(transparent)]
    Buffer(#[from] BufferError),
    /// A chunk file cannot be read or has a bad line.
    #[error("{file}: {message}")]
    File {
        /// The file.
        file: String,
        /// What is wrong (with the line number).
        message: String,
    },
    /// A field mapped to an input the task lacks.
    #[error("--stream-map {field}={input}: the task has no input `{input}` (inputs: {known})")]
    UnknownInput {
        /// The field.
        field: String,
        /// The input asked for.
        input: String,
        /// The task's inputs.
        known: String,
    },
    /// No field given and none of the default inputs in the task.
    #[error("the task has none of the default stream inputs (x_ref, f_ref, grip_width, grip_force); map fields with --stream-map FIELD=INPUT (inputs: {known})")]
    NoDefaultInputs {
        /// The task's inputs.
        known: String,
    },
    /// A joint trajectory file (`--follow`) is malformed or does not fit the task.
    #[error("--follow: {0}")]
    Follow(#[from] super::joints::JointTrajectoryError),
    /// An input fed by both the stream and `--inputs`.
    #[error("input `{0}` is fed both by the stream and by --inputs")]
    FedTwice(String),
    /// The socket could not be opened or no client came.
    #[error("stream socket {addr}: {message}")]
    Socket {
        /// The address.
        addr: String,
        /// What happened.
        message: String,
    },
}

/// Counters of a stream, for the run's report.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StreamCounts {
    /// Chunks by what the buffer did with them.
    pub arrivals: ArrivalCounts,
    /// Messages refused (malformed, or carrying none of the mapped fields).
    pub refused: u64,
}

/// The stream as an input source: see the [module docs](super).
pub struct StreamSource {
    feed: Box<dyn ChunkFeed>,
    map: Vec<(Field, InputId)>,
    buffer: ChunkBuffer,
    settings: StreamSettings,
    events: Vec<FeedEvent>,
    started: Option<f64>,
    last_arrival: Option<f64>,
    refused: u64,
    reference: Option<Sample>,
    stop: Option<StopReason>,
}

impl StreamSource {
    /// A source feeding `map`'s inputs of the task (whose channels are `inputs`,
    /// [`crate::expr::ExprGraph::inputs`]) from `feed`.
    pub fn new(
        feed: Box<dyn ChunkFeed>,
        map: &[(Field, InputId)],
        inputs: &[InputInfo],
        mut settings: StreamSettings,
    ) -> Result<StreamSource, StreamError> {
        if map.is_empty() {
            return Err(StreamError::NoFields);
        }
        if !(settings.timeout.is_finite() && settings.timeout > 0.0) {
            return Err(StreamError::BadTimeout(settings.timeout));
        }
        for (i, (field, input)) in map.iter().enumerate() {
            if map[..i].iter().any(|(f, _)| f == field) {
                return Err(StreamError::Duplicate(field.name()));
            }
            let info = &inputs[input.index()];
            let found = info.default.ty();
            if found != field.input_type() {
                return Err(StreamError::WrongType {
                    field: field.name(),
                    input: info.name.clone(),
                    expected: field.input_type(),
                    found,
                });
            }
        }
        settings.fields = map.iter().map(|(f, _)| f.name()).collect();
        Ok(StreamSource {
            feed,
            map: map.to_vec(),
            buffer: ChunkBuffer::new(settings.blend)?,
            settings,
            events: Vec::new(),
            started: None,
            last_arrival: None,
            refused: 0,
            reference: None,
            stop: None,
        })
    }

    /// Counters so far.
    pub fn counts(&self) -> StreamCounts {
        StreamCounts {
            arrivals: self.buffer.counts(),
            refused: self.refused,
        }
    }

    /// The reference given at the last poll.
    pub fn reference(&self) -> Option<&Sample> {
        self.reference.as_ref()
    }

    /// The buffer.
    pub fn buffer(&self) -> &ChunkBuffer {
        &self.buffer
    }

    /// Tells the sender the run stopped (call once after the run).
    pub fn finish(&mut self, time: f64, reason: &StopReason) {
        let reply = Reply::Stop {
            time,
            reason: reason.to_string(),
        };
        self.feed.reply(&reply, &self.settings);
    }

    fn take(&mut self, t: f64, seq: Option<u64>, chunk: &Chunk) {
        let fields = chunk.fields();
        // A chunk may leave out mapped fields (their inputs keep their last value), but one
        // with none of them cannot be meant for this run.
        if !self.map.iter().any(|(f, _)| fields.contains(&f.name())) {
            self.refused += 1;
            let message = format!(
                "chunk{}: carries none of the fields the run maps to inputs ([{}]); it has [{}]",
                seq.map(|s| format!(" {s}")).unwrap_or_default(),
                self.settings.fields.join(", "),
                fields.join(", ")
            );
            self.feed.reply(
                &Reply::Error {
                    seq,
                    time: t,
                    message,
                },
                &self.settings,
            );
            return;
        }
        self.last_arrival = Some(t);
        let arrival = self.buffer.push(t, chunk);
        self.feed.reply(
            &Reply::Ack {
                seq,
                time: t,
                arrival,
            },
            &self.settings,
        );
    }
}

impl InputSource for StreamSource {
    fn poll(&mut self, t: f64, inputs: &mut dyn InputSink) {
        if self.stop.is_some() {
            return;
        }
        if self.started.is_none() {
            self.started = Some(t);
            self.feed.reply(&Reply::Hello { time: t }, &self.settings);
        }
        let mut events = std::mem::take(&mut self.events);
        self.feed.poll(t, &mut events);
        for e in events.drain(..) {
            match e {
                FeedEvent::Chunk { seq, chunk } => self.take(t, seq, &chunk),
                FeedEvent::Refused { seq, message } => {
                    self.refused += 1;
                    self.feed.reply(
                        &Reply::Error {
                            seq,
                            time: t,
                            message,
                        },
                        &self.settings,
                    );
                }
                FeedEvent::End => {
                    self.stop = Some(StopReason::StreamEnd);
                }
            }
        }
        self.events = events;
        if self.stop.is_some() {
            return;
        }
        let since = self.last_arrival.or(self.started).unwrap_or(t);
        if t - since > self.settings.timeout {
            self.stop = Some(StopReason::Watchdog {
                code: "stream_timeout".into(),
                message: format!(
                    "no chunk for {:.3} s (since t = {since:.3} s), more than the {} s stream timeout",
                    t - since,
                    self.settings.timeout
                ),
            });
            return;
        }
        match self.buffer.lookup(t) {
            Lookup::Empty => {}
            Lookup::Exhausted { end } => {
                self.stop = Some(StopReason::Watchdog {
                    code: "stream_exhausted".into(),
                    message: format!(
                        "the stream's reference ran out: its last sample is at t = {end:.3} s, the run is at {t:.3} s"
                    ),
                });
            }
            Lookup::Value(s) => {
                for (field, input) in &self.map {
                    if let Some(v) = field.value(&s) {
                        inputs.set_input(*input, t, v);
                    }
                }
                self.reference = Some(s);
            }
        }
    }

    fn stop(&self) -> Option<StopReason> {
        self.stop.clone()
    }
}

/// Chunks read from a file of stream messages (one per line, as over the socket), each
/// delivered at its `at` time, or its first sample's time without one; an `end` without `at`
/// is delivered with the message before it. Blank lines and lines starting with `#` are
/// skipped.
#[derive(Debug, Clone)]
pub struct FileFeed {
    /// (delivery time, event), in delivery order.
    events: Vec<(f64, FeedEvent)>,
    next: usize,
}

impl FileFeed {
    /// Reads `path`; a malformed line is an error naming it.
    pub fn from_file(path: &Path) -> Result<FileFeed, StreamError> {
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Json, path)
                .map_err(|e| StreamError::File {
                    file: file.clone(),
                    message: format!("cannot read: {e}"),
                })?;
        FileFeed::from_text(&text).map_err(|message| StreamError::File { file, message })
    }

    /// Parses the text of a chunk file.
    pub fn from_text(text: &str) -> Result<FileFeed, String> {
        let mut events = Vec::new();
        let mut previous = f64::NEG_INFINITY;
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let m =
                wire::parse_line(line).map_err(|e: WireError| format!("line {}: {e}", i + 1))?;
            let (at, event) = match m {
                Message::Chunk { seq, at, chunk } => {
                    (at.unwrap_or(chunk.start()), FeedEvent::Chunk { seq, chunk })
                }
                Message::End { at } => (at.unwrap_or(previous), FeedEvent::End),
            };
            if at < previous {
                return Err(format!(
                    "line {}: delivered at {at} s, before the previous message ({previous} s); the file must be in delivery order",
                    i + 1
                ));
            }
            previous = at;
            events.push((at, event));
        }
        if events.is_empty() {
            return Err("no messages".into());
        }
        Ok(FileFeed { events, next: 0 })
    }
}

impl ChunkFeed for FileFeed {
    fn poll(&mut self, t: f64, out: &mut Vec<FeedEvent>) {
        let slack = 1e-9 * t.abs().max(1.0);
        while let Some((at, e)) = self.events.get(self.next) {
            if *at > t + slack {
                break;
            }
            out.push(e.clone());
            self.next += 1;
        }
    }
}

/// The library API's feed: chunks sent from another thread through a [`ChunkSender`] arrive
/// at the next tick.
pub struct ChannelFeed {
    rx: mpsc::Receiver<FeedEvent>,
}

/// The sending end of a [`ChannelFeed`].
#[derive(Debug, Clone)]
pub struct ChunkSender {
    tx: mpsc::Sender<FeedEvent>,
}

impl ChunkSender {
    /// Sends a chunk; false if the run has ended.
    pub fn send(&self, seq: Option<u64>, chunk: Chunk) -> bool {
        self.tx.send(FeedEvent::Chunk { seq, chunk }).is_ok()
    }

    /// Ends the stream (the run stops normally at the next tick).
    pub fn end(&self) -> bool {
        self.tx.send(FeedEvent::End).is_ok()
    }
}

/// A feed and its sender.
pub fn channel() -> (ChunkSender, ChannelFeed) {
    let (tx, rx) = mpsc::channel();
    (ChunkSender { tx }, ChannelFeed { rx })
}

impl ChunkFeed for ChannelFeed {
    fn poll(&mut self, _t: f64, out: &mut Vec<FeedEvent>) {
        out.extend(self.rx.try_iter());
    }
}
