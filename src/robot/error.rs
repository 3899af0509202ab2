//! Errors of URDF loading and of the kinematics.
use thiserror::Error;

/// Why a URDF could not be loaded (or turned into expressions).
///
/// Every variant carries the file (or source) name and names the joint or link concerned
/// with the spelling used in the URDF.
#[derive(Debug, Error)]
pub enum UrdfError {
    /// The file could not be read.
    #[error("cannot read {file}: {source}")]
    Io {
        /// The URDF file (or source name).
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not well-formed XML.
    #[error("{file}: invalid XML: {message}")]
    Xml {
        /// The URDF file (or source name).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The XML is well-formed but not a valid URDF (missing element/attribute, bad number...).
    #[error("{file}: {message}")]
    Malformed {
        /// The URDF file (or source name).
        file: String,
        /// What is wrong.
        message: String,
    },
    /// The robot has no `<link>`.
    #[error("{file}: the robot has no links")]
    NoLinks {
        /// The URDF file (or source name).
        file: String,
    },
    /// Two links share a name.
    #[error("{file}: link name '{link}' is defined twice")]
    DuplicateLink {
        /// The URDF file (or source name).
        file: String,
        /// The link, as spelled in the URDF.
        link: String,
    },
    /// Two joints share a name.
    #[error("{file}: joint name '{joint}' is defined twice")]
    DuplicateJoint {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
    },
    /// A joint's parent link does not exist.
    #[error("{file}: joint '{joint}' has parent link '{link}', which is not defined{hint}")]
    UnknownParent {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The link, as spelled in the URDF.
        link: String,
        /// A did-you-mean hint, or empty.
        hint: String,
    },
    /// A joint's child link does not exist.
    #[error("{file}: joint '{joint}' has child link '{link}', which is not defined{hint}")]
    UnknownChild {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The link, as spelled in the URDF.
        link: String,
        /// A did-you-mean hint, or empty.
        hint: String,
    },
    /// A link is the child of more than one joint.
    #[error("{file}: link '{link}' is the child of two joints, '{first}' and '{second}'")]
    TwoParents {
        /// The URDF file (or source name).
        file: String,
        /// The link, as spelled in the URDF.
        link: String,
        /// The first joint.
        first: String,
        /// The second joint.
        second: String,
    },
    /// The joints form a closed loop.
    #[error("{file}: the joints form a cycle through links {}", quoted(.links))]
    Cycle {
        /// The URDF file (or source name).
        file: String,
        /// The links on the cycle.
        links: Vec<String>,
    },
    /// More than one link has no parent joint.
    #[error("{file}: the robot has more than one root link: {} (every link but one must be the child of a joint)", quoted(.roots))]
    MultipleRoots {
        /// The URDF file (or source name).
        file: String,
        /// The root links.
        roots: Vec<String>,
    },
    /// A movable joint has the axis (0, 0, 0).
    #[error("{file}: {kind} joint '{joint}' has a zero axis")]
    ZeroAxis {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint type.
        kind: String,
    },
    /// A revolute or prismatic joint lacks `<limit lower=.. upper=..>`.
    #[error("{file}: {kind} joint '{joint}' has no position limits: URDF requires <limit lower=\"..\" upper=\"..\" ...> ({detail}); use type=\"continuous\" for an unlimited revolute joint")]
    MissingLimits {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint type.
        kind: String,
        /// What is missing.
        detail: String,
    },
    /// `lower > upper`.
    #[error("{file}: joint '{joint}' has lower limit {lower} above its upper limit {upper}")]
    LowerAboveUpper {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The lower limit.
        lower: f64,
        /// The upper limit.
        upper: f64,
    },
    /// A negative velocity or effort limit.
    #[error("{file}: joint '{joint}' has a negative {what} limit {value}")]
    NegativeLimit {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// What the number or limit is.
        what: String,
        /// The value.
        value: f64,
    },
    /// NaN or infinity in a number.
    #[error("{file}: {what} is not a finite number ({value})")]
    NonFinite {
        /// The URDF file (or source name).
        file: String,
        /// What the number or limit is.
        what: String,
        /// The value.
        value: f64,
    },
    /// A mimic joint names a joint that does not exist.
    #[error("{file}: joint '{joint}' mimics joint '{leader}', which is not defined{hint}")]
    UnknownMimicLeader {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint it follows.
        leader: String,
        /// A did-you-mean hint, or empty.
        hint: String,
    },
    /// A mimic joint follows a joint that cannot drive it (fixed, floating, planar).
    #[error("{file}: joint '{joint}' mimics {kind} joint '{leader}'; only revolute, continuous and prismatic joints can be mimicked")]
    MimicOfImmovable {
        /// The URDF file (or source name).
        file: String,
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint it follows.
        leader: String,
        /// The joint type.
        kind: String,
    },
    /// Mimic joints that follow each other in a loop.
    #[error("{file}: mimic joints form a cycle: {}", quoted(.joints))]
    MimicCycle {
        /// The URDF file (or source name).
        file: String,
        /// The joints on the cycle.
        joints: Vec<String>,
    },
    /// The expression builder cannot represent this joint.
    #[error("{kind} joint '{joint}' is not supported by the kinematics (it handles revolute, continuous, prismatic and fixed joints); model a mobile or floating base as a chain of prismatic and revolute joints, or make the joint fixed")]
    Unsupported {
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint type.
        kind: String,
    },
}

/// Why a numeric kinematics query failed.
#[derive(Debug, Error, PartialEq)]
pub enum KinematicsError {
    /// `q` does not have one entry per independent joint.
    #[error("expected {expected} joint values (one per independent joint), got {got}")]
    WrongLength {
        /// How many were expected.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// A joint value is NaN or infinite.
    #[error("joint value for '{joint}' is not a finite number ({value})")]
    NonFinite {
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The value.
        value: f64,
    },
    /// The model has a joint the kinematics cannot handle.
    #[error("{kind} joint '{joint}' is not supported by the kinematics (it handles revolute, continuous, prismatic and fixed joints); model a mobile or floating base as a chain of prismatic and revolute joints, or make the joint fixed")]
    Unsupported {
        /// The joint, as spelled in the URDF.
        joint: String,
        /// The joint type.
        kind: String,
    },
    /// The link index is out of range.
    #[error("link index {index} is out of range (the robot has {count} links)")]
    LinkOutOfRange {
        /// The index given.
        index: usize,
        /// How many links the robot has.
        count: usize,
    },
}

fn quoted(names: &[String]) -> String {
    names
        .iter()
        .map(|n| format!("'{n}'"))
        .collect::<Vec<_>>()
        .join(", ")
}
