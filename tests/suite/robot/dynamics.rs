//! Rigid-body dynamics (`tasl::dynamics`): RNEA, M(q), G(q), C(q, q̇)q̇ and the external wrench
//! of eq. 9.
//!
//! References independent of the code under test: the planar 2R arm's closed-form dynamics
//! (Spong, Hutchinson and Vidyasagar, ch. 7); the Lagrangian route, with G = ∂V/∂q from the
//! potential energy and C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀMq̇)/∂q by central finite differences of M; and
//! M from the links' Jacobians against RNEA's columns (two different algorithms).
use nalgebra::{DMatrix, DVector, Vector3, Vector6};
use std::path::Path;
use tasl::dynamics::{
    bias_torques, check_inertials, external_wrench, gravity_torques, mass_matrix, rnea,
    standard_gravity, DynamicsError, Motion, DEFAULT_WRENCH_DAMPING,
};
use tasl::robot::RobotModel;

fn urdf(name: &str) -> RobotModel {
    RobotModel::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("urdf")
            .join(name),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64) / ((1u64 << 53) as f64)
}

fn random(seed: &mut u64, n: usize, scale: f64) -> Vec<f64> {
    (0..n).map(|_| scale * (2.0 * lcg(seed) - 1.0)).collect()
}

/// A random configuration inside the joint limits.
fn random_q(model: &RobotModel, seed: &mut u64) -> Vec<f64> {
    model
        .independent_joints()
        .iter()
        .map(|&j| {
            let l = &model.joints()[j].limits;
            let (lo, hi) = (
                l.lower.unwrap_or(-3.0).max(-3.0),
                l.upper.unwrap_or(3.0).min(3.0),
            );
            lo + (hi - lo) * lcg(seed)
        })
        .collect()
}

// planar_2r.urdf: l1 = 1, centres of mass at 0.5 and 0.4, masses 1 and 0.8, izz as below.
const M1: f64 = 1.0;
const M2: f64 = 0.8;
const L1: f64 = 1.0;
const C1: f64 = 0.5;
const C2: f64 = 0.4;
const I1: f64 = 0.083558333333333;
const I2: f64 = 0.042846666666667;

/// τ of the planar 2R arm, gravity g along the base's −y (the arm's plane vertical).
fn two_link_closed_form(q: &[f64], qd: &[f64], qdd: &[f64], g: f64) -> [f64; 2] {
    let (c2, s2) = (q[1].cos(), q[1].sin());
    let m11 = M1 * C1 * C1 + I1 + M2 * (L1 * L1 + C2 * C2 + 2.0 * L1 * C2 * c2) + I2;
    let m12 = M2 * (C2 * C2 + L1 * C2 * c2) + I2;
    let m22 = M2 * C2 * C2 + I2;
    let h = -M2 * L1 * C2 * s2;
    let g1 = (M1 * C1 + M2 * L1) * g * q[0].cos() + M2 * C2 * g * (q[0] + q[1]).cos();
    let g2 = M2 * C2 * g * (q[0] + q[1]).cos();
    [
        m11 * qdd[0] + m12 * qdd[1] + h * qd[1] * qd[1] + 2.0 * h * qd[0] * qd[1] + g1,
        m12 * qdd[0] + m22 * qdd[1] - h * qd[0] * qd[0] + g2,
    ]
}

#[test]
fn two_link_arm_matches_the_closed_form() {
    let model = urdf("planar_2r.urdf");
    let gravity = Vector3::new(0.0, -9.81, 0.0);
    let mut seed = 7;
    for _ in 0..50 {
        let q = random(&mut seed, 2, 3.0);
        let qd = random(&mut seed, 2, 2.0);
        let qdd = random(&mut seed, 2, 5.0);
        let tau = rnea(&model, &q, &qd, &qdd, &gravity).unwrap();
        let want = two_link_closed_form(&q, &qd, &qdd, 9.81);
        for k in 0..2 {
            assert!(
                (tau[k] - want[k]).abs() < 1e-9 * (1.0 + want[k].abs()),
                "q {q:?} qd {qd:?} qdd {qdd:?}: tau {tau} vs {want:?}"
            );
        }
        let m = mass_matrix(&model, &q).unwrap();
        let zero = [0.0; 2];
        for j in 0..2 {
            let mut e = [0.0; 2];
            e[j] = 1.0;
            let col = two_link_closed_form(&q, &zero, &e, 0.0);
            for i in 0..2 {
                assert!((m[(i, j)] - col[i]).abs() < 1e-9, "M {m} vs column {col:?}");
            }
        }
    }
}

/// Potential energy V(q) = −Σ m gᵀ p_com, from forward kinematics alone.
fn potential(model: &RobotModel, q: &[f64], g: &Vector3<f64>) -> f64 {
    let poses = model.forward_kinematics(q).unwrap();
    model
        .links()
        .iter()
        .zip(&poses)
        .filter_map(|(l, pose)| {
            l.inertial
                .as_ref()
                .map(|i| -i.mass * g.dot(&(pose * i.origin).translation.vector))
        })
        .sum()
}

