//! The MuJoCo library's version, checked against the bindings' at every world load.

use super::MujocoError;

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
