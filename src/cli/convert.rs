//! `lidartrack convert`: a Velodyne capture in, one file per decoded scan out (PCD with ring,
//! azimuth and time fields, or KITTI `.bin` with a sidecar), plus `scans.csv` (index, start time,
//! partial flag, point count) and the skip summary on stderr.

use super::progress::Progress;
use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource};
use lidartrack::sensor::velodyne::{Calibration, DecodeOptions, ModelChoice};
use lidartrack::source::ScanSource;
use lidartrack::types::SensorModel;

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Format {
    /// Binary PCD, fields x y z intensity ring azimuth time.
    Pcd,
    /// KITTI .bin (x y z intensity f32) plus NNNNNN.extra.bin (ring u16, azimuth f32, time f32).
    Kitti,
}

#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  lidartrack convert drive.pcap --out scans/\n  \
    lidartrack convert drive.pcap --out kitti/ --format kitti\n  \
    lidartrack convert mislabelled.pcap --out out/ --model vlp16"
)]
pub struct ConvertArgs {
    /// The capture (pcap or pcapng).
    capture: PathBuf,
    /// Output folder (created).
    #[arg(long)]
    out: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "pcd")]
    format: Format,
    #[command(flatten)]
    config: super::flags::ConfigFlag,
    /// Decode as this model, whatever the product byte says (hdl32e, vlp16, vlp32c).
    #[arg(long)]
    model: Option<SensorModel>,
    /// ROS velodyne driver calibration YAML.
    #[arg(long)]
    calibration: Option<PathBuf>,
}

pub fn run(args: ConvertArgs) -> anyhow::Result<()> {
    let config = args.config.load()?;
    let mut options = DecodeOptions::from_config(&config.velodyne, &config.sensor)?;
    if let Some(m) = args.model {
        options.model = ModelChoice::Fixed(m);
    }
    if let Some(c) = &args.calibration {
        let model = args.model.unwrap_or(config.sensor.model);
        options.calibration = Some(Calibration::from_ros_yaml(c, model)?);
    }
    let mut src = CaptureSource::open(
        &args.capture,
        options,
        CaptureFilter::from_config(&config.velodyne)?,
    )?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let index_path = args.out.join("scans.csv");
    let mut index = std::fs::File::create(&index_path)
        .with_context(|| format!("creating {}", index_path.display()))?;
    writeln!(index, "index,file,timestamp_s,partial,points")?;
    let mut buf = Vec::new();
    let mut n = 0usize;
    let bar = Progress::new(format!("convert {}", args.capture.display()), "scans", None);
    while let Some(scan) = src.next_scan() {
        let scan = scan?;
        let name = match args.format {
            Format::Pcd => {
                let name = format!("{n:06}.pcd");
                lidartrack::formats::pcd::write::encode_into(&scan.points, &mut buf);
                let p = args.out.join(&name);
                std::fs::write(&p, &buf).with_context(|| format!("writing {}", p.display()))?;
                name
            }
            Format::Kitti => {
                let name = format!("{n:06}.bin");
                lidartrack::formats::kitti_bin::write(&args.out.join(&name), &scan.points)?;
                buf.clear();
                for p in &scan.points {
                    buf.extend_from_slice(&p.ring.to_le_bytes());
                    buf.extend_from_slice(&p.azimuth_rad.to_le_bytes());
                    buf.extend_from_slice(&p.time_offset_s.to_le_bytes());
                }
                let side = args.out.join(format!("{n:06}.extra.bin"));
                std::fs::write(&side, &buf)
                    .with_context(|| format!("writing {}", side.display()))?;
                name
            }
        };
        writeln!(
            index,
            "{n},{name},{:.6},{},{}",
            scan.timestamp_s,
            scan.partial,
            scan.points.len()
        )?;
        n += 1;
        bar.inc();
        src.recycle(scan); // its buffer decodes a later scan: no allocation per scan
    }
    drop(bar);
    for w in src.warnings() {
        eprintln!("warning: {w}");
    }
    // Only status-A sentences are fixes (as `run` counts them); status-V ones are said apart.
    let valid = (src.positions().iter())
        .filter(|f| f.gprmc.as_ref().is_some_and(|g| g.valid))
        .count();
    let invalid = src.positions().len() - valid;
    eprintln!(
        "{}: {n} scans ({}) to {}; skipped: {}; GPS fixes: {valid}{}",
        args.capture.display(),
        src.model()
            .map(|m| m.to_string())
            .unwrap_or_else(|| "no data packets".into()),
        args.out.display(),
        src.skipped(),
        if invalid > 0 {
            format!(" ({invalid} position packets without a valid fix)")
        } else {
            String::new()
        }
    );
    if n == 0 {
        anyhow::bail!(
            "{}: no scan could be decoded (skipped: {})",
            args.capture.display(),
            src.skipped()
        );
    }
    Ok(())
}