/// On three real arms (one with mimic joints): M from Jacobians equals RNEA's unit-acceleration
/// columns; G equals ∂V/∂q; C q̇ equals the Lagrangian Ṁq̇ − ½∂(q̇ᵀMq̇)/∂q; M is symmetric
/// positive definite.
#[test]
fn rnea_agrees_with_the_lagrangian_route_on_real_arms() {
    let g = standard_gravity();
    let h = 1e-6;
    for name in ["ur5e.urdf", "panda.urdf", "two_arm_gripper.urdf"] {
        let model = urdf(name);
        let n = model.dof();
        let mut seed = 11;
        for _ in 0..10 {
            let q = random_q(&model, &mut seed);
            let qd = random(&mut seed, n, 1.5);
            let m = mass_matrix(&model, &q).unwrap();
            let eig = m.clone().symmetric_eigenvalues();
            if name == "two_arm_gripper.urdf" {
                // Some of its links carry no mass: semi-definite.
                assert!(eig.min() > -1e-12 * eig.max(), "{name}: M is PSD: {eig}");
            } else {
                assert!(eig.min() > 0.0, "{name}: M is positive definite: {eig}");
            }
            let zero = vec![0.0; n];
            let scale = m.abs().max();
            for j in 0..n {
                let mut e = zero.clone();
                e[j] = 1.0;
                let col = rnea(&model, &q, &zero, &e, &Vector3::zeros()).unwrap();
                for i in 0..n {
                    assert!(
                        (col[i] - m[(i, j)]).abs() < 1e-10 * scale,
                        "{name}: M[{i},{j}] {} vs RNEA {}",
                        m[(i, j)],
                        col[i]
                    );
                }
            }
            let grav = gravity_torques(&model, &q, &g).unwrap();
            for i in 0..n {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let dv = (potential(&model, &qp, &g) - potential(&model, &qm, &g)) / (2.0 * h);
                assert!(
                    (grav[i] - dv).abs() < 1e-6 * (1.0 + dv.abs()),
                    "{name}: G[{i}] {} vs dV/dq {dv}",
                    grav[i]
                );
            }
            // Lagrangian Coriolis/centrifugal torques from finite differences of M.
            let qdv = DVector::from_column_slice(&qd);
            let shifted =
                |s: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(a, b)| a + s * b).collect() };
            let mdot = (mass_matrix(&model, &shifted(h)).unwrap()
                - mass_matrix(&model, &shifted(-h)).unwrap())
                / (2.0 * h);
            let mut lagrange = &mdot * &qdv;
            for i in 0..n {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                let ke = |qq: &[f64]| {
                    let mm: DMatrix<f64> = mass_matrix(&model, qq).unwrap();
                    (qdv.transpose() * mm * &qdv)[(0, 0)]
                };
                lagrange[i] -= 0.5 * (ke(&qp) - ke(&qm)) / (2.0 * h);
            }
            let coriolis = bias_torques(&model, &q, &qd, &Vector3::zeros()).unwrap();
            for i in 0..n {
                assert!(
                    (coriolis[i] - lagrange[i]).abs() < 1e-6 * (1.0 + lagrange[i].abs()),
                    "{name}: (C qd)[{i}] {} vs Lagrangian {}",
                    coriolis[i],
                    lagrange[i]
                );
            }
            // τ = M q̈ + C q̇ + G, assembled.
            let qdd = random(&mut seed, n, 3.0);
            let tau = rnea(&model, &q, &qd, &qdd, &g).unwrap();
            let assembled =
                &m * DVector::from_column_slice(&qdd) + bias_torques(&model, &q, &qd, &g).unwrap();
            assert!((tau - assembled).amax() < 1e-9 * (1.0 + scale));
        }
    }
}

