//! `lidartrack run` end to end on the inputs and outputs it supports, without outside data:
//! - `run --mcap` on a simulated folder, read back by the Python `mcap` package;
//! - `simulate --pcap`: the decoded packets agree with the simulated points within the 2 mm
//!   distance quantisation and half a firing column of azimuth, and `run --input` the capture
//!   gives tracks;
//! - a live replay over loopback (`replay --to 127.0.0.1:P` into `run --udp 127.0.0.1:P`) gives
//!   the same tracks as reading the file, or counts the packets it lost.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common as testing;
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource};
use lidartrack::sensor::velodyne::DecodeOptions;
use lidartrack::source::ScanSource;

pub(super) const FRAMES: usize = 20;

pub(super) fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
}

pub(super) fn ok(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{:?}: {}",
        cmd,
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr)
}

/// A 20-frame simulation folder and its pcap.
pub(super) fn simulate(dir: &Path) -> (PathBuf, PathBuf) {
    let sim = dir.join("sim");
    let pcap = dir.join("sim.pcap");
    let log = ok(bin()
        .args(["simulate", "--frames", &FRAMES.to_string(), "--out"])
        .arg(&sim)
        .arg("--pcap")
        .arg(&pcap));
    assert!(log.contains("0 points not encodable"), "{log}");
    (sim, pcap)
}

