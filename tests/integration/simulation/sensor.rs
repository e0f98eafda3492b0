//! Simulator sensor model: ranges, beam elevations, firing timing.

use lidartrack::sim::hdl32e::{ELEVATION_DEG_BY_LASER, RING_BY_LASER};
use lidartrack::sim::{run, Label, Scenario};

fn wall_scenario(noise: f64, dropout: f64) -> Scenario {
    Scenario::from_toml_str(
        &format!(
            r#"
name = "wall"
duration_s = 0.1
[sensor]
range_noise_sigma_m = {noise}
dropout_probability = {dropout}
[ego]
path = [[0.0, 0.0]]
[[wall]]
x_m = 10.1
y_m = 0.0
yaw_rad = 1.5707963267948966
length_m = 30.0
width_m = 0.2
height_m = 6.0
"#
        ),
        "wall.toml",
    )
    .unwrap()
}

#[test]
fn beam_at_wall_returns_known_range_within_noise() {
    let sigma = 0.02;
    let frame = run(&wall_scenario(sigma, 0.0), 3).unwrap().next().unwrap();
    // The wall's face is the plane x = 10 (sensor frame: vehicle at the origin facing +x, the
    // sensor 1.8 m up). A ray with elevation e and azimuth a meets it at 10 / (cos e cos a).
    let mut errors = Vec::new();
    for (p, l) in frame.scan.points.iter().zip(&frame.labels) {
        if !matches!(l, Label::Static(_)) {
            continue;
        }
        let el = ELEVATION_DEG_BY_LASER[RING_BY_LASER.iter().position(|&r| r == p.ring).unwrap()]
            .to_radians();
        let az = p.azimuth_rad as f64;
        let expected = 10.0 / (el.cos() * az.cos());
        errors.push(p.range_m as f64 - expected);
    }
    assert!(errors.len() > 5000, "{} wall points", errors.len());
    let n = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let sd = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n).sqrt();
    let worst = errors.iter().fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(mean.abs() < 0.002, "mean error {mean}");
    assert!((sd - sigma).abs() < 0.1 * sigma, "noise sd {sd}");
    assert!(worst < 6.0 * sigma, "worst {worst}");
}

#[test]
fn ring_elevations_match_the_table() {
    // The HDL-32E data sheet in elevation order (ring 0 = lowest), written out by hand.
    let by_ring = [
        -30.67, -29.33, -28.00, -26.67, -25.33, -24.00, -22.67, -21.33, -20.00, -18.67, -17.33,
        -16.00, -14.67, -13.33, -12.00, -10.67, -9.33, -8.00, -6.67, -5.33, -4.00, -2.67, -1.33,
        0.00, 1.33, 2.67, 4.00, 5.33, 6.67, 8.00, 9.33, 10.67f64,
    ];
    let frame = run(&wall_scenario(0.0, 0.0), 1).unwrap().next().unwrap();
    let mut seen = [0usize; 32];
    for (p, laser) in frame.scan.points.iter().zip(&frame.lasers) {
        let el = p.elevation_rad() as f64;
        let want = by_ring[p.ring as usize].to_radians();
        assert!((el - want).abs() < 1e-4, "ring {} at {el} rad", p.ring);
        assert_eq!(RING_BY_LASER[*laser as usize], p.ring);
        seen[p.ring as usize] += 1;
    }
    // The 6 m wall 10 m away is hit by every beam up to atan(4.2 / 10) = 22.8°: all 32.
    assert!(seen.iter().all(|&n| n > 0), "{seen:?}");
}

#[test]
fn firing_times_and_azimuths_follow_the_cycle() {
    let frame = run(&wall_scenario(0.0, 0.0), 1).unwrap().next().unwrap();
    let omega = std::f64::consts::TAU * 10.0;
    for (p, laser) in frame.scan.points.iter().zip(&frame.lasers) {
        // Which cycle: the time minus the laser's slot is a multiple of 46.08 µs.
        let t = p.time_offset_s as f64;
        let cycle = ((t - *laser as f64 * 1.152e-6) / 46.08e-6).round();
        let slot = t - cycle * 46.08e-6;
        assert!((slot - *laser as f64 * 1.152e-6).abs() < 1e-8, "t {t}");
        // Clockwise from π at 10 revolutions per second.
        let az = (std::f64::consts::PI - omega * t).rem_euclid(std::f64::consts::TAU);
        let d = (az - p.azimuth_rad as f64).abs();
        assert!(d.min(std::f64::consts::TAU - d) < 1e-5);
        let from_xyz = (p.y as f64)
            .atan2(p.x as f64)
            .rem_euclid(std::f64::consts::TAU);
        let d = (from_xyz - az).abs();
        assert!(d.min(std::f64::consts::TAU - d) < 1e-4);
        assert!(t < 0.1);
    }
}

#[test]
fn dropouts_remove_the_configured_fraction() {
    let full = run(&wall_scenario(0.0, 0.0), 5).unwrap().next().unwrap();
    let some = run(&wall_scenario(0.0, 0.2), 5).unwrap().next().unwrap();
    let ratio = some.scan.points.len() as f64 / full.scan.points.len() as f64;
    assert!((ratio - 0.8).abs() < 0.01, "kept {ratio}");
}

#[test]
fn elevation_table_matches_the_ros_driver_calibration() {
    let Some(path) = crate::common::data_file(
        "elevation_table_matches_the_ros_driver_calibration",
        "velodyne/hdl32e_32db.yaml",
    ) else {
        return;
    };
    let text = std::fs::read_to_string(path).unwrap();
    let mut found = 0;
    // One "- {...}" flow mapping per laser, spread over several lines.
    for entry in text.split("- {").skip(1) {
        let get = |key: &str| -> f64 {
            let rest = entry.split(key).nth(1).unwrap();
            let value = rest
                .trim_start_matches(':')
                .split([',', '}'])
                .next()
                .unwrap();
            value.trim().parse().unwrap()
        };
        let id = get("laser_id:") as usize;
        let v = get("vert_correction:");
        assert!(
            (ELEVATION_DEG_BY_LASER[id].to_radians() - v).abs() < 1e-6,
            "laser {id}: {v} rad"
        );
        found += 1;
    }
    assert_eq!(found, 32);
}
