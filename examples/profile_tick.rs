//! A profiling driver for the Panda tick and the `tasl run` loop, for `valgrind --tool=callgrind`
//! (instruction counts are stable on a loaded machine, wall times are not):
//!
//! ```text
//! cargo build --release --example profile_tick
//! valgrind --tool=callgrind target/release/examples/profile_tick tick 2000
//! valgrind --tool=callgrind target/release/examples/profile_tick run csv|bin|none [FILE]
//! ```
//!
//! `tick N` runs N ticks (and prints a hash of the commanded velocities' bits) of the `panda/fast` case of benches/tick.rs; `run` runs
//! tasks/redundancy.task (5 s at 1 kHz) through the runner and the kinematic arm with the
//! trace recorded into memory (and written to FILE if given), as the throughput figure of
//! benches/tick.rs does.

use std::hint::black_box;
use tasl::control::Controller;
use tasl::solver::SolverKind;

#[path = "../benches/common/panda.rs"]
mod panda;
use panda::{panda_task, run_redundancy, settings};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("tick") => {
            let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(2000);
            let mut ctl = Controller::new(panda_task(), &settings(SolverKind::Fast)).unwrap();
            let dt = 1e-3;
            // FNV-1a over the bits of every commanded velocity: equal hashes, equal results.
            let mut hash = 0xcbf2_9ce4_8422_2325u64;
            for k in 0..n {
                let r = ctl.tick(black_box(k as f64 * dt)).unwrap();
                black_box(r.timing);
                for v in ctl.velocities() {
                    hash = (hash ^ v.to_bits()).wrapping_mul(0x100_0000_01b3);
                }
                ctl.integrate(dt);
            }
            assert_eq!(ctl.solver_fallbacks(), 0);
            println!("{n} ticks, velocity hash {hash:016x}");
        }
        Some("run") => {
            use tasl::runtime::trace::TraceFormat;
            let format = match args.get(2).map(String::as_str) {
                Some("bin") => Some(TraceFormat::Binary),
                Some("none") => None,
                _ => Some(TraceFormat::Csv),
            };
            run(format, args.get(3).map(std::path::Path::new));
        }
        _ => eprintln!("usage: profile_tick tick [N] | run [csv|bin|none]"),
    }
}

/// Runs the example; with `save`, writes the trace there (to compare runs bit for bit).
fn run(format: Option<tasl::runtime::trace::TraceFormat>, save: Option<&std::path::Path>) {
    let (out, wall, bytes) = run_redundancy(SolverKind::Fast, format);
    if let Some(path) = save {
        std::fs::write(path, &bytes).expect("writes the trace");
    }
    let bytes = bytes.len();
    println!(
        "{} ticks, {:.3} s simulated in {:.3} s wall ({:.0}x), trace {} bytes",
        out.ticks,
        out.sim_time,
        wall,
        out.sim_time / wall,
        bytes
    );
}
