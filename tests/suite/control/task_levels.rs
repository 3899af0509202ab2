//! `priority N` in a task, compiled and ticked: a 3-level task on the 7-joint Panda against
//! the null-space recursion (Siciliano & Slotine) on Jacobians taken by central differences
//! of an independent forward kinematics (Franka's DH parameters), a conflict that weights
//! trade off and priorities do not, and the `tasl run` trace of a 3-level task; a soft band at
//! level 2 against the hierarchy solved by hand (pseudo-inverses and an enumeration of active
//! sets); the levels on Clarabel against the fast path, and the fast path's fallback counted;
//! the damping per level on a planar 3R arm near and away from its singularity against the
//! task-priority recursion with level 1 damped along its singular direction (numerical
//! filtering, Maciejewski and Klein 1988; docs/control.md), from nalgebra's SVD.

use crate::run_common::{panda_tcp, root, tasl_run, Trace};
use nalgebra::{DMatrix, DVector, Vector3};
use std::path::Path;
use tasl::control::{Controller, ControllerSettings};
use tasl::solver::{ClarabelQp, SolverKind};

const Q0: [f64; 7] = [0.1, -0.6, 0.2, -2.2, 0.1, 1.8, 0.6];
const HOME: [f64; 7] = [0.5, -0.2, -0.3, -1.8, 0.4, 1.4, 0.2];
const OFFSET: [f64; 3] = [0.04, -0.02, -0.03];
const K_POS: f64 = 2.0;
const K_POST: f64 = 1.0;

fn goal() -> Vector3<f64> {
    panda_tcp(&Q0).1 + Vector3::from_row_slice(&OFFSET)
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.17}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Level 1: the tool's position; level 2: joints 1 and 3 to `home`; level 3: every joint to
/// `home` (more rows than the two freedoms left). Acceleration limits are off so that the
/// first tick is not rate-limited.
fn three_level_source(duration: f64) -> String {
    levels_source(
        &format!(
            "constraint some: error [q[0], q[2]] = [home[0], home[2]] gain {K_POST} priority 2"
        ),
        duration,
    )
}

/// The Panda task of these tests: level 1 the tool's position, then the constraint `level2`
/// (written in terms of `q`, `home`, `tcp`), then level 3 every joint to `home`.
fn levels_source(level2: &str, duration: f64) -> String {
    let g = goal();
    format!(
        "robot arm = urdf(\"{urdf}\") initial [{q0}]\n\
         limits acceleration off\n\
         let tcp = arm.frame(\"tcp\")\n\
         let q = arm.joints()\n\
         const home = [{home}]\n\
         const goal = vector({gx:.17}, {gy:.17}, {gz:.17})\n\
         constraint reach: error origin(tcp) = goal gain {K_POS}\n\
         {level2}\n\
         constraint posture: error q = home gain {K_POST} priority 3\n\
         duration {duration}\n",
        urdf = root().join("urdf/panda.urdf").display(),
        q0 = list(&Q0),
        home = list(&HOME),
        gx = g.x,
        gy = g.y,
        gz = g.z,
    )
}

fn load(src: &str) -> tasl::lang::LoadedTask {
    tasl::lang::load_source(Path::new("levels.task"), src, &root().join("tasks"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render(false)))
}

/// No damping and a tiny regularization, so the levels are the pure least-squares hierarchy.
fn settings() -> ControllerSettings {
    ControllerSettings {
        regularization: 1e-12,
        damping: 0.0,
        ..ControllerSettings::default()
    }
}

fn tick_velocities(src: &str) -> (Vec<f64>, usize) {
    let loaded = load(src);
    let joints: Vec<_> = loaded.joints.iter().map(|(_, v)| *v).collect();
    let mut ctrl = Controller::new(loaded.task, &settings()).unwrap();
    ctrl.tick(0.0).unwrap();
    let v = ctrl.velocities();
    (
        joints.iter().map(|j| v[j.index()]).collect(),
        ctrl.priority_levels(),
    )
}

/// ∂p/∂q of the independent forward kinematics, by central differences.
fn position_jacobian(q: &[f64]) -> DMatrix<f64> {
    let h = 1e-6;
    let mut j = DMatrix::zeros(3, 7);
    for c in 0..7 {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[c] += h;
        qm[c] -= h;
        let d = (panda_tcp(&qp).1 - panda_tcp(&qm).1) / (2.0 * h);
        j.set_column(c, &d);
    }
    j
}

fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    m.clone().pseudo_inverse(1e-9).unwrap()
}

