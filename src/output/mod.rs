//! Output files for other tools. In: scans (and later tracks). Out: files on disk.
//!
//! - [`pcd`]: Point Cloud Library PCD files with ring, azimuth and per-point time.

pub mod pcd;
