//! The simulation folder: writing a run to disk and reading it back.
//!
//! In (writing): the frames of a run. Out: a folder (layout and every column in
//! `docs/simulator.md`):
//!
//! ```text
//! scenario.toml        the scenario as run (seed and frame count in a comment on top)
//! frames.csv           frame,time_s,points
//! velodyne/NNNNNN.bin  KITTI .bin per frame: f32 x,y,z,intensity, sensor frame, metres
//! sidecar/NNNNNN.bin   per point, same order, 12 bytes little-endian:
//!                      ring u8, laser u8, class u8 (0 ground, 1 static, 2 person), 0 u8,
//!                      object id u32 (0 for ground), time_offset_s f32
//! poses.csv            time_s,x_m,y_m,z_m,yaw_rad   true vehicle pose, one row per frame
//! poses_gps.csv        time_s,x_m,y_m,z_m,yaw_rad   GPS/INS samples (absent when gps.rate_hz = 0)
//! ground_truth.csv     frame,time_s,id,class,x_m,y_m,z_m,visible_points
//! ```
//!
//! In (reading): such a folder. Out: [`SimFolder`] with poses and ground truth, and a
//! [`crate::dataset::folder::FolderSource`] over its scans that restores ring and time offset
//! from the sidecars.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::{GroundTruth, Label, ObjectClass, Scenario, SimFrame};
use crate::dataset::folder::{read_poses, FolderSource, FrameTiming};
use crate::error::{Error, Result};
use crate::formats::kitti_bin;
use crate::types::{Point, Pose, SensorModel};

/// Bytes per sidecar record.
const SIDECAR_RECORD_BYTES: usize = 12;

/// What [`write_folder`] wrote.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WriteSummary {
    /// Frames written.
    pub frames: usize,
    /// Points written over all frames.
    pub points: u64,
}

fn create(path: &Path) -> Result<BufWriter<File>> {
    Ok(BufWriter::new(
        File::create(path).map_err(|e| Error::io(path, e))?,
    ))
}

/// Encodes the sidecar of one frame.
fn encode_sidecar(frame: &SimFrame, out: &mut Vec<u8>) {
    out.clear();
    out.reserve(frame.scan.points.len() * SIDECAR_RECORD_BYTES);
    for ((p, l), laser) in frame
        .scan
        .points
        .iter()
        .zip(&frame.labels)
        .zip(&frame.lasers)
    {
        let (class, id) = match *l {
            Label::Ground => (0u8, 0u32),
            Label::Static(id) => (1, id),
            Label::Person(id) => (2, id),
        };
        out.extend_from_slice(&[p.ring as u8, *laser, class, 0]);
        out.extend_from_slice(&id.to_le_bytes());
        out.extend_from_slice(&p.time_offset_s.to_le_bytes());
    }
}

/// One decoded sidecar record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SidecarRecord {
    /// Ring, 0 = lowest beam.
    pub ring: u16,
    /// Firing laser id.
    pub laser: u8,
    /// Label.
    pub label: Label,
    /// Time offset from the scan start, seconds.
    pub time_offset_s: f32,
}

/// Decodes sidecar bytes; `name` is used in errors.
pub fn parse_sidecar(bytes: &[u8], name: &str) -> Result<Vec<SidecarRecord>> {
    if !bytes.len().is_multiple_of(SIDECAR_RECORD_BYTES) {
        return Err(Error::format(
            format!(
                "{name}: byte {}",
                bytes.len() - bytes.len() % SIDECAR_RECORD_BYTES
            ),
            format!(
                "length {} is not a multiple of 12 (truncated?)",
                bytes.len()
            ),
        ));
    }
    let mut out = Vec::with_capacity(bytes.len() / SIDECAR_RECORD_BYTES);
    for (i, r) in bytes.chunks_exact(SIDECAR_RECORD_BYTES).enumerate() {
        let id = u32::from_le_bytes([r[4], r[5], r[6], r[7]]);
        let label = match r[2] {
            0 => Label::Ground,
            1 => Label::Static(id),
            2 => Label::Person(id),
            c => {
                return Err(Error::format(
                    format!("{name}: byte {}", i * SIDECAR_RECORD_BYTES + 2),
                    format!("record {i}: unknown class code {c}"),
                ))
            }
        };
        let time_offset_s = f32::from_le_bytes([r[8], r[9], r[10], r[11]]);
        // Deskewing moves each point by its time offset: a NaN, an infinity or a time before
        // the scan started would move it anywhere.
        if !(time_offset_s.is_finite() && time_offset_s >= 0.0) {
            return Err(Error::format(
                format!("{name}: byte {}", i * SIDECAR_RECORD_BYTES + 8),
                format!("record {i}: time offset {time_offset_s} s is not a finite time ≥ 0"),
            ));
        }
        out.push(SidecarRecord {
            ring: r[0] as u16,
            laser: r[1],
            label,
            time_offset_s,
        });
    }
    Ok(out)
}