/// x₁ = J₁⁺ r₁, xₖ = xₖ₋₁ + (Jₖ Nₖ₋₁)⁺ (rₖ − Jₖ xₖ₋₁), Nₖ = Nₖ₋₁ − (Jₖ Nₖ₋₁)⁺ Jₖ Nₖ₋₁.
fn null_space(levels: &[(DMatrix<f64>, DVector<f64>)]) -> DVector<f64> {
    let mut x = DVector::zeros(7);
    let mut null = DMatrix::identity(7, 7);
    for (j, r) in levels {
        let jn = j * &null;
        let jn_pinv = pinv(&jn);
        x += &jn_pinv * (r - j * &x);
        null -= &jn_pinv * &jn;
    }
    x
}

fn joint_rows(joints: &[usize]) -> (DMatrix<f64>, DVector<f64>) {
    let mut j = DMatrix::zeros(joints.len(), 7);
    let mut r = DVector::zeros(joints.len());
    for (i, &c) in joints.iter().enumerate() {
        j[(i, c)] = 1.0;
        r[i] = -K_POST * (Q0[c] - HOME[c]);
    }
    (j, r)
}

fn expected_three_levels() -> DVector<f64> {
    let jp = position_jacobian(&Q0);
    let rp = -K_POS * (panda_tcp(&Q0).1 - goal());
    let rp = DVector::from_column_slice(rp.as_slice());
    null_space(&[
        (jp, rp),
        joint_rows(&[0, 2]),
        joint_rows(&[0, 1, 2, 3, 4, 5, 6]),
    ])
}

#[test]
fn three_levels_on_the_panda_match_the_null_space_recursion() {
    let (qd, levels) = tick_velocities(&three_level_source(1.0));
    assert_eq!(levels, 3);
    let expected = expected_three_levels();
    let qd = DVector::from_vec(qd);
    let err = (&qd - &expected).amax();
    assert!(err < 1e-6, "q̇ {qd} against {expected}: {err:e}");
    // Level 1 is met exactly; level 2 is not (it has two rows but the position leaves four
    // freedoms, so it is met too) — and level 3 only in the one freedom left.
    let jp = position_jacobian(&Q0);
    let rp = -K_POS * (panda_tcp(&Q0).1 - goal());
    assert!((&jp * &qd - DVector::from_column_slice(rp.as_slice())).amax() < 1e-6);
    let (j3, r3) = joint_rows(&[0, 1, 2, 3, 4, 5, 6]);
    assert!((&j3 * &qd - &r3).norm() > 1e-2, "level 3 cannot be met");
}

#[test]
fn priorities_do_not_trade_level_one_for_level_two() {
    let urdf = root().join("urdf/panda.urdf");
    let src = |clause: &str| {
        format!(
            "robot arm = urdf(\"{}\") initial [{}]\n\
             limits acceleration off\n\
             let q = arm.joints()\n\
             constraint a: error q[0] = 0.5 gain 1\n\
             constraint b: error q[0] = -0.5 gain 1 weight 100 {clause}\n",
            urdf.display(),
            list(&Q0)
        )
    };
    // Level 1 alone asks q̇₀ = −(q₀ − 0.5); b conflicts with it.
    let wanted = -(Q0[0] - 0.5);
    let (qd, levels) = tick_velocities(&src("priority 2"));
    assert_eq!(levels, 2);
    assert!((qd[0] - wanted).abs() < 1e-8, "{} against {wanted}", qd[0]);
    // Weighted in one level, the heavier b wins the trade: (1·r_a + 100·r_b) / 101.
    let (qd, levels) = tick_velocities(&src(""));
    assert_eq!(levels, 0);
    let weighted = (wanted + 100.0 * -(Q0[0] + 0.5)) / 101.0;
    assert!(
        (qd[0] - weighted).abs() < 1e-6,
        "{} against {weighted}",
        qd[0]
    );
    assert!((qd[0] - wanted).abs() > 0.5);
}

