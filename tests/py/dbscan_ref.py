"""Independent reference for RBNN-2: scikit-learn's DBSCAN on the same points.

Usage: dbscan_ref.py POINTS.f32 EPS MIN_SAMPLES OUT.i32
POINTS.f32 holds little-endian float32 x, y, z per point (as lidartrack stores them); they are
widened to float64 before clustering, the distance lidartrack defines. Writes one little-endian
int32 per point: the DBSCAN label of each core point, -1 for every non-core point (border or
noise), so that only the core-point partition is compared.
"""
import sys

import numpy as np
from sklearn.cluster import DBSCAN


def main():
    path, eps, min_samples, out = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    pts = np.fromfile(path, dtype="<f4").reshape(-1, 3).astype(np.float64)
    db = DBSCAN(eps=eps, min_samples=min_samples, algorithm="kd_tree").fit(pts)
    labels = np.full(len(pts), -1, dtype="<i4")
    core = db.core_sample_indices_
    labels[core] = db.labels_[core]
    labels.tofile(out)


if __name__ == "__main__":
    main()
