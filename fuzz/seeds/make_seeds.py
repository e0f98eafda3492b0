#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz targets into fuzz/seeds/<target>/ from the shared data.

Usage: python3 fuzz/seeds/make_seeds.py [DATA]   (DATA: the shared data folder, default
$LIDARTRACK_TEST_DATA or /work/shared/data). Every seed is cut down to a few KB: a fuzzer
mutates small inputs faster, and the structure (headers, field layouts, real numbers) is what
the seeds are for. The first byte of every seed is the target's mode or selector byte (see the
comment at the top of each target in fuzz/fuzz_targets/); toml_files takes plain text.
"""

import os
import sqlite3
import struct
import sys

DATA = sys.argv[1] if len(sys.argv) > 1 else os.environ.get("LIDARTRACK_TEST_DATA", "/work/shared/data")
OUT = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(OUT))


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def pcd_parts(path):
    """(header lines, data bytes) of a PCD file."""
    raw = open(path, "rb").read()
    end = raw.index(b"DATA ")
    end = raw.index(b"\n", end) + 1
    return raw[:end].decode().splitlines(), raw[end:]


def header_with(lines, n, data_kind):
    out = []
    for line in lines:
        key = line.split(" ")[0]
        if key in ("WIDTH", "POINTS"):
            line = f"{key} {n}"
        elif key == "DATA":
            line = f"DATA {data_kind}"
        out.append(line)
    return ("\n".join(out) + "\n").encode()


def record_size(lines):
    sizes = counts = None
    for line in lines:
        f = line.split()
        if f[0] == "SIZE":
            sizes = [int(v) for v in f[1:]]
        if f[0] == "COUNT":
            counts = [int(v) for v in f[1:]]
    return sum(s * c for s, c in zip(sizes, counts))


def literal_lzf(raw):
    """An LZF stream of literal runs only (control byte len - 1, at most 32 bytes)."""
    out = bytearray()
    for i in range(0, len(raw), 32):
        chunk = raw[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def pcd_seeds():
    n = 40
    for name, path in [
        ("hdl32e_binary", "pcd/hdl32e/251370668.pcd"),
        ("kitti_binary", "pcd/kitti-drive/0000000005.pcd"),
        ("nebula_binary", "ros2bag/vlp16/1673400472138016708.pcd"),
    ]:
        lines, data = pcd_parts(os.path.join(DATA, path))
        rec = record_size(lines)
        put("pcd_reader", name, b"\0" + header_with(lines, n, "binary") + data[: n * rec])
    # The same 40 KITTI points as ascii text and as binary_compressed (field-major, LZF).
    lines, data = pcd_parts(os.path.join(DATA, "pcd/kitti-drive/0000000005.pcd"))
    pts = [struct.unpack_from("<4f", data, 16 * i) for i in range(n)]
    text = "".join(" ".join(repr(v) for v in p) + "\n" for p in pts)
    put("pcd_reader", "kitti_ascii", b"\0" + header_with(lines, n, "ascii") + text.encode())
    raw = b"".join(struct.pack(f"<{n}f", *[p[k] for p in pts]) for k in range(4))
    lzf = literal_lzf(raw)
    put(
        "pcd_reader",
        "kitti_compressed",
        b"\0" + header_with(lines, n, "binary_compressed") + struct.pack("<II", len(lzf), len(raw)) + lzf,
    )
    # A lying header: a billion points declared in a 1 KB file (issue 16).
    put("pcd_reader", "lying_points", b"\0" + header_with(lines, 10**9, "binary") + data[: 64 * 16])
    # Round-trip mode: 22-byte points (x y z intensity, ring u16, time f32) through each writer.
    body = b"".join(struct.pack("<4fHf", *p, i % 32, i * 1e-5) for i, p in enumerate(pts[:20]))
    for mode in (1, 3, 5, 7):
        put("pcd_reader", f"write_mode{mode}", bytes([mode]) + body)


def kitti_seeds():
    k = os.path.join(DATA, "kitti-tracking")
    put("kitti_files", "bin_0000_000000", b"\0" + open(os.path.join(k, "velodyne/0000/000000.bin"), "rb").read()[: 40 * 16])
    labels = open(os.path.join(k, "label_02/0000.txt")).read().splitlines()[:20]
    put("kitti_files", "label_0000", "\x01" + "\n".join(labels) + "\n")
    # A result file: label lines with a score, as trackers write them.
    put("kitti_files", "result_0000", "\x02" + "".join(f"{l} {0.5 + i / 40:.6f}\n" for i, l in enumerate(labels)))
    dets = open(os.path.join(k, "detection/pointrcnn_Car/0000.txt")).read().splitlines()[:20]
    put("kitti_files", "detection_car_0000", "\x03" + "\n".join(dets) + "\n")
    oxts = open(os.path.join(k, "oxts/0000.txt")).read().splitlines()[:4]
    put("kitti_files", "oxts_0000", "\x04" + "\n".join(oxts) + "\n")
    put("kitti_files", "calib_0000", "\x05" + open(os.path.join(k, "calib/0000.txt")).read())


class Cdr:
    """A little-endian CDR writer; alignment counts from the start of the payload."""

    def __init__(self):
        self.b = bytearray()

    def align(self, n):
        while len(self.b) % n:
            self.b.append(0)

    def put(self, fmt, *v):
        self.align(struct.calcsize("<" + fmt[0]))
        self.b += struct.pack("<" + fmt, *v)

    def string(self, s):
        s = s.encode() + b"\0"
        self.put("I", len(s))
        self.b += s

    def header(self, sec, nsec, frame):
        self.put("i", sec)
        self.put("I", nsec)
        self.string(frame)

    def pose(self, p, q):
        for v in p + q:
            self.put("d", v)

    def message(self):
        return b"\0\1\0\0" + bytes(self.b)


def cdr_seeds():
    # A real VelodyneScan, cut to its first two packets.
    db = os.path.join(DATA, "ros2bag/vlp16/1673400471837873222/1673400471837873222_0.db3")
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    msg = con.execute("select data from messages order by timestamp limit 1").fetchone()[0]
    frame_len = struct.unpack_from("<I", msg, 12)[0]
    count_at = 4 + (8 + 4 + frame_len + 3) // 4 * 4
    packets_end = count_at + 4 + 1214 + 2 + 1214
    cut = bytearray(msg[:packets_end])
    struct.pack_into("<I", cut, count_at, 2)
    put("rosbag_cdr", "velodyne_scan_2_packets", b"\x01" + bytes(cut))
    # A PointCloud2 in the layout of the Nebula driver's PCD (x y z intensity return_type
    # channel azimuth elevation distance time_stamp), 16 real points.
    lines, data = pcd_parts(os.path.join(DATA, "ros2bag/vlp16/1673400472138016708.pcd"))
    fields = dict((l.split()[0], l.split()[1:]) for l in lines if l.split()[0] in ("FIELDS", "SIZE", "TYPE"))
    codes = {("I", "1"): 1, ("U", "1"): 2, ("I", "2"): 3, ("U", "2"): 4, ("I", "4"): 5, ("U", "4"): 6, ("F", "4"): 7, ("F", "8"): 8}
    n, step = 16, record_size(lines)
    c = Cdr()
    c.header(1673400472, 138016708, "velodyne")
    c.put("I", 1)
    c.put("I", n)
    c.put("I", len(fields["FIELDS"]))
    off = 0
    for name, size, ty in zip(fields["FIELDS"], fields["SIZE"], fields["TYPE"]):
        c.string(name)
        c.put("I", off)
        c.put("B", codes[(ty, size)])
        c.put("I", 1)
        off += int(size)
    c.put("?", False)
    c.put("I", step)
    c.put("I", step * n)
    c.put("I", step * n)
    c.b += data[: step * n]
    c.put("?", True)
    put("rosbag_cdr", "pointcloud2_nebula", b"\0" + c.message())
    # Pose messages: PoseStamped, Odometry (its leading part and the covariance after it),
    # TFMessage with the chain map -> odom -> base_link.
    c = Cdr()
    c.header(1673400471, 900000000, "map")
    c.pose((12.5, -3.25, 0.5), (0.0, 0.0, 0.247404, 0.968912))
    put("rosbag_cdr", "pose_stamped", b"\x02" + c.message())
    c = Cdr()
    c.header(1673400471, 900000000, "odom")
    c.string("base_link")
    c.pose((1.0, 2.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    for i in range(36):
        c.put("d", 0.01 if i % 7 == 0 else 0.0)
    put("rosbag_cdr", "odometry", b"\x03" + c.message())
    c = Cdr()
    c.put("I", 2)
    for parent, child, t in [("map", "odom", (5.0, 0.0, 0.0)), ("odom", "base_link", (1.0, 2.0, 0.0))]:
        c.header(1673400471, 900000000, parent)
        c.string(child)
        c.pose(t, (0.0, 0.0, 0.0, 1.0))
    put("rosbag_cdr", "tf_chain", b"\x04" + c.message())
    # Round-trip mode: 16-byte points (x y z intensity) from the KITTI scan.
    scan = open(os.path.join(DATA, "kitti-tracking/velodyne/0000/000000.bin"), "rb").read()[: 24 * 16]
    put("rosbag_cdr", "write_le", b"\x05" + scan)
    put("rosbag_cdr", "write_be", b"\x07" + scan)


def capture_records(path, n, payload_len=None):
    """The first `n` records of a classic pcap: (header bytes, [(record header, data)]),
    only those whose data is `payload_len` bytes long when that is given."""
    raw = open(path, "rb").read()
    off, out = 24, []
    while off + 16 <= len(raw) and len(out) < n:
        incl = struct.unpack_from("<I", raw, off + 8)[0]
        rec = raw[off:off + 16 + incl]
        off += 16 + incl
        if payload_len is None or incl == payload_len:
            out.append((rec[:16], rec[16:]))
    return raw[:24], out


def velodyne_seeds():
    # velodyne_packets: a mode byte (bits 1-2 model choice, bit 0 forced-valid fields, bits 3-7
    # the cut angle), a calibration seed byte, then 1206-byte UDP payloads (42 bytes of
    # Ethernet/IPv4/UDP header come before each in these captures).
    for cap, tag in (("hdl32e_drive.pcap", "hdl32e"), ("vlp16_indoor.pcap", "vlp16")):
        _, recs = capture_records(os.path.join(DATA, "velodyne", cap), 6, 42 + 1206)
        for i in range(3):
            packets = b"".join(d[42:] for _, d in recs[2 * i:2 * i + 2])
            put("velodyne_packets", f"{tag}_mode{i}", bytes([i, i * 37]) + packets)
    # capture_reader: whole pcap files cut to their first records (GPS position packets
    # included where the capture has them in its first records).
    for cap, n in (("hdl32e_drive.pcap", 12), ("vlp16_indoor.pcap", 12), ("vlp16_mislabelled_product.pcap", 12)):
        head, recs = capture_records(os.path.join(DATA, "velodyne", cap), n)
        put("capture_reader", cap.replace(".pcap", "_head"), head + b"".join(h + d for h, d in recs))


def text_seeds():
    # text_files: a selector byte (the reader, see fuzz/fuzz_targets/text_files.rs), the file.
    put("text_files", "eval_rows", "\0frame,id,x_m,y_m\n0,1,8.5,3.6\n0,2,-1.25,4\n1,1,8.6,3.6\n")
    put("text_files", "poses_csv", "\x01time_s,x_m,y_m,yaw_rad\n0.0,0,0,0\n0.1,1.48,0.02,0.01\n")
    put("text_files", "poses_units", "\x01t_ms,x_m,y_m,z_m,yaw_deg\n0,0,0,0,0\n100,1.5,0,0,2.5\n")
    put("text_files", "poses_kitti", "\x01" + "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 -1 0 0 1 0 0 1 0 0 2\n")
    rows = open(os.path.join(DATA, "trajectories/eth.csv")).read().splitlines()[:20]
    put("text_files", "trajectories_eth", "\x02" + "\n".join(rows) + "\n")
    car = open(os.path.join(DATA, "objects/lidarnet/Car/car1.csv")).read().splitlines()[:12]
    put("text_files", "lidarnet_car1", "\x03" + "\n".join(car) + "\n")
    # Sidecar: ring, laser, class (0 ground, 1 static, 2 person), pad, id (u32), time (f32).
    side = b"".join(struct.pack("<BBBxIf", r, r, c, i, t) for r, c, i, t in
                    [(0, 0, 0, 0.0), (5, 1, 3, 0.01), (12, 2, 7, 0.05), (31, 2, 7, 0.099)])
    put("text_files", "sidecar", b"\x04" + side)
    yaml = open(os.path.join(DATA, "velodyne/hdl32e_32db.yaml")).read()
    put("text_files", "calibration_hdl32e", "\x05" + yaml)  # 8 kB: run with -max_len=8192
    put("text_files", "gprmc", "\x06$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A")


def toml_seeds():
    for name in ("behind-pole", "paper-crossing"):
        put("toml_files", f"scenario_{name}.toml", open(os.path.join(REPO, f"src/sim/scenario/builtins/{name}.toml")).read())
    put("toml_files", "config_kitti_hdl64e.toml", open(os.path.join(REPO, "docs/kitti-hdl64e.toml")).read())
    # The documented default configuration, from a built `lidartrack` if there is one.
    exe = os.path.join(REPO, "target/release/lidartrack")
    if os.path.exists(exe):
        import subprocess

        text = subprocess.run([exe, "config", "--print-default"], check=True, capture_output=True).stdout
        put("toml_files", "config_default.toml", text)


if __name__ == "__main__":
    pcd_seeds()
    kitti_seeds()
    cdr_seeds()
    toml_seeds()
    velodyne_seeds()
    text_seeds()
