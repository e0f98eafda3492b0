//! What of a recorded-motion run the figures draw (feature `plots`): the per-window paired
//! differences of two arms, and one window's identities over time, truth and every arm. The
//! drawing itself is [`crate::plots`]'s; here the run becomes its plain numbers and paths.

use std::collections::BTreeMap;
use std::path::Path;

use super::real_motion::RealMotionRun;
use super::windows::{DetectedWindow, TrackedWindow};
use crate::plots::paper::{tracks_svg, Path2};
use crate::plots::windows::{differences_svg, WindowDifference};
use lidartrack::error::Result;
use lidartrack::eval::Row;

/// The per-window differences `arm − baseline` of `run` as an SVG.
pub fn write_differences_svg(
    path: &Path,
    run: &RealMotionRun,
    baseline: usize,
    arm: usize,
) -> Result<()> {
    let scenes: Vec<(String, Vec<WindowDifference>)> = run
        .scenes
        .iter()
        .map(|s| {
            let w = run
                .windows
                .iter()
                .filter(|w| &w.spec.scene == s)
                .map(|w| {
                    let (a, b) = (&w.metrics[arm], &w.metrics[baseline]);
                    WindowDifference {
                        start_s: w.spec.start_s,
                        idsw: a.idsw as f64 - b.idsw as f64,
                        mota_pp: 100.0 * (a.mota - b.mota),
                    }
                })
                .collect();
            (s.clone(), w)
        })
        .collect();
    differences_svg(
        path,
        &format!(
            "Per-window paired differences, {} windows of {} s (vehicle {})",
            run.windows.len(),
            run.options.window_s,
            run.options.vehicle.label()
        ),
        &format!("{} − {}", run.arms[arm], run.arms[baseline]),
        &scenes,
    )
}

/// One kept window's identities over time as an SVG: the ground truth, then a panel per arm
/// (`tracked`, in the order of `arms`) labelled with its identity switches, and the vehicle's
/// true path. `window_s` is the window's length, seconds.
pub fn write_window_tracks_svg(
    path: &Path,
    window: &DetectedWindow,
    tracked: &[TrackedWindow],
    arms: &[String],
    window_s: f64,
) -> Result<()> {
    let time_of: BTreeMap<i64, f64> = window.frames.iter().map(|f| (f.frame, f.time_s)).collect();
    let paths = |rows: &[Row]| {
        let mut m: BTreeMap<i64, Path2> = BTreeMap::new();
        for r in rows {
            let t = time_of.get(&r.frame).copied().unwrap_or(0.0);
            m.entry(r.id).or_default().push((t, r.x_m, r.y_m));
        }
        m
    };
    let truth = paths(&window.truth);
    let modes: Vec<BTreeMap<i64, Path2>> = tracked.iter().map(|t| paths(&t.rows)).collect();
    let labels: Vec<String> = tracked
        .iter()
        .zip(arms)
        .map(|(t, a)| format!("{a}: {} IDSW", t.metrics.idsw))
        .collect();
    let mut panels: Vec<(&str, &BTreeMap<i64, Path2>)> = vec![("ground truth", &truth)];
    for (l, m) in labels.iter().zip(&modes) {
        panels.push((l.as_str(), m));
    }
    let vehicle: Vec<(f64, f64)> = window.true_poses.iter().map(|p| (p.x_m, p.y_m)).collect();
    let spec = &window.spec;
    tracks_svg(
        path,
        &format!(
            "{} window {} ({:.0}–{:.0} s): identities over time (one colour per identity)",
            spec.scene,
            spec.index,
            spec.start_s,
            spec.start_s + window_s
        ),
        &panels,
        &vehicle,
    )
}
