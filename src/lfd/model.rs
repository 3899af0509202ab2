//! The learned traPPCA model: JSON file format, continuous evaluation (eq. 9) and conditioning.

use super::error::LfdError;
use super::preprocess::PreprocessOptions;
use super::spline::{CubicSpline, SplineKnots};
use super::D;
use nalgebra::{DMatrix, DVector, Quaternion, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Signal names in model order (the `signals` key).
pub const SIGNALS: [&str; D] = [
    "px", "py", "pz", "qx", "qy", "qz", "qw", "fx", "fy", "fz", "mx", "my", "mz", "xidot",
];

/// Units of the signals (the `units` key).
pub(crate) const UNITS: [&str; D] = [
    "m", "m", "m", "1", "1", "1", "1", "N", "N", "N", "Nm", "Nm", "Nm", "1/s",
];

/// Signal groups: (name, first signal, one past the last).
pub const GROUPS: [(&str, usize, usize); 5] = [
    ("position", 0, 3),
    ("orientation", 3, 7),
    ("force", 7, 10),
    ("moment", 10, 13),
    ("xidot", 13, 14),
];

/// Identifier written in the `format` key.
pub(crate) const FORMAT: &str = "tasl-trappca";

/// Contact-detection settings used for learning (the `thresholds` key).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Thresholds {
    /// Force-norm threshold (N).
    pub force: f64,
    /// Moment-norm threshold (Nm).
    pub moment: f64,
    /// Consecutive samples required.
    pub debounce: usize,
    /// Minimum duration of the run (s); absent in files written before it existed.
    #[serde(default)]
    pub debounce_time: f64,
}

/// How signals were weighed against each other before PPCA.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScalingMode {
    /// Each signal group divided by the RMS of its deviations from the mean.
    Std,
    /// No scaling (raw SI units).
    None,
}

/// The `scaling` key: per-signal divisors applied before PPCA. `mean` and `basis` in the file
/// are in physical units (the scaling is already undone); `eigenvalues` and `sigma2` are in
/// the scaled space (physical noise variance of signal d is `sigma2 * factors[d]²`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scaling {
    /// The mode.
    pub mode: ScalingMode,
    /// One divisor per signal (the group weights are folded in).
    pub factors: Vec<f64>,
    /// The group weights used (position, orientation, force, moment, ξ̇).
    #[serde(default = "unit_weights")]
    pub group_weights: [f64; 5],
}

fn unit_weights() -> [f64; 5] {
    [1.0; 5]
}

/// The serialized model (the JSON object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelData {
    /// Always [`FORMAT`].
    pub format: String,
    /// File format version (1).
    pub version: u32,
    /// The D signal names, [`SIGNALS`].
    pub signals: Vec<String>,
    /// Units per signal, [`UNITS`].
    pub units: Vec<String>,
    /// Number of segments A.
    pub segments: usize,
    /// Samples per segment T.
    pub samples_per_segment: usize,
    /// The T·A grid values of ξ (the boundary value appears twice, once per segment).
    pub xi: Vec<f64>,
    /// b: T·A rows × D.
    pub mean: Vec<Vec<f64>>,
    /// W: T·A × D × M.
    pub basis: Vec<Vec<Vec<f64>>>,
    /// M.
    pub latent_dim: usize,
    /// σ² (scaled space).
    pub sigma2: f64,
    /// Non-zero eigenvalues of the (scaled) sample covariance.
    pub eigenvalues: Vec<f64>,
    /// Fraction of variance per eigenvalue.
    pub variance_explained: Vec<f64>,
    /// Contact thresholds used.
    pub thresholds: Thresholds,
    /// Scaling.
    pub scaling: Scaling,
    /// All preprocessing options used.
    pub options: PreprocessOptions,
    /// Source files of the demonstrations.
    pub sources: Vec<String>,
    /// Latent coordinates (posterior means) of the training demonstrations, N × M.
    pub training_latent: Vec<Vec<f64>>,
    /// Mean squared reconstruction error of the training positions on the ξ grid (m²), the
    /// position group's own residual variance; absent in files written before it existed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_residual: Option<f64>,
    /// Per axis (x, y, z), the rate β (m² per unit of ξ) at which the position variation that
    /// the M components do not explain grows along the path, estimated by leave-one-out when
    /// learning ([`crate::lfd::learn::position_drift`]). Conditioning models that variation as a
    /// random walk from the common start (see [`LearnedModel::condition_with_drift`]). Absent
    /// in files written before it existed; conditioning is then the paper's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_drift: Option<[f64; 3]>,
}

#[derive(Clone, Debug)]
struct SegmentSplines {
    lo: f64,
    hi: f64,
    mean: Vec<CubicSpline>,
    /// `basis[d][m]`.
    basis: Vec<Vec<CubicSpline>>,
}

