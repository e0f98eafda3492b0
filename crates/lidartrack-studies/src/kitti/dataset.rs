//! KITTI tracking benchmark files and their coordinate frames.
//!
//! In: a folder laid out like `shared/data/kitti-tracking/` — `label_02/SSSS.txt` (KITTI labels,
//! 17 fields, rectified camera-2 coordinates), `detection/pointrcnn_{Car,Pedestrian,Cyclist}/
//! SSSS.txt` (PointRCNN CSV), `oxts/SSSS.txt` (30 GPS/INS values per frame), `calib/SSSS.txt`.
//! Out: [`KittiObject`]s and [`Detection`]s (camera frame), [`Calib`] with the camera ↔ velodyne
//! transforms and the image projection, and per-frame ego [`Pose`]s of the velodyne in a local
//! world frame.
//!
//! Frames (all metres, radians):
//! * camera: rectified camera 2 as the labels — x right, y down, z forward; an object's
//!   `(x, y, z)` is the bottom centre of its 3D box, `rot_y` its yaw about camera y.
//! * velodyne = vehicle frame: x forward, y left, z up. `x_rect = R_rect · Tr_velo_cam · x_velo`.
//! * world: the KITTI devkit's Mercator projection of (lat, lon) with the scale `cos(lat₀)` of the
//!   first frame (`x = s·R·lon·π/180` east, `y = s·R·ln tan((90° + lat)·π/360)` north,
//!   `R = 6378137 m`), altitude up, shifted so the first frame's IMU is at the origin. Axes stay
//!   east/north/up; the IMU's rotation is `Rz(yaw)·Ry(pitch)·Rx(roll)` from the oxts angles.
//!   The pose of the velodyne is `T_world_imu · Tr_imu_velo⁻¹`; a [`Pose`] keeps its position
//!   and its heading (yaw of its x axis), at `time_s = frame / 10`.

use std::path::Path;

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};

use lidartrack::error::{Error, Result};
use lidartrack::types::{wrap_angle, Pose};

/// KITTI tracking's frame rate, frames per second (oxts has no usable per-frame clock here).
pub const FRAME_RATE_HZ: f64 = 10.0;

/// One line of a KITTI tracking label or result file: an object in one frame, camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct KittiObject {
    /// Frame number.
    pub frame: i64,
    /// Track id (−1 for DontCare).
    pub track_id: i64,
    /// Class name as written (`Car`, `Pedestrian`, `Van`, `DontCare`, …).
    pub class: String,
    /// Truncation, 0 (none) … 1 (labels use 0, 1, 2 in tracking).
    pub truncated: f64,
    /// Occlusion: 0 visible, 1 partly, 2 largely occluded, 3 unknown.
    pub occluded: i32,
    /// Observation angle, radians.
    pub alpha: f64,
    /// 2D box in image 2, pixels: left, top, right, bottom.
    pub bbox: [f64; 4],
    /// 3D box height, width, length, metres.
    pub dims_hwl: [f64; 3],
    /// Bottom centre of the 3D box in the camera frame, metres.
    pub loc_cam: [f64; 3],
    /// Yaw about the camera y axis, radians.
    pub rot_y: f64,
    /// Confidence (result files only).
    pub score: Option<f64>,
}

/// PointRCNN's classes as coded in the detection files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DetectionClass {
    /// Code 1.
    Pedestrian,
    /// Code 2.
    Car,
    /// Code 3.
    Cyclist,
}

impl DetectionClass {
    /// The class name KITTI uses.
    pub fn name(self) -> &'static str {
        match self {
            DetectionClass::Pedestrian => "Pedestrian",
            DetectionClass::Car => "Car",
            DetectionClass::Cyclist => "Cyclist",
        }
    }

    /// Every class's KITTI name.
    pub const NAMES: [&'static str; 3] = ["Pedestrian", "Car", "Cyclist"];

    /// Parses a KITTI class name (case-insensitive).
    pub fn from_name(s: &str) -> Option<Self> {
        match s.to_ascii_lowercase().as_str() {
            "pedestrian" => Some(DetectionClass::Pedestrian),
            "car" => Some(DetectionClass::Car),
            "cyclist" => Some(DetectionClass::Cyclist),
            _ => None,
        }
    }
}

impl std::fmt::Display for DetectionClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A KITTI class name, case-insensitive (`--class car`).
impl std::str::FromStr for DetectionClass {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Self::from_name(s.trim())
            .ok_or_else(|| format!("unknown class '{s}' (expected Pedestrian, Car or Cyclist)"))
    }
}

/// One PointRCNN detection, camera frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Frame number.
    pub frame: i64,
    /// Class.
    pub class: DetectionClass,
    /// 2D box, pixels: left, top, right, bottom.
    pub bbox: [f64; 4],
    /// Detector score (PointRCNN's logit; higher is more confident, can be negative).
    pub score: f64,
    /// Height, width, length, metres.
    pub dims_hwl: [f64; 3],
    /// Bottom centre in the camera frame, metres.
    pub loc_cam: [f64; 3],
    /// Yaw about camera y, radians.
    pub rot_y: f64,
    /// Observation angle, radians.
    pub alpha: f64,
}

/// One oxts row (30 values; the KITTI raw-data `dataformat.txt` order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OxtsRow {
    /// The 30 values as read.
    pub values: [f64; 30],
}

