//! Per-operator tests of `tasl::expr`: values against closed forms and nalgebra, derivative
//! conventions, hash-consing, time behaviour (`make_constant`, `initial_value`), inputs, user
//! functions and structural sparsity.

use crate::common::{close, fd_tangent, Blend};
use nalgebra::{Isometry3, Matrix3, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::PI;
use std::sync::Arc;
use tasl::expr::{
    AnyExpr, Evaluator, ExprGraph, InputError, Scalar, Type, Value, VarId, VarInfo, VarKind,
};

/// A graph with `n` variables at the given initial positions.
fn graph(x0: &[f64]) -> (ExprGraph, Vec<Scalar>) {
    let mut g = ExprGraph::new();
    let vars = x0
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            g.add_variable(VarInfo::new(format!("q{i}"), VarKind::Joint, x))
                .1
        })
        .collect();
    (g, vars)
}

fn eval(g: &ExprGraph, x: &[f64], t: f64) -> Evaluator {
    let mut ev = Evaluator::for_all(g);
    ev.set_positions(x);
    ev.evaluate(g, t);
    ev
}

fn rot(v: &Value) -> Matrix3<f64> {
    match v {
        Value::Rotation(r) => *r,
        other => panic!("expected a rotation, got a {}", other.ty()),
    }
}

fn vec3(v: &Value) -> Vector3<f64> {
    match v {
        Value::Vector(r) => *r,
        other => panic!("expected a vector, got a {}", other.ty()),
    }
}

/// Central-difference Jacobian (tangent convention of the engine) of `e` at `x`.
fn fd_jacobian(g: &ExprGraph, e: AnyExpr, x: &[f64], t: f64) -> Vec<Vec<f64>> {
    let h = 1e-6;
    let mut ev = Evaluator::for_all(g);
    ev.set_positions(x);
    ev.evaluate(g, t);
    let mid = ev.raw_value(e.id(), e.ty()).to_vec();
    (0..x.len())
        .map(|k| {
            let mut xs = x.to_vec();
            xs[k] = x[k] + h;
            ev.set_positions(&xs);
            ev.evaluate(g, t);
            let plus = ev.raw_value(e.id(), e.ty()).to_vec();
            xs[k] = x[k] - h;
            ev.set_positions(&xs);
            ev.evaluate(g, t);
            let minus = ev.raw_value(e.id(), e.ty()).to_vec();
            fd_tangent(e.ty(), &plus, &minus, &mid, h)
        })
        .collect()
}

fn jac_col(ev: &Evaluator, e: AnyExpr, k: usize) -> Vec<f64> {
    ev.tangent(e.id(), e.ty(), k).to_vec()
}

// ----- rotations ----------------------------------------------------------------------------

#[test]
fn elementary_rotations_match_closed_forms_and_rotate_about_their_axis() {
    let th = 0.83;
    let (mut g, v) = graph(&[th]);
    let rx = g.rot_x(v[0]);
    let ry = g.rot_y(v[0]);
    let rz = g.rot_z(v[0]);
    let ev = eval(&g, &[th], 0.0);
    let (c, s) = (th.cos(), th.sin());
    let ex = Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
    let ey = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
    let ez = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
    for (r, expected, axis) in [(rx, ex, 0), (ry, ey, 1), (rz, ez, 2)] {
        assert!((rot(&ev.value(r.into())) - expected).norm() < 1e-15);
        let mut w = [0.0; 3];
        w[axis] = 1.0;
        assert_eq!(jac_col(&ev, r.into(), 0), w.to_vec());
    }
}

#[test]
fn rot_axis_const_normalizes_its_axis_and_matches_nalgebra() {
    let axis = Vector3::new(1.0, -2.0, 0.5);
    let th = -1.3;
    let (mut g, v) = graph(&[th]);
    let r = g.rot_axis_const(axis * 3.0, v[0]);
    let ev = eval(&g, &[th], 0.0);
    let expected = Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), th);
    assert!((rot(&ev.value(r.into())) - expected.matrix()).norm() < 1e-14);
    let w = Vector3::from_column_slice(&jac_col(&ev, r.into(), 0));
    assert!((w - axis.normalize()).norm() < 1e-15);
}

#[test]
fn rot_axis_with_expression_axis_equals_constant_axis_version() {
    let axis = Vector3::new(0.3, 0.4, -1.2);
    let (mut g, v) = graph(&[0.9, 2.0]);
    // axis expression scaled by a variable: the normalization must remove the scale
    let ax = g.const_vector(axis);
    let scaled = g.vscale(v[1], ax);
    let r1 = g.rot_axis(scaled, v[0]);
    let r2 = g.rot_axis_const(axis, v[0]);
    let ev = eval(&g, &[0.9, 2.0], 0.0);
    assert!((rot(&ev.value(r1.into())) - rot(&ev.value(r2.into()))).norm() < 1e-14);
    assert!(close(
        &jac_col(&ev, r1.into(), 0),
        &jac_col(&ev, r2.into(), 0),
        1e-14
    )
    .is_ok());
    // scaling the axis does not rotate anything
    assert!(jac_col(&ev, r1.into(), 1).iter().all(|x| x.abs() < 1e-15));
}

#[test]
fn quaternion_rotation_matches_nalgebra_and_finite_differences() {
    let q = [0.3, -0.5, 0.2, 0.9]; // x y z w, not normalized
    let (mut g, v) = graph(&q);
    let r = g.rot_quaternion(v[0], v[1], v[2], v[3]);
    let ev = eval(&g, &q, 0.0);
    let uq = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]));
    let expected = uq.to_rotation_matrix();
    assert!((rot(&ev.value(r.into())) - expected.matrix()).norm() < 1e-14);
    for (k, fd) in fd_jacobian(&g, r.into(), &q, 0.0).iter().enumerate() {
        close(&jac_col(&ev, r.into(), k), fd, 1e-7).unwrap();
    }
}

