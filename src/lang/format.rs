//! `tasl fmt`: the canonical layout of a task file, keeping every comment.
//!
//! The parser drops comments and whitespace, so the formatter works on the file's tokens
//! instead of its syntax tree: it changes whitespace only, never a token, which is what makes
//! it safe (the formatted file parses to the same tree; the tests check the token streams).
//! The rules, chosen to match the shipped tasks:
//!
//! - a statement starts at the indentation of its block (0 at the top level, 4 more inside
//!   each `{ … }`); the author's line breaks inside a statement are kept, and a continuation
//!   line is aligned after the innermost bracket still open from an earlier line, or indented
//!   4 more than its statement when no bracket is open;
//! - one space around binary operators (`+ - * / = => < > ->`) and after `,` and `:`; none
//!   inside brackets, before `,` `:` `;` `)` `]`, around `.`, or after a unary minus;
//! - whether a name and the `(` or `[` after it are apart is the author's: `f(x)` and `e[0]`
//!   against `initial [0, 1]` or `stiffness [k, k]` (the grammar tells them apart by the
//!   name, which the formatter does not know);
//! - a comment after code keeps its column when the code still fits before it (so aligned
//!   comments stay aligned), and otherwise follows the code after two spaces;
//! - no trailing whitespace, at most one blank line in a row, none at the start, one newline at
//!   the end.
//!
//! Written by hand: no formatter crate knows this grammar, and pest keeps no trivia.

use super::parser::STATEMENT_KEYWORDS;

/// One lexical token of a task file.
#[derive(Clone, Debug, PartialEq)]
enum Token<'a> {
    /// A name or keyword.
    Word(&'a str),
    /// A number literal.
    Number(&'a str),
    /// A string literal, quotes included.
    Text(&'a str),
    /// Punctuation or an operator (`=>`, `->`, `==` and `!=` as one).
    Punct(&'a str),
    /// A comment, `#` or `//` to the end of the line.
    Comment(&'a str),
}

impl<'a> Token<'a> {
    fn text(&self) -> &'a str {
        match self {
            Token::Word(s)
            | Token::Number(s)
            | Token::Text(s)
            | Token::Punct(s)
            | Token::Comment(s) => s,
        }
    }
}

/// A token with what preceded it on its line in the source.
#[derive(Clone, Debug)]
struct Lexed<'a> {
    token: Token<'a>,
    /// Whitespace came before it on the same line.
    space_before: bool,
    /// Column (in characters) where it starts in the source line.
    column: usize,
}

/// Lexes one line; `None` when the line has a character the language does not have or an
/// unterminated string (the caller refuses such a file: it does not parse either).
fn lex_line(line: &str) -> Option<Vec<Lexed<'_>>> {
    let mut out = Vec::new();
    let chars: Vec<(usize, char)> = line.char_indices().collect();
    let mut i = 0;
    let mut space = false;
    while i < chars.len() {
        let (at, c) = chars[i];
        let column = i;
        let next = chars.get(i + 1).map(|&(_, c)| c);
        let rest = &line[at..];
        let (token, len) = if c == ' ' || c == '\t' || c == '\r' {
            space = true;
            i += 1;
            continue;
        } else if c == '#' || rest.starts_with("//") {
            (Token::Comment(rest.trim_end()), chars.len() - i)
        } else if c == '"' {
            let end = rest[1..].find('"')? + 2;
            (Token::Text(&rest[..end]), rest[..end].chars().count())
        } else if c.is_ascii_digit() || (c == '.' && next.is_some_and(|n| n.is_ascii_digit())) {
            let mut end = 0;
            let bytes = rest.as_bytes();
            while end < bytes.len() {
                let b = bytes[end];
                let exponent_sign =
                    (b == b'+' || b == b'-') && end > 0 && matches!(bytes[end - 1], b'e' | b'E');
                if b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || exponent_sign {
                    end += 1;
                } else {
                    break;
                }
            }
            (Token::Number(&rest[..end]), end)
        } else if c.is_alphanumeric() || c == '_' {
            let end = rest
                .char_indices()
                .find(|&(_, c)| !(c.is_alphanumeric() || c == '_'))
                .map_or(rest.len(), |(k, _)| k);
            (Token::Word(&rest[..end]), rest[..end].chars().count())
        } else {
            let two = ["=>", "->", "==", "!=", "<=", ">="]
                .into_iter()
                .find(|op| rest.starts_with(op));
            match two {
                Some(op) => (Token::Punct(op), 2),
                None if "()[]{},.:;=<>+-*/^!".contains(c) => {
                    (Token::Punct(&rest[..c.len_utf8()]), 1)
                }
                None => return None,
            }
        };
        out.push(Lexed {
            token,
            space_before: space,
            column,
        });
        space = false;
        i += len;
    }
    Some(out)
}

/// Whether `-` or `+` at index `k` of a line is a sign (unary) rather than an operator.
fn is_sign(line: &[Lexed], k: usize) -> bool {
    let Some(prev) = k.checked_sub(1).map(|p| &line[p]) else {
        // At the start of a continuation line (`    + conditional(…)`): an operator when the
        // author spaced it.
        return !line.get(k + 1).is_some_and(|n| n.space_before);
    };
    match &prev.token {
        Token::Punct(p) => !matches!(*p, ")" | "]" | "}"),
        // After a value: an operator, unless the author wrote it as a sign (`gain -1`,
        // `target_lower -0.5`: a clause word, then a signed number).
        Token::Word(_) | Token::Number(_) | Token::Text(_) => {
            let next_tight = line.get(k + 1).is_some_and(|n| !n.space_before);
            line[k].space_before && next_tight
        }
        Token::Comment(_) => true,
    }
}

/// The text between the previous token and token `k` of a formatted line: "" or " ".
fn gap(line: &[Lexed], k: usize) -> &'static str {
    let Some(prev) = k.checked_sub(1).map(|p| &line[p]) else {
        return "";
    };
    let cur = &line[k];
    let (p, c) = (prev.token.text(), cur.token.text());
    if matches!(cur.token, Token::Comment(_)) {
        return " ";
    }
    if matches!(c, "," | ";" | ")" | "]" | "." | ":") || p == "." {
        return "";
    }
    if matches!(p, "(" | "[") {
        return "";
    }
    if matches!(p, "-" | "+") && is_sign(line, k - 1) {
        return "";
    }
    if p == "^" || c == "^" {
        // `x^2` as the shipped docs write it, unless the author spaced it.
        return if cur.space_before { " " } else { "" };
    }
    if matches!(c, "(" | "[") && matches!(prev.token, Token::Word(_) | Token::Punct(")" | "]")) {
        return if cur.space_before { " " } else { "" };
    }
    if c == "!" || p == "!" {
        return if cur.space_before { " " } else { "" };
    }
    // Everything else is one space: around binary operators (a sign was handled above),
    // after `,` `:` `;`, around braces, and between words.
    " "
}

