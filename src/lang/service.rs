//! What an editor asks of a task file, answered from its text: the diagnostics, what a name
//! under the cursor is (hover), and where it is declared (go to definition).
//!
//! `tasl lsp` speaks the Language Server Protocol over stdio on top of these; they know
//! nothing of the protocol, so the tests call them directly.

use super::ast::{
    Clause, ConstraintKindAst, Expr, ExprKind, Ident, MonitorCond, Span, Stmt, StmtKind, TaskFile,
    TransitionTrigger,
};
use super::diagnostic::Diagnostic;
use super::{load_source, parser};
use std::path::Path;

/// The diagnostics of `text` as the file `path` (errors, or the warnings of a task that
/// loads). Relative paths in the text resolve against `path`'s folder, as `tasl check` does.
pub fn diagnostics(path: &Path, text: &str) -> Vec<Diagnostic> {
    let base = path.parent().unwrap_or(Path::new("."));
    match load_source(path, text, base, &[]) {
        Ok(t) => t.warnings,
        Err(d) => d.items,
    }
}

/// The identifier around byte `at` (a cursor just after a name counts), with its span.
pub(crate) fn word_at(text: &str, at: usize) -> Option<(&str, Span)> {
    let is_word = |c: char| c.is_alphanumeric() || c == '_';
    let at = at.min(text.len());
    if !text.is_char_boundary(at) {
        return None;
    }
    let start = text[..at]
        .char_indices()
        .rev()
        .take_while(|&(_, c)| is_word(c))
        .last()
        .map_or(at, |(i, _)| i);
    let end = text[at..]
        .char_indices()
        .find(|&(_, c)| !is_word(c))
        .map_or(text.len(), |(i, _)| at + i);
    (start < end && !text[start..].starts_with(|c: char| c.is_ascii_digit()))
        .then(|| (&text[start..end], Span::new(start, end)))
}

/// A declaration of a name: what declares it and where the name is written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct Declaration {
    /// The declaring keyword (`let`, `param`, `feature`, `function`, …).
    pub kind: &'static str,
    /// The name's span in the declaration.
    pub span: Span,
    /// The declaration's whole text, for hover.
    pub text: String,
}

/// The declaration of `name` in `file` (parsed from `text`): the first one, as the checker
/// refuses a second. Declarations inside a phase body count, with the phase's index in
/// `file.stmts`.
fn declaration(file: &TaskFile, text: &str, name: &str) -> Option<(Declaration, Option<usize>)> {
    file.stmts
        .iter()
        .enumerate()
        .find_map(|(i, s)| match &s.kind {
            StmtKind::Phase { body, .. } => body
                .iter()
                .find_map(|b| declared(b, text, name))
                .map(|d| (d, Some(i))),
            _ => declared(s, text, name).map(|d| (d, None)),
        })
}

/// `s` as the declaration of `name`, if it is one.
fn declared(s: &Stmt, text: &str, name: &str) -> Option<Declaration> {
    let (kind, ident) = match &s.kind {
        StmtKind::Robot { name, .. } => ("robot", name),
        StmtKind::Model { name, .. } => ("model", name),
        StmtKind::Param { name, .. } => ("param", name),
        StmtKind::Const { name, .. } => ("const", name),
        StmtKind::Input { name, .. } => ("input", name),
        StmtKind::Feature { name, .. } => ("feature", name),
        StmtKind::Let { name, .. } => ("let", name),
        StmtKind::Function { name, .. } => ("function", name),
        StmtKind::Constraint { name, .. } => ("constraint", name),
        StmtKind::Monitor { name, .. } => ("monitor", name),
        StmtKind::Output { name, .. } => ("output", name),
        StmtKind::Phase { name, .. } => ("phase", name),
        _ => return None,
    };
    (ident.name == name).then(|| Declaration {
        kind,
        span: ident.span,
        text: text[s.span.start..s.span.end].trim().to_string(),
    })
}

/// The expressions written directly in `s` (not inside a function body, whose parameters
/// have no value outside a call).
fn stmt_exprs(s: &Stmt) -> Vec<&Expr> {
    let mut out: Vec<&Expr> = Vec::new();
    match &s.kind {
        StmtKind::Robot { base, initial, .. } => out.extend(base.iter().chain(initial.iter())),
        StmtKind::Param { value, .. }
        | StmtKind::Const { value, .. }
        | StmtKind::Let { value, .. }
        | StmtKind::Output { value, .. }
        | StmtKind::Duration { value } => out.push(value),
        StmtKind::Input { default, .. } => out.extend(default.iter()),
        StmtKind::Feature {
            size, init, weight, ..
        } => out.extend(size.iter().chain(init.iter()).chain(weight.iter())),
        StmtKind::Constraint { kind, clauses, .. } => {
            match kind {
                ConstraintKindAst::Error(e) | ConstraintKindAst::Velocity(e) => out.push(e),
                ConstraintKindAst::Measurement { model, measured } => {
                    out.extend([model, measured]);
                }
                ConstraintKindAst::Wrench { frame, measured } => out.extend([frame, measured]),
            }
            for c in clauses {
                match &c.node {
                    Clause::Equal(e)
                    | Clause::Lower(e)
                    | Clause::Upper(e)
                    | Clause::Gain(e)
                    | Clause::Weight(e)
                    | Clause::Level(e)
                    | Clause::Stiffness(e)
                    | Clause::SensorFrame(e) => out.push(e),
                    Clause::Tool { mass, com } => out.extend([mass, com]),
                    _ => {}
                }
            }
        }
        StmtKind::Bound {
            target,
            lower,
            upper,
        } => out.extend([target, lower, upper]),
        StmtKind::Monitor { expr, cond, .. } => {
            out.push(expr);
            out.extend(cond_exprs(cond));
        }
        StmtKind::Transition {
            trigger: TransitionTrigger::When { expr, cond },
            ..
        } => {
            out.push(expr);
            out.extend(cond_exprs(cond));
        }
        _ => {}
    }
    out
}

