//! The measured wrench as the wrench constraint sees it: moved from the sensor frame to the
//! task frame, gravity-compensated, tared. Each expected value is computed here from the
//! forward kinematics and the physics of a point force or a point mass.

use super::closed_form::{setup, tick};
use nalgebra::{Isometry3, Vector3};
use tasl::expr::Value;
use tasl::support::random::SplitMix64;
use tasl::task::ConstraintKind;

const K: [f64; 6] = [1000.0, 2000.0, 3000.0, 40.0, 50.0, 60.0];

/// u in task-frame axes about the task frame's origin, read back from the six rows of `c4`:
/// each row's measurement is h_i = −u_i / k_i.
fn task_wrench(st: &tasl::runtime::Stepper) -> [f64; 6] {
    let mut u = [0.0; 6];
    for c in st.controller().task().constraints() {
        let Some(axis) = c
            .name()
            .strip_prefix("c4[")
            .and_then(|s| s.strip_suffix(']'))
        else {
            continue;
        };
        let i = ["x", "y", "z", "rx", "ry", "rz"]
            .iter()
            .position(|a| *a == axis)
            .unwrap();
        let ConstraintKind::Measurement { measurement, .. } = c.kind() else {
            panic!("c4 rows are measurement constraints");
        };
        let Value::Scalar(h) = st.value(*measurement) else {
            panic!("scalar rows")
        };
        u[i] = -K[i] * h;
    }
    u
}

fn body(extra: &str) -> String {
    format!(
        "constraint c4: wrench tcp measured ft in arm.frame(\"wrist_3_link\") \
         stiffness [{}, {}, {}, {}, {}, {}] gain 1 {extra}\n",
        K[0], K[1], K[2], K[3], K[4], K[5]
    )
}

fn feed(st: &mut tasl::runtime::Stepper, force: Vector3<f64>, torque: Vector3<f64>) {
    let id = st.input("ft").unwrap();
    st.set_input(id, 0.0, Value::Wrench { force, torque });
}

/// A point force F at a point x (base frame): the sensor reads (R_sᵀF, R_sᵀ((x − p_s) × F));
/// the task frame must see (R_tᵀF, R_tᵀ((x − p_t) × F)).
#[test]
fn sensor_wrench_is_moved_and_rotated_to_the_task_frame() {
    let (mut st, mut robot) = setup(&body(""), |_| vec![], "wrist_3_link", None);
    let (tcp, sensor): (Isometry3<f64>, Isometry3<f64>) = robot.poses().unwrap();
    let big_f = Vector3::new(3.0, -7.0, 11.0);
    let x = tcp.translation.vector + Vector3::new(0.02, -0.05, 0.03);
    let r_s = sensor.rotation.to_rotation_matrix();
    let r_t = tcp.rotation.to_rotation_matrix();
    let p_s = sensor.translation.vector;
    let p_t = tcp.translation.vector;
    let f_s = r_s.transpose() * big_f;
    let m_s = r_s.transpose() * (x - p_s).cross(&big_f);
    let want_f = r_t.transpose() * big_f;
    let want_m = r_t.transpose() * (x - p_t).cross(&big_f);
    feed(&mut st, f_s, m_s);
    // read_sensors would overwrite the reading: step directly.
    let q = robot.arm().positions().to_vec();
    st.step(0.0, tasl::runtime::JointState::positions(&q))
        .unwrap();
    let u = task_wrench(&st);
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        worst = worst.max((u[i] - want_f[i]).abs());
        worst = worst.max((u[i + 3] - want_m[i]).abs());
    }
    eprintln!("sensor to task frame: max error {worst:.3e}");
    assert!(worst < 1e-9, "got {u:?}, want {want_f:?} {want_m:?}");
    let _ = &mut robot;
}

