"""Learn a traPPCA model from the sample demonstrations, generate from it, and hand it to a task.

    python python/examples/learn_generate.py [--demos tasks/demos] [--out model.json]

1. `tasl.learn` fits the model to tasks/demos (as `tasl learn tasks/demos --latent 4`);
2. `Model.generate` samples the mean demonstration, then one conditioned to touch a point
   1 cm beside the mean contact point (as `tasl generate --at 1 --position ...`);
3. the model, without a file, drives tasks/litmus_learned.task (`tasl.load(..., models=...)`)
   in a loop on a kinematic arm until its `finished` monitor fires.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

import tasl

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--demos", default=str(ROOT / "tasks" / "demos"))
    parser.add_argument("--out", default=None, help="also save the model here (JSON)")
    args = parser.parse_args(argv)

    model = tasl.learn(args.demos, latent=4)
    report = model.report
    print(f"learned {len(report['demonstrations'])} demonstrations: M = {model.latent_dim}, "
          f"xi in {model.xi_range}")
    rmse = report["rmse"]
    print(f"  reconstruction RMSE: position {rmse['position_m']:.2e} m, "
          f"force {rmse['force_n']:.2e} N")
    if args.out:
        model.save(args.out)
        print(f"  wrote {args.out}")

    mean = model.generate(samples=101)
    contact = int(np.argmin(np.abs(mean.xi - 1.0)))
    print(f"mean demonstration: contact point {np.round(mean.position[contact], 4)} m, "
          f"peak force {np.linalg.norm(mean.force, axis=1).max():.2f} N")
    target = mean.position[contact] + [0.01, 0.0, 0.0]
    moved = model.generate(samples=101, at=1.0, position=target)
    miss = np.linalg.norm(moved.position[contact] - target)
    print(f"conditioned on {np.round(target, 4)} at xi = 1: misses by {miss:.2e} m, "
          f"latent {np.round(moved.chi, 3)}")
    for w in moved.warnings:
        print(f"  warning: {w}")
    if miss > 1e-3:
        raise SystemExit("conditioning missed its target")

    task = tasl.load(ROOT / "tasks" / "litmus_learned.task",
                     models={"demos/model.json": model})
    ctrl = task.controller(0.001)
    q = task.initial.copy()
    for k in range(int(task.duration / 0.001) + 1):
        r = ctrl.step(k * 0.001, q)
        if r.stop:
            break
        q += 0.001 * r.command
    print(f"litmus_learned.task with the model in memory: {r.stop or 'duration'} at "
          f"t = {r.time:.3f} s, xi = {r.features['xi']:.3f}, "
          f"contact error {r.outputs['contact_error']:.2e} m")
    if r.stop != "monitor:finished" or ctrl.stats()["failures"]:
        raise SystemExit("the learned task did not finish cleanly")


if __name__ == "__main__":
    main()
