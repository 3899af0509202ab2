//! Constraint declarations, in named steps: collect the clauses, evaluate what is
//! constrained, then the gain, the weight and the target, and emit one [`Constraint`] per
//! element.

use super::*;
use crate::task::builder::make_constraint;

/// The clauses of one constraint, each given at most once.
struct Clauses<'c> {
    eq: Option<&'c Expr>,
    lo: Option<&'c Expr>,
    hi: Option<&'c Expr>,
    gain: Option<(&'c Expr, Span)>,
    weight: Option<(&'c Expr, Span)>,
    priority: Priority,
    /// Strict priority level (0 hard, 1 the default soft level) and the span of its clause.
    level: (u32, Option<Span>),
}

/// What a constraint constrains: one value, or each scalar of an array (`is_array`), with the
/// model of a measurement constraint, element by element.
struct Constrained {
    mains: Vec<Tv>,
    models: Option<Vec<Tv>>,
    is_array: bool,
    /// The type of each element.
    ty: Type,
}

impl Checker<'_> {
    pub(super) fn constraint_decl(
        &mut self,
        name: &Ident,
        kind: &ConstraintKindAst,
        kind_span: Span,
        clauses: &[Spanned<Clause>],
    ) -> R<()> {
        if let ConstraintKindAst::Wrench { frame, measured } = kind {
            return self.wrench_constraint_decl(name, frame, measured, kind_span, clauses);
        }
        if let Some(c) = clauses.iter().find(|c| c.node.is_wrench_only()) {
            self.err(
                Diagnostic::new(
                    Code::Conflict,
                    format!(
                        "constraint '{}' is not a wrench constraint and takes no {}",
                        name.name,
                        c.node.keyword()
                    ),
                    c.span,
                    "only for `wrench T measured u`",
                )
                .with_help("stiffness, in, axes, tool and tare belong to a wrench constraint"),
            );
            return Err(());
        }
        let (clauses, clauses_ok) = self.constraint_clauses(name, clauses);
        let constrained = self.constrained(kind, kind_span)?;
        // Every later step reports its own errors, so each runs even if an earlier one failed.
        let gain = self.constraint_gain(name, kind, kind_span, clauses.gain);
        let weight = self.constraint_weight(name, clauses.priority, clauses.weight);
        let targets = self.constraint_targets(name, kind, kind_span, &clauses, &constrained)?;
        let (gain, weight) = (gain?, weight?);
        if !clauses_ok {
            return Err(());
        }
        self.emit_constraints(
            name,
            kind,
            &constrained,
            gain,
            weight,
            clauses.priority,
            clauses.level,
            targets,
        )
    }

    /// Step 1: the clauses, each at most once. `false` if one is given twice.
    fn constraint_clauses<'c>(
        &mut self,
        name: &Ident,
        clauses: &'c [Spanned<Clause>],
    ) -> (Clauses<'c>, bool) {
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        let (mut eq, mut lo, mut hi, mut gain, mut weight, mut prio, mut level) =
            (None, None, None, None, None, None, None);
        let mut ok = true;
        for c in clauses {
            let key = c.node.keyword();
            if let Some(prev) = seen.get(key) {
                let line = self.line_of(*prev);
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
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
                Clause::Level(e) => level = Some((e, c.span)),
                // The wrench clauses are read by `wrench_clauses`.
                _ => {}
            }
        }
        let priority = prio.map_or(Priority::Soft, |p| p.0);
        let level = match level {
            None if priority == Priority::Hard => (0, None),
            None => (1, None),
            Some((e, span)) => match self.constraint_level(name, prio, e, span) {
                Ok(l) => (l, Some(span)),
                Err(()) => {
                    ok = false;
                    (1, None)
                }
            },
        };
        let clauses = Clauses {
            eq,
            lo,
            hi,
            gain,
            weight,
            priority,
            level,
        };
        (clauses, ok)
    }

    /// `priority N`: a whole number ≥ 1 on a soft constraint. Level 0 is `hard`; 1 is the
    /// default soft level; 2, 3, … are lower levels, each optimized without worsening those
    /// above it.
    fn constraint_level(
        &mut self,
        name: &Ident,
        prio: Option<(Priority, Span)>,
        e: &Expr,
        span: Span,
    ) -> R<u32> {
        if let Some((Priority::Hard, _)) = prio {
            self.err(
                Diagnostic::new(
                    Code::Conflict,
                    format!("hard constraint '{}' has a priority level", name.name),
                    span,
                    "a hard constraint is always level 0",
                )
                .with_help("remove `priority`, or drop `hard` to make the constraint soft"),
            );
            return Err(());
        }
        let x = self.const_finite(e, "a priority level")?;
        if x.fract() != 0.0 || !(0.0..=1e6).contains(&x) {
            self.err(
                Diagnostic::new(
                    Code::BadValue,
                    format!("a priority level must be a whole number 1, 2, 3, …, found {x}"),
                    e.span,
                    "not a level",
                )
                .with_note("1 is the default soft level; 2, 3, … are lower levels"),
            );
            return Err(());
        }
        if x == 0.0 {
            self.err(
                Diagnostic::new(
                    Code::BadValue,
                    format!("soft constraint '{}' cannot be at priority 0", name.name),
                    e.span,
                    "level 0 is the hard constraints",
                )
                .with_help("write `hard` instead of `priority 0` (eTaSL's priorities 0 and 1)"),
            );
            return Err(());
        }
        Ok(x as u32)
    }

    /// Soft levels are numbered without gaps from 1: a gap is refused, with eTaSL's habit of
    /// `priority 2` for "soft" named in the help. Run once every constraint is checked.
    pub(super) fn check_priority_levels(&mut self) {
        let mut present: Vec<u32> = self
            .b
            .constraints
            .iter()
            .map(Constraint::level)
            .filter(|&l| l > 0)
            .collect();
        present.sort_unstable();
        present.dedup();
        let Some(missing) = (1..)
            .zip(&present)
            .find(|(want, l)| *want != **l)
            .map(|p| p.0)
        else {
            return;
        };
        let next = present[missing as usize - 1];
        let Some((cname, span)) = self
            .level_clauses
            .iter()
            .find(|(l, _, _)| *l == next)
            .map(|(_, n, s)| (n.clone(), *s))
        else {
            return;
        };
        let help = if missing == 1 {
            format!(
                "in eTaSL `priority 2` means soft; here soft is level 1, the default: remove \
                 `priority {next}`, or number the levels from 1"
            )
        } else {
            format!("number the levels without gaps: use `priority {missing}` here")
        };
        self.err(
            Diagnostic::new(
                Code::BadValue,
                format!(
                    "constraint '{cname}' is at priority {next} but no soft constraint is at \
                     priority {missing}"
                ),
                span,
                "levels skip one here",
            )
            .with_note("soft levels are 1 (the default), 2, 3, … without gaps; hard is level 0")
            .with_help(help),
        );
    }

    /// Step 2: the constrained expression(s). An array of scalars constrains each element:
    /// one scalar constraint per element, named `name[i]`, sharing gain, weight and priority
    /// (eTaSL users write a loop).
    fn constrained(&mut self, kind: &ConstraintKindAst, kind_span: Span) -> R<Constrained> {
        let (main, model) = match kind {
            ConstraintKindAst::Error(e) | ConstraintKindAst::Velocity(e) => (e, None),
            ConstraintKindAst::Measurement { model, measured }
            | ConstraintKindAst::Wrench {
                frame: model,
                measured,
            } => (measured, Some(model)),
        };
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
                            Code::Shape,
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
        Ok(Constrained {
            mains,
            models,
            is_array,
            ty,
        })
    }

    /// Step 3: the gain K, which error and measurement constraints need and velocity
    /// constraints must not have.
    fn constraint_gain(
        &mut self,
        name: &Ident,
        kind: &ConstraintKindAst,
        kind_span: Span,
        gain: Option<(&Expr, Span)>,
    ) -> R<Option<f64>> {
        let ckind_name = match kind {
            ConstraintKindAst::Error(_) => "error",
            ConstraintKindAst::Velocity(_) => "velocity",
            ConstraintKindAst::Measurement { .. } => "measurement",
            ConstraintKindAst::Wrench { .. } => "wrench",
        };
        let mut ok = true;
        let needs_gain = !matches!(kind, ConstraintKindAst::Velocity(_));
        let gain_value = match (gain, needs_gain) {
            (Some((g, _)), true) => match self.const_finite(g, "a gain") {
                Ok(k) if k > 0.0 => Some(k),
                Ok(k) => {
                    self.err(
                        Diagnostic::new(
                            Code::BadValue,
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
                        Code::MissingGain,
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
                        Code::Conflict,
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

        if !ok {
            return Err(());
        }
        if needs_gain {
            Ok(Some(gain_value.ok_or(())?))
        } else {
            Ok(None)
        }
    }

    /// Step 4: the weight, a scalar expression (1 if not given); a hard constraint has none.
    fn constraint_weight(
        &mut self,
        name: &Ident,
        priority: Priority,
        weight: Option<(&Expr, Span)>,
    ) -> R<Scalar> {
        let mut ok = true;
        let weight_expr = match weight {
            Some((w, sp)) => {
                if priority == Priority::Hard {
                    self.err(
                        Diagnostic::new(
                            Code::Conflict,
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
                                        Code::BadValue,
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
                            Code::TypeMismatch,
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
            None => self.b.graph.constant(1.0),
        };

        if !ok {
            return Err(());
        }
        Ok(weight_expr)
    }

    /// Step 5: the target of each element: an equality target, a band, or zero.
    fn constraint_targets(
        &mut self,
        name: &Ident,
        kind: &ConstraintKindAst,
        kind_span: Span,
        clauses: &Clauses<'_>,
        constrained: &Constrained,
    ) -> R<Vec<Target>> {
        let (eq, lo, hi) = (clauses.eq, clauses.lo, clauses.hi);
        let (is_array, ty) = (constrained.is_array, constrained.ty);
        let n = constrained.mains.len();
        // Rows of each element, and of the whole constraint.
        let rows = ty.tangent_len();
        let all_rows = rows * n;
        let targets: Vec<Target> = match (eq, lo.is_some() || hi.is_some()) {
            (Some(t), true) => {
                self.err(
                    Diagnostic::new(
                        Code::Conflict,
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
                            Code::TypeMismatch,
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
                                Code::EmptyBand,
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
        Ok(targets)
    }

    /// Step 6: one [`Constraint`] per element. The one place constraints are built.
    #[allow(clippy::too_many_arguments)]
    fn emit_constraints(
        &mut self,
        name: &Ident,
        kind: &ConstraintKindAst,
        constrained: &Constrained,
        gain: Option<f64>,
        weight_expr: Scalar,
        priority: Priority,
        (level, level_span): (u32, Option<Span>),
        targets: Vec<Target>,
    ) -> R<()> {
        if let Some(span) = level_span {
            self.level_clauses.push((level, name.name.clone(), span));
        }
        let Constrained {
            mains,
            models,
            is_array,
            ..
        } = constrained;
        let is_array = *is_array;
        for (k, (main_tv, target)) in mains.iter().zip(targets).enumerate() {
            let ckind = match (kind, gain) {
                (ConstraintKindAst::Velocity(_), _) => ConstraintKind::Velocity { expr: main_tv.e },
                (ConstraintKindAst::Error(_), Some(gain)) => ConstraintKind::Error {
                    expr: main_tv.e,
                    gain,
                },
                (
                    ConstraintKindAst::Measurement { .. } | ConstraintKindAst::Wrench { .. },
                    Some(gain),
                ) => ConstraintKind::Measurement {
                    model: models.as_ref().ok_or(())?[k].e,
                    measurement: main_tv.e,
                    gain,
                },
                _ => return Err(()),
            };
            let cname = if is_array {
                format!("{}[{k}]", name.name)
            } else {
                name.name.clone()
            };
            // The checker's own checks above give the precise spans; the task's constructor
            // is the one authority, and whatever it still refuses is reported here.
            let built = make_constraint(cname, ckind, target, priority, weight_expr, level);
            self.push_constraint(built, name.span)?;
        }
        Ok(())
    }

    /// The elements a constraint applies to: one value, or each scalar of an array (`true`).
    pub(super) fn eval_elements(&mut self, e: &Expr) -> R<(Vec<Tv>, bool)> {
        match self.eval(e)? {
            Val::Array(a) => Ok((a, true)),
            Val::Expr(tv) => Ok((vec![tv], false)),
            other => self.not_a_value(&other, e.span),
        }
    }

    /// Equality targets of an array constraint of `n` scalars: an array of `n` scalars, or one
    /// scalar for every element.
    pub(super) fn array_targets(&mut self, t: &Expr, n: usize) -> R<Vec<Target>> {
        match self.eval(t)? {
            Val::Array(b) if b.len() == n => {
                Ok(b.into_iter().map(|tv| Target::Equal(tv.e)).collect())
            }
            Val::Expr(tv) if tv.e.ty() == Type::Scalar => Ok(vec![Target::Equal(tv.e); n]),
            Val::Poison => Err(()),
            other => {
                self.err(
                    Diagnostic::new(Code::TypeMismatch,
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

    /// A band value: a constant scalar for every row, or an array with one entry per row.
    pub(super) fn band(&mut self, e: &Expr, rows: usize, what: &str) -> R<Vec<Option<f64>>> {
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
                    Code::NotConstant,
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
                            Code::Shape,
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
                    Code::TypeMismatch,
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
                Code::BadValue,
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
}

/// The axes of a wrench constraint, in the order of K_x and of the task-frame wrench rows:
/// forces along x, y, z, then torques about x, y, z (all task-frame axes).
pub(crate) const WRENCH_AXES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// The checked wrench-only clauses of a wrench constraint.
struct WrenchClauses {
    /// K_x diagonal.
    stiffness: [f64; 6],
    /// The frame the sensor reports in (`None`: the task frame).
    sensor: Option<crate::expr::Frame>,
    /// Controlled axes, indices into [`WRENCH_AXES`].
    axes: Vec<usize>,
    /// Tool mass and centre of mass (sensor frame).
    tool: Option<(f64, crate::expr::Vector)>,
    /// `tare`: `Some(None)` at start only, `Some(Some(event))` also on each firing of event.
    tare: Option<Option<String>>,
}

impl Checker<'_> {
    /// `constraint c: wrench T measured u = u_f stiffness K gain k weight w ...`: seed 002
    /// constraint 4 elaborated onto one measurement constraint (eq. 13) per controlled axis.
    fn wrench_constraint_decl(
        &mut self,
        name: &Ident,
        frame: &Expr,
        measured: &Expr,
        kind_span: Span,
        clauses: &[Spanned<Clause>],
    ) -> R<()> {
        let kind = ConstraintKindAst::Wrench {
            frame: frame.clone(),
            measured: measured.clone(),
        };
        let (common, mut ok) = self.constraint_clauses(name, clauses);
        if let Some(span) = common.level.1 {
            self.level_clauses
                .push((common.level.0, name.name.clone(), span));
        }
        if let Some(e) = common.lo.or(common.hi) {
            self.err(
                Diagnostic::new(
                    Code::Conflict,
                    format!("wrench constraint '{}' takes no band", name.name),
                    e.span,
                    "a wrench target is `= u_f`",
                )
                .with_help("for a force window, bound the measured force with a monitor"),
            );
            ok = false;
        }
        let task_frame = self.typed(frame, Type::Frame, "the task frame of a wrench constraint");
        let u = self.typed(measured, Type::Wrench, "the measured wrench");
        let wrench = self.wrench_clauses(name, kind_span, clauses);
        let gain = self.constraint_gain(name, &kind, kind_span, common.gain);
        let weight = self.constraint_weight(name, common.priority, common.weight);
        let target = match common.eq {
            Some(t) => self
                .typed(t, Type::Wrench, "the target wrench u_f")
                .map(Some),
            None => Ok(None),
        };
        let (task_frame, u, wrench, gain, weight, target) =
            (task_frame?, u?, wrench?, gain?, weight?, target?);
        if !ok {
            return Err(());
        }
        let gain = gain.ok_or(())?;
        let (AnyExpr::Frame(t_frame), AnyExpr::Wrench(u)) = (task_frame, u) else {
            return Err(());
        };
        let g = &mut self.b.graph;
        let u_task = task_frame_wrench(g, t_frame, u, &wrench);
        let u_f = match target {
            Some(AnyExpr::Wrench(w)) => w,
            _ => {
                let z = g.const_vector(nalgebra::Vector3::zeros());
                g.wrench(z, z)
            }
        };
        // m₄ (eq. 18): displacement from the instantaneously coinciding frame T_c, task axes.
        let t_c = g.make_constant(t_frame.into());
        let AnyExpr::Frame(t_c) = t_c else {
            return Err(());
        };
        let (r_c, p_c) = (g.frame_rotation(t_c), g.frame_origin(t_c));
        let r_c_inv = g.rot_inverse(r_c);
        let (r, p) = (g.frame_rotation(t_frame), g.frame_origin(t_frame));
        let dp = g.vsub(p, p_c);
        let m_lin = g.rot_apply(r_c_inv, dp);
        let dr = g.rot_compose(r_c_inv, r);
        let m_rot = g.rotvec(dr);
        let parts =
            |g: &mut ExprGraph, w: crate::expr::Wrench| (g.wrench_force(w), g.wrench_torque(w));
        let (u_force, u_torque) = parts(g, u_task);
        let (f_force, f_torque) = parts(g, u_f);
        let mut built = Vec::new();
        for &axis in &wrench.axes {
            let (m, uv, fv, i) = if axis < 3 {
                (m_lin, u_force, f_force, axis)
            } else {
                (m_rot, u_torque, f_torque, axis - 3)
            };
            // h₄ = −K_x⁻¹ u and h₄* = −K_x⁻¹ u_f (eq. 19), one row per axis.
            let minus_inv_k = g.constant(-1.0 / wrench.stiffness[axis]);
            let m_i = g.coord(m, i);
            let u_i = g.coord(uv, i);
            let f_i = g.coord(fv, i);
            let h = g.mul(minus_inv_k, u_i);
            let h_star = g.mul(minus_inv_k, f_i);
            built.push((axis, m_i, h, h_star));
        }
        for (axis, m_i, h, h_star) in built {
            let cname = format!("{}[{}]", name.name, WRENCH_AXES[axis]);
            let kind = ConstraintKind::Measurement {
                model: m_i.into(),
                measurement: h.into(),
                gain,
            };
            let built = make_constraint(
                cname,
                kind,
                Target::Equal(h_star.into()),
                common.priority,
                weight,
                common.level.0,
            );
            self.push_constraint(built, name.span)?;
        }
        Ok(())
    }

    /// An expression of type `want`, or a type-mismatch diagnostic naming `what`.
    fn typed(&mut self, e: &Expr, want: Type, what: &str) -> R<AnyExpr> {
        let tv = self.eval_tv(e)?;
        if tv.e.ty() != want {
            self.err(Diagnostic::new(
                Code::TypeMismatch,
                format!(
                    "{what} must be {}, found {}",
                    article(want),
                    article(tv.e.ty())
                ),
                e.span,
                format!("this is {}", article(tv.e.ty())),
            ));
            return Err(());
        }
        Ok(tv.e)
    }

    /// The stiffness, sensor frame, axes, tool and tare clauses of a wrench constraint.
    fn wrench_clauses(
        &mut self,
        name: &Ident,
        kind_span: Span,
        clauses: &[Spanned<Clause>],
    ) -> R<WrenchClauses> {
        let mut ok = true;
        let (mut stiffness, mut sensor, mut axes, mut tool, mut tare) =
            (None, None, None, None, None);
        for c in clauses {
            match &c.node {
                Clause::Stiffness(e) => match self.stiffness(e) {
                    Ok(k) => stiffness = Some(k),
                    Err(()) => ok = false,
                },
                Clause::SensorFrame(e) => {
                    match self.typed(e, Type::Frame, "the sensor frame (`in`)") {
                        Ok(AnyExpr::Frame(f)) => sensor = Some(f),
                        _ => ok = false,
                    }
                }
                Clause::Axes(names) => match self.wrench_axes(names, c.span) {
                    Ok(a) => axes = Some(a),
                    Err(()) => ok = false,
                },
                Clause::Tool { mass, com } => match self.tool(mass, com) {
                    Ok(t) => tool = Some(t),
                    Err(()) => ok = false,
                },
                Clause::Tare(on) => {
                    if let Some(event) = on {
                        self.tare_events.push(event.clone());
                    }
                    tare = Some(on.as_ref().map(|e| e.name.clone()));
                }
                _ => {}
            }
        }
        if stiffness.is_none() && ok {
            self.err(
                Diagnostic::new(
                    Code::MissingGain,
                    format!("wrench constraint '{}' needs a stiffness", name.name),
                    kind_span,
                    "add `stiffness [kpx, kpy, kpz, kdx, kdy, kdz]`",
                )
                .with_note("K_x of eq. (19): N/m for forces, N·m/rad for torques"),
            );
            ok = false;
        }
        if !ok {
            return Err(());
        }
        Ok(WrenchClauses {
            stiffness: stiffness.ok_or(())?,
            sensor,
            axes: axes.unwrap_or_else(|| (0..6).collect()),
            tool,
            tare,
        })
    }

    /// K_x: six positive finite constants.
    fn stiffness(&mut self, e: &Expr) -> R<[f64; 6]> {
        let vals = match self.eval(e)? {
            Val::Array(a) if a.len() == 6 => a,
            Val::Poison => return Err(()),
            other => {
                self.err(
                    Diagnostic::new(
                        Code::Shape,
                        format!(
                            "the stiffness must be an array of 6 scalars, found {}",
                            other.describe()
                        ),
                        e.span,
                        "expected [kpx, kpy, kpz, kdx, kdy, kdz]",
                    )
                    .with_note("K_x = diag(kp, kδ) of eq. (19): one entry per task-frame axis"),
                );
                return Err(());
            }
        };
        let mut k = [0.0; 6];
        for (i, tv) in vals.into_iter().enumerate() {
            let v = self.const_value(tv, e.span, "the stiffness")?;
            let x = v.as_scalar().unwrap_or(f64::NAN);
            if !(x.is_finite() && x > 0.0) {
                self.err(
                    Diagnostic::new(
                        Code::BadValue,
                        format!(
                            "stiffness entry {i} ({}) must be positive and finite, found {x}",
                            WRENCH_AXES[i]
                        ),
                        e.span,
                        "not a positive stiffness",
                    )
                    .with_help("a free axis is left out with `axes [...]`, not a zero stiffness"),
                );
                return Err(());
            }
            k[i] = x;
        }
        Ok(k)
    }

    /// `axes [z, rx]`: indices into [`WRENCH_AXES`], each named once.
    fn wrench_axes(&mut self, names: &[Ident], span: Span) -> R<Vec<usize>> {
        if names.is_empty() {
            self.err(Diagnostic::new(
                Code::BadValue,
                "a wrench constraint controls at least one axis",
                span,
                "no axis",
            ));
            return Err(());
        }
        let mut out = Vec::new();
        for n in names {
            match WRENCH_AXES.iter().position(|a| *a == n.name) {
                Some(i) if out.contains(&i) => {
                    self.err(Diagnostic::new(
                        Code::Duplicate,
                        format!("axis '{}' is given twice", n.name),
                        n.span,
                        "given again here",
                    ));
                    return Err(());
                }
                Some(i) => out.push(i),
                None => {
                    self.err(
                        Diagnostic::new(
                            Code::UnknownName,
                            format!("unknown wrench axis '{}'", n.name),
                            n.span,
                            "not an axis",
                        )
                        .with_help_opt(did_you_mean(&n.name, WRENCH_AXES))
                        .with_note("axes: x, y, z (forces), rx, ry, rz (torques), task frame"),
                    );
                    return Err(());
                }
            }
        }
        out.sort_unstable();
        Ok(out)
    }

    /// `tool mass M com c`: M a constant ≥ 0 (kg), c a constant vector or array of 3 (m).
    fn tool(&mut self, mass: &Expr, com: &Expr) -> R<(f64, crate::expr::Vector)> {
        let m = self.const_finite(mass, "the tool mass");
        let c = match self.eval(com)? {
            Val::Array(a) if a.len() == 3 && a.iter().all(|tv| tv.konst) => {
                let s: Vec<Scalar> = a.iter().filter_map(|tv| tv.e.as_scalar()).collect();
                if s.len() == 3 {
                    Ok(self.b.graph.vector(s[0], s[1], s[2]))
                } else {
                    Err(())
                }
            }
            Val::Expr(tv) if tv.e.ty() == Type::Vector && tv.konst => match tv.e {
                AnyExpr::Vector(v) => Ok(v),
                _ => Err(()),
            },
            Val::Poison => return Err(()),
            other => {
                self.err(Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "the tool's centre of mass must be a constant vector or [x, y, z], found {}",
                        other.describe()
                    ),
                    com.span,
                    "expected [x, y, z] in the sensor frame (m)",
                ));
                return Err(());
            }
        };
        let m = m?;
        if m < 0.0 {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("the tool mass must not be negative, found {m}"),
                mass.span,
                "negative mass",
            ));
            return Err(());
        }
        Ok((m, c?))
    }
}

/// The measured wrench as constraint 4 uses it: gravity-compensated, tared, moved to the
/// task frame's origin and expressed in task-frame axes.
///
/// With the sensor frame S = (R_s, p_s) and the task frame T = (R_t, p_t) from the robot's
/// kinematics (base axes), and u_s = (f_s, m_s) the reading in S axes about p_s:
/// - tool compensation: f_g = R_sᵀ (0, 0, −M g), u_s −= (f_g, c × f_g);
/// - tare: u_s −= the compensated reading at the first tick (taken again after each firing
///   of the event of `tare on EVENT`);
/// - base axes: (R_s f_s, R_s m_s); moved to p_t: m += f × (p_t − p_s);
/// - task axes: (R_tᵀ f, R_tᵀ m).
fn task_frame_wrench(
    g: &mut ExprGraph,
    task: crate::expr::Frame,
    u: crate::expr::Wrench,
    w: &WrenchClauses,
) -> crate::expr::Wrench {
    let sensor = w.sensor.unwrap_or(task);
    let r_s = g.frame_rotation(sensor);
    let mut u = u;
    if let Some((mass, com)) = w.tool {
        let mass = g.constant(mass);
        let u_g = builtins::tool_weight(g, sensor, mass, com);
        let (f_g, m_g) = (g.wrench_force(u_g), g.wrench_torque(u_g));
        let (f, m) = (g.wrench_force(u), g.wrench_torque(u));
        let f = g.vsub(f, f_g);
        let m = g.vsub(m, m_g);
        u = g.wrench(f, m);
    }
    if let Some(on) = &w.tare {
        let latched = match on {
            None => g.initial_value(u.into()),
            Some(event) => g.latched_on(u.into(), event),
        };
        let AnyExpr::Wrench(u0) = latched else {
            unreachable!("a latch keeps the type")
        };
        let (f, m) = (g.wrench_force(u), g.wrench_torque(u));
        let (f0, m0) = (g.wrench_force(u0), g.wrench_torque(u0));
        let f = g.vsub(f, f0);
        let m = g.vsub(m, m0);
        u = g.wrench(f, m);
    }
    let u_base = g.wrench_rotate(r_s, u);
    let (p_s, p_t) = (g.frame_origin(sensor), g.frame_origin(task));
    let d = g.vsub(p_t, p_s);
    let u_moved = g.wrench_ref_point(u_base, d);
    let r_t = g.frame_rotation(task);
    let r_t_inv = g.rot_inverse(r_t);
    g.wrench_rotate(r_t_inv, u_moved)
}

impl Checker<'_> {
    /// Every `tare on EVENT` names an event some monitor writes.
    pub(super) fn check_tare_events(&mut self) {
        let events: Vec<String> = self
            .b
            .monitors
            .iter()
            .filter_map(|m| match &m.action {
                crate::task::MonitorAction::Event(e) => Some(e.clone()),
                crate::task::MonitorAction::Exit => None,
            })
            .collect();
        for ev in std::mem::take(&mut self.tare_events) {
            if events.contains(&ev.name) {
                continue;
            }
            let help = crate::lang::diagnostic::did_you_mean(&ev.name, events.iter().map(String::as_str))
                .unwrap_or_else(|| {
                    format!(
                        "declare a monitor that writes it, e.g. `monitor {0}: f.force.z > 5 => event {0}`",
                        ev.name
                    )
                });
            let note = if events.is_empty() {
                "the task's monitors write no events".to_string()
            } else {
                format!("events: {}", events.join(", "))
            };
            self.err(
                Diagnostic::new(
                    Code::UnknownName,
                    format!(
                        "`tare on {}`: no monitor writes the event '{}'",
                        ev.name, ev.name
                    ),
                    ev.span,
                    "the tare is taken again when this event fires",
                )
                .with_help(help)
                .with_note(note),
            );
        }
    }

    /// `environment plane|box ... stiffness k friction mu touching "link" radius r sensor ch in
    /// "link"`: one obstacle. The first declaration names what touches and what measures; later
    /// ones add obstacles and may repeat the same.
    pub(super) fn environment_decl(
        &mut self,
        span: Span,
        shape: &EnvShapeAst,
        clauses: &[Spanned<EnvClause>],
    ) -> R<()> {
        use crate::task::environment::{ContactSetup, Obstacle};
        self.environment_robot(span)?;
        let (mut stiffness, mut friction, mut touching, mut sensor) = (None, 0.0, None, None);
        for c in clauses {
            match &c.node {
                EnvClause::Stiffness(e) => {
                    stiffness = Some(self.const_positive(e, "the stiffness")?)
                }
                EnvClause::Friction(e) => {
                    let mu = self.const_finite(e, "the friction coefficient")?;
                    if mu < 0.0 {
                        self.err(Diagnostic::new(
                            Code::BadValue,
                            format!("the friction coefficient must not be negative, found {mu}"),
                            e.span,
                            "negative",
                        ));
                        return Err(());
                    }
                    friction = mu;
                }
                EnvClause::Touching { link, radius } => {
                    self.environment_link(link)?;
                    let r = match radius {
                        Some(e) => self.const_finite(e, "the contact radius")?,
                        None => 0.0,
                    };
                    touching = Some((link.0.clone(), r));
                }
                EnvClause::Sensor {
                    channel,
                    link,
                    tool,
                } => {
                    let wrench_input =
                        self.b
                            .inputs
                            .iter()
                            .find(|(n, _)| *n == channel.name)
                            .map(|(_, id)| {
                                self.b.graph.inputs()[id.index()].default.ty() == Type::Wrench
                            });
                    if wrench_input != Some(true) {
                        self.err(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                format!("'{}' is not a wrench input", channel.name),
                                channel.span,
                                "the sensor feeds a wrench input",
                            )
                            .with_help(format!("declare `input {}: wrench`", channel.name)),
                        );
                        return Err(());
                    }
                    if let Some(l) = link {
                        self.environment_link(l)?;
                    }
                    let tool = match tool {
                        Some((m, com)) => {
                            let mass = self.const_finite(m, "the tool mass")?;
                            let c = self.const_vector3(com, "the tool's centre of mass")?;
                            Some((mass, c))
                        }
                        None => None,
                    };
                    sensor = Some((
                        channel.name.clone(),
                        link.as_ref().map(|l| l.0.clone()),
                        tool,
                    ));
                }
            }
        }
        let Some(stiffness) = stiffness else {
            self.err(Diagnostic::new(
                Code::MissingGain,
                "an environment obstacle needs a stiffness",
                span,
                "add `stiffness k_e` (N/m)",
            ));
            return Err(());
        };
        let made = match shape {
            EnvShapeAst::Plane { normal, offset } => {
                let n = self.const_vector3(normal, "the plane normal")?;
                let d = self.const_finite(offset, "the plane offset")?;
                Obstacle::plane(n, d, stiffness, friction)
            }
            EnvShapeAst::Box { center, size } => {
                let c = self.const_vector3(center, "the box centre")?;
                let s = self.const_vector3(size, "the box size")?;
                Obstacle::cuboid(c, s / 2.0, stiffness, friction)
            }
        };
        let obstacle = match made {
            Ok(o) => o,
            Err(e) => {
                self.err(Diagnostic::new(
                    Code::BadValue,
                    e.to_string(),
                    span,
                    "invalid obstacle",
                ));
                return Err(());
            }
        };
        match (&self.b.environment, touching, sensor) {
            (Some(_), None, None) => self.b.declare_obstacle(obstacle, None),
            (None, Some((link, radius)), Some((channel, sensor_link, tool))) => {
                let setup = ContactSetup {
                    sensor_link: sensor_link.unwrap_or_else(|| link.clone()),
                    touching_link: link,
                    offset: nalgebra::Vector3::zeros(),
                    radius,
                    channel,
                    tool,
                };
                self.b.declare_obstacle(obstacle, Some(setup));
            }
            (None, _, _) => {
                self.err(
                    Diagnostic::new(
                        Code::MissingGain,
                        "the first environment obstacle must say what touches it and what measures",
                        span,
                        "add `touching \"link\" sensor CHANNEL`",
                    )
                    .with_help("e.g. `touching \"tcp\" radius 0.005 sensor ft in \"tool0\"`"),
                );
                return Err(());
            }
            (Some(_), _, _) => {
                self.err(Diagnostic::new(
                    Code::Duplicate,
                    "touching and sensor are given on the first environment obstacle only",
                    span,
                    "remove them here",
                ));
                return Err(());
            }
        }
        Ok(())
    }

    /// The simulated contact (src/contact) moves one robot whose URDF root is the world
    /// origin: refuse an environment in a task with several robots or a `base`.
    fn environment_robot(&mut self, span: Span) -> R<()> {
        if self.robot_names.len() > 1 {
            let names = &self.robot_names;
            self.err(
                Diagnostic::new(
                    Code::Conflict,
                    format!(
                        "`environment` simulates contact for a task with one robot; this task declares {} ({})",
                        names.len(),
                        names.join(", ")
                    ),
                    span,
                    "with several robots",
                )
                .with_note("the built-in contact model moves a single arm; run the robots' contact on MuJoCo or a real robot"),
            );
            return Err(());
        }
        if let Some(r) = self.b.robots.first().filter(|r| r.base.is_some()) {
            let msg = format!(
                "`environment` needs the robot at the world origin, but '{}' has a `base`",
                r.name
            );
            self.err(
                Diagnostic::new(Code::Conflict, msg, span, "with a based robot").with_help(
                    "drop the `base` clause and give the obstacles in the robot's root frame",
                ),
            );
            return Err(());
        }
        Ok(())
    }

    /// A link named by `environment` must be a link of the task's robot.
    fn environment_link(&mut self, (name, span): &(String, Span)) -> R<()> {
        let Some(robot) = self.b.robots.first() else {
            self.err(Diagnostic::new(
                Code::UnknownLink,
                format!("`environment` names the link '{name}' but the task declares no robot"),
                *span,
                "declare `robot NAME = urdf(\"FILE\")` first",
            ));
            return Err(());
        };
        if robot.binding.link_frame(name).is_some() {
            return Ok(());
        }
        let links = robot.binding.link_names();
        let d = Diagnostic::new(
            Code::UnknownLink,
            format!("unknown link '{name}' in {}", robot.path),
            *span,
            "no such link",
        )
        .with_help_opt(crate::lang::diagnostic::did_you_mean(
            name,
            links.iter().map(|l| l.as_str()),
        ));
        self.err(d);
        Err(())
    }

    /// A constant vector, or an array of three constant scalars.
    fn const_vector3(&mut self, e: &Expr, what: &str) -> R<nalgebra::Vector3<f64>> {
        let v = match self.eval(e)? {
            Val::Array(a) if a.len() == 3 => {
                let mut out = nalgebra::Vector3::zeros();
                for (i, tv) in a.into_iter().enumerate() {
                    out[i] = self
                        .const_value(tv, e.span, what)?
                        .as_scalar()
                        .unwrap_or(f64::NAN);
                }
                out
            }
            Val::Expr(tv) if tv.e.ty() == Type::Vector => {
                match self.const_value(tv, e.span, what)? {
                    Value::Vector(v) => v,
                    _ => return Err(()),
                }
            }
            Val::Poison => return Err(()),
            other => {
                self.err(Diagnostic::new(
                    Code::TypeMismatch,
                    format!(
                        "{what} must be a vector or [x, y, z], found {}",
                        other.describe()
                    ),
                    e.span,
                    "expected three numbers",
                ));
                return Err(());
            }
        };
        if v.iter().any(|x| !x.is_finite()) {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} must be finite"),
                e.span,
                "not finite",
            ));
            return Err(());
        }
        Ok(v)
    }
}

impl Checker<'_> {
    /// Keeps a constraint the task's constructor accepted; what it refused becomes a
    /// diagnostic at `span`.
    fn push_constraint(
        &mut self,
        built: Result<Constraint, crate::task::TaskError>,
        span: Span,
    ) -> R<()> {
        match built {
            Ok(c) => {
                self.b.constraints.push(c);
                Ok(())
            }
            Err(e) => {
                self.err(Diagnostic::new(
                    Code::BadValue,
                    e.to_string(),
                    span,
                    "invalid constraint",
                ));
                Err(())
            }
        }
    }
}
