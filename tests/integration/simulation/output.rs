//! The simulation folder: same seed → same bytes, and the folder reads back through the scan
//! source and the sim reader.

use std::path::Path;

use lidartrack::sim::{self, occlusion_intervals, read_folder, write_folder, Scenario, SimFrame};
use lidartrack::source::ScanSource;

fn write(dir: &Path, scenario: &Scenario, seed: u64, frames: usize) -> Vec<SimFrame> {
    let run: Vec<SimFrame> = sim::run(scenario, seed)
        .unwrap()
        .with_frames(frames)
        .collect();
    write_folder(dir, scenario, seed, run.clone().into_iter(), |_| {}).unwrap();
    run
}

fn all_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for sub in ["", "velodyne", "sidecar"] {
        let d = dir.join(sub);
        let mut names: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_file())
            .collect();
        names.sort();
        for p in names {
            out.push((
                p.strip_prefix(dir).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    out
}

#[test]
fn same_seed_gives_identical_bytes() {
    let scenario = Scenario::builtin("crowd").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    write(&a, &scenario, 42, 3);
    write(&b, &scenario, 42, 3);
    write(&c, &scenario, 43, 3);
    let (fa, fb, fc) = (all_files(&a), all_files(&b), all_files(&c));
    assert_eq!(fa.len(), 3 * 2 + 5);
    assert!(fa == fb, "same seed, different output");
    let differ = fa
        .iter()
        .zip(&fc)
        .filter(|(x, y)| x.1 != y.1)
        .map(|(x, _)| x.0.clone())
        .collect::<Vec<_>>();
    // Another seed changes noise (scans, sidecars, GPS) but not the true poses.
    assert!(differ.iter().any(|n| n.starts_with("velodyne")));
    assert!(differ.contains(&"poses_gps.csv".to_string()));
    assert!(!differ.contains(&"poses.csv".to_string()));
}

#[test]
fn folder_round_trips_through_the_readers() {
    let scenario = Scenario::builtin("behind-pole").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let frames = write(tmp.path(), &scenario, 5, 4);
    let folder = read_folder(tmp.path()).unwrap();
    assert_eq!(folder.scenario, scenario);
    assert_eq!(folder.frame_times_s.len(), 4);
    let mut scans = folder.scans().unwrap();
    for f in &frames {
        let scan = scans.next_scan().unwrap().unwrap();
        assert_eq!(scan.timestamp_s, f.scan.timestamp_s);
        assert_eq!(scan.points.len(), f.scan.points.len());
        for (p, q) in scan.points.iter().zip(&f.scan.points) {
            assert_eq!((p.x, p.y, p.z, p.intensity), (q.x, q.y, q.z, q.intensity));
            assert_eq!((p.ring, p.time_offset_s), (q.ring, q.time_offset_s));
            assert!((p.range_m - q.range_m).abs() < 1e-4);
        }
        let (_, labels, lasers) = folder.read_frame(f.index).unwrap();
        assert_eq!(labels, f.labels);
        assert_eq!(lasers, f.lasers);
        assert_eq!(folder.true_poses[f.index], f.true_pose);
        let truth: Vec<_> = folder.truth_of_frame(f.index).copied().collect();
        assert_eq!(truth, f.ground_truth);
    }
    assert!(scans.next_scan().is_none());
    let gps: Vec<_> = frames.iter().flat_map(|f| f.gps_samples.clone()).collect();
    assert_eq!(folder.gps_poses, gps);
    // 0.4 s at 20 Hz.
    assert_eq!(gps.len(), 8);
    // The plain KITTI reader sees the same folder's scans (without rings).
    let mut plain = lidartrack::dataset::folder::FolderSource::open(
        &tmp.path().join("velodyne"),
        lidartrack::dataset::folder::FrameTiming::Rate {
            start_s: 0.0,
            rate_hz: 10.0,
        },
    )
    .unwrap();
    let first = plain.next_scan().unwrap().unwrap();
    assert_eq!(first.points.len(), frames[0].scan.points.len());
    let _ = occlusion_intervals(&folder.ground_truth, &folder.true_poses, 0, 25.0);
}

#[test]
fn truncated_sidecar_is_reported_with_file_and_offset() {
    let scenario = Scenario::builtin("behind-pole").unwrap();
    let tmp = tempfile::tempdir().unwrap();
    write(tmp.path(), &scenario, 5, 1);
    let side = tmp.path().join("sidecar/000000.bin");
    let mut bytes = std::fs::read(&side).unwrap();
    bytes.truncate(bytes.len() - 5);
    std::fs::write(&side, &bytes).unwrap();
    let folder = read_folder(tmp.path()).unwrap();
    let err = folder.read_frame(0).unwrap_err().to_string();
    assert!(err.contains("sidecar/000000.bin: byte"), "{err}");
    let mut scans = folder.scans().unwrap();
    assert!(scans.next_scan().is_none());
    assert_eq!(scans.skipped().total(), 1);
}

#[test]
fn gps_noise_has_the_configured_spread() {
    let mut scenario = Scenario::builtin("paper-crossing").unwrap();
    scenario.gps.rate_hz = 100.0;
    let run = sim::run(&scenario, 3).unwrap().with_frames(100);
    let sim_scene = lidartrack::sim::Scene::new(&scenario).unwrap();
    let mut dx = Vec::new();
    let mut dyaw = Vec::new();
    for f in run {
        assert!(f.gps_pose.unwrap().time_s <= f.scan.timestamp_s);
        for g in f.gps_samples {
            let t = sim_scene.ego_pose(g.time_s);
            dx.push(g.x_m - t.x_m);
            dyaw.push(g.yaw_rad - t.yaw_rad);
        }
    }
    assert_eq!(dx.len(), 1000);
    let sd = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt();
    assert!((sd(&dx) - 0.05).abs() < 0.006, "{}", sd(&dx));
    assert!((sd(&dyaw) - 0.005).abs() < 0.0006, "{}", sd(&dyaw));
}
