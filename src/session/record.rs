//! What a session records: the trace (to a file, or in memory), the tick times, the
//! gripper's and the scene's records, and the summary at the end.

use super::SessionError;
use crate::backends::gripper::GripperRecord;
use crate::backends::udp::LinkSession;
use crate::runtime::stats::{TickTimes, TimingStats};
use crate::runtime::summary::{AccelerationTally, SeriesStats, Summary};
use crate::runtime::trace::{TraceFormat, TraceRecorder};
use crate::runtime::{Observer, Outcome, RecordError, RunnerError, Stepper};
use crate::solver::QpBackend;
use crate::stream::options::StreamRecord;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Where the trace goes: a file, or memory when the run writes no files.
pub(crate) enum TraceSink {
    File(BufWriter<File>),
    Memory(Vec<u8>),
}

impl Write for TraceSink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            TraceSink::File(f) => f.write(buf),
            TraceSink::Memory(v) => v.write(buf),
        }
    }
    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        match self {
            TraceSink::File(f) => f.write_all(buf),
            TraceSink::Memory(v) => v.write_all(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            TraceSink::File(f) => f.flush(),
            TraceSink::Memory(_) => Ok(()),
        }
    }
}

/// The scene quantities recorded from a MuJoCo world (shared with the robot).
#[cfg(feature = "mujoco")]
pub(crate) type SceneRecord =
    std::sync::Arc<std::sync::Mutex<crate::backends::mujoco::SceneRecord>>;
/// Without the `mujoco` feature nothing is recorded from a scene.
#[cfg(not(feature = "mujoco"))]
pub(crate) type SceneRecord = std::convert::Infallible;

/// The parts of the summary known before the run.
pub(crate) struct SummaryHead {
    pub(crate) task: String,
    pub(crate) dt: f64,
    pub(crate) duration: f64,
    pub(crate) warnings: Vec<String>,
}

/// A session's recorders and what it writes at the end.
pub(crate) struct Records {
    pub(crate) out: Option<PathBuf>,
    pub(crate) trace_path: PathBuf,
    pub(crate) trace: Option<TraceRecorder<TraceSink>>,
    pub(crate) times: TickTimes,
    /// The ticks on which the acceleration or braking rows shaped a joint's command.
    pub(crate) shaping: AccelerationTally,
    pub(crate) ticks: u64,
    pub(crate) head: SummaryHead,
    pub(crate) gripper: Option<Rc<RefCell<Vec<GripperRecord>>>>,
    #[cfg_attr(not(feature = "mujoco"), allow(dead_code))]
    pub(crate) scene: Option<SceneRecord>,
}

/// What a finished run gives its caller.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// How the run went.
    pub outcome: Outcome,
    /// The run's record, as written to `summary.json`.
    pub summary: Summary,
    /// The trace, in the run's format, when it wrote no files (no output folder).
    pub trace: Option<Vec<u8>>,
    /// The gripper's updates, when the run had one (`gripper.csv`).
    pub gripper: Vec<GripperRecord>,
    /// What the stream did, when the run had one (`stream.json`).
    pub stream: Option<StreamRecord>,
}

impl RunReport {
    /// Wall-clock statistics of the controller's ticks (µs), if any tick ran.
    pub fn tick_us(&self) -> Option<TimingStats> {
        self.summary.tick_us
    }
}

/// The session's own recorders, then the caller's observers, as one observer.
pub(crate) struct Watchers<'a, 'b, B: QpBackend> {
    pub(crate) records: &'a mut Records,
    pub(crate) others: &'a mut [&'b mut dyn Observer<B>],
}

impl<B: QpBackend> Observer<B> for Watchers<'_, '_, B> {
    fn step(
        &mut self,
        stepper: &Stepper<B>,
        step: &crate::runtime::Step,
    ) -> Result<(), RecordError> {
        if let Some(trace) = self.records.trace.as_mut() {
            trace.step(stepper, step)?;
        }
        Observer::<B>::step(&mut self.records.times, stepper, step)?;
        Observer::<B>::step(&mut self.records.shaping, stepper, step)?;
        for o in self.others.iter_mut() {
            o.step(stepper, step)?;
        }
        Ok(())
    }
}

impl Records {
    /// Creates the output folder and the trace's file (or keeps the trace in memory).
    pub(crate) fn open<B: QpBackend>(
        out: Option<&Path>,
        format: TraceFormat,
        stepper: &Stepper<B>,
        features: &[(String, crate::expr::VarId)],
        ticks: u64,
        head: SummaryHead,
    ) -> Result<Records, SessionError> {
        let (sink, trace_path) = match out {
            Some(dir) => {
                std::fs::create_dir_all(dir).map_err(|source| SessionError::Io {
                    what: "creating output directory",
                    path: dir.to_path_buf(),
                    source,
                })?;
                let path = dir.join(format.file_name());
                let file = File::create(&path).map_err(|source| SessionError::Io {
                    what: "creating",
                    path: path.clone(),
                    source,
                })?;
                (TraceSink::File(BufWriter::new(file)), path)
            }
            None => (TraceSink::Memory(Vec::new()), PathBuf::from("(memory)")),
        };
        let trace =
            TraceRecorder::with_format(sink, stepper, features, format).map_err(|source| {
                SessionError::Trace {
                    path: trace_path.clone(),
                    source,
                }
            })?;
        Ok(Records {
            out: out.map(Path::to_path_buf),
            trace_path,
            trace: Some(trace),
            times: TickTimes::with_capacity(ticks as usize),
            shaping: AccelerationTally::new(stepper),
            ticks,
            head,
            gripper: None,
            scene: None,
        })
    }

