//! Live input under loss (issue 32, part 4): `run --udp` fed over loopback by `replay` that
//! drops 5 % of the data packets, that shuffles them within blocks of 8, and that stops and
//! starts again mid-capture from another socket. The run must go on, count what was lost,
//! put the reordered packets back in order, count the restart, and keep the identities of the
//! tracks that span it. The capture: the real HDL-32E drive (7 revolutions, 876 data packets),
//! so it needs `LIDARTRACK_TEST_DATA`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use super::inputs::{bin, free_port, ok, track_rows, LiveRun};

type Rows = Vec<(usize, u64, f64, f64)>;

/// What `run` said of its live input: received, lost, reordered, late, restarts.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Live {
    received: u64,
    lost: u64,
    reordered: u64,
    late: u64,
    restarts: u64,
}

fn live_stats(stdout: &str) -> Live {
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix("live input: "))
        .unwrap_or_else(|| panic!("no live input line: {stdout}"));
    let n: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter(|w| !w.is_empty())
        .map(|w| w.parse().unwrap())
        .collect();
    assert_eq!(n.len(), 5, "{line}");
    Live {
        received: n[0],
        lost: n[1],
        reordered: n[2],
        late: n[3],
        restarts: n[4],
    }
}

/// The capture's data packets dropped on purpose, as the replay reports them.
fn dropped(replay_log: &str) -> u64 {
    let rest = replay_log
        .split("dropped on purpose: ")
        .nth(1)
        .unwrap_or_else(|| panic!("{replay_log}"));
    rest.split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

/// Starts `run --udp` on a free loopback port, replays `pcap` once per entry of `replays`
/// (extra replay arguments), 0.3 s apart, and waits for the run's idle timeout. Returns the
/// run's stdout, its track rows and the replays' logs. Other ports when the one chosen was
/// taken meanwhile.
fn live(tmp: &Path, name: &str, pcap: &Path, replays: &[&[&str]]) -> (String, Rows, Vec<String>) {
    let out = tmp.join(name);
    for attempt in 0.. {
        let addr = format!("127.0.0.1:{}", free_port());
        let mut run = LiveRun::spawn(
            bin()
                .args(["run", "--udp", &addr, "--idle-timeout", "2", "--out"])
                .arg(&out),
        );
        if let Err(stderr) = run.wait_listening() {
            if stderr.contains("in use") && attempt < 3 {
                eprintln!("port taken, trying another: {stderr}");
                continue;
            }
            panic!("run did not start listening: {stderr}");
        }
        let mut logs = Vec::new();
        for (k, extra) in replays.iter().enumerate() {
            if k > 0 {
                std::thread::sleep(Duration::from_millis(300));
            }
            logs.push(ok(bin()
                .arg("replay")
                .arg(pcap)
                .args(["--to", &addr, "--rate", "1"])
                .args(*extra)));
        }
        let (status, stdout, stderr) = run.finish(Duration::from_secs(30));
        assert!(status.success(), "{stdout}\n{stderr}");
        let rows = track_rows(&out.join("tracks.csv"));
        return (stdout, rows, logs);
    }
    unreachable!()
}

fn capture() -> Option<PathBuf> {
    crate::common::data_file("live_loss", "velodyne/hdl32e_drive.pcap")
}

/// Data packets of the capture.
const PACKETS: u64 = 876;

#[test]
fn live_run_under_loss_reordering_and_a_sender_restart() {
    let Some(pcap) = capture() else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();

    // Without faults: the reference.
    let (stdout, clean, _) = live(tmp.path(), "clean", &pcap, &[&[]]);
    let c = live_stats(&stdout);
    assert!(!clean.is_empty(), "{stdout}");
    assert_eq!(c.reordered + c.late + c.restarts, 0, "{stdout}");
    // Loopback on a loaded machine may lose datagrams of its own: counted, like any loss.
    let machine_lost = c.lost;
    if machine_lost > 0 {
        eprintln!("the machine dropped {machine_lost} datagrams of the clean replay");
    }

    // 5 % dropped: every drop inside the stream is counted lost (one at the very end cannot
    // be seen: nothing comes after it); the run completes with tracks.
    let (stdout, rows, logs) = live(
        tmp.path(),
        "drop",
        &pcap,
        &[&["--drop-fraction", "0.05", "--seed", "7"]],
    );
    let d = live_stats(&stdout);
    let sent_dropped = dropped(&logs[0]);
    assert!(
        (PACKETS / 40..=PACKETS / 10).contains(&sent_dropped),
        "{}",
        logs[0]
    );
    assert!(
        d.lost + 2 >= sent_dropped && d.lost <= sent_dropped + PACKETS / 50,
        "dropped {sent_dropped}, counted lost {}: {stdout}",
        d.lost
    );
    assert!(d.received <= PACKETS - sent_dropped, "{stdout}");
    assert!(stdout.contains("lost packet (timestamp gap)"), "{stdout}");
    assert!(!rows.is_empty(), "no tracks under 5 % loss: {stdout}");

    // Shuffled within blocks of 8: put back in order, nothing lost or late, and the same
    // tracks as the clean run.
    let (stdout, rows, logs) = live(
        tmp.path(),
        "reorder",
        &pcap,
        &[&["--reorder-window", "8", "--seed", "7"]],
    );
    let r = live_stats(&stdout);
    assert!(r.reordered > 100, "{stdout}\n{}", logs[0]);
    assert_eq!(r.restarts, 0, "{stdout}");
    // Late only if the sender stalled over a 0.1 s poll inside a block (a loaded machine).
    assert!(r.late <= 8, "{stdout}");
    if r.lost == 0 && r.late == 0 && machine_lost == 0 {
        assert_eq!(rows.len(), clean.len(), "{stdout}");
        for (a, b) in clean.iter().zip(&rows) {
            assert_eq!((a.0, a.1), (b.0, b.1));
            assert!(
                (a.2 - b.2).abs() < 1e-3 && (a.3 - b.3).abs() < 1e-3,
                "{a:?} {b:?}"
            );
        }
    } else {
        eprintln!("datagrams lost on the machine: reordered run not compared row by row");
    }

    // The sender stops after packet 450 (mid-revolution 3) and, 0.3 s later, a new one (another
    // socket) starts at packet 460: one restart, 10 packets lost, and the tracks that span it
    // keep their ids.
    let (stdout, rows, _) = live(
        tmp.path(),
        "restart",
        &pcap,
        &[&["--packets", "450"], &["--from-packet", "460"]],
    );
    let s = live_stats(&stdout);
    assert_eq!(s.restarts, 1, "{stdout}");
    assert!(s.lost >= 10 && s.lost <= 10 + PACKETS / 50, "{stdout}");
    assert_eq!(s.late, 0, "{stdout}");
    let frames = |rows: &Rows, id: u64| -> Vec<usize> {
        rows.iter().filter(|r| r.1 == id).map(|r| r.0).collect()
    };
    let (first, last) = (
        clean.iter().map(|r| r.0).min().unwrap(),
        clean.iter().map(|r| r.0).max().unwrap(),
    );
    // The clean run's tracks from its first frame with tracks to its last (across the
    // restart's place in the capture): each is in the restart run under the same id, in
    // both frames, within half a metre.
    let spanning: Vec<u64> = {
        let mut ids: Vec<u64> = clean.iter().map(|r| r.1).collect();
        ids.dedup();
        ids.sort_unstable();
        ids.dedup();
        ids.into_iter()
            .filter(|&id| {
                let f = frames(&clean, id);
                f.contains(&first) && f.contains(&last)
            })
            .collect()
    };
    assert!(!spanning.is_empty(), "no clean track spans the capture");
    let at = |rows: &Rows, frame: usize, id: u64| {
        rows.iter()
            .find(|r| r.0 == frame && r.1 == id)
            .map(|r| (r.2, r.3))
    };
    for &id in &spanning {
        for frame in [first, last] {
            let a = at(&clean, frame, id).unwrap();
            let b = at(&rows, frame, id).unwrap_or_else(|| {
                panic!("track {id} of the clean run is not in frame {frame} after the restart: {rows:?}")
            });
            assert!(
                (a.0 - b.0).hypot(a.1 - b.1) < 0.5,
                "track {id}, frame {frame}: {a:?} vs {b:?}"
            );
        }
    }
}
