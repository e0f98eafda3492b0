"""Drives `lidartrack ros2` over DDS with Cyclone DDS (an independent implementation) and checks
what it publishes. Run by tests/integration/ros2/ inside a network namespace of its own.

  codec    OUT                 : writes Cyclone's CDR bytes of hand-built messages (no DDS)
  bench    SCANS WORK SECONDS -- NODE : publishes SCANS (a convert folder, or a KITTI velodyne
                                 folder of .bin) in a loop at 10 Hz for SECONDS; writes
                                 WORK/bench.json: latency from each cloud's write to its
                                 TrackedObjects' arrival (median, p99), the node's resident
                                 memory every 10 s
  equality SCANS WORK -- NODE  : publishes the scans of a `lidartrack convert` folder as
                                 PointCloud2 at 10 Hz with Odometry, records the node's
                                 TrackedObjects in WORK/received.csv and every message's bytes in
                                 WORK/msgs/ (for the bag the reference `run` reads)
  equality-velodyne PCAP WORK -- NODE : the capture's data packets as VelodyneScan messages
                                 (100 packets each) at 10 Hz, no pose; WORK/msgs/ as above
  equality-tf ...              : the same, the ego pose sent as /tf (odom -> base_link) under a
                                 /tf_static map -> odom (transient local), not as Odometry
  hostile  SCANS WORK -- NODE  : sends bad clouds, stamps going back and a publisher restart
                                 between good scans; checks the node's /diagnostics counts rise
                                 and that it keeps publishing
NODE is the node's command line; this script starts it and stops it with SIGINT."""

import csv
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros2_msgs as m

RELIABLE = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.History.KeepLast(50),
    Policy.DataRepresentation(use_cdrv0_representation=True),
)
PCD_TYPES = {("F", 4): 7, ("F", 8): 8, ("U", 1): 2, ("U", 2): 4, ("U", 4): 6, ("I", 1): 1, ("I", 2): 3, ("I", 4): 5}


def read_pcd(path):
    """A binary PCD as (PointField list, point_step, record bytes, count)."""
    with open(path, "rb") as f:
        header = {}
        while True:
            line = f.readline().decode("ascii").strip()
            if line.startswith("#") or not line:
                continue
            key, *vals = line.split()
            header[key] = vals
            if key == "DATA":
                break
        assert header["DATA"] == ["binary"], path
        fields, offset = [], 0
        for name, size, ty, count in zip(header["FIELDS"], header["SIZE"], header["TYPE"], header["COUNT"]):
            fields.append(m.PointField(name=name, offset=offset, datatype=PCD_TYPES[(ty, int(size))], count=int(count)))
            offset += int(size) * int(count)
        n = int(header["POINTS"][0])
        data = f.read(n * offset)
        assert len(data) == n * offset, path
    return fields, offset, data, n


def stamp(t):
    ns = round(t * 1e9)
    return m.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def cloud(fields, step, data, n, t, frame="velodyne"):
    return m.PointCloud2(
        header=m.Header(stamp=stamp(t), frame_id=frame), height=1, width=n, fields=fields,
        is_bigendian=False, point_step=step, row_step=step * n, data=data, is_dense=True)


def ego(t, t0):
    """The synthetic ego trajectory: 4 m/s along a gentle left curve."""
    dt = t - t0
    return 4.0 * dt, 0.3 * dt, 0.05 * dt


def odometry(t, t0):
    x, y, yaw = ego(t, t0)
    msg = m.Odometry(header=m.Header(stamp=stamp(t), frame_id="map"), child_frame_id="base_link")
    msg.pose.pose.position = m.Point(x=x, y=y, z=0.0)
    msg.pose.pose.orientation = m.Quaternion(z=math.sin(yaw / 2), w=math.cos(yaw / 2))
    return msg


def load_scans(folder):
    rows = list(csv.DictReader(open(os.path.join(folder, "scans.csv"))))
    return [(float(r["timestamp_s"]), read_pcd(os.path.join(folder, r["file"]))) for r in rows]


