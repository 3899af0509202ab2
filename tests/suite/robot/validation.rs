//! Every URDF validation error: returned (never a panic), naming the file and the joint/link.
use tasl::robot::{JointKind, KinematicsError, RobotModel, UrdfError};

const FILE: &str = "bad.urdf";

fn links(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("<link name=\"{n}\"/>"))
        .collect()
}

fn revolute(name: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
           <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="1"/>{extra}</joint>"#
    )
}

fn robot(body: &str) -> String {
    format!("<robot name=\"r\">{body}</robot>")
}

fn err(text: &str) -> UrdfError {
    match RobotModel::from_str(text, FILE) {
        Ok(_) => panic!("expected an error for\n{text}"),
        Err(e) => e,
    }
}

/// The message names the file and contains every fragment.
fn assert_msg(e: &UrdfError, parts: &[&str]) {
    let s = e.to_string();
    assert!(s.starts_with(FILE), "no file name in: {s}");
    for p in parts {
        assert!(s.contains(p), "'{p}' missing from: {s}");
    }
}

#[test]
fn xml_syntax_error_names_the_file() {
    let e = err("<robot name=\"r\"><link name=\"a\"></robot>");
    assert!(matches!(e, UrdfError::Xml { .. }), "{e:?}");
    assert_msg(&e, &["invalid XML"]);
}

#[test]
fn unreadable_file_names_the_file() {
    let e = RobotModel::from_file("tests/data/urdf_bad/does_not_exist.urdf").unwrap_err();
    assert!(
        e.to_string()
            .contains("tests/data/urdf_bad/does_not_exist.urdf"),
        "{e}"
    );
}

#[test]
fn fixture_file_error_names_the_file() {
    let e = RobotModel::from_file("tests/data/urdf_bad/missing_limit.urdf").unwrap_err();
    let s = e.to_string();
    assert!(
        s.starts_with("tests/data/urdf_bad/missing_limit.urdf"),
        "{s}"
    );
    assert!(
        s.contains("'elbow'") && s.contains("no <limit> element"),
        "{s}"
    );
}

#[test]
fn not_a_robot() {
    assert_msg(&err("<model/>"), &["<model>", "expected <robot>"]);
}

#[test]
fn no_links() {
    let e = err(&robot(""));
    assert!(matches!(e, UrdfError::NoLinks { .. }), "{e:?}");
}

#[test]
fn unknown_parent_with_suggestion() {
    let e = err(&robot(
        &(links(&["base", "arm"]) + &revolute("j1", "bsae", "arm", "")),
    ));
    assert!(matches!(e, UrdfError::UnknownParent { .. }), "{e:?}");
    assert_msg(
        &e,
        &["joint 'j1'", "parent link 'bsae'", "did you mean 'base'?"],
    );
}

#[test]
fn unknown_child() {
    let e = err(&robot(
        &(links(&["base", "arm"]) + &revolute("j1", "base", "hand", "")),
    ));
    assert!(matches!(e, UrdfError::UnknownChild { .. }), "{e:?}");
    assert_msg(&e, &["joint 'j1'", "child link 'hand'"]);
}

#[test]
fn link_with_two_parents() {
    let body = links(&["base", "a", "b"])
        + &revolute("j1", "base", "a", "")
        + &revolute("j2", "base", "b", "")
        + &revolute("j3", "b", "a", "");
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::TwoParents { .. }), "{e:?}");
    assert_msg(&e, &["link 'a'", "'j1'", "'j3'"]);
}

#[test]
fn cycle() {
    // base -> d is the tree; a -> b -> c -> a is a closed loop that hangs off nothing
    // (a link has only one parent, so the loop cannot also hang off base).
    let body = links(&["base", "a", "b", "c", "d"])
        + &revolute("j0", "base", "d", "")
        + &revolute("j1", "a", "b", "")
        + &revolute("j2", "b", "c", "")
        + &revolute("j3", "c", "a", "");
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::Cycle { .. }), "{e:?}");
    assert_msg(&e, &["cycle", "'a'", "'b'", "'c'"]);
    assert!(!e.to_string().contains("'d'"));
}

