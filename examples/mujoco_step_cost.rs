//! Wall-clock cost of the MuJoCo world per simulated millisecond: the planar 2R arm (vertical,
//! gravity on) following a joint velocity command, 1 ms timestep, 10 ms ticks.
//!
//! `cargo run --release --features mujoco --example mujoco_step_cost`
use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use std::path::Path;
use tasl::backends::mujoco::{MujocoWorld, RobotPlacement, WorldOptions};
use tasl::robot::RobotModel;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model =
        RobotModel::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/planar_2r.urdf"))?;
    let scene = r#"<mujoco><option timestep="0.001"/><worldbody/></mujoco>"#;
    let mut world = MujocoWorld::from_scene_str(
        scene,
        "inline scene",
        Path::new("."),
        WorldOptions {
            robot: Some(RobotPlacement {
                model,
                base: Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        std::f64::consts::FRAC_PI_2,
                    ),
                ),
                mesh_search_path: vec![],
            }),
            ..Default::default()
        },
    )?;
    world.set_joint_velocity_command(&DVector::from_row_slice(&[0.2, -0.3]))?;
    let ticks = 2000; // 20 s simulated
    let start = std::time::Instant::now();
    for _ in 0..ticks {
        world.step(0.01)?;
    }
    let wall = start.elapsed().as_secs_f64();
    let simulated_ms = world.time() * 1000.0;
    println!(
        "{:.2} µs per simulated ms ({:.0}× real time), {} MuJoCo steps of 1 ms",
        wall * 1e6 / simulated_ms,
        simulated_ms / 1000.0 / wall,
        simulated_ms.round()
    );
    Ok(())
}