#[test]
fn rotvec_inverts_rot_from_rotvec() {
    let dir = Vector3::new(1.0, 2.0, -2.0).normalize();
    for phi in [
        Vector3::new(0.1, -0.2, 0.3),
        Vector3::new(1e-9, 2e-9, -1e-9),
        Vector3::zeros(),
        dir * 2.5,
        dir * 3.0,
        dir * (PI - 1e-6),
    ] {
        let mut g = ExprGraph::new();
        let p = g.const_vector(phi);
        let r = g.rot_from_rotvec(p);
        let back = g.rotvec(r);
        let ev = eval(&g, &[], 0.0);
        let got = vec3(&ev.value(back.into()));
        assert!((got - phi).norm() < 1e-9, "{phi:?} -> {got:?}");
        let expected = Rotation3::new(phi);
        assert!((rot(&ev.value(r.into())) - expected.matrix()).norm() < 1e-14);
    }
}

/// The log map stays accurate in the band (π − 10⁻³, π) where the engine switches to reading
/// the axis off the symmetric part of R.
#[test]
fn rotvec_is_accurate_just_below_pi() {
    let dir = Vector3::new(1.0, 2.0, -2.0).normalize();
    for gap in [5e-4, 2e-4, 1e-4] {
        let phi = dir * (PI - gap);
        let mut g = ExprGraph::new();
        let r = g.const_rotation(*Rotation3::new(phi).matrix());
        let back = g.rotvec(r);
        let ev = eval(&g, &[], 0.0);
        let got = vec3(&ev.value(back.into()));
        assert!(
            (got - phi).norm() < 1e-9,
            "angle π − {gap:e}: rotvec {got:?}, expected {phi:?}, error {:e}",
            (got - phi).norm()
        );
    }
}

#[test]
fn rotvec_of_exp_has_identity_jacobian() {
    let dir = Vector3::new(-0.3, 0.8, 0.5).normalize();
    for angle in [0.4, 2.0, 3.0] {
        let phi = dir * angle;
        let (mut g, v) = graph(phi.as_slice());
        let p = g.vector(v[0], v[1], v[2]);
        let r = g.rot_from_rotvec(p);
        let back = g.rotvec(r);
        let ev = eval(&g, phi.as_slice(), 0.0);
        let j = ev.jacobian(back.into());
        assert!(
            (j - nalgebra::DMatrix::<f64>::identity(3, 3)).norm() < 1e-9,
            "angle {angle}"
        );
    }
}

#[test]
fn rot_compose_inverse_and_apply_follow_matrix_algebra() {
    let (mut g, v) = graph(&[0.4, -1.1, 0.7]);
    let a = g.rot_x(v[0]);
    let b = g.rot_y(v[1]);
    let ab = g.rot_compose(a, b);
    let inv = g.rot_inverse(ab);
    let id = g.rot_compose(inv, ab);
    let p = g.vector(v[2], v[0], v[1]);
    let rp = g.rot_apply(ab, p);
    let x = [0.4, -1.1, 0.7];
    let ev = eval(&g, &x, 0.0);
    let (ra, rb) = (
        Rotation3::from_euler_angles(0.4, 0.0, 0.0),
        Rotation3::from_euler_angles(0.0, -1.1, 0.0),
    );
    let rab = (ra * rb).into_inner();
    assert!((rot(&ev.value(ab.into())) - rab).norm() < 1e-14);
    assert!((rot(&ev.value(inv.into())) - rab.transpose()).norm() < 1e-14);
    assert!((rot(&ev.value(id.into())) - Matrix3::identity()).norm() < 1e-14);
    assert!(ev.jacobian(id.into()).norm() < 1e-14, "R⁻¹R is constant");
    let pv = Vector3::new(0.7, 0.4, -1.1);
    assert!((vec3(&ev.value(rp.into())) - rab * pv).norm() < 1e-14);
    for e in [AnyExpr::from(ab), inv.into(), rp.into()] {
        for (k, fd) in fd_jacobian(&g, e, &x, 0.0).iter().enumerate() {
            close(&jac_col(&ev, e, k), fd, 1e-7).unwrap();
        }
    }
}

// ----- frames -------------------------------------------------------------------------------

#[test]
fn frame_inverse_composed_with_frame_is_identity_with_zero_jacobian() {
    let x = [0.3, -0.8, 1.2];
    let (mut g, v) = graph(&x);
    let r1 = g.rot_z(v[0]);
    let r2 = g.rot_x(v[1]);
    let r = g.rot_compose(r1, r2);
    let p = g.vector(v[2], v[0], v[1]);
    let f = g.frame(r, p);
    let fi = g.frame_inverse(f);
    let left = g.frame_compose(fi, f);
    let right = g.frame_compose(f, fi);
    let ev = eval(&g, &x, 0.0);
    for e in [left, right] {
        match ev.value(e.into()) {
            Value::Frame { rotation, origin } => {
                assert!((rotation - Matrix3::identity()).norm() < 1e-14);
                assert!(origin.norm() < 1e-14);
            }
            other => panic!("got a {}", other.ty()),
        }
        assert!(ev.jacobian(e.into()).norm() < 1e-14);
    }
    // and against nalgebra's isometry inverse
    let iso = Isometry3::from_parts(
        Translation3::new(1.2, 0.3, -0.8),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot(
            &ev.value(r.into())
        ))),
    );
    match ev.value(fi.into()) {
        Value::Frame { rotation, origin } => {
            let inv = iso.inverse();
            assert!((rotation - inv.rotation.to_rotation_matrix().matrix()).norm() < 1e-14);
            assert!((origin - inv.translation.vector).norm() < 1e-14);
        }
        other => panic!("got a {}", other.ty()),
    }
    for (k, fd) in fd_jacobian(&g, fi.into(), &x, 0.0).iter().enumerate() {
        close(&jac_col(&ev, fi.into(), k), fd, 1e-7).unwrap();
    }
}

