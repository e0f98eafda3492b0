//! "Open any input": what the user named (a simulation folder, a folder of PCD/`.bin` scans, a
//! Velodyne pcap/pcapng capture, a ROS 2 bag folder, or a UDP address for a live sensor) in; one
//! [`ScanSource`] plus the ego poses (vehicle → world) and ground truth it provides out.
//!
//! Ego poses, by input:
//! - simulation folder: its GPS/INS poses (true poses when GPS is off), and its people as truth;
//! - capture: the `$GPRMC` fixes of its position packets (a cheap first pass over the file reads
//!   only those), else the poses file given;
//! - bag: the topic / frames chosen by [`InputSpec::bag_poses`], or, with nothing chosen, the
//!   bag's first Odometry / PoseStamped / `/tf` when it has one, else the poses file;
//! - scan folder and live sensor: the poses file, if any.
//!
//! Without any pose the caller decides (`lidartrack run` uses the identity with a warning); every
//! choice made here is said in [`OpenedInput::notes`].

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::config::Config;
use crate::dataset::folder::{read_poses, FolderSource, FrameTiming};
use crate::error::{Error, Result};
use crate::eval::Row;
#[cfg(feature = "rosbag")]
use crate::formats::rosbag::Bag;
use crate::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader};
use crate::sensor::udp::UdpSource;
use crate::sensor::velodyne::{position, DecodeOptions};
use crate::sim;
use crate::sim::truth::people_truth;
use crate::source::{ScanSource, SkipCounts};
use crate::types::{PoseTrack, SensorModel};

/// What to open.
#[derive(Debug, Clone, Default)]
pub struct InputSpec {
    /// A file or folder (simulation folder, scan folder, capture or bag).
    pub path: Option<PathBuf>,
    /// Or a UDP address to receive a live sensor on.
    pub udp: Option<SocketAddr>,
    /// With `udp`: an address to receive the sensor's position (GPS) packets on.
    pub udp_position: Option<SocketAddr>,
    /// A poses file (CSV `time,x,y,yaw` or KITTI odometry rows), used when the input has none.
    pub poses: Option<PathBuf>,
    /// Frame rate of a scan folder without times, hertz.
    pub rate_hz: f64,
    /// Sensor model of scan folders and PointCloud2 topics (`None`: the configuration's).
    pub sensor: Option<SensorModel>,
    /// Bag topic of the scans (`None`: the bag's only LiDAR topic).
    pub topic: Option<String>,
    /// Bag ego pose (topic and/or frame names); all `None`: automatic (see the module doc).
    pub bag_poses: crate::types::PoseSelector,
    /// Live sensor: end after this long without a packet (`None`: wait indefinitely).
    pub idle_timeout: Option<Duration>,
}

/// The kind of input found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputKind {
    /// A folder written by `lidartrack simulate`.
    Simulation,
    /// A folder of `.pcd` / `.bin` scans.
    ScanFolder,
    /// A Velodyne pcap / pcapng capture.
    Capture,
    /// A rosbag2 folder.
    Bag,
    /// A live sensor on a UDP socket.
    Udp,
}

/// An opened input.
pub struct OpenedInput {
    /// What was found.
    pub kind: InputKind,
    /// The scans.
    pub source: Box<dyn ScanSource>,
    /// Ego poses, vehicle → world, if the input or a poses file gives them.
    pub poses: Option<PoseTrack>,
    /// Ground truth rows (frame, id, world x, y), for simulation folders.
    pub truth: Option<Vec<Row>>,
    /// Score only moving tracks against `truth` (simulated people).
    pub moving_only: bool,
    /// What was skipped while reading the poses (bag pose messages, position packets).
    pub pose_skipped: SkipCounts,
    /// Human-readable notes on the choices made (pose source, topic).
    pub notes: Vec<String>,
}

fn poses_file(spec: &InputSpec, timing: Option<&FrameTiming>) -> Result<Option<PoseTrack>> {
    match &spec.poses {
        Some(p) => Ok(Some(PoseTrack::new(read_poses(p, timing)?)?)),
        None => Ok(None),
    }
}

/// True for a file whose first bytes are a pcap or pcapng magic number. A path that is no
/// regular file is an error naming it: peeking into a FIFO would block until a writer came.
fn is_capture(path: &Path) -> Result<bool> {
    let mut f = crate::error::open_regular_file(path)?;
    let mut magic = [0u8; 4];
    Ok(std::io::Read::read_exact(&mut f, &mut magic).is_ok()
        && matches!(
            u32::from_le_bytes(magic),
            0xa1b2_c3d4 | 0xd4c3_b2a1 | 0xa1b2_3c4d | 0x4d3c_b2a1 | 0x0a0d_0d0a
        ))
}

