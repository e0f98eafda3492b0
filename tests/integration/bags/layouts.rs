//! PointCloud2 field layouts and ego poses through both rosbag2 storages: bags written in the test
//! (with lidartrack's writer for the folder, hand-built point records for the data) are read back
//! and every decoded value is compared with the value put in.

use lidartrack::formats::rosbag::cdr::{
    self, ByteOrder, GeoPose, Header, OdometryPose, PointCloud2, PointField, PoseStamped,
    Quaternion, TfMessage, Time, Transform, TransformStamped, Vector3,
};
use lidartrack::formats::rosbag::{Bag, BagWriter, PoseSelector, StorageKind};
use lidartrack::source::ScanSource;
use lidartrack::types::SensorModel;

const F32: u8 = 7;
const F64: u8 = 8;
const U8: u8 = 2;
const U16: u8 = 4;
const U32: u8 = 6;

fn field(name: &str, offset: u32, datatype: u8) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    }
}

fn header(t_s: f64) -> Header {
    Header {
        stamp: Time::from_secs_f64(t_s),
        frame_id: "velodyne".into(),
    }
}

/// Little-endian f32 xyz, padding, f32 intensity, u16 ring, f32 time relative to the stamp
/// (negative: the ROS velodyne driver stamps the end of the sweep). One NaN point to drop.
fn cloud_le_f32(data: &mut Vec<u8>) -> PointCloud2<'_> {
    let pts: [(f32, f32, f32, f32, u16, f32); 3] = [
        (1.0, 2.0, 3.0, 10.0, 5, -0.05),
        (4.0, 0.0, 0.0, 20.0, 0, -0.1),
        (f32::NAN, 0.0, 0.0, 0.0, 1, 0.0),
    ];
    data.clear();
    for (x, y, z, i, r, t) in pts {
        let mut rec = [0u8; 28];
        rec[0..4].copy_from_slice(&x.to_le_bytes());
        rec[4..8].copy_from_slice(&y.to_le_bytes());
        rec[8..12].copy_from_slice(&z.to_le_bytes());
        rec[16..20].copy_from_slice(&i.to_le_bytes());
        rec[20..22].copy_from_slice(&r.to_le_bytes());
        rec[24..28].copy_from_slice(&t.to_le_bytes());
        data.extend_from_slice(&rec);
    }
    PointCloud2 {
        header: header(100.5),
        height: 1,
        width: 3,
        fields: vec![
            field("x", 0, F32),
            field("y", 4, F32),
            field("z", 8, F32),
            field("intensity", 16, F32),
            field("ring", 20, U16),
            field("time", 24, F32),
        ],
        is_bigendian: false,
        point_step: 28,
        row_step: 84,
        data,
        is_dense: false,
    }
}

/// Big-endian records, f64 xyz, u8 intensity, u32 nanosecond `t` (Ouster style), organised
/// 2 × 2 with 8 bytes of padding at the end of each row, and a (0,0,0) "no return" point.
fn cloud_be_f64(data: &mut Vec<u8>) -> PointCloud2<'_> {
    let pts: [(f64, f64, f64, u8, u32); 4] = [
        (-1.5, 0.25, 0.125, 7, 0),
        (0.0, 0.0, 0.0, 0, 1_000),
        (2.0, -3.0, 1.0, 255, 50_000_000),
        (10.0, 10.0, -1.0, 1, 99_000_000),
    ];
    data.clear();
    for (k, (x, y, z, i, t)) in pts.into_iter().enumerate() {
        let mut rec = [0u8; 32];
        rec[0..8].copy_from_slice(&x.to_be_bytes());
        rec[8..16].copy_from_slice(&y.to_be_bytes());
        rec[16..24].copy_from_slice(&z.to_be_bytes());
        rec[24] = i;
        rec[28..32].copy_from_slice(&t.to_be_bytes());
        data.extend_from_slice(&rec);
        if k % 2 == 1 {
            data.extend_from_slice(&[0xAB; 8]);
        }
    }
    PointCloud2 {
        header: header(200.0),
        height: 2,
        width: 2,
        fields: vec![
            field("x", 0, F64),
            field("y", 8, F64),
            field("z", 16, F64),
            field("intensity", 24, U8),
            field("t", 28, U32),
        ],
        is_bigendian: true,
        point_step: 32,
        row_step: 72,
        data,
        is_dense: false,
    }
}

/// f32 xyz with an absolute f64 `timestamp` in seconds (Hesai style) and no ring.
fn cloud_absolute_time(data: &mut Vec<u8>) -> PointCloud2<'_> {
    data.clear();
    for (x, t) in [(5.0f32, 300.02f64), (6.0, 300.01)] {
        let mut rec = [0u8; 24];
        rec[0..4].copy_from_slice(&x.to_le_bytes());
        rec[4..8].copy_from_slice(&1.0f32.to_le_bytes());
        rec[8..12].copy_from_slice(&(-0.5f32).to_le_bytes());
        rec[16..24].copy_from_slice(&(t + 1.7e9).to_le_bytes());
        data.extend_from_slice(&rec);
    }
    PointCloud2 {
        header: header(1.7e9 + 300.0),
        height: 1,
        width: 2,
        fields: vec![
            field("x", 0, F32),
            field("y", 4, F32),
            field("z", 8, F32),
            field("timestamp", 16, F64),
        ],
        is_bigendian: false,
        point_step: 24,
        row_step: 48,
        data,
        is_dense: true,
    }
}

