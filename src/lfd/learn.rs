//! The whole learning pipeline: demonstrations → F̄ → PPCA → [`LearnedModel`], plus a report.

use super::demo::Demonstration;
use super::error::LfdError;
use super::model::{
    LearnedModel, ModelData, Scaling, ScalingMode, Thresholds, FORMAT, GROUPS, SIGNALS, UNITS,
};
use super::ppca::{self, LatentChoice};
use super::preprocess::{
    preprocess, segment_count, xi_grid, PreprocessOptions, Processed, SegmentInfo,
};
use super::D;
use nalgebra::{DMatrix, Quaternion, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// All learning options.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnOptions {
    /// Steps 1–5.
    pub preprocess: PreprocessOptions,
    /// Choice of M.
    pub latent: LatentChoice,
    /// Signal weighting before PPCA.
    pub scaling: ScalingMode,
    /// Relative weight of each signal group (position, orientation, force, moment, ξ̇) in the
    /// fit, applied on top of `scaling`: a group's signals are multiplied by its weight before
    /// PPCA (and divided again in W and b), so a heavier group is reconstructed better by the
    /// M components. All 1 by default.
    pub group_weights: [f64; 5],
}

impl Default for LearnOptions {
    fn default() -> Self {
        LearnOptions {
            preprocess: PreprocessOptions::default(),
            latent: LatentChoice::Variance(0.95),
            scaling: ScalingMode::Std,
            group_weights: [1.0; 5],
        }
    }
}

/// Reconstruction RMSE of the training demonstrations on the ξ grid, per signal group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupRmse {
    /// Position (m).
    pub position_m: f64,
    /// Orientation: angle between data and reconstructed (normalized) quaternion (rad).
    pub orientation_rad: f64,
    /// Force (N).
    pub force_n: f64,
    /// Moment (Nm).
    pub moment_nm: f64,
    /// ξ̇ (1/s).
    pub xidot_per_s: f64,
}

/// Variability of one signal group across the demonstrations against its sample noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupSpread {
    /// Group name (position, orientation, force, moment).
    pub group: String,
    /// RMS deviation of the resampled signals from their mean over the demonstrations (the
    /// `scaling = std` divisor), in the group's units (orientation: quaternion coordinates).
    pub spread: f64,
    /// Estimated per-sample noise standard deviation (same units), see [`sample_noise`].
    pub noise: f64,
}

/// Groups whose spread is below this many noise standard deviations vary only at the noise
/// level: a learning report warns about them (pure noise gives a ratio near 1).
pub(crate) const NOISE_SPREAD_RATIO: f64 = 3.0;

/// Robust per-sample noise standard deviation of signals `lo..hi` (white noise assumed):
/// the median absolute second-difference residual `e_i = x_i − (x_{i−1} + x_{i+1})/2`
/// (variance 1.5 σ² for white noise; the smooth part contributes O(dt²)) over every sample of
/// every demonstration (every `stride`-th sample of long recordings, at least 4096 per
/// demonstration), divided by 0.6745 (median of |N(0, 1)|) and √1.5.
pub(crate) fn sample_noise(processed: &[Processed], lo: usize, hi: usize) -> f64 {
    let mut e: Vec<f64> = Vec::new();
    for p in processed {
        let stride = (p.signals.len() / 4096).max(1);
        for w in p.signals.windows(3).step_by(stride) {
            let residual = |d: usize| (w[1][d] - 0.5 * (w[0][d] + w[2][d])).abs();
            e.extend((lo..hi).map(residual));
        }
    }
    if e.is_empty() {
        return 0.0;
    }
    let mid = e.len() / 2;
    let (_, median, _) = e.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *median / 0.6745 / 1.5f64.sqrt()
}

/// Per-demonstration part of the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemoReport {
    /// Source file.
    pub source: String,
    /// Samples in the file.
    pub samples: usize,
    /// Segment boundaries.
    pub segments: Vec<SegmentInfo>,
    /// The wrench subtracted by `--tare` (`[fx, fy, fz, mx, my, mz]`), if it was used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wrench_offset: Option<[f64; 6]>,
    /// Latent coordinates (posterior mean).
    pub latent: Vec<f64>,
}

