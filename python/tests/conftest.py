"""Shared fixtures: the CLI binary (the reference every test compares against), the real data,
and a small simulated recording made by the CLI."""

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    """The `lidartrack` binary: $LIDARTRACK_BIN, else the repository's release build (made by
    `cargo test --release` / `cargo build --release`)."""
    return Path(os.environ.get("LIDARTRACK_BIN", REPO / "target" / "release" / "lidartrack"))


@pytest.fixture(scope="session")
def cli():
    exe = cli_path()
    if not exe.is_file():
        pytest.fail(f"{exe}: no lidartrack binary; run `cargo build --release` first")

    def run(*args, check=True):
        return subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, check=check
        )

    return run


@pytest.fixture(scope="session")
def data() -> Path:
    """$LIDARTRACK_TEST_DATA: skipped without the variable, a failure when it names nothing."""
    d = os.environ.get("LIDARTRACK_TEST_DATA")
    if not d:
        pytest.skip("LIDARTRACK_TEST_DATA is not set: real-data tests skipped")
    p = Path(d)
    if not (p / "velodyne" / "hdl32e_drive.pcap").is_file():
        pytest.fail(f"LIDARTRACK_TEST_DATA={d}: velodyne/hdl32e_drive.pcap is missing")
    return p


@pytest.fixture(scope="session")
def sim(cli, tmp_path_factory) -> Path:
    """A short simulated recording (people crossing, the vehicle moving): scans, poses, truth."""
    out = tmp_path_factory.mktemp("sim") / "crossing"
    cli("simulate", "--scenario", "paper-crossing", "--seed", "3", "--frames", "60", "--out", out)
    return out
