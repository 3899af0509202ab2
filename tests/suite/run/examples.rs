//! `tasl run` on every example task, each outcome checked from trace.csv / summary.json, with
//! the UR5e poses recomputed from the joint columns by an independent DH kinematics.

use crate::run_common::*;
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

fn task(name: &str) -> std::path::PathBuf {
    root().join("tasks").join(name)
}

/// Runs a task, asserts exit code 0, returns (trace, summary).
fn run_ok(name: &str, dir: &Path, extra: &[&str]) -> (Trace, serde_json::Value) {
    let out = tasl_run(&task(name), dir, extra);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "{name}: exit {:?}\n{stderr}",
        out.status.code()
    );
    let s = summary(dir);
    assert_eq!(s["solver_failures"], 0, "{name}: {s}");
    let t = Trace::read(dir);
    assert_eq!(s["ticks"].as_u64().unwrap() as usize, t.rows.len());
    assert!(s["tick_us"]["median"].as_f64().unwrap() > 0.0);
    (t, s)
}

/// `param NAME = VALUE` defaults of a task file (for predictions of a run without `--set`).
fn param(name: &str, file: &str) -> f64 {
    let text = std::fs::read_to_string(task(file)).unwrap();
    text.lines()
        .find_map(|l| {
            let rest = l.trim().strip_prefix("param ")?;
            let (n, v) = rest.split_once('=')?;
            (n.trim() == name).then(|| v.split('#').next().unwrap().trim().parse().unwrap())
        })
        .unwrap_or_else(|| panic!("no param {name} in {file}"))
}

fn tool_down() -> Matrix3<f64> {
    // rot_x(π) · rot_z(−π/2)
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
}

#[test]
fn move_to_pose_reaches_the_goal() {
    let dir = tempfile::tempdir().unwrap();
    let (px, py, pz, yaw) = (-0.3, 0.2, 0.3, 0.3);
    let (t, s) = run_ok(
        "move_to_pose.task",
        dir.path(),
        &[
            "--set", "px=-0.3", "--set", "py=0.2", "--set", "pz=0.3", "--set", "yaw=0.3",
        ],
    );
    assert_eq!(s["stop_reason"], "monitor:reached");
    let last = t.rows.len() - 1;
    let (r, p) = ur5e_tcp(&t.q(last, &UR5E_JOINTS));
    let perr = (p - Vector3::new(px, py, pz)).norm();
    let rerr = rotation_angle(&(rot_z(yaw) * tool_down()), &r);
    assert!(perr < 1e-3, "position error {perr} m");
    assert!(rerr < 1e-3, "orientation error {rerr} rad");
    // The monitor's threshold is far tighter than the test's.
    assert!(perr < 2e-5 && rerr < 2e-5, "{perr} {rerr}");
    // The tcp_pose output agrees with the DH kinematics on every 100th row.
    for i in (0..t.rows.len()).step_by(100) {
        let (r, p) = ur5e_tcp(&t.q(i, &UR5E_JOINTS));
        let row = |c: &str| -> f64 { t.rows[i][t.col(c)].parse().unwrap() };
        let po = Vector3::new(row("tcp_pose.x"), row("tcp_pose.y"), row("tcp_pose.z"));
        assert!((po - p).norm() < 1e-9, "row {i}: {po} vs {p}");
        let rv = Vector3::new(row("tcp_pose.rx"), row("tcp_pose.ry"), row("tcp_pose.rz"));
        let ro = nalgebra::Rotation3::from_scaled_axis(rv);
        // Includes the start pose, a rotation by almost exactly π, where the log map must
        // take the axis from the symmetric part.
        let tol = 1e-9;
        let err = rotation_angle(ro.matrix(), &r);
        assert!(
            err < tol,
            "row {i}: rotation differs by {err} rad (|rv| = {})",
            rv.norm()
        );
    }
}