class Bus:
    def __init__(self):
        self.dp = DomainParticipant(0)
        self.points_topic = Topic(self.dp, "rt/points", m.PointCloud2)
        self.points = DataWriter(self.dp, self.points_topic, qos=RELIABLE)
        self.odom = DataWriter(self.dp, Topic(self.dp, "rt/odom", m.Odometry), qos=RELIABLE)
        self.objects = DataReader(self.dp, Topic(self.dp, "rt/lidartrack/objects", m.TrackedObjects), qos=RELIABLE)
        self.markers = DataReader(self.dp, Topic(self.dp, "rt/lidartrack/markers", m.MarkerArray), qos=RELIABLE)
        self.diag = DataReader(self.dp, Topic(self.dp, "rt/diagnostics", m.DiagnosticArray), qos=RELIABLE)
        self.received, self.n_markers, self.counts, self.message = [], 0, {}, ""

    def wait_matched(self, timeout=30.0):
        end = time.time() + timeout
        while time.time() < end:
            if (self.points.get_publication_matched_status().current_count > 0
                    and self.odom.get_publication_matched_status().current_count > 0
                    and self.objects.get_subscription_matched_status().current_count > 0):
                return
            time.sleep(0.05)
        raise SystemExit("the node's subscriptions and publications were not discovered in 30 s")

    def poll(self):
        # Instance-state notices (InvalidSample: a writer came or went) are not messages.
        for s in self.objects.take(N=1000):
            if isinstance(s, m.TrackedObjects):
                self.received.append(s)
        self.n_markers += sum(isinstance(x, m.MarkerArray) for x in self.markers.take(N=1000))
        for d in self.diag.take(N=1000):
            if not isinstance(d, m.DiagnosticArray):
                continue
            for st in d.status:
                self.counts = {kv.key: kv.value for kv in st.values}
                self.message = st.message

    def count(self, key):
        return int(self.counts.get(key, "0"))

    def wait(self, cond, timeout, what):
        end = time.time() + timeout
        while time.time() < end:
            self.poll()
            if cond():
                return
            time.sleep(0.02)
        raise TimeoutError(f"timed out waiting for {what}; diagnostics: {self.counts}; last problem: {self.message}")


NODES = []


def start_node(cmd):
    node = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    NODES.append(node)
    return node


def stop_node(node):
    node.send_signal(signal.SIGINT)
    out, err = node.communicate(timeout=30)
    sys.stderr.write(err)
    if node.returncode != 0:
        raise SystemExit(f"node exited with {node.returncode}:\n{err}")
    return out


TF_STATIC = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
    Policy.DataRepresentation(use_cdrv0_representation=True),
)


def tf_of(od):
    """The Odometry's pose as map -> odom (a fixed offset, sent on /tf_static) and
    odom -> base_link (the rest, on /tf): composed, they are the Odometry's pose."""
    p = od.pose.pose
    tf = m.TransformStamped(header=m.Header(stamp=od.header.stamp, frame_id="odom"), child_frame_id="base_link",
                            transform=m.Transform(translation=m.Vector3(p.position.x - 100.0, p.position.y + 50.0, p.position.z),
                                                  rotation=p.orientation))
    return m.TFMessage(transforms=[tf])


def equality(scans_dir, work, node_cmd, use_tf=False):
    scans = load_scans(scans_dir)
    t0 = scans[0][0]
    os.makedirs(os.path.join(work, "msgs"), exist_ok=True)
    node = start_node(node_cmd)
    bus = Bus()
    if use_tf:
        tf = DataWriter(bus.dp, Topic(bus.dp, "rt/tf", m.TFMessage), qos=RELIABLE)
        static = DataWriter(bus.dp, Topic(bus.dp, "rt/tf_static", m.TFMessage), qos=TF_STATIC)
        static.write(m.TFMessage(transforms=[m.TransformStamped(
            header=m.Header(stamp=stamp(t0 - 1.0), frame_id="map"), child_frame_id="odom",
            transform=m.Transform(translation=m.Vector3(100.0, -50.0, 0.0)))]))
        bus.odom = tf
    bus.wait_matched()
    index = []
    for i, (t, (fields, step, data, n)) in enumerate(scans):
        # Odometry at the scan's stamp and just after, so the node and the bag reference
        # interpolate the same two poses.
        for j, tp in enumerate((t, t + 0.05)):
            od = odometry(tp, t0)
            name = f"{i:04d}_odom{j}.cdr"
            open(os.path.join(work, "msgs", name), "wb").write(od.serialize())
            index.append(("/odom", round(tp * 1e9), name))
            bus.odom.write(tf_of(od) if use_tf else od)
        pc = cloud(fields, step, data, n, t)
        name = f"{i:04d}_points.cdr"
        open(os.path.join(work, "msgs", name), "wb").write(pc.serialize())
        index.append(("/points", round(t * 1e9), name))
        bus.points.write(pc)
        time.sleep(0.1)
        bus.poll()
    bus.wait(lambda: len(bus.received) >= len(scans), 20, f"{len(scans)} TrackedObjects messages")
    out = stop_node(node)
    print(out, end="")
    write_outputs(work, index, bus)
    if bus.n_markers < len(scans):
        raise SystemExit(f"only {bus.n_markers} MarkerArray messages for {len(scans)} scans")


