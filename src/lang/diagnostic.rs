//! Diagnostics of the task language: message, primary span with a label, notes and help,
//! rendered either plainly (files, CI) or graphically with miette.

use super::ast::Span;
use std::fmt;
use std::path::{Path, PathBuf};

/// One problem found in a task file.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// What is wrong, in the task author's terms.
    pub message: String,
    /// Where (absent for problems outside the file, e.g. a `--set` on the command line).
    pub span: Option<Span>,
    /// Text shown under the underlined span.
    pub label: String,
    /// Extra facts.
    pub notes: Vec<String>,
    /// A suggestion.
    pub help: Option<String>,
}

impl Diagnostic {
    /// An error at `span` with `label` under it.
    pub fn new(message: impl Into<String>, span: Span, label: impl Into<String>) -> Self {
        Diagnostic {
            message: message.into(),
            span: Some(span),
            label: label.into(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// An error not tied to a place in the file.
    pub fn global(message: impl Into<String>) -> Self {
        Diagnostic {
            message: message.into(),
            span: None,
            label: String::new(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// Adds a note.
    pub fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
    /// Sets the help text.
    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// Sets the help text if there is one.
    pub fn with_help_opt(mut self, help: Option<String>) -> Self {
        if help.is_some() {
            self.help = help;
        }
        self
    }
}

/// All problems found in one task file, with the source needed to show them.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    /// The task file as named by the caller.
    pub path: PathBuf,
    /// Its text (empty if it could not be read).
    pub source: String,
    /// The problems, in source order where they have a place.
    pub items: Vec<Diagnostic>,
}

impl Diagnostics {
    /// Diagnostics for `path` with text `source`.
    pub fn new(path: &Path, source: &str, items: Vec<Diagnostic>) -> Self {
        Diagnostics {
            path: path.to_path_buf(),
            source: source.to_string(),
            items,
        }
    }

    /// Number of problems.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True if there are none.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// 1-based line and column (in characters) of byte offset `at`.
    pub fn line_col(&self, at: usize) -> (usize, usize) {
        line_col(&self.source, at)
    }

    /// Renders every diagnostic with miette's graphical handler (unicode, colored or not),
    /// followed by a count line.
    pub fn render(&self, color: bool) -> String {
        use miette::{GraphicalReportHandler, GraphicalTheme};
        let theme = if color {
            GraphicalTheme::unicode()
        } else {
            GraphicalTheme::unicode_nocolor()
        };
        let handler = GraphicalReportHandler::new_themed(theme)
            .with_width(100)
            .with_links(false);
        let name = self.path.display().to_string();
        let mut out = String::new();
        for d in &self.items {
            let report = MietteReport::new(d, &name, &self.source);
            if handler.render_report(&mut out, &report).is_err() {
                // Rendering into a String cannot fail in practice; fall back to plain text.
                out.push_str(&self.render_plain_one(d));
            }
            out.push('\n');
        }
        out.push_str(&self.count_line());
        out.push('\n');
        out
    }

    fn count_line(&self) -> String {
        match self.items.len() {
            1 => format!("1 error in {}", self.path.display()),
            n => format!("{n} errors in {}", self.path.display()),
        }
    }

    fn render_plain_one(&self, d: &Diagnostic) -> String {
        let mut s = format!("error: {}\n", d.message);
        if let Some(span) = d.span {
            let (line, col) = self.line_col(span.start);
            s.push_str(&format!("  --> {}:{}:{}\n", self.path.display(), line, col));
            let text = self.source.lines().nth(line - 1).unwrap_or("");
            let gutter = line.to_string().len();
            let pad = " ".repeat(gutter);
            // Underline the part of the span on its first line.
            let line_start = self.source[..span.start.min(self.source.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            let line_end = line_start + text.len();
            let end = span.end.clamp(span.start, line_end.max(span.start));
            let width = self
                .source
                .get(span.start.min(line_end)..end.min(line_end))
                .map_or(1, |t| t.chars().count())
                .max(1);
            s.push_str(&format!("{pad} |\n{line} | {text}\n"));
            s.push_str(&format!(
                "{pad} | {}{} {}\n",
                " ".repeat(col - 1),
                "^".repeat(width),
                d.label
            ));
        } else {
            s.push_str(&format!("  --> {}\n", self.path.display()));
        }
        for n in &d.notes {
            s.push_str(&format!("  = note: {n}\n"));
        }
        if let Some(h) = &d.help {
            s.push_str(&format!("  = help: {h}\n"));
        }
        s
    }
}

/// Plain rendering, rustc style: `error: ...`, `--> file:line:col`, the line, `^^^ label`.
impl fmt::Display for Diagnostics {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for d in &self.items {
            writeln!(f, "{}", self.render_plain_one(d))?;
        }
        write!(f, "{}", self.count_line())
    }
}

impl std::error::Error for Diagnostics {}

/// 1-based line and column (characters) of byte offset `at` in `src`.
pub fn line_col(src: &str, at: usize) -> (usize, usize) {
    let mut at = at.min(src.len());
    while !src.is_char_boundary(at) {
        at -= 1;
    }
    let before = &src[..at];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rfind('\n')
        .map_or(before, |i| &before[i + 1..])
        .chars()
        .count()
        + 1;
    (line, col)
}

/// Adapter from [`Diagnostic`] to miette's trait.
struct MietteReport<'a> {
    diag: &'a Diagnostic,
    source: miette::NamedSource<String>,
    text: String,
}

impl<'a> MietteReport<'a> {
    fn new(diag: &'a Diagnostic, name: &str, source: &str) -> Self {
        let mut text = diag.message.clone();
        if diag.span.is_none() {
            text = format!("{} (in {name})", diag.message);
        }
        MietteReport {
            diag,
            source: miette::NamedSource::new(name, source.to_string()),
            text,
        }
    }
}

impl fmt::Debug for MietteReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}
impl fmt::Display for MietteReport<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}
impl std::error::Error for MietteReport<'_> {}

impl miette::Diagnostic for MietteReport<'_> {
    fn severity(&self) -> Option<miette::Severity> {
        Some(miette::Severity::Error)
    }
    fn help<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        let mut parts: Vec<String> = self
            .diag
            .notes
            .iter()
            .map(|n| format!("note: {n}"))
            .collect();
        if let Some(h) = &self.diag.help {
            parts.push(h.clone());
        }
        if parts.is_empty() {
            None
        } else {
            Some(Box::new(parts.join("\n")))
        }
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        self.diag
            .span
            .map(|_| &self.source as &dyn miette::SourceCode)
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let span = self.diag.span?;
        let len = span.end.saturating_sub(span.start);
        let label = if self.diag.label.is_empty() {
            None
        } else {
            Some(self.diag.label.clone())
        };
        Some(Box::new(std::iter::once(miette::LabeledSpan::new(
            label, span.start, len,
        ))))
    }
}

/// "did you mean 'x'?" for the candidate [`crate::suggest::did_you_mean`] picks, if any.
pub fn did_you_mean<'a, I>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a str>,
{
    crate::suggest::did_you_mean(name, candidates).map(|c| format!("did you mean '{c}'?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggestion_picks_closest() {
        let c = ["tool0", "base_link", "wrist_3_link"];
        assert_eq!(
            did_you_mean("tool_0", c.iter().copied()).as_deref(),
            Some("did you mean 'tool0'?")
        );
        assert_eq!(did_you_mean("zzzzzz", c.iter().copied()), None);
    }

    #[test]
    fn line_col_counts_characters() {
        let s = "ab\ncdé f\n";
        assert_eq!(line_col(s, 0), (1, 1));
        assert_eq!(line_col(s, 3), (2, 1));
        assert_eq!(line_col(s, 8), (2, 5));
    }
}
