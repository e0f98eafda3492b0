//! Bad input through the command line: exit code and the message, checked against what the
//! input actually is.

use std::process::Command;

use super::{fails, fails_within, lidartrack};

#[test]
fn devices_are_refused_not_read_forever() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    let e = fails(&["detect", "--input", "/dev/zero", "--out", out], 1);
    assert!(
        e.contains("/dev/zero") && e.contains("not a regular file"),
        "{e}"
    );
    let e = fails(
        &["bench", "detect", "--input", "/dev/zero", "--repeat", "1"],
        1,
    );
    assert!(
        e.contains("/dev/zero") && e.contains("not a regular file"),
        "{e}"
    );
    let e = fails(&["detect", "--input", "/dev/zero.bin", "--out", out], 1);
    assert!(e.contains("/dev/zero.bin"), "{e}");
}

#[test]
fn bench_flags_out_of_range_are_usage_errors() {
    for scale in ["1e6", "0", "-1", "NaN", "inf"] {
        let flag = format!("--scales={scale}");
        let e = fails(&["bench", "detect", "--input", "x.pcd", &flag], 2);
        assert!(e.contains("--scales"), "{scale}: {e}");
    }
    let e = fails(&["bench", "detect", "--input", "x.pcd", "--repeat", "0"], 2);
    assert!(e.contains("--repeat"), "{e}");
}

#[test]
fn idle_timeout_out_of_range_is_a_usage_error() {
    for t in ["1e30", "-1", "NaN", "inf", "ten"] {
        let flag = format!("--idle-timeout={t}");
        let e = fails(
            &[
                "run",
                "--udp",
                "127.0.0.1:0",
                &flag,
                "--out",
                "/nonexistent",
            ],
            2,
        );
        assert!(e.contains("--idle-timeout"), "{t}: {e}");
    }
}

#[test]
fn config_check_rejects_out_of_range_values_naming_file_and_field() {
    let tmp = tempfile::tempdir().unwrap();
    let cases = [
        ("[detection]\nradius_m = 0.0\n", "detection.radius_m"),
        ("[tracking]\nconfirm_hits = 0\n", "tracking.confirm_hits"),
        (
            "[velodyne]\nsource_address = \"not-an-ip\"\n",
            "velodyne.source_address",
        ),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let p = p.to_str().unwrap();
        let e = fails(&["config", "--check", p], 1);
        assert!(e.contains(p) && e.contains(field), "{text}: {e}");
        // And a command refuses it before starting.
        let out = tmp.path().join("o");
        let e = fails(
            &[
                "detect",
                "--input",
                "x.pcd",
                "--config",
                p,
                "--out",
                out.to_str().unwrap(),
            ],
            1,
        );
        assert!(e.contains(field), "{text}: {e}");
    }
}

#[test]
fn os_errors_are_printed_once() {
    let e = fails(
        &["detect", "--input", "/no/such/scan.pcd", "--out", "/tmp/x"],
        1,
    );
    assert_eq!(e.matches("os error 2").count(), 1, "{e}");
}

/// A capture whose every datagram is rejected: 2368 data packets of the wrong length, and
/// position packets on 8308 whose GPRMC has status V (no fix).
fn rejected_capture(path: &std::path::Path) {
    use lidartrack::sensor::pcap::PcapWriter;
    use std::net::{Ipv4Addr, SocketAddrV4};
    let src = SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 201), 2368);
    let data = SocketAddrV4::new(Ipv4Addr::BROADCAST, 2368);
    let gps = SocketAddrV4::new(Ipv4Addr::BROADCAST, 8308);
    let mut w = PcapWriter::new(Vec::new(), "mem").unwrap();
    let mut pos = vec![0u8; 512];
    let nmea = b"$GPRMC,120000,V,4807.038,N,01131.000,E,0.0,0.0,010120,,*00";
    pos[206..206 + nmea.len()].copy_from_slice(nmea);
    for i in 0..5 {
        w.write_udp(i as f64 * 0.1, src, data, &[0u8; 100]).unwrap();
        w.write_udp(i as f64 * 0.1 + 0.05, src, gps, &pos).unwrap();
    }
    std::fs::write(path, w.finish().unwrap()).unwrap();
}

