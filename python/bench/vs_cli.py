"""What the Python package costs against the Rust CLI on the same input (issue 20).

    LIDARTRACK_TEST_DATA=../shared/data .venv/bin/python python/bench/vs_cli.py [--rounds 5]

Rounds alternate the CLI and Python measurements so that both see the same load (the machine
is shared); each figure is a median over rounds, and each ratio is the median of the per-round
ratios (Python / CLI). Needs target/release/lidartrack and, for the Ray row, Ray.
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import lidartrack
from lidartrack import batch

REPO = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("LIDARTRACK_BIN", REPO / "target" / "release" / "lidartrack"))
DATA = Path(os.environ.get("LIDARTRACK_TEST_DATA", REPO.parent / "shared" / "data"))


def cli(*args):
    return subprocess.run([str(CLI), *map(str, args)], capture_output=True, text=True, check=True)


def wall(f):
    t = time.perf_counter()
    f()
    return time.perf_counter() - t


def report(name, py, rs, unit="ms", scale=1e3):
    ratios = [p / r for p, r in zip(py, rs)]
    print(
        f"| {name} | {statistics.median(py) * scale:.2f} {unit} | {statistics.median(rs) * scale:.2f} {unit} "
        f"| {statistics.median(ratios):.2f}× (rounds {min(ratios):.2f}–{max(ratios):.2f}) |"
    )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="lidartrack-bench-"))
    pcd = DATA / "pcd" / "hdl32e" / "251370668.pcd"
    pcap = DATA / "velodyne" / "hdl32e_drive.pcap"
    sim_cap = tmp / "crossing.pcap"
    cli("simulate", "--scenario", "paper-crossing", "--seed", "1", "--frames", "200",
        "--out", tmp / "crossing", "--pcap", sim_cap)
    print(f"lidartrack {lidartrack.__version__}, {args_note(a)}")
    print("| what | Python | CLI | Python / CLI |")
    print("|---|---|---|---|")

    # detect: Python call (array in, labels out) vs `bench detect` (total wall, same stages).
    points = lidartrack.read_scan(pcd).points
    scan = lidartrack.read_scan(pcd)
    reused = lidartrack.Detector()
    py_arr, py_scan, py_reused, rs = [], [], [], []
    for _ in range(a.rounds):
        out = cli("bench", "detect", "--input", pcd, "--repeat", "20").stdout
        row = [l for l in out.splitlines() if l.startswith("| 1 |")][0].split("|")
        rs.append(float(row[7]) / 1e3)  # total wall, ms
        for _ in range(3):
            lidartrack.detect(points)
        py_arr.append(statistics.median(wall(lambda: lidartrack.detect(points)) for _ in range(20)))
        py_scan.append(statistics.median(wall(lambda: lidartrack.detect(scan)) for _ in range(20)))
        py_reused.append(statistics.median(wall(lambda: reused.detect(points)) for _ in range(20)))
    report("detect, HDL-32E scan (69k points): `detect(array)` vs `bench detect` total wall", py_arr, rs)
    report("the same, `detect(Scan)`", py_scan, rs)
    report("the same, one `Detector` reused (as `bench detect` reuses its detector)", py_reused, rs)

    # Whole process: `lidartrack detect --labels` vs a Python process doing the same.
    py, rs = [], []
    code = (f"import numpy as np, lidartrack; s = lidartrack.read_scan({str(pcd)!r}); "
            f"lidartrack.detect(s.points).labels.tofile({str(tmp / 'py.i32')!r})")
    for _ in range(a.rounds):
        rs.append(wall(lambda: cli("detect", "--input", pcd, "--labels", tmp / "cli.i32")))
        py.append(wall(lambda: subprocess.run([sys.executable, "-c", code], check=True)))
    report("one scan, whole process (start, read, detect, write labels)", py, rs)

    # Pipeline over a capture vs `lidartrack run` (process wall: open, GPS pass, frame loop, files).
    for name, cap in [("real HDL-32E capture (7 scans)", pcap), ("simulated capture (200 scans)", sim_cap)]:
        py, py_run, rs = [], [], []
        for k in range(a.rounds):
            rs.append(wall(lambda: cli("run", "--input", cap, "--out", tmp / f"cli{k}")))
            py.append(wall(lambda: lidartrack.Pipeline().run(cap)))
            py_run.append(wall(lambda: lidartrack.run(cap, tmp / f"py{k}")))
        report(f"{name}: `Pipeline().run` vs `lidartrack run`", py, rs)
        report(f"{name}: `lidartrack.run` (writes the files) vs `lidartrack run`", py_run, rs)

    # Batch of three inputs: local engine, Ray (started here, excluded), three CLI runs.
    inputs = [sim_cap, tmp / "crossing", pcap]
    py, rs = [], []
    for k in range(a.rounds):
        rs.append(wall(lambda: [cli("run", "--input", p, "--out", tmp / f"b{k}{i}") for i, p in enumerate(inputs)]))
        py.append(wall(lambda: batch.run_batch(inputs, tmp / f"local{k}", quiet=True)))
    report("batch of 3 inputs, local engine vs 3 `lidartrack run`s in a row", py, rs, "s", 1)
    try:
        import ray
    except ImportError:
        print("| batch on Ray | Ray not installed | | |")
        return
    started = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    init_s = time.perf_counter() - started
    py, rs = [], []
    for k in range(a.rounds):
        rs.append(wall(lambda: [cli("run", "--input", p, "--out", tmp / f"r{k}{i}") for i, p in enumerate(inputs)]))
        py.append(wall(lambda: batch.run_batch(inputs, tmp / f"ray{k}", engine="ray", quiet=True)))
    ray.shutdown()
    report(f"batch of 3 inputs on a local Ray (2 CPUs; `ray.init` {init_s:.1f} s not counted) vs 3 `lidartrack run`s", py, rs, "s", 1)


def args_note(a):
    return f"{a.rounds} rounds, {os.cpu_count()} cores"


if __name__ == "__main__":
    main()
