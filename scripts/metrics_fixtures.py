#!/usr/bin/env python3
"""Regenerates tests/data/metrics/scipy_fixtures.json: equal-mass weighted statistics and
Wasserstein-1 distances computed with numpy and scipy, independently of tasl.

    pip install numpy scipy && python3 scripts/metrics_fixtures.py

Each case has two sets of episodes, u (demonstrations) and v (executions), of different
lengths. Every sample of episode m of a set of M gets the weight 1 / (M n_m) (seed 001,
eq. 5.1). Values are rounded to 6 decimals before anything is computed, so that the JSON
holds exactly the numbers the statistics were computed from.
"""
import json
import pathlib

import numpy as np
import scipy
from scipy.stats import wasserstein_distance

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests/data/metrics/scipy_fixtures.json"


def weights(episodes):
    m = len(episodes)
    return np.concatenate([np.full(len(e), 1.0 / (m * len(e))) for e in episodes])


def stats(episodes):
    x = np.concatenate(episodes)
    w = weights(episodes)
    mean = np.average(x, weights=w)
    std = np.sqrt(np.average((x - mean) ** 2, weights=w))
    median = np.quantile(x, 0.5, weights=w, method="inverted_cdf")
    # The weighted median must not sit on a cumulative weight of exactly 1/2 up to rounding,
    # where implementations may legitimately differ.
    order = np.argsort(x, kind="stable")
    xs, cdf = x[order], np.cumsum(w[order])
    for k in range(len(xs) - 1):
        if xs[k] != xs[k + 1]:
            assert abs(cdf[k] - 0.5) > 1e-9, "median on a tie of the CDF: change the seed"
    return {"mean": mean, "std": std, "median": float(median), "min": float(x.min())}


def case(name, u, v):
    u = [np.round(np.asarray(e, dtype=float), 6) for e in u]
    v = [np.round(np.asarray(e, dtype=float), 6) for e in v]
    xu, xv = np.concatenate(u), np.concatenate(v)
    return {
        "name": name,
        "u": [e.tolist() for e in u],
        "v": [e.tolist() for e in v],
        "u_stats": stats(u),
        "v_stats": stats(v),
        "w1": wasserstein_distance(xu, xv, weights(u), weights(v)),
        # The same data pooled (every sample weighing the same), to show the weighting matters.
        "w1_pooled": wasserstein_distance(xu, xv),
    }


def main():
    rng = np.random.default_rng(20261215)
    cases = []
    # Demonstrations and executions of different lengths: normal forces around 8 N and 6.5 N.
    u = [rng.normal(8.0, 2.0, rng.integers(40, 300)) for _ in range(5)]
    v = [rng.normal(6.5, 2.5, rng.integers(30, 400)) for _ in range(10)]
    cases.append(case("normal_5_vs_10", u, v))
    # Episodes whose level depends on their length: pooling and equal mass disagree.
    u = [rng.normal(2.0 + 0.01 * n, 0.5, n) for n in (20, 60, 500)]
    v = [rng.normal(3.0, 1.0, n) for n in (400, 25)]
    cases.append(case("length_dependent", u, v))
    # Many ties: small integers.
    u = [rng.integers(0, 4, rng.integers(5, 12)).astype(float) for _ in range(4)]
    v = [rng.integers(1, 6, rng.integers(5, 12)).astype(float) for _ in range(3)]
    cases.append(case("integer_ties", u, v))
    # One episode each, heavy-tailed and signed.
    u = [rng.exponential(3.0, 201) - 1.0]
    v = [-rng.exponential(1.0, 151)]
    cases.append(case("single_episodes", u, v))
    # Overlapping supports of very different spread.
    u = [rng.uniform(-1.0, 1.0, rng.integers(10, 60)) for _ in range(6)]
    v = [rng.normal(0.0, 0.05, rng.integers(10, 60)) for _ in range(2)]
    cases.append(case("spread", u, v))
    doc = {
        "generator": "scripts/metrics_fixtures.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "cases": cases,
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {OUT} ({len(cases)} cases)")


if __name__ == "__main__":
    main()
