//! Expressions: values, names, operators, fields, methods and calls.

use super::*;
use crate::task::builder::builtins::Param;
use crate::task::builder::ops;

impl Checker<'_> {
    /// An expression that must be a single value (not an array, string or robot).
    pub(super) fn eval_tv(&mut self, e: &Expr) -> R<Tv> {
        match self.eval(e)? {
            Val::Expr(tv) => Ok(tv),
            other => self.not_a_value(&other, e.span),
        }
    }

    /// The error for `found` where a single value is needed (nothing more for a poisoned name,
    /// whose definition already failed).
    pub(super) fn not_a_value<T>(&mut self, found: &Val, span: Span) -> R<T> {
        if matches!(found, Val::Poison) {
            return Err(());
        }
        let mut d = Diagnostic::new(
            Code::TypeMismatch,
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
    pub(super) fn expect(&mut self, e: &Expr, ty: Type) -> R<Tv> {
        let tv = self.eval_tv(e)?;
        if tv.e.ty() != ty {
            let mut d = Diagnostic::new(
                Code::TypeMismatch,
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

    pub(super) fn scalar(&mut self, e: &Expr) -> R<(Scalar, bool)> {
        let tv = self.expect(e, Type::Scalar)?;
        Ok((tv.e.as_scalar().ok_or(())?, tv.konst))
    }

    /// The value of `e`. The recursion follows the expression and every user function it
    /// expands, so its depth is bounded ([`MAX_EVAL_DEPTH`]) and the stack grows on demand.
    pub(super) fn eval(&mut self, e: &Expr) -> R<Val> {
        if self.eval_depth >= MAX_EVAL_DEPTH {
            if !self.eval_too_deep {
                self.eval_too_deep = true;
                self.err(
                    Diagnostic::new(
                        Code::TooDeep,
                        format!(
                            "this expression is nested more than {MAX_EVAL_DEPTH} levels deep, \
                             counting the user functions it calls"
                        ),
                        e.span,
                        "too deep here",
                    )
                    .with_help("split it into `let` steps, or flatten the chain of functions"),
                );
            }
            return Err(());
        }
        self.eval_depth += 1;
        let v = stacker::maybe_grow(STACK_RED_ZONE, STACK_GROWTH, || self.eval_node(e));
        self.eval_depth -= 1;
        v
    }

    fn eval_node(&mut self, e: &Expr) -> R<Val> {
        match &e.kind {
            ExprKind::Number(x) => {
                let c = self.b.graph.constant(*x);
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
                        Code::Shape,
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
                            Code::Index,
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
                        Code::Index,
                        format!("an array index must be a whole number, found {i}"),
                        index.span,
                        "not a whole number",
                    ));
                    return Err(());
                }
                if i < 0.0 || i >= items.len() as f64 {
                    self.err(
                        Diagnostic::new(
                            Code::Index,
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
                let Some(r) = ops::negate(&mut self.b.graph, tv.e) else {
                    let ty = tv.e.ty();
                    self.err(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("cannot negate {}", article(ty)),
                            e.span,
                            format!("this is {}", article(ty)),
                        )
                        .with_help("use inverse(...) for the inverse rotation or frame"),
                    );
                    return Err(());
                };
                Ok(with_konst(r, tv.konst))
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

    pub(super) fn name(&mut self, id: &Ident) -> R<Val> {
        match id.name.as_str() {
            "time" => {
                let t = self.b.graph.time();
                return Ok(Val::Expr(Tv {
                    e: t.into(),
                    konst: false,
                    var: None,
                }));
            }
            // Time since the active phase was entered: `time` less its value latched at
            // the entry (∂/∂t = 1); without phases, the time since the first tick.
            "phase_time" => {
                let since = self.b.phase_time();
                return Ok(Val::Expr(Tv {
                    e: since.into(),
                    konst: false,
                    var: None,
                }));
            }
            "pi" => return Ok(konst(self.b.graph.constant(std::f64::consts::PI).into())),
            "inf" => return Ok(konst(self.b.graph.constant(f64::INFINITY).into())),
            _ => {}
        }
        if let Some(b) = self.env.get(&id.name) {
            return match &b.val {
                Val::Poison => Err(()),
                v => Ok(v.clone()),
            };
        }
        let mut d = Diagnostic::new(
            Code::UnknownName,
            format!("unknown name '{}'", id.name),
            id.span,
            "not defined",
        );
        if builtins::find(&id.name).is_some() {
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

    pub(super) fn binary(&mut self, op: BinOp, op_span: Span, lhs: &Expr, rhs: &Expr) -> R<Val> {
        let a = self.eval_tv(lhs);
        let b = self.eval_tv(rhs);
        let (a, b) = (a?, b?);
        let k = a.konst && b.konst;
        let r = ops::binary(&mut self.b.graph, op, a.e, b.e);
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
                    Code::TypeMismatch,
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

    pub(super) fn field(&mut self, base: &Expr, field: &Ident) -> R<Val> {
        // `arm.joints` (or `arm.frame`) without the call: say how to write it.
        if let ExprKind::Name(id) = &base.kind {
            if let Some(Binding {
                val: Val::Robot(_), ..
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
                        Code::UnknownField,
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
        let f = field.name.as_str();
        let ty = tv.e.ty();
        if let Some(b) = builtins::field(ty, f) {
            let r = (b.build)(&mut self.b.graph, &[tv.e]).ok_or(())?;
            return Ok(with_konst(r, k));
        }
        let valid = builtins::fields(ty);
        let mut d = Diagnostic::new(
            Code::UnknownField,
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
                .with_help_opt(
                    builtins::field_synonym(ty, f)
                        .filter(|s| valid.contains(s))
                        .map(|s| format!("tasl calls it '{s}': write .{s}"))
                        .or_else(|| did_you_mean(f, valid.iter().copied())),
                );
        }
        self.err(d);
        Err(())
    }

    pub(super) fn call(&mut self, span: Span, func: &Ident, args: &[Expr]) -> R<Val> {
        let name = func.name.as_str();
        if let Some(Binding {
            val: Val::Function(index),
            ..
        }) = self.env.get(name)
        {
            return self.call_user(*index, span, args);
        }
        if Self::is_proximity_function(name) {
            return self.proximity_call(span, func, args);
        }
        if name == "spline" {
            return self.spline_call(span, args);
        }
        let Some(builtin) = builtins::find(name) else {
            let mut d = Diagnostic::new(
                Code::UnknownFunction,
                format!("unknown function '{name}'"),
                func.span,
                "not a function",
            );
            if self.env.contains_key(name) {
                d = d.with_note(format!("'{name}' is a value, not a function"));
            } else if let Some(help) = builtins::etasl_name(name) {
                d = d.with_help(help);
            } else {
                d = d.with_help_opt(did_you_mean(name, builtins::names()));
            }
            self.err(d);
            return Err(());
        };
        let arity = builtin.params.len();
        if args.len() != arity {
            let s = if arity == 1 { "" } else { "s" };
            self.err(Diagnostic::new(
                Code::Arity,
                format!("{name} takes {arity} argument{s}, found {}", args.len()),
                span,
                format!("expected {}", builtin.signature()),
            ));
            return Err(());
        }
        // Every argument is evaluated (each error is reported) before the checks that relate
        // an argument to the set of types it accepts or to another argument.
        let mut tvs = Vec::with_capacity(arity);
        let mut failed = false;
        for (a, &(_, p)) in args.iter().zip(builtin.params) {
            let tv = match p {
                Param::Is(t) => self.expect(a, t),
                Param::Any | Param::OneOf(_) | Param::SameAs(_) => self.eval_tv(a),
            };
            match tv {
                Ok(tv) => tvs.push(tv),
                Err(()) => failed = true,
            }
        }
        if failed {
            return Err(());
        }
        for (i, &(_, p)) in builtin.params.iter().enumerate() {
            let ty = tvs[i].e.ty();
            match p {
                Param::OneOf(want) if !want.contains(&ty) => {
                    let want: Vec<String> = want.iter().map(|t| article(*t)).collect();
                    let help = builtin
                        .misuse
                        .filter(|(t, _)| *t == ty)
                        .map(|(_, h)| h.to_string());
                    self.err(
                        Diagnostic::new(
                            Code::TypeMismatch,
                            format!("expected {}, found {}", want.join(" or "), article(ty)),
                            args[i].span,
                            format!("this is {}", article(ty)),
                        )
                        .with_help_opt(help),
                    );
                    return Err(());
                }
                Param::SameAs(j) if tvs[j].e.ty() != ty => {
                    self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        format!(
                            "the branches of {name} differ: {} and {}",
                            article(tvs[j].e.ty()),
                            article(ty)
                        ),
                        args[j].span.join(args[i].span),
                        "both branches must have the same type",
                    ));
                    return Err(());
                }
                _ => {}
            }
        }
        let k = tvs.iter().all(|t| t.konst);
        let e: Vec<AnyExpr> = tvs.iter().map(|t| t.e).collect();
        // Inside a phase, `initial_value` is taken again each time the phase is entered.
        let r = match (builtin.name, self.phases.current, e.first()) {
            ("initial_value", Some(_), Some(&a)) => {
                self.b.graph.latched_on(a, crate::task::PHASE_ENTRY_EVENT)
            }
            _ => (builtin.build)(&mut self.b.graph, &e).ok_or(())?,
        };
        Ok(with_konst(r, k))
    }
}

/// How to get a `want` from a `have`, when a built-in does it.
fn conversion_hint(have: Type, want: Type) -> Option<&'static str> {
    builtins::conversion_hint(have, want)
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
