//! SVG figures of the studies. In: paths, tracks and per-window numbers from the studies; out:
//! SVG files.
//!
//! - [`paper`]: the paper's figures of one run (tracks against the truth, the top view, the
//!   geometric model's histograms; feature `plots`);
//! - [`windows`]: an experiment over many windows (paired differences; feature `plots`);
//! - [`kitti`]: a KITTI drive (tracks over the drive, per-frame views); its data types build
//!   without the feature.

pub mod kitti;
#[cfg(feature = "plots")]
pub mod paper;
#[cfg(feature = "plots")]
pub mod windows;
