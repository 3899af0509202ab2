//! Automatic differentiation of `tasl::expr` on random expression graphs, against two
//! independent references: central finite differences of the engine's own values, and a second
//! implementation of every operator evaluated on `num_dual::Dual64`.
//!
//! Every sub-expression of each random tree is checked, not only the root: an error in a node
//! whose influence on the root happens to vanish would otherwise go unnoticed.

use crate::common::*;
use num_dual::Dual64;
use proptest::prelude::*;
use tasl::expr::{AnyExpr, Evaluator, ExprGraph};
use tasl::support::random::SplitMix64;

/// Step of the central differences (a second set is taken at H/2 for the Richardson step).
/// Rounding contributes about ε|f|/(H/2) ≈ 5e-8 for values up to `MAX_ABS`; the truncation
/// error is estimated per case (see `check_differences`) rather than bounded a priori.
const H: f64 = 1e-5;
/// Relative tolerance (with an absolute floor of the same size) of AD against differences.
const FD_TOL: f64 = 1e-6;
/// Relative tolerance (with absolute floor) of AD against dual numbers: both are exact up to
/// rounding, so only a few hundred ulps of difference are allowed.
const DUAL_TOL: f64 = 1e-10;
/// Cases whose values exceed this are discarded (they only test floating-point overflow).
const MAX_ABS: f64 = 1e3;
/// Depth of the random trees (operators nested at most this deep above the leaves).
const DEPTH: u32 = 5;

/// The expression under test, built in the engine and evaluated at (x, t).
struct Engine {
    b: Builder,
    ev: Evaluator,
}

fn engine(tree: &Tree, x: [f64; 3], t: f64) -> Engine {
    let mut b = Builder::new(x);
    b.build(tree);
    let mut ev = Evaluator::for_all(&b.g);
    ev.set_positions(&x);
    ev.evaluate(&b.g, t);
    Engine { b, ev }
}

fn raw(ev: &Evaluator, e: &AnyExpr) -> Vec<f64> {
    ev.raw_value(e.id(), e.ty()).to_vec()
}

/// The engine's derivative of a node along column `col` (0..3 variables, 3 = time).
fn engine_tangent(ev: &Evaluator, e: &AnyExpr, col: usize) -> Vec<f64> {
    let col = if col == 3 { ev.time_column() } else { col };
    ev.tangent(e.id(), e.ty(), col).to_vec()
}

/// Reference values and, per direction (x0, x1, x2, t), every node's dual tangent.
struct Reference {
    values: Vec<Vec<f64>>,
    tangents: [Vec<Vec<f64>>; 4],
    margins: Margins,
}

fn reference(tree: &Tree, x: [f64; 3], t: f64) -> Reference {
    let mut margins = Margins::default();
    let mut values = Vec::new();
    let tangents = std::array::from_fn(|k| {
        let seed = |i: usize, v: f64| Dual64::new(v, if i == k { 1.0 } else { 0.0 });
        let xd = [seed(0, x[0]), seed(1, x[1]), seed(2, x[2])];
        let mut it = Interp::new(xd, seed(3, t));
        it.eval(tree);
        margins.merge(&it.m);
        if k == 0 {
            values = it.nodes.iter().map(|v| engine_layout(&re_of(v))).collect();
        }
        it.nodes.iter().map(dual_tangent).collect()
    });
    Reference {
        values,
        tangents,
        margins,
    }
}

const COLS: [&str; 4] = ["x0", "x1", "x2", "t"];

fn describe(b: &Builder, i: usize) -> String {
    let label = &b.labels[i];
    let short: String = label.chars().take(600).collect();
    format!("node {i} ({}) = {short}", b.nodes[i].ty())
}

/// How much of a random case the difference check could compare.
#[derive(Debug, Clone, Copy, Default)]
struct Checked {
    /// (node, direction) pairs compared against the differences.
    compared: usize,
    /// Pairs skipped because the differences themselves were not accurate enough there.
    inaccurate: usize,
}

