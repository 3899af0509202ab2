//! The active-set fast path against Clarabel on random QPs of the controller's shape: joint
//! columns with a regularization weight, soft equality rows with a slack each (eliminated by
//! the fast path), soft band rows with one slack in both sides, hard equalities, hard band rows
//! and velocity boxes. Soft weights span 1e-8 to 1e8, joint weights 1e-4 to 1.
//!
//! Feasible problems: the fast path's solution carries its own optimality certificate (rows
//! met, multipliers ≥ 0 and complementary, `P x + Aᵀ z = 0`), its objective is never above
//! Clarabel's, both agree on the rows held with a clear multiplier, and `x` agrees to 1e-8 in
//! every column, except where an interior-point method cannot resolve `x` that finely (a
//! column whose weight is tiny next to the objective): there the difference is bounded, in
//! `P`'s norm, by how far Clarabel's objective is above the optimum (a theorem, below). The
//! test asserts how rare that is (about 22% of problems in some slack, 1% in some joint
//! column). Where Clarabel stalls (under 1%), the certificate alone is checked.
//!
//! Infeasible problems: the fast path reports them infeasible; Clarabel does too, or stalls.

use tasl::solver::{ActiveSetQp, ClarabelQp, QpBackend, QpError, QpStatus, QpStructure};
use tasl::solver::{SolverKind, SolverSettings};

/// xorshift64*: deterministic and dependency-free.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next() % (hi - lo + 1) as u64) as usize
    }
    fn chance(&mut self, p: f64) -> bool {
        self.uniform() < p
    }
    /// `10^U(-8, 8)`: 16 orders of magnitude.
    fn weight(&mut self) -> f64 {
        10f64.powf(self.range(-8.0, 8.0))
    }
}

/// A QP in the backend's form, with a dense copy of `A` for checking.
pub struct RandomQp {
    pub structure: QpStructure,
    pub p: Vec<f64>,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    dense: Vec<Vec<f64>>,
}

/// A random controller-shaped QP; `infeasible` makes the hard rows contradict each other.
fn random_qp(rng: &mut Rng, infeasible: bool) -> RandomQp {
    let nv = rng.int(2, 9);
    let n_soft = rng.int(0, 8);
    let n_band = rng.int(0, 3);
    let n_hard_eq = rng.int(0, (nv - 1).min(2));
    let n_hard_band = rng.int(0, 2);
    // A point meeting every hard row.
    let xf: Vec<f64> = (0..nv).map(|_| rng.range(-0.5, 0.5)).collect();
    let rand_row = |rng: &mut Rng| -> Vec<f64> {
        (0..nv)
            .map(|_| {
                if rng.chance(0.2) {
                    0.0
                } else {
                    rng.range(-1.0, 1.0)
                }
            })
            .collect()
    };
    let dot = |r: &[f64], x: &[f64]| r.iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    let nx = nv + n_soft + n_band;
    let mut p = vec![0.0; nx];
    for pv in p.iter_mut().take(nv) {
        *pv = 10f64.powf(rng.range(-4.0, 0.0));
    }
    let mut eq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut ineq: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut slack = nv;
    for _ in 0..n_soft {
        let mut r = rand_row(rng);
        r.resize(nx, 0.0);
        r[slack] = -1.0;
        p[slack] = rng.weight();
        eq.push((r, rng.range(-1.0, 1.0)));
        slack += 1;
    }
    for _ in 0..n_hard_eq {
        let mut r = rand_row(rng);
        let t = dot(&r, &xf);
        r.resize(nx, 0.0);
        eq.push((r, t));
    }
    for _ in 0..n_band {
        let mut r = rand_row(rng);
        let c = rng.range(-1.0, 1.0);
        let h = rng.range(0.0, 0.3);
        r.resize(nx, 0.0);
        r[slack] = -1.0;
        p[slack] = rng.weight();
        let neg: Vec<f64> = r.iter().map(|v| -v).collect();
        ineq.push((r, c + h));
        ineq.push((neg, -(c - h)));
        slack += 1;
    }
    for _ in 0..n_hard_band {
        let r = rand_row(rng);
        let v = dot(&r, &xf);
        let (lo, hi) = (v - rng.range(0.0, 0.3), v + rng.range(0.0, 0.3));
        let mut up = r.clone();
        up.resize(nx, 0.0);
        let neg: Vec<f64> = up.iter().map(|v| -v).collect();
        ineq.push((up, hi));
        ineq.push((neg, -lo));
    }
    for (i, x) in xf.iter().enumerate() {
        if rng.chance(0.7) {
            let mut e = vec![0.0; nx];
            e[i] = 1.0;
            let (lo, hi) = (x - rng.range(0.0, 0.4), x + rng.range(0.0, 0.4));
            ineq.push((e.clone(), hi));
            ineq.push((e.iter().map(|v| -v).collect(), -lo));
        }
    }
    if infeasible {
        // A hard band that excludes the box, or two hard equalities that disagree.
        let r = rand_row(rng);
        let mut up = r.clone();
        up.resize(nx, 0.0);
        if rng.chance(0.5) {
            let v = dot(&r, &xf);
            let neg: Vec<f64> = up.iter().map(|v| -v).collect();
            ineq.push((up, v - 0.5));
            ineq.push((neg, -(v + 0.5)));
        } else {
            let v = rng.range(-1.0, 1.0);
            eq.push((up.clone(), v));
            eq.push((up.iter().map(|x| 2.0 * x).collect(), 2.0 * v + 1.0));
        }
    }
    let n_eq = eq.len();
    let rows: Vec<(Vec<f64>, f64)> = eq.into_iter().chain(ineq).collect();
    // Compressed columns: every variable entry structural (explicit zeros too, as the
    // controller's Jacobian patterns), slack entries only where they are.
    let mut a_colptr = vec![0];
    let (mut a_rowval, mut a) = (Vec::new(), Vec::new());
    for c in 0..nx {
        for (q, (r, _)) in rows.iter().enumerate() {
            if c < nv || r[c] != 0.0 {
                a_rowval.push(q);
                a.push(r[c]);
            }
        }
        a_colptr.push(a_rowval.len());
    }
    RandomQp {
        structure: QpStructure {
            nx,
            n_eq,
            n_ineq: rows.len() - n_eq,
            a_colptr,
            a_rowval,
            slacks: (nv..nx).collect(),
        },
        p,
        b: rows.iter().map(|(_, b)| *b).collect(),
        dense: rows.into_iter().map(|(r, _)| r).collect(),
        a,
    }
}

