//! Scene templates: `${NAME}` and `${NAME:-DEFAULT}` placeholders in a scene file, filled by
//! `tasl run --scene-set NAME=VALUE` (what `tasl sweep --scene-grid` varies: a bottle's tilt, a
//! workpiece's position). A scene without placeholders is used as written.
use thiserror::Error;

/// A scene template that cannot be filled.
#[derive(Debug, Error, PartialEq)]
pub enum TemplateError {
    /// `${NAME}` without a default and without a value.
    #[error("{file}:{line}: placeholder `${{{name}}}` has no value: pass --scene-set {name}=VALUE or write `${{{name}:-DEFAULT}}`")]
    Missing {
        /// The scene file.
        file: String,
        /// 1-based line of the placeholder.
        line: usize,
        /// The placeholder's name.
        name: String,
    },
    /// `${` without its closing `}`.
    #[error("{file}:{line}: `${{` without a closing `}}`")]
    Unclosed {
        /// The scene file.
        file: String,
        /// 1-based line.
        line: usize,
    },
    /// A `--scene-set` name the scene does not use.
    #[error("--scene-set {name}=...: {file} has no placeholder `${{{name}}}`{known}")]
    Unused {
        /// The scene file.
        file: String,
        /// The name given.
        name: String,
        /// The placeholders the scene has, formatted for the message.
        known: String,
    },
}

/// `text` with its placeholders filled from `values` (name, text), `file` naming it in errors.
pub fn instantiate(
    text: &str,
    file: &str,
    values: &[(String, String)],
) -> Result<String, TemplateError> {
    let mut out = String::with_capacity(text.len());
    let mut used = Vec::new();
    let mut rest = text;
    while let Some(start) = rest.find("${") {
        out.push_str(&rest[..start]);
        let line = text[..text.len() - rest.len() + start]
            .matches('\n')
            .count()
            + 1;
        let after = &rest[start + 2..];
        let end = after.find('}').ok_or_else(|| TemplateError::Unclosed {
            file: file.to_string(),
            line,
        })?;
        let inner = &after[..end];
        let (name, default) = match inner.split_once(":-") {
            Some((n, d)) => (n.trim(), Some(d)),
            None => (inner.trim(), None),
        };
        used.push(name.to_string());
        match values.iter().rev().find(|(n, _)| n == name) {
            Some((_, v)) => out.push_str(v),
            None => match default {
                Some(d) => out.push_str(d),
                None => {
                    return Err(TemplateError::Missing {
                        file: file.to_string(),
                        line,
                        name: name.to_string(),
                    })
                }
            },
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    for (name, _) in values {
        if !used.contains(name) {
            let known = if used.is_empty() {
                " (it has none)".to_string()
            } else {
                used.sort();
                used.dedup();
                format!(" (it has: {})", used.join(", "))
            };
            return Err(TemplateError::Unused {
                file: file.to_string(),
                name: name.clone(),
                known,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn fills_values_and_defaults() {
        let t = "<body pos=\"${x:-0.5} 0 ${z}\" euler=\"${tilt:-0} 0 0\"/>";
        assert_eq!(
            instantiate(t, "s.xml", &v(&[("z", "0.1"), ("tilt", "5")])).unwrap(),
            "<body pos=\"0.5 0 0.1\" euler=\"5 0 0\"/>"
        );
        assert_eq!(instantiate("plain", "s.xml", &[]).unwrap(), "plain");
    }

    #[test]
    fn errors_name_the_file_line_and_placeholder() {
        let e = instantiate("a\n${z}", "s.xml", &[]).unwrap_err();
        assert_eq!(
            e,
            TemplateError::Missing {
                file: "s.xml".into(),
                line: 2,
                name: "z".into()
            }
        );
        assert!(matches!(
            instantiate("${z", "s.xml", &[]),
            Err(TemplateError::Unclosed { line: 1, .. })
        ));
        let e = instantiate("${x:-1}", "s.xml", &v(&[("y", "2")])).unwrap_err();
        assert!(e.to_string().contains("(it has: x)"), "{e}");
    }
}
