//! KITTI tracking: the `kitti` command, the results writer and the scoring rule against kitti-score, the dataset readers.

mod cli;
mod cv;
mod resegment;
mod results;
mod segments;
mod tracking;
