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
use tasl::support::random::SplitMix64 as Rng;

fn urdf(name: &str) -> RobotModel {
    RobotModel::from_file(Path::new(env!("TASL_ROOT")).join("urdf").join(name))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Uniform in [0, 1).
fn uniform(seed: &mut Rng) -> f64 {
    seed.uniform()
}

fn random(seed: &mut Rng, n: usize, scale: f64) -> Vec<f64> {
    (0..n)
        .map(|_| scale * (2.0 * uniform(seed) - 1.0))
        .collect()
}

/// A random configuration inside the joint limits.
fn random_q(model: &RobotModel, seed: &mut Rng) -> Vec<f64> {
    model
        .independent_joints()
        .iter()
        .map(|&j| {
            let l = &model.joints()[j].limits;
            let (lo, hi) = (
                l.lower.unwrap_or(-3.0).max(-3.0),
                l.upper.unwrap_or(3.0).min(3.0),
            );
            lo + (hi - lo) * uniform(seed)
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
    let mut seed = Rng::new(7);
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
        let mut seed = Rng::new(11);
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

mod identification {
    use super::{random, random_q, urdf, Rng};
    use nalgebra::DVector;
    use tasl::dynamics::identify::{
        identify, regressor, DynamicsParams, IdentifyOptions, LinkParams, Sample, PARAMS_PER_LINK,
    };
    use tasl::dynamics::{rnea, standard_gravity, Motion};

    fn gaussian(seed: &mut Rng) -> f64 {
        seed.normal()
    }

    /// The regressor (linear parameters about each link origin) times the URDF's parameters
    /// is the RNEA of the URDF's inertials (about each centre of mass): two parametrizations.
    #[test]
    fn regressor_times_urdf_parameters_is_rnea() {
        for name in ["ur5e.urdf", "panda.urdf", "two_arm_gripper.urdf"] {
            let model = urdf(name);
            let n = model.dof();
            let params = DynamicsParams::from_urdf(&model);
            let pi = DVector::from_iterator(
                PARAMS_PER_LINK * params.params.len(),
                params.params.iter().flat_map(|p| p.to_vector()),
            );
            let mut seed = Rng::new(19);
            for _ in 0..5 {
                let q = random_q(&model, &mut seed);
                let qd = random(&mut seed, n, 1.5);
                let qdd = random(&mut seed, n, 3.0);
                let motion = Motion {
                    q: &q,
                    qd: &qd,
                    qdd: &qdd,
                };
                let y = regressor(&model, &motion, &standard_gravity()).unwrap();
                let tau = rnea(&model, &q, &qd, &qdd, &standard_gravity()).unwrap();
                let err = (&y * &pi - &tau).amax();
                assert!(err < 1e-10 * (1.0 + tau.amax()), "{name}: {err}");
            }
        }
    }

    /// A UR5e whose inertials differ from the URDF's (masses +20 %, centres of mass moved),
    /// with joint friction, simulated by the RNEA of those inertials plus 0.05 N·m of torque
    /// noise: identification from 40 static poses and 150 moving samples predicts held-out
    /// torques to the noise level, and its residual is the noise.
    #[test]
    fn identified_parameters_predict_held_out_torques() {
        let nominal = urdf("ur5e.urdf");
        // The "real" robot: every mass 1.2 times the URDF's (its inertia too, the shape kept),
        // every centre of mass 1 cm further along x.
        let truth_params: Vec<LinkParams> = nominal
            .links()
            .iter()
            .map(|l| match &l.inertial {
                Some(i) => {
                    let mut i = i.clone();
                    i.mass *= 1.2;
                    i.inertia *= 1.2;
                    i.origin.translation.vector.x += 0.01;
                    LinkParams::from_inertial(&i)
                }
                None => LinkParams::from_vector(&[0.0; PARAMS_PER_LINK]),
            })
            .collect();
        let n = nominal.dof();
        let viscous: Vec<f64> = (0..n).map(|j| 0.5 + 0.1 * j as f64).collect();
        let coulomb: Vec<f64> = (0..n).map(|j| 0.8 - 0.05 * j as f64).collect();
        let sigma = 0.05;
        let mut seed = Rng::new(23);
        let simulate = |q: Vec<f64>, qd: Vec<f64>, qdd: Vec<f64>, seed: &mut Rng| {
            let motion = Motion {
                q: &q,
                qd: &qd,
                qdd: &qdd,
            };
            let mut tau = tasl::dynamics::identify::rnea_linear(
                &nominal,
                &truth_params,
                &motion,
                &standard_gravity(),
            )
            .unwrap();
            for j in 0..n {
                let s = if qd[j] > 0.0 {
                    1.0
                } else if qd[j] < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                tau[j] += viscous[j] * qd[j] + coulomb[j] * s;
            }
            let exact = tau.clone();
            for j in 0..n {
                tau[j] += sigma * gaussian(seed);
            }
            (
                Sample {
                    t: 0.0,
                    q,
                    qd,
                    qdd,
                    tau: tau.as_slice().to_vec(),
                },
                exact,
            )
        };
        let mut samples = Vec::new();
        for _ in 0..40 {
            let q = random_q(&nominal, &mut seed);
            samples.push(simulate(q, vec![0.0; n], vec![0.0; n], &mut seed).0);
        }
        for _ in 0..150 {
            let q = random_q(&nominal, &mut seed);
            let qd = random(&mut seed, n, 1.5);
            let qdd = random(&mut seed, n, 3.0);
            samples.push(simulate(q, qd, qdd, &mut seed).0);
        }
        let fit = identify(&nominal, &samples, &IdentifyOptions::default()).unwrap();
        assert_eq!(fit.report.static_samples, 40);
        assert_eq!(fit.report.moving_samples, 150);
        for (j, r) in fit.report.full_rms.iter().enumerate() {
            assert!(
                *r < 1.5 * sigma,
                "joint {j}: residual {r} N·m against noise {sigma}"
            );
        }
        // Held-out motions: the prediction error is at the noise level (or below), while the
        // URDF's own parameters are off by newtons.
        let (mut worst, mut urdf_worst) = (0.0f64, 0.0f64);
        for _ in 0..50 {
            let q = random_q(&nominal, &mut seed);
            let qd = random(&mut seed, n, 1.5);
            let qdd = random(&mut seed, n, 3.0);
            let (_, exact) = simulate(q.clone(), qd.clone(), qdd.clone(), &mut seed);
            let motion = Motion {
                q: &q,
                qd: &qd,
                qdd: &qdd,
            };
            let predicted = fit.torques(&nominal, &motion).unwrap();
            worst = worst.max((&predicted - &exact).amax());
            let urdf_tau = rnea(&nominal, &q, &qd, &qdd, &standard_gravity()).unwrap();
            urdf_worst = urdf_worst.max((&urdf_tau - &exact).amax());
        }
        eprintln!("held-out worst |Δτ|: identified {worst:.4} N·m, URDF {urdf_worst:.3} N·m");
        assert!(worst < 3.0 * sigma, "identified model off by {worst} N·m");
        assert!(
            urdf_worst > 20.0 * worst,
            "the URDF's parameters are visibly wrong"
        );
    }

    /// Recordings: derivatives by central differences when absent (exact for a quadratic
    /// q(t)), and bad input named by file, row, line and column.
    #[test]
    fn recordings_are_read_and_bad_cells_named() {
        use tasl::dynamics::recording::{read_recording, RecordingError};
        let model = urdf("planar_2r.urdf");
        let mut text = String::from("time,q.joint1,q.joint2,tau.joint1,tau.joint2\n");
        for k in 0..5 {
            let t = 0.1 * k as f64;
            // q1 = t², q2 = 1 - t: q̇ = (2t, -1), q̈ = (2, 0).
            text += &format!("{t},{},{},1,2\n", t * t, 1.0 - t);
        }
        let samples = read_recording(&model, &text, "rec.csv").unwrap();
        assert_eq!(samples.len(), 3, "the ends have no central difference");
        for s in &samples {
            assert!((s.qd[0] - 2.0 * s.t).abs() < 1e-9 && (s.qd[1] + 1.0).abs() < 1e-9);
            assert!(
                (s.qdd[0] - 2.0).abs() < 1e-6 && s.qdd[1].abs() < 1e-6,
                "{s:?}"
            );
        }
        let bad = text.replace("0.2,0.04000000000000001,0.8,1,2", "0.2,abc,0.8,1,2");
        assert_ne!(bad, text);
        let err = read_recording(&model, &bad, "rec.csv").unwrap_err();
        assert!(
            matches!(&err, RecordingError::Value { row: 3, line: 4, column, .. } if column == "q.joint1"),
            "{err}"
        );
        assert!(
            err.to_string()
                .starts_with("rec.csv: row 3 (line 4), column `q.joint1`"),
            "{err}"
        );
        let err = read_recording(&model, "time,q.joint1,q.joint2\n0,0,0\n", "rec.csv").unwrap_err();
        assert!(err.to_string().contains("no column `tau.joint1`"), "{err}");
        let back =
            "time,q.joint1,q.joint2,tau.joint1,tau.joint2\n0,0,0,0,0\n0,0,0,0,0\n0.1,0,0,0,0\n";
        let err = read_recording(&model, back, "rec.csv").unwrap_err();
        assert!(matches!(err, RecordingError::Time { row: 2, .. }), "{err}");
    }

    /// Without stops there is nothing to fit gravity on: a clear error, not a guess.
    #[test]
    fn identification_without_static_samples_is_an_error() {
        let model = urdf("planar_2r.urdf");
        let moving: Vec<Sample> = (0..20)
            .map(|k| Sample {
                t: k as f64,
                q: vec![0.1 * k as f64, 0.0],
                qd: vec![1.0, 0.5],
                qdd: vec![0.0, 0.0],
                tau: vec![0.0, 0.0],
            })
            .collect();
        let err = identify(&model, &moving, &IdentifyOptions::default()).unwrap_err();
        assert!(err.to_string().contains("0 static samples"), "{err}");
    }
}
