//! Pictures of a KITTI drive as SVG: the top view of the tracks over the drive (world frame,
//! one colour per identity, the labelled objects' paths beside them) and per-frame views
//! (vehicle frame: points, segments, track boxes with ids, labelled boxes).
//!
//! In: plain series already in metres, grouped by identity ([`NamedPath`], [`FrameView`]); the
//! caller ([`crate::kitti::segments::pictures`]) collects them. The data types build without
//! the `plots` feature so that the caller compiles everywhere; drawing needs `plots`.

#[cfg(feature = "plots")]
use std::collections::BTreeMap;
#[cfg(feature = "plots")]
use std::path::Path;

#[cfg(feature = "plots")]
use plotters::prelude::*;

#[cfg(feature = "plots")]
use super::paper::{bounds, colour, draw_err};
#[cfg(feature = "plots")]
use lidartrack::error::Result;

/// An identity's path in the world frame, `(x_m, y_m)` in time order, with a legend text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NamedPath {
    /// Text written at the path's end (an id, a class).
    pub label: String,
    /// Samples, world frame, metres.
    pub points: Vec<(f64, f64)>,
}

/// A box's footprint: four corners `(x_m, y_m)` in order round the box.
type Footprint = [(f64, f64); 4];

/// What one frame's picture shows, vehicle frame (x forward, y left), metres.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FrameView {
    /// Title.
    pub title: String,
    /// Ground returns (drawn faint).
    pub ground: Vec<(f64, f64)>,
    /// Other returns that are in no segment.
    pub points: Vec<(f64, f64)>,
    /// Each segment's points.
    pub segments: Vec<Vec<(f64, f64)>>,
    /// Track boxes with their track id, and whether the track is flagged moving (the others
    /// are drawn grey).
    pub tracks: Vec<(i64, Footprint, bool)>,
    /// Labelled boxes with their label text.
    pub labels: Vec<(String, Footprint)>,
}

/// Bounds with equal metres per pixel on both axes in a plot area of `w × h` pixels.
#[cfg(feature = "plots")]
fn equal_aspect(b: (f64, f64, f64, f64), w: f64, h: f64) -> (f64, f64, f64, f64) {
    let (dx, dy) = (b.1 - b.0, b.3 - b.2);
    let scale = (dx / w).max(dy / h);
    let (cx, cy) = (0.5 * (b.0 + b.1), 0.5 * (b.2 + b.3));
    (
        cx - 0.5 * scale * w,
        cx + 0.5 * scale * w,
        cy - 0.5 * scale * h,
        cy + 0.5 * scale * h,
    )
}

/// Top view of a drive in the world frame: the path of every track that was flagged moving
/// (`moving`) in its own colour (numbered at its last sample), the others thin and light grey,
/// the labelled objects' paths in broad grey (their label at the last sample) and the vehicle's
/// path in green, metres on both axes to the same scale.
#[cfg(feature = "plots")]
pub fn drive_top_view_svg(
    path: &Path,
    title: &str,
    tracks: &BTreeMap<i64, Vec<(f64, f64)>>,
    moving: &std::collections::BTreeSet<i64>,
    labels: &[NamedPath],
    vehicle: &[(f64, f64)],
) -> Result<()> {
    let all: Vec<(f64, f64)> = tracks
        .values()
        .flatten()
        .chain(labels.iter().flat_map(|l| l.points.iter()))
        .chain(vehicle.iter())
        .copied()
        .collect();
    let (w, h) = (1400u32, 1000u32);
    let (x0, x1, y0, y1) = equal_aspect(bounds(all.iter()), w as f64 - 80.0, h as f64 - 90.0);
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("world x (m, east)")
        .y_desc("world y (m, north)")
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let grey = RGBColor(150, 150, 150);
    for (k, l) in labels.iter().enumerate() {
        let s = chart
            .draw_series(LineSeries::new(
                l.points.iter().copied(),
                grey.mix(0.35).stroke_width(6),
            ))
            .map_err(|e| draw_err(path, e))?;
        if k == 0 {
            s.label("labelled objects (KITTI)").legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 15, y)], grey.stroke_width(6))
            });
        }
        if let Some(&(x, y)) = l.points.last() {
            chart
                .draw_series(std::iter::once(Text::new(
                    l.label.clone(),
                    (x, y),
                    ("sans-serif", 11).into_font().color(&RGBColor(90, 90, 90)),
                )))
                .map_err(|e| draw_err(path, e))?;
        }
    }
    chart
        .draw_series(LineSeries::new(
            vehicle.iter().copied(),
            GREEN.stroke_width(3),
        ))
        .map_err(|e| draw_err(path, e))?
        .label("vehicle path")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], GREEN.stroke_width(3)));
    let still = RGBColor(200, 200, 200);
    for samples in tracks
        .iter()
        .filter(|(id, _)| !moving.contains(id))
        .map(|(_, s)| s)
    {
        chart
            .draw_series(LineSeries::new(
                samples.iter().copied(),
                still.stroke_width(1),
            ))
            .map_err(|e| draw_err(path, e))?;
    }
    for (i, (id, samples)) in tracks
        .iter()
        .filter(|(id, _)| moving.contains(id))
        .enumerate()
    {
        let c = colour(i);
        chart
            .draw_series(LineSeries::new(samples.iter().copied(), c.stroke_width(1)))
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(
                samples
                    .iter()
                    .map(|&(x, y)| Circle::new((x, y), 2, c.filled())),
            )
            .map_err(|e| draw_err(path, e))?;
        if let Some(&(x, y)) = samples.last() {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{id}"),
                    (x, y),
                    ("sans-serif", 12).into_font().color(&c),
                )))
                .map_err(|e| draw_err(path, e))?;
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| draw_err(path, e))?;
    root.present().map_err(|e| draw_err(path, e))
}

