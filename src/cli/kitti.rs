//! `lidartrack kitti`: flags to [`lidartrack::kitti::run_kitti`], and its table printed.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use lidartrack::config::Config;
use lidartrack::kitti::{self, ConfidenceRule, DetectionClass, KittiOptions};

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
    /// Object class to track and score (Pedestrian or Car; case-insensitive); PointRCNN's
    /// per-class path only.
    #[arg(long, value_enum, ignore_case = true)]
    class: Option<Class>,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Drop detections whose PointRCNN score is below this [default: the class preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    min_score: Option<f64>,
    /// Detections below this score may update tracks but start none [default: the preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    birth_min_score: Option<f64>,
    /// Confidence threshold: a track is written only if the mean PointRCNN score of its rows
    /// (so far, or over the whole track: see `--confidence`) is at least this [default: the
    /// preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true)]
    min_confidence: Option<f64>,
    /// Write a confirmed track for at most this many frames while it coasts (predicted box);
    /// 0 = only frames in which it was updated [default: the preset's].
    #[arg(long, value_name = "FRAMES")]
    output_coasting_frames: Option<u64>,
    /// Use the class's online preset: every row is final as soon as its frame is tracked (for
    /// streaming use), instead of the offline preset (whole-track confidence, backfill, gap
    /// interpolation; rows written after the sequence).
    #[arg(long)]
    online: bool,
    /// How the confidence threshold applies: `online` (running mean, nothing rewritten) or
    /// `track` (AB3DMOT's post-processing: mean over the whole track) [default: the preset's].
    #[arg(long, value_enum)]
    confidence: Option<ConfidenceArg>,
    /// With `--confidence track`: also write a confirmed track's frames from before its
    /// confirmation [default: the preset's].
    #[arg(long, value_name = "BOOL")]
    backfill: Option<bool>,
    /// With `--confidence track`: fill gaps of at most this many frames between two
    /// detections of a track by interpolation; 0 = off [default: the preset's].
    #[arg(long, value_name = "FRAMES")]
    interpolate_frames: Option<u64>,
    /// With `--confidence track`: decide each frame's rows with what is known this many frames
    /// later (fixed-lag output, latency = lag / 10 Hz) instead of after the whole sequence.
    #[arg(long, value_name = "FRAMES")]
    lag_frames: Option<u64>,
    /// Configuration file; its [tracking] section replaces the class preset's tracking values.
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// Association mode (overrides the configuration).
    #[arg(long, value_enum)]
    mode: Option<super::ModeArg>,
    /// What is tracked: PointRCNN's boxes of `--class` (kitti-score's per-class rule), the seed
    /// method on the raw scans (`segments`: velodyne/SSSS/*.bin), or PointRCNN's boxes of all
    /// three classes merged (`pointrcnn-merged`); the last two scored with the class-agnostic
    /// rule (docs/evaluation.md).
    #[arg(long, value_enum, default_value = "pointrcnn")]
    detector: DetectorArg,
    /// With `--detector segments`: print (and write OUT/detection.txt) the detection quality
    /// against the labels.
    #[arg(long)]
    detection_report: bool,
    /// With `--detector segments|pointrcnn-merged`: only these frames, `FIRST..END` (END not
    /// included).
    #[arg(long, value_name = "FIRST..END")]
    frames: Option<String>,
    /// With `--detector segments|pointrcnn-merged`: draw OUT/tracks_SSSS.svg, the tracks over
    /// the drive.
    #[arg(long)]
    pictures: bool,
    /// With `--detector segments`: draw OUT/frame_NNNNNN.svg of this frame (repeat for more).
    #[arg(long, value_name = "FRAME")]
    picture_frame: Vec<i64>,
}

/// `--detector`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum DetectorArg {
    /// PointRCNN's boxes of one class.
    Pointrcnn,
    /// The seed method on the raw scans.
    Segments,
    /// PointRCNN's boxes of all classes, class dropped.
    PointrcnnMerged,
}

/// `--confidence`: the command-line face of [`ConfidenceRule`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ConfidenceArg {
    /// A row is written only while the mean score of the detections the track was updated
    /// with so far clears `--min-confidence`; no earlier frame is rewritten.
    Online,
    /// AB3DMOT's post-processing: after the sequence, every row of a track whose mean score
    /// over all its written rows is below `--min-confidence` is removed.
    Track,
}

