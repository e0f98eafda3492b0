//! `lidartrack ros2` over DDS, fed and read by Cyclone DDS: the shared HDL-32E capture's scans
//! as PointCloud2 at 10 Hz with Odometry; the tracks it publishes equal `lidartrack run`'s on
//! a bag of the very same messages (same ids, positions within 1 mm); bad input is counted
//! in /diagnostics and the node goes on.

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use lidartrack::formats::rosbag::{BagWriter, StorageKind};

/// A track's row: time (µs or ns) and world position, metres.
type Row = (i64, (f64, f64));

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_lidartrack")
}

/// The capture decoded into a folder of PCD scans (what the Python publisher reads).
fn scans(test: &str, dir: &Path) -> Option<()> {
    let pcap = crate::common::data_file(test, "velodyne/hdl32e_drive.pcap")?;
    let out = Command::new(bin())
        .arg("convert")
        .arg(&pcap)
        .arg("--out")
        .arg(dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", super::show(&out));
    Some(())
}

fn node_cmd<'a>(extra: &'a [&'a str]) -> Vec<&'a OsStr> {
    let mut v: Vec<&OsStr> = vec![
        OsStr::new(bin()),
        OsStr::new("ros2"),
        OsStr::new("--points-reliable"),
        OsStr::new("--sensor"),
        OsStr::new("hdl32e"),
        OsStr::new("--status-period"),
        OsStr::new("0.2"),
    ];
    v.extend(extra.iter().map(OsStr::new));
    v
}

/// `(time ns, id) → (x, y)` of a `tracks.csv`.
fn tracks_csv(path: &Path) -> BTreeMap<(i64, u64), (f64, f64)> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (t, id, x, y) = (col("time_s"), col("id"), col("x"), col("y"));
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            let ts: f64 = rec[t].parse().unwrap();
            (
                ((ts * 1e6).round() as i64, rec[id].parse().unwrap()),
                (rec[x].parse().unwrap(), rec[y].parse().unwrap()),
            )
        })
        .collect()
}

#[test]
fn node_tracks_equal_run_on_the_same_messages_over_cyclone_dds() {
    equality(
        "node_tracks_equal_run_on_the_same_messages_over_cyclone_dds",
        "equality",
        &[],
    );
}

/// Raw packets: the capture's data packets as `velodyne_msgs/msg/VelodyneScan`, decoded and cut
/// into revolutions by the node; no ego pose (the vehicle frame is the world frame).
#[test]
fn node_tracks_equal_run_on_velodyne_scan_packets() {
    equality(
        "node_tracks_equal_run_on_velodyne_scan_packets",
        "equality-velodyne",
        &["--points-type", "velodyne-scan", "--pose", "none"],
    );
}

/// The same, the ego pose from `/tf` (a transient-local `/tf_static` link published before the
/// node's subscription matched, and a dynamic link per pose) instead of Odometry.
#[test]
fn node_tracks_equal_run_with_the_pose_from_tf() {
    equality(
        "node_tracks_equal_run_with_the_pose_from_tf",
        "equality-tf",
        &[
            "--pose",
            "tf",
            "--world-frame",
            "map",
            "--vehicle-frame",
            "base_link",
        ],
    );
}

