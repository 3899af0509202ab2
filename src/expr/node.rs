//! User node types: operations with several typed inputs and outputs, defined outside the
//! engine (learned-model generators, distance queries, sensor models).
//!
//! A [`Node`] declares the types of its inputs and outputs and, once per evaluation, computes
//! every output value and the partial derivatives of the outputs with respect to the inputs.
//! The evaluator then applies the chain rule for every Jacobian column the inputs depend on
//! (variables and ∂/∂t). In the graph, [`ExprGraph::node`](super::ExprGraph::node) adds one
//! evaluation node and one typed projection per output.
//!
//! # Tangent convention
//!
//! Each value has a tangent of [`Type::tangent_len`] numbers, the same as for built-in nodes:
//!
//! | type     | value                    | tangent                                            |
//! |----------|--------------------------|----------------------------------------------------|
//! | scalar   | x                        | ẋ                                                  |
//! | vector   | v                        | v̇                                                  |
//! | rotation | R                        | ω with Ṙ = \[ω\]× R (angular velocity, base axes)   |
//! | frame    | (R, o)                   | (ȯ, ω): the twist at the frame origin, linear first, base-frame axes |
//! | twist    | (v, ω)                   | (v̇, ω̇)                                             |
//! | wrench   | (f, m)                   | (ḟ, ṁ)                                             |
//!
//! So a frame input's tangent is the twist of that frame, referred to its own origin and
//! expressed in the base frame (Pinocchio's `LOCAL_WORLD_ALIGNED`). A point p fixed on the
//! frame moves with ṗ = ȯ + ω × (p − o); the row of ∂y/∂(ȯ, ω) of a scalar y that depends on
//! p through a gradient g is therefore `(gᵀ, ((p − o) × g)ᵀ)`.
//!
//! # Jacobian layout
//!
//! The node fills one dense matrix J with a row per output tangent component (the outputs'
//! tangents concatenated in output order) and a column per input tangent component (the
//! inputs' tangents concatenated in input order), so that the outputs' tangent is
//! `J · (input tangents)` for every column. [`NodeOutputs::jacobian`] gives the block of one
//! (output, input) pair. J is zeroed before each evaluation; a node only writes what is not
//! zero.

use super::value::{Type, Value};
use nalgebra::{Dim, Matrix, Matrix3, RawStorage, Vector3};
use std::fmt;

/// A node type with typed inputs and outputs, evaluated once per graph evaluation.
///
/// The evaluator calls [`eval`](Self::eval) with the inputs' current values and expects every
/// output value and the Jacobian of the outputs' tangents with respect to the inputs' tangents
/// (see the [module docs](self) for the conventions). `inputs` and `outputs` are read once,
/// when the node is added to a graph.
///
/// # Example
///
/// The distance between the origins of two frames, minus two radii (two spheres), with its
/// derivative with respect to each frame's twist from the witness points and the normal:
///
/// ```
/// use std::sync::Arc;
/// use tasl::expr::{Evaluator, ExprGraph, Node, NodeInputs, NodeOutputs, Type, VarInfo, VarKind};
///
/// #[derive(Debug)]
/// struct SphereDistance {
///     radii: [f64; 2],
/// }
///
/// impl Node for SphereDistance {
///     fn name(&self) -> &str {
///         "sphere_distance"
///     }
///     fn inputs(&self) -> &[Type] {
///         &[Type::Frame, Type::Frame]
///     }
///     fn outputs(&self) -> &[Type] {
///         &[Type::Scalar]
///     }
///     fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
///         let (_, oa) = inputs.frame(0);
///         let (_, ob) = inputs.frame(1);
///         let n = (ob - oa).normalize();
///         outputs.set_scalar(0, (ob - oa).norm() - self.radii[0] - self.radii[1]);
///         // The witness points lie on the line of centres, so ω contributes nothing here:
///         // the angular entries ((p − o) × n) vanish and stay zero.
///         outputs.jacobian(0, 0).row_mut(0)[..3].copy_from_slice((-n).as_slice());
///         outputs.jacobian(0, 1).row_mut(0)[..3].copy_from_slice(n.as_slice());
///     }
/// }
///
/// let mut g = ExprGraph::new();
/// let (_, x) = g.add_variable(VarInfo::new("x", VarKind::Feature, 2.0));
/// let zero = g.constant(0.0);
/// let identity = g.rot_z(zero);
/// let (o, origin) = (g.vector(zero, zero, zero), g.vector(x, zero, zero));
/// let a = g.frame(identity, o);
/// let b = g.frame(identity, origin);
/// let out = g.node(Arc::new(SphereDistance { radii: [0.5, 0.25] }), &[a.into(), b.into()])?;
/// let d = out[0].as_scalar().unwrap();
/// let mut ev = Evaluator::new(&g, &[d.id()]);
/// ev.evaluate(&g, 0.0);
/// assert_eq!(ev.scalar(d), 1.25);
/// assert_eq!(ev.jacobian(d.into())[(0, 0)], 1.0);
/// # Ok::<(), tasl::expr::NodeError>(())
/// ```
pub trait Node: Send + Sync + fmt::Debug {
    /// Name used in diagnostics and debug output.
    fn name(&self) -> &str;
    /// The input types, in order.
    fn inputs(&self) -> &[Type];
    /// The output types, in order (at least one).
    fn outputs(&self) -> &[Type];
    /// Computes every output value and the Jacobian blocks from the input values.
    fn eval(&self, inputs: NodeInputs<'_>, outputs: NodeOutputs<'_>);
    /// Warnings about the evaluations so far, for the run's report (e.g. a learned model
    /// generating values far outside its demonstrations). None by default.
    fn warnings(&self) -> Vec<String> {
        Vec::new()
    }
}

