#!/usr/bin/env python3
"""Alternating A/B runs of `convert` (decode + write) and `run` (decode, detect, track) on one
capture for two builds: the CPU time of each call, the per-round ratio new/old, and its median.

    lidartrack simulate --frames 100 --out /dev/shm/ab/sim --pcap /dev/shm/ab/sim.pcap
    scripts/ab_pipeline.py OLD_BINARY NEW_BINARY /dev/shm/ab/sim.pcap [--rounds 6]

Like scripts/ab_bench.py (detection stages), runs alternate (A B, then B A) so each ratio comes
from runs seconds apart on this shared, noisy machine. Only the standard library is used.
"""

import argparse
import os
import resource
import shutil
import statistics as st
import subprocess
import tempfile


def cpu_s(binary, args):
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run([binary] + args, check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("capture")
    ap.add_argument("--rounds", type=int, default=6)
    a = ap.parse_args()
    jobs = {
        "convert --format kitti (decode + write)":
            lambda o: ["convert", a.capture, "--format", "kitti", "--out", o],
        "run (decode, detect, track)": lambda o: ["run", "--input", a.capture, "--out", o],
    }
    tmp = tempfile.mkdtemp(prefix="ab_pipeline")
    for name, args in jobs.items():
        old, new, ratios = [], [], []
        for r in range(a.rounds):
            t = {}
            for which in (("old", "new"), ("new", "old"))[r % 2]:
                out = os.path.join(tmp, which)
                shutil.rmtree(out, ignore_errors=True)
                t[which] = cpu_s(getattr(a, which), args(out))
            old.append(t["old"])
            new.append(t["new"])
            ratios.append(t["new"] / t["old"])
        print(f"{name}: CPU s median old {st.median(old):.3f}, new {st.median(new):.3f}; "
              f"new/old median {st.median(ratios):.3f} "
              f"(rounds: {' '.join(f'{x:.3f}' for x in ratios)})")
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
