//! One control tick: check the inputs, evaluate, watch the monitors, assemble, solve.

use super::limits::MotionState;
use super::{Controller, TickError};
use crate::solver::{QpBackend, QpError, QpStatus};
use crate::task::MonitorAction;
use std::time::Instant;

/// Wall-clock time of the phases of one tick, in nanoseconds.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct TickTiming {
    /// Graph evaluation.
    pub evaluate_ns: u64,
    /// Filling H, A and the bounds.
    pub assemble_ns: u64,
    /// The QP solve.
    pub solve_ns: u64,
}

/// What a tick observed besides the velocities.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TickReport {
    /// Names of event monitors that fired.
    pub events: Vec<String>,
    /// Name of the exit monitor that fired, if any.
    pub exit: Option<String>,
    /// Phase timings.
    pub timing: TickTiming,
    /// Whether this tick got as far as evaluating the expressions. When false (a non-finite
    /// position or time, an invalid input), [`Controller::value`] still shows the last
    /// evaluated tick, which a recorder should not present as this tick's.
    pub evaluated: bool,
    /// Whether the command was rate-limited after the solve: the QP with the acceleration rows
    /// was infeasible (a hard constraint asked for a faster change than the arm accepts), so
    /// the solution without them was clamped into the acceleration limits.
    pub rate_limited: bool,
    /// Whether the fast path failed on this tick and Clarabel solved instead (see
    /// [`DefaultQp`](crate::solver::DefaultQp)), for the single QP or for any priority level.
    pub solver_fallback: bool,
    /// The largest damping `ν` of a singular direction this tick (see
    /// [`ControllerSettings::damping`](super::ControllerSettings::damping)): 0 when the task
    /// is well conditioned, and then its rows are solved undamped.
    pub damping: f64,
    /// Iterations of this tick's solves (active-set changes on the fast path).
    pub qp_iterations: u32,
    /// The variables whose command a braking or acceleration row bound this tick (it lies on
    /// an end of its box that those rows moved inside what the velocity and position limits
    /// alone allow): the acceleration limits shaped the motion, which then differs from the
    /// instantaneous response the task's rows ask for.
    pub acceleration_shaped: Vec<crate::expr::VarId>,
    /// How far the solver's answer was outside the velocity box it must meet (the largest
    /// distance the final projection moved a variable's velocity; usually the solver's
    /// tolerance, 1e-10 or less). The command itself meets the box exactly.
    pub box_projection: f64,
}

impl<B: QpBackend> Controller<B> {
    /// One control tick at time `t`: evaluate, assemble, solve. On any failure the commanded
    /// velocities are all zero and the error says why.
    pub fn tick(&mut self, t: f64) -> Result<&TickReport, TickError> {
        self.report.events.clear();
        self.report.exit = None;
        self.report.evaluated = false;
        self.report.rate_limited = false;
        self.report.solver_fallback = false;
        self.report.qp_iterations = 0;
        self.report.box_projection = 0.0;
        self.report.acceleration_shaped.clear();
        match self.tick_inner(t) {
            Ok(()) => Ok(&self.report),
            Err(e) => {
                // The robot was commanded zero: the next tick's acceleration rows start there.
                self.velocities.iter_mut().for_each(|v| *v = 0.0);
                self.x.iter_mut().for_each(|v| *v = 0.0);
                self.damping.iter_mut().for_each(|d| d.reset());
                Err(e)
            }
        }
    }

