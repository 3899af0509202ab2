//! Building a task in code: robots from URDF models, joint and feature variables, inputs,
//! parameters, expressions (frames, rotations, arithmetic and every built-in function of the
//! language), constraints with their gain, weight, priority and bands, velocity bounds,
//! limits, monitors and outputs.
//!
//! The language's checker builds through these same functions, so a task written in code and
//! the same task written as `.task` text are the same [`Task`], and run the same.
//!
//! ```
//! use tasl::expr::Value;
//! use tasl::robot::RobotModel;
//! use tasl::task::builder::{RobotSpec, TaskBuilder};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let model = RobotModel::from_file("urdf/ur5e.urdf")?;
//! let mut b = TaskBuilder::new();
//! let arm = b.robot(
//!     RobotSpec::new("arm", model).with_initial(&[0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0]),
//! )?;
//! let tcp = b.link_frame(arm, "tcp")?;
//! // The tcp follows a goal frame: tool down, 0.4 m in front of the base, 0.3 m up.
//! let angle = b.constant(std::f64::consts::PI);
//! let down = b.call("rot_x", &[angle.into()])?;
//! let p = b.vector(nalgebra::Vector3::new(0.4, 0.0, 0.3));
//! let goal = b.call("frame", &[down, p.into()])?;
//! b.error("reach", tcp, 3.0).equal(goal).weight(1.0).add()?;
//! // Keep the tcp above the table (z ≥ 0.1) as a hard band.
//! let origin = b.call("origin", &[tcp.into()])?;
//! let z = b.call("coord_z", &[origin])?;
//! b.error("above", z, 10.0).band(0.1, f64::INFINITY).hard().add()?;
//! b.output("z", z);
//! b.duration(2.0)?;
//! let built = b.build()?;
//! assert_eq!(built.task.constraints().len(), 2);
//! assert_eq!(built.joints.len(), 6);
//! # let _ = Value::Scalar(0.0);
//! # Ok(())
//! # }
//! ```

pub(crate) mod builtins;
mod constraint;
mod error;
pub(crate) mod ops;
mod robot;

pub(crate) use constraint::make_constraint;
pub use constraint::ConstraintBuilder;
pub use error::BuildError;
pub use ops::Arith;
pub(crate) use robot::RobotBinding;

use super::environment::{ContactSetup, Environment, Obstacle};
use super::{
    Constraint, LimitSettings, Monitor, MonitorAction, Output, Phases, Task, TaskParts,
    VelocityBound, PHASE_ENTRY_EVENT,
};
use crate::expr::{
    AnyExpr, ExprGraph, Frame, InputId, Rotation, Scalar, Type, Value, VarId, VarInfo, VarKind,
    Vector,
};
use crate::robot::RobotModel;
use nalgebra::{Isometry3, Matrix3, Vector3};

/// One robot of a task: `robot NAME = urdf("PATH") base BASE`.
#[derive(Debug, Clone)]
pub struct TaskRobot {
    /// The name it is bound to.
    pub name: String,
    /// The URDF path as written in the task.
    pub path: String,
    /// The URDF model.
    pub model: RobotModel,
    /// The pose of the URDF's root in the task's world frame (identity without `base`).
    pub base: Isometry3<f64>,
    /// Its joint variables, URDF column order, with the names the task uses.
    pub joints: Vec<(String, VarId)>,
}

impl TaskRobot {
    /// True when the robot sits at the world origin (no `base`, or an identity one).
    pub(crate) fn at_origin(&self) -> bool {
        self.base == Isometry3::identity()
    }
}

/// A built task with the names of its pieces: what [`TaskBuilder::build`] returns, and what
/// the language's `LoadedTask` holds besides the text it came from.
#[derive(Debug)]
pub struct BuiltTask {
    /// The elaborated task.
    pub task: Task,
    /// The URDF model if the task has exactly one robot.
    pub robot: Option<RobotModel>,
    /// Every robot, in declaration order.
    pub robots: Vec<TaskRobot>,
    /// Robot joint variables: each robot's in URDF column order, the robots in declaration
    /// order. Named `robot.joint` when the task has several robots, else by the URDF.
    pub joints: Vec<(String, VarId)>,
    /// Feature variables, in declaration order.
    pub features: Vec<(String, VarId)>,
    /// Input channels, in declaration order.
    pub inputs: Vec<(String, InputId)>,
    /// Parameters with their values.
    pub params: Vec<(String, f64)>,
    /// Optional default duration (s).
    pub duration: Option<f64>,
    /// The built-in arm's compliant environment, if the task has one.
    pub environment: Option<Environment>,
    /// Remarks that do not refuse the task: the URDFs' own warnings, initial positions
    /// outside the joint limits.
    pub warnings: Vec<String>,
}

