//! Detection (docs/method.md §4–5): one [`Scan`] in (sensor frame, rings set), object [`Segment`]s out,
//! each with its centroid, bounding box, layer count and the eight geometric features.
//!
//! Stages, each in its own file: [`ground`] removal (ray-wise local slope), [`rbnn`] clustering
//! (RBNN-2, exact definition there), segmentation (points, layers, extent: here), features
//! (`features.rs`), and the [`normaliser`]. `lidartrack::sensor::rings` infers rings for clouds
//! without them; the pipeline calls it once after reading such a cloud. A [`Detector`] keeps every buffer between frames, so a steady stream of
//! scans allocates nothing after the first few.

mod config;
pub(crate) mod features;
pub mod ground;
pub mod normaliser;
pub mod rbnn;

use std::time::Instant;

use crate::error::{Error, Result};
use crate::types::{FeatureVector, Scan};

pub use config::{DetectionConfig, DEFAULT_NORMALISER};
pub use features::{FeatureExtractor, Shape};
pub use ground::{GroundFilter, GroundParams};
pub use normaliser::Normaliser;
pub use rbnn::{BorderRule, Clustering, Rbnn};

/// One object segment of a scan.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Segment {
    /// Mean of the segment's points, sensor frame, metres.
    pub centroid_m: [f64; 3],
    /// Indices of the segment's points in [`Scan::points`], ascending.
    pub point_indices: Vec<u32>,
    /// Number of points (also `features[0]`).
    pub num_points: usize,
    /// Number of distinct rings among the points.
    pub num_layers: usize,
    /// Bounding-box minimum corner, sensor frame, metres.
    pub bbox_min_m: [f64; 3],
    /// Bounding-box maximum corner, sensor frame, metres.
    pub bbox_max_m: [f64; 3],
    /// `bbox_max_m − bbox_min_m`, metres.
    pub extent_m: [f64; 3],
    /// The eight raw (not normalised) features, in the order of docs/method.md §5.2.
    pub features: FeatureVector,
}

/// Wall-clock time of each stage in the last call, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimes {
    /// Ground removal (and range gating).
    pub ground_s: f64,
    /// RBNN-2 clustering.
    pub cluster_s: f64,
    /// Segmentation (points, layers, extent).
    pub segment_s: f64,
    /// Feature computation.
    pub features_s: f64,
}

impl StageTimes {
    /// Sum of the stages.
    pub fn total_s(&self) -> f64 {
        self.ground_s + self.cluster_s + self.segment_s + self.features_s
    }
}

/// The detection pipeline with its reusable buffers.
#[derive(Debug)]
pub struct Detector {
    cfg: DetectionConfig,
    ground: GroundFilter,
    rbnn: Rbnn,
    extractor: FeatureExtractor,
    is_ground: Vec<bool>,
    selected: Vec<u32>,
    selected_xyz: Vec<[f32; 3]>,
    /// Rings of the selected points (with `selected_xyz`, what segmentation reads, so it
    /// never goes back to the large input points).
    selected_ring: Vec<u16>,
    segment_xyz: Vec<[f64; 3]>,
    segments: Vec<Segment>,
    num_segments: usize,
    labels: Vec<i32>,
    times: StageTimes,
}

