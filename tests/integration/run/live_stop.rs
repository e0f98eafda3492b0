//! A live run that waits for Ctrl-C (`run --udp … --idle-timeout 0`) ends cleanly on SIGINT and
//! on SIGTERM while the sensor is quiet (issue 16: the stop flag was checked only between
//! packets, so once they stopped `run` never ended and a SIGTERM lost everything). The
//! expectation is independent of the live path: the same capture read as a file.

use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::time::{Duration, Instant};

use super::inputs::{bin, free_port, ok, simulate, track_rows, LiveRun};

/// Replays a simulated capture into `run --udp --idle-timeout 0`, waits until the sensor has
/// been quiet for a second, sends `signal` and checks that `run` exits 0 within a few seconds
/// having written the same tracks as the file run.
fn stops_cleanly_on(signal: libc::c_int) {
    let tmp = tempfile::tempdir().unwrap();
    let (_sim, pcap) = simulate(tmp.path());
    let file_out = tmp.path().join("file");
    ok(bin()
        .args(["run", "--input"])
        .arg(&pcap)
        .arg("--out")
        .arg(&file_out));

    let addr = format!("127.0.0.1:{}", free_port());
    let live_out = tmp.path().join("live");
    let mut run = LiveRun::spawn(
        bin()
            .args(["run", "--udp", &addr, "--idle-timeout", "0", "--out"])
            .arg(&live_out),
    );
    run.wait_listening()
        .unwrap_or_else(|e| panic!("run did not start listening: {e}"));
    ok(bin()
        .arg("replay")
        .arg(&pcap)
        .args(["--to", &addr, "--rate", "1"]));
    // The sensor is now quiet: `run` is blocked waiting for packets that never come.
    std::thread::sleep(Duration::from_secs(1));
    assert!(
        run.child.try_wait().unwrap().is_none(),
        "run ended by itself with --idle-timeout 0"
    );
    let pid = libc::pid_t::try_from(run.child.id()).unwrap();
    // SAFETY: kill(2) on the child this test spawned and has not yet reaped.
    assert_eq!(unsafe { libc::kill(pid, signal) }, 0);
    let (status, stdout, stderr) = run.finish(Duration::from_secs(10));
    assert!(status.success(), "exit {status}\n{stdout}\n{stderr}");
    assert!(
        stderr.contains("interrupted, wrote what was tracked"),
        "{stderr}"
    );
    assert!(stdout.contains("wrote"), "{stdout}");

    // Every output is there and whole: one JSON line per CSV row.
    let live = track_rows(&live_out.join("tracks.csv"));
    let jsonl = std::fs::read_to_string(live_out.join("tracks.jsonl")).unwrap();
    assert_eq!(jsonl.lines().count(), live.len());
    for l in jsonl.lines() {
        serde_json::from_str::<serde_json::Value>(l).unwrap();
    }
    if stdout.contains("lost packet") {
        // The loaded machine dropped datagrams: counted, not fatal; nothing to compare.
        eprintln!("live replay lost packets (counted): {stdout}");
        assert!(!live.is_empty(), "{stdout}");
        return;
    }
    // All the tracks up to the signal: the last revolution included, as at the idle timeout.
    let file = track_rows(&file_out.join("tracks.csv"));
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

#[test]
fn quiet_live_run_ends_cleanly_on_sigint() {
    stops_cleanly_on(libc::SIGINT);
}

#[test]
fn quiet_live_run_ends_cleanly_on_sigterm() {
    stops_cleanly_on(libc::SIGTERM);
}

/// Nothing ever arrives: the signal still ends the run, with empty but well-formed outputs.
#[test]
fn live_run_that_never_received_a_packet_ends_on_sigint() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("live");
    let addr = format!("127.0.0.1:{}", free_port());
    let mut child = bin()
        .args(["run", "--udp", &addr, "--idle-timeout", "0", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let listening = lines
        .by_ref()
        .map_while(|l| l.ok())
        .any(|l| l.contains("listening on udp"));
    assert!(listening);
    std::thread::sleep(Duration::from_millis(500));
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill(2) on the child this test spawned and has not yet reaped.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGINT) }, 0);
    let sent = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if sent.elapsed() > Duration::from_secs(10) {
            child.kill().unwrap();
            panic!("run did not end within 10 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let rest: Vec<String> = lines.map_while(|l| l.ok()).collect();
    assert!(status.success(), "exit {status}: {rest:?}");
    let csv = std::fs::read_to_string(out.join("tracks.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1, "a header only: {csv}");
}