#[test]
fn self_loop_is_a_cycle() {
    let e = err(&robot(
        &(links(&["base"]) + &revolute("j1", "base", "base", "")),
    ));
    assert!(matches!(e, UrdfError::Cycle { .. }), "{e:?}");
    assert_msg(&e, &["'base'"]);
}

#[test]
fn every_link_in_a_cycle() {
    let body = links(&["a", "b"]) + &revolute("j1", "a", "b", "") + &revolute("j2", "b", "a", "");
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::Cycle { .. }), "{e:?}");
}

#[test]
fn two_roots_are_both_named() {
    let body = links(&["base", "arm", "floating_thing"]) + &revolute("j1", "base", "arm", "");
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::MultipleRoots { .. }), "{e:?}");
    assert_msg(&e, &["'base'", "'floating_thing'"]);
}

#[test]
fn zero_axis() {
    let j = r#"<joint name="slide" type="prismatic"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 0"/><limit lower="0" upper="1" velocity="1" effort="1"/></joint>"#;
    let e = err(&robot(&(links(&["base", "arm"]) + j)));
    assert!(matches!(e, UrdfError::ZeroAxis { .. }), "{e:?}");
    assert_msg(&e, &["prismatic joint 'slide'", "zero axis"]);
}

#[test]
fn zero_axis_is_fine_on_a_fixed_joint() {
    let j = r#"<joint name="weld" type="fixed"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 0"/></joint>"#;
    assert!(RobotModel::from_str(&robot(&(links(&["base", "arm"]) + j)), FILE).is_ok());
}

#[test]
fn revolute_without_limit_element() {
    // urdf-rs alone would silently give lower = upper = 0 here.
    let j = r#"<joint name="elbow" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/></joint>"#;
    let e = err(&robot(&(links(&["base", "arm"]) + j)));
    assert!(matches!(e, UrdfError::MissingLimits { .. }), "{e:?}");
    assert_msg(&e, &["revolute joint 'elbow'", "no <limit> element"]);
}

#[test]
fn prismatic_without_upper() {
    let j = r#"<joint name="slide" type="prismatic"><parent link="base"/><child link="arm"/>
        <axis xyz="1 0 0"/><limit lower="0" velocity="1" effort="1"/></joint>"#;
    let e = err(&robot(&(links(&["base", "arm"]) + j)));
    assert!(matches!(e, UrdfError::MissingLimits { .. }), "{e:?}");
    assert_msg(&e, &["prismatic joint 'slide'", "no upper attribute"]);
}

#[test]
fn continuous_needs_no_limits() {
    let j = r#"<joint name="wheel" type="continuous"><parent link="base"/><child link="arm"/>
        <axis xyz="0 2 0"/></joint>"#;
    let m = RobotModel::from_str(&robot(&(links(&["base", "arm"]) + j)), FILE).unwrap();
    let joint = &m.joints()[0];
    assert_eq!(joint.kind, JointKind::Continuous);
    assert_eq!((joint.limits.lower, joint.limits.upper), (None, None));
    assert_eq!(
        joint.axis,
        nalgebra::Vector3::new(0.0, 1.0, 0.0),
        "axis is normalized"
    );
    assert_eq!(joint.limits.velocity, None);
    assert!(m
        .warnings()
        .iter()
        .any(|w| w.contains("'wheel'") && w.contains("no velocity limit")));
    assert!(m
        .warnings()
        .iter()
        .any(|w| w.contains("'wheel'") && w.contains("normalized")));
}

#[test]
fn zero_velocity_limit_means_none_with_a_warning() {
    let j = r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="0" effort="1"/></joint>"#;
    let m = RobotModel::from_str(&robot(&(links(&["base", "arm"]) + j)), FILE).unwrap();
    assert_eq!(m.joints()[0].limits.velocity, None);
    assert!(m
        .warnings()
        .iter()
        .any(|w| w.contains("'j1'") && w.contains("velocity limit 0")));
}

#[test]
fn missing_velocity_attribute_is_accepted_with_a_warning() {
    let j = r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="2" effort="1"/></joint>"#;
    let m = RobotModel::from_str(&robot(&(links(&["base", "arm"]) + j)), FILE).unwrap();
    let l = &m.joints()[0].limits;
    assert_eq!(
        (l.lower, l.upper, l.velocity, l.effort),
        (Some(-1.0), Some(2.0), None, Some(1.0))
    );
    assert!(m.warnings().iter().any(|w| w.contains("'j1'")));
}

