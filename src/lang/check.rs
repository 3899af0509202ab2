//! Checker and elaborator: resolves names, checks types and constant-ness, and builds the
//! engine's [`Task`] from the syntax tree in one pass. Errors are collected (one per faulty
//! declaration or operand); names whose definition failed are "poisoned" so their later uses
//! do not repeat the error.

use super::ast::*;
use super::diagnostic::{did_you_mean, Diagnostic};
use super::robot_bind::RobotBinding;
use super::LoadedTask;
use crate::expr::{
    AnyExpr, Evaluator, ExprGraph, InputId, Scalar, Type, Value, VarId, VarInfo, VarKind,
};
use crate::lfd::generator::Generator;
use crate::lfd::model::LearnedModel;
use crate::task::{
    Constraint, ConstraintKind, LimitSettings, Monitor, MonitorAction, Output, Priority, Target,
    Task, TaskParts, VelocityBound,
};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Largest feature array accepted (a guard against typos like `feature chi[40000]`).
const MAX_ARRAY: usize = 1000;

/// Names with a fixed meaning.
const BUILTIN_NAMES: &[&str] = &["time", "pi", "inf"];

/// Built-in functions: name, argument count, signature shown in diagnostics.
const FUNCTIONS: &[(&str, usize, &str)] = &[
    ("sin", 1, "sin(x)"),
    ("cos", 1, "cos(x)"),
    ("tan", 1, "tan(x)"),
    ("asin", 1, "asin(x)"),
    ("acos", 1, "acos(x)"),
    ("exp", 1, "exp(x)"),
    ("log", 1, "log(x)"),
    ("sqrt", 1, "sqrt(x)"),
    ("abs", 1, "abs(x)"),
    ("atan2", 2, "atan2(y, x)"),
    ("pow", 2, "pow(x, y)"),
    ("min", 2, "min(a, b)"),
    ("max", 2, "max(a, b)"),
    ("saturate", 3, "saturate(x, lower, upper)"),
    ("conditional", 3, "conditional(c, a, b)"),
    ("vector", 3, "vector(x, y, z)"),
    ("coord_x", 1, "coord_x(v)"),
    ("coord_y", 1, "coord_y(v)"),
    ("coord_z", 1, "coord_z(v)"),
    ("dot", 2, "dot(a, b)"),
    ("cross", 2, "cross(a, b)"),
    ("norm", 1, "norm(v)"),
    ("rot_x", 1, "rot_x(angle)"),
    ("rot_y", 1, "rot_y(angle)"),
    ("rot_z", 1, "rot_z(angle)"),
    ("rot_axis", 2, "rot_axis(axis, angle)"),
    ("rpy", 3, "rpy(roll, pitch, yaw)"),
    ("unit_x", 1, "unit_x(R)"),
    ("unit_y", 1, "unit_y(R)"),
    ("unit_z", 1, "unit_z(R)"),
    ("quaternion", 4, "quaternion(x, y, z, w)"),
    ("rotvec", 1, "rotvec(R)"),
    ("from_rotvec", 1, "from_rotvec(v)"),
    ("inverse", 1, "inverse(R or F)"),
    ("origin", 1, "origin(F)"),
    ("rotation", 1, "rotation(F)"),
    ("frame", 2, "frame(R, p)"),
    ("twist", 2, "twist(linear, angular)"),
    ("wrench", 2, "wrench(force, torque)"),
    ("linear", 1, "linear(t)"),
    ("angular", 1, "angular(t)"),
    ("force", 1, "force(w)"),
    ("torque", 1, "torque(w)"),
    ("ref_point", 2, "ref_point(twist or wrench, d)"),
    ("make_constant", 1, "make_constant(e)"),
    ("initial_value", 1, "initial_value(e)"),
];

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
    Robot,
    /// A learned traPPCA model: index into the checker's models.
    Model(usize),
    /// A user function: index into the checker's functions.
    Function(usize),
    /// A name whose definition failed; uses are silently errors.
    Poison,
}

