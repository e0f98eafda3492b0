//! Output: what a run writes for people and other tools — pictures, track files, results in
//! dataset formats, and recordings for viewers. In: tracks, segments and poses from the pipeline;
//! out: files.

pub mod plots;
pub mod tracks;
//! Output files for other tools and viewers. In: scans, tracking results (tracks, labelled
//! points, ego poses). Out: files on disk.
//!
//! - [`pcd`]: Point Cloud Library PCD files with ring, azimuth and per-point time.
//! - [`foxglove`]: an MCAP file for Foxglove's 3D panel (point clouds, track boxes, transforms).

pub mod foxglove;
pub mod pcd;