impl OxtsRow {
    /// Latitude, degrees.
    pub fn lat_deg(&self) -> f64 {
        self.values[0]
    }
    /// Longitude, degrees.
    pub fn lon_deg(&self) -> f64 {
        self.values[1]
    }
    /// Altitude, metres.
    pub fn alt_m(&self) -> f64 {
        self.values[2]
    }
    /// Roll, radians (0 = level, positive = left side up).
    pub fn roll_rad(&self) -> f64 {
        self.values[3]
    }
    /// Pitch, radians (0 = level, positive = front down).
    pub fn pitch_rad(&self) -> f64 {
        self.values[4]
    }
    /// Heading, radians (0 = east, positive counter-clockwise).
    pub fn yaw_rad(&self) -> f64 {
        self.values[5]
    }
    /// Forward velocity, m/s.
    pub fn vf_mps(&self) -> f64 {
        self.values[8]
    }
    /// Leftward velocity, m/s.
    pub fn vl_mps(&self) -> f64 {
        self.values[9]
    }
    /// Angular rate about the upward axis, rad/s.
    pub fn wu_radps(&self) -> f64 {
        self.values[22]
    }
}

/// Calibration of one sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct Calib {
    /// Projection matrices of cameras 0–3 (rectified), 3×4.
    pub p: [Matrix3x4<f64>; 4],
    /// Rectifying rotation of camera 0.
    pub r_rect: Matrix3<f64>,
    /// Velodyne → camera 0 (unrectified), 3×4.
    pub tr_velo_cam: Matrix3x4<f64>,
    /// IMU → velodyne, 3×4.
    pub tr_imu_velo: Matrix3x4<f64>,
}

fn homogeneous(m: &Matrix3x4<f64>) -> Matrix4<f64> {
    let mut h = Matrix4::identity();
    h.fixed_view_mut::<3, 4>(0, 0).copy_from(m);
    h
}

impl Calib {
    /// Velodyne → rectified camera 2 frame as a 4×4 transform (`R_rect · Tr_velo_cam`; the
    /// labels' camera-2 coordinates share camera 0's rectified axes and origin, as in KITTI's
    /// devkit: camera 2's offset lives only in `P2`).
    pub fn velo_to_cam(&self) -> Matrix4<f64> {
        let mut r = Matrix4::identity();
        r.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.r_rect);
        r * homogeneous(&self.tr_velo_cam)
    }

    /// Rectified camera → velodyne (the inverse of [`Calib::velo_to_cam`]).
    pub fn cam_to_velo(&self) -> Matrix4<f64> {
        // The transform is rigid, so its inverse always exists.
        self.velo_to_cam()
            .try_inverse()
            .unwrap_or_else(Matrix4::identity)
    }

    /// A point from the rectified camera frame into the velodyne (vehicle) frame, metres.
    pub fn point_cam_to_velo(&self, p: [f64; 3]) -> [f64; 3] {
        apply(&self.cam_to_velo(), p)
    }

    /// A point from the velodyne (vehicle) frame into the rectified camera frame, metres.
    pub fn point_velo_to_cam(&self, p: [f64; 3]) -> [f64; 3] {
        apply(&self.velo_to_cam(), p)
    }

    /// IMU → velodyne as a 4×4 transform.
    pub fn imu_to_velo(&self) -> Matrix4<f64> {
        homogeneous(&self.tr_imu_velo)
    }

    /// Projects a 3D box (camera frame) into image 2 with `P2`: the bounding rectangle of its
    /// eight corners, pixels `[left, top, right, bottom]`. `None` if a corner is less than 0.1 m
    /// in front of the camera (the rectangle would be meaningless).
    pub fn project_box(
        &self,
        dims_hwl: [f64; 3],
        loc_cam: [f64; 3],
        rot_y: f64,
    ) -> Option<[f64; 4]> {
        let [h, w, l] = dims_hwl;
        let (s, c) = rot_y.sin_cos();
        let p2 = &self.p[2];
        let mut b = [
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        ];
        for k in 0..8 {
            let dx = if k & 1 == 0 { l / 2.0 } else { -l / 2.0 };
            let dz = if k & 2 == 0 { w / 2.0 } else { -w / 2.0 };
            let dy = if k & 4 == 0 { 0.0 } else { -h };
            // Rotation about camera y: x' = c·x + s·z, z' = −s·x + c·z.
            let x = loc_cam[0] + c * dx + s * dz;
            let y = loc_cam[1] + dy;
            let z = loc_cam[2] - s * dx + c * dz;
            let q = p2 * Vector4::new(x, y, z, 1.0);
            if q[2] < 0.1 {
                return None;
            }
            let (u, v) = (q[0] / q[2], q[1] / q[2]);
            b = [b[0].min(u), b[1].min(v), b[2].max(u), b[3].max(v)];
        }
        Some(b)
    }
}

fn apply(m: &Matrix4<f64>, p: [f64; 3]) -> [f64; 3] {
    let q = m * Vector4::new(p[0], p[1], p[2], 1.0);
    [q[0], q[1], q[2]]
}

/// KITTI's observation angle of an object at `loc_cam` with yaw `rot_y`: `rot_y − atan2(x, z)`,
/// wrapped to (−π, π].
pub fn observation_angle(loc_cam: [f64; 3], rot_y: f64) -> f64 {
    wrap_angle(rot_y - loc_cam[0].atan2(loc_cam[2]))
}

/// Yaw of a box in the velodyne frame (about z, from x forward) from its camera `rot_y`.
/// `rot_y = 0` points along camera x (= velodyne −y) and a positive `rot_y` turns it towards
/// camera −z (= velodyne −x), so the vehicle-frame heading is `−rot_y − π/2` (exact when the
/// camera and velodyne axes are aligned; in KITTI they differ by well under a degree).
pub fn rot_y_to_velo_yaw(rot_y: f64) -> f64 {
    wrap_angle(-rot_y - std::f64::consts::FRAC_PI_2)
}

/// Inverse of [`rot_y_to_velo_yaw`].
pub fn velo_yaw_to_rot_y(yaw: f64) -> f64 {
    wrap_angle(-yaw - std::f64::consts::FRAC_PI_2)
}

