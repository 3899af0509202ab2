//! eTaSL's operators `near_zero`, `rpy_angles` (getRPY) and `trapezoid` through the language:
//! values against independent closed forms (nalgebra's Euler angles, a numerically integrated
//! velocity profile) and exact derivatives against central differences.

use super::{load_fixture as load, output};
use nalgebra::{Matrix3, Rotation3};
use tasl::expr::{AnyExpr, Evaluator};
use tasl::lang::LoadedTask;

/// The rendered diagnostics of `src`; panics if it loads.
fn diagnostics(src: &str) -> String {
    super::fixture_diagnostics(src, &[])
}

fn values(t: &LoadedTask, e: AnyExpr, x: &[f64], time: f64) -> Vec<f64> {
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.set_positions(x);
    ev.evaluate(t.task.graph(), time);
    ev.raw_value(e.id(), e.ty()).to_vec()
}

/// The value, the Jacobian (columns per variable) and ∂/∂t at `x`, `time`.
fn derivatives(
    t: &LoadedTask,
    e: AnyExpr,
    x: &[f64],
    time: f64,
) -> (nalgebra::DMatrix<f64>, Vec<f64>) {
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.set_positions(x);
    ev.evaluate(t.task.graph(), time);
    (ev.jacobian(e), ev.time_derivative(e))
}

/// Central differences of a scalar or vector output over each variable and over time.
fn finite_differences(
    t: &LoadedTask,
    e: AnyExpr,
    x: &[f64],
    time: f64,
) -> (Vec<Vec<f64>>, Vec<f64>) {
    let h = 1e-6;
    let diff = |p: Vec<f64>, m: Vec<f64>| -> Vec<f64> {
        p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect()
    };
    let columns = (0..x.len())
        .map(|k| {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[k] += h;
            xm[k] -= h;
            diff(values(t, e, &xp, time), values(t, e, &xm, time))
        })
        .collect();
    let dt = diff(values(t, e, x, time + h), values(t, e, x, time - h));
    (columns, dt)
}

#[test]
fn near_zero_is_one_inside_the_tolerance_and_minus_one_outside() {
    let t = load(
        "output a = near_zero(0.001, 0.01)\n\
         output b = near_zero(-0.02, 0.01)\n\
         output c = near_zero(0.01, 0.01)\n\
         output d = conditional(near_zero(-0.005, 0.01), 10, 20)\n\
         output e = conditional(near_zero(0.5, 0.01), 10, 20)\n",
    );
    let v = |n: &str| values(&t, output(&t, n), &[], 0.0)[0];
    assert_eq!(v("a"), 1.0);
    assert_eq!(v("b"), -1.0);
    // The bound itself is not strictly inside.
    assert_eq!(v("c"), -1.0);
    assert_eq!(v("d"), 10.0);
    assert_eq!(v("e"), 20.0);
}

const RPY_TASK: &str = "feature q[3] = 0\n\
     let R = rot_z(q[0]) * rot_x(q[1]) * rot_y(q[2]) * rot_axis(vector(1, 2, 3), time)\n\
     output R_out = R\n\
     output angles = rpy_angles(R)\n\
     output back = rpy(rpy_angles(R).x, rpy_angles(R).y, rpy_angles(R).z)\n";

#[test]
fn rpy_angles_match_nalgebras_euler_angles_and_rebuild_the_rotation() {
    let t = load(RPY_TASK);
    for (x, time) in [
        ([0.3, -0.4, 0.9], 0.2),
        ([2.5, 1.1, -0.3], 1.3),
        ([-1.7, 0.2, 2.9], -0.8),
    ] {
        let r = values(&t, output(&t, "R_out"), &x, time);
        let r = Matrix3::from_column_slice(&r[..9]);
        let (roll, pitch, yaw) = Rotation3::from_matrix_unchecked(r).euler_angles();
        let angles = values(&t, output(&t, "angles"), &x, time);
        for (got, want) in angles.iter().zip([roll, pitch, yaw]) {
            assert!(
                (got - want).abs() < 1e-12,
                "{angles:?} vs {roll} {pitch} {yaw}"
            );
        }
        // tasl's rpy(roll, pitch, yaw) = Rz(yaw)·Ry(pitch)·Rx(roll) gives R back.
        let back = values(&t, output(&t, "back"), &x, time);
        assert!((Matrix3::from_column_slice(&back[..9]) - r).norm() < 1e-12);
    }
}

