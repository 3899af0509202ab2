//! `tasl run --stream ADDR | --stream-file FILE | --follow Q.csv`: the options of a policy's
//! reference stream (the library's `tasl::stream::options`, docs/streaming.md).

use clap::Args;
use std::path::PathBuf;
use tasl::stream::options::{StreamFrom, StreamOptions};
use tasl::stream::source::DEFAULT_TIMEOUT;
use tasl::stream::Field;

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
    #[arg(long = "stream-timeout", value_name = "S", default_value_t = DEFAULT_TIMEOUT, value_parser = super::parse::parse_positive)]
    pub stream_timeout: f64,
    /// Time over which a late chunk is joined from the current reference (s).
    #[arg(long = "stream-blend", value_name = "S", default_value_t = tasl::stream::chunk::DEFAULT_BLEND, value_parser = super::parse::parse_positive)]
    pub stream_blend: f64,
    /// Replay a joint trajectory (`time,q.JOINT,…`, as `tasl retarget` writes it) into the
    /// task's scalar inputs `q_ref_JOINT` and `qd_ref_JOINT` (tasks/follow_ur5e.task).
    #[arg(long = "follow", value_name = "Q.csv")]
    pub follow: Option<PathBuf>,
    /// With --stream: how long to wait for the client to connect (s).
    #[arg(long = "stream-wait", value_name = "S", default_value_t = 30.0, value_parser = super::parse::parse_positive)]
    pub stream_wait: f64,
}

impl StreamArgs {
    /// The stream's options, if a stream is given.
    pub fn options(&self) -> Option<StreamOptions> {
        let from = match (&self.stream, &self.stream_file) {
            (Some(addr), _) => StreamFrom::Socket(addr.clone()),
            (None, Some(file)) => StreamFrom::File(file.clone()),
            (None, None) => return None,
        };
        Some(StreamOptions {
            map: self
                .stream_map
                .iter()
                .filter_map(|(f, i)| Field::from_name(f).map(|f| (f, i.clone())))
                .collect(),
            timeout: self.stream_timeout,
            blend: self.stream_blend,
            wait: self.stream_wait,
            ..StreamOptions::new(from)
        })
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
