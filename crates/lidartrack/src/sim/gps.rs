//! The GPS/INS model: noisy samples of the true vehicle pose.
//!
//! In: the scene (true ego pose over time, the `[gps]` parameters) and the seed. Out: the
//! samples whose times fall in one frame's interval and the latest sample at or before the
//! frame time. Sample `k` is at `k / rate_hz` and has its own random stream, so any sample, and
//! so any frame, can be computed alone: the frames of a run need not be simulated in order.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use super::Scene;
use crate::types::Pose;

/// Random streams of the GPS samples start here, far above those of the frames (one per frame
/// index), so the two never share a stream.
const GPS_STREAM_BASE: u64 = 1 << 40;

fn sample(scene: &Scene, seed: u64, k: u64) -> Pose {
    let g = &scene.scenario.gps;
    let t = k as f64 / g.rate_hz;
    let truth = scene.ego_pose(t);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(GPS_STREAM_BASE + k);
    let n = |rng: &mut ChaCha8Rng| -> f64 { StandardNormal.sample(rng) };
    Pose {
        time_s: t,
        x_m: truth.x_m + g.position_sigma_m * n(&mut rng),
        y_m: truth.y_m + g.position_sigma_m * n(&mut rng),
        z_m: truth.z_m,
        yaw_rad: crate::types::wrap_angle(truth.yaw_rad + g.heading_sigma_rad * n(&mut rng)),
    }
}

/// Replaces `samples` with the samples in `[t0, t1)` and returns the latest at or before `t0`
/// (`None`, and no samples, with GPS off).
pub(super) fn frame_samples(
    scene: &Scene,
    seed: u64,
    t0: f64,
    t1: f64,
    samples: &mut Vec<Pose>,
) -> Option<Pose> {
    samples.clear();
    let rate = scene.scenario.gps.rate_hz;
    if rate <= 0.0 {
        return None;
    }
    // Sample k is at k / rate; small tolerance so 0.3 × 10 does not become 2.9999.
    let first = (t0 * rate - 1e-9).ceil().max(0.0) as u64;
    let mut k = first;
    while (k as f64) / rate < t1 - 1e-9 {
        samples.push(sample(scene, seed, k));
        k += 1;
    }
    let latest = (t0 * rate + 1e-9).floor() as u64;
    Some(sample(scene, seed, latest))
}