#[test]
fn tasl_run_of_three_levels_holds_the_position_decay() {
    let dir = std::env::temp_dir().join(format!("tasl_levels_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = dir.join("levels.task");
    std::fs::write(&task, three_level_source(2.0)).unwrap();
    let out = dir.join("out");
    let o = tasl_run(&task, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trace = Trace::read(&out);
    let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let t = trace.series("time");
    let e0 = (panda_tcp(&trace.q(0, &names)).1 - goal()).norm();
    for (i, ti) in t.iter().enumerate().step_by(100) {
        let q = trace.q(i, &names);
        // Level 1 is held exactly, so the position error decays as e⁻ᴷᵗ (to the Euler
        // step's second-order error), whatever the lower levels ask.
        let e = (panda_tcp(&q).1 - goal()).norm();
        let decay = e0 * (-K_POS * (ti - t[0])).exp();
        assert!((e - decay).abs() < 2e-3 * e0, "t={ti}: {e} against {decay}");
        // Joints 1 and 3 (level 2) follow their own decay in the freedom the position leaves.
        for c in [0, 2] {
            let want = HOME[c] + (Q0[c] - HOME[c]) * (-K_POST * (ti - t[0])).exp();
            assert!(
                (q[c] - want).abs() < 2e-3,
                "t={ti} q{c}: {} against {want}",
                q[c]
            );
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// One tick of `src` with `settings`: the joint velocities and the controller (for its
/// counters).
fn tick_with(src: &str, settings: &ControllerSettings) -> (DVector<f64>, Controller) {
    let loaded = load(src);
    let joints: Vec<_> = loaded.joints.iter().map(|(_, v)| *v).collect();
    let mut ctrl = Controller::new(loaded.task, settings).unwrap();
    ctrl.tick(0.0).unwrap();
    let v = ctrl.velocities();
    let qd = DVector::from_iterator(joints.len(), joints.iter().map(|j| v[j.index()]));
    (qd, ctrl)
}

fn clarabel(mut s: ControllerSettings) -> ControllerSettings {
    s.solver.backend = SolverKind::Clarabel;
    s
}

// ---- A soft band at level 2 ----

const K_BAND: f64 = 1.0;

/// Level 1: the tool's position; level 2: a soft band on joint 2, `lo ≤ q̇₂ ≤ hi` in velocity
/// (`target_lower`/`target_upper` chosen so); level 3: every joint to `home`.
fn band_source(lo: f64, hi: f64) -> String {
    let (lower, upper) = (Q0[1] + lo / K_BAND, Q0[1] + hi / K_BAND);
    levels_source(
        &format!(
            "constraint band: error q[1] target_lower {lower:.17} target_upper {upper:.17} gain {K_BAND} priority 2"
        ),
        1.0,
    )
}

/// Which constraint of the band the hand hierarchy found active, at level 2 and at level 3.
#[derive(Debug, PartialEq, Eq, Clone, Copy)]
enum Active {
    Neither,
    Lower,
    Upper,
}

fn projector(j: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::identity(j.ncols(), j.ncols()) - pinv(j) * j
}

/// The hierarchy by hand: level 1 `J₁ q̇ = r₁` by pseudo-inverse; level 2 the band
/// `lo ≤ a q̇ ≤ hi` in the null space of `J₁` (its distance to the band minimized, then the
/// smallest change); level 3 `J₃ q̇ ≈ r₃` in what is left, with the band held relaxed to
/// `[min(lo, a q̇₂), max(hi, a q̇₂)]`, solved by enumerating the band's active sets (free, each
/// side as an equality) and keeping the best feasible one.
fn hand_band_hierarchy(
    (j1, r1): (&DMatrix<f64>, &DVector<f64>),
    (a, lo, hi): (&DVector<f64>, f64, f64),
    (j3, r3): (&DMatrix<f64>, &DVector<f64>),
) -> (DVector<f64>, Active, Active) {
    let x1 = pinv(j1) * r1;
    let n1 = projector(j1);
    let an = DMatrix::from_row_slice(1, a.len(), a.as_slice()) * &n1;
    assert!(an.norm() > 1e-3, "the band is free in level 1's null space");
    let ax1 = a.dot(&x1);
    let (x2, level2) = if ax1 > hi {
        (
            &x1 + pinv(&an) * DVector::from_element(1, hi - ax1),
            Active::Upper,
        )
    } else if ax1 < lo {
        (
            &x1 + pinv(&an) * DVector::from_element(1, lo - ax1),
            Active::Lower,
        )
    } else {
        (x1.clone(), Active::Neither)
    };
    let ax2 = a.dot(&x2);
    let (lo2, hi2) = (lo.min(ax2), hi.max(ax2));
    let stacked = {
        let mut m = j1.clone().insert_row(j1.nrows(), 0.0);
        m.set_row(j1.nrows(), &a.transpose());
        m
    };
    let nb = projector(&stacked);
    let mut candidates = vec![(&x2 + pinv(&(j3 * &n1)) * (r3 - j3 * &x2), Active::Neither)];
    for (bound, side) in [(hi2, Active::Upper), (lo2, Active::Lower)] {
        let xb = &x2 + pinv(&an) * DVector::from_element(1, bound - ax2);
        candidates.push((&xb + pinv(&(j3 * &nb)) * (r3 - j3 * &xb), side));
    }
    let (x3, level3) = candidates
        .into_iter()
        .filter(|(x, _)| {
            let ax = a.dot(x);
            ax >= lo2 - 1e-9 && ax <= hi2 + 1e-9
        })
        .min_by(|(x, _), (y, _)| {
            let fx = (j3 * x - r3).norm();
            let fy = (j3 * y - r3).norm();
            fx.partial_cmp(&fy).unwrap()
        })
        .expect("the free or a bounded candidate is feasible");
    (x3, level2, level3)
}

/// (J₁, r₁) of the tool position at Q0.
fn reach_rows() -> (DMatrix<f64>, DVector<f64>) {
    let jp = position_jacobian(&Q0);
    let rp = -K_POS * (panda_tcp(&Q0).1 - goal());
    (jp, DVector::from_column_slice(rp.as_slice()))
}

/// Ticks the band task for the band `[lo, hi]` (on q̇₂) and checks it against the hand
/// hierarchy to 1e-6 and against Clarabel to 1e-7; returns the velocities and the active sets.
fn band_case(lo: f64, hi: f64) -> (DVector<f64>, Active, Active) {
    let (j1, r1) = reach_rows();
    let (j3, r3) = joint_rows(&[0, 1, 2, 3, 4, 5, 6]);
    let mut a = DVector::zeros(7);
    a[1] = 1.0;
    let (expected, level2, level3) = hand_band_hierarchy((&j1, &r1), (&a, lo, hi), (&j3, &r3));
    let src = band_source(lo, hi);
    let (qd, ctrl) = tick_with(&src, &settings());
    assert_eq!(ctrl.priority_levels(), 3);
    let err = (&qd - &expected).amax();
    assert!(err < 1e-6, "q̇ {qd} against {expected}: {err:e}");
    // Level 1 holds whatever the band asks.
    assert!((&j1 * &qd - &r1).amax() < 1e-6);
    let (on_clarabel, c) = tick_with(&src, &clarabel(settings()));
    assert_eq!(c.solver_fallbacks(), 0);
    let err = (&qd - &on_clarabel).amax();
    assert!(
        err < 1e-7,
        "fast {qd} against Clarabel {on_clarabel}: {err:e}"
    );
    // The levels did run on Clarabel: it reports no active-set changes, the fast path does
    // whenever the band is active at some level.
    assert_eq!(c.report().qp_iterations, 0);
    if (level2, level3) != (Active::Neither, Active::Neither) {
        assert!(ctrl.report().qp_iterations > 0);
    }
    (qd, level2, level3)
}

/// Level 1 alone and the equality-only hierarchy (position; posture), by hand.
fn band_references() -> (f64, DVector<f64>) {
    let (j1, r1) = reach_rows();
    let x1 = pinv(&j1) * &r1;
    let equalities_only = null_space(&[(j1, r1), joint_rows(&[0, 1, 2, 3, 4, 5, 6])]);
    (x1[1], equalities_only)
}

#[test]
fn a_band_met_by_every_level_is_the_equality_only_hierarchy() {
    let (after_one, without) = band_references();
    let v = without[1];
    let (qd, level2, level3) = band_case(after_one.min(v) - 0.1, after_one.max(v) + 0.1);
    assert_eq!((level2, level3), (Active::Neither, Active::Neither));
    let err = (&qd - &without).amax();
    assert!(err < 1e-6, "{qd} against {without}: {err:e}");
    // And the 2-level task without the band gives the same.
    let two = three_level_source(1.0).replace(
        "constraint some: error [q[0], q[2]] = [home[0], home[2]] gain 1 priority 2\n\
         constraint posture: error q = home gain 1 priority 3\n",
        "constraint posture: error q = home gain 1 priority 2\n",
    );
    assert!(
        two.contains("posture: error q = home gain 1 priority 2"),
        "{two}"
    );
    let (qd2, c) = tick_with(&two, &settings());
    assert_eq!(c.priority_levels(), 2);
    assert!((&qd - &qd2).amax() < 1e-8, "{qd} against {qd2}");
}

#[test]
fn a_band_that_level_three_pushes_against_holds_it_at_the_bound() {
    let (after_one, without) = band_references();
    let v = without[1];
    // The band holds what level 1 leaves but not what the posture wants.
    let (lo, hi, bound, side) = if v > after_one {
        (
            after_one - 0.1,
            0.5 * (after_one + v),
            0.5 * (after_one + v),
            Active::Upper,
        )
    } else {
        (
            0.5 * (after_one + v),
            after_one + 0.1,
            0.5 * (after_one + v),
            Active::Lower,
        )
    };
    assert!(
        (v - after_one).abs() > 1e-2,
        "the posture must move joint 2"
    );
    let (qd, level2, level3) = band_case(lo, hi);
    assert_eq!((level2, level3), (Active::Neither, side));
    assert!((qd[1] - bound).abs() < 1e-8, "{} against {bound}", qd[1]);
    assert!(
        (&qd - &without).amax() > 1e-3,
        "the band changes level 3's answer"
    );
}

#[test]
fn a_band_level_one_leaves_violated_is_met_by_level_two() {
    let (after_one, without) = band_references();
    let v = without[1];
    // A band beyond both what level 1 leaves and what the posture wants, on the far side.
    let (lo, hi, side) = if v > after_one {
        (
            after_one.min(v) - 0.15,
            after_one.min(v) - 0.05,
            Active::Upper,
        )
    } else {
        (
            after_one.max(v) + 0.05,
            after_one.max(v) + 0.15,
            Active::Lower,
        )
    };
    let (qd, level2, level3) = band_case(lo, hi);
    assert_eq!(level2, side);
    // Level 3 pulls back towards the posture: the band is at the side level 2 reached.
    assert_eq!(level3, side);
    assert!(
        qd[1] >= lo - 1e-8 && qd[1] <= hi + 1e-8,
        "{} outside [{lo}, {hi}]",
        qd[1]
    );
}

// ---- Clarabel for the levels, and the fast path's fallback ----

#[test]
fn levels_on_clarabel_agree_with_the_fast_path() {
    let urdf = root().join("urdf/panda.urdf");
    let conflict = format!(
        "robot arm = urdf(\"{}\") initial [{}]\n\
         limits acceleration off\n\
         let q = arm.joints()\n\
         constraint a: error q[0] = 0.5 gain 1\n\
         constraint b: error q[0] = -0.5 gain 1 weight 100 priority 2\n",
        urdf.display(),
        list(&Q0)
    );
    for src in [three_level_source(1.0), conflict] {
        let (fast, f) = tick_with(&src, &settings());
        let (on_clarabel, c) = tick_with(&src, &clarabel(settings()));
        assert!(f.priority_levels() >= 2);
        assert_eq!((f.solver_fallbacks(), c.solver_fallbacks()), (0, 0));
        let err = (&fast - &on_clarabel).amax();
        assert!(
            err < 1e-7,
            "fast {fast} against Clarabel {on_clarabel}: {err:e}"
        );
    }
    // A controller compiled for Clarabel itself solves its levels with it.
    let src = three_level_source(1.0);
    let (fast, _) = tick_with(&src, &settings());
    let loaded = load(&src);
    let joints: Vec<_> = loaded.joints.iter().map(|(_, v)| *v).collect();
    let mut ctrl = Controller::<ClarabelQp>::with_backend(loaded.task, &settings()).unwrap();
    ctrl.tick(0.0).unwrap();
    assert_eq!(ctrl.priority_levels(), 3);
    let v = ctrl.velocities();
    let on_clarabel = DVector::from_iterator(7, joints.iter().map(|j| v[j.index()]));
    let err = (&fast - &on_clarabel).amax();
    assert!(
        err < 1e-7,
        "fast {fast} against Clarabel {on_clarabel}: {err:e}"
    );
    // With the default regularization and damping too.
    let src = three_level_source(1.0);
    let (fast, _) = tick_with(&src, &ControllerSettings::default());
    let (on_clarabel, _) = tick_with(&src, &clarabel(ControllerSettings::default()));
    let err = (&fast - &on_clarabel).amax();
    assert!(
        err < 1e-7,
        "fast {fast} against Clarabel {on_clarabel}: {err:e}"
    );
}

#[test]
fn a_level_whose_fast_path_fails_falls_back_to_clarabel_and_is_counted() {
    // Two band rows at level 2, both violated after level 1: the dual method needs two
    // active-set changes there, one more than the limit allows.
    let (after_one, _) = band_references();
    let src = band_source(after_one + 0.05, after_one + 0.15).replace(
        "constraint band: error q[1]",
        &format!(
            "constraint band2: error q[3] target_lower {:.17} target_upper {:.17} gain 1 priority 2\n\
             constraint band: error q[1]",
            Q0[3] + 0.3,
            Q0[3] + 0.4
        ),
    );
    let (reference, r) = tick_with(&src, &settings());
    assert_eq!(r.solver_fallbacks(), 0);
    let mut limited = settings();
    limited.solver.active_set_max_iter = 1;
    let (qd, ctrl) = tick_with(&src, &limited);
    assert!(ctrl.solver_fallbacks() >= 1, "{}", ctrl.solver_fallbacks());
    assert!(ctrl.report().solver_fallback);
    let err = (&qd - &reference).amax();
    assert!(err < 1e-7, "{qd} against {reference}: {err:e}");
}

#[test]
fn tasl_run_with_clarabel_follows_the_fast_path_trajectory() {
    let (after_one, without) = band_references();
    let v = without[1];
    let (lo, hi) = if v > after_one {
        (after_one - 0.1, 0.5 * (after_one + v))
    } else {
        (0.5 * (after_one + v), after_one + 0.1)
    };
    let dir = std::env::temp_dir().join(format!("tasl_levels_clarabel_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let task = dir.join("band.task");
    std::fs::write(&task, band_source(lo, hi)).unwrap();
    let names: Vec<String> = (1..=7).map(|i| format!("panda_joint{i}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let mut traces = Vec::new();
    for (out, extra) in [
        ("fast", &[][..]),
        ("clarabel", &["--solver", "clarabel"][..]),
    ] {
        let out = dir.join(out);
        let o = tasl_run(&task, &out, extra);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        traces.push(Trace::read(&out));
    }
    assert_eq!(traces[0].rows.len(), traces[1].rows.len());
    let mut worst = 0.0f64;
    for i in 0..traces[0].rows.len() {
        let (a, b) = (traces[0].q(i, &names), traces[1].q(i, &names));
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst < 1e-7, "trajectories differ by {worst:e}");
    // The run moved: the trajectories are not both the start.
    let last = traces[0].rows.len() - 1;
    assert!((traces[0].q(last, &names)[0] - Q0[0]).abs() > 1e-2);
    std::fs::remove_dir_all(&dir).ok();
}

// ---- Damping per level, on a planar 3R arm ----

const LINKS: [f64; 3] = [1.0, 0.8, 0.6];
const DAMPING: f64 = 1.0;

fn planar_3r_urdf(dir: &Path) -> std::path::PathBuf {
    let joint = |name: &str, parent: &str, child: &str, x: f64| {
        format!(
            "<joint name=\"{name}\" type=\"revolute\"><parent link=\"{parent}\"/><child link=\"{child}\"/>\
             <origin xyz=\"{x} 0 0\" rpy=\"0 0 0\"/><axis xyz=\"0 0 1\"/>\
             <limit lower=\"-3.14\" upper=\"3.14\" velocity=\"1000\" effort=\"10\"/></joint>\n"
        )
    };
    let text = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"planar_3r\">\n<link name=\"base_link\"/>\n\
         {}<link name=\"l1\"/>\n{}<link name=\"l2\"/>\n{}<link name=\"l3\"/>\n\
         <joint name=\"tip_joint\" type=\"fixed\"><parent link=\"l3\"/><child link=\"tip\"/>\
         <origin xyz=\"{} 0 0\" rpy=\"0 0 0\"/></joint>\n<link name=\"tip\"/>\n</robot>\n",
        joint("j1", "base_link", "l1", 0.0),
        joint("j2", "l1", "l2", LINKS[0]),
        joint("j3", "l2", "l3", LINKS[1]),
        LINKS[2],
    );
    let path = dir.join("planar_3r.urdf");
    std::fs::write(&path, text).unwrap();
    path
}

/// Tip position and its Jacobian (2 × 3), in closed form.
fn planar_3r(q: &[f64; 3]) -> (DVector<f64>, DMatrix<f64>) {
    let theta = [q[0], q[0] + q[1], q[0] + q[1] + q[2]];
    let mut p = DVector::zeros(2);
    let mut j = DMatrix::zeros(2, 3);
    for i in 0..3 {
        p[0] += LINKS[i] * theta[i].cos();
        p[1] += LINKS[i] * theta[i].sin();
        for k in 0..=i {
            j[(0, k)] -= LINKS[i] * theta[i].sin();
            j[(1, k)] += LINKS[i] * theta[i].cos();
        }
    }
    (p, j)
}

const HOME_3R: [f64; 3] = [0.2, 0.5, -0.4];

fn planar_source(urdf: &Path, q0: &[f64; 3], goal: &DVector<f64>, posture: bool) -> String {
    let mut s = format!(
        "robot arm = urdf(\"{}\") initial [{}]\n\
         limits position off velocity off acceleration off\n\
         let p = origin(arm.frame(\"tip\"))\n\
         let q = arm.joints()\n\
         constraint reach: error [p.x, p.y] = [{:.17}, {:.17}] gain 1\n",
        urdf.display(),
        list(q0),
        goal[0],
        goal[1]
    );
    if posture {
        s += &format!(
            "constraint posture: error q = [{}] gain 1 priority 2\n",
            list(&HOME_3R)
        );
    }
    s
}

fn damped_settings(damping: f64) -> ControllerSettings {
    ControllerSettings {
        regularization: 1e-12,
        damping,
        ..ControllerSettings::default()
    }
}

/// `(MᵀM + νI)⁻¹ Mᵀ e`: the damped least-squares solution.
fn damped_solve(m: &DMatrix<f64>, e: &DVector<f64>, nu: f64) -> DVector<f64> {
    let n = m.ncols();
    (m.transpose() * m + DMatrix::identity(n, n) * nu)
        .lu()
        .solve(&(m.transpose() * e))
        .unwrap()
}

/// Least squares damped along the directions whose singular value is below ε, each by
/// `ν(σ) = (1 − σ²/ε²)² ν₀` (ε and ν₀ the controller's defaults): `Σ σ/(σ² + ν(σ)) v uᵀ e`
/// over the nonzero singular values, from nalgebra's SVD. Returns it and the largest `ν`.
fn filtered_solve(m: &DMatrix<f64>, e: &DVector<f64>) -> (DVector<f64>, f64) {
    let defaults = ControllerSettings::default();
    let (eps, nu0) = (defaults.damping_threshold, defaults.damping_floor);
    let svd = m.clone().svd(true, true);
    let (u, v_t) = (svd.u.unwrap(), svd.v_t.unwrap());
    let mut x = DVector::zeros(m.ncols());
    let mut largest: f64 = 0.0;
    for (i, &sigma) in svd.singular_values.iter().enumerate() {
        let nu = if sigma < eps {
            (1.0 - (sigma / eps).powi(2)).powi(2) * nu0
        } else {
            0.0
        };
        largest = largest.max(nu);
        let c = u.column(i).dot(e);
        x += v_t.row(i).transpose() * (sigma / (sigma * sigma + nu) * c);
    }
    (x, largest)
}

/// The hierarchy at `q0`: (level 1's rows, the recursion with level 1 damped along its
/// singular directions and level 2 undamped in its null space, the largest damping of level
/// 1, the undamped null-space recursion, the orthonormal null-space basis of level 1).
struct Planar {
    j1: DMatrix<f64>,
    r1: DVector<f64>,
    e2_norm: f64,
    nu: f64,
    damped: DVector<f64>,
    level_one: DVector<f64>,
    undamped: DVector<f64>,
}

fn planar_hierarchy(q0: &[f64; 3], goal: &DVector<f64>) -> Planar {
    let (p, j1) = planar_3r(q0);
    let r1 = -(&p - goal);
    let q = DVector::from_column_slice(q0);
    let r2 = -(&q - DVector::from_column_slice(&HOME_3R));
    // Level 1: filtered least squares; level 2: in the null space of J₁ (one direction, where
    // J₂ = I has its single singular value 1, far above ε: not damped).
    let (level_one, nu) = filtered_solve(&j1, &r1);
    let row = |i: usize| nalgebra::Vector3::new(j1[(i, 0)], j1[(i, 1)], j1[(i, 2)]);
    let null = row(0).cross(&row(1)).normalize();
    let basis = DMatrix::from_column_slice(3, 1, null.as_slice());
    let j2 = DMatrix::<f64>::identity(3, 3);
    let e2 = &r2 - &j2 * &level_one;
    let z = damped_solve(&(&j2 * &basis), &e2, 1e-12);
    let damped = &level_one + &basis * z;
    let undamped = {
        let x1 = pinv(&j1) * &r1;
        let n1 = projector(&j1);
        &x1 + pinv(&(&j2 * &n1)) * (&r2 - &j2 * &x1)
    };
    Planar {
        j1,
        r1,
        e2_norm: e2.norm(),
        nu,
        damped,
        level_one,
        undamped,
    }
}

#[test]
fn near_a_singularity_the_damped_levels_stay_bounded() {
    let dir = std::env::temp_dir().join(format!("tasl_levels_damping_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = planar_3r_urdf(&dir);
    // Nearly stretched out, asked to reach radially outwards (the direction it cannot move).
    let q0 = [0.3, 2e-3, 1e-3];
    let goal = planar_3r(&q0).0 * 1.05;
    let h = planar_hierarchy(&q0, &goal);
    let src = planar_source(&urdf, &q0, &goal, true);
    let (qd, ctrl) = tick_with(&src, &damped_settings(DAMPING));
    assert_eq!(ctrl.priority_levels(), 2);
    assert!(h.nu > 0.0 && (ctrl.report().damping - h.nu).abs() < 1e-9 * h.nu);
    let err = (&qd - &h.damped).amax();
    assert!(
        err < 1e-7 * (1.0 + h.damped.amax()),
        "{qd} against {}: {err:e}",
        h.damped
    );
    // The filter's bound: a gain of at most 1/ε from level 1's demand in every direction
    // (σ/(σ² + ν(σ)) peaks at σ = ε); level 2's single direction has gain 1.
    let eps = ControllerSettings::default().damping_threshold;
    let bound = h.r1.norm() / eps + h.e2_norm;
    assert!(qd.norm() <= bound, "‖q̇‖ {} above {bound}", qd.norm());
    // Without damping the same tick asks for far more.
    let (undamped, _) = tick_with(&src, &damped_settings(0.0));
    assert!(
        undamped.norm() > 10.0 * bound,
        "undamped ‖q̇‖ {} against the damped bound {bound}",
        undamped.norm()
    );
    // Level 1 is the single damped QP of its rows: the task with that level alone gives the
    // same velocity, and the levels change it only in the null space of J₁.
    let (single, s) = tick_with(
        &planar_source(&urdf, &q0, &goal, false),
        &damped_settings(DAMPING),
    );
    assert_eq!(s.priority_levels(), 0);
    let err = (&single - &h.level_one).amax();
    assert!(
        err < 1e-7 * (1.0 + h.level_one.amax()),
        "{single} against {}",
        h.level_one
    );
    let moved = &h.j1 * (&qd - &single);
    assert!(moved.amax() < 1e-8, "level 2 moved level 1 by {moved}");
    // On Clarabel too, at its tightest tolerances: level 1's filtered demand leaves the QP
    // nearly singular along the lost direction (only the regularization weighs it), where
    // Clarabel's default 1e-10 gap leaves its answer 1.2e-7 from the fast path's.
    let mut tight = clarabel(damped_settings(DAMPING));
    tight.solver.max_iter = 1000;
    tight.solver.tol_gap_abs = 1e-14;
    tight.solver.tol_gap_rel = 1e-14;
    tight.solver.tol_feas = 1e-13;
    let (on_clarabel, _) = tick_with(&src, &tight);
    let err = (&on_clarabel - &h.damped).amax();
    assert!(
        err < 1e-7 * (1.0 + h.damped.amax()),
        "Clarabel {on_clarabel} against {}: {err:e}",
        h.damped
    );
    let err = (&qd - &on_clarabel).amax();
    assert!(
        err < 1e-7,
        "fast {qd} against Clarabel {on_clarabel}: {err:e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// Away from its singularity the arm is solved undamped: the levels are the undamped
/// null-space recursion (the old damping, on everywhere, biased them by ν/σ²).
#[test]
fn away_from_singularities_the_levels_are_not_damped() {
    let dir = std::env::temp_dir().join(format!("tasl_levels_bias_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = planar_3r_urdf(&dir);
    let q0 = [0.3, 1.0, -0.8];
    let goal = planar_3r(&q0).0 + DVector::from_column_slice(&[0.05, -0.03]);
    let h = planar_hierarchy(&q0, &goal);
    assert_eq!(h.nu, 0.0, "well-conditioned: σ_min(J₁) is above ε");
    let (qd, ctrl) = tick_with(
        &planar_source(&urdf, &q0, &goal, true),
        &damped_settings(DAMPING),
    );
    assert_eq!(ctrl.priority_levels(), 2);
    assert_eq!(ctrl.report().damping, 0.0);
    let err = (&qd - &h.undamped).amax();
    assert!(err < 1e-9, "{qd} against {}: {err:e}", h.undamped);
    let (undamped, _) = tick_with(
        &planar_source(&urdf, &q0, &goal, true),
        &damped_settings(0.0),
    );
    assert_eq!(undamped, qd);
    std::fs::remove_dir_all(&dir).ok();
}
