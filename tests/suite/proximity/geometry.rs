//! Collision bodies from URDF links and meshes, `package://` resolution, self-collision
//! pairs with SRDF exclusions, and the errors of bad geometry.

use nalgebra::{Isometry3, Vector3};
use tasl::geometry::{self_collision_pairs, signed_distance, Body, GeometryError, Part};
use tasl::robot::RobotModel;

fn arm() -> RobotModel {
    RobotModel::from_file(super::data("arm3.urdf")).unwrap()
}

fn names(model: &RobotModel, pairs: &[(usize, usize)]) -> Vec<(String, String)> {
    pairs
        .iter()
        .map(|&(a, b)| (model.links()[a].name.clone(), model.links()[b].name.clone()))
        .collect()
}

#[test]
fn self_collision_pairs_exclude_adjacent_links() {
    let model = arm();
    let pairs = names(&model, &self_collision_pairs(&model, None).unwrap());
    // Five links with geometry give 10 pairs; the four joints between them remove 4 (the
    // marker has no geometry).
    let expected: Vec<(String, String)> = [
        ("base", "link2"),
        ("base", "link3"),
        ("base", "hand"),
        ("link1", "link3"),
        ("link1", "hand"),
        ("link2", "hand"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    let mut got = pairs.clone();
    got.sort();
    let mut want = expected;
    want.sort();
    assert_eq!(got, want);
}

#[test]
fn an_srdf_disables_its_pairs() {
    let model = arm();
    let srdf = std::fs::read_to_string(super::data("arm3.srdf")).unwrap();
    let pairs = names(
        &model,
        &self_collision_pairs(&model, Some((&srdf, "arm3.srdf"))).unwrap(),
    );
    assert_eq!(pairs.len(), 5);
    assert!(!pairs.contains(&("link2".into(), "hand".into())));
    let bad = r#"<robot><disable_collisions link1="link2" link2="nose"/></robot>"#;
    let err = self_collision_pairs(&model, Some((bad, "bad.srdf"))).unwrap_err();
    assert!(err.to_string().contains("'nose'"), "{err}");
}

#[test]
fn link_bodies_have_the_urdf_shapes() {
    let model = arm();
    // The cylinder of link1: radius 0.05 from z 0 to 0.3 of its frame. A unit sphere far along
    // x at height 0.15 is 1 − 0.05 − 0.1 away; one above the top at 0.5 is 0.2 − 0.1.
    let body = Body::from_link(&model, model.link_index("link1").unwrap(), None, &[]).unwrap();
    let ball = Body::new(
        "ball",
        vec![Part::sphere(Isometry3::identity(), 0.1).unwrap()],
    );
    let side = signed_distance(
        &body,
        &Isometry3::identity(),
        &ball,
        &Isometry3::translation(1.0, 0.0, 0.15),
        10.0,
    );
    assert!((side.distance - 0.85).abs() < 1e-9, "{side:?}");
    let top = signed_distance(
        &body,
        &Isometry3::identity(),
        &ball,
        &Isometry3::translation(0.0, 0.0, 0.5),
        10.0,
    );
    assert!((top.distance - 0.1).abs() < 1e-9, "{top:?}");
    let marker = Body::from_link(&model, model.link_index("marker").unwrap(), None, &[]).unwrap();
    assert!(!marker.has_geometry());
}

#[test]
fn package_meshes_resolve_through_the_search_path_and_become_convex_hulls() {
    let model = RobotModel::from_file(super::data("arm3_mesh.urdf")).unwrap();
    let link = model.link_index("link1").unwrap();
    let search = [super::data("")];
    let body = Body::from_link(&model, link, None, &search).unwrap();
    // The scaled cube has half side 0.1: a sphere of radius 0.1 at x = 1 is 0.8 away.
    let ball = Body::new(
        "ball",
        vec![Part::sphere(Isometry3::identity(), 0.1).unwrap()],
    );
    let p = signed_distance(
        &body,
        &Isometry3::identity(),
        &ball,
        &Isometry3::translation(1.0, 0.0, 0.0),
        10.0,
    );
    assert!((p.distance - 0.8).abs() < 1e-9, "{p:?}");
    // OBJ: the same cube.
    let pts = tasl::geometry::mesh::load_vertices(
        &super::data("proximity_meshes/meshes/cube.obj"),
        Some(Vector3::new(0.1, 0.1, 0.1)),
    )
    .unwrap();
    let hull = Body::new(
        "hull",
        vec![Part::convex_hull(Isometry3::identity(), &pts, "cube.obj").unwrap()],
    );
    let p = signed_distance(
        &hull,
        &Isometry3::identity(),
        &ball,
        &Isometry3::translation(0.0, 0.0, -0.7),
        10.0,
    );
    assert!((p.distance - 0.5).abs() < 1e-9, "{p:?}");
}

#[test]
fn a_missing_mesh_names_the_link_the_paths_tried_and_the_fix() {
    let model = RobotModel::from_file(super::data("arm3_mesh.urdf")).unwrap();
    let link = model.link_index("link1").unwrap();
    let err =
        Body::from_link(&model, link, None, &[std::path::PathBuf::from("/nowhere")]).unwrap_err();
    assert!(matches!(err, GeometryError::MeshNotFound { .. }));
    let text = err.to_string();
    for part in [
        "link 'link1'",
        "package://proximity_meshes/meshes/cube.stl",
        "/nowhere",
        "ROS_PACKAGE_PATH",
    ] {
        assert!(text.contains(part), "{part} missing from: {text}");
    }
}

#[test]
fn bad_sizes_are_errors() {
    assert!(Part::sphere(Isometry3::identity(), -1.0).is_err());
    assert!(Part::cuboid(Isometry3::identity(), Vector3::new(1.0, f64::NAN, 1.0)).is_err());
    assert!(Part::convex_hull(Isometry3::identity(), &[Vector3::zeros(); 3], "flat").is_err());
}

#[test]
fn a_concave_mesh_decomposed_follows_its_notch_where_the_hull_fills_it() {
    // An L-shaped prism: [0,2]×[0,1] ∪ [0,1]×[0,2], z in [0,1]. A sphere of radius 0.1 in the
    // notch at (1.5, 1.5, 0.5) is 0.5 − 0.1 from the L, but inside its hull.
    let (pts, tris) =
        tasl::geometry::mesh::load_triangles(&super::data("proximity_meshes/meshes/ell.obj"), None)
            .unwrap();
    let ball = Body::new(
        "ball",
        vec![Part::sphere(Isometry3::identity(), 0.1).unwrap()],
    );
    let at = Isometry3::translation(1.5, 1.5, 0.5);
    let hull = Body::new(
        "hull",
        vec![Part::convex_hull(Isometry3::identity(), &pts, "ell").unwrap()],
    );
    let parts = Body::new(
        "parts",
        vec![Part::convex_decomposition(Isometry3::identity(), &pts, &tris, "ell").unwrap()],
    );
    let d_hull = signed_distance(&hull, &Isometry3::identity(), &ball, &at, 10.0).distance;
    let d_parts = signed_distance(&parts, &Isometry3::identity(), &ball, &at, 10.0).distance;
    eprintln!("notch: hull {d_hull:.4} m, convex parts {d_parts:.4} m, exact 0.4 m");
    assert!(d_hull < 0.0, "the hull fills the notch ({d_hull})");
    // V-HACD works on voxels: its parts are within a few centimetres of the surface.
    assert!((d_parts - 0.4).abs() < 0.05, "{d_parts}");
    // Outside the notch both agree with the box face: 1 − 0.1 beyond x = 2.
    let side = Isometry3::translation(3.0, 0.5, 0.5);
    let d = signed_distance(&parts, &Isometry3::identity(), &ball, &side, 10.0).distance;
    assert!((d - 0.9).abs() < 0.05, "{d}");
}

/// A link whose collision mesh is concave: as a URDF link it is a convex hull by default, and
/// split into convex parts with `Body::from_link_meshes(.., true)` (the language's
/// `arm.link("tray", "decompose")`), where the sphere in the notch is 0.4 m away.
#[test]
fn a_concave_link_mesh_can_be_decomposed() {
    let model = RobotModel::from_file(super::data("ell_link.urdf")).unwrap();
    let tray = model.link_index("tray").unwrap();
    let dir = super::data("ell_link.urdf").parent().unwrap().to_path_buf();
    let hull = Body::from_link(&model, tray, Some(&dir), &[]).unwrap();
    let parts = Body::from_link_meshes(&model, tray, Some(&dir), &[], true).unwrap();
    let ball = Body::new(
        "ball",
        vec![Part::sphere(Isometry3::identity(), 0.1).unwrap()],
    );
    let at = Isometry3::translation(1.5, 1.5, 0.5);
    let d_hull = signed_distance(&hull, &Isometry3::identity(), &ball, &at, 10.0).distance;
    let d_parts = signed_distance(&parts, &Isometry3::identity(), &ball, &at, 10.0).distance;
    assert!(d_hull < 0.0, "the hull fills the notch ({d_hull})");
    assert!((d_parts - 0.4).abs() < 0.05, "{d_parts}");
}