/// What `tasl learn` prints and writes with `--report`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnReport {
    /// The demonstrations.
    pub demonstrations: Vec<DemoReport>,
    /// M.
    pub latent_dim: usize,
    /// σ² (scaled space).
    pub sigma2: f64,
    /// Eigenvalues (scaled space).
    pub eigenvalues: Vec<f64>,
    /// Variance explained per component.
    pub variance_explained: Vec<f64>,
    /// Cumulative variance explained.
    pub cumulative_variance: Vec<f64>,
    /// Reconstruction RMSE from the latent coordinates.
    pub rmse: GroupRmse,
    /// Spread and noise of the position, orientation, force and moment groups.
    #[serde(default)]
    pub spread: Vec<GroupSpread>,
    /// Warnings (e.g. a group that varies only at the noise level).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// Assemble F̄ (eq. 3): row n, column `T·A·d + j` = signal d of demonstration n at grid point j.
pub fn assemble(processed: &[Processed]) -> DMatrix<f64> {
    let ta = processed.first().map_or(0, |p| p.resampled.len());
    DMatrix::from_fn(processed.len(), ta * D, |n, col| {
        let (d, j) = (col / ta, col % ta);
        processed[n].resampled[j][d]
    })
}

/// RMS deviation from the mean over the demonstrations of signals `lo..hi` of F̄.
fn group_spread(f: &DMatrix<f64>, ta: usize, lo: usize, hi: usize) -> f64 {
    let n = f.nrows();
    let mut ss = 0.0;
    for col in lo * ta..hi * ta {
        let c = f.column(col);
        let mean = c.sum() / n as f64;
        ss += c.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
    }
    (ss / ((hi - lo) * ta * n) as f64).sqrt()
}

/// Per-signal divisors for `mode` and the group weights, computed from the rows of F̄.
fn scaling_factors(f: &DMatrix<f64>, ta: usize, mode: ScalingMode, weights: &[f64; 5]) -> Vec<f64> {
    let mut out = vec![1.0; D];
    if mode == ScalingMode::None {
        for (&(_, lo, hi), w) in GROUPS.iter().zip(weights) {
            out[lo..hi].iter_mut().for_each(|v| *v = 1.0 / w);
        }
        return out;
    }
    let n = f.nrows();
    for (&(_, lo, hi), w) in GROUPS.iter().zip(weights) {
        let mut ss = 0.0;
        let mut count = 0usize;
        for d in lo..hi {
            for j in 0..ta {
                let col = f.column(d * ta + j);
                let mean = col.sum() / n as f64;
                ss += col.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
                count += n;
            }
        }
        let rms = (ss / count as f64).sqrt();
        // A group without variability keeps unit scale instead of amplifying rounding noise.
        let factor = if rms > 1e-9 { rms } else { 1.0 };
        out[lo..hi].iter_mut().for_each(|v| *v = factor / w);
    }
    out
}

/// The options' group weights and latent dimension, and enough demonstrations for it.
fn check_options(demos: &[Demonstration], options: &LearnOptions) -> Result<(), LfdError> {
    for (&(name, _, _), w) in GROUPS.iter().zip(&options.group_weights) {
        if !(w.is_finite() && *w > 0.0) {
            return Err(LfdError::InvalidOption(format!(
                "the {name} weight must be finite and > 0, got {w}"
            )));
        }
    }
    if let LatentChoice::Fixed(m) = options.latent {
        if m == 0 {
            return Err(LfdError::InvalidOption(
                "--latent must be at least 1".into(),
            ));
        }
        if demos.len() < m + 1 {
            return Err(LfdError::TooFewDemonstrations {
                found: demos.len(),
                latent: m,
                needed: m + 1,
            });
        }
    }
    if demos.len() < 2 {
        return Err(LfdError::TooFewDemonstrations {
            found: demos.len(),
            latent: 1,
            needed: 2,
        });
    }
    Ok(())
}

