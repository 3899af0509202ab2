//! tasks/admittance.task (eq. 3, M_d ë + D_d ė + K_d e = F_ext − F_r) against the closed-form
//! step response of the mass-spring-damper, with F_r stepped by a stream file and F_ext
//! stepped by a replayed sensor.

use crate::run_common::{root, tasl_run, Trace};
use std::path::Path;

const M: f64 = 2.0;
const K: f64 = 200.0;

/// The tcp pose at the task's initial configuration: position and rotation vector.
pub fn start_pose(dir: &Path) -> ([f64; 3], [f64; 3]) {
    let out = tasl_run(
        Path::new("tasks/admittance.task"),
        dir,
        &["--duration", "0.002", "-q"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t = Trace::read(dir);
    let v = |c: &str| t.series(c)[0];
    (
        [v("tcp.x"), v("tcp.y"), v("tcp.z")],
        [v("tcp.rx"), v("tcp.ry"), v("tcp.rz")],
    )
}

/// Step response of M ë + D ė + K e = F·1(t), e(0) = ė(0) = 0.
fn step_response(f: f64, d: f64, t: f64) -> f64 {
    if t < 0.0 {
        return 0.0;
    }
    let wn = (K / M).sqrt();
    let zeta = d / (2.0 * (K * M).sqrt());
    let decay = if zeta < 1.0 {
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        (-zeta * wn * t).exp()
            * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin())
    } else {
        assert!((zeta - 1.0).abs() < 1e-12, "only ζ ≤ 1 here");
        (1.0 + wn * t) * (-wn * t).exp()
    };
    f / K * (1.0 - decay)
}

fn quaternion(rv: [f64; 3]) -> [f64; 4] {
    let q = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(rv));
    [q.i, q.j, q.k, q.w]
}

/// Largest deviation of the feature e and of the tcp's displacement from the closed form,
/// per axis, with `force(axis)` the step of F_ext − F_r at `t_step`.
fn deviation(
    dir: &Path,
    p0: [f64; 3],
    d: f64,
    t_step: f64,
    force: &dyn Fn(&Trace, usize) -> f64,
) -> (f64, f64) {
    let t = Trace::read(dir);
    let time = t.series("time");
    let (mut feature, mut tcp) = (0.0f64, 0.0f64);
    for (axis, name) in ["x", "y", "z"].iter().enumerate() {
        let e = t.series(&format!("e[{axis}]"));
        let p = t.series(&format!("tcp.{name}"));
        let f = force(&t, axis);
        for i in 0..time.len() {
            let expect = step_response(f, d, time[i] - t_step);
            feature = feature.max((e[i] - expect).abs());
            tcp = tcp.max((p[i] - p0[axis] - expect).abs());
        }
    }
    (feature, tcp)
}

