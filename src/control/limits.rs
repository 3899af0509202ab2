//! Velocity box rows: one pair `l ≤ ẋ_i ≤ u` per bounded variable, whose ends the limit
//! sources set each tick.
//!
//! A [`LimitSource`] declares once, when the controller is compiled, which variables and
//! which sides it bounds; each tick it tightens their intervals from the current positions.
//! The intervals of all sources are intersected into one box row per variable. The URDF joint
//! velocity limits ([`JointLimits`]) and the task's own velocity bounds
//! ([`TaskVelocityBounds`]) are the two built-in sources.
//!
//! The joints' position and acceleration limits are applied after the sources, in a fixed
//! order of priority, so that the box is never empty because of the limits alone:
//!
//! 1. `V`: the intersection of the sources (velocity limits, task bounds, extra sources).
//! 2. `P`: the position rows `K (lo + m − q) ≤ q̇ ≤ K (hi − m − q)`, tightened by the braking
//!    rows `q̇ ≤ β(hi − m − q)`, `q̇ ≥ −β(q − lo − m)` with `β(d)` the highest speed from
//!    which braking by `a·dt` on every tick of explicit Euler stops at the limit (exactly in
//!    discrete time: [`braking_speed`]; the continuous `√(2 a d)` overshoots).
//!    `V ∩ P`; if they are disjoint (a joint outside its limits, faster than `V` allows
//!    back), the point of `V` nearest to `P`: the joint returns at its velocity limit.
//! 3. `A`: `q̇ₖ₋₁ − a·dt ≤ q̇ ≤ q̇ₖ₋₁ + a·dt` around the previous command. Intersected the
//!    same way; if disjoint, the point of `A` nearest to the rest: the command changes by the
//!    most the arm accepts, towards the limits' box.
//!
//! A joint outside its limits (started there, or pushed by contact) thus gets a box that
//! forces it back in at `K · excess`, at most `v_max`, reached at `a_max`; inside, the braking
//! rows keep `P ∩ A` non-empty (decelerating by `a·dt` from `β(d)` gives exactly `β` of the
//! next tick's distance), so position, velocity and acceleration limits hold together.

use super::assembly::{negate, Nz, RowBuilder};
use super::layout::Layout;
use crate::expr::VarId;
use crate::task::Task;

/// Which sides of one variable's velocity a source bounds.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub struct BoxSides {
    /// The variable.
    pub var: VarId,
    /// Whether the source sets a lower end.
    pub lower: bool,
    /// Whether the source sets an upper end.
    pub upper: bool,
}

/// The velocity interval of every variable during one tick, starting unbounded. Sources can
/// only tighten it (so a NaN never gets in: `max`/`min` ignore it).
#[derive(Clone, Debug)]
pub struct VelocityBoxes {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl VelocityBoxes {
    fn new(variables: usize) -> VelocityBoxes {
        VelocityBoxes {
            lower: vec![f64::NEG_INFINITY; variables],
            upper: vec![f64::INFINITY; variables],
        }
    }

    fn reset(&mut self) {
        self.lower.fill(f64::NEG_INFINITY);
        self.upper.fill(f64::INFINITY);
    }

    /// Requires `ẋ_var ≥ lower`. Takes effect only on a declared lower side.
    #[inline]
    pub(crate) fn at_least(&mut self, var: VarId, lower: f64) {
        let l = &mut self.lower[var.index()];
        *l = l.max(lower);
    }

    /// Requires `ẋ_var ≤ upper`. Takes effect only on a declared upper side.
    #[inline]
    pub fn at_most(&mut self, var: VarId, upper: f64) {
        let u = &mut self.upper[var.index()];
        *u = u.min(upper);
    }

    /// The interval of `var` so far.
    pub fn interval(&self, var: VarId) -> (f64, f64) {
        (self.lower[var.index()], self.upper[var.index()])
    }
}

/// Something that bounds variable velocities with hard box rows.
pub trait LimitSource: std::fmt::Debug + Send {
    /// The variables and sides this source bounds. Called once, when the controller is
    /// compiled: the rows it declares exist on every tick.
    fn declare(&self) -> Vec<BoxSides>;