/// Errors when adding a [`Node`] to a graph.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeError {
    /// The number of inputs differs from the node's declaration.
    #[error("node '{node}' takes {expected} inputs, {found} given")]
    InputCount {
        /// The node's name.
        node: String,
        /// Declared inputs.
        expected: usize,
        /// Given inputs.
        found: usize,
    },
    /// An input's type differs from the node's declaration.
    #[error("node '{node}': input {index} must be a {expected}, got a {found}")]
    InputType {
        /// The node's name.
        node: String,
        /// The input's position.
        index: usize,
        /// Declared type.
        expected: Type,
        /// Given type.
        found: Type,
    },
    /// The node declares no outputs, or more than a graph node can address.
    #[error("node '{node}' declares {found} outputs (1 to 65535 are allowed)")]
    OutputCount {
        /// The node's name.
        node: String,
        /// Declared outputs.
        found: usize,
    },
}

/// Prefix sums of per-entry lengths (one more entry than `types`).
fn offsets(types: &[Type], len: fn(Type) -> usize) -> Box<[usize]> {
    let mut o = Vec::with_capacity(types.len() + 1);
    let mut sum = 0;
    o.push(0);
    for t in types {
        sum += len(*t);
        o.push(sum);
    }
    o.into_boxed_slice()
}

/// Where a node's inputs and outputs sit in its flat buffers.
#[derive(Clone, Debug)]
pub(crate) struct NodeLayout {
    pub(crate) inputs: Box<[Type]>,
    pub(crate) outputs: Box<[Type]>,
    pub(crate) input_values: Box<[usize]>,
    pub(crate) input_tangents: Box<[usize]>,
    pub(crate) output_values: Box<[usize]>,
    pub(crate) output_tangents: Box<[usize]>,
}

impl NodeLayout {
    pub(crate) fn new(inputs: &[Type], outputs: &[Type]) -> NodeLayout {
        NodeLayout {
            inputs: inputs.into(),
            outputs: outputs.into(),
            input_values: offsets(inputs, Type::value_len),
            input_tangents: offsets(inputs, Type::tangent_len),
            output_values: offsets(outputs, Type::value_len),
            output_tangents: offsets(outputs, Type::tangent_len),
        }
    }

    fn last(o: &[usize]) -> usize {
        o[o.len() - 1]
    }
    /// Numbers in all input values.
    pub(crate) fn input_value_len(&self) -> usize {
        Self::last(&self.input_values)
    }
    /// Numbers in all input tangents (the Jacobian's width).
    pub(crate) fn input_tangent_len(&self) -> usize {
        Self::last(&self.input_tangents)
    }
    /// Numbers in all output values.
    pub(crate) fn output_value_len(&self) -> usize {
        Self::last(&self.output_values)
    }
    /// Numbers in all output tangents (the Jacobian's height).
    pub(crate) fn output_tangent_len(&self) -> usize {
        Self::last(&self.output_tangents)
    }
}

