//! A structure-aware generator of hostile tasks, for what mutation of the shipped files never
//! builds (coverage-guided fuzzing of the task language found no long operator chain in 12.5
//! million executions): long chains of every operator, deep brackets, long unary chains, many
//! declarations, long chains through names and functions, huge and wrong-sized arrays, huge
//! and tiny numbers, mixed at random sizes around the language's bounds.
//!
//! Every generated task must load or give diagnostics, never panic nor overflow the stack (a
//! 2 MiB thread), and load within a time budget; what loads is compiled and ticked twice, and
//! each tick gives a finite command or a failure. A sample of the largest also goes through
//! `tasl check` under a 3 GB address-space limit (Linux), so a memory blow-up fails the test
//! instead of swapping.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tasl::control::{Controller, ControllerSettings};
use tasl::support::random::SplitMix64;

/// The crate's SplitMix64, with a pick from a list.
struct Rng(SplitMix64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[(self.next() % xs.len() as u64) as usize]
    }
}

/// Sizes around each bound of the language (2000 chained operators, 200 brackets, 1000 array
/// elements, 20,000 nested evaluations) and far beyond.
const SIZES: [usize; 8] = [1, 10, 199, 201, 1999, 2001, 5000, 30_000];
const NUMBERS: [&str; 9] = [
    "1e308",
    "-1e308",
    "1e-320",
    "0",
    "-0",
    "1e309",
    "4.9e-324",
    "123456789012345678901234567890",
    "0.000000000000000000000000000001",
];

/// One random task: a robot, a feature, and three random hostile pieces, each feeding a
/// constraint so that it is compiled.
fn task(rng: &mut Rng) -> String {
    let mut src = String::from(
        "robot arm = urdf(\"../urdf/planar_2r.urdf\") initial [0.1, 0.2]\nfeature s = 0.1\n",
    );
    for piece in 0..3 {
        let n = *rng.pick(&SIZES);
        let num = *rng.pick(&NUMBERS);
        let e = match rng.next() % 10 {
            0 => format!(
                "s{}",
                rng.pick(&["+1", "*1.0001", "-s", "/1", "^1"]).repeat(n)
            ),
            1 => format!("{}s{}", "(".repeat(n), ")".repeat(n)),
            2 => format!("{}s", rng.pick(&["-", "- "]).repeat(n)),
            3 => {
                for i in 0..n.min(5000) {
                    src.push_str(&format!("param p{piece}_{i} = {i}\n"));
                }
                format!("s * p{piece}_0", piece = piece)
            }
            4 => {
                src.push_str(&format!("let n{piece}_0 = s\n"));
                for i in 1..n.min(5000) {
                    src.push_str(&format!("let n{piece}_{i} = n{piece}_{} + 1\n", i - 1));
                }
                format!("n{piece}_{}", n.min(5000) - 1)
            }
            5 => {
                src.push_str(&format!("let f{piece}_0(x) = x + 1\n"));
                for i in 1..n.min(5000) {
                    src.push_str(&format!(
                        "let f{piece}_{i}(x) = f{piece}_{}(x) * 1\n",
                        i - 1
                    ));
                }
                format!("f{piece}_{}(s)", n.min(5000) - 1)
            }
            6 => {
                src.push_str(&format!("feature a{piece}[{n}] = {num}\n"));
                format!("a{piece}[0] + s")
            }
            7 => {
                // An array literal of any size where the robot's two joints are expected.
                let list = vec![num; n.min(100_000)].join(", ");
                src.push_str(&format!("limits acceleration [{list}]\n"));
                format!("vector({list}).x + s")
            }
            8 => format!("s * {num} * {num} + {num}"),
            _ => format!("sin({}s{})", "cos(".repeat(n), ")".repeat(n)),
        };
        src.push_str(&format!(
            "constraint g{piece}: error {e} gain {} weight 1 soft\n",
            rng.pick(&["1", "4", "1e308", "1e-300"])
        ));
    }
    src.push_str(&format!(
        "duration {}\n",
        rng.pick(&["1", "1e308", "0.002"])
    ));
    src
}

/// Loads, compiles and ticks `src` on a 2 MiB thread; returns whether it loaded.
fn exercise(src: String, base: PathBuf) -> bool {
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || {
            let loaded = match tasl::lang::load_source(Path::new("gen.task"), &src, &base, &[]) {
                Ok(l) => l,
                Err(d) => {
                    let text = d.render(false);
                    if std::env::var_os("GEN_SHOW").is_some() {
                        eprintln!(
                            "REFUSED {}",
                            text.lines().take(6).collect::<Vec<_>>().join(" | ")
                        );
                    }
                    assert!(!text.trim().is_empty(), "an error without text");
                    return false;
                }
            };
            let Ok(mut ctrl) = Controller::new(loaded.task, &ControllerSettings::default()) else {
                return true;
            };
            for k in 0..2 {
                if ctrl.tick(k as f64 * 0.001).is_ok() {
                    assert!(ctrl.velocities().iter().all(|v| v.is_finite()));
                }
                ctrl.integrate(0.001);
            }
            true
        })
        .unwrap()
        .join()
        .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
}

#[test]
fn generated_hostile_tasks_load_or_give_diagnostics_within_budget() {
    let base = PathBuf::from(env!("TASL_ROOT")).join("tasks");
    let mut rng = Rng(SplitMix64::new(2026));
    let (mut loaded, mut refused) = (0, 0);
    let mut largest: Vec<(usize, String)> = Vec::new();
    for case in 0..150 {
        let src = task(&mut rng);
        let start = Instant::now();
        let ok = catch_unwind(AssertUnwindSafe(|| exercise(src.clone(), base.clone())));
        let took = start.elapsed();
        let Ok(did_load) = ok else {
            let shown: String = src.chars().take(600).collect();
            panic!("case {case} panicked:\n{shown}");
        };
        // Generous for the debug build on a loaded 2-core machine; a blow-up takes minutes.
        assert!(took < Duration::from_secs(20), "case {case} took {took:?}");
        if did_load {
            loaded += 1;
        } else {
            refused += 1;
        }
        largest.push((src.len(), src));
        largest.sort_by_key(|x| std::cmp::Reverse(x.0));
        largest.truncate(4);
    }
    eprintln!("generated: {loaded} loaded, {refused} refused");
    assert!(
        loaded > 0 && refused > 0,
        "{loaded} loaded, {refused} refused"
    );

    #[cfg(target_os = "linux")]
    for (k, (_, src)) in largest.iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        // Outside tasks/ (tests that list tasks/*.task run in parallel): the robot's path
        // made absolute.
        let file = dir.path().join(format!("gen_{k}.task"));
        let urdf = base.join("../urdf/planar_2r.urdf");
        std::fs::write(
            &file,
            src.replace("../urdf/planar_2r.urdf", urdf.to_str().unwrap()),
        )
        .unwrap();
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg("ulimit -v 3000000; exec \"$0\" check \"$1\"")
            .arg(env!("CARGO_BIN_EXE_tasl"))
            .arg(&file)
            .current_dir(dir.path())
            .output()
            .unwrap();
        let code = o.status.code();
        assert!(
            code == Some(0) || code == Some(1),
            "tasl check exited with {code:?} under the memory limit: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
