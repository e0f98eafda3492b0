//! Pictures of a run as SVG: the paper's figures, redrawn from lidartrack's own output.
//!
//! In: plain series in the world frame (metres) and time (seconds), already grouped by identity.
//! Out: SVG files that open in any browser. Nothing here knows about the tracker; the caller
//! collects what to draw.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;

use lidartrack::error::{Error, Result};

/// One object's path: `(time_s, x_m, y_m)` samples in time order, world frame.
pub type Path2 = Vec<(f64, f64, f64)>;

/// Distinct colours for identities, cycling; chosen to stay apart on white.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 0),
];

pub(super) fn colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

pub(super) fn draw_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::invalid(path.display().to_string(), format!("drawing failed: {e}"))
}

/// Bounds `(min_x, max_x, min_y, max_y)` of a point set with a margin, or a unit box if empty.
pub(super) fn bounds<'a>(points: impl Iterator<Item = &'a (f64, f64)>) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in points {
        b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
    }
    if !b.0.is_finite() {
        return (-1.0, 1.0, -1.0, 1.0);
    }
    let m = (0.05 * (b.1 - b.0).max(b.3 - b.2)).max(1.0);
    (b.0 - m, b.1 + m, b.2 - m, b.3 + m)
}

/// Top view of all observations (blue) and the vehicle's path (green) in the world frame:
/// the paper's Fig. 7. `observations` and `vehicle` are `(x_m, y_m)`.
pub fn top_view_svg(
    path: &Path,
    title: &str,
    observations: &[(f64, f64)],
    vehicle: &[(f64, f64)],
) -> Result<()> {
    let (x0, x1, y0, y1) = bounds(observations.iter().chain(vehicle.iter()));
    let root = SVGBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("world x (m)")
        .y_desc("world y (m)")
        .draw()
        .map_err(|e| draw_err(path, e))?;
    chart
        .draw_series(
            observations
                .iter()
                .map(|&(x, y)| Circle::new((x, y), 1, BLUE.mix(0.5).filled())),
        )
        .map_err(|e| draw_err(path, e))?
        .label("observations (segment centroids)")
        .legend(|(x, y)| Circle::new((x, y), 3, BLUE.filled()));
    chart
        .draw_series(LineSeries::new(
            vehicle.iter().copied(),
            GREEN.stroke_width(3),
        ))
        .map_err(|e| draw_err(path, e))?
        .label("vehicle path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], GREEN.stroke_width(3)));
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// Identity paths over time, the paper's Figs. 8–10: for each panel (for example ground truth,
/// then each association mode) a top view (x–y) and below it world y against time, every
/// identity in its own colour. `vehicle` is drawn in green in the top views.
pub fn tracks_svg(
    path: &Path,
    title: &str,
    panels: &[(&str, &BTreeMap<i64, Path2>)],
    vehicle: &[(f64, f64)],
) -> Result<()> {
    let all_xy: Vec<(f64, f64)> = panels
        .iter()
        .flat_map(|(_, m)| m.values().flatten().map(|&(_, x, y)| (x, y)))
        .collect();
    let (x0, x1, y0, y1) = bounds(all_xy.iter());
    let (t0, t1) = panels
        .iter()
        .flat_map(|(_, m)| m.values().flatten().map(|&(t, _, _)| t))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), t| {
            (a.min(t), b.max(t))
        });
    let (t0, t1) = if t0.is_finite() && t1 > t0 {
        (t0, t1)
    } else {
        (0.0, 1.0)
    };

    let width = 520 * panels.len().max(1) as u32;
    let root = SVGBackend::new(path, (width, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| draw_err(path, e))?;
    let columns = root.split_evenly((1, panels.len().max(1)));
    for (col, (name, tracks)) in columns.iter().zip(panels) {
        let (top, bottom) = col.split_vertically(480);
        let mut xy = ChartBuilder::on(&top)
            .caption(
                format!("{name}: top view ({} identities)", tracks.len()),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| draw_err(path, e))?;
        xy.configure_mesh()
            .x_desc("world x (m)")
            .y_desc("world y (m)")
            .draw()
            .map_err(|e| draw_err(path, e))?;
        xy.draw_series(LineSeries::new(
            vehicle.iter().copied(),
            GREEN.stroke_width(2),
        ))
        .map_err(|e| draw_err(path, e))?;
        let mut ty = ChartBuilder::on(&bottom)
            .caption(format!("{name}: world y over time"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(|e| draw_err(path, e))?;
        ty.configure_mesh()
            .x_desc("time (s)")
            .y_desc("world y (m)")
            .draw()
            .map_err(|e| draw_err(path, e))?;
        for (i, samples) in tracks.values().enumerate() {
            let c = colour(i);
            xy.draw_series(
                samples
                    .iter()
                    .map(|&(_, x, y)| Circle::new((x, y), 2, c.filled())),
            )
            .map_err(|e| draw_err(path, e))?;
            ty.draw_series(
                samples
                    .iter()
                    .map(|&(t, _, y)| Circle::new((t, y), 2, c.filled())),
            )
            .map_err(|e| draw_err(path, e))?;
        }
    }
    root.present().map_err(|e| draw_err(path, e))
}

/// Per-feature histograms of one track's accumulated geometric model (the paper's Fig. 6):
/// `samples[k]` holds feature k's values over the model window, `names[k]` its name.
pub fn histograms_svg(
    path: &Path,
    title: &str,
    names: &[&str],
    samples: &[Vec<f64>],
) -> Result<()> {
    let n = samples.len().min(names.len());
    let rows = n.div_ceil(4).max(1);
    let root = SVGBackend::new(path, (1200, 300 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 20))
        .map_err(|e| draw_err(path, e))?;
    let cells = root.split_evenly((rows, 4));
    const BINS: usize = 10;
    for (k, cell) in cells.iter().enumerate().take(n) {
        let values = &samples[k];
        let (lo, hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let (lo, hi) = if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-12 * lo.abs().max(1.0) {
            (lo - 0.5 * lo.abs().max(1e-9), hi + 0.5 * hi.abs().max(1e-9))
        } else {
            (lo, hi)
        };
        let width = (hi - lo) / BINS as f64;
        let mut counts = [0u32; BINS];
        for &v in values {
            let b = (((v - lo) / width) as usize).min(BINS - 1);
            counts[b] += 1;
        }
        let top = counts.iter().copied().max().unwrap_or(0).max(1);
        let mut chart = ChartBuilder::on(cell)
            .caption(format!("f{} {}", k + 1, names[k]), ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(30)
            .build_cartesian_2d(lo..hi, 0u32..top + 1)
            .map_err(|e| draw_err(path, e))?;
        chart
            .configure_mesh()
            .x_labels(4)
            .y_desc("count")
            .draw()
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(counts.iter().enumerate().map(|(b, &c)| {
                let x0 = lo + b as f64 * width;
                Rectangle::new([(x0, 0), (x0 + width, c)], BLUE.mix(0.6).filled())
            }))
            .map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svgs_are_written_and_show_their_content() {
        let dir = tempfile::tempdir().unwrap();
        let obs: Vec<(f64, f64)> = (0..50)
            .map(|i| (i as f64, (i as f64 * 0.3).sin()))
            .collect();
        let veh: Vec<(f64, f64)> = (0..10).map(|i| (i as f64 * 5.0, -2.0)).collect();
        let top = dir.path().join("top.svg");
        top_view_svg(&top, "observations", &obs, &veh).unwrap();
        let text = std::fs::read_to_string(&top).unwrap();
        assert!(text.starts_with("<svg") && text.contains("vehicle path"));
        // One circle per observation at least.
        assert!(text.matches("<circle").count() >= obs.len());

        let mut tracks = BTreeMap::new();
        tracks.insert(1, vec![(0.0, 0.0, 0.0), (0.1, 1.0, 1.0)]);
        tracks.insert(2, vec![(0.0, 5.0, 0.0), (0.1, 4.0, 1.0)]);
        let tr = dir.path().join("tracks.svg");
        tracks_svg(
            &tr,
            "tracks",
            &[("truth", &tracks), ("enhanced", &tracks)],
            &veh,
        )
        .unwrap();
        let text = std::fs::read_to_string(&tr).unwrap();
        assert!(text.contains("truth: top view (2 identities)"));

        let h = dir.path().join("hist.svg");
        let samples: Vec<Vec<f64>> = (0..8)
            .map(|k| (0..20).map(|i| (i * k) as f64).collect())
            .collect();
        histograms_svg(&h, "model", &lidartrack::types::FEATURE_NAMES, &samples).unwrap();
        let text = std::fs::read_to_string(&h).unwrap();
        assert!(text.contains("f8 residual_planarity"));
    }
}
