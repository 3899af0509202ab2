//! The distance node: the signed distance between two bodies as an expression.

use super::query::{signed_distance, Proximity};
use super::shape::Body;
use crate::expr::{Node, NodeInputs, NodeOutputs, Type};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use std::sync::Arc;

/// The signed distance between body A attached to frame input 0 and body B attached to
/// frame input 1 (a robot link, an obstacle whose pose is constant, an expression of time
/// or an input).
///
/// Its derivative comes from the witness points p_A, p_B and the unit normal n from A to B:
/// `ḋ = n·(v_B(p_B) − v_A(p_A))`, the velocity of each witness point as a point fixed on its
/// body. That holds for penetrating pairs too (parry's contact query gives the deepest
/// points and the penetration normal), so the gradient stays defined when `d < 0`. Where the
/// witness points jump (two faces equally near, concentric spheres) the derivative is the one
/// of the pair of features parry reports. Beyond the activation distance the value is a lower
/// bound (at least the activation distance) with a zero derivative: a `target_lower` below
/// the activation distance leaves such a row inactive, and the exact query is skipped.
#[derive(Debug)]
pub struct DistanceNode {
    name: String,
    a: Arc<Body>,
    b: Arc<Body>,
    activation: f64,
}

impl DistanceNode {
    /// The distance between `a` and `b`, evaluated exactly while it is below `activation`
    /// (m; `f64::INFINITY` for always).
    pub fn new(a: Arc<Body>, b: Arc<Body>, activation: f64) -> DistanceNode {
        DistanceNode {
            name: format!("distance({}, {})", a.name, b.name),
            a,
            b,
            activation,
        }
    }

    /// The query this node evaluates, at the given frames.
    pub fn query(&self, frame_a: &Isometry3<f64>, frame_b: &Isometry3<f64>) -> Proximity {
        signed_distance(&self.a, frame_a, &self.b, frame_b, self.activation)
    }
}

/// A frame input as an isometry.
fn isometry(inputs: &NodeInputs<'_>, k: usize) -> Isometry3<f64> {
    let (r, o) = inputs.frame(k);
    let rotation = UnitQuaternion::from_matrix(&r);
    Isometry3::from_parts(Translation3::from(o), rotation)
}

impl Node for DistanceNode {
    fn name(&self) -> &str {
        &self.name
    }
    fn inputs(&self) -> &[Type] {
        &[Type::Frame, Type::Frame]
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Scalar]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        let (fa, fb) = (isometry(&inputs, 0), isometry(&inputs, 1));
        let p = self.query(&fa, &fb);
        outputs.set_scalar(0, p.distance);
        if !p.active {
            return;
        }
        let n = p.normal;
        // A point p fixed on a frame with origin o moves with ȯ + ω × (p − o), so
        // n·ṗ = n·ȯ + ω·((p − o) × n).
        let ra: Vector3<f64> = (p.point_a - fa.translation.vector).cross(&n);
        let rb: Vector3<f64> = (p.point_b - fb.translation.vector).cross(&n);
        let mut ja = outputs.jacobian(0, 0);
        let row = ja.row_mut(0);
        row[..3].copy_from_slice((-n).as_slice());
        row[3..].copy_from_slice((-ra).as_slice());
        let mut jb = outputs.jacobian(0, 1);
        let row = jb.row_mut(0);
        row[..3].copy_from_slice(n.as_slice());
        row[3..].copy_from_slice(rb.as_slice());
    }
}
