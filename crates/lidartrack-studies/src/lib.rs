//! lidartrack-studies: what measures the method rather than what a vehicle runs. The KITTI
//! tracking harness (presets, output rules, cross-validation, the seed method on raw scans,
//! kitti-score's rules), the paper's experiment and the recorded-motion experiments on the
//! simulator, and their SVG figures. Built on the `lidartrack` crate; nothing in the product
//! depends on this crate.
//!
//! ## Modules, by layer
//!
//! Each module uses only modules of the rows above its own, and any module of the `lidartrack`
//! crate (`tests/integration/layering.rs` checks this table against the code):
//!
//! | layer | modules | in → out |
//! |---|---|---|
//! | figures | [`plots`] | paths, tracks, windows → SVG pictures (feature `plots`) |
//! | studies | [`kitti`], [`experiment`] | KITTI tracking (presets and overrides, output rules, cross-validation, raw scans, scoring; every report renders as the command prints it); the paper's experiment and the recorded-motion study on the simulator |
//! | classifier study | [`classifier`] | LiDARNet, simulator and KITTI segments → the segment classifier's model and its precision and recall across datasets |
//!

pub mod classifier;
pub mod experiment;
pub mod kitti;
pub mod plots;
