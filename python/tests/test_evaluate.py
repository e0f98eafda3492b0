"""`lidartrack.evaluate` against `lidartrack eval --json`."""

import json

import numpy as np

import lidartrack


def test_evaluate_equals_eval_json(sim, cli, tmp_path):
    cli("run", "--input", sim, "--out", tmp_path)
    gt, tracks = sim / "ground_truth.csv", tmp_path / "tracks.csv"
    for max_dist, sim_kind in [(1.0, "half"), (0.5, "full")]:
        out = cli(
            "eval", "--gt", gt, "--tracks", tracks, "--max-dist", max_dist,
            "--hota-sim", sim_kind, "--json",
        ).stdout
        assert lidartrack.evaluate_json(gt, tracks, max_dist, sim_kind) == out.strip()
        assert lidartrack.evaluate(gt, tracks, max_dist, sim_kind) == json.loads(out)
    # Arrays in: the same rows as numbers give the same metrics.
    want = lidartrack.evaluate(gt, tracks)
    g = np.genfromtxt(gt, delimiter=",", names=True, dtype=None, encoding="utf-8")
    t = np.genfromtxt(tracks, delimiter=",", names=True)
    g_rows = np.column_stack([g["frame"], g["id"], g["x_m"], g["y_m"]])
    t_rows = np.column_stack([t["frame"], t["id"], t["x"], t["y"]])
    assert lidartrack.evaluate(g_rows, t_rows) == want
    assert want["mota"] > 0.0 and want["num_frames"] == 60