/// A tool of mass M with centre of mass c (sensor frame) reads its own weight:
/// f_s = R_sᵀ (0, 0, −M g), m_s = c × f_s. Compensated, it reads zero at any orientation.
#[test]
fn gravity_compensation_reads_zero_at_random_orientations() {
    let (mass, com) = (1.3, Vector3::new(0.01, -0.02, 0.09));
    let mut rng = SplitMix64::new(0x2545_f491_4f6c_dd1d);
    let mut rnd = || rng.uniform();
    let mut worst: f64 = 0.0;
    for _ in 0..20 {
        let q: Vec<f64> = (0..6).map(|_| (rnd() * 2.0 - 1.0) * 3.0).collect();
        let extra = format!("tool mass {mass} com [{}, {}, {}]", com.x, com.y, com.z);
        let (mut st, mut robot) = setup(&body(&extra), |_| vec![], "wrist_3_link", None);
        robot.set_positions(&q).unwrap();
        let (_, sensor) = robot.poses().unwrap();
        let f_s = sensor.rotation.inverse() * Vector3::new(0.0, 0.0, -mass * 9.81);
        feed(&mut st, f_s, com.cross(&f_s));
        st.step(0.0, tasl::runtime::JointState::positions(&q))
            .unwrap();
        let u = task_wrench(&st);
        worst = u.iter().fold(worst, |w, x| w.max(x.abs()));
    }
    eprintln!("gravity compensation: max residual {worst:.3e} (N, N·m)");
    assert!(worst < 1e-9, "residual {worst}");
}

/// `tare` subtracts the first tick's (compensated) reading: a constant bias reads zero, and a
/// change after it reads as itself.
#[test]
fn tare_removes_the_bias_at_start() {
    let (mut st, mut robot) = setup(&body("tare"), |_| vec![], "tcp", None);
    let bias = Vector3::new(0.4, -0.3, 1.7);
    let q = robot.arm().positions().to_vec();
    feed(&mut st, bias, Vector3::zeros());
    st.step(0.0, tasl::runtime::JointState::positions(&q))
        .unwrap();
    assert!(task_wrench(&st).iter().all(|x| x.abs() < 1e-12));
    st.advance(0.002);
    let push = Vector3::new(0.0, 0.0, 5.0);
    feed(&mut st, bias + push, Vector3::zeros());
    st.step(0.002, tasl::runtime::JointState::positions(&q))
        .unwrap();
    let u = task_wrench(&st);
    assert!((u[2] - 5.0).abs() < 1e-12 && u[0].abs() < 1e-12, "{u:?}");
    let _ = tick;
    let _ = &mut robot;
}

/// `tare on EVENT` takes the tare again at the tick after the event fires: a bias that jumps
/// while nothing touches reads as a force until the event, and as zero from the next tick on.
/// Without `on`, the same jump keeps reading as a force.
#[test]
fn tare_on_an_event_takes_the_bias_again() {
    let monitor = "monitor recal: time > 0.005 => event recal\n";
    for (clause, retared) in [("tare on recal", true), ("tare", false)] {
        let (mut st, _robot) = setup(
            &format!("{}{monitor}", body(clause)),
            |_| vec![],
            "tcp",
            None,
        );
        let q = tasl::runtime::JointState::positions(&[0.0, -1.57, 1.57, -1.57, -1.57, 0.0]);
        let bias = Vector3::new(0.4, -0.3, 1.7);
        let jump = Vector3::new(0.0, 0.0, 2.5);
        let mut readings = Vec::new();
        for k in 0..6 {
            let t = k as f64 * 0.002;
            // The bias jumps at t = 0.002 (a tool change, a thermal step).
            feed(
                &mut st,
                if k == 0 { bias } else { bias + jump },
                Vector3::zeros(),
            );
            st.step(t, q).unwrap();
            let fired = st.events().any(|e| e == "recal");
            readings.push((t, task_wrench(&st)[2], fired));
            st.advance(0.002);
        }
        // t = 0: tared; t = 0.002, 0.004: the jump; t = 0.006: the event fires (time > 0.005).
        assert!(readings[0].1.abs() < 1e-12, "{readings:?}");
        assert!((readings[1].1 - 2.5).abs() < 1e-12 && (readings[2].1 - 2.5).abs() < 1e-12);
        assert!(
            readings[3].2 && !readings[2].2 && !readings[4].2,
            "{readings:?}"
        );
        for &(t, u, _) in &readings[4..] {
            let want = if retared { 0.0 } else { 2.5 };
            assert!((u - want).abs() < 1e-12, "{clause}: {u} N at t = {t}");
        }
    }
}