#[test]
fn lower_above_upper() {
    let j = r#"<joint name="knee" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="2" upper="1" velocity="1" effort="1"/></joint>"#;
    let e = err(&robot(&(links(&["base", "arm"]) + j)));
    assert!(matches!(e, UrdfError::LowerAboveUpper { .. }), "{e:?}");
    assert_msg(&e, &["joint 'knee'", "lower limit 2", "upper limit 1"]);
}

#[test]
fn negative_velocity_limit() {
    let j = r#"<joint name="knee" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="-3" effort="1"/></joint>"#;
    let e = err(&robot(&(links(&["base", "arm"]) + j)));
    assert!(matches!(e, UrdfError::NegativeLimit { .. }), "{e:?}");
    assert_msg(&e, &["joint 'knee'", "velocity"]);
}

#[test]
fn non_finite_numbers_are_rejected_everywhere() {
    let cases = [
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <origin xyz="0 nan 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
            "origin xyz[1] of joint 'j1'",
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <origin rpy="0 0 inf"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
            "origin rpy[2] of joint 'j1'",
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <axis xyz="0 0 NaN"/><limit lower="-1" upper="1" velocity="1"/></joint>"#,
            "axis[2] of joint 'j1'",
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <axis xyz="0 0 1"/><limit lower="-inf" upper="1" velocity="1"/></joint>"#,
            "lower limit of joint 'j1'",
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="inf"/></joint>"#,
            "velocity limit of joint 'j1'",
        ),
        (
            r#"<joint name="j1" type="revolute"><parent link="base"/><child link="arm"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" velocity="1" effort="nan"/></joint>"#,
            "effort limit of joint 'j1'",
        ),
    ];
    for (joint, what) in cases {
        let e = err(&robot(&(links(&["base", "arm"]) + joint)));
        assert!(matches!(e, UrdfError::NonFinite { .. }), "{e:?}");
        assert_msg(&e, &[what, "not a finite number"]);
    }
    let inertial = |body: &str| {
        format!(
            r#"<link name="base"/><link name="arm"><inertial>{body}</inertial></link>
            <joint name="w" type="fixed"><parent link="base"/><child link="arm"/></joint>"#
        )
    };
    let cases = [
        (
            inertial(
                r#"<mass value="nan"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
            ),
            "mass of link 'arm'",
        ),
        (
            inertial(
                r#"<mass value="1"/><inertia ixx="1" ixy="inf" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
            ),
            "inertia ixy of link 'arm'",
        ),
        (
            inertial(
                r#"<origin xyz="0 0 nan"/><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>"#,
            ),
            "inertial of link 'arm'",
        ),
    ];
    for (body, what) in cases {
        let e = err(&robot(&body));
        assert!(matches!(e, UrdfError::NonFinite { .. }), "{e:?}");
        assert_msg(&e, &[what]);
    }
    let mimic = links(&["base", "a", "b"])
        + &revolute("j1", "base", "a", "")
        + &revolute("j2", "a", "b", r#"<mimic joint="j1" multiplier="nan"/>"#);
    assert_msg(&err(&robot(&mimic)), &["mimic multiplier of joint 'j2'"]);
}

#[test]
fn duplicate_link_name() {
    let e = err(&robot(&links(&["base", "arm", "arm"])));
    assert!(matches!(e, UrdfError::DuplicateLink { .. }), "{e:?}");
    assert_msg(&e, &["link name 'arm'"]);
}

#[test]
fn duplicate_joint_name() {
    let body = links(&["base", "a", "b"])
        + &revolute("j1", "base", "a", "")
        + &revolute("j1", "a", "b", "");
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::DuplicateJoint { .. }), "{e:?}");
    assert_msg(&e, &["joint name 'j1'"]);
}

