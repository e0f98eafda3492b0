//! `lidartrack kitti`: runs the tracker on KITTI tracking's PointRCNN detections (external-
//! detection mode), writes the tracks (world-frame CSV and KITTI results) and scores them with
//! kitti-score's rule against the labels.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use clap::{Args, ValueEnum};
use lidartrack::config::Config;
use lidartrack::eval::{self, Metrics, Row};
use lidartrack::output::kitti_results::{self, WorldBox};
use lidartrack::sensor::kitti_tracking::{
    self as kt, Detection, DetectionClass, KittiObject, Sequence,
};
use lidartrack::track::{Observation, TrackStatus, Tracker, TrackingConfig};

#[derive(Debug, Clone, Copy, ValueEnum)]
#[value(rename_all = "PascalCase")]
enum Class {
    Pedestrian,
    Car,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack kitti --data ../shared/data/kitti-tracking --seq 0017 --class Pedestrian --out out/kitti-ped\n  \
                        lidartrack kitti --data ../shared/data/kitti-tracking --seq all --class Car --out out/kitti-car\n\n\
Writes OUT/data/SSSS.txt (KITTI tracking results, camera frame), OUT/tracks_SSSS.csv (frame,id,x,y\n\
world frame) and OUT/metrics.json ({\"SSSS\": {...}, \"all\": {...}}, kitti-score's rule:\n\
Pedestrian 1 m, Car 2 m, camera ground plane). See docs/evaluation.md."
)]
pub struct KittiArgs {
    /// A folder laid out like shared/data/kitti-tracking (calib/, oxts/, label_02/, detection/).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Sequence number (e.g. 0017); repeat for several, or `all` for every calib/*.txt.
    #[arg(long, value_name = "SSSS", required = true)]
    seq: Vec<String>,
    /// Object class to track and score (Pedestrian or Car; case-insensitive).
    #[arg(long, value_enum, ignore_case = true)]
    class: Class,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Drop detections whose PointRCNN score is below this [default: the class preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    min_score: Option<f64>,
    /// Detections below this score may update tracks but start none [default: the preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    birth_min_score: Option<f64>,
    /// Write a track only while its confidence (mean score of the detections it was updated
    /// with so far) is at least this [default: the preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    min_confidence: Option<f64>,
    /// Write a confirmed track for at most this many frames while it coasts (predicted box);
    /// 0 = only frames in which it was updated [default: the preset's].
    #[arg(long, value_name = "FRAMES")]
    output_coasting_frames: Option<u64>,
    /// Configuration file; its [tracking] section replaces the class preset's tracking values.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Association mode (overrides the configuration).
    #[arg(long, value_enum)]
    mode: Option<super::ModeArg>,
}

/// Per-class KITTI settings: the tracker's configuration plus what is fed to it and written.
/// Tuned on the training split with `scripts/kitti_sweep.sh` (docs/evaluation.md).
#[derive(Debug, Clone)]
pub struct Preset {
    /// The [tracking] section for this class.
    pub tracking: TrackingConfig,
    /// Detections below this PointRCNN score are dropped.
    pub min_score: f64,
    /// A track is written only while its mean detection score is at least this.
    pub min_confidence: f64,
    /// Frames a coasting confirmed track is still written (predicted box).
    pub output_coasting_frames: u64,
}

/// The preset for `class` (values and how they were found: docs/evaluation.md).
pub fn preset(class: DetectionClass) -> Preset {
    let base = TrackingConfig::default();
    match class {
        // scripts/kitti_sweep.sh Pedestrian: best MOTA + IDF1 + HOTA of the grid in
        // docs/evaluation.md (of two settings tied within 0.05, the one with the higher MOTA).
        DetectionClass::Pedestrian => Preset {
            tracking: TrackingConfig {
                process_noise_psd_m2_s3: 0.5,
                measurement_noise_m2: 0.02,
                gate_chi2: 9.21,
                confirm_hits: 3,
                confirm_window: 3,
                max_coast_s: 4.0,
                occluded_max_coast_s: 4.0,
                birth_min_score: Some(2.5),
                ..base
            },
            min_score: 1.5,
            min_confidence: 2.5,
            output_coasting_frames: 2,
        },
        // scripts/kitti_sweep.sh Car, the same criterion.
        _ => Preset {
            tracking: TrackingConfig {
                process_noise_psd_m2_s3: 0.25,
                measurement_noise_m2: 0.1,
                gate_chi2: 40.0,
                confirm_hits: 1,
                confirm_window: 3,
                max_coast_s: 1.0,
                occluded_max_coast_s: 1.0,
                birth_min_score: Some(4.0),
                ..base
            },
            min_score: 0.0,
            min_confidence: 3.0,
            output_coasting_frames: 0,
        },
    }
}

fn sequences(data: &Path, given: &[String]) -> anyhow::Result<Vec<u32>> {
    if given.iter().any(|s| s == "all") {
        let dir = data.join("calib");
        let mut out = Vec::new();
        for e in std::fs::read_dir(&dir).with_context(|| format!("reading {}", dir.display()))? {
            let name = e?.file_name().to_string_lossy().to_string();
            if let Some(stem) = name.strip_suffix(".txt") {
                if let Ok(n) = stem.parse::<u32>() {
                    out.push(n);
                }
            }
        }
        out.sort_unstable();
        anyhow::ensure!(!out.is_empty(), "{}: no SSSS.txt files", dir.display());
        return Ok(out);
    }
    given
        .iter()
        .map(|s| {
            s.parse::<u32>()
                .with_context(|| format!("--seq {s}: not a sequence number (or `all`)"))
        })
        .collect()
}

/// What was run on one sequence.
struct SeqRun {
    results: Vec<KittiObject>,
    tracks_world: Vec<Row>,
    frames: usize,
    tracking_s: f64,
}

fn run_sequence(
    seq: &Sequence,
    detections: &[Detection],
    class: DetectionClass,
    cfg: &TrackingConfig,
    min_confidence: f64,
    output_coasting_frames: u64,
) -> anyhow::Result<SeqRun> {
    let mut by_frame: HashMap<i64, Vec<&Detection>> = HashMap::new();
    for d in detections {
        by_frame.entry(d.frame).or_default().push(d);
    }
    let mut tracker = Tracker::new(cfg.clone())?;
    let mut obs = Vec::new();
    // Last detection each track was updated with, for coasting boxes.
    let mut last_det: HashMap<u64, (Detection, f64)> = HashMap::new();
    // Per track: (sum, count) of the scores of the detections it was updated with.
    let mut scores: HashMap<u64, (f64, u32)> = HashMap::new();
    let mut results = Vec::new();
    let mut tracks_world = Vec::new();
    let mut tracking_s = 0.0;
    for (frame, pose) in seq.poses.iter().enumerate() {
        let frame = frame as i64;
        let dets = by_frame.get(&frame).map(Vec::as_slice).unwrap_or(&[]);
        obs.clear();
        for (i, d) in dets.iter().enumerate() {
            let v = seq.calib.point_cam_to_velo(d.loc_cam);
            obs.push(Observation {
                position_vehicle_m: [v[0], v[1]],
                features: None,
                size_m: Some([d.dims_hwl[2], d.dims_hwl[1], d.dims_hwl[0]]),
                score: Some(d.score),
                yaw_rad: Some(kt::rot_y_to_velo_yaw(d.rot_y)),
                source_index: i,
            });
        }
        let t0 = Instant::now();
        let tracks = tracker
            .update(pose.time_s, pose, &obs)
            .with_context(|| format!("sequence {:04} frame {frame}", seq.seq))?;
        tracking_s += t0.elapsed().as_secs_f64();
        for t in tracks {
            if let Some(i) = t.last_observation {
                let e = scores.entry(t.id).or_insert((0.0, 0));
                e.0 += dets[i].score;
                e.1 += 1;
            }
        }
        for t in tracks.iter().filter(|t| t.is_confirmed()) {
            let id = t.id as i64;
            let confidence = scores
                .get(&t.id)
                .map_or(f64::NEG_INFINITY, |(s, n)| s / *n as f64);
            if confidence < min_confidence {
                continue;
            }
            match t.last_observation {
                Some(i) => {
                    let d = dets[i];
                    last_det.insert(
                        t.id,
                        ((*d).clone(), kt::rot_y_to_velo_yaw(d.rot_y) + pose.yaw_rad),
                    );
                    let mut o = KittiObject {
                        frame,
                        track_id: id,
                        class: class.name().to_string(),
                        truncated: 0.0,
                        occluded: 0,
                        alpha: d.alpha,
                        bbox: d.bbox,
                        dims_hwl: d.dims_hwl,
                        loc_cam: d.loc_cam,
                        rot_y: d.rot_y,
                        score: Some(d.score),
                    };
                    o.alpha = kt::observation_angle(o.loc_cam, o.rot_y);
                    results.push(o);
                }
                None if t.misses <= output_coasting_frames
                    && t.status != TrackStatus::Tentative =>
                {
                    let Some((d, heading)) = last_det.get(&t.id) else {
                        continue;
                    };
                    let z_velo = seq.calib.point_cam_to_velo(d.loc_cam)[2];
                    let b = WorldBox {
                        xy_world_m: t.position_m(),
                        z_velo_m: z_velo,
                        dims_hwl: d.dims_hwl,
                        heading_world_rad: *heading,
                    };
                    results.push(kitti_results::object_from_world(
                        &seq.calib,
                        pose,
                        frame,
                        id,
                        class.name(),
                        &b,
                        d.score,
                    ));
                }
                None => continue,
            }
            let p = t.position_m();
            tracks_world.push(Row {
                frame,
                id,
                x_m: p[0],
                y_m: p[1],
            });
        }
    }
    Ok(SeqRun {
        results,
        tracks_world,
        frames: seq.poses.len(),
        tracking_s,
    })
}

pub fn run(args: KittiArgs) -> anyhow::Result<()> {
    let class = match args.class {
        Class::Pedestrian => DetectionClass::Pedestrian,
        Class::Car => DetectionClass::Car,
    };
    let preset = preset(class);
    let mut cfg = match &args.config {
        Some(p) => Config::from_file(p)?.tracking,
        None => preset.tracking.clone(),
    };
    if let Some(s) = args.birth_min_score {
        cfg.birth_min_score = Some(s);
    }
    let min_score = args.min_score.unwrap_or(preset.min_score);
    let min_confidence = args.min_confidence.unwrap_or(preset.min_confidence);
    let coasting = args
        .output_coasting_frames
        .unwrap_or(preset.output_coasting_frames);
    if let Some(m) = args.mode {
        cfg.association = m.into();
    }
    let seqs = sequences(&args.data, &args.seq)?;
    let opts = eval::kitti::options(class);
    std::fs::create_dir_all(args.out.join("data"))
        .with_context(|| format!("creating {}", args.out.display()))?;
    let mut json = serde_json::Map::new();
    let (mut all_gt, mut all_hyp) = (Vec::new(), Vec::new());
    let (mut frames, mut tracking_s) = (0usize, 0.0f64);
    let mut table = Vec::new();
    for s in seqs {
        let seq = Sequence::load(&args.data, s)?;
        let dets: Vec<Detection> = seq
            .detections(&args.data, class)?
            .into_iter()
            .filter(|d| d.score >= min_score)
            .collect();
        let r = run_sequence(&seq, &dets, class, &cfg, min_confidence, coasting)?;
        frames += r.frames;
        tracking_s += r.tracking_s;
        kitti_results::write_results(&args.out.join(format!("data/{s:04}.txt")), &r.results)?;
        eval::csv::write_rows(
            &args.out.join(format!("tracks_{s:04}.csv")),
            &r.tracks_world,
        )?;
        let labels = seq
            .labels
            .as_ref()
            .with_context(|| format!("sequence {s:04}: no label_02/{s:04}.txt to score against"))?;
        let gt = eval::kitti::bev_rows(labels, class, None);
        let hyp = eval::kitti::bev_rows(&r.results, class, None);
        let m = eval::evaluate(&gt, &hyp, &opts)?;
        table.push((format!("{s:04}"), m));
        json.insert(format!("{s:04}"), serde_json::to_value(m)?);
        all_gt.extend(eval::kitti::bev_rows(labels, class, Some(s)));
        all_hyp.extend(eval::kitti::bev_rows(&r.results, class, Some(s)));
    }
    let m: Metrics = eval::evaluate(&all_gt, &all_hyp, &opts)?;
    table.push(("all".to_string(), m));
    json.insert("all".into(), serde_json::to_value(m)?);
    let path = args.out.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&json)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    println!(
        "{:<5} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>6} {:>7} {:>7} {:>7}",
        "seq", "MOTA", "MOTP m", "IDF1", "IDSW", "Frag", "FP", "FN", "HOTA", "DetA", "AssA"
    );
    for (name, m) in &table {
        println!(
            "{:<5} {:>7.2} {:>7.3} {:>7.2} {:>5} {:>5} {:>6} {:>6} {:>7.2} {:>7.2} {:>7.2}",
            name,
            100.0 * m.mota,
            m.motp,
            100.0 * m.idf1,
            m.idsw,
            m.frag,
            m.fp,
            m.fn_,
            100.0 * m.hota,
            100.0 * m.deta,
            100.0 * m.assa
        );
    }
    println!(
        "tracking loop: {frames} frames in {:.3} s = {:.0} frames/s (class {}, gate {} m)",
        tracking_s,
        frames as f64 / tracking_s.max(1e-9),
        class.name(),
        opts.max_dist_m
    );
    Ok(())
}
