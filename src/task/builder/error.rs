//! Why a [`TaskBuilder`](super::TaskBuilder) refuses a declaration.

use super::super::environment::EnvironmentError;
use super::super::TaskError;
use crate::expr::Type;
use crate::robot::UrdfError;

/// A declaration the builder refuses, in the task's words.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// Two robots of one name.
    #[error("robot '{0}' is declared twice")]
    DuplicateRobot(String),
    /// A robot the kinematics does not handle.
    #[error("unsupported robot '{robot}': {source}")]
    UnsupportedRobot {
        /// The robot.
        robot: String,
        /// What the kinematics refuses.
        source: Box<UrdfError>,
    },
    /// Initial joint positions of the wrong length, or not finite.
    #[error("robot '{robot}' has {expected} joints, but {got} initial positions are given")]
    InitialLength {
        /// The robot.
        robot: String,
        /// Its joints.
        expected: usize,
        /// The positions given.
        got: usize,
    },
    /// A link the robot does not have.
    #[error("unknown link '{link}' in robot '{robot}'{}", hint(suggestion))]
    UnknownLink {
        /// The robot.
        robot: String,
        /// The link asked for.
        link: String,
        /// The closest link, if one is close.
        suggestion: Option<String>,
    },
    /// A joint that is not one of the robot's joint variables.
    #[error("unknown joint '{joint}' in robot '{robot}'{}{}", hint(suggestion), passive_note(joint, *passive))]
    UnknownJoint {
        /// The robot.
        robot: String,
        /// The joint asked for.
        joint: String,
        /// The closest joint variable, if one is close.
        suggestion: Option<String>,
        /// It is a fixed or mimic joint of the URDF.
        passive: bool,
    },
    /// A name declared twice (a feature, an input, a parameter, an output, a monitor).
    #[error("{what} '{name}' is declared twice")]
    Duplicate {
        /// What it names.
        what: &'static str,
        /// The name.
        name: String,
    },
    /// A number that must be finite (or positive) is not.
    #[error("{what} must be {must}, found {value}")]
    BadValue {
        /// The quantity.
        what: String,
        /// The condition it breaks.
        must: &'static str,
        /// The value given.
        value: f64,
    },
    /// `with velocity` on an input whose type has no pose to differentiate.
    #[error("input '{input}': a velocity is estimated for scalar, vector, rotation and frame inputs, not for a {ty}")]
    InputVelocity {
        /// The input.
        input: String,
        /// Its type.
        ty: Type,
    },
    /// No built-in of this name.
    #[error("unknown function '{name}'{}", hint(suggestion))]
    UnknownFunction {
        /// The name called.
        name: String,
        /// The closest built-in, if one is close.
        suggestion: Option<String>,
    },
    /// A built-in called with the wrong number of arguments.
    #[error("{signature} takes {expected} argument(s), found {found}")]
    Arity {
        /// The built-in's signature.
        signature: String,
        /// Its arguments.
        expected: usize,
        /// The arguments given.
        found: usize,
    },
    /// An argument of a type its function, operator or clause does not take.
    #[error("{what}: expected {expected}, found a {found}")]
    TypeMismatch {
        /// Which argument or operand, of what.
        what: String,
        /// What it takes.
        expected: String,
        /// What it was given.
        found: Type,
    },
    /// A constraint given both an equality target and a band.
    #[error("constraint '{0}' has both an equality target and a band")]
    TargetAndBand(String),
    /// A weight on a hard constraint, which is never traded off.
    #[error("hard constraint '{0}' has a weight")]
    HardWithWeight(String),
    /// A velocity bound that leaves no velocity (alone, or with an earlier bound).
    #[error("the velocity bounds of '{var}' leave no velocity: [{lower}, {upper}]{}", previous.map(|(l, u)| format!(" and [{l}, {u}] before")).unwrap_or_default())]
    EmptyVelocityBound {
        /// The variable.
        var: String,
        /// The lower bound given.
        lower: f64,
        /// The upper bound given.
        upper: f64,
        /// The bounds it had before, when the two do not overlap.
        previous: Option<(f64, f64)>,
    },
    /// An environment on a task that cannot have one, or an obstacle without an environment.
    #[error("environment: {0}")]
    Environment(String),
    /// A value of an environment declaration out of range.
    #[error(transparent)]
    EnvironmentValue(#[from] EnvironmentError),
    /// What the task itself refuses (a constraint, a bound, the limits, the phases).
    #[error(transparent)]
    Task(#[from] TaskError),
}

fn hint(suggestion: &Option<String>) -> String {
    suggestion
        .as_ref()
        .map(|s| format!("; did you mean '{s}'?"))
        .unwrap_or_default()
}

fn passive_note(joint: &str, passive: bool) -> String {
    if passive {
        format!(" ('{joint}' is a fixed or mimic joint, which has no variable)")
    } else {
        String::new()
    }
}
