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
use super::model::{LearnedModel, GROUPS, SIGNALS, UNITS};
use super::D;
use crate::expr::{
    AnyExpr, ExprGraph, Node, NodeInputs, NodeOutputs, Rotation, Scalar, ScalarFunction, Type,
    Vector, Wrench,
};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// One generated signal as a graph function of `(ξ, χ_1, …, χ_M)`. Each such node locates ξ
/// again; [`Generator`] uses [`ModelNode`], which evaluates all signals at once.
#[derive(Debug)]
pub struct SignalFunction {
    model: Arc<LearnedModel>,
    signal: usize,
    name: String,
}

impl SignalFunction {
    /// Signal `signal` (in [`SIGNALS`] order) of `model`, named `name` in diagnostics.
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

/// A generated value is "far outside" the demonstrations when it leaves the demonstrated
/// range `[lo, hi]` of its signal (see [`LearnedModel::signal_range`]) by more than this
/// fraction of `hi − lo` plus the group's floor in [`RANGE_FLOOR`].
pub(crate) const RANGE_MARGIN: f64 = 0.5;

/// Absolute part of the out-of-range margin per group: position 1 mm, quaternion 0.01, force
/// 0.5 N, moment 0.05 Nm, ξ̇ 0.05 1/s.
pub(crate) const RANGE_FLOOR: [f64; 5] = [1e-3, 0.01, 0.5, 0.05, 0.05];

/// The worst out-of-range evaluation seen: (excess beyond the margin, signal, value, ξ).
type Worst = Option<(f64, usize, f64, f64)>;

/// One evaluation of a learned model: inputs ξ and χ_1..χ_M (scalars), outputs the D raw
/// signals in [`SIGNALS`] order (scalars).
///
/// It counts evaluations that generate a signal far outside the demonstrated range
/// ([`RANGE_MARGIN`]) and reports them through [`Node::warnings`], so a run's summary says
/// when constraint 1 or a command drove the model somewhere the demonstrations never went.
#[derive(Debug)]
pub(crate) struct ModelNode {
    model: Arc<LearnedModel>,
    name: String,
    inputs: Vec<Type>,
    /// Allowed `[lo, hi]` per signal, margins included.
    allowed: [[f64; 2]; D],
    outside: AtomicU64,
    evaluations: AtomicU64,
    worst: Mutex<Worst>,
}

impl ModelNode {
    /// The node of `model`, named `name` in diagnostics.
    pub fn new(model: Arc<LearnedModel>, name: impl Into<String>) -> Self {
        let inputs = vec![Type::Scalar; 1 + model.latent_dim()];
        let mut allowed = *model.signal_range();
        for (g, &(_, lo, hi)) in GROUPS.iter().enumerate() {
            for a in &mut allowed[lo..hi] {
                let margin = RANGE_MARGIN * (a[1] - a[0]) + RANGE_FLOOR[g];
                *a = [a[0] - margin, a[1] + margin];
            }
        }
        ModelNode {
            model,
            name: name.into(),
            inputs,
            allowed,
            outside: AtomicU64::new(0),
            evaluations: AtomicU64::new(0),
            worst: Mutex::new(None),
        }
    }

    /// Evaluations so far, and how many of them generated a value far outside the
    /// demonstrated range.
    pub(crate) fn out_of_range(&self) -> (u64, u64) {
        (
            self.evaluations.load(Ordering::Relaxed),
            self.outside.load(Ordering::Relaxed),
        )
    }

    fn check_range(&self, xi: f64, values: &[f64]) {
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let mut worst: Worst = None;
        for (d, (v, a)) in values.iter().zip(&self.allowed).enumerate() {
            let excess = (a[0] - v).max(v - a[1]);
            if excess > 0.0 || !v.is_finite() {
                let excess = if v.is_finite() { excess } else { f64::INFINITY };
                if worst.is_none_or(|w| excess > w.0) {
                    worst = Some((excess, d, *v, xi));
                }
            }
        }
        if let Some(w) = worst {
            self.outside.fetch_add(1, Ordering::Relaxed);
            if let Ok(mut g) = self.worst.lock() {
                if g.is_none_or(|o| w.0 > o.0) {
                    *g = Some(w);
                }
            }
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
        self.check_range(args[0], values);
    }
    fn warnings(&self) -> Vec<String> {
        let (n, outside) = self.out_of_range();
        let worst = self.worst.lock().ok().and_then(|g| *g);
        match worst {
            Some((_, d, v, xi)) if outside > 0 => {
                let [lo, hi] = self.model.signal_range()[d];
                vec![format!(
                    "model `{}`: {outside} of {n} evaluations generated values far outside the demonstrated range; worst {} = {v:.6} {} at xi = {xi:.4} (demonstrated [{lo:.6}, {hi:.6}])",
                    self.name, SIGNALS[d], UNITS[d]
                )]
            }
            _ => Vec::new(),
        }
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
    /// The raw signals in [`SIGNALS`] order (quaternion not normalized).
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
