//! Checker and elaborator: resolves names, checks types and constant-ness, and builds the
//! engine's [`Task`] from the syntax tree in one pass. Errors are collected (one per faulty
//! declaration or operand); names whose definition failed are "poisoned" so their later uses
//! do not repeat the error.

mod constraint;
mod expr;
mod function;
mod phases;
mod proximity;
mod robots;
mod scope;
mod spline;
mod stmt;

use super::ast::*;
use super::diagnostic::{did_you_mean, Code, Diagnostic};
use super::resources::Resources;
use super::LoadedTask;
use crate::expr::{AnyExpr, Evaluator, ExprGraph, Scalar, Type, Value, VarId};
use crate::lfd::generator::Generator;
use crate::task::builder::{builtins, BuildError, TaskBuilder};
use crate::task::{Constraint, ConstraintKind, MonitorAction, Priority, Target};
use std::collections::HashMap;
use std::path::Path;

/// Largest feature array accepted (a guard against typos like `feature chi[40000]`).
const MAX_ARRAY: usize = 1000;

/// Names with a fixed meaning.
const BUILTIN_NAMES: &[&str] = &["time", "phase_time", "pi", "inf"];

/// "a scalar", "an array of 4 scalars", ...
fn article(ty: Type) -> String {
    format!("a {ty}")
}

/// A typed expression with what the checker knows about it.
#[derive(Clone, Copy, Debug)]
struct Tv {
    e: AnyExpr,
    /// Depends on no variable, input or time: its value is known now.
    konst: bool,
    /// The expression is exactly this variable.
    var: Option<VarId>,
}

#[derive(Clone, Debug)]
enum Val {
    Expr(Tv),
    Array(Vec<Tv>),
    Str,
    /// A robot: index into the checker's robots.
    Robot(usize),
    /// A learned traPPCA model: index into the checker's models.
    Model(usize),
    /// A user function: index into the checker's functions.
    Function(usize),
    /// A collision body (a robot link or an obstacle): index into the checker's bodies.
    Body(usize),
    /// A name whose definition failed; uses are silently errors.
    Poison,
}

impl Val {
    fn describe(&self) -> String {
        match self {
            Val::Expr(t) => article(t.e.ty()),
            Val::Array(a) => format!("an array of {} scalars", a.len()),
            Val::Str => "a string".into(),
            Val::Robot(_) => "a robot".into(),
            Val::Model(_) => "a learned model".into(),
            Val::Function(_) => "a function".into(),
            Val::Body(_) => "a collision body".into(),
            Val::Poison => "an erroneous value".into(),
        }
    }
}

struct Binding {
    val: Val,
    span: Span,
}

type R<T> = Result<T, ()>;

pub(crate) struct Checker<'a> {
    resources: &'a dyn Resources,
    source: &'a str,
    overrides: &'a [(String, f64)],
    /// What the task is built with: the graph, the robots, variables, inputs, parameters,
    /// constraints, bounds, limits, monitors, outputs and environment.
    b: TaskBuilder,
    diags: Vec<Diagnostic>,
    /// Remarks that do not refuse the task (severity warning).
    warnings: Vec<Diagnostic>,
    env: HashMap<String, Binding>,
    /// The span of each robot's name in its declaration, in the builder's order.
    robot_spans: Vec<Span>,
    /// The task declares more than one robot: joint variables are named `robot.joint`.
    multi_robot: bool,
    /// The names of every robot the task declares, found before checking.
    robot_names: Vec<String>,
    models: Vec<Generator>,
    /// Collision bodies (links and obstacles), and the body of each link used so far.
    bodies: Vec<proximity::BodyRef>,
    /// Keyed by (robot, link, decomposed).
    link_bodies: HashMap<(usize, usize, bool), usize>,
    limits_span: Option<Span>,
    duration: Option<(f64, Span)>,
    /// Phases, transitions and the constraint names with their phases.
    phases: phases::PhaseState,
    monitor_names: HashMap<String, Span>,
    /// `tare on EVENT` events, checked against the monitors' events once all are declared.
    tare_events: Vec<Ident>,
    /// Each `priority N` clause: its level, constraint name and span.
    level_clauses: Vec<(u32, String, Span)>,
    output_names: HashMap<String, Span>,
    bound_vars: HashMap<VarId, Span>,
    functions: Vec<UserFunction>,
    /// The user functions being expanded, innermost last (to refuse recursion).
    call_stack: Vec<usize>,
    /// Function expansions so far (nested calls can grow exponentially; see `MAX_EXPANSIONS`).
    expansions: usize,
    /// Nesting of [`Checker::eval`] now, and whether its limit was reported.
    eval_depth: usize,
    eval_too_deep: bool,
}

