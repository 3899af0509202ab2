"""Your own control loop around a tasl task: read the robot, step, command, repeat.

    python python/examples/user_loop.py [--task tasks/move_to_pose.task]

Here the "robot" is a kinematic arm (it follows the command exactly, q += dt·q̇), so the run
is the one `tasl run` makes on its built-in arm. For a real arm, replace `read_joints` and
`send_velocity` with its SDK's calls, and give the step the inputs your sensors measure:
`ctrl.step(t, q, {"ft": wrench})`. Whatever fails in a step (a NaN or stale sensor value, an
infeasible constraint) commands exactly zero velocity and says why in `result.failure`.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import tasl

ROOT = pathlib.Path(__file__).resolve().parents[2]


class KinematicArm:
    """Stands in for a velocity-controlled robot."""

    def __init__(self, q0):
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros_like(self.q)

    def read_joints(self):
        return self.q.copy()

    def send_velocity(self, qd):
        self.qd = np.asarray(qd, dtype=float)

    def wait(self, dt):
        self.q += dt * self.qd


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default=str(ROOT / "tasks" / "move_to_pose.task"))
    parser.add_argument("--dt", type=float, default=0.001)
    args = parser.parse_args(argv)

    task = tasl.load(args.task)
    print(f"{task.path}: joints {', '.join(task.joints)}")
    print(f"  outputs: {', '.join(o.name for o in task.outputs)}; monitors: "
          f"{', '.join(task.monitors) or 'none'}")
    ctrl = task.controller(dt=args.dt)
    arm = KinematicArm(task.initial)
    duration = task.duration or 10.0
    steps = int(round(duration / args.dt))
    first = None
    for k in range(steps + 1):
        t = k * args.dt
        result = ctrl.step(t, arm.read_joints())
        if result.failure:
            print(f"t = {t:.3f} s: {result.failure.code}: {result.failure.message}")
        if first is None:
            first = result.outputs
        if result.stop:
            break
        arm.send_velocity(result.command)
        arm.wait(args.dt)
    arm.send_velocity(np.zeros(len(task.joints)))
    stats = ctrl.stats()
    print(f"stopped at t = {result.time:.3f} s ({result.stop or 'duration'}), "
          f"{stats['ticks']} steps, {stats['failures']} failed")
    for name, value in result.outputs.items():
        if np.ndim(value) == 0:
            print(f"  {name}: {first[name]:.6g} -> {value:.6g}")
    if stats["failures"]:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
