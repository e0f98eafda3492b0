//! `lidartrack detect`: one scan file in, its segments with features (CSV) and optionally a
//! per-point label file out.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use lidartrack::config::Config;
use lidartrack::dataset::scan_file::read_scan_file;
use lidartrack::detect::{Detector, Segment};
use lidartrack::types::FEATURE_NAMES;

#[derive(Debug, Args)]
#[command(after_help = "Examples:\n  \
    lidartrack detect --input scan.pcd --out out/det\n  \
    lidartrack detect --input 0000000000.pcd --sensor hdl64e --out out/kitti --labels out/kitti/labels.i32\n  \
    lidartrack detect --input scan.pcd --clusters-only --labels clusters.i32\n\n\
    Label file: one little-endian int32 per input record, in input order: -1 for ground, noise,\n\
    non-finite records or clusters that are not segments, else the segment (or cluster) index.")]
pub struct DetectArgs {
    /// Scan file: .pcd (ascii, binary, binary_compressed) or KITTI .bin.
    #[arg(long, value_name = "SCAN")]
    input: PathBuf,
    #[command(flatten)]
    sensor: super::flags::SensorFlag,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    /// Output folder for segments.csv and segment_points.csv.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Write one little-endian int32 label per input record to FILE.
    #[arg(long, value_name = "FILE")]
    labels: Option<PathBuf>,
    /// RBNN-2 on all points only: no ground removal, no range gate, no segmentation.
    #[arg(long)]
    clusters_only: bool,
}

pub fn run(args: DetectArgs) -> anyhow::Result<()> {
    if args.out.is_none() && args.labels.is_none() {
        anyhow::bail!("give --out DIR and/or --labels FILE (see lidartrack detect --help)");
    }
    let cfg = args
        .config
        .resolve(Config::default, Some(&args.sensor), None)?;
    let file = read_scan_file(&args.input, cfg.sensor.model)?;
    let mut det = Detector::new(&cfg.detection)?;
    let mut record_labels = vec![-1i32; file.num_records];
    if args.clusters_only {
        let labels = det.cluster_only(&file.scan)?;
        for (k, &l) in labels.iter().enumerate() {
            record_labels[file.record_index[k] as usize] = l;
        }
        let n = labels.iter().copied().max().map_or(0, |m| m + 1);
        eprintln!(
            "{}: {} points, {n} clusters",
            args.input.display(),
            file.scan.points.len()
        );
        if let Some(dir) = &args.out {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
    } else {
        let segs = det.detect(&file.scan)?.to_vec();
        for (k, &l) in det.labels().iter().enumerate() {
            record_labels[file.record_index[k] as usize] = l;
        }
        let ground = det.ground_mask().iter().filter(|g| **g).count();
        eprintln!(
            "{}: {} points, {ground} ground, {} segments{}",
            args.input.display(),
            file.scan.points.len(),
            segs.len(),
            if file.rings_inferred {
                format!(" (rings inferred for {})", cfg.sensor.model)
            } else {
                String::new()
            }
        );
        if let Some(dir) = &args.out {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            write_segments(&dir.join("segments.csv"), &segs)?;
            write_segment_points(&dir.join("segment_points.csv"), &segs, &file)?;
        }
    }
    if let Some(path) = &args.labels {
        write_labels(path, &record_labels)?;
    }
    Ok(())
}

fn write_labels(path: &Path, labels: &[i32]) -> anyhow::Result<()> {
    let mut bytes = Vec::with_capacity(labels.len() * 4);
    for l in labels {
        bytes.extend_from_slice(&l.to_le_bytes());
    }
    std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn write_segments(path: &Path, segs: &[Segment]) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    write!(
        f,
        "segment,num_points,num_layers,centroid_x_m,centroid_y_m,centroid_z_m,\
         min_x_m,min_y_m,min_z_m,max_x_m,max_y_m,max_z_m,extent_x_m,extent_y_m,extent_z_m"
    )?;
    // The features by their method.md numbers: f1 is the point count again (as a feature
    // value), and a bare "num_points" would name two columns.
    for (k, name) in FEATURE_NAMES.iter().enumerate() {
        write!(f, ",f{}_{name}", k + 1)?;
    }
    writeln!(f)?;
    for (i, s) in segs.iter().enumerate() {
        write!(f, "{i},{},{}", s.num_points, s.num_layers)?;
        for v in s
            .centroid_m
            .iter()
            .chain(&s.bbox_min_m)
            .chain(&s.bbox_max_m)
            .chain(&s.extent_m)
            .chain(&s.features)
        {
            write!(f, ",{v}")?;
        }
        writeln!(f)?;
    }
    f.flush()
        .with_context(|| format!("writing {}", path.display()))
}

fn write_segment_points(
    path: &Path,
    segs: &[Segment],
    file: &lidartrack::dataset::scan_file::ScanFile,
) -> anyhow::Result<()> {
    let mut f = std::io::BufWriter::new(
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?,
    );
    writeln!(f, "segment,record,x_m,y_m,z_m,ring")?;
    for (i, s) in segs.iter().enumerate() {
        for &k in &s.point_indices {
            let p = &file.scan.points[k as usize];
            writeln!(
                f,
                "{i},{},{},{},{},{}",
                file.record_index[k as usize], p.x, p.y, p.z, p.ring
            )?;
        }
    }
    f.flush()
        .with_context(|| format!("writing {}", path.display()))
}