#[test]
fn a_streamed_reference_wrench_step_gives_the_mass_spring_damper_response() {
    let dir = tempfile::tempdir().unwrap();
    let (p0, rv) = start_pose(dir.path());
    let q = quaternion(rv);
    let pose = format!(
        "[{},{},{},{},{},{},{}]",
        p0[0], p0[1], p0[2], q[0], q[1], q[2], q[3]
    );
    // F_r = (3, −2, 5) N from t = 0.5 s; samples 1 µs apart make the step exact on the tick grid.
    let sample = |t: f64, on: bool| {
        let f = if on { [3.0, -2.0, 5.0] } else { [0.0; 3] };
        format!(
            r#"{{"t":{t},"pose":{pose},"wrench":[{},{},{},0,0,0]}}"#,
            f[0], f[1], f[2]
        )
    };
    let chunk = format!(
        r#"{{"type":"chunk","seq":1,"samples":[{},{},{},{}]}}"#,
        sample(0.0, false),
        sample(0.499999, false),
        sample(0.5, true),
        sample(2.5, true)
    );
    let file = dir.path().join("step.jsonl");
    std::fs::write(&file, chunk + "\n").unwrap();
    for (d, tol) in [(12.0, 0.01), (40.0, 0.01)] {
        let out_dir = dir.path().join(format!("d{d}"));
        let out = tasl_run(
            &root().join("tasks/admittance.task"),
            &out_dir,
            &[
                "--stream-file",
                file.to_str().unwrap(),
                "--stream-timeout",
                "10",
                "--duration",
                "2.5",
                "--set",
                &format!("d_d={d}"),
                "-q",
            ],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let fr = [3.0, -2.0, 5.0];
        let (feature, tcp) = deviation(&out_dir, p0, d, 0.5, &|_, axis| -fr[axis]);
        // Relative to the largest steady displacement, 5/200 = 2.5 cm.
        let scale = 5.0 / K;
        assert!(
            feature < tol * scale,
            "D = {d}: e off the closed form by {feature} m"
        );
        assert!(
            tcp < tol * scale,
            "D = {d}: tcp off the closed form by {tcp} m"
        );
        let stream: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("stream.json")).unwrap())
                .unwrap();
        assert_eq!(stream["on_time"], 1);
        assert_eq!(stream["inputs"]["wrench"], "f_ref");
        eprintln!(
            "D_d = {d}: |e − closed form| ≤ {feature:.2e} m, |tcp − closed form| ≤ {tcp:.2e} m"
        );
    }
}

#[test]
fn a_measured_wrench_step_gives_the_response_and_converges_with_dt() {
    let dir = tempfile::tempdir().unwrap();
    let (p0, rv) = start_pose(dir.path());
    // X^r held at the start pose (replayed as an input too); F_ext = 5 N on the flange's z
    // from t = 0.5 s (a zero-order hold: an exact step).
    let pose = format!(
        "{},{},{},{},{},{}",
        p0[0], p0[1], p0[2], rv[0], rv[1], rv[2]
    );
    let csv = format!(
        "time,x_ref.x,x_ref.y,x_ref.z,x_ref.rx,x_ref.ry,x_ref.rz,ft.fx,ft.fy,ft.fz,ft.tx,ft.ty,ft.tz\n\
         0,{pose},0,0,0,0,0,0\n0.5,{pose},1,0,5,0,0,0\n"
    );
    let file = dir.path().join("ft.csv");
    std::fs::write(&file, csv).unwrap();
    let mut errors = Vec::new();
    for dt in ["0.001", "0.0005"] {
        let out_dir = dir.path().join(dt);
        let out = tasl_run(
            &root().join("tasks/admittance.task"),
            &out_dir,
            &[
                "--inputs",
                file.to_str().unwrap(),
                "--duration",
                "2",
                "--dt",
                dt,
                "--set",
                "d_d=12",
                "-q",
            ],
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // The force the task sees in base axes (the trace's f_ext after the step).
        let force = |t: &Trace, axis: usize| t.last(["f_ext.x", "f_ext.y", "f_ext.z"][axis]);
        let t = Trace::read(&out_dir);
        let f = (0..3).map(|a| force(&t, a).powi(2)).sum::<f64>().sqrt();
        assert!((f - 26f64.sqrt()).abs() < 1e-9, "|F_ext| = {f}");
        let (feature, tcp) = deviation(&out_dir, p0, 12.0, 0.5, &force);
        assert!(feature < 0.01 * 5.0 / K, "dt {dt}: e off by {feature}");
        assert!(tcp < 0.01 * 5.0 / K, "dt {dt}: tcp off by {tcp}");
        errors.push(feature);
    }
    // Explicit Euler of the features: the deviation is first order in dt.
    let ratio = errors[1] / errors[0];
    assert!(
        (0.4..0.6).contains(&ratio),
        "halving dt scaled the error by {ratio}"
    );
    eprintln!("dt 1 ms: {:.2e} m, 0.5 ms: {:.2e} m", errors[0], errors[1]);
}
