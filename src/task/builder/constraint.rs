//! One constraint of a [`TaskBuilder`], clause by clause: its target or band, its weight,
//! priority and level.

use super::{BuildError, TaskBuilder};
use crate::expr::{AnyExpr, Scalar};
use crate::task::{Constraint, ConstraintKind, Priority, Target, TaskError};

/// A constraint being declared; [`ConstraintBuilder::add`] adds it to the task. Made by
/// [`TaskBuilder::error`], [`TaskBuilder::velocity`] and [`TaskBuilder::measurement`].
#[must_use = "a constraint is added by `add`"]
pub struct ConstraintBuilder<'b> {
    builder: &'b mut TaskBuilder,
    name: String,
    kind: ConstraintKind,
    target: Option<Target>,
    both_targets: bool,
    priority: Priority,
    weight: Option<Weight>,
    level: u32,
}

/// A slack weight: a constant, or an expression (which may vary in time).
enum Weight {
    Constant(f64),
    Expr(Scalar),
}

impl<'b> ConstraintBuilder<'b> {
    pub(super) fn new(builder: &'b mut TaskBuilder, name: &str, kind: ConstraintKind) -> Self {
        ConstraintBuilder {
            builder,
            name: name.to_string(),
            kind,
            target: None,
            both_targets: false,
            priority: Priority::Soft,
            weight: None,
            level: 1,
        }
    }

    fn set_target(mut self, target: Target) -> Self {
        let band = matches!(target, Target::Band { .. });
        match &mut self.target {
            // Two band clauses narrow one band: `lower` then `upper`.
            Some(Target::Band { lower, upper }) if band => {
                if let Target::Band {
                    lower: l2,
                    upper: u2,
                } = target
                {
                    for (a, b) in lower.iter_mut().zip(l2) {
                        *a = b.or(*a);
                    }
                    for (a, b) in upper.iter_mut().zip(u2) {
                        *a = b.or(*a);
                    }
                }
            }
            Some(_) => self.both_targets = true,
            None => self.target = Some(target),
        }
        self
    }

    /// The rows of the constrained expression.
    fn rows(&self) -> usize {
        let ty = match &self.kind {
            ConstraintKind::Error { expr, .. } | ConstraintKind::Velocity { expr } => expr.ty(),
            ConstraintKind::Measurement { measurement, .. } => measurement.ty(),
        };
        ty.tangent_len()
    }

    /// Drives the expression to `target` (for a velocity constraint, the target velocity).
    pub fn equal(self, target: impl Into<AnyExpr>) -> Self {
        self.set_target(Target::Equal(target.into()))
    }

    /// Keeps every row in `[lower, upper]` (±∞ leaves a side open).
    pub fn band(self, lower: f64, upper: f64) -> Self {
        let n = self.rows();
        self.band_rows(vec![lower; n], vec![upper; n])
    }

    /// Keeps each row in its own band (one entry per row; ±∞ leaves a side open).
    pub(crate) fn band_rows(self, lower: Vec<f64>, upper: Vec<f64>) -> Self {
        let open = |v: Vec<f64>| {
            v.into_iter()
                .map(|x| (!x.is_infinite()).then_some(x))
                .collect()
        };
        self.set_target(Target::Band {
            lower: open(lower),
            upper: open(upper),
        })
    }

    /// `target_lower`: every row at least `lower`.
    pub fn lower(self, lower: f64) -> Self {
        let n = self.rows();
        self.band_rows(vec![lower; n], vec![f64::INFINITY; n])
    }

    /// `target_upper`: every row at most `upper`.
    pub fn upper(self, upper: f64) -> Self {
        let n = self.rows();
        self.band_rows(vec![f64::NEG_INFINITY; n], vec![upper; n])
    }

    /// The weight of each row's slack (soft constraints; 1 if not given).
    pub fn weight(mut self, weight: f64) -> Self {
        self.weight = Some(Weight::Constant(weight));
        self
    }

    /// A weight that is an expression (it may vary in time).
    pub fn weight_expr(mut self, weight: Scalar) -> Self {
        self.weight = Some(Weight::Expr(weight));
        self
    }

    /// Never violated: no slack (eTaSL priorities 0 and 1).
    pub fn hard(mut self) -> Self {
        self.priority = Priority::Hard;
        self
    }

    /// Violated at a cost, its weight (the default).
    pub fn soft(mut self) -> Self {
        self.priority = Priority::Soft;
        self
    }

    /// Strict priority level of a soft constraint: 1 (the default), 2, 3, … are optimized in
    /// turn without worsening any level above.
    pub fn level(mut self, level: u32) -> Self {
        self.level = level;
        self
    }

    /// Adds the constraint. Refused when the gain is not positive and finite, the target's
    /// type does not fit, the band has a NaN or an empty row, a hard constraint has a weight or
    /// a level, or a constraint of this name exists.
    pub fn add(self) -> Result<(), BuildError> {
        if self.both_targets {
            return Err(BuildError::TargetAndBand(self.name));
        }
        let weight = match (self.weight, self.priority) {
            (Some(_), Priority::Hard) => return Err(BuildError::HardWithWeight(self.name)),
            (Some(Weight::Constant(w)), _) if !(w.is_finite() && w >= 0.0) => {
                return Err(BuildError::BadValue {
                    what: format!("the weight of constraint '{}'", self.name),
                    must: "finite and not negative",
                    value: w,
                })
            }
            (Some(Weight::Constant(w)), _) => self.builder.graph.constant(w),
            (Some(Weight::Expr(w)), _) => w,
            (None, _) => self.builder.graph.constant(1.0),
        };
        let level = match self.priority {
            Priority::Hard if self.level > 1 => {
                return Err(TaskError::BadLevel {
                    constraint: self.name,
                    level: self.level,
                }
                .into())
            }
            Priority::Soft if self.level == 0 => {
                return Err(TaskError::BadLevel {
                    constraint: self.name,
                    level: self.level,
                }
                .into())
            }
            Priority::Hard => 0,
            Priority::Soft => self.level,
        };
        let c = make_constraint(
            self.name,
            self.kind,
            self.target.unwrap_or(Target::Zero),
            self.priority,
            weight,
            level,
        )?;
        self.builder.add_constraint(c)
    }
}

/// The one place a constraint is made, for the builder and the checker: [`Constraint::new`]
/// at strict priority `level` (0 and 1 are what `new` gives already).
pub(crate) fn make_constraint(
    name: String,
    kind: ConstraintKind,
    target: Target,
    priority: Priority,
    weight: Scalar,
    level: u32,
) -> Result<Constraint, TaskError> {
    let c = Constraint::new(name, kind, target, priority, weight)?;
    if level > 1 {
        c.with_level(level)
    } else {
        Ok(c)
    }
}