/// The input values of one node evaluation. The typed accessors expect the declared type
/// (checked in debug builds; reading with another type's accessor is a bug in the node).
#[derive(Clone, Copy, Debug)]
pub struct NodeInputs<'a> {
    layout: &'a NodeLayout,
    values: &'a [f64],
}

impl<'a> NodeInputs<'a> {
    pub(crate) fn new(layout: &'a NodeLayout, values: &'a [f64]) -> Self {
        NodeInputs { layout, values }
    }

    /// Number of inputs.
    pub fn len(&self) -> usize {
        self.layout.inputs.len()
    }

    /// True when the node has no inputs.
    pub fn is_empty(&self) -> bool {
        self.layout.inputs.is_empty()
    }

    /// The type of input `k`.
    pub fn ty(&self, k: usize) -> Type {
        self.layout.inputs[k]
    }

    /// Every input's flat value (see [`Type::value_len`]), concatenated in input order. For a
    /// node of scalar inputs this is the argument vector.
    pub fn flat(&self) -> &'a [f64] {
        self.values
    }

    /// The flat value of input `k`.
    pub fn raw(&self, k: usize) -> &'a [f64] {
        &self.values[self.layout.input_values[k]..self.layout.input_values[k + 1]]
    }

    fn typed(&self, k: usize, ty: Type) -> &'a [f64] {
        debug_assert_eq!(
            self.ty(k),
            ty,
            "input {k} of a node read with the wrong type"
        );
        self.raw(k)
    }

    /// Scalar input `k`.
    pub fn scalar(&self, k: usize) -> f64 {
        self.typed(k, Type::Scalar)[0]
    }

    /// Vector input `k`.
    pub fn vector(&self, k: usize) -> Vector3<f64> {
        Vector3::from_column_slice(self.typed(k, Type::Vector))
    }

    /// Rotation input `k`.
    pub fn rotation(&self, k: usize) -> Matrix3<f64> {
        Matrix3::from_column_slice(self.typed(k, Type::Rotation))
    }

    /// Frame input `k` as (rotation, origin).
    pub fn frame(&self, k: usize) -> (Matrix3<f64>, Vector3<f64>) {
        let s = self.typed(k, Type::Frame);
        (
            Matrix3::from_column_slice(&s[..9]),
            Vector3::from_column_slice(&s[9..12]),
        )
    }

    /// Twist input `k` as (linear, angular).
    pub fn twist(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let s = self.typed(k, Type::Twist);
        (
            Vector3::from_column_slice(&s[..3]),
            Vector3::from_column_slice(&s[3..6]),
        )
    }

    /// Wrench input `k` as (force, torque).
    pub fn wrench(&self, k: usize) -> (Vector3<f64>, Vector3<f64>) {
        let s = self.typed(k, Type::Wrench);
        (
            Vector3::from_column_slice(&s[..3]),
            Vector3::from_column_slice(&s[3..6]),
        )
    }

    /// Input `k` as a [`Value`].
    pub fn value(&self, k: usize) -> Value {
        Value::read_from(self.ty(k), self.raw(k))
    }
}

/// The outputs of one node evaluation: their values and the Jacobian (zero on entry).
#[derive(Debug)]
pub struct NodeOutputs<'a> {
    layout: &'a NodeLayout,
    values: &'a mut [f64],
    jacobian: &'a mut [f64],
}

impl<'a> NodeOutputs<'a> {
    pub(crate) fn new(
        layout: &'a NodeLayout,
        values: &'a mut [f64],
        jacobian: &'a mut [f64],
    ) -> Self {
        NodeOutputs {
            layout,
            values,
            jacobian,
        }
    }

    /// Number of outputs.
    pub fn len(&self) -> usize {
        self.layout.outputs.len()
    }

    /// True when the node has no outputs (never, for a node in a graph).
    pub fn is_empty(&self) -> bool {
        self.layout.outputs.is_empty()
    }

    /// The type of output `k`.
    pub fn ty(&self, k: usize) -> Type {
        self.layout.outputs[k]
    }