/// A robot of a [`TaskBuilder`], by the order it was added in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RobotId(pub(crate) usize);

/// How a robot enters a task: its name and URDF model, and optionally where its root sits
/// in the world and where its joints start.
#[derive(Clone, Debug)]
pub struct RobotSpec {
    name: String,
    model: RobotModel,
    path: Option<String>,
    base: Option<(Matrix3<f64>, Vector3<f64>)>,
    initial: Option<Vec<f64>>,
}

impl RobotSpec {
    /// The robot `name` of `model`, at the world origin, its joints at 0 (or mid-range when 0
    /// is outside their limits).
    pub fn new(name: impl Into<String>, model: RobotModel) -> RobotSpec {
        RobotSpec {
            name: name.into(),
            model,
            path: None,
            base: None,
            initial: None,
        }
    }

    /// The URDF's root at `base` in the world frame.
    pub fn with_base(self, base: &Isometry3<f64>) -> RobotSpec {
        self.with_base_parts(
            base.rotation.to_rotation_matrix().into_inner(),
            base.translation.vector,
        )
    }

    /// The URDF's root at the frame (rotation, origin) in the world frame.
    pub(crate) fn with_base_parts(mut self, rotation: Matrix3<f64>, origin: Vector3<f64>) -> Self {
        self.base = Some((rotation, origin));
        self
    }

    /// The joints start at `q` (URDF column order).
    pub fn with_initial(mut self, q: &[f64]) -> RobotSpec {
        self.initial = Some(q.to_vec());
        self
    }

    /// The URDF path the task names (the model's source by default).
    pub fn with_path(mut self, path: impl Into<String>) -> RobotSpec {
        self.path = Some(path.into());
        self
    }
}

/// A robot as the builder holds it.
pub(crate) struct BuilderRobot {
    pub(crate) name: String,
    pub(crate) path: String,
    pub(crate) base: Option<Isometry3<f64>>,
    pub(crate) binding: RobotBinding,
}

/// An initial joint position outside the joint's URDF limits.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct OutsideLimits {
    /// The joint's column in its robot.
    pub column: usize,
    /// The joint's URDF name.
    pub joint: String,
    /// The initial position.
    pub value: f64,
    /// Its limits.
    pub lower: f64,
    /// Its limits.
    pub upper: f64,
}

/// Builds a [`Task`] declaration by declaration; see the [module](self) for an example.
///
/// Every method checks what it is given and refuses it with a [`BuildError`]; what is only
/// known once the whole task is there (the URDF limits against the bounds, say) is checked by
/// [`TaskBuilder::build`].
#[derive(Default)]
pub struct TaskBuilder {
    pub(crate) graph: ExprGraph,
    pub(crate) robots: Vec<BuilderRobot>,
    /// Joint variables are named `robot.joint` (the task has, or will have, several robots).
    joints_by_robot: bool,
    pub(crate) joints: Vec<(String, VarId)>,
    pub(crate) features: Vec<(String, VarId)>,
    pub(crate) inputs: Vec<(String, InputId)>,
    pub(crate) params: Vec<(String, f64)>,
    pub(crate) constraints: Vec<Constraint>,
    pub(crate) bounds: Vec<VelocityBound>,
    pub(crate) limits: LimitSettings,
    pub(crate) monitors: Vec<Monitor>,
    pub(crate) outputs: Vec<Output>,
    pub(crate) duration: Option<f64>,
    pub(crate) environment: Option<Environment>,
    phases: Option<Phases>,
    warnings: Vec<String>,
}

