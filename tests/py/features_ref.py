"""Independent reference for the eight features of docs/method.md section 5.2, with numpy.

Usage: features_ref.py ROOT UNIT_M OUT.csv
Reads every ROOT/<Class>/*.csv (LiDARNet layout, columns origin_x, origin_y, origin_z), scales
the coordinates by UNIT_M and writes `path,f1,...,f8` per file, sorted like lidartrack sorts.
Definitions as in lidartrack's docs (crates/lidartrack-core/src/detect/features.rs), computed the textbook way: scatter
of centred points, numpy.linalg.eigh, per-axis numpy.median, plane through the centroid with the
smallest eigenvector as normal, evaluated as a*x + b*y + c*z + d.
"""
import glob
import os
import sys

import numpy as np


def features(p):
    n = len(p)
    c = p.mean(axis=0)
    d = p - c
    s = d.T @ d
    lam, vec = np.linalg.eigh(s)  # ascending
    lam = np.clip(lam, 0.0, None)
    l3, l2, l1 = lam
    tot = lam.sum()
    sph, flat, lin = 3 * l3 / tot, 2 * (l2 - l3) / tot, (l1 - l2) / tot
    r2 = (d * d).sum(axis=1)
    std = np.sqrt(r2.sum() / (n - 1))
    kurt = (r2 * r2).mean() / std**4
    med = np.median(p, axis=0)
    avg_med = np.sqrt(((p - med) ** 2).sum(axis=1)).mean()
    normal = vec[:, 0] / np.linalg.norm(vec[:, 0])
    dd = -normal @ c
    resid = ((p @ normal + dd) ** 2).sum() / n
    return [n, sph, flat, lin, std, kurt, avg_med, resid]


def main():
    root, unit, out = sys.argv[1], float(sys.argv[2]), sys.argv[3]
    rows = []
    for cls in sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d))):
        for f in sorted(glob.glob(os.path.join(root, cls, "*.csv"))):
            a = np.genfromtxt(f, delimiter=",", names=True, dtype=None, encoding="utf-8")
            p = np.stack([a["origin_x"], a["origin_y"], a["origin_z"]], axis=1).astype(float)
            rows.append((f, features(p * unit)))
    with open(out, "w") as fh:
        for f, v in rows:
            fh.write(f + "," + ",".join(repr(float(x)) for x in v) + "\n")


if __name__ == "__main__":
    main()
