//! The library's `Session`: the run `tasl run` makes, from code. The same trace and summary as
//! the command line, one step at a time as well as to the end, a caller's own robot and QP
//! backend, and the combinations the builder refuses.

use crate::run_common::{root, tasl_run};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use tasl::backends::mujoco::MujocoOptions;
use tasl::backends::KinematicArm;
use tasl::runtime::{Robot, RobotError, StopReason};
use tasl::session::{RobotChoice, Session, SessionError, SessionParts};
use tasl::solver::{ClarabelQp, QpBackend, QpError, QpStructure, SolverKind, SolverSettings};

fn load(task: &str) -> tasl::LoadedTask {
    tasl::load_task(&root().join(task), &[]).unwrap_or_else(|d| panic!("{d}"))
}

fn parts(duration: f64, out: Option<&Path>) -> SessionParts {
    let mut parts = SessionParts::default();
    parts.run.duration = Some(duration);
    parts.run.out = out.map(Path::to_path_buf);
    parts
}

/// Every byte of trace.csv, and summary.json but for the wall-clock tick times, equal what
/// `tasl run` writes for the same task.
#[test]
fn a_session_writes_what_tasl_run_writes() {
    let cli = tempfile::tempdir().unwrap();
    let lib = tempfile::tempdir().unwrap();
    let task = "tasks/move_to_pose.task";
    let o = tasl_run(&root().join(task), cli.path(), &["--duration", "1"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut loaded = load(task);
    // The command line names the task as it was given; here it is the full path.
    loaded.path = root().join(task);
    Session::builder(loaded, parts(1.0, Some(lib.path())))
        .build()
        .unwrap()
        .run(&mut [])
        .unwrap();
    let read = |d: &Path, f: &str| std::fs::read_to_string(d.join(f)).unwrap();
    assert_eq!(read(cli.path(), "trace.csv"), read(lib.path(), "trace.csv"));
    let summary = |d: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&read(d, "summary.json")).unwrap();
        v["tick_us"] = serde_json::Value::Null;
        v["task"] = serde_json::Value::Null;
        v
    };
    assert_eq!(summary(cli.path()), summary(lib.path()));
}

/// Stepping period by period gives the trace of running to the end.
#[test]
fn stepping_gives_the_trace_of_running() {
    let task = "tasks/redundancy.task";
    let whole = Session::builder(load(task), parts(0.5, None))
        .build()
        .unwrap()
        .run(&mut [])
        .unwrap();
    let mut session = Session::builder(load(task), parts(0.5, None))
        .build()
        .unwrap();
    let mut periods = 0;
    let stop = loop {
        periods += 1;
        if let Some(stop) = session.step(&mut []).unwrap() {
            break stop;
        }
    };
    assert_eq!(stop, StopReason::Duration);
    assert_eq!(periods, 501);
    // After the stop, stepping again says so again and changes nothing.
    assert_eq!(session.step(&mut []).unwrap(), Some(StopReason::Duration));
    let stepped = session.finish().unwrap();
    assert_eq!(stepped.summary.ticks, whole.summary.ticks);
    assert_eq!(stepped.trace, whole.trace);
    assert!(stepped.trace.as_ref().is_some_and(|t| t.len() > 1000));
}

/// A robot of the caller's: here the kinematic arm behind a wrapper that counts commands.
struct Counted {
    arm: KinematicArm,
    commands: u64,
}

impl Robot for Counted {
    fn joint_names(&self) -> &[String] {
        self.arm.joint_names()
    }
    fn read_positions(&mut self, q: &mut [f64]) -> Result<(), RobotError> {
        self.arm.read_positions(q)
    }
    fn write_command(&mut self, qdot: &[f64]) -> Result<(), RobotError> {
        self.commands += 1;
        self.arm.write_command(qdot)
    }
    fn advance(&mut self, dt: f64) -> Result<(), RobotError> {
        self.arm.advance(dt)
    }
}