fn infeasible(e: &QpError) -> bool {
    matches!(e, QpError::Status(QpStatus::Infeasible { .. }))
}

/// Solves `count` random QPs with both backends and checks agreement.
fn compare(count: usize, seed: u64) {
    // Weights of 1e8 against 1e-6 take Clarabel more than its default 100 iterations.
    let settings = SolverSettings {
        max_iter: 1000,
        tol_gap_abs: 1e-14,
        tol_gap_rel: 1e-14,
        tol_feas: 1e-13,
        ..SolverSettings::default()
    };
    let loose = SolverSettings {
        max_iter: 1000,
        ..SolverSettings::default()
    };
    let mut rng = Rng(seed);
    let (mut solved, mut with_active, mut infeasible_seen) = (0, 0, 0);
    let (mut weak_problems, mut weak_joints, mut clarabel_failed) = (0, 0, 0);
    for k in 0..count {
        let bad = k % 10 == 9;
        let qp = random_qp(&mut rng, bad);
        let mut fast = ActiveSetQp::new(&qp.structure, &settings).unwrap();
        let mut reference = ClarabelQp::new(&qp.structure, &settings).unwrap();
        let mut rf = reference.solve(&qp.p, &qp.a, &qp.b).map(|x| x.to_vec());
        if rf.as_ref().is_err_and(|e| !infeasible(e)) {
            // Clarabel sometimes stalls short of the tight tolerances; its default ones then.
            reference = ClarabelQp::new(&qp.structure, &loose).unwrap();
            rf = reference.solve(&qp.p, &qp.a, &qp.b).map(|x| x.to_vec());
        }
        let ff = fast.solve(&qp.p, &qp.a, &qp.b).map(|x| x.to_vec());
        if bad {
            let (Err(ef), Err(er)) = (&ff, &rf) else {
                panic!("problem {k}: infeasible one solved: fast {ff:?}, clarabel {rf:?}");
            };
            assert!(infeasible(ef), "problem {k}: fast path {ef}");
            if !infeasible(er) {
                // Clarabel stalls instead (numerical error, insufficient progress).
                clarabel_failed += 1;
            }
            infeasible_seen += 1;
            continue;
        }
        let xf = ff.unwrap_or_else(|e| panic!("problem {k}: fast path {e}"));
        // Where Clarabel itself stalls (insufficient progress on the most ill-conditioned
        // problems), the fast path's own optimality certificate below is all there is.
        let (xr, zr) = match rf {
            Ok(x) => (x, reference.duals().to_vec()),
            Err(_) => {
                clarabel_failed += 1;
                (xf.clone(), fast.duals().to_vec())
            }
        };
        let objective =
            |x: &[f64]| -> f64 { x.iter().zip(&qp.p).map(|(x, p)| 0.5 * p * x * x).sum() };
        let (of, or) = (objective(&xf), objective(&xr));
        // Both optimal: the fast path (a direct method) is never worse than Clarabel.
        let viol = |x: &[f64]| {
            let mut viol = 0.0f64;
            for (q, row) in qp.dense.iter().enumerate() {
                let ax: f64 = row.iter().zip(x).map(|(a, x)| a * x).sum();
                let v = if q < qp.structure.n_eq {
                    (ax - qp.b[q]).abs()
                } else {
                    ax - qp.b[q]
                };
                viol = viol.max(v);
            }
            viol
        };
        let vf = viol(&xf);
        assert!(vf <= 1e-9, "problem {k}: fast path violates a row by {vf}");
        let nv = qp.structure.nx - qp.structure.slacks.len();
        // With x* optimal and z* its multipliers, every x has
        // f(x) − f(x*) ≥ ½ (x − x*)ᵀ P (x − x*) − Σ |z*_q| · (violation of row q by x):
        // Clarabel's x may differ from the fast path's by that much in P's norm. Columns of
        // tiny weight next to the objective are fixed only that loosely by an interior-point
        // method; everywhere else x agrees to 1e-8.
        let zf = fast.duals().to_vec();
        let lagrangian_gap: f64 = qp
            .dense
            .iter()
            .enumerate()
            .map(|(q, row)| {
                let ax: f64 = row.iter().zip(&xr).map(|(a, x)| a * x).sum();
                let v = if q < qp.structure.n_eq {
                    (ax - qp.b[q]).abs()
                } else {
                    (ax - qp.b[q]).max(0.0)
                };
                zf[q].abs() * v
            })
            .sum();
        let excess = or - of + lagrangian_gap + 1e-12 * (1.0 + or);
        assert!(
            excess >= 0.0,
            "problem {k}: objective {of} above clarabel's {or} + {lagrangian_gap}"
        );
        let mut p_norm = 0.0;
        let (mut loose, mut joints_loose) = (false, false);
        for (c, (f, r)) in xf.iter().zip(&xr).enumerate() {
            if (f - r).abs() > 1e-8 * (1.0 + r.abs()) {
                loose = true;
                joints_loose |= c < nv;
            }
            p_norm += 0.5 * qp.p[c] * (f - r).powi(2);
        }
        assert!(
            !loose || p_norm <= excess,
            "problem {k}: fast {xf:?}\nclarabel {xr:?}\n½‖Δ‖²_P = {p_norm} > {excess} (p = {:?}) ",
            qp.p
        );
        weak_problems += usize::from(loose);
        weak_joints += usize::from(joints_loose);
        // Active sets: a row Clarabel holds with a clear multiplier is held by the fast path,
        // and every row the fast path holds with a clear multiplier is tight in Clarabel's x.
        let active = fast.active_inequalities();
        let n_eq = qp.structure.n_eq;
        let vr = viol(&xr);
        let zscale = 1.0 + zr.iter().fold(0.0f64, |m, z| m.max(z.abs()));
        for q in n_eq..qp.structure.rows() {
            let ax: f64 = qp.dense[q].iter().zip(&xr).map(|(a, x)| a * x).sum();
            // Tight to 1e-7, or to Clarabel's own accuracy where that is worse: its
            // infeasibility, and the difference of the two x where it is allowed (above).
            let shift: f64 = qp.dense[q]
                .iter()
                .zip(xf.iter().zip(&xr))
                .map(|(a, (f, r))| (a * (f - r)).abs())
                .sum();
            let tight = qp.b[q] - ax < 1e-7 * (1.0 + qp.b[q].abs()) + 10.0 * vr + 1.01 * shift;
            let tight_clarabel = qp.b[q] - ax < 1e-7 * (1.0 + qp.b[q].abs());
            if zr[q] > 1e-6 * zscale && tight_clarabel {
                // In the fast path's active set, or tight there with a multiplier carried by
                // dependent active rows (degenerate problems have no unique multipliers).
                let axf: f64 = qp.dense[q].iter().zip(&xf).map(|(a, x)| a * x).sum();
                let tight_fast = qp.b[q] - axf < 1e-9 * (1.0 + qp.b[q].abs());
                assert!(
                    active.contains(&q) || tight_fast,
                    "problem {k}: row {q} active in clarabel (z = {}), not in the fast path",
                    zr[q]
                );
            }
            if zf[q] > 1e-6 * zscale {
                assert!(
                    tight,
                    "problem {k}: row {q} active in the fast path, not tight"
                );
            }
            assert!(zf[q] >= 0.0, "problem {k}: negative multiplier {}", zf[q]);
        }
        // The fast path's multipliers certify its optimality on their own: P x + Aᵀ z = 0
        // column by column, relative to the size of the terms (z ≥ 0 and complementarity are
        // checked above).
        // A soft row's multiplier is p ε, and ε = a x − b is known to the round-off of its
        // terms: that much error in z is allowed.
        let z_roundoff: Vec<f64> = qp
            .dense
            .iter()
            .enumerate()
            .map(|(q, row)| {
                let terms: f64 = row.iter().zip(&xf).map(|(a, x)| (a * x).abs()).sum();
                let weight = (nv..qp.structure.nx)
                    .filter(|&s| row[s] != 0.0)
                    .fold(0.0f64, |m, s| m.max(qp.p[s]));
                1e-15 * weight * (terms + qp.b[q].abs())
            })
            .collect();
        for c in 0..qp.structure.nx {
            let mut s = qp.p[c] * xf[c];
            let mut size = s.abs();
            let mut allowed = 0.0;
            for (q, row) in qp.dense.iter().enumerate() {
                s += row[c] * zf[q];
                size += (row[c] * zf[q]).abs();
                allowed += row[c].abs() * z_roundoff[q];
            }
            assert!(
                s.abs() <= 1e-7 * size + 1e3 * allowed + 1e-12,
                "problem {k}: stationarity of column {c}: {s} of {size}"
            );
        }
        solved += 1;
        if !active.is_empty() {
            with_active += 1;
        }
    }
    // The generator must exercise what it claims to.
    assert!(
        solved > count / 2 && with_active > solved / 3,
        "{solved} {with_active}"
    );
    assert!(infeasible_seen >= count / 10);
    eprintln!(
        "{solved} solved, {with_active} with active rows, {infeasible_seen} infeasible; \
         agreeing to 1e-8 in every column: {}, of which in every joint column: {}; \
         clarabel failed on {clarabel_failed}",
        solved - weak_problems,
        solved - weak_joints
    );
    // The P-norm tolerance above is for the most ill-conditioned problems only.
    assert!(
        weak_problems * 3 < solved,
        "{weak_problems} agree only in P's norm"
    );
    assert!(
        weak_joints * 10 < solved,
        "{weak_joints} agree only in P's norm"
    );
    assert!(
        clarabel_failed * 50 < count,
        "clarabel failed {clarabel_failed} times"
    );
}

