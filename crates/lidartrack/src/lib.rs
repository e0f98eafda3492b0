//! lidartrack: multi-object tracking for a spinning 3D LiDAR on a moving ground vehicle, after
//! K. Cho, S.-H. Baeg, S. Park, "Object tracking with enhanced data association using a 3D range
//! sensor for an unmanned ground vehicle", J. Mech. Sci. Tech. 28(11), 2014. The method in this
//! repository's words: `docs/method.md`.
//!
//! Data flows one way: a scan in (sensor frame), segments, observations (vehicle frame), tracks
//! out (world frame). One [`pipeline::Pipeline`] does it for every input:
//!
//! ```
//! use lidartrack::pipeline::Pipeline;
//! use lidartrack::track::{Observation, TrackingConfig};
//! use lidartrack::types::Pose;
//!
//! // External detections (a learned detector's boxes): tracking only, the paper's defaults.
//! let cfg = TrackingConfig::default();
//! let mut pipeline = Pipeline::trackers_only(&cfg, &[cfg.association])?;
//! for frame in 0..10 {
//!     let t = 0.1 * frame as f64;
//!     let ego = Pose { time_s: t, ..Pose::default() }; // vehicle parked at the world origin
//!     let person = [Observation::at(8.0, -2.0 + 1.2 * t, 0)]; // walking left at 1.2 m/s
//!     let tracked = pipeline.track(t, &ego, &person)?;
//!     if frame == 9 {
//!         let track = &tracked.tracks()[0];
//!         assert!(track.is_confirmed());
//!         assert!((track.position_m()[1] - (-2.0 + 1.2 * t)).abs() < 0.05);
//!     }
//! }
//! # Ok::<(), lidartrack::Error>(())
//! ```
//!
//! With raw scans, [`pipeline::Pipeline::new`] adds detection, and [`pipeline::process_source`]
//! drives any [`source::ScanSource`] (capture, bag, scan folder, live sensor, simulator) through
//! it into [`pipeline::FrameSink`]s; [`run::run_input`] is what `lidartrack run` does.
//!
//! ## Modules, by layer
//!
//! The core's modules ([`error`], [`types`], [`detect`], [`resegment`], [`track`], [`eval`]) are
//! `lidartrack-core`'s, re-exported here under the same names. Each module of this crate uses
//! only those and modules of the rows above its own (`tests/integration/layering.rs` checks this
//! table against the code), so data flows one way and nothing imports what imports it back:
//!
//! | layer | modules | in → out |
//! |---|---|---|
//! | interface | [`source`] | the [`source::ScanSource`] every reader sits behind |
//! | sensors | [`sensor`] | Velodyne packets from captures or sockets → scans; beam tables (rings); the mounting |
//! | formats | [`formats`] | PCD, KITTI `.bin`, ROS 2 bags ↔ points and messages |
//! | datasets | [`dataset`] | folders of scans, single scan files, LiDARNet segments → scans, poses, segments |
//! | simulation | [`sim`] | scenario + seed → scans with per-point labels, poses, ground truth; its folders |
//! | configuration | [`config`] | the stages' sections, aggregated, as documented TOML |
//! | pipeline | [`pipeline`] | scan (or external boxes) + ego poses → segments, observations, tracks; the frame loop |
//! | output | [`output`] | frames → track files, Foxglove MCAP and live view (WebSocket) |
//! | inputs | [`input`] | whatever the user names (file, folder, bag, socket) → a scan source and its poses |
//! | application | [`run`], [`soak`], [`ros2`] | one input → track files (what `lidartrack run` does); an hour of simulated scans → memory and frame time per minute; DDS topics → a live ROS 2 node's tracked objects (feature `ros2`) |
//!

pub use lidartrack_core::{classify, detect, error, eval, motion, resegment, text, track, types};

pub mod config;
pub mod dataset;
pub mod formats;
pub mod input;
pub mod output;
pub mod pipeline;
#[cfg(feature = "ros2")]
pub mod ros2;
pub mod run;
pub mod sensor;
pub mod sim;
pub mod soak;
pub mod source;

pub use error::{Error, Result};
