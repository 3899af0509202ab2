//! MuJoCo 3.17.0 as a physics-grade simulated world (cargo feature `mujoco`).
//!
//! A scene file (MJCF) holds the objects to touch; the task's own URDF robot is exported to
//! MJCF with the same link and joint names and added to the scene's `<worldbody>`
//! ([`WorldOptions::robot`]). Joints follow a commanded velocity through a stiff servo
//! ([`ServoGains`]); the measured joint state is MuJoCo's; force/torque sensors at sites report
//! in the sensor frame with optional noise and drift ([`FtNoise`]). [`MujocoWorld::step`] runs an
//! integer number of MuJoCo substeps, so MuJoCo's time is the caller's tick time.
//!
//! The library: `bash scripts/setup-mujoco.sh` unpacks `libmujoco.so.3.17.0` from the PyPI
//! wheel and prints `MUJOCO_DYNAMIC_LINK_DIR`; build.rs adds that folder as an rpath. When the
//! library is missing at run time the dynamic loader stops the program before `main` with
//! "error while loading shared libraries: libmujoco.so.3.17.0" — that cannot be caught from
//! Rust; the fix is to run the setup script and rebuild. A library of another version is caught
//! by [`check_library_version`], which every world load calls.
//!
//! [`MujocoOptions`], what a run asks of the world, is always built, so a build without the
//! feature can refuse a MuJoCo run with a clear message; everything else needs the feature.

mod options;
pub use options::MujocoOptions;

#[cfg(feature = "mujoco")]
mod error;
#[cfg(feature = "mujoco")]
mod mjcf;
#[cfg(feature = "mujoco")]
mod noise;
#[cfg(feature = "mujoco")]
mod tool;
#[cfg(feature = "mujoco")]
mod world;

#[cfg(feature = "mujoco")]
pub use error::MujocoError;
#[cfg(feature = "mujoco")]
pub use noise::{uniform_in_ball, FtNoise};
#[cfg(feature = "mujoco")]
pub use tool::{contact_tool, tool_from_urdf, ContactTool, UrdfTool};
#[cfg(feature = "mujoco")]
pub use world::{
    FtSensorSpec, MujocoWorld, RobotPlacement, ServoGains, SiteSpec, ToolSpec, WorldOptions,
    Wrench, TOOL_INERTIA_RADIUS,
};
#[cfg(feature = "mujoco")]
mod robot;
#[cfg(feature = "mujoco")]
mod version;
#[cfg(feature = "mujoco")]
pub use robot::{MujocoRobot, Recorded, SceneRecord};
#[cfg(feature = "mujoco")]
pub use version::{
    bindings_version, check_library_version, library_version, library_version_number,
};
#[cfg(feature = "mujoco")]
mod setup;
#[cfg(feature = "mujoco")]
pub use setup::{robot_in_scene, SharedSceneRecord, TaskInWorld};
