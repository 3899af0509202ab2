//! One control tick (evaluate + assemble + solve), on both QP solvers side by side:
//!
//! * `panda/*`: a 7-DOF arm with a 6-D pose constraint, joint position and velocity limits,
//!   and a posture regularization. The arm is the Franka Emika Panda of `urdf/panda.urdf`
//!   (published kinematic parameters and limits), its tool frame built from the URDF as
//!   expressions.
//! * `chain14_soft{N}/*`: a 14-joint chain with N soft rows (positions of points on its links,
//!   then posture rows) and joint limits; N = 25, 50, 100 gives the cost per soft row.
//!
//! * `panda_levels2/*`, `panda_levels3/*`: the Panda rows at 2 and 3 strict priority levels
//!   (the lexicographic solver, whichever backend is named).
//!
//! Run with `cargo bench --bench tick -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use std::hint::black_box;
use tasl::control::Controller;
use tasl::expr::{ExprGraph, VarInfo, VarKind};
use tasl::solver::SolverKind;
use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};

#[path = "common/panda.rs"]
mod panda;
use panda::{panda_task, panda_task_with_levels, run_redundancy, settings, Q0};

/// A 14-joint chain (alternating z and y axes, 0.1 m links) with `rows` soft rows: the x, y, z
/// of the link origins and of points 5 cm along each link towards fixed targets, then
/// posture rows, cycling until `rows` are made.
fn chain_task(rows: usize) -> Task {
    let mut g = ExprGraph::new();
    let mut frames = Vec::new();
    let mut qs = Vec::new();
    let mut frame = None;
    for i in 0..14 {
        let mut info = VarInfo::new(format!("q{i}"), VarKind::Joint, 0.2 + 0.05 * i as f64);
        info.position_limits = Some((-2.8, 2.8));
        info.velocity_limit = Some(2.0);
        let (_, q) = g.add_variable(info);
        qs.push(q);
        let axis = if i % 2 == 0 {
            Vector3::z()
        } else {
            Vector3::y()
        };
        let r = g.rot_axis_const(axis, q);
        let zero = g.const_vector(Vector3::zeros());
        let joint = g.frame(r, zero);
        let link = g.const_frame(&Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.1),
            UnitQuaternion::identity(),
        ));
        let step = g.frame_compose(joint, link);
        let f = match frame {
            None => step,
            Some(prev) => g.frame_compose(prev, step),
        };
        frames.push(f);
        frame = Some(f);
    }
    let mut exprs = Vec::new();
    let offset = g.const_vector(Vector3::new(0.05, 0.0, 0.0));
    for (k, f) in frames.iter().enumerate() {
        let o = g.frame_origin(*f);
        let p = g.frame_apply(*f, offset);
        for v in [o, p] {
            for axis in 0..3 {
                let c = g.coord(v, axis);
                let t = g.constant(0.02 * (k as f64) * if axis == 1 { 1.0 } else { 0.5 });
                exprs.push(g.sub(c, t));
            }
        }
    }
    for (i, q) in qs.iter().enumerate() {
        let rest = g.constant(0.1 * i as f64);
        exprs.push(g.sub(*q, rest));
    }
    let w = g.constant(1.0);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    for (i, e) in exprs.into_iter().cycle().take(rows).enumerate() {
        let c = Constraint::error(
            format!("row{i}"),
            e.into(),
            2.0,
            Target::Zero,
            Priority::Soft,
            w,
        );
        task.add_constraint(c.unwrap()).unwrap();
    }
    task
}

/// Ticks along a trajectory, restarting from `q0` every 2000 ticks (before it converges).
fn bench_task(c: &mut Criterion, name: &str, task: &Task, q0: &[f64]) {
    let mut group = c.benchmark_group(name);
    for solver in [SolverKind::Fast, SolverKind::Clarabel] {
        let mut ctl = Controller::new(task.clone(), &settings(solver)).unwrap();
        let dt = 1e-3;
        let mut k = 0u64;
        ctl.tick(0.0).unwrap();
        group.bench_function(solver.name(), |b| {
            b.iter(|| {
                k += 1;
                if k.is_multiple_of(2000) {
                    for (i, q) in q0.iter().enumerate() {
                        ctl.set_position(tasl::expr::VarId(i as u32), *q);
                    }
                }
                let r = ctl.tick(black_box(k as f64 * dt)).unwrap();
                black_box(r.timing);
                ctl.integrate(dt);
            })
        });
        assert_eq!(ctl.solver_fallbacks(), 0, "{name}: fast path fell back");
    }
    group.finish();
}

