//! Long operator chains and deep function nesting: a clear `tasl::too_deep` error, never a
//! stack overflow. Each case runs on a thread with a 1 MiB stack, half a test thread's, so a
//! recursion that is only bounded by the stack fails here first.

use std::path::Path;

/// The diagnostic code of loading `source`, on a small stack; `None` if it loads.
fn code_of(source: String) -> Option<String> {
    std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(move || {
            tasl::lang::load_source(Path::new("chain.task"), &source, Path::new("."), &[])
                .err()
                .map(|d| d.render(false))
        })
        .unwrap()
        .join()
        .expect("no stack overflow or panic")
        .map(|r| r.lines().next().unwrap_or_default().to_string())
}

fn constraint(e: &str) -> String {
    format!("feature s = 0\nconstraint c: error {e} gain 1\n")
}

#[test]
fn long_sums_products_negations_and_powers_are_refused() {
    for (what, e) in [
        ("sum", format!("s{}", "+1".repeat(60_000))),
        ("product", format!("s{}", "*1".repeat(60_000))),
        ("negation", format!("{}s", "-".repeat(60_000))),
        ("power", format!("s{}", "^1".repeat(100_000))),
    ] {
        let first = code_of(constraint(&e)).unwrap_or_else(|| panic!("{what} loaded"));
        assert!(first.contains("tasl::too_deep"), "{what}: {first}");
    }
}

#[test]
fn chains_below_the_limits_still_load() {
    assert_eq!(
        code_of(constraint(&format!("s{}", "+1".repeat(1900)))),
        None
    );
    assert_eq!(code_of(constraint(&format!("{}s", "-".repeat(1900)))), None);
    assert_eq!(code_of(constraint(&format!("s{}", "^1".repeat(900)))), None);
    // 1900 terms that do not fold away: the rows see every one of them.
    let t = tasl::lang::load_source(
        Path::new("chain.task"),
        &constraint(&format!("s{}", "+s".repeat(1900))),
        Path::new("."),
        &[],
    )
    .unwrap();
    assert_eq!(t.task.constraints().len(), 1);
}

#[test]
fn a_deep_chain_of_functions_is_refused() {
    let mut src = String::from("feature s = 0\nlet f0(x) = x + 1\n");
    for i in 1..20_000 {
        src.push_str(&format!("let f{i}(x) = f{}(x) + 1\n", i - 1));
    }
    src.push_str("constraint c: error f19999(s) gain 1\n");
    let first = code_of(src).expect("the chain is refused");
    assert!(first.contains("tasl::too_deep"), "{first}");
    // 2000 nested functions are fine.
    let mut src = String::from("feature s = 0\nlet f0(x) = x + 1\n");
    for i in 1..2000 {
        src.push_str(&format!("let f{i}(x) = f{}(x) + 1\n", i - 1));
    }
    src.push_str("constraint c: error f1999(s) gain 1\n");
    assert_eq!(code_of(src), None);
}
