//! Phases in the controller: which constraints, monitors and outputs take part in a tick, and
//! the switch from one phase to the next.
//!
//! The union of every phase's constraints is compiled once, into one QP structure. A
//! constraint of an inactive phase keeps its rows, with their Jacobian entries and right-hand
//! sides written as zero: an equality row reads `0 = 0`, an inequality `0 ≤ 0`, and a soft
//! row's slack is held at zero by `−ε = 0` (its weight is kept positive so the objective stays
//! strictly convex in ε). Both backends skip such rows (the active-set path drops zero rows
//! that hold). This keeps the sparsity pattern, the backend's buffers and its warm start
//! valid across a switch, so a tick allocates nothing and a switch costs no recompilation;
//! per-phase compiled QPs would each need their own backend and would lose the warm start
//! exactly when the active set changes most.
//!
//! A switch happens inside the tick whose monitors fire it: the graph is evaluated again at
//! the same time after the phase's latches (`initial_value` in a phase, `phase_time`) are
//! released, so the new phase's rows already drive that tick's command. The command stays
//! continuous: the acceleration rows bound `|q̇ₖ − q̇ₖ₋₁|` by `a_max · dt` whatever rows are
//! active, and when they cannot be met the command is rate-limited (see `tick.rs`).

use super::assembly::Nz;
use super::rows::Row;
use crate::task::{MonitorAction, PhaseTarget, Task, PHASE_ENTRY_EVENT};

/// The phase machine of a compiled task.
#[derive(Debug)]
pub(crate) struct PhaseMachine {
    /// Index of the active phase.
    active: usize,
    /// Time the active phase was entered (`None` before the first tick).
    entered_at: Option<f64>,
    /// Per phase, whether each constraint takes part.
    constraint_on: Vec<Vec<bool>>,
    /// Per phase, whether each monitor is watched.
    monitor_on: Vec<Vec<bool>>,
    /// Per phase, whether each output is recorded.
    output_on: Vec<Vec<bool>>,
    /// Per monitor, the transitions its event fires.
    fires: Vec<Vec<usize>>,
    /// The constraint of each nonzero of `A` whose value comes from the evaluator (`None`
    /// for slack coefficients and box rows, which stay).
    nz_constraint: Vec<Option<usize>>,
    /// Index of [`PHASE_ENTRY_EVENT`] in the graph's latch events, if anything latches on it.
    latch_event: Option<usize>,
    /// The transition fired this tick, the first declared if several.
    pending: Option<usize>,
}

/// What a switch did, for the tick.
pub(crate) enum Switch {
    /// No transition fired.
    None,
    /// A new phase was entered: the graph must be evaluated again.
    Entered,
    /// A transition to `stop` fired, on this event.
    Stop(String),
}

impl PhaseMachine {
    /// The machine of `task` (`None` without phases), for the compiled `rows` and nonzeros.
    pub(crate) fn new(task: &Task, rows: &[Row], nz: &[Nz], nz_row: &[usize]) -> Option<Self> {
        let phases = task.phases()?;
        let mask = |n: usize, owner: Vec<Option<usize>>| -> Vec<Vec<bool>> {
            (0..phases.phases.len())
                .map(|p| (0..n).map(|i| owner[i].is_none_or(|o| o == p)).collect())
                .collect()
        };
        let nc = task.constraints().len();
        let nm = task.monitors().len();
        let no = task.outputs().len();
        let fires = task
            .monitors()
            .iter()
            .map(|m| match &m.action {
                MonitorAction::Event(e) => (0..phases.transitions.len())
                    .filter(|&t| phases.transitions[t].event == *e)
                    .collect(),
                MonitorAction::Exit => Vec::new(),
            })
            .collect();
        let nz_constraint = nz
            .iter()
            .zip(nz_row)
            .map(|(n, &r)| match n {
                Nz::Tangent(..) if r != usize::MAX => Some(rows[r].constraint),
                _ => None,
            })
            .collect();
        Some(PhaseMachine {
            active: phases.initial,
            entered_at: None,
            constraint_on: mask(nc, phases.constraint_owner(nc)),
            monitor_on: mask(nm, phases.monitor_owner(nm)),
            output_on: mask(no, phases.output_owner(no)),
            fires,
            nz_constraint,
            latch_event: task
                .graph()
                .latch_events()
                .iter()
                .position(|e| e == PHASE_ENTRY_EVENT),
            pending: None,
        })
    }

    /// The active phase.
    pub(crate) fn active(&self) -> usize {
        self.active
    }

    /// Time the active phase was entered.
    pub(crate) fn entered_at(&self) -> Option<f64> {
        self.entered_at
    }

    /// Whether constraint `c` takes part in the active phase.
    pub(crate) fn constraint_on(&self, c: usize) -> bool {
        self.constraint_on[self.active][c]
    }

    /// Whether monitor `m` is watched in the active phase.
    pub(crate) fn monitor_on(&self, m: usize) -> bool {
        self.monitor_on[self.active][m]
    }

    /// Whether output `o` is recorded in the active phase.
    pub(crate) fn output_on(&self, o: usize) -> bool {
        self.output_on[self.active][o]
    }

    /// Whether nonzero `k` of `A` belongs to a constraint of an inactive phase.
    #[inline]
    pub(crate) fn nonzero_off(&self, k: usize) -> bool {
        self.nz_constraint[k].is_some_and(|c| !self.constraint_on[self.active][c])
    }

    /// Called at the start of a tick at time `t`.
    pub(crate) fn begin_tick(&mut self, t: f64) {
        self.pending = None;
        if self.entered_at.is_none() {
            self.entered_at = Some(t);
        }
    }

    /// Monitor `m` raised its event this tick.
    pub(crate) fn event(&mut self, m: usize, task: &Task) {
        let Some(phases) = task.phases() else { return };
        for &t in &self.fires[m] {
            if phases.transitions[t].from == self.active && self.pending.is_none_or(|p| t < p) {
                self.pending = Some(t);
            }
        }
    }

    /// Takes the transition fired this tick, if any, at time `t`. On entering a phase the
    /// values latched on phase entry are released (the caller evaluates again).
    pub(crate) fn switch(
        &mut self,
        t: f64,
        task: &Task,
        eval: &mut crate::expr::Evaluator,
    ) -> Switch {
        let (Some(k), Some(phases)) = (self.pending.take(), task.phases()) else {
            return Switch::None;
        };
        let tr = &phases.transitions[k];
        match tr.to {
            PhaseTarget::Stop => Switch::Stop(tr.event.clone()),
            PhaseTarget::Phase(p) => {
                self.active = p;
                self.entered_at = Some(t);
                if let Some(e) = self.latch_event {
                    eval.relatch(task.graph(), e);
                }
                Switch::Entered
            }
        }
    }

    /// Back to the initial phase, as before the first tick.
    pub(crate) fn reset(&mut self, task: &Task) {
        if let Some(p) = task.phases() {
            self.active = p.initial;
        }
        self.entered_at = None;
        self.pending = None;
    }
}
