//! The singularity-robust damping (issue 29, section 1): exact where the task is well posed,
//! smooth where it is not, each on several arms.
//!
//! - Well-conditioned pose tasks decay as `e₀·exp(−K t)` (the error from an independent
//!   forward kinematics, [`super::arms`]), and a tool spinning about the base z axis holds its
//!   origin.
//! - Unreachable targets give a command without sign flips once the arm has stopped.
//! - A path through a wrist singularity is followed with bounded, continuous joint speeds.

use super::arms::{arm, frame_literal, list, load, pose_error, vector_literal, Arm};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use tasl::control::{Controller, ControllerSettings};

const DT: f64 = 1e-3;

/// The controller of `source` with `settings`.
fn controller(source: &str, settings: &ControllerSettings) -> Controller {
    Controller::new(load(source).task, settings).unwrap()
}

/// The damping off (what the tests compare against to show they can fail).
fn undamped() -> ControllerSettings {
    ControllerSettings {
        damping: 0.0,
        ..ControllerSettings::default()
    }
}

/// Runs `ctrl` for `duration` with explicit Euler; per tick the positions before it and the
/// command. Panics on a failed tick.
fn simulate(ctrl: &mut Controller, duration: f64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n = (duration / DT).round() as usize;
    let (mut q, mut qd) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for k in 0..n {
        q.push(ctrl.positions().to_vec());
        ctrl.tick(k as f64 * DT)
            .unwrap_or_else(|e| panic!("tick {k}: {e}"));
        qd.push(ctrl.velocities().to_vec());
        ctrl.integrate(DT);
    }
    (q, qd)
}

// ---- Well-conditioned: the exponential ----

const GAIN: f64 = 3.0;

/// A pose goal 15 cm and 0.35 rad from the start.
fn nearby_goal(a: &Arm) -> Isometry3<f64> {
    let start = a.fk(a.start);
    Isometry3::from_parts(
        Translation3::from(start.translation.vector + Vector3::new(0.1, -0.08, 0.08)),
        UnitQuaternion::from_scaled_axis(Vector3::new(0.2, 0.25, -0.15)) * start.rotation,
    )
}

/// The largest `‖e(t) − e₀ exp(−K t)‖ / ‖e₀‖` over 3 s of a pose task with gain 3 from
/// the arm's start to [`nearby_goal`], acceleration limits off (eTaSL's instantaneous
/// response), and the same at t = 3 s relative to `‖e₀‖ exp(−3K)`.
fn exponential_deviation(a: &Arm, settings: &ControllerSettings) -> (f64, f64) {
    let goal = nearby_goal(a);
    let source = format!(
        "robot arm = urdf(\"{}\") initial [{}]\nlimits acceleration off\n\
         constraint pose: error arm.frame(\"{}\") = {} gain {GAIN}\n",
        a.task_path(),
        list(a.start),
        a.tcp,
        frame_literal(&goal)
    );
    let mut ctrl = controller(&source, settings);
    let (q, _) = simulate(&mut ctrl, 3.0);
    let e0 = pose_error(&a.fk(&q[0]), &goal);
    let mut worst: f64 = 0.0;
    let mut last = 0.0;
    for (k, q) in q.iter().enumerate() {
        let decay = (-GAIN * k as f64 * DT).exp();
        let miss = (pose_error(&a.fk(q), &goal) - &e0 * decay).norm();
        worst = worst.max(miss / e0.norm());
        last = miss / (e0.norm() * decay);
    }
    (worst, last)
}

#[test]
fn well_conditioned_pose_tasks_decay_as_the_exponential() {
    let mut failures: Vec<String> = Vec::new();
    for name in ["ur5e", "ur10e", "panda", "iiwa14"] {
        let a = arm(name);
        let (damped, damped_end) = exponential_deviation(&a, &ControllerSettings::default());
        let (free, free_end) = exponential_deviation(&a, &undamped());
        eprintln!(
            "{name}: worst deviation / ‖e₀‖ {damped:.2e} (undamped {free:.2e}); \
             at 3 s relative {damped_end:.2e} (undamped {free_end:.2e})"
        );
        failures.extend((damped > 5e-3).then(|| format!("{name}: {damped}")));
    }
    assert!(failures.is_empty(), "{failures:?}");
}

// ---- Well-conditioned: the spin ----

