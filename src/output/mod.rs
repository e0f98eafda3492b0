//! Output writers: tracks and results in the formats other tools read.

pub mod kitti_results;
