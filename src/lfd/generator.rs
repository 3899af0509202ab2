//! Learned-model generators inside expression graphs.
//!
//! Each generated signal d is one [`ScalarFunction`] node
//! `f_d(ξ, χ) = b_d(ξ) + Σ_m W_dm(ξ) χ_m` with the exact gradient
//! `(b'_d(ξ) + Σ_m W'_dm(ξ) χ_m, W_d1(ξ), …, W_dM(ξ))`, so derivatives flow through the graph's
//! forward pass like any other node's. Outside the model's ξ range ξ is clamped and the
//! ξ-derivative is 0. To evaluate "at a fixed ξ" pass a constant ξ expression.

use super::error::LfdError;
use super::model::{LearnedModel, SIGNALS};
use super::D;
use crate::expr::{ExprGraph, Rotation, Scalar, ScalarFunction, Vector, Wrench};
use std::sync::Arc;

/// One generated signal as a graph function of `(ξ, χ_1, …, χ_M)`.
#[derive(Debug)]
pub struct SignalFunction {
    model: Arc<LearnedModel>,
    signal: usize,
    name: String,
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

/// Builds generator expressions for one model; the 14 function objects are shared by every
/// call, so repeated use in one graph reuses the same functions.
#[derive(Clone, Debug)]
pub struct Generator {
    model: Arc<LearnedModel>,
    functions: Vec<Arc<dyn ScalarFunction>>,
}

impl Generator {
    /// Generator for `model`; `label` prefixes the function names (e.g. the model's file name).
    pub fn new(model: Arc<LearnedModel>, label: &str) -> Self {
        let functions = (0..D)
            .map(|d| {
                Arc::new(SignalFunction {
                    model: model.clone(),
                    signal: d,
                    name: format!("{label}.{}", SIGNALS[d]),
                }) as Arc<dyn ScalarFunction>
            })
            .collect();
        Generator { model, functions }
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
        args.push(xi);
        args.extend_from_slice(chi);
        let mut signals = [xi; D];
        for (d, s) in signals.iter_mut().enumerate() {
            *s = g
                .call(self.functions[d].clone(), &args)
                .ok_or_else(|| LfdError::InvalidOption("generator arity mismatch".into()))?;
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
