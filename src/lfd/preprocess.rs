//! Steps 1–5 of the pipeline: relative poses, quaternion hemispheres, segmentation, degree of
//! advancement ξ and its speed ξ̇, and resampling on the ξ grid.

use super::demo::Demonstration;
use super::error::LfdError;
use super::spline::{SplineKnots, SplinePoint};
use super::D;
use nalgebra::{UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Minimum number of distinct-ξ samples in a segment (a not-a-knot cubic needs 4).
pub(crate) const MIN_SEGMENT_SAMPLES: usize = 4;

/// Largest number of segments A accepted.
pub(crate) const MAX_SEGMENTS: usize = 16;

/// Samples whose ξ exceeds the previously kept one by no more than this are dropped before
/// resampling (plateaus where the tool does not move).
pub(crate) const XI_PLATEAU_TOLERANCE: f64 = 1e-9;

/// Options for preprocessing (see the module docs of [`crate::lfd`] for their meaning).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PreprocessOptions {
    /// Number of segments A: 1 (whole demonstration), 2 (approach, contact), 3 (approach,
    /// contact, retract) or more (free and contact phases alternating).
    pub segments: usize,
    /// Contact when ‖f‖ exceeds this (N) ...
    pub force_threshold: f64,
    /// ... or ‖m‖ exceeds this (Nm).
    pub moment_threshold: f64,
    /// ... on this many consecutive samples (the first of them starts the contact segment) ...
    pub debounce: usize,
    /// ... and for at least this long (s), so that the debounce does not shrink with the
    /// sampling rate: 5 samples are 42 ms at 120 Hz but 5 ms at 1 kHz, where runs of noisy
    /// samples above the threshold are far more likely.
    #[serde(default = "default_debounce_time")]
    pub debounce_time: f64,
    /// Weight w of translation against rotation in eq. (1).
    pub xi_weight: f64,
    /// Width in seconds of the local-linear smoothing window applied to the pose before
    /// computing ξ (only for ξ; the signals themselves are not filtered). 0 disables it.
    pub smooth_window: f64,
    /// A segment whose (smoothed) position never gets further than this from its start (m)
    /// counts as "no translation" in eq. (1).
    pub min_translation: f64,
    /// A segment whose (smoothed) orientation never gets further than this angle from its start
    /// (rad) counts as "no rotation" in eq. (1).
    pub min_rotation: f64,
    /// Samples per segment T on the ξ grid.
    pub samples: usize,
    /// Length (s) of an initial window whose mean wrench is subtracted from the whole
    /// demonstration before segmentation, for recordings whose F/T sensor was not balanced
    /// (seed 002 balances it before every demonstration). 0 disables it. The window must lie in
    /// free space.
    #[serde(default)]
    pub tare_window: f64,
}

fn default_debounce_time() -> f64 {
    0.02
}

impl Default for PreprocessOptions {
    fn default() -> Self {
        PreprocessOptions {
            segments: 2,
            force_threshold: 0.9,
            moment_threshold: 0.01,
            debounce: 5,
            debounce_time: default_debounce_time(),
            xi_weight: 0.5,
            smooth_window: 0.2,
            min_translation: 1e-3,
            min_rotation: 0.01,
            samples: 50,
            tare_window: 0.0,
        }
    }
}

