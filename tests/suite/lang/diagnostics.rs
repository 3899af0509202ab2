//! Snapshots of rendered diagnostics: every case must show the right message and span.

use super::fixture_diagnostics as diag;
use std::path::Path;
use tasl::lang::load_source;

macro_rules! case {
    ($name:ident, $src:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), diag($src, &[]));
        }
    };
}

const ROBOT: &str = "robot arm = urdf(\"../../urdf/ur5e.urdf\")\n";

// ---- syntax errors
case!(syntax_missing_paren, "let a = sin(1\nlet b = 2\n");
case!(syntax_missing_expression, "param k = \nlet b = 2\n");
case!(
    syntax_unknown_statement,
    "let a = 1\nconstrain c: error a gain 1\n"
);
case!(syntax_reserved_word, "let output = 3\n");
case!(
    syntax_bad_clause,
    "feature s = 0\nconstraint c: error s gain 2 wieght 3\n"
);
case!(
    syntax_unterminated_string,
    "robot arm = urdf(\"ur5e.urdf)\n"
);
case!(
    syntax_monitor_action,
    "feature s = 0\nmonitor m: s > 1 => stop\n"
);
case!(
    syntax_double_equals,
    "feature s = 0\nconstraint c: error s == 1 gain 2\n"
);
// A `:` or `=` missing after a declaration's name points there, not at the declaration.
case!(
    syntax_constraint_missing_colon,
    "feature s = 0\nconstraint reach error s gain 2\n"
);
case!(
    syntax_monitor_missing_colon,
    "feature s = 0\nmonitor done s < 1 => exit\n"
);
case!(syntax_input_missing_colon, "input goal vector\n");
case!(syntax_param_missing_equals, "param k 3\nlet b = 2\n");
// `==` (or `=`) in a monitor: its comparisons once each, and a monitor's help.
case!(
    syntax_monitor_double_equals,
    "feature s = 0\nmonitor m: s == 1 => exit\n"
);
case!(
    syntax_monitor_single_equals,
    "feature s = 0\nmonitor m: s = 1 => exit\n"
);
// ---- names
case!(
    unknown_variable,
    "feature speed = 0\nconstraint c: velocity sped = 1\n"
);
case!(unknown_function, "let a = sine(1)\n");
// eTaSL's names get a hint with tasl's own, not the nearest spelling.
case!(etasl_maximum, "let a = maximum(1, 2)\n");
case!(etasl_get_rot_vec, "let a = getRotVec(rot_x(1))\n");
case!(etasl_get_rpy, "let a = getRPY(rot_x(1))\n");