/// Compares every node's AD tangents with finite differences of the engine's values.
///
/// `Ok(None)`: the case is outside the region where differences mean anything (overflow,
/// kinks, the log map near π). Per (node, direction), the reference is the Richardson
/// extrapolation `D(h/2) + (D(h/2) − D(h))/3` of central differences at `H` and `H/2`, and
/// `|D(h) − D(h/2)|` estimates its error. Where that estimate exceeds half the tolerance (large
/// third derivatives, such as tan near its poles, or a rotation turning fast, where the
/// difference of R is off by (h·|ω|)²/6) the pair is skipped and counted as inaccurate. The
/// estimate uses only the engine's values, never its derivatives, so skipping cannot hide a
/// wrong derivative; a pair that is compared has a reference accurate well within the
/// tolerance, which stays fixed.
fn check_differences(tree: &Tree, x: [f64; 3], t: f64) -> Result<Option<Checked>, TestCaseError> {
    let r = reference(tree, x, t);
    // Away from kinks (relative margin 1e-3 ≫ h), singularities and overflow only.
    let m = &r.margins;
    let usable = m.finite && m.max_abs < MAX_ABS && m.kink > 1e-3 && m.pi_gap > 5e-2;
    if !usable {
        return Ok(None);
    }
    // The values themselves are compared with the reference in `check_duals`.
    let mut eng = engine(tree, x, t);
    let nodes = eng.b.nodes.clone();
    let mid: Vec<Vec<f64>> = nodes.iter().map(|e| raw(&eng.ev, e)).collect();
    // All tangents at (x, t) first: the differences below re-evaluate the engine elsewhere.
    let ad: Vec<Vec<Vec<f64>>> = (0..COLS.len())
        .map(|k| {
            nodes
                .iter()
                .map(|e| engine_tangent(&eng.ev, e, k))
                .collect()
        })
        .collect();
    let mut checked = Checked::default();
    for (k, (col, ad)) in COLS.iter().zip(&ad).enumerate() {
        let mut at = |d: f64| {
            let mut xs = x;
            let mut ts = t;
            if k < 3 {
                xs[k] += d
            } else {
                ts += d
            }
            eng.ev.set_positions(&xs);
            eng.ev.evaluate(&eng.b.g, ts);
            nodes.iter().map(|e| raw(&eng.ev, e)).collect::<Vec<_>>()
        };
        let (plus, minus) = (at(H), at(-H));
        let (plus2, minus2) = (at(H / 2.0), at(-H / 2.0));
        for (i, e) in nodes.iter().enumerate() {
            let d1 = fd_tangent(e.ty(), &plus[i], &minus[i], &mid[i], H);
            let d2 = fd_tangent(e.ty(), &plus2[i], &minus2[i], &mid[i], H / 2.0);
            let fd: Vec<f64> = d1.iter().zip(&d2).map(|(a, b)| b + (b - a) / 3.0).collect();
            let accurate = d1
                .iter()
                .zip(&d2)
                .all(|(a, b)| (a - b).abs() <= 0.5 * FD_TOL * 1f64.max(a.abs()).max(b.abs()));
            if !accurate {
                checked.inaccurate += 1;
                continue;
            }
            checked.compared += 1;
            if let Err(msg) = close(&ad[i], &fd, FD_TOL) {
                return Err(TestCaseError::fail(format!(
                    "d/d{col} of {}: AD vs central difference: {msg}\nx = {x:?}, t = {t}",
                    describe(&eng.b, i)
                )));
            }
        }
    }
    Ok(Some(checked))
}

/// Relative size of the input perturbation that measures how sensitive a node is to rounding.
const PROBE: f64 = 1e-12;

