//! Pictures of an experiment over many windows, as SVG: the paired per-window differences
//! between two trackers, scene by scene.
//!
//! In: plain numbers per window, grouped by scene (the caller computes them, e.g. from
//! `experiment::real_motion`). Out: an SVG file. Like [`super::paper`], nothing here knows what
//! a tracker or a window is.

use std::path::Path;

use plotters::prelude::*;

use lidartrack::error::{Error, Result};

/// One window's paired differences (`arm − baseline`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowDifference {
    /// Recording time of the window's start, seconds (the x axis).
    pub start_s: f64,
    /// Difference in identity switches.
    pub idsw: f64,
    /// Difference in MOTA, percentage points.
    pub mota_pp: f64,
}

/// Scene colours, cycling.
const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::invalid(path.display().to_string(), format!("drawing failed: {e}"))
}

/// Two panels, one above the other: per window the difference in identity switches, and in
/// MOTA (percentage points), against the window's start time, one colour and one column of
/// panels per scene, with the zero line. `scenes` holds `(scene name, its windows)`; `what`
/// names the comparison (e.g. "enhanced − conventional").
pub fn differences_svg(
    path: &Path,
    title: &str,
    what: &str,
    scenes: &[(String, Vec<WindowDifference>)],
) -> Result<()> {
    let n = scenes.len().max(1);
    let root = SVGBackend::new(path, (420 * n as u32 + 80, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| draw_err(path, e))?;
    let span = |f: &dyn Fn(&WindowDifference) -> f64| {
        let (lo, hi) = scenes
            .iter()
            .flat_map(|(_, w)| w.iter().map(f))
            .fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
        let pad = 0.1 * (hi - lo).max(1.0);
        (lo - pad, hi + pad)
    };
    let (i0, i1) = span(&|w| w.idsw);
    let (m0, m1) = span(&|w| w.mota_pp);
    let columns = root.split_evenly((1, n));
    for (c, (col, (scene, windows))) in columns.iter().zip(scenes).enumerate() {
        let colour = COLOURS[c % COLOURS.len()];
        let (t0, t1) = windows
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), w| {
                (a.min(w.start_s), b.max(w.start_s))
            });
        let (t0, t1) = if t0.is_finite() && t1 > t0 {
            (t0 - 0.05 * (t1 - t0), t1 + 0.05 * (t1 - t0))
        } else if t0.is_finite() {
            (t0 - 1.0, t0 + 1.0)
        } else {
            (0.0, 1.0)
        };
        let (top, bottom) = col.split_vertically(340);
        let panels = [
            (&top, (i0, i1), format!("{scene}: Δ IDSW ({what})"), true),
            (
                &bottom,
                (m0, m1),
                format!("{scene}: Δ MOTA, points ({what})"),
                false,
            ),
        ];
        for (area, (y0, y1), caption, idsw) in panels {
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 15))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(45)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(|e| draw_err(path, e))?;
            chart
                .configure_mesh()
                .x_desc("window start (s of the recording)")
                .y_desc(if idsw { "Δ IDSW" } else { "Δ MOTA (pp)" })
                .draw()
                .map_err(|e| draw_err(path, e))?;
            chart
                .draw_series(LineSeries::new(
                    vec![(t0, 0.0), (t1, 0.0)],
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| draw_err(path, e))?;
            chart
                .draw_series(windows.iter().map(|w| {
                    let v = if idsw { w.idsw } else { w.mota_pp };
                    Circle::new((w.start_s, v), 4, colour.filled())
                }))
                .map_err(|e| draw_err(path, e))?;
        }
    }
    root.present().map_err(|e| draw_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn differences_are_drawn_per_scene() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.svg");
        let w = |t: f64, d: f64| WindowDifference {
            start_s: t,
            idsw: d,
            mota_pp: -d / 2.0,
        };
        differences_svg(
            &p,
            "per-window differences",
            "enhanced − conventional",
            &[
                ("eth".into(), vec![w(0.0, -1.0), w(30.0, 0.0), w(60.0, 2.0)]),
                ("zara1".into(), vec![w(0.0, 1.0)]),
            ],
        )
        .unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("eth: Δ IDSW") && text.contains("zara1: Δ MOTA"));
        assert!(text.matches("<circle").count() >= 8);
    }
}
