//! Tracker update time per frame for 10, 100, 1,000 and 5,000 simultaneous objects.
//!
//! Realistic gating sparsity: objects on a square lattice 8 m apart, each walking a circle of
//! radius 2 m at 0.98 m/s (so the scene is periodic and can run for ever), position noise 8 cm,
//! with features; most gates hold one observation. Over thousands of frames a rare object leaves
//! its gate on a noise outlier and is re-acquired by a new track, as in real data; the bench
//! checks that the track count stays within 1 % of the object count. The ego vehicle turns slowly on the spot so
//! the vehicle → world transform is exercised. Run: `cargo bench --bench track`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use lidartrack::track::{Observation, Tracker, TrackingConfig};
use lidartrack::types::Pose;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

const DT_S: f64 = 0.1;
const PERIOD_FRAMES: usize = 128;
const RADIUS_M: f64 = 2.0;

/// The ego pose of frame `k`; its heading repeats with the scene's period so that precomputed
/// observations stay consistent with it.
fn ego_at(k: usize) -> Pose {
    Pose {
        time_s: k as f64 * DT_S,
        yaw_rad: 0.02 * (k % PERIOD_FRAMES) as f64,
        ..Pose::default()
    }
}

/// One period of frames of observations for `n` objects (frame k repeats at k + 64).
fn frames(n: usize) -> Vec<Vec<Observation>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let noise = Normal::new(0.0, 0.08).unwrap();
    let side = (n as f64).sqrt().ceil() as usize;
    let omega = std::f64::consts::TAU / (PERIOD_FRAMES as f64 * DT_S);
    (0..PERIOD_FRAMES)
        .map(|k| {
            let ego = ego_at(k);
            let t = k as f64 * DT_S;
            (0..n)
                .map(|i| {
                    let (cx, cy) = ((i % side) as f64 * 8.0, (i / side) as f64 * 8.0);
                    let phase = i as f64 * 0.37;
                    let wx = cx + RADIUS_M * (omega * t + phase).cos();
                    let wy = cy + RADIUS_M * (omega * t + phase).sin();
                    let (xv, yv) = ego.world_to_vehicle(wx, wy);
                    let mut f = [0.0; 8];
                    for (j, v) in f.iter_mut().enumerate() {
                        *v = ((i * 7 + j) % 5) as f64 * 0.5 - 1.0 + 0.1 * noise.sample(&mut rng);
                    }
                    Observation {
                        position_vehicle_m: [
                            xv + noise.sample(&mut rng),
                            yv + noise.sample(&mut rng),
                        ],
                        features: Some(f),
                        source_index: i,
                        ..Observation::default()
                    }
                })
                .collect()
        })
        .collect()
}

fn bench_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("tracker_update_per_frame");
    for n in [10usize, 100, 1_000, 5_000] {
        let frames = frames(n);
        let mut tracker = Tracker::new(TrackingConfig::default()).unwrap();
        let mut k = 0usize;
        // Warm up past confirmation so the steady state is measured.
        for _ in 0..30 {
            let ego = ego_at(k);
            tracker
                .update(ego.time_s, &ego, &frames[k % PERIOD_FRAMES])
                .unwrap();
            k += 1;
        }
        assert_eq!(
            tracker.tracks().len(),
            n,
            "the benchmark scene must track every object"
        );
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                let ego = ego_at(k);
                let tracks = tracker
                    .update(ego.time_s, &ego, &frames[k % PERIOD_FRAMES])
                    .unwrap();
                k += 1;
                tracks.len()
            })
        });
        assert_eq!(
            tracker.tracks().len(),
            n,
            "objects lost during the benchmark"
        );
    }
    group.finish();
}

criterion_group!(benches, bench_update);
criterion_main!(benches);
