//! Values between Python and the expression layer: task inputs in (numpy arrays, sequences or
//! floats), outputs and defaults out (floats and numpy arrays).
//!
//! Layouts, the same as the trace's and the protocols' where they have one:
//! * scalar: a float;
//! * vector: 3 numbers;
//! * rotation: a 3×3 matrix, or a unit quaternion `[qx, qy, qz, qw]` (in);
//! * frame: a 4×4 homogeneous matrix, or `[x, y, z, qx, qy, qz, qw]`, or a pair
//!   `(position, quaternion or 3×3 matrix)` (in);
//! * twist: `[vx, vy, vz, wx, wy, wz]`; wrench: `[fx, fy, fz, tx, ty, tz]`.
//!
//! A value with a non-finite number is passed on as a dropout (the step then fails with the
//! zero command and says so, as in Rust); a value of the wrong shape or type is an error.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyFloat, PyTuple};
use smallvec::SmallVec;
use tasl::expr::{Type, Value};

/// How far a quaternion's norm may be from 1 (the stream protocol's tolerance, docs/streaming.md).
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-3;

/// How far `RᵀR` may be from the identity for a rotation matrix given as input.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// Numbers of one value, with their shape, on the stack for every type's size.
pub struct Numbers {
    pub shape: SmallVec<[usize; 2]>,
    pub values: SmallVec<[f64; 16]>,
}

impl Numbers {
    fn finite(&self) -> bool {
        self.values.iter().all(|x| x.is_finite())
    }

    /// Number of dimensions (0 for a single number).
    pub fn ndim(&self) -> usize {
        self.shape.len()
    }

    /// `3 numbers`, `an array of shape (2, 3)`: for messages.
    pub fn describe(&self) -> String {
        self.shape_text()
    }

