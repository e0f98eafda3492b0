//! PointCloud2 decoding and Foxglove frame writing at HDL-32E scale (70,000 points per scan).
//! Run: `cargo bench --bench rosbag`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lidartrack::formats::rosbag::cdr::{self, ByteOrder, Header, PointCloud2, PointField, Time};
use lidartrack::formats::rosbag::pointcloud::{decode_points, CloudLayout};
use lidartrack::output::foxglove::{FoxgloveFrame, FoxgloveOptions, FoxgloveWriter, TrackBox};
use lidartrack::types::{Point, Pose};

const N: usize = 70_000;

/// The ROS velodyne driver's layout: x y z intensity (f32), ring (u16), time (f32), 22 bytes
/// padded to 32.
fn cloud_bytes() -> Vec<u8> {
    let mut data = Vec::with_capacity(N * 32);
    for i in 0..N {
        let a = i as f32 * 0.001;
        let mut rec = [0u8; 32];
        rec[0..4].copy_from_slice(&(10.0 * a.cos()).to_le_bytes());
        rec[4..8].copy_from_slice(&(10.0 * a.sin()).to_le_bytes());
        rec[8..12].copy_from_slice(&(-1.0f32).to_le_bytes());
        rec[12..16].copy_from_slice(&(i as f32 % 255.0).to_le_bytes());
        rec[16..18].copy_from_slice(&((i % 32) as u16).to_le_bytes());
        rec[18..22].copy_from_slice(&(-0.1 + i as f32 * 1e-6).to_le_bytes());
        data.extend_from_slice(&rec);
    }
    let f = |name: &str, offset: u32, datatype: u8| PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    };
    let pc = PointCloud2 {
        header: Header {
            stamp: Time {
                sec: 100,
                nanosec: 0,
            },
            frame_id: "velodyne".into(),
        },
        height: 1,
        width: N as u32,
        fields: vec![
            f("x", 0, 7),
            f("y", 4, 7),
            f("z", 8, 7),
            f("intensity", 12, 7),
            f("ring", 16, 4),
            f("time", 18, 7),
        ],
        is_bigendian: false,
        point_step: 32,
        row_step: 32 * N as u32,
        data: &data,
        is_dense: true,
    };
    cdr::encode(&pc, ByteOrder::Little).unwrap()
}

fn bench(c: &mut Criterion) {
    let msg = cloud_bytes();
    let mut g = c.benchmark_group("rosbag");
    g.throughput(Throughput::Elements(N as u64));
    let mut points: Vec<Point> = Vec::new();
    g.bench_function("pointcloud2_cdr_and_points_70k", |b| {
        b.iter(|| {
            let pc: PointCloud2 = cdr::decode(&msg).unwrap();
            let layout = CloudLayout::new(&pc).unwrap();
            decode_points(&pc, &layout, &mut points).unwrap()
        })
    });
    let dir = tempfile::tempdir().unwrap();
    let mut w =
        FoxgloveWriter::create(dir.path().join("b.mcap"), FoxgloveOptions::default()).unwrap();
    let labels: Vec<i32> = (0..points.len() as i32).map(|i| i % 50).collect();
    let tracks: Vec<TrackBox> = (0..30)
        .map(|id| TrackBox {
            id,
            size_m: [4.0, 2.0, 1.5],
            trail_m: vec![[0.0; 3]; 20],
            ..Default::default()
        })
        .collect();
    let mut t = 0.0;
    g.bench_function("foxglove_frame_70k_points_30_tracks", |b| {
        b.iter(|| {
            t += 0.1;
            w.write_frame(&FoxgloveFrame {
                time_s: t,
                points: &points,
                segment_labels: &labels,
                tracks: &tracks,
                ego: Pose::default(),
            })
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
