//! Recorded trajectories as simulated people: the CSV reader, the interpolation between
//! samples, and a scenario made from a small CSV, end to end through the ray caster.

use std::io::Write;

use lidartrack::dataset::trajectories::Trajectories;
use lidartrack::sim::scenario::{
    window_scenario, RecordedPath, VehiclePlan, WindowOptions, STOP_RADIUS_M,
};
use lidartrack::sim::{self, ObjectClass, Scenario, Scene};

#[test]
fn bad_rows_are_refused_with_file_and_line() {
    let cases = [
        ("t,id,x,y\n0,1,0,0\n0.4,1,abc,0\n", "line 3", "x 'abc'"),
        ("t,id,x,y\n0,1,0,0\n\n0.4,1.5,1,0\n", "line 4", "id '1.5'"),
        ("t,id,x,y\n0,1,0\n", "line 2", "3 fields"),
        ("t,id,x,y\n0,1,0,nan\n", "line 2", "not a finite number"),
        ("t,id,x\n0,1,0\n", "line 1", "'y'"),
        (
            "t,id,x,y\n0,1,0,0\n0.4,2,1,1\n0,1,5,5\n",
            "line 4",
            "line 2",
        ),
    ];
    for (text, line, what) in cases {
        let err = Trajectories::parse(text, "walks.csv")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("walks.csv") && err.contains(line) && err.contains(what),
            "{text:?}: {err}"
        );
    }
    let err = Trajectories::read(std::path::Path::new("/no/such/walks.csv"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("/no/such/walks.csv"), "{err}");
}

/// A walker who stops for 3 s with annotation jitter (±3 cm), then walks on: while stopped
/// they stand exactly still, their legs do not swing and they keep facing the way they came;
/// nowhere does the curve leave the range of the samples around it.
#[test]
fn a_stop_stays_a_stop() {
    let mut s = Vec::new();
    for k in 0..6 {
        s.push((0.4 * k as f64, 1.2 * 0.4 * k as f64, 0.0)); // walking +x at 1.2 m/s
    }
    let stop_x = s[5].1;
    let jitter = [0.02, -0.03, 0.01, 0.03, -0.02, 0.0, 0.02, -0.01];
    for (k, j) in jitter.iter().enumerate() {
        s.push((2.0 + 0.4 * (k + 1) as f64, stop_x + j, -j));
    }
    let resume = s.last().unwrap().0;
    for k in 1..6 {
        s.push((resume + 0.4 * k as f64, stop_x + 1.2 * 0.4 * k as f64, 0.0));
    }
    let p = RecordedPath::new(&s, "walker").unwrap();
    // The stop runs from the last walking sample (2.0 s, within 10 cm of the first jittered
    // ones) to the last jittered one; inside it the person does not move at all.
    let a = p.at(2.5);
    for k in 0..=25 {
        let t = 2.5 + 0.1 * k as f64;
        let q = p.at(t);
        assert_eq!((q.x_m, q.y_m), (a.x_m, a.y_m), "moved at {t}");
        assert_eq!(q.travelled_m, a.travelled_m, "legs swing at {t}");
        assert!(q.yaw_rad.abs() < 1e-12, "turned at {t}: {}", q.yaw_rad);
    }
    assert!((a.x_m - stop_x).abs() <= STOP_RADIUS_M && a.y_m.abs() < 0.05);
    // No overshoot anywhere: between two samples each axis stays within their range.
    for w in s.windows(2) {
        for j in 0..=20 {
            let t = w[0].0 + (w[1].0 - w[0].0) * j as f64 / 20.0;
            let q = p.at(t);
            let lo = w[0].1.min(w[1].1).min(a.x_m) - 1e-9;
            let hi = w[0].1.max(w[1].1).max(a.x_m) + 1e-9;
            assert!(
                q.x_m >= lo && q.x_m <= hi,
                "x {} outside [{lo}, {hi}] at {t}",
                q.x_m
            );
        }
    }
    // Walking parts move at the real speed and swing the legs by the distance walked.
    assert!(
        (p.speed_mps(1.0) - 1.2).abs() < 0.05,
        "{}",
        p.speed_mps(1.0)
    );
    let end = p.at(s.last().unwrap().0);
    assert!((end.travelled_m - (2.0 * 2.4 + (stop_x - a.x_m).abs())).abs() < 0.15);
    // The person exists only from the first to the last sample.
    assert!(!p.present(-0.01) && p.present(0.0) && p.present(resume + 2.0));
    assert!(!p.present(resume + 2.01));
}

/// A person standing perfectly still (identical samples) does not drift, and a walk given as
/// linear interpolation between control points (UCY's rows) keeps only the control points as
/// knots, so its speed changes smoothly through them.
#[test]
fn identical_samples_hold_and_linear_rows_are_not_knots() {
    let still: Vec<(f64, f64, f64)> = (0..10).map(|k| (0.4 * k as f64, 3.0, -2.0)).collect();
    let p = RecordedPath::new(&still, "still").unwrap();
    for k in 0..=36 {
        let q = p.at(0.1 * k as f64);
        assert_eq!((q.x_m, q.y_m, q.travelled_m), (3.0, -2.0, 0.0));
    }
    // Control points every 1.2 s, three rows per segment linear between them.
    let ctrl = [(0.0, 0.0), (1.2, 1.5), (2.4, 3.5), (3.6, 4.5), (4.8, 6.5)];
    let mut rows = Vec::new();
    for w in ctrl.windows(2) {
        for j in 0..3 {
            let f = j as f64 / 3.0;
            rows.push((
                w[0].0 + f * (w[1].0 - w[0].0),
                w[0].1 + f * (w[1].1 - w[0].1),
                0.0,
            ));
        }
    }
    rows.push((4.8, 6.5, 0.0));
    let p = RecordedPath::new(&rows, "ucy").unwrap();
    assert_eq!(p.num_knots(), ctrl.len());
    for (t, x) in ctrl {
        assert!((p.at(t).x_m - x).abs() < 1e-12);
    }
}