fn read_text(path: &Path) -> Result<String> {
    lidartrack::error::read_regular_text(path)
}

/// A finite number: KITTI's files have none that is not (their placeholders are -1, -10, -1000),
/// so a NaN or inf is damage, not data.
fn parse_f64(s: &str, loc: &dyn Fn() -> String, what: &str) -> Result<f64> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(Error::format(loc(), format!("{what}: `{s}` is not finite"))),
        Err(_) => Err(Error::format(
            loc(),
            format!("{what}: `{s}` is not a number"),
        )),
    }
}

/// Frames per KITTI sequence are at most a few thousand; a frame outside [0, 10⁶) is a corrupt
/// row, and would otherwise become a (frame, id) key far from the rest.
const MAX_FRAME: i64 = 1_000_000;

fn parse_frame(s: &str, loc: &dyn Fn() -> String) -> Result<i64> {
    let frame = parse_int(s, loc, "frame")?;
    if (0..MAX_FRAME).contains(&frame) {
        Ok(frame)
    } else {
        Err(Error::format(
            loc(),
            format!("frame {frame} is outside [0, {MAX_FRAME})"),
        ))
    }
}

/// Errors unless the 3×3 `m` is a rotation (orthonormal within 1e-3, determinant +1): an
/// all-zero or scaled matrix in a calibration file would project every box to one point.
fn check_rotation(m: &Matrix3<f64>, name: &str, key: &str) -> Result<()> {
    let off = (m * m.transpose() - Matrix3::identity()).abs().max();
    if off > 1e-3 || m.determinant() < 0.0 {
        return Err(Error::format(
            name,
            format!(
                "{key}: the rotation part is not a rotation (|R·Rᵀ − I| = {off:.3e}, det = {:.3})",
                m.determinant()
            ),
        ));
    }
    Ok(())
}

fn parse_int(s: &str, loc: &dyn Fn() -> String, what: &str) -> Result<i64> {
    lidartrack::text::integer(s)
        .ok_or_else(|| Error::format(loc(), format!("{what}: `{s}` is not an integer")))
}

/// Parses one label/result line (17 fields, or 18 with a score when `allow_score`).
fn parse_object_line(
    line: &str,
    allow_score: bool,
    loc: &dyn Fn() -> String,
) -> Result<KittiObject> {
    let f: Vec<&str> = line.split_whitespace().collect();
    if !(f.len() == 17 || (allow_score && f.len() == 18)) {
        let want = if allow_score { "17 or 18" } else { "17" };
        return Err(Error::format(
            loc(),
            format!("expected {want} fields, got {}", f.len()),
        ));
    }
    let n = |i: usize, what: &str| parse_f64(f[i], loc, what);
    Ok(KittiObject {
        frame: parse_frame(f[0], loc)?,
        track_id: parse_int(f[1], loc, "track id")?,
        class: f[2].to_string(),
        truncated: n(3, "truncated")?,
        occluded: parse_int(f[4], loc, "occluded")? as i32,
        alpha: n(5, "alpha")?,
        bbox: [
            n(6, "bbox left")?,
            n(7, "bbox top")?,
            n(8, "bbox right")?,
            n(9, "bbox bottom")?,
        ],
        dims_hwl: [n(10, "height")?, n(11, "width")?, n(12, "length")?],
        loc_cam: [n(13, "x")?, n(14, "y")?, n(15, "z")?],
        rot_y: n(16, "rot_y")?,
        score: if f.len() == 18 {
            Some(n(17, "score")?)
        } else {
            None
        },
    })
}

fn parse_objects(text: &str, name: &str, allow_score: bool) -> Result<Vec<KittiObject>> {
    let mut out = Vec::new();
    // An object is one row per frame; found here, a second row names its line, not an index
    // into rows the scorer built. DontCare regions share id −1 and may repeat.
    let mut first_line = std::collections::HashMap::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let loc = || format!("{name}: line {}", i + 1);
        let o = parse_object_line(line, allow_score, &loc)?;
        if o.track_id >= 0 {
            if let Some(first) = first_line.insert((o.frame, o.track_id), i + 1) {
                return Err(Error::format(
                    loc(),
                    format!(
                        "frame {} track {} occurs twice (first on line {first})",
                        o.frame, o.track_id
                    ),
                ));
            }
        }
        out.push(o);
    }
    Ok(out)
}

/// The path as error messages name it.
fn path_name(path: &Path) -> String {
    path.display().to_string()
}

/// Reads a KITTI tracking label file (`label_02/SSSS.txt`, 17 fields per line).
pub fn read_labels(path: &Path) -> Result<Vec<KittiObject>> {
    parse_labels(&read_text(path)?, &path_name(path))
}

/// Parses the text of a label file (see [`read_labels`]); `name` (the file) starts every error
/// location. The `parse_*` functions are what the readers run on a file's text, for callers
/// that hold the text already (and for the fuzz targets in `fuzz/`).
pub fn parse_labels(text: &str, name: &str) -> Result<Vec<KittiObject>> {
    parse_objects(text, name, false)
}

/// Reads a KITTI tracking result file (18 fields with score, or 17).
pub fn read_results(path: &Path) -> Result<Vec<KittiObject>> {
    parse_results(&read_text(path)?, &path_name(path))
}

/// Parses the text of a result file (see [`read_results`]); `name` is used in errors.
pub fn parse_results(text: &str, name: &str) -> Result<Vec<KittiObject>> {
    parse_objects(text, name, true)
}