/// Every demonstration preprocessed; a segment count that differs names every file's count.
fn preprocess_all(
    demos: &[Demonstration],
    o: &PreprocessOptions,
) -> Result<Vec<Processed>, LfdError> {
    let results: Vec<Result<Processed, LfdError>> =
        demos.iter().map(|d| preprocess(d, o)).collect();
    if results
        .iter()
        .any(|r| matches!(r, Err(LfdError::SegmentCount { .. })))
    {
        // Name every file's count, not only the first mismatch.
        let counts = results
            .iter()
            .zip(demos)
            .map(|(r, d)| match r {
                Ok(p) => (d.source.clone(), p.segments.len()),
                Err(_) => (d.source.clone(), segment_count(d, o)),
            })
            .collect();
        return Err(LfdError::SegmentCount {
            expected: o.segments,
            counts,
        });
    }
    results.into_iter().collect()
}

/// A warning for each group that varies across the demonstrations only at its noise level.
fn noise_warnings(spread: &[GroupSpread], scaling: ScalingMode, m: usize) -> Vec<String> {
    let mut warnings = Vec::new();
    for g in spread {
        if g.spread > 0.0 && g.spread < NOISE_SPREAD_RATIO * g.noise {
            let scaled_note = if scaling == ScalingMode::Std {
                "; scaled to the weight of the other groups, its noise claims principal components"
            } else {
                ""
            };
            warnings.push(format!(
                "the {} group varies across the demonstrations only at its noise level (spread {:.3e}, sample noise {:.3e}){scaled_note} (M = {m}); consider --weights {}=0.01, --scaling none or --latent auto",
                g.group, g.spread, g.noise, g.group
            ));
        }
    }
    warnings
}

/// The model's data from the fit on the scaled signals (`factors` undo the scaling).
fn model_data(
    demos: &[Demonstration],
    options: &LearnOptions,
    fit: &ppca::PpcaFit,
    factors: Vec<f64>,
    training_latent: &[Vec<f64>],
) -> ModelData {
    let o = &options.preprocess;
    let ta = o.samples * o.segments;
    let m = fit.w.ncols();
    let xi = xi_grid(o.samples, o.segments);
    let mean: Vec<Vec<f64>> = (0..ta)
        .map(|j| (0..D).map(|d| fit.mean[d * ta + j] * factors[d]).collect())
        .collect();
    let basis: Vec<Vec<Vec<f64>>> = (0..ta)
        .map(|j| {
            (0..D)
                .map(|d| {
                    (0..m)
                        .map(|c| fit.w[(d * ta + j, c)] * factors[d])
                        .collect()
                })
                .collect()
        })
        .collect();
    ModelData {
        format: FORMAT.into(),
        version: 1,
        signals: SIGNALS.iter().map(|s| s.to_string()).collect(),
        units: UNITS.iter().map(|s| s.to_string()).collect(),
        segments: o.segments,
        samples_per_segment: o.samples,
        xi,
        mean,
        basis,
        latent_dim: m,
        sigma2: fit.sigma2,
        eigenvalues: fit.eigenvalues.clone(),
        variance_explained: fit.variance_explained.clone(),
        thresholds: Thresholds {
            force: o.force_threshold,
            moment: o.moment_threshold,
            debounce: o.debounce,
            debounce_time: o.debounce_time,
        },
        scaling: Scaling {
            mode: options.scaling,
            factors,
            group_weights: options.group_weights,
        },
        options: o.clone(),
        sources: demos.iter().map(|d| d.source.clone()).collect(),
        training_latent: training_latent.to_vec(),
        position_residual: None,
        position_drift: None,
    }
}