#[test]
fn a_callers_robot_runs_the_task_as_the_built_in_arm_does() {
    let task = "tasks/move_to_pose.task";
    let builtin = Session::builder(load(task), parts(0.5, None))
        .build()
        .unwrap()
        .run(&mut [])
        .unwrap();
    let loaded = load(task);
    let ctrl =
        tasl::Controller::new(load(task).task, &tasl::ControllerSettings::default()).unwrap();
    let arm = KinematicArm::at(&loaded.joints, ctrl.joint_positions(&loaded.joints)).unwrap();
    let own = Session::builder(loaded, parts(0.5, None))
        .robot(RobotChoice::Custom(Box::new(Counted { arm, commands: 0 })))
        .build()
        .unwrap()
        .run(&mut [])
        .unwrap();
    assert_eq!(own.trace, builtin.trace);
}

/// Solves the backend has made, over all instances (the session builds its own).
static SOLVES: AtomicU64 = AtomicU64::new(0);

/// A trivial backend of the caller's: Clarabel, counting its solves.
#[derive(Debug)]
struct CountingClarabel(ClarabelQp);

impl QpBackend for CountingClarabel {
    fn new(structure: &QpStructure, settings: &SolverSettings) -> Result<Self, QpError> {
        ClarabelQp::new(structure, settings).map(CountingClarabel)
    }
    fn solve(&mut self, p: &[f64], a: &[f64], b: &[f64]) -> Result<&[f64], QpError> {
        SOLVES.fetch_add(1, Ordering::Relaxed);
        self.0.solve(p, a, b)
    }
    fn duals(&self) -> &[f64] {
        self.0.duals()
    }
}

#[test]
fn a_custom_qp_backend_runs_through_the_session() {
    let task = "tasks/move_to_pose.task";
    let mut reference = parts(0.2, None);
    reference.run.solver = SolverKind::Clarabel;
    let clarabel = Session::builder(load(task), reference)
        .build()
        .unwrap()
        .run(&mut [])
        .unwrap();
    let before = SOLVES.load(Ordering::Relaxed);
    let custom = Session::builder(load(task), parts(0.2, None))
        .build_with::<CountingClarabel>()
        .unwrap()
        .run(&mut [])
        .unwrap();
    assert_eq!(
        SOLVES.load(Ordering::Relaxed) - before,
        custom.summary.ticks
    );
    assert_eq!(custom.trace, clarabel.trace);
}

/// What does not fit is refused by the builder, with `tasl run`'s messages.
#[test]
fn the_builder_refuses_what_cannot_work() {
    let refused = |task: &str, parts: SessionParts, robot: RobotChoice| -> String {
        match Session::builder(load(task), parts).robot(robot).build() {
            Ok(_) => panic!("{task} was accepted"),
            Err(e) => e.to_string(),
        }
    };
    let mut scene = parts(1.0, None);
    scene.mujoco = MujocoOptions {
        scene: Some("tasks/scenes/table.xml".into()),
        ..MujocoOptions::default()
    };
    assert_eq!(
        refused("tasks/press.task", scene, RobotChoice::Kinematic),
        "--scene needs --robot mujoco"
    );
    let e = refused("tasks/two_arms.task", parts(1.0, None), RobotChoice::Mujoco);
    assert!(
        e.contains("the MuJoCo backend runs a task with one robot"),
        "{e}"
    );
    let mut q0 = parts(1.0, None);
    q0.run.q0 = vec![("elbow_jiont".into(), 0.1)];
    let e = refused("tasks/move_to_pose.task", q0, RobotChoice::Kinematic);
    assert!(e.contains("did you mean `elbow_joint`"), "{e}");
    // One input fed by two sources: the replayed file and the followed trajectory.
    let dir = tempfile::tempdir().unwrap();
    let replayed = dir.path().join("inputs.csv");
    std::fs::write(&replayed, "time,q_ref_elbow_joint\n0,1.5\n").unwrap();
    let followed = dir.path().join("q.csv");
    std::fs::write(&followed, "time,q.elbow_joint\n0,1.5708\n1,1.6\n").unwrap();
    let mut twice = parts(1.0, None);
    twice.run.inputs = Some(replayed);
    twice.follow = Some(followed);
    assert_eq!(
        refused("tasks/follow_ur5e.task", twice, RobotChoice::Kinematic),
        "input `q_ref_elbow_joint` is fed both by --inputs and by --follow"
    );
    let mut long_dt = parts(1.0, None);
    long_dt.run.dt = 2.0;
    assert!(matches!(
        Session::builder(load("tasks/move_to_pose.task"), long_dt).build(),
        Err(SessionError::DtLongerThanDuration { .. })
    ));
}
