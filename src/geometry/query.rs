//! The signed distance between two bodies, with witness points and normal.

use super::shape::{to_na, Body, ShapeKind};
use nalgebra::{Isometry3, Vector3};
use parry3d_f64::query;

/// The largest distance parry is asked to report (its prediction distance): an infinite
/// activation distance stands for this.
const FAR: f64 = 1e3;

/// The signed distance between two bodies at given poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    /// Signed distance (m): positive apart, negative when penetrating (minus the depth).
    pub distance: f64,
    /// Witness point on A, world frame.
    pub point_a: Vector3<f64>,
    /// Witness point on B, world frame.
    pub point_b: Vector3<f64>,
    /// Unit normal from A towards B: `distance = normal · (point_b − point_a)`.
    pub normal: Vector3<f64>,
    /// False when the bodies are farther apart than the activation distance: then
    /// `distance` is only a lower bound of the true distance (at least the activation
    /// distance) and the witness points and normal are zero.
    pub active: bool,
}

impl Proximity {
    fn inactive(lower_bound: f64) -> Proximity {
        Proximity {
            distance: lower_bound,
            point_a: Vector3::zeros(),
            point_b: Vector3::zeros(),
            normal: Vector3::zeros(),
            active: false,
        }
    }
}

/// The signed distance between `a` at pose `pose_a` and `b` at `pose_b` (world frame): the
/// smallest over their pairs of parts, from parry's contact query (which gives the
/// penetration depth and normal of overlapping shapes). Pairs whose bounding spheres are
/// farther apart than `activation` are skipped; when every pair is, the result is
/// [inactive](Proximity::active). Pairs of planes are skipped (their distance is not defined).
pub fn signed_distance(
    a: &Body,
    pose_a: &Isometry3<f64>,
    b: &Body,
    pose_b: &Isometry3<f64>,
    activation: f64,
) -> Proximity {
    let prediction = activation.min(FAR);
    if !a.is_unbounded() && !b.is_unbounded() {
        let gap = (pose_a * nalgebra::Point3::from(a.bound.0)
            - pose_b * nalgebra::Point3::from(b.bound.0))
        .norm()
            - a.bound.1
            - b.bound.1;
        if gap > prediction {
            return Proximity::inactive(gap);
        }
    }
    let (wa, wb) = (super::shape::to_pose(pose_a), super::shape::to_pose(pose_b));
    let mut best: Option<Proximity> = None;
    let mut lower_bound = f64::INFINITY;
    for pa in &a.parts {
        let (ca, ra) = pa.bounding_sphere();
        let ca = pose_a * nalgebra::Point3::from(ca);
        for pb in &b.parts {
            if pa.kind == ShapeKind::Plane && pb.kind == ShapeKind::Plane {
                continue;
            }
            let (cb, rb) = pb.bounding_sphere();
            let gap = (ca - pose_b * nalgebra::Point3::from(cb)).norm() - ra - rb;
            if gap > prediction {
                lower_bound = lower_bound.min(gap);
                continue;
            }
            let (qa, qb) = (wa * pa.pose, wb * pb.pose);
            // parry 0.31 reports a wrong `dist` for (shape, half-space) though its points are
            // right; (half-space, shape) is correct, so a plane always goes first.
            let flipped = pb.kind == ShapeKind::Plane;
            let c = if flipped {
                query::contact(&qb, pb.shape.as_ref(), &qa, pa.shape.as_ref(), prediction)
            } else {
                query::contact(&qa, pa.shape.as_ref(), &qb, pb.shape.as_ref(), prediction)
            };
            match c {
                Ok(Some(c)) if c.dist.is_finite() => {
                    let (point_a, point_b, normal) = if flipped {
                        (to_na(c.point2), to_na(c.point1), -to_na(c.normal1))
                    } else {
                        (to_na(c.point1), to_na(c.point2), to_na(c.normal1))
                    };
                    if best.is_none_or(|p| c.dist < p.distance) {
                        best = Some(Proximity {
                            distance: c.dist,
                            point_a,
                            point_b,
                            normal,
                            active: true,
                        });
                    }
                }
                // Farther apart than the prediction distance.
                _ => lower_bound = lower_bound.min(prediction),
            }
        }
    }
    best.unwrap_or_else(|| Proximity::inactive(lower_bound))
}
