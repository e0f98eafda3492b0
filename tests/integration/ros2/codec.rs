//! The ROS 2 message layouts, byte for byte against Cyclone DDS's CDR encoding of the same
//! hand-built messages (tests/py/ros2_node_check.py `codec`), both ways: lidartrack's encoding
//! equals Cyclone's bytes, and Cyclone's bytes decode to the hand-built value.

use lidartrack::formats::rosbag::cdr::{self, ByteOrder};
use lidartrack::ros2::msgs::*;
use serde::{de::DeserializeOwned, Serialize};

fn header() -> Header {
    Header {
        stamp: Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        frame_id: "map".into(),
    }
}

fn v3(x: f64, y: f64, z: f64) -> Vector3 {
    Vector3 { x, y, z }
}

fn field(name: &str, offset: u32, datatype: u8) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    }
}

fn check<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(
    dir: &std::path::Path,
    name: &str,
    value: &T,
) {
    let theirs = std::fs::read(dir.join(format!("{name}.cdr"))).expect("Cyclone's bytes");
    let ours = cdr::encode(value, ByteOrder::Little).expect("encodes");
    assert_eq!(
        ours, theirs,
        "{name}: lidartrack's CDR differs from Cyclone DDS's"
    );
    let back: T = cdr::decode(&theirs).expect("Cyclone's bytes decode");
    assert_eq!(&back, value, "{name}: decoded differently");
}

#[test]
fn messages_byte_for_byte_as_cyclone_dds_encodes_them() {
    let Some(py) = super::cyclone_python("messages_byte_for_byte_as_cyclone_dds_encodes_them")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(py)
        .arg(super::script())
        .arg("codec")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", super::show(&out));

    check(
        dir.path(),
        "pointcloud2",
        &PointCloud2 {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 5,
                },
                frame_id: "velodyne".into(),
            },
            height: 1,
            width: 2,
            fields: vec![
                field("x", 0, 7),
                field("y", 4, 7),
                field("z", 8, 7),
                field("ring", 12, 4),
            ],
            is_bigendian: false,
            point_step: 14,
            row_step: 28,
            data: (0..28).collect(),
            is_dense: true,
        },
    );

    let mut pose_cov = [0.0; 36];
    let mut twist_cov = [0.0; 36];
    for i in 0..36 {
        pose_cov[i] = i as f64;
        twist_cov[i] = 0.0 - i as f64; // +0.0 at i = 0, as Python writes -0
    }
    check(
        dir.path(),
        "odometry",
        &Odometry {
            header: header(),
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose: Pose {
                    position: v3(1.5, -2.25, 0.125),
                    orientation: Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.6,
                        w: 0.8,
                    },
                },
                covariance: pose_cov,
            },
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: v3(3.0, 0.5, 0.0),
                    angular: v3(0.0, 0.0, 0.1),
                },
                covariance: twist_cov,
            },
        },
    );

    let mut cov = [0.0; 36];
    cov[0] = 0.25;
    cov[7] = 0.25;
    check(
        dir.path(),
        "tracked_objects",
        &TrackedObjects {
            header: header(),
            objects: vec![TrackedObject {
                object_id: lidartrack::ros2::track_uuid(258),
                existence_probability: 0.75,
                classification: vec![ObjectClassification {
                    label: ObjectClassification::LABEL_PEDESTRIAN,
                    probability: 0.5,
                }],
                kinematics: TrackedObjectKinematics {
                    pose_with_covariance: PoseWithCovariance {
                        pose: Pose {
                            position: v3(10.0, 20.0, 0.9),
                            orientation: Quaternion::default(),
                        },
                        covariance: cov,
                    },
                    twist_with_covariance: TwistWithCovariance {
                        twist: Twist {
                            linear: v3(1.25, 0.0, 0.0),
                            angular: Vector3::default(),
                        },
                        covariance: [0.0; 36],
                    },
                    acceleration_with_covariance: TwistWithCovariance::default(),
                    orientation_availability: 2,
                    is_stationary: false,
                },
                shape: Shape {
                    shape_type: 0,
                    footprint: vec![Point32 {
                        x: 1.0,
                        y: 2.0,
                        z: 0.0,
                    }],
                    dimensions: v3(0.5, 0.6, 1.7),
                },
            }],
        },
    );

    let delete = Marker {
        header: header(),
        action: Marker::DELETEALL,
        ..Marker::default()
    };
    check(
        dir.path(),
        "marker_array",
        &MarkerArray {
            markers: vec![
                delete,
                Marker {
                    header: header(),
                    ns: "boxes".into(),
                    id: 258,
                    marker_type: Marker::CUBE,
                    action: Marker::ADD,
                    pose: Pose {
                        position: v3(1.0, 2.0, 3.0),
                        orientation: Quaternion::default(),
                    },
                    scale: v3(0.5, 0.6, 1.7),
                    color: ColorRgba {
                        r: 1.0,
                        g: 0.5,
                        b: 0.25,
                        a: 0.75,
                    },
                    lifetime: Duration { sec: 1, nanosec: 0 },
                    points: vec![v3(1.0, 2.0, 3.0), v3(2.0, 2.0, 3.0)],
                    text: "258 person".into(),
                    ..Marker::default()
                },
            ],
        },
    );

    check(
        dir.path(),
        "diagnostic_array",
        &DiagnosticArray {
            header: header(),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "lidartrack: tracker".into(),
                message: "a problem".into(),
                hardware_id: String::new(),
                values: vec![
                    KeyValue {
                        key: "clouds received".into(),
                        value: "7".into(),
                    },
                    KeyValue {
                        key: "tracker resets".into(),
                        value: "0".into(),
                    },
                ],
            }],
        },
    );
}
