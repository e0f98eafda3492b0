//! Track boxes for the viewer: the tracks (world frame) and the segments they were last
//! assigned in; [`TrackBox`]es with a size, a height and a trail of recent positions out.
//!
//! A track knows only its ground-plane position and velocity; the box's size and height come
//! from the segment last assigned to it and are remembered while the track coasts.

use std::collections::{HashMap, HashSet, VecDeque};

use super::TrackBox;
use crate::detect::Segment;
use crate::track::Track;
use crate::types::Pose;

/// Positions kept per track for its trail.
const TRAIL_LEN: usize = 20;

/// The size and trail of every live track, remembered from frame to frame.
#[derive(Debug, Default)]
pub struct TrackBoxes {
    /// id → (size, centre height in the world frame), metres.
    shape: HashMap<u64, ([f64; 3], f64)>,
    trail: HashMap<u64, VecDeque<[f64; 3]>>,
}

impl TrackBoxes {
    /// The boxes of the confirmed `tracks` after a frame whose segments (sensor frame) were
    /// `segments`, with the ego pose `ego` and the sensor `sensor_height_m` above the ground
    /// under the vehicle. Forgets tracks that have ended.
    pub fn update(
        &mut self,
        tracks: &[Track],
        segments: &[Segment],
        ego: &Pose,
        sensor_height_m: f64,
    ) -> Vec<TrackBox> {
        let mut out = Vec::new();
        for t in tracks.iter().filter(|t| t.is_confirmed()) {
            if let Some(seg) = t.last_observation.and_then(|i| segments.get(i)) {
                let z = ego.z_m + sensor_height_m + 0.5 * (seg.bbox_min_m[2] + seg.bbox_max_m[2]);
                self.shape.insert(t.id, (seg.extent_m, z));
            }
            // A track never seen with a segment (external boxes) is drawn person-sized.
            let (size_m, z) = self
                .shape
                .get(&t.id)
                .copied()
                .unwrap_or(([0.5, 0.5, 1.7], ego.z_m + 0.85));
            let [x, y] = t.position_m();
            let v = t.velocity_mps();
            let trail = self.trail.entry(t.id).or_default();
            trail.push_back([x, y, z]);
            while trail.len() > TRAIL_LEN {
                trail.pop_front();
            }
            let speed = v[0].hypot(v[1]);
            out.push(TrackBox {
                id: t.id,
                centre_m: [x, y, z],
                size_m,
                // Below walking pace the velocity's direction is noise.
                yaw_rad: if speed > 0.3 { v[1].atan2(v[0]) } else { 0.0 },
                velocity_mps: v,
                trail_m: trail.iter().copied().collect(),
                label: format!("{:?} {} {}", t.status, t.motion, t.class.most_likely().0)
                    .to_lowercase(),
                moving: t.moving,
                class: t.class.most_likely().0,
            });
        }
        let live: HashSet<u64> = tracks.iter().map(|t| t.id).collect();
        self.shape.retain(|id, _| live.contains(id));
        self.trail.retain(|id, _| live.contains(id));
        out
    }
}
