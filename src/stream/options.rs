//! A run's reference stream as options (`tasl run --stream`, `--stream-file`, `--follow`):
//! which fields feed which inputs, opening the feed, and the record written when the run ends.

use super::joints::JointTrajectory;
use super::source::{ChunkFeed, Field, FileFeed, StreamError, StreamSettings, StreamSource};
use super::tcp::StreamListener;
use crate::expr::{InputId, InputInfo};
use crate::runtime::StopReason;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The input each field feeds when no map is given (if the task has it).
pub(crate) const DEFAULT_INPUTS: [(Field, &str); 4] = [
    (Field::Pose, "x_ref"),
    (Field::Wrench, "f_ref"),
    (Field::GripWidth, "grip_width"),
    (Field::GripForce, "grip_force"),
];

/// Where a run's stream comes from, and how it is judged.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamOptions {
    /// Where the chunks come from.
    pub from: StreamFrom,
    /// Which input each field feeds, by name (`pose`, `wrench`, `grip_width`, `grip_force`);
    /// empty: [`DEFAULT_INPUTS`], those the task has.
    pub map: Vec<(Field, String)>,
    /// The stream watchdog: stop (zero velocity) when no chunk came for this long (s).
    pub timeout: f64,
    /// Time over which a late chunk is joined from the current reference (s).
    pub blend: f64,
    /// With a socket: how long to wait for the client to connect (s).
    pub wait: f64,
}

/// The feed of a stream.
#[derive(Debug, Clone, PartialEq)]
pub enum StreamFrom {
    /// A policy client on this local TCP address (`HOST:PORT`, port 0 for any free port);
    /// the run waits for it, then runs in real time.
    Socket(String),
    /// A file of stream messages (one JSON message per line).
    File(PathBuf),
}

impl StreamOptions {
    /// A stream from `from` with the default map, watchdog, blend and wait.
    pub fn new(from: StreamFrom) -> StreamOptions {
        StreamOptions {
            from,
            map: Vec::new(),
            timeout: super::source::DEFAULT_TIMEOUT,
            blend: super::chunk::DEFAULT_BLEND,
            wait: 30.0,
        }
    }

    /// Whether the stream comes over the socket (the run then paces in real time).
    pub fn live(&self) -> bool {
        matches!(self.from, StreamFrom::Socket(_))
    }
}

/// A field, the input it feeds and that input's name.
pub(crate) type FieldMap = Vec<(Field, InputId, String)>;

/// The fields and the inputs they feed, checked against the task's `inputs`.
pub(crate) fn resolve_map(
    options: &StreamOptions,
    inputs: &[InputInfo],
) -> Result<FieldMap, StreamError> {
    let find = |name: &str| inputs.iter().position(|i| i.name == name);
    let known = || {
        inputs
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut map = Vec::new();
    if options.map.is_empty() {
        for (field, name) in DEFAULT_INPUTS {
            if let Some(i) = find(name) {
                map.push((field, InputId(i as u32), name.to_string()));
            }
        }
        if map.is_empty() {
            return Err(StreamError::NoDefaultInputs { known: known() });
        }
        return Ok(map);
    }
    for (field, name) in &options.map {
        let i = find(name).ok_or_else(|| StreamError::UnknownInput {
            field: field.name().to_string(),
            input: name.clone(),
            known: known(),
        })?;
        map.push((*field, InputId(i as u32), name.clone()));
    }
    Ok(map)
}

/// Opens the stream: reads the file, or binds the socket, tells `listening` its address and
/// waits for the client.
pub fn open(
    options: &StreamOptions,
    map: &FieldMap,
    inputs: &[InputInfo],
    listening: &mut dyn FnMut(std::net::SocketAddr),
) -> Result<StreamSource, StreamError> {
    let feed: Box<dyn ChunkFeed> = match &options.from {
        StreamFrom::File(file) => Box::new(FileFeed::from_file(file)?),
        StreamFrom::Socket(addr) => {
            let addr = addr.strip_prefix("tcp://").unwrap_or(addr);
            let listener = StreamListener::bind(addr)?;
            listening(listener.local_addr()?);
            Box::new(listener.accept(Duration::from_secs_f64(options.wait))?)
        }
    };
    let settings = StreamSettings {
        timeout: options.timeout,
        blend: options.blend,
        ..StreamSettings::default()
    };
    let pairs: Vec<(Field, InputId)> = map.iter().map(|(f, i, _)| (*f, *i)).collect();
    StreamSource::new(feed, &pairs, inputs, settings)
}

/// What a stream did over a run: `stream.json`.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamRecord {
    /// Chunks on time, late, dropped, refused.
    pub counts: super::StreamCounts,
    /// Field name → the input it fed.
    pub inputs: Vec<(String, String)>,
    /// Why the run stopped.
    pub stop_reason: String,
}

impl StreamRecord {
    /// Tells the client the run stopped and gives the record.
    pub fn finish(source: &mut StreamSource, time: f64, stop: &StopReason, map: &FieldMap) -> Self {
        source.finish(time, stop);
        StreamRecord {
            counts: source.counts(),
            inputs: map
                .iter()
                .map(|(f, _, name)| (f.name().to_string(), name.clone()))
                .collect(),
            stop_reason: stop.to_string(),
        }
    }

    /// The one-line account `tasl run` prints.
    pub fn line(&self) -> String {
        let c = &self.counts;
        format!(
            "stream: {} chunks on time, {} late, {} dropped, {} refused",
            c.arrivals.on_time, c.arrivals.late, c.arrivals.dropped, c.refused
        )
    }

    /// `stream.json`, pretty-printed with a final newline.
    pub fn to_json(&self) -> String {
        let c = &self.counts;
        let fields: serde_json::Map<String, serde_json::Value> = self
            .inputs
            .iter()
            .map(|(f, name)| (f.clone(), name.clone().into()))
            .collect();
        let json = serde_json::json!({
            "on_time": c.arrivals.on_time,
            "late": c.arrivals.late,
            "dropped": c.arrivals.dropped,
            "refused": c.refused,
            "inputs": fields,
            "stop_reason": self.stop_reason,
        });
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n"
    }
}

/// The `--follow` trajectory: read, matched to the task's `inputs`, and a warning for each
/// joint it does not start where the run starts (`q_start`, in `joints`' order).
pub(crate) fn open_follow(
    path: &Path,
    inputs: &[InputInfo],
    joints: &[(String, crate::expr::VarId)],
    q_start: &[f64],
) -> Result<(JointTrajectory, Vec<String>), StreamError> {
    let traj = JointTrajectory::from_file(path, inputs)?;
    let mut warnings = Vec::new();
    for (c, name) in traj.joints().iter().enumerate() {
        if let Some(k) = joints.iter().position(|(n, _)| n == name) {
            let gap = (traj.start()[c] - q_start[k]).abs();
            if gap > 1e-3 {
                warnings.push(format!(
                    "--follow starts joint {name} at {}, {gap:.4} away from where the run starts; give --q0 the first row to start on the trajectory",
                    traj.start()[c]
                ));
            }
        }
    }
    Ok((traj, warnings))
}
