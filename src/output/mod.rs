//! Output: what a run writes for people and other tools — pictures, track files, results in
//! dataset formats, and recordings for viewers. In: tracks, segments and poses from the pipeline;
//! out: files.

pub mod plots;
pub mod tracks;
