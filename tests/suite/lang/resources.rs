//! Every file the checker reads comes through `Resources`: a task with a spline table, an SRDF,
//! a URDF whose link has a `package://` mesh and an obstacle mesh checks from
//! `MemoryResources` alone (the files' contents are compiled in; nothing is read at check
//! time), and gives the same expressions as the same files read from a folder. A missing one
//! is an error that names it.

use std::path::Path;
use tasl::expr::Evaluator;
use tasl::lang::{load_source_with, FileResources, LoadedTask, MemoryResources, Resources};

const ARM: &str = include_str!("../../data/proximity/arm3.urdf");
const PROBE: &str = include_str!("../../data/proximity/arm3_mesh.urdf");
const SRDF: &str = include_str!("../../data/proximity/arm3.srdf");
const CUBE_STL: &[u8] = include_bytes!("../../data/proximity/proximity_meshes/meshes/cube.stl");
const CUBE_OBJ: &[u8] = include_bytes!("../../data/proximity/proximity_meshes/meshes/cube.obj");
const HAT: &str = include_str!("../../lang_fixtures/splines/hat.csv");

/// The URDF mesh as arm3_mesh.urdf writes it.
const PACKAGE_MESH: &str = "package://proximity_meshes/meshes/cube.stl";

/// Two robots (one for the SRDF, one with a mesh link), an obstacle mesh and a spline.
const TASK: &str = "robot arm = urdf(\"arm3.urdf\")\n\
    robot probe = urdf(\"probe.urdf\") base frame(rot_z(0), vector(1, 0, 0))\n\
    let block = mesh(\"block.obj\", frame(rot_z(0), vector(1, 3, 0.1)))\n\
    output pairs = self_distances(arm, 0.5, \"arm3.srdf\")\n\
    output all_pairs = self_distances(arm, 0.5)\n\
    output gap = distance(probe.link(\"link1\"), block)\n\
    output hat = spline(\"hat.csv\", time)\n";

fn memory() -> MemoryResources {
    MemoryResources::new()
        .with_robot("arm3.urdf", ARM)
        .with_robot("probe.urdf", PROBE)
        .with_text("arm3.srdf", SRDF)
        .with_text("hat.csv", HAT)
        .with_mesh(PACKAGE_MESH, CUBE_STL)
        .with_mesh("block.obj", CUBE_OBJ)
}

fn load(resources: &dyn Resources) -> Result<LoadedTask, String> {
    load_source_with(Path::new("memory.task"), TASK, resources, &[]).map_err(|d| d.render(false))
}

/// Every output's values at `time`, by output name, in order.
fn values(t: &LoadedTask, time: f64) -> Vec<(String, Vec<f64>)> {
    let mut ev = Evaluator::for_all(t.task.graph());
    ev.evaluate(t.task.graph(), time);
    t.task
        .outputs()
        .iter()
        .map(|o| {
            (
                o.name.clone(),
                ev.raw_value(o.expr.id(), o.expr.ty()).to_vec(),
            )
        })
        .collect()
}

#[test]
fn a_task_checks_with_every_file_from_memory_as_from_a_folder() {
    let from_memory = load(&memory()).unwrap_or_else(|e| panic!("{e}"));

    // The same files in a folder (the URDF's mesh under the package path).
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.path().join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, bytes).unwrap();
    };
    write("arm3.urdf", ARM.as_bytes());
    write("probe.urdf", PROBE.as_bytes());
    write("arm3.srdf", SRDF.as_bytes());
    write("hat.csv", HAT.as_bytes());
    write("block.obj", CUBE_OBJ);
    write("pkgs/proximity_meshes/meshes/cube.stl", CUBE_STL);
    let files = FileResources::new(dir.path()).with_package_path(&[dir.path().join("pkgs")]);
    let from_files = load(&files).unwrap_or_else(|e| panic!("{e}"));

    let count = |t: &LoadedTask, prefix: &str| {
        t.task
            .outputs()
            .iter()
            .filter(|o| o.name.starts_with(&format!("{prefix}[")))
            .count()
    };
    // The SRDF was read: it takes the pair (link2, hand) out of the self-distances.
    assert_eq!(
        count(&from_memory, "pairs") + 1,
        count(&from_memory, "all_pairs")
    );
    assert_eq!(count(&from_memory, "pairs"), count(&from_files, "pairs"));
    for time in [0.0, 0.5, 1.5] {
        let (m, f) = (values(&from_memory, time), values(&from_files, time));
        assert_eq!(m, f, "at t = {time}");
        // The meshes were read: probe's link1, the cube scaled to ±0.1 m at (1, 0, 0.1), and
        // the ±1 m obstacle cube at (1, 3, 0.1) face each other 3 − 1 − 0.1 m apart.
        let gap = m.iter().find(|(n, _)| n == "gap").unwrap().1[0];
        assert!((gap - 1.9).abs() < 1e-9, "gap {gap}");
    }
    // The spline was read: through (0, 0), (1, 1), (2, 0), S(1) = 1.
    let hat = values(&from_memory, 1.0)
        .into_iter()
        .find(|(n, _)| n == "hat")
        .unwrap()
        .1[0];
    assert!((hat - 1.0).abs() < 1e-14, "S(1) = {hat}");
}

/// The diagnostics of the task with `drop` left out of memory.
fn without(drop: &str) -> String {
    let full = memory();
    let mut m = MemoryResources::new();
    let take = |name: &str| name != drop;
    if take("arm3.urdf") {
        m = m.with_robot("arm3.urdf", ARM);
    }
    m = m.with_robot("probe.urdf", PROBE);
    if take("arm3.srdf") {
        m = m.with_text("arm3.srdf", SRDF);
    }
    if take("hat.csv") {
        m = m.with_text("hat.csv", HAT);
    }
    if take(PACKAGE_MESH) {
        m = m.with_mesh(PACKAGE_MESH, CUBE_STL);
    }
    if take("block.obj") {
        m = m.with_mesh("block.obj", CUBE_OBJ);
    }
    assert!(load(&full).is_ok());
    match load(&m) {
        Ok(_) => panic!("loads without {drop}"),
        Err(e) => e,
    }
}

#[test]
fn a_file_missing_from_memory_is_an_error_naming_it() {
    for (drop, says) in [
        ("hat.csv", "cannot make a spline of 'hat.csv'"),
        ("arm3.srdf", "cannot read SRDF 'arm3.srdf'"),
        ("block.obj", "obstacle: mesh 'block.obj' not found"),
        (
            PACKAGE_MESH,
            "link 'link1': mesh 'package://proximity_meshes/meshes/cube.stl' not found",
        ),
    ] {
        let text = without(drop);
        assert!(
            text.contains(says),
            "without {drop}, no `{says}` in:\n{text}"
        );
        assert!(text.contains("in memory"), "without {drop}:\n{text}");
    }
}
