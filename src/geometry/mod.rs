//! Proximity: collision shapes, signed distances and their derivatives, for collision
//! avoidance between robot links, obstacles and the robot itself.
//!
//! - [`shape`]: a [`Body`] is a set of convex parts rigidly attached to one frame (a URDF
//!   link's `<collision>` elements, or an obstacle declared in a task). Meshes (STL, OBJ, DAE)
//!   are loaded with mesh-loader and used as their convex hulls.
//! - [`mesh`]: `package://` resolution through a search path and mesh loading.
//! - [`query`]: the signed distance between two bodies with its witness points and normal
//!   (parry3d's contact query, which also covers penetration), with an activation distance
//!   beyond which the exact query is skipped.
//! - [`node`]: [`DistanceNode`], the expression-graph node whose value is that distance and
//!   whose Jacobian is `ḋ = n·(v_B(p_B) − v_A(p_A))` from the witness points (as eTaSL does).
//! - [`pairs`]: which link pairs a self-collision check uses (adjacent links and an SRDF's
//!   `<disable_collisions>` excluded).
//!
//! parry3d-f64 0.31 works with glam types; this module converts at its boundary, so the rest
//! of tasl sees nalgebra only.

pub mod mesh;
pub mod node;
pub mod pairs;
pub mod query;
pub mod ray;
pub mod shape;

pub use node::DistanceNode;
pub use pairs::{self_collision_pairs, SrdfError};
pub use query::{signed_distance, Proximity};
pub use ray::{RangeSensorNode, RayHit};
pub use shape::{Body, GeometryError, Part};