impl PreprocessOptions {
    /// Check the option values.
    pub fn validate(&self) -> Result<(), LfdError> {
        let bad = |m: String| Err(LfdError::InvalidOption(m));
        if !(1..=MAX_SEGMENTS).contains(&self.segments) {
            return bad(format!(
                "--segments must be between 1 and {MAX_SEGMENTS}, got {}",
                self.segments
            ));
        }
        if !(self.force_threshold.is_finite() && self.force_threshold >= 0.0) {
            return bad(format!(
                "--force-threshold must be finite and >= 0, got {}",
                self.force_threshold
            ));
        }
        if !(self.moment_threshold.is_finite() && self.moment_threshold >= 0.0) {
            return bad(format!(
                "--moment-threshold must be finite and >= 0, got {}",
                self.moment_threshold
            ));
        }
        if self.debounce == 0 {
            return bad("--debounce must be at least 1".into());
        }
        if !(self.debounce_time.is_finite() && self.debounce_time >= 0.0) {
            return bad(format!(
                "--debounce-time must be finite and >= 0, got {}",
                self.debounce_time
            ));
        }
        if !(0.0..=1.0).contains(&self.xi_weight) {
            return bad(format!(
                "--xi-weight must be in [0, 1], got {}",
                self.xi_weight
            ));
        }
        if !(self.smooth_window.is_finite() && self.smooth_window >= 0.0) {
            return bad(format!(
                "--smooth must be finite and >= 0, got {}",
                self.smooth_window
            ));
        }
        if !(self.tare_window.is_finite() && self.tare_window >= 0.0) {
            return bad(format!(
                "--tare must be finite and >= 0, got {}",
                self.tare_window
            ));
        }
        let nonneg = |v: f64| v.is_finite() && v >= 0.0;
        if !nonneg(self.min_translation) || !nonneg(self.min_rotation) {
            return bad("minimum translation/rotation must be finite and >= 0".into());
        }
        if self.samples < MIN_SEGMENT_SAMPLES {
            return bad(format!(
                "--samples must be at least {MIN_SEGMENT_SAMPLES}, got {}",
                self.samples
            ));
        }
        Ok(())
    }
}

/// Which terms of eq. (1) a segment used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum XiMode {
    /// w · translation + (1 − w) · rotation.
    TranslationAndRotation,
    /// No rotation in the segment: translation with weight 1.
    Translation,
    /// No translation in the segment: rotation with weight 1.
    Rotation,
    /// Neither: normalized time.
    Time,
}

/// One segment of one demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentInfo {
    /// "approach", "contact" or "whole".
    pub name: String,
    /// First sample (0-based index).
    pub start_index: usize,
    /// Last sample (0-based index, inclusive). Consecutive segments share the boundary sample.
    pub end_index: usize,
    /// First data row (1-based, as in error messages).
    pub start_row: usize,
    /// Last data row (1-based).
    pub end_row: usize,
    /// Time of the first sample (s).
    pub start_time: f64,
    /// Time of the last sample (s).
    pub end_time: f64,
    /// Samples kept after dropping ξ plateaus.
    pub distinct_samples: usize,
    /// Terms of eq. (1) used.
    pub xi_mode: XiMode,
}

/// A demonstration after steps 1–5.
#[derive(Clone, Debug)]
pub struct Processed {
    /// Source name.
    pub source: String,
    /// The wrench subtracted by the tare option, `[fx, fy, fz, mx, my, mz]`.
    pub wrench_offset: Option<[f64; 6]>,
    /// The segments.
    pub segments: Vec<SegmentInfo>,
    /// ξ at every sample (boundary samples carry the value at the end of the earlier segment).
    pub xi: Vec<f64>,
    /// The D signals at every sample (relative pose, aligned quaternion, wrench, ξ̇); the boundary
    /// sample carries the earlier segment's ξ̇.
    pub signals: Vec<[f64; D]>,
    /// Resampled signals: `samples × segments` rows of D values on the ξ grid.
    pub resampled: Vec<[f64; D]>,
}

/// The ξ grid: T samples per segment, segment a (0-based) covering `[a, a+1]`; the boundary
/// value appears in both segments.
pub fn xi_grid(samples: usize, segments: usize) -> Vec<f64> {
    let mut g = Vec::with_capacity(samples * segments);
    for a in 0..segments {
        for j in 0..samples {
            let x = if j + 1 == samples {
                (a + 1) as f64
            } else {
                a as f64 + j as f64 / (samples - 1) as f64
            };
            g.push(x);
        }
    }
    g
}

/// Quaternion as `[x, y, z, w]`.
fn coords(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let c = q.quaternion().coords;
    [c[0], c[1], c[2], c[3]]
}

fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Angle between two unit quaternions given as coordinates (sign-invariant).
fn quat_angle(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    // 2 acos(|<a,b>|) is ill-conditioned near 0; use atan2 of the relative vector part.
    let qa = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(a[3], a[0], a[1], a[2]));
    let qb = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(b[3], b[0], b[1], b[2]));
    let r = qa.inverse() * qb;
    let v = r.quaternion().imag().norm();
    2.0 * v.atan2(r.quaternion().w.abs())
}

