//! Which detections the tracker is fed: one class's PointRCNN detections (and, for cross-class
//! suppression, the other classes') in; those at or above the score threshold that no
//! higher-scoring detection of another class overlaps, out.
//!
//! PointRCNN runs non-maximum suppression within each class (no two detections of one class in
//! the ten training sequences lie within half a scoring gate of each other), but not across
//! classes: a cyclist is often also detected as a pedestrian, and a pedestrian as a cyclist.
//! Cross-class suppression keeps, of two overlapping detections of different classes, the one
//! with the higher score (the scores are logits of one network).

use std::collections::HashMap;
use std::path::Path;

use super::dataset::{read_detections, Detection, DetectionClass, Sequence};
use lidartrack::error::Result;
use lidartrack::track::bev::{intersection_m2, OrientedBox};

/// The bird's-eye-view box of a detection in the camera's ground plane (camera x, camera z),
/// metres: KITTI's `rot_y` turns the box's length axis from camera +x towards −z.
fn bev_box(d: &Detection) -> OrientedBox {
    OrientedBox {
        centre_m: [d.loc_cam[0], d.loc_cam[2]],
        length_m: d.dims_hwl[2],
        width_m: d.dims_hwl[1],
        heading_rad: -d.rot_y,
    }
}

/// A sequence's detections of every class whose file exists (`detection/pointrcnn_CLASS/
/// SSSS.txt`); the tracked class's file must exist, the others may be missing (no suppression
/// by them then).
pub fn load_detections(
    data: &Path,
    seq: &Sequence,
    class: DetectionClass,
) -> Result<(Vec<Detection>, Vec<Detection>)> {
    let own = seq.detections(data, class)?;
    let mut others = Vec::new();
    for c in [
        DetectionClass::Pedestrian,
        DetectionClass::Car,
        DetectionClass::Cyclist,
    ] {
        if c == class {
            continue;
        }
        let path = data
            .join("detection")
            .join(format!("pointrcnn_{}", c.name()))
            .join(format!("{:04}.txt", seq.seq));
        if path.exists() {
            others.extend(read_detections(&path)?);
        }
    }
    Ok((own, others))
}

/// The detections of `own` with score ≥ `min_score`; with `cross_class_nms`, less those whose
/// box overlaps (positive intersection area) that of a detection of `others` in the same frame
/// with a higher score.
pub fn select_detections(
    own: &[Detection],
    others: &[Detection],
    min_score: f64,
    cross_class_nms: bool,
    nms_margin: f64,
) -> Vec<Detection> {
    let mut by_frame: HashMap<i64, Vec<&Detection>> = HashMap::new();
    if cross_class_nms {
        for d in others {
            by_frame.entry(d.frame).or_default().push(d);
        }
    }
    own.iter()
        .filter(|d| d.score >= min_score)
        .filter(|d| {
            let Some(rivals) = by_frame.get(&d.frame) else {
                return true;
            };
            let b = bev_box(d);
            !rivals
                .iter()
                .any(|o| o.score > d.score + nms_margin && intersection_m2(&b, &bev_box(o)) > 0.0)
        })
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn det(frame: i64, class: DetectionClass, x: f64, z: f64, score: f64) -> Detection {
        let dims_hwl = match class {
            DetectionClass::Pedestrian => [1.7, 0.6, 0.8],
            DetectionClass::Cyclist => [1.7, 0.6, 1.8],
            DetectionClass::Car => [1.5, 1.6, 3.9],
        };
        Detection {
            frame,
            class,
            bbox: [0.0; 4],
            score,
            dims_hwl,
            loc_cam: [x, 1.7, z],
            rot_y: 0.0,
            alpha: 0.0,
        }
    }

    #[test]
    fn a_stronger_overlapping_detection_of_another_class_suppresses() {
        use DetectionClass::*;
        let own = vec![
            det(0, Pedestrian, 0.0, 10.0, 3.0), // inside a stronger cyclist box: dropped
            det(0, Pedestrian, 5.0, 10.0, 3.0), // a weaker cyclist on it: kept
            det(0, Pedestrian, -5.0, 10.0, 3.0), // the cyclist 1.5 m beside it: kept
            det(1, Pedestrian, 0.0, 10.0, 3.0), // the stronger cyclist is in frame 0 only
            det(0, Pedestrian, 9.0, 10.0, 0.5), // below the score threshold
        ];
        let others = vec![
            det(0, Cyclist, 0.5, 10.0, 4.0),
            det(0, Cyclist, 5.0, 10.0, 2.0),
            det(0, Cyclist, -6.5, 10.0, 9.0), // x from −7.4 to −5.6; the pedestrian −5.4 … −4.6
        ];
        let kept = select_detections(&own, &others, 1.0, true, 0.0);
        let xs: Vec<(i64, f64)> = kept.iter().map(|d| (d.frame, d.loc_cam[0])).collect();
        assert_eq!(xs, vec![(0, 5.0), (0, -5.0), (1, 0.0)]);
        // With a margin of 1 the cyclist 1 above the first pedestrian no longer suppresses it;
        // with 0.99 it does.
        assert_eq!(select_detections(&own, &others, 1.0, true, 1.0).len(), 4);
        assert_eq!(select_detections(&own, &others, 1.0, true, 0.99).len(), 3);
        // Without suppression only the score threshold applies.
        assert_eq!(select_detections(&own, &others, 1.0, false, 0.0).len(), 4);
    }

    #[test]
    fn bev_box_follows_rot_y() {
        // rot_y = π/2: the car's length axis points along camera −z (KITTI: facing the camera
        // is rot_y = −π/2 … the axis is what matters), so it spans 3.9 m in z and 1.6 m in x.
        let mut d = det(0, DetectionClass::Car, 0.0, 10.0, 5.0);
        d.rot_y = std::f64::consts::FRAC_PI_2;
        let c = bev_box(&d).corners();
        let span = |k: usize| {
            let v: Vec<f64> = c.iter().map(|p| p[k]).collect();
            v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
        };
        assert!((span(0) - 1.6).abs() < 1e-9 && (span(1) - 3.9).abs() < 1e-9);
    }
}
