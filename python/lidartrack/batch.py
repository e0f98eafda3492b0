"""Many recordings through the pipeline: locally, or as tasks on Ray.

Each input (a capture, a ROS 2 bag, a folder of scans such as a KITTI sequence, a simulation)
is one task that runs what ``lidartrack run`` runs (:func:`lidartrack.run`) into its own
subfolder of the output folder: ``tracks.csv``, ``tracks.jsonl``, ``metrics.json`` when the
input has ground truth, and ``report.json`` (what the task did, without timings, so that it is
reproducible too). The run ends with one table over all inputs, printed and written to
``summary.csv``. A task's files are the same bytes whichever engine ran it, and the same as
``lidartrack run`` on that input alone.

Engines: ``"local"`` (in this process, or ``jobs`` worker processes) and ``"ray"`` (needs
``pip install ray``): with ``address=None`` it uses the Ray already initialised in this process
or starts a local one; with an address (``"ray://host:10001"``, ``"auto"``) it joins that
cluster. The inputs must then be readable at the same paths on the workers.

    lidartrack-batch a.pcap b.pcap bag/ --out out/batch [--ray [ADDRESS]] [--jobs N]
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import re
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Union

import lidartrack

PathLike = Union[str, "os.PathLike[str]"]

#: Columns of the summary table (``summary.csv``), in order.
COLUMNS = (
    "input", "folder", "kind", "status", "frames", "segments", "tracks",
    "mota", "idf1", "hota", "elapsed_s", "error",
)


def task_folders(inputs: Sequence[PathLike]) -> List[str]:
    """One subfolder name per input: its position and its file or folder name (so that two
    ``drive.pcap`` in different folders do not collide and the order is visible)."""
    names = []
    for k, p in enumerate(inputs):
        stem = Path(os.fspath(p)).name or "input"
        stem = re.sub(r"[^A-Za-z0-9._-]+", "_", stem)
        names.append(f"{k:03d}_{stem}")
    return names


def run_one(
    input: str,
    out_dir: str,
    config_toml: Optional[str],
    options: Dict[str, Any],
) -> Dict[str, Any]:
    """One task: the pipeline over ``input`` into ``out_dir``. Returns its summary row; an
    error is reported in the row (status "error" and the library's message), not raised, so
    one bad recording does not stop the others."""
    started = time.perf_counter()
    row: Dict[str, Any] = {c: "" for c in COLUMNS}
    row.update(input=input, folder=os.path.basename(out_dir))
    try:
        cfg = None if config_toml is None else lidartrack.Config.from_toml(config_toml)
        report = lidartrack.run(input, out_dir, cfg, **options)
    except lidartrack.LidartrackError as e:
        row.update(status="error", error=str(e), elapsed_s=time.perf_counter() - started)
        return row
    reproducible = {k: v for k, v in report.items() if k != "elapsed_s"}
    with open(os.path.join(out_dir, "report.json"), "w", encoding="utf-8") as f:
        json.dump(reproducible, f, indent=1, sort_keys=True)
        f.write("\n")
    m = report["metrics"] or {}
    row.update(
        kind=report["kind"],
        status="ok",
        frames=report["frames"],
        segments=report["segments"],
        tracks=report["confirmed_tracks"],
        mota=m.get("mota", ""),
        idf1=m.get("idf1", ""),
        hota=m.get("hota", ""),
        elapsed_s=time.perf_counter() - started,
    )
    return row


def _config_toml(config: Any) -> Optional[str]:
    """The configuration as TOML text (what crosses to the workers), or None: defaults."""
    if config is None:
        return None
    if isinstance(config, lidartrack.Config):
        return config.validate().to_toml()
    return lidartrack.Config.load(config).to_toml()


def run_batch(
    inputs: Sequence[PathLike],
    out_dir: PathLike,
    config: Any = None,
    *,
    engine: str = "local",
    address: Optional[str] = None,
    jobs: int = 1,
    max_dist_m: float = 1.0,
    rate_hz: float = 10.0,
    sensor: Optional[str] = None,
    poses: Optional[PathLike] = None,
    quiet: bool = False,
) -> List[Dict[str, Any]]:
    """Runs every input into ``out_dir/<NNN_name>/`` and returns the summary rows (also written
    to ``out_dir/summary.csv`` and, unless ``quiet``, printed). ``engine`` is "local" or "ray";
    ``config`` a :class:`lidartrack.Config`, a TOML path, or None (defaults)."""
    if not inputs:
        raise lidartrack.LidartrackError("batch: no inputs given")
    if engine not in ("local", "ray"):
        raise lidartrack.LidartrackError(f"batch: unknown engine {engine!r} (local or ray)")
    cfg = _config_toml(config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    options: Dict[str, Any] = dict(max_dist_m=max_dist_m, rate_hz=rate_hz, sensor=sensor)
    if poses is not None:
        options["poses"] = os.fspath(poses)
    tasks = [
        (os.fspath(p), str(out / name), cfg, options)
        for p, name in zip(inputs, task_folders(inputs))
    ]
    if engine == "ray":
        rows = _run_ray(tasks, address)
    elif jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            rows = list(pool.map(run_one, *zip(*tasks)))
    else:
        rows = [run_one(*t) for t in tasks]
    write_summary(out / "summary.csv", rows)
    if not quiet:
        print(format_table(rows))
    return rows


def _run_ray(tasks: List[tuple], address: Optional[str]) -> List[Dict[str, Any]]:
    try:
        import ray
    except ImportError as e:
        raise lidartrack.LidartrackError(
            "batch: engine 'ray' needs Ray (pip install ray), which is not installed"
        ) from e
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
    # One CPU per task: a task is one single-threaded pipeline.
    remote = ray.remote(num_cpus=1)(run_one)
    return ray.get([remote.remote(*t) for t in tasks])


def write_summary(path: Path, rows: List[Dict[str, Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)


def format_table(rows: List[Dict[str, Any]]) -> str:
    """The summary as an aligned text table (ratios in percent)."""

    def cell(r: Dict[str, Any], c: str) -> str:
        v = r.get(c, "")
        if c in ("mota", "idf1", "hota") and isinstance(v, float):
            return f"{100 * v:.1f} %"
        if c == "elapsed_s" and isinstance(v, float):
            return f"{v:.2f}"
        return str(v)

    cols = ["folder", "kind", "status", "frames", "segments", "tracks", "mota", "idf1", "hota", "elapsed_s"]
    table = [cols] + [[cell(r, c) for c in cols] for r in rows]
    width = [max(len(row[i]) for row in table) for i in range(len(cols))]
    buf = io.StringIO()
    for row in table:
        buf.write("  ".join(v.rjust(width[i]) if i >= 3 else v.ljust(width[i]) for i, v in enumerate(row)).rstrip())
        buf.write("\n")
    for r in rows:
        if r["status"] == "error":
            buf.write(f"{r['folder']}: error: {r['error']}\n")
    ok = sum(r["status"] == "ok" for r in rows)
    buf.write(f"{ok} of {len(rows)} inputs done")
    return buf.getvalue()


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(
        prog="lidartrack-batch",
        description="Runs the lidartrack pipeline over many inputs (captures, ROS 2 bags, scan "
        "folders, simulations), each into its own subfolder of --out, locally or on Ray, and "
        "prints one table over all of them (also written to OUT/summary.csv).",
    )
    ap.add_argument("inputs", nargs="+", metavar="INPUT")
    ap.add_argument("--out", required=True, metavar="DIR")
    ap.add_argument("--config", metavar="FILE", help="configuration TOML (default: the defaults)")
    ap.add_argument(
        "--ray", nargs="?", const="", default=None, metavar="ADDRESS",
        help="run the inputs as Ray tasks: a local Ray without ADDRESS, else that cluster",
    )
    ap.add_argument("--jobs", type=int, default=1, help="local engine: worker processes")
    ap.add_argument("--max-dist", type=float, default=1.0, metavar="METRES")
    ap.add_argument("--rate", type=float, default=10.0, metavar="HZ",
                    help="frame rate of scan folders without times")
    ap.add_argument("--sensor", help="sensor model (ring inference for clouds without rings)")
    ap.add_argument("--poses", metavar="FILE", help="ego poses for inputs without their own")
    a = ap.parse_args(argv)
    if a.jobs < 1:
        ap.error("--jobs must be at least 1")
    try:
        rows = run_batch(
            a.inputs, a.out, a.config,
            engine="local" if a.ray is None else "ray",
            address=a.ray or None,
            jobs=a.jobs, max_dist_m=a.max_dist, rate_hz=a.rate, sensor=a.sensor, poses=a.poses,
        )
    except lidartrack.LidartrackError as e:
        print(f"lidartrack-batch: error: {e}", file=sys.stderr)
        return 1
    return 0 if all(r["status"] == "ok" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
