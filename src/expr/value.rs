//! Value types of the expression graph and their flat storage layout.

use nalgebra::{Matrix3, Vector3};
use std::fmt;

/// The type of an expression.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Type {
    /// A real number.
    Scalar,
    /// A 3-vector (point or direction).
    Vector,
    /// A rotation matrix.
    Rotation,
    /// A rigid transformation: rotation and origin.
    Frame,
    /// A twist: linear velocity then angular velocity.
    Twist,
    /// A wrench: force then torque.
    Wrench,
}

impl Type {
    /// Number of `f64` used to store a value of this type.
    ///
    /// Rotations are stored as 9 numbers (column-major matrix); frames as the rotation followed
    /// by the origin.
    pub const fn value_len(self) -> usize {
        match self {
            Type::Scalar => 1,
            Type::Vector => 3,
            Type::Rotation => 9,
            Type::Frame => 12,
            Type::Twist | Type::Wrench => 6,
        }
    }

    /// Number of `f64` in the derivative of a value of this type with respect to one variable.
    ///
    /// A rotation's derivative is its angular velocity (3 numbers, base frame), as in eTaSL; a
    /// frame's is the derivative of its origin followed by the angular velocity.
    pub const fn tangent_len(self) -> usize {
        match self {
            Type::Scalar => 1,
            Type::Vector | Type::Rotation => 3,
            Type::Frame | Type::Twist | Type::Wrench => 6,
        }
    }

    /// The name task authors see in diagnostics.
    pub const fn name(self) -> &'static str {
        match self {
            Type::Scalar => "scalar",
            Type::Vector => "vector",
            Type::Rotation => "rotation",
            Type::Frame => "frame",
            Type::Twist => "twist",
            Type::Wrench => "wrench",
        }
    }
}

impl fmt::Display for Type {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A value of one of the expression types.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A real number.
    Scalar(f64),
    /// A 3-vector.
    Vector(Vector3<f64>),
    /// A rotation matrix.
    Rotation(Matrix3<f64>),
    /// A rigid transformation.
    Frame {
        /// Orientation of the frame in its base.
        rotation: Matrix3<f64>,
        /// Origin of the frame in its base.
        origin: Vector3<f64>,
    },
    /// A twist.
    Twist {
        /// Linear velocity of the reference point.
        linear: Vector3<f64>,
        /// Angular velocity.
        angular: Vector3<f64>,
    },
    /// A wrench.
    Wrench {
        /// Force.
        force: Vector3<f64>,
        /// Torque about the reference point.
        torque: Vector3<f64>,
    },
}

impl Value {
    /// The type of this value.
    pub fn ty(&self) -> Type {
        match self {
            Value::Scalar(_) => Type::Scalar,
            Value::Vector(_) => Type::Vector,
            Value::Rotation(_) => Type::Rotation,
            Value::Frame { .. } => Type::Frame,
            Value::Twist { .. } => Type::Twist,
            Value::Wrench { .. } => Type::Wrench,
        }
    }

    /// The zero (or identity) value of a type.
    pub fn zero(ty: Type) -> Value {
        let z = Vector3::zeros();
        match ty {
            Type::Scalar => Value::Scalar(0.0),
            Type::Vector => Value::Vector(z),
            Type::Rotation => Value::Rotation(Matrix3::identity()),
            Type::Frame => Value::Frame {
                rotation: Matrix3::identity(),
                origin: z,
            },
            Type::Twist => Value::Twist {
                linear: z,
                angular: z,
            },
            Type::Wrench => Value::Wrench {
                force: z,
                torque: z,
            },
        }
    }

    /// Writes the flat representation (see [`Type::value_len`]) into `out`.
    pub(crate) fn write_to(&self, out: &mut [f64]) {
        match self {
            Value::Scalar(s) => out[0] = *s,
            Value::Vector(v) => out[..3].copy_from_slice(v.as_slice()),
            Value::Rotation(r) => out[..9].copy_from_slice(r.as_slice()),
            Value::Frame { rotation, origin } => {
                out[..9].copy_from_slice(rotation.as_slice());
                out[9..12].copy_from_slice(origin.as_slice());
            }
            Value::Twist {
                linear: a,
                angular: b,
            }
            | Value::Wrench {
                force: a,
                torque: b,
            } => {
                out[..3].copy_from_slice(a.as_slice());
                out[3..6].copy_from_slice(b.as_slice());
            }
        }
    }

    /// Reads a value of type `ty` from its flat representation.
    pub fn read_from(ty: Type, s: &[f64]) -> Value {
        let v3 = |o: usize| Vector3::new(s[o], s[o + 1], s[o + 2]);
        match ty {
            Type::Scalar => Value::Scalar(s[0]),
            Type::Vector => Value::Vector(v3(0)),
            Type::Rotation => Value::Rotation(Matrix3::from_column_slice(&s[..9])),
            Type::Frame => Value::Frame {
                rotation: Matrix3::from_column_slice(&s[..9]),
                origin: v3(9),
            },
            Type::Twist => Value::Twist {
                linear: v3(0),
                angular: v3(3),
            },
            Type::Wrench => Value::Wrench {
                force: v3(0),
                torque: v3(3),
            },
        }
    }

    /// The flat representation as a vector.
    pub fn to_flat(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.ty().value_len()];
        self.write_to(&mut v);
        v
    }

    /// True when every number in the value is finite.
    pub fn is_finite(&self) -> bool {
        self.to_flat().iter().all(|x| x.is_finite())
    }

    /// The scalar, if this is one.
    pub fn as_scalar(&self) -> Option<f64> {
        match self {
            Value::Scalar(s) => Some(*s),
            _ => None,
        }
    }
}