/// The largest distance of the tool's origin from where it started over 4 s of a spin at
/// 0.5 rad/s about the base z axis (the rotation target `rot_z(0.5 t) R₀`, fed forward),
/// acceleration limits off.
fn spin_drift(a: &Arm, settings: &ControllerSettings) -> f64 {
    let start = a.fk(a.start);
    let r0 = Isometry3::from_parts(Translation3::identity(), start.rotation);
    let source = format!(
        "robot arm = urdf(\"{}\") initial [{}]\nlimits acceleration off\n\
         let tool = arm.frame(\"{}\")\n\
         constraint hold: error origin(tool) = {} gain 20\n\
         constraint spin: error rotation(tool) = rot_z(0.5 * time) * rotation({}) gain 10\n",
        a.task_path(),
        list(a.start),
        a.tcp,
        vector_literal(&start.translation.vector),
        frame_literal(&r0)
    );
    let mut ctrl = controller(&source, settings);
    let (q, _) = simulate(&mut ctrl, 4.0);
    // The spin happens: the tool turned by 2 rad about z.
    let end = a.fk(q.last().unwrap());
    let turned = (end.rotation * start.rotation.inverse()).scaled_axis();
    assert!(
        (turned.z - 0.5 * (4.0 - DT)).abs() < 1e-3,
        "{}: {turned}",
        a.name
    );
    q.iter()
        .map(|q| (a.fk(q).translation.vector - start.translation.vector).norm())
        .fold(0.0, f64::max)
}

#[test]
fn a_spinning_tool_holds_its_origin() {
    let mut failures: Vec<String> = Vec::new();
    for name in ["ur5e", "ur10e", "panda"] {
        let a = arm(name);
        let damped = spin_drift(&a, &ControllerSettings::default());
        let free = spin_drift(&a, &undamped());
        eprintln!("{name}: origin drift {damped:.2e} m (undamped {free:.2e} m)");
        failures.extend((damped > 1e-5).then(|| format!("{name}: {damped}")));
    }
    assert!(failures.is_empty(), "{failures:?}");
}

// ---- Unreachable: no chattering ----

/// Sign flips of any joint command (both sides above `floor` in magnitude) from tick `from`.
fn sign_flips(qd: &[Vec<f64>], from: usize, floor: f64) -> usize {
    let mut flips = 0;
    for k in from.max(1)..qd.len() {
        for (a, b) in qd[k - 1].iter().zip(&qd[k]) {
            if a.abs() > floor && b.abs() > floor && a.signum() != b.signum() {
                flips += 1;
            }
        }
    }
    flips
}

/// A position target `distance` m from the base, out of reach, for 4 s: the sign flips in
/// the whole run and in its last second.
fn unreachable_flips(
    a: &Arm,
    distance: f64,
    settings: &ControllerSettings,
    acc: bool,
) -> [usize; 2] {
    let target = Vector3::new(0.8, 0.3, 0.4).normalize() * distance;
    let source = format!(
        "robot arm = urdf(\"{}\") initial [{}]\nlimits acceleration {}\n\
         constraint reach: error origin(arm.frame(\"{}\")) = {} gain 2\n",
        a.task_path(),
        list(a.start),
        if acc { "on" } else { "off" },
        a.tcp,
        vector_literal(&target)
    );
    let mut ctrl = controller(&source, settings);
    let (_, qd) = simulate(&mut ctrl, 4.0);
    // Both sides above 1e-3 rad/s: a command that passes smoothly through zero (a joint
    // reversing slowly as the arm creeps towards the stretched pose) changes by far less per
    // tick; a chattering one by up to its whole range.
    [sign_flips(&qd, 0, 1e-3), sign_flips(&qd, 3000, 1e-3)]
}

#[test]
fn unreachable_targets_give_a_smooth_command() {
    let mut failures: Vec<String> = Vec::new();
    for (name, distance) in [
        ("panda", 2.0),
        ("ur5e", 1.6),
        ("ur10e", 2.5),
        ("iiwa14", 2.0),
    ] {
        let a = arm(name);
        let damped = unreachable_flips(&a, distance, &ControllerSettings::default(), false);
        let with_acc = unreachable_flips(&a, distance, &ControllerSettings::default(), true);
        let free = unreachable_flips(&a, distance, &undamped(), false);
        eprintln!(
            "{name}: sign flips (whole run, last second): damped {damped:?}, damped with \
             acceleration limits {with_acc:?}, undamped {free:?}"
        );
        failures.extend((damped[1] + with_acc[1] > 0).then(|| name.to_string()));
        // The behaviour without the damping: the command chatters.
        failures.extend((free[1] < 1000).then(|| format!("{name}: undamped {free:?}")));
    }
    assert!(failures.is_empty(), "{failures:?}");
}

