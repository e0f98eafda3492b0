//! lidartrack-core: the method's stages, after K. Cho, S.-H. Baeg, S. Park, "Object tracking
//! with enhanced data association using a 3D range sensor for an unmanned ground vehicle",
//! J. Mech. Sci. Tech. 28(11), 2014 (`docs/method.md` restates it).
//!
//! A scan in (sensor frame, rings set) → [`detect`] → segments with their eight geometric
//! features → [`motion`] evidence (does a segment lie where earlier scans saw through?) →
//! observations (vehicle frame) + ego pose → [`track`] → tracks (world frame) →
//! [`eval`] against ground truth. Nothing here reads a sensor, a dataset or a configuration
//! file: that is the `lidartrack` crate, which re-exports these modules under the same names.
//!
//! ## Modules, by layer
//!
//! Each module uses only modules of the rows above its own (`tests/integration/layering.rs`
//! checks this table against the code):
//!
//! | layer | modules | in → out |
//! |---|---|---|
//! | errors | [`error`], [`text`] | errors that name the bad input; the text readers' shared parsing rules |
//! | types | [`types`] | points, scans, poses, sensor models |
//! | detection | [`detect`] | scan → segments |
//! | classification | [`classify`] | segments + their scan → a class probability per segment |
//! | motion evidence | [`motion`] | scans + their poses + segments → free-space evidence per segment |
//! | re-segmentation | [`resegment`] | segments + the tracks' predicted positions → segments split where one holds several bodies |
//! | tracking, metrics | [`track`], [`eval`] | observations + ego pose → tracks; tracks + truth → metrics |
//!

pub mod classify;
pub mod detect;
pub mod error;
pub mod eval;
pub mod motion;
pub mod resegment;
pub mod text;
pub mod track;
pub mod types;

pub use error::{Error, Result};
