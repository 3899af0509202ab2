//! Numeric kinematics of `tasl::robot` against independent references: closed forms, standard
//! and modified DH products written out here, central finite differences, and hand-derived
//! poses for a tree-shaped robot with mimic joints.
use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Vector3};
use std::f64::consts::PI;
use tasl::robot::RobotModel;
use tasl::support::random::SplitMix64 as Rng;

fn load(name: &str) -> RobotModel {
    let path = format!("{}/urdf/{name}", env!("TASL_ROOT"));
    RobotModel::from_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// A random configuration inside the position limits (±π for continuous joints).
fn random_q(model: &RobotModel, rng: &mut Rng) -> Vec<f64> {
    model
        .independent_joints()
        .iter()
        .map(|&k| {
            let l = &model.joints()[k].limits;
            rng.range(l.lower.unwrap_or(-PI), l.upper.unwrap_or(PI))
        })
        .collect()
}

fn rot_z(t: f64) -> Matrix4<f64> {
    let (s, c) = t.sin_cos();
    Matrix4::new(c, -s, 0., 0., s, c, 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.)
}
fn rot_x(t: f64) -> Matrix4<f64> {
    let (s, c) = t.sin_cos();
    Matrix4::new(1., 0., 0., 0., 0., c, -s, 0., 0., s, c, 0., 0., 0., 0., 1.)
}
fn trans(x: f64, y: f64, z: f64) -> Matrix4<f64> {
    Matrix4::new(1., 0., 0., x, 0., 1., 0., y, 0., 0., 1., z, 0., 0., 0., 1.)
}

/// Position and rotation errors (m, rad) between a homogeneous matrix and an isometry.
fn pose_error(t: &Matrix4<f64>, iso: &Isometry3<f64>) -> (f64, f64) {
    let m = iso.to_homogeneous();
    let dp = (t.fixed_view::<3, 1>(0, 3) - m.fixed_view::<3, 1>(0, 3)).norm();
    let ra: Matrix3<f64> = t.fixed_view::<3, 3>(0, 0).into();
    let rb: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into();
    (dp, rotation_angle_between(&ra, &rb))
}

/// Angle of Ra Rbᵀ from the Frobenius distance, ‖Ra − Rb‖ = 2√2 sin(θ/2); unlike acos of the
/// trace this stays accurate for tiny angles.
fn rotation_angle_between(ra: &Matrix3<f64>, rb: &Matrix3<f64>) -> f64 {
    2.0 * ((ra - rb).norm() / (2.0 * 2f64.sqrt())).min(1.0).asin()
}

#[test]
fn planar_2r_matches_closed_form() {
    let m = load("planar_2r.urdf");
    assert_eq!(m.dof(), 2);
    let tip = m.link_index("tip").unwrap();
    let mut rng = Rng::new(1);
    for _ in 0..100 {
        let q = random_q(&m, &mut rng);
        let (q1, q12) = (q[0], q[0] + q[1]);
        let (l1, l2) = (1.0, 0.8);
        let expected = Vector3::new(
            l1 * q1.cos() + l2 * q12.cos(),
            l1 * q1.sin() + l2 * q12.sin(),
            0.0,
        );
        let pose = m.forward_kinematics(&q).unwrap()[tip];
        assert!((pose.translation.vector - expected).norm() < 1e-12);
        let expected_r = Rotation3::from_axis_angle(&Vector3::z_axis(), q12);
        let r = pose.rotation.to_rotation_matrix();
        assert!(rotation_angle_between(r.matrix(), expected_r.matrix()) < 1e-12);
        let j = m.jacobian(&q, tip).unwrap();
        #[rustfmt::skip]
        let expected_j = [
            [-l1 * q1.sin() - l2 * q12.sin(), -l2 * q12.sin()],
            [l1 * q1.cos() + l2 * q12.cos(), l2 * q12.cos()],
            [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0],
        ];
        for (r, row) in expected_j.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                assert!(
                    (j[(r, c)] - v).abs() < 1e-12,
                    "J[{r},{c}] = {} vs {v}",
                    j[(r, c)]
                );
            }
        }
    }
}