fn pose_row(w: &mut impl Write, p: &Pose) -> std::io::Result<()> {
    writeln!(
        w,
        "{},{},{},{},{}",
        p.time_s, p.x_m, p.y_m, p.z_m, p.yaw_rad
    )
}

/// Writes `frames` of a run of `scenario` with `seed` to `dir` (created if missing), one frame
/// at a time; `progress` is called after each frame with its index.
pub fn write_folder(
    dir: &Path,
    scenario: &Scenario,
    seed: u64,
    frames: impl Iterator<Item = SimFrame>,
    mut progress: impl FnMut(usize),
) -> Result<WriteSummary> {
    let velo = dir.join("velodyne");
    let side = dir.join("sidecar");
    for d in [dir, &velo, &side] {
        std::fs::create_dir_all(d).map_err(|e| Error::io(d, e))?;
    }
    let io = |p: &Path| {
        let p = p.to_path_buf();
        move |e| Error::io(&p, e)
    };
    let frames_path = dir.join("frames.csv");
    let poses_path = dir.join("poses.csv");
    let gps_path = dir.join("poses_gps.csv");
    let truth_path = dir.join("ground_truth.csv");
    let mut frames_csv = create(&frames_path)?;
    let mut poses = create(&poses_path)?;
    // GPS off (rate 0): no poses_gps.csv at all, rather than a header-only file that every
    // reader of poses must reject.
    let mut gps = if scenario.gps.rate_hz > 0.0 {
        Some(create(&gps_path)?)
    } else {
        None
    };
    let mut truth = create(&truth_path)?;
    writeln!(frames_csv, "frame,time_s,points").map_err(io(&frames_path))?;
    writeln!(poses, "time_s,x_m,y_m,z_m,yaw_rad").map_err(io(&poses_path))?;
    if let Some(gps) = gps.as_mut() {
        writeln!(gps, "time_s,x_m,y_m,z_m,yaw_rad").map_err(io(&gps_path))?;
    }
    writeln!(truth, "frame,time_s,id,class,x_m,y_m,z_m,visible_points").map_err(io(&truth_path))?;
    let mut summary = WriteSummary {
        frames: 0,
        points: 0,
    };
    let mut side_bytes = Vec::new();
    for f in frames {
        let name = format!("{:06}.bin", f.index);
        let bin = velo.join(&name);
        std::fs::write(&bin, kitti_bin::encode(&f.scan.points)).map_err(io(&bin))?;
        encode_sidecar(&f, &mut side_bytes);
        let sc = side.join(&name);
        std::fs::write(&sc, &side_bytes).map_err(io(&sc))?;
        writeln!(
            frames_csv,
            "{},{},{}",
            f.index,
            f.scan.timestamp_s,
            f.scan.points.len()
        )
        .map_err(io(&frames_path))?;
        pose_row(&mut poses, &f.true_pose).map_err(io(&poses_path))?;
        if let Some(gps) = gps.as_mut() {
            for g in &f.gps_samples {
                pose_row(gps, g).map_err(io(&gps_path))?;
            }
        }
        for g in &f.ground_truth {
            writeln!(
                truth,
                "{},{},{},{},{},{},{},{}",
                g.frame,
                g.time_s,
                g.id,
                g.class.as_str(),
                g.x_m,
                g.y_m,
                g.z_m,
                g.visible_points
            )
            .map_err(io(&truth_path))?;
        }
        summary.frames += 1;
        summary.points += f.scan.points.len() as u64;
        progress(f.index);
    }
    for (w, p) in [
        (&mut frames_csv, &frames_path),
        (&mut poses, &poses_path),
        (&mut truth, &truth_path),
    ] {
        w.flush().map_err(io(p))?;
    }
    if let Some(gps) = gps.as_mut() {
        gps.flush().map_err(io(&gps_path))?;
    }
    let toml_path = dir.join("scenario.toml");
    let text = format!(
        "# lidartrack simulate: seed = {seed}, frames = {}\n{}",
        summary.frames,
        scenario.to_toml()?
    );
    std::fs::write(&toml_path, text).map_err(io(&toml_path))?;
    Ok(summary)
}