/// Relative pose (step 1) and hemisphere alignment (step 5).
///
/// `p_rel = R0ᵀ (p − p0)`, `q_rel = q0⁻¹ ⊗ q` (so `R_rel = R0ᵀ R`): the pose of the task frame
/// expressed in the demonstration's initial task frame. Quaternion signs: the first relative
/// quaternion is the identity with w = +1; each later sample is negated if its dot product with
/// the previous (already aligned) one is negative. Since every demonstration starts at +identity,
/// this also aligns every demonstration to the first demonstration's first sample.
pub fn relative_pose(demo: &Demonstration) -> (Vec<Vector3<f64>>, Vec<[f64; 4]>) {
    let p0 = demo.position[0];
    let q0inv = demo.orientation[0].inverse();
    let pos: Vec<Vector3<f64>> = demo.position.iter().map(|p| q0inv * (p - p0)).collect();
    let mut quats: Vec<[f64; 4]> = Vec::with_capacity(demo.len());
    for q in &demo.orientation {
        let mut c = coords(&(q0inv * q));
        let flip = match quats.last() {
            None => c[3] < 0.0,
            Some(prev) => dot4(prev, &c) < 0.0,
        };
        if flip {
            c.iter_mut().for_each(|v| *v = -*v);
        }
        quats.push(c);
    }
    (pos, quats)
}

/// The mean force and moment over the samples with `t − t₀ ≤ window` (at least the first).
pub fn wrench_offset(demo: &Demonstration, window: f64) -> (Vector3<f64>, Vector3<f64>) {
    let t0 = demo.t[0];
    let n = demo
        .t
        .iter()
        .take_while(|&&t| t - t0 <= window)
        .count()
        .max(1);
    let f = demo.force[..n].iter().sum::<Vector3<f64>>() / n as f64;
    let m = demo.moment[..n].iter().sum::<Vector3<f64>>() / n as f64;
    (f, m)
}

/// Median sampling period of a demonstration (s).
fn median_period(demo: &Demonstration) -> f64 {
    let mut dts: Vec<f64> = demo.t.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(|a, b| a.total_cmp(b));
    dts[dts.len() / 2]
}

/// Consecutive samples the contact condition must hold on: `debounce`, or more if that is
/// shorter than `debounce_time` at this demonstration's median sampling rate.
pub(crate) fn debounce_samples(demo: &Demonstration, o: &PreprocessOptions) -> usize {
    let by_time = (o.debounce_time / median_period(demo)).ceil();
    // Bounded by the length: a longer run can never be found anyway.
    o.debounce.max(by_time.min(demo.len() as f64) as usize)
}

/// Index of the first contact sample (step 2), or the `NoContact` error.
pub fn detect_contact(demo: &Demonstration, o: &PreprocessOptions) -> Result<usize, LfdError> {
    let first = detect_transitions(demo, o).first().copied();
    first.ok_or_else(|| no_contact(demo, o))
}

/// Every change between free space and contact (step 2): the index of the first sample of each
/// run of `debounce_samples` consecutive samples in the other state, starting in free space.
/// Contact is `‖f‖ > force_threshold` or `‖m‖ > moment_threshold`; the return to free space is
/// detected with the same thresholds and the same debounce.
pub fn detect_transitions(demo: &Demonstration, o: &PreprocessOptions) -> Vec<usize> {
    let needed = debounce_samples(demo, o);
    let mut out = Vec::new();
    let mut in_contact = false;
    let mut run = 0usize;
    for i in 0..demo.len() {
        let contact =
            demo.force[i].norm() > o.force_threshold || demo.moment[i].norm() > o.moment_threshold;
        run = if contact != in_contact { run + 1 } else { 0 };
        if run == needed {
            out.push(i + 1 - needed);
            in_contact = !in_contact;
            run = 0;
        }
    }
    out
}

/// Number of segments the demonstration has with these thresholds and debounce (after the
/// tare, if enabled): one more than its free/contact transitions.
pub fn segment_count(demo: &Demonstration, o: &PreprocessOptions) -> usize {
    if o.tare_window > 0.0 {
        let (f0, m0) = wrench_offset(demo, o.tare_window);
        let mut d = demo.clone();
        d.force.iter_mut().for_each(|f| *f -= f0);
        d.moment.iter_mut().for_each(|m| *m -= m0);
        detect_transitions(&d, o).len() + 1
    } else {
        detect_transitions(demo, o).len() + 1
    }
}

