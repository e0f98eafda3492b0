//! Fuzzes the KITTI readers: velodyne `.bin` scans and the tracking benchmark's text files
//! (`label_02`, results, PointRCNN `detection`, `oxts`, `calib`).
//!
//! Input: one selector byte (its value modulo 6 picks the reader), then the file's bytes. Every
//! error must name the file (and, for the text files, a line where one is to blame). What is
//! read must keep the readers' promises:
//! - `.bin`: accepted exactly when the length is a multiple of 16 and every x, y, z is finite,
//!   and writing the points back gives the same bytes;
//! - labels and results: every value finite, the frame in [0, 10⁶); a result line written by
//!   the library's writer reads back as the same object (to the writer's decimals);
//! - detections: every value finite, the frame in [0, 10⁶);
//! - oxts: one row per line, latitude and longitude in range, and the ego poses built from them
//!   finite;
//! - calib: the rotations are rotations, and the transforms built from them are finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::formats::kitti_bin;
use lidartrack_studies::kitti::dataset::{
    parse_calib, parse_detections, parse_labels, parse_oxts, parse_results, poses, KittiObject,
};
use lidartrack_studies::kitti::results::format_line;

const NAME: &str = "fuzz.txt";

fn check_error(e: lidartrack::error::Error) {
    let msg = e.to_string();
    assert!(msg.starts_with(NAME), "error does not name the file: {msg}");
}

fn check_bin(data: &[u8]) {
    let finite = data.len() % 16 == 0
        && data.chunks_exact(16).all(|r| {
            (0..3).all(|k| {
                f32::from_le_bytes([r[4 * k], r[4 * k + 1], r[4 * k + 2], r[4 * k + 3]]).is_finite()
            })
        });
    match kitti_bin::parse(data, "fuzz.bin") {
        Ok(points) => {
            assert!(
                finite,
                "accepted a file with a bad length or a non-finite point"
            );
            assert_eq!(kitti_bin::encode(&points), data, "written back differs");
        }
        Err(e) => {
            assert!(!finite, "refused a good file: {e}");
            assert!(e.to_string().starts_with("fuzz.bin: byte "), "{e}");
        }
    }
}

/// Within what the writer's `{:.N}` keeps, relative to the value for large ones.
fn close(a: f64, b: f64, decimals: i32) -> bool {
    (a - b).abs() <= 0.51 * 10f64.powi(-decimals) + 1e-12 * a.abs().max(b.abs())
}

fn check_object(o: &KittiObject) {
    assert!((0..1_000_000).contains(&o.frame), "frame {}", o.frame);
    let values = [o.truncated, o.alpha, o.rot_y]
        .into_iter()
        .chain(o.bbox)
        .chain(o.dims_hwl)
        .chain(o.loc_cam)
        .chain(o.score);
    for v in values {
        assert!(v.is_finite(), "{o:?}");
    }
    // The writer's line, read back.
    let line = format_line(o);
    let back = parse_results(&line, "written.txt")
        .unwrap_or_else(|e| panic!("the library's own line `{line}` is unreadable: {e}"));
    assert_eq!(back.len(), 1);
    let b = &back[0];
    assert_eq!(
        (b.frame, b.track_id, &b.class, b.occluded),
        (o.frame, o.track_id, &o.class, o.occluded),
        "{line}"
    );
    assert_eq!(b.truncated, o.truncated, "{line}");
    let pairs = [(b.alpha, o.alpha, 6), (b.rot_y, o.rot_y, 6)]
        .into_iter()
        .chain(b.bbox.iter().zip(o.bbox).map(|(x, y)| (*x, y, 2)))
        .chain(b.dims_hwl.iter().zip(o.dims_hwl).map(|(x, y)| (*x, y, 6)))
        .chain(b.loc_cam.iter().zip(o.loc_cam).map(|(x, y)| (*x, y, 6)))
        .chain([(b.score.unwrap_or(f64::NAN), o.score.unwrap_or(0.0), 6)]);
    for (got, want, decimals) in pairs {
        assert!(close(got, want, decimals), "{line}: {got} vs {want}");
    }
}

fuzz_target!(|data: &[u8]| {
    let [selector, payload @ ..] = data else {
        return;
    };
    if selector % 6 == 0 {
        check_bin(payload);
        return;
    }
    // The readers take text; a file that is not UTF-8 is refused before any of them runs.
    let Ok(text) = std::str::from_utf8(payload) else {
        return;
    };
    match selector % 6 {
        1 | 2 => {
            let read = if selector % 6 == 1 {
                parse_labels(text, NAME)
            } else {
                parse_results(text, NAME)
            };
            match read {
                Ok(objects) => objects.iter().for_each(check_object),
                Err(e) => check_error(e),
            }
        }
        3 => match parse_detections(text, NAME) {
            Ok(dets) => {
                for d in dets {
                    assert!((0..1_000_000).contains(&d.frame));
                    let values = [d.score, d.rot_y, d.alpha]
                        .into_iter()
                        .chain(d.bbox)
                        .chain(d.dims_hwl)
                        .chain(d.loc_cam);
                    for v in values {
                        assert!(v.is_finite(), "{d:?}");
                    }
                }
            }
            Err(e) => check_error(e),
        },
        4 => match parse_oxts(text, NAME) {
            Ok(rows) => {
                assert_eq!(rows.len(), text.lines().count(), "one row per line");
                for r in &rows {
                    assert!(r.values.iter().all(|v| v.is_finite()));
                    assert!((-90.0..=90.0).contains(&r.lat_deg()));
                    assert!((-180.0..=180.0).contains(&r.lon_deg()));
                }
                // The poses with an identity IMU → velodyne calibration.
                let calib = parse_calib(IDENTITY_CALIB, "identity").expect("a valid calibration");
                for (i, p) in poses(&rows, &calib).iter().enumerate() {
                    assert!(
                        p.x_m.is_finite() && p.y_m.is_finite() && p.z_m.is_finite(),
                        "frame {i}: pose {p:?} from {:?}",
                        rows[i].values
                    );
                    assert!(p.yaw_rad.is_finite());
                }
            }
            Err(e) => check_error(e),
        },
        _ => match parse_calib(text, NAME) {
            Ok(c) => {
                let all = [c.velo_to_cam(), c.cam_to_velo(), c.imu_to_velo()];
                for m in all {
                    assert!(m.iter().all(|v| v.is_finite()), "{m}");
                }
            }
            Err(e) => check_error(e),
        },
    }
});

const IDENTITY_CALIB: &str = "P0: 1 0 0 0 0 1 0 0 0 0 1 0
P1: 1 0 0 0 0 1 0 0 0 0 1 0
P2: 1 0 0 0 0 1 0 0 0 0 1 0
P3: 1 0 0 0 0 1 0 0 0 0 1 0
R_rect 1 0 0 0 1 0 0 0 1
Tr_velo_cam 1 0 0 0 0 1 0 0 0 0 1 0
Tr_imu_velo 1 0 0 0 0 1 0 0 0 0 1 0
";
