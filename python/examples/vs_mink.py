"""The Panda pose problem of panda_pose.task solved by tasl and by mink in one process (and by
pink and PlaCo when they are installed), each from the same start, with the time per tick.

    pip install mink            # and optionally: pip install pin-pink placo
    python python/examples/vs_mink.py [--ticks 3000] [--repeat 3]

The problem, as each library poses it:
* tasl: panda_pose.task (pose error gain 4 weight 1, posture gain 1 weight 0.01, the URDF's
  position, velocity and acceleration limits), `Controller.step` per tick;
* mink: FrameTask on the `tcp` body (costs 1, gain 4·dt: the same first-order decay per
  tick), PostureTask (cost 0.01, gain dt), ConfigurationLimit and VelocityLimit, `solve_ik`
  with DAQP, on a MuJoCo model compiled from the same URDF;
* pink: the same tasks on a Pinocchio model of the URDF, `solve_ik` with DAQP;
* PlaCo: a soft frame task (weights 1) and a soft joints task (0.01) with joint and velocity
  limits, `KinematicsSolver.solve` (PlaCo's tasks correct the whole error each tick).
Each library integrates its own command (q += dt·q̇) and reports where its tcp ends.
"""

from __future__ import annotations

import argparse
import math
import pathlib
import statistics
import time

import numpy as np

import tasl

HERE = pathlib.Path(__file__).resolve().parent
URDF = HERE.parents[1] / "urdf" / "panda.urdf"
Q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8])
DT = 0.001
K_POSE, K_POSTURE, W_POSTURE = 4.0, 1.0, 1e-2
JOINTS = [f"panda_joint{i}" for i in range(1, 8)]
VMAX = [2.175] * 4 + [2.61] * 3


def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


GOAL_R = rot_z(0.3) @ rot_x(math.pi)
GOAL_P = np.array([0.45, 0.1, 0.4])


def errors(R, p):
    """Position (m) and orientation (rad) error of a tcp pose against the goal."""
    c = (np.trace(GOAL_R.T @ R) - 1) / 2
    return float(np.linalg.norm(p - GOAL_P)), math.acos(max(-1.0, min(1.0, c)))


def run_tasl(ticks):
    task = tasl.load(HERE / "panda_pose.task")
    ctrl = task.controller(DT)
    q = task.initial.copy()
    step_ns, tick_s = [], []
    for k in range(ticks):
        t = k * DT
        start = time.perf_counter_ns()
        r = ctrl.step(t, q)
        command = r.command
        step_ns.append(time.perf_counter_ns() - start)
        tick_s.append(r.tick_time)
        q += DT * command
    pose = r.outputs["tcp_pose"]
    return {"step": step_ns, "tick": [x * 1e9 for x in tick_s]}, errors(pose[:3, :3], pose[:3, 3])


def mujoco_model():
    import mujoco

    # Keep the fixed-joint links (the tcp) as bodies of their own.
    text = URDF.read_text().replace(
        '<robot name="panda">',
        '<robot name="panda"><mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>')
    return mujoco.MjModel.from_xml_string(text)


def run_mink(ticks):
    import mink

    model = mujoco_model()
    configuration = mink.Configuration(model, Q0.copy())
    frame = mink.FrameTask("tcp", "body", position_cost=1.0, orientation_cost=1.0,
                           gain=K_POSE * DT)
    frame.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(GOAL_R), GOAL_P))
    posture = mink.PostureTask(model, cost=W_POSTURE, gain=K_POSTURE * DT)
    posture.set_target(Q0.copy())
    limits = [mink.ConfigurationLimit(model),
              mink.VelocityLimit(model, dict(zip(JOINTS, VMAX)))]
    solve_ns = []
    for _ in range(ticks):
        start = time.perf_counter_ns()
        v = mink.solve_ik(configuration, [frame, posture], DT, "daqp", limits=limits)
        solve_ns.append(time.perf_counter_ns() - start)
        configuration.integrate_inplace(v, DT)
    T = configuration.get_transform_frame_to_world("tcp", "body").as_matrix()
    return {"solve_ik": solve_ns}, errors(T[:3, :3], T[:3, 3])


