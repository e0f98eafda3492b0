//! KITTI tracking results: what AB3DMOT writes, KITTI's evaluation and `kitti-score` read.
//!
//! In: [`KittiObject`]s (camera frame, one per confirmed track per frame, with a score), or a
//! track's world-frame state plus the sequence's calibration and ego pose ([`object_from_world`]).
//! Out: `SSSS.txt` files with one line per object,
//! `frame id type truncated occluded alpha x1 y1 x2 y2 h w l x y z rot_y score`
//! (whitespace separated; box in pixels of image 2, sizes and location in metres, angles in
//! radians), sorted by frame then id.

use std::io::Write;
use std::path::Path;

use crate::kitti::dataset::{
    observation_angle, velo_yaw_to_rot_y, world_to_cam, Calib, KittiObject,
};
use lidartrack::error::{Error, Result};
use lidartrack::types::{wrap_angle, Pose};

/// The 2D box written when a 3D box cannot be projected (a corner behind the camera).
pub const NO_BOX: [f64; 4] = [-1.0, -1.0, -1.0, -1.0];

/// One result line (no newline). A missing score is written as 0.
pub fn format_line(o: &KittiObject) -> String {
    format!(
        "{} {} {} {} {} {:.6} {:.2} {:.2} {:.2} {:.2} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6} {:.6}",
        o.frame,
        o.track_id,
        o.class,
        o.truncated,
        o.occluded,
        o.alpha,
        o.bbox[0],
        o.bbox[1],
        o.bbox[2],
        o.bbox[3],
        o.dims_hwl[0],
        o.dims_hwl[1],
        o.dims_hwl[2],
        o.loc_cam[0],
        o.loc_cam[1],
        o.loc_cam[2],
        o.rot_y,
        o.score.unwrap_or(0.0)
    )
}

/// Writes `objects` to `path` (sorted by frame, then track id), creating parent folders.
/// Refuses a class name with whitespace and a `(frame, id)` pair that occurs twice, since
/// the readers could not parse or would reject such a file.
pub fn write_results(path: &Path, objects: &[KittiObject]) -> Result<()> {
    let mut sorted: Vec<&KittiObject> = objects.iter().collect();
    sorted.sort_by_key(|o| (o.frame, o.track_id));
    for (k, o) in sorted.iter().enumerate() {
        if o.class.is_empty() || o.class.contains(char::is_whitespace) {
            return Err(Error::invalid(
                "KITTI result",
                format!("class name `{}` is empty or has whitespace", o.class),
            ));
        }
        if k > 0 && (sorted[k - 1].frame, sorted[k - 1].track_id) == (o.frame, o.track_id) {
            return Err(Error::invalid(
                "KITTI result",
                format!("frame {} id {} occurs twice", o.frame, o.track_id),
            ));
        }
    }
    if let Some(parent) = path.parent() {
        if !parent.as_os_str().is_empty() {
            std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        }
    }
    let file = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = std::io::BufWriter::new(file);
    for o in sorted {
        writeln!(w, "{}", format_line(o)).map_err(|e| Error::io(path, e))?;
    }
    w.flush().map_err(|e| Error::io(path, e))
}

/// A track's state in the world frame, for writing it as a KITTI result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorldBox {
    /// Centre on the ground plane, world frame, metres.
    pub xy_world_m: [f64; 2],
    /// Height of the box's bottom centre in the velodyne frame, metres (KITTI's boxes stand on
    /// the road about 1.7 m below the sensor).
    pub z_velo_m: f64,
    /// Height, width, length, metres.
    pub dims_hwl: [f64; 3],
    /// Heading of the box's length axis in the world frame, radians.
    pub heading_world_rad: f64,
}

/// Builds a result line from a world-frame box (a coasting track's prediction): location via
/// the planar ego pose and the calibration, `rot_y` from the heading relative to the vehicle,
/// `alpha` from the location, 2D box by projecting with `P2` ([`NO_BOX`] if that fails).
/// Truncation and occlusion are unknown to a LiDAR tracker and written as 0.
pub fn object_from_world(
    calib: &Calib,
    pose: &Pose,
    frame: i64,
    track_id: i64,
    class: &str,
    b: &WorldBox,
    score: f64,
) -> KittiObject {
    let loc_cam = world_to_cam(calib, pose, b.xy_world_m, b.z_velo_m);
    let rot_y = velo_yaw_to_rot_y(wrap_angle(b.heading_world_rad - pose.yaw_rad));
    KittiObject {
        frame,
        track_id,
        class: class.to_string(),
        truncated: 0.0,
        occluded: 0,
        alpha: observation_angle(loc_cam, rot_y),
        bbox: calib
            .project_box(b.dims_hwl, loc_cam, rot_y)
            .unwrap_or(NO_BOX),
        dims_hwl: b.dims_hwl,
        loc_cam,
        rot_y,
        score: Some(score),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kitti::dataset::read_results;

    fn obj(frame: i64, id: i64, x: f64, z: f64) -> KittiObject {
        KittiObject {
            frame,
            track_id: id,
            class: "Pedestrian".into(),
            truncated: 0.0,
            occluded: 0,
            alpha: -1.25,
            bbox: [100.5, 120.25, 140.0, 250.0],
            dims_hwl: [1.7, 0.6, 0.8],
            loc_cam: [x, 1.6, z],
            rot_y: 0.123456,
            score: Some(3.5),
        }
    }

    #[test]
    fn written_lines_read_back_sorted() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("data/0003.txt");
        let objs = vec![
            obj(2, 5, 1.0, 10.0),
            obj(0, 7, -2.0, 8.5),
            obj(0, 1, 3.0, 20.0),
        ];
        write_results(&p, &objs).unwrap();
        let back = read_results(&p).unwrap();
        let keys: Vec<_> = back.iter().map(|o| (o.frame, o.track_id)).collect();
        assert_eq!(keys, vec![(0, 1), (0, 7), (2, 5)]);
        assert_eq!(back[1].loc_cam, [-2.0, 1.6, 8.5]);
        assert_eq!((back[1].score, back[1].rot_y), (Some(3.5), 0.123456));
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.lines().all(|l| l.split_whitespace().count() == 18));
    }

    #[test]
    fn refuses_what_readers_could_not_take() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.txt");
        assert!(write_results(&p, &[obj(0, 1, 0.0, 5.0), obj(0, 1, 1.0, 6.0)]).is_err());
        let mut bad = obj(0, 1, 0.0, 5.0);
        bad.class = "Big Car".into();
        assert!(write_results(&p, &[bad]).is_err());
    }
}