#[test]
fn rpy_angles_derivatives_match_finite_differences_away_from_gimbal_lock() {
    let t = load(RPY_TASK);
    let e = output(&t, "angles");
    for (x, time) in [([0.3, -0.4, 0.9], 0.2), ([2.5, 1.1, -0.3], 1.3)] {
        let (jac, dt) = derivatives(&t, e, &x, time);
        let (fd, fd_t) = finite_differences(&t, e, &x, time);
        for (k, col) in fd.iter().enumerate() {
            for i in 0..3 {
                assert!(
                    (jac[(i, k)] - col[i]).abs() < 1e-6,
                    "d/dq{k}: {jac} vs {col:?}"
                );
            }
        }
        for i in 0..3 {
            assert!((dt[i] - fd_t[i]).abs() < 1e-6, "d/dt: {dt:?} vs {fd_t:?}");
        }
    }
}

/// The profile's position by integrating its velocity, min(a·t, v_peak, a·(T − t)), with the
/// trapezoidal rule: independent of the piecewise closed form under test.
fn integrated_position(t: f64, distance: f64, v_max: f64, a_max: f64) -> f64 {
    let d = distance.abs();
    let v_peak = v_max.min((d * a_max).sqrt());
    let t_end = d / v_peak + v_peak / a_max;
    let velocity = |s: f64| (a_max * s).min(v_peak).min(a_max * (t_end - s)).max(0.0);
    let end = t.clamp(0.0, t_end);
    let n = 20_000;
    let h = end / n as f64;
    let integral: f64 = (0..n)
        .map(|i| 0.5 * h * (velocity(i as f64 * h) + velocity((i + 1) as f64 * h)))
        .sum();
    distance.signum() * integral
}

#[test]
fn trapezoid_matches_the_integrated_velocity_profile() {
    let t = load(
        "output s = trapezoid(time, 0.8, 0.5, 2)\noutput short = trapezoid(time, -0.05, 0.5, 2)\n",
    );
    // 0.8 m at 0.5 m/s and 2 m/s²: cruise, ends at 0.8/0.5 + 0.5/2 = 1.85 s.
    // 0.05 m (negative): a triangle peaking at √(0.05·2) = 0.316 m/s, ends at 2·√(0.05/2) s.
    for time in [-0.5, 0.1, 0.25, 0.7, 1.6, 1.7, 1.85, 2.5] {
        let s = values(&t, output(&t, "s"), &[], time)[0];
        let want = integrated_position(time, 0.8, 0.5, 2.0);
        assert!((s - want).abs() < 1e-7, "t = {time}: {s} vs {want}");
        let short = values(&t, output(&t, "short"), &[], time)[0];
        let want = integrated_position(time, -0.05, 0.5, 2.0);
        assert!((short - want).abs() < 1e-7, "t = {time}: {short} vs {want}");
    }
    assert_eq!(values(&t, output(&t, "s"), &[], 10.0)[0], 0.8);
}

#[test]
fn trapezoid_derivatives_in_all_arguments_match_finite_differences() {
    let t = load("feature p[3] = 0\noutput s = trapezoid(time, p[0], p[1], p[2])\n");
    let e = output(&t, "s");
    // Acceleration, cruise and deceleration phases of a trapezoid, then of triangles.
    for (x, time) in [
        ([0.8, 0.5, 2.0], 0.1),
        ([0.8, 0.5, 2.0], 0.9),
        ([0.8, 0.5, 2.0], 1.7),
        ([-0.05, 0.5, 2.0], 0.1),
        ([0.05, 0.5, 2.0], 0.25),
    ] {
        let (jac, dt) = derivatives(&t, e, &x, time);
        let (fd, fd_t) = finite_differences(&t, e, &x, time);
        for (k, col) in fd.iter().enumerate() {
            assert!(
                (jac[(0, k)] - col[0]).abs() < 1e-6,
                "x {x:?} t {time} d/dp{k}: {} vs {}",
                jac[(0, k)],
                col[0]
            );
        }
        assert!(
            (dt[0] - fd_t[0]).abs() < 1e-6,
            "d/dt: {} vs {}",
            dt[0],
            fd_t[0]
        );
    }
}

#[test]
fn trapezoid_is_nan_without_positive_limits() {
    let t = load("output s = trapezoid(time, 1, 0, 2)\n");
    assert!(values(&t, output(&t, "s"), &[], 0.5)[0].is_nan());
}

#[test]
fn did_you_mean_picks_the_same_name_in_another_case() {
    let d = diagnostics("let a = rot_Z(1)\n");
    assert!(d.contains("did you mean 'rot_z'?"), "{d}");
    insta::assert_snapshot!("did_you_mean_rot_z", d);
}

#[test]
fn a_frames_position_hints_origin() {
    let d = diagnostics("let f = frame(rot_x(0), vector(1, 2, 3))\nlet p = f.position\n");
    assert!(d.contains("'origin'"), "{d}");
    insta::assert_snapshot!("frame_position_hints_origin", d);
}
