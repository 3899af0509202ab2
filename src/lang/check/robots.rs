//! Robots and learned models: binding them from the resources, and their methods.

use super::*;
use crate::robot::UrdfError;
use crate::task::builder::{BuilderRobot, OutsideLimits, RobotId, RobotSpec};
use nalgebra::{Matrix3, Vector3};

impl Checker<'_> {
    pub(super) fn model_decl(&mut self, name: &Ident, path: &str, path_span: Span) {
        match self.resources.model(path) {
            Ok(model) => {
                self.models.push(Generator::new(model, &name.name));
                self.define(name, Val::Model(self.models.len() - 1));
            }
            Err(e) => {
                self.err(
                    Diagnostic::new(
                        Code::Resource,
                        format!("cannot load learned model '{path}'"),
                        path_span,
                        e.to_string(),
                    )
                    .with_note(format!(
                        "{}; make one with `tasl learn`",
                        self.resources.path_note()
                    )),
                );
                self.define(name, Val::Poison);
            }
        }
    }

    /// `m.position(xi, chi)`, `m.rotation(xi, chi)`, `m.wrench(xi, chi)`, `m.xidot(xi, chi)`:
    /// the generated signals of seed 002 eq. (9) as expressions of ξ and the latent array χ.
    pub(super) fn model_method(&mut self, index: usize, method: &Ident, args: &[Expr]) -> R<Val> {
        const METHODS: [&str; 4] = ["position", "rotation", "wrench", "xidot"];
        let m = method.name.as_str();
        if !METHODS.contains(&m) {
            self.err(
                Diagnostic::new(Code::UnknownMethod,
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
                Code::Arity,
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
                    Diagnostic::new(Code::TypeMismatch,
                        format!("expected an array of {latent} scalars (the model's latent variables), found {}", other.describe()),
                        args[1].span,
                        format!("this is {}", other.describe()),
                    )
                    .with_help(format!("declare them with `feature chi[{latent}] = 0`")),
                );
                return Err(());
            }
        };
        let generated = match self.models[index].generate(&mut self.b.graph, xi, &chi) {
            Ok(g) => g,
            Err(e) => {
                self.err(Diagnostic::new(
                    Code::Generator,
                    e.to_string(),
                    method.span,
                    "here",
                ));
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

    /// `robot NAME = urdf("FILE") [base FRAME] [initial [..]]`. A task may declare several
    /// robots (two arms, an arm and a positioner): each binds its own joint variables, after
    /// the previous robots' (the controller's joint vector is their concatenation, in
    /// declaration order), and its link frames in the common world frame, `base ∘ FK`.
    pub(super) fn robot_decl(
        &mut self,
        name: &Ident,
        path: &str,
        path_span: Span,
        base: Option<&Expr>,
        initial: Option<&Expr>,
    ) {
        if let Some(k) = self.b.robots.iter().position(|r| r.name == name.name) {
            let line = self.line_of(self.robot_spans[k]);
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    format!("robot '{}' is declared twice", name.name),
                    name.span,
                    "declared again here",
                )
                .with_note(format!("first declared on line {line}"))
                .with_help(
                    "give each robot its own name, e.g. `robot left = ...` and `robot right = ...`",
                ),
            );
            return;
        }
        let base = match base {
            None => None,
            Some(e) => match self.robot_base(e, &name.name) {
                Ok(b) => Some(b),
                Err(()) => {
                    self.define(name, Val::Poison);
                    return;
                }
            },
        };
        // Joint variables are named `robot.joint` when the task has several robots (two arms
        // from one URDF have the same joint names), and keep their URDF names otherwise, so a
        // one-robot task reads and records as it always did (the builder is told so up front).
        let Ok(robot) = self.bind_robot(name, path, path_span, base) else {
            self.define(name, Val::Poison);
            return;
        };
        let model = self.b.model(robot);
        let warnings: Vec<Diagnostic> = model
            .warnings()
            .iter()
            .map(|w| {
                Diagnostic::warning(Code::Urdf, w.clone(), Some(path_span))
                    .with_label("in this URDF")
            })
            .collect();
        self.warnings.extend(warnings);
        if let Some(init) = initial {
            self.initial_positions(robot, path, init);
        }
        self.robot_spans.push(name.span);
        self.define(name, Val::Robot(robot.0));
    }

    /// Loads the URDF written `path` and adds the robot to the task; a model that cannot be
    /// loaded or bound is reported at `path_span`.
    fn bind_robot(
        &mut self,
        name: &Ident,
        path: &str,
        path_span: Span,
        base: Option<(Matrix3<f64>, Vector3<f64>)>,
    ) -> R<RobotId> {
        let source_name = self.resources.source_name(path);
        let model = self.resources.robot(path).map_err(|e| match e {
            UrdfError::Io { source, .. } => (
                format!("cannot read URDF '{path}': {source}"),
                "this file".to_string(),
            ),
            other => (
                format!("invalid URDF '{path}'"),
                strip_file(&other.to_string(), &source_name),
            ),
        });
        let mut spec = model.map(|m| RobotSpec::new(name.name.clone(), m).with_path(path));
        if let (Ok(s), Some((rotation, origin))) = (&mut spec, base) {
            *s = s.clone().with_base_parts(rotation, origin);
        }
        let bound = spec.and_then(|spec| {
            self.b.robot(spec).map_err(|e| match e {
                BuildError::UnsupportedRobot { source, .. } => (
                    format!("unsupported robot in '{path}'"),
                    strip_file(&source.to_string(), &source_name),
                ),
                other => (
                    format!("cannot add robot '{}'", name.name),
                    other.to_string(),
                ),
            })
        });
        bound.map_err(|(msg, label)| {
            self.err(
                Diagnostic::new(Code::Resource, msg, path_span, label)
                    .with_note(self.resources.path_note()),
            );
        })
    }

    /// `initial [..]`: one constant per joint, each inside its limits (a start outside is a
    /// warning; one that reads as degrees, an error).
    fn initial_positions(&mut self, robot: RobotId, path: &str, init: &Expr) {
        let Ok(vals) = self.const_array(init, "the initial joint positions") else {
            return;
        };
        let joints = self.b.joints(robot).len();
        if vals.len() != joints {
            self.err(Diagnostic::new(
                Code::Shape,
                format!(
                    "'{path}' has {joints} joints, but {} initial positions are given",
                    vals.len()
                ),
                init.span,
                format!("expected {joints} values"),
            ));
            return;
        }
        let Ok(()) = self.b.set_initial(robot, &vals) else {
            return;
        };
        let elements = match &init.kind {
            crate::lang::ast::ExprKind::Array(items) => Some(items),
            _ => None,
        };
        let names = self.b.robot_ref(robot).binding.joints();
        for o in self.b.initial_outside_limits(robot) {
            let at = elements
                .and_then(|e| e.get(o.column))
                .map_or(init.span, |e| e.span);
            self.initial_outside_limits(&names[o.column].0, &o, at);
        }
    }

    /// An initial position outside its joint's limits: a warning, or an error when it looks
    /// like degrees (beyond a turn, and inside the limits once read as degrees: no robot
    /// starts there, the value was typed in degrees).
    fn initial_outside_limits(&mut self, joint: &str, o: &OutsideLimits, at: Span) {
        let (x, lo, hi) = (o.value, o.lower, o.upper);
        let tol = 1e-9 * (1.0 + lo.abs().max(hi.abs()));
        let radians = x.to_radians();
        if x.abs() > std::f64::consts::TAU && radians >= lo - tol && radians <= hi + tol {
            self.err(
                Diagnostic::new(
                    Code::BadValue,
                    format!(
                        "initial position {x} of joint '{joint}' is outside its URDF limits [{lo}, {hi}]; it looks like degrees"
                    ),
                    at,
                    format!("{x} rad is outside [{lo}, {hi}]"),
                )
                .with_help(format!(
                    "initial positions are in radians: {x}° is {radians:.4} rad; write `{radians:.4}` or `{x} * pi / 180`"
                )),
            );
            return;
        }
        let mut d = Diagnostic::warning(
            Code::BadValue,
            format!(
                "initial position {x} of joint '{joint}' is outside its URDF limits [{lo}, {hi}]"
            ),
            Some(at),
        )
        .with_label(format!("outside [{lo}, {hi}]"))
        .with_note(
            "the run would start by bringing the joint back inside its limits, at a bounded speed",
        );
        if x.abs() > std::f64::consts::TAU {
            d = d.with_help(format!(
                "this looks like degrees: {x}° is {:.4} rad",
                x.to_radians()
            ));
        }
        self.warnings.push(d);
    }

    /// The `base` clause of robot `robot`: a constant frame, as its rotation and origin.
    fn robot_base(&mut self, e: &Expr, robot: &str) -> R<(Matrix3<f64>, Vector3<f64>)> {
        let what = format!("the base pose of robot '{robot}'");
        let tv = self.eval_tv(e)?;
        if tv.e.ty() != Type::Frame {
            self.err(
                Diagnostic::new(
                    Code::TypeMismatch,
                    format!("{what} must be a frame, found {}", article(tv.e.ty())),
                    e.span,
                    format!("this is {}", article(tv.e.ty())),
                )
                .with_help(
                    "write a constant frame, e.g. `base frame(rot_z(0.5), vector(0, 0.4, 0))`",
                ),
            );
            return Err(());
        }
        match self.const_value(tv, e.span, &what)? {
            Value::Frame { rotation, origin } => Ok((rotation, origin)),
            _ => Err(()),
        }
    }

    /// The robots other than `except` that have a link (`link`) or joint variable named
    /// `name`, for a did-you-mean that names the robot that has it.
    fn other_robot_with(&self, except: usize, name: &str, link: bool) -> Option<String> {
        let has = |r: &BuilderRobot| {
            if link {
                r.binding.link_frame(name).is_some()
            } else {
                r.binding.joint_var(name).is_some()
            }
        };
        self.b
            .robots
            .iter()
            .enumerate()
            .find(|(k, r)| *k != except && has(r))
            .map(|(_, r)| r.name.clone())
    }

    /// How diagnostics name robot `k`: its URDF path, with its name when the task has
    /// several (two robots may load one file).
    fn robot_source(&self, k: usize) -> String {
        let r = &self.b.robots[k];
        if self.multi_robot {
            format!("robot '{}' ({})", r.name, r.path)
        } else {
            r.path.clone()
        }
    }

    /// "unknown link 'x' in FILE" with the closest link of this robot, or the robot that has
    /// it.
    pub(super) fn unknown_link(&mut self, robot: usize, link: &str, span: Span, method: &str) {
        let r = &self.b.robots[robot];
        let links = r.binding.link_names();
        let mut d = Diagnostic::new(
            Code::UnknownLink,
            format!("unknown link '{link}' in {}", self.robot_source(robot)),
            span,
            "no such link",
        );
        d = match self.other_robot_with(robot, link, true) {
            Some(other) => d
                .with_note(format!(
                    "'{link}' is a link of robot '{other}', not of '{}'",
                    r.name
                ))
                .with_help(format!("did you mean `{other}.{method}(\"{link}\")`?")),
            None => d.with_help_opt(did_you_mean(link, links.iter().map(|l| l.as_str()))),
        };
        self.err(d);
    }

    pub(super) fn method(&mut self, recv: &Expr, method: &Ident, args: &[Expr]) -> R<Val> {
        let rv = self.eval(recv)?;
        if let Val::Model(index) = rv {
            return self.model_method(index, method, args);
        }
        let Val::Robot(which) = rv else {
            self.err(
                Diagnostic::new(
                    Code::UnknownMethod,
                    format!("{} has no method '{}'", rv.describe(), method.name),
                    method.span,
                    "no such method",
                )
                .with_note("methods belong to robots: arm.frame(\"link\"), arm.joint(\"joint\")"),
            );
            return Err(());
        };
        let m = method.name.as_str();
        if m == "joints" {
            if !args.is_empty() {
                self.err(Diagnostic::new(
                    Code::Arity,
                    format!("joints() takes no arguments, found {}", args.len()),
                    method.span,
                    "wrong number of arguments",
                ));
                return Err(());
            }
            // Every joint variable, in the robot's column order (mimic and fixed joints have
            // none).
            let robot = self.b.robots.get(which).ok_or(())?;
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
        if m == "link" {
            match args {
                [Expr {
                    kind: ExprKind::Str(s),
                    span,
                }] => return self.link_body(which, s, *span, false),
                [Expr {
                    kind: ExprKind::Str(s),
                    span,
                }, flag] => {
                    if matches!(&flag.kind, ExprKind::Str(f) if f == "decompose") {
                        return self.link_body(which, s, *span, true);
                    }
                    self.err(
                        Diagnostic::new(
                            Code::BadValue,
                            "the second argument of link is \"decompose\"",
                            flag.span,
                            "not \"decompose\"",
                        )
                        .with_help(
                            "leave it out for the convex hulls of the link's meshes, or write \
                             \"decompose\" for convex parts",
                        ),
                    );
                    return Err(());
                }
                _ => {}
            }
        }
        if m != "frame" && m != "joint" && m != "link" {
            self.err(
                Diagnostic::new(
                    Code::UnknownMethod,
                    format!("a robot has no method '{m}'"),
                    method.span,
                    "unknown method",
                )
                .with_note("a robot has the methods frame(\"link\"), link(\"link\"), joint(\"joint\") and joints()")
                .with_help_opt(did_you_mean(m, ["frame", "link", "joint", "joints"])),
            );
            return Err(());
        }
        if args.len() != 1 {
            self.err(Diagnostic::new(
                Code::Arity,
                format!(
                    "{m}(...) takes 1 argument (a {} name), found {}",
                    if m == "joint" { "joint" } else { "link" },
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
                    Code::TypeMismatch,
                    format!(
                        "expected a quoted {} name",
                        if m == "joint" { "joint" } else { "link" }
                    ),
                    args[0].span,
                    "not a string",
                )
                .with_help(format!("write {m}(\"name\")")),
            );
            return Err(());
        };
        let robot = self.b.robots.get(which).ok_or(())?;
        if m == "frame" {
            if let Some(f) = robot.binding.link_frame(s) {
                return Ok(Val::Expr(Tv {
                    e: f.into(),
                    konst: false,
                    var: None,
                }));
            }
            self.unknown_link(which, s, args[0].span, "frame");
            Err(())
        } else {
            if let Some((v, sc)) = robot.binding.joint_var(s) {
                return Ok(Val::Expr(Tv {
                    e: sc.into(),
                    konst: false,
                    var: Some(v),
                }));
            }
            let names = robot.binding.joint_names();
            let mut d = Diagnostic::new(
                Code::UnknownJoint,
                format!("unknown joint '{s}' in {}", self.robot_source(which)),
                args[0].span,
                "no such joint",
            );
            // `left.joint("left.shoulder_pan_joint")`: the robot's joints are named as in
            // its URDF; the prefix is the receiver.
            let unprefixed = s
                .strip_prefix(robot.name.as_str())
                .and_then(|rest| rest.strip_prefix('.'))
                .filter(|rest| robot.binding.joint_var(rest).is_some());
            if let Some(rest) = unprefixed {
                d = d.with_help(format!(
                    "write `{}.joint(\"{rest}\")`: the robot's joints are named as in its URDF",
                    robot.name
                ));
            } else if let Some(other) = self.other_robot_with(which, s, false) {
                d = d
                    .with_note(format!(
                        "'{s}' is a joint of robot '{other}', not of '{}'",
                        robot.name
                    ))
                    .with_help(format!("did you mean `{other}.joint(\"{s}\")`?"));
            } else {
                d = d.with_help_opt(did_you_mean(s, names.iter().map(|n| n.as_str())));
            }
            if robot.binding.has_passive_joint(s) {
                d = d.with_note(format!(
                    "'{s}' is a fixed or mimic joint, which has no variable"
                ));
            }
            self.err(d);
            Err(())
        }
    }
}

/// URDF errors start with the file path; the diagnostic already names the file.
fn strip_file(msg: &str, source_name: &str) -> String {
    let prefix = format!("{source_name}: ");
    msg.strip_prefix(&prefix).unwrap_or(msg).to_string()
}
