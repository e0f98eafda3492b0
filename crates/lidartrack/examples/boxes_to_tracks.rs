//! External 3D boxes to tracks: the detections of a learned detector (centre in the vehicle
//! frame, size, heading, score) and the ego pose of each frame in; tracks with stable ids in the
//! world frame out. Here two people walk past a vehicle that drives at 2 m/s.
//!
//!     cargo run --release --example boxes_to_tracks

use lidartrack::pipeline::Pipeline;
use lidartrack::track::{Observation, TrackingConfig};
use lidartrack::types::Pose;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let tracking = TrackingConfig::default();
    let mut pipeline = Pipeline::trackers_only(&tracking, &[tracking.association])?;
    for frame in 0..50 {
        let t = frame as f64 * 0.1;
        // The vehicle drives along world +x; the people walk along world y at x = 10 m and 12 m.
        let ego = Pose {
            time_s: t,
            x_m: 2.0 * t,
            ..Pose::default()
        };
        let people_world = [(10.0, -4.0 + 1.2 * t), (12.0, 3.0 - 1.0 * t)];
        let boxes: Vec<Observation> = people_world
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| {
                let (x_v, y_v) = ego.world_to_vehicle(x, y);
                Observation {
                    size_m: Some([0.6, 0.6, 1.75]),
                    score: Some(0.9),
                    ..Observation::at(x_v, y_v, i)
                }
            })
            .collect();
        let tracked = pipeline.track(t, &ego, &boxes)?;
        for tr in tracked.tracks().iter().filter(|tr| tr.is_confirmed()) {
            let [x, y] = tr.position_m();
            let [vx, vy] = tr.velocity_mps();
            println!(
                "t={t:.1} s  id {}  at ({x:.2}, {y:.2}) m  v=({vx:.2}, {vy:.2}) m/s",
                tr.id
            );
        }
    }
    Ok(())
}
