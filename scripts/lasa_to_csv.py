#!/usr/bin/env python3
"""Convert the LASA handwriting dataset (.mat, MATLAB v5) to tasl demonstration CSV files.

The dataset is not part of this repository. Point LASA_DIR at its `DataSet` folder (the one
holding Angle.mat, CShape.mat, ...) and LASA_CSV at an output folder:

    LASA_DIR=.../LASAHandwritingDataset/DataSet LASA_CSV=/tmp/lasa_csv \
        python3 scripts/lasa_to_csv.py

Each shape becomes LASA_CSV/<shape>/demo<k>.csv (k = 0..6): the 2-D position in mm is written
as metres in px, py with pz = 0, a constant identity orientation and zero wrench, which is what
`tasl learn --segments 1` expects for motion-only data. Needs numpy and scipy.
"""
import os
import sys

import numpy as np
from scipy.io import loadmat

HEADER = "t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz"


def main() -> int:
    src = os.environ.get("LASA_DIR")
    dst = os.environ.get("LASA_CSV")
    if not src or not dst:
        print("set LASA_DIR (the dataset's DataSet folder) and LASA_CSV (output)", file=sys.stderr)
        return 1
    shapes = sorted(f[:-4] for f in os.listdir(src) if f.endswith(".mat"))
    if not shapes:
        print(f"no .mat files in {src}", file=sys.stderr)
        return 1
    for shape in shapes:
        demos = loadmat(os.path.join(src, shape + ".mat"))["demos"][0]
        out = os.path.join(dst, shape)
        os.makedirs(out, exist_ok=True)
        for k, demo in enumerate(demos):
            pos = np.asarray(demo["pos"][0, 0], dtype=float) * 1e-3  # mm -> m
            t = np.asarray(demo["t"][0, 0], dtype=float).ravel()
            zeros = np.zeros_like(t)
            ones = np.ones_like(t)
            table = np.column_stack(
                [t, pos[0], pos[1], zeros, zeros, zeros, zeros, ones]
                + [zeros] * 6
            )
            np.savetxt(
                os.path.join(out, f"demo{k}.csv"),
                table,
                delimiter=",",
                header=HEADER,
                comments="",
                fmt="%.10g",
            )
    print(f"wrote {len(shapes)} shapes to {dst}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