/// The `$GPRMC` pose track of a capture: reads only its position packets.
fn capture_gps(
    path: &Path,
    filter: &CaptureFilter,
) -> Result<(Option<PoseTrack>, usize, SkipCounts)> {
    let mut reader = PcapReader::open(path)?;
    let mut fixes = Vec::new();
    let mut skipped = SkipCounts::default();
    while let Some(d) = reader.next_datagram() {
        if d.dst.port() != filter.position_port || filter.source.is_some_and(|s| s != *d.src.ip()) {
            continue;
        }
        match position::parse_position_packet(d.payload, d.time_s) {
            Ok(fix) => fixes.push(fix),
            Err(reason) => skipped.add(reason),
        }
    }
    Ok((position::pose_track(&fixes), fixes.len(), skipped))
}

/// Opens the input `spec` names, with the configuration's `[sensor]`, `[velodyne]` and
/// `[detection]` settings. Errors name the path and what is wrong with it.
pub fn open_input(spec: &InputSpec, cfg: &Config) -> Result<OpenedInput> {
    let sensor = spec.sensor.unwrap_or(cfg.sensor.model);
    if let Some(addr) = spec.udp {
        return open_udp(addr, spec, cfg, sensor);
    }
    let Some(path) = spec.path.as_deref() else {
        return Err(Error::invalid(
            "input",
            "give a file or folder, or a UDP address",
        ));
    };
    if !path.exists() {
        return Err(Error::invalid(
            path.display().to_string(),
            "no such file or folder",
        ));
    }
    if path.is_dir() && path.join("scenario.toml").is_file() {
        return open_simulation(path, cfg);
    }
    if path.is_dir() && path.join("metadata.yaml").exists() {
        return open_bag(path, spec, cfg, sensor);
    }
    if path.is_dir() {
        return open_scan_folder(path, spec, sensor);
    }
    // A file named as a capture goes to the capture reader even without a capture's magic
    // number, so that an empty or foreign `.pcap` is told what is wrong with it.
    let named_capture = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pcap") || e.eq_ignore_ascii_case("pcapng"));
    if is_capture(path)? || named_capture {
        return open_capture(path, spec, cfg, sensor);
    }
    Err(Error::invalid(
        path.display().to_string(),
        "not a supported input (a simulation folder, a folder of .pcd/.bin scans, a rosbag2 \
         folder with metadata.yaml, or a pcap/pcapng capture)",
    ))
}

/// The configuration's Velodyne decoding, with the model fixed to `sensor` when the spec names
/// one.
fn decode_options(spec: &InputSpec, cfg: &Config, sensor: SensorModel) -> Result<DecodeOptions> {
    let mut options = DecodeOptions::from_config(&cfg.velodyne, &cfg.sensor)?;
    if spec.sensor.is_some() {
        options.model = crate::sensor::velodyne::ModelChoice::Fixed(sensor);
    }
    Ok(options)
}

/// A live sensor on `addr`, its position packets on the spec's second address if given.
fn open_udp(
    addr: SocketAddr,
    spec: &InputSpec,
    cfg: &Config,
    sensor: SensorModel,
) -> Result<OpenedInput> {
    let mut notes = Vec::new();
    let options = decode_options(spec, cfg, sensor)?;
    let mut src =
        UdpSource::bind(addr, options)?.with_filter(&CaptureFilter::from_config(&cfg.velodyne)?);
    if let Some(t) = spec.idle_timeout {
        src = src.with_idle_timeout(t);
    }
    notes.push(format!("listening on udp {}", src.local_addr()?));
    if let Some(p) = spec.udp_position {
        src = src.with_position_socket(p)?;
        if let Some(a) = src.position_addr() {
            notes.push(format!(
                "position packets on udp {a}: ego poses from their $GPRMC fixes"
            ));
        }
    }
    Ok(OpenedInput {
        kind: InputKind::Udp,
        source: Box::new(src),
        poses: poses_file(spec, None)?,
        truth: None,
        moving_only: false,
        pose_skipped: SkipCounts::default(),
        notes,
    })
}

/// A folder written by `lidartrack simulate`: its scans, poses and people as truth.
fn open_simulation(path: &Path, cfg: &Config) -> Result<OpenedInput> {
    let mut notes = Vec::new();
    let folder = sim::read_folder(path)?;
    let truth = people_truth(&folder.ground_truth, cfg.detection.min_points as u32);
    let poses = if folder.gps_poses.is_empty() {
        notes.push("ego poses: the simulation's true poses (GPS off)".into());
        PoseTrack::new(folder.true_poses.clone())?
    } else {
        notes.push("ego poses: the simulation's GPS/INS".into());
        PoseTrack::new(folder.gps_poses.clone())?
    };
    Ok(OpenedInput {
        kind: InputKind::Simulation,
        source: Box::new(folder.scans()?),
        poses: Some(poses),
        truth: Some(truth),
        moving_only: true,
        pose_skipped: SkipCounts::default(),
        notes,
    })
}