/// A learned traPPCA model with its continuous splines W(ξ), b(ξ).
///
/// Continuity: each segment has its own not-a-knot splines over its T samples; ξ = 1 (the
/// segment boundary) is a break point where the model is continuous in value (both segments
/// are resampled from the same boundary sample) but not in derivative — the contact is a kink in
/// the motion and the start of the wrench ramp, and one C² spline across it would ring. At a
/// boundary the earlier segment is used (ξ ≤ 1 is the approach). Outside `[xi[0], xi[last]]`
/// ξ is clamped, with zero ξ-derivative.
#[derive(Clone, Debug)]
pub struct LearnedModel {
    data: ModelData,
    splines: Vec<SegmentSplines>,
    /// Per signal group, the largest Frobenius norm of the group's rows of W over the ξ grid:
    /// the model-wide scale that conditioning cut-offs are relative to.
    group_scale: [f64; 5],
    /// Per signal, `[min, max]` of the reconstructed training demonstrations over the ξ grid.
    signal_range: [[f64; 2]; D],
}

/// Singular values of the stacked position basis below this fraction of the model-wide position
/// scale ([`LearnedModel::group_scale`]) are treated as zero when conditioning: they are
/// rounding noise (e.g. at ξ = 0, where every demonstration starts at its own origin), and
/// inverting them is what made conditioning at M = N − 1 blow up.
pub(crate) const CONDITION_CUTOFF: f64 = 1e-6;

/// Default bound on ‖χ‖ for conditioning, per √M: χ ~ N(0, I) a priori, so ‖χ‖ = 50√M is fifty
/// prior standard deviations in every direction. Far enough out that no request the
/// demonstrations support is affected; it only stops blow-ups (see also the warning at
/// [`LATENT_WARN_PER_SQRT_M`]).
pub(crate) const LATENT_BOUND_PER_SQRT_M: f64 = 50.0;

/// Conditioning warns when ‖χ‖ exceeds this many prior standard deviations per √M.
pub(crate) const LATENT_WARN_PER_SQRT_M: f64 = 3.0;

/// One position requirement `p_f(ξ) = position` for conditioning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionTarget {
    /// Degree of advancement ξ.
    pub xi: f64,
    /// Required position (m, relative to the initial pose).
    pub position: Vector3<f64>,
}

/// Result of [`LearnedModel::condition`].
#[derive(Clone, Debug, PartialEq)]
pub struct Conditioned {
    /// The latent vector χ (M entries).
    pub chi: Vec<f64>,
    /// `‖p_f(ξ_k, χ) − p_k‖` per target (m).
    pub misses: Vec<f64>,
    /// ‖χ‖.
    pub latent_norm: f64,
    /// The bound on ‖χ‖ that was applied.
    pub latent_bound: f64,
    /// True when the unbounded solution exceeded the bound and χ was shrunk onto it.
    pub bounded: bool,
    /// Directions of the stacked position basis that were dropped as rounding noise.
    pub dropped_directions: usize,
    /// Noise variance used (m²).
    pub noise: f64,
    /// The random-walk part of the conditioned position, when conditioning modelled it
    /// ([`LearnedModel::condition_with_drift`]); `None` for the paper's conditioning.
    pub drift: Option<DriftCorrection>,
}

/// The random-walk part of a conditioned position: per axis a,
/// `Δp_a(ξ) = β_a Σ_k min(ξ, ξ_k) α_{k,a}`, the posterior mean of a random walk with rate β_a
/// that starts at 0 at ξ = 0 (where every relative position is 0), given what the M components
/// leave of the targets. It passes through the targets' residuals as a Brownian bridge does:
/// linear between targets, constant after the last one, and never larger than the largest
/// residual.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftCorrection {
    /// β per axis (m² per unit of ξ).
    pub rate: [f64; 3],
    /// The targets' ξ (clamped to the model's range).
    pub xi: Vec<f64>,
    /// α per target (1/m … the whitened residuals; see [`LearnedModel::condition_with_drift`]).
    pub alpha: Vec<Vector3<f64>>,
}

impl DriftCorrection {
    /// Δp(ξ) (m).
    pub fn at(&self, xi: f64) -> Vector3<f64> {
        let mut out = Vector3::zeros();
        for (xk, a) in self.xi.iter().zip(&self.alpha) {
            let k = xi.min(*xk).max(0.0);
            for ax in 0..3 {
                out[ax] += self.rate[ax] * k * a[ax];
            }
        }
        out
    }
}

impl Conditioned {
    /// The random-walk correction Δp(ξ) to add to `p_f(ξ, χ)` (zero without drift).
    pub fn position_correction(&self, xi: f64) -> Vector3<f64> {
        self.drift
            .as_ref()
            .map_or_else(Vector3::zeros, |d| d.at(xi))
    }

    /// Human-readable warnings: targets that are missed by more than three noise standard
    /// deviations (plus 1 µm), and a latent vector far out in the prior.
    pub fn warnings(&self, targets: &[PositionTarget]) -> Vec<String> {
        let m = self.chi.len().max(1) as f64;
        let mut out = Vec::new();
        let tol = 3.0 * self.noise.max(0.0).sqrt() + 1e-6;
        for (t, miss) in targets.iter().zip(&self.misses) {
            if *miss > tol {
                let why = if self.bounded {
                    "meeting it needs a latent vector beyond the bound"
                } else {
                    "the model cannot reach it there: too little variance in that direction, or more requirements than latent dimensions"
                };
                out.push(format!(
                    "the requested position ({:.5}, {:.5}, {:.5}) m at xi = {} cannot be met: \
                     missed by {miss:.3e} m ({why})",
                    t.position.x, t.position.y, t.position.z, t.xi
                ));
            }
        }
        if self.latent_norm > LATENT_WARN_PER_SQRT_M * m.sqrt() {
            out.push(format!(
                "latent norm {:.3} exceeds {LATENT_WARN_PER_SQRT_M} prior standard deviations \
                 per sqrt(M) ({:.3}): the request lies outside what the demonstrations show",
                self.latent_norm,
                LATENT_WARN_PER_SQRT_M * m.sqrt()
            ));
        }
        out
    }
}