/// A simulation folder read back.
#[derive(Debug, Clone)]
pub struct SimFolder {
    /// The folder.
    pub dir: PathBuf,
    /// The scenario as run.
    pub scenario: Scenario,
    /// Time of each frame, seconds, indexed by frame.
    pub frame_times_s: Vec<f64>,
    /// True vehicle pose per frame.
    pub true_poses: Vec<Pose>,
    /// GPS/INS samples.
    pub gps_poses: Vec<Pose>,
    /// Ground-truth rows of all frames.
    pub ground_truth: Vec<GroundTruth>,
}

/// Reads the scan of a simulation folder's `velodyne/NNNNNN.bin` together with its sidecar
/// (`../sidecar/NNNNNN.bin`), restoring ring and time offset. A [`crate::dataset::folder`]
/// reader hook.
fn read_sim_scan(path: &Path) -> Result<Vec<Point>> {
    let (points, _) = read_scan_with_sidecar(path)?;
    Ok(points)
}

fn sidecar_path(bin: &Path) -> Result<PathBuf> {
    let name = bin
        .file_name()
        .ok_or_else(|| Error::invalid(bin.display().to_string(), "not a file"))?;
    let parent = bin
        .parent()
        .and_then(Path::parent)
        .ok_or_else(|| Error::invalid(bin.display().to_string(), "not inside velodyne/"))?;
    Ok(parent.join("sidecar").join(name))
}

fn read_scan_with_sidecar(path: &Path) -> Result<(Vec<Point>, Vec<SidecarRecord>)> {
    let mut points = kitti_bin::read(path)?;
    let sc = sidecar_path(path)?;
    let bytes = crate::error::read_regular_file(&sc)?;
    let records = parse_sidecar(&bytes, &sc.display().to_string())?;
    if records.len() != points.len() {
        return Err(Error::format(
            sc.display().to_string(),
            format!(
                "{} sidecar records for {} points in {}",
                records.len(),
                points.len(),
                path.display()
            ),
        ));
    }
    for (p, r) in points.iter_mut().zip(&records) {
        p.ring = r.ring;
        p.time_offset_s = r.time_offset_s;
    }
    Ok((points, records))
}

fn parse_csv<T>(
    path: &Path,
    header: &str,
    row: impl FnMut(&[&str]) -> Option<T>,
) -> Result<Vec<T>> {
    Ok(parse_csv_lines(path, header, row)?
        .into_iter()
        .map(|(_, r)| r)
        .collect())
}

/// As [`parse_csv`], each row with its line number (1-based).
fn parse_csv_lines<T>(
    path: &Path,
    header: &str,
    mut row: impl FnMut(&[&str]) -> Option<T>,
) -> Result<Vec<(usize, T)>> {
    let text = crate::error::read_regular_text(path)?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == header => {}
        _ => {
            return Err(Error::format(
                format!("{}: line 1", path.display()),
                format!("expected header '{header}'"),
            ))
        }
    }
    let n = header.split(',').count();
    let mut out = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed = (fields.len() == n).then(|| row(&fields)).flatten();
        out.push((
            i + 1,
            parsed.ok_or_else(|| {
                Error::format(
                    format!("{}: line {}", path.display(), i + 1),
                    format!("expected {n} fields '{header}', got '{line}'"),
                )
            })?,
        ));
    }
    Ok(out)
}

