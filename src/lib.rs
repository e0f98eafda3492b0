//! lidartrack: multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle, after
//! K. Cho, S.-H. Baeg, S. Park, "Object tracking with enhanced data association using a 3D range
//! sensor for an unmanned ground vehicle", J. Mech. Sci. Tech. 28(11), 2014.
//!
//! The modules follow the pipeline; data flows one way, a scan in and tracks out:
//!
//! | stage | module | in → out |
//! |---|---|---|
//! | sensor input | [`sensor`] | files, captures, sockets → [`types::Scan`] and [`types::Pose`] |
//! | detection | [`detect`] | [`types::Scan`] → [`detect::Segment`]s with centroid and features |
//! | simulation | [`sim`] | scenario + seed → scans with per-point labels, poses, ground truth |
//!
//! Shared types are in [`types`], the configuration in [`config`], errors in [`error`].

pub mod config;
pub mod detect;
pub mod error;
pub mod sensor;
pub mod sim;
pub mod types;

#[doc(hidden)]
pub mod testing;

pub use error::{Error, Result};