/// A folder of `.pcd` / `.bin` scans at the spec's frame rate, with the poses file if given.
fn open_scan_folder(path: &Path, spec: &InputSpec, sensor: SensorModel) -> Result<OpenedInput> {
    let timing = FrameTiming::Rate {
        start_s: 0.0,
        rate_hz: spec.rate_hz,
    };
    let source = FolderSource::open(path, timing)?.with_sensor(sensor);
    if source.files().is_empty() {
        let mut why =
            "no .pcd or .bin scans, metadata.yaml or scenario.toml in this folder".to_string();
        if let Some(w) = source.warnings().first() {
            why = format!("{why} ({w})");
        }
        return Err(Error::invalid(path.display().to_string(), why));
    }
    // Frame times from the folder's times.txt, else its file numbers, else its file order.
    let (source, row_timing) = source.with_folder_timing(spec.rate_hz)?;
    let notes = source
        .timing_note()
        .map(str::to_string)
        .into_iter()
        .collect();
    Ok(OpenedInput {
        kind: InputKind::ScanFolder,
        source: Box::new(source),
        poses: poses_file(spec, Some(&row_timing))?,
        truth: None,
        moving_only: false,
        pose_skipped: SkipCounts::default(),
        notes,
    })
}

/// A capture: its scans, and its `$GPRMC` fixes as ego poses, else the poses file.
fn open_capture(
    path: &Path,
    spec: &InputSpec,
    cfg: &Config,
    sensor: SensorModel,
) -> Result<OpenedInput> {
    let mut notes = Vec::new();
    let options = decode_options(spec, cfg, sensor)?;
    let filter = CaptureFilter::from_config(&cfg.velodyne)?;
    let (gps, n_fixes, pose_skipped) = capture_gps(path, &filter)?;
    let poses = match gps {
        Some(track) => {
            notes.push(format!("ego poses: {n_fixes} GPRMC fixes of the capture"));
            Some(track)
        }
        None => {
            if n_fixes > 0 {
                notes.push(format!(
                    "{n_fixes} position packets without a valid GPRMC fix"
                ));
            }
            poses_file(spec, None)?
        }
    };
    let source = CaptureSource::open(path, options, filter)?;
    Ok(OpenedInput {
        kind: InputKind::Capture,
        source: Box::new(source),
        poses,
        truth: None,
        moving_only: false,
        pose_skipped,
        notes,
    })
}

/// A rosbag2 folder: its LiDAR topic as scans, its ego pose as chosen (see the module doc).
#[cfg(feature = "rosbag")]
fn open_bag(
    path: &Path,
    spec: &InputSpec,
    cfg: &Config,
    sensor: SensorModel,
) -> Result<OpenedInput> {
    let mut notes = Vec::new();
    let bag = Bag::open(path)?;
    for w in &bag.metadata().warnings {
        notes.push(format!("warning: {w}"));
    }
    let options = DecodeOptions::from_config(&cfg.velodyne, &cfg.sensor)?;
    let source = bag.scan_source(spec.topic.as_deref(), sensor, options)?;
    let chosen = spec.bag_poses != crate::types::PoseSelector::default();
    let (poses, pose_skipped) = match bag.poses(&spec.bag_poses) {
        Ok((track, skipped)) => {
            notes.push("ego poses: from the bag".into());
            (Some(track), skipped)
        }
        Err(e) if chosen => return Err(e),
        Err(e) => {
            notes.push(format!("no ego pose in the bag ({e})"));
            (poses_file(spec, None)?, SkipCounts::default())
        }
    };
    Ok(OpenedInput {
        kind: InputKind::Bag,
        source,
        poses,
        truth: None,
        moving_only: false,
        pose_skipped,
        notes,
    })
}

#[cfg(not(feature = "rosbag"))]
fn open_bag(
    path: &Path,
    _spec: &InputSpec,
    _cfg: &Config,
    _sensor: SensorModel,
) -> Result<OpenedInput> {
    Err(Error::invalid(
        path.display().to_string(),
        "a ROS 2 bag, but lidartrack was built without the `rosbag` feature",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_and_unknown_inputs_are_clear_errors() {
        let cfg = Config::default();
        let e = open_input(&InputSpec::default(), &cfg).err().unwrap();
        assert!(e.to_string().contains("UDP address"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let spec = InputSpec {
            path: Some(dir.path().join("nope")),
            ..InputSpec::default()
        };
        let e = open_input(&spec, &cfg).err().unwrap();
        assert!(e.to_string().contains("no such file"), "{e}");
        let f = dir.path().join("x.txt");
        std::fs::write(&f, "hello world").unwrap();
        let spec = InputSpec {
            path: Some(f),
            ..InputSpec::default()
        };
        let e = open_input(&spec, &cfg).err().unwrap();
        assert!(e.to_string().contains("not a supported input"), "{e}");
        let spec = InputSpec {
            path: Some(dir.path().to_path_buf()),
            rate_hz: 10.0,
            ..InputSpec::default()
        };
        let e = open_input(&spec, &cfg).err().unwrap();
        assert!(e.to_string().contains("no .pcd or .bin"), "{e}");
    }
}
