//! Snapshots of the wrench constraint's and the environment's diagnostics.

/// The rendered diagnostics of `src`; panics if it loads.
fn diag(src: &str) -> String {
    super::fixture_diagnostics(src, &[])
}

macro_rules! case {
    ($name:ident, $body:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), diag(&format!("{PRELUDE}{}", $body)));
        }
    };
}

const PRELUDE: &str = "robot arm = urdf(\"../../urdf/ur5e.urdf\")\nlet tcp = arm.frame(\"tcp\")\n\
                       input ft: wrench\ninput v: vector\n";
const K: &str = "stiffness [1000, 1000, 1000, 50, 50, 50]";

case!(
    wrench_measured_not_a_wrench,
    format!("constraint c4: wrench tcp measured v {K} gain 5\n")
);
case!(
    wrench_task_frame_not_a_frame,
    format!("constraint c4: wrench origin(tcp) measured ft {K} gain 5\n")
);
case!(
    wrench_stiffness_wrong_length,
    "constraint c4: wrench tcp measured ft stiffness [1000, 1000, 1000] gain 5\n"
);
case!(
    wrench_stiffness_not_positive,
    "constraint c4: wrench tcp measured ft stiffness [1000, 1000, 0, 50, 50, 50] gain 5\n"
);
case!(
    wrench_missing_stiffness,
    "constraint c4: wrench tcp measured ft gain 5\n"
);
case!(
    wrench_unknown_axis,
    format!("constraint c4: wrench tcp measured ft {K} axes [z, yz] gain 5\n")
);
case!(
    wrench_target_not_a_wrench,
    format!("constraint c4: wrench tcp measured ft = vector(0, 0, 10) {K} gain 5\n")
);
case!(
    wrench_clause_on_error_constraint,
    format!("constraint c: error origin(tcp).z {K} gain 5\n")
);
case!(
    environment_sensor_not_a_wrench,
    "environment plane normal [0, 0, 1] offset 0 stiffness 5000 touching \"tcp\" sensor v\n"
);
case!(
    environment_missing_sensor,
    "environment plane normal [0, 0, 1] offset 0 stiffness 5000\n"
);
case!(
    environment_unknown_touching_link,
    "environment plane normal [0, 0, 1] offset 0 stiffness 5000 touching \"tpc\" sensor ft\n"
);
case!(
    environment_unknown_sensor_link,
    "environment plane normal [0, 0, 1] offset 0 stiffness 5000 touching \"tcp\" sensor ft in \"tool\"\n"
);
case!(
    tare_on_unknown_event,
    format!(
        "constraint c4: wrench tcp measured ft {K} gain 5 tare on contat\n\
         monitor touch: ft.force.z > 5 => event contact\n"
    )
);
