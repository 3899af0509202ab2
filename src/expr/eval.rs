//! Forward-mode evaluation: every node's value, its derivative with respect to every variable
//! and its partial derivative with respect to time, in one pass over the arena.
//!
//! Each node's derivative with respect to one column (a variable, or time in the last column)
//! has [`Type::tangent_len`] numbers. Only the columns a node structurally depends on are
//! computed; the others stay zero from the allocation on, so a tick allocates nothing.

use super::graph::{AnyExpr, ExprGraph, ExprId, InputId, Op, Scalar, VarId};
use super::node::{NodeInputs, NodeOutputs};
use super::so3;
use super::value::{Type, Value};
use nalgebra::{Matrix3, Vector3};
use std::ops::Range;

/// Errors when feeding values into an evaluator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The value's type differs from the channel's.
    #[error("input '{name}' expects a {expected}, got a {found}")]
    TypeMismatch {
        /// The channel.
        name: String,
        /// Declared type.
        expected: Type,
        /// Given type.
        found: Type,
    },
    /// A Jacobian has the wrong number of entries.
    #[error("input '{name}': Jacobian must have {expected} entries, got {found}")]
    JacobianShape {
        /// The channel.
        name: String,
        /// Expected entries.
        expected: usize,
        /// Given entries.
        found: usize,
    },
}

/// Values and derivatives of a graph's nodes, recomputed by [`Evaluator::evaluate`].
#[derive(Clone, Debug)]
pub struct Evaluator {
    nvars: usize,
    ncols: usize,
    order: Vec<u32>,
    voff: Vec<usize>,
    toff: Vec<usize>,
    dep_range: Vec<Range<usize>>,
    deps: Vec<u32>,
    values: Vec<f64>,
    tangents: Vec<f64>,
    positions: Vec<f64>,
    input_voff: Vec<usize>,
    input_values: Vec<f64>,
    input_toff: Vec<usize>,
    input_tangents: Vec<f64>,
    latched: Vec<bool>,
    scratch_args: Vec<f64>,
    scratch_grad: Vec<f64>,
    /// A user node's input values, gathered.
    scratch_node_values: Vec<f64>,
    /// A user node's input tangents for one column, gathered.
    scratch_node_tangents: Vec<f64>,
    /// A user node's Jacobian.
    scratch_jacobian: Vec<f64>,
}

#[inline]
fn v3(s: &[f64]) -> Vector3<f64> {
    Vector3::new(s[0], s[1], s[2])
}
#[inline]
fn m3(s: &[f64]) -> Matrix3<f64> {
    Matrix3::from_column_slice(&s[..9])
}
#[inline]
fn put3(out: &mut [f64], v: &Vector3<f64>) {
    out[0] = v.x;
    out[1] = v.y;
    out[2] = v.z;
}

/// The first N operands, by reference (the builder fixes each operation's operand count).
#[inline(always)]
fn refs<const N: usize>(operands: &[ExprId]) -> [&ExprId; N] {
    std::array::from_fn(|k| &operands[k])
}

fn merge_sorted(a: &[u32], b: &[u32], out: &mut Vec<u32>) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        let next = match (a.get(i), b.get(j)) {
            (Some(&x), Some(&y)) if x == y => {
                i += 1;
                j += 1;
                x
            }
            (Some(&x), Some(&y)) if x < y => {
                i += 1;
                x
            }
            (Some(_), Some(&y)) => {
                j += 1;
                y
            }
            (Some(&x), None) => {
                i += 1;
                x
            }
            (None, Some(&y)) => {
                j += 1;
                y
            }
            (None, None) => unreachable!(),
        };
        out.push(next);
    }
}