case!(function_used_as_value, "let a = sin + 1\n");
case!(
    unknown_link,
    &format!("{ROBOT}let tcp = arm.frame(\"tool_0\")\n")
);
case!(
    unknown_joint,
    &format!("{ROBOT}let q = arm.joint(\"shoulder_pan\")\n")
);
case!(
    fixed_joint_has_no_variable,
    &format!("{ROBOT}let q = arm.joint(\"wrist_3_link-tool0_fixed_joint\")\n")
);
case!(unknown_field, "let p = vector(1, 2, 3)\nlet a = p.w\n");
case!(
    unknown_method,
    &format!("{ROBOT}let f = arm.links(\"tool0\")\n")
);
// ---- types
case!(type_vector_expected, "let a = norm(rot_x(1))\n");
case!(
    type_bad_multiplication,
    "let a = vector(1, 0, 0) * rot_z(1)\n"
);
case!(
    type_frame_minus_frame,
    "let a = frame(rot_x(0), vector(0,0,0))\nlet b = a - a\n"
);
case!(
    type_target_mismatch,
    "feature s = 0\nconstraint c: error vector(s, 0, 0) = 1 gain 2\n"
);
case!(
    type_weight_not_scalar,
    "feature s = 0\nconstraint c: error s gain 2 weight vector(1, 1, 1)\n"
);
case!(
    type_monitor_not_scalar,
    "feature s = 0\nmonitor m: vector(s, 0, 0) > 1 => exit\n"
);
case!(type_input_default, "input f: wrench = vector(0, 0, 0)\n");
case!(
    type_conditional_branches,
    "feature s = 0\nlet a = conditional(s, 1, vector(0,0,0))\n"
);
case!(wrong_arity, "let a = atan2(1)\n");
case!(
    array_used_as_value,
    "feature chi[3] = 0\nlet a = sin(chi)\n"
);
// ---- definitions
case!(duplicate_let, "let a = 1\nlet b = 2\nlet a = 3\n");
case!(
    duplicate_constraint,
    "feature s = 0\nconstraint c: error s gain 1\nconstraint c: error s gain 2\n"
);
case!(builtin_redefined, "let pi = 3\n");
case!(
    duplicate_clause,
    "feature s = 0\nconstraint c: error s gain 1 gain 2\n"
);
// ---- files
case!(missing_urdf, "robot arm = urdf(\"no_such.urdf\")\n");
case!(bad_urdf, "robot arm = urdf(\"bad.urdf\")\n");
// ---- several robots
const LEFT_RIGHT: &str = "robot left = urdf(\"../../urdf/ur5e.urdf\")\nrobot right = urdf(\"../../urdf/panda.urdf\") base frame(rot_z(pi), vector(1, 0, 0))\n";
case!(
    robot_declared_twice,
    &format!("{ROBOT}robot arm = urdf(\"../../urdf/panda.urdf\")\n")
);
case!(
    robot_base_not_a_frame,
    "robot arm = urdf(\"../../urdf/ur5e.urdf\") base vector(0, 0.4, 0)\n"
);
case!(
    robot_base_not_constant,
    "input offset: vector = vector(0, 0.4, 0)\nrobot arm = urdf(\"../../urdf/ur5e.urdf\") base frame(rot_z(0), offset)\n"
);
case!(
    link_of_the_other_robot,
    &format!("{LEFT_RIGHT}let f = left.frame(\"panda_hand\")\n")
);
case!(
    collision_link_of_the_other_robot,
    &format!("{LEFT_RIGHT}let b = right.link(\"wrist_3_link\")\n")
);
case!(
    joint_of_the_other_robot,
    &format!("{LEFT_RIGHT}let q = right.joint(\"elbow_joint\")\n")
);
case!(
    joint_named_with_its_robot,
    &format!("{LEFT_RIGHT}let q = left.joint(\"left.elbow_joint\")\n")
);
case!(
    unknown_link_of_one_of_two_robots,
    &format!("{LEFT_RIGHT}let f = left.frame(\"tool1\")\n")
);
case!(
    environment_with_two_robots,
    &format!("{LEFT_RIGHT}environment plane normal [0, 0, 1] offset 0 stiffness 1000\n")
);
case!(
    environment_with_a_based_robot,
    "robot arm = urdf(\"../../urdf/ur5e.urdf\") base frame(rot_z(0), vector(0, 0.4, 0))\nenvironment plane normal [0, 0, 1] offset 0 stiffness 1000\n"
);
case!(
    initial_wrong_length,
    "robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0, 1]\n"
);
// ---- values
case!(
    gain_not_positive,
    "feature s = 0\nconstraint c: error s gain -2\n"
);
case!(
    gain_missing,
    "feature s = 0\nconstraint c: error s weight 1\n"
);
case!(
    gain_on_velocity,
    "feature s = 0\nconstraint c: velocity s = 1 gain 3\n"
);
case!(
    gain_not_constant,
    "feature s = 0\nconstraint c: error s gain s\n"
);
case!(
    empty_band,
    "feature s = 0\nconstraint c: error s target_lower 2 target_upper 1 gain 1\n"
);
case!(empty_band_row, "feature s = 0\nconstraint c: error vector(s, s, s) target_lower [0, 3, 0] target_upper 1 gain 1\n");
case!(
    band_wrong_length,
    "feature s = 0\nconstraint c: error vector(s, s, s) target_lower [0, 0] gain 1\n"
);
case!(
    band_and_target,
    "feature s = 0\nconstraint c: error s = 1 target_lower 0 gain 1\n"
);
case!(
    weight_on_hard,
    "feature s = 0\nconstraint c: error s gain 1 weight 2 hard\n"
);
case!(
    negative_weight,
    "feature s = 0\nconstraint c: error s gain 1 weight -1\n"
);
case!(index_out_of_range, "feature chi[4] = 0\nlet a = chi[4]\n");
case!(index_not_integer, "feature chi[4] = 0\nlet a = chi[1.5]\n");
case!(index_not_array, "feature s = 0\nlet a = s[0]\n");
case!(array_size_zero, "feature chi[0] = 0\n");
case!(feature_init_length, "feature chi[3] = [1, 2]\n");
case!(
    bound_not_variable,
    "feature s = 0\nbound velocity 2 * s in [-1, 1]\n"
);
case!(bound_empty, "feature s = 0\nbound velocity s in [1, -1]\n");
case!(param_not_constant, "feature s = 0\nparam k = s\n");
case!(duration_twice, "duration 3\nduration 4\n");
case!(negate_rotation, "let r = -rot_x(1)\n");
case!(
    several_errors,
    "let a = foo(1)\nlet b = norm(3)\nlet c = vector(1, 2) + a\n"
);