/// Reads a folder written by [`write_folder`].
pub fn read_folder(dir: &Path) -> Result<SimFolder> {
    let scenario_path = dir.join("scenario.toml");
    let scenario = Scenario::from_file(&scenario_path)?;
    let frame_times_s = parse_csv(&dir.join("frames.csv"), "frame,time_s,points", |f| {
        f[1].parse::<f64>().ok()
    })?;
    let true_poses = read_poses(&dir.join("poses.csv"), None)?;
    let gps_path = dir.join("poses_gps.csv");
    let gps_poses = if scenario.gps.rate_hz == 0.0 && !gps_path.exists() {
        Vec::new() // GPS was off
    } else {
        read_poses(&gps_path, None)?
    };
    let truth_path = dir.join("ground_truth.csv");
    let ground_truth = parse_csv_lines(
        &truth_path,
        "frame,time_s,id,class,x_m,y_m,z_m,visible_points",
        |f| {
            Some(GroundTruth {
                frame: f[0].parse().ok()?,
                time_s: f[1].parse().ok()?,
                id: f[2].parse().ok()?,
                class: ObjectClass::parse(f[3])?,
                x_m: f[4].parse().ok()?,
                y_m: f[5].parse().ok()?,
                z_m: f[6].parse().ok()?,
                visible_points: f[7].parse().ok()?,
            })
        },
    )?;
    // A (frame, id) twice was refused only when scored, as "row 7 occurs twice", naming no file.
    let mut first_line = std::collections::HashMap::new();
    for (line, g) in &ground_truth {
        if let Some(first) = first_line.insert((g.frame, g.id), *line) {
            return Err(Error::format(
                format!("{}: line {line}", truth_path.display()),
                format!(
                    "frame {} id {} occurs twice (first on line {first})",
                    g.frame, g.id
                ),
            ));
        }
    }
    let ground_truth = ground_truth.into_iter().map(|(_, g)| g).collect();
    Ok(SimFolder {
        dir: dir.to_path_buf(),
        scenario,
        frame_times_s,
        true_poses,
        gps_poses,
        ground_truth,
    })
}

impl SimFolder {
    /// The scans as a scan source (ring and time offset restored from the sidecars, frame
    /// times from `frames.csv`).
    pub fn scans(&self) -> Result<FolderSource> {
        Ok(FolderSource::open_with(
            &self.dir.join("velodyne"),
            FrameTiming::Times(self.frame_times_s.clone()),
            vec![("bin".to_string(), read_sim_scan as _)],
        )?
        .with_sensor(SensorModel::Hdl32e))
    }

    /// Points, labels and firing laser ids of frame `index`.
    pub fn read_frame(&self, index: usize) -> Result<(Vec<Point>, Vec<Label>, Vec<u8>)> {
        let path = self.dir.join("velodyne").join(format!("{index:06}.bin"));
        let (points, records) = read_scan_with_sidecar(&path)?;
        let labels = records.iter().map(|r| r.label).collect();
        let lasers = records.iter().map(|r| r.laser).collect();
        Ok((points, labels, lasers))
    }

    /// Ground-truth rows of frame `index`.
    pub fn truth_of_frame(&self, index: usize) -> impl Iterator<Item = &GroundTruth> {
        self.ground_truth.iter().filter(move |g| g.frame == index)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(class: u8, id: u32, t: f32) -> Vec<u8> {
        let mut r = vec![3, 7, class, 0];
        r.extend_from_slice(&id.to_le_bytes());
        r.extend_from_slice(&t.to_le_bytes());
        r
    }

    /// Hand-made records: a person's point read back field by field; a time offset that is
    /// NaN, infinite or negative is an error naming the byte (such a record went on to
    /// deskewing as it was; seen while writing the text_files fuzz target).
    #[test]
    fn sidecar_records_and_bad_time_offsets() {
        let mut bytes = record(0, 0, 0.0);
        bytes.extend(record(2, 42, 0.05));
        let r = parse_sidecar(&bytes, "s.bin").unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!((r[1].ring, r[1].laser), (3, 7));
        assert_eq!(r[1].label, Label::Person(42));
        assert_eq!(r[1].time_offset_s, 0.05);
        for bad in [f32::NAN, f32::INFINITY, -0.01] {
            let mut bytes = record(0, 0, 0.0);
            bytes.extend(record(1, 5, bad));
            let e = parse_sidecar(&bytes, "s.bin").unwrap_err().to_string();
            assert!(
                e.contains("s.bin: byte 20") && e.contains("record 1"),
                "{e}"
            );
        }
        let e = parse_sidecar(&bytes[..13], "s.bin")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("s.bin: byte 12") && e.contains("multiple of 12"),
            "{e}"
        );
    }
}