fn equality(test: &str, phase: &str, node_extra: &[&str]) {
    let Some(py) = super::cyclone_python(test) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let velodyne = phase == "equality-velodyne";
    // The publisher's input: the raw capture (packets), or its scans decoded to PCD.
    let scan_dir = if velodyne {
        match crate::common::data_file(test, "velodyne/hdl32e_drive.pcap") {
            Some(p) => p,
            None => return,
        }
    } else {
        let dir = tmp.path().join("scans");
        if scans(test, &dir).is_none() {
            return;
        }
        dir
    };
    let work = tmp.path().join("work");
    std::fs::create_dir_all(&work).unwrap();
    let node_out = work.join("node");
    let mut args: Vec<&OsStr> = vec![
        py.as_os_str(),
        super::script().into_os_string().leak(),
        OsStr::new(phase),
        scan_dir.as_os_str(),
        work.as_os_str(),
        OsStr::new("--"),
    ];
    let mut node = node_cmd(node_extra);
    node.push(OsStr::new("--out"));
    node.push(node_out.as_os_str());
    args.extend(node);
    let out = super::in_netns(&args);
    assert!(out.status.success(), "{}", super::show(&out));

    // The reference: the same bytes, as a bag, through `lidartrack run`.
    let bag = tmp.path().join("bag");
    let mut w = BagWriter::create(&bag, StorageKind::Sqlite).unwrap();
    let points_type = if velodyne {
        "velodyne_msgs/msg/VelodyneScan"
    } else {
        "sensor_msgs/msg/PointCloud2"
    };
    let points = w.add_topic("/points", points_type).unwrap();
    let odom = (!velodyne).then(|| w.add_topic("/odom", "nav_msgs/msg/Odometry").unwrap());
    let index = std::fs::read_to_string(work.join("index.csv")).unwrap();
    for line in index.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let topic = if f[0] == "/points" {
            points
        } else {
            odom.expect("odometry only with point clouds")
        };
        let data = std::fs::read(work.join("msgs").join(f[2])).unwrap();
        w.write(topic, f[1].parse().unwrap(), &data).unwrap();
    }
    w.finish().unwrap();
    let reference = tmp.path().join("ref");
    let run = Command::new(bin())
        .args(["run", "--sensor", "hdl32e", "--topic", "/points"])
        .args(if velodyne {
            &[][..]
        } else {
            &["--pose-topic", "/odom"][..]
        })
        .arg("--input")
        .arg(&bag)
        .arg("--out")
        .arg(&reference)
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", super::show(&run));

    let want = tracks_csv(&reference.join("tracks.csv"));
    assert!(want.len() >= 10, "too few rows to compare: {want:?}");
    // What the node wrote beside its topics is what `run` wrote.
    let written = tracks_csv(&node_out.join("tracks.csv"));
    assert_eq!(
        written.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );

    // What came over DDS: every row of `run`, same id (from the UUID), within 1 mm.
    let received = std::fs::read_to_string(work.join("received.csv")).unwrap();
    let mut got = BTreeMap::new();
    for line in received.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let stamp_ns: i64 = f[0].parse().unwrap();
        let uuid: Vec<u8> = (0..16)
            .map(|i| u8::from_str_radix(&f[1][2 * i..2 * i + 2], 16).unwrap())
            .collect();
        let id = lidartrack::ros2::uuid_track_id(&lidartrack::ros2::msgs::Uuid {
            uuid: uuid.try_into().unwrap(),
        })
        .expect("a lidartrack UUID");
        let (x, y): (f64, f64) = (f[2].parse().unwrap(), f[3].parse().unwrap());
        got.insert((stamp_ns, id), (x, y));
    }
    assert_eq!(got.len(), want.len(), "received {got:?}\nwant {want:?}");
    // Rows are keyed by the frame time (µs); the messages by the cloud stamp (ns): pair them in
    // order, per id.
    let by_id = |m: Vec<((i64, u64), (f64, f64))>| {
        let mut out: BTreeMap<u64, Vec<Row>> = BTreeMap::new();
        for ((t, id), p) in m {
            out.entry(id).or_default().push((t, p));
        }
        out
    };
    let (got, want) = (
        by_id(got.into_iter().collect()),
        by_id(want.into_iter().collect()),
    );
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    for (id, rows) in &want {
        let theirs = &got[id];
        assert_eq!(theirs.len(), rows.len(), "track {id}");
        for ((tw, pw), (tg, pg)) in rows.iter().zip(theirs) {
            assert!(
                (tg / 1000 - tw).abs() <= 1,
                "track {id}: stamp {tg} ns vs frame time {tw} µs"
            );
            let d = (pw.0 - pg.0).hypot(pw.1 - pg.1);
            assert!(d < 1e-3, "track {id} at {tw}: {pw:?} vs {pg:?} ({d} m)");
        }
    }
}

#[test]
fn node_counts_bad_input_and_goes_on() {
    let test = "node_counts_bad_input_and_goes_on";
    let Some(py) = super::cyclone_python(test) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let scan_dir = tmp.path().join("scans");
    if scans(test, &scan_dir).is_none() {
        return;
    }
    let mut args: Vec<&OsStr> = vec![
        py.as_os_str(),
        super::script().into_os_string().leak(),
        OsStr::new("hostile"),
        scan_dir.as_os_str(),
        tmp.path().as_os_str(),
        OsStr::new("--"),
    ];
    args.extend(node_cmd(&[]));
    let out = super::in_netns(&args);
    assert!(out.status.success(), "{}", super::show(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for case in [
        "cloud without usable x/y/z fields",
        "cloud whose sizes or times are inconsistent",
        "invalid points dropped",
        "cloud stamped at or before the previous one",
        "undecodable points message",
        "tracker resets",
        "none reused",
        "node went on after every case",
    ] {
        assert!(text.contains(case), "no '{case}' in\n{}", super::show(&out));
    }
}