/// Why a file cannot be formatted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FormatError {
    /// A line has a character that is not part of the language, or a string without its
    /// closing quote.
    #[error("line {line}: cannot be formatted (a character the language does not have, or an unterminated string)")]
    Lex {
        /// 1-based line.
        line: usize,
    },
}

/// The formatted text of a task file. The file should parse (`tasl fmt` checks that first);
/// the formatter itself only needs it to lex.
pub fn format_source(source: &str) -> Result<String, FormatError> {
    let mut out = String::new();
    // Open brackets from earlier lines of the current statement: (kind, output column after it).
    let mut open: Vec<(&str, usize)> = Vec::new();
    let mut block_indent = 0usize;
    let mut in_statement = false;
    let mut blank_run = 0usize;
    for (n, raw) in source.lines().enumerate() {
        let line = lex_line(raw).ok_or(FormatError::Lex { line: n + 1 })?;
        if line.is_empty() {
            blank_run += 1;
            continue;
        }
        let first = line[0].token.text();
        // A statement keyword at bracket depth 0 starts a statement.
        let starts_statement = open.iter().all(|(k, _)| *k == "{")
            && (STATEMENT_KEYWORDS.contains(&first) || first == "}");
        // A line that closes blocks is indented at the block it returns to.
        let closing = line.iter().take_while(|t| t.token.text() == "}").count();
        let code_brackets = open.iter().filter(|(k, _)| *k != "{").count();
        let comment_only = line.len() == 1 && matches!(line[0].token, Token::Comment(_));
        let indent = if comment_only && code_brackets == 0 {
            // Between statements, or inside one (indented by its author).
            if in_statement && line[0].column > 0 {
                block_indent + 4
            } else {
                block_indent
            }
        } else if starts_statement || (!in_statement && code_brackets == 0) {
            block_indent.saturating_sub(4 * closing)
        } else {
            match open.iter().rev().find(|(k, _)| *k != "{") {
                Some(&(_, col)) if !matches!(first, ")" | "]") => col,
                Some(_) => block_indent + 4,
                None => block_indent + 4,
            }
        };
        if !out.is_empty() && blank_run > 0 {
            out.push('\n');
        }
        blank_run = 0;
        let mut text = " ".repeat(indent);
        for k in 0..line.len() {
            let t = &line[k];
            if let Token::Comment(c) = t.token {
                if k > 0 {
                    // Keep an aligned comment's column when the code fits before it.
                    let width = text.chars().count();
                    if t.column > width {
                        text.push_str(&" ".repeat(t.column - width));
                    } else {
                        text.push_str("  ");
                    }
                }
                text.push_str(c);
                continue;
            }
            text.push_str(gap(&line, k));
            let col_before = text.chars().count();
            let s = t.token.text();
            text.push_str(s);
            match s {
                "(" | "[" => open.push((if s == "(" { "(" } else { "[" }, col_before + 1)),
                "{" => {
                    open.push(("{", 0));
                    block_indent += 4;
                }
                ")" | "]" => {
                    if let Some(p) = open.iter().rposition(|(k, _)| *k != "{") {
                        open.remove(p);
                    }
                }
                "}" => {
                    if let Some(p) = open.iter().rposition(|(k, _)| *k == "{") {
                        open.truncate(p);
                    }
                    block_indent = block_indent.saturating_sub(4);
                }
                _ => {}
            }
        }
        // A statement continues on the next line unless this line ended it at depth 0 with
        // nothing open (a new statement keyword on the next line says so anyway).
        let code = line.iter().any(|t| !matches!(t.token, Token::Comment(_)));
        if code {
            in_statement = !line
                .iter()
                .rev()
                .find(|t| !matches!(t.token, Token::Comment(_)))
                .is_some_and(|t| matches!(t.token.text(), "{" | "}"));
        }
        out.push_str(text.trim_end());
        out.push('\n');
    }
    Ok(out)
}