    /// Tightens the intervals of the declared variables at `positions` (one per variable).
    /// Called every tick; must not allocate.
    fn tighten(&self, positions: &[f64], boxes: &mut VelocityBoxes);
}

/// One joint's URDF limits as enforced.
#[derive(Clone, Debug)]
struct JointLimit {
    var: VarId,
    velocity: Option<f64>,
}

/// URDF joint velocity limits `|q̇| ≤ v_max`, as the task's
/// [`LimitSettings`](crate::task::LimitSettings) enable them. (The position and acceleration
/// limits are applied after all sources, see the module documentation.)
#[derive(Clone, Debug)]
pub struct JointLimits {
    joints: Vec<JointLimit>,
}

/// One joint's position and acceleration limits, applied after the sources.
#[derive(Clone, Debug)]
struct JointMotion {
    var: VarId,
    /// `(lo + margin, hi − margin)`.
    position: Option<(f64, f64)>,
    /// Where the braking rows stop: `position` moved inside by [`BRAKING_GUARD`].
    braking: (f64, f64),
    acceleration: Option<f64>,
}

/// How far inside its limits (relative to their size, at least 1) the braking rows bring a
/// joint to rest: the stop is exact in real arithmetic, and rounding each tick's position to
/// the nearest `f64` (half an ulp, 2.2e-16 at 2.9 rad) over a stop of up to thousands of ticks
/// (`v_max / (a·dt)`) must not carry it past the limit.
pub const BRAKING_GUARD: f64 = 1e-12;

/// The joints' position-limit, braking and acceleration rows of a task.
#[derive(Clone, Debug)]
struct MotionLimits {
    /// By variable index; `None` for variables without such limits.
    joints: Vec<Option<JointMotion>>,
    gain: f64,
}

impl MotionLimits {
    fn from_task(task: &Task) -> MotionLimits {
        let limits = task.limits();
        let joints = task
            .graph()
            .variables()
            .iter()
            .enumerate()
            .map(|(i, info)| {
                let var = VarId(i as u32);
                let position = limits
                    .position_limits(info)
                    .map(|(lo, hi)| (lo + limits.margin, hi - limits.margin));
                let guard = |x: f64| BRAKING_GUARD * x.abs().max(1.0);
                let m = JointMotion {
                    var,
                    position,
                    braking: position
                        .map_or((0.0, 0.0), |(lo, hi)| (lo + guard(lo), hi - guard(hi))),
                    acceleration: limits.acceleration_limit(var, info),
                };
                (m.position.is_some() || m.acceleration.is_some()).then_some(m)
            })
            .collect();
        MotionLimits {
            joints,
            gain: limits.gain,
        }
    }

    fn declare(&self) -> impl Iterator<Item = BoxSides> + '_ {
        self.joints.iter().flatten().map(|j| BoxSides {
            var: j.var,
            lower: true,
            upper: true,
        })
    }

