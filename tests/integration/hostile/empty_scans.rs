//! Point clouds that are empty in fact (issue 32): a 0-byte `.bin`, a PCD whose every point is
//! NaN or Inf. Alone they are refused; in a folder of scans they are skipped, named and counted
//! (as a truncated scan is, naming the file and the byte).

use super::{bin_points, fails, s, succeeds};

/// A PCD (ASCII) of the given `x y z` rows.
fn pcd(rows: &[&str]) -> String {
    format!(
        "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n\
         POINTS {n}\nDATA ascii\n{}\n",
        rows.join("\n"),
        n = rows.len()
    )
}

#[test]
fn detect_refuses_a_file_without_a_usable_point() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let empty = tmp.path().join("000000.bin");
    std::fs::write(&empty, []).unwrap();
    let e = fails(&["detect", "--input", s(&empty), "--out", s(&out)], 1);
    assert!(
        e.contains(s(&empty)) && e.contains("no usable point") && e.contains("no point record"),
        "{e}"
    );
    let nan = tmp.path().join("nan.pcd");
    std::fs::write(&nan, pcd(&["nan 1 1", "1 inf 1", "1 1 -inf"])).unwrap();
    let e = fails(&["detect", "--input", s(&nan), "--out", s(&out)], 1);
    assert!(
        e.contains(s(&nan)) && e.contains("all 3 records have a non-finite coordinate"),
        "{e}"
    );
    let e = fails(&["bench", "detect", "--input", s(&nan), "--repeat", "1"], 1);
    assert!(e.contains(s(&nan)) && e.contains("no usable point"), "{e}");
}

#[test]
fn run_skips_names_and_counts_empty_scans_of_a_folder() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("scans");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(dir.join("000000.bin"), bin_points(50)).unwrap();
    std::fs::write(dir.join("000001.bin"), []).unwrap();
    std::fs::write(dir.join("000002.bin"), bin_points(50)).unwrap();
    // A truncated scan is named too, with the byte where it breaks off.
    let mut cut = bin_points(3);
    cut.truncate(40);
    std::fs::write(dir.join("000003.bin"), cut).unwrap();
    let out = tmp.path().join("run");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains("warning")
            && stderr.contains("000001.bin")
            && stderr.contains("no usable point")
            && stderr.contains("file skipped"),
        "{stderr}"
    );
    assert!(
        stderr.contains("000003.bin: byte 32") && stderr.contains("truncated"),
        "{stderr}"
    );
    assert!(
        stdout.contains("2 frames") && stdout.contains("2 unreadable scan file"),
        "{stdout}"
    );
    // A folder of nothing but such files is an error, not an empty success.
    let nan = tmp.path().join("nan");
    std::fs::create_dir(&nan).unwrap();
    std::fs::write(nan.join("000.pcd"), pcd(&["nan nan nan"])).unwrap();
    let e = fails(&["run", "--input", s(&nan), "--out", s(&out)], 1);
    assert!(
        e.contains("000.pcd") && e.contains("all 1 records") && e.contains("0 frames"),
        "{e}"
    );
}