/// UR5e flange pose by standard DH: T_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i).
fn ur5e_dh(q: &[f64]) -> Matrix4<f64> {
    let d = [0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996];
    let a = [0.0, -0.425, -0.3922, 0.0, 0.0, 0.0];
    let alpha = [PI / 2.0, 0.0, 0.0, PI / 2.0, -PI / 2.0, 0.0];
    (0..6).fold(Matrix4::<f64>::identity(), |t, i| {
        t * rot_z(q[i]) * trans(0.0, 0.0, d[i]) * trans(a[i], 0.0, 0.0) * rot_x(alpha[i])
    })
}

#[test]
fn ur5e_matches_standard_dh() {
    let m = load("ur5e.urdf");
    let names: Vec<&str> = m
        .independent_joints()
        .iter()
        .map(|&k| m.joints()[k].name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "shoulder_pan_joint",
            "shoulder_lift_joint",
            "elbow_joint",
            "wrist_1_joint",
            "wrist_2_joint",
            "wrist_3_joint"
        ]
    );
    let tool0 = m.link_index("tool0").unwrap();
    let tcp = m.link_index("tcp").unwrap();
    let mut rng = Rng::new(2);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let q = random_q(&m, &mut rng);
        let poses = m.forward_kinematics(&q).unwrap();
        let t = ur5e_dh(&q);
        // tool0 is DH frame 6 itself: no offset.
        let (dp, dr) = pose_error(&t, &poses[tool0]);
        let (dp2, dr2) = pose_error(&(t * trans(0.0, 0.0, 0.1)), &poses[tcp]);
        worst_p = worst_p.max(dp).max(dp2);
        worst_r = worst_r.max(dr).max(dr2);
    }
    eprintln!("ur5e vs DH: {worst_p:e} m, {worst_r:e} rad");
    assert!(
        worst_p <= 1e-9 && worst_r <= 1e-9,
        "{worst_p} m, {worst_r} rad"
    );
}

/// Panda flange pose by modified DH: T_i = Rx(α_i) Tx(a_i) Rz(θ_i) Tz(d_i), flange d = 0.107.
fn panda_dh(q: &[f64]) -> Matrix4<f64> {
    let a = [0.0, 0.0, 0.0, 0.0825, -0.0825, 0.0, 0.088];
    let d = [0.333, 0.0, 0.316, 0.0, 0.384, 0.0, 0.0];
    let alpha = [
        0.0,
        -PI / 2.0,
        PI / 2.0,
        PI / 2.0,
        -PI / 2.0,
        PI / 2.0,
        PI / 2.0,
    ];
    let t = (0..7).fold(Matrix4::<f64>::identity(), |t, i| {
        t * rot_x(alpha[i]) * trans(a[i], 0.0, 0.0) * rot_z(q[i]) * trans(0.0, 0.0, d[i])
    });
    t * trans(0.0, 0.0, 0.107)
}

#[test]
fn panda_matches_modified_dh() {
    let m = load("panda.urdf");
    assert_eq!(m.dof(), 7);
    let j4 = &m.joints()[m.joint_index("panda_joint4").unwrap()].limits;
    assert_eq!((j4.lower, j4.upper), (Some(-3.0718), Some(-0.0698)));
    let flange = m.link_index("panda_link8").unwrap();
    let tcp = m.link_index("tcp").unwrap();
    let mut rng = Rng::new(3);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let q = random_q(&m, &mut rng);
        let poses = m.forward_kinematics(&q).unwrap();
        let t = panda_dh(&q);
        let (dp, dr) = pose_error(&t, &poses[flange]);
        // Franka's hand: flange rotated -π/4 about z, TCP 0.1034 m along its z.
        let (dp2, dr2) = pose_error(
            &(t * rot_z(-PI / 4.0) * trans(0.0, 0.0, 0.1034)),
            &poses[tcp],
        );
        worst_p = worst_p.max(dp).max(dp2);
        worst_r = worst_r.max(dr).max(dr2);
    }
    eprintln!("panda vs modified DH: {worst_p:e} m, {worst_r:e} rad");
    assert!(
        worst_p <= 1e-9 && worst_r <= 1e-9,
        "{worst_p} m, {worst_r} rad"
    );
}

