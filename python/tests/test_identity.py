"""A Python loop that integrates q += dt·q̇ itself gives the trace `tasl run` writes on its
built-in kinematic arm, on every shipped single-robot example that runs there without
options (those with an `environment` run on the compliant contact world instead, and
two_arms.task has two robots), and with recorded inputs, dropouts and stale samples.

The only difference allowed is the rounding of the tick time: `tasl run` rounds k·dt to the
nanosecond, the loop uses k·dt (a few 1e-16 s), and rotations are compared as matrices after
exp of the trace's rotation vectors. The bound is 1e-12 throughout.
"""

import json

import pytest

import tasl
from conftest import run_cli
from loops import Replay, compare, kinematic_loop

EXAMPLES = [
    "admittance", "avoid_hand", "circle", "follow_ur5e", "grip", "joint_limits", "laser_band",
    "litmus_learned", "litmus_seed002", "move_to_pose", "panda_avoid", "press_phases",
    "redundancy", "weights",
]

TOLERANCE = 1e-12


def test_the_example_list_is_every_single_robot_task_without_an_environment(root):
    chosen = []
    for f in sorted((root / "tasks").glob("*.task")):
        t = tasl.load(f)
        declares_environment = any(
            line.startswith("environment") for line in f.read_text().splitlines())
        if len(t.robots) == 1 and not declares_environment:
            chosen.append(f.stem)
    assert chosen == EXAMPLES


@pytest.mark.parametrize("name", EXAMPLES)
def test_python_loop_gives_the_trace_of_tasl_run(name, root, tasl_bin, tmp_path):
    out = tmp_path / name
    r = run_cli(tasl_bin, "run", f"tasks/{name}.task", "--out", out, "-q")
    assert r.returncode == 0, r.stderr
    task = tasl.load(root / "tasks" / f"{name}.task")
    ctrl = task.controller(0.001)
    records = kinematic_loop(ctrl, task.duration or 10.0)
    assert compare(task, records, out / "trace.csv") <= TOLERANCE
    summary = json.loads((out / "summary.json").read_text())
    last = records[-1][2]
    assert summary["stop_reason"] == (last.stop or "duration")
    stats = ctrl.stats()
    assert stats["ticks"] == summary["ticks"] == len(records)
    assert stats["failures"] == summary["solver_failures"]
    assert stats["events"] == summary["events"]


def test_recorded_frames_with_velocity_replayed_from_python(root, tasl_bin, tmp_path):
    """avoid_hand.task with the person's hand recorded: a frame input `with velocity`, fed
    as (position, rotation) pairs stamped with their recording times."""
    recording = root / "tasks" / "proximity" / "hand.csv"
    out = tmp_path / "hand"
    r = run_cli(tasl_bin, "run", "tasks/avoid_hand.task", "--inputs", recording, "--out", out, "-q")
    assert r.returncode == 0, r.stderr
    task = tasl.load(root / "tasks" / "avoid_hand.task")
    records = kinematic_loop(task.controller(0.001), 4.0, feed=Replay(recording, task))
    assert compare(task, records, out / "trace.csv") <= TOLERANCE
    # The hand came close: the arm moved away (the bands were active).
    clearances = [rec[2].outputs["clearance"] for rec in records]
    assert min(clearances) < 0.06


def _references(path, dropout_at, gap):
    """q_ref/qd_ref rows every 10 ms for follow_ur5e.task: a slow sine on the elbow, a NaN
    elbow reference at `dropout_at`, and no rows at all within `gap`."""
    import math

    names = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
             "wrist_2_joint", "wrist_3_joint"]
    home = [0, -1.5708, 1.5708, -1.5708, -1.5708, 0]
    cols = [f"q_ref_{n}" for n in names] + [f"qd_ref_{n}" for n in names]
    lines = ["time," + ",".join(cols)]
    for k in range(0, 50):
        t = round(0.01 * k, 2)
        if gap[0] < t < gap[1]:
            continue
        q = list(home)
        q[2] += 0.1 * math.sin(2 * t)
        qd = [0.0] * 6
        qd[2] = 0.2 * math.cos(2 * t)
        cells = [repr(x) for x in q + qd]
        if abs(t - dropout_at) < 1e-9:
            cells[2] = ""
        lines.append(f"{t}," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("max_failures", [0, 20])
def test_dropouts_and_stale_inputs_fail_as_tasl_run_does(max_failures, root, tasl_bin, tmp_path):
    recording = tmp_path / "refs.csv"
    _references(recording, dropout_at=0.1, gap=(0.2, 0.26))
    out = tmp_path / "out"
    r = run_cli(tasl_bin, "run", "tasks/follow_ur5e.task", "--inputs", recording,
                "--input-timeout", "0.02", "--max-failures", max_failures, "--duration", "0.5",
                "--out", out, "-q")
    assert r.returncode == (0 if max_failures == 0 else 2), r.stderr
    task = tasl.load(root / "tasks" / "follow_ur5e.task")
    names = [i.name for i in task.inputs]
    ctrl = task.controller(0.001, max_failures=max_failures, timeouts={n: 0.02 for n in names})
    records = kinematic_loop(ctrl, 0.5, feed=Replay(recording, task))
    assert compare(task, records, out / "trace.csv") <= TOLERANCE
    codes = [rec[2].failure.code for rec in records if rec[2].failure]
    summary = json.loads((out / "summary.json").read_text())
    assert {c: codes.count(c) for c in set(codes)} == summary["failures_by_reason"]
    assert "input_dropout" in codes and "stale_input" in codes
    for t, _, res in records:
        if res.failure:
            assert not res.command.any(), t
    if max_failures:
        assert records[-1][2].stop == summary["stop_reason"]
        assert records[-1][2].stop.startswith("error: 20 consecutive tick failures")
