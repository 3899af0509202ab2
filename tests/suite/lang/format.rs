//! `tasl fmt`: every shipped task is formatted, formatting is a fixed point that keeps every
//! token (so the file parses to the same tree), and the command refuses what does not parse.

use crate::run_common::root;
use std::path::{Path, PathBuf};
use std::process::Command;
use tasl::lang::format::{format_source, tokens};

fn shipped_tasks() -> Vec<PathBuf> {
    let mut tasks: Vec<PathBuf> = std::fs::read_dir(root().join("tasks"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    tasks.sort();
    assert!(tasks.len() >= 10, "{tasks:?}");
    tasks
}

fn fmt(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
        .arg("fmt")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn every_shipped_task_is_formatted_and_formatting_keeps_its_tokens() {
    for task in shipped_tasks() {
        let src = std::fs::read_to_string(&task).unwrap();
        let f = format_source(&src).unwrap();
        assert_eq!(tokens(&f).unwrap(), tokens(&src).unwrap(), "{task:?}");
        assert_eq!(format_source(&f).unwrap(), f, "{task:?}: not a fixed point");
        assert!(tasl::lang::parser::parse(&f).is_ok(), "{task:?}");
        assert_eq!(f, src, "{task:?} is not formatted: run `tasl fmt` on it");
    }
    let names: Vec<String> = shipped_tasks()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let mut args = vec!["--check"];
    args.extend(names.iter().map(String::as_str));
    let o = fmt(&args, &root());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Doubling every space of the code, trailing spaces and extra blank lines: formatting the
/// disturbed file gives the shipped layout back.
#[test]
fn disturbed_whitespace_formats_back() {
    for task in shipped_tasks() {
        let src = std::fs::read_to_string(&task).unwrap();
        let disturbed: String = src
            .lines()
            .map(|l| {
                // Lines with a comment keep their columns (a comment's column is the author's).
                let l = if l.contains('#') || l.contains('"') {
                    l.to_string()
                } else {
                    l.replace(' ', "  ")
                };
                format!("{l}   \n\n")
            })
            .collect();
        let f = format_source(&format!("\n\n{disturbed}")).unwrap();
        // Blank lines are collapsed to one, so compare without them.
        let strip = |s: &str| -> Vec<String> {
            s.lines()
                .filter(|l| !l.trim().is_empty())
                .map(String::from)
                .collect()
        };
        assert_eq!(strip(&f), strip(&src), "{task:?}");
    }
}

#[test]
fn a_messy_task_formats_to_the_layout() {
    let src = "# header comment\n\n\n\nrobot arm=urdf( \"../urdf/ur5e.urdf\" )   initial [0,-1.57,1.57,-1.57,-1.57,0]\n\
               param k=3 # gain\nlet tcp=arm.frame( \"tcp\" )\nlet goal = vector( 0.3,0.1 ,0.3 )\n\
               constraint reach :error tcp.origin=goal gain k weight 1\n\
               constraint dv: velocity [arm.joint(\"elbow_joint\"),\n  arm.joint(\"wrist_1_joint\")] = [0,\n0] hard\n\
               monitor done : norm(tcp.origin-goal)<1e-3\n  =>exit\nduration 2   \n\n\n";
    let f = format_source(src).unwrap();
    insta::assert_snapshot!("messy_task_formatted", f);
    assert_eq!(tokens(&f).unwrap(), tokens(src).unwrap());
    assert_eq!(format_source(&f).unwrap(), f);
}

#[test]
fn fmt_rewrites_checks_and_refuses_what_does_not_parse() {
    let dir = tempfile::tempdir().unwrap();
    let messy = "feature s=0\nconstraint c:error s gain 2\n";
    std::fs::write(dir.path().join("a.task"), messy).unwrap();
    let o = fmt(&["--check", "a.task"], dir.path());
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("a.task: not formatted"));
    let o = fmt(&["a.task"], dir.path());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("a.task")).unwrap(),
        "feature s = 0\nconstraint c: error s gain 2\n"
    );
    assert!(fmt(&["--check", "a.task"], dir.path()).status.success());
    // A file that does not parse is left alone, with its diagnostic.
    let broken = "feature s = 0\nconstraint c error s gain 2\n";
    std::fs::write(dir.path().join("b.task"), broken).unwrap();
    let o = fmt(&["b.task"], dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("expected `:` after the constraint name `c`"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("b.task")).unwrap(),
        broken
    );
}

/// The TextMate grammar in editors/ highlights every built-in function and every statement
/// keyword of the language, so it cannot silently fall behind.
#[test]
fn the_editor_grammar_knows_every_builtin_and_keyword() {
    let text = std::fs::read_to_string(root().join("editors/tasl.tmLanguage.json")).unwrap();
    let grammar: serde_json::Value = serde_json::from_str(&text).unwrap();
    let alternatives = |rule: &str| -> Vec<String> {
        let m = grammar["repository"][rule]["match"].as_str().unwrap();
        let inner = &m[m.find("\\b(").unwrap() + 3..];
        let inner = &inner[..inner.find(")\\b").unwrap()];
        inner.split('|').map(String::from).collect()
    };
    let functions = alternatives("function");
    let table = tasl::lang::builtins_markdown();
    let mut checked = 0;
    for line in table.lines().skip(2) {
        let name = line.trim_start_matches("| `");
        let name = &name[..name.find('(').unwrap_or(name.len())];
        if name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') && !name.is_empty() {
            assert!(
                functions.contains(&name.to_string()),
                "`{name}` is not highlighted"
            );
            checked += 1;
        }
    }
    assert!(checked > 40, "{checked} built-ins found in the table");
    let pest = std::fs::read_to_string(root().join("grammar/task.pest")).unwrap();
    let start = pest.find("keyword = @{").unwrap();
    let block = &pest[start..start + pest[start..].find('}').unwrap()];
    let declarations = alternatives("declaration");
    for kw in block.split('"').skip(1).step_by(2) {
        assert!(
            declarations.contains(&kw.to_string()),
            "`{kw}` is not highlighted"
        );
    }
}
