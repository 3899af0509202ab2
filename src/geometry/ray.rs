//! Virtual range sensors: a ray from a frame's origin along its z axis, with a maximum range,
//! against a set of bodies (a sensor-skin element).

use super::shape::{to_na, to_pose, Body};
use crate::expr::{Node, NodeInputs, NodeOutputs, Type};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::Vector;
use parry3d_f64::query::Ray;
use std::sync::Arc;

/// Where a ray first meets a body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Distance along the ray (m).
    pub range: f64,
    /// Index of the body hit.
    pub body: usize,
    /// Outward surface normal at the hit point, world frame.
    pub normal: Vector3<f64>,
}

/// The first hit of the ray from `origin` along the unit `direction` within `max_range`
/// among `bodies` at `poses`, or `None`. A ray starting inside a body hits it at range 0.
pub fn cast(
    origin: Vector3<f64>,
    direction: Vector3<f64>,
    max_range: f64,
    bodies: &[Arc<Body>],
    poses: &[Isometry3<f64>],
) -> Option<RayHit> {
    let ray = Ray::new(
        Vector::new(origin.x, origin.y, origin.z),
        Vector::new(direction.x, direction.y, direction.z),
    );
    let mut best: Option<RayHit> = None;
    for (k, (b, pose)) in bodies.iter().zip(poses).enumerate() {
        let world = to_pose(pose);
        for part in &b.parts {
            let limit = best.map_or(max_range, |h| h.range);
            if let Some(hit) =
                part.shape
                    .cast_ray_and_get_normal(&(world * part.pose), &ray, limit, true)
            {
                if hit.time_of_impact <= limit && hit.time_of_impact.is_finite() {
                    best = Some(RayHit {
                        range: hit.time_of_impact,
                        body: k,
                        normal: to_na(hit.normal),
                    });
                }
            }
        }
    }
    best
}

/// A range sensor: input 0 is the sensor frame (the ray leaves its origin along its z axis),
/// inputs 1.. are the frames of the bodies it sees. The value is the range to the first hit,
/// or `max_range` when nothing is within it.
///
/// The derivative keeps the hit point p = o + r·u on the surface it meets (normal m): from
/// m·(ȯ + ṙ u + r ω × u − v_B(p)) = 0,
/// `ṙ = m·(v_B(p) − ȯ − r ω × u) / (m·u)`. At grazing incidence (m·u → 0) the range jumps
/// and the derivative is set to zero; beyond the maximum range it is zero too.
#[derive(Debug)]
pub struct RangeSensorNode {
    name: String,
    max_range: f64,
    bodies: Vec<Arc<Body>>,
    types: Vec<Type>,
}

impl RangeSensorNode {
    /// A sensor of range `max_range` (m) that sees `bodies`.
    pub fn new(max_range: f64, bodies: Vec<Arc<Body>>) -> RangeSensorNode {
        RangeSensorNode {
            name: format!("range_sensor({} bodies)", bodies.len()),
            max_range,
            types: vec![Type::Frame; bodies.len() + 1],
            bodies,
        }
    }
}

fn isometry(inputs: &NodeInputs<'_>, k: usize) -> Isometry3<f64> {
    let (r, o) = inputs.frame(k);
    Isometry3::from_parts(Translation3::from(o), UnitQuaternion::from_matrix(&r))
}

impl Node for RangeSensorNode {
    fn name(&self) -> &str {
        &self.name
    }
    fn inputs(&self) -> &[Type] {
        &self.types
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Scalar]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        let sensor = isometry(&inputs, 0);
        let poses: Vec<Isometry3<f64>> = (1..inputs.len()).map(|k| isometry(&inputs, k)).collect();
        let o = sensor.translation.vector;
        let u = sensor.rotation * Vector3::z();
        let Some(hit) = cast(o, u, self.max_range, &self.bodies, &poses) else {
            outputs.set_scalar(0, self.max_range);
            return;
        };
        outputs.set_scalar(0, hit.range);
        let m = hit.normal;
        let mu = m.dot(&u);
        if mu.abs() < 1e-6 {
            return;
        }
        let r = hit.range;
        let p = o + u * r;
        let mut ja = outputs.jacobian(0, 0);
        let row = ja.row_mut(0);
        row[..3].copy_from_slice((-m / mu).as_slice());
        row[3..].copy_from_slice((-(u.cross(&m)) * (r / mu)).as_slice());
        let ob = poses[hit.body].translation.vector;
        let mut jb = outputs.jacobian(0, hit.body + 1);
        let row = jb.row_mut(0);
        row[..3].copy_from_slice((m / mu).as_slice());
        row[3..].copy_from_slice(((p - ob).cross(&m) / mu).as_slice());
    }
}