fn write_csv(text: &str) -> tempfile::NamedTempFile {
    let mut f = tempfile::Builder::new().suffix(".csv").tempfile().unwrap();
    f.write_all(text.as_bytes()).unwrap();
    f
}

/// A small recording: person 7 walks towards the parked vehicle from t = 1 s to t = 5 s, person
/// 3 stands still the whole time, person 9 appears only after the window. The scenario has
/// the two people of the window, each seen only while they exist, where the CSV puts them.
#[test]
fn scenario_from_a_small_csv() {
    let mut text = String::from("t,id,x,y\n");
    for k in 0..=10 {
        let t = 1.0 + 0.4 * k as f64;
        text.push_str(&format!("{t},7,{},1.0\n", 12.0 - 1.2 * 0.4 * k as f64));
    }
    for k in 0..=20 {
        text.push_str(&format!("{},3,6.0,-2.0\n", 0.4 * k as f64));
    }
    text.push_str("20,9,0,0\n20.4,9,1,0\n");
    let file = write_csv(&text);
    let traj = Trajectories::read(file.path()).unwrap();
    let opts = WindowOptions {
        duration_s: 6.0,
        vehicle: VehiclePlan::Parked,
        ..WindowOptions::default()
    };
    let scenario = window_scenario(&traj, file.path(), "small", 0.0, &opts)
        .unwrap()
        .unwrap();
    // Round trip through TOML, as `simulate` writes it.
    let back = Scenario::from_toml_str(&scenario.to_toml().unwrap(), "rt").unwrap();
    assert_eq!(back, scenario);
    let scene = Scene::new(&scenario).unwrap();
    let recorded: Vec<(u32, i64)> = scene
        .objects
        .iter()
        .filter_map(|o| o.recorded.map(|(_, id)| (o.id, id)))
        .collect();
    assert_eq!(recorded, vec![(1, 3), (2, 7)]);
    let spec = &scenario.recorded[0];
    let frames: Vec<_> = sim::run(&scenario, 1).unwrap().collect();
    assert_eq!(frames.len(), 60);
    for f in &frames {
        let t = f.scan.timestamp_s;
        let walker = f.ground_truth.iter().find(|g| g.id == 2);
        assert_eq!(walker.is_some(), (1.0..=5.0).contains(&t), "t = {t}");
        if let Some(g) = walker {
            let want = spec.place(12.0 - 1.2 * (t - 1.0), 1.0);
            assert!(
                (g.x_m - want[0]).hypot(g.y_m - want[1]) < 0.02,
                "{g:?} vs {want:?}"
            );
            assert!(g.visible_points > 20, "walker unseen at {t}: {g:?}");
            assert_eq!(g.class, ObjectClass::Person);
        } else {
            assert!(f.labels.iter().all(|l| l.object_id() != Some(2)));
        }
        let stander = f.ground_truth.iter().find(|g| g.id == 1).unwrap();
        let want = spec.place(6.0, -2.0);
        assert!((stander.x_m - want[0]).abs() < 1e-9 && (stander.y_m - want[1]).abs() < 1e-9);
    }
}

/// The shared recordings read whole, and HOTEL's standing people stand.
#[test]
fn shared_recordings_read_and_standing_people_stand() {
    let Some(dir) = crate::common::data_file(
        "shared_recordings_read_and_standing_people_stand",
        "trajectories",
    ) else {
        return;
    };
    for (name, people) in [("eth.csv", 360), ("hotel.csv", 390), ("zara1.csv", 148)] {
        let t = Trajectories::read(&dir.join(name)).unwrap();
        assert_eq!(t.people.len(), people, "{name}");
    }
    let hotel = Trajectories::read(&dir.join("hotel.csv")).unwrap();
    // Every run of identical samples lasting ≥ 0.8 s is held exactly by the interpolation.
    let mut runs = 0;
    for (id, s) in &hotel.people {
        let samples: Vec<(f64, f64, f64)> = s.iter().map(|q| (q.t_s, q.x_m, q.y_m)).collect();
        let p = RecordedPath::new(&samples, &format!("hotel {id}")).unwrap();
        let mut i = 0;
        while i < s.len() {
            let mut j = i;
            while j + 1 < s.len() && (s[j + 1].x_m, s[j + 1].y_m) == (s[i].x_m, s[i].y_m) {
                j += 1;
            }
            if s[j].t_s - s[i].t_s >= 2.0 {
                runs += 1;
                let a = p.at(s[i].t_s + 0.4);
                let b = p.at(s[j].t_s - 0.4);
                assert!(
                    (a.x_m - b.x_m).hypot(a.y_m - b.y_m) < 1e-9,
                    "hotel {id} drifts while standing at {} s",
                    s[i].t_s
                );
            }
            i = j + 1;
        }
    }
    assert!(runs > 50, "{runs}");
}
