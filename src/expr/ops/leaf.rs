//! The leaves of a graph: constants, variables, time and input channels. Their builders,
//! the columns their derivatives occupy, the input channels' storage and the evaluation of
//! an input (constants are written at construction, variables and time before each pass).

use super::Op;
use crate::expr::eval::{InputError, Operands};
use crate::expr::graph::{
    bits, AnyExpr, ExprGraph, Frame, InputId, InputInfo, Rotation, Scalar, VarId, VarInfo, Vector,
};
use crate::expr::value::{Type, Value};
use nalgebra::Vector3;

impl ExprGraph {
    /// Declares a variable and returns its column and its expression.
    pub fn add_variable(&mut self, info: VarInfo) -> (VarId, Scalar) {
        let var = VarId(self.variables.len() as u32);
        self.variables.push(info);
        let id = self.push(Op::Var(var), Type::Scalar, &[]);
        self.var_nodes.push(id);
        (var, Scalar(id))
    }

    /// The task's variables, in column order.
    pub fn variables(&self) -> &[VarInfo] {
        &self.variables
    }

    /// Mutable access to a variable's declaration.
    pub fn variable_info_mut(&mut self, v: VarId) -> &mut VarInfo {
        &mut self.variables[v.index()]
    }

    /// The expression of a declared variable.
    pub fn variable(&self, v: VarId) -> Scalar {
        Scalar(self.var_nodes[v.index()])
    }

    /// Finds a variable by name.
    pub fn find_variable(&self, name: &str) -> Option<VarId> {
        self.variables
            .iter()
            .position(|v| v.name == name)
            .map(|i| VarId(i as u32))
    }

    /// The time variable t.
    pub fn time(&mut self) -> Scalar {
        self.s(Op::Time, &[])
    }

    /// A scalar constant.
    pub fn constant(&mut self, v: f64) -> Scalar {
        self.s(Op::Const(bits(&[v])), &[])
    }

    /// A constant of any type.
    pub fn constant_value(&mut self, v: &Value) -> AnyExpr {
        let id = self.push(Op::Const(bits(&v.to_flat())), v.ty(), &[]);
        AnyExpr::from_id(v.ty(), id)
    }

    /// A constant vector.
    pub fn const_vector(&mut self, v: Vector3<f64>) -> Vector {
        Vector(self.push(Op::Const(bits(v.as_slice())), Type::Vector, &[]))
    }

    /// A constant rotation matrix (not checked for orthonormality).
    pub fn const_rotation(&mut self, r: nalgebra::Matrix3<f64>) -> Rotation {
        Rotation(self.push(Op::Const(bits(r.as_slice())), Type::Rotation, &[]))
    }

    /// A constant frame.
    pub fn const_frame(&mut self, iso: &nalgebra::Isometry3<f64>) -> Frame {
        let v = Value::Frame {
            rotation: *iso.rotation.to_rotation_matrix().matrix(),
            origin: iso.translation.vector,
        };
        Frame(self.push(Op::Const(bits(&v.to_flat())), Type::Frame, &[]))
    }

    /// An input channel with no Jacobian (a measurement or a reference streamed in).
    pub fn input(&mut self, name: &str, default: Value) -> (InputId, AnyExpr) {
        self.input_with_jacobian(name, default, &[], false)
    }

    /// An input channel whose Jacobian with respect to `vars` (and time derivative, if
    /// `time`) is set from outside each tick.
    pub fn input_with_jacobian(
        &mut self,
        name: &str,
        default: Value,
        vars: &[VarId],
        time: bool,
    ) -> (InputId, AnyExpr) {
        let input = InputId(self.inputs.len() as u32);
        let ty = default.ty();
        let node = self.push(Op::Input(input), ty, &[]);
        self.inputs.push(InputInfo {
            name: name.to_string(),
            default,
            node,
            jacobian_vars: vars.to_vec(),
            has_time_derivative: time,
        });
        (input, AnyExpr::from_id(ty, node))
    }

    /// The declared input channels.
    pub fn inputs(&self) -> &[InputInfo] {
        &self.inputs
    }
}

/// The columns a leaf's derivatives occupy, sorted and without duplicates, into `cols`:
/// its variable's, time's (column `nvars`), or those an input declares. False for the
/// operations, whose columns are their differentiated operands'.
pub(crate) fn columns(op: &Op, graph: &ExprGraph, nvars: usize, cols: &mut Vec<u32>) -> bool {
    cols.clear();
    match op {
        Op::Var(v) => cols.push(v.0),
        Op::Time => cols.push(nvars as u32),
        Op::Input(k) => {
            let info = &graph.inputs[k.index()];
            cols.extend(info.jacobian_vars.iter().map(|v| v.0));
            if info.has_time_derivative {
                cols.push(nvars as u32);
            }
            cols.sort_unstable();
            cols.dedup();
        }
        _ => return false,
    }
    true
}

/// The input channels' values and Jacobians, as last set from outside.
#[derive(Clone, Debug)]
pub(crate) struct InputStore {
    voff: Vec<usize>,
    values: Vec<f64>,
    toff: Vec<usize>,
    /// Each channel's `tangent_len × columns` Jacobian, column-major.
    tangents: Vec<f64>,
    ncols: usize,
}

impl InputStore {
    /// Every channel of `graph` at its default value, with a zero Jacobian.
    pub(crate) fn new(graph: &ExprGraph, ncols: usize) -> InputStore {
        let (mut voff, mut toff) = (Vec::new(), Vec::new());
        let (mut iv, mut it) = (0, 0);
        for info in &graph.inputs {
            voff.push(iv);
            toff.push(it);
            iv += info.default.ty().value_len();
            it += info.default.ty().tangent_len() * ncols;
        }
        let mut store = InputStore {
            voff,
            values: vec![0.0; iv],
            toff,
            tangents: vec![0.0; it],
            ncols,
        };
        for (k, info) in graph.inputs.iter().enumerate() {
            info.default.write_to(&mut store.values[store.voff[k]..]);
        }
        store
    }

    /// Sets a channel's value.
    pub(crate) fn set(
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
        let o = self.voff[id.index()];
        value.write_to(&mut self.values[o..]);
        Ok(())
    }

    /// Sets a channel's Jacobian.
    pub(crate) fn set_jacobian(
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
        let o = self.toff[id.index()];
        self.tangents[o..o + expected].copy_from_slice(jacobian);
        Ok(())
    }

    /// Evaluates the node reading channel `k`: its value into `out`, its derivatives for
    /// the columns it declares into `dt`.
    #[inline(always)]
    pub(crate) fn eval(&self, k: InputId, arg: &Operands<'_>, out: &mut [f64], dt: &mut [f64]) {
        let k = k.index();
        let n = out.len();
        let tl = arg.tangent_len();
        out.copy_from_slice(&self.values[self.voff[k]..self.voff[k] + n]);
        arg.each_slot(|at, _| {
            let o = self.toff[k] + at.col * tl;
            dt[at.slot * tl..(at.slot + 1) * tl].copy_from_slice(&self.tangents[o..o + tl]);
        });
    }
}
