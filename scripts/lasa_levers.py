#!/usr/bin/env python3
"""Levers beyond `tasl learn`/`generate` options, on the LASA leave-one-out protocol.

A NumPy re-implementation of the motion-only pipeline (relative position, ξ = arc-length
fraction without the pose smoothing, ξ̇, not-a-knot cubic resampling at T samples, each group
scaled by its RMS deviation, ML PPCA, MAP conditioning on the held-out end point), used to try
variations the command line does not offer, and as an independent check of the learned random
walk of `tasl generate` (its figure here is within a few percent of the Rust one). Its default figure agrees with
tests/suite/lfd/lasa.rs to a few percent; that test is the reference. Prints the mean error
(mm, at equal ξ, 201 samples) over all shapes and over the even/odd halves.

    LASA_CSV=/tmp/lasa_csv python3 scripts/lasa_levers.py
"""
import glob
import os
import sys

import numpy as np
from scipy.interpolate import CubicSpline

T = 50
GRID = np.linspace(0.0, 1.0, 201)


def load(root, shape):
    out = []
    for f in sorted(glob.glob(os.path.join(root, shape, "*.csv"))):
        d = np.loadtxt(f, delimiter=",", skiprows=1)
        out.append((d[:, 0], d[:, 1:3] - d[0, 1:3]))
    return out


def process(t, p, samples=T):
    """ξ at every sample, positions and ξ̇ resampled on the ξ grid."""
    length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    xi = length / length[-1]
    xidot = np.append(np.diff(xi) / np.diff(t), 0.0)
    xidot[-1] = xidot[-2]
    keep = [0]
    for i in range(1, len(xi)):
        if xi[i] > xi[keep[-1]] + 1e-9:
            keep.append(i)
    g = np.linspace(0.0, 1.0, samples)
    return xi, CubicSpline(xi[keep], p[keep], axis=0)(g), CubicSpline(xi[keep], xidot[keep])(g)


def ppca(f, m, w=None):
    """Mean, W, σ² of (weighted) ML PPCA."""
    w = np.full(len(f), 1.0 / len(f)) if w is None else w / w.sum()
    b = (w[:, None] * f).sum(0)
    _, s, vt = np.linalg.svd((f - b) * np.sqrt(w)[:, None], full_matrices=False)
    lam = s**2
    m = min(m, len(f) - 1)
    s2 = lam[m:].sum() / (f.shape[1] - m)
    return b, vt[:m].T * np.sqrt(np.maximum(lam[:m] - s2, 0.0)), s2, lam


def model(train, m=None, w=None, samples=T):
    """Position rows of b and W (m) and the position noise, for M given or by variance 0.95."""
    pos = np.array([q[1].T.ravel() for q in train])
    xd = np.array([q[2] for q in train])
    sp = np.sqrt(((pos - pos.mean(0)) ** 2).mean())
    sx = np.sqrt(((xd - xd.mean(0)) ** 2).mean())
    f = np.hstack([pos / sp, xd / sx])
    if m is None:
        lam = ppca(f, 1)[3]
        c = np.cumsum(lam) / lam.sum()
        m = min(int(np.searchsorted(c, 0.95 - 1e-12)) + 1, len(f) - 1)
    b, wm, s2, _ = ppca(f, m, w)
    n = 2 * samples
    return b[:n] * sp, wm[:n] * sp, s2 * sp * sp


def condition(bp, wp, noise, end, samples=T):
    m = wp.shape[1]
    rows = [samples - 1, 2 * samples - 1]
    a, r = wp[rows], end - bp[rows]
    chi = np.linalg.lstsq(
        np.vstack([a, np.sqrt(noise) * np.eye(m)]), np.concatenate([r, np.zeros(m)]), rcond=1e-10
    )[0]
    return (bp + wp @ chi).reshape(2, samples).T


def error(path, xi, held):
    g = np.linspace(0.0, 1.0, len(path))
    gen = np.column_stack([CubicSpline(g, path[:, k])(GRID) for k in range(2)])
    truth = np.column_stack([np.interp(GRID, xi, held[:, k]) for k in range(2)])
    return np.linalg.norm(gen - truth, axis=1).mean() * 1e3


