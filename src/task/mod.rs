//! The elaborated task: variables and expressions (in the graph), constraints, bounds,
//! monitors and outputs. This is what the language's checker produces and what the
//! controller compiles.
//!
//! Validation lives here and nowhere else: a [`Constraint`] checks itself when it is made,
//! and a [`Task`] checks every part it is given against its graph (expressions that belong to
//! it, velocity bounds against the URDF velocity limits, the limit margin against the position
//! limits). The fields are private, so a `Task` that exists is one the controller can compile
//! without checking anything again.

pub mod builder;
mod constraint;
pub mod environment;
mod error;
mod phases;

pub use constraint::{velocity_target_type, Constraint, ConstraintKind, Priority, Target};
pub use error::TaskError;
pub use phases::{Phase, PhaseTarget, Phases, Transition, PHASE_ENTRY_EVENT};

use crate::expr::{AnyExpr, ExprGraph, Scalar, VarId, VarKind};

/// A hard box bound on one variable's velocity. Infinite ends are open; checked by
/// [`Task::add_velocity_bound`].
#[derive(Clone, Debug, PartialEq)]
pub struct VelocityBound {
    /// The variable.
    pub var: VarId,
    /// Lowest velocity, if any.
    pub lower: Option<f64>,
    /// Highest velocity, if any.
    pub upper: Option<f64>,
}

/// How URDF joint limits become hard constraints. Checked by [`Task::set_limits`].
#[derive(Clone, Debug, PartialEq)]
pub struct LimitSettings {
    /// Enforce joint position limits: `K (lo + margin − q) ≤ q̇ ≤ K (hi − margin − q)`.
    pub position: bool,
    /// Enforce joint velocity limits: `|q̇| ≤ v_max`.
    pub velocity: bool,
    /// Distance kept from the position limits (rad or m).
    pub margin: f64,
    /// Gain K (1/s) of the position-limit rows. With explicit Euler at dt, the limit is never
    /// crossed when `K · dt ≤ 1`.
    pub gain: f64,
    /// Enforce joint acceleration limits `|q̇ₖ − q̇ₖ₋₁| ≤ a_max · dt` and the braking rows
    /// `q̇ ≤ √(2 a_max d)` (discrete form, `d` the distance to the position limit less the
    /// margin). Off gives the behaviour before acceleration limits existed.
    pub acceleration: bool,
    /// One acceleration limit (rad/s² or m/s²) for every joint, overriding the default.
    pub acceleration_all: Option<f64>,
    /// Per-joint acceleration limits, overriding `acceleration_all` and the default.
    pub acceleration_per_joint: Vec<(VarId, f64)>,
}

/// Time in which a joint may reach its velocity limit from rest when no acceleration limit
/// is given: `a_max = v_max / DEFAULT_RAMP_TIME`. 0.25 s gives the Panda 8.7–10.4 rad/s²,
/// below Franka's published 10–15 rad/s² for most joints and at the UR's 0.25 s ramp.
pub const DEFAULT_RAMP_TIME: f64 = 0.25;

/// Acceleration limit (rad/s² or m/s²) of a joint with neither a velocity limit nor an
/// acceleration limit: the one of a 2.5 rad/s joint with [`DEFAULT_RAMP_TIME`].
pub(crate) const DEFAULT_ACCELERATION: f64 = 10.0;

impl Default for LimitSettings {
    fn default() -> Self {
        LimitSettings {
            position: true,
            velocity: true,
            margin: 0.0,
            gain: 10.0,
            acceleration: true,
            acceleration_all: None,
            acceleration_per_joint: Vec::new(),
        }
    }
}

impl LimitSettings {
    /// The velocity limit `v` a joint's `|q̇| ≤ v` row enforces, if any: positive finite URDF
    /// limits only (a zero or absent limit means "not given").
    pub fn velocity_limit(&self, info: &crate::expr::VarInfo) -> Option<f64> {
        (self.velocity && info.kind == VarKind::Joint)
            .then_some(info.velocity_limit)
            .flatten()
            .filter(|v| v.is_finite() && *v > 0.0)
    }

