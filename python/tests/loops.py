"""A Python control loop as a user writes it, and its comparison with a `tasl run` trace."""

import csv
import math

import numpy as np


def ticks(duration, dt):
    """The number of ticks `tasl run` makes: k = 0 ..= floor(duration / dt)."""
    return math.floor(duration / dt * (1 + 1e-12)) + 1


def kinematic_loop(ctrl, duration, q0=None, feed=None):
    """Steps `ctrl` on a kinematic arm that integrates `q += dt·q̇` itself, until a stop or the
    duration, as `tasl run` does on its built-in arm. `feed(k, t)` gives the inputs of tick k
    as (inputs, stamps). Returns [(t, q, result)]."""
    dt = ctrl.dt
    q = np.array(ctrl.initial if q0 is None else q0, dtype=float)
    n = ticks(duration, dt)
    records = []
    for k in range(n):
        t = k * dt
        inputs, stamps = feed(k, t) if feed else (None, None)
        r = ctrl.step(t, q, inputs, stamps=stamps)
        records.append((t, q.copy(), r))
        if r.stop or k == n - 1:
            break
        q += dt * r.command
    return records


def read_trace(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


def rotation_from_vector(rv):
    """exp of a rotation vector (Rodrigues)."""
    rv = np.asarray(rv, dtype=float)
    a = np.linalg.norm(rv)
    if a == 0.0:
        return np.eye(3)
    k = rv / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)


def _row_values(task, t, q, r):
    """The trace columns of one step, from what Python sees: the q it gave, the command, the
    features and outputs; frames and rotations as matrices (compared after exp)."""
    vals = [("time", t)]
    vals += [(f"q.{n}", q[j]) for j, n in enumerate(task.joints)]
    vals += [(f"qdot.{n}", r.command[j]) for j, n in enumerate(task.joints)]
    vals += list(r.features.items())
    vals += [(n + ".dot", v) for n, v in r.feature_velocities.items()]
    matrices = []
    outputs = r.outputs
    columns = iter(task.columns[len(vals) - 1:])
    for o in task.outputs:
        v = outputs[o.name]
        cols = [next(columns) for _ in o.columns]
        if o.type == "frame":
            vals += list(zip(cols[:3], v[:3, 3]))
            matrices.append((cols[3:], v[:3, :3]))
        elif o.type == "rotation":
            matrices.append((cols, v))
        elif o.type == "scalar":
            vals.append((cols[0], v))
        else:
            vals += list(zip(cols, np.ravel(v)))
    return vals, matrices


def compare(task, records, trace_path):
    """The largest difference between the loop's records and the trace at `trace_path`;
    asserts that both have the same rows, empty cells, phases and events."""
    header, rows = read_trace(trace_path)
    assert len(rows) == len(records), (trace_path, len(rows), len(records))
    col = {h: i for i, h in enumerate(header)}
    worst = 0.0
    for (t, q, r), row in zip(records, rows):
        def cell(c):
            text = row[col[c]]
            return float(text) if text else math.nan

        vals, matrices = _row_values(task, t, q, r)
        for c, v in vals:
            x = cell(c)
            if math.isnan(x) or math.isnan(v):
                assert math.isnan(x) and math.isnan(v), (trace_path, t, c, x, v)
            else:
                worst = max(worst, abs(x - v))
        for cols, m in matrices:
            cells = [cell(c) for c in cols]
            if any(math.isnan(x) for x in cells) or np.isnan(m).any():
                assert all(math.isnan(x) for x in cells) and np.isnan(m).all()
            else:
                worst = max(worst, float(np.abs(rotation_from_vector(cells) - m).max()))
        if "phase" in col:
            assert row[col["phase"]] == (r.phase or ""), (t, row[col["phase"]], r.phase)
        assert row[col["event"]] == ";".join(r.events), (t, row[col["event"]], r.events)
    return worst


class Replay:
    """Feeds a `tasl run --inputs` CSV to a Python loop as a driver would: each row once, when
    the loop's time reaches it, stamped with its recording time (zero-order hold)."""

    def __init__(self, path, task):
        header, rows = read_trace(path)
        assert header[0] == "time"
        self.times = [float(r[0]) for r in rows]
        self.rows = [[float(x) if x else math.nan for x in r[1:]] for r in rows]
        self.columns = header[1:]
        self.inputs = {i.name: i.type for i in task.inputs}
        self.next = 0

    def value(self, name, row):
        ty = self.inputs[name]
        get = {c: x for c, x in zip(self.columns, row)}
        if ty == "scalar":
            return get[name]
        if ty == "frame":
            p = [get[f"{name}.{s}"] for s in "xyz"]
            rv = [get[f"{name}.r{s}"] for s in "xyz"]
            if any(math.isnan(x) for x in p + rv):
                return [math.nan] * 7
            return (np.array(p), rotation_from_vector(rv))
        suffix = {"vector": "xyz", "wrench": ["fx", "fy", "fz", "tx", "ty", "tz"]}[ty]
        return [get[f"{name}.{s}"] for s in suffix]

    def __call__(self, k, t):
        slack = 1e-9 * max(abs(t), 1.0)
        last = None
        while self.next < len(self.times) and self.times[self.next] <= t + slack:
            last = self.next
            self.next += 1
        if last is None:
            return None, None
        row = self.rows[last]
        names = sorted({c.split(".")[0] for c in self.columns})
        inputs = {n: self.value(n, row) for n in names}
        return inputs, {n: self.times[last] for n in names}
