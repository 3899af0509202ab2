//! The task language: obstacles, link bodies and distance expressions, and their errors.

use std::path::Path;
use tasl::lang::load_source;

fn load(src: &str) -> Result<tasl::lang::LoadedTask, tasl::lang::Diagnostics> {
    load_source(Path::new("case.task"), src, &super::data(""), &[])
}

/// Renders the diagnostics of `src` (no color); panics if it loads.
fn diag(src: &str) -> String {
    match load(src) {
        Ok(_) => panic!("expected diagnostics for:\n{src}"),
        Err(d) => d.render(false),
    }
}

const ROBOT: &str = "robot arm = urdf(\"arm3.urdf\")\n";

macro_rules! case {
    ($name:ident, $src:expr) => {
        #[test]
        fn $name() {
            insta::assert_snapshot!(stringify!($name), diag(&format!("{ROBOT}{}", $src)));
        }
    };
}

#[test]
fn every_obstacle_kind_and_self_distances_load() {
    let src = format!(
        "{ROBOT}\
         input hand: frame = frame(rot_z(0), vector(0.5, 0, 1))\n\
         let ball = sphere(0.1, frame(rot_z(0), vector(0.4, 0.2, 0.9)))\n\
         let crate_ = box(vector(0.2, 0.3, 0.1), frame(rot_z(0.3), vector(0.6, 0, 0.2)))\n\
         let post = cylinder(0.05, 1.0, frame(rot_x(0), vector(-0.5, 0, 0.5)))\n\
         let pipe = capsule(0.04, 0.5, frame(rot_y(0.2), vector(0, -0.6, 0.7)))\n\
         let floor = plane(frame(rot_z(0), vector(0, 0, -0.01)))\n\
         let cube = mesh(\"proximity_meshes/meshes/cube.stl\", frame(rot_z(0), vector(0, 0.6, 0.3)))\n\
         let moving = sphere(0.05, frame(rot_z(0), vector(0.5, 0.3 * sin(time), 0.8)))\n\
         let tracked = sphere(0.08, hand)\n\
         constraint a: error distance(arm.link(\"hand\"), ball) target_lower 0.02 gain 5 hard\n\
         constraint b: error distance(arm.link(\"link3\"), crate_, 0.3) target_lower 0.02 gain 5 hard\n\
         constraint c: error distance(arm.link(\"link2\"), post) target_lower 0.02 gain 5\n\
         constraint d: error distance(arm.link(\"hand\"), pipe) target_lower 0.02 gain 5\n\
         constraint e: error distance(arm.link(\"hand\"), floor) target_lower 0.02 gain 5\n\
         constraint f: error distance(arm.link(\"hand\"), cube) target_lower 0.02 gain 5\n\
         constraint g: error distance(arm.link(\"hand\"), moving) target_lower 0.02 gain 5\n\
         constraint h: error distance(arm.link(\"hand\"), tracked) target_lower 0.02 gain 5\n\
         constraint self: error self_distances(arm, 0.2) target_lower 0.01 gain 5 hard\n\
         constraint self_srdf: error self_distances(arm, 0.2, \"arm3.srdf\") target_lower 0.01 gain 5\n"
    );
    let loaded = match load(&src) {
        Ok(l) => l,
        Err(d) => panic!("{}", d.render(false)),
    };
    // 8 single rows, 6 self pairs and 5 with the SRDF.
    let rows: usize = loaded.task.constraints().iter().map(|c| c.rows()).sum();
    assert_eq!(rows, 8 + 6 + 5);
}

case!(
    unknown_link,
    "constraint a: error distance(arm.link(\"link9\"), sphere(0.1, frame(rot_z(0), vector(1, 0, 0)))) target_lower 0.02 gain 5\n"
);
case!(
    link_without_geometry,
    "constraint a: error distance(arm.link(\"marker\"), sphere(0.1, frame(rot_z(0), vector(1, 0, 0)))) target_lower 0.02 gain 5\n"
);
case!(
    missing_mesh,
    "let m = mesh(\"meshes/nothing.stl\", frame(rot_z(0), vector(1, 0, 0)))\n"
);
case!(
    radius_not_constant,
    "feature s = 0\nlet b = sphere(0.1 + s, frame(rot_z(0), vector(1, 0, 0)))\n"
);
case!(
    negative_radius,
    "let b = sphere(-0.1, frame(rot_z(0), vector(1, 0, 0)))\n"
);
case!(
    distance_of_a_frame,
    "constraint a: error distance(arm.frame(\"hand\"), sphere(0.1, frame(rot_z(0), vector(1, 0, 0)))) target_lower 0.02 gain 5\n"
);
case!(
    plane_to_plane,
    "let p = plane(frame(rot_z(0), vector(0, 0, 0)))\nlet d = distance(p, p)\n"
);
case!(
    srdf_with_unknown_link,
    "constraint s: error self_distances(arm, 0.2, \"bad.srdf\") target_lower 0.01 gain 5\n"
);

