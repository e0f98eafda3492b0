//! Output writers: tracking results (tracks, labelled points, ego poses) in; files for viewers
//! and evaluation tools out.
//!
//! - [`foxglove`]: an MCAP file for Foxglove's 3D panel (point clouds, track boxes, transforms).

pub mod foxglove;