/// The report of a learned model: per demonstration, its segments and latent vector; the
/// fit's spectrum; the reconstruction error, the groups' spread and the warnings.
fn learn_report(
    demos: &[Demonstration],
    processed: &[Processed],
    fit: &ppca::PpcaFit,
    training_latent: &[Vec<f64>],
    (rmse, spread, warnings): (GroupRmse, Vec<GroupSpread>, Vec<String>),
) -> LearnReport {
    let m = fit.w.ncols();
    let mut cum = 0.0;
    let cumulative_variance = fit
        .variance_explained
        .iter()
        .map(|v| {
            cum += v;
            cum
        })
        .collect();
    LearnReport {
        demonstrations: processed
            .iter()
            .zip(demos)
            .zip(training_latent)
            .map(|((p, d), l)| DemoReport {
                source: p.source.clone(),
                samples: d.len(),
                segments: p.segments.clone(),
                wrench_offset: p.wrench_offset,
                latent: l.clone(),
            })
            .collect(),
        latent_dim: m,
        sigma2: fit.sigma2,
        eigenvalues: fit.eigenvalues.clone(),
        variance_explained: fit.variance_explained.clone(),
        cumulative_variance,
        rmse,
        spread,
        warnings,
    }
}

/// Learn a model from already-parsed demonstrations.
pub fn learn(
    demos: &[Demonstration],
    options: &LearnOptions,
) -> Result<(LearnedModel, LearnReport), LfdError> {
    let o = &options.preprocess;
    o.validate()?;
    check_options(demos, options)?;
    let processed = preprocess_all(demos, o)?;
    let ta = o.samples * o.segments;
    let f = assemble(&processed);
    let factors = scaling_factors(&f, ta, options.scaling, &options.group_weights);
    let scaled = DMatrix::from_fn(f.nrows(), f.ncols(), |n, col| {
        f[(n, col)] / factors[col / ta]
    });
    // Noise per signal: within a group the noise can differ too (a quaternion's w barely
    // moves when x, y, z carry noise).
    let groups: Vec<std::ops::Range<usize>> = (0..D).map(|d| d * ta..(d + 1) * ta).collect();
    let fit = ppca::fit_grouped(&scaled, options.latent, &groups)?;
    let m = fit.w.ncols();
    let spread: Vec<GroupSpread> = GROUPS[..4]
        .iter()
        .map(|&(name, lo, hi)| GroupSpread {
            group: name.to_string(),
            spread: group_spread(&f, ta, lo, hi),
            noise: sample_noise(&processed, lo, hi),
        })
        .collect();
    let warnings = noise_warnings(&spread, options.scaling, m);
    let training_latent: Vec<Vec<f64>> = (0..demos.len())
        .map(|n| fit.latent.row(n).iter().cloned().collect())
        .collect();
    let data = model_data(demos, options, &fit, factors, &training_latent);
    let model = LearnedModel::from_data("<learned model>", data)?;
    let rmse = reconstruction_rmse(&model, &f, &training_latent, ta);
    let mut data = model.data().clone();
    data.position_residual = Some(rmse.position_m.powi(2));
    let factors = data.scaling.factors.clone();
    data.position_drift = position_drift(&scaled, &factors, &data.xi, m, &groups)?;
    let model = LearnedModel::from_data("<learned model>", data)?;
    let report = learn_report(
        demos,
        &processed,
        &fit,
        &training_latent,
        (rmse, spread, warnings),
    );
    Ok((model, report))
}

