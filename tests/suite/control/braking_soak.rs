//! The braking rows are exact in discrete time: randomized Panda runs (random tool targets,
//! postures beyond the limits, gains, weights, position-limit gains up to 180 1/s, periods up
//! to 2 ms, random starts inside the limits) never cross a URDF position limit with the
//! acceleration limits on (issue 29, section 2).

use std::path::{Path, PathBuf};
use tasl::control::{Controller, ControllerSettings};
use tasl::support::random::SplitMix64;

fn root() -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
}

/// One run's worst crossing of a URDF position limit (0 when none), with its joint and tick.
#[derive(Clone, Copy, Debug, Default)]
struct Crossing {
    excess: f64,
    joint: usize,
    tick: usize,
    rows: usize,
}

/// The Panda's joint position limits (urdf/panda.urdf).
const PANDA_LIMITS: [(f64, f64); 7] = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
];

/// Runs one randomized Panda task; returns its worst crossing.
fn soak_run(rng: &mut SplitMix64) -> Crossing {
    let dt = rng.range(0.2e-3, 2e-3);
    let limit_gain = rng.range(1.0, 180.0);
    let start: Vec<f64> = PANDA_LIMITS
        .iter()
        .map(|(lo, hi)| rng.range(*lo, *hi))
        .collect();
    // A posture up to 0.5 rad beyond the limits drives joints into them.
    let posture: Vec<f64> = PANDA_LIMITS
        .iter()
        .map(|(lo, hi)| rng.range(lo - 0.5, hi + 0.5))
        .collect();
    let goal = [
        rng.range(-0.9, 0.9),
        rng.range(-0.9, 0.9),
        rng.range(-0.2, 1.2),
    ];
    let (gain, weight) = (rng.range(0.5, 20.0), 10f64.powf(rng.range(-2.0, 2.0)));
    let (posture_gain, posture_weight) = (rng.range(0.5, 20.0), 10f64.powf(rng.range(-3.0, 1.0)));
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.17}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let source = format!(
        r#"robot arm = urdf("../urdf/panda.urdf") initial [{}]
constraint reach: error arm.frame("panda_hand").origin = vector({:.17}, {:.17}, {:.17}) gain {gain:.17} weight {weight:.17}
constraint posture: error arm.joints() = [{}] gain {posture_gain:.17} weight {posture_weight:.17}
limits gain {limit_gain:.17}
"#,
        list(&start),
        goal[0],
        goal[1],
        goal[2],
        list(&posture),
    );
    let loaded =
        tasl::lang::load_source(Path::new("soak.task"), &source, &root().join("tasks"), &[])
            .unwrap_or_else(|d| panic!("{d}"));
    let joints: Vec<usize> = loaded.joints.iter().map(|(_, v)| v.index()).collect();
    let infos = loaded.task.graph().variables().to_vec();
    let limits: Vec<(f64, f64)> = joints
        .iter()
        .map(|j| infos[*j].position_limits.unwrap())
        .collect();
    let mut ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let mut worst = Crossing::default();
    let ticks = (1.0 / dt).round() as usize;
    for k in 0..ticks {
        ctrl.tick(k as f64 * dt)
            .unwrap_or_else(|e| panic!("tick {k}: {e}"));
        ctrl.integrate(dt);
        for (i, (j, (lo, hi))) in joints.iter().zip(&limits).enumerate() {
            let q = ctrl.positions()[*j];
            let excess = (q - hi).max(lo - q);
            if excess > 0.0 {
                worst.rows += 1;
                if excess > worst.excess {
                    worst = Crossing {
                        excess,
                        joint: i,
                        tick: k,
                        rows: worst.rows,
                    };
                }
            }
        }
    }
    worst
}

/// `runs` soak runs from `seed`; panics with the number of crossing runs, rows and the worst.
fn soak(runs: usize, seed: u64) {
    let mut rng = SplitMix64::new(seed);
    let (mut crossing_runs, mut rows, mut worst) = (0, 0, Crossing::default());
    for run in 0..runs {
        let c = soak_run(&mut rng);
        if c.rows > 0 {
            crossing_runs += 1;
            rows += c.rows;
            eprintln!(
                "run {run}: joint {} crosses by {:e} rad at tick {} ({} rows)",
                c.joint + 1,
                c.excess,
                c.tick,
                c.rows
            );
        }
        if c.excess > worst.excess {
            worst = c;
        }
    }
    eprintln!("{runs} runs: {crossing_runs} cross a limit, {rows} rows, worst {worst:?}");
    assert_eq!(
        crossing_runs, 0,
        "{crossing_runs} of {runs} runs cross a position limit ({rows} rows, worst {worst:?})"
    );
}

#[test]
fn randomized_panda_runs_never_cross_a_position_limit() {
    soak(300, 29);
}

/// The issue's 10⁴ runs (about ten minutes in the test profile on two cores):
/// `cargo test --locked --release never_cross_a_position_limit_in_10000 -- --ignored`.
#[test]
#[ignore]
fn randomized_panda_runs_never_cross_a_position_limit_in_10000_runs() {
    soak(10_000, 2929);
}
