//! Write seeded synthetic approach-and-contact demonstrations as CSV files.
//!
//! `cargo run --example synth_demos -- OUT_DIR [--demos N] [--seed S] [--samples K]`
//! (defaults: 5 demonstrations, seed 1, 120 Hz). Positions are written with 5 decimals of a
//! metre (0.01 mm), enough for the simulated tracker noise.
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::lfd::synth::{synthesize, SynthConfig};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut out: Option<PathBuf> = None;
    let mut cfg = SynthConfig::default();
    while let Some(a) = args.next() {
        let mut num = |name: &str| -> Option<u64> {
            let v = args.next().and_then(|v| v.parse().ok());
            if v.is_none() {
                eprintln!("error: {name} needs a non-negative integer");
            }
            v
        };
        match a.as_str() {
            "--demos" => match num("--demos") {
                Some(v) => cfg.demos = v as usize,
                None => return ExitCode::from(2),
            },
            "--seed" => match num("--seed") {
                Some(v) => cfg.seed = v,
                None => return ExitCode::from(2),
            },
            "--samples" => match num("--samples") {
                Some(v) => cfg.target_samples = Some(v as usize),
                None => return ExitCode::from(2),
            },
            _ if out.is_none() && !a.starts_with("--") => out = Some(PathBuf::from(a)),
            _ => {
                eprintln!("error: unexpected argument `{a}`");
                return ExitCode::from(2);
            }
        }
    }
    let Some(out) = out else {
        eprintln!("usage: synth_demos OUT_DIR [--demos N] [--seed S] [--samples K]");
        return ExitCode::from(2);
    };
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("error: {}: {e}", out.display());
        return ExitCode::from(1);
    }
    for (k, demo) in synthesize(&cfg).iter().enumerate() {
        let path = out.join(format!("demo_{:02}.csv", k + 1));
        if let Err(e) = std::fs::write(&path, demo.to_csv_string(5)) {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::from(1);
        }
        println!("{}: {} samples", path.display(), demo.len());
    }
    ExitCode::SUCCESS
}
