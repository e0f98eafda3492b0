//! Output: what a run writes for people and other tools. In: the pipeline's frames (scans,
//! segments, tracks, ego poses); out: files on disk, or a live view.
//!
//! - [`tracks`]: track files (`tracks.csv`, `tracks.jsonl`) and the sink that collects their rows;
//! - [`foxglove`]: an MCAP file for Foxglove's 3D panel (point clouds, track boxes, transforms),
//!   and the same messages live over the Foxglove WebSocket protocol (feature `live-view`);
//! - [`plots`]: SVG pictures of a run (the paper's figures);
//! - [`window_plots`]: SVG pictures of an experiment over many windows (paired differences).
//! - [`kitti_plots`]: SVG pictures of a KITTI drive (tracks over the drive, per-frame views).
//!
//! PCD files are written by [`crate::formats::pcd`], KITTI results by [`crate::kitti::results`].

#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod kitti_plots;
#[cfg(feature = "plots")]
pub mod plots;
pub mod tracks;
#[cfg(feature = "plots")]
pub mod window_plots;
