//! A folder of scan files as a [`ScanSource`], and ego poses from a text file.
//!
//! In: a folder with one point-cloud file per revolution (read in file-name order; which files
//! count and how each is read is decided by its extension through a pluggable table of reader
//! functions, KITTI `.bin` by default), frame times (a list, or a start time and frame rate for
//! formats without times), and optionally a pose file. Out: [`Scan`]s and [`Pose`]s.
//!
//! Pose files ([`read_poses`]):
//! - CSV (comma, or whitespace separated) with columns time, x, y, yaw and optionally z, in
//!   that order when there is no header. A header may name them in any order, with or without
//!   units: `time_s,x_m,y_m,yaw_rad`, `t,x,y,heading`, `time [ms],x (m),y (m),yaw (deg)`.
//!   Recognised units: s, ms, us, ns; m; rad, deg. Lines starting with `#` are comments.
//! - KITTI odometry poses: 12 numbers per line, the row-major 3×4 matrix `[R | t]` of camera 0
//!   (x right, y down, z forward) in the first camera frame. Converted to the planar world frame
//!   x forward = `t_z`, y left = `−t_x`, z up = `−t_y`, yaw = `atan2(−R₀₂, R₂₂)`. Rows carry no
//!   time, so a [`FrameTiming`] must be given.

use std::path::{Path, PathBuf};

use crate::dataset::scan_file::require_points;
use crate::error::{Error, Result};
use crate::formats::{kitti_bin, pcd};
use crate::source::{ScanSource, SkipCounts};
use crate::types::{Point, Pose, Scan, SensorModel};

/// Reads one scan file into points (sensor frame).
type PointReader = fn(&Path) -> Result<Vec<Point>>;

/// Times of the frames of a folder.
#[derive(Debug, Clone, PartialEq)]
pub enum FrameTiming {
    /// Frame `i` at `start_s + i / rate_hz`, seconds.
    Rate {
        /// Time of the first frame, seconds.
        start_s: f64,
        /// Frames per second, hertz.
        rate_hz: f64,
    },
    /// One time per frame, seconds.
    Times(Vec<f64>),
}

impl FrameTiming {
    /// Time of frame `i`, seconds, if known.
    pub fn time_s(&self, i: usize) -> Option<f64> {
        match self {
            FrameTiming::Rate { start_s, rate_hz } => Some(start_s + i as f64 / rate_hz),
            FrameTiming::Times(t) => t.get(i).copied(),
        }
    }
}

/// The readers used by [`FolderSource::open`]: `.bin` as KITTI, `.pcd` as PCD.
pub fn default_readers() -> Vec<(String, PointReader)> {
    vec![
        ("bin".to_string(), read_bin_points as PointReader),
        ("pcd".to_string(), read_pcd_points as PointReader),
    ]
}

/// A KITTI `.bin` scan; one without a point is an error (see [`require_points`]).
fn read_bin_points(path: &Path) -> Result<Vec<Point>> {
    let points = kitti_bin::read(path)?;
    require_points(&path.display().to_string(), points.len(), points.len())?;
    Ok(points)
}

/// A PCD scan; one without a finite point is an error (see [`require_points`]).
fn read_pcd_points(path: &Path) -> Result<Vec<Point>> {
    let cloud = pcd::read_pcd(path)?;
    require_points(
        &path.display().to_string(),
        cloud.points.len(),
        cloud.num_records,
    )?;
    Ok(cloud.points)
}

/// Scans from a folder of files, one file per revolution, in file-name order.
pub struct FolderSource {
    dir: PathBuf,
    files: Vec<PathBuf>,
    readers: Vec<(String, PointReader)>,
    timing: FrameTiming,
    sensor: SensorModel,
    next: usize,
    skipped: SkipCounts,
    errors: Vec<String>,
    timing_note: Option<String>,
}

/// The frame times of a scan folder, as [`folder_timing`] chose them.
#[derive(Debug, Clone, PartialEq)]
pub struct FolderTiming {
    /// One time per scan file, in reading order.
    pub frames: FrameTiming,
    /// Times by scan number, for KITTI pose rows (row `k` belongs to scan number `k`; without
    /// numbers, to the `k`-th file).
    pub rows: FrameTiming,
    /// Which timing was used, in words (for the run's output).
    pub note: String,
    /// Gaps in the file numbering.
    pub gaps: Vec<NumberingGap>,
}

/// Scans missing from a numbered folder: between two files whose numbers are not consecutive.
#[derive(Debug, Clone, PartialEq)]
pub struct NumberingGap {
    /// How many numbers are missing.
    pub missing: u64,
    /// The warning, naming the files on either side.
    pub message: String,
}

/// Name of the frame-time file of a scan folder (KITTI's convention: one time in seconds per
/// line, line `k` the time of scan number `k`, or of the `k`-th file when the files are not
/// numbered).
pub const TIMES_FILE: &str = "times.txt";