/// 10⁴ problems, one in ten infeasible (about 5 s at the test profile's opt-level 1).
#[test]
fn ten_thousand_random_qps_agree_with_clarabel() {
    compare(10_000, 0x5EED_0002);
}

#[test]
fn warm_start_reaches_the_cold_solution() {
    // Re-solving a sequence of nearby problems warm must give what a fresh solver gives.
    let settings = SolverSettings::default();
    let mut rng = Rng(7);
    for _ in 0..200 {
        let qp = random_qp(&mut rng, false);
        let mut warm = ActiveSetQp::new(&qp.structure, &settings).unwrap();
        let mut b = qp.b.clone();
        for step in 0..5 {
            for v in b.iter_mut() {
                *v += 0.02 * (step as f64 - 2.0);
            }
            let cold = ActiveSetQp::new(&qp.structure, &settings)
                .unwrap()
                .solve(&qp.p, &qp.a, &b)
                .map(|x| x.to_vec());
            let hot = warm.solve(&qp.p, &qp.a, &b).map(|x| x.to_vec());
            match (cold, hot) {
                (Ok(c), Ok(h)) => {
                    let obj = |x: &[f64]| -> f64 {
                        x.iter().zip(&qp.p).map(|(x, p)| 0.5 * p * x * x).sum()
                    };
                    let viol = |x: &[f64]| {
                        let mut viol = 0.0f64;
                        for (q, row) in qp.dense.iter().enumerate() {
                            let ax: f64 = row.iter().zip(x).map(|(a, x)| a * x).sum();
                            let v = if q < qp.structure.n_eq {
                                (ax - b[q]).abs()
                            } else {
                                ax - b[q]
                            };
                            viol = viol.max(v);
                        }
                        viol
                    };
                    eprintln!(
                        "cold {} {} warm {} {} p {:?}",
                        obj(&c),
                        viol(&c),
                        obj(&h),
                        viol(&h),
                        qp.p
                    );
                    for (x, y) in c.iter().zip(&h) {
                        assert!((x - y).abs() <= 1e-8 * (1.0 + x.abs()), "{c:?} vs {h:?}");
                    }
                }
                (Err(c), Err(h)) => assert_eq!(c, h),
                (c, h) => panic!("cold {c:?} vs warm {h:?}"),
            }
        }
    }
}

