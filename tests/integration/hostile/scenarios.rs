//! Scenarios the simulator must refuse (issue 32), naming the file and the entry: an empty
//! `speeds_mps`, more speeds than path segments, a person 10^30 m tall, `duration_s = 0`.

use super::{fails, s};

const HEAD: &str = "name = 'bad'\nduration_s = 1.0\n";

#[test]
fn impossible_scenarios_are_refused_naming_file_and_entry() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let person = "[[person]]\nheight_m = 1.8\nwidth_m = 0.5\ndepth_m = 0.3\npath = [[5,0]]\n";
    let cases: [(String, &str); 5] = [
        (
            format!("{HEAD}[ego]\npath = [[0,0],[10,0]]\nspeeds_mps = []\n"),
            "speeds_mps = [] gives no speed",
        ),
        (
            format!("{HEAD}[ego]\npath = [[0,0],[10,0],[20,0]]\nspeeds_mps = [1,2,3,4,5]\n"),
            "5 speeds_mps for 2 path segments",
        ),
        (
            format!(
                "{HEAD}[ego]\npath = [[0,0]]\n{}",
                person.replace("1.8", "1e30")
            ),
            "height_m = 1e30 m is more than a person's 3 m",
        ),
        (
            format!(
                "{HEAD}[ego]\npath = [[0,0]]\n{}",
                person.replace("0.5", "40")
            ),
            "width_m = 40 m",
        ),
        (
            format!("name = 'bad'\nduration_s = 0\n[ego]\npath = [[0,0]]\n{person}"),
            "duration_s: must be positive, got 0 s",
        ),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let e = fails(
            &[
                "simulate",
                "--scenario",
                s(&p),
                "--frames",
                "3",
                "--out",
                s(&out),
            ],
            1,
        );
        assert!(e.contains(s(&p)) && e.contains(want), "{text}: {e}");
    }
}
