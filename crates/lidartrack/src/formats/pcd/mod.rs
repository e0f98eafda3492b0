//! PCD (Point Cloud Library) files: [`read`] takes any PCD v0.7 (ascii, binary,
//! binary_compressed) to points, its header read by `header`; [`mod@write`] writes lidartrack's
//! own field set.

mod header;
pub mod read;
pub mod write;

pub use read::{encode_pcd, parse_pcd, read_pcd, write_pcd, PcdCloud, PcdEncoding};
