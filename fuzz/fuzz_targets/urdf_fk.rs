//! URDF loading, then forward kinematics and Jacobians of every link at a non-zero
//! configuration: what loads must give finite poses.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tasl::robot::RobotModel;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(robot) = RobotModel::from_str(text, "fuzz.urdf") else {
        return;
    };
    let q: Vec<f64> = (0..robot.dof()).map(|i| 0.1 + 0.05 * i as f64).collect();
    let poses = robot.forward_kinematics(&q).expect("one value per joint");
    for (link, pose) in poses.iter().enumerate() {
        assert!(pose.translation.vector.iter().all(|x| x.is_finite()));
        let j = robot.jacobian(&q, link).expect("a link index in range");
        assert!(j.iter().all(|x| x.is_finite()));
    }
});
