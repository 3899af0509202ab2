//! `tasl learn`: learn a traPPCA model from demonstration CSV files.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::lfd::model::GROUPS;
use tasl::lfd::{
    learn, load_demonstrations, LatentChoice, LearnOptions, LfdError, PreprocessOptions,
    ScalingMode,
};

/// Signal weighting before PPCA.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ScalingArg {
    /// Divide each signal group by the RMS of its deviations from the mean.
    Std,
    /// Raw SI units.
    None,
}

/// Arguments of `tasl learn`.
#[derive(Args, Debug)]
pub struct LearnArgs {
    /// Demonstration CSV files or directories (their *.csv files, sorted by name).
    #[arg(required = true)]
    pub demos: Vec<PathBuf>,
    /// Output model file (JSON).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Latent dimension M (at most N − 1), or `auto`: the M that maximizes the PPCA likelihood
    /// of each demonstration under the model learned from the others (leave-one-out).
    #[arg(long, conflicts_with = "variance", value_parser = parse_latent)]
    pub latent: Option<LatentChoice>,
    /// Choose M as the smallest explaining this fraction of the variance (default 0.95).
    #[arg(long)]
    pub variance: Option<f64>,
    /// Samples per segment T on the ξ grid.
    #[arg(long, default_value_t = 50)]
    pub samples: usize,
    /// Segments A: 1 (whole demonstration), 2 (approach, contact), 3 (approach, contact,
    /// retract) or more (free and contact phases alternating).
    #[arg(long, default_value_t = 2)]
    pub segments: usize,
    /// Contact when the force norm exceeds this (N)...
    #[arg(long, default_value_t = 0.9)]
    pub force_threshold: f64,
    /// ...or the moment norm exceeds this (Nm).
    #[arg(long, default_value_t = 0.01)]
    pub moment_threshold: f64,
    /// ...on this many consecutive samples...
    #[arg(long, default_value_t = 5)]
    pub debounce: usize,
    /// ...lasting at least this long (s), whatever the sampling rate.
    #[arg(long, default_value_t = 0.02, value_name = "S")]
    pub debounce_time: f64,
    /// Subtract the mean wrench of the first S seconds (free space) from each demonstration,
    /// for F/T recordings that were not balanced before the demonstration (0 = off).
    #[arg(long, default_value_t = 0.0, value_name = "S")]
    pub tare: f64,
    /// Weight w of translation vs rotation in the degree of advancement (eq. 1).
    #[arg(long, default_value_t = 0.5)]
    pub xi_weight: f64,
    /// Local-linear smoothing window (s) applied to the pose before computing ξ (0 = off).
    #[arg(long, default_value_t = 0.2)]
    pub smooth: f64,
    /// Signal weighting before PPCA.
    #[arg(long, value_enum, default_value_t = ScalingArg::Std)]
    pub scaling: ScalingArg,
    /// Relative group weights on top of --scaling, e.g. `position=2,xidot=0.5` (groups:
    /// position, orientation, force, moment, xidot; unnamed groups keep 1).
    #[arg(long, value_name = "GROUP=W,...", value_parser = parse_group_weights)]
    pub weights: Option<[f64; 5]>,
    /// Also write the report as JSON here.
    #[arg(long)]
    pub report: Option<PathBuf>,
}

/// `4` → M = 4, `auto` → held-out likelihood.
fn parse_latent(text: &str) -> Result<LatentChoice, String> {
    if text == "auto" {
        return Ok(LatentChoice::HeldOut);
    }
    text.parse::<usize>()
        .map(LatentChoice::Fixed)
        .map_err(|_| format!("expected a whole number or `auto`, got `{text}`"))
}

/// `position=2,xidot=0.5` → weights in the order of [`GROUPS`].
fn parse_group_weights(text: &str) -> Result<[f64; 5], String> {
    let names: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
    let mut w = [1.0; 5];
    let items = super::parse::parse_assignments(text).map_err(|e| e.to_string())?;
    for (name, v) in items {
        let g = names
            .iter()
            .position(|n| *n == name)
            .ok_or_else(|| format!("unknown group `{name}` (groups: {})", names.join(", ")))?;
        if v <= 0.0 {
            return Err(format!(
                "the {} weight must be finite and > 0, got {v}",
                names[g]
            ));
        }
        w[g] = v;
    }
    Ok(w)
}