/// The scan numbers of `files` (each stem all digits, in increasing order in name order), or
/// `None` when they are not numbered so.
fn scan_numbers(files: &[PathBuf]) -> Option<Vec<u64>> {
    let mut out: Vec<u64> = Vec::with_capacity(files.len());
    for f in files {
        let stem = f.file_stem()?.to_str()?;
        if stem.is_empty() || stem.len() > 18 || !stem.bytes().all(|b| b.is_ascii_digit()) {
            return None;
        }
        let n: u64 = stem.parse().ok()?;
        if out.last().is_some_and(|&last| last >= n) {
            return None;
        }
        out.push(n);
    }
    Some(out)
}

/// The acquisition stamps in the scan files' names, seconds, when every name is one and they
/// increase: `SEC.FRAC` with at least nine digits of seconds (Unix time; what `bag_to_pcd`-style
/// exporters write, e.g. `1355263364.473090000.pcd`), or an integer of 16 to 19 digits
/// (microseconds or nanoseconds since 1970, by its length). `None` otherwise.
fn scan_stamps(files: &[PathBuf]) -> Option<Vec<f64>> {
    let mut out: Vec<f64> = Vec::with_capacity(files.len());
    for f in files {
        let stem = f.file_stem()?.to_str()?;
        let t = match stem.split_once('.') {
            Some((sec, frac)) => {
                let digits = |x: &str| !x.is_empty() && x.bytes().all(|b| b.is_ascii_digit());
                if !(digits(sec) && digits(frac) && (9..=11).contains(&sec.len())) {
                    return None;
                }
                stem.parse::<f64>().ok()?
            }
            None => {
                if !(16..=19).contains(&stem.len()) || !stem.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                let n: u64 = stem.parse().ok()?;
                if stem.len() >= 19 {
                    n as f64 * 1e-9
                } else {
                    n as f64 * 1e-6
                }
            }
        };
        if out.last().is_some_and(|&last| last >= t) {
            return None;
        }
        out.push(t);
    }
    (!out.is_empty()).then_some(out)
}

/// Gaps in stamped scans: an interval over 1.8 × the median interval is a missing scan.
fn stamp_gaps(dir: &Path, files: &[PathBuf], stamps: &[f64]) -> Vec<NumberingGap> {
    let mut dts: Vec<f64> = stamps.windows(2).map(|w| w[1] - w[0]).collect();
    if dts.len() < 2 {
        return Vec::new();
    }
    dts.sort_by(f64::total_cmp);
    let median = dts[dts.len() / 2];
    stamps
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[1] - w[0] > 1.8 * median)
        .map(|(k, w)| {
            let missing = (((w[1] - w[0]) / median).round() as u64).saturating_sub(1).max(1);
            NumberingGap {
                missing,
                message: format!(
                    "{}: {:.3} s between {} and {} where scans come every {:.3} s: about {missing} scan{} missing (the later scans keep their stamps)",
                    dir.display(),
                    w[1] - w[0],
                    file_name(&files[k]),
                    file_name(&files[k + 1]),
                    median,
                    if missing == 1 { "" } else { "s" }
                ),
            }
        })
        .collect()
}

/// Where the `times.txt` of scan folder `dir` is: in it, or beside it when it is a KITTI
/// `velodyne` folder (`sequences/00/times.txt` beside `sequences/00/velodyne/`).
fn times_file(dir: &Path) -> Option<PathBuf> {
    let here = dir.join(TIMES_FILE);
    if here.is_file() {
        return Some(here);
    }
    let name = dir.file_name()?.to_str()?;
    if name == "velodyne" || name == "velodyne_points" {
        let beside = dir.parent()?.join(TIMES_FILE);
        if beside.is_file() {
            return Some(beside);
        }
    }
    None
}

/// Reads a `times.txt`: one finite time in seconds per non-empty line, strictly increasing.
pub fn read_times(path: &Path) -> Result<Vec<f64>> {
    let text = crate::error::read_regular_text(path)?;
    parse_times(&text, &path.display().to_string())
}

/// As [`read_times`], from the text; `name` (the file) is used in errors.
pub fn parse_times(text: &str, name: &str) -> Result<Vec<f64>> {
    let mut out: Vec<f64> = Vec::new();
    let mut prev_line = 0;
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        let no = i + 1;
        let t: f64 = l
            .parse()
            .map_err(|_| Error::format(loc(name, no), format!("'{l}' is not a time in seconds")))?;
        if !t.is_finite() {
            return Err(Error::format(loc(name, no), format!("'{l}' is not finite")));
        }
        if let Some(&last) = out.last() {
            if t <= last {
                return Err(Error::format(
                    loc(name, no),
                    format!(
                        "time {t} s is not after line {prev_line}'s {last} s: scan times must \
                         increase"
                    ),
                ));
            }
        }
        out.push(t);
        prev_line = no;
    }
    if out.is_empty() {
        return Err(Error::format(name, "no times in file"));
    }
    Ok(out)
}

