//! Learning from demonstration with traPPCA (seed 002, section III).
//!
//! # Demonstration CSV
//!
//! One file per demonstration, a header line naming the 14 columns
//! `t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz` in any order, then one row per sample. `t` in
//! seconds, strictly increasing; `p` the task-frame origin in the world frame (m); `q` the
//! task-frame orientation in the world frame as a quaternion `[x, y, z, w]`; `f`, `m` the wrench
//! in the task frame (N, Nm). Unknown or repeated columns are errors (a misspelt header is more
//! likely than deliberate extra data). Blank lines are skipped. Every field must be a finite
//! number; a quaternion with `|‖q‖ − 1| > 0.01` is an error, within that it is normalized.
//! At least 10 rows. Errors name the file and `row N (line L)`: N is the 1-based data row (the
//! first row after the header is row 1), L the 1-based line in the file. A directory argument
//! stands for its `*.csv` files sorted by name.
//!
//! # Pipeline and conventions
//!
//! 1. **Relative pose**: `p_rel = R0ᵀ (p − p0)`, `R_rel = R0ᵀ R` (quaternion `q0⁻¹ ⊗ q`): the
//!    task frame expressed in the demonstration's *initial task frame*. A task using the model
//!    must compare `p_f`, `R_f` with the robot's task frame expressed the same way:
//!    `R0ᵀ (p(q) − p0)` and `R0ᵀ R(q)` with `{R0, p0}` the task frame's pose at the start of
//!    execution (eTaSL: `initial_value`), and a contact target `p*` given in the world must be
//!    converted to `R0ᵀ (p* − p0)` before constraint 1. Wrenches stay in the task frame.
//! 2. **Segmentation**: contact starts at the first sample where `‖f‖ > 0.9 N` *or*
//!    `‖m‖ > 0.01 Nm` (both configurable) holds on `debounce` (default 5) consecutive samples,
//!    and for at least `debounce_time` (default 20 ms),
//!    so a single noisy sample cannot split a segment; the return to free space is detected the
//!    same way (the condition false on as many consecutive samples). Segments alternate free
//!    space and contact: A = 2 is approach → contact, A = 3 approach → contact → retract, and so
//!    on; ξ runs over [0, A]. Consecutive segments share their boundary sample (the first
//!    sample of the new phase), which makes the position continuous at integer ξ. Every
//!    demonstration must have exactly A segments ([`LfdError::SegmentCount`] names each file's
//!    count). With `segments = 1` the whole demonstration is one segment, ξ ∈ [0, 1].
//! 3. **Degree of advancement** (eqs. 1–2, w = 0.5): path length and rotation angle are summed
//!    over Euler increments of a *smoothed copy* of the pose (local linear regression over a
//!    window of `smooth_window` = 0.2 s, shifted rather than shrunk at the segment ends,
//!    computed per segment, exact for paths linear in time);
//!    without it tracker noise (sub-millimetre per sample, summed over hundreds of samples)
//!    dominates the path length. The signals themselves are not filtered. A segment whose
//!    smoothed position stays within 1 mm of its start has "no translation", one whose
//!    orientation stays within 0.01 rad "no rotation": the other term is used with weight 1;
//!    with neither, normalized time. ξ̇ is the forward Euler difference dξ/dt inside the segment
//!    (backward at its last sample).
//! 4. **Resampling**: per segment, samples whose ξ does not exceed the previously kept sample's
//!    by more than 1e-9 are dropped (plateaus where the tool stands still; the first sample of a
//!    plateau is kept). Every signal is then interpolated as a function of ξ with a not-a-knot
//!    cubic spline and sampled at T = 50 equally spaced ξ per segment, the boundary ξ = 1 in
//!    both. F̄ (N × T·A·D) is assembled as eq. (3): column `T·A·d + j`.
//! 5. **Quaternion signs**: the first relative quaternion is +identity (w > 0); each sample is
//!    negated when its dot product with the previous one is negative. All demonstrations thus
//!    start in the same hemisphere and stay continuous.
//! 6. **PPCA** (Tipping & Bishop 1999, not the paper's typos): the mean is over the N
//!    demonstrations (eq. 5 prints "1/d"); S is the ML sample covariance (1/N);
//!    `σ² = Σ_{j>M} λ_j / (d − M)` with d = T·A·D (eq. 7 sums to N and divides by D·T·A − M:
//!    the same thing since λ_j = 0 beyond rank N−1); `W = U_M (Λ_M − σ²I)^{1/2}`, R = I; U_M, λ
//!    from the thin SVD of the centred N × d matrix. M is given, or the smallest reaching a
//!    variance fraction (default 0.95), at most N − 1, or (`LatentChoice::HeldOut`, `--latent
//!    auto`) the M maximizing the leave-one-out likelihood ([`ppca::held_out_log_likelihood`]).
//!    The report warns about a signal group whose spread across the demonstrations is below
//!    3 × its per-sample noise ([`learn::sample_noise`]). Before PPCA each signal group (position,
//!    quaternion, force, moment, ξ̇) is divided by the RMS of its deviations from the mean
//!    (`scaling = std`, the default; `none` keeps SI units), so newtons do not outweigh metres;
//!    the scaling is undone in the stored `mean` and `basis`, while `eigenvalues` and `sigma2`
//!    stay in the scaled space. Training latent coordinates are posterior means
//!    `(WᵀW + σ²I)⁻¹ Wᵀ (f − b)`.
//! 7. **Continuous model** (eq. 9): W(ξ), b(ξ) are not-a-knot cubic splines over each segment's
//!    T samples; ξ = 1 is a break point (continuous value, derivative may jump; ξ ≤ 1 evaluates
//!    the approach). Outside the grid ξ is clamped (derivative 0). `p_f` = position rows,
//!    `R_f` = normalized quaternion rows (LERP + normalize), `u_f` = wrench rows, `ξ̇_f` = last.
//!
//! # Conditioning
//!
//! [`LearnedModel::condition`]: the MAP χ given `p_f(ξ_k) = p_k` for one or more targets at once
//! under χ ~ N(0, I) and isotropic observation noise s² (default: the model's σ² times the
//! position scale²): `χ = (W_pᵀ W_p + s² I)⁻¹ W_pᵀ (p − b_p)` with the targets' rows stacked,
//! through the SVD of W_p. Singular values below [`model::CONDITION_CUTOFF`] times the
//! model-wide position scale are dropped (rounding noise, e.g. at ξ = 0 where every
//! demonstration starts at its own origin), ‖χ‖ is bounded (default 50·√M), and
//! [`model::Conditioned::warnings`] says when a target cannot be met.
//! [`LearnedModel::condition_on_position`] is the one-target form. This is the paper's
//! conditioning.
//!
//! [`LearnedModel::condition_with_drift`] (what `tasl generate --at` does by default) adds a
//! model of the position variation the M components leave: a random walk from the common start
//! with a rate β per axis that learning estimates out of sample ([`learn::position_drift`]:
//! each demonstration projected onto the model of the others). The result is the posterior
//! mean of the whole path, `b_p + W_p χ + Δp(ξ)`, where the correction Δp grows from zero at
//! the start like a Brownian bridge through what χ leaves of the targets. A target is then met
//! by a smooth correction along the path rather than by a latent vector stretched to fit it;
//! on held-out demonstrations that cuts the path error by 15 % (LASA) to 28 % (synthetic
//! strokes), see docs/learning-quality.md. With β = 0 it is exactly the paper's conditioning.
//! In a task, the model node counts evaluations far outside the demonstrated range and the
//! run's `summary.json` lists them under `warnings`.

pub mod demo;
pub mod error;
pub mod generator;
pub mod learn;
pub mod model;
pub mod ppca;
pub mod preprocess;
pub mod retarget;
pub mod spline;
pub mod synth;

/// Number of signals D (position 3, quaternion 4, force 3, moment 3, ξ̇ 1).
pub const D: usize = 14;

pub use demo::{load_demonstrations, Demonstration};
pub use error::LfdError;
pub use learn::{learn, LearnOptions, LearnReport};
pub use model::{Generated, LearnedModel, ScalingMode};
pub use ppca::LatentChoice;
pub use preprocess::PreprocessOptions;