    /// The acceleration limit a joint's acceleration and braking rows enforce, if any: the
    /// per-joint value, else the one for all joints, else `v_max / DEFAULT_RAMP_TIME`, else
    /// [`DEFAULT_ACCELERATION`]. Features have none.
    pub fn acceleration_limit(&self, var: VarId, info: &crate::expr::VarInfo) -> Option<f64> {
        if !(self.acceleration && info.kind == VarKind::Joint) {
            return None;
        }
        let given = self
            .acceleration_per_joint
            .iter()
            .rev()
            .find(|(v, _)| *v == var)
            .map(|(_, a)| *a)
            .or(self.acceleration_all);
        let from_velocity = info
            .velocity_limit
            .filter(|v| v.is_finite() && *v > 0.0)
            .map(|v| v / DEFAULT_RAMP_TIME);
        Some(given.or(from_velocity).unwrap_or(DEFAULT_ACCELERATION))
    }

    /// The position limits a joint's limit rows enforce, if any.
    pub fn position_limits(&self, info: &crate::expr::VarInfo) -> Option<(f64, f64)> {
        (self.position && info.kind == VarKind::Joint)
            .then_some(info.position_limits)
            .flatten()
    }
}

/// What a monitor does when its expression leaves its band.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorAction {
    /// Stop the task.
    Exit,
    /// Record a named event in the trace.
    Event(String),
}

/// Watches a scalar expression and acts when it leaves `[lower, upper]`. It fires once each time
/// the expression leaves the band (edge-triggered). Checked by [`Task::add_monitor`].
#[derive(Clone, Debug, PartialEq)]
pub struct Monitor {
    /// Name.
    pub name: String,
    /// The watched expression.
    pub expr: Scalar,
    /// Lower end of the band, if any.
    pub lower: Option<f64>,
    /// Upper end of the band, if any.
    pub upper: Option<f64>,
    /// What to do.
    pub action: MonitorAction,
}

/// A named expression recorded in the trace.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// Column name.
    pub name: String,
    /// The expression.
    pub expr: AnyExpr,
}

/// Everything a task holds besides its graph, for building one in a single checked call
/// ([`Task::from_parts`]).
#[derive(Clone, Debug, Default)]
pub struct TaskParts {
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Box bounds on variable velocities.
    pub velocity_bounds: Vec<VelocityBound>,
    /// URDF joint limits.
    pub limits: LimitSettings,
    /// Monitors.
    pub monitors: Vec<Monitor>,
    /// Outputs.
    pub outputs: Vec<Output>,
    /// Phases (task switching), if the task has any.
    pub phases: Option<Phases>,
}

/// The list of one kind of item (constraints, monitors, outputs) of a phase.
type PhaseItems = fn(&Phase) -> &Vec<usize>;

/// A checked task, ready to compile.
#[derive(Clone, Debug)]
pub struct Task {
    graph: ExprGraph,
    constraints: Vec<Constraint>,
    velocity_bounds: Vec<VelocityBound>,
    limits: LimitSettings,
    monitors: Vec<Monitor>,
    outputs: Vec<Output>,
    phases: Option<Phases>,
}

impl Task {
    /// A task with no constraints over `graph`, whose variables (and their URDF limits) are
    /// fixed from now on, with `limits` (see [`set_limits`](Self::set_limits)).
    pub fn new(graph: ExprGraph, limits: LimitSettings) -> Result<Task, TaskError> {
        let mut task = Task {
            graph,
            constraints: Vec::new(),
            velocity_bounds: Vec::new(),
            limits: LimitSettings::default(),
            monitors: Vec::new(),
            outputs: Vec::new(),
            phases: None,
        };
        task.set_limits(limits)?;
        Ok(task)
    }

    /// A task with every part added in order; the first refused part is the error.
    pub fn from_parts(graph: ExprGraph, parts: TaskParts) -> Result<Task, TaskError> {
        let mut task = Task::new(graph, parts.limits)?;
        for c in parts.constraints {
            task.add_constraint(c)?;
        }
        for b in parts.velocity_bounds {
            task.add_velocity_bound(b)?;
        }
        for m in parts.monitors {
            task.add_monitor(m)?;
        }
        for o in parts.outputs {
            task.add_output(o)?;
        }
        if let Some(p) = parts.phases {
            task.set_phases(p)?;
        }
        Ok(task)
    }