def similarity(z, end):
    """z (n × 2) rotated and scaled about the origin so that its last point is `end`."""
    c = (z[:, 0] + 1j * z[:, 1]) * (complex(*end) / complex(*z[-1]))
    return np.column_stack([c.real, c.imag])


def cv_latent(train):
    """M (1..4) with the smallest inner leave-one-out conditioning error."""
    best = None
    for m in range(1, 5):
        e = 0.0
        for j in range(len(train)):
            inner = [train[i] for i in range(len(train)) if i != j]
            path = condition(*model(inner, m), train[j][1][-1])
            e += np.linalg.norm(path - train[j][1], axis=1).mean()
        if best is None or e < best[0]:
            best = (e, m)
    return best[1]


def random_walk(train, end, samples=T):
    """Conditioning with the learned random walk (`tasl generate`'s default, --drift learned):
    per axis a rate β fitted by least squares to the leave-one-out residual variance, v(ξ) ≈ βξ,
    and the posterior mean under C = W Wᵀ + σ² I + β min(ξ, ξ')."""
    g = np.linspace(0.0, 1.0, samples)
    res = []
    for j in range(len(train)):
        inner = [train[i] for i in range(len(train)) if i != j]
        bp, wp, _ = model(inner, samples=samples)
        d = train[j][1].T.ravel() - bp
        res.append(d - wp @ np.linalg.lstsq(wp, d, rcond=None)[0])
    v = (np.array(res) ** 2).mean(0).reshape(2, samples)
    beta = v @ g / (g @ g)
    k = np.minimum.outer(g, g)
    walk = np.block([[beta[0] * k, 0 * k], [0 * k, beta[1] * k]])
    bp, wp, noise = model(train, samples=samples)
    c = wp @ wp.T + noise * np.eye(2 * samples) + walk
    e = [samples - 1, 2 * samples - 1]
    y = bp + c[:, e] @ np.linalg.solve(c[np.ix_(e, e)], end - bp[e])
    return y.reshape(2, samples).T


def two_frames(train, end, samples=T):
    """Start and end frame fused per ξ by their spread (as task-parameterized models do)."""
    a = np.array([q[1] for q in train])
    b = a - a[:, -1:, :]

    def marginal(x):
        m = x.mean(0)
        c = np.einsum("nti,ntj->tij", x - m, x - m) / (len(x) - 1) + 1e-8 * np.eye(2)
        return m, np.linalg.inv(c)

    (ma, ia), (mb, ib) = marginal(a), marginal(b)
    rhs = np.einsum("tij,tj->ti", ia, ma) + np.einsum("tij,tj->ti", ib, mb + end)
    return np.einsum("tij,tj->ti", np.linalg.inv(ia + ib), rhs)