#[test]
fn fast_path_iteration_limit_is_a_setting() {
    // A problem needing several active-set changes fails at a limit of one.
    let mut rng = Rng(11);
    let settings = SolverSettings {
        active_set_max_iter: 1,
        ..SolverSettings::default()
    };
    let mut hit = false;
    for _ in 0..100 {
        let qp = random_qp(&mut rng, false);
        let mut fast = ActiveSetQp::new(&qp.structure, &settings).unwrap();
        if let Err(e) = fast.solve(&qp.p, &qp.a, &qp.b) {
            assert_eq!(e, QpError::Status(QpStatus::IterationLimit));
            hit = true;
            // The default backend falls back to Clarabel and says so.
            let mut auto = tasl::solver::DefaultQp::new(&qp.structure, &settings).unwrap();
            let x = auto.solve(&qp.p, &qp.a, &qp.b).unwrap().to_vec();
            assert!(auto.info().fallback);
            let mut reference = ClarabelQp::new(&qp.structure, &settings).unwrap();
            assert_eq!(x, reference.solve(&qp.p, &qp.a, &qp.b).unwrap());
        }
    }
    assert!(hit);
    let zero = SolverSettings {
        active_set_max_iter: 0,
        ..SolverSettings::default()
    };
    let qp = random_qp(&mut rng, false);
    let err = ActiveSetQp::new(&qp.structure, &zero).unwrap_err();
    assert_eq!(err.code(), "solver_settings");
}

