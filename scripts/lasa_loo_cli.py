#!/usr/bin/env python3
"""Leave-one-out on the LASA handwriting dataset through the `tasl` command line only.

An outside check of tests/suite/lfd/lasa.rs: for each shape folder under LASA_CSV (written by
scripts/lasa_to_csv.py) and each demonstration, `tasl learn --segments 1` on the other six,
`tasl generate` conditioned on the held-out start (`--at 0 --position 0,0,0`) and on its end
(`--at 1 --position <end - start>`), then the mean distance (mm) from each held-out sample
(relative to its start) to the generated path. Extra `tasl learn` / `tasl generate` options
can be given in TASL_LEARN_ARGS / TASL_GENERATE_ARGS; TASL_BIN names the binary (default
target/debug/tasl); LASA_SHAPES limits the shapes (comma-separated).

    LASA_CSV=/tmp/lasa_csv python3 scripts/lasa_loo_cli.py
"""
import glob
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np


def to_polyline(path, q):
    a = path[:-1]
    d = path[1:] - a
    l2 = np.maximum((d * d).sum(1), 1e-300)
    s = np.clip(((q[:, None, :] - a[None]) * d[None]).sum(2) / l2, 0.0, 1.0)
    foot = a[None] + s[..., None] * d[None]
    return np.linalg.norm(foot - q[:, None, :], axis=2).min(1)


def main() -> int:
    root = os.environ.get("LASA_CSV")
    if not root:
        print("set LASA_CSV (the output of scripts/lasa_to_csv.py)", file=sys.stderr)
        return 1
    tasl = os.environ.get("TASL_BIN", "target/debug/tasl")
    learn_args = shlex.split(os.environ.get("TASL_LEARN_ARGS", ""))
    gen_args = shlex.split(os.environ.get("TASL_GENERATE_ARGS", ""))
    shapes = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    if os.environ.get("LASA_SHAPES"):
        shapes = [s for s in shapes if s in os.environ["LASA_SHAPES"].split(",")]
    totals = {"start": [], "end": []}
    with tempfile.TemporaryDirectory() as tmp:
        model = os.path.join(tmp, "model.json")
        out = os.path.join(tmp, "gen.csv")
        for shape in shapes:
            files = sorted(glob.glob(os.path.join(root, shape, "*.csv")))
            errors = {"start": 0.0, "end": 0.0}
            for held in files:
                train = [f for f in files if f != held]
                subprocess.run(
                    [tasl, "learn", "--segments", "1", *learn_args, *train, "-o", model],
                    check=True,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
                demo = np.loadtxt(held, delimiter=",", skiprows=1)
                rel = demo[:, 1:4] - demo[0, 1:4]
                end = rel[-1]
                for cond, (xi, p) in {"start": (0.0, np.zeros(3)), "end": (1.0, end)}.items():
                    subprocess.run(
                        [tasl, "generate", model, "--at", str(xi), "--position",
                         ",".join(f"{v:.12g}" for v in p), *gen_args, "-o", out],
                        check=True,
                        stdout=subprocess.DEVNULL,
                        stderr=subprocess.DEVNULL,
                    )
                    path = np.loadtxt(out, delimiter=",", skiprows=1)[:, 1:4]
                    errors[cond] += to_polyline(path, rel).mean() * 1e3 / len(files)
            for c in totals:
                totals[c].append(errors[c])
            print(f"{shape:<20} start {errors['start']:7.3f}  end {errors['end']:7.3f} mm", flush=True)
    print(
        f"mean over {len(shapes)} shapes (polyline, mm): start {np.mean(totals['start']):.3f}"
        f"  end {np.mean(totals['end']):.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
