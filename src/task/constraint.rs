//! Constraints (seed 002, eqs. 11–13), validated when they are made.

use super::TaskError;
use crate::expr::{AnyExpr, Scalar, Type};

/// Whether a constraint may be violated at a cost.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Priority {
    /// Never violated: no slack (eTaSL priorities 0 and 1).
    Hard,
    /// One slack per row, weighted in the objective (eTaSL priority 2).
    Soft,
}

/// The three velocity-resolved controllers of eTaSL (seed 002, eqs. 11–13).
#[derive(Clone, Debug, PartialEq)]
pub enum ConstraintKind {
    /// Eq. (11): `J ẋ = −K (e − target) − ∂e/∂t (+ ε)`.
    Error {
        /// The task expression e.
        expr: AnyExpr,
        /// The gain K (1/s), the inverse of the time constant.
        gain: f64,
    },
    /// Eq. (12): `J ẋ = v − ∂g/∂t (+ ε)`; the target is the velocity v.
    Velocity {
        /// The task expression g.
        expr: AnyExpr,
    },
    /// Eq. (13): `J_m ẋ = −K (h − h*) − ∂m/∂t (+ ε)`: the Jacobian comes from the model m, the
    /// value from the measurement h.
    Measurement {
        /// The model m(q, χ_f, t) describing how the measurement evolves.
        model: AnyExpr,
        /// The measurement h (typically an input channel).
        measurement: AnyExpr,
        /// The gain K (1/s).
        gain: f64,
    },
}

/// What a constraint drives its rows to.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// Equality with zero (the identity for rotations and frames).
    Zero,
    /// Equality with an expression of the same type as the constrained one. For
    /// [`ConstraintKind::Velocity`] it is the desired velocity: a scalar for a scalar, a vector
    /// for a vector, a vector (angular velocity) for a rotation, a twist for a frame.
    Equal(AnyExpr),
    /// An inequality band, one entry per row; `None` leaves that side open.
    Band {
        /// target_lower, per row.
        lower: Vec<Option<f64>>,
        /// target_upper, per row.
        upper: Vec<Option<f64>>,
    },
}

impl ConstraintKind {
    /// Every kind's name as the language writes it, in a fixed order (`tasl check` groups its
    /// rows by these).
    pub const NAMES: [&'static str; 3] = ["error", "velocity", "measurement"];

    /// The kind's name as the language writes it: one of [`ConstraintKind::NAMES`].
    pub fn name(&self) -> &'static str {
        match self {
            ConstraintKind::Error { .. } => Self::NAMES[0],
            ConstraintKind::Velocity { .. } => Self::NAMES[1],
            ConstraintKind::Measurement { .. } => Self::NAMES[2],
        }
    }
}

/// The type of the velocity target of a velocity constraint on an expression of type `ty`:
/// the velocity lives in the tangent space (an angular velocity for a rotation, a twist for a
/// frame).
pub fn velocity_target_type(ty: Type) -> Type {
    match ty {
        Type::Scalar => Type::Scalar,
        Type::Vector | Type::Rotation => Type::Vector,
        Type::Frame | Type::Twist => Type::Twist,
        Type::Wrench => Type::Wrench,
    }
}

/// One constraint of the task. Made only by [`Constraint::new`] (or its shorthands), which
/// checks the gain, the target's type and the band, so the fields are read through accessors.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    name: String,
    kind: ConstraintKind,
    weight: Scalar,
    priority: Priority,
    /// Strict priority level: 0 for a hard constraint, 1 (the default) or more for a soft one.
    level: u32,
    target: Target,
}

impl Constraint {
    /// A constraint of any kind. `weight` is the slack weight of every row (used when `priority`
    /// is soft; it may vary in time).
    ///
    /// Refused when the gain is not positive and finite, the target's type does not fit the
    /// constrained expression, the model and the measurement differ in rows, or the band has
    /// the wrong number of entries, a NaN end, or a lower end above its upper end.
    pub fn new(
        name: impl Into<String>,
        kind: ConstraintKind,
        target: Target,
        priority: Priority,
        weight: Scalar,
    ) -> Result<Constraint, TaskError> {
        let c = Constraint {
            name: name.into(),
            kind,
            weight,
            priority,
            level: match priority {
                Priority::Hard => 0,
                Priority::Soft => 1,
            },
            target,
        };
        c.validate()?;
        Ok(c)
    }

    /// The same soft constraint at strict priority level `level` (1 is the default soft level;
    /// 2, 3, … are optimized in turn without worsening any level above). Refused for a hard
    /// constraint (always level 0) and for level 0.
    pub fn with_level(mut self, level: u32) -> Result<Constraint, TaskError> {
        if self.priority == Priority::Hard || level == 0 {
            return Err(TaskError::BadLevel {
                constraint: self.name,
                level,
            });
        }
        self.level = level;
        Ok(self)
    }

    /// Eq. (11) on `expr` with gain `gain`.
    pub fn error(
        name: impl Into<String>,
        expr: AnyExpr,
        gain: f64,
        target: Target,
        priority: Priority,
        weight: Scalar,
    ) -> Result<Constraint, TaskError> {
        Constraint::new(
            name,
            ConstraintKind::Error { expr, gain },
            target,
            priority,
            weight,
        )
    }

