//! Phases: named sets of constraints, monitors and outputs active one at a time, and the
//! transitions between them (the task-switching state machine eTaSL leaves to rFSM).
//!
//! A constraint, monitor or output that belongs to no phase is common: active in every phase.
//! A transition fires on a monitor event while its `from` phase is active and enters its
//! target phase, or ends the run. Checked by [`Task::set_phases`](super::Task::set_phases).

/// Name of the latch event fired on every phase entry: `initial_value` written inside a phase
/// and `phase_time` latch on it (see [`crate::expr::ExprGraph::latched_on`]). It contains a
/// space, so no monitor event (an identifier) can have it.
pub const PHASE_ENTRY_EVENT: &str = "phase entry";

/// One phase and what it activates, as indices into the task's constraints, monitors and
/// outputs.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Phase {
    /// Name.
    pub name: String,
    /// Constraints active only in this phase.
    pub constraints: Vec<usize>,
    /// Monitors watched only in this phase.
    pub monitors: Vec<usize>,
    /// Outputs recorded only in this phase (empty cells otherwise).
    pub outputs: Vec<usize>,
    /// A final phase may have no way out: the run then ends with its duration.
    pub is_final: bool,
}

/// Where a transition leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PhaseTarget {
    /// Enter the phase at this index.
    Phase(usize),
    /// End the run (like an exit monitor).
    Stop,
}

/// A transition: while `from` is active, the monitor event `event` fires it.
#[derive(Clone, Debug, PartialEq)]
pub struct Transition {
    /// The phase it leaves (index).
    pub from: usize,
    /// Where it leads.
    pub to: PhaseTarget,
    /// The monitor event that fires it.
    pub event: String,
}

/// The phases of a task, their transitions and the phase the run starts in.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Phases {
    /// The phases, in declaration order (the trace and the summary use these names).
    pub phases: Vec<Phase>,
    /// The transitions, in declaration order: when several fire on one tick, the first wins.
    pub transitions: Vec<Transition>,
    /// Index of the initial phase.
    pub initial: usize,
}

impl Phases {
    /// The phase each constraint belongs to (`None`: common), for `constraints` constraints.
    pub(crate) fn constraint_owner(&self, constraints: usize) -> Vec<Option<usize>> {
        owners(constraints, self.phases.iter().map(|p| &p.constraints))
    }

    /// The phase each monitor belongs to (`None`: common).
    pub(crate) fn monitor_owner(&self, monitors: usize) -> Vec<Option<usize>> {
        owners(monitors, self.phases.iter().map(|p| &p.monitors))
    }

    /// The phase each output belongs to (`None`: common).
    pub(crate) fn output_owner(&self, outputs: usize) -> Vec<Option<usize>> {
        owners(outputs, self.phases.iter().map(|p| &p.outputs))
    }
}

fn owners<'a>(n: usize, lists: impl Iterator<Item = &'a Vec<usize>>) -> Vec<Option<usize>> {
    let mut owner = vec![None; n];
    for (p, list) in lists.enumerate() {
        for &i in list {
            if i < n {
                owner[i] = Some(p);
            }
        }
    }
    owner
}
