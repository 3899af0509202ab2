//! The dual-mode gripper of seed 001 (section 4.4), in one place.
//!
//! * [`controller`]: the control law alone ([`DualModeGripper`]): position control of the grip
//!   width before contact, PID control of the grip force once in contact.
//! * [`joint`]: that law on a joint of the robot ([`GripperJoint`]), a [`crate::runtime::Robot`]
//!   wrapper run at its own rate inside the run loop, with an optional simulated object.

pub mod controller;
pub mod joint;

pub use controller::{DualModeGripper, GripMode, GripperError, GripperSettings};
pub use joint::{GraspedObject, GripperConfig, GripperJoint, GripperJointError, GripperRecord};
