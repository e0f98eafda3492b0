//! Detection benchmarks (criterion, one thread): the full pipeline and clustering alone on the
//! real HDL-32E scan and a KITTI scan, and the pipeline at 0.5×/1×/2×/4× the points.
//! Real files come from `LIDARTRACK_TEST_DATA` (default `../shared/data`); a missing file skips
//! its benchmark with a message.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use lidartrack::dataset::scan_file::{read_scan_file, resample};
use lidartrack::detect::{DetectionConfig, Detector};
use lidartrack::types::{Scan, SensorModel};

fn data(rel: &str) -> Option<PathBuf> {
    let root = std::env::var_os("LIDARTRACK_TEST_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data"));
    let p = root.join(rel);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("SKIP: {} not found", p.display());
        None
    }
}

fn load(rel: &str, sensor: SensorModel) -> Option<Scan> {
    Some(read_scan_file(&data(rel)?, sensor).ok()?.scan)
}

fn bench(c: &mut Criterion) {
    let cfg = DetectionConfig::default();
    let mut g = c.benchmark_group("detect");
    g.sample_size(30);
    for (name, rel, sensor) in [
        (
            "hdl32e_251370668",
            "pcd/hdl32e/251370668.pcd",
            SensorModel::Hdl32e,
        ),
        (
            "kitti_0000000000",
            "pcd/kitti-drive/0000000000.pcd",
            SensorModel::Hdl64e,
        ),
    ] {
        let Some(scan) = load(rel, sensor) else {
            continue;
        };
        let mut det = Detector::new(&cfg).unwrap();
        g.throughput(Throughput::Elements(scan.points.len() as u64));
        g.bench_function(BenchmarkId::new("pipeline", name), |b| {
            b.iter(|| det.detect(&scan).unwrap().len())
        });
        g.bench_function(BenchmarkId::new("cluster_only", name), |b| {
            b.iter(|| det.cluster_only(&scan).unwrap().len())
        });
        if sensor == SensorModel::Hdl32e {
            for factor in [0.5, 1.0, 2.0, 4.0] {
                let dense = Scan {
                    points: resample(&scan.points, factor),
                    ..scan.clone()
                };
                g.throughput(Throughput::Elements(dense.points.len() as u64));
                g.bench_function(BenchmarkId::new("pipeline_scaled", factor), |b| {
                    b.iter(|| det.detect(&dense).unwrap().len())
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
