//! File formats of point clouds and recordings, independent of any dataset's layout: PCD
//! ([`pcd`], read and write), KITTI's `.bin` scans ([`kitti_bin`]) and ROS 2 bags
//! ([`rosbag`], SQLite or MCAP storage; behind the `rosbag` feature). Bytes in, points (sensor
//! frame) or messages out, and back.

pub mod kitti_bin;
pub mod pcd;
#[cfg(feature = "rosbag")]
pub mod rosbag;