impl std::fmt::Debug for TaskBuilder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskBuilder")
            .field("robots", &self.robots.len())
            .field("joints", &self.joints)
            .field("features", &self.features)
            .field("constraints", &self.constraints.len())
            .finish_non_exhaustive()
    }
}

fn finite(what: impl Into<String>, value: f64) -> Result<f64, BuildError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(BuildError::BadValue {
            what: what.into(),
            must: "finite",
            value,
        })
    }
}

fn positive(what: impl Into<String>, value: f64) -> Result<f64, BuildError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(BuildError::BadValue {
            what: what.into(),
            must: "positive and finite",
            value,
        })
    }
}

impl TaskBuilder {
    /// An empty task: no robot, no variable, the default limits.
    pub fn new() -> TaskBuilder {
        TaskBuilder::default()
    }

    // ---- Robots ----

    /// Adds a robot: its joint variables (after those of the robots before it) and its link
    /// frames, `base ∘ FK`. With several robots the joint variables are named `robot.joint`
    /// (two arms from one URDF have the same joint names); with one, as in the URDF.
    pub fn robot(&mut self, spec: RobotSpec) -> Result<RobotId, BuildError> {
        if self.robots.iter().any(|r| r.name == spec.name) {
            return Err(BuildError::DuplicateRobot(spec.name));
        }
        if let Some(q) = &spec.initial {
            self.check_initial(&spec.name, spec.model.dof(), q)?;
        }
        if !self.robots.is_empty() {
            self.name_joints_by_robot();
        }
        let base = spec.base.map(|(rotation, origin)| {
            let iso = Isometry3::from_parts(
                nalgebra::Translation3::from(origin),
                nalgebra::UnitQuaternion::from_matrix(&rotation),
            );
            let frame = match self
                .graph
                .constant_value(&Value::Frame { rotation, origin })
            {
                AnyExpr::Frame(f) => f,
                other => unreachable!("a frame constant has type {}", other.ty()),
            };
            (frame, iso)
        });
        let prefix = if self.joints_by_robot {
            format!("{}.", spec.name)
        } else {
            String::new()
        };
        let warnings = spec.model.warnings().to_vec();
        let path = spec.path.unwrap_or_else(|| spec.model.source().to_string());
        let binding = RobotBinding::bind(spec.model, &mut self.graph, base.map(|b| b.0), &prefix)
            .map_err(|source| BuildError::UnsupportedRobot {
            robot: spec.name.clone(),
            source: Box::new(source),
        })?;
        self.warnings
            .extend(warnings.into_iter().map(|w| format!("{path}: {w}")));
        self.joints.extend(binding.joints());
        self.robots.push(BuilderRobot {
            name: spec.name,
            path,
            base: base.map(|b| b.1),
            binding,
        });
        let id = RobotId(self.robots.len() - 1);
        if let Some(q) = spec.initial {
            self.set_initial(id, &q)?;
        }
        Ok(id)
    }

    /// Names joint variables `robot.joint` from now on, those of the robots added so far
    /// too. [`TaskBuilder::robot`] does it when a second robot comes; a task that knows it
    /// will have several robots calls it before the first, so that its names never change.
    pub(crate) fn name_joints_by_robot(&mut self) {
        if std::mem::replace(&mut self.joints_by_robot, true) {
            return;
        }
        for r in &mut self.robots {
            r.binding
                .set_prefix(&format!("{}.", r.name), &mut self.graph);
        }
        self.joints = self
            .robots
            .iter()
            .flat_map(|r| r.binding.joints())
            .collect();
    }

    fn check_initial(&self, robot: &str, dof: usize, q: &[f64]) -> Result<(), BuildError> {
        if q.len() != dof {
            return Err(BuildError::InitialLength {
                robot: robot.to_string(),
                expected: dof,
                got: q.len(),
            });
        }
        for (k, &x) in q.iter().enumerate() {
            finite(format!("initial position {k} of robot '{robot}'"), x)?;
        }
        Ok(())
    }

