//! Learned-model generators inside expression graphs.
//!
//! One model evaluation is one graph [`Node`], [`ModelNode`], with inputs `(ξ, χ_1, …, χ_M)`
//! and the D signals `f_d(ξ, χ) = b_d(ξ) + Σ_m W_dm(ξ) χ_m` as scalar outputs, each with the
//! exact gradient `(b'_d(ξ) + Σ_m W'_dm(ξ) χ_m, W_d1(ξ), …, W_dM(ξ))`. The node locates ξ in the
//! spline grid once per evaluation, for all signals, and derivatives flow through the graph's
//! forward pass like any other node's. Outside the model's ξ range ξ is clamped and the
//! ξ-derivative is 0. To evaluate "at a fixed ξ" pass a constant ξ expression.
//!
//! [`SignalFunction`] is the same model one signal at a time, as a [`ScalarFunction`].

use super::error::LfdError;
use super::model::LearnedModel;
use super::D;
use crate::expr::{
    AnyExpr, ExprGraph, Node, NodeInputs, NodeOutputs, Rotation, Scalar, ScalarFunction, Type,
    Vector, Wrench,
};
use std::sync::Arc;

/// One generated signal as a graph function of `(ξ, χ_1, …, χ_M)`. Each such node locates ξ
/// again; [`Generator`] uses [`ModelNode`], which evaluates all signals at once.
#[derive(Debug)]
pub struct SignalFunction {
    model: Arc<LearnedModel>,
    signal: usize,
    name: String,
}

impl SignalFunction {
    /// Signal `signal` (in [`SIGNALS`](super::model::SIGNALS) order) of `model`, named `name` in diagnostics.
    /// Returns `None` when `signal` is not below D.
    pub fn new(model: Arc<LearnedModel>, signal: usize, name: impl Into<String>) -> Option<Self> {
        (signal < D).then(|| SignalFunction {
            model,
            signal,
            name: name.into(),
        })
    }
}

impl ScalarFunction for SignalFunction {
    fn name(&self) -> &str {
        &self.name
    }
    fn arity(&self) -> usize {
        1 + self.model.latent_dim()
    }
    fn eval(&self, args: &[f64], grad: &mut [f64]) -> f64 {
        self.model
            .signal_with_gradient(self.signal, args[0], &args[1..], grad)
    }
}

/// One evaluation of a learned model: inputs ξ and χ_1..χ_M (scalars), outputs the D raw
/// signals in [`SIGNALS`](super::model::SIGNALS) order (scalars).
#[derive(Debug)]
pub struct ModelNode {
    model: Arc<LearnedModel>,
    name: String,
    inputs: Vec<Type>,
}

impl ModelNode {
    /// The node of `model`, named `name` in diagnostics.
    pub fn new(model: Arc<LearnedModel>, name: impl Into<String>) -> Self {
        let inputs = vec![Type::Scalar; 1 + model.latent_dim()];
        ModelNode {
            model,
            name: name.into(),
            inputs,
        }
    }
}

impl Node for ModelNode {
    fn name(&self) -> &str {
        &self.name
    }
    fn inputs(&self) -> &[Type] {
        &self.inputs
    }
    fn outputs(&self) -> &[Type] {
        &[Type::Scalar; D]
    }
    fn eval(&self, inputs: NodeInputs<'_>, mut outputs: NodeOutputs<'_>) {
        // All inputs and outputs are scalars, so the flat buffers are the argument vector,
        // the signal vector and the D × (1 + M) gradient matrix.
        let args = inputs.flat();
        let (values, jacobian) = outputs.flat_and_jacobian_mut();
        self.model
            .signals_with_gradients(args[0], &args[1..], values, jacobian);
    }
}

/// The generated expressions of section III: `p_f`, `R_f`, `u_f`, `ξ̇_f`, and the 14 raw signals.
#[derive(Clone, Copy, Debug)]
pub struct GeneratedExprs {
    /// p_f(ξ, χ), relative to the initial pose (see the module docs of [`crate::lfd`]).
    pub position: Vector,
    /// R_f(ξ, χ) from the normalized generated quaternion.
    pub orientation: Rotation,
    /// u_f(ξ, χ) in the task frame.
    pub wrench: Wrench,
    /// ξ̇_f(ξ, χ).
    pub xidot: Scalar,
    /// The raw signals in [`SIGNALS`](super::model::SIGNALS) order (quaternion not normalized).
    pub signals: [Scalar; D],
}

/// Builds generator expressions for one model; the node object is shared by every call, so
/// repeated use in one graph on the same (ξ, χ) is one evaluation.
#[derive(Clone, Debug)]
pub struct Generator {
    model: Arc<LearnedModel>,
    node: Arc<dyn Node>,
}

impl Generator {
    /// Generator for `model`; `label` names the node (e.g. the model's file name).
    pub fn new(model: Arc<LearnedModel>, label: &str) -> Self {
        let node = Arc::new(ModelNode::new(model.clone(), label));
        Generator { model, node }
    }

    /// The model.
    pub fn model(&self) -> &Arc<LearnedModel> {
        &self.model
    }

    /// Generated expressions at `(xi, chi)`; `chi` must have M entries.
    pub fn generate(
        &self,
        g: &mut ExprGraph,
        xi: Scalar,
        chi: &[Scalar],
    ) -> Result<GeneratedExprs, LfdError> {
        let m = self.model.latent_dim();
        if chi.len() != m {
            return Err(LfdError::InvalidOption(format!(
                "the model has {m} latent variables, {} given",
                chi.len()
            )));
        }
        let mut args = Vec::with_capacity(1 + m);
        args.push(AnyExpr::from(xi));
        args.extend(chi.iter().map(|c| AnyExpr::from(*c)));
        let outputs = g
            .node(self.node.clone(), &args)
            .map_err(|e| LfdError::InvalidOption(e.to_string()))?;
        let mut signals = [xi; D];
        for (s, o) in signals.iter_mut().zip(&outputs) {
            *s = o.as_scalar().ok_or_else(|| {
                LfdError::InvalidOption("a generator output is not a scalar".into())
            })?;
        }
        let position = g.vector(signals[0], signals[1], signals[2]);
        let orientation = g.rot_quaternion(signals[3], signals[4], signals[5], signals[6]);
        let force = g.vector(signals[7], signals[8], signals[9]);
        let moment = g.vector(signals[10], signals[11], signals[12]);
        let wrench = g.wrench(force, moment);
        Ok(GeneratedExprs {
            position,
            orientation,
            wrench,
            xidot: signals[13],
            signals,
        })
    }
}
