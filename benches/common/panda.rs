//! The Panda task of the tick benchmark (benches/tick.rs) and the profiling driver
//! (examples/profile_tick.rs): one definition, so that what is profiled is what is benchmarked.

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
