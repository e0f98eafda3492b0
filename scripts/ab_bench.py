#!/usr/bin/env python3
"""Alternating A/B runs of `lidartrack bench detect` for two builds, on the two real scans.

This machine is shared and noisy: the same binary can vary by 1.5x between runs, so figures
from separate batches cannot be compared. Two builds run here in alternation (A B, then B A,
...) and each round gives one ratio B/A, taken from runs seconds apart. The ratios' median is
the figure to quote. The script prints per-build medians (and minima) of each stage and the
per-round ratios of the whole call's CPU time. The figures in docs/detection.md come from it.

    scripts/ab_bench.py OLD_BINARY NEW_BINARY [--rounds 6] [--scans kitti,hdl] [--data DIR]

To get an older build: `git worktree add --detach ../old COMMIT && cargo build --release
--manifest-path ../old/Cargo.toml`, then pass ../old/target/release/lidartrack. Only the
Python standard library is used.
"""

import argparse
import os
import statistics as st
import subprocess
import sys

STAGES = ["ground", "cluster", "segment", "features", "wall", "cpu", "cluster_only_cpu"]


def scan_args(data):
    return {
        "hdl": ["--input", os.path.join(data, "pcd/hdl32e/251370668.pcd"), "--repeat", "60"],
        "kitti": [
            "--input",
            os.path.join(data, "pcd/kitti-drive/0000000000.pcd"),
            "--sensor",
            "hdl64e",
            "--repeat",
            "40",
        ],
    }


def run(binary, args):
    """One `bench detect` run: the stage medians of its table row, in milliseconds."""
    out = subprocess.run(
        [binary, "bench", "detect"] + args, capture_output=True, text=True, check=True
    ).stdout
    row = [c.strip() for c in out.strip().splitlines()[-1].split("|")]
    # | scale | points | ground | cluster | segment | features | wall | CPU | Mpts/s | segments | cluster only wall / CPU |
    vals = [float(row[i]) for i in (3, 4, 5, 6, 7, 8)]
    vals.append(float(row[11].split("/")[1]))
    return vals


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--scans", default="hdl,kitti")
    default_data = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../shared/data")
    ap.add_argument("--data", default=os.environ.get("LIDARTRACK_TEST_DATA", default_data))
    a = ap.parse_args()
    scans = scan_args(a.data)
    which = a.scans.split(",")
    for s in which:
        if s not in scans:
            sys.exit(f"unknown scan {s!r}: choose from {', '.join(scans)}")
        if not os.path.exists(scans[s][1]):
            sys.exit(f"{scans[s][1]}: no such file (set --data or LIDARTRACK_TEST_DATA)")
    res = {(b, s): [] for b in ("old", "new") for s in which}
    for r in range(a.rounds):
        for s in which:
            order = ("old", "new") if r % 2 == 0 else ("new", "old")
            for b in order:
                res[(b, s)].append(run(getattr(a, b), scans[s]))
    for s in which:
        print(f"{s}: {a.rounds} alternating rounds, medians over rounds of each run's medians (ms)")
        for b in ("old", "new"):
            rows = res[(b, s)]
            med = [st.median(v[i] for v in rows) for i in range(len(STAGES))]
            mn = [min(v[i] for v in rows) for i in range(len(STAGES))]
            print(f"  {b}: " + " ".join(f"{n}={m:.3f}" for n, m in zip(STAGES, med)))
            print(f"  {b} minima: " + " ".join(f"{n}={m:.3f}" for n, m in zip(STAGES, mn)))
        ratios = [y[5] / x[5] for x, y in zip(res[("old", s)], res[("new", s)])]
        print(
            f"  per-round CPU ratio new/old: {' '.join(f'{q:.3f}' for q in ratios)}"
            f"  median {st.median(ratios):.3f}"
        )


if __name__ == "__main__":
    main()