#[test]
fn frame_apply_origin_and_rotation_parts() {
    let x = [0.6, 0.2];
    let (mut g, v) = graph(&x);
    let r = g.rot_y(v[0]);
    let p = g.vector(v[1], v[0], v[1]);
    let f = g.frame(r, p);
    let q = g.const_vector(Vector3::new(0.5, -1.0, 2.0));
    let fq = g.frame_apply(f, q);
    let o = g.frame_origin(f);
    let fr = g.frame_rotation(f);
    let ev = eval(&g, &x, 0.0);
    let rm = *Rotation3::from_euler_angles(0.0, 0.6, 0.0).matrix();
    let pv = Vector3::new(0.2, 0.6, 0.2);
    assert!((vec3(&ev.value(fq.into())) - (rm * Vector3::new(0.5, -1.0, 2.0) + pv)).norm() < 1e-14);
    assert!((vec3(&ev.value(o.into())) - pv).norm() < 1e-15);
    assert!((rot(&ev.value(fr.into())) - rm).norm() < 1e-15);
    // the frame's tangent is (ṗ, ω)
    assert_eq!(
        jac_col(&ev, f.into(), 0),
        vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
    );
    assert_eq!(
        jac_col(&ev, f.into(), 1),
        vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    );
    for (k, fd) in fd_jacobian(&g, fq.into(), &x, 0.0).iter().enumerate() {
        close(&jac_col(&ev, fq.into(), k), fd, 1e-7).unwrap();
    }
}

/// `frame_rot_axis(f, axis, θ)` is `frame_compose(f, frame(rot_axis_const(axis, θ), 0))` in
/// one node: equal values and derivatives (the fused node only leaves out terms that are
/// exactly zero), whether θ is a column the frame does not depend on (a joint), one it does
/// (a mimic joint, or a variable used twice), a function of time, or constant; and the
/// derivatives agree with central differences.
#[test]
fn frame_rot_axis_equals_the_graph_it_fuses() {
    let x = [0.3, -0.7, 1.1, 0.45];
    let (mut g, v) = graph(&x);
    let t = g.time();
    let r0 = g.rot_axis_const(Vector3::new(1.0, 2.0, 0.5), v[0]);
    let p0 = g.vector(v[1], v[0], t);
    let moving = g.frame(r0, p0);
    let fixed = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        UnitQuaternion::from_euler_angles(0.4, -0.3, 1.2),
    ));
    let c = g.constant(0.8);
    let mimic = g.mul(c, v[1]);
    let vt = g.mul(v[2], t);
    let timed = g.add(vt, v[3]);
    let zero = g.const_vector(Vector3::zeros());
    let mut pairs = Vec::new();
    for (f, axis) in [
        (moving, Vector3::new(0.3, -0.5, 0.8)),
        (fixed, Vector3::z()),
    ] {
        for angle in [v[2], mimic, v[0], timed, c] {
            let fused = g.frame_rot_axis(f, axis, angle);
            let r = g.rot_axis_const(axis, angle);
            let m = g.frame(r, zero);
            pairs.push((fused, g.frame_compose(f, m)));
        }
    }
    for tick in 0..4 {
        let q: Vec<f64> = (0..4)
            .map(|k| 1.3 * ((3 * tick + k) as f64).sin())
            .collect();
        let time = 0.4 * tick as f64 - 0.3;
        let ev = eval(&g, &q, time);
        for &(fused, unfused) in &pairs {
            assert_eq!(ev.value(fused.into()), ev.value(unfused.into()));
            for col in 0..=4 {
                assert_eq!(
                    ev.tangent(fused.id(), Type::Frame, col),
                    ev.tangent(unfused.id(), Type::Frame, col),
                    "column {col}, tick {tick}"
                );
            }
            for (k, fd) in fd_jacobian(&g, fused.into(), &q, time).iter().enumerate() {
                close(&jac_col(&ev, fused.into(), k), fd, 1e-7).unwrap();
            }
        }
    }
}

/// The pose error node of `difference_components` gives the rows of
/// `error_rows(difference(a, b))`: equal values and derivatives, whichever of the two frames
/// moves (a robot link against a constant goal, a moving goal, both, on shared columns and
/// time); and the derivatives agree with central differences.
#[test]
fn pose_error_equals_the_rows_of_the_frame_difference() {
    let x = [0.3, -0.7, 1.1];
    let (mut g, v) = graph(&x);
    let t = g.time();
    let ra = g.rot_axis_const(Vector3::new(1.0, 2.0, 0.5), v[0]);
    let rb = g.rot_x(v[1]);
    let r = g.rot_compose(ra, rb);
    let p = g.vector(v[1], v[0], t);
    let link = g.frame(r, p);
    let rg = g.rot_axis_const(Vector3::new(-0.3, 0.2, 1.0), v[2]);
    let pg = g.vector(v[2], t, v[0]);
    let moving_goal = g.frame(rg, pg);
    let goal = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.4, -0.2, 0.3),
        UnitQuaternion::from_euler_angles(2.9, -0.3, 1.2),
    ));
    let mut cases = Vec::new();
    for (a, b) in [
        (link, goal),
        (goal, link),
        (link, moving_goal),
        (link, link),
    ] {
        let fused = g.difference_components(a.into(), b.into()).expect("frames");
        let d = g.difference(a.into(), b.into()).expect("frames");
        let rows = g.error_rows(d);
        assert_eq!(fused.len(), 6);
        cases.push((fused, rows));
    }
    for tick in 0..4 {
        let q: Vec<f64> = (0..3)
            .map(|k| 1.4 * ((3 * tick + k) as f64).cos())
            .collect();
        let time = 0.3 * tick as f64 - 0.4;
        let ev = eval(&g, &q, time);
        for (fused, rows) in &cases {
            let e = fused[0].0;
            for (k, ((node, comp), row)) in fused.iter().zip(rows).enumerate() {
                assert_eq!(*node, e);
                assert_eq!(
                    ev.raw_value(e.id(), e.ty())[*comp],
                    ev.scalar(*row),
                    "row {k}"
                );
                for col in 0..=3 {
                    assert_eq!(
                        ev.tangent(e.id(), e.ty(), col)[*comp],
                        ev.tangent(row.id(), Type::Scalar, col)[0],
                        "row {k}, column {col}, tick {tick}"
                    );
                }
            }
            for (k, fd) in fd_jacobian(&g, e, &q, time).iter().enumerate() {
                close(&jac_col(&ev, e, k), fd, 1e-7).unwrap();
            }
        }
    }
}

