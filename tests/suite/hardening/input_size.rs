//! Files over their kind's size limit (src/input_file.rs) and devices that never end get a clear
//! error naming the file, with exit code 1, before any parser sees them.

use std::process::Command;

fn tasl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tasl"))
}

fn fails_with(args: &[&str], needles: &[&str]) {
    let out = tasl().args(args).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{args:?}: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{args:?}: missing {n:?} in {stderr}");
    }
}

#[cfg(unix)]
#[test]
fn dev_zero_is_refused_as_every_kind_of_file() {
    fails_with(
        &["check", "/dev/zero"],
        &["/dev/zero", "larger than 1 MiB, the limit for a task file"],
    );
    fails_with(
        &["urdf", "/dev/zero"],
        &["/dev/zero", "larger than 64 MiB, the limit for an XML file"],
    );
    fails_with(
        &["generate", "/dev/zero", "--output", "/dev/null"],
        &[
            "/dev/zero",
            "larger than 256 MiB, the limit for a JSON file",
        ],
    );
}

/// A 50 MB single-line sum made the parser ask for about 20 GB; a 2 MB one is now refused by
/// its size, and one just under the limit is refused by the operator-chain bound, not by
/// running out of memory.
#[test]
fn a_long_single_line_task_is_refused_by_its_size() {
    let dir = tempfile::tempdir().unwrap();
    let big = dir.path().join("big.task");
    let mut text = String::from("let s = 1");
    while text.len() < 2 << 20 {
        text.push_str("+1");
    }
    std::fs::write(&big, &text).unwrap();
    fails_with(
        &["check", big.to_str().unwrap()],
        &["big.task", "larger than 1 MiB"],
    );
    text.truncate((1 << 20) - 16);
    std::fs::write(&big, &text).unwrap();
    fails_with(&["check", big.to_str().unwrap()], &["big.task"]);
}

#[test]
fn a_task_that_is_not_utf8_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.task");
    std::fs::write(&bad, b"param k = 1\nparam \xff = 2\n").unwrap();
    fails_with(
        &["check", bad.to_str().unwrap()],
        &["bad.task", "not UTF-8 text (line 2"],
    );
}