fn cond_exprs(c: &MonitorCond) -> Vec<&Expr> {
    match c {
        MonitorCond::Below(e) | MonitorCond::Above(e) => vec![e],
        MonitorCond::Outside(lo, hi) => vec![lo, hi],
    }
}

/// The direct subexpressions of `e`.
fn children(e: &Expr) -> Vec<&Expr> {
    match &e.kind {
        ExprKind::Number(_) | ExprKind::Str(_) | ExprKind::Name(_) => vec![],
        ExprKind::Call { args, .. } | ExprKind::Array(args) => args.iter().collect(),
        ExprKind::Method { recv, args, .. } => {
            std::iter::once(&**recv).chain(args.iter()).collect()
        }
        ExprKind::Field { base, .. } => vec![base],
        ExprKind::Index { base, index } => vec![base, index],
        ExprKind::Neg(a) => vec![a],
        ExprKind::Binary { lhs, rhs, .. } => vec![lhs, rhs],
    }
}

/// The smallest expression of `file` whose text holds byte `at`, with the index of the
/// phase it is written in.
fn expr_at(file: &TaskFile, at: usize) -> Option<(&Expr, Option<usize>)> {
    let holds = |e: &Expr| e.span.start <= at && at < e.span.end;
    let top = file.stmts.iter().enumerate().find_map(|(i, s)| {
        let (stmts, phase) = match &s.kind {
            StmtKind::Phase { body, .. } => (body.iter().collect::<Vec<_>>(), Some(i)),
            _ => (vec![s], None),
        };
        stmts
            .into_iter()
            .flat_map(stmt_exprs)
            .find(|e| holds(e))
            .map(|e| (e, phase))
    })?;
    let (mut e, phase) = top;
    while let Some(inner) = children(e).into_iter().find(|c| holds(c)) {
        e = inner;
    }
    Some((e, phase))
}

/// Where the name at byte `at` is declared, if it is a name the file declares.
pub fn definition(text: &str, at: usize) -> Option<Span> {
    let (name, _) = word_at(text, at)?;
    let file = parser::parse(text).ok()?;
    if on_accessor(&file, at) {
        return None;
    }
    declaration(&file, text, name).map(|(d, _)| d.span)
}

/// Whether byte `at` is on a field or method name (`tcp.origin`, `arm.frame`): a word
/// there names no declaration, even when a declaration has the same name.
fn on_accessor(file: &TaskFile, at: usize) -> bool {
    let on = |i: &Ident| i.span.start <= at && at <= i.span.end;
    expr_at(file, at).is_some_and(|(e, _)| match &e.kind {
        ExprKind::Field { field, .. } => on(field),
        ExprKind::Method { method, .. } => on(method),
        _ => false,
    })
}

/// What is at byte `at`, in markdown: for a declared name its declaration and type (the
/// type as the checker infers it); for a built-in function its signature and meaning; for
/// any other place inside an expression, that expression's type.
pub fn hover(path: &Path, text: &str, at: usize) -> Option<String> {
    let file = parser::parse(text).ok();
    let word = word_at(text, at).filter(|_| !file.as_ref().is_some_and(|f| on_accessor(f, at)));
    if let (Some(file), Some((name, _))) = (&file, word) {
        if let Some((d, phase)) = declaration(file, text, name) {
            let ty = match d.kind {
                "let" | "param" | "const" | "input" | "feature" | "output" => {
                    type_of(path, text, file, name, phase)
                }
                _ => None,
            };
            let head = match ty {
                Some(ty) => format!("**{name}**: `{ty}` ({})", d.kind),
                None => format!("**{name}** ({})", d.kind),
            };
            return Some(format!("{head}\n\n```tasl\n{}\n```", d.text));
        }
    }
    if let Some(b) = word.and_then(|(name, _)| builtin(name)) {
        return Some(b);
    }
    let file = file?;
    let (e, phase) = expr_at(&file, at)?;
    let written = text[e.span.start..e.span.end].trim();
    let ty = type_of(path, text, &file, written, phase)?;
    Some(format!("`{written}`: `{ty}`"))
}