/// The frame times of the scan `files` of folder `dir` (see [`FolderSource::with_folder_timing`]).
/// With a `times.txt` (see [`TIMES_FILE`]) its times are used, by scan number when the files
/// are numbered; it must have a time for every scan. Without one, numbered scans are at
/// `(number − first number) / rate_hz`, so a missing scan does not move the later ones; files
/// named by their stamps (`SEC.FRAC`, or micro/nanoseconds) at those stamps, an interval over
/// 1.8 × the median one reported as a gap; others at `index / rate_hz`.
pub fn folder_timing(dir: &Path, files: &[PathBuf], rate_hz: f64) -> Result<FolderTiming> {
    if !(rate_hz > 0.0 && rate_hz.is_finite()) {
        return Err(Error::invalid("frame rate", "must be positive"));
    }
    let stamps = scan_stamps(files);
    // Stamps of 16 digits and more would also read as (huge) scan numbers.
    let numbers = if stamps.is_some() {
        None
    } else {
        scan_numbers(files)
    };
    let mut gaps = Vec::new();
    if let Some(nums) = &numbers {
        for (k, w) in nums.windows(2).enumerate() {
            if w[1] > w[0] + 1 {
                let missing = w[1] - w[0] - 1;
                gaps.push(NumberingGap {
                    missing,
                    message: format!(
                        "{}: scan numbering jumps from {} to {}: {missing} scan{} missing \
                         (the later scans keep the times of their numbers)",
                        dir.display(),
                        file_name(&files[k]),
                        file_name(&files[k + 1]),
                        if missing == 1 { "" } else { "s" }
                    ),
                });
            }
        }
    }
    if let Some(tf) = times_file(dir) {
        let times = read_times(&tf)?;
        let name = tf.display().to_string();
        let frames = match &numbers {
            Some(nums) => {
                let mut per_file = Vec::with_capacity(nums.len());
                for (f, &n) in files.iter().zip(nums) {
                    let t = usize::try_from(n).ok().and_then(|k| times.get(k));
                    let Some(&t) = t else {
                        return Err(Error::format(
                            &name,
                            format!(
                                "{} times, but there is scan number {n} ({}): line k + 1 is the \
                                 time of scan k",
                                times.len(),
                                f.display()
                            ),
                        ));
                    };
                    per_file.push(t);
                }
                per_file
            }
            None => {
                if times.len() != files.len() {
                    return Err(Error::format(
                        &name,
                        format!(
                            "{} times for {} scan files (the file names are not numbers, so \
                             line k is the time of the k-th file in name order)",
                            times.len(),
                            files.len()
                        ),
                    ));
                }
                times.clone()
            }
        };
        let how = if numbers.is_some() {
            "by scan number"
        } else {
            "in file-name order"
        };
        return Ok(FolderTiming {
            frames: FrameTiming::Times(frames),
            rows: FrameTiming::Times(times),
            note: format!("frame times: {name} ({how})"),
            gaps,
        });
    }
    if let Some(stamps) = stamps {
        let gaps = stamp_gaps(dir, files, &stamps);
        return Ok(FolderTiming {
            frames: FrameTiming::Times(stamps.clone()),
            rows: FrameTiming::Times(stamps),
            note: format!(
                "frame times: the stamps in the file names (no {TIMES_FILE} in {})",
                dir.display()
            ),
            gaps,
        });
    }
    match numbers {
        Some(nums) if !nums.is_empty() => {
            let first = nums[0];
            let frames = nums.iter().map(|&n| (n - first) as f64 / rate_hz).collect();
            Ok(FolderTiming {
                frames: FrameTiming::Times(frames),
                rows: FrameTiming::Rate {
                    start_s: -(first as f64) / rate_hz,
                    rate_hz,
                },
                note: format!(
                    "frame times: (scan number − {first}) / {rate_hz} Hz (no {TIMES_FILE} in {})",
                    dir.display()
                ),
                gaps,
            })
        }
        _ => {
            let timing = FrameTiming::Rate {
                start_s: 0.0,
                rate_hz,
            };
            Ok(FolderTiming {
                frames: timing.clone(),
                rows: timing,
                note: format!(
                    "frame times: file order / {rate_hz} Hz (no {TIMES_FILE} in {}, and the \
                     file names are not scan numbers)",
                    dir.display()
                ),
                gaps,
            })
        }
    }
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| p.display().to_string())
}

impl FolderSource {
    /// Opens `dir` with the [`default_readers`].
    pub fn open(dir: &Path, timing: FrameTiming) -> Result<Self> {
        Self::open_with(dir, timing, default_readers())
    }

