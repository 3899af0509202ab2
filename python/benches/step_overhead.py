"""What `Controller.step` costs from Python over the same step in Rust, on the Panda pose task
(python/examples/panda_pose.task, the tick benchmark's problem).

    python python/benches/step_overhead.py [--steps 20000] [--repeat 7]

Both loops step a fresh controller `steps` times at the task's initial q (the same QP every
tick, so the two loops solve the same problems), in one process:
* Rust: `Controller._rust_loop(steps, integrate=False)`, the library's `Stepper::step` called
  from Rust alone;
* Python: `r = ctrl.step(t, q); r.command` per step: the call, the argument conversion, the
  GIL release, the result object and its command array.
The difference per step is the cost of the binding. Both are timed with the thread's CPU
clock (`time.thread_time`), which the machine's other work does not advance while this thread
waits for a core; the loops alternate and the best and the median of `repeat` runs are
printed.
Also with the kinematic integration (q += dt·q̇ in Rust, and in numpy in Python), which adds
the array arithmetic a real Python loop does.
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import time

import numpy as np

import tasl

HERE = pathlib.Path(__file__).resolve().parent
TASK = HERE.parent / "examples" / "panda_pose.task"


def python_fixed(task, steps):
    ctrl = task.controller(0.001)
    q = task.initial.copy()
    times = [k * 0.001 for k in range(steps)]
    step = ctrl.step
    start = time.thread_time()
    for t in times:
        step(t, q).command
    return time.thread_time() - start


def python_integrating(task, steps):
    ctrl = task.controller(0.001)
    q = task.initial.copy()
    times = [k * 0.001 for k in range(steps)]
    step = ctrl.step
    start = time.thread_time()
    for t in times:
        q += 0.001 * step(t, q).command
    return time.thread_time() - start


def rust(task, steps, integrate):
    ctrl = task.controller(0.001)
    start = time.thread_time()
    ctrl._rust_loop(steps, integrate)
    return time.thread_time() - start


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args(argv)
    task = tasl.load(TASK)
    n = args.steps
    for label, py, rs in [
        ("fixed q", lambda: python_fixed(task, n), lambda: rust(task, n, False)),
        ("q += dt*qd", lambda: python_integrating(task, n), lambda: rust(task, n, True)),
    ]:
        py_us, rs_us = [], []
        for _ in range(args.repeat):
            rs_us.append(rs() / n * 1e6)
            py_us.append(py() / n * 1e6)
        over = [p - r for p, r in zip(py_us, rs_us)]
        print(f"{label:<11} Rust step {min(rs_us):6.2f} µs (median {statistics.median(rs_us):6.2f})"
              f"  Python step() {min(py_us):6.2f} µs (median {statistics.median(py_us):6.2f})"
              f"  overhead {min(p - r for p, r in zip(sorted(py_us), sorted(rs_us))):5.2f} µs"
              f" (median of pairs {statistics.median(over):5.2f}, range {min(over):5.2f}"
              f"..{max(over):5.2f})")


if __name__ == "__main__":
    main()