    fn tick_inner(&mut self, t: f64) -> Result<(), TickError> {
        let start = Instant::now();
        self.check_state(t)?;
        if let Some(p) = &mut self.phases {
            p.begin_tick(t);
        }
        self.eval.evaluate(self.task.graph(), t);
        self.report.evaluated = true;
        // Monitors see this tick's values whatever the solver does.
        self.watch_monitors();
        self.switch_phase(t);
        let evaluated = Instant::now();
        let dt = match self.last_time {
            Some(prev) if t > prev => t - prev,
            _ => self.period,
        };
        self.last_time = Some(t);
        self.fill_qp(dt)?;
        let assembled = Instant::now();
        if self.structure.rows() == 0 {
            // Nothing constrains the motion: the minimizer of ½ xᵀ H x is x = 0.
            self.x.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let first = self.solve_once();
            match first {
                Ok(()) => {}
                Err(e) => {
                    if !self.boxes.limits_acceleration() {
                        return Err(self.explain(e));
                    }
                    // A hard row asks for a faster change than the arm accepts: solve without
                    // the acceleration rows and rate-limit the result (as libfranka's
                    // `limitRate` does), so the command stays one the arm accepts.
                    self.boxes.write_without_acceleration(&mut self.b);
                    if let Err(e) = self.solve_once() {
                        return Err(self.explain(e));
                    }
                    self.report.rate_limited = true;
                }
            }
        }
        for group in &mut self.damping {
            group.observe(&self.x, &self.b);
        }
        let projection = self.boxes.clamp(&self.layout, &mut self.x);
        self.boxes
            .shaped(&self.layout, &self.x, &mut self.report.acceleration_shaped);
        self.report.box_projection = projection;
        self.max_box_projection = self.max_box_projection.max(projection);
        if projection > 1e-6 {
            self.report.rate_limited = true;
        }
        for (v, col) in self.velocities.iter_mut().zip(self.layout.var_columns()) {
            *v = self.x[*col];
        }
        let solved = Instant::now();
        self.report.timing = super::TickTiming {
            evaluate_ns: (evaluated - start).as_nanos() as u64,
            assemble_ns: (assembled - evaluated).as_nanos() as u64,
            solve_ns: (solved - assembled).as_nanos() as u64,
        };
        Ok(())
    }

    /// The tick error for a failed solve: an infeasible QP names the hard constraints in
    /// conflict (see `conflict.rs`).
    fn explain(&mut self, e: QpError) -> TickError {
        if let QpError::Status(status @ QpStatus::Infeasible { .. }) = e {
            let constraints = self.conflicting_hard_constraints();
            if !constraints.is_empty() {
                return TickError::InfeasibleHard {
                    constraints,
                    status,
                };
            }
        }
        e.into()
    }

    /// One solve of this tick's QP into `x`: the single weighted QP, or the strict priority
    /// levels when the task has several; the report counts iterations and fallbacks.
    fn solve_once(&mut self) -> Result<(), QpError> {
        if let Some(levels) = &mut self.levels {
            let result = levels.solve(
                &self.structure,
                &self.base_regularization,
                (&self.joint_damping, &self.joint_columns),
                super::levels::QpValues {
                    p: &self.p,
                    a: &self.a,
                    b: &self.b,
                },
                &mut self.x,
            );
            // Each level is one solve of the backend: a level's fallback counts as one.
            let info = levels.info();
            self.report.solver_fallback |= info.fallbacks > 0;
            self.report.qp_iterations += info.iterations;
            self.solver_fallbacks += u64::from(info.fallbacks);
            return result;
        }
        let result = match self.qp.solve(&self.p, &self.a, &self.b) {
            Ok(x) => {
                self.x.copy_from_slice(x);
                Ok(())
            }
            Err(e) => Err(e),
        };
        let info = self.qp.info();
        self.report.solver_fallback |= info.fallback;
        self.report.qp_iterations += info.iterations;
        if info.fallback {
            self.solver_fallbacks += 1;
        }
        result
    }

    /// Positions finite, every input valid, the clock finite.
    fn check_state(&self, t: f64) -> Result<(), TickError> {
        for (i, x) in self.eval.positions().iter().enumerate() {
            if !x.is_finite() {
                return Err(TickError::NonFinitePosition {
                    var: self.task.graph().variables()[i].name.clone(),
                    value: *x,
                });
            }
        }
        if let Some((i, reason)) = self
            .invalid_inputs
            .iter()
            .enumerate()
            .find_map(|(i, r)| r.as_ref().map(|r| (i, r)))
        {
            return Err(TickError::InvalidInput {
                input: self.task.graph().inputs()[i].name.clone(),
                reason: reason.clone(),
            });
        }
        if !t.is_finite() {
            return Err(TickError::NonFiniteTime { time: t });
        }
        Ok(())
    }

    /// Edge-triggered monitors: each fires when its value leaves its band.
    fn watch_monitors(&mut self) {
        for (k, m) in self.task.monitors().iter().enumerate() {
            // A monitor of another phase is not watched; it starts inside its band again
            // when its phase is entered.
            if self.phases.as_ref().is_some_and(|p| !p.monitor_on(k)) {
                self.monitor_inside[k] = true;
                continue;
            }
            let v = self.eval.scalar(m.expr);
            let inside = m.lower.is_none_or(|l| v >= l) && m.upper.is_none_or(|u| v <= u);
            if self.monitor_inside[k] && !inside {
                match &m.action {
                    MonitorAction::Exit => {
                        if self.report.exit.is_none() {
                            self.report.exit = Some(m.name.clone());
                        }
                    }
                    MonitorAction::Event(name) => {
                        // Values latched on this event (`tare on NAME`) are taken again at the
                        // next tick.
                        let graph = self.task.graph();
                        if let Some(e) = graph.latch_events().iter().position(|n| n == name) {
                            self.eval.relatch(graph, e);
                        }
                        if let Some(p) = &mut self.phases {
                            p.event(k, &self.task);
                        }
                        self.report.events.push(name.clone())
                    }
                }
            }
            self.monitor_inside[k] = inside;
        }
    }

