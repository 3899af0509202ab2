//! User node types (`tasl::expr::Node`): a distance-shaped node (two frames in, a signed
//! distance out, its derivative from witness points and the normal) and a multi-output node,
//! checked against closed-form values, central finite differences through real frame
//! expressions, and the same quantities built from built-in operations.
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use tasl::expr::so3;
use tasl::expr::{
    AnyExpr, Evaluator, ExprGraph, Frame, Node, NodeError, NodeInputs, NodeOutputs, Scalar, Type,
    Value, VarInfo, VarKind,
};

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Two spheres, each fixed on a frame with its centre at a constant offset from the frame's
/// origin (frame coordinates): the signed distance between their surfaces. Its derivative with
/// respect to each frame's twist is the one a proximity query gives: the witness point on each
/// body moves with the body, and the distance changes by the normal component of their
/// relative velocity.
#[derive(Debug)]
struct SphereDistance {
    centres: [Vector3<f64>; 2],
    radii: [f64; 2],
    evaluations: AtomicUsize,
}

impl SphereDistance {
    fn new() -> Self {
        SphereDistance {
            centres: [Vector3::new(0.1, -0.2, 0.05), Vector3::new(-0.15, 0.1, 0.3)],
            radii: [0.2, 0.35],
            evaluations: AtomicUsize::new(0),
        }
    }

    /// Closed form of the value.
    fn distance(
        &self,
        a: (&Matrix3<f64>, &Vector3<f64>),
        b: (&Matrix3<f64>, &Vector3<f64>),
    ) -> f64 {
        let ca = a.1 + a.0 * self.centres[0];
        let cb = b.1 + b.0 * self.centres[1];
        (cb - ca).norm() - self.radii[0] - self.radii[1]
    }
}

impl Node for SphereDistance {
    fn name(&self) -> &str {
        "sphere_distance"
    }
    fn inputs(&self) -> &[Type] {
        &[Type::Frame, Type::Frame]
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Scalar]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let (ra, oa) = inputs.frame(0);
        let (rb, ob) = inputs.frame(1);
        let ca = oa + ra * self.centres[0];
        let cb = ob + rb * self.centres[1];
        let n = (cb - ca).normalize();
        let wa = ca + n * self.radii[0];
        let wb = cb - n * self.radii[1];
        outputs.set_scalar(0, n.dot(&(wb - wa)));
        // ḋ = nᵀ (ẇ_b − ẇ_a), ẇ = ȯ + ω × (w − o), and nᵀ (ω × r) = ωᵀ (r × n).
        for (k, (w, o), sign) in [(0, (wa, oa), -1.0), (1, (wb, ob), 1.0)] {
            let mut block = outputs.jacobian(0, k);
            let row = block.row_mut(0);
            row[..3].copy_from_slice((n * sign).as_slice());
            row[3..].copy_from_slice((((w - o).cross(&n)) * sign).as_slice());
        }
    }
}

/// A node with three inputs of different types and four outputs of different types:
/// `y0 = R (s p) + o`, `y1 = s ‖p‖²`, `y2 = R R_z(s)`, `y3 = (R, o + R p)` for a frame (R, o),
/// a vector p and a scalar s.
#[derive(Debug)]
struct Lever {
    evaluations: AtomicUsize,
}

