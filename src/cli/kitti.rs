//! `lidartrack kitti`: flags to [`lidartrack::kitti::run_kitti`], and its table printed.

use super::progress::Progress;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use lidartrack::config::Config;
use lidartrack::eval::Metrics;
use lidartrack::kitti::{self, ConfidenceRule, CvOptions, DetectionClass, KittiOptions, Latency};

#[derive(Debug, Clone, Copy, ValueEnum)]
#[value(rename_all = "PascalCase")]
enum Class {
    Pedestrian,
    Car,
    Cyclist,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack kitti --data ../shared/data/kitti-tracking --seq 0017 --class Pedestrian --out out/kitti-ped\n  \
                        lidartrack kitti --data ../shared/data/kitti-tracking --seq all --class Car --out out/kitti-car\n  \
                        lidartrack kitti --cv --data ../shared/data/kitti-tracking --seq all --class Car --out out/cv-car\n\n\
Writes OUT/data/SSSS.txt (KITTI tracking results, camera frame), OUT/tracks_SSSS.csv (frame,id,x,y\n\
world frame) and OUT/metrics.json ({\"SSSS\": {...}, \"all\": {...}}, kitti-score's rule:\n\
Pedestrian and Cyclist 1 m, Car 2 m, camera ground plane). The default output has a fixed lag of\n\
10 frames (1 s); --online makes every row final at once, --offline post-processes whole tracks.\n\
With --cv: leave-one-sequence-out cross-validation of the class's grid (OUT/cv.json and the\n\
held-out rows in OUT/data/). See docs/evaluation.md."
)]
pub struct KittiArgs {
    /// A folder laid out like shared/data/kitti-tracking (calib/, oxts/, label_02/, detection/).
    #[arg(long, value_name = "DIR")]
    data: PathBuf,
    /// Sequence number (e.g. 0017); repeat for several, or `all` for every calib/*.txt.
    #[arg(long, value_name = "SSSS", required = true)]
    seq: Vec<String>,
    /// Object class to track and score (Pedestrian, Car or Cyclist; case-insensitive);
    /// PointRCNN's per-class path only.
    #[arg(long, value_enum, ignore_case = true)]
    class: Option<Class>,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Drop detections whose PointRCNN score is below this [default: the class preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true, value_parser = finite_score)]
    min_score: Option<f64>,
    /// Detections below this score may update tracks but start none [default: the preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true, value_parser = finite_score)]
    birth_min_score: Option<f64>,
    /// Confidence threshold: a track is written only if the mean PointRCNN score of its rows
    /// (so far, or over the whole track: see `--confidence`) is at least this [default: the
    /// preset's].
    #[arg(long, value_name = "SCORE", allow_hyphen_values = true, value_parser = finite_score)]
    min_confidence: Option<f64>,
    /// Write a confirmed track for at most this many frames while it coasts (predicted box);
    /// 0 = only frames in which it was updated [default: the preset's].
    #[arg(long, value_name = "FRAMES")]
    output_coasting_frames: Option<u64>,
    /// Use the class's online preset: every row is final as soon as its frame is tracked,
    /// instead of the default's fixed lag of 10 frames (1 s).
    #[arg(long, conflicts_with = "offline")]
    online: bool,
    /// Use the class's offline preset: whole-track confidence (AB3DMOT's post-processing),
    /// backfill and gap interpolation, rows written after the whole sequence.
    #[arg(long)]
    offline: bool,
    /// A track is written only while `Σ (score − min_confidence)` over its rows is at least
    /// this (0: the mean rule) [default: the preset's].
    #[arg(long, value_name = "SCORE")]
    min_evidence: Option<f64>,
    /// Tracks whose mean detected box height is above this are not written, metres (a van is
    /// not a `Car`); `none` for off [default: the preset's].
    #[arg(long, value_name = "M")]
    max_mean_height: Option<String>,
    /// Drop a detection whose bird's-eye-view box overlaps a higher-scoring detection of
    /// another class [default: the preset's].
    #[arg(long, value_name = "BOOL")]
    cross_class_nms: Option<bool>,
    /// Cross-validate instead of running one setting: each sequence is tracked with the grid
    /// candidate chosen on the other sequences (MOTA + IDF1 + HOTA pooled), and the held-out
    /// rows are pooled and scored. A flag that sets a single value fixes it in every candidate
    /// (its knob is dropped from the grid).
    #[arg(long)]
    cv: bool,
    /// With --cv: folds of whole sequences (round-robin) [default: one per sequence].
    #[arg(long, value_name = "K")]
    folds: Option<usize>,
    /// With --cv: replace (or add) a knob of the grid, e.g. `min_confidence=3,3.5,4` or
    /// `birth_min_score=none,3`; repeat for several. `--cv-knob list` names them.
    #[arg(long, value_name = "NAME=V1,V2")]
    cv_knob: Vec<String>,
    /// With --cv: worker threads.
    #[arg(long, value_name = "N", default_value_t = 2)]
    threads: usize,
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
    /// later (fixed-lag output, latency = lag / 10 Hz) [default: the preset's: 10, or the whole
    /// sequence with --offline].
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

fn parse_value(s: &str) -> anyhow::Result<f64> {
    if s.eq_ignore_ascii_case("none") {
        return Ok(f64::NAN);
    }
    s.parse::<f64>()
        .with_context(|| format!("`{s}`: not a number (or `none`)"))
}

pub fn run(args: KittiArgs) -> anyhow::Result<()> {
    if args.detector != DetectorArg::Pointrcnn {
        return run_agnostic(args);
    }
    let class = match args.class {
        Some(Class::Pedestrian) => DetectionClass::Pedestrian,
        Some(Class::Car) => DetectionClass::Car,
        Some(Class::Cyclist) => DetectionClass::Cyclist,
        None => anyhow::bail!("--class is required with --detector pointrcnn"),
    };
    let latency = if args.online {
        Latency::Online
    } else if args.offline {
        Latency::Offline
    } else {
        Latency::DEFAULT
    };
    let mut preset = kitti::preset(class, latency);
    let mut grid = kitti::grid(class, latency);
    if args.cv {
        // Single-value flags below fix the value in every candidate of the grid.
        preset = grid.base.clone();
    }
    if let Some(p) = &args.config {
        preset.tracking = Config::from_file(p)?.tracking;
    }
    let tracking = &mut preset.tracking;
    if let Some(s) = args.birth_min_score {
        tracking.birth_min_score = Some(s);
    }
    if let Some(m) = args.mode {
        tracking.association = m.into();
    }
    let rule = &mut preset.rule;
    if let Some(v) = args.min_confidence {
        rule.min_confidence = v;
    }
    if let Some(v) = args.min_evidence {
        rule.min_evidence = v;
    }
    if let Some(v) = &args.max_mean_height {
        let v = parse_value(v).context("--max-mean-height")?;
        rule.max_mean_height_m = (!v.is_nan()).then_some(v);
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
    if let Some(v) = args.lag_frames {
        rule.lag_frames = Some(v);
    }
    if let Some(v) = args.min_score {
        preset.min_score = v;
    }
    if let Some(v) = args.cross_class_nms {
        preset.cross_class_nms = v;
    }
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
    if args.cv {
        grid.base = preset;
        // A value set by a flag is fixed in every candidate: its knob goes.
        let fixed = [
            ("birth_min_score", args.birth_min_score.is_some()),
            ("conventional", args.mode.is_some()),
            ("min_confidence", args.min_confidence.is_some()),
            ("min_evidence", args.min_evidence.is_some()),
            ("max_mean_height_m", args.max_mean_height.is_some()),
            ("coasting_frames", args.output_coasting_frames.is_some()),
            ("interpolate_frames", args.interpolate_frames.is_some()),
            ("lag_frames", args.lag_frames.is_some()),
            ("min_score", args.min_score.is_some()),
            ("cross_class_nms", args.cross_class_nms.is_some()),
        ];
        grid.knobs
            .retain(|k| !fixed.iter().any(|(name, set)| *set && *name == k.name));
        for k in &args.cv_knob {
            if k == "list" {
                for (name, what) in kitti::presets::KNOBS {
                    println!("{name:<20} {what}");
                }
                return Ok(());
            }
            let (name, values) = k
                .split_once('=')
                .with_context(|| format!("--cv-knob {k}: expected NAME=V1,V2,..."))?;
            let values = values
                .split(',')
                .map(parse_value)
                .collect::<anyhow::Result<Vec<f64>>>()
                .with_context(|| format!("--cv-knob {k}"))?;
            grid.set(kitti::knob(name, &values)?);
        }
        return run_cv(CvOptions {
            data: args.data,
            sequences,
            class,
            grid,
            folds: args.folds,
            threads: args.threads,
            out_dir: Some(args.out),
        });
    }
    let bar = Progress::new("kitti", "sequences", Some(sequences.len() as u64));
    let report = kitti::run_kitti_with_progress(
        &KittiOptions {
            data: args.data,
            sequences,
            class,
            preset,
            out_dir: args.out,
        },
        &mut |done, total| bar.set(done, total),
    )?;
    drop(bar);
    print_header();
    for (name, m) in &report.table {
        print_row(name, m);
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

fn print_header() {
    println!(
        "{:<5} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>6} {:>7} {:>7} {:>7}",
        "seq", "MOTA", "MOTP m", "IDF1", "IDSW", "Frag", "FP", "FN", "HOTA", "DetA", "AssA"
    );
}

fn print_row(name: &str, m: &Metrics) {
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

fn run_cv(opts: CvOptions) -> anyhow::Result<()> {
    let class = opts.class;
    let r = kitti::run_cv(&opts)?;
    let n = r.candidates.len();
    println!(
        "cross-validation, class {}: {} candidates, {} folds, criterion MOTA + IDF1 + HOTA \
         (%) of the training sequences pooled",
        class.name(),
        n,
        r.folds.len()
    );
    let pct = |v: f64| 100.0 * v;
    for f in &r.folds {
        let held: Vec<String> = f.held_out.iter().map(|s| format!("{s:04}")).collect();
        let train = |k: usize| {
            f.ranking.get(k - 1).map_or("-".to_string(), |&c| {
                format!("{:.2}", pct(f.train_scores[c]))
            })
        };
        println!(
            "fold held out {}: chose {} (train {}; #2 {}, #10 {})",
            held.join(" "),
            r.candidates[f.chosen()].label,
            train(1),
            train(2),
            train(10)
        );
    }
    println!("held-out rows, each sequence with its fold's choice:");
    print_header();
    for (s, m) in &r.per_sequence {
        print_row(&format!("{s:04}"), m);
    }
    print_row("all", &r.pooled);
    for (k, m) in &r.by_rank {
        println!(
            "every fold's #{k}: MOTA {:.2} IDF1 {:.2} HOTA {:.2} IDSW {} FP {} FN {} (sum {:.2})",
            pct(m.mota),
            pct(m.idf1),
            pct(m.hota),
            m.idsw,
            m.fp,
            m.fn_,
            pct(kitti::cv::criterion(m))
        );
    }
    let best = r.all_ranking[0];
    println!(
        "chosen on all sequences (the preset): {} (score {:.2}; #2 {:.2})",
        r.candidates[best].label,
        pct(r.all_scores[best]),
        r.all_ranking
            .get(1)
            .map_or(f64::NAN, |&c| pct(r.all_scores[c]))
    );
    println!("{:.1} s", r.elapsed_s);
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

/// A score threshold: any finite number (PointRCNN scores are logits, negative ones included);
/// NaN would compare false with every score and silently drop or keep everything.
fn finite_score(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite score")),
        Err(_) => Err(format!("'{s}' is not a number")),
    }
}
