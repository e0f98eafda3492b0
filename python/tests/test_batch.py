"""lidartrack.batch: three inputs, locally and on a local Ray (ray.init(num_cpus=2)), give the
same bytes as three single `lidartrack run`s."""

import os
import subprocess
import sys

import pytest

import lidartrack
from lidartrack import batch

FILES = ("tracks.csv", "tracks.jsonl", "metrics.json")


@pytest.fixture(scope="module")
def inputs(cli, tmp_path_factory):
    """Three kinds of input, all made by the simulator: a simulation folder (with ground
    truth), a capture it wrote as HDL-32E packets, and a second scenario's folder."""
    d = tmp_path_factory.mktemp("batch-inputs")
    cli("simulate", "--scenario", "paper-crossing", "--seed", "3", "--frames", "40", "--out", d / "crossing")
    cli("simulate", "--scenario", "side-by-side", "--seed", "4", "--frames", "40", "--out",
        d / "sbs", "--pcap", d / "side_by_side.pcap")
    cli("simulate", "--scenario", "behind-pole", "--seed", "5", "--frames", "40", "--out", d / "pole")
    return [d / "crossing", d / "side_by_side.pcap", d / "pole"]


@pytest.fixture(scope="module")
def singles(inputs, cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("singles")
    for k, p in enumerate(inputs):
        cli("run", "--input", p, "--out", out / str(k))
    return out


def assert_same(singles, out, inputs):
    for k, name in enumerate(batch.task_folders(inputs)):
        for f in FILES:
            want = singles / str(k) / f
            got = out / name / f
            assert want.exists() == got.exists(), (want, got)
            if want.exists():
                assert got.read_bytes() == want.read_bytes(), got
    assert (out / "summary.csv").read_text().count("\n") == len(inputs) + 1


def test_local_engine_equals_single_runs(inputs, singles, tmp_path, capsys):
    rows = batch.run_batch(inputs, tmp_path / "local")
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert [r["kind"] for r in rows] == ["simulation", "capture", "simulation"]
    assert_same(singles, tmp_path / "local", inputs)
    table = capsys.readouterr().out
    assert "3 of 3 inputs done" in table and "000_crossing" in table


def test_ray_engine_equals_single_runs(inputs, singles, tmp_path):
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install ray)")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        rows = batch.run_batch(inputs, tmp_path / "ray", engine="ray")
    finally:
        ray.shutdown()
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert_same(singles, tmp_path / "ray", inputs)


def test_command_line_and_a_bad_input(inputs, singles, tmp_path):
    bad = tmp_path / "broken.pcap"
    bad.write_bytes(b"not a capture")
    exe = os.path.join(os.path.dirname(sys.executable), "lidartrack-batch")
    r = subprocess.run([exe, str(inputs[0]), str(bad), "--out", str(tmp_path / "cli"), "--jobs", "2"],
                       capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    assert "1 of 2 inputs done" in r.stdout and "broken.pcap" in r.stdout
    assert (tmp_path / "cli" / "000_crossing" / "tracks.csv").read_bytes() == (
        singles / "0" / "tracks.csv").read_bytes()