/// Name of segment `a` of `count`: approach, contact, retract; with more segments, free and
/// contact phases are numbered.
pub(crate) fn segment_name(a: usize, count: usize) -> String {
    let contacts = count / 2;
    match a {
        0 => "approach".into(),
        _ if a % 2 == 1 && contacts <= 1 => "contact".into(),
        _ if a % 2 == 1 => format!("contact {}", a / 2 + 1),
        _ if a + 1 == count => "retract".into(),
        _ => format!("free {}", a / 2),
    }
}

fn no_contact(demo: &Demonstration, o: &PreprocessOptions) -> LfdError {
    let n = demo.len();
    let needed = debounce_samples(demo, o);
    let argmax = |v: &[Vector3<f64>]| {
        v.iter()
            .enumerate()
            .map(|(i, x)| (i, x.norm()))
            .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a })
    };
    let (fi, fmax) = argmax(&demo.force);
    let (mi, mmax) = argmax(&demo.moment);
    LfdError::NoContact {
        file: demo.source.clone(),
        rows: n,
        force_threshold: o.force_threshold,
        moment_threshold: o.moment_threshold,
        debounce: needed,
        max_force: fmax,
        max_force_row: fi + 1,
        max_moment: mmax,
        max_moment_row: mi + 1,
    }
}

/// Local linear regression smoother: each sample is replaced by the value at that sample of
/// the least-squares line through a window of `2k + 1` samples, centred where possible and
/// shifted (not shrunk) at the segment ends. A path linear in the sample index is reproduced
/// exactly, and — unlike a truncated moving average — the ends are smoothed as much as the
/// interior, which keeps ξ̇ at the start of a segment from being dominated by tracker noise.
///
/// O(n) per channel: window sums come from compensated prefix sums (so that rounding does not
/// grow with the length of the recording); the windows shifted at the ends share one window
/// each, whose first moment is summed directly.
fn smooth<const K: usize>(x: &[[f64; K]], k: usize) -> Vec<[f64; K]> {
    let n = x.len();
    let width = (2 * k + 1).min(n);
    if width < 3 {
        return x.to_vec();
    }
    // prefix[j] = Σ_{i<j} x_i as (sum, compensation) per channel (Neumaier).
    let mut prefix = vec![[(0.0f64, 0.0f64); K]; n + 1];
    for j in 0..n {
        for c in 0..K {
            let (sum, comp) = prefix[j][c];
            let v = x[j][c];
            let t = sum + v;
            let e = if sum.abs() >= v.abs() {
                (sum - t) + v
            } else {
                (v - t) + sum
            };
            prefix[j + 1][c] = (t, comp + e);
        }
    }
    let window_sum = |a: usize, b: usize, c: usize| {
        let (sb, cb) = prefix[b][c];
        let (sa, ca) = prefix[a][c];
        (sb - sa) + (cb - ca)
    };
    let m = width as f64;
    // Σ_{t<width} t and Σ t², exact in f64.
    let st = (width * (width - 1) / 2) as f64;
    let st2 = ((width - 1) * width * (2 * width - 1) / 6) as f64;
    // First moments Σ (j − a) x_j of the two end windows.
    let moment = |a: usize| {
        let mut out = [0.0; K];
        for (t, xj) in x[a..a + width].iter().enumerate() {
            for c in 0..K {
                out[c] += t as f64 * xj[c];
            }
        }
        out
    };
    let (first, last) = (moment(0), moment(n - width));
    (0..n)
        .map(|i| {
            let a = i.saturating_sub(k).min(n - width);
            let b = a + width;
            let mut out = [0.0; K];
            // Offsets u = j − i = t + off; fit x ≈ c0 + c1 u; the smoothed value is c0.
            let off = a as f64 - i as f64;
            if off == -(k as f64) && b - a == 2 * k + 1 {
                // Centred window: Σu = 0, so c0 is the window mean.
                for (c, o) in out.iter_mut().enumerate() {
                    *o = window_sum(a, b, c) / m;
                }
                return out;
            }
            let s1 = st + m * off;
            let s2 = st2 + 2.0 * off * st + m * off * off;
            let det = m * s2 - s1 * s1;
            let mt = if a == 0 { &first } else { &last };
            for (c, o) in out.iter_mut().enumerate() {
                let sx = window_sum(a, b, c);
                let sux = mt[c] + off * sx;
                let c1 = (m * sux - s1 * sx) / det;
                *o = (sx - c1 * s1) / m;
            }
            out
        })
        .collect()
}