/// Reads a PointRCNN detection file:
/// `frame,type(1 ped,2 car,3 cyc),x1,y1,x2,y2,score,h,w,l,x,y,z,rot_y,alpha`.
pub fn read_detections(path: &Path) -> Result<Vec<Detection>> {
    parse_detections(&read_text(path)?, &path_name(path))
}

/// Parses the text of a PointRCNN detection file (see [`read_detections`]); `name` is used in
/// errors.
pub fn parse_detections(text: &str, name: &str) -> Result<Vec<Detection>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let loc = || format!("{name}: line {}", i + 1);
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 15 {
            return Err(Error::format(
                loc(),
                format!("expected 15 comma-separated fields, got {}", f.len()),
            ));
        }
        let n = |k: usize, what: &str| parse_f64(f[k], &loc, what);
        let class = match parse_int(f[1], &loc, "type")? {
            1 => DetectionClass::Pedestrian,
            2 => DetectionClass::Car,
            3 => DetectionClass::Cyclist,
            t => {
                return Err(Error::format(
                    loc(),
                    format!("type {t} is not 1 (pedestrian), 2 (car) or 3 (cyclist)"),
                ))
            }
        };
        let dims_hwl = [n(7, "h")?, n(8, "w")?, n(9, "l")?];
        // A box of negative size was refused only later by the tracker, as "observation 3
        // (source index 3)" with no file or line.
        if let Some(k) = dims_hwl.iter().position(|v| *v < 0.0) {
            return Err(Error::format(
                loc(),
                format!("box {} {} is negative", ["h", "w", "l"][k], dims_hwl[k]),
            ));
        }
        out.push(Detection {
            frame: parse_frame(f[0], &loc)?,
            class,
            bbox: [n(2, "x1")?, n(3, "y1")?, n(4, "x2")?, n(5, "y2")?],
            score: n(6, "score")?,
            dims_hwl,
            loc_cam: [n(10, "x")?, n(11, "y")?, n(12, "z")?],
            rot_y: n(13, "rot_y")?,
            alpha: n(14, "alpha")?,
        });
    }
    Ok(out)
}

/// Reads an oxts file: one row of 30 numbers per frame, frame = line index.
pub fn read_oxts(path: &Path) -> Result<Vec<OxtsRow>> {
    parse_oxts(&read_text(path)?, &path_name(path))
}

/// Parses the text of an oxts file (see [`read_oxts`]); `name` is used in errors.
pub fn parse_oxts(text: &str, name: &str) -> Result<Vec<OxtsRow>> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let loc = || format!("{name}: line {}", i + 1);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 30 {
            return Err(Error::format(
                loc(),
                format!("an oxts row has 30 values, got {}", f.len()),
            ));
        }
        let mut values = [0.0; 30];
        for (v, s) in values.iter_mut().zip(&f) {
            *v = parse_f64(s, &loc, "oxts value")?;
        }
        // lat, lon (degrees): the pose is built from them, a latitude of 999 is no place.
        if !(-90.0..=90.0).contains(&values[0]) || !(-180.0..=180.0).contains(&values[1]) {
            return Err(Error::format(
                loc(),
                format!(
                    "latitude {} / longitude {} outside [-90, 90] / [-180, 180] degrees",
                    values[0], values[1]
                ),
            ));
        }
        out.push(OxtsRow { values });
    }
    if out.is_empty() {
        return Err(Error::format(name, "no oxts rows"));
    }
    // The Mercator projection sends latitude -90 to -inf, and altitudes far apart overflow:
    // the file is to blame, so say where rather than hand on a non-finite pose.
    for (i, t) in imu_poses(&out).iter().enumerate() {
        if !t.iter().all(|v| v.is_finite()) {
            return Err(Error::format(
                format!("{name}: line {}", i + 1),
                format!(
                    "latitude {}, longitude {}, altitude {} give no finite position \
                     (relative to line 1)",
                    out[i].lat_deg(),
                    out[i].lon_deg(),
                    out[i].alt_m()
                ),
            ));
        }
    }
    Ok(out)
}

/// Reads a calibration file. Keys are accepted with or without a trailing colon, under the
/// tracking names (`R_rect`, `Tr_velo_cam`, `Tr_imu_velo`) or the object-benchmark names
/// (`R0_rect`, `Tr_velo_to_cam`, `Tr_imu_to_velo`).
pub fn read_calib(path: &Path) -> Result<Calib> {
    parse_calib(&read_text(path)?, &path_name(path))
}

