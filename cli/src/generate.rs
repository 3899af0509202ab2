//! `tasl generate`: sample a learned model into a CSV.

use clap::Args;
use nalgebra::Vector3;
use std::fmt::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use tasl::lfd::model::PositionTarget;
use tasl::lfd::model::SIGNALS;
use tasl::lfd::{LearnedModel, LfdError};

/// Arguments of `tasl generate`.
#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// The model file (JSON from `tasl learn`).
    pub model: PathBuf,
    /// Condition at this degree of advancement (with --position); repeat it (or give a
    /// comma-separated list) to condition on several points at once, e.g. start and end.
    #[arg(
        long,
        requires = "position",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub at: Vec<f64>,
    /// Required position p_f(XI) = x,y,z (m, relative to the initial pose), one per --at,
    /// in the same order.
    #[arg(
        long,
        requires = "at",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub position: Vec<f64>,
    /// Bound on the latent norm ‖χ‖ when conditioning (default 50·√M, fifty prior standard
    /// deviations per dimension).
    #[arg(long, value_name = "NORM")]
    pub max_latent: Option<f64>,
    /// Observation-noise variance (m²) for conditioning, or `residual`: the training
    /// reconstruction's mean squared position error (generalizes better, see
    /// docs/learning-quality.md); default: the model's σ² in position units.
    #[arg(long, value_parser = parse_noise)]
    pub noise: Option<NoiseArg>,
    /// How conditioning treats the position variation that the model's components do not
    /// explain: `learned` (default) models it as a random walk from the start with the rate
    /// `tasl learn` estimated by leave-one-out, so a target is met by a smooth correction that
    /// grows along the path (it generalizes better, see docs/learning-quality.md); `none` is
    /// the paper's conditioning, a latent vector alone. Models learned before the rate
    /// existed condition as with `none`.
    #[arg(long, value_enum, default_value_t = DriftArg::Learned)]
    pub drift: DriftArg,
    /// Number of equally spaced ξ samples over the model's range.
    #[arg(long, default_value_t = 201)]
    pub samples: usize,
    /// Output CSV.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The `--drift` value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DriftArg {
    /// The model's learned random-walk rate.
    Learned,
    /// No random walk: the paper's conditioning.
    None,
}

/// The `--noise` value.
#[derive(Clone, Copy, Debug)]
pub enum NoiseArg {
    /// A variance in m².
    Variance(f64),
    /// The model's position residual.
    Residual,
}

fn parse_noise(text: &str) -> Result<NoiseArg, String> {
    if text == "residual" {
        return Ok(NoiseArg::Residual);
    }
    text.parse::<f64>()
        .map(NoiseArg::Variance)
        .map_err(|_| format!("expected a variance in m² or `residual`, got `{text}`"))
}

fn run_inner(args: &GenerateArgs) -> Result<(), LfdError> {
    let model = LearnedModel::load(&args.model)?;
    if args.samples < 2 {
        return Err(LfdError::InvalidOption(format!(
            "--samples must be at least 2, got {}",
            args.samples
        )));
    }
    let conditioned = if args.at.is_empty() {
        None
    } else {
        let (lo, hi) = model.xi_range();
        for &xi in &args.at {
            if !xi.is_finite() || xi < lo || xi > hi {
                return Err(LfdError::InvalidOption(format!(
                    "--at {xi} is outside the model's range [{lo}, {hi}]"
                )));
            }
        }
        if args.position.len() != 3 * args.at.len() || args.position.iter().any(|v| !v.is_finite())
        {
            return Err(LfdError::InvalidOption(format!(
                "--position needs three finite numbers x,y,z per --at ({} --at, {} numbers)",
                args.at.len(),
                args.position.len()
            )));
        }
        let noise = match args.noise {
            Some(NoiseArg::Variance(v)) => v,
            Some(NoiseArg::Residual) => model.position_residual(),
            None => model.position_noise(),
        };
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(LfdError::InvalidOption(format!(
                "--noise must be finite and >= 0, got {noise}"
            )));
        }
        if let Some(b) = args.max_latent {
            if !(b.is_finite() && b > 0.0) {
                return Err(LfdError::InvalidOption(format!(
                    "--max-latent must be finite and > 0, got {b}"
                )));
            }
        }
        let targets: Vec<PositionTarget> = args
            .at
            .iter()
            .zip(args.position.chunks_exact(3))
            .map(|(&xi, p)| PositionTarget {
                xi,
                position: Vector3::new(p[0], p[1], p[2]),
            })
            .collect();
        let drift = match args.drift {
            DriftArg::Learned => model.position_drift(),
            DriftArg::None => [0.0; 3],
        };
        let c = model.condition_with_drift(&targets, noise, &drift, args.max_latent);
        let lat: Vec<String> = c.chi.iter().map(|v| format!("{v:.6}")).collect();
        println!(
            "latent [{}] (noise variance {noise:.3e} m²)",
            lat.join(", ")
        );
        if let Some(d) = &c.drift {
            println!(
                "random-walk rate ({:.3e}, {:.3e}, {:.3e}) m² per unit xi",
                d.rate[0], d.rate[1], d.rate[2]
            );
        }
        for t in &targets {
            let g = model.generate_conditioned(t.xi, &c);
            println!(
                "  p_f({}) = ({:.5}, {:.5}, {:.5}) m",
                t.xi, g.position.x, g.position.y, g.position.z
            );
        }
        for w in c.warnings(&targets) {
            eprintln!("warning: {w}");
        }
        Some(c)
    };
    let (lo, hi) = model.xi_range();
    let mut s = String::new();
    s.push_str("xi,");
    s.push_str(&SIGNALS.join(","));
    s.push('\n');
    let zero = vec![0.0; model.latent_dim()];
    for k in 0..args.samples {
        let xi = lo + (hi - lo) * k as f64 / (args.samples - 1) as f64;
        let g = match &conditioned {
            Some(c) => model.generate_conditioned(xi, c),
            None => model.generate(xi, &zero),
        };
        let q = g.orientation.quaternion().coords;
        let _ = writeln!(
            s,
            "{xi:.6},{:.8},{:.8},{:.8},{:.8},{:.8},{:.8},{:.8},{:.6},{:.6},{:.6},{:.7},{:.7},{:.7},{:.7}",
            g.position.x, g.position.y, g.position.z, q[0], q[1], q[2], q[3], g.force.x,
            g.force.y, g.force.z, g.moment.x, g.moment.y, g.moment.z, g.xidot
        );
    }
    std::fs::write(&args.output, s).map_err(|source| LfdError::Io {
        file: args.output.display().to_string(),
        source,
    })?;
    println!(
        "wrote {} samples to {}",
        args.samples,
        args.output.display()
    );
    Ok(())
}

/// Run `tasl generate`; errors are printed as `error: ...` and give exit code 1.
pub fn run(args: GenerateArgs) -> ExitCode {
    match run_inner(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