#[test]
fn circle_is_tracked_while_s_advances() {
    let dir = tempfile::tempdir().unwrap();
    let (cx, cy, cz, r, omega) = (-0.5, -0.15, 0.32, 0.07, 1.0);
    let (t, s) = run_ok(
        "circle.task",
        dir.path(),
        &[
            "--set",
            "cx=-0.5",
            "--set",
            "cy=-0.15",
            "--set",
            "cz=0.32",
            "--set",
            "r=0.07",
            "--set",
            "omega=1.0",
            "--duration",
            "7",
        ],
    );
    assert_eq!(s["stop_reason"], "duration");
    let time = t.series("time");
    let sv = t.series("s");
    let mut worst: f64 = 0.0;
    for i in 0..t.rows.len() {
        if time[i] < 1.0 {
            continue; // settling: the start pose is off the circle
        }
        let (_, p) = ur5e_tcp(&t.q(i, &UR5E_JOINTS));
        let c = Vector3::new(cx + r * sv[i].cos(), cy + r * sv[i].sin(), cz);
        worst = worst.max((p - c).norm());
    }
    assert!(worst < 2e-3, "tracking error {worst} m after settling");
    // s advances at the commanded rate (the velocity constraint is met exactly when feasible).
    for w in sv.windows(2) {
        assert!(w[1] > w[0]);
    }
    let expect = omega * time.last().unwrap();
    assert!(
        (sv.last().unwrap() - expect).abs() < 1e-3 * expect,
        "s = {:?}",
        sv.last()
    );
    // More than a full turn.
    assert!(*sv.last().unwrap() > 2.0 * std::f64::consts::PI);
}

#[test]
fn laser_distance_stays_in_its_band() {
    let dir = tempfile::tempdir().unwrap();
    let (h, lo, hi) = (0.1, 0.2, 0.3);
    let (t, s) = run_ok("laser_band.task", dir.path(), &[]);
    assert_eq!(param("h", "laser_band.task"), h);
    assert_eq!(param("lo", "laser_band.task"), lo);
    assert_eq!(param("hi", "laser_band.task"), hi);
    assert_eq!(s["stop_reason"], "duration");
    let out = t.series("distance");
    let mut d = Vec::new();
    for (i, out_i) in out.iter().enumerate() {
        let (r, p) = ur5e_tcp(&t.q(i, &UR5E_JOINTS));
        let beam = r * Vector3::z();
        let di = (p.z - h) / (-beam.z);
        assert!(
            (di - out_i).abs() < 1e-9,
            "row {i}: output {out_i} vs DH {di}"
        );
        d.push(di);
    }
    let first = d
        .iter()
        .position(|&x| (lo..=hi).contains(&x))
        .expect("enters the band");
    let tol = 1e-4;
    for (i, &x) in d.iter().enumerate().skip(first) {
        assert!(
            x >= lo - tol && x <= hi + tol,
            "row {i}: distance {x} outside [{lo}, {hi}]"
        );
    }
    // The band is what limits the motion: both edges are reached.
    let (mn, mx) = d[first..]
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(mx > hi - 2e-3, "max distance {mx}");
    assert!(mn < lo + 2e-3, "min distance {mn}");
}

fn weighted_height(dir: &Path, extra: &[&str]) -> f64 {
    let (t, s) = run_ok("weights.task", dir, extra);
    assert_eq!(s["stop_reason"], "duration");
    let (_, p) = ur5e_tcp(&t.q(t.rows.len() - 1, &UR5E_JOINTS));
    assert!((p.z - t.last("height")).abs() < 1e-9);
    p.z
}