// ---- constraints on arrays
case!(
    array_target_wrong_length,
    "feature chi[3] = 0\nconstraint c: error chi = [1, 2] gain 2\n"
);
case!(
    array_target_wrong_type,
    "feature chi[3] = 0\nconstraint c: error chi = vector(1, 2, 3) gain 2\n"
);
case!(
    array_band_wrong_length,
    "feature chi[3] = 0\nconstraint c: error chi target_lower [0, 0] gain 2\n"
);
case!(
    array_model_measurement_mismatch,
    "feature chi[3] = 0\nfeature s = 0\nconstraint c: model chi measured s gain 2\n"
);
case!(
    robot_joints_with_argument,
    concat!(
        "robot arm = urdf(\"../../urdf/ur5e.urdf\")\n",
        "constraint c: error arm.joints(\"x\") gain 2\n"
    )
);

case!(
    band_not_constant,
    "feature s = 0\nconstraint c: error s target_lower sin(time) gain 2\n"
);
case!(
    robot_joints_without_call,
    concat!(
        "robot arm = urdf(\"../../urdf/ur5e.urdf\")\n",
        "constraint c: error arm.joints = 0 gain 2\n"
    )
);
// ---- user functions
case!(
    function_wrong_arity,
    "let lerp(a, b, u) = a + u * (b - a)\noutput o = lerp(1, 2)\n"
);
case!(
    function_recursive,
    "let f(x) = g(x) + 1\nlet g(x) = f(x)\noutput o = f(1)\n"
);
case!(
    function_body_error_names_the_call,
    "let twice(v) = 2 * v\nlet r = rot_x(0.1)\noutput o = twice(r)\n"
);
case!(function_redefines_builtin, "let sin(x) = x\n");
case!(function_duplicate_parameter, "let f(a, a) = a\n");
case!(
    user_function_used_as_value,
    "let sq(x) = x * x\noutput o = sq + 1\n"
);

/// Doubling calls grow exponentially; expansion stops with an error instead of hanging.
#[test]
fn function_expansion_is_bounded() {
    let mut src = String::from("let f0(x) = x + 1\n");
    for i in 1..40 {
        src.push_str(&format!("let f{i}(x) = f{}(x) * f{}(x)\n", i - 1, i - 1));
    }
    src.push_str("output o = f39(0.5)\n");
    insta::assert_snapshot!("function_expansion_is_bounded", diag(&src, &[]));
}

#[test]
fn set_unknown_parameter() {
    let out = diag("param gain_k = 4\n", &[("gain_kk".to_string(), 2.0)]);
    insta::assert_snapshot!("set_unknown_parameter", out);
}

#[test]
fn plain_rendering_has_file_line_col() {
    let d = load_source(
        Path::new("case.task"),
        "let a = 1\nlet b = norm(a)\n",
        Path::new("."),
        &[],
    )
    .unwrap_err();
    let plain = d.to_string();
    assert!(plain.contains("case.task:2:14"), "{plain}");
    assert!(
        plain.contains("expected a vector, found a scalar"),
        "{plain}"
    );
    assert!(plain.contains("^ this is a scalar"), "{plain}");
}

#[test]
fn ast_snapshot_of_small_example() {
    let src = "param k = 2\nfeature chi[2] = [0, 1]\nlet p = vector(chi[0], -chi[1] * k, 1)\n\
               constraint c: error p.x target_upper 0.5 gain k weight 1 + time hard\n\
               monitor m: norm(p) > 3 => event far\n";
    let ast = tasl::lang::parse_source(Path::new("ast.task"), src).unwrap();
    insta::assert_debug_snapshot!("ast_small_example", ast);
}

