//! Evaluator memory follows what the graph uses: a node stores derivatives for its structural
//! columns only, and a node that is not a root gives its storage back once its consumers are
//! done. A 10,000-link chain checks and runs under a memory cap that the dense layout
//! (nodes × (variables + 1) derivatives, about 17 GB) could never meet.

use nalgebra::{Isometry3, Vector3};
use tasl::expr::{AnyExpr, Evaluator, ExprGraph, ExprId, Frame, Scalar, VarInfo, VarKind};

/// A serial chain built with the public graph API, so that every node it creates, and its
/// structural columns, are known here: joint k (from 1) has the rotation `r_k` (column k,
/// 3 numbers per column), the joint motion `m_k = frame(r_k, p)` (column k, 6), and the
/// link frame `f_k = f_{k-1} m_k` (columns 1..k, 6). The tip's origin depends on all n.
struct Chain {
    graph: ExprGraph,
    qs: Vec<Scalar>,
    frames: Vec<Frame>,
    tip: AnyExpr,
}

fn chain(n: usize) -> Chain {
    let mut graph = ExprGraph::new();
    let qs: Vec<Scalar> = (0..n)
        .map(|k| {
            let initial = 0.3 * (k as f64 * 0.7).sin();
            graph
                .add_variable(VarInfo::new(format!("q{k}"), VarKind::Joint, initial))
                .1
        })
        .collect();
    let base = graph.const_frame(&Isometry3::translation(0.1, 0.0, 0.0));
    let mut f = base;
    let mut frames = Vec::new();
    for (k, &q) in qs.iter().enumerate() {
        let axis = if k % 2 == 0 {
            Vector3::z()
        } else {
            Vector3::y()
        };
        let r = graph.rot_axis_const(axis, q);
        let p = graph.const_vector(Vector3::new(0.0, 0.0, 0.05));
        let m = graph.frame(r, p);
        f = graph.frame_compose(f, m);
        frames.push(f);
    }
    let tip = graph.frame_origin(f).into();
    Chain {
        graph,
        qs,
        frames,
        tip,
    }
}

/// The structural count of [`chain`], summed by hand: n variables (1 number each), and per
/// joint k: 3 + 6 + 6k, plus the tip origin (3n): n + 9n + 3n(n + 1) + 3n.
fn chain_structural_len(n: usize) -> usize {
    n + 9 * n + 3 * n * (n + 1) + 3 * n
}

#[test]
fn storage_of_a_full_evaluator_is_the_structural_count() {
    for n in [1, 2, 7, 40, 200] {
        let c = chain(n);
        let ev = Evaluator::for_all(&c.graph);
        assert_eq!(ev.structural_len(), chain_structural_len(n), "n = {n}");
        // Every node is a root: nothing is shared, and a frame-sized zero block is added.
        assert_eq!(ev.storage_len(), chain_structural_len(n) + 6, "n = {n}");
    }
}

#[test]
fn storage_for_the_tip_alone_grows_linearly_in_the_chain() {
    let storage = |n: usize| {
        let c = chain(n);
        let ev = Evaluator::new(&c.graph, &[c.tip.id()]);
        assert_eq!(ev.structural_len(), chain_structural_len(n));
        ev.storage_len()
    };
    let (s1, s2, s4) = (storage(250), storage(500), storage(1000));
    // What must be live at the last joint: the tip (3n), the variables (n), f_{n-1} and f_n
    // (6n each), and the small blocks; anything quadratic is far above this.
    for (n, s) in [(250, s1), (500, s2), (1000, s4)] {
        assert!(s >= 3 * n + n + 12 * n, "n = {n}: {s}");
        assert!(s <= 30 * n + 100, "n = {n}: {s} numbers");
        assert!(s * 20 < chain_structural_len(n), "n = {n}: {s}");
    }
    // Doubling the chain doubles the storage (within the constant blocks).
    for (a, b) in [(s1, s2), (s2, s4)] {
        let r = b as f64 / a as f64;
        assert!((1.9..2.1).contains(&r), "{a} -> {b}: ratio {r}");
    }
}