impl Node for Lever {
    fn name(&self) -> &str {
        "lever"
    }
    fn inputs(&self) -> &[Type] {
        &[Type::Frame, Type::Vector, Type::Scalar]
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Vector, Type::Scalar, Type::Rotation, Type::Frame]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let (r, o) = inputs.frame(0);
        let (p, s) = (inputs.vector(1), inputs.scalar(2));
        let rsp = r * (p * s);
        let rp = r * p;
        outputs.set_vector(0, &(rsp + o));
        outputs.set_scalar(1, s * p.norm_squared());
        outputs.set_rotation(2, &(r * so3::axis_angle(&Vector3::z(), s)));
        outputs.set_frame(3, &r, &(o + rp));
        // y0: ẏ = ȯ + ω × (R s p) + s R ṗ + R p ṡ
        let mut m = nalgebra::Matrix3x6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&-skew(&rsp));
        outputs.jacobian(0, 0).copy_from(&m);
        outputs.jacobian(0, 1).copy_from(&(r * s));
        outputs.jacobian(0, 2).copy_from(&rp);
        // y1
        outputs
            .jacobian(1, 1)
            .copy_from(&(p.transpose() * (2.0 * s)));
        outputs.jacobian(1, 2).set(0, 0, p.norm_squared());
        // y2: ω_out = ω + R e_z ṡ
        let mut b = outputs.jacobian(2, 0);
        for i in 0..3 {
            b.set(i, 3 + i, 1.0);
        }
        outputs.jacobian(2, 2).copy_from(&(r * Vector3::z()));
        // y3: (ȯ + ω × R p + R ṗ, ω)
        let mut m = nalgebra::Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&Matrix3::identity());
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&-skew(&rp));
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&Matrix3::identity());
        outputs.jacobian(3, 0).copy_from(&m);
        let mut m = nalgebra::Matrix6x3::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
        outputs.jacobian(3, 1).copy_from(&m);
    }
}

/// Three joint-like variables and two moving frames built from built-in operations, with time
/// entering frame B (for the ∂/∂t column).
struct Scene {
    g: ExprGraph,
    a: Frame,
    b: Frame,
    s: Scalar,
    p: tasl::expr::Vector,
}

fn scene() -> Scene {
    let mut g = ExprGraph::new();
    let q: Vec<Scalar> = (0..3)
        .map(|k| {
            g.add_variable(VarInfo::new(format!("q{k}"), VarKind::Joint, 0.0))
                .1
        })
        .collect();
    let t = g.time();
    let c = |g: &mut ExprGraph, x: f64| g.constant(x);
    // A = Rz(q0) then a link, then Rx(q1): a two-joint chain.
    let r0 = g.rot_z(q[0]);
    let zero = g.const_vector(Vector3::zeros());
    let j0 = g.frame(r0, zero);
    let link = g.const_frame(&nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(0.3, 0.05, 0.2),
        nalgebra::UnitQuaternion::from_euler_angles(0.2, -0.1, 0.4),
    ));
    let r1 = g.rot_x(q[1]);
    let j1 = g.frame(r1, zero);
    let a0 = g.frame_compose(j0, link);
    let a = g.frame_compose(a0, j1);
    // B: rotation about a tilted axis by q2 + 0.5 t, origin moving with q0 and t.
    let half = c(&mut g, 0.5);
    let ht = g.mul(half, t);
    let angle = g.add(q[2], ht);
    let rb = g.rot_axis_const(Vector3::new(0.3, 1.0, -0.2), angle);
    let bx = c(&mut g, 1.1);
    let bx = g.add(bx, ht);
    let by = g.sin(q[0]);
    let bz = c(&mut g, 0.4);
    let ob = g.vector(bx, by, bz);
    let b = g.frame(rb, ob);
    let s = g.mul(q[1], q[2]);
    let s = g.add(s, t);
    let px = g.cos(q[2]);
    let py = c(&mut g, -0.3);
    let pz = g.mul(q[0], t);
    let p = g.vector(px, py, pz);
    Scene { g, a, b, s, p }
}

