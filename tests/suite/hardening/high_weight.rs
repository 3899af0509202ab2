//! A task of soft rows and box bounds only is feasible by construction: at any weight, on
//! either solver, no tick may fail. Reported: Clarabel stopped short (MaxIterations or
//! InsufficientProgress) on up to 914 of 1,001 ticks with a pose weight of 100.

use crate::run_common::root;
use std::path::Path;
use tasl::control::{Controller, ControllerSettings};
use tasl::solver::{SolverKind, SolverSettings};

/// A Panda pose goal at `weight` and a posture at 1e-3, from a start far from both.
fn task(weight: f64, goal: [f64; 3]) -> tasl::lang::LoadedTask {
    let src = format!(
        "robot arm = urdf(\"{}\") initial [0.1, -0.4, 0.2, -2.2, 0.1, 1.9, 0.7]\n\
         let tcp = arm.frame(\"panda_hand\")\n\
         let goal = frame(rot_x(pi) * rot_z(0.3), vector({}, {}, {}))\n\
         constraint reach: error tcp = goal gain 10 weight {weight}\n\
         constraint posture: error arm.joints() = [0, -0.6, 0, -2.2, 0, 1.6, 0.8] gain 1 weight 1e-3\n",
        root().join("urdf/panda.urdf").display(),
        goal[0],
        goal[1],
        goal[2]
    );
    tasl::lang::load_source(Path::new("weight.task"), &src, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)))
}

/// 1,001 ticks at 1 kHz per case (weights 1e2, 1e4 and 1e6; three goals, one out of reach),
/// each on Clarabel alone and on the default fast path: every tick solves.
#[test]
fn soft_only_tasks_never_fail_at_high_weights() {
    let goals = [[0.45, 0.2, 0.35], [0.3, -0.4, 0.6], [1.5, 0.0, 0.4]];
    for backend in [SolverKind::Clarabel, SolverKind::Fast] {
        let settings = ControllerSettings {
            solver: SolverSettings {
                backend,
                ..SolverSettings::default()
            },
            ..ControllerSettings::default()
        };
        for weight in [1e2, 1e4, 1e6] {
            for goal in goals {
                let loaded = task(weight, goal);
                let joints: Vec<_> = loaded.joints.iter().map(|(_, v)| *v).collect();
                let mut ctrl = Controller::new(loaded.task, &settings).unwrap();
                let dt = 0.001;
                for k in 0..=1000 {
                    ctrl.tick(k as f64 * dt).unwrap_or_else(|e| {
                        panic!("{backend:?}, weight {weight}, goal {goal:?}, tick {k}: {e}")
                    });
                    for j in &joints {
                        let q = ctrl.positions()[j.index()] + dt * ctrl.velocities()[j.index()];
                        ctrl.set_position(*j, q);
                    }
                }
            }
        }
    }
}
