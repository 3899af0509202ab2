//! The contour-following teacher (seed 002, section V.B): five demonstrations recorded by a
//! simulated hand in tasks/scenes/contour.xml, written in the demonstration CSV format.
//!
//! ```sh
//! source .mujoco/env.sh
//! cargo run --release --features mujoco --example teach_contour -- --seed 1 -o tasks/contour/demos
//! ```
//!
//! Options: `--seed N` (the session: workpiece placements, strokes, sensor noise), `-o DIR`,
//! `--count N` (default 5), `--root DIR` (the repository, default `.`). The teacher never
//! sees a controller: see `tasl_teach::contour`.
use std::path::PathBuf;
use std::process::ExitCode;
use tasl_teach::contour::{perform, session, Setup};

struct Options {
    seed: u64,
    out: PathBuf,
    count: usize,
    root: PathBuf,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        seed: 1,
        out: PathBuf::from("tasks/contour/demos"),
        count: 5,
        root: PathBuf::from("."),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--seed" => o.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "-o" | "--out" => o.out = PathBuf::from(value()?),
            "--count" => {
                o.count = value()?.parse().map_err(|e| format!("--count: {e}"))?;
                if o.count == 0 {
                    return Err("--count must be at least 1".into());
                }
            }
            "--root" => o.root = PathBuf::from(value()?),
            "-h" | "--help" => {
                return Err(
                    "usage: teach_contour [--seed N] [-o DIR] [--count N] [--root DIR]".into(),
                )
            }
            other => return Err(format!("unknown argument `{other}` (see --help)")),
        }
    }
    Ok(o)
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("teach_contour: {e}");
            return ExitCode::from(2);
        }
    };
    if let Err(e) = std::fs::create_dir_all(&o.out) {
        eprintln!("teach_contour: cannot create {}: {e}", o.out.display());
        return ExitCode::FAILURE;
    }
    let setup = Setup::shipped(&o.root);
    for (k, (placement, stroke, sensing)) in session(o.seed, o.count).into_iter().enumerate() {
        let outcome = match perform(&setup, placement, &stroke, &sensing) {
            Ok(x) => x,
            Err(e) => {
                eprintln!("teach_contour: demonstration {}: {e}", k + 1);
                return ExitCode::FAILURE;
            }
        };
        let path = o.out.join(format!("demo_{:02}.csv", k + 1));
        if let Err(e) = std::fs::write(&path, outcome.demonstration.to_csv_string(5)) {
            eprintln!("teach_contour: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        println!(
            "{}: workpiece at ({:.3}, {:.3}) m, yaw {:.1} deg; {:.1} N at {:.0} mm/s; \
             coverage {:.0} %, largest force {:.1} N, workpiece moved {:.2} mm",
            path.display(),
            placement.x,
            placement.y,
            placement.yaw.to_degrees(),
            stroke.normal_force,
            stroke.speed * 1000.0,
            outcome.coverage() * 100.0,
            outcome.force_max,
            outcome.displacement_max * 1000.0
        );
    }
    ExitCode::SUCCESS
}
