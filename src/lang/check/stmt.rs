//! Statements: one step per declaration kind, except constraints, functions, robots and models,
//! which have their own files.

use super::*;
use crate::task::builder::BuildError;

impl Checker<'_> {
    pub(super) fn stmt(&mut self, s: &Stmt) {
        match &s.kind {
            StmtKind::Robot {
                name,
                path,
                path_span,
                base,
                initial,
            } => self.robot_decl(name, path, *path_span, base.as_ref(), initial.as_ref()),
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
                        let c = self.b.declare_param(&name.name, x);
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
                            Code::TypeMismatch,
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
                velocity,
            } => {
                let ty = type_of_name(*ty);
                let dv = match default {
                    None => Ok(Value::zero(ty)),
                    Some(d) => self
                        .expect(d, ty)
                        .and_then(|tv| self.const_value(tv, d.span, "an input's default")),
                };
                let _ = ty_span;
                // A velocity is estimated for positions and orientations; a twist or a wrench
                // has no pose to differentiate.
                let velocity_ok = match velocity {
                    Some(span)
                        if !matches!(
                            ty,
                            Type::Scalar | Type::Vector | Type::Rotation | Type::Frame
                        ) =>
                    {
                        self.err(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!("`with velocity` on a {ty} input"),
                                *span,
                                "no velocity is estimated for this type",
                            )
                            .with_help(
                                "`with velocity` applies to scalar, vector, rotation and frame \
                                 inputs: a tracked pose whose motion should enter the rows",
                            ),
                        );
                        false
                    }
                    Some(_) => true,
                    None => false,
                };
                let v = match dv {
                    Ok(value) => {
                        let e = self.b.declare_input(&name.name, value, velocity_ok);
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
                                Code::TypeMismatch,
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
                    Ok(Val::Robot(_)) => {
                        self.err(Diagnostic::new(
                            Code::TypeMismatch,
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
                self.constraint_name(name);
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
            StmtKind::Environment { shape, clauses } => {
                let _ = self.environment_decl(s.span, shape, clauses);
            }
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
                    Ok(Val::Expr(tv)) => self.push_output(name.name.clone(), tv.e),
                    Ok(Val::Array(a)) => {
                        for (i, tv) in a.iter().enumerate() {
                            self.push_output(format!("{}[{i}]", name.name), tv.e);
                        }
                    }
                    Ok(other) => self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        format!("an output must be a value, found {}", other.describe()),
                        value.span,
                        "not a value",
                    )),
                    Err(()) => {}
                }
            }
            StmtKind::Phase {
                name,
                final_span,
                body,
            } => self.phase_decl(name, *final_span, body),
            StmtKind::Transition { from, to, trigger } => {
                self.transition_decl(s.span, from, to, trigger)
            }
            StmtKind::InitialPhase { name } => self.initial_phase_decl(s.span, name),
            StmtKind::Duration { value } => {
                if let Some((_, prev)) = self.duration {
                    let line = self.line_of(prev);
                    self.err(
                        Diagnostic::new(
                            Code::Duplicate,
                            "the duration is given twice",
                            s.span,
                            "again here",
                        )
                        .with_note(format!("first given on line {line}")),
                    );
                } else if let Ok(d) = self.const_positive(value, "the duration") {
                    self.duration = Some((d, s.span));
                }
            }
        }
    }

    /// The one place outputs are built.
    fn push_output(&mut self, name: String, expr: AnyExpr) {
        self.b.output(&name, expr);
    }

    pub(super) fn feature_decl(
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
                        Code::BadValue,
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
                            Code::Shape,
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
                        Code::TypeMismatch,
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
                Code::BadValue,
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
            let (v, s) = self.b.declare_feature(&vname, *x, w);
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

    pub(super) fn bound_decl(&mut self, target: &Expr, lower: &Expr, upper: &Expr) -> R<()> {
        let vars: Vec<VarId> = match self.eval(target)? {
            Val::Expr(Tv { var: Some(v), .. }) => vec![v],
            Val::Array(a) if a.iter().all(|t| t.var.is_some()) => {
                a.iter().filter_map(|t| t.var).collect()
            }
            other => {
                self.err(
                    Diagnostic::new(Code::TypeMismatch,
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
                Code::EmptyBand,
                format!("empty velocity bound: lower {lo} is above upper {hi}"),
                lower.span.join(upper.span),
                "no velocity satisfies this bound",
            ));
            return Err(());
        }
        for v in vars {
            // A variable bounded again (a joint after its robot's array, say) keeps the
            // intersection of its intervals: a later bound tightens, never loosens.
            match self.b.velocity_bound(v, lo, hi) {
                Ok(()) => {
                    self.bound_vars.entry(v).or_insert(target.span);
                }
                Err(BuildError::EmptyVelocityBound {
                    var,
                    previous: Some((before_lo, before_hi)),
                    ..
                }) => {
                    let line = self.line_of(self.bound_vars[&v]);
                    self.err(
                        Diagnostic::new(
                            Code::EmptyBand,
                            format!(
                                "the velocity bounds of '{var}' do not overlap: \
                                 [{lo}, {hi}] here and [{before_lo}, {before_hi}] before",
                            ),
                            target.span,
                            "no velocity satisfies both",
                        )
                        .with_note(format!(
                            "a variable with several velocity bounds keeps their intersection; \
                             the first is on line {line}"
                        )),
                    );
                    return Err(());
                }
                Err(_) => return Err(()),
            }
        }
        Ok(())
    }

    pub(super) fn limits_decl(&mut self, span: Span, clauses: &[Spanned<LimitClause>]) {
        if let Some(prev) = self.limits_span {
            let line = self.line_of(prev);
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    "`limits` is given twice",
                    span,
                    "again here",
                )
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
                LimitClause::AccelerationRows(_) | LimitClause::Acceleration(_) => "acceleration",
                LimitClause::Regularization(_) => "regularization",
            };
            if let Some(prev) = seen.get(key) {
                let line = self.line_of(*prev);
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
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
                LimitClause::Position(b) => self.b.limits.position = *b,
                LimitClause::Velocity(b) => self.b.limits.velocity = *b,
                LimitClause::Margin(e) => {
                    if let Ok(m) = self.const_finite(e, "the limit margin") {
                        if m < 0.0 {
                            self.err(Diagnostic::new(
                                Code::BadValue,
                                format!("the limit margin must not be negative, found {m}"),
                                e.span,
                                "negative",
                            ));
                        } else {
                            self.b.limits.margin = m;
                        }
                    }
                }
                LimitClause::Gain(e) => {
                    if let Ok(k) = self.const_positive(e, "the limit gain") {
                        self.b.limits.gain = k;
                    }
                }
                LimitClause::AccelerationRows(b) => self.b.limits.acceleration = *b,
                LimitClause::Acceleration(e) => {
                    if let Ok(values) = self.per_joint(e, "an acceleration limit") {
                        match values {
                            PerJoint::All(a) => self.b.limits.acceleration_all = Some(a),
                            PerJoint::Each(v) => self.b.limits.acceleration_per_joint = v,
                        }
                    }
                }
                LimitClause::Regularization(e) => {
                    if let Ok(values) = self.per_joint(e, "a joint's regularization weight") {
                        let weights = match values {
                            PerJoint::All(w) => {
                                self.b.joints.iter().map(|(_, v)| (*v, w)).collect()
                            }
                            PerJoint::Each(v) => v,
                        };
                        if weights.is_empty() {
                            self.err(
                                Diagnostic::new(
                                    Code::BadValue,
                                    "`limits regularization` comes before the robot's joints",
                                    e.span,
                                    "no joints yet",
                                )
                                .with_help("declare the robot before `limits`"),
                            );
                        }
                        for (v, w) in weights {
                            let _ = self.b.regularization(v, w);
                        }
                    }
                }
            }
        }
    }

    /// A positive value for every joint (a number) or for each joint in order (an array as
    /// long as the joints).
    fn per_joint(&mut self, e: &Expr, what: &str) -> R<PerJoint> {
        let is_array = matches!(self.eval(e)?, Val::Array(_));
        if !is_array {
            return self.const_positive(e, what).map(PerJoint::All);
        }
        let values = self.const_array(e, what)?;
        if values.len() != self.b.joints.len() {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!(
                    "{what} array has {} values for {} joints",
                    values.len(),
                    self.b.joints.len()
                ),
                e.span,
                "one value per joint, in joint order",
            ));
            return Err(());
        }
        if let Some(x) = values.iter().find(|x| **x <= 0.0) {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} must be positive, found {x}"),
                e.span,
                "not positive",
            ));
            return Err(());
        }
        Ok(PerJoint::Each(
            self.b.joints.iter().map(|(_, v)| *v).zip(values).collect(),
        ))
    }

    pub(super) fn monitor_decl(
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
                    Code::EmptyBand,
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
        let expr = tv.e.as_scalar().ok_or(())?;
        self.b
            .declare_monitor(&name.name, expr, lower, upper, action);
        Ok(())
    }
}

/// A `limits` value given for every joint or for each joint.
enum PerJoint {
    /// One value for every joint.
    All(f64),
    /// One value per joint, in joint order.
    Each(Vec<(VarId, f64)>),
}
