"""The README's five-line snippet, run as written: a fresh venv, `pip install ./python`, tracks
from the HDL-32E capture. Only two things are pointed elsewhere: `~` (HOME) is a temporary
folder, and `../shared/data` is $LIDARTRACK_TEST_DATA when that is somewhere else."""

import os
import re
import subprocess
from pathlib import Path

from conftest import REPO

MARKER = "<!-- python-snippet: run by python/tests/test_readme.py -->"


def snippet() -> str:
    text = (REPO / "README.md").read_text()
    m = re.search(re.escape(MARKER) + r"\n```sh\n(.*?)```", text, re.S)
    assert m, "README.md: the Python snippet (after its marker) is missing"
    return m.group(1)


def test_snippet_is_five_lines_and_prints_tracks(data, cli, tmp_path):
    code = snippet()
    assert len(code.strip().splitlines()) == 5, code
    shared = (REPO / ".." / "shared" / "data").resolve()
    if shared != data.resolve():
        code = code.replace("../shared/data", str(data))
    home = Path.home()
    env = dict(os.environ)
    env.update(
        HOME=str(tmp_path),
        # The toolchain, pip's and cargo's caches stay where they are: only the venv is new.
        CARGO_HOME=os.environ.get("CARGO_HOME", str(home / ".cargo")),
        RUSTUP_HOME=os.environ.get("RUSTUP_HOME", str(home / ".rustup")),
        PIP_CACHE_DIR=os.environ.get("PIP_CACHE_DIR", str(home / ".cache" / "pip")),
        PIP_DISABLE_PIP_VERSION_CHECK="1",
    )
    for k in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME"):
        env.pop(k, None)
    r = subprocess.run(
        ["bash", "-euo", "pipefail", "-c", code], cwd=REPO, env=env,
        capture_output=True, text=True, timeout=1800,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    last = r.stdout.strip().splitlines()[-1]
    m = re.fullmatch(r"(\d+) frames, (\d+) tracks", last)
    assert m, r.stdout[-2000:]
    # As `lidartrack run` on the same capture: its frames and distinct track ids.
    out = cli("run", "--input", data / "velodyne" / "hdl32e_drive.pcap", "--out", tmp_path / "run")
    assert re.search(rf"\b{m.group(1)} frames,", out.stdout), out.stdout
    lines = (tmp_path / "run" / "tracks.csv").read_text().splitlines()[1:]
    assert int(m.group(2)) == len({l.split(",")[1] for l in lines}) >= 1
    assert (tmp_path / "lidartrack-venv" / "bin" / "python").is_file()