impl Detector {
    /// A detector for `cfg` (validated).
    pub fn new(cfg: &DetectionConfig) -> Result<Self> {
        cfg.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            ground: GroundFilter::new(),
            rbnn: Rbnn::new(),
            extractor: FeatureExtractor::new(),
            is_ground: Vec::new(),
            selected: Vec::new(),
            selected_xyz: Vec::new(),
            selected_ring: Vec::new(),
            segment_xyz: Vec::new(),
            segments: Vec::new(),
            num_segments: 0,
            labels: Vec::new(),
            times: StageTimes::default(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &DetectionConfig {
        &self.cfg
    }

    /// Ground removal, clustering, segmentation and features for one scan. The points' rings
    /// must be set (see `lidartrack::sensor::rings`). Errors on a non-finite coordinate.
    pub fn detect(&mut self, scan: &Scan) -> Result<&[Segment]> {
        let t0 = Instant::now();
        self.select(scan, self.cfg.ground_removal)?;
        let t1 = Instant::now();
        let clustering = self.rbnn.cluster(
            &self.selected_xyz,
            self.cfg.radius_m,
            self.cfg.min_neighbours,
            self.cfg.border_points,
        );
        let t2 = Instant::now();
        let pts = &scan.points;
        self.labels.clear();
        self.labels.resize(pts.len(), -1);
        self.num_segments = 0;
        let mut features_s = 0.0;
        for c in 0..clustering.num_clusters {
            let members = clustering.cluster(c);
            if members.len() < self.cfg.min_points {
                continue;
            }
            let mut rings = [0u64; 4];
            let mut lo = [f32::INFINITY; 3];
            let mut hi = [f32::NEG_INFINITY; 3];
            // The members' coordinates in f64 once, for the features' several passes.
            self.segment_xyz.clear();
            for &m in members {
                let p = self.selected_xyz[m as usize];
                let r = (self.selected_ring[m as usize] as usize).min(255);
                rings[r / 64] |= 1 << (r % 64);
                for k in 0..3 {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
                self.segment_xyz
                    .push([p[0] as f64, p[1] as f64, p[2] as f64]);
            }
            let layers: usize = rings.iter().map(|w| w.count_ones() as usize).sum();
            let ext = [
                (hi[0] - lo[0]) as f64,
                (hi[1] - lo[1]) as f64,
                (hi[2] - lo[2]) as f64,
            ];
            if layers < self.cfg.min_layers
                || ext[0].max(ext[1]).max(ext[2]) < self.cfg.min_extent_m
                || ext[0].max(ext[1]) > self.cfg.max_extent_xy_m
                || ext[2] > self.cfg.max_extent_z_m
            {
                continue;
            }
            let tf = Instant::now();
            let shape = self.extractor.compute(self.segment_xyz.iter().copied());
            if self.segments.len() <= self.num_segments {
                self.segments.push(Segment::default());
            }
            let seg = &mut self.segments[self.num_segments];
            seg.point_indices.clear();
            seg.point_indices
                .extend(members.iter().map(|&m| self.selected[m as usize]));
            let index = self.num_segments as i32;
            for &i in &seg.point_indices {
                self.labels[i as usize] = index;
            }
            seg.centroid_m = shape.centroid;
            seg.num_points = members.len();
            seg.num_layers = layers;
            seg.bbox_min_m = shape.bbox_min;
            seg.bbox_max_m = shape.bbox_max;
            seg.extent_m = ext;
            seg.features = shape.features;
            self.num_segments += 1;
            features_s += tf.elapsed().as_secs_f64();
        }
        let t3 = Instant::now();
        self.times = StageTimes {
            ground_s: (t1 - t0).as_secs_f64(),
            cluster_s: (t2 - t1).as_secs_f64(),
            segment_s: (t3 - t2).as_secs_f64() - features_s,
            features_s,
        };
        Ok(&self.segments[..self.num_segments])
    }

    /// RBNN-2 alone on every point of the scan (no ground removal, no range gate, no
    /// segmentation). Returns one cluster id per input point, −1 for noise.
    pub fn cluster_only(&mut self, scan: &Scan) -> Result<&[i32]> {
        check_finite(scan)?;
        let t0 = Instant::now();
        self.selected_xyz.clear();
        self.selected_xyz
            .extend(scan.points.iter().map(|p| [p.x, p.y, p.z]));
        let c = self.rbnn.cluster(
            &self.selected_xyz,
            self.cfg.radius_m,
            self.cfg.min_neighbours,
            self.cfg.border_points,
        );
        self.times = StageTimes {
            cluster_s: t0.elapsed().as_secs_f64(),
            ..StageTimes::default()
        };
        Ok(&c.labels)
    }

    /// The segments of the last [`Detector::detect`].
    pub fn segments(&self) -> &[Segment] {
        &self.segments[..self.num_segments]
    }

    /// Per input point of the last [`Detector::detect`]: the segment index, or −1 (ground,
    /// noise, or a cluster that is not a segment).
    pub fn labels(&self) -> &[i32] {
        &self.labels
    }

    /// Per input point of the last [`Detector::detect`]: true when ground removal took it.
    pub fn ground_mask(&self) -> &[bool] {
        &self.is_ground
    }

    /// Stage times of the last call.
    pub fn stage_times(&self) -> StageTimes {
        self.times
    }

    /// Ground removal and the points that go on to clustering. A non-finite coordinate is an
    /// error; it is checked in the selection pass (ground removal tolerates such points
    /// without panicking), which saves a pass over the scan.
    fn select(&mut self, scan: &Scan, ground: bool) -> Result<()> {
        let pts = &scan.points;
        if ground {
            self.ground
                .set_bounded_descent(ground::bounded_descent_for(scan.sensor));
            self.ground
                .classify(pts, &self.cfg.ground_params(), &mut self.is_ground);
        } else {
            self.is_ground.clear();
            self.is_ground.resize(pts.len(), false);
        }
        let min_r2 = (self.cfg.min_range_m * self.cfg.min_range_m) as f32;
        // Every point is written to the next free slot, which only a selected point takes: no
        // branch on ground or range, which split the points unpredictably.
        let n = pts.len();
        self.selected.resize(n, 0);
        self.selected_xyz.resize(n, [0.0; 3]);
        self.selected_ring.resize(n, 0);
        let (sel, xyz, ring) = (
            &mut self.selected[..n],
            &mut self.selected_xyz[..n],
            &mut self.selected_ring[..n],
        );
        let mut k = 0;
        for (i, (p, &g)) in pts.iter().zip(&self.is_ground[..n]).enumerate() {
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                return Err(non_finite(i));
            }
            // k ≤ i < n
            sel[k] = i as u32;
            xyz[k] = [p.x, p.y, p.z];
            ring[k] = p.ring;
            k += (!g & (p.x * p.x + p.y * p.y >= min_r2)) as usize;
        }
        self.selected.truncate(k);
        self.selected_xyz.truncate(k);
        self.selected_ring.truncate(k);
        Ok(())
    }
}

fn check_finite(scan: &Scan) -> Result<()> {
    match scan
        .points
        .iter()
        .position(|p| !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()))
    {
        Some(i) => Err(non_finite(i)),
        None => Ok(()),
    }
}

fn non_finite(i: usize) -> Error {
    Error::invalid("scan", format!("point {i} has a non-finite coordinate"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::types::Point;

    #[test]
    fn two_boxes_on_flat_ground_give_two_segments() {
        let mut pts = vec![];
        // Ground: rings 0..8 of a fake sensor 1.8 m up, one column in the middle of each sector.
        for a in 0..720 {
            let az = (a as f32 * 0.5 + 0.25).to_radians();
            for ring in 0..8u16 {
                let elev = (-25.0f32 + ring as f32 * 2.0).to_radians();
                let rho = 1.8 / -elev.tan();
                let mut p = Point::from_xyz(rho * az.cos(), rho * az.sin(), -1.8, 0.0);
                p.ring = ring;
                pts.push(p);
            }
        }
        // Two dense "people" columns: 0.4 × 0.4 × 1.7 m at (6, 0) and (0, -8).
        for (cx, cy) in [(6.0f32, 0.0f32), (0.0, -8.0)] {
            for i in 0..5 {
                for j in 0..5 {
                    for k in 0..20 {
                        let mut p = Point::from_xyz(
                            cx + i as f32 * 0.1,
                            cy + j as f32 * 0.1,
                            -1.6 + k as f32 * 0.08,
                            0.0,
                        );
                        p.ring = 10 + (k / 3) as u16;
                        pts.push(p);
                    }
                }
            }
        }
        let scan = Scan {
            points: pts,
            ..Scan::default()
        };
        let mut det = Detector::new(&DetectionConfig::default()).unwrap();
        let segs = det.detect(&scan).unwrap().to_vec();
        assert_eq!(segs.len(), 2, "{segs:?}");
        assert!((segs[0].centroid_m[0] - 6.2).abs() < 0.05);
        for s in &segs {
            assert_eq!((s.num_points, s.num_layers), (500, 7));
        }
        // Second frame reuses buffers and gives the same answer.
        let again = det.detect(&scan).unwrap().to_vec();
        assert_eq!(again, segs);
        let labelled = det.labels().iter().filter(|l| **l >= 0).count();
        assert_eq!(labelled, 1000);
    }

    #[test]
    fn a_non_finite_point_is_an_error_naming_it_with_or_without_ground_removal() {
        for ground_removal in [true, false] {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for coord in 0..3 {
                    let mut points: Vec<Point> = (0..40)
                        .map(|i| Point::from_xyz(5.0 + i as f32 * 0.05, 1.0, -1.0, 0.0))
                        .collect();
                    let p = &mut points[17];
                    match coord {
                        0 => p.x = bad,
                        1 => p.y = bad,
                        _ => p.z = bad,
                    }
                    let scan = Scan {
                        points,
                        ..Scan::default()
                    };
                    let cfg = DetectionConfig {
                        ground_removal,
                        ..DetectionConfig::default()
                    };
                    let mut det = Detector::new(&cfg).unwrap();
                    let err = det.detect(&scan).unwrap_err().to_string();
                    assert!(err.contains("point 17"), "{err}");
                    let err = det.cluster_only(&scan).unwrap_err().to_string();
                    assert!(err.contains("point 17"), "{err}");
                }
            }
        }
    }

    #[test]
    fn bad_config_is_refused() {
        let cfg = DetectionConfig {
            radius_m: -1.0,
            ..DetectionConfig::default()
        };
        assert!(Detector::new(&cfg)
            .unwrap_err()
            .to_string()
            .contains("radius_m"));
        // Sectors narrower than the sensor's azimuth step would only make the bin table huge.
        for (deg, ok) in [
            (0.0, false),
            (0.009, false),
            (0.01, true),
            (360.0, true),
            (361.0, false),
        ] {
            let cfg = DetectionConfig {
                ground_sector_deg: deg,
                ..DetectionConfig::default()
            };
            match Detector::new(&cfg) {
                Ok(_) => assert!(ok, "{deg} accepted"),
                Err(e) => {
                    assert!(!ok, "{deg} refused: {e}");
                    assert!(e.to_string().contains("ground_sector_deg"), "{e}");
                }
            }
        }
    }
}