def run_pink(ticks):
    import pink
    import pinocchio as pin

    model = pin.buildModelFromUrdf(str(URDF))
    data = model.createData()
    configuration = pink.Configuration(model, data, Q0.copy())
    frame = pink.tasks.FrameTask("tcp", position_cost=1.0, orientation_cost=1.0,
                                 gain=K_POSE * DT)
    frame.set_target(pin.SE3(GOAL_R, GOAL_P))
    posture = pink.tasks.PostureTask(cost=W_POSTURE, gain=K_POSTURE * DT)
    posture.set_target(Q0.copy())
    solve_ns = []
    for _ in range(ticks):
        start = time.perf_counter_ns()
        v = pink.solve_ik(configuration, [frame, posture], DT, solver="daqp")
        solve_ns.append(time.perf_counter_ns() - start)
        configuration.integrate_inplace(v, DT)
    T = configuration.get_transform_frame_to_world("tcp").homogeneous
    return {"solve_ik": solve_ns}, errors(T[:3, :3], T[:3, 3])


def run_placo(ticks):
    import placo

    robot = placo.RobotWrapper(str(URDF), placo.Flags.ignore_collisions)
    for name, x in zip(JOINTS, Q0):
        robot.set_joint(name, x)
    robot.update_kinematics()
    solver = placo.KinematicsSolver(robot)
    solver.mask_fbase(True)
    solver.dt = DT
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    goal = np.eye(4)
    goal[:3, :3], goal[:3, 3] = GOAL_R, GOAL_P
    solver.add_frame_task("tcp", goal).configure("tcp", "soft", 1.0, 1.0)
    posture = solver.add_joints_task()
    posture.set_joints(dict(zip(JOINTS, Q0)))
    posture.configure("posture", "soft", W_POSTURE)
    solve_ns = []
    for _ in range(ticks):
        start = time.perf_counter_ns()
        solver.solve(True)
        solve_ns.append(time.perf_counter_ns() - start)
        robot.update_kinematics()
    T = robot.get_T_world_frame("tcp")
    return {"solve": solve_ns}, errors(T[:3, :3], T[:3, 3])


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000, help="ticks per run (dt = 1 ms)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per library; the best "
                        "median per tick is printed")
    parser.add_argument("--only", nargs="*", default=None,
                        help="libraries to run (tasl mink pink placo)")
    args = parser.parse_args(argv)
    runners = {"tasl": run_tasl, "mink": run_mink, "pink": run_pink, "placo": run_placo}
    chosen = args.only or list(runners)
    medians = {}
    start_pose = tasl.load(HERE / "panda_pose.task").controller(DT).step(0.0, Q0).outputs["tcp_pose"]
    start = errors(start_pose[:3, :3], start_pose[:3, 3])
    print(f"Panda pose problem, {args.ticks} ticks of {DT * 1e3:g} ms, best of {args.repeat} runs;"
          f" the tcp starts {start[0]:.3f} m and {start[1]:.3f} rad from the goal")
    print(f"{'library':<7} {'timed call':<10} {'median/tick':>12} {'p90/tick':>10}"
          f" {'position error':>15} {'orientation error':>18}")
    for name in chosen:
        try:
            best, final = None, None
            for _ in range(args.repeat):
                times, final = runners[name](args.ticks)
                if best is None or statistics.median(next(iter(times.values()))) < \
                        statistics.median(next(iter(best.values()))):
                    best = times
        except ImportError as e:
            if name in ("tasl", "mink"):
                raise
            print(f"{name:<7} not installed ({e.name})")
            continue
        for call, ns in best.items():
            med = statistics.median(ns) / 1e3
            p90 = sorted(ns)[int(0.9 * len(ns))] / 1e3
            medians[(name, call)] = med
            print(f"{name:<7} {call:<10} {med:>9.2f} µs {p90:>7.2f} µs"
                  f" {final[0]:>13.2e} m {final[1]:>14.2e} rad")
        # Every solver moves the tcp towards the goal (at gain 4 the error falls to e^-1.2 = 0.3
        # of its start in 300 ticks).
        if not final[0] < 0.5 * start[0]:
            raise SystemExit(f"{name} did not approach the goal: the tcp is {final[0]:.3g} m off "
                             f"(it started {start[0]:.3g} m off)")
    step = medians.get(("tasl", "step"))
    for other in [("mink", "solve_ik"), ("pink", "solve_ik"), ("placo", "solve")]:
        if step and other in medians:
            ratio = medians[other] / step
            than = f"{ratio:.1f}x faster" if ratio >= 1 else f"{1 / ratio:.2f}x slower"
            print(f"tasl step() is {than} than {other[0]}'s {other[1]}")


if __name__ == "__main__":
    main()