/// The segments' first and last samples and names: the whole demonstration, or its approach
/// and contact phases as the contact detection cuts them.
fn segment_bounds(
    demo: &Demonstration,
    o: &PreprocessOptions,
) -> Result<Vec<(usize, usize, String)>, LfdError> {
    let n = demo.len();
    Ok(if o.segments == 1 {
        vec![(0, n - 1, "whole".to_string())]
    } else {
        let cuts = detect_transitions(demo, o);
        if cuts.is_empty() {
            return Err(no_contact(demo, o));
        }
        if cuts.len() + 1 != o.segments {
            return Err(LfdError::SegmentCount {
                expected: o.segments,
                counts: vec![(demo.source.clone(), cuts.len() + 1)],
            });
        }
        let count = cuts.len() + 1;
        let mut starts = vec![0];
        starts.extend(&cuts);
        let mut ends = cuts.clone();
        ends.push(n - 1);
        starts
            .into_iter()
            .zip(ends)
            .enumerate()
            .map(|(a, (s, e))| (s, e, segment_name(a, count)))
            .collect()
    })
}

/// Each sample's signals: position, orientation, force and moment (ξ̇, last, is filled later).
fn stacked_signals(
    demo: &Demonstration,
    pos: &[Vector3<f64>],
    quats: &[[f64; 4]],
) -> Vec<[f64; D]> {
    (0..demo.len())
        .map(|i| {
            let mut s = [0.0; D];
            s[0..3].copy_from_slice(pos[i].as_slice());
            s[3..7].copy_from_slice(&quats[i]);
            s[7..10].copy_from_slice(demo.force[i].as_slice());
            s[10..13].copy_from_slice(demo.moment[i].as_slice());
            s
        })
        .collect()
}

/// The progress ξ of one segment's samples `s..=e` (0 to 1), measured along the smoothed path
/// (translation, rotation or both) or, where the tool barely moves, in time.
fn segment_progress(
    demo: &Demonstration,
    o: &PreprocessOptions,
    (pos, quats): (&[Vector3<f64>], &[[f64; 4]]),
    (s, e): (usize, usize),
    half: usize,
) -> (XiMode, Vec<f64>) {
    let pts: Vec<[f64; 3]> = (s..=e).map(|i| [pos[i].x, pos[i].y, pos[i].z]).collect();
    let qts: Vec<[f64; 4]> = quats[s..=e].to_vec();
    let ps = smooth(&pts, half);
    let qs: Vec<[f64; 4]> = smooth(&qts, half)
        .into_iter()
        .map(|q| {
            let nq = dot4(&q, &q).sqrt();
            [q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq]
        })
        .collect();
    let m = ps.len();
    let mut cum_l = vec![0.0; m];
    let mut cum_r = vec![0.0; m];
    let mut span_l: f64 = 0.0;
    let mut span_r: f64 = 0.0;
    let p_start = Vector3::from(ps[0]);
    for i in 1..m {
        let dp = Vector3::from(ps[i]) - Vector3::from(ps[i - 1]);
        cum_l[i] = cum_l[i - 1] + dp.norm();
        cum_r[i] = cum_r[i - 1] + quat_angle(&qs[i - 1], &qs[i]);
        span_l = span_l.max((Vector3::from(ps[i]) - p_start).norm());
        span_r = span_r.max(quat_angle(&qs[0], &qs[i]));
    }
    let (total_l, total_r) = (cum_l[m - 1], cum_r[m - 1]);
    let has_l = span_l >= o.min_translation && total_l > 0.0;
    let has_r = span_r >= o.min_rotation && total_r > 0.0;
    let mode = match (has_l, has_r) {
        (true, true) => XiMode::TranslationAndRotation,
        (true, false) => XiMode::Translation,
        (false, true) => XiMode::Rotation,
        (false, false) => XiMode::Time,
    };
    let (t_s, t_e) = (demo.t[s], demo.t[e]);
    let w = o.xi_weight;
    let local: Vec<f64> = (0..m)
        .map(|i| match mode {
            XiMode::TranslationAndRotation => {
                w * cum_l[i] / total_l + (1.0 - w) * cum_r[i] / total_r
            }
            XiMode::Translation => cum_l[i] / total_l,
            XiMode::Rotation => cum_r[i] / total_r,
            XiMode::Time => (demo.t[s + i] - t_s) / (t_e - t_s),
        })
        .collect();
    (mode, local)
}