/// Parses the text of a calibration file (see [`read_calib`]); `name` is used in errors.
pub fn parse_calib(text: &str, name: &str) -> Result<Calib> {
    let mut p: [Option<Matrix3x4<f64>>; 4] = [None; 4];
    let (mut r_rect, mut velo_cam, mut imu_velo) = (None, None, None);
    for (i, line) in text.lines().enumerate() {
        let loc = || format!("{name}: line {}", i + 1);
        let mut it = line.split_whitespace();
        let Some(key) = it.next() else { continue };
        let key = key.trim_end_matches(':');
        let vals: Vec<f64> = it.map(|s| parse_f64(s, &loc, key)).collect::<Result<_>>()?;
        let need = |n: usize| -> Result<()> {
            if vals.len() == n {
                Ok(())
            } else {
                Err(Error::format(
                    loc(),
                    format!("{key} needs {n} values, got {}", vals.len()),
                ))
            }
        };
        match key {
            "P0" | "P1" | "P2" | "P3" => {
                need(12)?;
                let k = (key.as_bytes()[1] - b'0') as usize;
                p[k] = Some(Matrix3x4::from_row_slice(&vals));
            }
            "R_rect" | "R0_rect" => {
                need(9)?;
                r_rect = Some(Matrix3::from_row_slice(&vals));
            }
            "Tr_velo_cam" | "Tr_velo_to_cam" => {
                need(12)?;
                velo_cam = Some(Matrix3x4::from_row_slice(&vals));
            }
            "Tr_imu_velo" | "Tr_imu_to_velo" => {
                need(12)?;
                imu_velo = Some(Matrix3x4::from_row_slice(&vals));
            }
            _ => {}
        }
    }
    let missing = |what: &str| Error::format(name, format!("no {what} entry"));
    if let Some(r) = &r_rect {
        check_rotation(r, name, "R_rect")?;
    }
    if let Some(t) = &velo_cam {
        check_rotation(
            &t.fixed_view::<3, 3>(0, 0).into_owned(),
            name,
            "Tr_velo_cam",
        )?;
    }
    if let Some(t) = &imu_velo {
        check_rotation(
            &t.fixed_view::<3, 3>(0, 0).into_owned(),
            name,
            "Tr_imu_velo",
        )?;
    }
    let calib = Calib {
        p: [
            p[0].ok_or_else(|| missing("P0"))?,
            p[1].ok_or_else(|| missing("P1"))?,
            p[2].ok_or_else(|| missing("P2"))?,
            p[3].ok_or_else(|| missing("P3"))?,
        ],
        r_rect: r_rect.ok_or_else(|| missing("R_rect"))?,
        tr_velo_cam: velo_cam.ok_or_else(|| missing("Tr_velo_cam"))?,
        tr_imu_velo: imu_velo.ok_or_else(|| missing("Tr_imu_velo"))?,
    };
    // Finite entries can still overflow when composed or inverted (a translation near
    // f64::MAX); every user of the calibration takes these transforms.
    let velo_to_imu = calib.imu_to_velo().try_inverse();
    let derived = [
        ("R_rect · Tr_velo_cam", Some(calib.velo_to_cam())),
        (
            "(R_rect · Tr_velo_cam)⁻¹",
            calib.velo_to_cam().try_inverse(),
        ),
        ("Tr_imu_velo⁻¹", velo_to_imu),
    ];
    for (what, m) in derived {
        if !m.is_some_and(|m| m.iter().all(|v| v.is_finite())) {
            return Err(Error::format(
                name,
                format!("{what} has non-finite entries (a translation too large?)"),
            ));
        }
    }
    Ok(calib)
}

/// Earth radius of the KITTI devkit's Mercator projection, metres.
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// The IMU's 4×4 pose in the world frame for each oxts row (see the module docs): devkit
/// Mercator with the scale of the first row's latitude, origin at the first row's position.
pub fn imu_poses(oxts: &[OxtsRow]) -> Vec<Matrix4<f64>> {
    let Some(first) = oxts.first() else {
        return Vec::new();
    };
    let scale = (first.lat_deg() * std::f64::consts::PI / 180.0).cos();
    let mercator = |o: &OxtsRow| -> Vector3<f64> {
        let mx = scale * o.lon_deg() * std::f64::consts::PI * EARTH_RADIUS_M / 180.0;
        let my = scale
            * EARTH_RADIUS_M
            * ((90.0 + o.lat_deg()) * std::f64::consts::PI / 360.0)
                .tan()
                .ln();
        Vector3::new(mx, my, o.alt_m())
    };
    let origin = mercator(first);
    oxts.iter()
        .map(|o| {
            let r = nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), o.yaw_rad())
                * nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), o.pitch_rad())
                * nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), o.roll_rad());
            let mut t = Matrix4::identity();
            t.fixed_view_mut::<3, 3>(0, 0).copy_from(r.matrix());
            t.fixed_view_mut::<3, 1>(0, 3)
                .copy_from(&(mercator(o) - origin));
            t
        })
        .collect()
}

/// The velodyne's 4×4 pose in the world frame per frame: `T_world_imu · Tr_imu_velo⁻¹`.
fn velo_poses(oxts: &[OxtsRow], calib: &Calib) -> Vec<Matrix4<f64>> {
    let velo_to_imu = calib
        .imu_to_velo()
        .try_inverse()
        .unwrap_or_else(Matrix4::identity);
    imu_poses(oxts)
        .into_iter()
        .map(|t| t * velo_to_imu)
        .collect()
}

/// Planar ego poses of the velodyne (vehicle frame) per frame, `time_s = frame / 10`.
pub fn poses(oxts: &[OxtsRow], calib: &Calib) -> Vec<Pose> {
    velo_poses(oxts, calib)
        .iter()
        .enumerate()
        .map(|(i, t)| Pose {
            time_s: i as f64 / FRAME_RATE_HZ,
            x_m: t[(0, 3)],
            y_m: t[(1, 3)],
            z_m: t[(2, 3)],
            yaw_rad: t[(1, 0)].atan2(t[(0, 0)]),
        })
        .collect()
}

/// A camera-frame point into the world frame via the velodyne and the planar ego pose (what a
/// planar tracker sees): returns world `(x, y)` and the point's velodyne height `z_velo`.
pub fn cam_to_world(calib: &Calib, pose: &Pose, p_cam: [f64; 3]) -> ([f64; 2], f64) {
    let v = calib.point_cam_to_velo(p_cam);
    let (x, y) = pose.vehicle_to_world(v[0], v[1]);
    ([x, y], v[2])
}

/// Inverse of [`cam_to_world`]: world `(x, y)` and velodyne height back to the camera frame.
pub fn world_to_cam(calib: &Calib, pose: &Pose, p_world: [f64; 2], z_velo: f64) -> [f64; 3] {
    let (x, y) = pose.world_to_vehicle(p_world[0], p_world[1]);
    calib.point_velo_to_cam([x, y, z_velo])
}