/// A top-down picture of one frame in the vehicle frame, forward up and left to the left:
/// ground faint, other returns grey, each segment's points in its own colour, labelled boxes
/// dashed black with their label, track boxes in their track's colour with the id.
/// `forward_m` and `left_m` are the ranges shown.
#[cfg(feature = "plots")]
pub fn frame_view_svg(
    path: &Path,
    view: &FrameView,
    forward_m: (f64, f64),
    left_m: (f64, f64),
) -> Result<()> {
    let (w, h) = (1000u32, 1100u32);
    // The picture's x is the vehicle's right (−y), its y the vehicle's forward (x).
    let (x0, x1, y0, y1) = equal_aspect(
        (-left_m.1, -left_m.0, forward_m.0, forward_m.1),
        w as f64 - 70.0,
        h as f64 - 80.0,
    );
    let to = |&(x, y): &(f64, f64)| (-y, x);
    let inside = |p: &(f64, f64)| {
        let (u, v) = to(p);
        u >= x0 && u <= x1 && v >= y0 && v <= y1
    };
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(&view.title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(40)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| draw_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("right of the vehicle (m)")
        .y_desc("ahead of the vehicle (m)")
        .draw()
        .map_err(|e| draw_err(path, e))?;
    let faint = RGBColor(225, 225, 225);
    let grey = RGBColor(140, 140, 140);
    chart
        .draw_series(
            view.ground
                .iter()
                .filter(|p| inside(p))
                .map(|p| Circle::new(to(p), 1, faint.filled())),
        )
        .map_err(|e| draw_err(path, e))?;
    chart
        .draw_series(
            view.points
                .iter()
                .filter(|p| inside(p))
                .map(|p| Circle::new(to(p), 1, grey.filled())),
        )
        .map_err(|e| draw_err(path, e))?;
    for (k, seg) in view.segments.iter().enumerate() {
        let c = colour(k + 3);
        chart
            .draw_series(
                seg.iter()
                    .filter(|p| inside(p))
                    .map(|p| Circle::new(to(p), 1, c.filled())),
            )
            .map_err(|e| draw_err(path, e))?;
    }
    let closed = |f: &Footprint| -> Vec<(f64, f64)> {
        f.iter().chain(std::iter::once(&f[0])).map(to).collect()
    };
    for (text, f) in &view.labels {
        if !f.iter().any(inside) {
            continue;
        }
        chart
            .draw_series(DashedLineSeries::new(
                closed(f),
                4,
                3,
                BLACK.stroke_width(1),
            ))
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(std::iter::once(Text::new(
                text.clone(),
                to(&f[2]),
                ("sans-serif", 12).into_font().color(&BLACK),
            )))
            .map_err(|e| draw_err(path, e))?;
    }
    for (id, f, moving) in &view.tracks {
        if !f.iter().any(inside) {
            continue;
        }
        let c = if *moving {
            colour(*id as usize)
        } else {
            RGBColor(150, 150, 150)
        };
        chart
            .draw_series(LineSeries::new(closed(f), c.stroke_width(2)))
            .map_err(|e| draw_err(path, e))?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("#{id}"),
                to(&f[0]),
                ("sans-serif", 14).into_font().color(&c),
            )))
            .map_err(|e| draw_err(path, e))?;
    }
    root.present().map_err(|e| draw_err(path, e))
}

#[cfg(all(test, feature = "plots"))]
mod tests {
    use super::*;

    #[test]
    fn drive_and_frame_views_show_their_content() {
        let dir = tempfile::tempdir().unwrap();
        let veh: Vec<(f64, f64)> = (0..10).map(|i| (i as f64 * 5.0, -2.0)).collect();
        let mut paths = BTreeMap::new();
        paths.insert(7, vec![(0.0, 0.0), (3.0, 1.0)]);
        let labels = [NamedPath {
            label: "Van 0".into(),
            points: vec![(0.0, 0.5), (3.0, 1.5)],
        }];
        let d = dir.path().join("drive.svg");
        let moving: std::collections::BTreeSet<i64> = paths.keys().copied().collect();
        drive_top_view_svg(&d, "drive", &paths, &moving, &labels, &veh).unwrap();
        let text = std::fs::read_to_string(&d).unwrap();
        assert!(text.contains("Van 0") && text.matches("<circle").count() >= 2);

        let view = FrameView {
            title: "frame 3".into(),
            ground: vec![(5.0, 0.0)],
            points: vec![(6.0, 1.0)],
            segments: vec![vec![(10.0, 2.0), (10.2, 2.1)]],
            tracks: vec![(4, [(9.0, 1.0), (11.0, 1.0), (11.0, 3.0), (9.0, 3.0)], true)],
            labels: vec![(
                "Car 2".into(),
                [(9.0, 1.0), (12.0, 1.0), (12.0, 3.0), (9.0, 3.0)],
            )],
        };
        let f = dir.path().join("frame.svg");
        frame_view_svg(&f, &view, (0.0, 40.0), (-20.0, 20.0)).unwrap();
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(text.contains("#4") && text.contains("Car 2") && text.contains("frame 3"));
    }
}
