//! `tasl run --stream ADDR | --stream-file FILE`: reference chunks from a policy into the
//! task's inputs (src/stream, docs/streaming.md).

use clap::Args;
use std::path::{Path, PathBuf};
use std::time::Duration;
use tasl::control::Controller;
use tasl::expr::InputId;
use tasl::runtime::{Stepper, StopReason};
use tasl::stream::source::DEFAULT_TIMEOUT;
use tasl::stream::tcp::StreamListener;
use tasl::stream::{ChunkFeed, Field, FileFeed, StreamError, StreamSettings, StreamSource};

/// The input each field feeds when `--stream-map` is not given (if the task has it).
pub const DEFAULT_INPUTS: [(Field, &str); 4] = [
    (Field::Pose, "x_ref"),
    (Field::Wrench, "f_ref"),
    (Field::GripWidth, "grip_width"),
    (Field::GripForce, "grip_force"),
];

/// Exit code of a run stopped by the stream watchdog (`watchdog:<code>`).
pub const EXIT_STREAM_STOP: u8 = 4;

/// The stream options of `tasl run`.
#[derive(Debug, Clone, Default, Args)]
pub struct StreamArgs {
    /// Take reference chunks from a policy client on this local TCP address (`HOST:PORT`,
    /// port 0 for any free port; the address is printed), line-delimited JSON as in
    /// docs/streaming.md. The run waits for the client, then runs in real time.
    #[arg(
        long = "stream",
        value_name = "HOST:PORT",
        conflicts_with = "stream_file"
    )]
    pub stream: Option<String>,
    /// Take reference chunks from a file of stream messages (one JSON message per line, each
    /// delivered at its `at` time or its first sample's time).
    #[arg(long = "stream-file", value_name = "FILE.jsonl")]
    pub stream_file: Option<PathBuf>,
    /// Which input a stream field feeds: `pose` (a frame input), `wrench` (a wrench input),
    /// `grip_width`, `grip_force` (scalar inputs) (repeatable) [default: x_ref, f_ref,
    /// grip_width, grip_force, those the task has].
    #[arg(long = "stream-map", value_name = "FIELD=INPUT", value_parser = parse_map)]
    pub stream_map: Vec<(String, String)>,
    /// Stream watchdog: stop (zero velocity) when no chunk came for this long (s).
    #[arg(long = "stream-timeout", value_name = "S", default_value_t = DEFAULT_TIMEOUT, value_parser = super::run::parse_positive)]
    pub stream_timeout: f64,
    /// Time over which a late chunk is joined from the current reference (s).
    #[arg(long = "stream-blend", value_name = "S", default_value_t = tasl::stream::chunk::DEFAULT_BLEND, value_parser = super::run::parse_positive)]
    pub stream_blend: f64,
    /// Replay a joint trajectory (`time,q.JOINT,…`, as `tasl retarget` writes it) into the
    /// task's scalar inputs `q_ref_JOINT` and `qd_ref_JOINT` (tasks/follow_ur5e.task).
    #[arg(long = "follow", value_name = "Q.csv")]
    pub follow: Option<PathBuf>,
    /// With --stream: how long to wait for the client to connect (s).
    #[arg(long = "stream-wait", value_name = "S", default_value_t = 30.0, value_parser = super::run::parse_positive)]
    pub stream_wait: f64,
}

impl StreamArgs {
    /// Whether a stream is given.
    pub fn active(&self) -> bool {
        self.stream.is_some() || self.stream_file.is_some()
    }

    /// Whether the stream comes over the socket (the run then paces in real time).
    pub fn live(&self) -> bool {
        self.stream.is_some()
    }
}

/// Parse `FIELD=INPUT`.
pub fn parse_map(s: &str) -> Result<(String, String), String> {
    let (f, i) = s
        .split_once('=')
        .ok_or_else(|| format!("expected FIELD=INPUT, got `{s}`"))?;
    let (f, i) = (f.trim(), i.trim());
    if Field::from_name(f).is_none() {
        return Err(format!(
            "unknown stream field `{f}`; fields: pose, wrench, grip_width, grip_force"
        ));
    }
    if i.is_empty() {
        return Err(format!("expected FIELD=INPUT, got `{s}`"));
    }
    Ok((f.to_string(), i.to_string()))
}