fn run_inner(args: &LearnArgs) -> Result<(), LfdError> {
    let preprocess = PreprocessOptions {
        segments: args.segments,
        force_threshold: args.force_threshold,
        moment_threshold: args.moment_threshold,
        debounce: args.debounce,
        debounce_time: args.debounce_time,
        tare_window: args.tare,
        xi_weight: args.xi_weight,
        smooth_window: args.smooth,
        samples: args.samples,
        ..PreprocessOptions::default()
    };
    let latent = match (args.latent, args.variance) {
        (Some(m), _) => m,
        (None, Some(v)) => LatentChoice::Variance(v),
        (None, None) => LatentChoice::Variance(0.95),
    };
    let options = LearnOptions {
        preprocess,
        latent,
        scaling: match args.scaling {
            ScalingArg::Std => ScalingMode::Std,
            ScalingArg::None => ScalingMode::None,
        },
        group_weights: args.weights.unwrap_or([1.0; 5]),
    };
    let demos = load_demonstrations(&args.demos)?;
    for d in demos.iter().filter(|d| !d.ignored_columns.is_empty()) {
        let names: Vec<String> = d
            .ignored_columns
            .iter()
            .map(|c| {
                if c.is_empty() {
                    "(unnamed)".to_string()
                } else {
                    format!("`{c}`")
                }
            })
            .collect();
        eprintln!(
            "warning: {}: ignoring column(s) {}",
            d.source,
            names.join(", ")
        );
    }
    let (model, report) = learn(&demos, &options)?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    model.save(&args.output)?;
    println!(
        "learned {} demonstrations: M = {}, sigma2 = {:.4e} (scaled), wrote {}",
        report.demonstrations.len(),
        report.latent_dim,
        report.sigma2,
        args.output.display()
    );
    for d in &report.demonstrations {
        let segs: Vec<String> = d
            .segments
            .iter()
            .map(|s| {
                format!(
                    "{} rows {}-{} (t {:.3}-{:.3} s)",
                    s.name, s.start_row, s.end_row, s.start_time, s.end_time
                )
            })
            .collect();
        let lat: Vec<String> = d.latent.iter().map(|v| format!("{v:.4}")).collect();
        println!(
            "  {}: {} samples; {}; latent [{}]",
            d.source,
            d.samples,
            segs.join(", "),
            lat.join(", ")
        );
        if let Some(w) = d.wrench_offset {
            println!(
                "    tare: f [{:.3}, {:.3}, {:.3}] N, m [{:.4}, {:.4}, {:.4}] Nm subtracted",
                w[0], w[1], w[2], w[3], w[4], w[5]
            );
        }
    }
    println!("  variance explained per component:");
    for (i, (v, c)) in report
        .variance_explained
        .iter()
        .zip(&report.cumulative_variance)
        .enumerate()
    {
        let mark = if i < report.latent_dim { "*" } else { " " };
        println!(
            "   {mark}{:>3}: {:7.3}%  (cumulative {:7.3}%)",
            i + 1,
            v * 100.0,
            c * 100.0
        );
    }
    let r = &report.rmse;
    println!(
        "  reconstruction RMSE: position {:.3e} m, orientation {:.3e} rad, force {:.3e} N, moment {:.3e} Nm, xidot {:.3e} 1/s",
        r.position_m, r.orientation_rad, r.force_n, r.moment_nm, r.xidot_per_s
    );
    if let Some(b) = model.data().position_drift {
        println!(
            "  unexplained position variation (leave-one-out): a random walk of rate ({:.3e}, {:.3e}, {:.3e}) m² per unit xi, used by `tasl generate --at`",
            b[0], b[1], b[2]
        );
    }
    if let Some(path) = &args.report {
        let text = serde_json::to_string_pretty(&report).expect("report always serializes");
        std::fs::write(path, text).map_err(|source| LfdError::Io {
            file: path.display().to_string(),
            source,
        })?;
    }
    Ok(())
}

/// Run `tasl learn`; errors are printed as `error: ...` and give exit code 1.
pub fn run(args: LearnArgs) -> ExitCode {
    match run_inner(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
