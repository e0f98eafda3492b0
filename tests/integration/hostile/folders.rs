//! Folders of scans (issue 32): a directory named like a scan is named and counted; the frame
//! times come from `times.txt` when it is there, else from the file numbers, and a gap in the
//! numbering is warned about and counted. The run says which timing it used.

use super::{bin_points, fails, s, succeeds};

fn folder(root: &std::path::Path, numbers: &[&str]) -> std::path::PathBuf {
    let dir = root.join("scans");
    std::fs::create_dir(&dir).unwrap();
    for n in numbers {
        std::fs::write(dir.join(format!("{n}.bin")), bin_points(30)).unwrap();
    }
    dir
}

#[test]
fn a_directory_named_like_a_scan_is_named_and_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = folder(tmp.path(), &["000", "002"]);
    std::fs::create_dir(dir.join("001.pcd")).unwrap();
    let out = tmp.path().join("out");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains("001.pcd: a directory, named like a scan file; skipped"),
        "{stderr}"
    );
    assert!(
        stdout.contains("1 scan name that is not a regular file"),
        "{stdout}"
    );
    // A folder holding only such a directory is refused, and says why.
    let only = tmp.path().join("only");
    std::fs::create_dir_all(only.join("000.bin")).unwrap();
    let e = fails(&["run", "--input", s(&only), "--out", s(&out)], 1);
    assert!(e.contains("000.bin: a directory"), "{e}");
}

#[test]
fn a_gap_in_the_numbering_is_warned_about_and_does_not_shift_later_scans() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = folder(tmp.path(), &["000000", "000001", "000003"]);
    let out = tmp.path().join("out");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains("frame times: (scan number − 0) / 10 Hz"),
        "{stderr}"
    );
    assert!(
        stderr.contains("warning")
            && stderr
                .contains("scan numbering jumps from 000001.bin to 000003.bin: 1 scan missing"),
        "{stderr}"
    );
    assert!(
        stdout.contains("3 frames")
            && stdout.contains("1 missing scan (gap in the file numbering)"),
        "{stdout}"
    );
}

#[test]
fn stamps_in_the_file_names_time_the_scans_and_a_gap_is_warned_about() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = folder(
        tmp.path(),
        &[
            "1355263364.100000000",
            "1355263364.200000000",
            "1355263364.300000000",
            "1355263364.500000000",
        ],
    );
    let out = tmp.path().join("out");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains("frame times: the stamps in the file names"),
        "{stderr}"
    );
    assert!(
        stderr.contains("warning")
            && stderr.contains("between 1355263364.300000000.bin and 1355263364.500000000.bin")
            && stderr.contains("about 1 scan missing"),
        "{stderr}"
    );
    assert!(stdout.contains("4 frames"), "{stdout}");
}

#[test]
fn times_txt_is_read_and_a_bad_one_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = folder(tmp.path(), &["000000", "000001", "000002"]);
    let out = tmp.path().join("out");
    let times = dir.join("times.txt");
    std::fs::write(&times, "0.0\n0.1036\n0.2073\n").unwrap();
    let (_, stderr) = succeeds(&["run", "--input", s(&dir), "--out", s(&out)]);
    assert!(
        stderr.contains(&format!("frame times: {} (by scan number)", s(&times))),
        "{stderr}"
    );
    for (text, want) in [
        ("0.0\n0.2\n0.1\n", "line 3"),
        ("0.0\nabc\n0.2\n", "line 2"),
        ("0.0\n0.1\n", "2 times, but there is scan number 2"),
    ] {
        std::fs::write(&times, text).unwrap();
        let e = fails(&["run", "--input", s(&dir), "--out", s(&out)], 1);
        assert!(e.contains(s(&times)) && e.contains(want), "{text}: {e}");
    }
}