fn rot_y(t: f64) -> Matrix4<f64> {
    let (s, c) = t.sin_cos();
    Matrix4::new(c, 0., s, 0., 0., 1., 0., 0., -s, 0., c, 0., 0., 0., 0., 1.)
}

#[test]
fn origin_rpy_is_fixed_axis_roll_pitch_yaw() {
    // R = Rz(yaw) Ry(pitch) Rx(roll); then the joint turns about its axis in the joint frame.
    let text = r#"<robot name="r"><link name="a"/><link name="b"/>
        <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.5 1.2"/><axis xyz="0 1 0"/>
        <limit lower="-2" upper="2" velocity="1"/></joint></robot>"#;
    let m = RobotModel::from_str(text, "rpy.urdf").unwrap();
    for q in [-1.0, 0.0, 0.7] {
        let expected = trans(0.1, -0.2, 0.3) * rot_z(1.2) * rot_y(-0.5) * rot_x(0.3) * rot_y(q);
        let (dp, dr) = pose_error(&expected, &m.forward_kinematics(&[q]).unwrap()[1]);
        assert!(dp < 1e-15 && dr < 1e-14, "{dp} {dr}");
    }
}

/// Largest deviation between the geometric Jacobian and central differences of FK for every
/// link at random configurations; rotation columns from log(R(q+h) R(q-h)ᵀ) / 2h.
fn jacobian_fd_error(m: &RobotModel, seed: u64, samples: usize) -> f64 {
    let mut rng = Rng::new(seed);
    let h = 1e-6;
    let mut worst = 0.0f64;
    for _ in 0..samples {
        let q = random_q(m, &mut rng);
        for link in 0..m.links().len() {
            let j = m.jacobian(&q, link).unwrap();
            for c in 0..m.dof() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[c] += h;
                qm[c] -= h;
                let tp = m.forward_kinematics(&qp).unwrap()[link];
                let tm = m.forward_kinematics(&qm).unwrap()[link];
                let dp = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
                for r in 0..3 {
                    worst = worst.max((j[(r, c)] - dp[r]).abs());
                    worst = worst.max((j[(r + 3, c)] - w[r]).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn jacobians_match_finite_differences() {
    for (i, name) in [
        "planar_2r.urdf",
        "ur5e.urdf",
        "panda.urdf",
        "two_arm_gripper.urdf",
    ]
    .iter()
    .enumerate()
    {
        let m = load(name);
        let err = jacobian_fd_error(&m, 10 + i as u64, 20);
        eprintln!("{name}: max |J - J_fd| = {err:e}");
        // Central differences with h = 1e-6: truncation ~1e-12, round-off ~1e-10.
        assert!(err < 1e-7, "{name}: max |J - J_fd| = {err}");
    }
}

fn rz(t: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = t.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}
fn ry(t: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = t.sin_cos();
    [c * v[0] + s * v[2], v[1], -s * v[0] + c * v[2]]
}
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[test]
fn tree_with_mimic_fingers_by_hand() {
    let m = load("two_arm_gripper.urdf");
    let cols: Vec<&str> = m
        .independent_joints()
        .iter()
        .map(|&k| m.joints()[k].name.as_str())
        .collect();
    // right_finger_joint and right_wrist_roll are mimic joints: no columns of their own.
    assert_eq!(
        cols,
        [
            "torso_joint",
            "left_shoulder",
            "left_elbow",
            "left_finger_joint",
            "right_shoulder",
            "right_elbow"
        ]
    );
    let mut rng = Rng::new(4);
    for _ in 0..50 {
        let q = random_q(&m, &mut rng);
        let (t, s, e, f) = (q[0], q[1], q[2], q[3]);
        let poses = m.forward_kinematics(&q).unwrap();
        let pos = |n: &str| poses[m.link_index(n).unwrap()].translation.vector;
        // base -> torso (z 0.5, yaw t) -> shoulder (0, 0.3, 0.4), pitch s -> elbow (0.4, 0, 0),
        // pitch e -> hand (0.3, 0, 0) -> finger (0.05, ±0.01, 0) + y·(±f).
        let finger = |y: f64| {
            let in_forearm = [0.35, y, 0.0];
            let in_upper = add([0.4, 0.0, 0.0], ry(e, in_forearm));
            let in_torso = add([0.0, 0.3, 0.4], ry(s, in_upper));
            Vector3::from(add([0.0, 0.0, 0.5], rz(t, in_torso)))
        };
        assert!((pos("left_finger") - finger(0.01 + f)).norm() < 1e-12);
        assert!((pos("right_finger") - finger(-0.01 - f)).norm() < 1e-12);
        assert!(
            ((pos("left_finger") - pos("right_finger")).norm() - (0.02 + 2.0 * f)).abs() < 1e-12
        );

        // The wrist roll follows the right elbow: angle 0.5·e_r + 0.1 about x, after rpy (0, 0.3, 0).
        let er = q[5];
        let hand = poses[m.link_index("right_hand").unwrap()];
        let tool = poses[m.link_index("right_tool").unwrap()];
        let rel = (hand.rotation.inverse() * tool.rotation).to_rotation_matrix();
        let expected = Rotation3::from_axis_angle(&Vector3::y_axis(), 0.3)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.5 * er + 0.1);
        assert!(rotation_angle_between(rel.matrix(), expected.matrix()) < 1e-12);

        // Left-arm joints do not move the right arm; the torso moves both.
        let jr = m
            .jacobian(&q, m.link_index("right_tool_tip").unwrap())
            .unwrap();
        for c in 1..4 {
            assert_eq!(jr.column(c).norm(), 0.0);
        }
        assert!(jr.column(0).norm() > 0.0);
        // The right-elbow column includes half of the roll joint's own column.
        let roll = m.joint_index("right_wrist_roll").unwrap();
        let jroll = &m.joints()[roll];
        let frame = poses[jroll.parent] * jroll.origin;
        let a = frame.rotation * jroll.axis;
        let elbow = m.joint_index("right_elbow").unwrap();
        let je = &m.joints()[elbow];
        let fe = poses[je.parent] * je.origin;
        let ae = fe.rotation * je.axis;
        let p = pos("right_tool_tip");
        let lin =
            ae.cross(&(p - fe.translation.vector)) + 0.5 * a.cross(&(p - frame.translation.vector));
        let ang = ae + 0.5 * a;
        for r in 0..3 {
            assert!((jr[(r, 5)] - lin[r]).abs() < 1e-12);
            assert!((jr[(r + 3, 5)] - ang[r]).abs() < 1e-12);
        }
    }
}

#[test]
fn torso_column_by_hand_at_zero() {
    // At q = 0 the left hand is at (0.7, 0.3, 0.9); the torso axis is z through (0, 0, 0.5),
    // so its column is z × (0.7, 0.3, 0.4) = (-0.3, 0.7, 0) and ω = z.
    let m = load("two_arm_gripper.urdf");
    let q = vec![0.0; m.dof()];
    let hand = m.link_index("left_hand").unwrap();
    let p = m.forward_kinematics(&q).unwrap()[hand].translation.vector;
    assert!((p - Vector3::new(0.7, 0.3, 0.9)).norm() < 1e-15);
    let j = m.jacobian(&q, hand).unwrap();
    let expected = [-0.3, 0.7, 0.0, 0.0, 0.0, 1.0];
    for (r, v) in expected.iter().enumerate() {
        assert!((j[(r, 0)] - v).abs() < 1e-15);
    }
    // Shoulder pitch about y at (0, 0.3, 0.9): y × (0.7, 0, 0) = (0, 0, -0.7).
    let expected = [0.0, 0.0, -0.7, 0.0, 1.0, 0.0];
    for (r, v) in expected.iter().enumerate() {
        assert!((j[(r, 1)] - v).abs() < 1e-15);
    }
}

#[test]
fn kinematics_input_errors_are_results() {
    let m = load("ur5e.urdf");
    let e = m.forward_kinematics(&[0.0; 5]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "expected 6 joint values (one per independent joint), got 5"
    );
    let e = m
        .jacobian(&[0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0], 3)
        .unwrap_err();
    assert!(e.to_string().contains("'elbow_joint'"), "{e}");
    let e = m.jacobian(&[0.0; 6], 99).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
}