/// Shared storage gives the same numbers as storage of its own for every node: the roots'
/// derivatives agree bit for bit with those of an evaluator that keeps every node.
#[test]
fn shared_storage_gives_the_same_derivatives_as_a_full_evaluator() {
    let n = 60;
    let mut c = chain(n);
    // A tree: branches off links 10, 30 and 59, consumed in an order unrelated to the chain.
    let mut roots = vec![c.tip.id()];
    let mut extra: Vec<AnyExpr> = Vec::new();
    for &k in &[30usize, 10, 59] {
        let v = c
            .graph
            .const_vector(Vector3::new(0.01 * k as f64, -0.02, 0.03));
        let p = c.graph.frame_apply(c.frames[k], v);
        let s = c.graph.norm(p);
        let w = c.graph.mul(s, c.qs[k / 2]);
        let t = c.graph.time();
        let w = c.graph.add(w, t);
        extra.push(w.into());
        let rot = c.graph.frame_rotation(c.frames[k]);
        extra.push(c.graph.rotvec(rot).into());
    }
    let back = c.graph.frame_inverse(c.frames[20]);
    let rel = c.graph.frame_compose(back, c.frames[45]);
    extra.push(rel.into());
    roots.extend(extra.iter().map(|e| e.id()));
    let mut shared = Evaluator::new(&c.graph, &roots);
    let mut full = Evaluator::for_all(&c.graph);
    assert!(shared.storage_len() < full.storage_len());
    for tick in 0..3 {
        let q: Vec<f64> = (0..n)
            .map(|k| 0.4 * ((tick * 7 + k) as f64 * 0.37).cos())
            .collect();
        shared.set_positions(&q);
        full.set_positions(&q);
        let t = 0.25 * tick as f64;
        shared.evaluate(&c.graph, t);
        full.evaluate(&c.graph, t);
        for e in std::iter::once(c.tip).chain(extra.iter().copied()) {
            let (id, ty): (ExprId, _) = (e.id(), e.ty());
            assert_eq!(shared.value(e), full.value(e));
            for col in 0..=n {
                assert_eq!(
                    shared.tangent(id, ty, col),
                    full.tangent(id, ty, col),
                    "node {id:?}, column {col}, tick {tick}"
                );
            }
        }
    }
    // And the shared derivatives are right: a central difference on a few joints.
    let q0 = shared.positions().to_vec();
    let jac = shared.jacobian(c.tip);
    for col in [0, 17, n - 1] {
        let h = 1e-6;
        let mut at = |x: f64| {
            let mut q = q0.clone();
            q[col] = x;
            shared.set_positions(&q);
            shared.evaluate(&c.graph, 0.5);
            shared.value(c.tip).to_flat()
        };
        let (hi, lo) = (at(q0[col] + h), at(q0[col] - h));
        for r in 0..3 {
            let fd = (hi[r] - lo[r]) / (2.0 * h);
            assert!((jac[(r, col)] - fd).abs() < 1e-7, "({r}, {col})");
        }
    }
}

/// A serial chain URDF with `n` revolute joints alternating between the y and z axes.
fn chain_urdf(n: usize) -> String {
    let mut s = String::from("<robot name=\"chain\">\n<link name=\"l0\"/>\n");
    for k in 1..=n {
        let axis = if k % 2 == 0 { "0 0 1" } else { "0 1 0" };
        s.push_str(&format!(
            "<link name=\"l{k}\"/><joint name=\"j{k}\" type=\"revolute\"><parent link=\"l{}\"/>\
             <child link=\"l{k}\"/><origin xyz=\"0 0 0.001\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-3\" upper=\"3\" velocity=\"2\" effort=\"1\"/></joint>\n",
            k - 1
        ));
    }
    s.push_str("</robot>\n");
    s
}

/// `tasl check` and a few ticks of `tasl run` on a 10,000-link chain, in a child process whose
/// address space is capped: the dense layout asked for 17.6 GB in `check` and 5.3 GB in `run`.
#[cfg(target_os = "linux")]
#[test]
fn a_ten_thousand_link_chain_checks_and_runs_under_a_memory_cap() {
    let n = 10_000;
    let dir = tempfile::tempdir().unwrap();
    let urdf = dir.path().join("chain.urdf");
    std::fs::write(&urdf, chain_urdf(n)).unwrap();
    let task = dir.path().join("chain.task");
    std::fs::write(
        &task,
        format!(
            "robot arm = urdf(\"{}\")\n\
             param k = 2 * 0.5\n\
             let tip = arm.frame(\"l{n}\")\n\
             constraint reach: error tip.origin = vector(0.5, 0.2, 8) gain k weight 1\n\
             output tip_z = tip.origin.z\n\
             duration 0.003\n",
            urdf.display()
        ),
    )
    .unwrap();
    // 1.5 GB of address space: the process itself, the graph (~50,000 nodes), the QP over
    // 10,000 variables, and the evaluator's few live blocks of 60,000 numbers.
    let capped = |args: &str| {
        std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("ulimit -v 1500000; exec \"$0\" {args}"))
            .arg(env!("CARGO_BIN_EXE_tasl"))
            .arg(&task)
            .current_dir(dir.path())
            .output()
            .unwrap()
    };
    let o = capped("check \"$1\"");
    assert_eq!(
        o.status.code(),
        Some(0),
        "tasl check under the memory cap: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = capped("run -q --out out \"$1\"");
    assert_eq!(
        o.status.code(),
        Some(0),
        "tasl run under the memory cap: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let trace = std::fs::read_to_string(dir.path().join("out/trace.csv")).unwrap();
    // Header and the ticks at 0, 1, 2 and 3 ms, each with every joint's position and velocity.
    let lines: Vec<&str> = trace.lines().collect();
    assert_eq!(lines.len(), 5, "{}", &trace[..trace.len().min(300)]);
    assert!(lines[1..].iter().all(|l| l.split(',').count() == 2 * n + 3));
}