fn write_clouds(dir: &std::path::Path, storage: StorageKind) {
    let mut w = BagWriter::create(dir, storage).unwrap();
    let t = w
        .add_topic("/points", "sensor_msgs/msg/PointCloud2")
        .unwrap();
    let mut buf = Vec::new();
    let a = cdr::encode(&cloud_le_f32(&mut buf), ByteOrder::Little).unwrap();
    w.write(t, 1, &a).unwrap();
    // The CDR envelope big-endian too, not only the point records.
    let b = cdr::encode(&cloud_be_f64(&mut buf), ByteOrder::Big).unwrap();
    w.write(t, 2, &b).unwrap();
    let c = cdr::encode(&cloud_absolute_time(&mut buf), ByteOrder::Little).unwrap();
    w.write(t, 3, &c).unwrap();
    w.finish().unwrap();
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

fn check_clouds(storage: StorageKind) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bag");
    write_clouds(&dir, storage);
    let bag = Bag::open(&dir).unwrap();
    assert_eq!(bag.metadata().storage, storage);
    assert_eq!(bag.count_messages().unwrap(), vec![3]);
    assert_eq!(bag.default_lidar_topic().unwrap().name, "/points");
    let mut src = bag.point_clouds("/points", SensorModel::Unknown).unwrap();

    // Cloud A: the NaN point is dropped; the scan starts at the earliest point (stamp − 0.1 s).
    let a = src.next_scan().unwrap().unwrap();
    assert_eq!(a.points.len(), 2);
    assert!(close(a.timestamp_s, 100.4, 1e-6), "{}", a.timestamp_s);
    let p = a.points[0];
    assert_eq!(
        (p.x, p.y, p.z, p.intensity, p.ring),
        (1.0, 2.0, 3.0, 10.0, 5)
    );
    assert!(close(p.time_offset_s as f64, 0.05, 1e-6));
    assert!(close(p.range_m as f64, 14f64.sqrt(), 1e-6));
    assert!(close(p.azimuth_rad as f64, 2f64.atan2(1.0), 1e-6));
    let q = a.points[1];
    assert_eq!(
        (q.x, q.intensity, q.ring, q.time_offset_s),
        (4.0, 20.0, 0, 0.0)
    );

    // Cloud B: rows with padding, big-endian f64, the (0,0,0) point dropped, u32 ns times.
    let b = src.next_scan().unwrap().unwrap();
    assert_eq!(b.points.len(), 3);
    assert!(close(b.timestamp_s, 200.0, 1e-9));
    let xs: Vec<(f32, f32, f32, f32)> = b
        .points
        .iter()
        .map(|p| (p.x, p.y, p.z, p.intensity))
        .collect();
    assert_eq!(
        xs,
        vec![
            (-1.5, 0.25, 0.125, 7.0),
            (2.0, -3.0, 1.0, 255.0),
            (10.0, 10.0, -1.0, 1.0)
        ]
    );
    let ts: Vec<f64> = b.points.iter().map(|p| p.time_offset_s as f64).collect();
    assert!(
        close(ts[0], 0.0, 1e-9) && close(ts[1], 0.05, 1e-7) && close(ts[2], 0.099, 1e-7),
        "{ts:?}"
    );

    // Cloud C: absolute times (epoch seconds) become offsets from the earliest point.
    let c = src.next_scan().unwrap().unwrap();
    assert_eq!(c.points.len(), 2);
    assert!(
        close(c.timestamp_s, 1.7e9 + 300.01, 1e-5),
        "{}",
        c.timestamp_s
    );
    assert!(close(c.points[0].time_offset_s as f64, 0.01, 1e-5));
    assert!(close(c.points[1].time_offset_s as f64, 0.0, 1e-9));
    assert_eq!(c.points[0].ring, 0);

    assert!(src.next_scan().is_none());
    assert_eq!(src.skipped().total(), 0);
}

#[test]
fn pointcloud2_layouts_from_mcap_storage() {
    check_clouds(StorageKind::Mcap);
}

#[test]
fn pointcloud2_layouts_from_sqlite_storage() {
    check_clouds(StorageKind::Sqlite);
}

fn tf(parent: &str, child: &str, t_s: f64, x: f64, y: f64, yaw: f64) -> TransformStamped {
    TransformStamped {
        header: Header {
            stamp: Time::from_secs_f64(t_s),
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 { x, y, z: 0.0 },
            rotation: Quaternion::from_yaw(yaw),
        },
    }
}

