//! Hostile input (issue 16): bad files, devices, flags and configurations through the commands.
//! Each must end with a clear error naming what was wrong — never a crash, hang or silent pass.
//! Issue 32: inputs that used to be accepted with exit 0 and no word, one file per family.

use std::process::{Command, Output};

mod bags;
mod captures;
mod cli;
mod empty_scans;
mod folders;
mod kitti;
mod poses;
mod scenarios;
mod simulation;
mod training;

pub(crate) fn lidartrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args(args)
        .output()
        .expect("lidartrack runs")
}

/// Runs a command that must fail with `code` (within two minutes), and returns its stderr.
pub(crate) fn fails(args: &[&str], code: i32) -> String {
    fails_within(args, code, std::time::Duration::from_secs(120))
}

/// Runs a command that must fail with `code` within `limit`, and returns its stderr; a command
/// still running then (blocked on a FIFO, say) is killed and the test fails.
pub(crate) fn fails_within(args: &[&str], code: i32, limit: std::time::Duration) -> String {
    let mut child = Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("lidartrack starts");
    // Read stderr while waiting: a child filling the pipe would otherwise block until killed.
    let mut stderr = child.stderr.take().expect("piped stderr");
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).ok();
        text
    });
    let start = std::time::Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if start.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            panic!("{args:?} still running after {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let err = reader.join().expect("stderr reader");
    assert_eq!(status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

/// Runs a command that must succeed, and returns its stdout and stderr.
pub(crate) fn succeeds(args: &[&str]) -> (String, String) {
    let out = lidartrack(args);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?}: {stderr}");
    assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    (stdout, stderr)
}

/// A path as the `&str` a command line takes.
pub(crate) fn s(p: &std::path::Path) -> &str {
    p.to_str().expect("UTF-8 temp path")
}

/// `.bin` bytes of `n` points on a line in front of the sensor.
pub fn bin_points(n: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for i in 0..n {
        for v in [5.0 + 0.1 * i as f32, 0.0, -1.0, 0.5] {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    out
}
