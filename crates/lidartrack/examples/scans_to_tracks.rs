//! Scans to tracks: a folder of PCD or KITTI `.bin` scans (one file per revolution, 10 Hz) in,
//! every confirmed track of every frame out (world frame, metres).
//!
//!     cargo run --release --example scans_to_tracks -- ../shared/data/pcd/kitti-drive hdl64e
//!
//! Without a poses file the vehicle frame is the world frame, so a track's position is relative
//! to the moving vehicle; `lidartrack run --poses` shows how to add the ego poses.

use std::path::PathBuf;

use lidartrack::config::Config;
use lidartrack::dataset::folder::{FolderSource, FrameTiming};
use lidartrack::output::tracks::TrackRowSink;
use lidartrack::pipeline::{process_source, FrameLoopOptions, Pipeline};
use lidartrack::types::{Pose, PoseTrack, SensorModel};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = PathBuf::from(args.next().ok_or("usage: scans_to_tracks DIR [SENSOR]")?);
    let sensor: SensorModel = args.next().as_deref().unwrap_or("hdl32e").parse()?;

    // The paper's parameters, for this sensor.
    let mut cfg = Config::default();
    cfg.sensor.model = sensor;
    let timing = FrameTiming::Rate {
        start_s: 0.0,
        rate_hz: 10.0,
    };
    let mut source = FolderSource::open(&dir, timing)?.with_sensor(sensor);
    let mut pipeline = Pipeline::new(&cfg)?;
    let mut rows = TrackRowSink::new(0);
    let identity = PoseTrack::new(vec![Pose::default()])?;
    let summary = process_source(
        &mut source,
        &identity,
        &mut pipeline,
        &mut [&mut rows],
        FrameLoopOptions::default(),
    )?;
    println!("frame,id,x_m,y_m,moving");
    for r in &rows.rows {
        println!(
            "{},{},{:.2},{:.2},{}",
            r.frame, r.id, r.x_m, r.y_m, r.moving
        );
    }
    eprintln!(
        "{} frames, {} segments, {} track rows",
        summary.frames,
        summary.segments,
        rows.rows.len()
    );
    Ok(())
}
