//! A simulation folder whose ground truth has a (frame, id) twice (issue 32): refused where the
//! folder is read, naming `ground_truth.csv` and both lines.

use super::{fails, s, succeeds};

#[test]
fn a_duplicated_ground_truth_row_is_refused_naming_file_and_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let sim = tmp.path().join("sim");
    succeeds(&[
        "simulate",
        "--scenario",
        "behind-pole",
        "--frames",
        "2",
        "--out",
        s(&sim),
    ]);
    let truth = sim.join("ground_truth.csv");
    let text = std::fs::read_to_string(&truth).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    let second = lines[1];
    lines.insert(2, second);
    std::fs::write(&truth, lines.join("\n") + "\n").unwrap();
    let out = tmp.path().join("out");
    let e = fails(&["run", "--input", s(&sim), "--out", s(&out)], 1);
    assert!(
        e.contains(&format!("{}: line 3", s(&truth)))
            && e.contains("occurs twice (first on line 2)"),
        "{e}"
    );
}
