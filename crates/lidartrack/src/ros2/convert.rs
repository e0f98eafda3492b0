//! Between lidartrack's types and the ROS 2 messages: odometry in as an ego [`Pose`]; tracks
//! and their boxes out as `TrackedObjects` and `MarkerArray`.

use super::msgs::{
    ColorRgba, Duration, Header, Marker, MarkerArray, ObjectClassification, Odometry,
    PoseWithCovariance, Quaternion, Shape, Time, TrackedObject, TrackedObjectKinematics,
    TrackedObjects, Twist, TwistWithCovariance, Uuid, Vector3,
};
use crate::classify::SemanticClass;
use crate::output::foxglove::TrackBox;
use crate::track::{MotionState, Track};
use crate::types::Pose;

/// The ego pose (vehicle → world) an Odometry message gives.
pub(crate) fn odometry_pose(m: &Odometry) -> Pose {
    let p = &m.pose.pose;
    Pose {
        time_s: m.header.stamp.as_secs_f64(),
        x_m: p.position.x,
        y_m: p.position.y,
        z_m: p.position.z,
        yaw_rad: p.orientation.yaw_rad(),
    }
}

/// A track id as a UUID: the id in the last eight bytes, big-endian, after the fixed prefix
/// `lidartrk` (so `uuid_track_id` can tell lidartrack's ids from other trackers').
pub fn track_uuid(id: u64) -> Uuid {
    let mut uuid = [0u8; 16];
    uuid[..8].copy_from_slice(b"lidartrk");
    uuid[8..].copy_from_slice(&id.to_be_bytes());
    Uuid { uuid }
}

/// The track id in a UUID made by [`track_uuid`], `None` for any other UUID.
pub fn uuid_track_id(u: &Uuid) -> Option<u64> {
    (&u.uuid[..8] == b"lidartrk").then(|| {
        let mut b = [0u8; 8];
        b.copy_from_slice(&u.uuid[8..]);
        u64::from_be_bytes(b)
    })
}

fn label_of(c: SemanticClass) -> u8 {
    match c {
        SemanticClass::Person => ObjectClassification::LABEL_PEDESTRIAN,
        SemanticClass::Vehicle => ObjectClassification::LABEL_CAR,
        _ => ObjectClassification::LABEL_UNKNOWN,
    }
}

/// The rows of a 6 × 6 covariance (x y z roll pitch yaw) holding a 2 × 2 block for x, y and a
/// large variance for what the tracker does not estimate.
fn covariance6(xy: [[f64; 2]; 2]) -> [f64; 36] {
    let mut c = [0.0; 36];
    c[0] = xy[0][0];
    c[1] = xy[0][1];
    c[6] = xy[1][0];
    c[7] = xy[1][1];
    // z, roll, pitch, yaw: not estimated.
    for i in 2..6 {
        c[i * 6 + i] = 1e4;
    }
    c
}

/// The objects of one frame: every box in `boxes` (one per confirmed track of `tracks`, in
/// their order, as `TrackBoxes::update` gives them; world frame) with its track, stamped `stamp` in `world_frame`. Ids are offset by `id_offset` (zero
/// until the node restarts its tracker). Velocity is given in the object's frame, as Autoware
/// expects: x along the box heading.
pub fn tracked_objects(
    tracks: &[Track],
    boxes: &[TrackBox],
    stamp: Time,
    world_frame: &str,
    id_offset: u64,
) -> TrackedObjects {
    // `TrackBoxes::update` gives one box per confirmed track, in the tracks' order.
    let objects = tracks
        .iter()
        .filter(|t| t.is_confirmed())
        .zip(boxes)
        .filter(|(t, b)| t.id == b.id)
        .map(|(t, b)| {
            let (class, p) = t.class.most_likely();
            let yaw = b.yaw_rad;
            let (s, c) = yaw.sin_cos();
            let [vx, vy] = b.velocity_mps;
            let cov = |r: usize, k: usize| t.covariance[(r, k)];
            // World → object frame rotation of the position and velocity covariances.
            let rot = |a: [[f64; 2]; 2]| {
                let r = [[c, s], [-s, c]];
                let mut out = [[0.0; 2]; 2];
                for i in 0..2 {
                    for j in 0..2 {
                        out[i][j] = (0..2)
                            .map(|k| (0..2).map(|l| r[i][k] * a[k][l] * r[j][l]).sum::<f64>())
                            .sum();
                    }
                }
                out
            };
            TrackedObject {
                object_id: track_uuid(t.id + id_offset),
                existence_probability: existence(t) as f32,
                classification: vec![ObjectClassification {
                    label: label_of(class),
                    probability: p as f32,
                }],
                kinematics: TrackedObjectKinematics {
                    pose_with_covariance: PoseWithCovariance {
                        pose: super::msgs::Pose {
                            position: Vector3 {
                                x: b.centre_m[0],
                                y: b.centre_m[1],
                                z: b.centre_m[2],
                            },
                            orientation: Quaternion::from_yaw(yaw),
                        },
                        covariance: covariance6([[cov(0, 0), cov(0, 1)], [cov(1, 0), cov(1, 1)]]),
                    },
                    twist_with_covariance: TwistWithCovariance {
                        twist: Twist {
                            linear: Vector3 {
                                x: c * vx + s * vy,
                                y: -s * vx + c * vy,
                                z: 0.0,
                            },
                            angular: Vector3::default(),
                        },
                        covariance: covariance6(rot([
                            [cov(2, 2), cov(2, 3)],
                            [cov(3, 2), cov(3, 3)],
                        ])),
                    },
                    acceleration_with_covariance: TwistWithCovariance::default(),
                    // The heading is the velocity's (or 0 when slow): its sign is known.
                    orientation_availability: if vx.hypot(vy) > 0.3 { 2 } else { 0 },
                    is_stationary: matches!(t.motion, MotionState::Static | MotionState::Stopped)
                        || !t.moving,
                },
                shape: Shape {
                    shape_type: 0,
                    footprint: Vec::new(),
                    dimensions: Vector3 {
                        x: b.size_m[0],
                        y: b.size_m[1],
                        z: b.size_m[2],
                    },
                },
            }
        })
        .collect();
    TrackedObjects {
        header: Header {
            stamp,
            frame_id: world_frame.to_string(),
        },
        objects,
    }
}

