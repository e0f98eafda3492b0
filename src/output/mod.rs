//! Output files for other tools and viewers. In: scans, tracking results (tracks, labelled
//! points, ego poses). Out: files on disk.
//!
//! - [`pcd`]: Point Cloud Library PCD files with ring, azimuth and per-point time.
//! - [`foxglove`]: an MCAP file for Foxglove's 3D panel (point clouds, track boxes, transforms).

pub mod foxglove;
pub mod pcd;