    /// Sets the phases, over the constraints, monitors and outputs added so far. Refused when
    /// there is no phase, a phase index (initial, a transition's ends) or an item index is out
    /// of range, or an item belongs to two phases. The task is unchanged on error.
    pub(crate) fn set_phases(&mut self, phases: Phases) -> Result<(), TaskError> {
        let bad = |reason: String| Err(TaskError::BadPhases { reason });
        let n = phases.phases.len();
        if n == 0 {
            return bad("no phase is declared".into());
        }
        if phases.initial >= n {
            return bad(format!("initial phase {} of {n}", phases.initial));
        }
        for t in &phases.transitions {
            let to_ok = match t.to {
                PhaseTarget::Phase(p) => p < n,
                PhaseTarget::Stop => true,
            };
            if t.from >= n || !to_ok {
                return bad(format!(
                    "transition on '{}' to or from an unknown phase",
                    t.event
                ));
            }
        }
        let lists: [(&str, usize, PhaseItems); 3] = [
            ("constraint", self.constraints.len(), |p| &p.constraints),
            ("monitor", self.monitors.len(), |p| &p.monitors),
            ("output", self.outputs.len(), |p| &p.outputs),
        ];
        for (what, len, list) in lists {
            let mut seen = vec![false; len];
            for p in &phases.phases {
                for &i in list(p) {
                    if i >= len {
                        return bad(format!("phase '{}': no {what} {i}", p.name));
                    }
                    if std::mem::replace(&mut seen[i], true) {
                        return bad(format!("{what} {i} is in two phases"));
                    }
                }
            }
        }
        self.phases = Some(phases);
        Ok(())
    }

    /// The phases, if the task has any.
    pub fn phases(&self) -> Option<&Phases> {
        self.phases.as_ref()
    }

    /// Replaces the joint-limit settings. Refused when the margin is negative or not finite,
    /// the gain is not positive and finite, a joint's enforced position limits are not finite
    /// or leave no room between the margins, or a velocity bound no longer meets the enforced
    /// URDF velocity limit. The task is unchanged on error.
    pub fn set_limits(&mut self, limits: LimitSettings) -> Result<(), TaskError> {
        if !(limits.margin.is_finite() && limits.margin >= 0.0) {
            return Err(TaskError::BadLimitMargin {
                margin: limits.margin,
            });
        }
        if !(limits.gain.is_finite() && limits.gain > 0.0) {
            return Err(TaskError::BadLimitGain { gain: limits.gain });
        }
        let given = limits.acceleration_all.into_iter().map(|a| (None, a));
        let per_joint = limits
            .acceleration_per_joint
            .iter()
            .map(|(v, a)| (Some(*v), *a));
        for (var, a) in given.chain(per_joint) {
            let name = var.and_then(|v| self.graph.variables().get(v.index()));
            if var.is_some() && name.is_none_or(|i| i.kind != VarKind::Joint) {
                return Err(TaskError::AccelerationNotOnJoint {
                    var: var.map_or(0, |v| v.index()),
                });
            }
            if !(a.is_finite() && a > 0.0) {
                return Err(TaskError::BadAccelerationLimit {
                    joint: name.map(|i| i.name.clone()),
                    value: a,
                });
            }
        }
        for info in self.graph.variables() {
            if let Some((lo, hi)) = limits.position_limits(info) {
                let m = limits.margin;
                if !(lo.is_finite() && hi.is_finite()) || lo + m > hi - m {
                    return Err(TaskError::NoRoomInLimits {
                        var: info.name.clone(),
                        lower: lo,
                        upper: hi,
                        margin: m,
                    });
                }
            }
        }
        for b in &self.velocity_bounds {
            self.check_velocity_box(b.var, &limits, None)?;
        }
        self.limits = limits;
        Ok(())
    }

    /// Adds a constraint whose expressions are nodes of this task's graph.
    pub fn add_constraint(&mut self, c: Constraint) -> Result<(), TaskError> {
        self.check_expressions(&c.expressions(), || format!("constraint '{}'", c.name()))?;
        self.constraints.push(c);
        Ok(())
    }