/// The tangent of `e` by central differences along variable `col` (or time, at `nvars`),
/// in the engine's convention (angular velocity for rotations, (ȯ, ω) for frames).
fn central_difference(
    g: &ExprGraph,
    ev: &mut Evaluator,
    e: AnyExpr,
    x: &[f64],
    t: f64,
    col: usize,
) -> Vec<f64> {
    let h = 1e-6;
    let at = |ev: &mut Evaluator, sign: f64| {
        let mut y = x.to_vec();
        let mut tt = t;
        if col < x.len() {
            y[col] += sign * h;
        } else {
            tt += sign * h;
        }
        ev.set_positions(&y);
        ev.evaluate(g, tt);
        ev.value(e)
    };
    let (plus, minus) = (at(ev, 1.0), at(ev, -1.0));
    ev.set_positions(x);
    ev.evaluate(g, t);
    let omega = |a: &Matrix3<f64>, b: &Matrix3<f64>| so3::log(&(a * b.transpose())) / (2.0 * h);
    match (plus, minus) {
        (Value::Scalar(a), Value::Scalar(b)) => vec![(a - b) / (2.0 * h)],
        (Value::Vector(a), Value::Vector(b)) => ((a - b) / (2.0 * h)).as_slice().to_vec(),
        (Value::Rotation(a), Value::Rotation(b)) => omega(&a, &b).as_slice().to_vec(),
        (
            Value::Frame {
                rotation: ra,
                origin: oa,
            },
            Value::Frame {
                rotation: rb,
                origin: ob,
            },
        ) => {
            let mut v = ((oa - ob) / (2.0 * h)).as_slice().to_vec();
            v.extend_from_slice(omega(&ra, &rb).as_slice());
            v
        }
        other => panic!("no difference for {other:?}"),
    }
}

fn assert_close(found: &[f64], want: &[f64], tol: f64, what: &str) {
    assert_eq!(found.len(), want.len(), "{what}: lengths");
    for (i, (f, w)) in found.iter().zip(want).enumerate() {
        assert!(
            (f - w).abs() <= tol * (1.0 + w.abs()),
            "{what}[{i}]: {f} vs {w}"
        );
    }
}

const POSES: [[f64; 3]; 4] = [
    [0.3, -0.7, 1.1],
    [-1.2, 0.4, 0.2],
    [2.0, 1.5, -0.8],
    [0.0, 0.0, 0.0],
];

#[test]
fn distance_node_matches_closed_form_and_finite_differences() {
    let Scene { mut g, a, b, .. } = scene();
    let node = Arc::new(SphereDistance::new());
    let out = g.node(node.clone(), &[a.into(), b.into()]).unwrap();
    assert_eq!(out.len(), 1);
    let d = out[0].as_scalar().expect("a scalar output");
    let mut ev = Evaluator::new(&g, &[d.id(), a.id(), b.id()]);
    // The frames depend on q0, q1 (A) and q0, q2, t (B): all four columns.
    assert_eq!(ev.dependencies(d.id()), &[0, 1, 2, 3]);
    for (k, x) in POSES.iter().enumerate() {
        let t = 0.3 * k as f64;
        ev.set_positions(x);
        ev.evaluate(&g, t);
        let frame = |v: Value| match v {
            Value::Frame { rotation, origin } => (rotation, origin),
            _ => unreachable!(),
        };
        let (fa, fb) = (frame(ev.value(a.into())), frame(ev.value(b.into())));
        let want = node.distance((&fa.0, &fa.1), (&fb.0, &fb.1));
        assert!((ev.scalar(d) - want).abs() < 1e-12, "value at pose {k}");
        for col in 0..4 {
            let engine = ev.tangent(d.id(), Type::Scalar, col).to_vec();
            let fd = central_difference(&g, &mut ev, d.into(), x, t, col);
            assert_close(&engine, &fd, 1e-6, &format!("pose {k}, column {col}"));
        }
    }
}

