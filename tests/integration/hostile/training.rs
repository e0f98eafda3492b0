//! Training data (issue 32): a segment CSV with `abc` or NaN in a coordinate is refused by
//! `features learn` and `features separation`, naming the file, line and column, instead of
//! counting the file as a segment.

use super::{fails, s};

#[test]
fn a_segment_csv_with_a_bad_coordinate_is_refused() {
    let header = "origin_x,origin_y,origin_z,relative_x,relative_y,relative_z,object\n";
    for bad in ["abc", "NaN", "inf"] {
        let tmp = tempfile::tempdir().unwrap();
        let class = tmp.path().join("Pedestrian");
        std::fs::create_dir(&class).unwrap();
        let csv = class.join("seg.csv");
        std::fs::write(
            &csv,
            format!("{header}1,2,3,0,0,0,1\n1,2,{bad},0,0,0,1\n2,2,3,0,0,0,1\n"),
        )
        .unwrap();
        let want = format!(
            "{}: line 3: column 3 ('{bad}') is not a finite number",
            s(&csv)
        );
        let out = tmp.path().join("c.toml");
        let e = fails(
            &[
                "features",
                "learn",
                "--segments",
                s(tmp.path()),
                "--out",
                s(&out),
            ],
            1,
        );
        assert!(e.contains(&want), "{bad}: {e}");
        assert!(!out.exists(), "{bad}: a config was written");
        let e = fails(&["features", "separation", "--segments", s(tmp.path())], 1);
        assert!(e.contains(&want), "{bad}: {e}");
    }
}