#[test]
fn weights_set_the_compromise_and_set_overrides_change_it() {
    let f = "weights.task";
    let (a, b, w1, w2) = (param("a", f), param("b", f), param("w1", f), param("w2", f));
    let dir = tempfile::tempdir().unwrap();
    let z = weighted_height(dir.path(), &[]);
    let predicted = (w1 * a + w2 * b) / (w1 + w2);
    assert!(
        (z - predicted).abs() < 1e-4,
        "height {z}, predicted {predicted}"
    );

    // `--set` changes the outcome to the new prediction.
    let dir2 = tempfile::tempdir().unwrap();
    let z2 = weighted_height(dir2.path(), &["--set", "w1=1", "--set", "w2=4"]);
    let predicted2 = (a + 4.0 * b) / 5.0;
    assert!(
        (z2 - predicted2).abs() < 1e-4,
        "height {z2}, predicted {predicted2}"
    );
    assert!((z2 - z).abs() > 0.05);
}

#[test]
fn joint_limits_hold_on_every_tick() {
    let dir = tempfile::tempdir().unwrap();
    let (t, s) = run_ok("joint_limits.task", dir.path(), &[]);
    assert_eq!(s["stop_reason"], "duration");
    let robot = urdf_rs::read_file(root().join("urdf/panda.urdf")).unwrap();
    let limit = |j: &str| {
        let l = &robot.joints.iter().find(|x| x.name == j).unwrap().limit;
        (l.lower, l.upper)
    };
    let (_, hi4) = limit("panda_joint4");
    let (lo6, _) = limit("panda_joint6");
    let q4 = t.series("q.panda_joint4");
    let q6 = t.series("q.panda_joint6");
    for i in 0..q4.len() {
        assert!(
            q4[i] <= hi4 + 1e-9,
            "row {i}: joint 4 at {} past {hi4}",
            q4[i]
        );
        assert!(
            q6[i] >= lo6 - 1e-9,
            "row {i}: joint 6 at {} past {lo6}",
            q6[i]
        );
    }
    // The pulls are active: both joints end pressed against their limits.
    assert!(hi4 - q4.last().unwrap() < 1e-3, "{:?}", q4.last());
    assert!(q6.last().unwrap() - lo6 < 1e-3, "{:?}", q6.last());
}

#[test]
fn litmus_seed002_runs_to_its_exit_monitor() {
    let dir = tempfile::tempdir().unwrap();
    let (t, s) = run_ok("litmus_seed002.task", dir.path(), &[]);
    assert_eq!(s["stop_reason"], "monitor:finished");
    let xi = t.series("xi");
    assert!(*xi.last().unwrap() > 0.999, "xi = {:?}", xi.last());
    assert!(xi[0].abs() < 1e-12);
    // ξ never decreases (its velocity is bounded to [0, 0.5]).
    for w in xi.windows(2) {
        assert!(w[1] >= w[0] - 1e-12);
    }
    // The output copy of ξ is written under its prefixed name.
    assert_eq!(t.series("out.xi"), xi);
}

#[test]
fn litmus_with_learned_model_reaches_the_vision_contact_point() {
    // Constraints 1-3 and 5 of seed 002 with the traPPCA model learned from tasks/demos:
    // constraint 1 moves the latent variables until p_f(1, χ) is the contact point p*, and
    // constraint 3 makes the tcp follow p_f(ξ, χ), so at ξ = 1 the tcp is at p* (world frame,
    // checked with the independent DH kinematics).
    let dir = tempfile::tempdir().unwrap();
    let (t, s) = run_ok("litmus_learned.task", dir.path(), &[]);
    assert_eq!(s["stop_reason"], "monitor:finished");
    assert_eq!(s["solver_failures"], 0);
    let xi = t.series("xi");
    assert!(*xi.last().unwrap() > 0.999);
    for w in xi.windows(2) {
        assert!(w[1] >= w[0] - 1e-12, "ξ decreased");
    }
    let last = t.rows.len() - 1;
    let (_, p) = ur5e_tcp(&t.q(last, &UR5E_JOINTS));
    let p_star = Vector3::new(-0.62, 0.0, 0.12);
    // Tracking lags the generator by K3⁻¹·ṗ_f (a few mm at most at ξ̇ ≈ 0.25/s); 5 mm bound.
    assert!((p - p_star).norm() < 5e-3, "tcp ends at {p}, p* = {p_star}");
    // The latent variables moved: the mean demonstration does not end at p*.
    let chi0 = t.series("chi[0]");
    assert!(chi0.last().unwrap().abs() > 1e-3);
    // The generated contact point converged (time constant 1/k1 = 67 ms).
    let ce = t.series("contact_error");
    assert!(
        ce[0] > 1e-2 && *ce.last().unwrap() < 1e-4,
        "{} -> {}",
        ce[0],
        ce.last().unwrap()
    );
}