impl Evaluator {
    /// An evaluator for the nodes `roots` depend on. Nodes outside that set are never computed.
    pub fn new(graph: &ExprGraph, roots: &[ExprId]) -> Evaluator {
        let n = graph.nodes.len();
        let nvars = graph.variables.len();
        let ncols = nvars + 1;
        let mut needed = vec![false; n];
        for r in roots {
            needed[r.index()] = true;
        }
        for i in (0..n).rev() {
            if needed[i] {
                for c in graph.operands(ExprId(i as u32)) {
                    needed[c.index()] = true;
                }
            }
        }
        // One extra offset at the end, so every node's storage is `off[i]..off[i + 1]`.
        let mut voff = Vec::with_capacity(n + 1);
        let mut toff = Vec::with_capacity(n + 1);
        let (mut vsum, mut tsum) = (0, 0);
        for node in &graph.nodes {
            voff.push(vsum);
            toff.push(tsum);
            let (vl, tl) = match node.op {
                Op::Node(k) => {
                    let l = &graph.user_node(k).layout;
                    (l.output_value_len(), l.output_tangent_len())
                }
                _ => (node.ty.value_len(), node.ty.tangent_len()),
            };
            vsum += vl;
            tsum += tl * ncols;
        }
        voff.push(vsum);
        toff.push(tsum);
        // Structural dependencies, children before parents.
        let mut dep_range: Vec<Range<usize>> = Vec::with_capacity(n);
        let mut deps: Vec<u32> = Vec::new();
        let (mut tmp, mut merged) = (Vec::new(), Vec::new());
        for (i, node) in graph.nodes.iter().enumerate() {
            tmp.clear();
            match &node.op {
                Op::Var(v) => tmp.push(v.0),
                Op::Time => tmp.push(nvars as u32),
                Op::Input(k) => {
                    let info = &graph.inputs[k.index()];
                    tmp.extend(info.jacobian_vars.iter().map(|v| v.0));
                    if info.has_time_derivative {
                        tmp.push(nvars as u32);
                    }
                    tmp.sort_unstable();
                    tmp.dedup();
                }
                op => {
                    // The union of the differentiated operands' columns.
                    for c in op.differentiated(graph.operands(ExprId(i as u32))) {
                        let r: Range<usize> = dep_range[c.index()].clone();
                        merged.clear();
                        merge_sorted(&tmp, &deps[r], &mut merged);
                        std::mem::swap(&mut tmp, &mut merged);
                    }
                }
            }
            let start = deps.len();
            deps.extend_from_slice(&tmp);
            dep_range.push(start..deps.len());
        }
        let mut input_voff = Vec::new();
        let mut input_toff = Vec::new();
        let (mut iv, mut it) = (0, 0);
        for info in &graph.inputs {
            input_voff.push(iv);
            input_toff.push(it);
            iv += info.default.ty().value_len();
            it += info.default.ty().tangent_len() * ncols;
        }
        let max_arity = graph.functions.iter().map(|f| f.arity()).max().unwrap_or(0);
        let (mut node_in, mut node_jac) = (0, 0);
        for u in &graph.user_nodes {
            let l = &u.layout;
            node_in = node_in.max(l.input_value_len()).max(l.input_tangent_len());
            node_jac = node_jac.max(l.input_tangent_len() * l.output_tangent_len());
        }
        let mut ev = Evaluator {
            nvars,
            ncols,
            order: (0..n as u32).filter(|&i| needed[i as usize]).collect(),
            voff,
            toff,
            dep_range,
            deps,
            values: vec![0.0; vsum],
            tangents: vec![0.0; tsum],
            positions: graph.variables.iter().map(|v| v.initial).collect(),
            input_voff,
            input_values: vec![0.0; iv],
            input_toff,
            input_tangents: vec![0.0; it],
            latched: vec![false; n],
            scratch_args: vec![0.0; max_arity],
            scratch_grad: vec![0.0; max_arity],
            scratch_node_values: vec![0.0; node_in],
            scratch_node_tangents: vec![0.0; node_in],
            scratch_jacobian: vec![0.0; node_jac],
        };
        for (k, info) in graph.inputs.iter().enumerate() {
            let o = ev.input_voff[k];
            info.default.write_to(&mut ev.input_values[o..]);
        }
        // Leaves whose value or derivative never changes are written once.
        for (i, node) in graph.nodes.iter().enumerate() {
            match &node.op {
                Op::Const(b) => {
                    for (k, bits) in b.iter().enumerate() {
                        ev.values[ev.voff[i] + k] = f64::from_bits(*bits);
                    }
                }
                Op::Var(v) => ev.tangents[ev.toff[i] + v.index()] = 1.0,
                Op::Time => ev.tangents[ev.toff[i] + nvars] = 1.0,
                _ => {}
            }
        }
        ev
    }

    /// An evaluator for every node of the graph (convenient in tests and tools).
    pub fn for_all(graph: &ExprGraph) -> Evaluator {
        let roots: Vec<ExprId> = (0..graph.nodes.len() as u32).map(ExprId).collect();
        Evaluator::new(graph, &roots)
    }

    /// Number of variables (Jacobian columns before the time column).
    pub fn num_variables(&self) -> usize {
        self.nvars
    }

