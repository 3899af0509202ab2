//! A control tick must not allocate: after the evaluator is built, `evaluate` runs on the
//! buffers it allocated up front. Checked with a counting global allocator, counted per
//! thread, so other tests cannot disturb the count.

use crate::alloc_count::{ALLOCATIONS, COUNTING};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;
use tasl::expr::{
    AnyExpr, Evaluator, ExprGraph, ExprId, Node, NodeInputs, NodeOutputs, Type, VarInfo, VarKind,
};

/// A user node of two frames: the distance between their origins, and the midpoint.
#[derive(Debug)]
struct Between;

impl Node for Between {
    fn name(&self) -> &str {
        "between"
    }
    fn inputs(&self) -> &[Type] {
        &[Type::Frame, Type::Frame]
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Scalar, Type::Vector]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        let ((_, a), (_, b)) = (inputs.frame(0), inputs.frame(1));
        let n = (b - a).normalize();
        outputs.set_scalar(0, (b - a).norm());
        outputs.set_vector(1, &((a + b) * 0.5));
        outputs.jacobian(0, 0).row_mut(0)[..3].copy_from_slice((-n).as_slice());
        outputs.jacobian(0, 1).row_mut(0)[..3].copy_from_slice(n.as_slice());
        for k in 0..2 {
            let mut block = outputs.jacobian(1, k);
            for i in 0..3 {
                block.set(i, i, 0.5);
            }
        }
    }
}

/// Allocations made by the current thread while running `f`.
fn allocations_in(f: impl FnOnce()) -> usize {
    let before = ALLOCATIONS.with(|n| n.get());
    COUNTING.with(|c| c.set(true));
    f();
    COUNTING.with(|c| c.set(false));
    ALLOCATIONS.with(|n| n.get()) - before
}

/// A 7-joint serial chain (constant link offsets, revolute joints about constant axes) and the
/// pose error of its end effector against a constant target: origin difference and the
/// rotation vector of R_ee R_targetᵀ.
fn seven_joint_chain() -> (ExprGraph, Vec<ExprId>) {
    let axes = [
        Vector3::z(),
        Vector3::y(),
        Vector3::z(),
        Vector3::y(),
        Vector3::z(),
        Vector3::y(),
        Vector3::new(1.0, 1.0, 0.0),
    ];
    let mut g = ExprGraph::new();
    let zero = g.const_vector(Vector3::zeros());
    let mut ee = g.const_frame(&Isometry3::identity());
    for (i, axis) in axes.iter().enumerate() {
        let (_, q) = g.add_variable(VarInfo::new(
            format!("j{i}"),
            VarKind::Joint,
            0.1 * i as f64,
        ));
        let link = Isometry3::from_parts(
            Translation3::new(0.05 * i as f64, 0.0, 0.3),
            UnitQuaternion::from_euler_angles(0.1, 0.0, 0.2 * i as f64),
        );
        let link = g.const_frame(&link);
        let r = g.rot_axis_const(*axis, q);
        let joint = g.frame(r, zero);
        let step = g.frame_compose(link, joint);
        ee = g.frame_compose(ee, step);
    }
    let target = g.const_frame(&Isometry3::from_parts(
        Translation3::new(0.2, 0.1, 1.5),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 0.5),
    ));
    let diff = g
        .difference(ee.into(), target.into())
        .expect("frames of one type");
    let rows = g.error_rows(diff);
    let pose = match diff {
        AnyExpr::Frame(f) => f,
        other => panic!("difference of frames is a {}", other.ty()),
    };
    let rot = g.frame_rotation(pose);
    let rotvec = g.rotvec(rot);
    let mut roots: Vec<ExprId> = rows.iter().map(|s| s.id()).collect();
    roots.push(rotvec.id());
    roots.push(ee.id());
    // A user node with two outputs: its evaluation must not allocate either.
    let between = g
        .node(Arc::new(Between), &[ee.into(), target.into()])
        .expect("two frames");
    roots.extend(between.iter().map(|e| e.id()));
    (g, roots)
}

#[test]
fn evaluate_does_not_allocate() {
    let (g, roots) = seven_joint_chain();
    let mut ev = Evaluator::new(&g, &roots);
    ev.evaluate(&g, 0.0);
    let n = ev.num_variables();
    assert_eq!(n, 7);
    let mut x = vec![0.0; n];
    let mut checksum = 0.0;
    let count = allocations_in(|| {
        for tick in 0..100 {
            for (i, xi) in x.iter_mut().enumerate() {
                *xi = 0.3 * ((tick as f64) * 0.05 + i as f64).sin();
            }
            ev.set_positions(&x);
            ev.evaluate(&g, tick as f64 * 0.01);
            // read results the way a controller would, without copying into new buffers
            for r in &roots {
                checksum += ev.tangent(*r, g.type_of(*r), 0)[0];
            }
        }
    });
    assert!(checksum.is_finite());
    assert_eq!(count, 0, "evaluate() allocated {count} times in 100 ticks");
}

/// The counter works: the same window around an allocating operation counts it.
#[test]
fn the_counter_sees_allocations() {
    let count = allocations_in(|| {
        let v: Vec<f64> = std::hint::black_box(vec![1.0; 16]);
        std::hint::black_box(&v);
    });
    assert!(count >= 1, "allocation not counted");
    let (g, roots) = seven_joint_chain();
    // Building an evaluator allocates (that is where its buffers come from).
    let count = allocations_in(|| {
        std::hint::black_box(Evaluator::new(&g, &roots));
    });
    assert!(count > 0);
}