    /// Starts the joints of `robot` at `q` (URDF column order). A start outside the joint
    /// limits is allowed (the run brings the joint back inside, at a bounded speed) and noted
    /// in [`BuiltTask::warnings`]; see [`TaskBuilder::initial_outside_limits`].
    pub(crate) fn set_initial(&mut self, robot: RobotId, q: &[f64]) -> Result<(), BuildError> {
        let r = self.robot_ref(robot);
        let vars = r.binding.joint_scalars();
        self.check_initial(&r.name, vars.len(), q)?;
        for ((v, _), &x) in vars.iter().zip(q) {
            self.graph.variable_info_mut(*v).initial = x;
        }
        for o in self.initial_outside_limits(robot) {
            self.warnings.push(format!(
                "initial position {} of joint '{}' is outside its URDF limits [{}, {}]",
                o.value, o.joint, o.lower, o.upper
            ));
        }
        Ok(())
    }

    /// The joints of `robot` whose initial position is outside their URDF limits (with the
    /// rounding slack the tick's limit rows allow).
    pub(crate) fn initial_outside_limits(&self, robot: RobotId) -> Vec<OutsideLimits> {
        let r = self.robot_ref(robot);
        let mut out = Vec::new();
        for (column, (joint, (v, _))) in r
            .binding
            .joint_names()
            .into_iter()
            .zip(r.binding.joint_scalars())
            .enumerate()
        {
            let info = &self.graph.variables()[v.index()];
            let Some((lower, upper)) = info.position_limits else {
                continue;
            };
            let value = info.initial;
            let tol = 1e-9 * (1.0 + lower.abs().max(upper.abs()));
            if value < lower - tol || value > upper + tol {
                out.push(OutsideLimits {
                    column,
                    joint,
                    value,
                    lower,
                    upper,
                });
            }
        }
        out
    }

    pub(crate) fn robot_ref(&self, robot: RobotId) -> &BuilderRobot {
        &self.robots[robot.0]
    }

    /// The URDF model of `robot`.
    pub fn model(&self, robot: RobotId) -> &RobotModel {
        self.robot_ref(robot).binding.model()
    }

    /// The frame of link `link` of `robot` in the world frame.
    pub fn link_frame(&self, robot: RobotId, link: &str) -> Result<Frame, BuildError> {
        let r = self.robot_ref(robot);
        r.binding
            .link_frame(link)
            .ok_or_else(|| BuildError::UnknownLink {
                robot: r.name.clone(),
                link: link.to_string(),
                suggestion: r
                    .binding
                    .model()
                    .suggest_link(link)
                    .map(ToString::to_string),
            })
    }

    /// The variable of joint `joint` of `robot` and its scalar expression.
    pub fn joint(&self, robot: RobotId, joint: &str) -> Result<(VarId, Scalar), BuildError> {
        let r = self.robot_ref(robot);
        r.binding
            .joint_var(joint)
            .ok_or_else(|| BuildError::UnknownJoint {
                robot: r.name.clone(),
                joint: joint.to_string(),
                suggestion: crate::support::suggest::did_you_mean(
                    joint,
                    r.binding.joint_names().iter().map(String::as_str),
                )
                .map(ToString::to_string),
                passive: r.binding.has_passive_joint(joint),
            })
    }

    /// Every joint variable of `robot` and its expression, URDF column order.
    pub fn joints(&self, robot: RobotId) -> Vec<(VarId, Scalar)> {
        self.robot_ref(robot).binding.joint_scalars()
    }

    // ---- Variables, inputs, parameters ----

    /// A feature variable (a degree of freedom of the task besides the robots' joints),
    /// starting at `initial`, with its own velocity regularization weight if given.
    pub fn feature(
        &mut self,
        name: &str,
        initial: f64,
        weight: Option<f64>,
    ) -> Result<(VarId, Scalar), BuildError> {
        if self.features.iter().any(|(n, _)| n == name) {
            return Err(BuildError::Duplicate {
                what: "feature",
                name: name.to_string(),
            });
        }
        finite(format!("the initial value of feature '{name}'"), initial)?;
        if let Some(w) = weight {
            positive(format!("the regularization weight of feature '{name}'"), w)?;
        }
        Ok(self.declare_feature(name, initial, weight))
    }