/// One sequence of a KITTI tracking folder.
#[derive(Debug, Clone)]
pub struct Sequence {
    /// Sequence number.
    pub seq: u32,
    /// Calibration.
    pub calib: Calib,
    /// Planar velodyne poses per frame.
    pub poses: Vec<Pose>,
    /// Ground truth, if `label_02/SSSS.txt` exists.
    pub labels: Option<Vec<KittiObject>>,
}

impl Sequence {
    /// Loads calibration, oxts poses and (if present) labels of sequence `seq` under `dir`.
    pub fn load(dir: &Path, seq: u32) -> Result<Self> {
        let name = format!("{seq:04}.txt");
        let calib = read_calib(&dir.join("calib").join(&name))?;
        let oxts = read_oxts(&dir.join("oxts").join(&name))?;
        let label_path = dir.join("label_02").join(&name);
        let labels = if label_path.exists() {
            let labels = read_labels(&label_path)?;
            // Every KITTI tracking sequence has labelled objects (DontCare at least); an empty
            // file is a truncated one, and would be scored as MOTA = −∞.
            if labels.is_empty() {
                return Err(Error::format(
                    label_path.display().to_string(),
                    "no labelled objects (empty label file)",
                ));
            }
            // Frames without a pose would be scored but never tracked.
            if let Some(last) = labels.iter().map(|o| o.frame).max() {
                if last as usize >= oxts.len() {
                    return Err(Error::format(
                        dir.join("oxts").join(&name).display().to_string(),
                        format!(
                            "{} rows, but the labels ({}) reach frame {last}",
                            oxts.len(),
                            label_path.display()
                        ),
                    ));
                }
            }
            Some(labels)
        } else {
            None
        };
        Ok(Self {
            seq,
            poses: poses(&oxts, &calib),
            calib,
            labels,
        })
    }

    /// PointRCNN detections of one class (`detection/pointrcnn_<Class>/SSSS.txt`).
    pub fn detections(&self, dir: &Path, class: DetectionClass) -> Result<Vec<Detection>> {
        read_detections(
            &dir.join("detection")
                .join(format!("pointrcnn_{}", class.name()))
                .join(format!("{:04}.txt", self.seq)),
        )
    }