/// Compares every node's value and AD tangents with the num-dual interpreter.
///
/// `Ok(None)`: exact ties at a kink (the two sides may pick different one-sided derivatives)
/// or the log map near π (its derivative blows up there). Two implementations that are exact
/// up to rounding can still differ by more than `DUAL_TOL` where the computation is
/// ill-conditioned (cos of exp of a large argument, for instance). So the reference is also
/// evaluated at inputs moved by `PROBE` (about 4500 ulps); a node whose value or tangent moves
/// by more than `PROBE_LIMIT` relative has a condition number above ~10⁴, where a few ulps of
/// rounding exceed the tolerance, and is skipped and counted. The probe uses only the reference,
/// never the engine, so skipping cannot hide an engine error; the tolerance stays fixed.
fn check_duals(tree: &Tree, x: [f64; 3], t: f64) -> Result<Option<Checked>, TestCaseError> {
    /// A change this large under a `PROBE` move means a condition number of ~2·10³ or more.
    const PROBE_LIMIT: f64 = 2e-9;
    let r = reference(tree, x, t);
    let m = &r.margins;
    let usable = m.finite && m.max_abs < MAX_ABS && m.kink > 1e-9 && m.pi_gap > 1e-2;
    if !usable {
        return Ok(None);
    }
    // Moves of different sizes and signs, so that sensitivities cannot cancel.
    let moved = |v: f64, c: f64| v + c * PROBE * 1f64.max(v.abs());
    let xp = [moved(x[0], 1.0), moved(x[1], -0.7), moved(x[2], 1.3)];
    let rp = reference(tree, xp, moved(t, 0.9));
    let steady = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(u, v)| (u - v).abs() <= PROBE_LIMIT * 1f64.max(u.abs()).max(v.abs()))
    };
    let eng = engine(tree, x, t);
    prop_assert_eq!(eng.b.nodes.len(), r.values.len());
    let mut checked = Checked::default();
    for (i, e) in eng.b.nodes.iter().enumerate() {
        if !steady(&r.values[i], &rp.values[i]) {
            checked.inaccurate += 1;
            continue;
        }
        checked.compared += 1;
        if let Err(msg) = close(&raw(&eng.ev, e), &r.values[i], DUAL_TOL) {
            return Err(TestCaseError::fail(format!(
                "value of {}: engine vs reference: {msg}\nx = {x:?}, t = {t}",
                describe(&eng.b, i)
            )));
        }
    }
    for (k, col) in COLS.iter().enumerate() {
        for (i, e) in eng.b.nodes.iter().enumerate() {
            let (want, probe) = (&r.tangents[k][i], &rp.tangents[k][i]);
            if !steady(want, probe) {
                checked.inaccurate += 1;
                continue;
            }
            checked.compared += 1;
            let ad = engine_tangent(&eng.ev, e, k);
            if let Err(msg) = close(&ad, want, DUAL_TOL) {
                return Err(TestCaseError::fail(format!(
                    "d/d{col} of {}: engine vs dual numbers: {msg}\nx = {x:?}, t = {t}",
                    describe(&eng.b, i)
                )));
            }
        }
    }
    Ok(Some(checked))
}

fn inputs() -> impl Strategy<Value = (Vec<u32>, [f64; 3], f64)> {
    (
        prop::collection::vec(any::<u32>(), 0..400),
        prop::array::uniform3(-1.5f64..1.5),
        0.0f64..2.0,
    )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 1024,
        max_global_rejects: 50_000,
        ..ProptestConfig::default()
    })]

    /// The Jacobian and ∂/∂t of every node of a random expression match Richardson-extrapolated
    /// central differences of the engine's own values (for rotations: ω = vee(ΔR/2h · Rᵀ)).
    #[test]
    fn random_graphs_match_central_differences((stream, x, t) in inputs()) {
        let tree = Gen::new(&stream, false).tree(DEPTH);
        let checked = check_differences(&tree, x, t)?;
        prop_assume!(checked.is_some());
    }

    /// The Jacobian and ∂/∂t of every node match a second, independent implementation of the
    /// operators on dual numbers (num-dual), to rounding; `make_constant` and `initial_value`
    /// included.
    #[test]
    fn random_graphs_match_dual_numbers((stream, x, t) in inputs()) {
        let tree = Gen::new(&stream, true).tree(DEPTH);
        let checked = check_duals(&tree, x, t)?;
        prop_assume!(checked.is_some());
    }
}

/// Deterministic choice streams from the project's seeded source.
fn streams(n: usize, len: usize) -> Vec<Vec<u32>> {
    let mut rng = SplitMix64::new(0x9E37_79B9_7F4A_7C15);
    (0..n)
        .map(|_| (0..len).map(|_| (rng.next_u64() >> 32) as u32).collect())
        .collect()
}

/// The generator is not degenerate: over a few hundred trees it uses every builder operation,
/// and only the ones listed in `ALL_OPS`.
#[test]
fn generator_reaches_every_operator() {
    let mut used = std::collections::BTreeSet::new();
    for s in streams(400, 400) {
        let tree = Gen::new(&s, true).tree(DEPTH);
        let mut b = Builder::new([0.1, 0.2, 0.3]);
        b.build(&tree);
        used.extend(b.used.iter().copied());
    }
    let missing: Vec<_> = ALL_OPS.iter().filter(|op| !used.contains(*op)).collect();
    assert!(missing.is_empty(), "never generated: {missing:?}");
    let unknown: Vec<_> = used.iter().filter(|op| !ALL_OPS.contains(op)).collect();
    assert!(unknown.is_empty(), "not in ALL_OPS: {unknown:?}");
}