    /// Narrows `v` (the sources' interval of `var`) by the position and braking rows, then by
    /// the acceleration rows, by the priority rule of the module documentation: returns the
    /// interval without and with the acceleration rows (one pass for both), and the ends
    /// below (lower) and above (upper) which the braking and acceleration rows moved the
    /// final interval (infinite where they did not). Never empty if `v` is not.
    fn narrow(
        &self,
        var: VarId,
        v: (f64, f64),
        state: &MotionState<'_>,
    ) -> ([(f64, f64); 2], (f64, f64)) {
        let unshaped = (f64::NEG_INFINITY, f64::INFINITY);
        let Some(j) = self.joints.get(var.index()).and_then(Option::as_ref) else {
            return ([v, v], unshaped);
        };
        // The interval the velocity and position rows alone allow.
        let mut plain = v;
        let mut b = v;
        if let Some((lo, hi)) = j.position {
            let q = state.positions[var.index()];
            // With explicit Euler at dt a row K·(hi − q) keeps q inside only while K·dt ≤ 1;
            // a larger gain would overshoot the limit, so it acts as 1/dt (`tasl run` warns).
            let k = self.gain.min(1.0 / state.dt);
            let (mut pl, mut pu) = (k * (lo - q), k * (hi - q));
            // Outside, K · excess alone would only approach the limit exponentially; a small
            // extra speed brings the joint inside in finite time.
            if q > hi {
                pu -= RECOVERY_SPEED;
            }
            if q < lo {
                pl += RECOVERY_SPEED;
            }
            plain = (v.0.max(pl), v.1.min(pu));
            if let Some(a) = j.acceleration {
                let (stop_lo, stop_hi) = j.braking;
                pu = pu.min(braking_speed(a, state.dt, stop_hi - q));
                pl = pl.max(-braking_speed(a, state.dt, q - stop_lo));
            }
            b = intersect_or_nearest(b, (pl, pu));
        }
        let mut with_acceleration = b;
        if let Some(a) = j.acceleration {
            let prev = state.previous[var.index()];
            let step = a * state.dt;
            with_acceleration = intersect_or_nearest((prev - step, prev + step), b);
        }
        // An end the braking or acceleration rows moved inside what the others allow, by more
        // than the tolerance of [`BoxRows::shaped`] (a joint resting at its position limit has
        // braking and position ends a rounding apart: that is the position limit binding).
        let (lo, hi) = with_acceleration;
        let moved = |from: f64, to: f64| (to - from).abs() > SHAPED_TOLERANCE * to.abs().max(1.0);
        let shaped = (
            if lo > plain.0 && moved(plain.0, lo) {
                lo
            } else {
                f64::NEG_INFINITY
            },
            if hi < plain.1 && moved(plain.1, hi) {
                hi
            } else {
                f64::INFINITY
            },
        );
        ([b, with_acceleration], shaped)
    }
}

/// Relative tolerance (of the end, at least 1) within which a command lies on an end of its
/// box, and by which the braking or acceleration rows must move an end to shape it.
const SHAPED_TOLERANCE: f64 = 1e-9;

/// Speed (rad/s or m/s) added to `K · excess` when a joint is outside its position limits, so
/// that it gets back inside in finite time rather than only asymptotically.
pub const RECOVERY_SPEED: f64 = 0.01;

/// The state the position and acceleration rows depend on, besides the sources'.
pub(crate) struct MotionState<'a> {
    /// Current positions, by variable.
    pub(crate) positions: &'a [f64],
    /// Previous command, by variable (zero at the start and after a failed tick).
    pub(crate) previous: &'a [f64],
    /// Time since the previous command (s).
    pub(crate) dt: f64,
}

/// The highest speed towards a limit at distance `d` from which braking by `s = a·dt` every
/// tick (explicit Euler at `dt`) stops at the limit or before it.
///
/// From `v` with `m = ⌊v/s⌋` the stop commands `v, v − s, …, v − m·s`, then 0, and travels
/// `D(v) = dt·(m + 1)·(v − s·m/2)`: piecewise linear and convex in `v`, equal to `v²/(2a) +
/// v·dt/2` only where `v` is a multiple of `s` and above it by up to `a·dt²/8` between (the
/// last step, from a speed below `s` straight to rest, travels a whole `v·dt`). The speed is
/// `D`'s inverse, `d/((m + 1)·dt) + s·m/2` with `m` the largest integer with
/// `s·dt·m(m + 1)/2 ≤ d`. Every line `d/((m' + 1)·dt) + s·m'/2` lies on or above the inverse
/// (`D` is the largest of its lines), so a rounding of `m` can only pick a value where two
/// lines meet. Braking from `v ≤ β(d)` by `s` gives at most `β` of the next tick's distance,
/// `D(v) = v·dt + D(v − s)`, so the rows can be met on every tick. 0 at or beyond the limit.
pub(crate) fn braking_speed(a: f64, dt: f64, d: f64) -> f64 {
    if d.is_nan() || d <= 0.0 {
        return 0.0;
    }
    let s = a * dt;
    // m(m + 1)/2 ≤ d / (s·dt): m = ⌊√(1/4 + 2d/(s·dt)) − 1/2⌋.
    let m = ((0.25 + 2.0 * d / (s * dt)).sqrt() - 0.5).floor();
    d / ((m + 1.0) * dt) + 0.5 * s * m
}