    /// The column holding ∂/∂t.
    pub fn time_column(&self) -> usize {
        self.nvars
    }

    /// Current variable positions.
    pub fn positions(&self) -> &[f64] {
        &self.positions
    }

    /// Sets a variable's position for the next evaluation.
    pub fn set_position(&mut self, v: VarId, x: f64) {
        self.positions[v.index()] = x;
    }

    /// Sets every variable's position.
    pub fn set_positions(&mut self, x: &[f64]) {
        self.positions.copy_from_slice(x);
    }

    /// Sets an input channel's value.
    pub fn set_input(
        &mut self,
        graph: &ExprGraph,
        id: InputId,
        value: &Value,
    ) -> Result<(), InputError> {
        let info = &graph.inputs[id.index()];
        if info.default.ty() != value.ty() {
            return Err(InputError::TypeMismatch {
                name: info.name.clone(),
                expected: info.default.ty(),
                found: value.ty(),
            });
        }
        let o = self.input_voff[id.index()];
        value.write_to(&mut self.input_values[o..]);
        Ok(())
    }

    /// Sets an input channel's Jacobian: `tangent_len × (variables + 1)` numbers, column-major,
    /// the last column being ∂/∂t. Only the columns declared with the input are used.
    pub fn set_input_jacobian(
        &mut self,
        graph: &ExprGraph,
        id: InputId,
        jacobian: &[f64],
    ) -> Result<(), InputError> {
        let info = &graph.inputs[id.index()];
        let expected = info.default.ty().tangent_len() * self.ncols;
        if jacobian.len() != expected {
            return Err(InputError::JacobianShape {
                name: info.name.clone(),
                expected,
                found: jacobian.len(),
            });
        }
        let o = self.input_toff[id.index()];
        self.input_tangents[o..o + expected].copy_from_slice(jacobian);
        Ok(())
    }

    /// Forgets latched `initial_value`s; they latch again at the next evaluation.
    pub fn reset_latches(&mut self) {
        self.latched.iter_mut().for_each(|l| *l = false);
    }

    /// Forgets the values latched on event `event` (an index of [`ExprGraph::latch_events`]);
    /// they are taken again at the next evaluation. Scans the graph: events are rare.
    pub fn relatch(&mut self, graph: &ExprGraph, event: usize) {
        for (i, node) in graph.nodes.iter().enumerate() {
            if node.op == Op::LatchOn(event as u32) {
                self.latched[i] = false;
            }
        }
    }

    /// The raw flat value of a node (see [`Type::value_len`]).
    pub fn raw_value(&self, id: ExprId, ty: Type) -> &[f64] {
        &self.values[self.voff[id.index()]..self.voff[id.index()] + ty.value_len()]
    }

    /// The value of an expression at the last evaluation.
    pub fn value(&self, e: AnyExpr) -> Value {
        Value::read_from(e.ty(), self.raw_value(e.id(), e.ty()))
    }

    /// The value of a scalar at the last evaluation.
    pub fn scalar(&self, s: Scalar) -> f64 {
        self.values[self.voff[s.id().index()]]
    }

    /// The derivative of a node with respect to column `col` (a variable index, or
    /// [`time_column`](Self::time_column)).
    pub fn tangent(&self, id: ExprId, ty: Type, col: usize) -> &[f64] {
        let t = ty.tangent_len();
        let o = self.toff[id.index()] + col * t;
        &self.tangents[o..o + t]
    }

    /// Index of a node's derivative with respect to `col` in [`tangent_data`](Self::tangent_data).
    pub fn tangent_index(&self, id: ExprId, ty: Type, col: usize) -> usize {
        self.toff[id.index()] + col * ty.tangent_len()
    }

    /// Every node's derivatives, flat (see [`tangent_index`](Self::tangent_index)).
    pub fn tangent_data(&self) -> &[f64] {
        &self.tangents
    }

    /// Index of a node's value in [`value_data`](Self::value_data).
    pub fn value_index(&self, id: ExprId) -> usize {
        self.voff[id.index()]
    }

    /// Every node's value, flat (see [`value_index`](Self::value_index)).
    pub fn value_data(&self) -> &[f64] {
        &self.values
    }

    /// The columns a node structurally depends on, ascending (time last, if present).
    pub fn dependencies(&self, id: ExprId) -> &[u32] {
        &self.deps[self.dep_range[id.index()].clone()]
    }

