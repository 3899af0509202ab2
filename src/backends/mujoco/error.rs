//! Errors of the MuJoCo world: each names the file and the thing that is wrong.
use thiserror::Error;

/// Everything that can go wrong when building or stepping a MuJoCo world.
#[derive(Debug, Error)]
pub enum MujocoError {
    /// The loaded `libmujoco` is not the version the bindings were generated for.
    #[error(
        "the loaded MuJoCo library is version {loaded} but the bindings (mujoco-rs 7.0.0) need {expected}: run `bash scripts/setup-mujoco.sh` and export the MUJOCO_DYNAMIC_LINK_DIR it prints, then rebuild"
    )]
    VersionMismatch {
        /// `mj_versionString()` of the loaded library.
        loaded: String,
        /// The version of the bindings.
        expected: String,
    },
    /// A file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The file as given.
        file: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The scene file is not well-formed XML.
    #[error("{file}: not well-formed XML: {message}")]
    SceneXml {
        /// The scene file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// The scene file is XML but not a usable MJCF scene.
    #[error("{file}: {message}")]
    Scene {
        /// The scene file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The robot URDF uses something the MJCF export does not support.
    #[error("{urdf}: {what} cannot be simulated in MuJoCo: {why}")]
    Unsupported {
        /// The URDF source name.
        urdf: String,
        /// The element (joint, link, mesh) that is not supported.
        what: String,
        /// Why, and what to do.
        why: String,
    },
    /// A collision mesh of the URDF was not found.
    #[error(
        "{urdf}: link `{link}`: mesh `{filename}` not found (tried {tried}); pass the folder holding the package (for `package://NAME/...`, the folder containing NAME) with `tasl run --package-path DIR` or ROS_PACKAGE_PATH"
    )]
    MeshNotFound {
        /// The URDF source name.
        urdf: String,
        /// The link whose collision uses the mesh.
        link: String,
        /// The mesh file name as written in the URDF.
        filename: String,
        /// The candidate paths that were tried, comma separated.
        tried: String,
    },
    /// A tool, site or sensor refers to a link/body/site that does not exist.
    #[error("{what} `{name}` not found{hint}")]
    NotFound {
        /// Kind of object ("link", "site", "sensor", "joint").
        what: &'static str,
        /// The name asked for.
        name: String,
        /// A suggestion or context, starting with "; " when not empty.
        hint: String,
    },
    /// MuJoCo rejected the merged model.
    #[error("{file}: MuJoCo could not compile the scene with the robot: {message}")]
    Compile {
        /// The scene file.
        file: String,
        /// MuJoCo's message.
        message: String,
    },
    /// A vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// What the vector is.
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A value is not finite or out of its range.
    #[error("{what} = {value} is invalid: {why}")]
    InvalidValue {
        /// The parameter.
        what: &'static str,
        /// The value given.
        value: f64,
        /// The valid range.
        why: &'static str,
    },
    /// `step(dt)` with a `dt` that is not an integer number of MuJoCo timesteps.
    #[error(
        "step dt = {dt} s is not a positive integer multiple of the MuJoCo timestep {timestep} s: choose the tick period (`--dt`) as n·timestep, or set `<option timestep=...>` in the scene (`WorldOptions::timestep` in the library)"
    )]
    StepNotMultiple {
        /// The requested step.
        dt: f64,
        /// MuJoCo's timestep.
        timestep: f64,
    },
    /// MuJoCo's time and the caller's tick time no longer agree.
    #[error("time base broken: MuJoCo time {mujoco} s, tick time {ticks} s")]
    TimeBase {
        /// `mjData.time`.
        mujoco: f64,
        /// The sum of the `dt`s stepped.
        ticks: f64,
    },
    /// The simulation produced non-finite joint state (unstable gains or scene).
    #[error(
        "the simulation diverged at t = {time} s (non-finite joint state): lower the servo frequency or the timestep"
    )]
    Diverged {
        /// Simulated time when it was detected.
        time: f64,
    },
}
