//! Output: what a run writes for people and other tools. In: the pipeline's frames (scans,
//! segments, tracks, ego poses); out: files on disk, or a live view.
//!
//! - [`tracks`]: track files (`tracks.csv`, `tracks.jsonl`) and the sink that collects their rows;
//! - [`foxglove`]: an MCAP file for Foxglove's 3D panel (point clouds, track boxes, transforms),
//!   and the same messages live over the Foxglove WebSocket protocol (feature `live-view`);
//!
//! PCD files are written by [`crate::formats::pcd`]; KITTI results and the studies' SVG figures
//! by the `lidartrack-studies` crate.

#[cfg(feature = "foxglove")]
pub mod foxglove;
pub mod tracks;