    /// The Jacobian of an expression: `tangent_len × variables` (allocates; for tools and tests).
    pub fn jacobian(&self, e: AnyExpr) -> nalgebra::DMatrix<f64> {
        let t = e.ty().tangent_len();
        nalgebra::DMatrix::from_fn(t, self.nvars, |r, c| self.tangent(e.id(), e.ty(), c)[r])
    }

    /// The partial time derivative of an expression.
    pub fn time_derivative(&self, e: AnyExpr) -> Vec<f64> {
        self.tangent(e.id(), e.ty(), self.nvars).to_vec()
    }

    /// Evaluates every needed node at the current positions, time `t` and inputs.
    pub fn evaluate(&mut self, graph: &ExprGraph, t: f64) {
        let Evaluator {
            order,
            voff,
            toff,
            dep_range,
            deps,
            values,
            tangents,
            positions,
            input_voff,
            input_values,
            input_toff,
            input_tangents,
            latched,
            scratch_args,
            scratch_grad,
            scratch_node_values,
            scratch_node_tangents,
            scratch_jacobian,
            ..
        } = self;
        for &i in order.iter() {
            let i = i as usize;
            let node = &graph.nodes[i];
            let operands = graph.operands(ExprId(i as u32));
            let (vlo, vhi) = values.split_at_mut(voff[i]);
            let out = &mut vhi[..voff[i + 1] - voff[i]];
            let (tlo, thi) = tangents.split_at_mut(toff[i]);
            let tl = node.ty.tangent_len();
            let dt = &mut thi[..toff[i + 1] - toff[i]];
            let cols = &deps[dep_range[i].clone()];
            let ty_of = |a: ExprId| graph.nodes[a.index()].ty;
            let val = |a: ExprId| &vlo[voff[a.index()]..voff[a.index()] + ty_of(a).value_len()];
            let tan = |a: ExprId, c: usize| {
                let t = ty_of(a).tangent_len();
                &tlo[toff[a.index()] + c * t..toff[a.index()] + (c + 1) * t]
            };
            let s = |a: ExprId| vlo[voff[a.index()]];
            let ts = |a: ExprId, c: usize| tlo[toff[a.index()] + c];

            macro_rules! scalar_binary {
                ($a:expr, $b:expr, |$x:ident, $y:ident| $v:expr, |$dx:ident, $dy:ident, $r:ident| $d:expr) => {{
                    let ($x, $y) = (s($a), s($b));
                    let $r = $v;
                    out[0] = $r;
                    for &c in cols {
                        let c = c as usize;
                        let ($dx, $dy) = (ts($a, c), ts($b, c));
                        dt[c] = $d;
                    }
                }};
            }
            macro_rules! scalar_unary {
                ($a:expr, |$x:ident| $v:expr, |$r:ident| $f:expr) => {{
                    let $x = s($a);
                    let $r = $v;
                    out[0] = $r;
                    let factor = $f;
                    for &c in cols {
                        let c = c as usize;
                        dt[c] = factor * ts($a, c);
                    }
                }};
            }

            match &node.op {
                Op::Const(_) | Op::Time => {
                    if matches!(node.op, Op::Time) {
                        out[0] = t;
                    }
                }
                Op::Var(v) => out[0] = positions[v.index()],
                Op::Input(k) => {
                    let k = k.index();
                    let n = node.ty.value_len();
                    out.copy_from_slice(&input_values[input_voff[k]..input_voff[k] + n]);
                    for &c in cols {
                        let c = c as usize;
                        let o = input_toff[k] + c * tl;
                        dt[c * tl..(c + 1) * tl].copy_from_slice(&input_tangents[o..o + tl]);
                    }
                }
                Op::Add => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x + y, |dx, dy, _r| dx + dy)
                }
                Op::Sub => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x - y, |dx, dy, _r| dx - dy)
                }
                Op::Mul => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x * y, |dx, dy, _r| dx * y + x * dy)
                }
                Op::Div => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x / y, |dx, dy, r| (dx - r * dy) / y)
                }
                Op::Pow => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |x, y| x.powf(y), |dx, dy, r| {
                        let base = if dx != 0.0 {
                            y * x.powf(y - 1.0) * dx
                        } else {
                            0.0
                        };
                        // The ln term only where the exponent actually varies.
                        base + if dy != 0.0 { r * x.ln() * dy } else { 0.0 }
                    })
                }
                Op::Atan2 => {
                    let [a, b] = refs(operands);
                    scalar_binary!(*a, *b, |y, x| y.atan2(x), |dy, dx, _r| {
                        let (y, x) = (s(*a), s(*b));
                        let n = x * x + y * y;
                        if n > 0.0 {
                            (x * dy - y * dx) / n
                        } else {
                            0.0
                        }
                    })
                }
                Op::Min => {
                    let [a, b] = refs(operands);
                    let pick = if s(*a) <= s(*b) { *a } else { *b };
                    out[0] = s(pick);
                    for &c in cols {
                        dt[c as usize] = ts(pick, c as usize);
                    }
                }
                Op::Max => {
                    let [a, b] = refs(operands);
                    let pick = if s(*a) >= s(*b) { *a } else { *b };
                    out[0] = s(pick);
                    for &c in cols {
                        dt[c as usize] = ts(pick, c as usize);
                    }
                }
                Op::Neg => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| -x, |_r| -1.0)
                }
                Op::Sin => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.sin(), |_r| s(*a).cos())
                }
                Op::Cos => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.cos(), |_r| -s(*a).sin())
                }
                Op::Tan => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.tan(), |r| 1.0 + r * r)
                }
                Op::Asin => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.asin(), |_r| 1.0 / (1.0 - s(*a) * s(*a)).sqrt())
                }
                Op::Acos => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.acos(), |_r| -1.0 / (1.0 - s(*a) * s(*a)).sqrt())
                }
                Op::Exp => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.exp(), |r| r)
                }
                Op::Log => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.ln(), |_r| 1.0 / s(*a))
                }
                Op::Sqrt => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.sqrt(), |r| 0.5 / r)
                }
                Op::Abs => {
                    let [a] = refs(operands);
                    scalar_unary!(*a, |x| x.abs(), |_r| {
                        let x = s(*a);
                        if x > 0.0 {
                            1.0
                        } else if x < 0.0 {
                            -1.0
                        } else {
                            0.0
                        }
                    })
                }
                Op::Saturate => {
                    let [x, lo, hi] = refs(operands);
                    let pick = if s(*x) < s(*lo) {
                        *lo
                    } else if s(*x) > s(*hi) {
                        *hi
                    } else {
                        *x
                    };
                    out[0] = s(pick);
                    for &c in cols {
                        dt[c as usize] = ts(pick, c as usize);
                    }
                }
                Op::Conditional => {
                    let [cond, a, b] = refs(operands);
                    let pick = if s(*cond) >= 0.0 { *a } else { *b };
                    out.copy_from_slice(val(pick));
                    for &c in cols {
                        let c = c as usize;
                        dt[c * tl..(c + 1) * tl].copy_from_slice(tan(pick, c));
                    }
                }
                Op::Call(f) => {
                    let args = operands;
                    let f = graph.function(*f);
                    let n = args.len();
                    for (k, a) in args.iter().enumerate() {
                        scratch_args[k] = s(*a);
                    }
                    out[0] = f.eval(&scratch_args[..n], &mut scratch_grad[..n]);
                    for &c in cols {
                        let c = c as usize;
                        dt[c] = args
                            .iter()
                            .zip(scratch_grad.iter())
                            .map(|(a, g)| g * ts(*a, c))
                            .sum();
                    }
                }
                Op::Vector => {
                    let [x, y, z] = refs(operands);
                    out[0] = s(*x);
                    out[1] = s(*y);
                    out[2] = s(*z);
                    for &c in cols {
                        let c = c as usize;
                        dt[3 * c] = ts(*x, c);
                        dt[3 * c + 1] = ts(*y, c);
                        dt[3 * c + 2] = ts(*z, c);
                    }
                }
                Op::Coord(k) => {
                    let [v] = refs(operands);
                    let k = *k as usize;
                    out[0] = val(*v)[k];
                    for &c in cols {
                        dt[c as usize] = tan(*v, c as usize)[k];
                    }
                }
                Op::VAdd | Op::VSub => {
                    let [a, b] = refs(operands);
                    let sign = if matches!(node.op, Op::VAdd) {
                        1.0
                    } else {
                        -1.0
                    };
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    put3(out, &(x + y * sign));
                    for &c in cols {
                        let c = c as usize;
                        let d = v3(tan(*a, c)) + v3(tan(*b, c)) * sign;
                        put3(&mut dt[3 * c..], &d);
                    }
                }
                Op::VNeg => {
                    let [a] = refs(operands);
                    put3(out, &-v3(val(*a)));
                    for &c in cols {
                        let c = c as usize;
                        put3(&mut dt[3 * c..], &-v3(tan(*a, c)));
                    }
                }
                Op::VScale => {
                    let [k, v] = refs(operands);
                    let (k_, x) = (s(*k), v3(val(*v)));
                    put3(out, &(x * k_));
                    for &c in cols {
                        let c = c as usize;
                        let d = x * ts(*k, c) + v3(tan(*v, c)) * k_;
                        put3(&mut dt[3 * c..], &d);
                    }
                }
                Op::Dot => {
                    let [a, b] = refs(operands);
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    out[0] = x.dot(&y);
                    for &c in cols {
                        let c = c as usize;
                        dt[c] = v3(tan(*a, c)).dot(&y) + x.dot(&v3(tan(*b, c)));
                    }
                }
                Op::Cross => {
                    let [a, b] = refs(operands);
                    let (x, y) = (v3(val(*a)), v3(val(*b)));
                    put3(out, &x.cross(&y));
                    for &c in cols {
                        let c = c as usize;
                        let d = v3(tan(*a, c)).cross(&y) + x.cross(&v3(tan(*b, c)));
                        put3(&mut dt[3 * c..], &d);
                    }
                }
                Op::Norm => {
                    let [a] = refs(operands);
                    let x = v3(val(*a));
                    let n = x.norm();
                    out[0] = n;
                    for &c in cols {
                        let c = c as usize;
                        dt[c] = if n > 0.0 {
                            x.dot(&v3(tan(*a, c))) / n
                        } else {
                            0.0
                        };
                    }
                }
                Op::RotAxisConst(axis) => {
                    let [angle] = refs(operands);
                    let axis = Vector3::new(
                        f64::from_bits(axis[0]),
                        f64::from_bits(axis[1]),
                        f64::from_bits(axis[2]),
                    );
                    let r = so3::axis_angle(&axis, s(*angle));
                    out.copy_from_slice(r.as_slice());
                    for &c in cols {
                        let c = c as usize;
                        put3(&mut dt[3 * c..], &(axis * ts(*angle, c)));
                    }
                }
                Op::RotQuaternion => {
                    let [x, y, z, w] = refs(operands);
                    let q = nalgebra::Vector4::new(s(*x), s(*y), s(*z), s(*w));
                    let n = q.norm();
                    let u = q / n;
                    let uq = nalgebra::UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(
                        u[3], u[0], u[1], u[2],
                    ));
                    out.copy_from_slice(uq.to_rotation_matrix().matrix().as_slice());
                    let uv = Vector3::new(u[0], u[1], u[2]);
                    for &c in cols {
                        let c = c as usize;
                        let dq = nalgebra::Vector4::new(ts(*x, c), ts(*y, c), ts(*z, c), ts(*w, c));
                        let du = (dq - u * u.dot(&dq)) / n;
                        let dv = Vector3::new(du[0], du[1], du[2]);
                        // ω = 2 (w v̇ − ẇ v + v × v̇) for the unit quaternion (w, v).
                        let omega = (dv * u[3] - uv * du[3] + uv.cross(&dv)) * 2.0;
                        put3(&mut dt[3 * c..], &omega);
                    }
                }
                Op::RotFromRotvec => {
                    let [v] = refs(operands);
                    let phi = v3(val(*v));
                    out.copy_from_slice(so3::exp(&phi).as_slice());
                    let jl = so3::left_jacobian(&phi);
                    for &c in cols {
                        let c = c as usize;
                        put3(&mut dt[3 * c..], &(jl * v3(tan(*v, c))));
                    }
                }
                Op::Rotvec => {
                    let [r] = refs(operands);
                    let phi = so3::log(&m3(val(*r)));
                    put3(out, &phi);
                    let jinv = so3::left_jacobian_inverse(&phi);
                    for &c in cols {
                        let c = c as usize;
                        put3(&mut dt[3 * c..], &(jinv * v3(tan(*r, c))));
                    }
                }
                Op::RotCompose => {
                    let [a, b] = refs(operands);
                    let (ra, rb) = (m3(val(*a)), m3(val(*b)));
                    out.copy_from_slice((ra * rb).as_slice());
                    for &c in cols {
                        let c = c as usize;
                        let w = v3(tan(*a, c)) + ra * v3(tan(*b, c));
                        put3(&mut dt[3 * c..], &w);
                    }
                }
                Op::RotInverse => {
                    let [a] = refs(operands);
                    let rt = m3(val(*a)).transpose();
                    out.copy_from_slice(rt.as_slice());
                    for &c in cols {
                        let c = c as usize;
                        put3(&mut dt[3 * c..], &-(rt * v3(tan(*a, c))));
                    }
                }
                Op::RotApply => {
                    let [r, v] = refs(operands);
                    let rv = m3(val(*r)) * v3(val(*v));
                    let rm = m3(val(*r));
                    put3(out, &rv);
                    for &c in cols {
                        let c = c as usize;
                        let d = v3(tan(*r, c)).cross(&rv) + rm * v3(tan(*v, c));
                        put3(&mut dt[3 * c..], &d);
                    }
                }
                Op::Frame => {
                    let [r, p] = refs(operands);
                    out[..9].copy_from_slice(val(*r));
                    out[9..12].copy_from_slice(val(*p));
                    for &c in cols {
                        let c = c as usize;
                        dt[6 * c..6 * c + 3].copy_from_slice(tan(*p, c));
                        dt[6 * c + 3..6 * c + 6].copy_from_slice(tan(*r, c));
                    }
                }
                Op::Origin => {
                    let [f] = refs(operands);
                    out.copy_from_slice(&val(*f)[9..12]);
                    for &c in cols {
                        let c = c as usize;
                        dt[3 * c..3 * c + 3].copy_from_slice(&tan(*f, c)[..3]);
                    }
                }
                Op::FrameRotation => {
                    let [f] = refs(operands);
                    out.copy_from_slice(&val(*f)[..9]);
                    for &c in cols {
                        let c = c as usize;
                        dt[3 * c..3 * c + 3].copy_from_slice(&tan(*f, c)[3..6]);
                    }
                }
                Op::FrameCompose => {
                    let [a, b] = refs(operands);
                    let (fa, fb) = (val(*a), val(*b));
                    let (ra, pa, rb, pb) = (m3(fa), v3(&fa[9..]), m3(fb), v3(&fb[9..]));
                    let rpb = ra * pb;
                    out[..9].copy_from_slice((ra * rb).as_slice());
                    put3(&mut out[9..], &(pa + rpb));
                    for &c in cols {
                        let c = c as usize;
                        let (ta, tb) = (tan(*a, c), tan(*b, c));
                        let wa = v3(&ta[3..]);
                        let dp = v3(ta) + wa.cross(&rpb) + ra * v3(tb);
                        let w = wa + ra * v3(&tb[3..]);
                        put3(&mut dt[6 * c..], &dp);
                        put3(&mut dt[6 * c + 3..], &w);
                    }
                }
                Op::FrameInverse => {
                    let [f] = refs(operands);
                    let fv = val(*f);
                    let (r, p) = (m3(fv), v3(&fv[9..]));
                    let rt = r.transpose();
                    out[..9].copy_from_slice(rt.as_slice());
                    put3(&mut out[9..], &-(rt * p));
                    for &c in cols {
                        let c = c as usize;
                        let tf = tan(*f, c);
                        let (dp, w) = (v3(tf), v3(&tf[3..]));
                        put3(&mut dt[6 * c..], &(rt * (w.cross(&p) - dp)));
                        put3(&mut dt[6 * c + 3..], &-(rt * w));
                    }
                }
                Op::FrameApply => {
                    let [f, p] = refs(operands);
                    let fv = val(*f);
                    let (r, o) = (m3(fv), v3(&fv[9..]));
                    let rp = r * v3(val(*p));
                    put3(out, &(rp + o));
                    for &c in cols {
                        let c = c as usize;
                        let tf = tan(*f, c);
                        let d = v3(tf) + v3(&tf[3..]).cross(&rp) + r * v3(tan(*p, c));
                        put3(&mut dt[3 * c..], &d);
                    }
                }
                Op::Pair => {
                    let [a, b] = refs(operands);
                    out[..3].copy_from_slice(val(*a));
                    out[3..].copy_from_slice(val(*b));
                    for &c in cols {
                        let c = c as usize;
                        dt[6 * c..6 * c + 3].copy_from_slice(tan(*a, c));
                        dt[6 * c + 3..6 * c + 6].copy_from_slice(tan(*b, c));
                    }
                }
                Op::First | Op::Second => {
                    let [x] = refs(operands);
                    let o = if matches!(node.op, Op::First) { 0 } else { 3 };
                    out.copy_from_slice(&val(*x)[o..o + 3]);
                    for &c in cols {
                        let c = c as usize;
                        dt[3 * c..3 * c + 3].copy_from_slice(&tan(*x, c)[o..o + 3]);
                    }
                }
                Op::TwistRefPoint | Op::WrenchRefPoint => {
                    let [x, d] = refs(operands);
                    let twist = matches!(node.op, Op::TwistRefPoint);
                    let xv = val(*x);
                    let (a, b, dv) = (v3(xv), v3(&xv[3..]), v3(val(*d)));
                    // twist: (v + ω × d, ω); wrench: (f, m + f × d)
                    if twist {
                        put3(out, &(a + b.cross(&dv)));
                        put3(&mut out[3..], &b);
                    } else {
                        put3(out, &a);
                        put3(&mut out[3..], &(b + a.cross(&dv)));
                    }
                    for &c in cols {
                        let c = c as usize;
                        let tx = tan(*x, c);
                        let (da, db, dd) = (v3(tx), v3(&tx[3..]), v3(tan(*d, c)));
                        if twist {
                            put3(&mut dt[6 * c..], &(da + db.cross(&dv) + b.cross(&dd)));
                            put3(&mut dt[6 * c + 3..], &db);
                        } else {
                            put3(&mut dt[6 * c..], &da);
                            put3(&mut dt[6 * c + 3..], &(db + da.cross(&dv) + a.cross(&dd)));
                        }
                    }
                }
                Op::Rotate6 => {
                    let [r, x] = refs(operands);
                    let rm = m3(val(*r));
                    let xv = val(*x);
                    let (ra, rb) = (rm * v3(xv), rm * v3(&xv[3..]));
                    put3(out, &ra);
                    put3(&mut out[3..], &rb);
                    for &c in cols {
                        let c = c as usize;
                        let w = v3(tan(*r, c));
                        let tx = tan(*x, c);
                        put3(&mut dt[6 * c..], &(w.cross(&ra) + rm * v3(tx)));
                        put3(&mut dt[6 * c + 3..], &(w.cross(&rb) + rm * v3(&tx[3..])));
                    }
                }
                Op::Node(k) => {
                    let user = graph.user_node(*k);
                    let l = &user.layout;
                    for (j, a) in operands.iter().enumerate() {
                        scratch_node_values[l.input_values[j]..l.input_values[j + 1]]
                            .copy_from_slice(val(*a));
                    }
                    let (width, height) = (l.input_tangent_len(), l.output_tangent_len());
                    let jac = &mut scratch_jacobian[..width * height];
                    jac.fill(0.0);
                    user.node.eval(
                        NodeInputs::new(l, &scratch_node_values[..l.input_value_len()]),
                        NodeOutputs::new(l, out, jac),
                    );
                    // Chain rule per column: (output tangents) = J · (input tangents).
                    let x = &mut scratch_node_tangents[..width];
                    for &c in cols {
                        let c = c as usize;
                        for (j, a) in operands.iter().enumerate() {
                            x[l.input_tangents[j]..l.input_tangents[j + 1]]
                                .copy_from_slice(tan(*a, c));
                        }
                        for (r, d) in dt[c * height..(c + 1) * height].iter_mut().enumerate() {
                            *d = jac[r * width..(r + 1) * width]
                                .iter()
                                .zip(x.iter())
                                .map(|(j, x)| j * x)
                                .sum();
                        }
                    }
                }
                Op::Output(k) => {
                    let [e] = refs(operands);
                    let Op::Node(u) = graph.nodes[e.index()].op else {
                        unreachable!("an output's operand is a node evaluation")
                    };
                    let l = &graph.user_node(u).layout;
                    let k = *k as usize;
                    let (v0, t0) = (l.output_values[k], l.output_tangents[k]);
                    let height = l.output_tangent_len();
                    let (ev, et) = (voff[e.index()], toff[e.index()]);
                    out.copy_from_slice(&vlo[ev + v0..ev + v0 + out.len()]);
                    for &c in cols {
                        let c = c as usize;
                        let from = et + c * height + t0;
                        dt[c * tl..(c + 1) * tl].copy_from_slice(&tlo[from..from + tl]);
                    }
                }
                Op::MakeConstant => {
                    let [a] = refs(operands);
                    out.copy_from_slice(val(*a))
                }
                Op::InitialValue | Op::LatchOn(_) => {
                    let [a] = refs(operands);
                    if !latched[i] {
                        out.copy_from_slice(val(*a));
                        latched[i] = true;
                    }
                }
            }
        }
    }
}
