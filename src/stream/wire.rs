//! The line-delimited JSON of the stream protocol (docs/streaming.md): one message per line.

use super::chunk::{quaternion, Chunk, ChunkError, Pose, Sample, Wrench};
use nalgebra::Vector3;
use serde::Deserialize;
use thiserror::Error;

/// Version of the protocol, sent in the `hello` message.
pub(crate) const PROTOCOL_VERSION: u32 = 1;

/// A message from the policy side.
#[derive(Debug, Clone, PartialEq)]
pub enum Message {
    /// An action chunk.
    Chunk {
        /// The sender's sequence number, echoed in the reply.
        seq: Option<u64>,
        /// In a chunk file: the run time at which it is delivered (default: its first
        /// sample's time). Ignored over a socket, where the arrival is when it arrives.
        at: Option<f64>,
        /// The chunk.
        chunk: Chunk,
    },
    /// The stream has ended: the run stops normally.
    End {
        /// In a chunk file: when (default: right after the previous message).
        at: Option<f64>,
    },
}

/// Why a line is not a message.
#[derive(Debug, Clone, PartialEq, Error)]
pub(crate) enum WireError {
    /// Not JSON, or not one of the messages.
    #[error("not a stream message: {0}")]
    Json(String),
    /// A chunk that fails its checks.
    #[error("chunk{}: {source}", seq.map(|s| format!(" {s}")).unwrap_or_default())]
    Chunk {
        /// Its sequence number, if it had one.
        seq: Option<u64>,
        /// What is wrong.
        source: ChunkError,
    },
    /// `at` is not finite.
    #[error("`at` must be a finite time, got {0}")]
    BadAt(f64),
}

impl WireError {
    /// The sequence number of the message, if it was readable.
    pub fn seq(&self) -> Option<u64> {
        match self {
            WireError::Chunk { seq, .. } => *seq,
            _ => None,
        }
    }
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum RawMessage {
    Chunk {
        #[serde(default)]
        seq: Option<u64>,
        #[serde(default)]
        at: Option<f64>,
        samples: Vec<RawSample>,
    },
    End {
        #[serde(default)]
        at: Option<f64>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSample {
    t: f64,
    #[serde(default)]
    pose: Option<[f64; 7]>,
    #[serde(default)]
    wrench: Option<[f64; 6]>,
    #[serde(default)]
    grip_width: Option<f64>,
    #[serde(default)]
    grip_force: Option<f64>,
}

/// Parses one line.
pub(crate) fn parse_line(line: &str) -> Result<Message, WireError> {
    let raw: RawMessage = serde_json::from_str(line).map_err(|e| WireError::Json(e.to_string()))?;
    match raw {
        RawMessage::End { at } => {
            check_at(at)?;
            Ok(Message::End { at })
        }
        RawMessage::Chunk { seq, at, samples } => {
            check_at(at)?;
            let fail = |source| WireError::Chunk { seq, source };
            let mut out = Vec::with_capacity(samples.len());
            for s in samples {
                let pose = match s.pose {
                    Some([x, y, z, qx, qy, qz, qw]) => Some(Pose {
                        position: Vector3::new(x, y, z),
                        rotation: quaternion(qx, qy, qz, qw).map_err(fail)?,
                    }),
                    None => None,
                };
                let wrench = s.wrench.map(|w| Wrench {
                    force: Vector3::new(w[0], w[1], w[2]),
                    torque: Vector3::new(w[3], w[4], w[5]),
                });
                out.push(Sample {
                    t: s.t,
                    pose,
                    wrench,
                    grip_width: s.grip_width,
                    grip_force: s.grip_force,
                });
            }
            let chunk = Chunk::new(out).map_err(fail)?;
            Ok(Message::Chunk { seq, at, chunk })
        }
    }
}

fn check_at(at: Option<f64>) -> Result<(), WireError> {
    match at {
        Some(a) if !a.is_finite() => Err(WireError::BadAt(a)),
        _ => Ok(()),
    }
}

/// Formats a number for JSON (non-finite numbers as `null`).
fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        "null".into()
    }
}

/// The `hello` line tasl sends when the run starts.
pub(crate) fn hello_line(time: f64, fields: &[&str], timeout: f64, blend: f64) -> String {
    serde_json::json!({
        "type": "hello",
        "version": PROTOCOL_VERSION,
        "time": time,
        "fields": fields,
        "timeout": timeout,
        "blend": blend,
    })
    .to_string()
}

/// The `ack` line for a chunk taken (`on_time`, `late`) or dropped.
pub(crate) fn ack_line(seq: Option<u64>, time: f64, status: &str, late_by: Option<f64>) -> String {
    let mut s = format!(r#"{{"type":"ack","time":{},"status":"{status}""#, num(time));
    if let Some(q) = seq {
        s.push_str(&format!(r#","seq":{q}"#));
    }
    if let Some(b) = late_by {
        s.push_str(&format!(r#","late_by":{}"#, num(b)));
    }
    s.push('}');
    s
}

/// The `error` line for a refused message.
pub(crate) fn error_line(seq: Option<u64>, time: f64, message: &str) -> String {
    let mut v = serde_json::json!({"type": "error", "time": time, "message": message});
    if let Some(q) = seq {
        v["seq"] = q.into();
    }
    v.to_string()
}

/// The `stop` line sent when the run stops.
pub(crate) fn stop_line(time: f64, reason: &str) -> String {
    serde_json::json!({"type": "stop", "time": time, "reason": reason}).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_parse() {
        let m = parse_line(
            r#"{"type":"chunk","seq":4,"samples":[{"t":0.5,"pose":[1,2,3,0,0,0,1],"grip_width":0.02}]}"#,
        )
        .unwrap();
        let Message::Chunk { seq, at, chunk } = m else {
            panic!()
        };
        assert_eq!((seq, at), (Some(4), None));
        assert_eq!(chunk.fields(), ["pose", "grip_width"]);
        assert_eq!(
            parse_line(r#"{"type":"end"}"#).unwrap(),
            Message::End { at: None }
        );
        for bad in [
            "",
            "{}",
            r#"{"type":"chunk"}"#,
            r#"{"type":"chunk","samples":[{"t":0,"pos":[1,2,3]}]}"#,
            r#"{"type":"chunk","samples":[{"t":0,"pose":[1,2,3,0,0,0,2]}]}"#,
            r#"{"type":"chunk","samples":[{"t":0,"pose":[1,2,3]}]}"#,
            r#"{"type":"chunk","samples":[]}"#,
        ] {
            assert!(parse_line(bad).is_err(), "{bad}");
        }
        let e = parse_line(r#"{"type":"chunk","seq":7,"samples":[{"t":1},{"t":0}]}"#).unwrap_err();
        assert_eq!(e.seq(), Some(7));
        let ack = ack_line(Some(3), 1.5, "late", Some(0.25));
        let v: serde_json::Value = serde_json::from_str(&ack).unwrap();
        assert_eq!(v["seq"], 3);
        assert_eq!(v["late_by"], 0.25);
    }
}