    /// Adds a velocity bound. Refused for an unknown variable, a NaN end, or when the bounds of
    /// the variable (all of them with its enforced URDF velocity limit) leave no velocity.
    pub fn add_velocity_bound(&mut self, b: VelocityBound) -> Result<(), TaskError> {
        let index = b.var.index();
        let Some(info) = self.graph.variables().get(index) else {
            return Err(TaskError::UnknownVariable { index });
        };
        if b.lower.is_some_and(f64::is_nan) || b.upper.is_some_and(f64::is_nan) {
            return Err(TaskError::NanVelocityBound {
                var: info.name.clone(),
            });
        }
        self.check_velocity_box(b.var, &self.limits, Some(&b))?;
        self.velocity_bounds.push(b);
        Ok(())
    }

    /// Adds a monitor on an expression of this graph, with a band that is not NaN and not
    /// empty.
    pub fn add_monitor(&mut self, m: Monitor) -> Result<(), TaskError> {
        self.check_expressions(&[m.expr.into()], || format!("monitor '{}'", m.name))?;
        let nan = m.lower.is_some_and(f64::is_nan) || m.upper.is_some_and(f64::is_nan);
        if nan || m.lower.zip(m.upper).is_some_and(|(l, u)| l > u) {
            return Err(TaskError::MonitorBand {
                monitor: m.name,
                lower: m.lower,
                upper: m.upper,
            });
        }
        self.monitors.push(m);
        Ok(())
    }

    /// Adds an output of an expression of this graph.
    pub fn add_output(&mut self, o: Output) -> Result<(), TaskError> {
        self.check_expressions(&[o.expr], || format!("output '{}'", o.name))?;
        self.outputs.push(o);
        Ok(())
    }

    /// The expression arena with the variables and inputs.
    pub fn graph(&self) -> &ExprGraph {
        &self.graph
    }

    /// The constraints, in the order added.
    pub fn constraints(&self) -> &[Constraint] {
        &self.constraints
    }

    /// Box bounds on variable velocities.
    pub fn velocity_bounds(&self) -> &[VelocityBound] {
        &self.velocity_bounds
    }

    /// URDF joint-limit settings.
    pub fn limits(&self) -> &LimitSettings {
        &self.limits
    }

    /// Monitors.
    pub fn monitors(&self) -> &[Monitor] {
        &self.monitors
    }

    /// Outputs.
    pub fn outputs(&self) -> &[Output] {
        &self.outputs
    }

    /// Number of QP rows of a constraint.
    pub fn rows(&self, c: &Constraint) -> usize {
        c.rows()
    }

    /// The graph, for the controller to add the nodes it derives (target differences, error
    /// rows). Adding nodes never invalidates the task; declaring variables is not done here.
    pub(crate) fn graph_mut(&mut self) -> &mut ExprGraph {
        &mut self.graph
    }

    /// Every handle must name a node of this graph with the handle's type.
    fn check_expressions(
        &self,
        exprs: &[AnyExpr],
        item: impl Fn() -> String,
    ) -> Result<(), TaskError> {
        let ok =
            |e: &AnyExpr| e.id().index() < self.graph.len() && self.graph.type_of(e.id()) == e.ty();
        if exprs.iter().all(ok) {
            Ok(())
        } else {
            Err(TaskError::ForeignExpression { item: item() })
        }
    }

    /// The velocity interval of `var` (its enforced URDF velocity limit and every bound on it,
    /// with `extra` if given) must not be empty.
    fn check_velocity_box(
        &self,
        var: VarId,
        limits: &LimitSettings,
        extra: Option<&VelocityBound>,
    ) -> Result<(), TaskError> {
        let info = &self.graph.variables()[var.index()];
        let (mut lower, mut upper) = match limits.velocity_limit(info) {
            Some(v) => (-v, v),
            None => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let bounds = self.velocity_bounds.iter().chain(extra);
        for b in bounds.filter(|b| b.var == var) {
            // Infinite ends are open, as in the controller.
            if let Some(l) = b.lower.filter(|x| x.is_finite()) {
                lower = lower.max(l);
            }
            if let Some(u) = b.upper.filter(|x| x.is_finite()) {
                upper = upper.min(u);
            }
        }
        if lower > upper {
            return Err(TaskError::EmptyVelocityBounds {
                var: info.name.clone(),
                lower,
                upper,
            });
        }
        Ok(())
    }
}
