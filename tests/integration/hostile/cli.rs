//! Bad input through the command line: exit code and the message, checked against what the
//! input actually is.

use std::process::{Command, Output};

fn lidartrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
        .args(args)
        .output()
        .expect("lidartrack runs")
}

/// Runs a command that must fail with `code`, and returns its stderr.
fn fails(args: &[&str], code: i32) -> String {
    let out = lidartrack(args);
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    err
}

#[test]
fn devices_are_refused_not_read_forever() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let out = out.to_str().unwrap();
    let e = fails(&["detect", "--input", "/dev/zero", "--out", out], 1);
    assert!(e.contains("/dev/zero") && e.contains("not a regular file"), "{e}");
    let e = fails(&["bench", "detect", "--input", "/dev/zero", "--repeat", "1"], 1);
    assert!(e.contains("/dev/zero") && e.contains("not a regular file"), "{e}");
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
