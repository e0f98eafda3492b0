//! `lidartrack kitti`: flags (`kitti_args.rs`) to [`lidartrack_studies::kitti::run_kitti`],
//! [`lidartrack_studies::kitti::run_cv`] or [`lidartrack_studies::kitti::segments::run_segments`], and the
//! report printed.

use anyhow::Context;
use lidartrack::config::Config;
use lidartrack_studies::kitti::overrides::{parse_frame_range, parse_knob_value};
use lidartrack_studies::kitti::segments::{self, DetectorKind, SegmentsOptions};
use lidartrack_studies::kitti::PresetOverrides;
use lidartrack_studies::kitti::{
    self, ConfidenceRule, CvOptions, DetectionClass, KittiOptions, Latency,
};

pub use super::kitti_args::KittiArgs;
use super::kitti_args::{Class, ConfidenceArg, DetectorArg};
use super::progress::Progress;

pub fn run(args: KittiArgs) -> anyhow::Result<()> {
    let mut tracking = None;
    let mut config = None;
    if let Some(p) = &args.config {
        let c = Config::from_file(p)?;
        tracking = Some(c.tracking.clone());
        config = Some(c);
    }
    let association = args.mode.map(Into::into);
    if args.detector != DetectorArg::Pointrcnn {
        let [seq] = args.seq.as_slice() else {
            anyhow::bail!("--detector segments|pointrcnn-merged runs one sequence: give one --seq");
        };
        let mut config = config.unwrap_or_else(segments::kitti_config);
        if let Some(m) = association {
            config.tracking.association = m;
        }
        let opts = SegmentsOptions {
            data: args.data,
            seq: seq
                .parse()
                .with_context(|| format!("--seq {seq}: not a sequence number"))?,
            frames: args.frames.as_deref().map(parse_frame_range).transpose()?,
            config,
            detector: match args.detector {
                DetectorArg::PointrcnnMerged => DetectorKind::PointRcnn,
                _ => DetectorKind::Segments,
            },
            detection_report: args.detection_report,
            picture_frames: args.picture_frame,
            pictures: args.pictures,
            amodal: args.amodal,
            mcap: args.mcap,
            variant: None,
            out_dir: args.out,
        };
        if !args.variants.is_empty() {
            anyhow::ensure!(
                association.is_none(),
                "--variant sets the association mode; leave out --mode"
            );
            print!("{}", segments::run_variants(&opts, &args.variants)?);
            return Ok(());
        }
        print!("{}", segments::run_segments(&opts)?);
        return Ok(());
    }
    let class = match args.class {
        Some(Class::Pedestrian) => DetectionClass::Pedestrian,
        Some(Class::Car) => DetectionClass::Car,
        Some(Class::Cyclist) => DetectionClass::Cyclist,
        None => anyhow::bail!("--class is required with --detector pointrcnn"),
    };
    let latency = match (args.online, args.offline) {
        (true, _) => Latency::Online,
        (_, true) => Latency::Offline,
        _ => Latency::DEFAULT,
    };
    let max_mean_height_m = args.max_mean_height.as_deref().map(parse_knob_value);
    let overrides = PresetOverrides {
        tracking,
        association,
        birth_min_score: args.birth_min_score,
        min_score: args.min_score,
        cross_class_nms: args.cross_class_nms,
        min_confidence: args.min_confidence,
        min_evidence: args.min_evidence,
        max_mean_height_m: max_mean_height_m
            .transpose()
            .context("--max-mean-height")?
            .map(|v| (!v.is_nan()).then_some(v)),
        confidence: args.confidence.map(|c| match c {
            ConfidenceArg::Online => ConfidenceRule::Online,
            ConfidenceArg::Track => ConfidenceRule::Track,
        }),
        coasting_frames: args.output_coasting_frames,
        backfill: args.backfill,
        interpolate_frames: args.interpolate_frames,
        lag_frames: args.lag_frames,
    };
    if args.cv_knob.iter().any(|k| k == "list") {
        for (name, what) in kitti::presets::KNOBS {
            println!("{name:<20} {what}");
        }
        return Ok(());
    }
    let sequences = kitti::overrides::parse_sequences(&args.data, &args.seq)?;
    if args.cv {
        let mut grid = kitti::grid(class, latency);
        overrides.apply_to_grid(&mut grid);
        for k in &args.cv_knob {
            grid.set(kitti::overrides::parse_knob(k).context("--cv-knob")?);
        }
        let bar = Progress::new("kitti --cv", "candidates", None);
        let report = kitti::run_cv_with_progress(
            &CvOptions {
                data: args.data,
                sequences,
                class,
                grid,
                folds: args.folds,
                threads: args.threads,
                out_dir: Some(args.out),
            },
            &|done, total| bar.set(done, total),
        )?;
        drop(bar);
        print!("{report}");
        return Ok(());
    }
    let mut preset = kitti::preset(class, latency);
    overrides.apply(&mut preset);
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
    print!("{report}");
    Ok(())
}