    fn shape_text(&self) -> String {
        match self.shape.as_slice() {
            [] => "a single number".to_string(),
            [n] => format!("{n} numbers"),
            s => format!(
                "an array of shape ({})",
                s.iter()
                    .map(usize::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

/// The numbers of a task value (at most 16): a float64 numpy array directly, anything else
/// through `numpy.asarray(obj, dtype=float)`.
pub fn numbers(obj: &Bound<'_, PyAny>) -> Result<Numbers, String> {
    numbers_up_to(obj, Some(16))
}

/// Like [`numbers`], of any size (a joint vector).
pub fn numbers_any(obj: &Bound<'_, PyAny>) -> Result<Numbers, String> {
    numbers_up_to(obj, None)
}

fn numbers_up_to(obj: &Bound<'_, PyAny>, limit: Option<usize>) -> Result<Numbers, String> {
    if let Ok(f) = obj.cast::<PyFloat>() {
        return Ok(Numbers {
            shape: SmallVec::new(),
            values: smallvec::smallvec![f.value()],
        });
    }
    let converted;
    let array = match obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        Ok(a) => a,
        Err(_) => {
            let py = obj.py();
            let asarray = py
                .import("numpy")
                .and_then(|np| np.getattr("asarray"))
                .map_err(|e| e.to_string())?;
            let kwargs = pyo3::types::PyDict::new(py);
            kwargs
                .set_item("dtype", py.get_type::<PyFloat>())
                .map_err(|e| e.to_string())?;
            converted = asarray
                .call((obj,), Some(&kwargs))
                .map_err(|_| format!("{} is not an array of numbers", describe(obj)))?;
            converted
                .extract::<PyReadonlyArrayDyn<'_, f64>>()
                .map_err(|_| format!("{} is not an array of numbers", describe(obj)))?
        }
    };
    let shape: SmallVec<[usize; 2]> = array.shape().iter().copied().collect();
    if limit.is_some_and(|l| array.len() > l) {
        return Err(format!(
            "got an array of shape ({}), larger than any task value",
            shape
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let view = array.as_array();
    Ok(Numbers {
        shape,
        values: view.iter().copied().collect(),
    })
}

/// `a str 'abc'`, `a dict`: what a wrong argument is, for messages.
pub fn describe(obj: &Bound<'_, PyAny>) -> String {
    let ty = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "object".into());
    match obj.repr() {
        Ok(r) => {
            let r = r.to_string();
            if r.len() <= 40 {
                format!("{ty} {r}")
            } else {
                format!("a {ty}")
            }
        }
        Err(_) => format!("a {ty}"),
    }
}

/// The layout a type takes, for messages.
pub fn layout(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "a number",
        Type::Vector => "3 numbers [x, y, z]",
        Type::Rotation => "a 3×3 rotation matrix or a unit quaternion [qx, qy, qz, qw]",
        Type::Frame => {
            "a 4×4 homogeneous matrix, [x, y, z, qx, qy, qz, qw], or a pair (position, quaternion)"
        }
        Type::Twist => "6 numbers [vx, vy, vz, wx, wy, wz]",
        Type::Wrench => "6 numbers [fx, fy, fz, tx, ty, tz]",
    }
}

fn v3(x: &[f64]) -> Vector3<f64> {
    Vector3::new(x[0], x[1], x[2])
}

/// A unit quaternion `[qx, qy, qz, qw]` as a rotation matrix.
fn quaternion_matrix(q: &[f64]) -> Result<Matrix3<f64>, String> {
    let q = Quaternion::new(q[3], q[0], q[1], q[2]);
    let norm = q.norm();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(format!(
            "the quaternion's norm is {norm}, not 1 (give [qx, qy, qz, qw] of a unit quaternion)"
        ));
    }
    Ok(UnitQuaternion::from_quaternion(q)
        .to_rotation_matrix()
        .into_inner())
}

/// A 3×3 matrix (row-major numbers) checked to be a rotation.
fn rotation_matrix(m: &[f64]) -> Result<Matrix3<f64>, String> {
    let r = Matrix3::from_row_slice(m);
    let off = (r.transpose() * r - Matrix3::identity()).abs().max();
    if off > ROTATION_TOLERANCE || r.determinant() < 0.0 {
        return Err(format!(
            "the 3×3 matrix is not a rotation (|RᵀR − I| = {off:.2e}, det = {:.6})",
            r.determinant()
        ));
    }
    Ok(r)
}

/// The value of an input of type `ty` from `obj`.
pub fn to_value(obj: &Bound<'_, PyAny>, ty: Type) -> Result<Value, String> {
    if ty == Type::Frame {
        if let Ok(pair) = obj.cast::<PyTuple>() {
            if pair.len() == 2 {
                return frame_from_pair(&pair.get_item(0).ok(), &pair.get_item(1).ok());
            }
        }
    }
    let n = numbers(obj)?;
    let wrong = || format!("expected {}, got {}", layout(ty), n.shape_text());
    let finite = n.finite();
    let x = n.values.as_slice();
    let shape = n.shape.as_slice();
    // A dropout keeps its type; the stepper refuses it and names the channel.
    let nan = f64::NAN;
    let value = match (ty, shape) {
        (Type::Scalar, [] | [1]) => Value::Scalar(x[0]),
        (Type::Vector, [3]) => Value::Vector(v3(x)),
        (Type::Twist, [6]) => Value::Twist {
            linear: v3(x),
            angular: v3(&x[3..]),
        },
        (Type::Wrench, [6]) => Value::Wrench {
            force: v3(x),
            torque: v3(&x[3..]),
        },
        (Type::Rotation, [3, 3] | [4]) if !finite => Value::Rotation(Matrix3::repeat(nan)),
        (Type::Rotation, [3, 3]) => Value::Rotation(rotation_matrix(x)?),
        (Type::Rotation, [4]) => Value::Rotation(quaternion_matrix(x)?),
        (Type::Frame, [4, 4] | [7]) if !finite => Value::Frame {
            rotation: Matrix3::repeat(nan),
            origin: Vector3::repeat(nan),
        },
        (Type::Frame, [4, 4]) => {
            let last = &x[12..16];
            if last != [0.0, 0.0, 0.0, 1.0] {
                return Err(format!(
                    "the 4×4 matrix's last row is {last:?}, not [0, 0, 0, 1]"
                ));
            }
            let m = [x[0], x[1], x[2], x[4], x[5], x[6], x[8], x[9], x[10]];
            Value::Frame {
                rotation: rotation_matrix(&m)?,
                origin: Vector3::new(x[3], x[7], x[11]),
            }
        }
        (Type::Frame, [7]) => Value::Frame {
            rotation: quaternion_matrix(&x[3..])?,
            origin: v3(x),
        },
        _ => return Err(wrong()),
    };
    Ok(value)
}

fn frame_from_pair(
    position: &Option<Bound<'_, PyAny>>,
    orientation: &Option<Bound<'_, PyAny>>,
) -> Result<Value, String> {
    let (Some(p), Some(o)) = (position, orientation) else {
        return Err("expected a pair (position, quaternion)".into());
    };
    let p = numbers(p)?;
    if p.shape.as_slice() != [3] {
        return Err(format!(
            "the position of a (position, orientation) pair must be 3 numbers, got {}",
            p.shape_text()
        ));
    }
    let o = numbers(o)?;
    let origin = v3(&p.values);
    if !(p.finite() && o.finite()) {
        return Ok(Value::Frame {
            rotation: Matrix3::repeat(f64::NAN),
            origin: Vector3::repeat(f64::NAN),
        });
    }
    let rotation = match o.shape.as_slice() {
        [4] => quaternion_matrix(&o.values)?,
        [3, 3] => rotation_matrix(&o.values)?,
        _ => {
            return Err(format!(
                "the orientation of a (position, orientation) pair must be a quaternion \
                 [qx, qy, qz, qw] or a 3×3 matrix, got {}",
                o.shape_text()
            ))
        }
    };
    Ok(Value::Frame { rotation, origin })
}

/// A value as Python sees it: a float, or a numpy array (frame 4×4, rotation 3×3, vector 3,
/// twist and wrench 6).
pub fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    let matrix = |rows: [[f64; 4]; 4], n: usize| -> PyResult<Bound<'py, PyAny>> {
        let data: Vec<Vec<f64>> = rows[..n].iter().map(|r| r[..n].to_vec()).collect();
        Ok(PyArray2::from_vec2(py, &data)
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?
            .into_any())
    };
    let rows3 = |r: &Matrix3<f64>| {
        let mut m = [[0.0; 4]; 4];
        for (i, row) in m.iter_mut().enumerate().take(3) {
            for (j, c) in row.iter_mut().enumerate().take(3) {
                *c = r[(i, j)];
            }
        }
        m
    };
    let six = |a: &Vector3<f64>, b: &Vector3<f64>| {
        PyArray1::from_slice(py, &[a.x, a.y, a.z, b.x, b.y, b.z]).into_any()
    };
    Ok(match value {
        Value::Scalar(x) => PyFloat::new(py, *x).into_any(),
        Value::Vector(v) => PyArray1::from_slice(py, v.as_slice()).into_any(),
        Value::Rotation(r) => matrix(rows3(r), 3)?,
        Value::Frame { rotation, origin } => {
            let mut m = rows3(rotation);
            for i in 0..3 {
                m[i][3] = origin[i];
            }
            m[3] = [0.0, 0.0, 0.0, 1.0];
            matrix(m, 4)?
        }
        Value::Twist { linear, angular } => six(linear, angular),
        Value::Wrench { force, torque } => six(force, torque),
    })
}

/// The value of type `ty` with every number NaN (an output that was not evaluated this step).
pub fn nan_value(ty: Type) -> Value {
    let flat = [f64::NAN; 12];
    Value::read_from(ty, &flat)
}
