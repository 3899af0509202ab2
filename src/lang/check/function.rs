//! User functions: `let f(a, b) = body`, expanded at each call.

use super::*;

impl Checker<'_> {
    pub(super) fn function_decl(&mut self, name: &Ident, params: &[Ident], body: &Expr) {
        if super::builtins::find(&name.name).is_some() {
            self.err(Diagnostic::new(
                Code::Reserved,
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
                    Code::Reserved,
                    format!("'{}' is a built-in name and cannot be a parameter", p.name),
                    p.span,
                    "choose another name",
                ));
                return;
            }
            if let Some(prev) = seen.insert(&p.name, p.span) {
                let col = crate::lang::diagnostic::line_col(self.source, prev.start).1;
                self.err(
                    Diagnostic::new(
                        Code::Duplicate,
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
    pub(super) fn call_user(&mut self, index: usize, span: Span, args: &[Expr]) -> R<Val> {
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
                    Code::Arity,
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
                    Code::Recursion,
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
                        Code::ExpansionLimit,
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
}
