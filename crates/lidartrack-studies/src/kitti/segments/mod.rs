//! The seed method end to end on KITTI tracking: raw HDL-64E scans (`velodyne/SSSS/*.bin`) in,
//! through the library's one frame loop ([`lidartrack::pipeline::process_source`]) — ground removal,
//! RBNN-2, segments, features, the tracker in the world frame of the OXTS poses — and KITTI
//! result rows, detection quality against the labels, class-agnostic scores and pictures out.
//!
//! - [`kitti_scans`]: the sequence's scans as a [`lidartrack::source::ScanSource`];
//! - [`box_fit`]: a segment's oriented box, and a box as a KITTI result row;
//! - [`report`]: detection quality (coverage by range and group, splits, merges, unlabelled
//!   segments, object points lost to the ground);
//! - [`motion_report`]: the segments' free-space motion evidence against the labelled
//!   objects' motion (moving objects with evidence, static ones and unlabelled segments
//!   without);
//! - [`box_report`]: detection quality by boxes alone, the same rule for segments and
//!   PointRCNN's boxes (coverage, centre within the scoring gate, splits, merges, unlabelled);
//! - [`options`]: what a run is asked for, the association variant on top of a tracking
//!   configuration, the KITTI configuration profiles;
//! - [`sequence`]: the whole sequence ([`run_segments`]; several trackers on one detection pass,
//!   [`sequence::run_arms`]), also for PointRCNN's boxes of all classes merged, the learned
//!   detector to compare with (`pointrcnn`); the frame sinks that collect rows and reports
//!   (`sinks`);
//! - [`pictures`]: top view of the drive, per-frame views;
//! - [`variants`]: the recorded-motion study's association variants, one run each, side by side.
//!
//! What it measures and what limits it: `docs/evaluation.md, "KITTI tracking 0000: the seed method on raw scans"`.

pub mod box_fit;
pub mod box_report;
pub mod kitti_scans;
pub mod motion_report;
pub mod options;
pub mod pictures;
mod pointrcnn;
pub mod report;
pub mod sequence;
mod sinks;
pub mod variants;

pub use box_report::BoxReport;
pub use kitti_scans::KittiScans;
pub use options::{
    equivalent_min_layers, kitti_config, kitti_hdl64e_profile, tracking_with, DetectorKind,
    SegmentsOptions,
};
pub use report::DetectionReport;
pub use sequence::{run_segments, ObjectFollow, ScoreRow, SegmentsReport};
pub use variants::{run_variants, VariantsReport};
