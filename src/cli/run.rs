//! `lidartrack run`: any supported input through the whole pipeline to track files, with
//! metrics when ground truth is known.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use lidartrack::config::Config;
use lidartrack::detect::rings;
use lidartrack::eval::{self, MetricsOptions, Row};
use lidartrack::experiment::people_truth;
use lidartrack::output::tracks::{self, TrackRow};
use lidartrack::pipeline::Pipeline;
use lidartrack::sensor::folder::{read_poses, FolderSource, FrameTiming, PointReader};
use lidartrack::sensor::{kitti_bin, pcd, ScanSource, SkipCounts};
use lidartrack::sim;
use lidartrack::track::{AssociationMode, TrackStatus};
use lidartrack::types::{Point, Pose, PoseTrack, SensorModel};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Mode {
    /// Plain GNN on the kinematic score.
    Conventional,
    /// The paper's: the geometric model decides ambiguous groups.
    Enhanced,
}

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    lidartrack simulate --out out/sim && lidartrack run --input out/sim --out out/run\n  \
    lidartrack run --input scans/ --poses poses.csv --rate 10 --sensor hdl64e --out out/run\n  \
    lidartrack run --input out/sim --mode conventional --config my.toml --out out/conv\n\n\
Inputs: a folder written by `lidartrack simulate` (scans, GPS/INS poses and ground truth are\n\
picked up by themselves), or a folder of .pcd / .bin scans in name order with --poses\n\
(CSV time,x,y,yaw or KITTI odometry 3x4 rows) and --rate.\n\
Outputs in --out: tracks.csv (frame,id,x,y,...), tracks.jsonl (full state and covariance),\n\
metrics.json when ground truth is known (as `lidartrack eval --json`).")]
pub struct RunArgs {
    /// Input: a simulation folder or a folder of scans.
    #[arg(long, value_name = "PATH")]
    input: PathBuf,
    /// Ego poses (vehicle → world): CSV time,x,y,yaw (seconds, metres, radians) or KITTI
    /// odometry rows. Without poses the vehicle frame is taken as the world frame.
    #[arg(long, value_name = "FILE")]
    poses: Option<PathBuf>,
    /// Frame rate of a folder of scans without times, hertz.
    #[arg(long, default_value_t = 10.0, value_name = "HZ")]
    rate: f64,
    /// Sensor model (ring inference for clouds without rings); default from the config.
    #[arg(long, value_name = "MODEL")]
    sensor: Option<SensorModel>,
    /// Configuration file.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Association mode (default from the config: enhanced).
    #[arg(long, value_enum)]
    mode: Option<Mode>,
    /// Ground truth CSV frame,id,x,y (world metres) to score against.
    #[arg(long, value_name = "GT.csv")]
    gt: Option<PathBuf>,
    /// Matching distance for the metrics, metres.
    #[arg(long, default_value_t = 1.0, value_name = "METRES")]
    max_dist: f64,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

/// What an input provides.
struct Input {
    source: Box<dyn ScanSource>,
    poses: Option<PoseTrack>,
    truth: Option<Vec<Row>>,
    /// Score only moving tracks (simulated people).
    moving_only: bool,
}

fn read_pcd_points(path: &Path) -> lidartrack::Result<Vec<Point>> {
    Ok(pcd::read_pcd(path)?.points)
}

fn open_input(args: &RunArgs, cfg: &mut Config) -> anyhow::Result<Input> {
    let path = &args.input;
    if !path.exists() {
        bail!("{}: no such file or folder", path.display());
    }
    if path.is_dir() && path.join("scenario.toml").is_file() {
        let folder = sim::read_folder(path)?;
        // The simulator freezes the scene at each frame's time: nothing to deskew.
        cfg.sensor.deskew = false;
        let truth = people_truth(&folder.ground_truth, cfg.detection.min_points as u32);
        let poses = if folder.gps_poses.is_empty() {
            PoseTrack::new(folder.true_poses.clone())?
        } else {
            PoseTrack::new(folder.gps_poses.clone())?
        };
        return Ok(Input {
            source: Box::new(folder.scans()?),
            poses: Some(poses),
            truth: Some(truth),
            moving_only: true,
        });
    }
    if path.is_dir() {
        let timing = FrameTiming::Rate {
            start_s: 0.0,
            rate_hz: args.rate,
        };
        let readers: Vec<(String, PointReader)> = vec![
            ("bin".to_string(), kitti_bin::read as PointReader),
            ("pcd".to_string(), read_pcd_points as PointReader),
        ];
        let sensor = args.sensor.unwrap_or(cfg.sensor.model);
        let source = FolderSource::open_with(path, timing.clone(), readers)?.with_sensor(sensor);
        if source.files().is_empty() {
            bail!("{}: no .pcd or .bin scans in this folder", path.display());
        }
        let poses = match &args.poses {
            Some(p) => Some(PoseTrack::new(read_poses(p, Some(&timing))?)?),
            None => None,
        };
        return Ok(Input {
            source: Box::new(source),
            poses,
            truth: None,
            moving_only: false,
        });
    }
    bail!(
        "{}: not a supported input (a simulation folder or a folder of .pcd/.bin scans)",
        path.display()
    )
}

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let mut cfg = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => Config::default(),
    };
    if let Some(m) = args.mode {
        cfg.tracking.association = match m {
            Mode::Conventional => AssociationMode::Conventional,
            Mode::Enhanced => AssociationMode::Enhanced,
        };
    }
    if let Some(s) = args.sensor {
        cfg.sensor.model = s;
    }
    let mut input = open_input(&args, &mut cfg)?;
    if let Some(gt) = &args.gt {
        input.truth = Some(eval::csv::read_rows(gt)?);
        input.moving_only = false;
    }
    if input.poses.is_none() {
        eprintln!(
            "lidartrack run: no ego poses given: the vehicle frame is used as the world frame"
        );
    }
    let poses = match input.poses.take() {
        Some(p) => p,
        None => PoseTrack::new(vec![Pose::default()])?,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;

    let mut pipeline = Pipeline::new(&cfg)?;
    let mut rows: Vec<TrackRow> = Vec::new();
    let mut frames = 0usize;
    let mut segments = 0usize;
    let started = std::time::Instant::now();
    while let Some(scan) = input.source.next_scan() {
        let mut scan = scan?;
        if scan.sensor == SensorModel::Unknown {
            scan.sensor = cfg.sensor.model;
        }
        if !scan.points.is_empty() && scan.points.iter().all(|p| p.ring == 0) {
            rings::infer_rings(&mut scan.points, scan.sensor);
        }
        let frame = frames;
        let result = pipeline
            .process(&scan, &poses)
            .with_context(|| format!("frame {frame}"))?;
        segments += result.segments.len();
        for t in result.tracks {
            if t.status != TrackStatus::Tentative {
                rows.push(TrackRow::new(frame, scan.timestamp_s, t));
            }
        }
        frames += 1;
    }
    let elapsed = started.elapsed().as_secs_f64();
    let skipped: SkipCounts = input.source.skipped();

    tracks::write_csv(&args.out.join("tracks.csv"), &rows)?;
    tracks::write_jsonl(&args.out.join("tracks.jsonl"), &rows)?;
    let ids: std::collections::BTreeSet<u64> = rows.iter().map(|r| r.id).collect();
    println!(
        "lidartrack run: {frames} frames, {segments} segments, {} confirmed tracks in {elapsed:.2} s \
         ({:.0} frames/s); input skipped: {skipped}",
        ids.len(),
        frames as f64 / elapsed.max(1e-9)
    );
    if let Some(truth) = &input.truth {
        let hyp: Vec<Row> = rows
            .iter()
            .filter(|r| !input.moving_only || r.moving)
            .map(|r| Row {
                frame: r.frame as i64,
                id: r.id as i64,
                x_m: r.x_m,
                y_m: r.y_m,
            })
            .collect();
        let m = eval::evaluate(
            truth,
            &hyp,
            &MetricsOptions {
                max_dist_m: args.max_dist,
                ..MetricsOptions::default()
            },
        )?;
        let path = args.out.join("metrics.json");
        std::fs::write(&path, serde_json::to_string_pretty(&m)? + "\n")
            .with_context(|| format!("writing {}", path.display()))?;
        println!(
            "MOTA {:.1} %  IDF1 {:.1} %  HOTA {:.1} %  IDSW {}  FP {}  FN {}  (metrics.json)",
            100.0 * m.mota,
            100.0 * m.idf1,
            100.0 * m.hota,
            m.idsw,
            m.fp,
            m.fn_
        );
    }
    println!("wrote {}", args.out.display());
    Ok(())
}