    /// Eq. (12) on `expr`; an equality target is the desired velocity.
    pub fn velocity(
        name: impl Into<String>,
        expr: AnyExpr,
        target: Target,
        priority: Priority,
        weight: Scalar,
    ) -> Result<Constraint, TaskError> {
        Constraint::new(
            name,
            ConstraintKind::Velocity { expr },
            target,
            priority,
            weight,
        )
    }

    /// Eq. (13): the Jacobian from `model`, the value from `measurement`, gain `gain`.
    pub fn measurement(
        name: impl Into<String>,
        model: AnyExpr,
        measurement: AnyExpr,
        gain: f64,
        target: Target,
        priority: Priority,
        weight: Scalar,
    ) -> Result<Constraint, TaskError> {
        Constraint::new(
            name,
            ConstraintKind::Measurement {
                model,
                measurement,
                gain,
            },
            target,
            priority,
            weight,
        )
    }

    fn validate(&self) -> Result<(), TaskError> {
        let constraint = || self.name.clone();
        if let ConstraintKind::Error { gain, .. } | ConstraintKind::Measurement { gain, .. } =
            &self.kind
        {
            if !(gain.is_finite() && *gain > 0.0) {
                return Err(TaskError::BadGain {
                    constraint: constraint(),
                    gain: *gain,
                });
            }
        }
        if let Target::Equal(t) = &self.target {
            let expected = match &self.kind {
                ConstraintKind::Error { expr, .. } => expr.ty(),
                ConstraintKind::Velocity { expr } => velocity_target_type(expr.ty()),
                ConstraintKind::Measurement { measurement, .. } => measurement.ty(),
            };
            if t.ty() != expected {
                return Err(TaskError::TargetType {
                    constraint: constraint(),
                    expected,
                    found: t.ty(),
                });
            }
        }
        if let ConstraintKind::Measurement {
            model, measurement, ..
        } = &self.kind
        {
            let (rows, model_rows) = (measurement.ty().tangent_len(), model.ty().tangent_len());
            if rows != model_rows {
                return Err(TaskError::MeasurementShape {
                    constraint: constraint(),
                    rows,
                    model_rows,
                });
            }
        }
        if let Target::Band { lower, upper } = &self.target {
            let n = self.rows();
            for side in [lower, upper] {
                if side.len() != n {
                    return Err(TaskError::BandShape {
                        constraint: constraint(),
                        expected: n,
                        found: side.len(),
                    });
                }
            }
            for (row, (l, u)) in lower.iter().zip(upper).enumerate() {
                if l.is_some_and(f64::is_nan) || u.is_some_and(f64::is_nan) {
                    return Err(TaskError::NanBand {
                        constraint: constraint(),
                        row,
                    });
                }
                if let (Some(l), Some(u)) = (*l, *u) {
                    if l > u {
                        return Err(TaskError::EmptyBand {
                            constraint: constraint(),
                            row,
                            lower: l,
                            upper: u,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Name, for reports and diagnostics.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Which of the three controllers, with its expressions and gain.
    pub fn kind(&self) -> &ConstraintKind {
        &self.kind
    }

    /// Weight of the slack of every row (soft constraints); may vary in time.
    pub fn weight(&self) -> Scalar {
        self.weight
    }

    /// Hard or soft.
    pub fn priority(&self) -> Priority {
        self.priority
    }

    /// Strict priority level: 0 for hard, 1 (the default) or more for soft; a higher number is
    /// a lower priority.
    pub fn level(&self) -> u32 {
        self.level
    }

    /// Equality or band.
    pub fn target(&self) -> &Target {
        &self.target
    }

    /// The gain K of an error or measurement constraint.
    pub fn gain(&self) -> Option<f64> {
        match &self.kind {
            ConstraintKind::Error { gain, .. } | ConstraintKind::Measurement { gain, .. } => {
                Some(*gain)
            }
            ConstraintKind::Velocity { .. } => None,
        }
    }

    /// The type whose rows this constraint constrains.
    pub(crate) fn row_type(&self) -> Type {
        match &self.kind {
            ConstraintKind::Error { expr, .. } | ConstraintKind::Velocity { expr } => expr.ty(),
            ConstraintKind::Measurement { measurement, .. } => measurement.ty(),
        }
    }

    /// Number of QP rows: scalar 1, vector and rotation 3, frame, twist and wrench 6.
    pub fn rows(&self) -> usize {
        self.row_type().tangent_len()
    }

    /// Every expression the constraint refers to.
    pub(crate) fn expressions(&self) -> Vec<AnyExpr> {
        let mut out = match &self.kind {
            ConstraintKind::Error { expr, .. } | ConstraintKind::Velocity { expr } => vec![*expr],
            ConstraintKind::Measurement {
                model, measurement, ..
            } => vec![*model, *measurement],
        };
        if let Target::Equal(t) = &self.target {
            out.push(*t);
        }
        out.push(self.weight.into());
        out
    }
}