// ----- twists and wrenches ------------------------------------------------------------------

#[test]
fn twist_ref_point_is_v_plus_omega_cross_d() {
    let x = [0.5, -0.3, 0.8];
    let (mut g, v) = graph(&x);
    let lin = g.vector(v[0], v[1], v[2]);
    let ang = g.vector(v[2], v[0], v[1]);
    let tw = g.twist(lin, ang);
    let d = g.const_vector(Vector3::new(0.1, 0.7, -0.4));
    let moved = g.twist_ref_point(tw, d);
    let ev = eval(&g, &x, 0.0);
    let (vv, w, dv) = (
        Vector3::new(0.5, -0.3, 0.8),
        Vector3::new(0.8, 0.5, -0.3),
        Vector3::new(0.1, 0.7, -0.4),
    );
    match ev.value(moved.into()) {
        Value::Twist { linear, angular } => {
            assert!((linear - (vv + w.cross(&dv))).norm() < 1e-15);
            assert!((angular - w).norm() < 1e-15);
        }
        other => panic!("got a {}", other.ty()),
    }
    let l = g.twist_linear(moved);
    let a = g.twist_angular(moved);
    let ev = eval(&g, &x, 0.0);
    assert!((vec3(&ev.value(l.into())) - (vv + w.cross(&dv))).norm() < 1e-15);
    assert!((vec3(&ev.value(a.into())) - w).norm() < 1e-15);
    for (k, fd) in fd_jacobian(&g, moved.into(), &x, 0.0).iter().enumerate() {
        close(&jac_col(&ev, moved.into(), k), fd, 1e-7).unwrap();
    }
}

#[test]
fn wrench_ref_point_is_m_plus_f_cross_d() {
    let x = [0.5, -0.3, 0.8];
    let (mut g, v) = graph(&x);
    let f = g.vector(v[0], v[1], v[2]);
    let m = g.vector(v[1], v[2], v[0]);
    let wr = g.wrench(f, m);
    let d = g.vector(v[2], v[2], v[0]);
    let moved = g.wrench_ref_point(wr, d);
    let fo = g.wrench_force(moved);
    let to = g.wrench_torque(moved);
    let ev = eval(&g, &x, 0.0);
    let (fv, mv, dv) = (
        Vector3::new(0.5, -0.3, 0.8),
        Vector3::new(-0.3, 0.8, 0.5),
        Vector3::new(0.8, 0.8, 0.5),
    );
    assert!((vec3(&ev.value(fo.into())) - fv).norm() < 1e-15);
    assert!((vec3(&ev.value(to.into())) - (mv + fv.cross(&dv))).norm() < 1e-15);
    for (k, fd) in fd_jacobian(&g, moved.into(), &x, 0.0).iter().enumerate() {
        close(&jac_col(&ev, moved.into(), k), fd, 1e-7).unwrap();
    }
}

#[test]
fn twist_and_wrench_rotate_both_parts() {
    let x = [0.9, -0.4];
    let (mut g, v) = graph(&x);
    let r = g.rot_z(v[0]);
    let a = g.vector(v[1], v[0], v[1]);
    let b = g.const_vector(Vector3::new(1.0, 2.0, 3.0));
    let tw = g.twist(a, b);
    let wr = g.wrench(b, a);
    let rt = g.twist_rotate(r, tw);
    let rw = g.wrench_rotate(r, wr);
    let ev = eval(&g, &x, 0.0);
    let rm = *Rotation3::from_euler_angles(0.0, 0.0, 0.9).matrix();
    let (av, bv) = (Vector3::new(-0.4, 0.9, -0.4), Vector3::new(1.0, 2.0, 3.0));
    let close6 = |v: Value, a: Vector3<f64>, b: Vector3<f64>| {
        let f = v.to_flat();
        let mut e = a.as_slice().to_vec();
        e.extend_from_slice(b.as_slice());
        close(&f, &e, 1e-14)
    };
    assert!(matches!(ev.value(rt.into()), Value::Twist { .. }));
    assert!(matches!(ev.value(rw.into()), Value::Wrench { .. }));
    close6(ev.value(rt.into()), rm * av, rm * bv).unwrap();
    close6(ev.value(rw.into()), rm * bv, rm * av).unwrap();
    for e in [AnyExpr::from(rt), rw.into()] {
        for (k, fd) in fd_jacobian(&g, e, &x, 0.0).iter().enumerate() {
            close(&jac_col(&ev, e, k), fd, 1e-7).unwrap();
        }
    }
}

// ----- scalar operators ---------------------------------------------------------------------

