//! Replayed rotation and frame inputs given as quaternion columns (`T.qx, T.qy, T.qz, T.qw`)
//! drive a run exactly as the same recording given as rotation-vector columns, and both match
//! nalgebra's rotation of the quaternion.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use tasl::control::{Controller, ControllerSettings};
use tasl::expr::Value;
use tasl::runtime::replay::InputReplay;
use tasl::runtime::{InputSource, JointState, Stepper, StepperSettings};

const TASK: &str = "feature s = 0\ninput R: rotation\ninput T: frame\n\
                    output R_out = R\noutput T_out = T\n\
                    constraint hold: error s gain 1\nduration 1\n";

fn stepper() -> Stepper {
    let loaded = tasl::lang::load_source(
        std::path::Path::new("q.task"),
        TASK,
        std::path::Path::new("."),
        &[],
    )
    .unwrap();
    let ctrl = Controller::new(loaded.task, &ControllerSettings::default()).unwrap();
    Stepper::new(ctrl, vec![], StepperSettings::default()).unwrap()
}

/// Raw (not normalized) quaternions x, y, z, w of R and T at row k, and T's origin.
fn sample(k: usize) -> ([f64; 4], [f64; 4], [f64; 3]) {
    let t = k as f64;
    (
        [0.3 + 0.1 * t, -0.5, 0.2 * t, 0.9],
        [-0.2, 0.7 - 0.1 * t, 0.4, -1.3 + 0.2 * t],
        [0.1 * t, -0.2, 0.3 + t],
    )
}

fn unit(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

/// The outputs (R, T's rotation, T's origin) at each of four ticks, replaying `text`.
fn replay(text: &str) -> Vec<(Matrix3<f64>, Matrix3<f64>, Vector3<f64>)> {
    let mut stepper = stepper();
    let mut replay = InputReplay::from_csv_str("rec.csv", text, stepper.controller())
        .unwrap_or_else(|e| panic!("{e}"));
    let outputs: Vec<_> = stepper
        .controller()
        .task()
        .outputs()
        .iter()
        .map(|o| o.expr)
        .collect();
    (0..4)
        .map(|k| {
            let t = k as f64 * 0.1;
            replay.poll(t, &mut stepper);
            let step = stepper.step(t, JointState::positions(&[])).unwrap();
            assert!(step.failure.is_none(), "{:?}", step.failure);
            stepper.advance(0.1);
            let (Value::Rotation(r), Value::Frame { rotation, origin }) =
                (stepper.value(outputs[0]), stepper.value(outputs[1]))
            else {
                panic!("unexpected output types");
            };
            (r, rotation, origin)
        })
        .collect()
}

#[test]
fn quaternion_columns_replay_as_rotation_vector_columns() {
    let mut rotvec = String::from("time,R.rx,R.ry,R.rz,T.x,T.y,T.z,T.rx,T.ry,T.rz\n");
    // Quaternion columns in another order than the rotation vector's, T's origin last.
    let mut quaternion = String::from("time,R.qw,R.qx,R.qy,R.qz,T.qx,T.qy,T.qz,T.qw,T.x,T.y,T.z\n");
    for k in 0..4 {
        let (qr, qt, p) = sample(k);
        let (pr, pt) = (unit(qr).scaled_axis(), unit(qt).scaled_axis());
        let t = k as f64 * 0.1;
        rotvec += &format!(
            "{t},{},{},{},{},{},{},{},{},{}\n",
            pr.x, pr.y, pr.z, p[0], p[1], p[2], pt.x, pt.y, pt.z
        );
        quaternion += &format!(
            "{t},{},{},{},{},{},{},{},{},{},{},{}\n",
            qr[3], qr[0], qr[1], qr[2], qt[0], qt[1], qt[2], qt[3], p[0], p[1], p[2]
        );
    }
    let (a, b) = (replay(&rotvec), replay(&quaternion));
    for (k, ((ra, ta, pa), (rb, tb, pb))) in a.iter().zip(&b).enumerate() {
        let (qr, qt, p) = sample(k);
        let want_r = *unit(qr).to_rotation_matrix().matrix();
        let want_t = *unit(qt).to_rotation_matrix().matrix();
        assert!(
            (ra - rb).norm() < 1e-12 && (rb - want_r).norm() < 1e-12,
            "row {k}: R"
        );
        assert!(
            (ta - tb).norm() < 1e-12 && (tb - want_t).norm() < 1e-12,
            "row {k}: T"
        );
        assert!((pa - pb).norm() < 1e-15 && (pb - Vector3::from(p)).norm() < 1e-15);
    }
}

#[test]
fn a_partial_quaternion_or_a_mix_with_rotation_vector_columns_is_refused() {
    let s = stepper();
    let partial = "time,R.qx,R.qy,R.qz\n0,0,0,0\n";
    let e = InputReplay::from_csv_str("rec.csv", partial, s.controller()).unwrap_err();
    assert!(e.to_string().contains("missing R.qw"), "{e}");
    let mixed = "time,R.rx,R.ry,R.rz,R.qw\n0,0,0,0,1\n";
    let e = InputReplay::from_csv_str("rec.csv", mixed, s.controller()).unwrap_err();
    assert!(
        e.to_string()
            .contains("both rotation vector and quaternion"),
        "{e}"
    );
}

#[test]
fn an_empty_quaternion_cell_is_a_dropout() {
    let mut s = stepper();
    let text = "time,R.qx,R.qy,R.qz,R.qw\n0,0,0,0,\n";
    let mut replay = InputReplay::from_csv_str("rec.csv", text, s.controller()).unwrap();
    replay.poll(0.0, &mut s);
    let step = s.step(0.0, JointState::positions(&[])).unwrap();
    assert!(
        step.failure.is_some(),
        "a quaternion with an empty cell must not be used"
    );
}