/// Generated signals at one (ξ, χ).
#[derive(Clone, Debug, PartialEq)]
pub struct Generated {
    /// p_f (m), relative to the initial pose.
    pub position: Vector3<f64>,
    /// R_f as a normalized quaternion (LERP + normalize).
    pub orientation: UnitQuaternion<f64>,
    /// Force (N), task frame.
    pub force: Vector3<f64>,
    /// Moment (Nm), task frame.
    pub moment: Vector3<f64>,
    /// ξ̇_f (1/s).
    pub xidot: f64,
}

fn model_err(file: &str, key: &str, message: impl Into<String>) -> LfdError {
    LfdError::Model {
        file: file.to_string(),
        key: key.to_string(),
        message: message.into(),
    }
}

/// The format, version, signals, units and sizes of a model.
fn check_header(file: &str, data: &ModelData) -> Result<(), LfdError> {
    let e = |k: &str, m: String| model_err(file, k, m);
    if data.format != FORMAT {
        return Err(e(
            "format",
            format!("expected \"{FORMAT}\", got {:?}", data.format),
        ));
    }
    if data.version != 1 {
        return Err(e(
            "version",
            format!("unsupported version {}", data.version),
        ));
    }
    if data.signals.len() != D || data.signals.iter().zip(SIGNALS).any(|(a, b)| a != b) {
        return Err(e(
            "signals",
            format!("expected {:?}, got {:?}", SIGNALS, data.signals),
        ));
    }
    if data.units.len() != D {
        return Err(e(
            "units",
            format!("expected {D} entries, got {}", data.units.len()),
        ));
    }
    let (a, t) = (data.segments, data.samples_per_segment);
    if a == 0 {
        return Err(e("segments", "must be at least 1".into()));
    }
    if t < 2 {
        return Err(e("samples_per_segment", "must be at least 2".into()));
    }
    Ok(())
}

/// The progress knots: finite, strictly increasing within each segment, segments in order.
fn check_xi(file: &str, data: &ModelData) -> Result<(), LfdError> {
    let e = |k: &str, m: String| model_err(file, k, m);
    let (a, t) = (data.segments, data.samples_per_segment);
    let ta = a * t;
    if data.xi.len() != ta {
        return Err(e(
            "xi",
            format!(
                "expected {ta} values (segments × samples_per_segment), got {}",
                data.xi.len()
            ),
        ));
    }
    if let Some(i) = data.xi.iter().position(|v| !v.is_finite()) {
        return Err(e("xi", format!("entry {i} is not finite")));
    }
    for s in 0..a {
        let blk = &data.xi[s * t..(s + 1) * t];
        if blk.windows(2).any(|w| w[1] <= w[0]) {
            return Err(e("xi", format!("segment {s} is not strictly increasing")));
        }
        if s > 0 && blk[0] < data.xi[s * t - 1] {
            return Err(e(
                "xi",
                format!("segment {s} starts before segment {} ends", s - 1),
            ));
        }
    }
    Ok(())
}

/// The mean's and the basis's shapes, and that they are finite.
fn check_mean_and_basis(file: &str, data: &ModelData) -> Result<(), LfdError> {
    let e = |k: &str, m: String| model_err(file, k, m);
    let (a, t) = (data.segments, data.samples_per_segment);
    let ta = a * t;
    if data.mean.len() != ta {
        return Err(e(
            "mean",
            format!("expected {ta} rows, got {}", data.mean.len()),
        ));
    }
    for (j, row) in data.mean.iter().enumerate() {
        if row.len() != D {
            return Err(e(
                "mean",
                format!("row {j} has {} values, expected {D}", row.len()),
            ));
        }
        if let Some(d) = row.iter().position(|v| !v.is_finite()) {
            return Err(e(
                "mean",
                format!("row {j}, signal {} is not finite", SIGNALS[d]),
            ));
        }
    }
    let m = data.latent_dim;
    if data.basis.len() != ta {
        return Err(e(
            "basis",
            format!("expected {ta} rows, got {}", data.basis.len()),
        ));
    }
    for (j, row) in data.basis.iter().enumerate() {
        if row.len() != D {
            return Err(e(
                "basis",
                format!("row {j} has {} signals, expected {D}", row.len()),
            ));
        }
        for (d, col) in row.iter().enumerate() {
            if col.len() != m {
                return Err(e(
                    "basis",
                    format!(
                        "row {j}, signal {} has {} components, expected latent_dim = {m}",
                        SIGNALS[d],
                        col.len()
                    ),
                ));
            }
            if col.iter().any(|v| !v.is_finite()) {
                return Err(e(
                    "basis",
                    format!("row {j}, signal {} is not finite", SIGNALS[d]),
                ));
            }
        }
    }
    Ok(())
}

