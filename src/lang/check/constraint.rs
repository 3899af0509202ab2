//! Constraint declarations.

use super::*;

impl Checker<'_> {
    pub(super) fn constraint_decl(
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

        // Weight.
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

        // Target.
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
            self.constraints.push(Constraint {
                name: if is_array {
                    format!("{}[{k}]", name.name)
                } else {
                    name.name.clone()
                },
                kind: ckind,
                weight: weight_expr,
                priority,
                target,
            });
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
