//! Commands a real arm accepts: acceleration limits, braking position limits, recovery from
//! outside the limits, and singularity-robust damping (issue 8, section 1).

use std::path::{Path, PathBuf};
use tasl::control::{Controller, ControllerSettings};
use tasl::task::LimitSettings;

fn root() -> PathBuf {
    PathBuf::from(env!("TASL_ROOT"))
}

/// One simulated run: per tick the time, positions before the tick and the command.
struct Run {
    dt: f64,
    q: Vec<Vec<f64>>,
    qd: Vec<Vec<f64>>,
    failed: usize,
}

fn load(source: &str) -> tasl::lang::LoadedTask {
    tasl::lang::load_source(Path::new("test.task"), source, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{d}"))
}

/// Runs `ctrl` for `duration` at `dt` with explicit Euler on every variable.
fn simulate(ctrl: &mut Controller, duration: f64, dt: f64) -> Run {
    let n = (duration / dt).round() as usize;
    let mut run = Run {
        dt,
        q: Vec::new(),
        qd: Vec::new(),
        failed: 0,
    };
    for k in 0..n {
        run.q.push(ctrl.positions().to_vec());
        if ctrl.tick(k as f64 * dt).is_err() {
            run.failed += 1;
        }
        run.qd.push(ctrl.velocities().to_vec());
        ctrl.integrate(dt);
    }
    run
}

/// Sign flips of any joint command (both sides above `floor` in magnitude) from tick `from`.
fn sign_flips(run: &Run, from: usize, floor: f64) -> usize {
    let mut flips = 0;
    for k in from.max(1)..run.qd.len() {
        for (a, b) in run.qd[k - 1].iter().zip(&run.qd[k]) {
            if a.abs() > floor && b.abs() > floor && a.signum() != b.signum() {
                flips += 1;
            }
        }
    }
    flips
}

const UNREACHABLE: &str = r#"
robot arm = urdf("../urdf/panda.urdf") initial [0, -0.3, 0, -1.2, 0, 1.2, 0.785]
let tcp = arm.frame("panda_hand")
constraint reach: error tcp.origin = vector(2.0, 0.3, 0.4) gain 2 weight 1
"#;

fn unreachable_controller(old: bool) -> Controller {
    let mut loaded = load(UNREACHABLE);
    let mut settings = ControllerSettings::default();
    if old {
        let limits = LimitSettings {
            acceleration: false,
            ..loaded.task.limits().clone()
        };
        loaded.task.set_limits(limits).unwrap();
        settings.damping = 0.0;
    }
    Controller::new(loaded.task, &settings).unwrap()
}

#[test]
fn unreachable_target_gives_a_smooth_command() {
    let dt = 0.001;
    let old = simulate(&mut unreachable_controller(true), 4.0, dt);
    let new = simulate(&mut unreachable_controller(false), 4.0, dt);
    let last_second = (3.0 / dt) as usize;
    // Below 1e-9 rad/s a command is the solver's round-off around zero (the hand's roll
    // joint, which the target does not involve, sits at ±1e-16).
    let floor = 1e-9;
    let (old_flips, new_flips) = (
        sign_flips(&old, 0, floor),
        sign_flips(&new, last_second, floor),
    );
    eprintln!("old flips (4 s): {old_flips}, new flips (last s): {new_flips}");
    // The behaviour before: the command chatters at a stretched-out pose.
    assert!(
        old_flips > 1000,
        "the old behaviour did not chatter: {old_flips}"
    );
    assert_eq!(new.failed, 0);
    assert_eq!(new_flips, 0);
}

/// The acceleration limit of every variable (`None`: not a limited joint).
fn acceleration_limits(ctrl: &Controller) -> Vec<Option<f64>> {
    let task = ctrl.task();
    task.graph()
        .variables()
        .iter()
        .enumerate()
        .map(|(i, info)| {
            task.limits()
                .acceleration_limit(tasl::expr::VarId(i as u32), info)
        })
        .collect()
}

/// Largest `|q̇ₖ − q̇ₖ₋₁| / (a·dt)` over the run (previous command 0 at the first tick).
fn worst_acceleration_ratio(run: &Run, limits: &[Option<f64>]) -> f64 {
    let mut worst: f64 = 0.0;
    let zero = vec![0.0; limits.len()];
    for k in 0..run.qd.len() {
        let prev = if k == 0 { &zero } else { &run.qd[k - 1] };
        for (j, a) in limits.iter().enumerate() {
            if let Some(a) = a {
                let excess = (run.qd[k][j] - prev[j]).abs() - 1e-9;
                worst = worst.max(excess / (a * run.dt));
            }
        }
    }
    worst
}

#[test]
fn shipped_examples_respect_the_acceleration_limits() {
    let mut names: Vec<PathBuf> = std::fs::read_dir(root().join("tasks"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "task"))
        .collect();
    names.sort();
    assert!(names.len() >= 5);
    for path in names {
        let loaded = tasl::lang::load_task(&path, &[]).unwrap_or_else(|d| panic!("{d}"));
        let duration = loaded.duration.unwrap_or(10.0);
        let mut ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
        let limits = acceleration_limits(&ctrl);
        assert!(limits.iter().any(Option::is_some), "{}", path.display());
        let run = simulate(&mut ctrl, duration, 0.001);
        let worst = worst_acceleration_ratio(&run, &limits);
        eprintln!("{}: worst |Δq̇|/(a·dt) = {worst:.9}", path.display());
        assert!(worst <= 1.0, "{}: {worst}", path.display());
        assert_eq!(run.failed, 0, "{}", path.display());
    }
}

/// Runs a Panda whose joint 4 starts `excess` above its upper limit (−0.0698 rad) while a
/// soft constraint holds it there; returns the run and the joint's variable index.
fn outside_start(excess: f64, old: bool) -> (Run, usize, f64) {
    let hi = -0.0698;
    let q4 = hi + excess;
    let source = format!(
        r#"robot arm = urdf("../urdf/panda.urdf") initial [0, -0.785, 0, {q4}, 0, 1.571, 0.785]
        constraint hold: error arm.joint("panda_joint4") = {q4} gain 2 weight 1"#
    );
    let mut loaded = load(&source);
    let j = loaded
        .task
        .graph()
        .find_variable("panda_joint4")
        .unwrap()
        .index();
    let mut settings = ControllerSettings::default();
    if old {
        let limits = LimitSettings {
            acceleration: false,
            ..loaded.task.limits().clone()
        };
        loaded.task.set_limits(limits).unwrap();
        settings.damping = 0.0;
    }
    let mut ctrl = Controller::new(loaded.task, &settings).unwrap();
    (simulate(&mut ctrl, 1.5, 0.001), j, hi)
}

#[test]
fn a_start_outside_a_limit_recovers_at_a_bounded_speed() {
    let gain = LimitSettings::default().gain;
    for excess in [0.05, 0.5] {
        let (run, j, hi) = outside_start(excess, false);
        assert_eq!(run.failed, 0, "excess {excess}");
        let v_max = 2.175; // panda_joint4's URDF velocity limit
        let mut previous_excess = excess;
        for (q, qd) in run.q.iter().zip(&run.qd) {
            let now = q[j] - hi;
            // Never further out than before; moving back no faster than K·excess (plus the
            // recovery speed) or v_max.
            assert!(now <= previous_excess + 1e-12, "excess {excess}: {now}");
            let recovery = tasl::control::RECOVERY_SPEED;
            if now > 0.0 {
                assert!(qd[j] <= 0.0, "moving out at {}", qd[j]);
            }
            assert!(qd[j].abs() <= (gain * excess + recovery).min(v_max) + 1e-9);
            previous_excess = now.max(0.0);
        }
        let end = run.q.last().unwrap()[j];
        assert!(end <= hi + 1e-9, "excess {excess}: ends at {end}");
    }
    // 0.5 rad out is the case that used to fail every tick: the box
    // [−v_max, K (hi − q)] of the rows before was empty.
    assert!(gain * 0.5 > 2.175);
    // With acceleration limits off the position and velocity rows still never empty the box.
    let (old, _, _) = outside_start(0.5, true);
    assert_eq!(old.failed, 0);
}

/// A small deterministic generator (SplitMix64), so the randomized runs are reproducible.
pub(super) struct Rng(pub(super) u64);

impl Rng {
    pub(super) fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    pub(super) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// `runs` short runs of a reach task on `urdf`, from random starts (a third of them up to
/// 0.05 rad outside a limit) towards random targets; checks every tick's position,
/// velocity and acceleration limits. Returns the worst acceleration ratio.
fn randomized(urdf: &str, tcp: &str, reach: f64, runs: usize, seed: u64) -> f64 {
    let source = format!(
        r#"robot arm = urdf("../urdf/{urdf}")
        input goal: vector = vector(0.3, 0.1, 0.2)
        constraint reach: error arm.frame("{tcp}").origin = goal gain 4 weight 1"#
    );
    let loaded = load(&source);
    let goal = loaded.inputs[0].1;
    let joints: Vec<_> = loaded.joints.iter().map(|(_, v)| *v).collect();
    let mut ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    let limits = acceleration_limits(&ctrl);
    let infos = ctrl.task().graph().variables().to_vec();
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    for run_index in 0..runs {
        ctrl.reset_motion();
        for v in &joints {
            let (lo, hi) = infos[v.index()].position_limits.unwrap();
            let q = match run_index % 3 {
                0 if rng.next() < 0.5 => lo - rng.uniform(0.0, 0.05),
                0 => hi + rng.uniform(0.0, 0.05),
                _ => rng.uniform(lo, hi),
            };
            ctrl.set_position(*v, q);
        }
        let target = [
            rng.uniform(-reach, reach),
            rng.uniform(-reach, reach),
            rng.uniform(-reach, reach),
        ];
        ctrl.set_input(goal, tasl::expr::Value::Vector(target.into()))
            .unwrap();
        let start_excess: Vec<f64> = joints
            .iter()
            .map(|v| excess(&infos[v.index()], ctrl.positions()[v.index()]))
            .collect();
        let mut last_excess = start_excess.clone();
        let run = simulate(&mut ctrl, 0.2, 0.001);
        assert_eq!(run.failed, 0, "run {run_index}");
        for q in run
            .q
            .iter()
            .chain(std::iter::once(&ctrl.positions().to_vec()))
        {
            for (k, v) in joints.iter().enumerate() {
                let e = excess(&infos[v.index()], q[v.index()]);
                assert!(
                    e <= last_excess[k].max(0.0) + 1e-9,
                    "run {run_index}, joint {k}: excess {e} after {}",
                    last_excess[k]
                );
                last_excess[k] = e;
            }
        }
        for qd in &run.qd {
            for v in &joints {
                let v_max = infos[v.index()].velocity_limit.unwrap();
                assert!(qd[v.index()].abs() <= v_max + 1e-9, "run {run_index}");
            }
        }
        let ratio = worst_acceleration_ratio(&run, &limits);
        assert!(ratio <= 1.0, "run {run_index}: {ratio}");
        worst = worst.max(ratio);
    }
    worst
}

/// How far `q` is outside the joint's position limits (0 inside).
fn excess(info: &tasl::expr::VarInfo, q: f64) -> f64 {
    let (lo, hi) = info.position_limits.unwrap();
    (q - hi).max(lo - q).max(0.0)
}

#[test]
fn randomized_runs_respect_position_velocity_and_acceleration_limits() {
    let planar = randomized("planar_2r.urdf", "tip", 2.5, 1000, 8);
    let panda = randomized("panda.urdf", "panda_hand", 1.2, 200, 9);
    eprintln!("worst |Δq̇|/(a·dt): planar {planar:.9}, panda {panda:.9}");
}

/// A position-limit gain with K·dt > 1 would step past the limit (explicit Euler overshoots
/// by (K·dt − 1)·(q − lo) each tick); it acts as 1/dt, so the limit holds exactly. Joint 4 of
/// the Panda is driven hard at its upper limit, with acceleration limits off so the braking
/// rows do not hide the position rows.
#[test]
fn a_position_gain_above_one_over_dt_never_crosses_the_limit() {
    let task = r#"
robot arm = urdf("../urdf/panda.urdf") initial [0, -0.3, 0, -1.0, 0, 1.2, 0.785]
constraint push: error arm.joint("panda_joint4") = 1.0 gain 50 weight 1
limits gain 2000 acceleration off
"#;
    let loaded = load(task);
    let q4 = loaded
        .joints
        .iter()
        .find(|(n, _)| n == "panda_joint4")
        .map(|(_, v)| *v)
        .unwrap();
    let hi = loaded.task.graph().variables()[q4.index()]
        .position_limits
        .unwrap()
        .1;
    let settings = ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    };
    let mut ctrl = Controller::new(loaded.task, &settings).unwrap();
    let run = simulate(&mut ctrl, 1.0, 0.001);
    assert_eq!(run.failed, 0);
    let top = run.q.iter().map(|q| q[q4.index()]).fold(f64::MIN, f64::max);
    assert!(top <= hi + 1e-12, "joint 4 reached {top}, limit {hi}");
    assert!(
        top > hi - 1e-3,
        "the joint reaches its limit: {top} vs {hi}"
    );
}