def registered(train, end, samples=T, fine=200, iters=2, smooth=51):
    """The demonstrations registered in ξ before PCA: each warped onto the mean by dynamic time
    warping (band 25 %), warps smoothed and centred so that their mean is the identity."""
    g = np.linspace(0.0, 1.0, fine)

    def arc(p, n):
        length = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
        x = length / length[-1]
        keep = np.concatenate([[True], np.diff(x) > 1e-12])
        return np.column_stack([np.interp(np.linspace(0, 1, n), x[keep], p[keep, k]) for k in range(2)])

    def warp(p, ref):
        n, w = len(ref), int(0.25 * len(ref))
        cost = ((p[:, None, :] - ref[None, :, :]) ** 2).sum(2)
        acc = np.full((n + 1, n + 1), np.inf)
        acc[0, 0] = 0.0
        for i in range(1, n + 1):
            for j in range(max(1, i - w), min(n, i + w) + 1):
                acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])
        i, j, path = n, n, [(n - 1, n - 1)]
        while i > 1 or j > 1:
            _, i, j = min((acc[i - 1, j - 1], i - 1, j - 1), (acc[i - 1, j], i - 1, j), (acc[i, j - 1], i, j - 1))
            path.append((i - 1, j - 1))
        s, c = np.zeros(n), np.zeros(n)
        for a, b in path:
            s[b] += a
            c[b] += 1
        phi = np.convolve(np.pad(s / c / (n - 1), smooth // 2, mode="edge"), np.ones(smooth) / smooth, "valid")
        phi = np.maximum.accumulate(phi)
        phi[0], phi[-1] = 0.0, 1.0
        return phi

    shapes = [arc(q[1], fine) for q in train]
    cur = shapes
    for _ in range(iters):
        phis = [warp(f, np.mean(cur, axis=0)) for f in shapes]
        mean_phi = np.mean(phis, axis=0)
        phis = [np.interp(np.interp(g, mean_phi, g), g, ph) for ph in phis]
        cur = [np.column_stack([np.interp(ph, g, f[:, k]) for k in range(2)]) for ph, f in zip(phis, shapes)]
    gt = np.linspace(0.0, 1.0, samples)
    tr = [(q[0], np.column_stack([np.interp(gt, g, r[:, k]) for k in range(2)]), q[2]) for q, r in zip(train, cur)]
    return arc(condition(*model(tr, samples=samples), end, samples), samples)


def levers():
    def ridge(alpha, m):
        def f(train, end, samples):
            bp, wp, noise = model(train, m)
            a = wp[[T - 1, 2 * T - 1]]
            return condition(bp, wp, noise + alpha * np.trace(a @ a.T) / 2, end)
        return f

    def local(c):
        def f(train, end, samples):
            ends = np.array([q[1][-1] for q in train])
            spread = np.sqrt(((ends - ends.mean(0)) ** 2).sum(1).mean())
            w = np.maximum(np.exp(-((ends - end) ** 2).sum(1) / (c * spread) ** 2), 1e-6)
            return condition(*model(train, 2, w), end)
        return f

    def samples_lever(n):
        return lambda train, end, samples: condition(*model(train, samples=n), end, n)

    yield "defaults (the paper's conditioning, --drift none)", lambda train, end, s: condition(
        *model(train), end
    )
    yield "learned random walk (tasl generate's default)", random_walk
    yield "two frames (start, end) fused per xi", two_frames
    yield "registered in xi by dynamic time warping (slow)", registered
    for alpha in [0.03, 0.1, 0.3]:
        yield f"ridge alpha {alpha}, M = 5", ridge(alpha, 5)
    yield "M by inner conditioning error", lambda train, end, s: condition(
        *model(train, cv_latent(train)), end
    )
    for c in [2.0, 1.0, 0.5]:
        yield f"local weights, bandwidth {c} x spread, M = 2", local(c)
    for n in [25, 100, 200]:
        yield f"T = {n}", (n, samples_lever(n))
    yield "mean path rotated and scaled onto the end", lambda train, end, s: similarity(
        np.mean([q[1] for q in train], axis=0), end
    )
    yield "each demonstration rotated and scaled, averaged", lambda train, end, s: np.mean(
        [similarity(q[1], end) for q in train], axis=0
    )


def main() -> int:
    root = os.environ.get("LASA_CSV")
    if not root:
        print("set LASA_CSV (the output of scripts/lasa_to_csv.py)", file=sys.stderr)
        return 1
    shapes = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    data = [load(root, s) for s in shapes]
    for name, lever in list(levers()) + [("oracle: best fit in the span of the six", None)]:
        samples, fn = lever if isinstance(lever, tuple) else (T, lever)
        per_shape = []
        for demos in data:
            pr = [process(t, p, samples) for t, p in demos]
            e = 0.0
            for h in range(len(demos)):
                train = [pr[i] for i in range(len(demos)) if i != h]
                xi = process(*demos[h], samples)[0]
                if fn is None:
                    tr = np.array([q[1].ravel() for q in train])
                    b = tr.mean(0)
                    y = pr[h][1].ravel() - b
                    c = np.linalg.lstsq((tr - b).T, y, rcond=None)[0]
                    path = (b + (tr - b).T @ c).reshape(samples, 2)
                else:
                    path = fn(train, demos[h][1][-1], samples)
                e += error(path, xi, demos[h][1]) / len(demos)
            per_shape.append(e)
        v = np.array(per_shape)
        print(f"{name:<50} {v.mean():6.3f}  even {v[::2].mean():6.3f}  odd {v[1::2].mean():6.3f} mm",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
