//! `lidartrack eval` end to end: JSON keys and values, the table, errors and exit codes.

use std::process::Command;

use lidartrack::eval::{self, MetricsOptions};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lidartrack"))
}

fn write(path: &std::path::Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

#[test]
fn json_has_exactly_the_documented_keys_and_the_library_values() {
    let dir = tempfile::tempdir().unwrap();
    let (g, t) = (dir.path().join("gt.csv"), dir.path().join("tracks.csv"));
    write(
        &g,
        "frame,id,x,y,extra\n0,1,0,0,a\n1,1,1,0,b\n2,1,2,0,c\n0,2,5,5,d\n",
    );
    write(
        &t,
        "id,frame,x,y\n7,0,0.1,0\n7,1,1.2,0\n8,2,2.1,0\n9,1,30,30\n",
    );
    let out = bin()
        .args(["eval", "--gt"])
        .arg(&g)
        .arg("--tracks")
        .arg(&t)
        .args(["--max-dist", "0.5", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let obj = v.as_object().unwrap();
    for k in [
        "mota", "motp", "idf1", "idp", "idr", "idsw", "frag", "mt", "pt", "ml", "fp", "fn", "hota",
        "deta", "assa", "loca",
    ] {
        assert!(obj.contains_key(k), "missing {k}");
    }
    let gt = eval::csv::read_rows(&g).unwrap();
    let tr = eval::csv::read_rows(&t).unwrap();
    let m = eval::evaluate(
        &gt,
        &tr,
        &MetricsOptions {
            max_dist_m: 0.5,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(v["idsw"], 1);
    assert_eq!(v["fn"], 1);
    assert_eq!(v["fp"], 1);
    assert_eq!(v["fn"].as_u64(), Some(m.fn_));
    assert!((v["mota"].as_f64().unwrap() - m.mota).abs() < 1e-12);
    assert!((v["hota"].as_f64().unwrap() - m.hota).abs() < 1e-12);
    // 4 GT, TP 3, FN 1, FP 1, IDSW 1: MOTA = 1 − 3/4.
    assert!((m.mota - 0.25).abs() < 1e-12);
}

#[test]
fn table_by_default() {
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("gt.csv");
    write(&g, "frame,id,x,y\n0,1,0,0\n1,1,1,0\n");
    let out = bin()
        .args(["eval", "--gt"])
        .arg(&g)
        .arg("--tracks")
        .arg(&g)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("MOTA") && text.contains("100.00 %") && text.contains("HOTA"),
        "{text}"
    );
}

#[test]
fn bad_input_names_file_and_line_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let (g, t) = (dir.path().join("gt.csv"), dir.path().join("bad.csv"));
    write(&g, "frame,id,x,y\n0,1,0,0\n");
    write(&t, "frame,id,x,y\n0,1,0,0\n1,1,nope,0\n");
    let out = bin()
        .args(["eval", "--gt"])
        .arg(&g)
        .arg("--tracks")
        .arg(&t)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.csv: line 3") && err.contains("`x`"),
        "{err}"
    );
    let out = bin()
        .args(["eval", "--gt"])
        .arg(dir.path().join("missing.csv"))
        .arg("--tracks")
        .arg(&t)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.csv"));
    let out = bin().args(["eval", "--gt"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}
