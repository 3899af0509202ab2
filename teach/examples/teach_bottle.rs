//! The bottle-opening teacher: five seeded demonstrations of hooking a crown cork and levering
//! it off, recorded in MuJoCo like the paper's passive observation (tracker + F/T sensor).
//!
//! `cargo run --release --features mujoco --example teach_bottle -- --seed 1 -o tasks/bottle/demos`
//! (options: `--demos N`, default 5; `--root DIR`, the repository, default `.`). Each session
//! has its own bottle (position, size, tilt up to ±10°), speed and lever angle
//! (`tasl_teach::bottle::Session::random`); see docs/applications/bottle.md.
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl_teach::bottle::{teach, Session, Setup};

#[derive(Parser)]
#[command(about = "Record seeded bottle-opening demonstrations in MuJoCo")]
struct Args {
    /// Seed of the sessions' variability and of the sensor noise
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder for demo_01.csv, demo_02.csv, ...
    #[arg(short, long)]
    output: PathBuf,
    /// Number of demonstrations
    #[arg(long, default_value_t = 5)]
    demos: u64,
    /// The repository (where tasks/scenes/bottle.xml and urdf/ur5e_opener.urdf are)
    #[arg(long, default_value = ".")]
    root: PathBuf,
    /// How far the hand presses along the blade past the first contact while hooking, m
    /// (default: the teacher's `PRESS`, 5 mm)
    #[arg(long)]
    press: Option<f64>,
    /// The press along the blade at the end of the lever, m (default: the teacher's
    /// `PRESS_LEVER`, 2 mm)
    #[arg(long)]
    press_lever: Option<f64>,
    /// Record without tracker and F/T noise (to inspect the gesture itself)
    #[arg(long)]
    noiseless: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    let mut setup = Setup::shipped(&args.root);
    if args.noiseless {
        setup = setup.noiseless();
    }
    if let Err(e) = std::fs::create_dir_all(&args.output) {
        eprintln!("error: {}: {e}", args.output.display());
        return ExitCode::FAILURE;
    }
    for k in 0..args.demos {
        let mut session = Session::random(args.seed, k);
        if let Some(press) = args.press {
            session.press = press;
        }
        if let Some(press) = args.press_lever {
            session.press_lever = press;
        }
        let outcome = match teach(&setup, &session) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("error: session {}: {e}", k + 1);
                return ExitCode::FAILURE;
            }
        };
        let path = args.output.join(format!("demo_{:02}.csv", k + 1));
        let csv = outcome.demonstration.to_csv_string(5);
        if let Err(e) = std::fs::write(&path, csv) {
            eprintln!("error: {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        let b = &session.bottle;
        println!(
            "{}: bottle at ({:.3}, {:.3}), height {:.3} m, radius {:.4} m, tilt ({:.1}°, {:.1}°); \
             speed {:.2}, lever {:.2} rad; cork turned {:.3} rad ({}), max force {:.1} N, {} samples",
            path.display(),
            b.x,
            b.y,
            b.height,
            b.radius,
            b.tilt_x,
            b.tilt_y,
            session.speed,
            session.lever,
            outcome.cork_max,
            if outcome.opened() { "opened" } else { "NOT opened" },
            outcome.max_force,
            outcome.demonstration.len()
        );
        if !outcome.opened() {
            eprintln!("error: session {} did not open the cork", k + 1);
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