    /// Opens `dir` reading files whose extension (case-insensitive, without the dot) is in
    /// `readers` with that reader; other files are ignored.
    pub fn open_with(
        dir: &Path,
        timing: FrameTiming,
        readers: Vec<(String, PointReader)>,
    ) -> Result<Self> {
        if let FrameTiming::Rate { rate_hz, .. } = timing {
            if !(rate_hz > 0.0 && rate_hz.is_finite()) {
                return Err(Error::invalid("frame rate", "must be positive"));
            }
        }
        let mut files = Vec::new();
        let mut skipped = SkipCounts::default();
        let mut errors = Vec::new();
        let mut not_files = Vec::new();
        for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
            let path = entry.map_err(|e| Error::io(dir, e))?.path();
            if reader_for(&readers, &path).is_none() {
                continue;
            }
            if path.is_file() {
                files.push(path);
            } else {
                // A folder named `001.pcd` (or a FIFO, a dangling link) is named and counted,
                // not silently passed over: it may be the scan the user meant.
                not_files.push(path);
            }
        }
        files.sort();
        not_files.sort();
        for path in not_files {
            let what = if path.is_dir() {
                "a directory"
            } else {
                "not a regular file"
            };
            skipped.add("scan name that is not a regular file");
            errors.push(format!(
                "{}: {what}, named like a scan file; skipped",
                path.display()
            ));
        }
        if let FrameTiming::Times(t) = &timing {
            if t.len() != files.len() {
                return Err(Error::invalid(
                    dir.display().to_string(),
                    format!("{} scan files but {} frame times", files.len(), t.len()),
                ));
            }
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            files,
            readers,
            timing,
            sensor: SensorModel::Unknown,
            next: 0,
            skipped,
            errors,
            timing_note: None,
        })
    }

    /// Takes the frame times from the folder itself (see [`folder_timing`]): `times.txt` when
    /// it is there, else the file numbers at `rate_hz`, else the file order at `rate_hz`.
    /// Gaps in the file numbering are warned about and counted. Returns the source and the
    /// timing of KITTI pose rows (row `k` is scan number `k`).
    pub fn with_folder_timing(mut self, rate_hz: f64) -> Result<(Self, FrameTiming)> {
        let t = folder_timing(&self.dir, &self.files, rate_hz)?;
        self.timing = t.frames;
        for gap in &t.gaps {
            self.skipped
                .add_n("missing scan (gap in the file numbering)", gap.missing);
            self.errors.push(gap.message.clone());
        }
        self.timing_note = Some(t.note);
        Ok((self, t.rows))
    }

    /// Which frame timing [`FolderSource::with_folder_timing`] chose, in words.
    pub fn timing_note(&self) -> Option<&str> {
        self.timing_note.as_deref()
    }

    /// Sets the sensor model the scans are tagged with (default unknown).
    pub fn with_sensor(mut self, sensor: SensorModel) -> Self {
        self.sensor = sensor;
        self
    }

    /// The scan files in reading order.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Messages of the files that could not be read (each also counted in `skipped`).
    pub fn errors(&self) -> &[String] {
        &self.errors
    }
}

fn reader_for(readers: &[(String, PointReader)], path: &Path) -> Option<PointReader> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    readers
        .iter()
        .find(|(e, _)| e.eq_ignore_ascii_case(&ext))
        .map(|(_, r)| *r)
}

impl ScanSource for FolderSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        while self.next < self.files.len() {
            let i = self.next;
            self.next += 1;
            let path = &self.files[i];
            let reader = reader_for(&self.readers, path)?;
            match reader(path) {
                Ok(points) => {
                    return Some(Ok(Scan {
                        timestamp_s: self.timing.time_s(i).unwrap_or(f64::NAN),
                        sensor: self.sensor,
                        points,
                        partial: false,
                    }))
                }
                Err(e) => {
                    // A bad file is skipped and reported, the others are still read.
                    self.skipped.add("unreadable scan file");
                    self.errors.push(format!("{e}; file skipped"));
                }
            }
        }
        None
    }

    fn len_hint(&self) -> Option<usize> {
        Some(self.files.len() - self.next)
    }

    fn skipped(&self) -> SkipCounts {
        self.skipped.clone()
    }

    fn warnings(&self) -> Vec<String> {
        self.errors.clone()
    }
}

#[derive(Clone, Copy)]
enum Col {
    Time,
    X,
    Y,
    Z,
    Yaw,
}