#[test]
fn scalar_operators_match_std_and_their_derivatives() {
    let x = [0.7, -0.4];
    let (mut g, v) = graph(&x);
    let (a, b) = (v[0], v[1]);
    let ops: Vec<(&str, Scalar, f64, [f64; 2])> = {
        let (av, bv) = (x[0], x[1]);
        let s1 = 1.0 / (1.0 - av * av).sqrt();
        vec![
            ("add", g.add(a, b), av + bv, [1.0, 1.0]),
            ("sub", g.sub(a, b), av - bv, [1.0, -1.0]),
            ("mul", g.mul(a, b), av * bv, [bv, av]),
            ("div", g.div(a, b), av / bv, [1.0 / bv, -av / (bv * bv)]),
            (
                "pow",
                g.pow(a, b),
                av.powf(bv),
                [bv * av.powf(bv - 1.0), av.powf(bv) * av.ln()],
            ),
            ("atan2", g.atan2(a, b), av.atan2(bv), {
                let n = av * av + bv * bv;
                [bv / n, -av / n]
            }),
            ("neg", g.neg(a), -av, [-1.0, 0.0]),
            ("sin", g.sin(a), av.sin(), [av.cos(), 0.0]),
            ("cos", g.cos(a), av.cos(), [-av.sin(), 0.0]),
            (
                "tan",
                g.tan(a),
                av.tan(),
                [1.0 / (av.cos() * av.cos()), 0.0],
            ),
            ("asin", g.asin(a), av.asin(), [s1, 0.0]),
            ("acos", g.acos(a), av.acos(), [-s1, 0.0]),
            ("exp", g.exp(a), av.exp(), [av.exp(), 0.0]),
            ("log", g.log(a), av.ln(), [1.0 / av, 0.0]),
            ("sqrt", g.sqrt(a), av.sqrt(), [0.5 / av.sqrt(), 0.0]),
            ("abs", g.abs(b), bv.abs(), [0.0, -1.0]),
            ("min", g.min(a, b), bv, [0.0, 1.0]),
            ("max", g.max(a, b), av, [1.0, 0.0]),
        ]
    };
    let ev = eval(&g, &x, 0.0);
    for (name, e, value, grad) in ops {
        close(&[ev.scalar(e)], &[value], 1e-15).unwrap_or_else(|m| panic!("{name}: {m}"));
        let j: Vec<f64> = (0..2).map(|k| jac_col(&ev, e.into(), k)[0]).collect();
        close(&j, &grad, 1e-14).unwrap_or_else(|m| panic!("{name}: {m}"));
    }
}

#[test]
fn atan2_covers_all_quadrants() {
    for (y, x) in [
        (0.3, 0.9),
        (0.3, -0.9),
        (-0.3, -0.9),
        (-0.3, 0.9),
        (1.0, 0.0),
    ] {
        let (mut g, v) = graph(&[y, x]);
        let e = g.atan2(v[0], v[1]);
        let ev = eval(&g, &[y, x], 0.0);
        assert_eq!(ev.scalar(e), y.atan2(x));
    }
}

#[test]
fn saturate_clamps_with_zero_derivative_when_clamped() {
    for (x, expected, slope) in [(-2.0, -0.5, 0.0), (0.2, 0.2, 1.0), (3.0, 1.5, 0.0)] {
        let (mut g, v) = graph(&[x]);
        let lo = g.constant(-0.5);
        let hi = g.constant(1.5);
        let s = g.saturate(v[0], lo, hi);
        let ev = eval(&g, &[x], 0.0);
        assert_eq!(ev.scalar(s), expected, "x = {x}");
        assert_eq!(jac_col(&ev, s.into(), 0), vec![slope], "x = {x}");
    }
}

#[test]
fn conditional_picks_the_first_branch_when_the_condition_is_non_negative() {
    for (c, pick_a) in [(0.4, true), (0.0, true), (-0.4, false)] {
        let (mut g, v) = graph(&[c, 1.5, -2.5]);
        let a = g.sin(v[1]);
        let b = g.mul(v[2], v[2]);
        let e = g.conditional(v[0], a.into(), b.into()).unwrap();
        let ev = eval(&g, &[c, 1.5, -2.5], 0.0);
        let j = ev.jacobian(e);
        if pick_a {
            assert_eq!(ev.value(e), Value::Scalar(1.5f64.sin()));
            assert_eq!(j.as_slice(), &[0.0, 1.5f64.cos(), 0.0]);
        } else {
            assert_eq!(ev.value(e), Value::Scalar(6.25));
            assert_eq!(j.as_slice(), &[0.0, 0.0, -5.0]);
        }
    }
    // branches of different types are refused
    let (mut g, v) = graph(&[0.0]);
    let vec = g.vector(v[0], v[0], v[0]);
    assert!(g.conditional(v[0], v[0].into(), vec.into()).is_none());
}

/// A conditional whose condition is also one of its branches (`c ≥ 0 ? c : b`, i.e. max(c, b)
/// for b < 0) must carry the derivative of that branch.
#[test]
fn conditional_whose_condition_is_also_a_branch_keeps_its_derivative() {
    let x = [0.7, -0.2];
    let (mut g, v) = graph(&x);
    let e = g.conditional(v[0], v[0].into(), v[1].into()).unwrap();
    let ev = eval(&g, &x, 0.0);
    assert_eq!(ev.value(e), Value::Scalar(0.7));
    assert_eq!(
        ev.jacobian(e).as_slice(),
        &[1.0, 0.0],
        "d/dq of (q0 ≥ 0 ? q0 : q1) at q0 = 0.7; dependencies = {:?}",
        ev.dependencies(e.id())
    );
    // same through the second branch
    let x = [-0.7, 0.3];
    let (mut g, v) = graph(&x);
    let e = g.conditional(v[0], v[1].into(), v[0].into()).unwrap();
    let ev = eval(&g, &x, 0.0);
    assert_eq!(ev.value(e), Value::Scalar(-0.7));
    assert_eq!(ev.jacobian(e).as_slice(), &[1.0, 0.0]);
}