    /// Takes the transition the monitors fired, if any: entering a phase evaluates the graph
    /// again at `t` (its latches were released), a transition to `stop` ends the run.
    fn switch_phase(&mut self, t: f64) {
        let Some(p) = &mut self.phases else { return };
        match p.switch(t, &self.task, &mut self.eval) {
            super::phases::Switch::None => {}
            super::phases::Switch::Entered => self.eval.evaluate(self.task.graph(), t),
            super::phases::Switch::Stop(event) => {
                if self.report.exit.is_none() {
                    self.report.exit = Some(event);
                }
            }
        }
    }

    /// Fills `P` (slack weights), `A` and `b` from this tick's evaluation. The rows of an
    /// inactive phase's constraints are written as zero (see `phases.rs`).
    fn fill_qp(&mut self, dt: f64) -> Result<(), TickError> {
        let constraints = self.task.constraints();
        let phases = self.phases.as_ref();
        for s in &self.slacks {
            if phases.is_some_and(|p| !p.constraint_on(s.constraint)) {
                self.p[s.column] = 1.0;
                continue;
            }
            let w = self.eval.scalar(s.weight);
            if !(w.is_finite() && w >= 0.0) {
                return Err(TickError::BadWeight {
                    constraint: constraints[s.constraint].name().to_string(),
                    weight: w,
                });
            }
            self.p[s.column] = w;
        }
        let tangents = self.eval.tangent_data();
        for (k, nz) in self.nz.iter().enumerate() {
            if phases.is_some_and(|p| p.nonzero_off(k)) {
                self.a[k] = 0.0;
                continue;
            }
            let v = nz.value(tangents);
            if !v.is_finite() {
                let r = &self.rows[self.nz_row[k]];
                return Err(TickError::NonFinite {
                    constraint: constraints[r.constraint].name().to_string(),
                    row: r.row,
                    what: "a Jacobian entry",
                });
            }
            self.a[k] = v;
        }
        let values = self.eval.value_data();
        for r in &self.rows {
            if phases.is_some_and(|p| !p.constraint_on(r.constraint)) {
                r.qp_rows().for_each(|q| self.b[q] = 0.0);
                continue;
            }
            r.fill_b(values, tangents, &mut self.b)
                .map_err(|fault| TickError::NonFinite {
                    constraint: constraints[r.constraint].name().to_string(),
                    row: r.row,
                    what: fault.what(),
                })?;
        }
        self.damp(phases.is_some(), dt);
        let positions = self.eval.positions();
        let state = MotionState {
            positions,
            previous: &self.velocities,
            dt,
        };
        self.boxes
            .fill_b(&state, &mut self.b)
            .map_err(|e| TickError::InfeasibleBounds {
                var: self.task.graph().variables()[e.var.index()].name.clone(),
                lower: e.lower,
                upper: e.upper,
                position: positions[e.var.index()],
            })
    }
}

impl<B: QpBackend> Controller<B> {
    /// The singularity-robust damping of this tick (`damping.rs`): each group's joint damping
    /// from its demands before they are filtered (into the joint columns of `P` for the single
    /// QP; the levels add their own), then the filter of its demands. Needs this tick's slack
    /// weights in `P`, `A` and the rows' `b`.
    fn damp(&mut self, phased: bool, dt: f64) {
        self.report.damping = 0.0;
        let phases = self.phases.as_ref().filter(|_| phased);
        for (g, group) in self.damping.iter_mut().enumerate() {
            let joint = group.joint_damping(&self.rows, &self.p, &self.b, dt);
            self.joint_damping[g] = joint;
            let nu = group.filter(&self.a, &self.p, &mut self.b, |c| {
                phases.is_none_or(|p| p.constraint_on(c))
            });
            self.report.damping = self.report.damping.max(nu).max(joint);
        }
        if self.levels.is_none() {
            let extra = self.joint_damping.first().copied().unwrap_or(0.0);
            if extra != self.joint_damping_in_p {
                for &c in &self.joint_columns {
                    self.p[c] = self.base_regularization[c] + extra;
                }
                self.joint_damping_in_p = extra;
            }
        }
    }
}
