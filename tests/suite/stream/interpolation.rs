//! Interpolation between samples: linear for position, wrench and grip values; slerp on the
//! shortest arc for rotation, against the axis–angle formula q(u) = q₀ exp(u log(q₀⁻¹ q₁)).

use nalgebra::{UnitQuaternion, Vector3};
use tasl::stream::chunk::{interpolate, slerp};
use tasl::stream::{Pose, Sample, Wrench};

/// A deterministic pseudo-random sequence in [-1, 1], from the project's seeded source.
struct Draws(tasl::support::random::SplitMix64);
impl Draws {
    fn next(&mut self) -> f64 {
        self.0.range(-1.0, 1.0)
    }
    fn vec(&mut self, scale: f64) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next()) * scale
    }
}

/// The rotation a fraction u of the way from a to b about their relative axis, taking the
/// relative rotation's angle in [0, π] (the shortest arc).
fn axis_angle_interpolation(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
    u: f64,
) -> UnitQuaternion<f64> {
    let rel = a.inverse() * b;
    let rv = rel.to_rotation_matrix().scaled_axis(); // angle in [0, π]
    a * UnitQuaternion::from_scaled_axis(rv * u)
}

#[test]
fn slerp_matches_the_axis_angle_formula() {
    let mut r = Draws(tasl::support::random::SplitMix64::new(7));
    let mut worst: f64 = 0.0;
    for _ in 0..500 {
        let a = UnitQuaternion::from_scaled_axis(r.vec(2.5));
        let b = UnitQuaternion::from_scaled_axis(r.vec(2.5));
        let u = 0.5 * (r.next() + 1.0);
        let s = slerp(&a, &b, u);
        let x = axis_angle_interpolation(&a, &b, u);
        worst = worst.max(s.angle_to(&x));
        // The sign of b's quaternion does not matter: the shortest arc is taken either way.
        let nb = UnitQuaternion::new_unchecked(-b.into_inner());
        worst = worst.max(slerp(&a, &nb, u).angle_to(&x));
        // It moves at constant angular rate: the angle from a is u times the whole angle.
        let whole = a.angle_to(&b);
        assert!((a.angle_to(&s) - u * whole).abs() < 1e-9);
    }
    assert!(
        worst < 1e-9,
        "slerp off the axis-angle formula by {worst} rad"
    );
}

#[test]
fn slerp_of_nearly_equal_rotations_is_smooth() {
    let a = UnitQuaternion::from_scaled_axis(Vector3::new(0.3, 0.2, -0.1));
    let b = a * UnitQuaternion::from_scaled_axis(Vector3::new(1e-9, 0.0, 0.0));
    let s = slerp(&a, &b, 0.5);
    assert!((s.angle_to(&a) - 0.5e-9).abs() < 1e-12);
}

#[test]
fn positions_wrenches_and_grip_values_are_linear() {
    let mut r = Draws(tasl::support::random::SplitMix64::new(11));
    for _ in 0..100 {
        let (t0, t1) = (r.next(), r.next() + 3.0);
        let mk = |t, r: &mut Draws| Sample {
            t,
            pose: Some(Pose {
                position: r.vec(1.0),
                rotation: UnitQuaternion::from_scaled_axis(r.vec(1.0)),
            }),
            wrench: Some(Wrench {
                force: r.vec(10.0),
                torque: r.vec(1.0),
            }),
            grip_width: Some(r.next()),
            grip_force: Some(r.next()),
        };
        let (a, b) = (mk(t0, &mut r), mk(t1, &mut r));
        let t = t0 + (t1 - t0) * 0.5 * (r.next() + 1.0);
        let u = (t - t0) / (t1 - t0);
        let s = interpolate(&a, &b, t);
        let (pa, pb, ps) = (a.pose.unwrap(), b.pose.unwrap(), s.pose.unwrap());
        let expect = pa.position * (1.0 - u) + pb.position * u;
        assert!((ps.position - expect).norm() < 1e-12);
        let (wa, wb, ws) = (a.wrench.unwrap(), b.wrench.unwrap(), s.wrench.unwrap());
        assert!((ws.force - (wa.force * (1.0 - u) + wb.force * u)).norm() < 1e-12);
        assert!((ws.torque - (wa.torque * (1.0 - u) + wb.torque * u)).norm() < 1e-12);
        let gw = a.grip_width.unwrap() * (1.0 - u) + b.grip_width.unwrap() * u;
        assert!((s.grip_width.unwrap() - gw).abs() < 1e-12);
        let x = axis_angle_interpolation(&pa.rotation, &pb.rotation, u);
        assert!(ps.rotation.angle_to(&x) < 1e-9);
        // Outside the interval the ends are held.
        let end = interpolate(&a, &b, t1 + 1.0).pose.unwrap();
        assert_eq!(end.position, pb.position);
        assert!(end.rotation.angle_to(&pb.rotation) < 1e-12);
        assert_eq!(interpolate(&a, &b, t0 - 1.0).pose, a.pose);
    }
}