/// The noise variance, eigenvalues, scaling, training latents and drift bounds.
fn check_scalars(file: &str, data: &ModelData) -> Result<(), LfdError> {
    let e = |k: &str, m: String| model_err(file, k, m);
    let m = data.latent_dim;
    if !(data.sigma2.is_finite() && data.sigma2 >= 0.0) {
        return Err(e(
            "sigma2",
            format!("must be finite and >= 0, got {}", data.sigma2),
        ));
    }
    if data.eigenvalues.iter().any(|v| !v.is_finite()) {
        return Err(e("eigenvalues", "contains a non-finite value".into()));
    }
    if data.variance_explained.iter().any(|v| !v.is_finite()) {
        return Err(e(
            "variance_explained",
            "contains a non-finite value".into(),
        ));
    }
    if data.scaling.factors.len() != D
        || data
            .scaling
            .factors
            .iter()
            .any(|v| !(v.is_finite() && *v > 0.0))
    {
        return Err(e(
            "scaling",
            format!("`factors` must be {D} finite positive values"),
        ));
    }
    if data
        .training_latent
        .iter()
        .any(|r| r.len() != m || r.iter().any(|v| !v.is_finite()))
    {
        return Err(e(
            "training_latent",
            format!("every row must have {m} finite values"),
        ));
    }
    if let Some(drift) = &data.position_drift {
        if drift.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(e(
                "position_drift",
                format!("must be three finite values >= 0, got {drift:?}"),
            ));
        }
    }
    Ok(())
}

/// The mean's and the basis's splines over each segment's knots.
fn fit_splines(file: &str, data: &ModelData) -> Result<Vec<SegmentSplines>, LfdError> {
    let e = |k: &str, m: String| model_err(file, k, m);
    let (a, t) = (data.segments, data.samples_per_segment);
    let m = data.latent_dim;
    let mut splines = Vec::with_capacity(a);
    for s in 0..a {
        let rows = s * t..(s + 1) * t;
        let knots = SplineKnots::new(&data.xi[rows.clone()])
            .ok_or_else(|| e("xi", format!("segment {s} is not a valid knot vector")))?;
        let mean = (0..D)
            .map(|d| {
                let y: Vec<f64> = rows.clone().map(|j| data.mean[j][d]).collect();
                knots.fit(&y)
            })
            .collect();
        let basis = (0..D)
            .map(|d| {
                (0..m)
                    .map(|c| {
                        let y: Vec<f64> = rows.clone().map(|j| data.basis[j][d][c]).collect();
                        knots.fit(&y)
                    })
                    .collect()
            })
            .collect();
        splines.push(SegmentSplines {
            lo: data.xi[s * t],
            hi: data.xi[(s + 1) * t - 1],
            mean,
            basis,
        });
    }
    Ok(splines)
}

/// The largest norm of each signal group's basis rows.
fn group_scales(data: &ModelData) -> [f64; 5] {
    let mut group_scale = [0.0; 5];
    for (scale, &(_, lo, hi)) in group_scale.iter_mut().zip(GROUPS.iter()) {
        for row in &data.basis {
            let f2: f64 = row[lo..hi].iter().flatten().map(|w| w * w).sum();
            *scale = f64::max(*scale, f2.sqrt());
        }
    }
    group_scale
}

/// The range of each signal over the training latents and the mean.
fn signal_ranges(data: &ModelData) -> [[f64; 2]; D] {
    let m = data.latent_dim;
    let mut signal_range = [[f64::INFINITY, f64::NEG_INFINITY]; D];
    let zero = vec![0.0; m];
    let latents = data.training_latent.iter().chain(std::iter::once(&zero));
    for chi in latents {
        for (b, w) in data.mean.iter().zip(&data.basis) {
            for d in 0..D {
                let v = b[d] + w[d].iter().zip(chi).map(|(w, c)| w * c).sum::<f64>();
                signal_range[d][0] = signal_range[d][0].min(v);
                signal_range[d][1] = signal_range[d][1].max(v);
            }
        }
    }
    signal_range
}

impl LearnedModel {
    /// Build from data, validating it (`file` names the source in errors).
    pub(crate) fn from_data(file: &str, data: ModelData) -> Result<Self, LfdError> {
        check_header(file, &data)?;
        check_xi(file, &data)?;
        check_mean_and_basis(file, &data)?;
        check_scalars(file, &data)?;
        let splines = fit_splines(file, &data)?;
        let group_scale = group_scales(&data);
        let signal_range = signal_ranges(&data);
        Ok(LearnedModel {
            data,
            splines,
            group_scale,
            signal_range,
        })
    }

    /// Parse and validate JSON text.
    pub fn from_json_str(file: &str, text: &str) -> Result<Self, LfdError> {
        let data: ModelData = serde_json::from_str(text).map_err(|source| LfdError::Json {
            file: file.to_string(),
            source,
        })?;
        Self::from_data(file, data)
    }