    /// The pose of `frame`, or an error naming the sequence when oxts has no such row.
    pub fn pose(&self, frame: i64) -> Result<&Pose> {
        usize::try_from(frame)
            .ok()
            .and_then(|f| self.poses.get(f))
            .ok_or_else(|| {
                Error::invalid(
                    format!("sequence {:04}", self.seq),
                    format!("frame {frame} has no oxts pose ({} rows)", self.poses.len()),
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn class_names_round_trip_case_insensitive() {
        for name in DetectionClass::NAMES {
            let c: DetectionClass = name.parse().unwrap();
            assert_eq!(c.to_string(), name);
            assert_eq!(name.to_uppercase().parse::<DetectionClass>(), Ok(c));
        }
        let e = "Van".parse::<DetectionClass>().unwrap_err();
        assert!(e.contains("'Van'") && e.contains("Cyclist"), "{e}");
    }

    fn calib() -> Calib {
        let rz = nalgebra::Rotation3::from_euler_angles(0.01, -0.02, 0.03);
        let mut velo_cam = Matrix3x4::zeros();
        // velodyne x forward → camera z, y left → −x, z up → −y, slightly rotated and shifted.
        let base = Matrix3::new(0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0);
        velo_cam
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(rz.matrix() * base));
        velo_cam[(0, 3)] = -0.004;
        velo_cam[(1, 3)] = -0.076;
        velo_cam[(2, 3)] = -0.27;
        let p = Matrix3x4::new(
            721.5, 0.0, 609.6, 44.9, 0.0, 721.5, 172.9, 0.2, 0.0, 0.0, 1.0, 0.003,
        );
        Calib {
            p: [p; 4],
            r_rect: *nalgebra::Rotation3::from_euler_angles(0.004, -0.007, 0.01).matrix(),
            tr_velo_cam: velo_cam,
            tr_imu_velo: Matrix3x4::new(
                1.0, 0.0, 0.0, -0.81, 0.0, 1.0, 0.0, 0.32, 0.0, 0.0, 1.0, -0.80,
            ),
        }
    }

    #[test]
    fn camera_velo_round_trip() {
        let c = calib();
        for p in [[1.0, 1.6, 10.0], [-5.0, 0.5, 30.0], [0.0, 0.0, 0.0]] {
            let v = c.point_cam_to_velo(p);
            let back = c.point_velo_to_cam(v);
            for k in 0..3 {
                assert!((back[k] - p[k]).abs() < 1e-12);
            }
        }
        // A point 10 m ahead of the camera is about 10 m ahead of the velodyne.
        let v = c.point_cam_to_velo([0.0, 0.0, 10.0]);
        assert!(
            (v[0] - 10.0).abs() < 0.5 && v[1].abs() < 0.5 && v[2].abs() < 0.5,
            "{v:?}"
        );
    }

    #[test]
    fn yaw_conversions_invert() {
        for a in [-3.0, -1.0, 0.0, 0.5, 2.9] {
            assert!((wrap_angle(velo_yaw_to_rot_y(rot_y_to_velo_yaw(a)) - a)).abs() < 1e-12);
        }
        // rot_y = −π/2: the box faces camera +z = forward = velodyne +x.
        assert!(rot_y_to_velo_yaw(-std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn projected_box_contains_projected_centre() {
        let c = calib();
        let b = c
            .project_box([1.5, 1.6, 4.0], [2.0, 1.6, 15.0], 0.3)
            .unwrap();
        let q = c.p[2] * Vector4::new(2.0, 1.6 - 0.75, 15.0, 1.0);
        let (u, v) = (q[0] / q[2], q[1] / q[2]);
        assert!(
            b[0] < u && u < b[2] && b[1] < v && v < b[3],
            "{b:?} {u} {v}"
        );
        assert!(c
            .project_box([1.5, 1.6, 4.0], [0.0, 1.6, 0.5], 0.0)
            .is_none());
    }

    #[test]
    fn bad_lines_are_errors_with_location() {
        let loc = || "f.txt: line 3".to_string();
        let e = parse_object_line("0 1 Car 0 0", false, &loc)
            .unwrap_err()
            .to_string();
        assert!(e.contains("f.txt: line 3") && e.contains("17"), "{e}");
        let line = "0 1 Car 0 0 0 1 2 3 4 1.5 1.6 4 1 2 x 0";
        let e = parse_object_line(line, false, &loc)
            .unwrap_err()
            .to_string();
        assert!(e.contains("z"), "{e}");
    }

    fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn an_object_twice_in_a_frame_is_an_error_naming_both_lines() {
        let dir = tempfile::tempdir().unwrap();
        let car = "0 1 Car 0 0 0 1 2 3 4 1.5 1.6 4 1 2 3 0";
        let dont_care = "0 -1 DontCare -1 -1 -10 1 2 3 4 -1000 -1000 -1000 -10 -1 -1 -1";
        let ok = format!("{dont_care}\n{dont_care}\n{car}\n");
        let p = write(dir.path(), "ok.txt", &ok);
        assert_eq!(
            read_labels(&p).unwrap().len(),
            3,
            "DontCare regions share id -1"
        );
        let p = write(dir.path(), "dup.txt", &format!("{ok}\n{car}\n"));
        let e = read_labels(&p).unwrap_err().to_string();
        assert!(
            e.contains("dup.txt: line 5")
                && e.contains("frame 0 track 1 occurs twice")
                && e.contains("first on line 3"),
            "{e}"
        );
    }

    #[test]
    fn non_finite_values_and_frames_out_of_range_are_errors() {
        let loc = || "f.txt: line 2".to_string();
        let good = "0 1 Car 0 0 0 1 2 3 4 1.5 1.6 4 1 2 3 0";
        assert!(parse_object_line(good, false, &loc).is_ok());
        for (bad, what) in [
            (good.replacen("0 1 Car", "-1 1 Car", 1), "frame -1"),
            (
                good.replacen("0 1 Car", "2000000000 1 Car", 1),
                "frame 2000000000",
            ),
            (good.replace(" 1.5 ", " NaN "), "not finite"),
            (good.replace(" 1.5 ", " inf "), "not finite"),
        ] {
            let e = parse_object_line(&bad, false, &loc)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("f.txt: line 2") && e.contains(what),
                "{bad}: {e}"
            );
        }
        let dir = tempfile::tempdir().unwrap();
        let det = write(dir.path(), "d.txt", "0,2,1,2,3,4,NaN,1.5,1.6,4,1,2,3,0,0\n");
        let e = read_detections(&det).unwrap_err().to_string();
        assert!(e.contains("d.txt: line 1") && e.contains("score"), "{e}");
    }

    /// The `parse_*` entry points give what the readers give for the same text, and their
    /// errors start with the name they are given.
    #[test]
    fn parsing_text_equals_reading_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let labels = "0 1 Car 0 0 0.5 1 2 3 4 1.5 1.6 4 1 2 3 0\n\n2 -1 DontCare -1 -1 -10 \
                      5 6 7 8 -1000 -1000 -1000 -10 -1 -1 -1\n";
        let path = write(dir.path(), "l.txt", labels);
        let parsed = parse_labels(labels, "l.txt").unwrap();
        assert_eq!(read_labels(&path).unwrap(), parsed);
        assert_eq!(
            (parsed.len(), parsed[1].frame, parsed[1].track_id),
            (2, 2, -1)
        );
        let e = parse_results("0 1 Car 0 0\n", "r.txt")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("r.txt: line 1:"), "{e}");
        let oxts = format!("{}\n", ["49.0"; 30].join(" "));
        assert_eq!(
            read_oxts(&write(dir.path(), "o.txt", &oxts)).unwrap(),
            parse_oxts(&oxts, "o.txt").unwrap()
        );
        let e = parse_oxts("", "o.txt").unwrap_err().to_string();
        assert!(e.starts_with("o.txt: no oxts rows"), "{e}");
        let e = parse_detections("0,9,1,2,3,4,1,1,1,1,1,1,1,0,0\n", "d.txt")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("d.txt: line 1:") && e.contains("type 9"),
            "{e}"
        );
        let e = parse_detections(
            "0,1,1,2,3,4,1,1,1,1,1,1,1,0,0\n3,1,1,2,3,4,1,1.7,-0.6,1,1,1,1,0,0\n",
            "d.txt",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("d.txt: line 2:") && e.contains("box w -0.6 is negative"),
            "{e}"
        );
        let e = parse_calib("P0: 1 2\n", "c.txt").unwrap_err().to_string();
        assert!(
            e.starts_with("c.txt: line 1:") && e.contains("12 values"),
            "{e}"
        );
    }

    /// Seen while writing the `kitti_files` fuzz target's properties (ego poses and
    /// calibration transforms finite): latitude -90 (Mercator's -inf), altitudes whose
    /// difference overflows and a translation near f64::MAX were accepted and gave non-finite
    /// poses and transforms.
    #[test]
    fn oxts_and_calibrations_that_give_non_finite_poses_are_errors() {
        let row = |lat: &str, alt: &str| {
            let mut v = vec!["0"; 30];
            (v[0], v[1], v[2]) = (lat, "8.4", alt);
            v.join(" ")
        };
        let ok = row("49.0", "112.8");
        assert!(parse_oxts(&format!("{ok}\n{ok}\n"), "o.txt").is_ok());
        for (text, line) in [
            (format!("{ok}\n{}\n", row("-90", "112.8")), 2),
            (format!("{}\n{ok}\n", row("-90", "112.8")), 1),
            (
                format!("{}\n{}\n", row("49", "-1e308"), row("49", "1e308")),
                2,
            ),
        ] {
            let e = parse_oxts(&text, "o.txt").unwrap_err().to_string();
            assert!(
                e.starts_with(&format!("o.txt: line {line}:")) && e.contains("no finite"),
                "{e}"
            );
        }
        let p = "P0: 1 0 0 0 0 1 0 0 0 0 1 0\nP1: 1 0 0 0 0 1 0 0 0 0 1 0\n\
                 P2: 1 0 0 0 0 1 0 0 0 0 1 0\nP3: 1 0 0 0 0 1 0 0 0 0 1 0\n";
        let file = |t: &str| {
            format!(
                "{p}R_rect 0.6 -0.8 0 0.8 0.6 0 0 0 1\nTr_velo_cam 1 0 0 {t} 0 1 0 {t} 0 0 1 0\n\
                 Tr_imu_velo 1 0 0 {t} 0 1 0 0 0 0 1 0\n"
            )
        };
        assert!(parse_calib(&file("0.5"), "c.txt").is_ok());
        let e = parse_calib(&file("1.7e308"), "c.txt")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.txt: ") && e.contains("non-finite"), "{e}");
    }

    #[test]
    fn calibration_rotations_must_be_rotations() {
        let dir = tempfile::tempdir().unwrap();
        let row = |m: &[f64]| {
            m.iter()
                .map(|v| format!("{v}"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let p = row(&[
            721.5, 0.0, 609.6, 44.9, 0.0, 721.5, 172.9, 0.2, 0.0, 0.0, 1.0, 0.003,
        ]);
        let eye = row(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        let tr = row(&[
            0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0, -0.3,
        ]);
        let file = |r_rect: &str, tr: &str| {
            format!(
                "P0: {p}\nP1: {p}\nP2: {p}\nP3: {p}\nR_rect {r_rect}\nTr_velo_cam {tr}\nTr_imu_velo {tr}\n"
            )
        };
        assert!(read_calib(&write(dir.path(), "ok.txt", &file(&eye, &tr))).is_ok());
        let zeros = row(&[0.0; 9]);
        let e = read_calib(&write(dir.path(), "z.txt", &file(&zeros, &tr)))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("z.txt") && e.contains("R_rect") && e.contains("not a rotation"),
            "{e}"
        );
        let nan = tr.replacen("-0.3", "NaN", 1);
        let e = read_calib(&write(dir.path(), "n.txt", &file(&eye, &nan)))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("n.txt: line 6") && e.contains("not finite"),
            "{e}"
        );
    }

    #[test]
    fn oxts_must_be_a_place_and_cover_the_labelled_frames() {
        let dir = tempfile::tempdir().unwrap();
        let oxts_row = |lat: f64| {
            let mut v = vec![0.0; 30];
            v[0] = lat;
            v[1] = 8.4;
            row_text(&v)
        };
        fn row_text(v: &[f64]) -> String {
            v.iter()
                .map(|x| format!("{x}"))
                .collect::<Vec<_>>()
                .join(" ")
        }
        let e = read_oxts(&write(
            dir.path(),
            "o.txt",
            &format!("{}\n{}\n", oxts_row(49.0), oxts_row(999.0)),
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("o.txt: line 2") && e.contains("latitude 999"),
            "{e}"
        );
        // A sequence folder whose oxts has 2 rows but labels reach frame 5.
        for sub in ["calib", "oxts", "label_02"] {
            std::fs::create_dir(dir.path().join(sub)).unwrap();
        }
        let c = calib();
        let m34 = |m: &Matrix3x4<f64>| {
            row_text(
                &(0..3)
                    .flat_map(|r| (0..4).map(move |k| m[(r, k)]))
                    .collect::<Vec<_>>(),
            )
        };
        let m33 = |m: &Matrix3<f64>| {
            row_text(
                &(0..3)
                    .flat_map(|r| (0..3).map(move |k| m[(r, k)]))
                    .collect::<Vec<_>>(),
            )
        };
        let calib_text = format!(
            "P0: {p}\nP1: {p}\nP2: {p}\nP3: {p}\nR_rect {}\nTr_velo_cam {}\nTr_imu_velo {}\n",
            m33(&c.r_rect),
            m34(&c.tr_velo_cam),
            m34(&c.tr_imu_velo),
            p = m34(&c.p[0])
        );
        write(&dir.path().join("calib"), "0003.txt", &calib_text);
        write(
            &dir.path().join("oxts"),
            "0003.txt",
            &format!("{}\n{}\n", oxts_row(49.0), oxts_row(49.0)),
        );
        write(
            &dir.path().join("label_02"),
            "0003.txt",
            "5 1 Car 0 0 0 1 2 3 4 1.5 1.6 4 1 2 3 0\n",
        );
        let e = Sequence::load(dir.path(), 3).unwrap_err().to_string();
        assert!(
            e.contains("oxts") && e.contains("2 rows") && e.contains("frame 5"),
            "{e}"
        );
        write(&dir.path().join("label_02"), "0003.txt", "");
        let e = Sequence::load(dir.path(), 3).unwrap_err().to_string();
        assert!(
            e.contains("label_02") && e.contains("empty label file"),
            "{e}"
        );
        write(
            &dir.path().join("label_02"),
            "0003.txt",
            "1 1 Car 0 0 0 1 2 3 4 1.5 1.6 4 1 2 3 0\n",
        );
        assert!(Sequence::load(dir.path(), 3).is_ok());
    }
}
