//! The Panda task of the tick benchmark (benches/tick.rs) and the profiling driver
//! (examples/profile_tick.rs), and the run of the Panda example both time: one definition, so
//! that what is profiled is what is benchmarked.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use tasl::control::ControllerSettings;
use tasl::expr::ExprGraph;
use tasl::robot::{RobotExpressions, RobotModel};
use tasl::solver::{SolverKind, SolverSettings};
use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};

pub const Q0: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];

pub fn panda_task() -> Task {
    panda_task_with_levels(|_| 1)
}

/// The Panda task with the pose (constraint 0) and each posture row (1–7) at the priority
/// level `level(i)` gives.
pub fn panda_task_with_levels(level: impl Fn(usize) -> u32) -> Task {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/panda.urdf");
    let model = RobotModel::from_file(path).expect("urdf/panda.urdf loads");
    let mut g = ExprGraph::new();
    let robot = RobotExpressions::build(&model, &mut g).expect("kinematics");
    let qs: Vec<_> = robot.joint_vars().to_vec();
    for (i, (v, _)) in qs.iter().enumerate() {
        g.variable_info_mut(*v).initial = Q0[i];
    }
    let tool = robot.link_frame("tcp").expect("tcp link");
    let goal = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.45, 0.1, 0.4),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.3),
    ));
    let w = g.constant(1.0);
    let w_posture = g.constant(1e-2);
    let posture: Vec<_> = qs
        .iter()
        .enumerate()
        .map(|(i, (_, q))| {
            let rest = g.constant(Q0[i]);
            g.sub(*q, rest)
        })
        .collect();
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let pose = Constraint::error(
        "pose",
        tool.into(),
        4.0,
        Target::Equal(goal.into()),
        Priority::Soft,
        w,
    );
    task.add_constraint(pose.unwrap().with_level(level(0)).unwrap())
        .unwrap();
    for (i, e) in posture.into_iter().enumerate() {
        let c = Constraint::error(
            format!("posture{}", i + 1),
            e.into(),
            1.0,
            Target::Zero,
            Priority::Soft,
            w_posture,
        );
        task.add_constraint(c.unwrap().with_level(level(i + 1)).unwrap())
            .unwrap();
    }
    task
}

pub fn settings(solver: SolverKind) -> ControllerSettings {
    ControllerSettings {
        solver: SolverSettings {
            backend: solver,
            ..SolverSettings::default()
        },
        ..ControllerSettings::default()
    }
}

/// One run of the Panda example (tasks/redundancy.task) as `tasl run` runs it: kinematic arm,
/// 1 kHz, the trace in `format` recorded into memory (none without a format). Returns the
/// outcome, the wall time of the run loop in seconds and the trace's bytes.
pub fn run_redundancy(
    solver: SolverKind,
    format: Option<tasl::runtime::trace::TraceFormat>,
) -> (tasl::runtime::Outcome, f64, Vec<u8>) {
    use tasl::backends::KinematicArm;
    use tasl::control::Controller;
    use tasl::runtime::trace::TraceRecorder;
    use tasl::runtime::{Runner, SimClock, Stepper, StepperSettings};
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tasks/redundancy.task");
    let loaded = tasl::lang::load_task(std::path::Path::new(path), &[]).expect("loads");
    let duration = loaded.duration.unwrap_or(10.0);
    let (features, joints) = (loaded.features.clone(), loaded.joints.clone());
    let ctrl = Controller::new(loaded.task, &settings(solver)).unwrap();
    let mut arm = KinematicArm::at(&joints, ctrl.joint_positions(&joints)).unwrap();
    let settings = StepperSettings {
        max_consecutive_failures: 10,
    };
    let mut stepper = Stepper::new(ctrl, joints, settings).unwrap();
    let mut trace =
        TraceRecorder::with_format(Vec::new(), &stepper, &features, format.unwrap_or_default())
            .unwrap();
    let start = std::time::Instant::now();
    let mut recorders: Vec<&mut dyn tasl::runtime::Observer> = Vec::new();
    if format.is_some() {
        recorders.push(&mut trace);
    }
    let out = Runner::new(duration)
        .run(
            &mut stepper,
            &mut arm,
            &mut SimClock::new(0.001),
            &mut [],
            &mut recorders,
        )
        .unwrap();
    let wall = start.elapsed().as_secs_f64();
    (out, wall, trace.finish().unwrap())
}
