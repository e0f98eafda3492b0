"""Readers against `lidartrack convert`: the same scans, point for point."""

import csv

import numpy as np

import lidartrack


def test_capture_reader_yields_the_scans_convert_writes(data, cli, tmp_path):
    pcap = data / "velodyne" / "hdl32e_drive.pcap"
    cli("convert", pcap, "--out", tmp_path, "--format", "kitti")
    with open(tmp_path / "scans.csv") as f:
        index = list(csv.DictReader(f))
    scans = list(lidartrack.open(pcap))
    assert len(scans) == len(index) >= 5
    extra = np.dtype([("ring", "<u2"), ("azimuth", "<f4"), ("time", "<f4")])
    for scan, row in zip(scans, index):
        xyzi = np.fromfile(tmp_path / row["file"], dtype="<f4").reshape(-1, 4)
        side = np.fromfile(tmp_path / row["file"].replace(".bin", ".extra.bin"), dtype=extra)
        assert len(scan) == int(row["points"]) == len(xyzi)
        assert f"{scan.timestamp_s:.6f}" == row["timestamp_s"]
        assert str(scan.partial).lower() == row["partial"]
        assert np.array_equal(scan.points, xyzi)
        assert np.array_equal(scan.ring, side["ring"])
        assert np.array_equal(scan.azimuth_rad, side["azimuth"])
        assert np.array_equal(scan.time_offset_s, side["time"])


def test_scan_folder_and_pcd_file_readers(data, cli, tmp_path):
    # convert's PCD output read back as a scan folder and file by file.
    pcap = data / "velodyne" / "hdl32e_drive.pcap"
    cli("convert", pcap, "--out", tmp_path)
    from_capture = list(lidartrack.open(pcap))
    folder = lidartrack.open(tmp_path, rate_hz=10.0)
    assert folder.kind == "scan_folder"
    from_folder = list(folder)
    assert len(from_folder) == len(from_capture)
    for k, (a, b) in enumerate(zip(from_capture, from_folder)):
        assert np.array_equal(a.points, b.points) and np.array_equal(a.ring, b.ring)
        c = lidartrack.read_scan(tmp_path / f"{k:06d}.pcd")
        assert np.array_equal(a.points, c.points) and np.array_equal(a.time_offset_s, c.time_offset_s)


def test_bag_reader(data):
    bag = lidartrack.open(data / "ros2bag" / "vlp32" / "1713492677464078412")
    assert bag.kind == "bag"
    scans = list(bag)
    assert len(scans) >= 4 and all(len(s) > 10000 for s in scans[1:-1])
    assert {s.sensor for s in scans} == {"vlp32c"}