/// Eq. 9 recovers a wrench applied at the tip: exactly (to rounding) without damping where
/// the arm is far from singular, within the documented 1e-4 with the default damping, and
/// bounded near a singularity.
#[test]
fn external_wrench_is_recovered_from_joint_torques() {
    let model = urdf("ur5e.urdf");
    let tool0 = model.link_index("tool0").unwrap();
    let g = standard_gravity();
    let q = [0.3, -1.2, 1.4, -1.5, -1.4, 0.2];
    let qd = [0.1, -0.2, 0.3, 0.1, 0.0, -0.2];
    let qdd = [0.5, 0.1, -0.3, 0.2, 0.4, 0.0];
    let applied = Vector6::new(12.0, -5.0, 20.0, 0.8, -1.1, 0.3);
    let jac = model.jacobian(&q, tool0).unwrap();
    let tau = rnea(&model, &q, &qd, &qdd, &g).unwrap() + jac.transpose() * applied;
    let exact = external_wrench(
        &model,
        tool0,
        &Motion {
            q: &q,
            qd: &qd,
            qdd: &qdd,
        },
        tau.as_slice(),
        &g,
        0.0,
    )
    .unwrap();
    assert!((exact - applied).amax() < 1e-9, "{exact} vs {applied}");
    let damped = external_wrench(
        &model,
        tool0,
        &Motion {
            q: &q,
            qd: &qd,
            qdd: &qdd,
        },
        tau.as_slice(),
        &g,
        DEFAULT_WRENCH_DAMPING,
    )
    .unwrap();
    let svd = jac.clone().svd(false, false);
    let sigma_min = svd.singular_values.min();
    assert!(
        sigma_min > 0.05,
        "a well-conditioned pose: σ_min {sigma_min}"
    );
    // Damping shrinks each singular direction by σ²/(σ² + λ²).
    let bound = DEFAULT_WRENCH_DAMPING.powi(2) / (sigma_min.powi(2)) * applied.norm();
    assert!(
        (damped - applied).norm() <= bound * 1.01,
        "damped error {} above {bound}",
        (damped - applied).norm()
    );
    // Stretched out (elbow at 0): the damped estimate stays bounded by 1/(2λ) per unit torque.
    let q_sing = [0.3, -1.2, 1e-6, -1.5, -1.4, 0.2];
    let residual = DVector::from_element(6, 1.0);
    let tau = rnea(&model, &q_sing, &[0.0; 6], &[0.0; 6], &g).unwrap() + &residual;
    let w = external_wrench(
        &model,
        tool0,
        &Motion {
            q: &q_sing,
            qd: &[0.0; 6],
            qdd: &[0.0; 6],
        },
        tau.as_slice(),
        &g,
        DEFAULT_WRENCH_DAMPING,
    )
    .unwrap();
    assert!(
        w.norm() <= residual.norm() / (2.0 * DEFAULT_WRENCH_DAMPING) * 1.0001,
        "bounded near the singularity: {}",
        w.norm()
    );
}

#[test]
fn bad_vectors_are_errors_naming_the_joint() {
    let model = urdf("ur5e.urdf");
    let q = [0.0; 6];
    let err = rnea(&model, &q, &[0.0; 5], &[0.0; 6], &standard_gravity()).unwrap_err();
    assert!(
        matches!(
            err,
            DynamicsError::WrongLength {
                expected: 6,
                got: 5,
                ..
            }
        ),
        "{err}"
    );
    let mut qd = [0.0; 6];
    qd[2] = f64::NAN;
    let err = rnea(&model, &q, &qd, &[0.0; 6], &standard_gravity()).unwrap_err();
    assert!(err.to_string().contains("elbow_joint"), "{err}");
    let err = external_wrench(
        &model,
        6,
        &Motion {
            q: &q,
            qd: &[0.0; 6],
            qdd: &[0.0; 6],
        },
        &[0.0; 6],
        &standard_gravity(),
        -1.0,
    )
    .unwrap_err();
    assert!(matches!(err, DynamicsError::BadDamping(_)), "{err}");
}

/// Non-physical inertials are named by link; the shipped arms have none.
#[test]
fn non_physical_inertials_are_reported_by_link() {
    for name in [
        "ur5e.urdf",
        "panda.urdf",
        "planar_2r.urdf",
        "two_arm_gripper.urdf",
    ] {
        let problems = check_inertials(&urdf(name));
        assert!(problems.is_empty(), "{name}: {problems:?}");
    }
    let inertial = |m: &str, ixx: &str, iyy: &str, izz: &str| {
        format!(
            r#"<inertial><mass value="{m}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>"#
        )
    };
    let text = format!(
        r#"<robot name="bad">
  <link name="base"/>
  <link name="flat">{}</link>
  <link name="impossible">{}</link>
  <link name="fine">{}</link>
  <joint name="b" type="fixed"><parent link="base"/><child link="flat"/></joint>
  <joint name="c" type="fixed"><parent link="base"/><child link="impossible"/></joint>
  <joint name="d" type="fixed"><parent link="base"/><child link="fine"/></joint>
</robot>"#,
        inertial("1", "0.1", "0.1", "0"),
        inertial("1", "0.01", "0.01", "0.1"),
        inertial("1", "0.01", "0.01", "0.02"),
    );
    let model = RobotModel::from_str(&text, "bad.urdf").unwrap();
    let problems = check_inertials(&model);
    let links: Vec<&str> = problems.iter().map(|p| p.link.as_str()).collect();
    assert_eq!(links, ["flat", "impossible"], "{problems:?}");
    assert!(
        problems[0].to_string().starts_with("link 'flat': "),
        "{}",
        problems[0]
    );
    assert!(
        problems[0].what.contains("positive definite"),
        "{}",
        problems[0]
    );
    assert!(problems[1].what.contains("triangle"), "{}", problems[1]);
    // A negative mass is already refused when the URDF loads, naming the link.
    let negative = text.replace(r#"<mass value="1"/>"#, r#"<mass value="-1"/>"#);
    let err = RobotModel::from_str(&negative, "bad.urdf")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("'flat'") && err.contains("negative mass"),
        "{err}"
    );
}