// ---- learned models
const MODEL: &str = "model demo = load(\"../../tasks/demos/model.json\")\n";
case!(
    model_missing_file,
    "model demo = load(\"no_such_model.json\")\n"
);
case!(
    model_wrong_latent_count,
    &format!("{MODEL}feature xi = 0\nfeature chi[3] = 0\nlet p = demo.position(xi, chi)\n")
);
case!(
    model_unknown_method,
    &format!("{MODEL}feature xi = 0\nfeature chi[4] = 0\nlet p = demo.positon(xi, chi)\n")
);
case!(
    model_xi_not_scalar,
    &format!("{MODEL}feature chi[4] = 0\nlet p = demo.xidot(vector(1, 0, 0), chi)\n")
);

/// URDF remarks arrive as warnings with a code, a span on the robot's path, and the message
/// the command line prints after `warning: `.
#[test]
fn urdf_remarks_are_warnings_at_the_robot_path() {
    use tasl::lang::{load_source_with, Code, MemoryResources, Severity};
    let urdf = r#"<robot name="r">
  <link name="base"/><link name="tip"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="tip"/><axis/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>"#;
    let src = "robot arm = urdf(\"r.urdf\")\n";
    let memory = MemoryResources::new().with_robot("r.urdf", urdf);
    let t = load_source_with(Path::new("case.task"), src, &memory, &[])
        .unwrap_or_else(|d| panic!("{d}"));
    let w = t.warnings();
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].severity, Severity::Warning);
    assert_eq!(w[0].code, Code::Urdf);
    let span = w[0]
        .span
        .expect("a warning about the robot points at its path");
    assert_eq!(&src[span.start..span.end], "\"r.urdf\"");
    assert_eq!(
        format!("warning: {}", w[0]),
        "warning: <axis> of joint 'j' has no xyz attribute; using the default 1 0 0"
    );
    let shown = t.render_warnings(false).expect("one warning");
    assert!(shown.contains("tasl::urdf"), "{shown}");
    assert!(shown.contains("1 warning in case.task"), "{shown}");
}

/// An initial configuration typed in degrees: an error at each value that lies inside the
/// limits once read as degrees, with the conversion.
#[test]
fn initial_outside_limits_in_degrees() {
    let src = "robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0, -90, 90, -90, -90, 0]\n";
    let d = load_source(
        Path::new("case.task"),
        src,
        Path::new("tests/lang_fixtures"),
        &[],
    )
    .expect_err("degrees are refused");
    assert_eq!(d.len(), 4, "{d}");
    insta::assert_snapshot!("initial_outside_limits_in_degrees", d.render(false));
}

/// Outside the limits but not degrees (a small overshoot, or a value that is outside even as
/// degrees): a warning at the value; the controller first brings the joint back inside.
#[test]
fn initial_outside_limits_warns() {
    // elbow_joint is limited to ±π: 3.3 rad is a small overshoot; 400 is outside even as
    // degrees (6.98 rad > 2π on shoulder_lift_joint).
    let src = "robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0, 400, 3.3, -1.57, -1.57, 0]\n";
    let t = load_source(
        Path::new("case.task"),
        src,
        Path::new("tests/lang_fixtures"),
        &[],
    )
    .unwrap_or_else(|d| panic!("{d}"));
    assert_eq!(t.warnings().len(), 2, "{:?}", t.warnings());
    insta::assert_snapshot!(
        "initial_outside_limits_warns",
        t.render_warnings(false).expect("warnings")
    );
    // Inside the limits: nothing.
    let ok =
        "robot arm = urdf(\"../../urdf/ur5e.urdf\") initial [0, -1.57, 1.57, -1.57, -1.57, 0]\n";
    let t = load_source(
        Path::new("case.task"),
        ok,
        Path::new("tests/lang_fixtures"),
        &[],
    )
    .unwrap();
    assert!(t.warnings().is_empty(), "{:?}", t.warnings());
}

// ---- priority levels
case!(
    priority_on_hard,
    "feature s = 0\nconstraint c: error s gain 2 hard priority 2\n"
);
case!(
    priority_not_whole,
    "feature s = 0\nconstraint c: error s gain 2 priority 1.5\n"
);
case!(
    priority_zero,
    "feature s = 0\nconstraint c: error s gain 2 priority 0\n"
);
case!(
    priority_gap,
    "feature s = 0\nconstraint a: error s gain 2\nconstraint b: error s - 1 gain 2 priority 3\n"
);
// eTaSL's `priority 2` for "soft", with no level 1 in the task, gets the eTaSL hint.
case!(
    priority_etasl_habit,
    "feature s = 0\nconstraint a: error s gain 2 priority 2\n"
);
case!(
    priority_not_constant,
    "feature s = 0\nconstraint a: error s gain 2 priority s\n"
);
