//! Robot implementations of [`crate::runtime::Robot`].
//!
//! * [`KinematicArm`]: a simulated arm whose joints follow the commanded velocities exactly.

pub mod kinematic;

pub use kinematic::KinematicArm;