/// A track's existence probability: its share of hits over its life, so a track that coasts
/// long fades. (The tracker keeps no explicit existence filter.)
fn existence(t: &Track) -> f64 {
    let frames = (t.hits + t.misses).max(1) as f64;
    (t.hits as f64 / frames).clamp(0.0, 1.0)
}

fn colour(b: &TrackBox) -> ColorRgba {
    let (r, g, bl) = match b.class {
        SemanticClass::Person => (1.0, 0.55, 0.1),
        SemanticClass::Vehicle => (0.2, 0.5, 1.0),
        _ => (0.6, 0.6, 0.6),
    };
    ColorRgba {
        r,
        g,
        b: bl,
        a: if b.moving { 0.8 } else { 0.3 },
    }
}

/// Boxes, id texts and velocity arrows for RViz or Foxglove: a `DELETEALL` first, so markers
/// of ended tracks disappear, then three markers per track (namespaces `boxes`, `ids`,
/// `velocity`, marker id = track id).
pub fn markers(boxes: &[TrackBox], stamp: Time, world_frame: &str, id_offset: u64) -> MarkerArray {
    let header = Header {
        stamp,
        frame_id: world_frame.to_string(),
    };
    let base = Marker {
        header: header.clone(),
        lifetime: Duration { sec: 1, nanosec: 0 },
        ..Marker::default()
    };
    let mut markers = vec![Marker {
        action: Marker::DELETEALL,
        ..base.clone()
    }];
    for b in boxes {
        let id = (b.id + id_offset) as i32;
        let centre = Vector3 {
            x: b.centre_m[0],
            y: b.centre_m[1],
            z: b.centre_m[2],
        };
        let pose = super::msgs::Pose {
            position: centre,
            orientation: Quaternion::from_yaw(b.yaw_rad),
        };
        markers.push(Marker {
            ns: "boxes".into(),
            id,
            marker_type: Marker::CUBE,
            action: Marker::ADD,
            pose,
            scale: Vector3 {
                x: b.size_m[0],
                y: b.size_m[1],
                z: b.size_m[2],
            },
            color: colour(b),
            ..base.clone()
        });
        markers.push(Marker {
            ns: "ids".into(),
            id,
            marker_type: Marker::TEXT_VIEW_FACING,
            action: Marker::ADD,
            pose: super::msgs::Pose {
                position: Vector3 {
                    z: centre.z + b.size_m[2] / 2.0 + 0.3,
                    ..centre
                },
                orientation: Quaternion::default(),
            },
            scale: Vector3 {
                x: 0.0,
                y: 0.0,
                z: 0.5,
            },
            color: ColorRgba {
                r: 1.0,
                g: 1.0,
                b: 1.0,
                a: 1.0,
            },
            text: format!("{} {}", b.id + id_offset, b.label),
            ..base.clone()
        });
        let [vx, vy] = b.velocity_mps;
        markers.push(Marker {
            ns: "velocity".into(),
            id,
            marker_type: Marker::ARROW,
            action: Marker::ADD,
            pose: super::msgs::Pose::default(),
            // Arrow from points: shaft diameter, head diameter, head length.
            scale: Vector3 {
                x: 0.1,
                y: 0.2,
                z: 0.2,
            },
            color: colour(b),
            points: vec![
                centre,
                Vector3 {
                    x: centre.x + vx,
                    y: centre.y + vy,
                    z: centre.z,
                },
            ],
            ..base.clone()
        });
    }
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uuid_round_trip_and_foreign_uuids() {
        for id in [0, 1, 255, 256, u64::MAX] {
            assert_eq!(uuid_track_id(&track_uuid(id)), Some(id));
        }
        assert_eq!(uuid_track_id(&Uuid { uuid: [7; 16] }), None);
        assert_eq!(&track_uuid(258).uuid[14..], &[1, 2]);
    }

    #[test]
    fn odometry_yaw_from_quaternion() {
        let mut m = Odometry::default();
        m.pose.pose.orientation = Quaternion::from_yaw(0.7);
        m.pose.pose.position.x = 3.0;
        m.header.stamp = Time {
            sec: 5,
            nanosec: 500_000_000,
        };
        let p = odometry_pose(&m);
        assert!((p.yaw_rad - 0.7).abs() < 1e-12);
        assert_eq!((p.time_s, p.x_m), (5.5, 3.0));
    }
}