/// `(frame, id, x, y)` of every row of a tracks.csv.
pub(super) fn track_rows(path: &Path) -> Vec<(usize, u64, f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn run_mcap_on_a_simulated_folder_reads_back_in_python() {
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    ok(bin()
        .args(["simulate", "--frames", &FRAMES.to_string(), "--out"])
        .arg(&sim));
    let mcap = tmp.path().join("out.mcap");
    let out = tmp.path().join("run");
    let log = ok(bin()
        .args(["run", "--input"])
        .arg(&sim)
        .arg("--out")
        .arg(&out)
        .arg("--mcap")
        .arg(&mcap));
    assert!(
        log.contains("20 point clouds, 20 scene updates, 40 transforms"),
        "{log}"
    );
    let rows = track_rows(&out.join("tracks.csv"));
    assert!(!rows.is_empty(), "no confirmed tracks");

    let Some(py) = testing::python("run_mcap") else {
        return;
    };
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/py/mcap_readback.py");
    let o = Command::new(py).arg(script).arg(&mcap).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for (topic, schema, n) in [
        ("/lidartrack/points", "foxglove.PointCloud", FRAMES),
        ("/lidartrack/tracks", "foxglove.SceneUpdate", FRAMES),
        ("/tf", "foxglove.FrameTransform", 2 * FRAMES),
    ] {
        assert_eq!(v["channels"][topic]["schema"], schema, "{topic}");
        assert_eq!(v["channels"][topic]["count"], n, "{topic}");
        assert_eq!(v["decoded_counts"][topic], n, "{topic}");
    }
    // Every simulated point is in its frame's cloud, and segments are labelled.
    let frames_csv = std::fs::read_to_string(sim.join("frames.csv")).unwrap();
    let sim_points: Vec<u64> = frames_csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    let clouds = v["clouds"].as_array().unwrap();
    assert_eq!(clouds.len(), FRAMES);
    let mut labelled = 0;
    for (c, &n) in clouds.iter().zip(&sim_points) {
        assert_eq!(c["points"], n);
        labelled += c["segments"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|s| s.as_i64().unwrap() >= 0)
            .count();
    }
    assert!(labelled > 0, "no point carries a segment label");
    // One box entity per confirmed track row of the frame.
    let scenes = v["scenes"].as_array().unwrap();
    for (frame, s) in scenes.iter().enumerate() {
        let want = rows.iter().filter(|r| r.0 == frame).count();
        assert_eq!(
            s["entities"].as_array().unwrap().len(),
            want,
            "frame {frame}"
        );
    }
}

#[test]
fn simulated_pcap_decodes_to_the_simulated_points_and_tracks() {
    let tmp = tempfile::tempdir().unwrap();
    let (sim, pcap) = simulate(tmp.path());
    let folder = lidartrack::sim::read_folder(&sim).unwrap();
    let rate_hz = folder.scenario.sensor.rotation_hz;

    // The encoder lays the scans out as consecutive revolutions of whole 46.08 µs firing
    // columns (docs/method.md §3.4), so a decoded point's time says which simulated frame it came from.
    let block_s = 46.08e-6;
    let n_cols = (1.0 / (rate_hz * block_s)).round();
    let period_s = n_cols * block_s;
    let step_rad = std::f64::consts::TAU / n_cols;
    let tau = std::f64::consts::TAU;

    // Simulated points by (frame, ring), sorted by azimuth [0, 2π): (azimuth, range).
    let mut sim_pts: Vec<Vec<Vec<(f64, f64)>>> = vec![vec![Vec::new(); 32]; FRAMES];
    let mut n_sim = 0;
    for (k, rings) in sim_pts.iter_mut().enumerate() {
        let (points, _, _) = folder.read_frame(k).unwrap();
        for p in points {
            let (x, y, z) = (p.x as f64, p.y as f64, p.z as f64);
            let az = y.atan2(x).rem_euclid(tau);
            rings[p.ring as usize].push((az, (x * x + y * y + z * z).sqrt()));
            n_sim += 1;
        }
        for r in rings.iter_mut() {
            r.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
    }

    let mut src =
        CaptureSource::open(&pcap, DecodeOptions::default(), CaptureFilter::default()).unwrap();
    let mut n_dec = 0;
    let (mut worst_az, mut worst_r) = (0.0f64, 0.0f64);
    while let Some(scan) = src.next_scan() {
        let scan = scan.unwrap();
        for p in &scan.points {
            let t = scan.timestamp_s + p.time_offset_s as f64;
            let pos = t / period_s;
            // A point fired within a column of a revolution's end may belong to either side.
            let edge = block_s / period_s;
            let k0 = pos.floor() as i64;
            let mut frames = vec![k0];
            if pos - (k0 as f64) < edge {
                frames.push(k0 - 1);
            }
            if pos - (k0 as f64) > 1.0 - edge {
                frames.push(k0 + 1);
            }
            let az = (p.azimuth_rad as f64).rem_euclid(tau);
            // Among the ring's points within the azimuth tolerance, the one nearest in range
            // (a ring has about one simulated point per column, so there are one or two).
            let tol = step_rad / 2.0 + 0.0002;
            let best = frames
                .iter()
                .filter(|&&k| (0..FRAMES as i64).contains(&k))
                .flat_map(|&k| {
                    let cands = &sim_pts[k as usize][p.ring as usize];
                    let i = cands.partition_point(|c| c.0 < az);
                    let n = cands.len();
                    (0..4).filter_map(move |o| cands.get((i + n + o).wrapping_sub(2) % n.max(1)))
                })
                .map(|c| {
                    let d = (c.0 - az).abs();
                    (d.min(tau - d), (c.1 - p.range_m as f64).abs())
                })
                .filter(|c| c.0 <= tol)
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("a simulated point on this ring within the azimuth tolerance");
            worst_az = worst_az.max(best.0);
            worst_r = worst_r.max(best.1);
            n_dec += 1;
        }
    }
    assert_eq!(src.skipped().total(), 0, "{}", src.skipped());
    assert_eq!(n_dec, n_sim, "decoded vs simulated point count");
    assert!(
        worst_az <= step_rad / 2.0 + 0.0002,
        "azimuth off by {worst_az} rad"
    );
    assert!(worst_r <= 0.001 + 1e-4, "range off by {worst_r} m");

    let out = tmp.path().join("run");
    ok(bin()
        .args(["run", "--input"])
        .arg(&pcap)
        .arg("--poses")
        .arg(sim.join("poses_gps.csv"))
        .arg("--out")
        .arg(&out));
    let rows = track_rows(&out.join("tracks.csv"));
    assert!(!rows.is_empty(), "no confirmed tracks from the capture");
}

/// A free loopback port (released just before the run binds it).
/// A live `run` started with its stderr read on a thread (so a full pipe never blocks it),
/// told when it says it listens on UDP.
pub(super) struct LiveRun {
    pub child: std::process::Child,
    pub stderr: std::thread::JoinHandle<String>,
    listening: std::sync::mpsc::Receiver<()>,
}

impl LiveRun {
    /// Spawns `cmd` (a `run --udp …`), stdout and stderr piped.
    pub fn spawn(cmd: &mut Command) -> Self {
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let (tx, listening) = std::sync::mpsc::channel();
        let stderr = child.stderr.take().unwrap();
        let stderr = std::thread::spawn(move || {
            let mut all = String::new();
            for line in BufReader::new(stderr).lines().map_while(|l| l.ok()) {
                if line.contains("listening on udp") {
                    let _ = tx.send(());
                }
                all.push_str(&line);
                all.push('\n');
            }
            all
        });
        Self {
            child,
            stderr,
            listening,
        }
    }

    /// Waits until the run listens; `Err(its stderr)`, after stopping it, when it did not
    /// within 30 s (a port taken meanwhile says "in use").
    pub fn wait_listening(&mut self) -> Result<(), String> {
        if self.listening.recv_timeout(Duration::from_secs(30)).is_ok() {
            return Ok(());
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        Err(
            std::mem::replace(&mut self.stderr, std::thread::spawn(String::new))
                .join()
                .unwrap_or_default(),
        )
    }

    /// Waits (up to `limit`) for the run to end; its status, stdout and stderr.
    pub fn finish(mut self, limit: Duration) -> (std::process::ExitStatus, String, String) {
        let started = Instant::now();
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if started.elapsed() > limit {
                self.child.kill().unwrap();
                panic!("run did not end within {limit:?}");
            }
            std::thread::sleep(Duration::from_millis(50));
        };
        let mut stdout = String::new();
        std::io::Read::read_to_string(&mut self.child.stdout.take().unwrap(), &mut stdout).unwrap();
        (status, stdout, self.stderr.join().unwrap())
    }
}

pub(super) fn free_port() -> u16 {
    free_ports::<1>()[0]
}

/// `N` distinct free loopback ports: all held at once while they are chosen, so two calls
/// cannot return the same port the way two `free_port()` calls in a row can.
pub(super) fn free_ports<const N: usize>() -> [u16; N] {
    let sockets: Vec<std::net::UdpSocket> = (0..N)
        .map(|_| std::net::UdpSocket::bind("127.0.0.1:0").unwrap())
        .collect();
    let mut ports = [0u16; N];
    for (p, s) in ports.iter_mut().zip(&sockets) {
        *p = s.local_addr().unwrap().port();
    }
    ports
}

/// Starts `run` with `run_args` (a live input) writing to `out`, waits until it listens,
/// replays `pcap` with `replay_args` at the recorded rate, waits for the run's idle timeout
/// and returns its stdout and stderr (panics if it fails).
fn run_live(run_args: &[&str], out: &Path, pcap: &Path, replay_args: &[&str]) -> (String, String) {
    try_run_live(run_args, out, pcap, replay_args)
        .unwrap_or_else(|stderr| panic!("run did not start listening: {stderr}"))
}

/// [`run_live`], but `Err(stderr)` when the run could not bind its ports because another
/// process took them between `free_ports` and the run (the caller may pick others).
fn try_run_live(
    run_args: &[&str],
    out: &Path,
    pcap: &Path,
    replay_args: &[&str],
) -> Result<(String, String), String> {
    let mut run = LiveRun::spawn(
        bin()
            .arg("run")
            .args(run_args)
            .args(["--idle-timeout", "3", "--out"])
            .arg(out),
    );
    if let Err(stderr) = run.wait_listening() {
        if stderr.contains("in use") {
            return Err(stderr);
        }
        panic!("run did not start listening: {stderr}");
    }
    ok(bin()
        .arg("replay")
        .arg(pcap)
        .args(replay_args)
        .args(["--rate", "1"]));
    let (status, stdout, stderr) = run.finish(Duration::from_secs(60));
    assert!(status.success(), "{stdout}\n{stderr}");
    Ok((stdout, stderr))
}

#[test]
fn live_replay_over_loopback_tracks_like_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    let (_sim, pcap) = simulate(tmp.path());

    let file_out = tmp.path().join("file");
    ok(bin()
        .args(["run", "--input"])
        .arg(&pcap)
        .arg("--out")
        .arg(&file_out));

    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let live_out = tmp.path().join("live");
    let (stdout, _) = run_live(&["--udp", &addr], &live_out, &pcap, &["--to", &addr]);
    if stdout.contains("lost packet") {
        // The loaded machine dropped datagrams: they must have been counted, not fatal.
        eprintln!("live replay lost packets (counted): {stdout}");
        return;
    }
    let file = track_rows(&file_out.join("tracks.csv"));
    let live = track_rows(&live_out.join("tracks.csv"));
    assert!(!file.is_empty());
    assert_eq!(file.len(), live.len(), "{stdout}");
    for (a, b) in file.iter().zip(&live) {
        assert_eq!((a.0, a.1), (b.0, b.1));
        assert!(
            (a.2 - b.2).abs() < 1e-3 && (a.3 - b.3).abs() < 1e-3,
            "{a:?} {b:?}"
        );
    }
}

/// The real HDL-32E drive (14.8 m/s) with its GPS: replayed live with its position packets on a
/// second port (`run --gps-udp`), the ego poses come from the fixes received so far, dead-
/// reckoned from the last one by its speed, course and turn rate; reading the file, every scan
/// lies after the capture's second (last) fix, dead-reckoned from it. Until the second fix
/// arrives (1.85 s late) the live run knows only the first fix's course, 2.4° off the file's
/// heading at those scans, which moves objects 30–36 m away by up to 1.5 m; so the tracks must
/// agree within 2 m (holding the stale fix instead would put them about 14 m off).
#[test]
fn live_gps_poses_track_within_two_metres_of_the_file() {
    let Some(pcap) = crate::common::data_file("live_gps", "velodyne/hdl32e_drive.pcap") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let file_out = tmp.path().join("file");
    let log = ok(bin()
        .args(["run", "--input"])
        .arg(&pcap)
        .arg("--out")
        .arg(&file_out));
    assert!(log.contains("GPRMC fixes of the capture"), "{log}");
    let live_out = tmp.path().join("live");
    let mut attempt = 0;
    let (stdout, stderr) = loop {
        let [data_port, gps_port] = free_ports::<2>();
        let (data, gps) = (
            format!("127.0.0.1:{data_port}"),
            format!("127.0.0.1:{gps_port}"),
        );
        match try_run_live(
            &["--udp", &data, "--gps-udp", &gps],
            &live_out,
            &pcap,
            &["--to", &data, "--gps-to", &gps],
        ) {
            Ok(r) => break r,
            Err(e) if attempt < 3 => {
                eprintln!("ports taken, trying others: {e}");
                attempt += 1;
            }
            Err(e) => panic!("run did not start listening: {e}"),
        }
    };
    assert!(stderr.contains("position packets on udp"), "{stderr}");
    if stdout.contains("lost packet") || stdout.contains("before the first GPS fix") {
        // Datagrams dropped or late on a loaded machine: counted, not fatal; nothing to compare.
        eprintln!("live GPS replay was not lossless (counted): {stdout}");
        return;
    }
    let file = track_rows(&file_out.join("tracks.csv"));
    let live = track_rows(&live_out.join("tracks.csv"));
    assert!(!live.is_empty(), "{stdout}");
    let mut matched = 0;
    // Track ids are labels: a pose a few decimetres off may number tracks differently, so each
    // live row is compared with the nearest file row of its frame.
    for b in &live {
        let (d, a) = file
            .iter()
            .filter(|a| a.0 == b.0)
            .map(|a| ((a.2 - b.2).hypot(a.3 - b.3), a))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap_or_else(|| panic!("live track row {b:?} has no file row of its frame"));
        assert!(d < 2.0, "live {b:?} vs file {a:?}: {d} m");
        matched += 1;
    }
    assert!(
        2 * matched >= file.len(),
        "{matched} of {} file rows",
        file.len()
    );
}