/// Enough random cases survive the smoothness filters for the property tests to mean
/// something (at least half of them), and within the kept cases the differences are accurate
/// enough to be compared for nearly every node and direction.
#[test]
fn most_random_cases_are_checked() {
    let all = streams(300, 400);
    let mut kept_fd = 0;
    let mut kept_dual = 0;
    let mut pairs = Checked::default();
    let mut dual_pairs = Checked::default();
    for (n, s) in all.iter().enumerate() {
        let x = [
            -1.2 + 0.01 * n as f64 % 2.4,
            0.7 - 0.013 * n as f64 % 1.4,
            0.3,
        ];
        let tree = Gen::new(s, false).tree(DEPTH);
        match check_differences(&tree, x, 0.5) {
            Ok(Some(c)) => {
                kept_fd += 1;
                pairs.compared += c.compared;
                pairs.inaccurate += c.inaccurate;
            }
            Ok(None) => {}
            Err(e) => panic!("stream {n}: {e}"),
        }
        let tree = Gen::new(s, true).tree(DEPTH);
        match check_duals(&tree, x, 0.5) {
            Ok(Some(c)) => {
                kept_dual += 1;
                dual_pairs.compared += c.compared;
                dual_pairs.inaccurate += c.inaccurate;
            }
            Ok(None) => {}
            Err(e) => panic!("stream {n}: {e}"),
        }
    }
    eprintln!(
        "kept {kept_fd} (differences) and {kept_dual} (duals) of {}; {pairs:?}, {dual_pairs:?}",
        all.len()
    );
    assert!(kept_fd * 2 > all.len(), "kept {kept_fd} of {}", all.len());
    assert!(
        kept_dual * 2 > all.len(),
        "kept {kept_dual} of {}",
        all.len()
    );
    assert!(
        pairs.inaccurate * 10 < pairs.compared,
        "differences too inaccurate to compare too often: {pairs:?}"
    );
    assert!(
        dual_pairs.inaccurate * 10 < dual_pairs.compared,
        "reference too ill-conditioned to compare too often: {dual_pairs:?}"
    );
}

/// The finite-difference check can fail: a wrong derivative (here, a deliberately mis-scaled
/// reference) is caught by `close` at the tolerance used above.
#[test]
fn comparison_detects_a_wrong_derivative() {
    let mut g = ExprGraph::new();
    let (_, x) = g.add_variable(tasl::expr::VarInfo::new(
        "x",
        tasl::expr::VarKind::Joint,
        0.4,
    ));
    let s = g.sin(x);
    let mut ev = Evaluator::for_all(&g);
    ev.evaluate(&g, 0.0);
    let ad = ev.tangent(s.id(), tasl::expr::Type::Scalar, 0)[0];
    assert!(close(&[ad], &[0.4f64.cos()], FD_TOL).is_ok());
    assert!(close(&[ad], &[0.4f64.cos() * (1.0 + 1e-5)], FD_TOL).is_err());
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Close to π (the band the random graphs avoid), rotvec still inverts rot_from_rotvec and
    /// the composition has the identity Jacobian: d log(exp φ)/dφ = J_l⁻¹(φ) J_l(φ) = I.
    #[test]
    fn rotvec_inverts_exp_near_pi(
        d in prop::array::uniform3(-1.0f64..1.0),
        gap in 1e-4f64..1e-2,
    ) {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        prop_assume!(n > 0.1);
        let phi: Vec<f64> = d.iter().map(|x| x / n * (std::f64::consts::PI - gap)).collect();
        let mut g = ExprGraph::new();
        let v: Vec<_> = (0..3)
            .map(|i| g.add_variable(tasl::expr::VarInfo::new(
                format!("p{i}"), tasl::expr::VarKind::Feature, phi[i])).1)
            .collect();
        let p = g.vector(v[0], v[1], v[2]);
        let r = g.rot_from_rotvec(p);
        let back = g.rotvec(r);
        let mut ev = Evaluator::for_all(&g);
        ev.evaluate(&g, 0.0);
        let got = ev.raw_value(back.id(), tasl::expr::Type::Vector).to_vec();
        if let Err(m) = close(&got, &phi, 1e-9) {
            return Err(TestCaseError::fail(format!("rotvec(exp(φ)) ≠ φ at π − {gap:e}: {m}")));
        }
        let j = ev.jacobian(back.into());
        let id = nalgebra::DMatrix::<f64>::identity(3, 3);
        if let Err(m) = close(j.as_slice(), id.as_slice(), 1e-6) {
            return Err(TestCaseError::fail(format!("Jacobian ≠ I at π − {gap:e}: {m}")));
        }
    }
}
