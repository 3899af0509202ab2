//! Operations defined outside the engine: calls of a [`ScalarFunction`] (splines, motion
//! profiles, learned-model generators) and evaluations of a user [`Node`] (geometry queries,
//! sensor models) with their typed outputs. Their builders, the scratch space their
//! evaluation needs, and their forward-mode evaluation, which applies the chain rule to the
//! gradient or Jacobian they return.

use super::Op;
use crate::expr::eval::Operands;
use crate::expr::graph::{AnyExpr, Entry, ExprGraph, ExprId, Scalar, ScalarFunction, UserNode};
use crate::expr::node::{Node, NodeError, NodeInputs, NodeLayout, NodeOutputs};
use crate::expr::value::Type;
use std::sync::Arc;

impl ExprGraph {
    /// A user function of scalar arguments. Returns `None` when the argument count is wrong.
    pub fn call(&mut self, f: Arc<dyn ScalarFunction>, args: &[Scalar]) -> Option<Scalar> {
        if args.len() != f.arity() {
            return None;
        }
        let index = match self.functions.iter().position(|g| Arc::ptr_eq(g, &f)) {
            Some(i) => i,
            None => {
                self.functions.push(f);
                self.functions.len() - 1
            }
        };
        let args: Vec<ExprId> = args.iter().map(|a| a.0).collect();
        Some(self.s(Op::Call(index as u32), &args))
    }

    /// One evaluation of a user [`Node`] on `inputs`, and one expression per output, in the
    /// node's output order. The node is evaluated once per graph evaluation however many of
    /// its outputs are used; the same node object on the same inputs is the same evaluation.
    pub fn node(
        &mut self,
        node: Arc<dyn Node>,
        inputs: &[AnyExpr],
    ) -> Result<Vec<AnyExpr>, NodeError> {
        let name = || node.name().to_string();
        let (declared, outputs) = (node.inputs(), node.outputs());
        if declared.len() != inputs.len() {
            return Err(NodeError::InputCount {
                node: name(),
                expected: declared.len(),
                found: inputs.len(),
            });
        }
        if let Some(k) = (0..inputs.len()).find(|&k| inputs[k].ty() != declared[k]) {
            return Err(NodeError::InputType {
                node: name(),
                index: k,
                expected: declared[k],
                found: inputs[k].ty(),
            });
        }
        if outputs.is_empty() || outputs.len() > u16::MAX as usize {
            return Err(NodeError::OutputCount {
                node: name(),
                found: outputs.len(),
            });
        }
        let index = match self
            .user_nodes
            .iter()
            .position(|u| Arc::ptr_eq(&u.node, &node))
        {
            Some(i) => i,
            None => {
                let layout = NodeLayout::new(declared, outputs);
                self.user_nodes.push(UserNode { node, layout });
                self.user_nodes.len() - 1
            }
        };
        let operands: Vec<ExprId> = inputs.iter().map(|e| e.id()).collect();
        // The evaluation node stores every output; it has no expression type of its own and
        // is only reached through the projections.
        let eval = self.push(Op::Node(index as u32), Type::Scalar, &operands);
        let types = self.user_nodes[index].layout.outputs.clone();
        Ok(types
            .iter()
            .enumerate()
            .map(|(k, ty)| AnyExpr::from_id(*ty, self.push(Op::Output(k as u16), *ty, &[eval])))
            .collect())
    }

    /// The user nodes of the graph, each once (a node used by several calls is shared), so a
    /// caller can collect their [`Node::warnings`] after a run.
    pub fn user_node_objects(&self) -> Vec<Arc<dyn Node>> {
        let mut out: Vec<Arc<dyn Node>> = Vec::new();
        for u in &self.user_nodes {
            if !out.iter().any(|n| Arc::ptr_eq(n, &u.node)) {
                out.push(u.node.clone());
            }
        }
        out
    }

    /// The user node registered at `index` of an `Op::Node`.
    pub(crate) fn user_node(&self, index: u32) -> &UserNode {
        &self.user_nodes[index as usize]
    }

    /// The function registered at `index` of a `Call` node.
    pub(crate) fn function(&self, index: u32) -> &Arc<dyn ScalarFunction> {
        &self.functions[index as usize]
    }
}

/// Numbers in a node's value and in its tangent for one column: its type's, except for a
/// user node's evaluation, which stores every output, concatenated.
pub(crate) fn storage_lens(graph: &ExprGraph, node: &Entry) -> (usize, usize) {
    match node.op {
        Op::Node(k) => {
            let l = &graph.user_node(k).layout;
            (l.output_value_len(), l.output_tangent_len())
        }
        _ => (node.ty.value_len(), node.ty.tangent_len()),
    }
}