/// One segment's signals (ξ̇ last) at the grid `points`, from the spline through its samples
/// `keep` (offsets from the segment's first sample `s`).
#[allow(clippy::type_complexity)]
fn resample_segment(
    knots: &SplineKnots,
    points: &[SplinePoint],
    (keep, s): (&[usize], usize),
    (signals, seg_xidot): (&[[f64; D]], &[f64]),
    (y, m_buf, scratch): &mut (Vec<f64>, Vec<f64>, Vec<f64>),
) -> Vec<[f64; D]> {
    let mut block = vec![[0.0; D]; points.len()];
    let mut column = vec![0.0; points.len()];
    for d in 0..D {
        y.clear();
        y.extend(keep.iter().map(|&i| {
            if d == D - 1 {
                seg_xidot[i]
            } else {
                signals[s + i][d]
            }
        }));
        knots.sample(y, points, &mut column, m_buf, scratch);
        for (row, v) in block.iter_mut().zip(&column) {
            row[d] = *v;
        }
    }
    block
}

/// Steps 1–5 for one demonstration.
pub fn preprocess(demo: &Demonstration, o: &PreprocessOptions) -> Result<Processed, LfdError> {
    o.validate()?;
    let tared;
    let offset = (o.tare_window > 0.0).then(|| wrench_offset(demo, o.tare_window));
    let demo = match offset {
        Some((f0, m0)) => {
            let mut d = demo.clone();
            d.force.iter_mut().for_each(|f| *f -= f0);
            d.moment.iter_mut().for_each(|m| *m -= m0);
            tared = d;
            &tared
        }
        None => demo,
    };
    let n = demo.len();
    let (pos, quats) = relative_pose(demo);
    let bounds = segment_bounds(demo, o)?;
    // Smoothing half-width from the median sampling period.
    let dt = median_period(demo);
    let half = ((o.smooth_window / 2.0) / dt).round().max(0.0) as usize;

    let mut xi = vec![0.0; n];
    let mut xidot = vec![0.0; n];
    let mut segments = Vec::new();
    let mut resampled = Vec::with_capacity(o.samples * o.segments);
    let grid = xi_grid(o.samples, o.segments);
    let mut signals = stacked_signals(demo, &pos, &quats);

    // Work buffers of the resampling, reused for every segment and signal.
    let mut buffers = (Vec::new(), Vec::new(), Vec::new());
    for (a, (s, e, name)) in bounds.iter().enumerate() {
        let (s, e, name) = (*s, *e, name.as_str());
        let seg_err = |samples: usize, hint: &str| LfdError::SegmentTooShort {
            file: demo.source.clone(),
            name: name.to_string(),
            start_row: s + 1,
            end_row: e + 1,
            samples,
            min: MIN_SEGMENT_SAMPLES,
            hint: hint.to_string(),
        };
        if e + 1 - s < MIN_SEGMENT_SAMPLES {
            let hint = if name == "approach" {
                "; contact was detected at the start of the recording (start recording before touching, or raise the thresholds)"
            } else {
                ""
            };
            return Err(seg_err(e + 1 - s, hint));
        }
        let (mode, local) = segment_progress(demo, o, (&pos, &quats), (s, e), half);
        let m = local.len();
        let (t_s, t_e) = (demo.t[s], demo.t[e]);
        // ξ̇ by Euler differences inside the segment: forward, backward at the last sample.
        let seg_xidot: Vec<f64> = (0..m)
            .map(|i| {
                let (i0, i1) = if i + 1 < m { (i, i + 1) } else { (i - 1, i) };
                (local[i1] - local[i0]) / (demo.t[s + i1] - demo.t[s + i0])
            })
            .collect();
        for i in 0..m {
            // The boundary sample keeps the earlier segment's ξ and ξ̇ in the per-sample arrays.
            if a > 0 && i == 0 {
                continue;
            }
            xi[s + i] = a as f64 + local[i];
            xidot[s + i] = seg_xidot[i];
        }
        // Drop plateaus so ξ is strictly increasing.
        let mut keep: Vec<usize> = vec![0];
        for i in 1..m {
            if local[i] > local[*keep.last().unwrap_or(&0)] + XI_PLATEAU_TOLERANCE {
                keep.push(i);
            }
        }
        if keep.len() < MIN_SEGMENT_SAMPLES {
            return Err(seg_err(
                keep.len(),
                "; the tool barely moves in this segment",
            ));
        }
        let knots_x: Vec<f64> = keep.iter().map(|&i| a as f64 + local[i]).collect();
        let knots = SplineKnots::new(&knots_x).ok_or_else(|| seg_err(keep.len(), ""))?;
        let grid_a = &grid[a * o.samples..(a + 1) * o.samples];
        let points: Vec<_> = grid_a.iter().map(|&g| knots.point(g)).collect();
        let block = resample_segment(
            &knots,
            &points,
            (&keep, s),
            (&signals, &seg_xidot),
            &mut buffers,
        );
        resampled.extend(block);
        segments.push(SegmentInfo {
            name: name.to_string(),
            start_index: s,
            end_index: e,
            start_row: s + 1,
            end_row: e + 1,
            start_time: t_s,
            end_time: t_e,
            distinct_samples: keep.len(),
            xi_mode: mode,
        });
    }
    for (sig, xd) in signals.iter_mut().zip(&xidot) {
        sig[D - 1] = *xd;
    }
    Ok(Processed {
        source: demo.source.clone(),
        wrench_offset: offset.map(|(f, m)| [f.x, f.y, f.z, m.x, m.y, m.z]),
        segments,
        xi,
        signals,
        resampled,
    })
}