def hostile(scans_dir, work, node_cmd):
    scans = load_scans(scans_dir)
    t0 = scans[0][0]
    fields, step, data, n = scans[1][1]
    node = start_node(node_cmd)
    bus = Bus()
    bus.wait_matched()
    clock = [t0]
    published = [0]

    def good():
        clock[0] += 0.1
        bus.odom.write(odometry(clock[0], t0))
        bus.odom.write(odometry(clock[0] + 0.05, t0))
        bus.points.write(cloud(fields, step, data, n, clock[0]))
        published[0] += 1
        want = published[0]
        bus.wait(lambda: len(bus.received) >= want, 10, f"objects for good scan {want}")

    def bad(key, msg, writer=None):
        before = bus.count(key)
        (writer or bus.points).write(msg)
        bus.wait(lambda: bus.count(key) > before, 10, f"the count '{key}' to rise")
        print(f"{key}: {before} -> {bus.count(key)}")
        good()  # and the node goes on

    good()
    good()
    no_x = [f for f in fields if f.name != "x"]
    bad("skipped: cloud without usable x/y/z fields", cloud(no_x, step, data, n, clock[0] + 0.01))
    lying = cloud(fields, step, data, n, clock[0] + 0.01)
    lying.row_step = step * n // 2
    bad("skipped: cloud whose sizes or times are inconsistent", lying)
    short = cloud(fields, step, data[: len(data) // 2], n, clock[0] + 0.01)
    bad("skipped: cloud whose sizes or times are inconsistent", short)
    unknown = [m.PointField(name=f.name, offset=f.offset, datatype=(42 if f.name == "x" else f.datatype), count=f.count) for f in fields]
    bad("skipped: cloud without usable x/y/z fields", cloud(unknown, step, data, n, clock[0] + 0.01))
    arr = np.frombuffer(data, dtype=np.uint8).copy()
    rec = arr.reshape(n, step)
    nan = np.frombuffer(np.float32(np.nan).tobytes(), dtype=np.uint8)
    rec[: n // 2, 0:4] = nan  # x of half the points
    clock[0] += 0.1
    bus.odom.write(odometry(clock[0], t0))
    bus.odom.write(odometry(clock[0] + 0.05, t0))
    before = bus.count("invalid points dropped")
    bus.points.write(cloud(fields, step, rec.tobytes(), n, clock[0]))
    published[0] += 1
    want = published[0]
    bus.wait(lambda: len(bus.received) >= want and bus.count("invalid points dropped") >= before + n // 2, 10, "NaN points counted")
    print(f"invalid points dropped: {before} -> {bus.count('invalid points dropped')}")
    good()
    bad("skipped: cloud stamped at or before the previous one", cloud(fields, step, data, n, clock[0] - 0.05))
    # A publisher that goes away and comes back: a new participant, same topic.
    bus.points = None
    time.sleep(0.5)
    dp2 = DomainParticipant(0)
    bus.points = DataWriter(dp2, Topic(dp2, "rt/points", m.PointCloud2), qos=RELIABLE)
    end = time.time() + 30
    while bus.points.get_publication_matched_status().current_count == 0 and time.time() < end:
        time.sleep(0.05)
    good()
    # A message that is not a PointCloud2 at all under its type name (cut after the header):
    # it must not decode, and must not stop the node.
    dp3 = DomainParticipant(0)
    truncated = DataWriter(dp3, Topic(dp3, "rt/points", m.TruncatedPointCloud2), qos=RELIABLE)
    end = time.time() + 30
    while truncated.get_publication_matched_status().current_count == 0 and time.time() < end:
        time.sleep(0.05)
    bad("skipped: undecodable points message",
        m.TruncatedPointCloud2(header=m.Header(stamp=stamp(clock[0] + 0.01), frame_id="velodyne")), truncated)
    old_ids = {bytes(o.object_id.uuid) for msg in bus.received for o in msg.objects}
    seen = len(bus.received)
    # A recording played again: stamps back by much more than a second, tracker reset.
    before = bus.count("tracker resets")
    clock[0] = t0 - 100.0
    t_back = clock[0]
    good()
    bus.wait(lambda: bus.count("tracker resets") > before, 10, "a tracker reset")
    print(f"tracker resets: {before} -> {bus.count('tracker resets')} (stamps back to {t_back:.1f} s)")
    good()
    new_ids = {bytes(o.object_id.uuid) for msg in bus.received[seen:] for o in msg.objects}
    if not new_ids or new_ids & old_ids:
        raise SystemExit(f"after the reset the ids must be new ones: {sorted(new_ids & old_ids)} reused, {len(new_ids)} new")
    print(f"ids after the reset: {len(new_ids)} new, none reused")
    stop_node(node)
    print(f"hostile: node went on after every case; {len(bus.received)} TrackedObjects")


def load_any(folder):
    """Scans of a convert folder (PCD + scans.csv) or of a KITTI velodyne folder (.bin)."""
    if os.path.exists(os.path.join(folder, "scans.csv")):
        return [s[1] for s in load_scans(folder)]
    fields = [m.PointField(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("x y z intensity".split())]
    out = []
    for name in sorted(os.listdir(folder))[:100]:
        data = open(os.path.join(folder, name), "rb").read()
        out.append((fields, 16, data, len(data) // 16))
    return out


def rss_kib(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


def listen(path, seconds, done):
    """Its own process (no GIL shared with the publisher's serializer): stamps each
    TrackedObjects' arrival on the system-wide monotonic clock."""
    dp = DomainParticipant(0)
    reader = DataReader(dp, Topic(dp, "rt/lidartrack/objects", m.TrackedObjects), qos=RELIABLE)
    out = []
    end = time.monotonic() + seconds
    while time.monotonic() < end and not done.is_set():
        for o in reader.take(N=100):
            if not isinstance(o, m.TrackedObjects):
                continue  # an instance-state notice (the node's writer came or went)
            out.append((o.header.stamp.sec, o.header.stamp.nanosec, time.monotonic()))
        time.sleep(0.0005)
    with open(path, "w") as f:
        for row in out:
            f.write(",".join(map(str, row)) + "\n")


def bench(scans_dir, work, node_cmd, seconds):
    import json
    import multiprocessing
    scans = load_any(scans_dir)
    arrivals = os.path.join(work, "arrivals.csv")
    ctx = multiprocessing.get_context("spawn")
    done = ctx.Event()
    listener = ctx.Process(target=listen, args=(arrivals, seconds + 60, done))
    listener.start()
    node = start_node(node_cmd)
    bus = Bus()
    bus.wait_matched()
    time.sleep(2.0)  # the listener's reader discovered too
    t0 = 1_700_000_000.0
    import struct
    from cyclonedds._clayer import ddspy_write
    sent, rss, serialize, cache = {}, [], [], {}
    start = time.monotonic()
    k, next_rss = 0, start
    while time.monotonic() - start < seconds:
        now = time.monotonic()
        if now >= start + 0.1 * k:
            t = t0 + 0.1 * k
            fields, step, data, n = scans[k % len(scans)]
            bus.odom.write(odometry(t, t0))
            bus.odom.write(odometry(t + 0.05, t0))
            # Cyclone's Python serializer needs ~70 ms for a 1 MB cloud, too slow for 10 Hz:
            # each scan is serialized once, and each send patches the stamp (the first field,
            # right after the 4-byte encapsulation header) into a copy of those bytes.
            i = k % len(scans)
            if i not in cache:
                ser = cloud(fields, step, data, n, 0.0).serialize()
                cache[i] = ser.ljust((len(ser) + 3) & ~3, b"\0")
            st = stamp(t)
            buf = bytearray(cache[i])
            struct.pack_into("<iI", buf, 4, st.sec, st.nanosec)
            before = time.monotonic()
            if ddspy_write(bus.points._ref, bytes(buf)) < 0:
                raise SystemExit("write failed")
            sent[(st.sec, st.nanosec)] = time.monotonic()
            serialize.append(sent[(st.sec, st.nanosec)] - before)
            k += 1
        bus.objects.take(N=100)
        bus.markers.take(N=100)
        if now >= next_rss:
            rss.append((round(now - start, 1), rss_kib(node.pid)))
            next_rss += 10.0
        time.sleep(0.001)
    rss.append((round(time.monotonic() - start, 1), rss_kib(node.pid)))
    time.sleep(2.0)
    stop_node(node)
    done.set()
    listener.join()
    got = {}
    for line in open(arrivals):
        sec, ns, t = line.strip().split(",")
        got[(int(sec), int(ns))] = float(t)
    lat = np.array([got[k] - v for k, v in sent.items() if k in got]) * 1e3
    report = {
        "scans_sent": k, "answered": int(lat.size), "unanswered": k - int(lat.size),
        "points_per_scan": int(np.mean([s[3] for s in scans])),
        "latency_ms": {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99)), "max": float(lat.max())},
        "publisher_write_ms_median": float(np.median(serialize) * 1e3),
        "rate_hz": k / seconds,
        "rss_kib": rss,
    }
    json.dump(report, open(os.path.join(work, "bench.json"), "w"), indent=1)
    print(json.dumps({k: v for k, v in report.items() if k != "rss_kib"}))
    print(f"rss first {rss[0]}, last {rss[-1]} (KiB)")


def pcap_packets(path):
    """(time s, 1206-byte payload) of a classic pcap's Velodyne data packets (UDP port 2368)."""
    import struct
    raw = open(path, "rb").read()
    magic = raw[:4]
    endian = "<" if magic in (b"\xd4\xc3\xb2\xa1", b"\x4d\x3c\xb2\xa1") else ">"
    nano = magic in (b"\x4d\x3c\xb2\xa1", b"\xa1\xb2\x3c\x4d")
    off, out = 24, []
    while off + 16 <= len(raw):
        sec, frac, incl, _ = struct.unpack(endian + "IIII", raw[off:off + 16])
        frame = raw[off + 16: off + 16 + incl]
        off += 16 + incl
        if len(frame) == 42 + 1206 and struct.unpack(">H", frame[36:38])[0] == 2368:
            out.append((sec + frac * (1e-9 if nano else 1e-6), frame[42:]))
    return out


def equality_velodyne(pcap, work, node_cmd):
    packets = pcap_packets(pcap)
    os.makedirs(os.path.join(work, "msgs"), exist_ok=True)
    node = start_node(node_cmd)
    bus = Bus()
    bus.points = DataWriter(bus.dp, Topic(bus.dp, "rt/points", m.VelodyneScan), qos=RELIABLE)
    end = time.time() + 30
    while bus.points.get_publication_matched_status().current_count == 0 and time.time() < end:
        time.sleep(0.05)
    index = []
    for i in range(0, len(packets), 100):
        chunk = packets[i:i + 100]
        msg = m.VelodyneScan(header=m.Header(stamp=stamp(chunk[0][0]), frame_id="velodyne"),
                             packets=[m.VelodynePacket(stamp=stamp(t), data=list(d)) for t, d in chunk])
        name = f"{i // 100:04d}_points.cdr"
        open(os.path.join(work, "msgs", name), "wb").write(msg.serialize())
        index.append(("/points", round(chunk[0][0] * 1e9), name))
        bus.points.write(msg)
        time.sleep(0.1)
        bus.poll()
    # The node answers per revolution its assembler completes, not per message.
    time.sleep(2.0)
    bus.poll()
    out = stop_node(node)
    # The last, partial revolution is flushed and published as the node stops.
    time.sleep(0.5)
    bus.poll()
    print(out, end="")
    write_outputs(work, index, bus)


def write_outputs(work, index, bus):
    with open(os.path.join(work, "index.csv"), "w") as f:
        f.write("topic,stamp_ns,file\n")
        for row in index:
            f.write(",".join(map(str, row)) + "\n")
    with open(os.path.join(work, "received.csv"), "w") as f:
        f.write("stamp_ns,uuid,x,y,vx,vy,label,stationary\n")
        for msg in bus.received:
            s = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert msg.header.frame_id == "map", msg.header.frame_id
            for o in msg.objects:
                p = o.kinematics.pose_with_covariance.pose.position
                tw = o.kinematics.twist_with_covariance.twist.linear
                f.write(f"{s},{bytes(o.object_id.uuid).hex()},{p.x!r},{p.y!r},{tw.x!r},{tw.y!r},"
                        f"{o.classification[0].label if o.classification else -1},{int(o.kinematics.is_stationary)}\n")
    print(f"received {len(bus.received)} TrackedObjects, {bus.n_markers} MarkerArrays")


def codec(out):
    """Hand-built messages, serialized by Cyclone, for the byte-level round trip in Rust."""
    os.makedirs(out, exist_ok=True)
    hdr = m.Header(stamp=m.Time(sec=1_700_000_000, nanosec=123_456_789), frame_id="map")
    msgs = {
        "pointcloud2": m.PointCloud2(
            header=m.Header(stamp=m.Time(sec=12, nanosec=5), frame_id="velodyne"), height=1, width=2,
            fields=[m.PointField("x", 0, 7, 1), m.PointField("y", 4, 7, 1), m.PointField("z", 8, 7, 1),
                    m.PointField("ring", 12, 4, 1)],
            is_bigendian=False, point_step=14, row_step=28, data=bytes(range(28)), is_dense=True),
        "odometry": m.Odometry(
            header=hdr, child_frame_id="base_link",
            pose=m.PoseWithCovariance(pose=m.Pose(position=m.Point(1.5, -2.25, 0.125),
                                                  orientation=m.Quaternion(0.0, 0.0, 0.6, 0.8)),
                                      covariance=[float(i) for i in range(36)]),
            twist=m.TwistWithCovariance(twist=m.Twist(linear=m.Vector3(3.0, 0.5, 0.0),
                                                      angular=m.Vector3(0.0, 0.0, 0.1)),
                                        covariance=[float(-i) for i in range(36)])),
        "tracked_objects": m.TrackedObjects(header=hdr, objects=[m.TrackedObject(
            object_id=m.UUID(uuid=list(b"lidartrk") + [0, 0, 0, 0, 0, 0, 1, 2]),
            existence_probability=0.75,
            classification=[m.ObjectClassification(label=7, probability=0.5)],
            kinematics=m.TrackedObjectKinematics(
                pose_with_covariance=m.PoseWithCovariance(
                    pose=m.Pose(position=m.Point(10.0, 20.0, 0.9), orientation=m.Quaternion(0.0, 0.0, 0.0, 1.0)),
                    covariance=[0.25 if i in (0, 7) else 0.0 for i in range(36)]),
                twist_with_covariance=m.TwistWithCovariance(twist=m.Twist(linear=m.Vector3(1.25, 0.0, 0.0))),
                orientation_availability=2, is_stationary=False),
            shape=m.Shape(type=0, footprint=m.Polygon(points=[m.Point32(1.0, 2.0, 0.0)]),
                          dimensions=m.Vector3(0.5, 0.6, 1.7)))]),
        "marker_array": m.MarkerArray(markers=[
            m.Marker(header=hdr, action=3),
            m.Marker(header=hdr, ns="boxes", id=258, type=1, action=0,
                     pose=m.Pose(position=m.Point(1.0, 2.0, 3.0)), scale=m.Vector3(0.5, 0.6, 1.7),
                     color=m.ColorRGBA(1.0, 0.5, 0.25, 0.75), lifetime=m.Duration(1, 0),
                     points=[m.Point(1.0, 2.0, 3.0), m.Point(2.0, 2.0, 3.0)], text="258 person")]),
        "diagnostic_array": m.DiagnosticArray(header=hdr, status=[m.DiagnosticStatus(
            level=1, name="lidartrack: tracker", message="a problem", hardware_id="",
            values=[m.KeyValue("clouds received", "7"), m.KeyValue("tracker resets", "0")])]),
    }
    for name, msg in msgs.items():
        open(os.path.join(out, name + ".cdr"), "wb").write(msg.serialize())
    print(f"wrote {len(msgs)} messages to {out}")


def main():
    phase = sys.argv[1]
    if phase == "codec":
        codec(sys.argv[2])
        return
    sep = sys.argv.index("--")
    scans_dir, work = sys.argv[2], sys.argv[3]
    node_cmd = sys.argv[sep + 1:]
    try:
        if phase == "bench":
            bench(scans_dir, work, node_cmd, float(sys.argv[4]))
            return
        if phase == "equality-velodyne":
            equality_velodyne(scans_dir, work, node_cmd)
            return
        if phase == "equality-tf":
            equality(scans_dir, work, node_cmd, use_tf=True)
            return
        {"equality": equality, "hostile": hostile}[phase](scans_dir, work, node_cmd)
    except TimeoutError as e:
        for node in NODES:
            if node.poll() is None:
                node.send_signal(signal.SIGINT)
                _, err = node.communicate(timeout=30)
                sys.stderr.write(f"node's stderr:\n{err}")
        raise SystemExit(str(e))


if __name__ == "__main__":
    main()