/// The type of an expression written in the task (a name, or any expression text), as the
/// checker infers it: the task is checked once more with the expression recorded as an
/// output (inside the phase it is written in, if any), whose type the elaborated task knows.
fn type_of(
    path: &Path,
    text: &str,
    file: &TaskFile,
    written: &str,
    phase: Option<usize>,
) -> Option<String> {
    let probe = "__tasl_hover";
    let line = format!("\noutput {probe} = {written}\n");
    let probed = match phase.map(|i| file.stmts[i].span) {
        // Before the phase's closing brace, so its own lets are in scope.
        Some(span) if text[..span.end].ends_with('}') => {
            let close = span.end - 1;
            format!("{}{line}{}", &text[..close], &text[close..])
        }
        Some(_) => return None,
        None => format!("{text}{line}"),
    };
    let base = path.parent().unwrap_or(Path::new("."));
    let loaded = load_source(path, &probed, base, &[]).ok()?;
    let outputs: Vec<_> = loaded
        .task
        .outputs()
        .iter()
        .filter(|o| o.name == probe || o.name.starts_with(&format!("{probe}[")))
        .collect();
    match outputs.as_slice() {
        [] => None,
        [one] if one.name == probe => Some(one.expr.ty().to_string()),
        many => Some(format!("{}[{}]", many[0].expr.ty(), many.len())),
    }
}

/// A built-in function's row of the reference table, as hover text.
fn builtin(name: &str) -> Option<String> {
    let table = super::builtins_markdown();
    let row = table
        .lines()
        .find(|l| l.starts_with(&format!("| `{name}(")))?;
    let cells: Vec<&str> = row.trim_matches('|').split(" | ").map(str::trim).collect();
    match cells.as_slice() {
        [signature, args, result, meaning] => Some(format!(
            "{signature} → {result} (built-in)\n\narguments: {args}\n\n{meaning}"
        )),
        _ => Some(row.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "param k = 3\nfeature chi[2] = 0\nlet v = vector(k, 0, 1)\n\
                       let f(a) = 2 * a\nconstraint c: error chi[0] - f(k) gain k\n";

    #[test]
    fn words_are_found_around_the_cursor() {
        assert_eq!(word_at("let abc = 1", 5).map(|w| w.0), Some("abc"));
        assert_eq!(word_at("let abc = 1", 7).map(|w| w.0), Some("abc"));
        assert_eq!(word_at("let abc = 1", 10), None);
        assert_eq!(word_at("x = 12", 5), None);
    }

    #[test]
    fn definitions_point_at_the_declared_name() {
        let at = SRC.rfind("f(k)").unwrap();
        let span = definition(SRC, at).unwrap();
        assert_eq!(&SRC[span.start..span.end], "f");
        assert_eq!(span.start, SRC.find("f(a)").unwrap());
        assert_eq!(definition(SRC, SRC.find("error").unwrap()), None);
    }

    #[test]
    fn hover_gives_the_inferred_type_or_the_builtin() {
        let p = Path::new("case.task");
        let at = SRC.find("v =").unwrap();
        let h = hover(p, SRC, at).unwrap();
        assert!(h.starts_with("**v**: `vector` (let)"), "{h}");
        let h = hover(p, SRC, SRC.rfind("chi").unwrap()).unwrap();
        assert!(h.starts_with("**chi**: `scalar[2]` (feature)"), "{h}");
        let h = hover(p, SRC, SRC.find("vector(").unwrap()).unwrap();
        assert!(h.contains("built-in"), "{h}");
        assert!(hover(p, SRC, SRC.find("gain").unwrap()).is_none());
    }

    const PHASED: &str = "feature x = 0\nfeature y = 0\nphase a {\n    let d = vector(x, y, 0)\n    \
                          constraint c: error d.x - 1 gain 2\n}\ntransition a -> stop when x > 0.9\n";

    #[test]
    fn hover_sees_the_lets_of_a_phase() {
        let p = Path::new("case.task");
        let h = hover(p, PHASED, PHASED.rfind("d.x").unwrap()).unwrap();
        assert!(h.starts_with("**d**: `vector` (let)"), "{h}");
        let at = PHASED.find("d =").unwrap();
        assert_eq!(
            definition(PHASED, PHASED.rfind("d.x").unwrap())
                .unwrap()
                .start,
            at
        );
    }

    #[test]
    fn hover_between_names_gives_the_enclosing_expression_type() {
        let p = Path::new("case.task");
        // On the field accessor: `d.x` is a scalar, in the phase where `d` is declared.
        let h = hover(p, PHASED, PHASED.rfind(".x").unwrap() + 1).unwrap();
        assert_eq!(h, "`d.x`: `scalar`");
        // On an operator: the binary expression around it.
        let h = hover(p, PHASED, PHASED.find("- 1").unwrap()).unwrap();
        assert_eq!(h, "`d.x - 1`: `scalar`");
        // On `time`, a built-in constant no declaration names.
        let t = "feature x = 0\nconstraint c: error x - 0.1 * time gain 2\n";
        let h = hover(p, t, t.find("time").unwrap()).unwrap();
        assert_eq!(h, "`time`: `scalar`");
        // Not in an expression: nothing.
        assert!(hover(p, PHASED, PHASED.find("transition").unwrap()).is_none());
    }
}