/// Buffers for the calls' arguments and gradients and the user nodes' gathered inputs and
/// Jacobians, sized at construction for the graph's largest.
#[derive(Clone, Debug)]
pub(crate) struct Scratch {
    args: Vec<f64>,
    grad: Vec<f64>,
    /// A user node's input values, gathered.
    node_values: Vec<f64>,
    /// A user node's input tangents for one column, gathered.
    node_tangents: Vec<f64>,
    /// A user node's Jacobian.
    jacobian: Vec<f64>,
}

impl Scratch {
    pub(crate) fn new(graph: &ExprGraph) -> Scratch {
        let max_arity = graph.functions.iter().map(|f| f.arity()).max().unwrap_or(0);
        let (mut node_in, mut node_jac) = (0, 0);
        for u in &graph.user_nodes {
            let l = &u.layout;
            node_in = node_in.max(l.input_value_len()).max(l.input_tangent_len());
            node_jac = node_jac.max(l.input_tangent_len() * l.output_tangent_len());
        }
        Scratch {
            args: vec![0.0; max_arity],
            grad: vec![0.0; max_arity],
            node_values: vec![0.0; node_in],
            node_tangents: vec![0.0; node_in],
            jacobian: vec![0.0; node_jac],
        }
    }
}

/// A call of `f` on the node's operands.
#[inline(always)]
pub(crate) fn call(
    f: &dyn ScalarFunction,
    arg: &Operands<'_>,
    scratch: &mut Scratch,
    out: &mut [f64],
    dt: &mut [f64],
) {
    let args = arg.ids();
    let n = args.len();
    for (k, a) in args.iter().enumerate() {
        scratch.args[k] = arg.s(*a);
    }
    out[0] = f.eval(&scratch.args[..n], &mut scratch.grad[..n]);
    let grad = &scratch.grad;
    arg.each_slot(|at, _| {
        dt[at.slot] = args
            .iter()
            .zip(grad.iter())
            .map(|(a, g)| g * arg.tan_col(*a, at.col)[0])
            .sum();
    });
}

/// An evaluation of `user` on the node's operands.
#[inline(always)]
pub(crate) fn node(
    user: &UserNode,
    arg: &Operands<'_>,
    scratch: &mut Scratch,
    out: &mut [f64],
    dt: &mut [f64],
) {
    let operands = arg.ids();
    let l = &user.layout;
    for (j, a) in operands.iter().enumerate() {
        scratch.node_values[l.input_values[j]..l.input_values[j + 1]].copy_from_slice(arg.val(*a));
    }
    let (width, height) = (l.input_tangent_len(), l.output_tangent_len());
    let jac = &mut scratch.jacobian[..width * height];
    jac.fill(0.0);
    user.node.eval(
        NodeInputs::new(l, &scratch.node_values[..l.input_value_len()]),
        NodeOutputs::new(l, out, jac),
    );
    // Chain rule per column: (output tangents) = J · (input tangents).
    let x = &mut scratch.node_tangents[..width];
    arg.each_slot(|at, _| {
        for (j, a) in operands.iter().enumerate() {
            x[l.input_tangents[j]..l.input_tangents[j + 1]]
                .copy_from_slice(arg.tan_col(*a, at.col));
        }
        for (r, d) in dt[at.slot * height..(at.slot + 1) * height]
            .iter_mut()
            .enumerate()
        {
            *d = jac[r * width..(r + 1) * width]
                .iter()
                .zip(x.iter())
                .map(|(j, x)| j * x)
                .sum();
        }
    });
}

/// Output `k` of the user node evaluation that is the only operand.
#[inline(always)]
pub(crate) fn output(
    graph: &ExprGraph,
    k: u16,
    arg: &Operands<'_>,
    out: &mut [f64],
    dt: &mut [f64],
) {
    let [e] = arg.refs();
    let Op::Node(u) = graph.nodes[e.index()].op else {
        unreachable!("an output's operand is a node evaluation")
    };
    let l = &graph.user_node(u).layout;
    let k = k as usize;
    let (v0, t0) = (l.output_values[k], l.output_tangents[k]);
    let height = l.output_tangent_len();
    let et = arg.block(*e);
    let tl = arg.tangent_len();
    out.copy_from_slice(&arg.val(*e)[v0..v0 + out.len()]);
    // An output depends on exactly its node's columns: the slots agree.
    arg.each_slot(|at, _| {
        let from = et + at.slot * height + t0;
        dt[at.slot * tl..(at.slot + 1) * tl].copy_from_slice(arg.read(from, tl));
    });
}