    /// A loop error as the session reports it (a trace write names the trace's file).
    pub(crate) fn runner_error(&self, e: RunnerError) -> SessionError {
        match e {
            RunnerError::Record(RecordError::Trace(source)) => SessionError::Trace {
                path: self.trace_path.clone(),
                source,
            },
            other => SessionError::Loop(other),
        }
    }

    /// Writes `gripper.csv` if there is a gripper and an output folder (after an error too:
    /// what the gripper did is kept).
    pub(crate) fn keep_gripper_records(&self) {
        let _ = self.write_gripper();
    }

    fn write_gripper(&self) -> Result<Vec<GripperRecord>, SessionError> {
        let Some(records) = &self.gripper else {
            return Ok(Vec::new());
        };
        let records = records.borrow().clone();
        if let Some(out) = &self.out {
            let path = out.join("gripper.csv");
            std::fs::write(&path, GripperRecord::csv(&records)).map_err(|source| {
                SessionError::Io {
                    what: "writing",
                    path,
                    source,
                }
            })?;
        }
        Ok(records)
    }

    /// Writes the records and the summary, in the order `tasl run` always has.
    pub(crate) fn finish<B: QpBackend>(
        mut self,
        outcome: Outcome,
        stepper: &Stepper<B>,
        link: Option<&LinkSession>,
        stream: Option<StreamRecord>,
    ) -> Result<RunReport, SessionError> {
        if let (Some(s), Some(out)) = (&stream, &self.out) {
            let path = out.join("stream.json");
            std::fs::write(&path, s.to_json()).map_err(|source| SessionError::Io {
                what: "writing",
                path,
                source,
            })?;
        }
        let gripper = self.write_gripper()?;
        let trace = match self.trace.take() {
            Some(t) => t.finish().map_err(|source| SessionError::Trace {
                path: self.trace_path.clone(),
                source,
            })?,
            None => TraceSink::Memory(Vec::new()),
        };
        let scene = self.write_scene()?;
        let summary = self.summary(&outcome, stepper, link, scene);
        if let Some(out) = &self.out {
            let path = out.join("summary.json");
            std::fs::write(&path, summary.to_json() + "\n").map_err(|source| SessionError::Io {
                what: "writing",
                path,
                source,
            })?;
        }
        Ok(RunReport {
            outcome,
            summary,
            trace: match trace {
                TraceSink::Memory(bytes) => Some(bytes),
                TraceSink::File(_) => None,
            },
            gripper,
            stream,
        })
    }

    fn summary<B: QpBackend>(
        &self,
        out: &Outcome,
        stepper: &Stepper<B>,
        link: Option<&LinkSession>,
        scene: BTreeMap<String, BTreeMap<String, SeriesStats>>,
    ) -> Summary {
        let ctrl = stepper.controller();
        let node_warnings = ctrl
            .task()
            .graph()
            .user_node_objects()
            .iter()
            .flat_map(|n| n.warnings())
            .collect::<Vec<_>>();
        Summary {
            task: self.head.task.clone(),
            ticks: out.ticks,
            stop_reason: out.stop.to_string(),
            sim_time_s: out.sim_time,
            dt: self.head.dt,
            duration_s: self.head.duration,
            tick_us: self.times.stats(),
            solver_failures: out.failures,
            solver_fallbacks: ctrl.solver_fallbacks(),
            max_box_projection: ctrl.max_box_projection(),
            acceleration_shaped: self.shaping.summary(),
            failures_by_reason: out.failures_by_reason.clone(),
            first_failure: out.first_failure.as_ref().map(|f| f.message.clone()),
            events: out.events.clone(),
            phases: stepper.tally().phases.clone(),
            link: link.map(LinkSession::link_summary),
            realtime: link.and_then(LinkSession::pacing_summary),
            scene,
            warnings: self
                .head
                .warnings
                .iter()
                .cloned()
                .chain(ctrl.backend().summary_note())
                .chain(node_warnings)
                .collect(),
        }
    }

    /// Writes `scene.csv` from the scene record and gives its statistics for the summary.
    #[cfg(feature = "mujoco")]
    fn write_scene(&self) -> Result<BTreeMap<String, BTreeMap<String, SeriesStats>>, SessionError> {
        let Some(record) = &self.scene else {
            return Ok(BTreeMap::new());
        };
        let record = record.lock().map(|r| r.clone()).unwrap_or_default();
        if let Some(out) = &self.out {
            let path = out.join("scene.csv");
            let io = |source| SessionError::Io {
                what: "writing",
                path: path.clone(),
                source,
            };
            let file = File::create(&path).map_err(io)?;
            let mut w = BufWriter::new(file);
            record.write_csv(&mut w).map_err(io)?;
            w.flush().map_err(io)?;
        }
        Ok(record.stats())
    }

    /// Without the `mujoco` feature no scene is recorded.
    #[cfg(not(feature = "mujoco"))]
    fn write_scene(&self) -> Result<BTreeMap<String, BTreeMap<String, SeriesStats>>, SessionError> {
        Ok(BTreeMap::new())
    }
}