#[test]
fn a_missing_urdf_mesh_is_a_clear_error() {
    let src = "robot arm = urdf(\"arm3_mesh.urdf\")\nlet b = arm.link(\"link1\")\n";
    let text = diag(src);
    for part in [
        "link 'link1'",
        "package://proximity_meshes",
        "ROS_PACKAGE_PATH",
    ] {
        assert!(text.contains(part), "{part} missing from:\n{text}");
    }
}

#[test]
fn package_meshes_resolve_through_the_package_path() {
    let src = "robot arm = urdf(\"arm3_mesh.urdf\")\n\
               let box_ = box(vector(0.1, 0.1, 0.1), frame(rot_z(0), vector(1, 0, 0)))\n\
               output d = distance(arm.link(\"link1\"), box_)\n";
    let resources =
        tasl::lang::FileResources::new(&super::data("")).with_package_path(&[super::data("")]);
    let loaded = tasl::lang::load_source_with(Path::new("case.task"), src, &resources, &[]);
    assert!(
        loaded.is_ok(),
        "{}",
        loaded.err().map(|d| d.render(false)).unwrap_or_default()
    );
    // The same through the command line: `tasl check --package-path`.
    let dir = tempfile::tempdir().unwrap();
    let task = dir.path().join("mesh.task");
    let urdf = super::data("arm3_mesh.urdf");
    std::fs::write(&task, src.replace("arm3_mesh.urdf", urdf.to_str().unwrap())).unwrap();
    let check = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_tasl"))
            .arg("check")
            .arg(&task)
            .args(extra)
            .env_remove("ROS_PACKAGE_PATH")
            .output()
            .unwrap()
    };
    let without = check(&[]);
    assert!(!without.status.success());
    assert!(String::from_utf8_lossy(&without.stderr).contains("--package-path"));
    let with = check(&["--package-path", super::data("").to_str().unwrap()]);
    assert!(
        with.status.success(),
        "{}",
        String::from_utf8_lossy(&with.stderr)
    );
}

#[test]
fn a_mesh_obstacle_can_be_decomposed() {
    let src = format!(
        "{ROBOT}let ell = mesh(\"proximity_meshes/meshes/ell.obj\", frame(rot_z(0), vector(1, 0, 0)), \"decompose\")\n\
         output d = distance(arm.link(\"hand\"), ell)\n"
    );
    assert!(load(&src).is_ok());
    let bad = format!("{ROBOT}let ell = mesh(\"proximity_meshes/meshes/ell.obj\", frame(rot_z(0), vector(1, 0, 0)), \"split\")\n");
    assert!(diag(&bad).contains("\"decompose\""));
}

#[test]
fn a_link_can_be_decomposed() {
    let src = "robot arm = urdf(\"ell_link.urdf\")\n\
               let ball = sphere(0.1, frame(rot_z(0), vector(1.5, 1.5, 0.5)))\n\
               output hull = distance(arm.link(\"tray\"), ball)\n\
               output parts = distance(arm.link(\"tray\", \"decompose\"), ball)\n";
    let loaded = load(src).unwrap_or_else(|d| panic!("{d}"));
    let outputs = loaded.task.outputs().to_vec();
    let ctrl =
        tasl::control::Controller::new(loaded.task, &tasl::control::ControllerSettings::default())
            .unwrap();
    let mut ctrl = ctrl;
    ctrl.tick(0.0).unwrap();
    let value = |k: usize| ctrl.value(outputs[k].expr).as_scalar().unwrap();
    assert!(value(0) < 0.0, "hull {}", value(0));
    assert!((value(1) - 0.4).abs() < 0.05, "parts {}", value(1));
    let bad = "robot arm = urdf(\"ell_link.urdf\")\noutput d = distance(arm.link(\"tray\", \"split\"), sphere(0.1, frame(rot_z(0), vector(3, 0, 0))))\n";
    assert!(
        diag(bad).contains("the second argument of link is \"decompose\""),
        "{}",
        diag(bad)
    );
}
