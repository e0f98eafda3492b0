//! Datasets: how recordings are laid out on disk, on top of the [`crate::formats`]. A folder of
//! scans with a poses file ([`folder`]), one scan file with its record map ([`scan_file`]), and
//! LiDARNet's labelled segment CSVs ([`lidarnet`]). KITTI tracking has a module of its own
//! (`lidartrack_studies::kitti`); the simulator reads and writes its own folders ([`crate::sim::folder`]).

pub mod folder;
pub mod lidarnet;
pub mod scan_file;
pub mod trajectories;
