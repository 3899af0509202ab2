//! Bad input never panics: truncations and single-character mutations of every task file.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use tasl::lang::load_source;

fn corpus() -> Vec<(PathBuf, String)> {
    let mut files = Vec::new();
    for dir in ["tasks", "tests/lang_fixtures"] {
        let Ok(rd) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "task") {
                let text = std::fs::read_to_string(&p).unwrap();
                files.push((p, text));
            }
        }
    }
    files.sort();
    assert!(!files.is_empty(), "no .task files found");
    files
}

/// Loads `src` as if it were `path`; a panic or an error without diagnostics fails the test.
fn must_not_panic(path: &Path, src: &str, what: &str) {
    let base = path.parent().unwrap_or(Path::new("."));
    let r = catch_unwind(AssertUnwindSafe(|| load_source(path, src, base, &[])));
    match r {
        Ok(Ok(_)) => {}
        Ok(Err(d)) => {
            assert!(
                !d.is_empty(),
                "{what}: error without diagnostics for:\n{src}"
            );
            // Rendering must not panic either.
            let _ = d.render(false);
            let _ = d.to_string();
        }
        Err(_) => panic!("{what}: load_source panicked on:\n-----\n{src}\n-----"),
    }
}

#[test]
fn truncations_never_panic() {
    for (path, text) in corpus() {
        let bytes = text.as_bytes();
        for cut in (0..bytes.len()).step_by(7) {
            if let Ok(s) = std::str::from_utf8(&bytes[..cut]) {
                must_not_panic(&path, s, &format!("{} cut at {cut}", path.display()));
            }
        }
    }
}

#[test]
fn single_character_mutations_never_panic() {
    const REPLACEMENTS: [char; 10] = ['(', ')', ',', ';', '=', '"', 'x', '1', '.', '['];
    for (path, text) in corpus() {
        let chars: Vec<char> = text.chars().collect();
        // A deterministic sample of positions: every 11th character.
        for (n, i) in (0..chars.len()).step_by(11).enumerate() {
            let mut del = chars.clone();
            del.remove(i);
            let mut dup = chars.clone();
            dup.insert(i, chars[i]);
            let mut rep = chars.clone();
            rep[i] = REPLACEMENTS[n % REPLACEMENTS.len()];
            for (kind, m) in [("delete", del), ("duplicate", dup), ("replace", rep)] {
                let s: String = m.into_iter().collect();
                must_not_panic(&path, &s, &format!("{} {kind} at char {i}", path.display()));
            }
        }
    }
}

#[test]
fn odd_inputs_never_panic() {
    let cases = [
        "",
        "\u{feff}",
        "let",
        "let é = 1",
        "let a = 1e400",
        "let a = 0/0\nfeature s = a",
        "feature chi[1e9] = 0",
        "feature chi[3] = 0\nlet a = chi[-1]",
        "let a = ((((((((((1))))))))))",
        &"(".repeat(10_000),
        "monitor m: 1 outside [2, 1] => exit",
        "param k = inf\nconstraint c: error 1 gain k",
        "input x: scalar = 0/0",
        "constraint c: error time gain 1",
        "feature s = 0 weight 0",
    ];
    for c in cases {
        must_not_panic(Path::new("odd.task"), c, "odd input");
    }
}