    /// [`TaskBuilder::feature`] without its checks (the checker makes them, with spans).
    pub(crate) fn declare_feature(
        &mut self,
        name: &str,
        initial: f64,
        weight: Option<f64>,
    ) -> (VarId, Scalar) {
        let mut info = VarInfo::new(name, VarKind::Feature, initial);
        info.weight = weight;
        let (v, s) = self.graph.add_variable(info);
        self.features.push((name.to_string(), v));
        (v, s)
    }

    /// An input channel `name` with value `default` until one arrives. `with_velocity`
    /// estimates its velocity (scalar, vector, rotation and frame inputs), so that a tracked
    /// pose's motion enters the constraints' rows.
    pub fn input(
        &mut self,
        name: &str,
        default: Value,
        with_velocity: bool,
    ) -> Result<AnyExpr, BuildError> {
        if self.inputs.iter().any(|(n, _)| n == name) {
            return Err(BuildError::Duplicate {
                what: "input",
                name: name.to_string(),
            });
        }
        let ty = default.ty();
        let estimated = matches!(
            ty,
            Type::Scalar | Type::Vector | Type::Rotation | Type::Frame
        );
        if with_velocity && !estimated {
            return Err(BuildError::InputVelocity {
                input: name.to_string(),
                ty,
            });
        }
        if !default.is_finite() {
            return Err(BuildError::BadValue {
                what: format!("the default of input '{name}'"),
                must: "finite",
                value: f64::NAN,
            });
        }
        Ok(self.declare_input(name, default, with_velocity))
    }

    /// [`TaskBuilder::input`] without its checks (the checker makes them, with spans).
    pub(crate) fn declare_input(
        &mut self,
        name: &str,
        default: Value,
        with_velocity: bool,
    ) -> AnyExpr {
        let (id, e) = self
            .graph
            .input_with_jacobian(name, default, &[], with_velocity);
        self.inputs.push((name.to_string(), id));
        e
    }

    /// A parameter: a named constant, listed with its value in [`BuiltTask::params`].
    pub fn param(&mut self, name: &str, value: f64) -> Result<Scalar, BuildError> {
        if self.params.iter().any(|(n, _)| n == name) {
            return Err(BuildError::Duplicate {
                what: "parameter",
                name: name.to_string(),
            });
        }
        finite(format!("parameter '{name}'"), value)?;
        Ok(self.declare_param(name, value))
    }

    /// [`TaskBuilder::param`] without its checks (the checker makes them, with spans).
    pub(crate) fn declare_param(&mut self, name: &str, value: f64) -> Scalar {
        self.params.push((name.to_string(), value));
        self.graph.constant(value)
    }

    /// The task's default duration (s).
    pub fn duration(&mut self, seconds: f64) -> Result<(), BuildError> {
        self.duration = Some(positive("the duration", seconds)?);
        Ok(())
    }

    // ---- Expressions ----

    /// The expression graph, whose typed constructors (`add`, `frame_compose`, `rot_apply`,
    /// …) build any expression directly.
    pub fn graph(&self) -> &ExprGraph {
        &self.graph
    }

    /// The expression graph, mutably.
    pub fn graph_mut(&mut self) -> &mut ExprGraph {
        &mut self.graph
    }

    /// The constant `x`.
    pub fn constant(&mut self, x: f64) -> Scalar {
        self.graph.constant(x)
    }

    /// The constant vector `v`.
    pub fn vector(&mut self, v: Vector3<f64>) -> Vector {
        self.graph.const_vector(v)
    }

    /// The constant rotation of `r`.
    pub fn rotation(&mut self, r: &nalgebra::Rotation3<f64>) -> Rotation {
        match self.graph.constant_value(&Value::Rotation(r.into_inner())) {
            AnyExpr::Rotation(r) => r,
            other => unreachable!("a rotation constant has type {}", other.ty()),
        }
    }

    /// The constant frame of `pose`.
    pub fn frame(&mut self, pose: &Isometry3<f64>) -> Frame {
        let v = Value::Frame {
            rotation: pose.rotation.to_rotation_matrix().into_inner(),
            origin: pose.translation.vector,
        };
        match self.graph.constant_value(&v) {
            AnyExpr::Frame(f) => f,
            other => unreachable!("a frame constant has type {}", other.ty()),
        }
    }