/// Simulated time over wall time of the Panda example (tasks/redundancy.task) run as `tasl run`
/// runs it (kinematic arm, 1 kHz, trace recorded, in memory), on each solver. One run takes
/// tens of milliseconds, so a single one is at the mercy of the machine's moment: the figure is
/// the median over repeated runs, with the slowest and fastest beside it.
fn throughput() {
    use tasl::runtime::trace::TraceFormat;
    let (csv, bin) = (Some(TraceFormat::Csv), Some(TraceFormat::Binary));
    for (solver, format, runs) in [
        (SolverKind::Fast, csv, 21),
        (SolverKind::Fast, bin, 21),
        (SolverKind::Fast, None, 21),
        (SolverKind::Clarabel, csv, 5),
    ] {
        let mut walls = Vec::with_capacity(runs);
        let mut last = None;
        for _ in 0..runs {
            let (out, wall, trace) = run_redundancy(solver, format);
            black_box(trace.len());
            walls.push(wall);
            last = Some(out);
        }
        let out = last.expect("at least one run");
        walls.sort_by(f64::total_cmp);
        let median = walls[walls.len() / 2];
        println!(
            "redundancy.task, {}, {}: {} ticks, {:.3} s simulated in {:.4} s wall (median of {runs}): {:.0}x real time ({:.0}x to {:.0}x)",
            solver.name(),
            match format {
                Some(TraceFormat::Csv) => "CSV trace",
                Some(TraceFormat::Binary) => "binary trace",
                None => "no trace",
            },
            out.ticks,
            out.sim_time,
            median,
            out.sim_time / median,
            out.sim_time / walls[walls.len() - 1],
            out.sim_time / walls[0],
        );
    }
}

fn tick(c: &mut Criterion) {
    throughput();
    bench_task(c, "panda", &panda_task(), &Q0);
    // Strict priorities (`priority N`): the same rows as 2 levels (pose; posture) and 3 levels
    // (pose; posture of joints 1–3; posture of joints 4–7), solved as a sequence of QPs.
    bench_task(
        c,
        "panda_levels2",
        &panda_task_with_levels(|i| if i == 0 { 1 } else { 2 }),
        &Q0,
    );
    bench_task(
        c,
        "panda_levels3",
        &panda_task_with_levels(|i| match i {
            0 => 1,
            1..=3 => 2,
            _ => 3,
        }),
        &Q0,
    );
    let chain_q0: Vec<f64> = (0..14).map(|i| 0.2 + 0.05 * i as f64).collect();
    for rows in [25, 50, 100] {
        bench_task(
            c,
            &format!("chain14_soft{rows}"),
            &chain_task(rows),
            &chain_q0,
        );
    }
    // Where the time goes, over a fresh run of 2000 ticks.
    for solver in [SolverKind::Fast, SolverKind::Clarabel] {
        let mut ctl = Controller::new(panda_task(), &settings(solver)).unwrap();
        let dt = 1e-3;
        let (mut ev, mut asm, mut sol, mut it) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for k in 0..2000 {
            let r = ctl.tick(k as f64 * dt).unwrap();
            let t = r.timing;
            ev.push(t.evaluate_ns);
            asm.push(t.assemble_ns);
            sol.push(t.solve_ns);
            it.push(r.qp_iterations as u64 * 1000);
            ctl.integrate(dt);
        }
        let median = |v: &mut Vec<u64>| {
            v.sort_unstable();
            v[v.len() / 2] as f64 / 1000.0
        };
        println!(
            "panda, {}: phase medians over 2000 ticks: evaluate {:.2} µs, assemble {:.2} µs, \
             solve {:.2} µs; active-set iterations {:.0}",
            solver.name(),
            median(&mut ev),
            median(&mut asm),
            median(&mut sol),
            median(&mut it)
        );
    }
}

criterion_group!(benches, tick);
criterion_main!(benches);