// ---- Singular: through a wrist singularity ----

/// A singular configuration of the arm's tool pose (for the seven-joint arms with joint 3
/// held, see [`crossing_source`]), and a direction of a straight line through its tool
/// position (chosen by a search over directions; [`crossing_source`] checks that the pose is
/// singular, and the undamped runs show the speeds growing as the line passes it).
fn wrist_singular(a: &Arm) -> (Vec<f64>, Vector3<f64>) {
    let (q, d) = match a.name {
        // Wrist 2 at 0: wrists 1 and 3 parallel to the shoulder and elbow.
        "ur5e" => (
            vec![0.3, -1.2, 1.4, -1.8, 0.0, 0.4],
            [-0.8108305, 0.41030837, 0.41737388],
        ),
        "ur10e" => (
            vec![0.3, -1.2, 1.4, -1.8, 0.0, 0.4],
            [0.68738859, 0.5287039, -0.49796497],
        ),
        // Joints 5 and 7 collinear.
        "iiwa14" => (
            vec![0.2, 0.6, -0.2, -1.3, 0.3, 0.0, 0.2],
            [0.92917904, -0.05897759, -0.36489444],
        ),
        // Joint 3 held, the offset wrist loses a direction at q6 = 3.3643.
        "panda" => (
            vec![0.0, -0.3, 0.0, -2.0, 1.5, 3.3643185160634745, 0.8],
            [0.78310748, 0.11267543, 0.61159375],
        ),
        _ => panic!("no wrist singularity for {}", a.name),
    };
    (q, Vector3::from(d).normalize())
}

/// The smallest singular value of the tool's 6 × n Jacobian at `q`, with joint `held` (if
/// any) as a seventh row.
fn smallest_singular_value(a: &Arm, q: &[f64], held: Option<usize>) -> f64 {
    let mut j = a.jacobian(q);
    if let Some(h) = held {
        j = j.insert_row(6, 0.0);
        j[(6, h)] = 1.0;
    }
    j.singular_values().min()
}

/// The tool at constant orientation on a straight line through the singular pose at
/// `speed` m/s, reached at t = [`LEAD`]; the task follows it with gain 10 and the line's velocity
/// fed forward, from the configuration on it at t = 0 (seven-joint arms hold joint 3 with a
/// soft row, which makes them six-joint arms).
fn crossing_source(a: &Arm, speed: f64) -> String {
    let (qs, direction) = wrist_singular(a);
    let held = (a.dof() == 7).then_some(2);
    let sigma = smallest_singular_value(a, &qs, held);
    assert!(
        sigma < 1e-6,
        "{}: σ_min {sigma} at the singular pose",
        a.name
    );
    let v = direction * speed;
    let singular = a.fk(&qs);
    let start = Isometry3::from_parts(
        Translation3::from(singular.translation.vector - LEAD * v),
        singular.rotation,
    );
    // Seeded off the singular pose, on one side of the wrist.
    let seed_offset = if a.name == "panda" { -0.3 } else { 0.3 };
    let seed: Vec<f64> = qs
        .iter()
        .enumerate()
        .map(|(i, q)| q + if i + 2 == a.dof() { seed_offset } else { 0.0 })
        .collect();
    let q0 = a.ik(&start, &seed, held);
    let r_s = Isometry3::from_parts(Translation3::identity(), singular.rotation);
    let mut source = format!(
        "robot arm = urdf(\"{}\") initial [{}]\nlimits acceleration off\n\
         let tool = arm.frame(\"{}\")\n\
         constraint path: error tool = frame(rotation({}), {} + {} * (time - {LEAD})) gain 10\n",
        a.task_path(),
        list(&q0),
        a.tcp,
        frame_literal(&r_s),
        vector_literal(&singular.translation.vector),
        vector_literal(&v),
    );
    if let Some(h) = held {
        source += &format!(
            "constraint held: error arm.joints()[{h}] = {:.17} gain 10\n",
            q0[h]
        );
    }
    source
}