    /// The task's time (s), `time` in the language.
    pub fn time(&mut self) -> Scalar {
        self.graph.time()
    }

    /// The time since the active phase was entered (without phases, since the first tick):
    /// `phase_time` in the language.
    pub fn phase_time(&mut self) -> Scalar {
        phase_time(&mut self.graph)
    }

    /// The built-in function `name` of the language (`rot_z`, `frame`, `origin`, `norm`,
    /// `rotvec`, `initial_value`, …; the table of docs/language.md) on `args`.
    pub fn call(&mut self, name: &str, args: &[AnyExpr]) -> Result<AnyExpr, BuildError> {
        let Some(b) = builtins::find(name) else {
            return Err(BuildError::UnknownFunction {
                name: name.to_string(),
                suggestion: crate::support::suggest::did_you_mean(name, builtins::names())
                    .map(ToString::to_string),
            });
        };
        if args.len() != b.params.len() {
            return Err(BuildError::Arity {
                signature: b.signature(),
                expected: b.params.len(),
                found: args.len(),
            });
        }
        for (i, (&(pname, p), a)) in b.params.iter().zip(args).enumerate() {
            let ty = a.ty();
            let expected = match p {
                builtins::Param::Is(t) if t != ty => Some(t.to_string()),
                builtins::Param::OneOf(ts) if !ts.contains(&ty) => Some(
                    ts.iter()
                        .map(|t| t.to_string())
                        .collect::<Vec<_>>()
                        .join(" or "),
                ),
                builtins::Param::SameAs(j) if args[j].ty() != ty => Some(args[j].ty().to_string()),
                _ => None,
            };
            if let Some(expected) = expected {
                return Err(BuildError::TypeMismatch {
                    what: format!("argument {} ({pname}) of {}", i + 1, b.signature()),
                    expected: format!("a {expected}"),
                    found: ty,
                });
            }
        }
        (b.build)(&mut self.graph, args).ok_or_else(|| BuildError::TypeMismatch {
            what: b.signature(),
            expected: "the arguments of its signature".into(),
            found: args[0].ty(),
        })
    }

    /// `a op b` as the language's operators apply it (scalars, vector sums and scaling,
    /// rotation and frame composition, rotating and transforming vectors, twists, wrenches).
    pub fn binary(
        &mut self,
        op: Arith,
        a: impl Into<AnyExpr>,
        b: impl Into<AnyExpr>,
    ) -> Result<AnyExpr, BuildError> {
        let (a, b) = (a.into(), b.into());
        ops::binary(&mut self.graph, op, a, b).ok_or_else(|| BuildError::TypeMismatch {
            what: format!("the right operand of `{}` on a {}", op.symbol(), a.ty()),
            expected: "an operand the operator takes".into(),
            found: b.ty(),
        })
    }

    /// `-a` (not for rotations and frames, whose inverse is `inverse`).
    pub fn neg(&mut self, a: impl Into<AnyExpr>) -> Result<AnyExpr, BuildError> {
        let a = a.into();
        ops::negate(&mut self.graph, a).ok_or_else(|| BuildError::TypeMismatch {
            what: "the operand of unary `-`".into(),
            expected: "a scalar, vector, twist or wrench".into(),
            found: a.ty(),
        })
    }

    // ---- Constraints, bounds, limits ----

