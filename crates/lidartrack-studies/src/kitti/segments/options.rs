//! What a KITTI sequence run is asked for ([`SegmentsOptions`], [`DetectorKind`]), the
//! association variant applied on top of a tracking configuration ([`tracking_with`]), and the
//! configuration profiles of the seed method on KITTI ([`kitti_config`], the HDL-64E profile).
//! In: the command's choices; out: the options [`super::sequence`] runs.

use std::ops::Range;
use std::path::PathBuf;

use lidartrack::config::Config;
use lidartrack::error::Result;
use lidartrack::track::{AssociationMode, TrackingConfig};
use lidartrack::types::SensorModel;

/// Which detections are tracked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DetectorKind {
    /// The seed method on the raw scans: ground removal, RBNN-2, segments.
    Segments,
    /// PointRCNN's boxes of all three classes merged, class dropped; people are scored on a
    /// run with the Pedestrian online preset, vehicles on one with the Car online preset
    /// ([`crate::kitti::presets`]; only the association mode is taken from the configuration).
    PointRcnn,
}

impl DetectorKind {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            DetectorKind::Segments => "segments",
            DetectorKind::PointRcnn => "pointrcnn",
        }
    }
}

/// What to run.
#[derive(Debug, Clone)]
pub struct SegmentsOptions {
    /// A folder laid out like KITTI tracking (calib/, oxts/, label_02/, velodyne/SSSS/,
    /// detection/).
    pub data: PathBuf,
    /// Sequence number.
    pub seq: u32,
    /// Frames to run (`None`: every frame with an oxts pose).
    pub frames: Option<Range<i64>>,
    /// Sensor, detection and tracking settings (the association mode is `tracking.association`).
    pub config: Config,
    /// Which detections.
    pub detector: DetectorKind,
    /// Also measure detection quality against the labels (segments: by points and by boxes;
    /// PointRCNN: by boxes).
    pub detection_report: bool,
    /// Frames to draw a per-frame picture of (segments only; needs the `plots` feature).
    pub picture_frames: Vec<i64>,
    /// Draw the top view of the tracks over the drive (needs the `plots` feature).
    pub pictures: bool,
    /// Segments: also write the run as an MCAP file for Foxglove (points with segment labels,
    /// track boxes with ids, the ego pose in the OXTS world frame; needs the `foxglove`
    /// feature).
    pub mcap: Option<PathBuf>,
    /// Segments: report each track's amodal box ([`super::box_fit::ExtentMemory`]: the largest extent it has
    /// shown, grown away from the sensor) instead of its segment's box this frame.
    pub amodal: bool,
    /// An association variant of [`lidartrack::track::variants`] (or `conventional`) applied on top
    /// of the run's tracking configuration, whichever that is: `config.tracking` for segments,
    /// each group's preset for PointRCNN. Set it with [`SegmentsOptions::tracking_variant`].
    pub variant: Option<String>,
    /// Output folder (created).
    pub out_dir: PathBuf,
}

impl SegmentsOptions {
    /// The tracking configuration of this run on top of `base`: `base` itself without a
    /// variant, plain GNN for `conventional`, else the variant's change in enhanced mode.
    pub fn tracking_on(&self, base: &TrackingConfig) -> Result<TrackingConfig> {
        tracking_with(self.variant.as_deref(), base)
    }
}

/// `base` with association variant `variant` (see [`SegmentsOptions::tracking_on`]).
pub fn tracking_with(variant: Option<&str>, base: &TrackingConfig) -> Result<TrackingConfig> {
    match variant {
        None => Ok(base.clone()),
        Some("conventional") => Ok(TrackingConfig {
            association: AssociationMode::Conventional,
            ..base.clone()
        }),
        Some(name) => lidartrack::track::variants::variant(name, base),
    }
}

/// The configuration of the seed method on KITTI: the paper's detection and tracking
/// parameters, the HDL-64E, mounted 1.73 m above the road (KITTI's setup), no deskewing (KITTI's
/// scans carry no firing times and are already motion-compensated).
pub fn kitti_config() -> Config {
    let mut c = Config::default();
    c.sensor.model = SensorModel::Hdl64e;
    c.sensor.height_m = 1.73;
    c.sensor.deskew = false;
    c
}

/// The fewest rings a segment must span on `model` to cover the vertical angle that the
/// paper's `paper_min_layers` rings span on the paper's HDL-32E (`paper_min_layers − 1` beam
/// steps of 1.33°), from the mean beam step of each sensor's table
/// ([`lidartrack::sensor::rings::beam_elevations_deg`]); `None` for a sensor without a table.
/// For KITTI's HDL-64E (mean step 0.42°) the paper's 3 become 8: a 3-ring segment there is
/// 0.8° tall (0.25 m at 18 m), a strip of a car's body or a kerb, where on the HDL-32E it is
/// 2.7° (0.84 m).
pub fn equivalent_min_layers(model: SensorModel, paper_min_layers: usize) -> Option<usize> {
    let step = |m: SensorModel| -> Option<f64> {
        let t = lidartrack::sensor::rings::beam_elevations_deg(m)?;
        let (lo, hi) = (t.first()?, t.last()?);
        (t.len() >= 2).then(|| (hi - lo) / (t.len() - 1) as f64)
    };
    let span_deg = paper_min_layers.saturating_sub(1) as f64 * step(SensorModel::Hdl32e)?;
    Some((span_deg / step(model)?).ceil() as usize + 1)
}

/// The HDL-64E profile (`config/kitti-hdl64e.toml`): [`kitti_config`] with the minimum layer
/// count of [`equivalent_min_layers`], the only change. Chosen from the beam tables, before
/// any score; reported beside the paper's parameters, not instead of them.
pub fn kitti_hdl64e_profile() -> Config {
    let mut c = kitti_config();
    if let Some(n) = equivalent_min_layers(SensorModel::Hdl64e, c.detection.min_layers) {
        c.detection.min_layers = n;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hdl64e_profile_spans_the_papers_vertical_angle() {
        assert_eq!(equivalent_min_layers(SensorModel::Hdl32e, 3), Some(3));
        assert_eq!(equivalent_min_layers(SensorModel::Hdl64e, 3), Some(8));
        assert_eq!(equivalent_min_layers(SensorModel::Unknown, 3), None);
        // The shipped file is this profile.
        let shipped =
            Config::from_toml_str(include_str!("../../../../../config/kitti-hdl64e.toml"))
                .expect("config/kitti-hdl64e.toml");
        assert_eq!(shipped, kitti_hdl64e_profile());
        assert_ne!(shipped, kitti_config());
    }
}