#[test]
fn norm_dot_cross_and_coordinates() {
    let x = [0.3, -1.2, 2.0];
    let (mut g, v) = graph(&x);
    let a = g.vector(v[0], v[1], v[2]);
    let b = g.const_vector(Vector3::new(1.0, 0.5, -0.25));
    let n = g.norm(a);
    let d = g.dot(a, b);
    let c = g.cross(a, b);
    let cx = g.coord_x(c);
    let cy = g.coord_y(c);
    let cz = g.coord_z(c);
    let ev = eval(&g, &x, 0.0);
    let (av, bv): (Vector3<f64>, Vector3<f64>) =
        (Vector3::new(0.3, -1.2, 2.0), Vector3::new(1.0, 0.5, -0.25));
    assert!((ev.scalar(n) - av.norm()).abs() < 1e-15);
    assert!((ev.scalar(d) - av.dot(&bv)).abs() < 1e-15);
    let cv = av.cross(&bv);
    assert_eq!(
        [ev.scalar(cx), ev.scalar(cy), ev.scalar(cz)],
        [cv.x, cv.y, cv.z]
    );
    let jn: Vec<f64> = (0..3).map(|k| jac_col(&ev, n.into(), k)[0]).collect();
    close(&jn, (av / av.norm()).as_slice(), 1e-15).unwrap();
    // the norm of the zero vector has a zero (not NaN) derivative
    let z = g.vsub(a, a);
    let nz = g.norm(z);
    let ev = eval(&g, &x, 0.0);
    assert_eq!(ev.scalar(nz), 0.0);
    assert!(ev.jacobian(nz.into()).iter().all(|x| *x == 0.0));
}

// ----- hash-consing -------------------------------------------------------------------------

#[test]
fn building_the_same_expression_twice_gives_the_same_node() {
    let (mut g, v) = graph(&[0.1, 0.2]);
    let build = |g: &mut ExprGraph| {
        let s = g.sin(v[0]);
        let p = g.mul(s, v[1]);
        let vv = g.vector(p, s, v[0]);
        let r = g.rot_axis(vv, p);
        let f = g.frame(r, vv);
        g.frame_inverse(f)
    };
    let first = build(&mut g);
    let n = g.len();
    let second = build(&mut g);
    assert_eq!(first.id(), second.id());
    assert_eq!(g.len(), n, "rebuilding added nodes");
    // commutative operators are normalized
    let ab = g.add(v[0], v[1]);
    let ba = g.add(v[1], v[0]);
    assert_eq!(ab.id(), ba.id());
    let mab = g.mul(v[0], v[1]);
    let mba = g.mul(v[1], v[0]);
    assert_eq!(mab.id(), mba.id());
    // non-commutative ones are not
    let s1 = g.sub(v[0], v[1]);
    let s2 = g.sub(v[1], v[0]);
    assert_ne!(s1.id(), s2.id());
    // constants by value, with −0 = 0
    let c1 = g.constant(0.0);
    let c2 = g.constant(-0.0);
    let c3 = g.constant(1.0);
    assert_eq!(c1.id(), c2.id());
    assert_ne!(c1.id(), c3.id());
    let c4 = g.constant_value(&Value::Scalar(1.0));
    assert_eq!(c4.id(), c3.id());
}

// ----- time behaviour -----------------------------------------------------------------------

#[test]
fn make_constant_has_the_current_value_and_no_derivative() {
    let (mut g, v) = graph(&[0.3]);
    let t = g.time();
    let s = g.sin(v[0]);
    let e = g.mul(s, t);
    let k = g.make_constant(e.into());
    let mut ev = Evaluator::for_all(&g);
    for (x, tt) in [(0.3, 1.0), (1.1, 2.5)] {
        ev.set_positions(&[x]);
        ev.evaluate(&g, tt);
        assert_eq!(ev.value(k), Value::Scalar(x.sin() * tt));
        assert_eq!(ev.jacobian(k).as_slice(), &[0.0]);
        assert_eq!(ev.time_derivative(k), vec![0.0]);
        assert!(ev.dependencies(k.id()).is_empty());
        // the operand itself still has its derivatives
        assert_eq!(ev.time_derivative(e.into()), vec![x.sin()]);
    }
}

#[test]
fn initial_value_latches_at_the_first_evaluation() {
    let (mut g, v) = graph(&[0.3]);
    let r = g.rot_z(v[0]);
    let iv = g.initial_value(r.into());
    let mut ev = Evaluator::for_all(&g);
    ev.evaluate(&g, 0.0);
    let first = ev.value(iv);
    assert!((rot(&first) - Rotation3::from_euler_angles(0.0, 0.0, 0.3).matrix()).norm() < 1e-15);
    ev.set_positions(&[1.2]);
    ev.evaluate(&g, 1.0);
    assert_eq!(
        ev.value(iv),
        first,
        "latched value changed with the positions"
    );
    assert!(ev.jacobian(iv).iter().all(|x| *x == 0.0));
    assert!(
        (rot(&ev.value(r.into())) - Rotation3::from_euler_angles(0.0, 0.0, 1.2).matrix()).norm()
            < 1e-15
    );
    ev.reset_latches();
    ev.evaluate(&g, 2.0);
    assert!(
        (rot(&ev.value(iv)) - Rotation3::from_euler_angles(0.0, 0.0, 1.2).matrix()).norm() < 1e-15
    );
}

#[test]
fn time_derivative_of_time_expressions() {
    let (mut g, v) = graph(&[0.5]);
    let t = g.time();
    let st = g.sin(t);
    let e = g.mul(st, v[0]);
    let ev = eval(&g, &[0.5], 0.8);
    assert_eq!(ev.time_derivative(e.into()), vec![0.8f64.cos() * 0.5]);
    assert_eq!(ev.jacobian(e.into()).as_slice(), &[0.8f64.sin()]);
    assert_eq!(ev.dependencies(e.id()), &[0, ev.time_column() as u32]);
}

// ----- inputs -------------------------------------------------------------------------------

