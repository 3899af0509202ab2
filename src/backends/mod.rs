//! Robot backends: implementations of [`crate::runtime::Robot`], and the wrappers that add to
//! one.
//!
//! * [`KinematicArm`]: a simulated arm whose joints follow the commanded velocities exactly.
//! * [`contact::CompliantArm`]: the kinematic arm touching a task's declared compliant
//!   environment, with a simulated force/torque sensor.
//! * [`udp`]: a robot over the network, speaking the tasl robot protocol
//!   (`docs/robot-protocol.md`), and the robot side that serves an arm with it.
//! * [`gripper::GripperJoint`]: the dual-mode gripper on a joint, at its own rate.
//! * [`torque_wrench::TorqueWrench`]: wrench inputs estimated from a robot's joint torques.
//! * [`mujoco`]: (feature `mujoco`) a MuJoCo world with the task's robot in it
//!   (`mujoco::MujocoRobot`); [`scene_template`]: the `${NAME}` placeholders of scene files.

pub mod contact;
pub mod gripper;
pub mod kinematic;
pub mod mujoco;
pub mod scene_template;
pub(crate) mod torque_wrench;
pub mod udp;

pub use kinematic::KinematicArm;
