//! Robot implementations of [`crate::runtime::Robot`].
//!
//! * [`KinematicArm`]: a simulated arm whose joints follow the commanded velocities exactly.
//! * [`udp`]: a robot over the network, speaking the tasl robot protocol
//!   (`docs/robot-protocol.md`), and the robot side that serves an arm with it.
//! * [`gripper::GripperJoint`]: the dual-mode gripper on a joint, at its own rate.
//! * [`torque_wrench::TorqueWrench`]: wrench inputs estimated from a robot's joint torques.
//! * [`mujoco::MujocoRobot`] (feature `mujoco`): a MuJoCo world with the task's robot in it.

pub mod gripper;
pub mod kinematic;
#[cfg(feature = "mujoco")]
pub mod mujoco;
pub mod torque_wrench;
pub mod udp;

pub use kinematic::KinematicArm;