/// Per axis (x, y, z), the rate β (m² per unit of ξ) at which the position variation that M
/// components do not explain grows along the path, or `None` with fewer than three
/// demonstrations.
///
/// Estimated out of sample, because that is the variation conditioning meets: for every
/// demonstration n, PPCA with min(M, N − 2) components is fitted to the others, and n's
/// positions are projected onto that model's position basis by least squares (the best latent
/// vector n could get). The squared residuals, averaged over n, give a variance v_a(ξ) per axis
/// on the ξ grid; β_a is the least-squares fit of `v_a(ξ) ≈ β_a ξ`, the variance of a random
/// walk that starts at 0 at ξ = 0, where every relative position is 0. (The in-sample residual
/// of the fit itself is far smaller: with six demonstrations the components fit the
/// training set's own deviations.)
pub fn position_drift(
    scaled: &DMatrix<f64>,
    factors: &[f64],
    xi: &[f64],
    m: usize,
    groups: &[std::ops::Range<usize>],
) -> Result<Option<[f64; 3]>, LfdError> {
    let n = scaled.nrows();
    let ta = xi.len();
    if n < 3 || m == 0 {
        return Ok(None);
    }
    let inner_m = m.min(n - 2);
    let mut v = vec![[0.0f64; 3]; ta];
    for held in 0..n {
        let rows: Vec<usize> = (0..n).filter(|&i| i != held).collect();
        let x = DMatrix::from_fn(n - 1, scaled.ncols(), |i, c| scaled[(rows[i], c)]);
        let fit = ppca::fit_grouped(&x, LatentChoice::Fixed(inner_m), groups)?;
        // Position rows in metres, ordered (axis, ξ sample).
        let wp = DMatrix::from_fn(3 * ta, inner_m, |row, c| {
            let (a, j) = (row / ta, row % ta);
            fit.w[(a * ta + j, c)] * factors[a]
        });
        let r = nalgebra::DVector::from_fn(3 * ta, |row, _| {
            let (a, j) = (row / ta, row % ta);
            (scaled[(held, a * ta + j)] - fit.mean[a * ta + j]) * factors[a]
        });
        let chi = wp
            .clone()
            .svd(true, true)
            .solve(&r, 1e-12)
            .map_err(|_| LfdError::Svd)?;
        let res = &r - &wp * chi;
        for (row, e) in res.iter().enumerate() {
            v[row % ta][row / ta] += e * e / n as f64;
        }
    }
    let xx: f64 = xi.iter().map(|x| x * x).sum();
    let mut beta = [0.0; 3];
    for (a, b) in beta.iter_mut().enumerate() {
        let xv: f64 = xi.iter().zip(&v).map(|(x, v)| x * v[a]).sum();
        *b = if xx > 0.0 { (xv / xx).max(0.0) } else { 0.0 };
    }
    Ok(beta.iter().all(|b| b.is_finite()).then_some(beta))
}

/// RMSE of `W χ_n + b` against F̄ on the grid, per group.
fn reconstruction_rmse(
    model: &LearnedModel,
    f: &DMatrix<f64>,
    latent: &[Vec<f64>],
    ta: usize,
) -> GroupRmse {
    let data = model.data();
    let mut sums = [0.0f64; 5];
    let mut counts = [0usize; 5];
    for (n, chi) in latent.iter().enumerate() {
        for j in 0..ta {
            let rec: Vec<f64> = (0..D)
                .map(|d| {
                    data.mean[j][d]
                        + data.basis[j][d]
                            .iter()
                            .zip(chi)
                            .map(|(w, c)| w * c)
                            .sum::<f64>()
                })
                .collect();
            let orig: Vec<f64> = (0..D).map(|d| f[(n, d * ta + j)]).collect();
            for (g, &(_, lo, hi)) in GROUPS.iter().enumerate() {
                if g == 1 {
                    let qa = UnitQuaternion::from_quaternion(Quaternion::new(
                        orig[6], orig[3], orig[4], orig[5],
                    ));
                    let qb = UnitQuaternion::from_quaternion(Quaternion::new(
                        rec[6], rec[3], rec[4], rec[5],
                    ));
                    sums[g] += qa.angle_to(&qb).powi(2);
                    counts[g] += 1;
                } else {
                    for d in lo..hi {
                        sums[g] += (orig[d] - rec[d]).powi(2);
                        counts[g] += 1;
                    }
                }
            }
        }
    }
    let r = |g: usize| (sums[g] / counts[g].max(1) as f64).sqrt();
    GroupRmse {
        position_m: r(0),
        orientation_rad: r(1),
        force_n: r(2),
        moment_nm: r(3),
        xidot_per_s: r(4),
    }
}
