//! Ego poses that cannot be right (issue 32): three rows at the same time at different places,
//! x = 1e300, yaw = 1e300. Refused, naming the file and the line.

use super::{fails, s};

/// A folder of one small `.bin` scan.
fn scan_folder(root: &std::path::Path) -> std::path::PathBuf {
    let dir = root.join("scans");
    std::fs::create_dir(&dir).unwrap();
    let mut bytes = Vec::new();
    for i in 0..20 {
        for v in [5.0 + 0.1 * i as f32, 0.0, -1.0, 0.5] {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(dir.join("000000.bin"), bytes).unwrap();
    dir
}

#[test]
fn impossible_pose_rows_are_refused_with_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = scan_folder(tmp.path());
    let out = tmp.path().join("out");
    let cases = [
        (
            "t,x,y,yaw\n0,0,0,0\n0,1,0,0\n0,2,0,0\n",
            "line 3",
            "a second pose at time 0 s (line 2)",
        ),
        ("t,x,y,yaw\n0,0,0,0\n0.1,1e300,0,0\n", "line 3", "x = 1e300"),
        ("t,x,y,yaw\n0,0,0,1e300\n", "line 2", "yaw = 1e300"),
    ];
    for (i, (text, line, what)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("poses{i}.csv"));
        std::fs::write(&p, text).unwrap();
        let e = fails(
            &[
                "run",
                "--input",
                s(&dir),
                "--poses",
                s(&p),
                "--out",
                s(&out),
            ],
            1,
        );
        let at = format!("{}: {line}", s(&p));
        assert!(e.contains(&at) && e.contains(what), "{text}: {e}");
    }
}