    /// Load a model file.
    pub fn load(path: &Path) -> Result<Self, LfdError> {
        let file = path.display().to_string();
        let text =
            crate::support::input_file::read_text(crate::support::input_file::FileKind::Json, path)
                .map_err(|source| LfdError::Io {
                    file: file.clone(),
                    source,
                })?;
        Self::from_json_str(&file, &text)
    }

    /// Serialize to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(&self.data).expect("model data always serializes")
    }

    /// Write the model file.
    pub fn save(&self, path: &Path) -> Result<(), LfdError> {
        std::fs::write(path, self.to_json()).map_err(|source| LfdError::Io {
            file: path.display().to_string(),
            source,
        })
    }

    /// The serialized data.
    pub fn data(&self) -> &ModelData {
        &self.data
    }

    /// Latent dimension M.
    pub fn latent_dim(&self) -> usize {
        self.data.latent_dim
    }

    /// The ξ range `[lo, hi]` covered by the model.
    pub fn xi_range(&self) -> (f64, f64) {
        (self.data.xi[0], *self.data.xi.last().unwrap_or(&0.0))
    }

    /// Segment index and clamped ξ; `inside` is false when ξ was clamped.
    fn locate(&self, xi: f64) -> (usize, f64, bool) {
        let (lo, hi) = self.xi_range();
        let inside = xi >= lo && xi <= hi;
        let x = xi.clamp(lo, hi);
        let s = self
            .splines
            .iter()
            .position(|sp| x <= sp.hi)
            .unwrap_or(self.splines.len() - 1);
        (s, x.max(self.splines[s].lo), inside)
    }

    /// Signal `d` of eq. (9), `f_d(ξ, χ) = b_d(ξ) + Σ_m W_dm(ξ) χ_m`, with its gradient:
    /// `grad[0] = ∂f_d/∂ξ`, `grad[1 + m] = W_dm(ξ)`. `grad` must have length 1 + M.
    /// Outside the ξ range, ξ is clamped and `grad[0] = 0`.
    pub fn signal_with_gradient(&self, d: usize, xi: f64, chi: &[f64], grad: &mut [f64]) -> f64 {
        let (s, x, inside) = self.locate(xi);
        let sp = &self.splines[s];
        let (mut v, mut dv) = sp.mean[d].eval_d(x);
        for (m, c) in chi.iter().enumerate() {
            let (w, dw) = sp.basis[d][m].eval_d(x);
            v += w * c;
            dv += dw * c;
            grad[1 + m] = w;
        }
        grad[0] = if inside { dv } else { 0.0 };
        v
    }

    /// Every signal of eq. (9) and its gradient at once, locating ξ once:
    /// `values[d] = f_d(ξ, χ)`; row d of `jacobian` (row-major, D rows of 1 + M) is
    /// `(∂f_d/∂ξ, W_d1(ξ), …, W_dM(ξ))`. Equal, number for number, to
    /// [`signal_with_gradient`](Self::signal_with_gradient) for each d.
    /// `chi` must have M entries, `values` D and `jacobian` D·(1 + M).
    pub fn signals_with_gradients(
        &self,
        xi: f64,
        chi: &[f64],
        values: &mut [f64],
        jacobian: &mut [f64],
    ) {
        let (s, x, inside) = self.locate(xi);
        let sp = &self.splines[s];
        let width = 1 + chi.len();
        // Every spline of a segment is fitted on the segment's knots.
        let at = sp.mean[0].point(x);
        for (d, (value, row)) in values
            .iter_mut()
            .zip(jacobian.chunks_exact_mut(width))
            .enumerate()
            .take(D)
        {
            let (mut v, mut dv, _) = sp.mean[d].eval_all_at(&at);
            for (m, c) in chi.iter().enumerate() {
                let (w, dw, _) = sp.basis[d][m].eval_all_at(&at);
                v += w * c;
                dv += dw * c;
                row[1 + m] = w;
            }
            row[0] = if inside { dv } else { 0.0 };
            *value = v;
        }
    }

    /// Signal `d` of eq. (9) at (ξ, χ).
    pub fn signal(&self, d: usize, xi: f64, chi: &[f64]) -> f64 {
        let (s, x, _) = self.locate(xi);
        let sp = &self.splines[s];
        sp.mean[d].eval(x)
            + chi
                .iter()
                .enumerate()
                .map(|(m, c)| sp.basis[d][m].eval(x) * c)
                .sum::<f64>()
    }

    /// All D raw signals of eq. (9) (the quaternion not yet normalized).
    pub fn raw(&self, xi: f64, chi: &[f64]) -> [f64; D] {
        let mut out = [0.0; D];
        for (d, o) in out.iter_mut().enumerate() {
            *o = self.signal(d, xi, chi);
        }
        out
    }

    /// W(ξ) (D × M) and b(ξ) (D).
    pub fn basis_at(&self, xi: f64) -> (DMatrix<f64>, DVector<f64>) {
        let (s, x, _) = self.locate(xi);
        let sp = &self.splines[s];
        let m = self.latent_dim();
        let w = DMatrix::from_fn(D, m, |d, c| sp.basis[d][c].eval(x));
        let b = DVector::from_fn(D, |d, _| sp.mean[d].eval(x));
        (w, b)
    }

    /// Generated signals mapped to their representations (section III, end).
    pub fn generate(&self, xi: f64, chi: &[f64]) -> Generated {
        let r = self.raw(xi, chi);
        let q = Quaternion::new(r[6], r[3], r[4], r[5]);
        Generated {
            position: Vector3::new(r[0], r[1], r[2]),
            orientation: UnitQuaternion::from_quaternion(q),
            force: Vector3::new(r[7], r[8], r[9]),
            moment: Vector3::new(r[10], r[11], r[12]),
            xidot: r[13],
        }
    }

    /// Physical observation-noise variance of the position signals implied by the model:
    /// `σ² · s_p²` with `s_p` the position scaling factor (the mean over px, py, pz).
    pub fn position_noise(&self) -> f64 {
        let f = &self.data.scaling.factors;
        let sp2 = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) / 3.0;
        self.data.sigma2 * sp2
    }

    /// Model-wide scale of each signal group (position, orientation, force, moment, ξ̇): the
    /// largest Frobenius norm of the group's rows of W(ξ) over the ξ grid.
    pub fn group_scale(&self) -> [f64; 5] {
        self.group_scale
    }

    /// `[min, max]` of each signal over the ξ grid, for the reconstructed training
    /// demonstrations and the mean.
    pub(crate) fn signal_range(&self) -> &[[f64; 2]; D] {
        &self.signal_range
    }

    /// The position group's own residual variance (m²): the training reconstruction's mean
    /// squared position error, or [`position_noise`](Self::position_noise) for files without it.
    /// As conditioning noise it generalizes better than the all-signal σ² (see
    /// docs/learning-quality.md).
    pub fn position_residual(&self) -> f64 {
        self.data
            .position_residual
            .filter(|v| v.is_finite() && *v >= 0.0)
            .unwrap_or_else(|| self.position_noise())
    }

    /// MAP latent vector given `p_f(ξ) = position` under the prior χ ~ N(0, I) and isotropic
    /// observation noise `noise` (m²): [`condition`](Self::condition) with one target and the
    /// default bound; returns χ only.
    pub fn condition_on_position(&self, xi: f64, position: &Vector3<f64>, noise: f64) -> Vec<f64> {
        self.condition(
            &[PositionTarget {
                xi,
                position: *position,
            }],
            noise,
            None,
        )
        .chi
    }

    /// MAP latent vector given `p_f(ξ_k) = p_k` for every target at once, under the prior
    /// χ ~ N(0, I) and isotropic observation noise `noise` (m²):
    /// `χ = (W_pᵀ W_p + noise · I)⁻¹ W_pᵀ (p − b_p)` with W_p, b_p the position rows of all
    /// targets stacked (3K × M), computed through the SVD of W_p. With `noise = 0` this is the
    /// minimum-norm least-squares solution (the limit). This is the paper's conditioning;
    /// [`condition_with_drift`](Self::condition_with_drift) adds the learned random walk.
    ///
    /// Singular values of W_p below [`CONDITION_CUTOFF`] times the model-wide position scale
    /// ([`group_scale`](Self::group_scale)) are dropped (as are those below 1e-12 of the largest),
    /// so rounding noise in W_p is never inverted. If ‖χ‖ would exceed `latent_bound` (default
    /// [`LATENT_BOUND_PER_SQRT_M`]·√M), χ is the point on the sphere ‖χ‖ = bound that fits the
    /// targets best (a larger, trust-region noise). [`Conditioned::warnings`] says when a
    /// target could not be met.
    pub fn condition(
        &self,
        targets: &[PositionTarget],
        noise: f64,
        latent_bound: Option<f64>,
    ) -> Conditioned {
        let m = self.latent_dim();
        let (bound, noise) = self.bound_and_noise(latent_bound, noise);
        let (wp, r) = self.stacked_position_rows(targets);
        let mut chi = DVector::<f64>::zeros(m);
        let mut dropped = 0;
        let mut bounded = false;
        if m > 0 && !targets.is_empty() {
            let svd = wp.clone().svd(true, true);
            if let (Some(u), Some(vt)) = (svd.u.as_ref(), svd.v_t.as_ref()) {
                let smax = svd.singular_values.iter().cloned().fold(0.0, f64::max);
                let cutoff = self.condition_cutoff(smax);
                // (s_j, u_jᵀ r, v_j) of the kept directions.
                let kept: Vec<(f64, f64, usize)> = svd
                    .singular_values
                    .iter()
                    .enumerate()
                    .filter_map(|(j, &s)| {
                        if s <= cutoff {
                            dropped += 1;
                            None
                        } else {
                            Some((s, u.column(j).dot(&r), j))
                        }
                    })
                    .collect();
                let solve = |extra: f64| {
                    let mut c = DVector::<f64>::zeros(m);
                    for &(s, ur, j) in &kept {
                        c += vt.row(j).transpose() * (s / (s * s + noise + extra) * ur);
                    }
                    c
                };
                (chi, bounded) = solve_within_bound(solve, &kept, smax, bound);
            }
        }
        self.conditioned(targets, &chi, bound, bounded, dropped, noise, None)
    }

    /// Per axis, the model's learned random-walk rate β of the position variation the M
    /// components leave (m² per unit of ξ); zeros for files without it.
    pub fn position_drift(&self) -> [f64; 3] {
        self.data.position_drift.unwrap_or([0.0; 3])
    }

    /// Conditioning with the position variation that the M components leave modelled as a
    /// random walk from the common start, per axis a with rate `drift[a]` (m² per unit of ξ;
    /// [`position_drift`](Self::position_drift) is the learned one):
    ///
    /// `p(ξ) = b_p(ξ) + W_p(ξ) χ + e(ξ) + ε`, `χ ~ N(0, I)`, `e_a` a random walk with
    /// `cov(e_a(ξ), e_a(ξ')) = β_a min(ξ, ξ')` (zero at ξ = 0, where every relative position is
    /// zero), `ε ~ N(0, noise · I)` at the targets.
    ///
    /// The result is the posterior mean of the whole path given the targets: with N the
    /// targets' noise covariance (`noise · I + β K`, K = min(ξ_i, ξ_j) per axis),
    /// `χ = (W_pᵀ N⁻¹ W_p + I)⁻¹ W_pᵀ N⁻¹ r` and the path `b_p + W_p χ + Δp`, where
    /// `Δp(ξ) = β k(ξ)ᵀ α`, `α = N⁻¹ (r − W_p χ)` ([`Conditioned::position_correction`],
    /// [`generate_conditioned`](Self::generate_conditioned)). So a target the components cannot
    /// meet is met by a smooth correction that grows from the start, instead of by a latent
    /// vector stretched to fit it. With zero drift this is exactly [`condition`](Self::condition).
    ///
    /// χ is solved in N's whitened coordinates, restricted to the directions of W_p that
    /// [`condition`](Self::condition) keeps (the same cut-off against rounding noise), and
    /// bounded in the same way. N has `(CONDITION_CUTOFF · position scale)²` added to its
    /// diagonal, so a target at ξ = 0 with `noise = 0` stays solvable.
    pub fn condition_with_drift(
        &self,
        targets: &[PositionTarget],
        noise: f64,
        drift: &[f64; 3],
        latent_bound: Option<f64>,
    ) -> Conditioned {
        let drift = drift.map(|b| if b.is_finite() { b.max(0.0) } else { 0.0 });
        if drift.iter().all(|b| *b == 0.0) || targets.is_empty() {
            return self.condition(targets, noise, latent_bound);
        }
        let m = self.latent_dim();
        let (bound, noise) = self.bound_and_noise(latent_bound, noise);
        let k = targets.len();
        let (lo, hi) = self.xi_range();
        let xs: Vec<f64> = targets.iter().map(|t| t.xi.clamp(lo, hi)).collect();
        let floor = (CONDITION_CUTOFF * self.group_scale[0])
            .powi(2)
            .max(f64::MIN_POSITIVE);
        let nmat = DMatrix::from_fn(3 * k, 3 * k, |row, col| {
            let (i, a, j, b) = (row / 3, row % 3, col / 3, col % 3);
            let mut v = 0.0;
            if a == b {
                v += drift[a] * xs[i].min(xs[j]).max(0.0);
            }
            if row == col {
                v += noise + floor;
            }
            v
        });
        // N is a sum of a positive-definite diagonal and a covariance, so this succeeds for
        // finite input; the paper's conditioning is the fallback all the same.
        let Some(chol) = nalgebra::Cholesky::new(nmat) else {
            return self.condition(targets, noise, latent_bound);
        };
        let (wp, r) = self.stacked_position_rows(targets);
        let mut chi = DVector::<f64>::zeros(m);
        let mut dropped = 0;
        let mut bounded = false;
        if m > 0 {
            let svd = wp.clone().svd(true, true);
            if let Some(vt) = svd.v_t.as_ref() {
                let smax = svd.singular_values.iter().cloned().fold(0.0, f64::max);
                let cutoff = self.condition_cutoff(smax);
                let keep: Vec<usize> = (0..svd.singular_values.len())
                    .filter(|&j| svd.singular_values[j] > cutoff)
                    .collect();
                dropped = svd.singular_values.len() - keep.len();
                if !keep.is_empty() {
                    // χ = V_k z over the kept directions; whitened rows L⁻¹ W_p V_k, L⁻¹ r.
                    let vk = DMatrix::from_fn(m, keep.len(), |row, c| vt[(keep[c], row)]);
                    let wh = chol.l().solve_lower_triangular(&(&wp * &vk));
                    let rh = chol.l().solve_lower_triangular(&r);
                    if let (Some(wh), Some(rh)) = (wh, rh) {
                        let svd_h = wh.svd(true, true);
                        if let (Some(u), Some(vth)) = (svd_h.u.as_ref(), svd_h.v_t.as_ref()) {
                            let kept: Vec<(f64, f64, usize)> = svd_h
                                .singular_values
                                .iter()
                                .enumerate()
                                .map(|(j, &s)| (s, u.column(j).dot(&rh), j))
                                .collect();
                            let solve = |extra: f64| {
                                let mut z = DVector::<f64>::zeros(keep.len());
                                for &(s, ur, j) in &kept {
                                    z += vth.row(j).transpose() * (s / (s * s + 1.0 + extra) * ur);
                                }
                                &vk * z
                            };
                            let smax_h = svd_h.singular_values.iter().cloned().fold(0.0, f64::max);
                            (chi, bounded) = solve_within_bound(solve, &kept, smax_h, bound);
                        }
                    }
                }
            }
        }
        let alpha = chol.solve(&(&r - &wp * &chi));
        let correction = DriftCorrection {
            rate: drift,
            xi: xs,
            alpha: (0..k)
                .map(|i| Vector3::new(alpha[3 * i], alpha[3 * i + 1], alpha[3 * i + 2]))
                .collect(),
        };
        self.conditioned(
            targets,
            &chi,
            bound,
            bounded,
            dropped,
            noise,
            Some(correction),
        )
    }

    /// The [`Conditioned`] of a solve, with each target's miss by the generated position.
    #[allow(clippy::too_many_arguments)]
    fn conditioned(
        &self,
        targets: &[PositionTarget],
        chi: &DVector<f64>,
        latent_bound: f64,
        bounded: bool,
        dropped_directions: usize,
        noise: f64,
        drift: Option<DriftCorrection>,
    ) -> Conditioned {
        let mut c = Conditioned {
            chi: chi.iter().cloned().collect(),
            misses: Vec::new(),
            latent_norm: chi.iter().map(|c| c * c).sum::<f64>().sqrt(),
            latent_bound,
            bounded,
            dropped_directions,
            noise,
            drift,
        };
        c.misses = targets
            .iter()
            .map(|t| (self.generate_conditioned(t.xi, &c).position - t.position).norm())
            .collect();
        c
    }

    /// The signals of a conditioned model at ξ: [`generate`](Self::generate) at its χ, with the
    /// random-walk correction added to the position when there is one.
    pub fn generate_conditioned(&self, xi: f64, c: &Conditioned) -> Generated {
        let mut g = self.generate(xi, &c.chi);
        if let Some(d) = &c.drift {
            let (lo, hi) = self.xi_range();
            g.position += d.at(xi.clamp(lo, hi));
        }
        g
    }

    /// The position rows of W and the residuals `p_k − b_p(ξ_k)` of all targets, stacked
    /// (3K × M and 3K).
    fn stacked_position_rows(&self, targets: &[PositionTarget]) -> (DMatrix<f64>, DVector<f64>) {
        let m = self.latent_dim();
        let k = targets.len();
        let mut wp = DMatrix::<f64>::zeros(3 * k, m);
        let mut r = DVector::<f64>::zeros(3 * k);
        for (i, t) in targets.iter().enumerate() {
            let (w, b) = self.basis_at(t.xi);
            wp.view_mut((3 * i, 0), (3, m)).copy_from(&w.rows(0, 3));
            for a in 0..3 {
                r[3 * i + a] = t.position[a] - b[a];
            }
        }
        (wp, r)
    }

    /// The latent bound (default [`LATENT_BOUND_PER_SQRT_M`]·√M) and the noise variance, a
    /// non-finite one taken as 0.
    fn bound_and_noise(&self, latent_bound: Option<f64>, noise: f64) -> (f64, f64) {
        let m = self.latent_dim().max(1) as f64;
        let bound = latent_bound.unwrap_or(LATENT_BOUND_PER_SQRT_M * m.sqrt());
        let noise = if noise.is_finite() {
            noise.max(0.0)
        } else {
            0.0
        };
        (bound, noise)
    }

    /// Singular values of the stacked position basis at or below this are rounding noise.
    fn condition_cutoff(&self, smax: f64) -> f64 {
        (1e-12 * smax)
            .max(CONDITION_CUTOFF * self.group_scale[0])
            .max(f64::MIN_POSITIVE)
    }
}

/// `solve(0)`, the MAP latent vector, and whether it had to be shrunk: if ‖χ‖ exceeds `bound`,
/// the `solve(λ)` with ‖χ(λ)‖ = `bound`. ‖χ(λ)‖ decreases monotonically in the extra noise λ,
/// so bisect (in log space) between far below the smallest and far above the largest squared
/// singular value of `kept` (`(s, uᵀr, j)` triples).
fn solve_within_bound(
    solve: impl Fn(f64) -> DVector<f64>,
    kept: &[(f64, f64, usize)],
    smax: f64,
    bound: f64,
) -> (DVector<f64>, bool) {
    let chi = solve(0.0);
    // Written so that a NaN norm is returned as it is, as before the bound existed.
    let over = chi.norm() > bound;
    if !over {
        return (chi, false);
    }
    let smin2 = kept.iter().map(|k| k.0 * k.0).fold(f64::INFINITY, f64::min);
    let (mut lo, mut hi) = ((smin2 * 1e-12).max(f64::MIN_POSITIVE).ln(), 0.0f64);
    let smax2 = smax * smax;
    hi = hi.max((smax2 * 1e12).ln());
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if solve(mid.exp()).norm() > bound {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (solve(hi.exp()), true)
}