/// `keep ∩ other`, or if they are disjoint the point of `keep` nearest to `other`.
fn intersect_or_nearest(keep: (f64, f64), other: (f64, f64)) -> (f64, f64) {
    let (lo, hi) = (keep.0.max(other.0), keep.1.min(other.1));
    if lo <= hi {
        (lo, hi)
    } else if other.1 < keep.0 {
        (keep.0, keep.0)
    } else {
        (keep.1, keep.1)
    }
}

impl JointLimits {
    /// The enforced limits of the task's joints.
    pub(crate) fn from_task(task: &Task) -> JointLimits {
        let limits = task.limits();
        let joints = task
            .graph()
            .variables()
            .iter()
            .enumerate()
            .map(|(i, info)| JointLimit {
                var: VarId(i as u32),
                velocity: limits.velocity_limit(info),
            })
            .filter(|j| j.velocity.is_some())
            .collect();
        JointLimits { joints }
    }
}

impl LimitSource for JointLimits {
    fn declare(&self) -> Vec<BoxSides> {
        self.joints
            .iter()
            .map(|j| BoxSides {
                var: j.var,
                lower: true,
                upper: true,
            })
            .collect()
    }

    fn tighten(&self, _positions: &[f64], boxes: &mut VelocityBoxes) {
        for j in &self.joints {
            if let Some(v) = j.velocity {
                boxes.at_least(j.var, -v);
                boxes.at_most(j.var, v);
            }
        }
    }
}

/// The task's velocity bounds (`bound x in [lo, hi]`); infinite ends are open.
#[derive(Clone, Debug)]
pub struct TaskVelocityBounds {
    bounds: Vec<(VarId, Option<f64>, Option<f64>)>,
}

impl TaskVelocityBounds {
    /// The bounds of `task`.
    pub(crate) fn from_task(task: &Task) -> TaskVelocityBounds {
        let finite = |x: Option<f64>| x.filter(|v| v.is_finite());
        let bounds = task
            .velocity_bounds()
            .iter()
            .map(|b| (b.var, finite(b.lower), finite(b.upper)))
            .filter(|(_, l, u)| l.is_some() || u.is_some())
            .collect();
        TaskVelocityBounds { bounds }
    }
}

impl LimitSource for TaskVelocityBounds {
    fn declare(&self) -> Vec<BoxSides> {
        self.bounds
            .iter()
            .map(|(var, l, u)| BoxSides {
                var: *var,
                lower: l.is_some(),
                upper: u.is_some(),
            })
            .collect()
    }

    fn tighten(&self, _positions: &[f64], boxes: &mut VelocityBoxes) {
        for (var, l, u) in &self.bounds {
            if let Some(l) = l {
                boxes.at_least(*var, *l);
            }
            if let Some(u) = u {
                boxes.at_most(*var, *u);
            }
        }
    }
}

/// The box row of one variable: its upper row `ẋ ≤ u` and lower row `−ẋ ≤ −l`.
#[derive(Clone, Debug)]
struct BoxRow {
    var: VarId,
    ub_row: Option<usize>,
    lb_row: Option<usize>,
}

impl BoxRow {
    fn write(&self, lo: f64, hi: f64, b: &mut [f64]) {
        if let Some(q) = self.ub_row {
            b[q] = hi;
        }
        if let Some(q) = self.lb_row {
            b[q] = -lo;
        }
    }
}

/// A box row whose interval is empty at this tick's positions.
pub(crate) struct EmptyBox {
    pub(crate) var: VarId,
    pub(crate) lower: f64,
    pub(crate) upper: f64,
}

