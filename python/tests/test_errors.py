"""Errors: Python exceptions that carry the CLI's message and name the bad file."""

import pytest

import lidartrack


def cli_error(result):
    assert result.returncode != 0
    prefix = "lidartrack: error: "
    line = [l for l in result.stderr.splitlines() if l.startswith(prefix)]
    assert line, result.stderr
    return line[0][len(prefix):]


def test_bad_scan_file_names_the_file_as_the_cli_does(cli, tmp_path):
    bad = tmp_path / "broken.pcd"
    bad.write_bytes(b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
                    b"WIDTH 10\nHEIGHT 1\nPOINTS 10\nDATA binary\n\x00\x01")
    with pytest.raises(lidartrack.LidartrackError) as e:
        lidartrack.read_scan(bad)
    assert str(bad) in str(e.value)
    want = cli_error(cli("detect", "--input", bad, "--labels", tmp_path / "l.i32", check=False))
    assert str(e.value) == want


def test_bad_capture_and_missing_input(cli, tmp_path):
    bad = tmp_path / "garbage.pcap"
    bad.write_bytes(b"\xd4\xc3\xb2\xa1" + b"\x00" * 7)
    with pytest.raises(lidartrack.LidartrackError, match="garbage.pcap"):
        list(lidartrack.open(bad))
    with pytest.raises(lidartrack.LidartrackError, match="no such file or folder"):
        lidartrack.open(tmp_path / "nothing-here")


def test_bad_config_names_file_and_field(cli, tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[detection]\nradius_m = -1.0\n")
    with pytest.raises(lidartrack.LidartrackError) as e:
        lidartrack.Config.load(p)
    assert "detection.radius_m" in str(e.value)
    want = cli_error(cli("run", "--input", tmp_path, "--config", p, "--out", tmp_path / "o",
                         check=False))
    assert str(e.value) == want
    cfg = lidartrack.Config()
    cfg.detection.radius_m = -1.0
    with pytest.raises(lidartrack.LidartrackError, match="detection.radius_m"):
        lidartrack.Pipeline(cfg)
    with pytest.raises(AttributeError, match="radius"):
        cfg.detection.radius = 1.0