#[test]
fn clarabel_is_selectable_and_the_default_is_the_fast_path() {
    assert_eq!(SolverSettings::default().backend, SolverKind::Fast);
    assert_eq!("clarabel".parse::<SolverKind>(), Ok(SolverKind::Clarabel));
    assert!("qpoases".parse::<SolverKind>().is_err());
    let mut rng = Rng(3);
    let qp = random_qp(&mut rng, false);
    let settings = SolverSettings {
        backend: SolverKind::Clarabel,
        ..SolverSettings::default()
    };
    let mut auto = tasl::solver::DefaultQp::new(&qp.structure, &settings).unwrap();
    let x = auto.solve(&qp.p, &qp.a, &qp.b).unwrap().to_vec();
    let mut reference = ClarabelQp::new(&qp.structure, &settings).unwrap();
    assert_eq!(x, reference.solve(&qp.p, &qp.a, &qp.b).unwrap());
    assert!(!auto.info().fallback);
}

#[test]
fn a_singular_hessian_falls_back_to_clarabel_and_is_counted() {
    use tasl::control::{Controller, ControllerSettings};
    use tasl::expr::{ExprGraph, VarInfo, VarKind};
    use tasl::task::{Constraint, LimitSettings, Priority, Target, Task};
    // A feature with zero weight held only by a hard band: its column of P is zero and no soft
    // row covers it, so the fast path's Hessian is singular; Clarabel solves the LP-like rest.
    let mut g = ExprGraph::new();
    let mut info = VarInfo::new("x", VarKind::Feature, 0.0);
    info.weight = Some(0.0);
    let (_, x) = g.add_variable(info);
    let (_, y) = g.add_variable(VarInfo::new("y", VarKind::Feature, 0.0));
    let w = g.constant(1.0);
    let half = g.constant(0.5);
    let mut task = Task::new(g, LimitSettings::default()).unwrap();
    let band = Constraint::error(
        "band",
        x.into(),
        1.0,
        Target::Band {
            lower: vec![Some(-1.0)],
            upper: vec![Some(1.0)],
        },
        Priority::Hard,
        w,
    );
    task.add_constraint(band.unwrap()).unwrap();
    // A soft velocity row ẏ = 0.5 of weight 1.
    let push = Constraint::velocity(
        "push",
        y.into(),
        Target::Equal(half.into()),
        Priority::Soft,
        w,
    );
    task.add_constraint(push.unwrap()).unwrap();
    let mut ctl = Controller::new(task, &ControllerSettings::default()).unwrap();
    let report = ctl.tick(0.0).unwrap().clone();
    assert!(report.solver_fallback);
    assert_eq!(ctl.solver_fallbacks(), 1);
    let v = ctl.velocities().to_vec();
    assert!(v.iter().all(|v| v.is_finite()));
    assert!(v[0].abs() <= 1.0 + 1e-6, "{v:?}");
    // The soft row on y is met as Clarabel meets it: ẏ = 0.5 w / (w + μ).
    assert!((v[1] - 0.5 / (1.0 + 1e-4)).abs() < 1e-6, "{v:?}");
}