impl Val {
    fn describe(&self) -> String {
        match self {
            Val::Expr(t) => article(t.e.ty()),
            Val::Array(a) => format!("an array of {} scalars", a.len()),
            Val::Str => "a string".into(),
            Val::Robot => "a robot".into(),
            Val::Model(_) => "a learned model".into(),
            Val::Function(_) => "a function".into(),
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
    base_dir: PathBuf,
    source: &'a str,
    overrides: &'a [(String, f64)],
    graph: ExprGraph,
    diags: Vec<Diagnostic>,
    env: HashMap<String, Binding>,
    robot: Option<RobotState>,
    models: Vec<Generator>,
    joints: Vec<(String, VarId)>,
    features: Vec<(String, VarId)>,
    inputs: Vec<(String, InputId)>,
    params: Vec<(String, f64)>,
    constraints: Vec<Constraint>,
    bounds: Vec<VelocityBound>,
    limits: LimitSettings,
    limits_span: Option<Span>,
    monitors: Vec<Monitor>,
    outputs: Vec<Output>,
    duration: Option<(f64, Span)>,
    constraint_names: HashMap<String, Span>,
    monitor_names: HashMap<String, Span>,
    output_names: HashMap<String, Span>,
    bound_vars: HashMap<VarId, Span>,
    functions: Vec<UserFunction>,
    /// The user functions being expanded, innermost last (to refuse recursion).
    call_stack: Vec<usize>,
    /// Function expansions so far (nested calls can grow exponentially; see `MAX_EXPANSIONS`).
    expansions: usize,
}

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

struct RobotState {
    name: String,
    path: String,
    binding: RobotBinding,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(base_dir: &Path, source: &'a str, overrides: &'a [(String, f64)]) -> Self {
        Checker {
            base_dir: base_dir.to_path_buf(),
            source,
            overrides,
            graph: ExprGraph::new(),
            diags: Vec::new(),
            env: HashMap::new(),
            robot: None,
            models: Vec::new(),
            joints: Vec::new(),
            features: Vec::new(),
            inputs: Vec::new(),
            params: Vec::new(),
            constraints: Vec::new(),
            bounds: Vec::new(),
            limits: LimitSettings::default(),
            limits_span: None,
            monitors: Vec::new(),
            outputs: Vec::new(),
            duration: None,
            constraint_names: HashMap::new(),
            monitor_names: HashMap::new(),
            output_names: HashMap::new(),
            bound_vars: HashMap::new(),
            functions: Vec::new(),
            call_stack: Vec::new(),
            expansions: 0,
        }
    }

    fn err(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn line_of(&self, span: Span) -> usize {
        super::diagnostic::line_col(self.source, span.start).0
    }

    /// Checks and elaborates the whole file; `path` names it in the result.
    pub(crate) fn run(
        mut self,
        file: &TaskFile,
        path: &Path,
    ) -> Result<LoadedTask, Vec<Diagnostic>> {
        for s in &file.stmts {
            self.stmt(s);
        }
        self.check_overrides();
        if !self.diags.is_empty() {
            return Err(self.diags);
        }
        let parts = TaskParts {
            constraints: self.constraints,
            velocity_bounds: self.bounds,
            limits: self.limits,
            monitors: self.monitors,
            outputs: self.outputs,
        };
        let task = Task::from_parts(self.graph, parts)
            .map_err(|e| vec![Diagnostic::global(e.to_string())])?;
        Ok(LoadedTask {
            task,
            path: path.to_path_buf(),
            robot: self.robot.and_then(|r| r.binding.into_model()),
            joints: self.joints,
            features: self.features,
            inputs: self.inputs,
            params: self.params,
            duration: self.duration.map(|d| d.0),
        })
    }

    fn check_overrides(&mut self) {
        for (name, _) in self.overrides {
            if !self.params.iter().any(|(p, _)| p == name) {
                let help = did_you_mean(name, self.params.iter().map(|(p, _)| p.as_str()));
                let mut d = Diagnostic::global(format!(
                    "--set {name}=...: the task has no parameter '{name}'"
                ))
                .with_help_opt(help);
                if self.params.is_empty() {
                    d = d.with_note("the task declares no `param`");
                } else {
                    let names: Vec<&str> = self.params.iter().map(|(p, _)| p.as_str()).collect();
                    d = d.with_note(format!("parameters: {}", names.join(", ")));
                }
                self.err(d);
            }
        }
    }

    // ------------------------------------------------------------------ names

    fn define(&mut self, name: &Ident, val: Val) {
        if BUILTIN_NAMES.contains(&name.name.as_str()) {
            self.err(Diagnostic::new(
                format!("'{}' is a built-in name and cannot be redefined", name.name),
                name.span,
                "choose another name",
            ));
            return;
        }
        if let Some(prev) = self.env.get(&name.name) {
            let line = self.line_of(prev.span);
            self.err(
                Diagnostic::new(
                    format!("'{}' is defined twice", name.name),
                    name.span,
                    "defined again here",
                )
                .with_note(format!("first defined on line {line}")),
            );
            return;
        }
        self.env.insert(
            name.name.clone(),
            Binding {
                val,
                span: name.span,
            },
        );
    }

    fn unique(
        map: &mut HashMap<String, Span>,
        name: &Ident,
        what: &str,
        source: &str,
    ) -> Option<Diagnostic> {
        if let Some(prev) = map.get(&name.name) {
            let line = super::diagnostic::line_col(source, prev.start).0;
            return Some(
                Diagnostic::new(
                    format!("{what} '{}' is defined twice", name.name),
                    name.span,
                    "defined again here",
                )
                .with_note(format!("first defined on line {line}")),
            );
        }
        map.insert(name.name.clone(), name.span);
        None
    }

    // ------------------------------------------------------------------ constants

    /// The value of a constant expression, or an error saying why it is not constant.
    fn const_value(&mut self, tv: Tv, span: Span, what: &str) -> R<Value> {
        if !tv.konst {
            self.err(
                Diagnostic::new(
                    format!("{what} must be a constant"),
                    span,
                    "this depends on variables, inputs or time",
                )
                .with_help("use numbers, `param`s and `const`s here"),
            );
            return Err(());
        }
        let mut ev = Evaluator::new(&self.graph, &[tv.e.id()]);
        ev.evaluate(&self.graph, 0.0);
        let v = ev.value(tv.e);
        if !v.is_finite() && tv.e.ty() != Type::Scalar {
            self.err(Diagnostic::new(
                format!("{what} is not finite"),
                span,
                "this evaluates to NaN or infinity",
            ));
            return Err(());
        }
        Ok(v)
    }

    /// A constant scalar (may be ±inf, never NaN).
    fn const_scalar(&mut self, e: &Expr, what: &str) -> R<f64> {
        let tv = self.expect(e, Type::Scalar)?;
        let v = self.const_value(tv, e.span, what)?;
        let x = v.as_scalar().unwrap_or(f64::NAN);
        if x.is_nan() {
            self.err(Diagnostic::new(
                format!("{what} is not a number"),
                e.span,
                "this evaluates to NaN",
            ));
            return Err(());
        }
        Ok(x)
    }

    /// A constant finite scalar.
    fn const_finite(&mut self, e: &Expr, what: &str) -> R<f64> {
        let x = self.const_scalar(e, what)?;
        if !x.is_finite() {
            self.err(Diagnostic::new(
                format!("{what} must be finite"),
                e.span,
                "this is infinite",
            ));
            return Err(());
        }
        Ok(x)
    }

    fn const_positive(&mut self, e: &Expr, what: &str) -> R<f64> {
        let x = self.const_finite(e, what)?;
        if x <= 0.0 {
            self.err(Diagnostic::new(
                format!("{what} must be positive, found {x}"),
                e.span,
                "not positive",
            ));
            return Err(());
        }
        Ok(x)
    }

    // ------------------------------------------------------------------ statements

    fn stmt(&mut self, s: &Stmt) {
        match &s.kind {
            StmtKind::Robot {
                name,
                path,
                path_span,
                initial,
            } => self.robot_decl(s.span, name, path, *path_span, initial.as_ref()),
            StmtKind::Model {
                name,
                path,
                path_span,
            } => self.model_decl(name, path, *path_span),
            StmtKind::Param { name, value } => {
                let v = match self.const_finite(value, "a parameter's value") {
                    Ok(mut x) => {
                        if let Some((_, o)) =
                            self.overrides.iter().rev().find(|(n, _)| *n == name.name)
                        {
                            x = *o;
                        }
                        self.params.push((name.name.clone(), x));
                        let c = self.graph.constant(x);
                        Val::Expr(Tv {
                            e: c.into(),
                            konst: true,
                            var: None,
                        })
                    }
                    Err(()) => Val::Poison,
                };
                self.define(name, v);
            }
            StmtKind::Const { name, value } => {
                let v = match self.eval(value) {
                    Ok(Val::Expr(tv)) => match self.const_value(tv, value.span, "a `const`") {
                        Ok(_) => Val::Expr(tv),
                        Err(()) => Val::Poison,
                    },
                    Ok(Val::Array(a)) => {
                        if let Some(bad) = a.iter().find(|t| !t.konst) {
                            let _ = self.const_value(*bad, value.span, "a `const`");
                            Val::Poison
                        } else {
                            Val::Array(a)
                        }
                    }
                    Ok(other) => {
                        self.err(Diagnostic::new(
                            format!("a `const` must be a value, found {}", other.describe()),
                            value.span,
                            "not a value",
                        ));
                        Val::Poison
                    }
                    Err(()) => Val::Poison,
                };
                self.define(name, v);
            }
            StmtKind::Input {
                name,
                ty,
                ty_span,
                default,
            } => {
                let ty = type_of_name(*ty);
                let dv = match default {
                    None => Ok(Value::zero(ty)),
                    Some(d) => self
                        .expect(d, ty)
                        .and_then(|tv| self.const_value(tv, d.span, "an input's default")),
                };
                let _ = ty_span;
                let v = match dv {
                    Ok(value) => {
                        let (id, e) = self.graph.input(&name.name, value);
                        self.inputs.push((name.name.clone(), id));
                        Val::Expr(Tv {
                            e,
                            konst: false,
                            var: None,
                        })
                    }
                    Err(()) => Val::Poison,
                };
                self.define(name, v);
            }
            StmtKind::Feature {
                name,
                size,
                init,
                weight,
            } => self.feature_decl(name, size.as_ref(), init.as_ref(), weight.as_ref()),
            StmtKind::Function { name, params, body } => self.function_decl(name, params, body),
            StmtKind::Let { name, value } => {
                let v = match self.eval(value) {
                    Ok(Val::Str) => {
                        self.err(
                            Diagnostic::new(
                                "a string cannot be bound with `let`",
                                value.span,
                                "a string",
                            )
                            .with_help(
                                "strings name links, joints and files: arm.frame(\"tool0\")",
                            ),
                        );
                        Val::Poison
                    }
                    Ok(Val::Robot) => {
                        self.err(Diagnostic::new(
                            "a robot cannot be bound with `let`",
                            value.span,
                            "a robot",
                        ));
                        Val::Poison
                    }
                    Ok(v) => v,
                    Err(()) => Val::Poison,
                };
                self.define(name, v);
            }
            StmtKind::Constraint {
                name,
                kind,
                kind_span,
                clauses,
            } => {
                if let Some(d) =
                    Self::unique(&mut self.constraint_names, name, "constraint", self.source)
                {
                    self.err(d);
                }
                let _ = self.constraint_decl(name, kind, *kind_span, clauses);
            }
            StmtKind::Bound {
                target,
                lower,
                upper,
            } => {
                let _ = self.bound_decl(target, lower, upper);
            }
            StmtKind::Limits { clauses } => self.limits_decl(s.span, clauses),
            StmtKind::Monitor {
                name,
                expr,
                cond,
                action,
            } => {
                if let Some(d) = Self::unique(&mut self.monitor_names, name, "monitor", self.source)
                {
                    self.err(d);
                }
                let _ = self.monitor_decl(name, expr, cond, action);
            }
            StmtKind::Output { name, value } => {
                if let Some(d) = Self::unique(&mut self.output_names, name, "output", self.source) {
                    self.err(d);
                }
                match self.eval(value) {
                    Ok(Val::Expr(tv)) => self.outputs.push(Output {
                        name: name.name.clone(),
                        expr: tv.e,
                    }),
                    Ok(Val::Array(a)) => {
                        for (i, tv) in a.iter().enumerate() {
                            self.outputs.push(Output {
                                name: format!("{}[{i}]", name.name),
                                expr: tv.e,
                            });
                        }
                    }
                    Ok(other) => self.err(Diagnostic::new(
                        format!("an output must be a value, found {}", other.describe()),
                        value.span,
                        "not a value",
                    )),
                    Err(()) => {}
                }
            }
            StmtKind::Duration { value } => {
                if let Some((_, prev)) = self.duration {
                    let line = self.line_of(prev);
                    self.err(
                        Diagnostic::new("the duration is given twice", s.span, "again here")
                            .with_note(format!("first given on line {line}")),
                    );
                } else if let Ok(d) = self.const_positive(value, "the duration") {
                    self.duration = Some((d, s.span));
                }
            }
        }
    }

    fn model_decl(&mut self, name: &Ident, path: &str, path_span: Span) {
        let full = self.base_dir.join(path);
        match LearnedModel::load(&full) {
            Ok(model) => {
                self.models
                    .push(Generator::new(Arc::new(model), &name.name));
                self.define(name, Val::Model(self.models.len() - 1));
            }
            Err(e) => {
                self.err(
                    Diagnostic::new(
                        format!("cannot load learned model '{path}'"),
                        path_span,
                        e.to_string(),
                    )
                    .with_note(format!(
                        "paths are relative to the task file's folder ({}); make one with `tasl learn`",
                        self.base_dir.display()
                    )),
                );
                self.define(name, Val::Poison);
            }
        }
    }

    /// `m.position(xi, chi)`, `m.rotation(xi, chi)`, `m.wrench(xi, chi)`, `m.xidot(xi, chi)`:
    /// the generated signals of seed 002 eq. (9) as expressions of ξ and the latent array χ.
    fn model_method(&mut self, index: usize, method: &Ident, args: &[Expr]) -> R<Val> {
        const METHODS: [&str; 4] = ["position", "rotation", "wrench", "xidot"];
        let m = method.name.as_str();
        if !METHODS.contains(&m) {
            self.err(
                Diagnostic::new(
                    format!("a learned model has no method '{m}'"),
                    method.span,
                    "unknown method",
                )
                .with_note("a model has position(xi, chi), rotation(xi, chi), wrench(xi, chi) and xidot(xi, chi)")
                .with_help_opt(did_you_mean(m, METHODS)),
            );
            return Err(());
        }
        let latent = self.models[index].model().latent_dim();
        if args.len() != 2 {
            self.err(Diagnostic::new(
                format!(
                    "{m}(...) takes 2 arguments (xi and the {latent} latent variables), found {}",
                    args.len()
                ),
                method.span,
                "wrong number of arguments",
            ));
            return Err(());
        }
        let (xi, _) = self.scalar(&args[0])?;
        let chi: Vec<Scalar> = match self.eval(&args[1])? {
            Val::Array(a) if a.len() == latent => {
                a.iter().filter_map(|t| t.e.as_scalar()).collect()
            }
            Val::Poison => return Err(()),
            other => {
                self.err(
                    Diagnostic::new(
                        format!("expected an array of {latent} scalars (the model's latent variables), found {}", other.describe()),
                        args[1].span,
                        format!("this is {}", other.describe()),
                    )
                    .with_help(format!("declare them with `feature chi[{latent}] = 0`")),
                );
                return Err(());
            }
        };
        let generated = match self.models[index].generate(&mut self.graph, xi, &chi) {
            Ok(g) => g,
            Err(e) => {
                self.err(Diagnostic::new(e.to_string(), method.span, "here"));
                return Err(());
            }
        };
        let e: AnyExpr = match m {
            "position" => generated.position.into(),
            "rotation" => generated.orientation.into(),
            "wrench" => generated.wrench.into(),
            _ => generated.xidot.into(),
        };
        Ok(Val::Expr(Tv {
            e,
            konst: false,
            var: None,
        }))
    }

    fn robot_decl(
        &mut self,
        span: Span,
        name: &Ident,
        path: &str,
        path_span: Span,
        initial: Option<&Expr>,
    ) {
        if let Some(r) = &self.robot {
            let msg = format!("a task has one robot; '{}' is already declared", r.name);
            self.err(Diagnostic::new(msg, span, "second robot"));
            self.define(name, Val::Poison);
            return;
        }
        let full = self.base_dir.join(path);
        let binding = match RobotBinding::load(&full, path, &mut self.graph) {
            Ok(b) => b,
            Err((msg, label)) => {
                self.err(Diagnostic::new(msg, path_span, label).with_note(format!(
                    "paths are relative to the task file's folder ({})",
                    self.base_dir.display()
                )));
                self.define(name, Val::Poison);
                return;
            }
        };
        self.joints = binding.joints();
        if let Some(init) = initial {
            if let Ok(vals) = self.const_array(init, "the initial joint positions") {
                if vals.len() != self.joints.len() {
                    self.err(Diagnostic::new(
                        format!(
                            "'{path}' has {} joints, but {} initial positions are given",
                            self.joints.len(),
                            vals.len()
                        ),
                        init.span,
                        format!("expected {} values", self.joints.len()),
                    ));
                } else {
                    for ((_, v), x) in self.joints.iter().zip(vals) {
                        self.graph.variable_info_mut(*v).initial = x;
                    }
                }
            }
        }
        self.robot = Some(RobotState {
            name: name.name.clone(),
            path: path.to_string(),
            binding,
        });
        self.define(name, Val::Robot);
    }

    fn function_decl(&mut self, name: &Ident, params: &[Ident], body: &Expr) {
        if FUNCTIONS.iter().any(|f| f.0 == name.name) {
            self.err(Diagnostic::new(
                format!(
                    "'{}' is a built-in function and cannot be redefined",
                    name.name
                ),
                name.span,
                "choose another name",
            ));
            return;
        }
        let mut seen: HashMap<&str, Span> = HashMap::new();
        for p in params {
            if BUILTIN_NAMES.contains(&p.name.as_str()) {
                self.err(Diagnostic::new(
                    format!("'{}' is a built-in name and cannot be a parameter", p.name),
                    p.span,
                    "choose another name",
                ));
                return;
            }
            if let Some(prev) = seen.insert(&p.name, p.span) {
                let col = super::diagnostic::line_col(self.source, prev.start).1;
                self.err(
                    Diagnostic::new(
                        format!("parameter '{}' of '{}' is named twice", p.name, name.name),
                        p.span,
                        "named again here",
                    )
                    .with_note(format!("first named at column {col}")),
                );
                return;
            }
        }
        self.functions.push(UserFunction {
            name: name.clone(),
            params: params.to_vec(),
            body: body.clone(),
        });
        self.define(name, Val::Function(self.functions.len() - 1));
    }

    /// Expands a call of user function `index`: the arguments are evaluated here, then the
    /// body with each parameter bound to its argument (shadowing any global of that name).
    fn call_user(&mut self, index: usize, span: Span, args: &[Expr]) -> R<Val> {
        // A copy, because evaluating the body needs `self` mutably.
        let UserFunction {
            name: fname,
            params,
            body,
        } = self.functions[index].clone();
        let arity = params.len();
        if args.len() != arity {
            let s = if arity == 1 { "" } else { "s" };
            let line = self.line_of(fname.span);
            self.err(
                Diagnostic::new(
                    format!(
                        "{} takes {arity} argument{s}, found {}",
                        fname.name,
                        args.len()
                    ),
                    span,
                    "wrong number of arguments",
                )
                .with_note(format!("'{}' is defined on line {line}", fname.name)),
            );
            return Err(());
        }
        if self.call_stack.contains(&index) {
            self.err(
                Diagnostic::new(
                    format!("'{}' calls itself", fname.name),
                    span,
                    "recursive call",
                )
                .with_note("functions are expanded where they are called, so they cannot recurse"),
            );
            return Err(());
        }
        self.expansions += 1;
        if self.expansions > MAX_EXPANSIONS {
            if self.expansions == MAX_EXPANSIONS + 1 {
                self.err(
                    Diagnostic::new(
                        format!(
                            "more than {MAX_EXPANSIONS} function calls to expand; stopped at '{}'",
                            fname.name
                        ),
                        span,
                        "expanded too often",
                    )
                    .with_help("bind a repeated call to a name with `let` and reuse the name"),
                );
            }
            return Err(());
        }
        let mut values = Vec::with_capacity(args.len());
        for a in args {
            values.push(self.eval(a));
        }
        let values: Vec<Val> = values.into_iter().collect::<R<_>>()?;
        let saved: Vec<Option<Binding>> = params.iter().map(|p| self.env.remove(&p.name)).collect();
        for (p, v) in params.iter().zip(values) {
            self.env.insert(
                p.name.clone(),
                Binding {
                    val: v,
                    span: p.span,
                },
            );
        }
        self.call_stack.push(index);
        let before = self.diags.len();
        let result = self.eval(&body);
        self.call_stack.pop();
        for (p, old) in params.iter().zip(saved) {
            self.env.remove(&p.name);
            if let Some(old) = old {
                self.env.insert(p.name.clone(), old);
            }
        }
        if self.diags.len() > before {
            let line = self.line_of(span);
            // The innermost few calls say where; a deep chain would bury the message.
            for d in &mut self.diags[before..] {
                let depth = d
                    .notes
                    .iter()
                    .filter(|n| n.starts_with("in the call") || n.starts_with("(and further"))
                    .count();
                match depth {
                    0..=3 => d
                        .notes
                        .push(format!("in the call of '{}' on line {line}", fname.name)),
                    4 => d.notes.push("(and further enclosing calls)".into()),
                    _ => {}
                }
            }
        }
        result
    }

    /// A constant array of finite scalars (or one scalar, as a 1-array).
    fn const_array(&mut self, e: &Expr, what: &str) -> R<Vec<f64>> {
        match self.eval(e)? {
            Val::Array(a) => {
                let mut out = Vec::with_capacity(a.len());
                for tv in a {
                    let v = self.const_value(tv, e.span, what)?;
                    out.push(v.as_scalar().unwrap_or(f64::NAN));
                }
                if out.iter().any(|x| !x.is_finite()) {
                    self.err(Diagnostic::new(
                        format!("{what} must be finite"),
                        e.span,
                        "not finite",
                    ));
                    return Err(());
                }
                Ok(out)
            }
            other => {
                self.err(Diagnostic::new(
                    format!(
                        "{what}: expected an array `[...]`, found {}",
                        other.describe()
                    ),
                    e.span,
                    "not an array",
                ));
                Err(())
            }
        }
    }

    fn feature_decl(
        &mut self,
        name: &Ident,
        size: Option<&Expr>,
        init: Option<&Expr>,
        weight: Option<&Expr>,
    ) {
        let n = match size {
            None => None,
            Some(se) => match self.const_finite(se, "an array size") {
                Ok(x) if x >= 1.0 && x.fract() == 0.0 && x <= MAX_ARRAY as f64 => Some(x as usize),
                Ok(x) => {
                    self.err(Diagnostic::new(
                        format!(
                            "an array size must be a whole number from 1 to {MAX_ARRAY}, found {x}"
                        ),
                        se.span,
                        "bad size",
                    ));
                    self.define(name, Val::Poison);
                    return;
                }
                Err(()) => {
                    self.define(name, Val::Poison);
                    return;
                }
            },
        };
        let count = n.unwrap_or(1);
        let inits: Vec<f64> = match init {
            None => vec![0.0; count],
            Some(ie) => match self.eval(ie) {
                Ok(Val::Expr(tv)) if tv.e.ty() == Type::Scalar => {
                    match self.const_value(tv, ie.span, "a feature's initial value") {
                        Ok(v) => vec![v.as_scalar().unwrap_or(0.0); count],
                        Err(()) => {
                            self.define(name, Val::Poison);
                            return;
                        }
                    }
                }
                Ok(Val::Array(a)) if n.is_some() => {
                    if a.len() != count {
                        self.err(Diagnostic::new(
                            format!(
                                "'{}' has {count} elements, but {} initial values are given",
                                name.name,
                                a.len()
                            ),
                            ie.span,
                            format!("expected {count} values"),
                        ));
                        self.define(name, Val::Poison);
                        return;
                    }
                    match self.const_array(ie, "a feature's initial values") {
                        Ok(v) => v,
                        Err(()) => {
                            self.define(name, Val::Poison);
                            return;
                        }
                    }
                }
                Ok(other) => {
                    let want = if n.is_some() {
                        "a scalar or an array"
                    } else {
                        "a scalar"
                    };
                    self.err(Diagnostic::new(
                        format!(
                            "a feature's initial value must be {want}, found {}",
                            other.describe()
                        ),
                        ie.span,
                        format!("this is {}", other.describe()),
                    ));
                    self.define(name, Val::Poison);
                    return;
                }
                Err(()) => {
                    self.define(name, Val::Poison);
                    return;
                }
            },
        };
        if let Some(x) = inits.iter().find(|x| !x.is_finite()) {
            let sp = init.map_or(name.span, |e| e.span);
            self.err(Diagnostic::new(
                format!("a feature's initial value must be finite, found {x}"),
                sp,
                "not finite",
            ));
            self.define(name, Val::Poison);
            return;
        }
        let w = match weight {
            None => None,
            Some(we) => match self.const_positive(we, "a feature's regularization weight") {
                Ok(w) => Some(w),
                Err(()) => {
                    self.define(name, Val::Poison);
                    return;
                }
            },
        };
        let mut tvs = Vec::new();
        for (i, x) in inits.iter().enumerate() {
            let vname = match n {
                Some(_) => format!("{}[{i}]", name.name),
                None => name.name.clone(),
            };
            let mut info = VarInfo::new(vname.clone(), VarKind::Feature, *x);
            info.weight = w;
            let (v, s) = self.graph.add_variable(info);
            self.features.push((vname, v));
            tvs.push(Tv {
                e: s.into(),
                konst: false,
                var: Some(v),
            });
        }
        let val = match n {
            Some(_) => Val::Array(tvs),
            None => Val::Expr(tvs[0]),
        };
        self.define(name, val);
    }

    /// A band value: a constant scalar for every row, or an array with one entry per row.
    fn band(&mut self, e: &Expr, rows: usize, what: &str) -> R<Vec<Option<f64>>> {
        let value = self.eval(e)?;
        let moving = match &value {
            Val::Expr(tv) => !tv.konst,
            Val::Array(a) => a.iter().any(|tv| !tv.konst),
            _ => false,
        };
        if moving {
            // Bands are fixed at compile time; a moving bound is a band on a difference.
            self.err(
                Diagnostic::new(
                    format!("{what} must be a constant"),
                    e.span,
                    "this depends on variables, inputs or time",
                )
                .with_help(format!(
                    "for a bound that moves, constrain the difference: `error e - (bound) {what} 0`"
                )),
            );
            return Err(());
        }
        let vals: Vec<f64> = match value {
            Val::Expr(tv) if tv.e.ty() == Type::Scalar => {
                let v = self.const_value(tv, e.span, what)?;
                vec![v.as_scalar().unwrap_or(f64::NAN); rows]
            }
            Val::Array(a) => {
                if a.len() != rows {
                    self.err(
                        Diagnostic::new(
                            format!(
                                "{what} has {} entries, but the constraint has {rows} rows",
                                a.len()
                            ),
                            e.span,
                            format!("expected one scalar or {rows} entries"),
                        )
                        .with_note(
                            "rows: scalar 1, vector and rotation 3, frame, twist and wrench 6",
                        ),
                    );
                    return Err(());
                }
                let mut out = Vec::new();
                for tv in a {
                    let v = self.const_value(tv, e.span, what)?;
                    out.push(v.as_scalar().unwrap_or(f64::NAN));
                }
                out
            }
            other => {
                self.err(Diagnostic::new(
                    format!(
                        "{what} must be a scalar or an array of scalars, found {}",
                        other.describe()
                    ),
                    e.span,
                    format!("this is {}", other.describe()),
                ));
                return Err(());
            }
        };
        if vals.iter().any(|x| x.is_nan()) {
            self.err(Diagnostic::new(
                format!("{what} is not a number"),
                e.span,
                "NaN",
            ));
            return Err(());
        }
        Ok(vals
            .into_iter()
            .map(|x| x.is_finite().then_some(x))
            .collect())
    }

    fn constraint_decl(
        &mut self,
        name: &Ident,
        kind: &ConstraintKindAst,
        kind_span: Span,
        clauses: &[Spanned<Clause>],
    ) -> R<()> {
        // Collect the clauses, each at most once.
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        let (mut eq, mut lo, mut hi, mut gain, mut weight, mut prio) =
            (None, None, None, None, None, None);
        let mut ok = true;
        for c in clauses {
            let key = match &c.node {
                Clause::Equal(_) => "target (=)",
                Clause::Lower(_) => "target_lower",
                Clause::Upper(_) => "target_upper",
                Clause::Gain(_) => "gain",
                Clause::Weight(_) => "weight",
                Clause::Hard | Clause::Soft => "priority (hard/soft)",
            };
            if let Some(prev) = seen.get(key) {
                let line = self.line_of(*prev);
                self.err(
                    Diagnostic::new(
                        format!("constraint '{}' gives its {key} twice", name.name),
                        c.span,
                        "given again here",
                    )
                    .with_note(format!("first given on line {line}")),
                );
                ok = false;
                continue;
            }
            seen.insert(key, c.span);
            match &c.node {
                Clause::Equal(e) => eq = Some(e),
                Clause::Lower(e) => lo = Some(e),
                Clause::Upper(e) => hi = Some(e),
                Clause::Gain(e) => gain = Some((e, c.span)),
                Clause::Weight(e) => weight = Some((e, c.span)),
                Clause::Hard => prio = Some((Priority::Hard, c.span)),
                Clause::Soft => prio = Some((Priority::Soft, c.span)),
            }
        }
        let priority = prio.map_or(Priority::Soft, |p| p.0);

        // The constrained expression(s).
        let (ckind_name, main, model) = match kind {
            ConstraintKindAst::Error(e) => ("error", e, None),
            ConstraintKindAst::Velocity(e) => ("velocity", e, None),
            ConstraintKindAst::Measurement { model, measured } => {
                ("measurement", measured, Some(model))
            }
        };
        // An array of scalars constrains each element: one scalar constraint per element,
        // named `name[i]`, sharing gain, weight and priority (eTaSL users write a loop).
        let mains = self.eval_elements(main);
        let models = model.map(|m| self.eval_elements(m));
        let (mains, is_array) = mains?;
        let n = mains.len();
        let ty = mains[0].e.ty();
        let models = match models {
            Some(m) => {
                let (m, m_array) = m?;
                let mty = m[0].e.ty();
                if mty != ty || m_array != is_array || m.len() != n {
                    let describe = |ty: Type, array: bool, len: usize| {
                        if array {
                            format!("an array of {len} scalars")
                        } else {
                            article(ty)
                        }
                    };
                    self.err(
                        Diagnostic::new(
                            format!(
                                "the model is {} but the measurement is {}",
                                describe(mty, m_array, m.len()),
                                describe(ty, is_array, n)
                            ),
                            kind_span,
                            "model and measurement differ in type",
                        )
                        .with_help("`model m measured h`: m and h must have the same type"),
                    );
                    return Err(());
                }
                Some(m)
            }
            None => None,
        };
        // Rows of each element, and of the whole constraint.
        let rows = ty.tangent_len();
        let all_rows = rows * n;

        // Gain.
        let needs_gain = !matches!(kind, ConstraintKindAst::Velocity(_));
        let gain_value = match (gain, needs_gain) {
            (Some((g, _)), true) => match self.const_finite(g, "a gain") {
                Ok(k) if k > 0.0 => Some(k),
                Ok(k) => {
                    self.err(
                        Diagnostic::new(
                            format!("the gain K must be positive, found {k}"),
                            g.span,
                            "not positive",
                        )
                        .with_note(
                            "K is the inverse of the time constant of the error's decay (1/s)",
                        ),
                    );
                    ok = false;
                    None
                }
                Err(()) => {
                    ok = false;
                    None
                }
            },
            (None, true) => {
                self.err(
                    Diagnostic::new(
                        format!("{ckind_name} constraint '{}' needs a gain", name.name),
                        kind_span,
                        "add `gain K`",
                    )
                    .with_help(
                        "e.g. `gain 4` makes the error decay with a time constant of 0.25 s",
                    ),
                );
                ok = false;
                None
            }
            (Some((_, sp)), false) => {
                self.err(
                    Diagnostic::new(
                        format!("velocity constraint '{}' has no gain", name.name),
                        sp,
                        "remove this",
                    )
                    .with_note(
                        "a velocity constraint imposes the target velocity directly (eq. 12)",
                    ),
                );
                ok = false;
                None
            }
            (None, false) => None,
        };

        // Weight.
        let weight_expr = match weight {
            Some((w, sp)) => {
                if priority == Priority::Hard {
                    self.err(
                        Diagnostic::new(
                            format!("hard constraint '{}' has a weight", name.name),
                            sp,
                            "a hard constraint is never traded off",
                        )
                        .with_help("remove the weight, or make the constraint `soft`"),
                    );
                    ok = false;
                }
                match self.eval_tv(w) {
                    Ok(tv) if tv.e.ty() == Type::Scalar => {
                        if tv.konst {
                            if let Ok(v) = self.const_value(tv, w.span, "the weight") {
                                let x = v.as_scalar().unwrap_or(f64::NAN);
                                if !(x >= 0.0 && x.is_finite()) {
                                    self.err(Diagnostic::new(
                                        format!(
                                            "a weight must be finite and not negative, found {x}"
                                        ),
                                        w.span,
                                        "bad weight",
                                    ));
                                    ok = false;
                                }
                            }
                        }
                        tv.e.as_scalar()
                    }
                    Ok(tv) => {
                        self.err(Diagnostic::new(
                            format!("a weight must be a scalar, found {}", article(tv.e.ty())),
                            w.span,
                            format!("this is {}", article(tv.e.ty())),
                        ));
                        ok = false;
                        None
                    }
                    Err(()) => {
                        ok = false;
                        None
                    }
                }
            }
            None => None,
        };
        let weight_expr = match weight_expr {
            Some(w) => w,
            None => self.graph.constant(1.0),
        };

        // Target.
        let targets: Vec<Target> = match (eq, lo.is_some() || hi.is_some()) {
            (Some(t), true) => {
                self.err(
                    Diagnostic::new(
                        format!(
                            "constraint '{}' has both an equality target and a band",
                            name.name
                        ),
                        t.span,
                        "equality target",
                    )
                    .with_help("use either `= target` or `target_lower`/`target_upper`"),
                );
                return Err(());
            }
            (Some(t), false) if is_array => self.array_targets(t, n)?,
            (Some(t), false) => {
                let want = match (kind, ty) {
                    (ConstraintKindAst::Velocity(_), Type::Rotation) => Type::Vector,
                    (ConstraintKindAst::Velocity(_), Type::Frame) => Type::Twist,
                    _ => ty,
                };
                let tv = self.eval_tv(t)?;
                if tv.e.ty() != want {
                    let what = if matches!(kind, ConstraintKindAst::Velocity(_)) {
                        format!("the velocity of {} is {}", article(ty), article(want))
                    } else {
                        format!("the constrained expression is {}", article(ty))
                    };
                    self.err(
                        Diagnostic::new(
                            format!(
                                "expected {} target, found {}",
                                article(want),
                                article(tv.e.ty())
                            ),
                            t.span,
                            format!("this is {}", article(tv.e.ty())),
                        )
                        .with_note(what),
                    );
                    return Err(());
                }
                vec![Target::Equal(tv.e)]
            }
            (None, true) => {
                if ty == Type::Rotation || ty == Type::Frame {
                    // Bands on the rotation-vector rows are allowed; nothing extra to check.
                }
                let lower = match lo {
                    Some(e) => self.band(e, all_rows, "target_lower")?,
                    None => vec![None; all_rows],
                };
                let upper = match hi {
                    Some(e) => self.band(e, all_rows, "target_upper")?,
                    None => vec![None; all_rows],
                };
                for (i, (l, u)) in lower.iter().zip(&upper).enumerate() {
                    if let (Some(l), Some(u)) = (l, u) {
                        if l > u {
                            let sp = lo
                                .map_or(kind_span, |e| e.span)
                                .join(hi.map_or(kind_span, |e| e.span));
                            let row = if all_rows > 1 {
                                format!(" in row {i}")
                            } else {
                                String::new()
                            };
                            self.err(Diagnostic::new(
                                format!(
                                    "empty band{row}: target_lower {l} is above target_upper {u}"
                                ),
                                sp,
                                "no value satisfies this band",
                            ));
                            return Err(());
                        }
                    }
                }
                // Each element takes its own slice of the rows.
                (0..n)
                    .map(|k| Target::Band {
                        lower: lower[k * rows..(k + 1) * rows].to_vec(),
                        upper: upper[k * rows..(k + 1) * rows].to_vec(),
                    })
                    .collect()
            }
            (None, false) => vec![Target::Zero; n],
        };
        if !ok {
            return Err(());
        }
        let gain = if needs_gain {
            Some(gain_value.ok_or(())?)
        } else {
            None
        };
        for (k, (main_tv, target)) in mains.iter().zip(targets).enumerate() {
            let ckind = match (kind, gain) {
                (ConstraintKindAst::Velocity(_), _) => ConstraintKind::Velocity { expr: main_tv.e },
                (ConstraintKindAst::Error(_), Some(gain)) => ConstraintKind::Error {
                    expr: main_tv.e,
                    gain,
                },
                (ConstraintKindAst::Measurement { .. }, Some(gain)) => {
                    ConstraintKind::Measurement {
                        model: models.as_ref().ok_or(())?[k].e,
                        measurement: main_tv.e,
                        gain,
                    }
                }
                _ => return Err(()),
            };
            let cname = if is_array {
                format!("{}[{k}]", name.name)
            } else {
                name.name.clone()
            };
            match Constraint::new(cname, ckind, target, priority, weight_expr) {
                Ok(c) => self.constraints.push(c),
                Err(e) => {
                    self.err(Diagnostic::new(
                        e.to_string(),
                        kind_span,
                        "invalid constraint",
                    ));
                    return Err(());
                }
            }
        }
        Ok(())
    }

    /// The elements a constraint applies to: one value, or each scalar of an array (`true`).
    fn eval_elements(&mut self, e: &Expr) -> R<(Vec<Tv>, bool)> {
        match self.eval(e)? {
            Val::Array(a) => Ok((a, true)),
            Val::Expr(tv) => Ok((vec![tv], false)),
            other => self.not_a_value(&other, e.span),
        }
    }

    /// Equality targets of an array constraint of `n` scalars: an array of `n` scalars, or one
    /// scalar for every element.
    fn array_targets(&mut self, t: &Expr, n: usize) -> R<Vec<Target>> {
        match self.eval(t)? {
            Val::Array(b) if b.len() == n => {
                Ok(b.into_iter().map(|tv| Target::Equal(tv.e)).collect())
            }
            Val::Expr(tv) if tv.e.ty() == Type::Scalar => Ok(vec![Target::Equal(tv.e); n]),
            Val::Poison => Err(()),
            other => {
                self.err(
                    Diagnostic::new(
                        format!(
                            "expected an array of {n} scalars or one scalar as the target, found {}",
                            other.describe()
                        ),
                        t.span,
                        format!("this is {}", other.describe()),
                    )
                    .with_note(format!("the constrained expression is an array of {n} scalars")),
                );
                Err(())
            }
        }
    }

    fn bound_decl(&mut self, target: &Expr, lower: &Expr, upper: &Expr) -> R<()> {
        let vars: Vec<VarId> = match self.eval(target)? {
            Val::Expr(Tv { var: Some(v), .. }) => vec![v],
            Val::Array(a) if a.iter().all(|t| t.var.is_some()) => {
                a.iter().filter_map(|t| t.var).collect()
            }
            other => {
                self.err(
                    Diagnostic::new(
                        format!("a velocity bound needs a variable, found {}", other.describe()),
                        target.span,
                        "not a variable",
                    )
                    .with_help("bound a feature (`xi`, `chi`, `chi[1]`) or a joint (`arm.joint(\"name\")`)"),
                );
                return Err(());
            }
        };
        let lo = self.const_scalar(lower, "a velocity bound");
        let hi = self.const_scalar(upper, "a velocity bound");
        let (lo, hi) = (lo?, hi?);
        if lo > hi {
            self.err(Diagnostic::new(
                format!("empty velocity bound: lower {lo} is above upper {hi}"),
                lower.span.join(upper.span),
                "no velocity satisfies this bound",
            ));
            return Err(());
        }
        for v in vars {
            if let Some(prev) = self.bound_vars.get(&v) {
                let line = self.line_of(*prev);
                let vn = self.graph.variables()[v.index()].name.clone();
                self.err(
                    Diagnostic::new(
                        format!("variable '{vn}' is bounded twice"),
                        target.span,
                        "again here",
                    )
                    .with_note(format!("first bounded on line {line}")),
                );
                return Err(());
            }
            self.bound_vars.insert(v, target.span);
            self.bounds.push(VelocityBound {
                var: v,
                lower: lo.is_finite().then_some(lo),
                upper: hi.is_finite().then_some(hi),
            });
        }
        Ok(())
    }

    fn limits_decl(&mut self, span: Span, clauses: &[Spanned<LimitClause>]) {
        if let Some(prev) = self.limits_span {
            let line = self.line_of(prev);
            self.err(
                Diagnostic::new("`limits` is given twice", span, "again here")
                    .with_note(format!("first given on line {line}")),
            );
            return;
        }
        self.limits_span = Some(span);
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        for c in clauses {
            let key = match &c.node {
                LimitClause::Position(_) => "position",
                LimitClause::Velocity(_) => "velocity",
                LimitClause::Margin(_) => "margin",
                LimitClause::Gain(_) => "gain",
            };
            if let Some(prev) = seen.get(key) {
                let line = self.line_of(*prev);
                self.err(
                    Diagnostic::new(
                        format!("`limits` gives `{key}` twice"),
                        c.span,
                        "again here",
                    )
                    .with_note(format!("first given on line {line}")),
                );
                continue;
            }
            seen.insert(key, c.span);
            match &c.node {
                LimitClause::Position(b) => self.limits.position = *b,
                LimitClause::Velocity(b) => self.limits.velocity = *b,
                LimitClause::Margin(e) => {
                    if let Ok(m) = self.const_finite(e, "the limit margin") {
                        if m < 0.0 {
                            self.err(Diagnostic::new(
                                format!("the limit margin must not be negative, found {m}"),
                                e.span,
                                "negative",
                            ));
                        } else {
                            self.limits.margin = m;
                        }
                    }
                }
                LimitClause::Gain(e) => {
                    if let Ok(k) = self.const_positive(e, "the limit gain") {
                        self.limits.gain = k;
                    }
                }
            }
        }
    }

    fn monitor_decl(
        &mut self,
        name: &Ident,
        expr: &Expr,
        cond: &MonitorCond,
        action: &MonitorActionAst,
    ) -> R<()> {
        let tv = self.expect(expr, Type::Scalar);
        let (lower, upper) = match cond {
            MonitorCond::Below(c) => (Some(self.const_scalar(c, "a monitor threshold")), None),
            MonitorCond::Above(c) => (None, Some(self.const_scalar(c, "a monitor threshold"))),
            MonitorCond::Outside(a, b) => (
                Some(self.const_scalar(a, "a monitor bound")),
                Some(self.const_scalar(b, "a monitor bound")),
            ),
        };
        let tv = tv?;
        let lower = lower.transpose()?;
        let upper = upper.transpose()?;
        if let (Some(l), Some(u)) = (lower, upper) {
            if l > u {
                let sp = match cond {
                    MonitorCond::Outside(a, b) => a.span.join(b.span),
                    _ => expr.span,
                };
                self.err(Diagnostic::new(
                    format!("empty monitor band: lower {l} is above upper {u}"),
                    sp,
                    "every value is outside this band",
                ));
                return Err(());
            }
        }
        let action = match action {
            MonitorActionAst::Exit => MonitorAction::Exit,
            MonitorActionAst::Event(n) => {
                MonitorAction::Event(n.as_ref().map_or(name.name.clone(), |i| i.name.clone()))
            }
        };
        self.monitors.push(Monitor {
            name: name.name.clone(),
            expr: tv.e.as_scalar().ok_or(())?,
            lower: lower.filter(|x| x.is_finite()),
            upper: upper.filter(|x| x.is_finite()),
            action,
        });
        Ok(())
    }

    // ------------------------------------------------------------------ expressions

    /// An expression that must be a single value (not an array, string or robot).
    fn eval_tv(&mut self, e: &Expr) -> R<Tv> {
        match self.eval(e)? {
            Val::Expr(tv) => Ok(tv),
            other => self.not_a_value(&other, e.span),
        }
    }

    /// The error for `found` where a single value is needed (nothing more for a poisoned name,
    /// whose definition already failed).
    fn not_a_value<T>(&mut self, found: &Val, span: Span) -> R<T> {
        if matches!(found, Val::Poison) {
            return Err(());
        }
        let mut d = Diagnostic::new(
            format!("expected a value, found {}", found.describe()),
            span,
            format!("this is {}", found.describe()),
        );
        if matches!(found, Val::Array(_)) {
            d = d.with_help("pick an element with an index, e.g. chi[0]");
        }
        if let Val::Function(i) = found {
            let f = &self.functions[*i];
            let params: Vec<&str> = f.params.iter().map(|p| p.name.as_str()).collect();
            d = d.with_help(format!("call it: {}({})", f.name.name, params.join(", ")));
        }
        self.err(d);
        Err(())
    }

    /// An expression of type `ty`.
    fn expect(&mut self, e: &Expr, ty: Type) -> R<Tv> {
        let tv = self.eval_tv(e)?;
        if tv.e.ty() != ty {
            let mut d = Diagnostic::new(
                format!("expected {}, found {}", article(ty), article(tv.e.ty())),
                e.span,
                format!("this is {}", article(tv.e.ty())),
            );
            if let Some(h) = conversion_hint(tv.e.ty(), ty) {
                d = d.with_help(h);
            }
            self.err(d);
            return Err(());
        }
        Ok(tv)
    }

    fn scalar(&mut self, e: &Expr) -> R<(Scalar, bool)> {
        let tv = self.expect(e, Type::Scalar)?;
        Ok((tv.e.as_scalar().ok_or(())?, tv.konst))
    }

    fn eval(&mut self, e: &Expr) -> R<Val> {
        match &e.kind {
            ExprKind::Number(x) => {
                let c = self.graph.constant(*x);
                Ok(konst(c.into()))
            }
            ExprKind::Str(_) => Ok(Val::Str),
            ExprKind::Name(id) => self.name(id),
            ExprKind::Array(items) => {
                let mut out = Vec::new();
                let mut failed = false;
                for it in items {
                    match self.expect(it, Type::Scalar) {
                        Ok(tv) => out.push(tv),
                        Err(()) => failed = true,
                    }
                }
                if failed {
                    return Err(());
                }
                if out.is_empty() {
                    self.err(Diagnostic::new(
                        "an array must not be empty",
                        e.span,
                        "empty array",
                    ));
                    return Err(());
                }
                Ok(Val::Array(out))
            }
            ExprKind::Index { base, index } => {
                let b = self.eval(base)?;
                let Val::Array(items) = b else {
                    if !matches!(b, Val::Poison) {
                        self.err(Diagnostic::new(
                            format!("only arrays can be indexed, found {}", b.describe()),
                            base.span,
                            format!("this is {}", b.describe()),
                        ));
                    }
                    return Err(());
                };
                let i = self.const_finite(index, "an array index")?;
                if i.fract() != 0.0 {
                    self.err(Diagnostic::new(
                        format!("an array index must be a whole number, found {i}"),
                        index.span,
                        "not a whole number",
                    ));
                    return Err(());
                }
                if i < 0.0 || i >= items.len() as f64 {
                    self.err(
                        Diagnostic::new(
                            format!(
                                "index {i} is out of range for an array of {} scalars",
                                items.len()
                            ),
                            index.span,
                            format!("valid indices are 0 to {}", items.len() - 1),
                        )
                        .with_note("arrays are indexed from 0"),
                    );
                    return Err(());
                }
                Ok(Val::Expr(items[i as usize]))
            }
            ExprKind::Neg(a) => {
                let tv = self.eval_tv(a)?;
                let k = tv.konst;
                let g = &mut self.graph;
                let r: AnyExpr = match tv.e {
                    AnyExpr::Scalar(s) => g.neg(s).into(),
                    AnyExpr::Vector(v) => g.vneg(v).into(),
                    AnyExpr::Twist(t) => {
                        let (l, w) = (g.twist_linear(t), g.twist_angular(t));
                        let (l, w) = (g.vneg(l), g.vneg(w));
                        g.twist(l, w).into()
                    }
                    AnyExpr::Wrench(t) => {
                        let (l, w) = (g.wrench_force(t), g.wrench_torque(t));
                        let (l, w) = (g.vneg(l), g.vneg(w));
                        g.wrench(l, w).into()
                    }
                    other => {
                        self.err(
                            Diagnostic::new(
                                format!("cannot negate {}", article(other.ty())),
                                e.span,
                                format!("this is {}", article(other.ty())),
                            )
                            .with_help("use inverse(...) for the inverse rotation or frame"),
                        );
                        return Err(());
                    }
                };
                Ok(with_konst(r, k))
            }
            ExprKind::Binary {
                op,
                op_span,
                lhs,
                rhs,
            } => self.binary(*op, *op_span, lhs, rhs),
            ExprKind::Field { base, field } => self.field(base, field),
            ExprKind::Method { recv, method, args } => self.method(recv, method, args),
            ExprKind::Call { func, args } => self.call(e.span, func, args),
        }
    }

    fn name(&mut self, id: &Ident) -> R<Val> {
        match id.name.as_str() {
            "time" => {
                let t = self.graph.time();
                return Ok(Val::Expr(Tv {
                    e: t.into(),
                    konst: false,
                    var: None,
                }));
            }
            "pi" => return Ok(konst(self.graph.constant(std::f64::consts::PI).into())),
            "inf" => return Ok(konst(self.graph.constant(f64::INFINITY).into())),
            _ => {}
        }
        if let Some(b) = self.env.get(&id.name) {
            return match &b.val {
                Val::Poison => Err(()),
                v => Ok(v.clone()),
            };
        }
        let mut d = Diagnostic::new(
            format!("unknown name '{}'", id.name),
            id.span,
            "not defined",
        );
        if FUNCTIONS.iter().any(|f| f.0 == id.name) {
            d = d.with_help(format!(
                "'{}' is a function; call it with arguments",
                id.name
            ));
        } else {
            let names: Vec<&str> = self
                .env
                .keys()
                .map(|s| s.as_str())
                .chain(BUILTIN_NAMES.iter().copied())
                .collect();
            d = d.with_help_opt(did_you_mean(&id.name, names));
        }
        self.err(d);
        Err(())
    }

    fn binary(&mut self, op: BinOp, op_span: Span, lhs: &Expr, rhs: &Expr) -> R<Val> {
        let a = self.eval_tv(lhs);
        let b = self.eval_tv(rhs);
        let (a, b) = (a?, b?);
        let k = a.konst && b.konst;
        let g = &mut self.graph;
        use AnyExpr as A;
        let r: Option<AnyExpr> = match (op, a.e, b.e) {
            (BinOp::Add, A::Scalar(x), A::Scalar(y)) => Some(g.add(x, y).into()),
            (BinOp::Sub, A::Scalar(x), A::Scalar(y)) => Some(g.sub(x, y).into()),
            (BinOp::Mul, A::Scalar(x), A::Scalar(y)) => Some(g.mul(x, y).into()),
            (BinOp::Div, A::Scalar(x), A::Scalar(y)) => Some(g.div(x, y).into()),
            (BinOp::Pow, A::Scalar(x), A::Scalar(y)) => Some(g.pow(x, y).into()),
            (BinOp::Add, A::Vector(x), A::Vector(y)) => Some(g.vadd(x, y).into()),
            (BinOp::Sub, A::Vector(x), A::Vector(y)) => Some(g.vsub(x, y).into()),
            (BinOp::Mul, A::Scalar(s), A::Vector(v)) | (BinOp::Mul, A::Vector(v), A::Scalar(s)) => {
                Some(g.vscale(s, v).into())
            }
            (BinOp::Div, A::Vector(v), A::Scalar(s)) => {
                let one = g.constant(1.0);
                let inv = g.div(one, s);
                Some(g.vscale(inv, v).into())
            }
            (BinOp::Mul, A::Rotation(x), A::Rotation(y)) => Some(g.rot_compose(x, y).into()),
            (BinOp::Mul, A::Rotation(x), A::Vector(y)) => Some(g.rot_apply(x, y).into()),
            (BinOp::Mul, A::Rotation(x), A::Twist(y)) => Some(g.twist_rotate(x, y).into()),
            (BinOp::Mul, A::Rotation(x), A::Wrench(y)) => Some(g.wrench_rotate(x, y).into()),
            (BinOp::Mul, A::Frame(x), A::Frame(y)) => Some(g.frame_compose(x, y).into()),
            (BinOp::Mul, A::Frame(x), A::Vector(y)) => Some(g.frame_apply(x, y).into()),
            (BinOp::Add | BinOp::Sub, A::Twist(x), A::Twist(y)) => {
                let (l1, w1, l2, w2) = (
                    g.twist_linear(x),
                    g.twist_angular(x),
                    g.twist_linear(y),
                    g.twist_angular(y),
                );
                let (l, w) = if op == BinOp::Add {
                    (g.vadd(l1, l2), g.vadd(w1, w2))
                } else {
                    (g.vsub(l1, l2), g.vsub(w1, w2))
                };
                Some(g.twist(l, w).into())
            }
            (BinOp::Add | BinOp::Sub, A::Wrench(x), A::Wrench(y)) => {
                let (l1, w1, l2, w2) = (
                    g.wrench_force(x),
                    g.wrench_torque(x),
                    g.wrench_force(y),
                    g.wrench_torque(y),
                );
                let (l, w) = if op == BinOp::Add {
                    (g.vadd(l1, l2), g.vadd(w1, w2))
                } else {
                    (g.vsub(l1, l2), g.vsub(w1, w2))
                };
                Some(g.wrench(l, w).into())
            }
            (BinOp::Mul, A::Scalar(s), A::Twist(t)) | (BinOp::Mul, A::Twist(t), A::Scalar(s)) => {
                let (l, w) = (g.twist_linear(t), g.twist_angular(t));
                let (l, w) = (g.vscale(s, l), g.vscale(s, w));
                Some(g.twist(l, w).into())
            }
            (BinOp::Mul, A::Scalar(s), A::Wrench(t)) | (BinOp::Mul, A::Wrench(t), A::Scalar(s)) => {
                let (l, w) = (g.wrench_force(t), g.wrench_torque(t));
                let (l, w) = (g.vscale(s, l), g.vscale(s, w));
                Some(g.wrench(l, w).into())
            }
            _ => None,
        };
        match r {
            Some(r) => Ok(with_konst(r, k)),
            None => {
                let (ta, tb) = (a.e.ty(), b.e.ty());
                let verb = match op {
                    BinOp::Add => format!("add {} and {}", article(ta), article(tb)),
                    BinOp::Sub => format!("subtract {} from {}", article(tb), article(ta)),
                    BinOp::Mul => format!("multiply {} by {}", article(ta), article(tb)),
                    BinOp::Div => format!("divide {} by {}", article(ta), article(tb)),
                    BinOp::Pow => format!("raise {} to the power of {}", article(ta), article(tb)),
                };
                let mut d = Diagnostic::new(
                    format!("cannot {verb}"),
                    op_span,
                    format!("`{}` on {} and {}", op.symbol(), ta, tb),
                );
                d = d.with_help_opt(binary_hint(op, ta, tb));
                self.err(d);
                Err(())
            }
        }
    }

    fn field(&mut self, base: &Expr, field: &Ident) -> R<Val> {
        // `arm.joints` (or `arm.frame`) without the call: say how to write it.
        if let ExprKind::Name(id) = &base.kind {
            if let Some(Binding {
                val: Val::Robot, ..
            }) = self.env.get(&id.name)
            {
                let f = field.name.as_str();
                let how = match f {
                    "joints" => format!("{}.joints()", id.name),
                    "frame" => format!("{}.frame(\"link\")", id.name),
                    "joint" => format!("{}.joint(\"joint\")", id.name),
                    _ => format!(
                        "{0}.frame(\"link\"), {0}.joint(\"joint\") or {0}.joints()",
                        id.name
                    ),
                };
                self.err(
                    Diagnostic::new(
                        format!("a robot has no field '{f}'"),
                        field.span,
                        "not a field",
                    )
                    .with_help(format!("write {how}")),
                );
                return Err(());
            }
        }
        let tv = self.eval_tv(base)?;
        let k = tv.konst;
        let g = &mut self.graph;
        let f = field.name.as_str();
        let r: Option<AnyExpr> = match (tv.e, f) {
            (AnyExpr::Vector(v), "x") => Some(g.coord_x(v).into()),
            (AnyExpr::Vector(v), "y") => Some(g.coord_y(v).into()),
            (AnyExpr::Vector(v), "z") => Some(g.coord_z(v).into()),
            (AnyExpr::Frame(fr), "origin") => Some(g.frame_origin(fr).into()),
            (AnyExpr::Frame(fr), "rotation") => Some(g.frame_rotation(fr).into()),
            (AnyExpr::Twist(t), "linear") => Some(g.twist_linear(t).into()),
            (AnyExpr::Twist(t), "angular") => Some(g.twist_angular(t).into()),
            (AnyExpr::Wrench(w), "force") => Some(g.wrench_force(w).into()),
            (AnyExpr::Wrench(w), "torque") => Some(g.wrench_torque(w).into()),
            _ => None,
        };
        if let Some(r) = r {
            return Ok(with_konst(r, k));
        }
        let ty = tv.e.ty();
        let valid: &[&str] = match ty {
            Type::Vector => &["x", "y", "z"],
            Type::Frame => &["origin", "rotation"],
            Type::Twist => &["linear", "angular"],
            Type::Wrench => &["force", "torque"],
            _ => &[],
        };
        let mut d = Diagnostic::new(
            format!("{} has no field '{f}'", article(ty)),
            field.span,
            "unknown field",
        );
        if valid.is_empty() {
            d = d.with_note(format!("{} has no fields", article(ty)));
            if ty == Type::Rotation && ["x", "y", "z"].contains(&f) {
                d = d.with_help(format!("for a column of the rotation write R * vector(...); for the rotation vector write rotvec(R).{f}"));
            }
        } else {
            d = d
                .with_note(format!(
                    "the fields of {} are {}",
                    article(ty),
                    valid.join(", ")
                ))
                .with_help_opt(did_you_mean(f, valid.iter().copied()));
        }
        self.err(d);
        Err(())
    }

    fn method(&mut self, recv: &Expr, method: &Ident, args: &[Expr]) -> R<Val> {
        let rv = self.eval(recv)?;
        if let Val::Model(index) = rv {
            return self.model_method(index, method, args);
        }
        if !matches!(rv, Val::Robot) {
            self.err(
                Diagnostic::new(
                    format!("{} has no method '{}'", rv.describe(), method.name),
                    method.span,
                    "no such method",
                )
                .with_note("methods belong to robots: arm.frame(\"link\"), arm.joint(\"joint\")"),
            );
            return Err(());
        }
        let m = method.name.as_str();
        if m == "joints" {
            if !args.is_empty() {
                self.err(Diagnostic::new(
                    format!("joints() takes no arguments, found {}", args.len()),
                    method.span,
                    "wrong number of arguments",
                ));
                return Err(());
            }
            // Every joint variable, in the robot's column order (mimic and fixed joints have
            // none).
            let robot = self.robot.as_ref().ok_or(())?;
            let items: Vec<Tv> = robot
                .binding
                .joint_scalars()
                .into_iter()
                .map(|(v, sc)| Tv {
                    e: sc.into(),
                    konst: false,
                    var: Some(v),
                })
                .collect();
            return Ok(Val::Array(items));
        }
        if m != "frame" && m != "joint" {
            self.err(
                Diagnostic::new(
                    format!("a robot has no method '{m}'"),
                    method.span,
                    "unknown method",
                )
                .with_note("a robot has the methods frame(\"link\"), joint(\"joint\") and joints()")
                .with_help_opt(did_you_mean(m, ["frame", "joint", "joints"])),
            );
            return Err(());
        }
        if args.len() != 1 {
            self.err(Diagnostic::new(
                format!(
                    "{m}(...) takes 1 argument (a {} name), found {}",
                    if m == "frame" { "link" } else { "joint" },
                    args.len()
                ),
                method.span,
                "wrong number of arguments",
            ));
            return Err(());
        }
        let ExprKind::Str(s) = &args[0].kind else {
            self.err(
                Diagnostic::new(
                    format!(
                        "expected a quoted {} name",
                        if m == "frame" { "link" } else { "joint" }
                    ),
                    args[0].span,
                    "not a string",
                )
                .with_help(format!("write {m}(\"name\")")),
            );
            return Err(());
        };
        let robot = self.robot.as_ref().ok_or(())?;
        if m == "frame" {
            if let Some(f) = robot.binding.link_frame(s) {
                return Ok(Val::Expr(Tv {
                    e: f.into(),
                    konst: false,
                    var: None,
                }));
            }
            let links = robot.binding.link_names();
            let help = did_you_mean(s, links.iter().map(|l| l.as_str()));
            let d = Diagnostic::new(
                format!("unknown link '{s}' in {}", robot.path),
                args[0].span,
                "no such link",
            )
            .with_help_opt(help);
            self.err(d);
            Err(())
        } else {
            if let Some((v, sc)) = robot.binding.joint_var(s) {
                return Ok(Val::Expr(Tv {
                    e: sc.into(),
                    konst: false,
                    var: Some(v),
                }));
            }
            let names: Vec<String> = robot.binding.joints().into_iter().map(|j| j.0).collect();
            let mut d = Diagnostic::new(
                format!("unknown joint '{s}' in {}", robot.path),
                args[0].span,
                "no such joint",
            )
            .with_help_opt(did_you_mean(s, names.iter().map(|n| n.as_str())));
            if robot.binding.has_passive_joint(s) {
                d = d.with_note(format!(
                    "'{s}' is a fixed or mimic joint, which has no variable"
                ));
            }
            self.err(d);
            Err(())
        }
    }

    fn call(&mut self, span: Span, func: &Ident, args: &[Expr]) -> R<Val> {
        let name = func.name.as_str();
        if let Some(Binding {
            val: Val::Function(index),
            ..
        }) = self.env.get(name)
        {
            return self.call_user(*index, span, args);
        }
        let Some(&(_, arity, sig)) = FUNCTIONS.iter().find(|f| f.0 == name) else {
            let mut d = Diagnostic::new(
                format!("unknown function '{name}'"),
                func.span,
                "not a function",
            );
            if self.env.contains_key(name) {
                d = d.with_note(format!("'{name}' is a value, not a function"));
            } else {
                d = d.with_help_opt(did_you_mean(name, FUNCTIONS.iter().map(|f| f.0)));
            }
            self.err(d);
            return Err(());
        };
        if args.len() != arity {
            let s = if arity == 1 { "" } else { "s" };
            self.err(Diagnostic::new(
                format!("{name} takes {arity} argument{s}, found {}", args.len()),
                span,
                format!("expected {sig}"),
            ));
            return Err(());
        }
        // Generic functions first: they accept several types.
        match name {
            "conditional" => {
                let c = self.scalar(&args[0]);
                let a = self.eval_tv(&args[1]);
                let b = self.eval_tv(&args[2]);
                let ((c, kc), a, b) = (c?, a?, b?);
                if a.e.ty() != b.e.ty() {
                    self.err(Diagnostic::new(
                        format!(
                            "the branches of conditional differ: {} and {}",
                            article(a.e.ty()),
                            article(b.e.ty())
                        ),
                        args[1].span.join(args[2].span),
                        "both branches must have the same type",
                    ));
                    return Err(());
                }
                let r = self.graph.conditional(c, a.e, b.e).ok_or(())?;
                return Ok(with_konst(r, kc && a.konst && b.konst));
            }
            "make_constant" | "initial_value" => {
                let a = self.eval_tv(&args[0])?;
                let r = if name == "make_constant" {
                    self.graph.make_constant(a.e)
                } else {
                    self.graph.initial_value(a.e)
                };
                return Ok(with_konst(r, a.konst));
            }
            "inverse" => {
                let a = self.eval_tv(&args[0])?;
                let r: AnyExpr = match a.e {
                    AnyExpr::Rotation(r) => self.graph.rot_inverse(r).into(),
                    AnyExpr::Frame(f) => self.graph.frame_inverse(f).into(),
                    other => {
                        self.err(
                            Diagnostic::new(
                                format!(
                                    "expected a rotation or a frame, found {}",
                                    article(other.ty())
                                ),
                                args[0].span,
                                format!("this is {}", article(other.ty())),
                            )
                            .with_help_opt(
                                (other.ty() == Type::Scalar)
                                    .then(|| "for 1/x write 1 / x".to_string()),
                            ),
                        );
                        return Err(());
                    }
                };
                return Ok(with_konst(r, a.konst));
            }
            "ref_point" => {
                let a = self.eval_tv(&args[0]);
                let d = self.expect(&args[1], Type::Vector);
                let (a, d) = (a?, d?);
                let dv = match d.e {
                    AnyExpr::Vector(v) => v,
                    _ => return Err(()),
                };
                let r: AnyExpr = match a.e {
                    AnyExpr::Twist(t) => self.graph.twist_ref_point(t, dv).into(),
                    AnyExpr::Wrench(w) => self.graph.wrench_ref_point(w, dv).into(),
                    other => {
                        self.err(Diagnostic::new(
                            format!(
                                "expected a twist or a wrench, found {}",
                                article(other.ty())
                            ),
                            args[0].span,
                            format!("this is {}", article(other.ty())),
                        ));
                        return Err(());
                    }
                };
                return Ok(with_konst(r, a.konst && d.konst));
            }
            _ => {}
        }
        // Monomorphic functions: check every argument, then build.
        let sig_types: &[Type] = match name {
            "sin" | "cos" | "tan" | "asin" | "acos" | "exp" | "log" | "sqrt" | "abs" | "rot_x"
            | "rot_y" | "rot_z" => &[Type::Scalar],
            "atan2" | "pow" | "min" | "max" => &[Type::Scalar, Type::Scalar],
            "saturate" | "vector" | "rpy" => &[Type::Scalar, Type::Scalar, Type::Scalar],
            "unit_x" | "unit_y" | "unit_z" => &[Type::Rotation],
            "quaternion" => &[Type::Scalar, Type::Scalar, Type::Scalar, Type::Scalar],
            "coord_x" | "coord_y" | "coord_z" | "norm" | "from_rotvec" => &[Type::Vector],
            "dot" | "cross" | "twist" | "wrench" => &[Type::Vector, Type::Vector],
            "rot_axis" => &[Type::Vector, Type::Scalar],
            "rotvec" => &[Type::Rotation],
            "origin" | "rotation" => &[Type::Frame],
            "frame" => &[Type::Rotation, Type::Vector],
            "linear" | "angular" => &[Type::Twist],
            "force" | "torque" => &[Type::Wrench],
            _ => &[],
        };
        let mut tvs = Vec::with_capacity(args.len());
        let mut failed = false;
        for (a, t) in args.iter().zip(sig_types) {
            match self.expect(a, *t) {
                Ok(tv) => tvs.push(tv),
                Err(()) => failed = true,
            }
        }
        if failed || tvs.len() != args.len() {
            return Err(());
        }
        let k = tvs.iter().all(|t| t.konst);
        let e: Vec<AnyExpr> = tvs.iter().map(|t| t.e).collect();
        let g = &mut self.graph;
        let s = |i: usize| match e[i] {
            AnyExpr::Scalar(x) => x,
            _ => unreachable!("argument types were checked"),
        };
        let v = |i: usize| match e[i] {
            AnyExpr::Vector(x) => x,
            _ => unreachable!("argument types were checked"),
        };
        let r: AnyExpr = match name {
            "sin" => g.sin(s(0)).into(),
            "cos" => g.cos(s(0)).into(),
            "tan" => g.tan(s(0)).into(),
            "asin" => g.asin(s(0)).into(),
            "acos" => g.acos(s(0)).into(),
            "exp" => g.exp(s(0)).into(),
            "log" => g.log(s(0)).into(),
            "sqrt" => g.sqrt(s(0)).into(),
            "abs" => g.abs(s(0)).into(),
            "atan2" => g.atan2(s(0), s(1)).into(),
            "pow" => g.pow(s(0), s(1)).into(),
            "min" => g.min(s(0), s(1)).into(),
            "max" => g.max(s(0), s(1)).into(),
            "saturate" => g.saturate(s(0), s(1), s(2)).into(),
            "vector" => g.vector(s(0), s(1), s(2)).into(),
            "quaternion" => g.rot_quaternion(s(0), s(1), s(2), s(3)).into(),
            "rot_x" => g.rot_x(s(0)).into(),
            "rot_y" => g.rot_y(s(0)).into(),
            "rot_z" => g.rot_z(s(0)).into(),
            "coord_x" => g.coord_x(v(0)).into(),
            "coord_y" => g.coord_y(v(0)).into(),
            "coord_z" => g.coord_z(v(0)).into(),
            "norm" => g.norm(v(0)).into(),
            "from_rotvec" => g.rot_from_rotvec(v(0)).into(),
            "dot" => g.dot(v(0), v(1)).into(),
            "cross" => g.cross(v(0), v(1)).into(),
            "twist" => g.twist(v(0), v(1)).into(),
            "wrench" => g.wrench(v(0), v(1)).into(),
            "rot_axis" => g.rot_axis(v(0), s(1)).into(),
            // URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw)·Ry(pitch)·Rx(roll).
            "rpy" => {
                let (rx, ry, rz) = (g.rot_x(s(0)), g.rot_y(s(1)), g.rot_z(s(2)));
                let zy = g.rot_compose(rz, ry);
                g.rot_compose(zy, rx).into()
            }
            // The columns of R: the rotated frame's axes in the reference frame.
            "unit_x" | "unit_y" | "unit_z" => match e[0] {
                AnyExpr::Rotation(r) => {
                    let axis = match name {
                        "unit_x" => nalgebra::Vector3::x(),
                        "unit_y" => nalgebra::Vector3::y(),
                        _ => nalgebra::Vector3::z(),
                    };
                    let axis = g.const_vector(axis);
                    g.rot_apply(r, axis).into()
                }
                _ => unreachable!("argument types were checked"),
            },
            "rotvec" => match e[0] {
                AnyExpr::Rotation(r) => g.rotvec(r).into(),
                _ => unreachable!("argument types were checked"),
            },
            "origin" | "rotation" => match e[0] {
                AnyExpr::Frame(f) if name == "origin" => g.frame_origin(f).into(),
                AnyExpr::Frame(f) => g.frame_rotation(f).into(),
                _ => unreachable!("argument types were checked"),
            },
            "frame" => match (e[0], e[1]) {
                (AnyExpr::Rotation(r), AnyExpr::Vector(p)) => g.frame(r, p).into(),
                _ => unreachable!("argument types were checked"),
            },
            "linear" | "angular" => match e[0] {
                AnyExpr::Twist(t) if name == "linear" => g.twist_linear(t).into(),
                AnyExpr::Twist(t) => g.twist_angular(t).into(),
                _ => unreachable!("argument types were checked"),
            },
            "force" | "torque" => match e[0] {
                AnyExpr::Wrench(w) if name == "force" => g.wrench_force(w).into(),
                AnyExpr::Wrench(w) => g.wrench_torque(w).into(),
                _ => unreachable!("argument types were checked"),
            },
            _ => unreachable!("every function of the table is handled"),
        };
        Ok(with_konst(r, k))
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

/// How to get a `want` from a `have`, when there is an obvious way.
fn conversion_hint(have: Type, want: Type) -> Option<String> {
    Some(match (have, want) {
        (Type::Frame, Type::Vector) => "origin(F) is the frame's position".into(),
        (Type::Frame, Type::Rotation) => "rotation(F) is the frame's orientation".into(),
        (Type::Rotation, Type::Vector) => {
            "rotvec(R) is the rotation's equivalent axis-angle vector".into()
        }
        (Type::Vector, Type::Scalar) => "use v.x, v.y, v.z or norm(v)".into(),
        (Type::Vector, Type::Rotation) => {
            "from_rotvec(v) turns a rotation vector into a rotation".into()
        }
        (Type::Twist, Type::Vector) => "use t.linear or t.angular".into(),
        (Type::Wrench, Type::Vector) => "use w.force or w.torque".into(),
        _ => return None,
    })
}

fn binary_hint(op: BinOp, a: Type, b: Type) -> Option<String> {
    Some(match (op, a, b) {
        (BinOp::Mul, Type::Vector, Type::Vector) => "for the dot product write dot(a, b); for the cross product cross(a, b)".into(),
        (BinOp::Mul, Type::Vector, Type::Rotation) => "to rotate a vector write R * v".into(),
        (BinOp::Mul, Type::Vector, Type::Frame) => "to transform a point write F * p".into(),
        (BinOp::Add | BinOp::Sub, Type::Frame, Type::Vector) | (BinOp::Add | BinOp::Sub, Type::Vector, Type::Frame) => {
            "origin(F) is the frame's position".into()
        }
        (BinOp::Sub, Type::Rotation, Type::Rotation) => {
            "the difference of two rotations is R1 * inverse(R2); its axis-angle vector is rotvec(...)".into()
        }
        (BinOp::Sub, Type::Frame, Type::Frame) => "the pose error of two frames is inverse(F2) * F1, or constrain `error F1 = F2`".into(),
        (BinOp::Add | BinOp::Sub, Type::Scalar, Type::Vector) | (BinOp::Add | BinOp::Sub, Type::Vector, Type::Scalar) => {
            "build a vector with vector(x, y, z)".into()
        }
        (BinOp::Pow, _, _) => "`^` raises a scalar to a scalar power".into(),
        _ => return None,
    })
}