#[cfg(test)]
mod smooth_tests {
    use super::smooth;

    /// The direct O(n·k) local linear regression, as a reference.
    fn smooth_direct<const K: usize>(x: &[[f64; K]], k: usize) -> Vec<[f64; K]> {
        let n = x.len();
        let width = (2 * k + 1).min(n);
        if width < 3 {
            return x.to_vec();
        }
        (0..n)
            .map(|i| {
                let a = i.saturating_sub(k).min(n - width);
                let (mut s1, mut s2, mut sx, mut sux) = (0.0, 0.0, [0.0; K], [0.0; K]);
                for (j, xj) in x.iter().enumerate().skip(a).take(width) {
                    let u = j as f64 - i as f64;
                    s1 += u;
                    s2 += u * u;
                    for c in 0..K {
                        sx[c] += xj[c];
                        sux[c] += u * xj[c];
                    }
                }
                let m = width as f64;
                let det = m * s2 - s1 * s1;
                let mut out = [0.0; K];
                for c in 0..K {
                    let c1 = (m * sux[c] - s1 * sx[c]) / det;
                    out[c] = (sx[c] - c1 * s1) / m;
                }
                out
            })
            .collect()
    }

    #[test]
    fn prefix_sum_smoothing_equals_the_direct_regression() {
        let mut rng = crate::support::random::SplitMix64::new(3);
        for (n, k) in [(10_000, 143), (500, 12), (20, 15), (7, 2), (5, 1)] {
            let x: Vec<[f64; 3]> = (0..n)
                .map(|i| {
                    let t = i as f64 / n as f64;
                    [
                        0.4 + 0.2 * t + 1e-3 * rng.normal(),
                        (6.0 * t).sin(),
                        1e4 * t * t,
                    ]
                })
                .collect();
            let (fast, direct) = (smooth(&x, k), smooth_direct(&x, k));
            for (f, d) in fast.iter().zip(&direct) {
                for c in 0..3 {
                    let scale = 1.0 + d[c].abs();
                    assert!(
                        (f[c] - d[c]).abs() < 1e-12 * scale,
                        "n {n} k {k}: {f:?} {d:?}"
                    );
                }
            }
        }
    }
}