const PANDA_JOINTS: [&str; 7] = [
    "panda_joint1",
    "panda_joint2",
    "panda_joint3",
    "panda_joint4",
    "panda_joint5",
    "panda_joint6",
    "panda_joint7",
];

/// Geometric Jacobian of Franka's DH tool pose by central differences (linear rows, then the
/// rotation vector of R(q + h)·R(q − h)ᵀ over 2h).
fn panda_dh_jacobian(q: &[f64]) -> nalgebra::DMatrix<f64> {
    let h = 1e-6;
    let mut j = nalgebra::DMatrix::zeros(6, 7);
    for k in 0..7 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[k] += h;
        qm[k] -= h;
        let ((rp, pp), (rm, pm)) = (panda_tcp(&qp), panda_tcp(&qm));
        let w = nalgebra::Rotation3::from_matrix_unchecked(rp * rm.transpose()).scaled_axis();
        let col = (pp - pm) / (2.0 * h);
        for r in 0..3 {
            j[(r, k)] = col[r];
            j[(3 + r, k)] = w[r] / (2.0 * h);
        }
    }
    j
}

/// Redundancy resolution: the hard pose constraint keeps the tool where it started (checked
/// with Franka's DH parameters, not the engine's kinematics) while the weak posture moves the
/// arm along its self-motion. The run ends near the constrained optimum of the posture: the
/// gradient q − home has almost no component along the self-motion direction (the null space
/// of the DH Jacobian), though it started with a large one.
#[test]
fn redundancy_holds_the_tool_and_optimizes_the_posture() {
    let dir = tempfile::tempdir().unwrap();
    let (t, s) = run_ok("redundancy.task", dir.path(), &[]);
    assert_eq!(s["stop_reason"], "duration");
    let home = [0.8, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let (r0, p0) = panda_tcp(&t.q(0, &PANDA_JOINTS));
    for i in 0..t.rows.len() {
        let (r, p) = panda_tcp(&t.q(i, &PANDA_JOINTS));
        let (dp, dr) = ((p - p0).norm(), rotation_angle(&r, &r0));
        assert!(
            dp < 1e-5 && dr < 1e-5,
            "row {i}: tool moved {dp} m, {dr} rad"
        );
    }
    let along_self_motion = |q: &[f64]| {
        let j = panda_dh_jacobian(q);
        let eig = nalgebra::SymmetricEigen::new(j.transpose() * &j);
        let k = eig.eigenvalues.imin();
        let n = eig.eigenvectors.column(k);
        let g = nalgebra::DVector::from_iterator(7, q.iter().zip(home).map(|(a, b)| a - b));
        (n.dot(&g).abs(), g.norm())
    };
    let (start, g0) = along_self_motion(&t.q(0, &PANDA_JOINTS));
    let (end, g1) = along_self_motion(&t.q(t.rows.len() - 1, &PANDA_JOINTS));
    eprintln!("posture gradient along the self-motion: {start:.4} -> {end:.4}; |q - home| {g0:.4} -> {g1:.4}");
    assert!(
        start > 0.3 * g0,
        "the posture must start off its optimum: {start} of {g0}"
    );
    assert!(
        end < 0.02 * g1,
        "not at the constrained optimum: {end} of {g1}"
    );
    assert!(g1 < 0.8 * g0, "the posture error must drop: {g0} -> {g1}");
}