/// The fields and the inputs they feed (empty without a stream).
pub fn resolve_map(
    args: &StreamArgs,
    ctrl: &Controller,
) -> Result<Vec<(Field, InputId, String)>, StreamError> {
    if !args.active() {
        return Ok(Vec::new());
    }
    let inputs = ctrl.task().graph().inputs();
    let find = |name: &str| inputs.iter().position(|i| i.name == name);
    let known = || {
        inputs
            .iter()
            .map(|i| i.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut map = Vec::new();
    if args.stream_map.is_empty() {
        for (field, name) in DEFAULT_INPUTS {
            if let Some(i) = find(name) {
                map.push((field, InputId(i as u32), name.to_string()));
            }
        }
        if map.is_empty() {
            return Err(StreamError::NoDefaultInputs { known: known() });
        }
    } else {
        for (f, name) in &args.stream_map {
            let field = Field::from_name(f).expect("checked by the parser");
            let i = find(name).ok_or_else(|| StreamError::UnknownInput {
                field: f.clone(),
                input: name.clone(),
                known: known(),
            })?;
            map.push((field, InputId(i as u32), name.clone()));
        }
    }
    Ok(map)
}

/// Opens the stream: reads the file, or binds the socket, prints its address and waits for
/// the client.
pub fn open(
    args: &StreamArgs,
    map: &[(Field, InputId, String)],
    stepper: &Stepper,
) -> Result<Option<StreamSource>, StreamError> {
    let feed: Box<dyn ChunkFeed> = if let Some(file) = &args.stream_file {
        Box::new(FileFeed::from_file(file)?)
    } else if let Some(addr) = &args.stream {
        let addr = addr.strip_prefix("tcp://").unwrap_or(addr);
        let listener = StreamListener::bind(addr)?;
        eprintln!("stream: listening on {}", listener.local_addr()?);
        Box::new(listener.accept(Duration::from_secs_f64(args.stream_wait))?)
    } else {
        return Ok(None);
    };
    let settings = StreamSettings {
        timeout: args.stream_timeout,
        blend: args.stream_blend,
        ..StreamSettings::default()
    };
    let pairs: Vec<(Field, InputId)> = map.iter().map(|(f, i, _)| (*f, *i)).collect();
    StreamSource::new(feed, &pairs, stepper, settings).map(Some)
}

/// Tells the client the run stopped, reports the counters and writes `stream.json`.
pub fn finish(
    source: &mut StreamSource,
    time: f64,
    stop: &StopReason,
    map: &[(Field, InputId, String)],
    out: &Path,
) -> std::io::Result<()> {
    source.finish(time, stop);
    let c = source.counts();
    eprintln!(
        "stream: {} chunks on time, {} late, {} dropped, {} refused",
        c.arrivals.on_time, c.arrivals.late, c.arrivals.dropped, c.refused
    );
    let fields: serde_json::Map<String, serde_json::Value> = map
        .iter()
        .map(|(f, _, name)| (f.name().to_string(), name.clone().into()))
        .collect();
    let json = serde_json::json!({
        "on_time": c.arrivals.on_time,
        "late": c.arrivals.late,
        "dropped": c.arrivals.dropped,
        "refused": c.refused,
        "inputs": fields,
        "stop_reason": stop.to_string(),
    });
    std::fs::write(
        out.join("stream.json"),
        serde_json::to_string_pretty(&json).unwrap_or_default() + "\n",
    )
}

/// The `--follow` trajectory, if given; warns when it does not start where the robot is.
pub fn open_follow(
    args: &StreamArgs,
    stepper: &Stepper,
    q_start: &[f64],
) -> Result<Option<tasl::stream::joints::JointTrajectory>, StreamError> {
    let Some(path) = &args.follow else {
        return Ok(None);
    };
    let traj = tasl::stream::joints::JointTrajectory::from_file(path, stepper)?;
    for (c, name) in traj.joints().iter().enumerate() {
        if let Some(k) = stepper.joints().iter().position(|(n, _)| n == name) {
            let gap = (traj.start()[c] - q_start[k]).abs();
            if gap > 1e-3 {
                eprintln!(
                    "warning: --follow starts joint {name} at {}, {gap:.4} away from where the run starts; give --q0 the first row to start on the trajectory",
                    traj.start()[c]
                );
            }
        }
    }
    Ok(Some(traj))
}
