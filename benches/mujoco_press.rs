//! The Panda pressing a box in MuJoCo (tasks/panda_press.task in tasks/scenes/box.xml), per
//! simulated millisecond: read the joints and the F/T sensor, one tasl tick, write the command,
//! one MuJoCo step (1 ms timestep; the servo runs inside it). Measured in free space (the
//! approach) and in steady contact, and MuJoCo's step alone for the split.
//!
//! `cargo bench --features mujoco --bench mujoco_press` (after scripts/setup-mujoco.sh).
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Isometry3;
use std::path::Path;
use tasl::backends::mujoco::MujocoRobot;
use tasl::backends::mujoco::{contact_tool, FtNoise, MujocoWorld, RobotPlacement, WorldOptions};
use tasl::control::{Controller, ControllerSettings};
use tasl::runtime::{JointState, Robot, Stepper, StepperSettings};

const DT: f64 = 0.001;

struct Loop {
    stepper: Stepper,
    robot: MujocoRobot,
    q: Vec<f64>,
    qdot: Vec<f64>,
    t: f64,
}

impl Loop {
    fn new() -> Loop {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let loaded = tasl::lang::load_task(&root.join("tasks/panda_press.task"), &[])
            .unwrap_or_else(|d| panic!("{}", d.render(false)));
        let model = loaded.robot.clone().expect("the task has a robot");
        let env = loaded
            .environment
            .clone()
            .expect("the task declares its tool");
        let tool = contact_tool(&model, &env.setup, FtNoise::default()).expect("tool");
        let names: Vec<String> = loaded.joints.iter().map(|(n, _)| n.clone()).collect();
        let q0: Vec<f64> = loaded
            .joints
            .iter()
            .map(|(_, v)| loaded.task.graph().variables()[v.index()].initial)
            .collect();
        let world = MujocoWorld::load(
            root.join("tasks/scenes/box.xml"),
            WorldOptions {
                robot: Some(RobotPlacement {
                    model,
                    base: Isometry3::identity(),
                    mesh_search_path: vec![],
                }),
                tools: vec![tool.tool],
                sites: vec![tool.site],
                ft_sensors: vec![tool.sensor],
                ..WorldOptions::default()
            },
        )
        .expect("the scene loads");
        let mut robot = MujocoRobot::new(world, names, vec![env.setup.channel.clone()]).unwrap();
        robot.set_positions(&q0).unwrap();
        let settings = ControllerSettings {
            period: DT,
            ..ControllerSettings::default()
        };
        let ctrl = Controller::new(loaded.task, &settings).expect("compiles");
        let stepper = Stepper::new(ctrl, loaded.joints, StepperSettings::default()).unwrap();
        let n = q0.len();
        Loop {
            stepper,
            robot,
            q: vec![0.0; n],
            qdot: vec![0.0; n],
            t: 0.0,
        }
    }

    /// One simulated millisecond: sense, tick, command, step.
    fn step(&mut self) {
        let r = &mut self.robot;
        r.read_positions(&mut self.q).unwrap();
        let measured = r.read_velocities(&mut self.qdot).unwrap();
        r.read_sensors(self.t, &mut self.stepper).unwrap();
        self.stepper
            .step(
                self.t,
                JointState {
                    positions: &self.q,
                    velocities: measured.then_some(self.qdot.as_slice()),
                },
            )
            .unwrap();
        r.write_command(self.stepper.command()).unwrap();
        r.advance(DT).unwrap();
        self.stepper.advance(DT);
        self.t += DT;
    }

    /// The normal force on the box (N), from MuJoCo's sensor, in world axes.
    fn normal_force(&self) -> f64 {
        let w = self.robot.world();
        let pose = w.sensor_pose("ft").unwrap();
        let f = pose.rotation * w.wrench_exact("ft").unwrap().force;
        // The sensor also carries the 0.5 kg tool: add its weight back (world z up).
        f.z + 0.5 * 9.81
    }
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("panda_press_per_simulated_ms");
    group.bench_function("free_space_step_and_tick", |b| {
        // The approach lasts about 1 s: time batches of 700 ms from fresh starts (after 100 ms
        // of settling), excluding the set-up.
        b.iter_custom(|iters| {
            let mut total = std::time::Duration::ZERO;
            let mut done = 0;
            while done < iters {
                let mut free = Loop::new();
                for _ in 0..100 {
                    free.step();
                }
                let n = (iters - done).min(700);
                let start = std::time::Instant::now();
                for _ in 0..n {
                    free.step();
                }
                total += start.elapsed();
                done += n;
            }
            total
        })
    });
    let mut contact = Loop::new();
    for _ in 0..4000 {
        contact.step();
    }
    let f = contact.normal_force();
    assert!((f - 10.0).abs() < 0.5, "not in steady contact: {f} N");
    group.bench_function("in_contact_step_and_tick", |b| b.iter(|| contact.step()));
    let mut world_only = Loop::new();
    for _ in 0..4000 {
        world_only.step();
    }
    group.bench_function("in_contact_mujoco_step_only", |b| {
        b.iter(|| world_only.robot.advance(DT).unwrap())
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
