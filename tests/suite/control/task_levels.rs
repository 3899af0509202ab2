//! `priority N` in a task, compiled and ticked: a 3-level task on the 7-joint Panda against
//! the null-space recursion (Siciliano & Slotine) on Jacobians taken by central differences
//! of an independent forward kinematics (Franka's DH parameters), a conflict that weights
//! trade off and priorities do not, and the `tasl run` trace of a 3-level task.

use crate::run_common::{panda_tcp, root, tasl_run, Trace};
use nalgebra::{DMatrix, DVector, Vector3};
use std::path::Path;
use tasl::control::{Controller, ControllerSettings};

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
    let g = goal();
    format!(
        "robot arm = urdf(\"{urdf}\") initial [{q0}]\n\
         limits acceleration off\n\
         let tcp = arm.frame(\"tcp\")\n\
         let q = arm.joints()\n\
         const home = [{home}]\n\
         const goal = vector({gx:.17}, {gy:.17}, {gz:.17})\n\
         constraint reach: error origin(tcp) = goal gain {K_POS}\n\
         constraint some: error [q[0], q[2]] = [home[0], home[2]] gain {K_POST} priority 2\n\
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
fn a_soft_band_with_several_levels_is_refused() {
    let src = format!(
        "robot arm = urdf(\"{}\")\nlet q = arm.joints()\n\
         constraint a: error q[0] = 0.5 gain 1\n\
         constraint b: error q[1] target_lower 0 gain 1 priority 2\n",
        root().join("urdf/panda.urdf").display()
    );
    let err = Controller::new(load(&src).task, &settings()).unwrap_err();
    assert_eq!(err.code(), "soft_band_with_levels");
    assert!(err.to_string().contains("'b[0]'") || err.to_string().contains("'b'"));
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