/// All limit sources and their box rows.
#[derive(Debug)]
pub(crate) struct BoxRows {
    sources: Vec<Box<dyn LimitSource>>,
    motion: MotionLimits,
    /// This tick's final interval of each box row (all rows of the priority rule).
    enforced: Vec<(f64, f64)>,
    /// This tick's interval of each box row without the acceleration rows.
    unlimited: Vec<(f64, f64)>,
    /// This tick's ends of each box row set by a braking or acceleration row (infinite where
    /// none did).
    shaped: Vec<(f64, f64)>,
    rows: Vec<BoxRow>,
    boxes: VelocityBoxes,
}

impl BoxRows {
    /// Declares the rows of `sources`: per variable in index order, the upper row, then the
    /// lower row, for the sides any source bounds.
    pub(crate) fn new(
        task: &Task,
        sources: Vec<Box<dyn LimitSource>>,
        layout: &Layout,
        builder: &mut RowBuilder,
    ) -> BoxRows {
        let n = layout.variables();
        let (mut lower, mut upper) = (vec![false; n], vec![false; n]);
        let motion = MotionLimits::from_task(task);
        let declared = sources.iter().flat_map(|s| s.declare());
        {
            for d in declared.chain(motion.declare()) {
                // A source may only name variables of the task; others have no column.
                if let (Some(l), Some(u)) =
                    (lower.get_mut(d.var.index()), upper.get_mut(d.var.index()))
                {
                    *l |= d.lower;
                    *u |= d.upper;
                }
            }
        }
        let mut rows = Vec::new();
        for i in 0..n {
            if !(lower[i] || upper[i]) {
                continue;
            }
            let entry = vec![(layout.column(i), Nz::Const(1.0))];
            let ub_row = upper[i].then(|| builder.push_ineq(entry.clone()));
            let lb_row = lower[i].then(|| builder.push_ineq(negate(&entry)));
            rows.push(BoxRow {
                var: VarId(i as u32),
                ub_row,
                lb_row,
            });
        }
        BoxRows {
            sources,
            motion,
            enforced: vec![(0.0, 0.0); rows.len()],
            unlimited: vec![(0.0, 0.0); rows.len()],
            shaped: vec![(f64::NEG_INFINITY, f64::INFINITY); rows.len()],
            rows,
            boxes: VelocityBoxes::new(n),
        }
    }

    /// Moves the provisional inequality rows after the `n_eq` equalities.
    pub(crate) fn shift_inequalities(&mut self, n_eq: usize) {
        for r in &mut self.rows {
            r.ub_row = r.ub_row.map(|q| q + n_eq);
            r.lb_row = r.lb_row.map(|q| q + n_eq);
        }
    }

    /// Writes the box rows' entries of `b` at `state`. Fails only when the sources' own
    /// intervals are empty.
    pub(crate) fn fill_b(
        &mut self,
        state: &MotionState<'_>,
        b: &mut [f64],
    ) -> Result<(), EmptyBox> {
        self.boxes.reset();
        for s in &self.sources {
            s.tighten(state.positions, &mut self.boxes);
        }
        for (k, r) in self.rows.iter().enumerate() {
            let (lo, hi) = self.boxes.interval(r.var);
            if lo > hi {
                return Err(EmptyBox {
                    var: r.var,
                    lower: lo,
                    upper: hi,
                });
            }
            let ([unlimited, (lo, hi)], shaped) = self.motion.narrow(r.var, (lo, hi), state);
            self.unlimited[k] = unlimited;
            self.shaped[k] = shaped;
            self.enforced[k] = (lo, hi);
            r.write(lo, hi, b);
        }
        Ok(())
    }

    /// Whether any box row has an acceleration limit.
    pub(crate) fn limits_acceleration(&self) -> bool {
        self.motion
            .joints
            .iter()
            .flatten()
            .any(|j| j.acceleration.is_some())
    }