    /// An error constraint (seed 002 eq. 11) on `expr` with gain `gain` (1/s): driven to
    /// zero (the identity for rotations and frames) unless given a target or a band.
    pub fn error(
        &mut self,
        name: &str,
        expr: impl Into<AnyExpr>,
        gain: f64,
    ) -> ConstraintBuilder<'_> {
        ConstraintBuilder::new(
            self,
            name,
            super::ConstraintKind::Error {
                expr: expr.into(),
                gain,
            },
        )
    }

    /// A velocity constraint (eq. 12) on `expr`: its velocity driven to the target (zero
    /// unless given one).
    pub fn velocity(&mut self, name: &str, expr: impl Into<AnyExpr>) -> ConstraintBuilder<'_> {
        ConstraintBuilder::new(
            self,
            name,
            super::ConstraintKind::Velocity { expr: expr.into() },
        )
    }

    /// A measurement constraint (eq. 13): the Jacobian from `model`, the value from
    /// `measured`, gain `gain`.
    pub fn measurement(
        &mut self,
        name: &str,
        model: impl Into<AnyExpr>,
        measured: impl Into<AnyExpr>,
        gain: f64,
    ) -> ConstraintBuilder<'_> {
        ConstraintBuilder::new(
            self,
            name,
            super::ConstraintKind::Measurement {
                model: model.into(),
                measurement: measured.into(),
                gain,
            },
        )
    }

    /// Adds a constraint made with [`Constraint::new`].
    pub fn add_constraint(&mut self, c: Constraint) -> Result<(), BuildError> {
        if self.constraints.iter().any(|k| k.name() == c.name()) {
            return Err(BuildError::Duplicate {
                what: "constraint",
                name: c.name().to_string(),
            });
        }
        self.constraints.push(c);
        Ok(())
    }

    /// A hard bound `lower ≤ v̇ ≤ upper` on the velocity of variable `var` (±∞ leaves a side
    /// open). A variable bounded again keeps the intersection of its bounds: a later bound
    /// tightens, never loosens.
    pub fn velocity_bound(&mut self, var: VarId, lower: f64, upper: f64) -> Result<(), BuildError> {
        let name = || self.graph.variables()[var.index()].name.clone();
        if var.index() >= self.graph.variables().len() {
            return Err(super::TaskError::UnknownVariable { index: var.index() }.into());
        }
        if lower.is_nan() || upper.is_nan() || lower > upper {
            return Err(BuildError::EmptyVelocityBound {
                var: name(),
                lower,
                upper,
                previous: None,
            });
        }
        let Some(i) = self.bounds.iter().position(|b| b.var == var) else {
            self.bounds.push(VelocityBound {
                var,
                lower: lower.is_finite().then_some(lower),
                upper: upper.is_finite().then_some(upper),
            });
            return Ok(());
        };
        let b = &self.bounds[i];
        let before = (
            b.lower.unwrap_or(f64::NEG_INFINITY),
            b.upper.unwrap_or(f64::INFINITY),
        );
        let (lo, hi) = (before.0.max(lower), before.1.min(upper));
        if lo > hi {
            return Err(BuildError::EmptyVelocityBound {
                var: name(),
                lower,
                upper,
                previous: Some(before),
            });
        }
        self.bounds[i].lower = lo.is_finite().then_some(lo);
        self.bounds[i].upper = hi.is_finite().then_some(hi);
        Ok(())
    }

    /// How the URDF joint limits become hard constraints (checked by [`TaskBuilder::build`]).
    pub fn limits_mut(&mut self) -> &mut LimitSettings {
        &mut self.limits
    }

    /// The velocity regularization weight of variable `var` (a joint or a feature).
    pub fn regularization(&mut self, var: VarId, weight: f64) -> Result<(), BuildError> {
        let name = &self.graph.variables()[var.index()].name;
        positive(format!("the regularization weight of '{name}'"), weight)?;
        self.graph.variable_info_mut(var).weight = Some(weight);
        Ok(())
    }

    // ---- Monitors, outputs, environment, phases ----

    /// A monitor of `expr`: `action` each time it leaves `[lower, upper]` (`None` or ±∞
    /// leaves a side open; `e < c` in the language is `lower = c`).
    pub fn monitor(
        &mut self,
        name: &str,
        expr: Scalar,
        lower: Option<f64>,
        upper: Option<f64>,
        action: MonitorAction,
    ) -> Result<(), BuildError> {
        if self.monitors.iter().any(|m| m.name == name) {
            return Err(BuildError::Duplicate {
                what: "monitor",
                name: name.to_string(),
            });
        }
        let nan = lower.is_some_and(f64::is_nan) || upper.is_some_and(f64::is_nan);
        if nan || lower.zip(upper).is_some_and(|(l, u)| l > u) {
            return Err(super::TaskError::MonitorBand {
                monitor: name.to_string(),
                lower,
                upper,
            }
            .into());
        }
        self.declare_monitor(name, expr, lower, upper, action);
        Ok(())
    }

    /// [`TaskBuilder::monitor`] without its checks (the checker makes them, with spans).
    pub(crate) fn declare_monitor(
        &mut self,
        name: &str,
        expr: Scalar,
        lower: Option<f64>,
        upper: Option<f64>,
        action: MonitorAction,
    ) {
        self.monitors.push(Monitor {
            name: name.to_string(),
            expr,
            lower: lower.filter(|x| x.is_finite()),
            upper: upper.filter(|x| x.is_finite()),
            action,
        });
    }

    /// An output: `expr` recorded in the trace as `name`.
    pub fn output(&mut self, name: &str, expr: impl Into<AnyExpr>) {
        self.outputs.push(Output {
            name: name.to_string(),
            expr: expr.into(),
        });
    }

    /// The built-in arm's compliant environment: one robot at the world origin, touching and
    /// measuring with links it has.
    pub fn environment(&mut self, env: Environment) -> Result<(), BuildError> {
        let refuse = |why: String| Err(BuildError::Environment(why));
        match self.robots.as_slice() {
            [] => return refuse("the task has no robot".into()),
            [r] if r.base.is_some() => {
                return refuse(format!("robot '{}' has a base", r.name));
            }
            [r] => {
                for link in [&env.setup.touching_link, &env.setup.sensor_link] {
                    if r.binding.link_frame(link).is_none() {
                        return refuse(format!("robot '{}' has no link '{link}'", r.name));
                    }
                }
            }
            many => return refuse(format!("the task has {} robots", many.len())),
        }
        env.setup.check()?;
        if self.environment.is_some() {
            return refuse("the environment is given twice".into());
        }
        self.environment = Some(env);
        Ok(())
    }

    /// Adds an obstacle to the environment.
    pub fn obstacle(&mut self, obstacle: Obstacle) -> Result<(), BuildError> {
        if self.environment.is_none() {
            return Err(BuildError::Environment(
                "an obstacle comes after the environment's contact setup".into(),
            ));
        }
        self.declare_obstacle(obstacle, None);
        Ok(())
    }

    /// An obstacle, with the contact setup for the first one; without the checks of
    /// [`TaskBuilder::environment`] (the checker makes them, with spans).
    pub(crate) fn declare_obstacle(&mut self, obstacle: Obstacle, setup: Option<ContactSetup>) {
        match (&mut self.environment, setup) {
            (Some(env), _) => env.obstacles.push(obstacle),
            (None, Some(setup)) => {
                self.environment = Some(Environment {
                    obstacles: vec![obstacle],
                    setup,
                })
            }
            (None, None) => {}
        }
    }

    /// The phases over the constraints, monitors and outputs (checked by
    /// [`TaskBuilder::build`]).
    pub(crate) fn set_phases(&mut self, phases: Phases) {
        self.phases = Some(phases);
    }

    /// The task. Refused when a part does not fit the whole (see [`Task::from_parts`]).
    pub fn build(self) -> Result<BuiltTask, BuildError> {
        let parts = TaskParts {
            constraints: self.constraints,
            velocity_bounds: self.bounds,
            limits: self.limits,
            monitors: self.monitors,
            outputs: self.outputs,
            phases: self.phases,
        };
        let task = Task::from_parts(self.graph, parts)?;
        let robots: Vec<TaskRobot> = self
            .robots
            .into_iter()
            .map(|r| TaskRobot {
                joints: r.binding.joints(),
                name: r.name,
                path: r.path,
                base: r.base.unwrap_or_else(Isometry3::identity),
                model: r.binding.into_model(),
            })
            .collect();
        Ok(BuiltTask {
            task,
            robot: (robots.len() == 1).then(|| robots[0].model.clone()),
            robots,
            joints: self.joints,
            features: self.features,
            inputs: self.inputs,
            params: self.params,
            duration: self.duration,
            environment: self.environment,
            warnings: self.warnings,
        })
    }
}

/// `time` less its value latched when the active phase was entered (∂/∂t = 1).
pub(crate) fn phase_time(g: &mut ExprGraph) -> Scalar {
    let t = g.time();
    let entry = g.latched_on(t.into(), PHASE_ENTRY_EVENT);
    let entry = entry.as_scalar().expect("a latch keeps the type");
    g.sub(t, entry)
}