#[test]
fn inputs_of_which_nothing_is_usable_exit_1_with_the_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = tmp.path().join("bad.pcap");
    rejected_capture(&cap);
    let out = tmp.path().join("conv");
    let e = fails(
        &[
            "convert",
            cap.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert!(
        e.contains("no scan could be decoded") && e.contains("5 "),
        "{e}"
    );
    // Status-V sentences are not fixes.
    assert!(
        e.contains("GPS fixes: 0 (5 position packets without a valid fix)"),
        "{e}"
    );
    let out = tmp.path().join("run");
    let e = fails(
        &[
            "run",
            "--input",
            cap.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert!(e.contains("0 frames") && e.contains("5 "), "{e}");

    // A folder of one unreadable scan: exit 1, and the file and the reason are named.
    let dir = tmp.path().join("scans");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(
        dir.join("000.pcd"),
        "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1000000000\nDATA binary\n",
    )
    .unwrap();
    let out = tmp.path().join("run2");
    let e = fails(
        &[
            "run",
            "--input",
            dir.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        1,
    );
    assert!(
        e.contains("000.pcd") && e.contains("POINTS 1000000000"),
        "{e}"
    );
    assert!(e.contains("1 unreadable scan file"), "{e}");
}

#[test]
fn non_finite_thresholds_and_units_are_usage_errors() {
    for flag in ["--min-score", "--birth-min-score", "--min-confidence"] {
        for v in ["NaN", "inf", "-inf"] {
            let arg = format!("{flag}={v}");
            let e = fails(&["kitti", "--data", "d", "--out", "o", &arg], 2);
            assert!(e.contains(flag) && e.contains("finite"), "{arg}: {e}");
        }
    }
    // A negative score stays a valid threshold (PointRCNN scores are logits).
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    let e = fails(
        &[
            "kitti",
            "--data",
            "/nonexistent-kitti",
            "--seq",
            "all",
            "--class",
            "Car",
            "--out",
            out,
            "--min-score=-1",
        ],
        1,
    );
    assert!(e.contains("/nonexistent-kitti"), "{e}");
    for cmd in ["learn", "separation"] {
        for v in ["0", "-1", "NaN", "inf"] {
            let arg = format!("--unit-m={v}");
            let mut args = vec!["features", cmd, "--segments", "s", &arg];
            if cmd == "learn" {
                args.extend(["--out", "o.toml"]);
            }
            let e = fails(&args, 2);
            assert!(e.contains("--unit-m"), "{cmd} {arg}: {e}");
        }
    }
}

/// `simulate --print` of a built-in with one line changed, written to `dir/name`.
fn scenario_with(dir: &std::path::Path, name: &str, from: &str, to: &str) -> String {
    let out = lidartrack(&["simulate", "--scenario", "behind-pole", "--print"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains(from), "{from} not in the printed scenario");
    let path = dir.join(name);
    std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn simulate_refuses_endless_runs_and_writes_no_empty_gps_file() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("sim");
    let out = out.to_str().unwrap();
    // duration_s = 1e12 would write until the disk is full.
    let long = scenario_with(
        tmp.path(),
        "long.toml",
        "duration_s = 11.0",
        "duration_s = 1e12",
    );
    let e = fails(&["simulate", "--scenario", &long, "--out", out], 1);
    assert!(e.contains("long.toml") && e.contains("--max-frames"), "{e}");
    assert!(!std::path::Path::new(out).join("velodyne").exists());
    let e = fails(
        &[
            "simulate",
            "--scenario",
            "behind-pole",
            "--frames",
            "50",
            "--max-frames",
            "10",
            "--out",
            out,
        ],
        1,
    );
    assert!(
        e.contains("50 frames") && e.contains("--max-frames 10"),
        "{e}"
    );
    // A negative GPS rate is refused naming the file and the field.
    let neg = scenario_with(tmp.path(), "neg.toml", "rate_hz = 20.0", "rate_hz = -1.0");
    let e = fails(
        &[
            "simulate",
            "--scenario",
            &neg,
            "--frames",
            "2",
            "--out",
            out,
        ],
        1,
    );
    assert!(
        e.contains("neg.toml") && e.contains("gps") && e.contains("rate"),
        "{e}"
    );
    // GPS off: no poses_gps.csv, and the folder reads back with no GPS poses.
    let off = scenario_with(tmp.path(), "off.toml", "rate_hz = 20.0", "rate_hz = 0.0");
    let st = lidartrack(&[
        "simulate",
        "--scenario",
        &off,
        "--frames",
        "3",
        "--out",
        out,
    ]);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(!std::path::Path::new(out).join("poses_gps.csv").exists());
    let folder = lidartrack::sim::read_folder(std::path::Path::new(out)).unwrap();
    assert!(folder.gps_poses.is_empty());
    assert_eq!(folder.true_poses.len(), 3);
}

/// A FIFO blocks whoever opens it until a writer comes, so every reader must refuse it before
/// opening: the input sniffer of `run`, scenario files, a bag's metadata.yaml and a simulation
/// folder's files.
#[test]
fn fifos_are_refused_not_waited_on() {
    let tmp = tempfile::tempdir().unwrap();
    let mkfifo = |p: &std::path::Path| {
        let ok = Command::new("mkfifo").arg(p).status().expect("mkfifo runs");
        assert!(ok.success(), "mkfifo {}", p.display());
    };
    let limit = std::time::Duration::from_secs(30);
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();

    let cap = tmp.path().join("cap.pcap");
    mkfifo(&cap);
    let cap = cap.to_str().unwrap();
    let e = fails_within(&["run", "--input", cap, "--out", out], 1, limit);
    assert!(e.contains(cap) && e.contains("not a regular file"), "{e}");

    let scenario = tmp.path().join("scene.toml");
    mkfifo(&scenario);
    let scenario = scenario.to_str().unwrap();
    let e = fails_within(
        &["simulate", "--scenario", scenario, "--out", out],
        1,
        limit,
    );
    assert!(
        e.contains(scenario) && e.contains("not a regular file"),
        "{e}"
    );

    let bag = tmp.path().join("bag");
    std::fs::create_dir(&bag).unwrap();
    mkfifo(&bag.join("metadata.yaml"));
    let e = fails_within(
        &["run", "--input", bag.to_str().unwrap(), "--out", out],
        1,
        limit,
    );
    assert!(
        e.contains("metadata.yaml") && e.contains("not a regular file"),
        "{e}"
    );

    // A simulation folder whose ground truth is a FIFO.
    let sim = tmp.path().join("sim");
    let sim_s = sim.to_str().unwrap();
    let status = lidartrack(&[
        "simulate",
        "--scenario",
        "paper-crossing",
        "--frames",
        "3",
        "--out",
        sim_s,
    ]);
    assert!(status.status.success(), "{status:?}");
    let gt = sim.join("ground_truth.csv");
    assert!(gt.exists(), "simulate writes ground_truth.csv");
    std::fs::remove_file(&gt).unwrap();
    mkfifo(&gt);
    let e = fails_within(&["run", "--input", sim_s, "--out", out], 1, limit);
    assert!(
        e.contains("ground_truth.csv") && e.contains("not a regular file"),
        "{e}"
    );
}

/// More cases of the sweep: an empty or foreign file named `.pcap` is told what is wrong with
/// it (not "not a supported input"); `eval` with a ground truth of no rows is an error, not a
/// table of NaN with exit 0; `simulate --frames 0` is a usage error, not an empty folder that
/// `run` then refuses.
#[test]
fn empty_captures_empty_truth_and_zero_frames_are_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    let empty = tmp.path().join("empty.pcap");
    std::fs::write(&empty, b"").unwrap();
    let e = fails(
        &["run", "--input", empty.to_str().unwrap(), "--out", out],
        1,
    );
    assert!(e.contains("empty.pcap: byte 0: empty file"), "{e}");
    let text = tmp.path().join("notes.pcapng");
    std::fs::write(&text, b"hello, not a capture\n").unwrap();
    let e = fails(&["run", "--input", text.to_str().unwrap(), "--out", out], 1);
    assert!(
        e.contains("notes.pcapng: byte 0") && e.contains("not a pcap"),
        "{e}"
    );

    let header = tmp.path().join("gt.csv");
    std::fs::write(&header, "frame,id,x,y\n").unwrap();
    let h = header.to_str().unwrap();
    let e = fails(&["eval", "--gt", h, "--tracks", h], 1);
    assert!(e.contains("gt.csv: no ground-truth rows"), "{e}");

    let e = fails(&["simulate", "--frames", "0", "--out", out], 2);
    assert!(e.contains("--frames"), "{e}");
}