pub fn run(args: KittiArgs) -> anyhow::Result<()> {
    if args.detector != DetectorArg::Pointrcnn {
        return run_agnostic(args);
    }
    let class = match args.class {
        Some(Class::Pedestrian) => DetectionClass::Pedestrian,
        Some(Class::Car) => DetectionClass::Car,
        None => anyhow::bail!("--class is required with --detector pointrcnn"),
    };
    let preset = kitti::preset(class, args.online);
    let mut tracking = match &args.config {
        Some(p) => Config::from_file(p)?.tracking,
        None => preset.tracking.clone(),
    };
    if let Some(s) = args.birth_min_score {
        tracking.birth_min_score = Some(s);
    }
    if let Some(m) = args.mode {
        tracking.association = m.into();
    }
    let mut rule = preset.rule;
    if let Some(v) = args.min_confidence {
        rule.min_confidence = v;
    }
    if let Some(v) = args.confidence {
        rule.confidence = match v {
            ConfidenceArg::Online => ConfidenceRule::Online,
            ConfidenceArg::Track => ConfidenceRule::Track,
        };
    }
    if let Some(v) = args.output_coasting_frames {
        rule.coasting_frames = v;
    }
    if let Some(v) = args.backfill {
        rule.backfill = v;
    }
    if let Some(v) = args.interpolate_frames {
        rule.interpolate_frames = v;
    }
    rule.lag_frames = args.lag_frames;
    let sequences = if args.seq.iter().any(|s| s == "all") {
        kitti::list_sequences(&args.data)?
    } else {
        args.seq
            .iter()
            .map(|s| {
                s.parse::<u32>()
                    .with_context(|| format!("--seq {s}: not a sequence number (or `all`)"))
            })
            .collect::<anyhow::Result<_>>()?
    };
    let report = kitti::run_kitti(&KittiOptions {
        data: args.data,
        sequences,
        class,
        tracking,
        min_score: args.min_score.unwrap_or(preset.min_score),
        rule,
        out_dir: args.out,
    })?;
    println!(
        "{:<5} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>6} {:>7} {:>7} {:>7}",
        "seq", "MOTA", "MOTP m", "IDF1", "IDSW", "Frag", "FP", "FN", "HOTA", "DetA", "AssA"
    );
    for (name, m) in &report.table {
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
    let f = report.frames as f64;
    println!(
        "tracking loop: {} frames in {:.3} s = {:.0} frames/s; with building and \
         filtering the result rows {:.3} s = {:.0} frames/s (class {}, gate {} m)",
        report.frames,
        report.tracking_s,
        f / report.tracking_s.max(1e-9),
        report.with_output_s,
        f / report.with_output_s.max(1e-9),
        class.name(),
        report.gate_m
    );
    Ok(())
}

/// `--detector segments|pointrcnn-merged`: flags to [`segments::run_segments`], tables printed.
fn run_agnostic(args: KittiArgs) -> anyhow::Result<()> {
    use lidartrack::kitti::segments::{self, DetectorKind, SegmentsOptions};
    let [seq] = args.seq.as_slice() else {
        anyhow::bail!("--detector segments|pointrcnn-merged runs one sequence: give one --seq");
    };
    let seq: u32 = seq
        .parse()
        .with_context(|| format!("--seq {seq}: not a sequence number"))?;
    let mut config = match &args.config {
        Some(p) => Config::from_file(p)?,
        None => segments::kitti_config(),
    };
    if let Some(m) = args.mode {
        config.tracking.association = m.into();
    }
    let frames = match &args.frames {
        Some(f) => {
            let (a, b) = f
                .split_once("..")
                .with_context(|| format!("--frames {f}: expected FIRST..END"))?;
            Some(
                a.parse::<i64>().with_context(|| format!("--frames {f}"))?
                    ..b.parse::<i64>().with_context(|| format!("--frames {f}"))?,
            )
        }
        None => None,
    };
    let detector = match args.detector {
        DetectorArg::PointrcnnMerged => DetectorKind::PointRcnn,
        _ => DetectorKind::Segments,
    };
    let report = segments::run_segments(&SegmentsOptions {
        data: args.data,
        seq,
        frames,
        config,
        detector,
        detection_report: args.detection_report,
        picture_frames: args.picture_frame,
        pictures: args.pictures,
        out_dir: args.out,
    })?;
    if let Some(d) = &report.detection {
        println!("{}", d.table());
    }
    print!("{}", report.table());
    println!(
        "{} frames, {} {} in {:.2} s ({:.0} frames/s, detection and tracking)",
        report.frames,
        report.detections,
        if detector == DetectorKind::Segments {
            "segments"
        } else {
            "detections"
        },
        report.loop_s,
        report.frames as f64 / report.loop_s.max(1e-9)
    );
    Ok(())
}
