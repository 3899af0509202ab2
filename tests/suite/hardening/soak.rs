//! A randomized soak through the stepper, as a robot driver uses it: a few hundred short runs
//! of a pose task on the Panda and the UR5e with random starts, goals, gains (0.5 to 50 1/s)
//! and weights (1e-2 to 1e4, orientation and position independently), and sensor faults
//! injected on the goal channel (NaN, ±inf, a value out of range). Every run must:
//! - never cross a position limit (from a start inside), never exceed a velocity limit, and
//!   never change a command faster than the acceleration limit except into or out of a failed
//!   tick (a failed tick commands exactly zero, by design);
//! - command exactly zero on every tick with a non-finite goal, naming the goal channel (a
//!   finite goal out of range may solve, within the limits, or fail naming it), and only on
//!   faulted ticks: a
//!   tick without a fault never fails, because every such problem is feasible by construction
//!   (soft rows only, with the start inside the limits);
//! - never command NaN.

use std::path::{Path, PathBuf};
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::{Value, VarId};
use tasl::runtime::{JointState, Stepper, StepperSettings};
use tasl::support::random::SplitMix64;

/// The crate's SplitMix64, so the soak is reproducible, with log-uniform draws.
struct Rng(SplitMix64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }
    fn log_uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.uniform(lo.ln(), hi.ln()).exp()
    }
}

fn soak(urdf: &str, tcp: &str, reach: f64, runs: usize, seed: u64) -> (usize, usize) {
    let root = PathBuf::from(env!("TASL_ROOT"));
    let source = format!(
        r#"robot arm = urdf("../urdf/{urdf}")
        input goal: vector = vector(0.3, 0.1, 0.2)
        param k = 4
        param wp = 1
        param wo = 1
        let tcp = arm.frame("{tcp}")
        constraint reach: error tcp.origin = goal gain k weight wp
        constraint hold: error tcp.rotation = initial_value(tcp.rotation) gain k weight wo"#
    );
    let mut rng = Rng(SplitMix64::new(seed));
    let (mut ticks, mut faulted) = (0, 0);
    let mut worst_projection: f64 = 0.0;
    let dt = 0.001;
    for run in 0..runs {
        let overrides = vec![
            ("k".to_string(), rng.log_uniform(0.5, 50.0)),
            ("wp".to_string(), rng.log_uniform(1e-2, 1e4)),
            ("wo".to_string(), rng.log_uniform(1e-2, 1e4)),
        ];
        let loaded = tasl::lang::load_source(
            Path::new("soak.task"),
            &source,
            &root.join("tasks"),
            &overrides,
        )
        .unwrap_or_else(|d| panic!("{d}"));
        let joints: Vec<VarId> = loaded.joints.iter().map(|(_, v)| *v).collect();
        let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
        let infos = ctrl.task().graph().variables().to_vec();
        let acc: Vec<f64> = joints
            .iter()
            .map(|v| {
                ctrl.task()
                    .limits()
                    .acceleration_limit(*v, &infos[v.index()])
                    .unwrap()
            })
            .collect();
        let mut s = Stepper::new(
            ctrl,
            loaded.joints.clone(),
            StepperSettings {
                max_consecutive_failures: 0,
            },
        )
        .unwrap();
        let goal = s.input("goal").unwrap();
        let mut q: Vec<f64> = joints
            .iter()
            .map(|v| {
                let (lo, hi) = infos[v.index()].position_limits.unwrap();
                rng.uniform(lo + 0.02, hi - 0.02)
            })
            .collect();
        let target = [
            rng.uniform(-reach, reach),
            rng.uniform(-reach, reach),
            rng.uniform(0.0, reach),
        ];
        // Faults on a few random ticks: NaN, +inf, -inf or 1e9 (finite, out of range).
        let faults: Vec<(usize, f64)> = (0..3)
            .map(|k| {
                let at = 20 + 60 * k + (rng.0.uniform() * 50.0) as usize;
                let v = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e9][(run + k) % 4];
                (at, v)
            })
            .collect();
        let mut prev = vec![0.0; joints.len()];
        let mut prev_failed = false;
        for k in 0..200 {
            let t = k as f64 * dt;
            let fault = faults.iter().find(|(at, _)| *at == k).map(|(_, v)| *v);
            let sample = match fault {
                Some(v) => [v, target[1], target[2]],
                None => target,
            };
            s.set_input(goal, t, Value::Vector(sample.into()));
            let step = s.step(t, JointState::positions(&q)).unwrap();
            ticks += 1;
            let cmd = s.command().to_vec();
            assert!(cmd.iter().all(|c| c.is_finite()), "run {run}, tick {k}");
            match (&step.failure, fault) {
                (Some(f), Some(_)) => {
                    faulted += 1;
                    assert!(cmd.iter().all(|c| *c == 0.0), "run {run}, tick {k}");
                    assert_eq!(f.reason.channel(), Some("goal"), "{}", f.message);
                }
                // A finite value out of range may still give a solvable QP (soft rows only):
                // then the command is held to the limits below like any other.
                (None, Some(v)) if v.is_finite() => {}
                (None, Some(v)) => panic!("run {run}, tick {k}: the fault {v} passed"),
                (Some(f), None) => {
                    panic!("run {run}, tick {k}: a feasible tick failed: {}", f.message)
                }
                (None, None) => {}
            }
            let failed = step.failure.is_some();
            for (j, v) in joints.iter().enumerate() {
                let info = &infos[v.index()];
                let v_max = info.velocity_limit.unwrap();
                // Exactly: the command is projected onto its box after the solve.
                assert!(cmd[j].abs() <= v_max, "run {run}, tick {k}, joint {j}");
                if !failed && !prev_failed {
                    let da = (cmd[j] - prev[j]).abs();
                    assert!(
                        da <= acc[j] * dt * (1.0 + 1e-9) + 1e-12,
                        "run {run}, tick {k}, joint {j}: Δq̇ {da} over {}",
                        acc[j] * dt
                    );
                }
                q[j] += dt * cmd[j];
                let (lo, hi) = info.position_limits.unwrap();
                assert!(
                    q[j] >= lo - 1e-12 && q[j] <= hi + 1e-12,
                    "run {run}, tick {k}, joint {j}: {} outside [{lo}, {hi}]",
                    q[j]
                );
            }
            prev = cmd;
            prev_failed = failed;
            s.advance(dt);
        }
        worst_projection = worst_projection.max(s.controller().max_box_projection());
    }
    // The solver's own answers lie within its tolerance of the boxes; the projection only
    // removes that (a larger value would be a solver defect hidden by the projection).
    assert!(worst_projection < 1e-6, "projection {worst_projection}");
    eprintln!("soak {urdf}: largest projection onto the velocity boxes {worst_projection:e}");
    (ticks, faulted)
}

#[test]
fn randomized_pose_runs_with_sensor_faults_keep_every_guarantee() {
    let (t1, f1) = soak("panda.urdf", "panda_hand", 0.8, 150, 21);
    let (t2, f2) = soak("ur5e.urdf", "tool0", 0.8, 150, 22);
    // Every non-finite fault was a failed tick (three faults per run, one in four finite).
    assert!(f1 + f2 >= 3 * 300 * 3 / 4, "{}", f1 + f2);
    eprintln!("soak: {} ticks, {} faulted ticks", t1 + t2, f1 + f2);
}