#[test]
fn set_input_rejects_a_value_of_the_wrong_type() {
    let mut g = ExprGraph::new();
    let (id, _) = g.input("target", Value::Vector(Vector3::zeros()));
    let mut ev = Evaluator::for_all(&g);
    let err = ev.set_input(&g, id, &Value::Scalar(1.0)).unwrap_err();
    assert_eq!(
        err,
        InputError::TypeMismatch {
            name: "target".into(),
            expected: Type::Vector,
            found: Type::Scalar
        }
    );
    assert!(err.to_string().contains("target"), "{err}");
    let err = ev.set_input_jacobian(&g, id, &[0.0; 2]).unwrap_err();
    assert!(
        matches!(
            err,
            InputError::JacobianShape {
                expected: 3,
                found: 2,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn input_values_flow_and_default_is_used_until_set() {
    let (mut g, v) = graph(&[2.0]);
    let (id, u) = g.input("gain", Value::Scalar(0.5));
    let u = u.as_scalar().unwrap();
    let e = g.mul(u, v[0]);
    let mut ev = Evaluator::for_all(&g);
    ev.evaluate(&g, 0.0);
    assert_eq!(ev.scalar(e), 1.0);
    ev.set_input(&g, id, &Value::Scalar(3.0)).unwrap();
    ev.evaluate(&g, 0.0);
    assert_eq!(ev.scalar(e), 6.0);
    // an input without a Jacobian is a constant for differentiation
    assert_eq!(ev.jacobian(e.into()).as_slice(), &[3.0]);
    assert!(ev.dependencies(u.id()).is_empty());
}

#[test]
fn input_jacobian_flows_into_downstream_jacobians() {
    let x = [0.4, -0.6];
    let (mut g, v) = graph(&x);
    let vars = [VarId(0), VarId(1)];
    // u(q, t) supplied from outside with ∂u/∂q0 = 2, ∂u/∂q1 = −1, ∂u/∂t = 0.5
    let (id, u) = g.input_with_jacobian("u", Value::Scalar(0.0), &vars[..1], true);
    let u = u.as_scalar().unwrap();
    let e = g.mul(u, v[1]);
    let mut ev = Evaluator::for_all(&g);
    ev.set_positions(&x);
    ev.set_input(&g, id, &Value::Scalar(1.5)).unwrap();
    ev.set_input_jacobian(&g, id, &[2.0, -1.0, 0.5]).unwrap();
    ev.evaluate(&g, 0.0);
    // only the declared column q0 (and time) is used
    assert_eq!(ev.dependencies(u.id()), &[0, 2]);
    assert_eq!(ev.jacobian(u.into()).as_slice(), &[2.0, 0.0]);
    // e = u q1: ∂e/∂q0 = 2 q1, ∂e/∂q1 = u, ∂e/∂t = 0.5 q1
    assert_eq!(ev.jacobian(e.into()).as_slice(), &[2.0 * -0.6, 1.5]);
    assert_eq!(ev.time_derivative(e.into()), vec![0.5 * -0.6]);
    // vector inputs: tangent_len 3 × (2 variables + time), column-major
    let (vid, w) = g.input_with_jacobian(
        "w",
        Value::Vector(Vector3::new(1.0, 2.0, 3.0)),
        &vars,
        false,
    );
    let w = match w {
        AnyExpr::Vector(w) => w,
        other => panic!("got a {}", other.ty()),
    };
    let n = g.dot(w, w);
    let mut ev = Evaluator::for_all(&g);
    ev.set_input_jacobian(&g, vid, &[1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 9.0, 9.0, 9.0])
        .unwrap();
    ev.evaluate(&g, 0.0);
    // d(w·w) = 2 w·dw: column q0 → 2·1, column q1 → 2·(2 + 3); the time column is ignored
    assert_eq!(ev.jacobian(n.into()).as_slice(), &[2.0, 10.0]);
    assert_eq!(ev.time_derivative(n.into()), vec![0.0]);
}

// ----- user functions -----------------------------------------------------------------------

#[test]
fn call_passes_gradients_through_the_chain_rule() {
    let x = [0.8, -0.5, 1.3];
    let (mut g, v) = graph(&x);
    let f: Arc<dyn tasl::expr::ScalarFunction> = Arc::new(Blend);
    let a = g.sin(v[0]);
    let b = g.mul(v[1], v[2]);
    let e = g.call(f.clone(), &[a, b]).unwrap();
    assert!(g.call(f.clone(), &[a]).is_none(), "wrong arity accepted");
    // hash-consed like any operator (same function, same arguments)
    let again = g.call(f, &[a, b]).unwrap();
    assert_eq!(e.id(), again.id());
    let ev = eval(&g, &x, 0.0);
    let (av, bv) = (x[0].sin(), x[1] * x[2]);
    assert_eq!(ev.scalar(e), av * bv.sin() + 0.5 * av * av);
    let (fa, fb) = (bv.sin() + av, av * bv.cos());
    let expected = [fa * x[0].cos(), fb * x[2], fb * x[1]];
    close(ev.jacobian(e.into()).as_slice(), &expected, 1e-15).unwrap();
    let fd: Vec<f64> = fd_jacobian(&g, e.into(), &x, 0.0)
        .into_iter()
        .flatten()
        .collect();
    close(ev.jacobian(e.into()).as_slice(), &fd, 1e-7).unwrap();
}

// ----- structural sparsity ------------------------------------------------------------------

#[test]
fn dependencies_are_the_structural_columns() {
    let (mut g, v) = graph(&[0.1, 0.2, 0.3]);
    let t = g.time();
    let a = g.sin(v[0]);
    let b = g.mul(a, v[2]);
    let c = g.add(b, t);
    let k = g.constant(2.0);
    let d = g.mul(k, a);
    let cond = g.conditional(v[1], d.into(), a.into()).unwrap();
    let ev = Evaluator::for_all(&g);
    assert_eq!(ev.dependencies(a.id()), &[0]);
    assert_eq!(ev.dependencies(b.id()), &[0, 2]);
    assert_eq!(ev.dependencies(c.id()), &[0, 2, 3]);
    assert!(ev.dependencies(k.id()).is_empty());
    // the condition's variable does not enter the derivative
    assert_eq!(ev.dependencies(cond.id()), &[0]);
    // the Jacobian is zero outside the dependencies
    let mut ev = ev;
    ev.evaluate(&g, 0.5);
    let j = ev.jacobian(b.into());
    assert_eq!(j[(0, 1)], 0.0);
    assert!(j[(0, 0)] != 0.0 && j[(0, 2)] != 0.0);
}

#[test]
fn evaluator_for_roots_computes_what_the_roots_need() {
    let (mut g, v) = graph(&[0.4]);
    let a = g.sin(v[0]);
    let unrelated = g.cos(v[0]);
    let mut ev = Evaluator::new(&g, &[a.id()]);
    ev.evaluate(&g, 0.0);
    assert_eq!(ev.scalar(a), 0.4f64.sin());
    assert_eq!(ev.jacobian(a.into()).as_slice(), &[0.4f64.cos()]);
    // never computed: still the zero it was allocated with
    assert_eq!(ev.scalar(unrelated), 0.0);
}

/// `floor`, `ceil`, `round`, `sign` and `fmod` against Rust's own functions and C's fmod
/// semantics, their derivatives against central differences away from the jumps, and the
/// language builtins reach the same functions.
#[test]
fn rounding_functions_and_fmod() {
    use tasl::expr::rounding;
    use tasl::expr::{Evaluator, ExprGraph, Type, VarInfo, VarKind};
    let cases = [
        (2.7, 0.8),
        (-2.7, 0.8),
        (2.7, -0.8),
        (-0.3, 2.0),
        (5.3, 1.1),
        (0.4, 3.0),
    ];
    for (a0, b0) in cases {
        let value_and_grad = |a: f64, b: f64| {
            let mut g = ExprGraph::new();
            let (_, a_) = g.add_variable(VarInfo::new("a", VarKind::Feature, a));
            let (_, b_) = g.add_variable(VarInfo::new("b", VarKind::Feature, b));
            let outs = [
                g.call(rounding::floor(), &[a_]).unwrap(),
                g.call(rounding::ceil(), &[a_]).unwrap(),
                g.call(rounding::round(), &[a_]).unwrap(),
                g.call(rounding::sign(), &[a_]).unwrap(),
                g.call(rounding::fmod(), &[a_, b_]).unwrap(),
            ];
            let mut ev = Evaluator::for_all(&g);
            ev.evaluate(&g, 0.0);
            outs.map(|o| {
                let v = ev.raw_value(o.id(), Type::Scalar)[0];
                let t = ev.tangent(o.id(), Type::Scalar, 0);
                (v, [t[0], ev.tangent(o.id(), Type::Scalar, 1)[0]])
            })
        };
        let r = value_and_grad(a0, b0);
        let sign = if a0 > 0.0 {
            1.0
        } else if a0 < 0.0 {
            -1.0
        } else {
            0.0
        };
        let expected = [
            a0.floor(),
            a0.ceil(),
            a0.round(),
            sign,
            a0 - b0 * (a0 / b0).trunc(),
        ];
        for (k, (&(v, _), want)) in r.iter().zip(expected).enumerate() {
            assert!(
                (v - want).abs() < 1e-12,
                "case ({a0}, {b0}) fn {k}: {v} vs {want}"
            );
        }
        // fmod keeps the sign of a.
        assert!(r[4].0 == 0.0 || r[4].0.signum() == a0.signum());
        // Derivatives: central differences (no case sits on a jump).
        let h = 1e-6;
        let (ap, am) = (value_and_grad(a0 + h, b0), value_and_grad(a0 - h, b0));
        let (bp, bm) = (value_and_grad(a0, b0 + h), value_and_grad(a0, b0 - h));
        for (k, &(_, grad)) in r.iter().enumerate() {
            let da = (ap[k].0 - am[k].0) / (2.0 * h);
            let db = (bp[k].0 - bm[k].0) / (2.0 * h);
            assert!(
                (grad[0] - da).abs() < 1e-6 && (grad[1] - db).abs() < 1e-6,
                "case ({a0}, {b0}) fn {k}: AD {grad:?}, FD [{da}, {db}]"
            );
        }
    }
    // Literal values at the ties and signs: halves round away from zero, fmod keeps a's sign.
    let mut g0 = [0.0];
    let mut g1 = [0.0, 0.0];
    for (x, floor, ceil, round, sign) in [
        (0.5, 0.0, 1.0, 1.0, 1.0),
        (-0.5, -1.0, -0.0, -1.0, -1.0),
        (2.5, 2.0, 3.0, 3.0, 1.0),
        (0.0, 0.0, 0.0, 0.0, 0.0),
    ] {
        assert_eq!(rounding::floor().eval(&[x], &mut g0), floor);
        assert_eq!(rounding::ceil().eval(&[x], &mut g0), ceil);
        assert_eq!(rounding::round().eval(&[x], &mut g0), round);
        assert_eq!(rounding::sign().eval(&[x], &mut g0), sign);
    }
    assert_eq!(rounding::fmod().eval(&[-7.0, 3.0], &mut g1), -1.0);
    assert_eq!(rounding::fmod().eval(&[7.0, -3.0], &mut g1), 1.0);
    assert!(rounding::fmod().eval(&[1.0, 0.0], &mut g1).is_nan());
    // The language's builtins are these functions.
    let t = tasl::lang::load_source(
        std::path::Path::new("r.task"),
        "feature a = 2.7\noutput r = floor(a) + ceil(a) + round(a) + sign(a) + fmod(a, 0.8)\n",
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(t.task.outputs().len(), 1);
}
