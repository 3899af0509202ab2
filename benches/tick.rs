//! One control tick (evaluate + assemble + solve) for a 7-DOF arm: a 6-D pose constraint,
//! joint position and velocity limits, and a posture regularization.
//!
//! The arm is the Franka Emika Panda of `urdf/panda.urdf` (published kinematic parameters and
//! limits), its tool frame built from the URDF as expressions.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::hint::black_box;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::ExprGraph;
use tasl::robot::{RobotExpressions, RobotModel};
use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};

const Q0: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];

fn panda_task() -> Task {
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
    task.add_constraint(pose.unwrap()).unwrap();
    for (i, e) in posture.into_iter().enumerate() {
        let c = Constraint::error(
            format!("posture{}", i + 1),
            e.into(),
            1.0,
            Target::Zero,
            Priority::Soft,
            w_posture,
        );
        task.add_constraint(c.unwrap()).unwrap();
    }
    task
}

fn tick(c: &mut Criterion) {
    let mut ctl = Controller::new(panda_task(), &ControllerSettings::default()).unwrap();
    let dt = 1e-3;
    let mut k = 0u64;
    ctl.tick(0.0).unwrap();
    c.bench_function("tick_panda_pose_limits_posture", |b| {
        b.iter(|| {
            k += 1;
            // Moving along a real trajectory, restarting before it converges.
            if k.is_multiple_of(2000) {
                for (i, q) in Q0.iter().enumerate() {
                    ctl.set_position(tasl::expr::VarId(i as u32), *q);
                }
            }
            let r = ctl.tick(black_box(k as f64 * dt)).unwrap();
            black_box(r.timing);
            ctl.integrate(dt);
        })
    });
    // Where the time goes, over a fresh run of 2000 ticks.
    let mut ctl = Controller::new(panda_task(), &ControllerSettings::default()).unwrap();
    let (mut ev, mut asm, mut sol) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..2000 {
        let t = ctl.tick(k as f64 * dt).unwrap().timing;
        ev.push(t.evaluate_ns);
        asm.push(t.assemble_ns);
        sol.push(t.solve_ns);
        ctl.integrate(dt);
    }
    let median = |v: &mut Vec<u64>| {
        v.sort_unstable();
        v[v.len() / 2] as f64 / 1000.0
    };
    println!(
        "phase medians over 2000 ticks: evaluate {:.2} µs, assemble {:.2} µs, solve {:.2} µs",
        median(&mut ev),
        median(&mut asm),
        median(&mut sol)
    );
}

criterion_group!(benches, tick);
criterion_main!(benches);
