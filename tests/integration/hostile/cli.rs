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
