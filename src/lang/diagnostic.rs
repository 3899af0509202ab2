//! Diagnostics of the task language: message, primary span with a label, notes and help,
//! rendered either plainly (files, CI) or graphically with miette.

use super::ast::Span;
use std::fmt;
use std::path::{Path, PathBuf};

/// How serious a diagnostic is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    /// The task is refused.
    Error,
    /// The task is accepted, but something in it is likely not what was meant.
    Warning,
    /// A remark.
    Note,
}

impl Severity {
    /// `error`, `warning` or `note`, as printed before the message.
    pub fn as_str(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
            Severity::Note => "note",
        }
    }
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// What kind of problem a diagnostic reports: a stable name, printed as `tasl::name`
/// (docs/language.md lists them). Tools may match on it; the message may change wording.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Code {
    /// The text does not follow the grammar.
    Syntax,
    /// An expression nested or chained deeper than the language allows.
    TooDeep,
    /// The task file cannot be read.
    Io,
    /// A name that is not defined.
    UnknownName,
    /// A call of a function that does not exist.
    UnknownFunction,
    /// A field the value's type does not have.
    UnknownField,
    /// A method the receiver does not have.
    UnknownMethod,
    /// A link the robot does not have.
    UnknownLink,
    /// A joint the robot does not have (or that has no variable).
    UnknownJoint,
    /// A `--set` for a parameter the task does not declare.
    UnknownParameter,
    /// A value of the wrong type or kind.
    TypeMismatch,
    /// A call with the wrong number of arguments.
    Arity,
    /// A value that must be known when the task is checked depends on variables, inputs or time.
    NotConstant,
    /// A constant out of its range: not finite, negative, not a whole number, ...
    BadValue,
    /// Arrays, rows or initial values of different lengths.
    Shape,
    /// An array index that is not one.
    Index,
    /// A name, clause or declaration given twice.
    Duplicate,
    /// A built-in name redefined.
    Reserved,
    /// A user function that calls itself.
    Recursion,
    /// Too many function expansions.
    ExpansionLimit,
    /// A lower bound above its upper bound.
    EmptyBand,
    /// An error or measurement constraint without a gain.
    MissingGain,
    /// Clauses or declarations that exclude each other.
    Conflict,
    /// A robot or learned model that cannot be loaded or used.
    Resource,
    /// A learned model refuses the arguments of a generated signal.
    Generator,
    /// A remark of the URDF loader about the robot.
    Urdf,
    /// Phases that cannot work: an unknown or unreachable phase, a phase without an exit, a
    /// transition that can never fire.
    Phase,
}

impl Code {
    /// Every code, in the order of the documentation.
    pub const ALL: [Code; 27] = [
        Code::Syntax,
        Code::TooDeep,
        Code::Io,
        Code::UnknownName,
        Code::UnknownFunction,
        Code::UnknownField,
        Code::UnknownMethod,
        Code::UnknownLink,
        Code::UnknownJoint,
        Code::UnknownParameter,
        Code::TypeMismatch,
        Code::Arity,
        Code::NotConstant,
        Code::BadValue,
        Code::Shape,
        Code::Index,
        Code::Duplicate,
        Code::Reserved,
        Code::Recursion,
        Code::ExpansionLimit,
        Code::EmptyBand,
        Code::MissingGain,
        Code::Conflict,
        Code::Resource,
        Code::Generator,
        Code::Urdf,
        Code::Phase,
    ];

    /// The printed form, `tasl::unknown_name`.
    pub fn as_str(self) -> &'static str {
        match self {
            Code::Syntax => "tasl::syntax",
            Code::TooDeep => "tasl::too_deep",
            Code::Io => "tasl::io",
            Code::UnknownName => "tasl::unknown_name",
            Code::UnknownFunction => "tasl::unknown_function",
            Code::UnknownField => "tasl::unknown_field",
            Code::UnknownMethod => "tasl::unknown_method",
            Code::UnknownLink => "tasl::unknown_link",
            Code::UnknownJoint => "tasl::unknown_joint",
            Code::UnknownParameter => "tasl::unknown_parameter",
            Code::TypeMismatch => "tasl::type_mismatch",
            Code::Arity => "tasl::arity",
            Code::NotConstant => "tasl::not_constant",
            Code::BadValue => "tasl::bad_value",
            Code::Shape => "tasl::shape",
            Code::Index => "tasl::index",
            Code::Duplicate => "tasl::duplicate",
            Code::Reserved => "tasl::reserved",
            Code::Recursion => "tasl::recursion",
            Code::ExpansionLimit => "tasl::expansion_limit",
            Code::EmptyBand => "tasl::empty_band",
            Code::MissingGain => "tasl::missing_gain",
            Code::Conflict => "tasl::conflict",
            Code::Resource => "tasl::resource",
            Code::Generator => "tasl::generator",
            Code::Urdf => "tasl::urdf",
            Code::Phase => "tasl::phase",
        }
    }
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One problem found in a task file.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    /// What kind of problem.
    pub code: Code,
    /// Error, warning or note.
    pub severity: Severity,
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
    pub fn new(
        code: Code,
        message: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            span: Some(span),
            label: label.into(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// An error not tied to a place in the file.
    pub fn global(code: Code, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            span: None,
            label: String::new(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// A warning, at `span` if it has a place in the file.
    pub fn warning(code: Code, message: impl Into<String>, span: Option<Span>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Warning,
            message: message.into(),
            span,
            label: String::new(),
            notes: Vec::new(),
            help: None,
        }
    }
    /// Sets the label under the span.
    pub(crate) fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }
    /// Adds a note.
    pub(crate) fn with_note(mut self, note: impl Into<String>) -> Self {
        self.notes.push(note.into());
        self
    }
    /// Sets the help text.
    pub(crate) fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    /// Sets the help text if there is one.
    pub(crate) fn with_help_opt(mut self, help: Option<String>) -> Self {
        if help.is_some() {
            self.help = help;
        }
        self
    }
}

/// The message alone; [`Diagnostics`] renders the whole diagnostic.
impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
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
        let count = |severity: Severity, word: &str| {
            let n = self.items.iter().filter(|d| d.severity == severity).count();
            match n {
                1 => format!("1 {word}"),
                n => format!("{n} {word}s"),
            }
        };
        let warnings = self
            .items
            .iter()
            .filter(|d| d.severity == Severity::Warning)
            .count();
        let errors = count(Severity::Error, "error");
        let what = match (warnings, self.items.len() == warnings) {
            (0, _) => errors,
            (_, true) => count(Severity::Warning, "warning"),
            _ => format!("{errors} and {}", count(Severity::Warning, "warning")),
        };
        format!("{what} in {}", self.path.display())
    }

    fn render_plain_one(&self, d: &Diagnostic) -> String {
        let mut s = format!("{}[{}]: {}\n", d.severity, d.code, d.message);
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
        Some(match self.diag.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
            Severity::Note => miette::Severity::Advice,
        })
    }
    fn code<'b>(&'b self) -> Option<Box<dyn fmt::Display + 'b>> {
        Some(Box::new(self.diag.code))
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

/// "did you mean 'x'?" for the candidate [`crate::support::suggest::did_you_mean`] picks, if any.
pub fn did_you_mean<'a, I>(name: &str, candidates: I) -> Option<String>
where
    I: IntoIterator<Item = &'a str>,
{
    crate::support::suggest::did_you_mean(name, candidates).map(|c| format!("did you mean '{c}'?"))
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