/// Nesting of expression evaluation allowed, user function bodies included: far above any
/// written task (an expression is limited to [`crate::lang::parser::MAX_OPERATOR_DEPTH`]
/// operators), low enough to stay fast and small.
pub(super) const MAX_EVAL_DEPTH: usize = 20_000;
/// Stack left (bytes) below which evaluation continues on a new stack segment.
pub(super) const STACK_RED_ZONE: usize = 128 * 1024;
/// Size of each new stack segment (bytes).
pub(super) const STACK_GROWTH: usize = 4 * 1024 * 1024;

/// Function expansions allowed per task: far above any hand-written task, low enough that
/// `f2(x) = f1(x) + f1(x)`-style doubling is refused in well under a second.
const MAX_EXPANSIONS: usize = 100_000;

/// `let f(a, b) = body`. Functions are expanded at each call, like Lua helper functions in
/// eTaSL: the body is checked with the parameters bound to the argument values, so one
/// function serves every argument type it makes sense for.
#[derive(Clone)]
struct UserFunction {
    name: Ident,
    params: Vec<Ident>,
    body: Expr,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(
        resources: &'a dyn Resources,
        source: &'a str,
        overrides: &'a [(String, f64)],
    ) -> Self {
        Checker {
            resources,
            source,
            overrides,
            b: TaskBuilder::new(),
            diags: Vec::new(),
            warnings: Vec::new(),
            env: HashMap::new(),
            robot_spans: Vec::new(),
            multi_robot: false,
            robot_names: Vec::new(),
            models: Vec::new(),
            bodies: Vec::new(),
            link_bodies: HashMap::new(),
            limits_span: None,
            duration: None,
            phases: phases::PhaseState::default(),
            monitor_names: HashMap::new(),
            tare_events: Vec::new(),
            level_clauses: Vec::new(),
            output_names: HashMap::new(),
            bound_vars: HashMap::new(),
            functions: Vec::new(),
            call_stack: Vec::new(),
            expansions: 0,
            eval_depth: 0,
            eval_too_deep: false,
        }
    }

    pub(super) fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    pub(super) fn line_of(&self, span: Span) -> usize {
        crate::lang::diagnostic::line_col(self.source, span.start).0
    }

    /// Checks and elaborates the whole file; `path` names it in the result.
    pub(crate) fn run(
        mut self,
        file: &TaskFile,
        path: &Path,
    ) -> Result<LoadedTask, Vec<Diagnostic>> {
        // Known before the first robot is bound: its joints are named for the whole task.
        self.robot_names = file
            .stmts
            .iter()
            .filter_map(|s| match &s.kind {
                StmtKind::Robot { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect();
        self.multi_robot = self.robot_names.len() > 1;
        if self.multi_robot {
            self.b.name_joints_by_robot();
        }
        for s in &file.stmts {
            self.stmt(s);
        }
        self.check_overrides();
        let phases = self.finish_phases();
        self.check_tare_events();
        self.check_priority_levels();
        if !self.diags.is_empty() {
            return Err(self.diags);
        }
        if let Some((d, _)) = self.duration {
            self.b.duration = Some(d);
        }
        if let Some(p) = phases {
            self.b.set_phases(p);
        }
        let built = self.b.build().map_err(|e| match e {
            BuildError::Task(e) => vec![Diagnostic::global(Code::BadValue, e.to_string())],
            other => vec![Diagnostic::global(Code::BadValue, other.to_string())],
        })?;
        Ok(LoadedTask::from_built(
            built,
            path,
            self.source,
            self.warnings,
        ))
    }
}

fn konst(e: AnyExpr) -> Val {
    with_konst(e, true)
}

fn with_konst(e: AnyExpr, konst: bool) -> Val {
    Val::Expr(Tv {
        e,
        konst,
        var: None,
    })
}

fn type_of_name(t: TypeName) -> Type {
    match t {
        TypeName::Scalar => Type::Scalar,
        TypeName::Vector => Type::Vector,
        TypeName::Rotation => Type::Rotation,
        TypeName::Frame => Type::Frame,
        TypeName::Twist => Type::Twist,
        TypeName::Wrench => Type::Wrench,
    }
}
