//! What an editor asks of a task file, answered from its text: the diagnostics, what a name
//! under the cursor is (hover), and where it is declared (go to definition).
//!
//! `tasl lsp` speaks the Language Server Protocol over stdio on top of these; they know
//! nothing of the protocol, so the tests call them directly.

use super::ast::{Span, StmtKind, TaskFile};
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
pub fn word_at(text: &str, at: usize) -> Option<(&str, Span)> {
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
pub struct Declaration {
    /// The declaring keyword (`let`, `param`, `feature`, `function`, …).
    pub kind: &'static str,
    /// The name's span in the declaration.
    pub span: Span,
    /// The declaration's whole text, for hover.
    pub text: String,
}

/// The declaration of `name` in `file` (parsed from `text`): the first one, as the checker
/// refuses a second.
fn declaration(file: &TaskFile, text: &str, name: &str) -> Option<Declaration> {
    file.stmts.iter().find_map(|s| {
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
            #[allow(unreachable_patterns)]
            _ => return None,
        };
        (ident.name == name).then(|| Declaration {
            kind,
            span: ident.span,
            text: text[s.span.start..s.span.end].trim().to_string(),
        })
    })
}

/// Where the name at byte `at` is declared, if it is a name the file declares.
pub fn definition(text: &str, at: usize) -> Option<Span> {
    let (name, _) = word_at(text, at)?;
    let file = parser::parse(text).ok()?;
    declaration(&file, text, name).map(|d| d.span)
}

/// What the name at byte `at` is, in markdown: its declaration and type for a declared name
/// (the type as the checker infers it), or the signature and meaning of a built-in function.
pub fn hover(path: &Path, text: &str, at: usize) -> Option<String> {
    let (name, _) = word_at(text, at)?;
    if let Some(d) = parser::parse(text)
        .ok()
        .and_then(|file| declaration(&file, text, name))
    {
        let ty = match d.kind {
            "let" | "param" | "const" | "input" | "feature" | "output" => type_of(path, text, name),
            _ => None,
        };
        let head = match ty {
            Some(ty) => format!("**{name}**: `{ty}` ({})", d.kind),
            None => format!("**{name}** ({})", d.kind),
        };
        return Some(format!("{head}\n\n```tasl\n{}\n```", d.text));
    }
    builtin(name)
}

/// The type of a named value, as the checker infers it: the task is checked once more with
/// the name recorded as an output, whose type the elaborated task knows.
fn type_of(path: &Path, text: &str, name: &str) -> Option<String> {
    let probe = "__tasl_hover";
    let probed = format!("{text}\noutput {probe} = {name}\n");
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
}