    /// Appends to `out` the variables whose command `x` lies on an end of its box that a
    /// braking or acceleration row set (within 1e-9, relative): the rows shaped the command.
    pub(crate) fn shaped(&self, layout: &Layout, x: &[f64], out: &mut Vec<VarId>) {
        for (r, (lo, hi)) in self.rows.iter().zip(&self.shaped) {
            let v = x[layout.column(r.var.index())];
            // An infinite end is one the rows did not move.
            let near = |end: f64| {
                end.is_finite() && (v - end).abs() <= SHAPED_TOLERANCE * end.abs().max(1.0)
            };
            if near(*lo) || near(*hi) {
                out.push(r.var);
            }
        }
    }

    /// Writes the box rows without their acceleration rows into `b` (the rate limiter's
    /// fallback when the full QP is infeasible).
    pub(crate) fn write_without_acceleration(&self, b: &mut [f64]) {
        for (r, (lo, hi)) in self.rows.iter().zip(&self.unlimited) {
            r.write(*lo, *hi, b);
        }
    }

    /// Clamps `x` into this tick's enforced intervals (the solver meets them only to its
    /// tolerance; a fallback solve may not meet the acceleration rows at all). Returns whether
    /// anything moved by more than the solver's round-off.
    /// Projects every bounded variable's velocity onto its enforced box, so the command meets
    /// its bounds exactly whatever the solver's tolerance; returns the largest distance moved.
    pub(crate) fn clamp(&self, layout: &Layout, x: &mut [f64]) -> f64 {
        let mut moved: f64 = 0.0;
        for (r, (lo, hi)) in self.rows.iter().zip(&self.enforced) {
            let c = layout.column(r.var.index());
            let v = x[c].clamp(*lo, *hi);
            moved = moved.max((v - x[c]).abs());
            x[c] = v;
        }
        moved
    }
}

#[cfg(test)]
mod tests {
    use super::braking_speed;

    /// Distance travelled stopping from `v` by braking `a·dt` per tick (explicit Euler), by
    /// stepping it: the second algorithm the closed form is checked against.
    fn stop_distance(v: f64, a: f64, dt: f64) -> f64 {
        let (mut v, mut d) = (v, 0.0);
        while v > 0.0 {
            d += v * dt;
            v -= a * dt;
        }
        d
    }

    #[test]
    fn braking_from_the_braking_speed_stops_exactly_at_the_limit() {
        let mut rng = crate::support::random::SplitMix64::new(7);
        let mut next = || rng.uniform();
        for _ in 0..20_000 {
            let a = 0.5 + 30.0 * next();
            let dt = 1e-4 + 4e-3 * next();
            // From a fraction of one step to hundreds of them.
            let d = a * dt * dt * 10f64.powf(-2.0 + 5.0 * next());
            let v = braking_speed(a, dt, d);
            let travelled = stop_distance(v, a, dt);
            assert!(
                travelled <= d * (1.0 + 1e-12),
                "a {a} dt {dt} d {d}: {travelled}"
            );
            // Tight: a faster start overshoots.
            let faster = stop_distance(v * (1.0 + 1e-9) + 1e-15, a, dt);
            assert!(faster > d, "a {a} dt {dt} d {d}: not tight ({faster})");
            // The speed after one tick of braking is within the next tick's braking speed.
            let next_d = d - v * dt;
            assert!(v - a * dt <= braking_speed(a, dt, next_d) + 1e-12 * v.max(1.0));
        }
        // The continuous form overshoots by up to a·dt²/8 (at v = a·dt/2).
        let (a, dt): (f64, f64) = (10.0, 2e-3);
        let d = 0.5 * (a * dt / 2.0).powi(2) / a + (a * dt / 2.0) * dt / 2.0;
        let old: f64 = (0.25 * (a * dt).powi(2) + 2.0 * a * d).sqrt() - 0.5 * a * dt;
        assert!(stop_distance(old, a, dt) - d > 0.9 * a * dt * dt / 8.0);
        assert_eq!(braking_speed(a, dt, 0.0), 0.0);
        assert_eq!(braking_speed(a, dt, -1.0), 0.0);
        assert_eq!(braking_speed(a, dt, f64::NAN), 0.0);
    }
}
