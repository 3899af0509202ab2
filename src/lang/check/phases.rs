//! Phases: `phase NAME { ... }` bodies, `transition FROM -> TO when ... | on EVENT`,
//! `initial phase NAME`, and the checks of the phase machine as a whole (unknown, duplicate
//! and unreachable phases, phases without an exit, constraint names clashing across phases,
//! transitions that can never fire).
//!
//! A phase body is checked where it stands, like the rest of the file, with its `let`s local
//! to it. Transitions are checked once the whole file is read, so they may come before or
//! after the phases they join. A `when` transition becomes a monitor of its `from` phase,
//! named `from->to`, raising the event of that name; every transition fires on an event.

use super::*;
use crate::task::{Phase, PhaseTarget, Phases, Transition};

/// The name of the transition target that ends the run.
const STOP: &str = "stop";

/// A phase as declared.
pub(super) struct PhaseDecl {
    name: Ident,
    is_final: bool,
    constraints: Vec<usize>,
    monitors: Vec<usize>,
    outputs: Vec<usize>,
}

/// A transition as declared, checked at the end.
pub(super) struct TransitionDecl {
    from: Ident,
    to: Ident,
    trigger: TransitionTrigger,
    span: Span,
}

/// What the checker collects about phases while reading the file.
#[derive(Default)]
pub(super) struct PhaseState {
    /// The phase whose body is being checked.
    pub(super) current: Option<usize>,
    decls: Vec<PhaseDecl>,
    transitions: Vec<TransitionDecl>,
    initial: Option<Ident>,
    /// A phase name was declared twice (the machine is then not checked further).
    duplicate: bool,
    /// Each constraint name with the phase it is declared in (`None`: common) and its span.
    constraint_names: HashMap<String, (Option<usize>, Span)>,
}

