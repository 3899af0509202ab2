//! Constraint declarations, in named steps: collect the clauses, evaluate what is
//! constrained, then the gain, the weight and the target, and emit one [`Constraint`] per
//! element.

use super::*;

/// The clauses of one constraint, each given at most once.
struct Clauses<'c> {
    eq: Option<&'c Expr>,
    lo: Option<&'c Expr>,
    hi: Option<&'c Expr>,
    gain: Option<(&'c Expr, Span)>,
    weight: Option<(&'c Expr, Span)>,
    priority: Priority,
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
            }
        }
        let clauses = Clauses {
            eq,
            lo,
            hi,
            gain,
            weight,
            priority: prio.map_or(Priority::Soft, |p| p.0),
        };
        (clauses, ok)
    }

    /// Step 2: the constrained expression(s). An array of scalars constrains each element:
    /// one scalar constraint per element, named `name[i]`, sharing gain, weight and priority
    /// (eTaSL users write a loop).
    fn constrained(&mut self, kind: &ConstraintKindAst, kind_span: Span) -> R<Constrained> {
        let (main, model) = match kind {
            ConstraintKindAst::Error(e) | ConstraintKindAst::Velocity(e) => (e, None),
            ConstraintKindAst::Measurement { model, measured } => (measured, Some(model)),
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
            None => self.graph.constant(1.0),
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
        targets: Vec<Target>,
    ) -> R<()> {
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
            // The checker's own checks above give the precise spans; the task's constructor
            // is the one authority, and whatever it still refuses is reported here.
            match Constraint::new(cname, ckind, target, priority, weight_expr) {
                Ok(c) => self.constraints.push(c),
                Err(e) => {
                    self.err(Diagnostic::new(
                        Code::BadValue,
                        e.to_string(),
                        name.span,
                        "invalid constraint",
                    ));
                    return Err(());
                }
            }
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
