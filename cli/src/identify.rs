//! `tasl identify`: fit a robot's dynamic parameters to a joint recording (seed 000, appendix):
//! gravity from the static samples, then inertia and friction from the moving ones.
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::dynamics::identify::{identify_split, IdentifyOptions, DEFAULT_RIDGE};
use tasl::dynamics::recording::read_recording;
use tasl::robot::RobotModel;

/// Arguments of `tasl identify`.
#[derive(Debug, Clone, Args)]
pub struct IdentifyArgs {
    /// Joint recordings (CSV: `time`, `q.J`, `tau.J` for every joint J, optionally `qd.J`,
    /// `qdd.J`), e.g. the scene.csv of `tasl run --robot mujoco --record torques`.
    #[arg(required = true)]
    pub recordings: Vec<PathBuf>,
    /// A recording that stops at poses: its static samples give the gravity parameters, and
    /// the recordings above then give only the inertia and friction (the two modes of seed
    /// 000's appendix). Without it, the recordings' static samples give the gravity.
    #[arg(long = "static", value_name = "STOPS.csv")]
    pub stops: Option<PathBuf>,
    /// The robot's URDF (its tree and joint axes; its inertials are what is re-fitted).
    #[arg(long)]
    pub urdf: PathBuf,
    /// Output parameters (JSON), for `tasl run --wrench-from-torques … --dynamics-params`.
    #[arg(long, short)]
    pub output: PathBuf,
    /// Ridge parameter λ on unit-norm regressor columns.
    #[arg(long, default_value_t = DEFAULT_RIDGE, value_parser = super::parse::parse_nonnegative)]
    pub ridge: f64,
    /// A sample is static (gravity fit) when every |q̇| is below this (rad/s)…
    #[arg(long, default_value_t = 1e-3, value_parser = super::parse::parse_nonnegative)]
    pub static_velocity: f64,
    /// …and every |q̈| below this (rad/s²).
    #[arg(long, default_value_t = 1e-2, value_parser = super::parse::parse_nonnegative)]
    pub static_acceleration: f64,
}

/// Runs `tasl identify`.
pub fn run(args: &IdentifyArgs) -> ExitCode {
    match execute(args) {
        Ok(message) => {
            eprintln!("{message}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn execute(args: &IdentifyArgs) -> Result<String, String> {
    let model = RobotModel::from_file(&args.urdf).map_err(|e| e.to_string())?;
    let read = |path: &PathBuf| -> Result<Vec<_>, String> {
        let file = path.display().to_string();
        let text =
            tasl::support::input_file::read_text(tasl::support::input_file::FileKind::Csv, path)
                .map_err(|e| format!("{file}: cannot read: {e}"))?;
        read_recording(&model, &text, &file).map_err(|e| e.to_string())
    };
    let mut samples = Vec::new();
    for path in &args.recordings {
        samples.extend(read(path)?);
    }
    let stops = args.stops.as_ref().map(read).transpose()?;
    let options = IdentifyOptions {
        ridge: args.ridge,
        static_velocity: args.static_velocity,
        static_acceleration: args.static_acceleration,
        ..IdentifyOptions::default()
    };
    let stops = stops.as_deref().unwrap_or(&samples);
    let fit = identify_split(&model, stops, &samples, &options).map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(&fit).expect("parameters serialize");
    std::fs::write(&args.output, json)
        .map_err(|e| format!("{}: cannot write: {e}", args.output.display()))?;
    let worst = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(*x));
    Ok(format!(
        "{}: {} static and {} moving samples; RMS torque residual up to {:.4} (gravity fit) and {:.4} (full model) N·m",
        args.output.display(),
        fit.report.static_samples,
        fit.report.moving_samples,
        worst(&fit.report.gravity_rms),
        worst(&fit.report.full_rms)
    ))
}