/// The tokens of `source` (comments included, whitespace not): formatting must keep them.
pub fn tokens(source: &str) -> Result<Vec<String>, FormatError> {
    let mut all = Vec::new();
    for (n, line) in source.lines().enumerate() {
        let lexed = lex_line(line).ok_or(FormatError::Lex { line: n + 1 })?;
        all.extend(lexed.into_iter().map(|t| t.token.text().to_string()));
    }
    Ok(all)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spacing_is_normalized() {
        let src = "let  a=sin( 1 )+2*b [0]\nconstraint c :error a gain -1 weight 2\n";
        let f = format_source(src).unwrap();
        assert_eq!(
            f,
            "let a = sin(1) + 2 * b [0]\nconstraint c: error a gain -1 weight 2\n"
        );
        assert_eq!(format_source(&f).unwrap(), f);
    }

    #[test]
    fn signs_and_operators() {
        let f = format_source("let a = x-1\nlet b = -x * (-2)\nlet c = 1e-3+x\n").unwrap();
        assert_eq!(f, "let a = x - 1\nlet b = -x * (-2)\nlet c = 1e-3 + x\n");
    }

    #[test]
    fn continuation_lines_align_after_the_open_bracket() {
        let src = "constraint c: error [a,\n b] gain 1\nconstraint d: error a\n      gain 2\n";
        let f = format_source(src).unwrap();
        assert_eq!(
            f,
            "constraint c: error [a,\n                     b] gain 1\nconstraint d: error a\n    gain 2\n"
        );
    }

    #[test]
    fn comments_stay_and_keep_their_column() {
        let src = "param k = 3      # gain\nparam kk=300 # other\n\n\n# alone\nlet x = k\n";
        let f = format_source(src).unwrap();
        assert_eq!(
            f,
            "param k = 3      # gain\nparam kk = 300  # other\n\n# alone\nlet x = k\n"
        );
        assert_eq!(tokens(&f).unwrap(), tokens(src).unwrap());
    }

    #[test]
    fn blocks_indent_their_statements() {
        let src = "phase a {\nconstraint c: error x gain 1\n}\n";
        let f = format_source(src).unwrap();
        assert_eq!(f, "phase a {\n    constraint c: error x gain 1\n}\n");
    }

    #[test]
    fn unknown_characters_are_refused() {
        assert_eq!(
            format_source("let a = 1\nlet b = 2 $ 3\n"),
            Err(FormatError::Lex { line: 2 })
        );
    }
}
