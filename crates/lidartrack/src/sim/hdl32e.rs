//! Velodyne HDL-32E beam geometry and firing timing, as the simulator uses them.
//!
//! In: nothing (constants). Out: the elevation of each laser in firing order, the ring (elevation
//! rank) of each laser, and the firing time of each laser within its 46.08 µs cycle.
//!
//! The table is the sensor's standard calibration as shipped with the ROS velodyne driver
//! (`velodyne_pointcloud/params/32db.yaml`, `vert_correction` per `laser_id`, converted from
//! radians and rounded to 0.01°); a data test compares it with that file. The lasers fire
//! interleaved: even laser ids sweep the lower block (−30.67° … −10.67°), odd ids the upper block
//! (−9.33° … +10.67°), so consecutive firings alternate between the two blocks.

/// Number of lasers.
pub const NUM_LASERS: usize = 32;

/// Elevation of each laser, degrees, indexed by laser id (firing order within a cycle).
pub const ELEVATION_DEG_BY_LASER: [f64; NUM_LASERS] = [
    -30.67, -9.33, -29.33, -8.00, -28.00, -6.67, -26.67, -5.33, //
    -25.33, -4.00, -24.00, -2.67, -22.67, -1.33, -21.33, 0.00, //
    -20.00, 1.33, -18.67, 2.67, -17.33, 4.00, -16.00, 5.33, //
    -14.67, 6.67, -13.33, 8.00, -12.00, 9.33, -10.67, 10.67,
];

/// Ring (elevation rank, 0 = lowest beam) of each laser id.
pub const RING_BY_LASER: [u16; NUM_LASERS] = [
    0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23, //
    8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31,
];

/// Length of one firing cycle (all 32 lasers plus recharge), seconds.
pub const CYCLE_S: f64 = 46.08e-6;

/// Delay between consecutive lasers inside a cycle, seconds: laser `k` fires at `k × 1.152 µs`.
const LASER_STEP_S: f64 = 1.152e-6;

/// Lowest and highest allowed rotation rate, hertz (the sensor's specification).
pub const ROTATION_HZ_RANGE: (f64, f64) = (5.0, 20.0);

/// Firing time of laser `laser` relative to the start of its cycle, seconds.
pub fn laser_time_s(laser: usize) -> f64 {
    laser as f64 * LASER_STEP_S
}

/// Number of complete firing cycles in one revolution at `rotation_hz`.
pub fn cycles_per_revolution(rotation_hz: f64) -> usize {
    (1.0 / (rotation_hz * CYCLE_S)).floor() as usize
}

/// Azimuth advance per firing cycle at `rotation_hz`, radians.
pub fn azimuth_step_rad(rotation_hz: f64) -> f64 {
    std::f64::consts::TAU * rotation_hz * CYCLE_S
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_are_the_elevation_rank() {
        let mut order: Vec<usize> = (0..NUM_LASERS).collect();
        order.sort_by(|&a, &b| ELEVATION_DEG_BY_LASER[a].total_cmp(&ELEVATION_DEG_BY_LASER[b]));
        for (rank, &laser) in order.iter().enumerate() {
            assert_eq!(RING_BY_LASER[laser] as usize, rank, "laser {laser}");
        }
    }

    #[test]
    fn elevations_are_four_thirds_degree_steps() {
        // The data sheet: −30.67° … +10.67°, 32 beams evenly spaced (1.33° = 4/3° rounded).
        for laser in 0..NUM_LASERS {
            let ring = RING_BY_LASER[laser] as f64;
            let expected = -30.0 - 2.0 / 3.0 + ring * 4.0 / 3.0;
            assert!(
                (ELEVATION_DEG_BY_LASER[laser] - expected).abs() < 0.006,
                "laser {laser}: {} vs {expected}",
                ELEVATION_DEG_BY_LASER[laser]
            );
        }
    }

    #[test]
    fn ten_hz_timing() {
        // 0.1 s / 46.08 µs = 2170.1 cycles; 2170 × 32 = 69,440 rays, "about 69,000" per the spec.
        assert_eq!(cycles_per_revolution(10.0), 2170);
        assert!((azimuth_step_rad(10.0).to_degrees() - 0.165888).abs() < 1e-6);
        assert!(laser_time_s(31) < CYCLE_S);
    }
}
