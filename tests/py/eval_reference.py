#!/usr/bin/env python3
"""Reference metrics for lidartrack's eval cross-check (tests/eval_crosscheck.rs).

  eval_reference.py CASES.json [ORACLE_DIR]

CASES.json is a list of {"gt": GT.csv, "hyp": HYP.csv, "max_dist": m, "zero_dist": Z}. For each
case (one process for all: importing pandas is slow) it reads the two frame,id,x,y CSV files and
prints, as one JSON list, one object per case:
  "motmetrics": CLEAR-MOT and identity metrics from py-motmetrics' MOTAccumulator, fed per frame
                with sqrt(norm2squared_matrix(gt, hyp, max_d2=MAX_DIST**2)) (NaN beyond the gate);
  "hota":       TrackEval's HOTA.eval_sequence with sim = max(0, 1 - d/ZERO_DIST), means over alpha;
  "trackeval_clear": TrackEval's CLEAR and Identity with sim2 = max(0, 1 - d/(2*MAX_DIST)) and
                THRESHOLD 0.5 (same gate), for documenting where the two references differ.
  "oracle":     when ORACLE_DIR (kitti-score's folder) is given, mot_oracle.evaluate(gt, hyp,
                max_dist, zero_dist=Z): the shared scoring rule, called in-process.
Frames are the union of the frames in both files; rows keep file order within a frame.
"""
import contextlib
import io
import json
import math
import sys

import numpy as np
import pandas as pd


def per_frame(df):
    return {int(f): (g["id"].to_numpy(np.int64), g[["x", "y"]].to_numpy(np.float64))
            for f, g in df.groupby("frame", sort=True)}


def dist(a, b):
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    return np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))


def num(v):
    v = float(v)
    return None if math.isnan(v) or math.isinf(v) else v


def one(gt_path, hyp_path, max_dist, zero_dist):
    gt = pd.read_csv(gt_path, skipinitialspace=True)[["frame", "id", "x", "y"]]
    hyp = pd.read_csv(hyp_path, skipinitialspace=True)[["frame", "id", "x", "y"]]
    G, H = per_frame(gt), per_frame(hyp)
    frames = sorted(set(G) | set(H))
    empty = (np.zeros(0, np.int64), np.zeros((0, 2)))

    import motmetrics as mm
    acc = mm.MOTAccumulator(auto_id=False)
    for f in frames:
        gid, gxy = G.get(f, empty)
        hid, hxy = H.get(f, empty)
        d2 = mm.distances.norm2squared_matrix(gxy, hxy, max_d2=max_dist ** 2)
        acc.update(gid.tolist(), hid.tolist(), np.sqrt(d2), frameid=f)
    names = ["mota", "motp", "idf1", "idp", "idr", "num_switches", "num_fragmentations", "mostly_tracked",
             "partially_tracked", "mostly_lost", "num_false_positives", "num_misses", "num_frames",
             "num_objects", "num_unique_objects", "num_predictions", "num_matches", "idtp"]
    s = mm.metrics.create().compute(acc, metrics=names, name="x").iloc[0].to_dict()
    mot = {
        "mota": num(s["mota"]), "motp": num(s["motp"]), "idf1": num(s["idf1"]), "idp": num(s["idp"]),
        "idr": num(s["idr"]), "idsw": int(s["num_switches"]), "frag": int(s["num_fragmentations"]),
        "mt": int(s["mostly_tracked"]), "pt": int(s["partially_tracked"]), "ml": int(s["mostly_lost"]),
        "fp": int(s["num_false_positives"]), "fn": int(s["num_misses"]), "num_frames": int(s["num_frames"]),
        "gt": int(s["num_objects"]), "gt_ids": int(s["num_unique_objects"]), "hyp": int(s["num_predictions"]),
        "tp": int(s["num_matches"]) + int(s["num_switches"]), "idtp": int(round(float(s["idtp"]))),
    }

    import trackeval
    gmap = {v: k for k, v in enumerate(sorted(gt["id"].unique().tolist()))}
    hmap = {v: k for k, v in enumerate(sorted(hyp["id"].unique().tolist()))}

    def data(sim_fn):
        d = {"gt_ids": [], "tracker_ids": [], "similarity_scores": [], "num_timesteps": len(frames),
             "num_gt_ids": len(gmap), "num_tracker_ids": len(hmap), "num_gt_dets": int(len(gt)),
             "num_tracker_dets": int(len(hyp)), "seq": "x"}
        for f in frames:
            gid, gxy = G.get(f, empty)
            hid, hxy = H.get(f, empty)
            d["gt_ids"].append(np.array([gmap[int(x)] for x in gid], dtype=int))
            d["tracker_ids"].append(np.array([hmap[int(x)] for x in hid], dtype=int))
            d["similarity_scores"].append(sim_fn(dist(gxy, hxy)))
        return d

    with contextlib.redirect_stdout(io.StringIO()):
        h = trackeval.metrics.HOTA().eval_sequence(data(lambda d: np.maximum(0.0, 1.0 - d / zero_dist)))
        d2 = data(lambda d: np.maximum(0.0, 1.0 - d / (2.0 * max_dist)))
        cfg = {"THRESHOLD": 0.5, "PRINT_CONFIG": False}
        c = trackeval.metrics.CLEAR(cfg).eval_sequence(d2)
        i = trackeval.metrics.Identity(cfg).eval_sequence(d2)
    hota = {k.lower(): float(np.mean(h[k])) for k in ["HOTA", "DetA", "AssA", "LocA"]}
    te = {"mota": num(c["MOTA"]), "idsw": int(c["IDSW"]), "frag": int(c["Frag"]), "mt": int(c["MT"]),
          "pt": int(c["PT"]), "ml": int(c["ML"]), "tp": int(c["CLR_TP"]), "fp": int(c["CLR_FP"]),
          "fn": int(c["CLR_FN"]), "idf1": num(i["IDF1"]), "idtp": int(i["IDTP"]),
          "motp_m": float(2 * max_dist * (1 - c["MOTP"])) if c["CLR_TP"] else None}
    return {"motmetrics": mot, "hota": hota, "trackeval_clear": te}


def main():
    cases = json.load(open(sys.argv[1]))
    oracle = None
    if len(sys.argv) > 2:
        sys.path.insert(0, sys.argv[2])
        import mot_oracle as oracle
    out = []
    for c in cases:
        r = one(c["gt"], c["hyp"], float(c["max_dist"]), float(c["zero_dist"]))
        if oracle is not None:
            with contextlib.redirect_stdout(io.StringIO()):
                r["oracle"] = oracle.evaluate(c["gt"], c["hyp"], float(c["max_dist"]), True,
                                              float(c["zero_dist"]))
        out.append(r)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