impl Checker<'_> {
    /// `[final] phase name { body }`.
    pub(super) fn phase_decl(&mut self, name: &Ident, final_span: Option<Span>, body: &[Stmt]) {
        if let Some(outer) = self.phases.current {
            // The grammar keeps phases at the top level; this guards the elaboration.
            let outer = self.phases.decls[outer].name.name.clone();
            self.err(Diagnostic::new(
                Code::Phase,
                format!("phase '{}' inside phase '{outer}'", name.name),
                name.span,
                "phases do not nest",
            ));
            return;
        }
        if name.name == STOP {
            self.err(
                Diagnostic::new(
                    Code::Reserved,
                    "a phase cannot be called 'stop'",
                    name.span,
                    "`-> stop` ends the run",
                )
                .with_help("choose another name"),
            );
        }
        if let Some(prev) = self.phases.decls.iter().find(|d| d.name.name == name.name) {
            self.phases.duplicate = true;
            let line = self.line_of(prev.name.span);
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    format!("phase '{}' is defined twice", name.name),
                    name.span,
                    "defined again here",
                )
                .with_note(format!("first defined on line {line}"))
                .with_help("merge the two bodies, or give the second phase another name"),
            );
        }
        let index = self.phases.decls.len();
        // Declared before its body, so that the body's diagnostics can name it.
        self.phases.decls.push(PhaseDecl {
            name: name.clone(),
            is_final: final_span.is_some(),
            constraints: Vec::new(),
            monitors: Vec::new(),
            outputs: Vec::new(),
        });
        let (c0, m0, o0) = (
            self.b.constraints.len(),
            self.b.monitors.len(),
            self.b.outputs.len(),
        );
        self.phases.current = Some(index);
        let mut locals = Vec::new();
        for s in body {
            let local = match &s.kind {
                StmtKind::Let { name, .. } | StmtKind::Function { name, .. } => {
                    (!self.env.contains_key(&name.name)).then(|| name.name.clone())
                }
                _ => None,
            };
            self.stmt(s);
            locals.extend(local);
        }
        self.phases.current = None;
        // A phase's lets are its own: the next phase may use the same names.
        for n in locals {
            self.env.remove(&n);
        }
        let d = &mut self.phases.decls[index];
        d.constraints = (c0..self.b.constraints.len()).collect();
        d.monitors = (m0..self.b.monitors.len()).collect();
        d.outputs = (o0..self.b.outputs.len()).collect();
    }

    /// A constraint name: unique in the task, with the phases named when the clash is across
    /// phases (every constraint, whatever its phase, is one row block of the one QP, and the
    /// trace and the errors name it).
    pub(super) fn constraint_name(&mut self, name: &Ident) {
        let here = self.phases.current;
        let Some(&(there, prev)) = self.phases.constraint_names.get(&name.name) else {
            self.phases
                .constraint_names
                .insert(name.name.clone(), (here, name.span));
            return;
        };
        let line = self.line_of(prev);
        let phase_name = |p: Option<usize>, decls: &[PhaseDecl]| match p {
            Some(i) if i < decls.len() => format!("phase '{}'", decls[i].name.name),
            Some(_) => "this phase".to_string(),
            None => "the common part (outside every phase)".to_string(),
        };
        let d = if here != there {
            let a = phase_name(there, &self.phases.decls);
            let b = phase_name(here, &self.phases.decls);
            Diagnostic::new(
                Code::Duplicate,
                format!(
                    "constraint '{}' is declared in {a} and again in {b}",
                    name.name
                ),
                name.span,
                "the same name in another phase",
            )
            .with_note(format!(
                "first declared on line {line}; constraint names are shared by all phases"
            ))
            .with_help(match here.filter(|i| *i < self.phases.decls.len()) {
                Some(i) => format!(
                    "rename it, e.g. '{}_{}'",
                    self.phases.decls[i].name.name, name.name
                ),
                None => "rename one of them".to_string(),
            })
        } else {
            Diagnostic::new(
                Code::Duplicate,
                format!("constraint '{}' is defined twice", name.name),
                name.span,
                "defined again here",
            )
            .with_note(format!("first defined on line {line}"))
        };
        self.err(d);
    }

    /// `transition from -> to ...`, checked at the end of the file.
    pub(super) fn transition_decl(
        &mut self,
        span: Span,
        from: &Ident,
        to: &Ident,
        trigger: &TransitionTrigger,
    ) {
        self.phases.transitions.push(TransitionDecl {
            from: from.clone(),
            to: to.clone(),
            trigger: trigger.clone(),
            span,
        });
    }

    /// `initial phase name`.
    pub(super) fn initial_phase_decl(&mut self, span: Span, name: &Ident) {
        if let Some(prev) = &self.phases.initial {
            let line = self.line_of(prev.span);
            self.err(
                Diagnostic::new(
                    Code::Duplicate,
                    "the initial phase is given twice",
                    span,
                    "again here",
                )
                .with_note(format!("first given on line {line}")),
            );
            return;
        }
        self.phases.initial = Some(name.clone());
    }

    fn phase_index(&self, name: &str) -> Option<usize> {
        self.phases.decls.iter().position(|d| d.name.name == name)
    }

    /// An unknown phase name, with the closest declared one.
    fn unknown_phase(&mut self, id: &Ident, allow_stop: bool) {
        let names: Vec<String> = self
            .phases
            .decls
            .iter()
            .map(|d| d.name.name.clone())
            .collect();
        let candidates: Vec<&str> = names
            .iter()
            .map(String::as_str)
            .chain(allow_stop.then_some(STOP))
            .collect();
        let mut d = Diagnostic::new(
            Code::Phase,
            format!("unknown phase '{}'", id.name),
            id.span,
            "no phase of this name",
        )
        .with_help_opt(did_you_mean(&id.name, candidates));
        d = if self.phases.decls.is_empty() {
            d.with_note("the task declares no `phase`")
        } else if allow_stop {
            d.with_note(format!("phases: {}; `stop` ends the run", names.join(", ")))
        } else {
            d.with_note(format!("phases: {}", names.join(", ")))
        };
        self.err(d);
    }

    /// Checks the transitions and the phase machine; returns the phases for the task, or
    /// `None` when the task has none (or they have errors, already reported).
    pub(super) fn finish_phases(&mut self) -> Option<Phases> {
        let transitions = std::mem::take(&mut self.phases.transitions);
        if self.phases.decls.is_empty() {
            for t in &transitions {
                self.unknown_phase(&t.from, false);
            }
            if let Some(i) = self.phases.initial.clone() {
                self.unknown_phase(&i, false);
            }
            return None;
        }
        let errors_before = self.diags.len();
        let initial = match self.phases.initial.clone() {
            None => Some(0),
            Some(i) => {
                let p = self.phase_index(&i.name);
                if p.is_none() {
                    self.unknown_phase(&i, false);
                }
                p
            }
        };
        let mut out = Vec::new();
        for t in &transitions {
            let from = self.phase_index(&t.from.name);
            if from.is_none() {
                self.unknown_phase(&t.from, false);
            }
            let to = if t.to.name == STOP {
                Some(PhaseTarget::Stop)
            } else {
                let p = self.phase_index(&t.to.name).map(PhaseTarget::Phase);
                if p.is_none() {
                    self.unknown_phase(&t.to, true);
                }
                p
            };
            let event = self.transition_event(t, from);
            if let (Some(from), Some(to), Some(event)) = (from, to, event) {
                out.push((Transition { from, to, event }, t.span));
            }
        }
        if self.diags.len() > errors_before || self.phases.duplicate {
            return None;
        }
        let initial = initial?;
        self.check_machine(initial, &out);
        let phases = self
            .phases
            .decls
            .iter()
            .map(|d| Phase {
                name: d.name.name.clone(),
                constraints: d.constraints.clone(),
                monitors: d.monitors.clone(),
                outputs: d.outputs.clone(),
                is_final: d.is_final,
            })
            .collect();
        Some(Phases {
            phases,
            transitions: out.into_iter().map(|(t, _)| t).collect(),
            initial,
        })
    }

    /// The event a transition fires on: a new monitor of its `from` phase for `when`, a
    /// monitor event that can be raised while `from` is active for `on`.
    fn transition_event(&mut self, t: &TransitionDecl, from: Option<usize>) -> Option<String> {
        match &t.trigger {
            TransitionTrigger::When { expr, cond } => {
                let base = format!("{}->{}", t.from.name, t.to.name);
                let mut name = base.clone();
                let mut k = 1;
                while self.monitor_names.contains_key(&name) {
                    k += 1;
                    name = format!("{base}#{k}");
                }
                self.monitor_names.insert(name.clone(), t.span);
                let id = Ident {
                    name: name.clone(),
                    span: t.from.span.join(t.to.span),
                };
                let before = self.b.monitors.len();
                // The condition is watched in `from`: its `initial_value`s latch on entry.
                self.phases.current = from;
                let ok = self.monitor_decl(&id, expr, cond, &MonitorActionAst::Event(None));
                self.phases.current = None;
                ok.ok()?;
                if let Some(f) = from {
                    self.phases.decls[f].monitors.push(before);
                }
                Some(name)
            }
            TransitionTrigger::On(event) => {
                let raisers: Vec<usize> = (0..self.b.monitors.len())
                    .filter(|&k| {
                        matches!(&self.b.monitors[k].action,
                            MonitorAction::Event(e) if *e == event.name)
                    })
                    .collect();
                if raisers.is_empty() {
                    let events: Vec<String> = self
                        .b
                        .monitors
                        .iter()
                        .filter_map(|m| match &m.action {
                            MonitorAction::Event(e) => Some(e.clone()),
                            MonitorAction::Exit => None,
                        })
                        .collect();
                    let mut d = Diagnostic::new(
                        Code::Phase,
                        format!("no monitor raises the event '{}'", event.name),
                        event.span,
                        "unknown event",
                    )
                    .with_help_opt(did_you_mean(&event.name, events.iter().map(String::as_str)));
                    if events.is_empty() {
                        d = d.with_help(format!(
                            "declare `monitor {0}: ... => event` or write the condition: \
                             `transition {1} -> {2} when ...`",
                            event.name, t.from.name, t.to.name
                        ));
                    }
                    self.err(d);
                    return None;
                }
                let from = from?;
                let owner = |k: usize, decls: &[PhaseDecl]| {
                    decls.iter().position(|d| d.monitors.contains(&k))
                };
                let live = raisers
                    .iter()
                    .any(|&k| owner(k, &self.phases.decls).is_none_or(|p| p == from));
                if !live {
                    let p = owner(raisers[0], &self.phases.decls).unwrap_or(0);
                    let other = self.phases.decls[p].name.name.clone();
                    self.err(
                        Diagnostic::new(
                            Code::Phase,
                            format!(
                                "the transition from '{}' can never fire: event '{}' is raised \
                                 only in phase '{other}'",
                                t.from.name, event.name
                            ),
                            event.span,
                            "never raised while this transition is watched",
                        )
                        .with_help(format!(
                            "move the monitor out of phase '{other}' (common monitors are \
                             watched in every phase), or into phase '{}'",
                            t.from.name
                        )),
                    );
                    return None;
                }
                Some(event.name.clone())
            }
        }
    }

    /// Every phase reachable from the initial one, and every phase but a final one has a way
    /// out (a transition or an exit monitor of its own).
    fn check_machine(&mut self, initial: usize, transitions: &[(Transition, Span)]) {
        let n = self.phases.decls.len();
        let mut reached = vec![false; n];
        reached[initial] = true;
        let mut stack = vec![initial];
        while let Some(p) = stack.pop() {
            for (t, _) in transitions.iter().filter(|(t, _)| t.from == p) {
                if let PhaseTarget::Phase(q) = t.to {
                    if !std::mem::replace(&mut reached[q], true) {
                        stack.push(q);
                    }
                }
            }
        }
        let initial_name = self.phases.decls[initial].name.name.clone();
        for (p, &is_reached) in reached.iter().enumerate() {
            let name = self.phases.decls[p].name.clone();
            if !is_reached {
                let entering: Vec<String> = transitions
                    .iter()
                    .filter(|(t, _)| t.to == PhaseTarget::Phase(p))
                    .map(|(t, _)| format!("'{}'", self.phases.decls[t.from].name.name))
                    .collect();
                let note = if entering.is_empty() {
                    "no transition enters it".to_string()
                } else {
                    format!(
                        "it is entered only from {}, which cannot be reached either",
                        entering.join(", ")
                    )
                };
                self.err(
                    Diagnostic::new(
                        Code::Phase,
                        format!("phase '{}' is unreachable", name.name),
                        name.span,
                        format!("never entered from the initial phase '{initial_name}'"),
                    )
                    .with_note(note)
                    .with_help(format!(
                        "add a transition into it, e.g. `transition {initial_name} -> {} when ...`",
                        name.name
                    )),
                );
                continue;
            }
            let d = &self.phases.decls[p];
            let has_transition = transitions.iter().any(|(t, _)| t.from == p);
            let has_exit = d
                .monitors
                .iter()
                .any(|&k| self.b.monitors[k].action == MonitorAction::Exit);
            if !(d.is_final || has_transition || has_exit) {
                self.err(
                    Diagnostic::new(
                        Code::Phase,
                        format!("phase '{}' has no exit", name.name),
                        name.span,
                        "no transition leaves this phase",
                    )
                    .with_help(format!(
                        "add `transition {0} -> <phase or stop> when ...`, a monitor `=> exit` in \
                         it, or mark it `final phase {0}` to hold it until the run's duration ends",
                        name.name
                    )),
                );
            }
        }
    }
}