fn parse_header_field(field: &str) -> Option<(Col, f64)> {
    let f = field.trim().to_ascii_lowercase();
    let (name, unit) = if let Some(i) = f.find(['[', '(']) {
        let unit = f[i + 1..].trim_end_matches([']', ')']).trim().to_string();
        (f[..i].trim().to_string(), unit)
    } else if let Some(i) = f.rfind('_') {
        (f[..i].to_string(), f[i + 1..].to_string())
    } else {
        (f.clone(), String::new())
    };
    let col = match name.as_str() {
        "time" | "t" | "timestamp" | "stamp" => Col::Time,
        "x" => Col::X,
        "y" => Col::Y,
        "z" => Col::Z,
        "yaw" | "heading" | "theta" => Col::Yaw,
        _ => return None,
    };
    let scale = match (col, unit.as_str()) {
        (_, "") => 1.0,
        (Col::Time, "s") => 1.0,
        (Col::Time, "ms") => 1e-3,
        (Col::Time, "us") => 1e-6,
        (Col::Time, "ns") => 1e-9,
        (Col::X | Col::Y | Col::Z, "m") => 1.0,
        (Col::Yaw, "rad") => 1.0,
        (Col::Yaw, "deg") => std::f64::consts::PI / 180.0,
        _ => return None,
    };
    Some((col, scale))
}

/// Reads ego poses (vehicle → world) from a CSV or KITTI odometry file (see the module docs).
/// `timing` gives the times of KITTI rows and is ignored for CSV.
pub fn read_poses(path: &Path, timing: Option<&FrameTiming>) -> Result<Vec<Pose>> {
    let text = crate::error::read_regular_text(path)?;
    parse_poses(&text, &path.display().to_string(), timing)
}

/// As [`read_poses`], from the file's text; `name` (the file) is used in errors.
pub fn parse_poses(text: &str, name: &str, timing: Option<&FrameTiming>) -> Result<Vec<Pose>> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .peekable();
    let Some(&(first_no, first)) = lines.peek() else {
        return Err(Error::format(name, "no poses in file"));
    };
    let first_fields = split_fields(first);
    let numeric = first_fields.iter().all(|f| f.parse::<f64>().is_ok());
    if numeric && first_fields.len() == 12 {
        let timing = timing.ok_or_else(|| {
            Error::format(
                loc(name, first_no),
                "KITTI pose rows carry no time: give a frame rate or frame times",
            )
        })?;
        let rows = kitti_rows(lines, name, timing)?;
        check_poses(&rows, name)?;
        return Ok(rows.into_iter().map(|(_, p)| p).collect());
    }
    // CSV: columns from the header or positional.
    let (cols, scales) = if numeric {
        let cols = positional_columns(first_fields.len(), name, first_no)?;
        let n = cols.len();
        (cols, vec![1.0; n])
    } else {
        lines.next();
        header_columns(&first_fields, name, first_no)?
    };
    let out = csv_rows(lines, name, &cols, &scales)?;
    if out.is_empty() {
        return Err(Error::format(name, "no poses in file"));
    }
    check_poses(&out, name)?;
    Ok(out.into_iter().map(|(_, p)| p).collect())
}

/// Largest position coordinate of an ego pose, metres: ten times the Earth's circumference, far
/// beyond any map frame (UTM northings reach 10⁷ m). Larger is a corrupt row (x = 10³⁰⁰ was
/// taken, and made every world coordinate meaningless).
pub const MAX_POSE_COORD_M: f64 = 4.0e8;

/// Largest |yaw| of an ego pose, radians: an unwrapped heading of 10⁵ turns. Beyond it an f64
/// yaw has lost the precision of a heading (at 10³⁰⁰ the angle is noise).
pub const MAX_POSE_YAW_RAD: f64 = 1.0e6;

