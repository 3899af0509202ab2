//! `tasl eval --demos DEMO.csv... --runs TRACE.csv...`: force-imitation metrics between
//! demonstrations and executions (seed 001, section 5.1.3; see docs/metrics.md).

use crate::plotting::{self, Distribution, PlotError};
use clap::Args;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tasl::metrics::{
    bootstrap_wasserstein1, wasserstein1, BootstrapSettings, Episode, MetricsError, SignalChoice,
    Summary, WeightedSample,
};
use thiserror::Error;

/// Arguments of `tasl eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Demonstration CSV files, or directories (see --runs).
    #[arg(long, required = true, num_args = 1..)]
    pub demos: Vec<PathBuf>,
    /// Execution traces, or directories: a directory with a `trace.csv` (a `tasl run --out`
    /// directory) stands for it, any other for its *.csv files, sorted by name.
    #[arg(long, required = true, num_args = 1..)]
    pub runs: Vec<PathBuf>,
    /// The executions' signal: a column, or the norm of a vector or wrench output's columns
    /// [default: the force norm of `fx,fy,fz` or of the one wrench output].
    #[arg(long, value_name = "NAME")]
    pub column: Option<String>,
    /// The demonstrations' signal, as --column [default: the force norm of `fx,fy,fz`].
    #[arg(long, value_name = "NAME")]
    pub demo_column: Option<String>,
    /// Bootstrap resamples of the episodes for the confidence interval of W₁.
    #[arg(long, default_value_t = 1000)]
    pub resamples: usize,
    /// Confidence level of the interval.
    #[arg(long, default_value_t = 0.95)]
    pub level: f64,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the metrics as JSON here.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Draw the weighted ECDFs and histograms here (`.svg` or `.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Histogram bins of --plot.
    #[arg(long, default_value_t = 30)]
    pub bins: usize,
}

/// Why `tasl eval` failed.
#[derive(Debug, Error)]
enum EvalError {
    #[error(transparent)]
    Metrics(#[from] MetricsError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error("{}: no .csv files in the directory", .0.display())]
    EmptyDirectory(PathBuf),
    #[error("{}: {source}", file.display())]
    Io {
        file: PathBuf,
        source: std::io::Error,
    },
}

/// One side's metrics, as printed and written.
#[derive(Serialize)]
struct Side {
    signal: String,
    files: Vec<PathBuf>,
    episodes: usize,
    samples: usize,
    skipped_rows: usize,
    #[serde(flatten)]
    summary: Summary,
}

#[derive(Serialize)]
struct W1 {
    value: f64,
    ci: [f64; 2],
    #[serde(flatten)]
    settings: BootstrapSettings,
}

#[derive(Serialize)]
struct Report {
    demonstrations: Side,
    executions: Side,
    wasserstein1: W1,
}

/// The files `paths` stand for (see [`EvalArgs::runs`]).
fn expand(paths: &[PathBuf]) -> Result<Vec<PathBuf>, EvalError> {
    let mut files = Vec::new();
    for p in paths {
        if !p.is_dir() {
            files.push(p.clone());
            continue;
        }
        let trace = p.join("trace.csv");
        if trace.is_file() {
            files.push(trace);
            continue;
        }
        let io = |source| EvalError::Io {
            file: p.clone(),
            source,
        };
        let mut found: Vec<PathBuf> = std::fs::read_dir(p)
            .map_err(io)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|f| f.is_file() && f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")))
            .collect();
        if found.is_empty() {
            return Err(EvalError::EmptyDirectory(p.clone()));
        }
        found.sort();
        files.extend(found);
    }
    Ok(files)
}

fn load(files: &[PathBuf], column: &Option<String>) -> Result<Vec<Episode>, EvalError> {
    let choice = match column {
        Some(c) => SignalChoice::Column(c.clone()),
        None => SignalChoice::ForceNorm,
    };
    files
        .iter()
        .map(|f| Episode::load(f, &choice).map_err(EvalError::from))
        .collect()
}

fn side(episodes: &[Episode], sample: &WeightedSample) -> Side {
    let mut signals: Vec<&str> = episodes.iter().map(|e| e.signal.as_str()).collect();
    signals.dedup();
    Side {
        signal: signals.join(" / "),
        files: episodes.iter().map(|e| e.source.clone()).collect(),
        episodes: episodes.len(),
        samples: episodes.iter().map(|e| e.values.len()).sum(),
        skipped_rows: episodes.iter().map(|e| e.skipped).sum(),
        summary: sample.summary(),
    }
}

fn run_inner(args: &EvalArgs) -> Result<Report, EvalError> {
    if let Some(p) = &args.plot {
        plotting::Format::of(p)?;
    }
    let demos = load(&expand(&args.demos)?, &args.demo_column)?;
    let runs = load(&expand(&args.runs)?, &args.column)?;
    for (what, e) in [("demonstration", &demos), ("execution", &runs)] {
        if e.len() < 2 {
            eprintln!(
                "warning: one {what} only: the bootstrap cannot vary that side, so the \
                 interval of W1 shows the other side's variability alone"
            );
        }
    }
    let values = |e: &[Episode]| -> Vec<Vec<f64>> { e.iter().map(|e| e.values.clone()).collect() };
    let (u, v) = (values(&demos), values(&runs));
    let su = WeightedSample::equal_mass(&u)?;
    let sv = WeightedSample::equal_mass(&v)?;
    let settings = BootstrapSettings {
        resamples: args.resamples,
        level: args.level,
        seed: args.seed,
    };
    let ci = bootstrap_wasserstein1(&u, &v, &settings)?;
    let report = Report {
        demonstrations: side(&demos, &su),
        executions: side(&runs, &sv),
        wasserstein1: W1 {
            value: wasserstein1(&su, &sv),
            ci: [ci.lower, ci.upper],
            settings,
        },
    };
    if let Some(p) = &args.plot {
        let title = format!(
            "W₁ = {:.4}, {:.0}% CI [{:.4}, {:.4}]",
            report.wasserstein1.value,
            100.0 * args.level,
            ci.lower,
            ci.upper
        );
        let x_label = if report.demonstrations.signal == report.executions.signal {
            report.executions.signal.clone()
        } else {
            format!(
                "{} (demonstrations), {} (executions)",
                report.demonstrations.signal, report.executions.signal
            )
        };
        plotting::render_distributions(
            p,
            &title,
            &x_label,
            &[
                Distribution {
                    label: "demonstrations",
                    sample: &su,
                },
                Distribution {
                    label: "executions",
                    sample: &sv,
                },
            ],
            args.bins,
        )?;
    }
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&report).expect("the report always serializes");
        write(p, &text)?;
    }
    Ok(report)
}

fn write(path: &Path, text: &str) -> Result<(), EvalError> {
    std::fs::write(path, text).map_err(|source| EvalError::Io {
        file: path.to_path_buf(),
        source,
    })
}

fn print(report: &Report, args: &EvalArgs) {
    println!(
        "signal: demonstrations {}, executions {}",
        report.demonstrations.signal, report.executions.signal
    );
    println!(
        "{:<16}{:>9}{:>9}{:>12}{:>12}{:>12}{:>12}",
        "(equal mass)", "episodes", "samples", "mean", "std", "median", "min"
    );
    for (name, s) in [
        ("demonstrations", &report.demonstrations),
        ("executions", &report.executions),
    ] {
        println!(
            "{name:<16}{:>9}{:>9}{:>12.4}{:>12.4}{:>12.4}{:>12.4}",
            s.episodes, s.samples, s.summary.mean, s.summary.std, s.summary.median, s.summary.min
        );
    }
    let w = &report.wasserstein1;
    println!(
        "W1 = {:.4}, {:.0}% CI [{:.4}, {:.4}] ({} bootstrap resamples of the episodes, seed {})",
        w.value,
        100.0 * w.settings.level,
        w.ci[0],
        w.ci[1],
        w.settings.resamples,
        w.settings.seed
    );
    for (what, p) in [("metrics", &args.json), ("plot", &args.plot)] {
        if let Some(p) = p {
            println!("wrote {what} to {}", p.display());
        }
    }
}

/// Runs `tasl eval`: the table on stdout and exit 0, or the error on stderr and exit 1.
pub fn run(args: &EvalArgs) -> ExitCode {
    match run_inner(args) {
        Ok(report) => {
            print(&report, args);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