/// A QP of `n` joint columns (weight 1e-2), one soft equality row per joint with its slack
/// (eliminated by the fast path) and a velocity box per joint: `x_j - s_j = t_j`, |x_j| ≤ 1.
fn diagonal_qp(n: usize) -> (QpStructure, Vec<f64>, Vec<f64>, Vec<f64>) {
    // Columns: n joints, then n slacks. Rows: n equalities, then 2n box inequalities.
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut a = Vec::new();
    for j in 0..n {
        rowval.extend([j, n + 2 * j, n + 2 * j + 1]);
        a.extend([1.0, 1.0, -1.0]);
        colptr.push(rowval.len());
    }
    for j in 0..n {
        rowval.push(j);
        a.push(-1.0);
        colptr.push(rowval.len());
    }
    let structure = QpStructure {
        nx: 2 * n,
        n_eq: n,
        n_ineq: 2 * n,
        a_colptr: colptr,
        a_rowval: rowval,
        slacks: (n..2 * n).collect(),
    };
    let p: Vec<f64> = (0..2 * n).map(|k| if k < n { 1e-2 } else { 1.0 }).collect();
    let mut b: Vec<f64> = (0..n).map(|j| 2.0 * ((j as f64) * 0.37).sin()).collect();
    b.extend(std::iter::repeat_n(1.0, 2 * n));
    (structure, p, a, b)
}

/// The size rule: up to `active_set_max_variables` (counted after eliminating the soft
/// equality slacks) the fast path solves; above it Clarabel solves every tick and the backend
/// says so. Both give the closed-form answer x_j = clamp(t_j / 1.01, ±1).
#[test]
fn the_fast_path_is_declined_above_its_size_limit() {
    use tasl::solver::DefaultQp;
    let settings = SolverSettings::default();
    for (n, declined) in [(100, false), (128, false), (129, true), (300, true)] {
        let (structure, p, a, b) = diagonal_qp(n);
        assert_eq!(structure.reduced_variables(), n);
        let mut qp = DefaultQp::new(&structure, &settings).unwrap();
        assert_eq!(
            qp.fast_path_declined(),
            declined.then_some((n, settings.active_set_max_variables)),
            "n = {n}"
        );
        let x = qp.solve(&p, &a, &b).unwrap().to_vec();
        for j in 0..n {
            let expect = (b[j] / 1.01).clamp(-1.0, 1.0);
            assert!((x[j] - expect).abs() < 1e-7, "n = {n}, x[{j}] = {}", x[j]);
        }
        // Clarabel alone is never "declined": it was asked for.
        let clarabel = SolverSettings {
            backend: SolverKind::Clarabel,
            ..settings.clone()
        };
        let qp = DefaultQp::new(&structure, &clarabel).unwrap();
        assert_eq!(qp.fast_path_declined(), None);
    }
    let zero = SolverSettings {
        active_set_max_variables: 0,
        ..settings
    };
    assert!(zero.validate().is_err());
}