/// `v` as an error message shows it: 1e300 rather than three hundred digits.
fn short(v: f64) -> String {
    if v.abs() >= 1e6 {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Refuses pose rows (`(line, pose)` of file `name`) that cannot be right: a coordinate beyond
/// [`MAX_POSE_COORD_M`], a yaw beyond [`MAX_POSE_YAW_RAD`], or two rows at the same time at
/// different places (which one would the vehicle be at?). Two identical rows are kept.
fn check_poses(rows: &[(usize, Pose)], name: &str) -> Result<()> {
    for (no, p) in rows {
        for (what, v) in [("x", p.x_m), ("y", p.y_m), ("z", p.z_m)] {
            if v.abs() > MAX_POSE_COORD_M {
                return Err(Error::format(
                    loc(name, *no),
                    format!("{what} = {} m is beyond ±{MAX_POSE_COORD_M:e} m", short(v)),
                ));
            }
        }
        if p.yaw_rad.abs() > MAX_POSE_YAW_RAD {
            return Err(Error::format(
                loc(name, *no),
                format!(
                    "yaw = {} rad is beyond ±{MAX_POSE_YAW_RAD:e} rad",
                    short(p.yaw_rad)
                ),
            ));
        }
    }
    let mut by_time: Vec<&(usize, Pose)> = rows.iter().collect();
    by_time.sort_by(|a, b| a.1.time_s.total_cmp(&b.1.time_s).then(a.0.cmp(&b.0)));
    for w in by_time.windows(2) {
        let ((la, a), (lb, b)) = (w[0], w[1]);
        if a.time_s == b.time_s && a != b {
            return Err(Error::format(
                loc(name, *lb),
                format!(
                    "a second pose at time {} s (line {la}) at another place or heading: \
                     (x, y, z, yaw) = ({}, {}, {}, {}) and ({}, {}, {}, {})",
                    a.time_s, a.x_m, a.y_m, a.z_m, a.yaw_rad, b.x_m, b.y_m, b.z_m, b.yaw_rad
                ),
            ));
        }
    }
    Ok(())
}

/// Where line `line` of file `name` is, for errors.
fn loc(name: &str, line: usize) -> String {
    format!("{name}: line {line}")
}

/// The fields of a pose line: comma separated if it has a comma, else whitespace separated.
fn split_fields(l: &str) -> Vec<String> {
    if l.contains(',') {
        l.split(',').map(|s| s.trim().to_string()).collect()
    } else {
        l.split_whitespace().map(str::to_string).collect()
    }
}

/// KITTI odometry rows (numbered lines), the `i`-th at frame time `i` of `timing`.
fn kitti_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    name: &str,
    timing: &FrameTiming,
) -> Result<Vec<(usize, Pose)>> {
    let mut out = Vec::new();
    for (i, (no, line)) in lines.enumerate() {
        let v: Vec<f64> = split_fields(line)
            .iter()
            .map(|f| f.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| Error::format(loc(name, no), "a field is not a number"))?;
        if v.len() != 12 {
            return Err(Error::format(
                loc(name, no),
                format!("expected 12 numbers of a 3×4 pose, got {}", v.len()),
            ));
        }
        // `parse` reads "nan" and "inf" as numbers.
        if let Some(f) = v.iter().find(|f| !f.is_finite()) {
            return Err(Error::format(loc(name, no), format!("'{f}' is not finite")));
        }
        let time_s = timing
            .time_s(i)
            .ok_or_else(|| Error::format(loc(name, no), "more pose rows than frame times"))?;
        out.push((
            no,
            Pose {
                time_s,
                x_m: v[11],
                y_m: -v[3],
                z_m: -v[7],
                yaw_rad: (-v[2]).atan2(v[10]),
            },
        ));
    }
    Ok(out)
}

/// The columns of a CSV without a header, from its first line's `n` fields (line `first_no`).
fn positional_columns(n: usize, name: &str, first_no: usize) -> Result<Vec<Col>> {
    match n {
        4 => Ok(vec![Col::Time, Col::X, Col::Y, Col::Yaw]),
        5 => Ok(vec![Col::Time, Col::X, Col::Y, Col::Z, Col::Yaw]),
        n => Err(Error::format(
            loc(name, first_no),
            format!(
                "{n} columns without a header: expected time,x,y,yaw (4), \
                 time,x,y,z,yaw (5) or a 3×4 KITTI pose (12)"
            ),
        )),
    }
}

/// The columns a CSV header (line `first_no`) names, with the scale of each to seconds, metres
/// and radians; time, x, y and yaw must be among them.
fn header_columns(fields: &[String], name: &str, first_no: usize) -> Result<(Vec<Col>, Vec<f64>)> {
    let mut cols = Vec::new();
    let mut scales = Vec::new();
    for f in fields {
        let (c, s) = parse_header_field(f).ok_or_else(|| {
            Error::format(
                loc(name, first_no),
                format!("unknown column '{f}' (expected time, x, y, z, yaw with units s/ms/us/ns, m, rad/deg)"),
            )
        })?;
        cols.push(c);
        scales.push(s);
    }
    for (col_name, want) in [("time", 0), ("x", 1), ("y", 2), ("yaw", 4)] {
        let has = cols.iter().any(|c| *c as usize == want);
        if !has {
            return Err(Error::format(
                loc(name, first_no),
                format!("header has no {col_name} column"),
            ));
        }
    }
    Ok((cols, scales))
}

/// The CSV's data rows (numbered lines), each value scaled by its column's scale.
fn csv_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    name: &str,
    cols: &[Col],
    scales: &[f64],
) -> Result<Vec<(usize, Pose)>> {
    let mut out = Vec::new();
    for (no, line) in lines {
        let fields = split_fields(line);
        if fields.len() != cols.len() {
            return Err(Error::format(
                loc(name, no),
                format!("expected {} fields, got {}", cols.len(), fields.len()),
            ));
        }
        let mut p = Pose::default();
        for ((f, c), s) in fields.iter().zip(cols).zip(scales) {
            let v: f64 = f
                .parse()
                .map_err(|_| Error::format(loc(name, no), format!("'{f}' is not a number")))?;
            if !v.is_finite() {
                return Err(Error::format(loc(name, no), format!("'{f}' is not finite")));
            }
            let v = v * s;
            match c {
                Col::Time => p.time_s = v,
                Col::X => p.x_m = v,
                Col::Y => p.y_m = v,
                Col::Z => p.z_m = v,
                Col::Yaw => p.yaw_rad = v,
            }
        }
        out.push((no, p));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn csv_poses_with_and_without_units() {
        let d = tempfile::tempdir().unwrap();
        let a = read_poses(
            &write(d.path(), "a.csv", "time_s,x_m,y_m,yaw_rad\n0.5,1,2,0.1\n"),
            None,
        )
        .unwrap();
        assert_eq!(
            a,
            vec![Pose {
                time_s: 0.5,
                x_m: 1.0,
                y_m: 2.0,
                z_m: 0.0,
                yaw_rad: 0.1
            }]
        );
        let b = read_poses(
            &write(
                d.path(),
                "b.csv",
                "yaw (deg), time [ms], x, y\n90, 500, 1, 2\n",
            ),
            None,
        )
        .unwrap();
        assert!((b[0].yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((b[0].time_s - 0.5).abs() < 1e-12);
        let c = read_poses(
            &write(d.path(), "c.txt", "# t x y yaw\n0.5 1 2 0.1\n"),
            None,
        )
        .unwrap();
        assert_eq!(c, a);
        let err = read_poses(&write(d.path(), "e.csv", "t,x,y,yaw\n1,2,oops,3\n"), None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("e.csv: line 2") && err.contains("oops"),
            "{err}"
        );
        let err = read_poses(&write(d.path(), "f.csv", "t,x,speed,yaw\n"), None)
            .unwrap_err()
            .to_string();
        assert!(err.contains("speed"), "{err}");
    }

    #[test]
    fn folder_timing_from_stamps_in_the_file_names() {
        let d = tempfile::tempdir().unwrap();
        let one = [Point::from_xyz(5.0, 0.0, 0.0, 0.0)];
        // 10 Hz with the fourth scan missing; names as a bag exporter writes them.
        for n in [
            "1355263364.100000000",
            "1355263364.200000000",
            "1355263364.300000000",
            "1355263364.500000000",
        ] {
            kitti_bin::write(&d.path().join(format!("{n}.bin")), &one).unwrap();
        }
        let src = FolderSource::open(
            d.path(),
            FrameTiming::Rate {
                start_s: 0.0,
                rate_hz: 10.0,
            },
        )
        .unwrap();
        let t = folder_timing(d.path(), src.files(), 10.0).unwrap();
        let FrameTiming::Times(times) = &t.frames else {
            panic!("{:?}", t.frames)
        };
        let want = [1355263364.1, 1355263364.2, 1355263364.3, 1355263364.5];
        assert!(
            times.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-6),
            "{times:?}"
        );
        assert!(t.note.contains("stamps in the file names"), "{}", t.note);
        assert_eq!(t.gaps.len(), 1, "{:?}", t.gaps);
        assert_eq!(t.gaps[0].missing, 1);
        assert!(
            t.gaps[0].message.contains("1355263364.300000000.bin"),
            "{}",
            t.gaps[0].message
        );
        // Nanosecond integers read the same; 16 digits are microseconds.
        let names = |v: &[&str]| {
            v.iter()
                .map(|n| PathBuf::from(format!("{n}.pcd")))
                .collect::<Vec<_>>()
        };
        let ns = scan_stamps(&names(&["1355263364100000000", "1355263364200000000"])).unwrap();
        assert!((ns[1] - 1355263364.2).abs() < 1e-6);
        let us = scan_stamps(&names(&["1355263364100000", "1355263364200000"])).unwrap();
        assert!((us[0] - 1355263364.1).abs() < 1e-6);
        // Scan numbers and short decimals are not stamps.
        assert!(scan_stamps(&names(&["000000", "000001"])).is_none());
        assert!(scan_stamps(&names(&["1.5", "2.5"])).is_none());
    }

    #[test]
    fn folder_timing_from_times_txt_numbers_or_order() {
        let d = tempfile::tempdir().unwrap();
        let one = [Point::from_xyz(5.0, 0.0, 0.0, 0.0)];
        for n in ["000000", "000001", "000003"] {
            kitti_bin::write(&d.path().join(format!("{n}.bin")), &one).unwrap();
        }
        let src = FolderSource::open(
            d.path(),
            FrameTiming::Rate {
                start_s: 0.0,
                rate_hz: 10.0,
            },
        )
        .unwrap();
        let t = folder_timing(d.path(), src.files(), 10.0).unwrap();
        assert_eq!(t.frames, FrameTiming::Times(vec![0.0, 0.1, 0.3]));
        assert_eq!(t.gaps.len(), 1);
        assert!(
            t.gaps[0].message.contains("from 000001.bin to 000003.bin") && t.gaps[0].missing == 1,
            "{:?}",
            t.gaps
        );
        std::fs::write(d.path().join("times.txt"), "0.0\n0.11\n0.2\n0.33\n").unwrap();
        let t = folder_timing(d.path(), src.files(), 10.0).unwrap();
        assert_eq!(t.frames, FrameTiming::Times(vec![0.0, 0.11, 0.33]));
        assert!(t.note.contains("times.txt"), "{}", t.note);
        std::fs::write(d.path().join("times.txt"), "0.0\n0.1\n").unwrap();
        let e = folder_timing(d.path(), src.files(), 10.0)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("times.txt") && e.contains("scan number 3"),
            "{e}"
        );
        let e = parse_times("0\n0.1\n0.05\n", "times.txt")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("times.txt: line 3") && e.contains("increase"),
            "{e}"
        );
        let e = parse_times("0\nabc\n", "times.txt")
            .unwrap_err()
            .to_string();
        assert!(e.contains("times.txt: line 2") && e.contains("abc"), "{e}");
    }

    #[test]
    fn poses_that_cannot_be_right_are_refused_naming_the_line() {
        let e = parse_poses("t,x,y,yaw\n0,0,0,0\n0.1,1e300,0,0\n", "p.csv", None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("p.csv: line 3") && e.contains("x = 1e300"),
            "{e}"
        );
        let e = parse_poses("0 0 0 1e300\n", "p.csv", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.csv: line 1") && e.contains("yaw"), "{e}");
        let text = "t,x,y,yaw\n0,0,0,0\n1,1,0,0\n1,2,0,0\n1,3,0,0\n";
        let e = parse_poses(text, "p.csv", None).unwrap_err().to_string();
        assert!(
            e.contains("p.csv: line 4") && e.contains("line 3") && e.contains("time 1 s"),
            "{e}"
        );
        // The same row twice is harmless, and kept.
        let text = "t,x,y,yaw\n0,0,0,0\n1,1,0,0\n1,1,0,0\n";
        assert_eq!(parse_poses(text, "p.csv", None).unwrap().len(), 3);
    }

    #[test]
    fn kitti_pose_rows() {
        let d = tempfile::tempdir().unwrap();
        // Identity, then 2 m forward (camera z) and turned left by 90°: the camera's z axis
        // now points along its −x (left), so R₀₂ = −1, R₂₂ = 0.
        let text = "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 -1 0 0 1 0 0 1 0 0 2\n";
        let p = write(d.path(), "poses.txt", text);
        assert!(read_poses(&p, None).is_err());
        let timing = FrameTiming::Rate {
            start_s: 1.0,
            rate_hz: 10.0,
        };
        let poses = read_poses(&p, Some(&timing)).unwrap();
        assert_eq!(poses.len(), 2);
        assert!((poses[1].time_s - 1.1).abs() < 1e-12);
        assert!((poses[1].x_m - 2.0).abs() < 1e-12);
        assert!((poses[1].yaw_rad - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        // "nan" and "inf" parse as numbers; a pose row holding one is refused, naming the line
        // (it gave a NaN ego pose; seen while writing the text_files fuzz target).
        let bad = "1 0 0 0 0 1 0 0 0 0 1 0\n0 0 -1 nan 0 1 0 0 1 0 0 2\n";
        let e = parse_poses(bad, "poses.txt", Some(&timing))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("poses.txt: line 2") && e.contains("not finite"),
            "{e}"
        );
        let bad = "1 0 0 0 0 1 0 0 0 0 1 inf\n";
        assert!(parse_poses(bad, "p", Some(&timing)).is_err());
    }

    #[test]
    fn folder_in_name_order_with_pluggable_reader_and_skips() {
        let d = tempfile::tempdir().unwrap();
        for (name, n) in [("b.bin", 2), ("a.bin", 1), ("c.BIN", 3)] {
            let pts: Vec<Point> = (0..n)
                .map(|i| Point::from_xyz(i as f32 + 1.0, 0.0, 0.0, 0.0))
                .collect();
            kitti_bin::write(&d.path().join(name), &pts).unwrap();
        }
        std::fs::write(d.path().join("bad.bin"), [1u8, 2, 3]).unwrap();
        std::fs::write(d.path().join("notes.txt"), "x").unwrap();
        let mut src = FolderSource::open(
            d.path(),
            FrameTiming::Rate {
                start_s: 0.0,
                rate_hz: 10.0,
            },
        )
        .unwrap();
        let mut got = Vec::new();
        while let Some(s) = src.next_scan() {
            let s = s.unwrap();
            got.push((s.points.len(), s.timestamp_s));
        }
        // a, b, bad (skipped, but it keeps its frame slot), c.
        assert_eq!(got, vec![(1, 0.0), (2, 0.1), (3, 0.3)]);
        assert_eq!(src.skipped().total(), 1);
        assert!(src.errors()[0].contains("bad.bin"));

        fn fake(_: &Path) -> Result<Vec<Point>> {
            Ok(vec![Point::default(); 7])
        }
        let mut txt = FolderSource::open_with(
            d.path(),
            FrameTiming::Times(vec![5.0]),
            vec![("txt".into(), fake)],
        )
        .unwrap();
        assert_eq!(txt.next_scan().unwrap().unwrap().points.len(), 7);
        assert!(txt.next_scan().is_none());
    }
}
