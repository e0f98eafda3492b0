//! Detection: the `detect` command, ground removal on the simulator and against a restated reference, RBNN-2 against the library reference and scikit-learn DBSCAN.

mod cli;
mod ground;
mod ground_reference;
mod kitti_hdl64e;
mod python;
mod rbnn;
mod rings_unknown;