#[test]
fn mimic_of_unknown_joint() {
    let body = links(&["base", "a", "b"])
        + &revolute("finger", "base", "a", "")
        + &revolute("finger2", "a", "b", r#"<mimic joint="fingr"/>"#);
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::UnknownMimicLeader { .. }), "{e:?}");
    assert_msg(
        &e,
        &["joint 'finger2'", "'fingr'", "did you mean 'finger'?"],
    );
}

#[test]
fn mimic_of_a_fixed_joint() {
    let body = links(&["base", "a", "b"])
        + r#"<joint name="weld" type="fixed"><parent link="base"/><child link="a"/></joint>"#
        + &revolute("j2", "a", "b", r#"<mimic joint="weld"/>"#);
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::MimicOfImmovable { .. }), "{e:?}");
    assert_msg(&e, &["joint 'j2'", "fixed joint 'weld'"]);
}

#[test]
fn mimic_cycle() {
    let body = links(&["base", "a", "b", "c"])
        + &revolute("j1", "base", "a", "")
        + &revolute("j2", "a", "b", r#"<mimic joint="j3"/>"#)
        + &revolute("j3", "b", "c", r#"<mimic joint="j2"/>"#);
    let e = err(&robot(&body));
    assert!(matches!(e, UrdfError::MimicCycle { .. }), "{e:?}");
    assert_msg(&e, &["'j2'", "'j3'"]);
    let selfie = links(&["base", "a"]) + &revolute("j1", "base", "a", r#"<mimic joint="j1"/>"#);
    assert_msg(
        &err(&robot(&selfie)),
        &["mimic joints form a cycle", "'j1'"],
    );
}

#[test]
fn mimic_chain_is_resolved_to_the_independent_leader() {
    // θ2 = 2 θ1 + 0.5 and θ3 = -1 θ2 + 0.25, so θ3 = -2 θ1 - 0.25.
    let body = links(&["base", "a", "b", "c"])
        + &revolute("j1", "base", "a", "")
        + &revolute(
            "j2",
            "a",
            "b",
            r#"<mimic joint="j1" multiplier="2" offset="0.5"/>"#,
        )
        + &revolute(
            "j3",
            "b",
            "c",
            r#"<mimic joint="j2" multiplier="-1" offset="0.25"/>"#,
        );
    let m = RobotModel::from_str(&robot(&body), FILE).unwrap();
    assert_eq!(m.dof(), 1);
    let j3 = &m.joints()[m.joint_index("j3").unwrap()];
    let mimic = j3.mimic.as_ref().unwrap();
    assert_eq!(m.joints()[mimic.leader].name, "j1");
    assert_eq!((mimic.multiplier, mimic.offset), (-2.0, -0.25));
    let theta = m.joint_positions(&[0.3]).unwrap();
    assert!((theta[2] - (-2.0 * 0.3 - 0.25)).abs() < 1e-15);
    assert!(m.warnings().iter().any(|w| w.contains("mimic chain")));
}

#[test]
fn floating_joint_loads_but_kinematics_rejects_it() {
    let body = links(&["world", "body"])
        + r#"<joint name="free" type="floating"><parent link="world"/><child link="body"/></joint>"#;
    let m = RobotModel::from_str(&robot(&body), FILE).unwrap();
    assert_eq!(m.joints()[0].kind, JointKind::Floating);
    assert_eq!(m.dof(), 0);
    let e = m.forward_kinematics(&[]).unwrap_err();
    assert_eq!(
        e,
        KinematicsError::Unsupported {
            joint: "free".into(),
            kind: "floating".into()
        }
    );
    let s = e.to_string();
    assert!(
        s.starts_with("floating joint 'free' is not supported by the kinematics")
            && s.contains("make the joint fixed"),
        "{s}"
    );
    let planar = links(&["world", "body"])
        + r#"<joint name="slide" type="planar"><parent link="world"/><child link="body"/></joint>"#;
    let m = RobotModel::from_str(&robot(&planar), FILE).unwrap();
    assert!(m
        .jacobian(&[], 1)
        .unwrap_err()
        .to_string()
        .contains("planar joint 'slide'"));
}

#[test]
fn structural_errors_name_the_element() {
    let cases = [
        (robot("<link/>"), "a <link> has no name"),
        (
            robot(
                &(links(&["a", "b"])
                    + r#"<joint name="j" type="revolute"><child link="b"/></joint>"#),
            ),
            "joint 'j' has no <parent",
        ),
        (
            robot(
                &(links(&["a", "b"])
                    + r#"<joint name="j" type="hinge"><parent link="a"/><child link="b"/></joint>"#),
            ),
            "joint 'j' has type 'hinge'",
        ),
        (
            robot(
                &(links(&["a", "b"])
                    + r#"<joint name="j"><parent link="a"/><child link="b"/></joint>"#),
            ),
            "joint 'j' has no type",
        ),
        (
            robot(r#"<link name="a"><inertial><mass value="1"/></inertial></link>"#),
            "<inertial> of link 'a' has no <inertia>",
        ),
        (
            robot(r#"<link name="a"><collision><origin xyz="0 0 0"/></collision></link>"#),
            "<collision> of link 'a' has no <geometry>",
        ),
        (
            robot(&(links(&["a", "b"]) + &revolute("j", "a", "b", "<mimic/>"))),
            "<mimic> of joint 'j' has no joint",
        ),
        (
            robot(
                &(links(&["a", "b"])
                    + r#"<joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="1 2"/></joint>"#),
            ),
            "<origin xyz=\"1 2\"> of joint 'j': expected 3 numbers, found 2",
        ),
    ];
    for (text, part) in cases {
        let e = err(&text);
        assert!(matches!(e, UrdfError::Malformed { .. }), "{e:?}");
        assert_msg(&e, &[part]);
    }
}

#[test]
fn tree_order_and_inertials_are_kept() {
    // Links and joints given out of order come back root-first, parents before children.
    let text = robot(
        r#"<link name="tip"/><link name="mid"><inertial><origin xyz="0.1 0 0"/><mass value="2"/>
           <inertia ixx="1" ixy="0.1" ixz="0.2" iyy="3" iyz="0.3" izz="4"/></inertial>
           <collision><origin xyz="0 0 1"/><geometry><sphere radius="0.5"/></geometry></collision></link>
           <link name="base"/>
           <joint name="j2" type="fixed"><parent link="mid"/><child link="tip"/></joint>
           <joint name="j1" type="continuous"><parent link="base"/><child link="mid"/><axis xyz="0 0 1"/>
             <limit velocity="2" effort="3"/></joint>"#,
    );
    let m = RobotModel::from_str(&text, FILE).unwrap();
    let names: Vec<&str> = m.links().iter().map(|l| l.name.as_str()).collect();
    assert_eq!(names, ["base", "mid", "tip"]);
    assert_eq!(m.joints()[0].name, "j1");
    assert_eq!(m.joints()[0].limits.velocity, Some(2.0));
    for (k, j) in m.joints().iter().enumerate() {
        assert_eq!(j.child, k + 1);
        assert!(j.parent < j.child);
    }
    let mid = &m.links()[1];
    let i = mid.inertial.as_ref().unwrap();
    assert_eq!(i.mass, 2.0);
    assert_eq!(i.inertia[(0, 2)], 0.2);
    assert_eq!(i.inertia[(2, 0)], 0.2);
    assert_eq!(i.origin.translation.vector.x, 0.1);
    assert_eq!(mid.collisions.len(), 1);
    assert!(m.links()[0].inertial.is_none());
}

/// An element nested 50,000 deep (urdf-rs and the XML parser recurse once per level) is a
/// clear error before any parser sees it, on a thread with a 1 MiB stack; memory stays small.
#[test]
fn absurdly_deep_xml_is_refused_before_parsing() {
    let deep = format!(
        "<robot name=\"r\"><link name=\"a\">{}{}</link></robot>",
        "<visual>".repeat(50_000),
        "</visual>".repeat(50_000)
    );
    let e = std::thread::Builder::new()
        .stack_size(1 << 20)
        .spawn(move || RobotModel::from_str(&deep, FILE).unwrap_err())
        .unwrap()
        .join()
        .expect("no stack overflow");
    assert!(matches!(e, UrdfError::Xml { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains(FILE) && msg.contains("nested more than 1000 deep"),
        "{msg}"
    );
    // Deep but sane nesting still loads.
    assert!(RobotModel::from_str(&robot(&links(&["a"])), FILE).is_ok());
}