#[test]
fn ego_pose_from_odometry_posestamped_and_tf_chain() {
    use std::f64::consts::FRAC_PI_2;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("poses");
    let mut w = BagWriter::create(&dir, StorageKind::Sqlite).unwrap();
    let odom = w.add_topic("/odom", "nav_msgs/msg/Odometry").unwrap();
    let ps = w
        .add_topic("/pose", "geometry_msgs/msg/PoseStamped")
        .unwrap();
    let tf_t = w.add_topic("/tf", "tf2_msgs/msg/TFMessage").unwrap();
    let tf_s = w.add_topic("/tf_static", "tf2_msgs/msg/TFMessage").unwrap();
    for k in 0..3 {
        let t = 10.0 + k as f64;
        let mut o = cdr::encode(
            &OdometryPose {
                header: Header {
                    stamp: Time::from_secs_f64(t),
                    frame_id: "odom".into(),
                },
                child_frame_id: "base_link".into(),
                pose: GeoPose {
                    position: Vector3 {
                        x: k as f64,
                        y: 2.0 * k as f64,
                        z: 0.5,
                    },
                    orientation: Quaternion::from_yaw(0.1 * k as f64),
                },
            },
            ByteOrder::Little,
        )
        .unwrap();
        // The rest of a real Odometry: pose covariance (36 f64) and a twist with covariance.
        o.extend_from_slice(&[0u8; 36 * 8 + 6 * 8 + 36 * 8]);
        w.write(odom, (t * 1e9) as i64, &o).unwrap();
        let p = cdr::encode(
            &PoseStamped {
                header: Header {
                    stamp: Time::from_secs_f64(t),
                    frame_id: "map".into(),
                },
                pose: GeoPose {
                    position: Vector3 {
                        x: -(k as f64),
                        y: 0.0,
                        z: 0.0,
                    },
                    orientation: Quaternion::from_yaw(-0.2 * k as f64),
                },
            },
            ByteOrder::Big,
        )
        .unwrap();
        w.write(ps, (t * 1e9) as i64, &p).unwrap();
    }
    // map → odom once (static), odom → base_link moving, plus an unrelated link.
    let st = TfMessage {
        transforms: vec![tf("map", "odom", 0.0, 10.0, 0.0, FRAC_PI_2)],
    };
    w.write(tf_s, 1, &cdr::encode(&st, ByteOrder::Little).unwrap())
        .unwrap();
    for k in 0..2 {
        let t = 20.0 + k as f64;
        let m = TfMessage {
            transforms: vec![
                tf("odom", "base_link", t, 1.0 + k as f64, 0.0, 0.0),
                tf("base_link", "velodyne", t, 0.5, 0.0, 0.0),
            ],
        };
        w.write(
            tf_t,
            (t * 1e9) as i64,
            &cdr::encode(&m, ByteOrder::Little).unwrap(),
        )
        .unwrap();
    }
    w.finish().unwrap();

    let bag = Bag::open(&dir).unwrap();
    // Default: the Odometry topic.
    let (track, skipped) = bag.poses(&PoseSelector::default()).unwrap();
    assert_eq!(skipped.total(), 0);
    assert_eq!(track.poses().len(), 3);
    let p = track.poses()[2];
    assert_eq!((p.time_s, p.x_m, p.y_m, p.z_m), (12.0, 2.0, 4.0, 0.5));
    assert!(close(p.yaw_rad, 0.2, 1e-12));
    // A frame filter that matches nothing is an error naming the topic.
    let err = bag
        .poses(&PoseSelector {
            vehicle_frame: Some("other".into()),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
    assert!(err.contains("/odom"), "{err}");

    let (track, _) = bag
        .poses(&PoseSelector {
            topic: Some("/pose".into()),
            ..Default::default()
        })
        .unwrap();
    assert!(close(track.poses()[1].x_m, -1.0, 1e-12));
    assert!(close(track.poses()[2].yaw_rad, -0.4, 1e-12));

    // /tf: base_link in map = map→odom (10,0, +90°) ∘ odom→base_link (1+k, 0, 0) = (10, 1+k, +90°).
    let (track, _) = bag
        .poses(&PoseSelector {
            topic: Some("/tf".into()),
            world_frame: Some("map".into()),
            vehicle_frame: Some("base_link".into()),
        })
        .unwrap();
    assert_eq!(track.poses().len(), 2);
    for (k, p) in track.poses().iter().enumerate() {
        assert!(close(p.time_s, 20.0 + k as f64, 1e-9));
        assert!(
            close(p.x_m, 10.0, 1e-9) && close(p.y_m, 1.0 + k as f64, 1e-9),
            "{p:?}"
        );
        assert!(close(p.yaw_rad, FRAC_PI_2, 1e-9));
    }
    // The sensor frame one link further.
    let (track, _) = bag
        .poses(&PoseSelector {
            topic: Some("/tf".into()),
            world_frame: Some("odom".into()),
            vehicle_frame: Some("velodyne".into()),
        })
        .unwrap();
    assert!(close(track.poses()[0].x_m, 1.5, 1e-9));
}
