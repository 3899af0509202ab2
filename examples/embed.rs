//! A task on a robot the caller writes: a velocity-controlled arm whose joints follow the
//! command with a first-order lag (time constant 20 ms), as real drives do. The session runs
//! `tasks/move_to_pose.task` on it until the task's `reached` monitor ends the run.
//!
//!     cargo run --example embed
use tasl::runtime::{Robot, RobotError};
use tasl::session::{RobotChoice, Session, SessionParts};

/// Joint positions integrated from a velocity that lags the command.
struct LaggingArm {
    names: Vec<String>,
    q: Vec<f64>,
    qdot: Vec<f64>,
    command: Vec<f64>,
    tau: f64,
}

impl Robot for LaggingArm {
    fn joint_names(&self) -> &[String] {
        &self.names
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        q.copy_from_slice(&self.q);
        Ok(())
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.command.copy_from_slice(qdot);
        Ok(())
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        let blend = 1.0 - (-dt / self.tau).exp();
        for ((q, v), c) in self.q.iter_mut().zip(&mut self.qdot).zip(&self.command) {
            *v += blend * (c - *v);
            *q += *v * dt;
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tasks/move_to_pose.task");
    let loaded = tasl::load_task(&path, &[]).map_err(|d| d.to_string())?;
    let (names, q): (Vec<String>, Vec<f64>) = loaded.initial_positions().into_iter().unzip();
    let n = names.len();
    let arm = LaggingArm {
        names,
        q,
        qdot: vec![0.0; n],
        command: vec![0.0; n],
        tau: 0.02,
    };
    let session = Session::builder(loaded, SessionParts::default())
        .robot(RobotChoice::Custom(Box::new(arm)))
        .build()?;
    let report = session.run(&mut [])?;
    let summary = &report.summary;
    println!(
        "{}: {} ticks, stopped by {}",
        summary.task, summary.ticks, summary.stop_reason
    );
    if summary.stop_reason != "monitor:reached" || summary.solver_failures > 0 {
        return Err(format!(
            "the lagging arm did not reach the pose: {}",
            summary.stop_reason
        )
        .into());
    }
    Ok(())
}
