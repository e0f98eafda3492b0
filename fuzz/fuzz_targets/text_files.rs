//! Fuzzes the remaining readers of outside text and bytes: the evaluation CSV (`eval`'s ground
//! truth and tracks), ego-pose files (CSV or KITTI odometry rows), recorded trajectories
//! (`t,id,x,y`), LiDARNet segment CSVs, the simulator's per-point sidecar, the Velodyne ROS
//! calibration YAML and `$GPRMC` sentences.
//!
//! Input: one selector byte (its value modulo 7 picks the reader), then the file's bytes. Every
//! error of a file reader must name the file. What is read must keep the readers' promises:
//! - evaluation rows: positions finite, no `(frame, id)` twice;
//! - poses: every field finite, at least one pose; KITTI rows only with frame times, one per row;
//! - trajectories: samples finite, in increasing time per person;
//! - LiDARNet points: finite, in metres (also with a unit that scales them), at least one;
//! - sidecar: one record per 12 bytes, time offsets finite and ≥ 0;
//! - calibration: at least one laser, every correction finite;
//! - `$GPRMC`: latitude in [−90, 90], longitude in [−180, 180], time of day in [0, 86 400].
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::dataset::folder::{parse_poses, FrameTiming};
use lidartrack::dataset::lidarnet::parse_segment_csv;
use lidartrack::dataset::trajectories::Trajectories;
use lidartrack::sensor::velodyne::calibration::Calibration;
use lidartrack::sensor::velodyne::position::parse_gprmc;
use lidartrack::sim::folder::parse_sidecar;
use lidartrack::types::SensorModel;

const NAME: &str = "fuzz.txt";

fn check_error(e: lidartrack::error::Error) {
    let msg = e.to_string();
    assert!(msg.starts_with(NAME), "error does not name the file: {msg}");
}

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

fuzz_target!(|data: &[u8]| {
    let Some((&selector, body)) = data.split_first() else {
        return;
    };
    match selector % 7 {
        0 => match lidartrack::eval::csv::read_rows_from(body, NAME) {
            Ok(rows) => {
                let mut keys = std::collections::HashSet::new();
                for r in &rows {
                    assert!(r.x_m.is_finite() && r.y_m.is_finite(), "{r:?}");
                    assert!(keys.insert((r.frame, r.id)), "(frame, id) twice: {r:?}");
                }
            }
            Err(e) => check_error(e),
        },
        1 => {
            let Some(t) = text(body) else { return };
            let timing = FrameTiming::Rate {
                start_s: 0.0,
                rate_hz: 10.0,
            };
            for timing in [None, Some(&timing)] {
                match parse_poses(t, NAME, timing) {
                    Ok(poses) => {
                        assert!(!poses.is_empty());
                        for p in &poses {
                            assert!(
                                [p.time_s, p.x_m, p.y_m, p.z_m, p.yaw_rad]
                                    .iter()
                                    .all(|v| v.is_finite()),
                                "{p:?}"
                            );
                        }
                    }
                    Err(e) => check_error(e),
                }
            }
        }
        2 => {
            let Some(t) = text(body) else { return };
            match Trajectories::parse(t, NAME) {
                Ok(tr) => {
                    for samples in tr.people.values() {
                        for s in samples {
                            assert!(
                                s.t_s.is_finite() && s.x_m.is_finite() && s.y_m.is_finite(),
                                "{s:?}"
                            );
                        }
                        assert!(
                            samples.windows(2).all(|w| w[0].t_s < w[1].t_s),
                            "samples not in increasing time"
                        );
                    }
                }
                Err(e) => check_error(e),
            }
        }
        3 => {
            let Some(t) = text(body) else { return };
            for unit_m in [1.0, 1e3] {
                match parse_segment_csv(t, NAME, unit_m) {
                    Ok(points) => {
                        assert!(!points.is_empty());
                        assert!(points.iter().flatten().all(|v| v.is_finite()));
                    }
                    Err(e) => check_error(e),
                }
            }
        }
        4 => match parse_sidecar(body, NAME) {
            Ok(records) => {
                assert_eq!(records.len() * 12, body.len());
                for r in &records {
                    assert!(
                        r.time_offset_s.is_finite() && r.time_offset_s >= 0.0,
                        "{r:?}"
                    );
                }
            }
            Err(e) => check_error(e),
        },
        5 => {
            let Some(t) = text(body) else { return };
            match Calibration::from_ros_yaml_str(t, NAME, SensorModel::Hdl32e) {
                Ok(c) => {
                    assert!(!c.lasers.is_empty());
                    for l in &c.lasers {
                        assert!(
                            [
                                l.vert_rad,
                                l.rot_rad,
                                l.dist_correction_m,
                                l.vert_offset_m,
                                l.horiz_offset_m
                            ]
                            .iter()
                            .all(|v| v.is_finite()),
                            "{l:?}"
                        );
                    }
                }
                Err(e) => check_error(e),
            }
        }
        _ => {
            let Some(t) = text(body) else { return };
            if let Ok(g) = parse_gprmc(t) {
                assert!((-90.0..=90.0).contains(&g.latitude_deg), "{g:?}");
                assert!((-180.0..=180.0).contains(&g.longitude_deg), "{g:?}");
                assert!((0.0..=86_400.0).contains(&g.utc_time_of_day_s), "{g:?}");
            }
        }
    }
});
