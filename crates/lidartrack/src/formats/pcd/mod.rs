//! PCD (Point Cloud Library) files: [`read`] takes any PCD v0.7 (ascii, binary,
//! binary_compressed) to points; [`mod@write`] writes lidartrack's own field set.

pub mod read;
pub mod write;

pub use read::{encode_pcd, parse_pcd, read_pcd, write_pcd, PcdCloud, PcdEncoding};