    /// Every output's flat value, concatenated in output order, to write.
    pub fn flat_mut(&mut self) -> &mut [f64] {
        self.values
    }

    /// The flat value of output `k`, to write.
    pub(crate) fn raw_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.values[self.layout.output_values[k]..self.layout.output_values[k + 1]]
    }

    fn typed(&mut self, k: usize, ty: Type) -> &mut [f64] {
        debug_assert_eq!(
            self.ty(k),
            ty,
            "output {k} of a node set with the wrong type"
        );
        self.raw_mut(k)
    }

    /// Sets scalar output `k`.
    pub fn set_scalar(&mut self, k: usize, x: f64) {
        self.typed(k, Type::Scalar)[0] = x;
    }

    /// Sets vector output `k`.
    pub fn set_vector(&mut self, k: usize, v: &Vector3<f64>) {
        self.typed(k, Type::Vector).copy_from_slice(v.as_slice());
    }

    /// Sets rotation output `k`.
    pub fn set_rotation(&mut self, k: usize, r: &Matrix3<f64>) {
        self.typed(k, Type::Rotation).copy_from_slice(r.as_slice());
    }

    /// Sets frame output `k` from its rotation and origin.
    pub fn set_frame(&mut self, k: usize, rotation: &Matrix3<f64>, origin: &Vector3<f64>) {
        let s = self.typed(k, Type::Frame);
        s[..9].copy_from_slice(rotation.as_slice());
        s[9..12].copy_from_slice(origin.as_slice());
    }

    /// Sets output `k` from a [`Value`] of its type.
    pub fn set_value(&mut self, k: usize, v: &Value) {
        debug_assert_eq!(
            self.ty(k),
            v.ty(),
            "output {k} of a node set with the wrong type"
        );
        v.write_to(self.raw_mut(k));
    }

    /// Both [`flat_mut`](Self::flat_mut) and [`jacobian_flat_mut`](Self::jacobian_flat_mut),
    /// for a node that computes values and derivatives together.
    pub(crate) fn flat_and_jacobian_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (self.values, self.jacobian)
    }

    /// The whole Jacobian, row-major: `Σ tangent_len(outputs)` rows of
    /// `Σ tangent_len(inputs)` numbers.
    pub fn jacobian_flat_mut(&mut self) -> &mut [f64] {
        self.jacobian
    }

    /// The block ∂(tangent of output `out`)/∂(tangent of input `input`):
    /// `tangent_len(out) × tangent_len(input)`.
    pub fn jacobian(&mut self, out: usize, input: usize) -> JacobianBlock<'_> {
        let l = self.layout;
        let stride = l.input_tangent_len();
        let (r0, r1) = (l.output_tangents[out], l.output_tangents[out + 1]);
        let (c0, c1) = (l.input_tangents[input], l.input_tangents[input + 1]);
        JacobianBlock {
            data: &mut self.jacobian[r0 * stride + c0..],
            stride,
            rows: r1 - r0,
            cols: c1 - c0,
        }
    }
}

/// One (output, input) block of a node's Jacobian.
#[derive(Debug)]
pub struct JacobianBlock<'a> {
    data: &'a mut [f64],
    stride: usize,
    rows: usize,
    cols: usize,
}

impl JacobianBlock<'_> {
    /// Rows: the output's tangent length.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Columns: the input's tangent length.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Sets entry (r, c).
    pub fn set(&mut self, r: usize, c: usize, x: f64) {
        assert!(r < self.rows && c < self.cols, "entry outside the block");
        self.data[r * self.stride + c] = x;
    }

    /// Row `r`, to write.
    pub fn row_mut(&mut self, r: usize) -> &mut [f64] {
        assert!(r < self.rows, "row outside the block");
        &mut self.data[r * self.stride..r * self.stride + self.cols]
    }

    /// Copies a matrix of the block's shape.
    pub fn copy_from<R: Dim, C: Dim, S: RawStorage<f64, R, C>>(
        &mut self,
        m: &Matrix<f64, R, C, S>,
    ) {
        assert_eq!(
            m.shape(),
            (self.rows, self.cols),
            "matrix shape differs from the block's"
        );
        for r in 0..self.rows {
            for c in 0..self.cols {
                self.data[r * self.stride + c] = m[(r, c)];
            }
        }
    }
}
