//! Re-segmentation in the recorded-motion experiment, on the first windows of ZARA1: a window
//! read back from the cache is tracked exactly as a freshly detected one (every arm, also the
//! re-segmenting ones, whose segment points the cache keeps beside its JSON), and splitting the
//! merged pairs finds people that whole segments miss.

use lidartrack::config::Config;
use lidartrack_studies::experiment::real_motion::{run_real_motion, Arm};
use lidartrack_studies::experiment::windows::{
    both_modes, detect_window, detect_window_cached, plan_windows, RealMotionOptions, Recording,
};

#[test]
fn cached_windows_track_as_fresh_ones_and_splits_find_the_second_person() {
    let test = "cached_windows_track_as_fresh_ones_and_splits_find_the_second_person";
    let Some(csv) = crate::common::data_file(test, "trajectories/zara1.csv") else {
        return;
    };
    let rec = Recording::read(&csv).unwrap();
    let cfg = Config::default();
    let [conventional, _] = both_modes(&cfg.tracking);
    let mut whole = cfg.resegmentation.clone();
    whole.enabled = false;
    let arms = [
        Arm {
            name: "whole".into(),
            tracking: conventional.clone(),
            resegmentation: whole,
        },
        Arm {
            name: "resegmented".into(),
            tracking: conventional,
            resegmentation: cfg.resegmentation.clone(),
        },
    ];
    let dir = tempfile::tempdir().unwrap();
    let opts = RealMotionOptions {
        max_windows: Some(3),
        cache: Some(dir.path().to_path_buf()),
        ..RealMotionOptions::default()
    };
    let run = |o: &RealMotionOptions| {
        run_real_motion(
            std::slice::from_ref(&rec),
            &cfg,
            &arms,
            o,
            |_| false,
            |_, _| {},
        )
        .unwrap()
    };
    let fresh = run(&RealMotionOptions {
        cache: None,
        ..opts.clone()
    });
    let written = run(&opts);
    let read_back = run(&opts);
    assert!(
        std::fs::read_dir(dir.path()).unwrap().count() >= 6,
        "3 windows, JSON and clouds"
    );
    for (name, r) in [("written", &written), ("read back", &read_back)] {
        assert_eq!(r.windows.len(), fresh.windows.len());
        for (a, b) in r.windows.iter().zip(&fresh.windows) {
            assert_eq!(a.counts, b.counts, "{name}: window {:?}", a.spec);
        }
    }
    // The cache's round trip, frame by frame: observations (classes included), motion
    // evidence, the segments' points.
    let spec = &plan_windows(&rec, &opts)[0];
    let detected = detect_window(&rec, spec, &cfg, &opts).unwrap();
    let cached = detect_window_cached(&rec, spec, &cfg, &opts).unwrap();
    assert_eq!(detected.frames.len(), cached.frames.len());
    let mut classified = 0;
    for (a, b) in detected.frames.iter().zip(&cached.frames) {
        assert_eq!(a.observations, b.observations, "frame {}", a.frame);
        assert_eq!(a.motion, b.motion, "frame {}", a.frame);
        assert_eq!(a.clouds, b.clouds, "frame {}", a.frame);
        assert_eq!(a.truth_ids, b.truth_ids, "frame {}", a.frame);
        classified += a
            .observations
            .iter()
            .filter(|o| o.class_probs.is_some())
            .count();
    }
    assert!(
        classified > 0,
        "the default configuration classifies segments"
    );
    let total = |arm: usize, f: fn(&lidartrack_studies::experiment::stats::Counts) -> f64| {
        fresh.windows.iter().map(|w| f(&w.counts[arm])).sum::<f64>()
    };
    let (fn_whole, fn_split) = (total(0, |c| c.fn_), total(1, |c| c.fn_));
    let (sw_whole, sw_split) = (total(0, |c| c.idsw), total(1, |c| c.idsw));
    eprintln!("{test}: misses {fn_whole} -> {fn_split}, switches {sw_whole} -> {sw_split}");
    assert!(fn_split < fn_whole, "misses {fn_whole} -> {fn_split}");
    assert!(sw_split <= sw_whole, "switches {sw_whole} -> {sw_split}");
}