/// The distance node's derivative equals the one of the same distance built from built-in
/// operations (to rounding), so the frame-twist convention is the engine's.
#[test]
fn distance_node_matches_built_in_expression() {
    let Scene { mut g, a, b, .. } = scene();
    let node = Arc::new(SphereDistance::new());
    let d = g.node(node.clone(), &[a.into(), b.into()]).unwrap()[0]
        .as_scalar()
        .unwrap();
    let (ca, cb) = (
        g.const_vector(node.centres[0]),
        g.const_vector(node.centres[1]),
    );
    let (ca, cb) = (g.frame_apply(a, ca), g.frame_apply(b, cb));
    let delta = g.vsub(cb, ca);
    let norm = g.norm(delta);
    let radii = g.constant(node.radii[0] + node.radii[1]);
    let reference = g.sub(norm, radii);
    let mut ev = Evaluator::new(&g, &[d.id(), reference.id()]);
    for (k, x) in POSES.iter().enumerate() {
        ev.set_positions(x);
        ev.evaluate(&g, 0.1 * k as f64);
        assert!((ev.scalar(d) - ev.scalar(reference)).abs() < 1e-12);
        for col in 0..4 {
            let (u, w) = (
                ev.tangent(d.id(), Type::Scalar, col)[0],
                ev.tangent(reference.id(), Type::Scalar, col)[0],
            );
            assert!((u - w).abs() < 1e-12, "pose {k}, column {col}: {u} vs {w}");
        }
    }
}

#[test]
fn multi_output_node_matches_finite_differences_and_built_ins() {
    let Scene { mut g, a, s, p, .. } = scene();
    let node = Arc::new(Lever {
        evaluations: AtomicUsize::new(0),
    });
    let out = g
        .node(node.clone(), &[a.into(), p.into(), s.into()])
        .unwrap();
    let types: Vec<Type> = out.iter().map(|e| e.ty()).collect();
    assert_eq!(
        types,
        [Type::Vector, Type::Scalar, Type::Rotation, Type::Frame]
    );
    // The same quantities from built-in operations.
    let sp = g.vscale(s, p);
    let y0 = g.frame_apply(a, sp);
    let pp = g.dot(p, p);
    let y1 = g.mul(s, pp);
    let ra = g.frame_rotation(a);
    let rz = g.rot_z(s);
    let y2 = g.rot_compose(ra, rz);
    let oa = g.frame_origin(a);
    let rp = g.rot_apply(ra, p);
    let o3 = g.vadd(oa, rp);
    let y3 = g.frame(ra, o3);
    let built: [AnyExpr; 4] = [y0.into(), y1.into(), y2.into(), y3.into()];
    let roots: Vec<_> = out.iter().chain(built.iter()).map(|e| e.id()).collect();
    let mut ev = Evaluator::new(&g, &roots);
    for (k, x) in POSES.iter().enumerate() {
        let t = 0.2 + 0.3 * k as f64;
        ev.set_positions(x);
        let before = node.evaluations.load(Ordering::Relaxed);
        ev.evaluate(&g, t);
        assert_eq!(
            node.evaluations.load(Ordering::Relaxed) - before,
            1,
            "one node evaluation per graph evaluation, for four outputs"
        );
        for (j, (e, r)) in out.iter().zip(built.iter()).enumerate() {
            let (u, w) = (ev.value(*e).to_flat(), ev.value(*r).to_flat());
            assert_close(&u, &w, 1e-12, &format!("output {j} value, pose {k}"));
            for col in 0..4 {
                let engine = ev.tangent(e.id(), e.ty(), col).to_vec();
                let reference = ev.tangent(r.id(), r.ty(), col).to_vec();
                assert_close(&engine, &reference, 1e-12, &format!("output {j} col {col}"));
                let fd = central_difference(&g, &mut ev, *e, x, t, col);
                assert_close(&engine, &fd, 1e-6, &format!("output {j} col {col} (fd)"));
            }
        }
    }
}

#[test]
fn outputs_depend_on_the_inputs_columns_only() {
    let mut g = ExprGraph::new();
    let (_, q0) = g.add_variable(VarInfo::new("q0", VarKind::Joint, 0.2));
    let (_, _q1) = g.add_variable(VarInfo::new("q1", VarKind::Joint, 0.1));
    let (_, q2) = g.add_variable(VarInfo::new("q2", VarKind::Joint, -0.4));
    let zero = g.const_vector(Vector3::zeros());
    let ra = g.rot_z(q0);
    let a = g.frame(ra, zero);
    let x = g.constant(1.0);
    let y = g.vector(x, q2, x);
    let rb = g.rot_y(x);
    let b = g.frame(rb, y);
    let d = g
        .node(Arc::new(SphereDistance::new()), &[a.into(), b.into()])
        .unwrap()[0];
    let ev = Evaluator::new(&g, &[d.id()]);
    assert_eq!(ev.dependencies(d.id()), &[0, 2]);
}

