//! Scopes and the environment: bindings, `define`, parameter overrides, and the constant
//! values that declarations need (sizes, gains, bands, defaults).

use super::*;

impl Checker<'_> {
    pub(super) fn check_overrides(&mut self) {
        for (name, _) in self.overrides {
            if !self.b.params.iter().any(|(p, _)| p == name) {
                let help = did_you_mean(name, self.b.params.iter().map(|(p, _)| p.as_str()));
                let mut d = Diagnostic::global(
                    Code::UnknownParameter,
                    format!("--set {name}=...: the task has no parameter '{name}'"),
                )
                .with_help_opt(help);
                if self.b.params.is_empty() {
                    d = d.with_note("the task declares no `param`");
                } else {
                    let names: Vec<&str> = self.b.params.iter().map(|(p, _)| p.as_str()).collect();
                    d = d.with_note(format!("parameters: {}", names.join(", ")));
                }
                self.err(d);
            }
        }
    }

    pub(super) fn define(&mut self, name: &Ident, val: Val) {
        if BUILTIN_NAMES.contains(&name.name.as_str()) {
            self.err(Diagnostic::new(
                Code::Reserved,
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
                    Code::Duplicate,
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

    pub(super) fn unique(
        map: &mut HashMap<String, Span>,
        name: &Ident,
        what: &str,
        source: &str,
    ) -> Option<Diagnostic> {
        if let Some(prev) = map.get(&name.name) {
            let line = crate::lang::diagnostic::line_col(source, prev.start).0;
            return Some(
                Diagnostic::new(
                    Code::Duplicate,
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

    /// The value of a constant expression, or an error saying why it is not constant.
    pub(super) fn const_value(&mut self, tv: Tv, span: Span, what: &str) -> R<Value> {
        if !tv.konst {
            self.err(
                Diagnostic::new(
                    Code::NotConstant,
                    format!("{what} must be a constant"),
                    span,
                    "this depends on variables, inputs or time",
                )
                .with_help("use numbers, `param`s and `const`s here"),
            );
            return Err(());
        }
        let mut ev = Evaluator::new(&self.b.graph, &[tv.e.id()]);
        ev.evaluate(&self.b.graph, 0.0);
        let v = ev.value(tv.e);
        if !v.is_finite() && tv.e.ty() != Type::Scalar {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} is not finite"),
                span,
                "this evaluates to NaN or infinity",
            ));
            return Err(());
        }
        Ok(v)
    }

    /// A constant scalar (may be ±inf, never NaN).
    pub(super) fn const_scalar(&mut self, e: &Expr, what: &str) -> R<f64> {
        let tv = self.expect(e, Type::Scalar)?;
        let v = self.const_value(tv, e.span, what)?;
        let x = v.as_scalar().unwrap_or(f64::NAN);
        if x.is_nan() {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} is not a number"),
                e.span,
                "this evaluates to NaN",
            ));
            return Err(());
        }
        Ok(x)
    }

    /// A constant finite scalar.
    pub(super) fn const_finite(&mut self, e: &Expr, what: &str) -> R<f64> {
        let x = self.const_scalar(e, what)?;
        if !x.is_finite() {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} must be finite"),
                e.span,
                "this is infinite",
            ));
            return Err(());
        }
        Ok(x)
    }

    pub(super) fn const_positive(&mut self, e: &Expr, what: &str) -> R<f64> {
        let x = self.const_finite(e, what)?;
        if x <= 0.0 {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} must be positive, found {x}"),
                e.span,
                "not positive",
            ));
            return Err(());
        }
        Ok(x)
    }

    /// A constant array of finite scalars (or one scalar, as a 1-array).
    pub(super) fn const_array(&mut self, e: &Expr, what: &str) -> R<Vec<f64>> {
        match self.eval(e)? {
            Val::Array(a) => {
                let mut out = Vec::with_capacity(a.len());
                for tv in a {
                    let v = self.const_value(tv, e.span, what)?;
                    out.push(v.as_scalar().unwrap_or(f64::NAN));
                }
                if out.iter().any(|x| !x.is_finite()) {
                    self.err(Diagnostic::new(
                        Code::BadValue,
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
                    Code::TypeMismatch,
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
}
