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
mod error;
mod mjcf;
mod noise;
pub mod teacher;
mod tool;
mod world;

pub use error::MujocoError;
pub use noise::{uniform_in_ball, FtNoise};
pub use tool::{contact_tool, tool_from_urdf, ContactTool, UrdfTool};
pub use world::{
    FtSensorSpec, MujocoWorld, RobotPlacement, ServoGains, SiteSpec, ToolSpec, WorldOptions,
    Wrench, TOOL_INERTIA_RADIUS,
};

/// The MuJoCo version the bindings were generated for, as `major.minor.patch`.
pub fn bindings_version() -> String {
    version_string(mujoco_rs::mujoco_c::mjVERSION_HEADER as i64)
}

fn version_string(v: i64) -> String {
    format!("{}.{}.{}", v / 1_000_000, (v / 1000) % 1000, v % 1000)
}

/// The version of the loaded `libmujoco`, from `mj_versionString()`.
#[allow(unsafe_code)]
pub fn library_version() -> String {
    // SAFETY: mj_versionString returns a pointer to a static NUL-terminated string of the
    // library; it has no preconditions.
    let s = unsafe { std::ffi::CStr::from_ptr(mujoco_rs::mujoco_c::mj_versionString()) };
    s.to_string_lossy().into_owned()
}

/// The numeric version of the loaded library (`mj_version()`, 3017000 for 3.17.0).
#[allow(unsafe_code)]
pub fn library_version_number() -> i64 {
    // SAFETY: mj_version is a pure query with no preconditions.
    unsafe { mujoco_rs::mujoco_c::mj_version() as i64 }
}

/// Checks that the loaded library is the version of the bindings.
pub fn check_library_version() -> Result<(), MujocoError> {
    if library_version_number() == mujoco_rs::mujoco_c::mjVERSION_HEADER as i64 {
        Ok(())
    } else {
        Err(MujocoError::VersionMismatch {
            loaded: format!(
                "{} ({})",
                library_version(),
                version_string(library_version_number())
            ),
            expected: bindings_version(),
        })
    }
}
