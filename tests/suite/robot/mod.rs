//! URDF loading and validation, kinematics, kinematic expressions, the `tasl urdf` command.

mod cli;
mod dynamics;
mod expressions;
mod kinematics;
mod multi;
mod pinocchio;
mod real_world;
mod retarget;
pub(crate) mod udp;
mod validation;