#[test]
fn the_same_node_on_the_same_inputs_is_one_evaluation() {
    let Scene { mut g, a, b, .. } = scene();
    let node: Arc<dyn Node> = Arc::new(SphereDistance::new());
    let first = g.node(node.clone(), &[a.into(), b.into()]).unwrap();
    let len = g.len();
    let again = g.node(node.clone(), &[a.into(), b.into()]).unwrap();
    assert_eq!(first, again);
    assert_eq!(g.len(), len, "no new graph nodes");
    let swapped = g.node(node, &[b.into(), a.into()]).unwrap();
    assert_ne!(first, swapped);
    // Another object of the same type is another node.
    let other = g
        .node(Arc::new(SphereDistance::new()), &[a.into(), b.into()])
        .unwrap();
    assert_ne!(first, other);
}

#[test]
fn wrong_inputs_are_errors() {
    let Scene { mut g, a, s, p, .. } = scene();
    let node: Arc<dyn Node> = Arc::new(SphereDistance::new());
    assert_eq!(
        g.node(node.clone(), &[a.into()]),
        Err(NodeError::InputCount {
            node: "sphere_distance".into(),
            expected: 2,
            found: 1
        })
    );
    let err = g.node(node, &[a.into(), p.into()]).unwrap_err();
    assert_eq!(
        err,
        NodeError::InputType {
            node: "sphere_distance".into(),
            index: 1,
            expected: Type::Frame,
            found: Type::Vector
        }
    );
    assert_eq!(
        err.to_string(),
        "node 'sphere_distance': input 1 must be a frame, got a vector"
    );

    #[derive(Debug)]
    struct Nothing;
    impl Node for Nothing {
        fn name(&self) -> &str {
            "nothing"
        }
        fn inputs(&self) -> &[Type] {
            &[Type::Scalar]
        }
        fn outputs(&self) -> &[Type] {
            &[]
        }
        fn eval(&self, _: NodeInputs<'_>, _: NodeOutputs<'_>) {}
    }
    assert!(matches!(
        g.node(Arc::new(Nothing), &[s.into()]),
        Err(NodeError::OutputCount { found: 0, .. })
    ));
}

/// The evaluator zeroes the Jacobian before each call: a node that writes a block only on
/// some evaluations leaves no stale derivative behind.
#[test]
fn jacobian_starts_at_zero_each_evaluation() {
    #[derive(Debug)]
    struct Switch;
    impl Node for Switch {
        fn name(&self) -> &str {
            "switch"
        }
        fn inputs(&self) -> &[Type] {
            &[Type::Scalar]
        }
        fn outputs(&self) -> &[Type] {
            &[Type::Scalar]
        }
        fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
            let x = inputs.scalar(0);
            if x > 0.0 {
                outputs.set_scalar(0, 3.0 * x);
                outputs.jacobian(0, 0).set(0, 0, 3.0);
            } else {
                outputs.set_scalar(0, 0.0);
            }
        }
    }
    let mut g = ExprGraph::new();
    let (_, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 1.0));
    let y = g.node(Arc::new(Switch), &[x.into()]).unwrap()[0];
    let mut ev = Evaluator::new(&g, &[y.id()]);
    ev.evaluate(&g, 0.0);
    assert_eq!(ev.tangent(y.id(), Type::Scalar, 0), &[3.0]);
    ev.set_positions(&[-1.0]);
    ev.evaluate(&g, 0.0);
    assert_eq!(ev.tangent(y.id(), Type::Scalar, 0), &[0.0]);
}