/// Time (s) at which the path passes the singular pose.
const LEAD: f64 = 1.0;

/// What a run through the singularity shows.
struct Crossing {
    /// The largest `‖q̇‖ / ‖r‖`: joint speed over the speed the rows ask for (`r` from an
    /// independent forward kinematics: the path's velocity less the gain times the error).
    gain: f64,
    /// The largest joint speed (rad/s).
    speed: f64,
    /// The largest change of a joint's command in one tick (rad/s).
    jump: f64,
}

/// A run of 2 s along the path through the singularity at 0.1 m/s, over the ticks of
/// `window`.
fn crossing(a: &Arm, settings: &ControllerSettings, window: std::ops::Range<usize>) -> Crossing {
    let source = crossing_source(a, 0.1);
    let mut ctrl = controller(&source, settings);
    let (q, qd) = simulate(&mut ctrl, 2.0 * LEAD);
    let (qs, direction) = wrist_singular(a);
    let singular = a.fk(&qs);
    let v = direction * 0.1;
    let path = |t: f64| {
        Isometry3::from_parts(
            Translation3::from(singular.translation.vector + v * (t - LEAD)),
            singular.rotation,
        )
    };
    let held = (a.dof() == 7).then_some(2);
    let mut c = Crossing {
        gain: 0.0,
        speed: 0.0,
        jump: 0.0,
    };
    for k in window {
        let e = pose_error(&a.fk(&q[k]), &path(k as f64 * DT));
        let mut r: Vec<f64> = (0..6)
            .map(|i| if i < 3 { v[i] } else { 0.0 } - 10.0 * e[i])
            .collect();
        if let Some(h) = held {
            r.push(-10.0 * (q[k][h] - q[0][h]));
        }
        let norm = |x: &[f64]| x.iter().map(|x| x * x).sum::<f64>().sqrt();
        c.gain = c.gain.max(norm(&qd[k]) / norm(&r));
        c.speed = c.speed.max(qd[k].iter().fold(0.0, |m, v| m.max(v.abs())));
        let jump = qd[k].iter().zip(&qd[k - 1]).map(|(a, b)| (a - b).abs());
        c.jump = c.jump.max(jump.fold(0.0, f64::max));
    }
    c
}

#[test]
fn a_path_through_a_wrist_singularity_keeps_the_joint_speeds_bounded() {
    let mut failures: Vec<String> = Vec::new();
    let eps = ControllerSettings::default().damping_threshold;
    // Half a second either side of the singular pose, and the whole run after its start.
    let (near, all) = (500..1500, 100..2000);
    for name in ["ur5e", "ur10e", "iiwa14", "panda"] {
        let a = arm(name);
        let (c, whole) = (
            crossing(&a, &ControllerSettings::default(), near.clone()),
            crossing(&a, &ControllerSettings::default(), all.clone()),
        );
        let free = crossing(&a, &undamped(), near.clone());
        eprintln!(
            "{name}: within 0.5 s of the singular pose largest ‖q̇‖/‖r‖ {:.1}, joint speed {:.3} \
             rad/s, change per tick {:.2e} rad/s (undamped {:.1}, {:.3}, {:.2e}); over the run \
             ‖q̇‖/‖r‖ {:.1} (bound 1/ε = {:.0})",
            c.gain,
            c.speed,
            c.jump,
            free.gain,
            free.speed,
            free.jump,
            whole.gain,
            1.0 / eps,
        );
        let v_max = a.limits().iter().map(|l| l.2).fold(f64::INFINITY, f64::min);
        // The filter's gain from demand to joint speed is at most 1/ε in every direction
        // (σ/(σ² + ν(σ)) peaks at σ = ε), where the undamped one grows as 1/σ.
        if whole.gain > 1.0 / eps || c.speed > 0.5 * v_max {
            failures.push(format!("{name}: gain {} speed {}", whole.gain, c.speed));
        }
        // Continuous through the crossing (below 2 rad/s² of joint acceleration), and at most
        // half the largest change of the undamped command.
        if c.jump > 2e-3 || c.jump > 0.5 * free.jump {
            failures.push(format!(
                "{name}: change {} (undamped {})",
                c.jump, free.jump
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
