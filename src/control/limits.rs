//! Velocity box rows: one pair `l ≤ ẋ_i ≤ u` per bounded variable, whose ends the limit
//! sources set each tick.
//!
//! A [`LimitSource`] declares once, when the controller is compiled, which variables and
//! which sides it bounds; each tick it tightens their intervals from the current positions.
//! The intervals of all sources are intersected into one box row per variable. The URDF joint
//! limits ([`JointLimits`]) and the task's own velocity bounds ([`TaskVelocityBounds`]) are
//! the two built-in sources.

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
    pub fn at_least(&mut self, var: VarId, lower: f64) {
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
    position: Option<(f64, f64)>,
    velocity: Option<f64>,
}

/// URDF joint limits: position limits as `K (lo + margin − q) ≤ q̇ ≤ K (hi − margin − q)`,
/// velocity limits as `|q̇| ≤ v_max`, as the task's [`LimitSettings`](crate::task::LimitSettings)
/// enable them.
#[derive(Clone, Debug)]
pub struct JointLimits {
    joints: Vec<JointLimit>,
    gain: f64,
    margin: f64,
}

impl JointLimits {
    /// The enforced limits of the task's joints.
    pub fn from_task(task: &Task) -> JointLimits {
        let limits = task.limits();
        let joints = task
            .graph()
            .variables()
            .iter()
            .enumerate()
            .map(|(i, info)| JointLimit {
                var: VarId(i as u32),
                position: limits.position_limits(info),
                velocity: limits.velocity_limit(info),
            })
            .filter(|j| j.position.is_some() || j.velocity.is_some())
            .collect();
        JointLimits {
            joints,
            gain: limits.gain,
            margin: limits.margin,
        }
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

    fn tighten(&self, positions: &[f64], boxes: &mut VelocityBoxes) {
        for j in &self.joints {
            if let Some(v) = j.velocity {
                boxes.at_least(j.var, -v);
                boxes.at_most(j.var, v);
            }
            if let Some((pl, pu)) = j.position {
                let q = positions[j.var.index()];
                boxes.at_least(j.var, self.gain * (pl + self.margin - q));
                boxes.at_most(j.var, self.gain * (pu - self.margin - q));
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
    pub fn from_task(task: &Task) -> TaskVelocityBounds {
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
    rows: Vec<BoxRow>,
    boxes: VelocityBoxes,
}

impl BoxRows {
    /// Declares the rows of `sources`: per variable in index order, the upper row, then the
    /// lower row, for the sides any source bounds.
    pub(crate) fn new(
        sources: Vec<Box<dyn LimitSource>>,
        layout: &Layout,
        builder: &mut RowBuilder,
    ) -> BoxRows {
        let n = layout.variables();
        let (mut lower, mut upper) = (vec![false; n], vec![false; n]);
        for s in &sources {
            for d in s.declare() {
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

    /// Writes the box rows' entries of `b` at `positions`.
    pub(crate) fn fill_b(&mut self, positions: &[f64], b: &mut [f64]) -> Result<(), EmptyBox> {
        self.boxes.reset();
        for s in &self.sources {
            s.tighten(positions, &mut self.boxes);
        }
        for r in &self.rows {
            let (lo, hi) = self.boxes.interval(r.var);
            if lo > hi {
                return Err(EmptyBox {
                    var: r.var,
                    lower: lo,
                    upper: hi,
                });
            }
            if let Some(q) = r.ub_row {
                b[q] = hi;
            }
            if let Some(q) = r.lb_row {
                b[q] = -lo;
            }
        }
        Ok(())
    }
}
