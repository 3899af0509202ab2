//! One control tick (evaluate + assemble + solve) for a 7-DOF arm: a 6-D pose constraint,
//! joint position and velocity limits, and a posture regularization.
//!
//! The arm is the Franka Emika Panda from its published modified-DH parameters, built directly
//! as expressions so the benchmark measures the engine and nothing else.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::hint::black_box;
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{ExprGraph, Frame, VarInfo, VarKind};
use tasl::task::{Constraint, ConstraintKind, Priority, Target, Task};

const A: [f64; 7] = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
const D: [f64; 7] = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
const ALPHA: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
];
const Q_MIN: [f64; 7] = [
    -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973,
];
const Q_MAX: [f64; 7] = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973];
const V_MAX: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
const Q0: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8];

fn panda_task() -> Task {
    let mut g = ExprGraph::new();
    let mut pose: Option<Frame> = None;
    let mut qs = Vec::new();
    for i in 0..7 {
        let mut info = VarInfo::new(format!("panda_joint{}", i + 1), VarKind::Joint, Q0[i]);
        info.position_limits = Some((Q_MIN[i], Q_MAX[i]));
        info.velocity_limit = Some(V_MAX[i]);
        let (_, q) = g.add_variable(info);
        qs.push(q);
        // modified DH: Rx(α) Tx(a) · Rz(θ) Tz(d)
        let fixed = g.const_frame(&Isometry3::from_parts(
            Translation3::new(A[i], 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), ALPHA[i]),
        ));
        let rz = g.rot_z(q);
        let dz = g.const_vector(Vector3::new(0.0, 0.0, D[i]));
        let moving = g.frame(rz, dz);
        let step = g.frame_compose(fixed, moving);
        pose = Some(match pose {
            None => step,
            Some(f) => g.frame_compose(f, step),
        });
    }
    let flange = g.const_frame(&Isometry3::translation(0.0, 0.0, 0.107));
    let tool = g.frame_compose(pose.unwrap(), flange);
    let goal = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.45, 0.1, 0.4),
        UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.3),
    ));
    let w = g.constant(1.0);
    let w_posture = g.constant(1e-2);
    let mut task = Task::new(g);
    task.constraints.push(Constraint {
        name: "pose".into(),
        kind: ConstraintKind::Error {
            expr: tool.into(),
            gain: 4.0,
        },
        weight: w,
        priority: Priority::Soft,
        target: Target::Equal(goal.into()),
    });
    for (i, q) in qs.iter().enumerate() {
        let rest = task.graph.constant(Q0[i]);
        let e = task.graph.sub(*q, rest);
        task.constraints.push(Constraint {
            name: format!("posture{}", i + 1),
            kind: ConstraintKind::Error {
                expr: e.into(),
                gain: 1.0,
            },
            weight: w_posture,
            priority: Priority::Soft,
            target: Target::Zero,
        });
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
