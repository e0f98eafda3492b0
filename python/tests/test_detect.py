"""`lidartrack.detect` against `lidartrack detect` on the real HDL-32E scan."""

import csv

import numpy as np
import pytest

import lidartrack


def read_pcd_xyzi(path):
    """The fast_gicp HDL-32E PCD (binary, x y z intensity float32), read here with numpy alone
    so that the points reach `detect` without the library's reader."""
    raw = path.read_bytes()
    end = raw.index(b"DATA binary\n") + len(b"DATA binary\n")
    header = dict(
        line.split(" ", 1) for line in raw[:end].decode().splitlines() if " " in line
    )
    assert header["FIELDS"].split() == ["x", "y", "z", "intensity"], header
    assert header["SIZE"].split() == ["4"] * 4 and header["TYPE"].split() == ["F"] * 4
    n = int(header["POINTS"])
    return np.frombuffer(raw, dtype="<f4", count=4 * n, offset=end).reshape(n, 4)


def test_labels_and_segments_equal_the_cli(data, cli, tmp_path):
    pcd = data / "pcd" / "hdl32e" / "251370668.pcd"
    cli("detect", "--input", pcd, "--out", tmp_path, "--labels", tmp_path / "labels.i32")
    want = np.fromfile(tmp_path / "labels.i32", dtype="<i4")

    points = read_pcd_xyzi(pcd)
    det = lidartrack.detect(points)  # rings inferred for hdl32e, as the CLI does
    assert det.labels.dtype == np.int32 and det.labels.shape == want.shape
    assert np.array_equal(det.labels, want)
    assert len(det) > 10  # a street scan: cars, poles, walls

    with open(tmp_path / "segments.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(det)
    for i, r in enumerate(rows):
        # The CLI prints f64 with Rust's shortest round-trip form: float() gives the same value.
        assert int(r["num_points"]) == det.num_points[i]
        assert int(r["num_layers"]) == det.num_layers[i]
        for k, axis in enumerate("xyz"):
            assert float(r[f"centroid_{axis}_m"]) == det.centroid_m[i, k]
            assert float(r[f"min_{axis}_m"]) == det.bbox_min_m[i, k]
            assert float(r[f"max_{axis}_m"]) == det.bbox_max_m[i, k]
            assert float(r[f"extent_{axis}_m"]) == det.extent_m[i, k]
        for k, name in enumerate(lidartrack.FEATURE_NAMES):
            assert float(r[f"f{k + 1}_{name}"]) == det.features[i, k]


def test_float64_points_and_explicit_rings_give_the_same_labels(data):
    scan = lidartrack.read_scan(data / "pcd" / "hdl32e" / "251370668.pcd")
    pts = scan.points
    a = lidartrack.detect(pts, rings=scan.ring)
    b = lidartrack.detect(pts.astype(np.float64), rings=scan.ring.astype(np.uint8))
    c = lidartrack.detect(scan)
    assert np.array_equal(a.labels, b.labels) and np.array_equal(a.labels, c.labels)


def test_non_finite_rows_are_labelled_minus_one_and_do_not_shift_the_others(data):
    pts = np.array(lidartrack.read_scan(data / "pcd" / "hdl32e" / "251370668.pcd").points)
    base = lidartrack.detect(pts)
    holed = np.insert(pts, [0, 1000], np.nan, axis=0)
    det = lidartrack.detect(holed)
    assert det.labels[0] == -1 and det.labels[1001] == -1
    assert np.array_equal(np.delete(det.labels, [0, 1001]), base.labels)


def test_a_sensor_without_a_beam_table_needs_rings():
    pts = np.zeros((10, 3), dtype=np.float32) + [5.0, 0.0, 0.0]
    with pytest.raises(lidartrack.LidartrackError, match="rings"):
        lidartrack.detect(pts, sensor="unknown")
    with pytest.raises(lidartrack.LidartrackError, match=r"\(N, 3\) or \(N, 4\)"):
        lidartrack.detect(np.zeros((4, 2), dtype=np.float32))


def test_a_reused_detector_gives_what_a_fresh_one_gives(data):
    # Its buffers are reused from scan to scan: nothing of one scan may leak into the next.
    scans = [lidartrack.read_scan(data / "pcd" / "hdl32e" / f) for f in ("251370668.pcd", "251371071.pcd")]
    det = lidartrack.Detector()
    for scan in scans + scans[::-1]:
        a, b = det.detect(scan.points), lidartrack.detect(scan.points)
        assert np.array_equal(a.labels, b.labels) and np.array_equal(a.features, b.features)
        assert np.array_equal(det.detect(scan).labels, b.labels)
