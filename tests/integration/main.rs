//! The integration tests, in one binary: each test binary links the whole crate, and with 26 of
//! them linking dominated the suite's time on 2 cores. One module per area; `common` finds the
//! real data (`LIDARTRACK_TEST_DATA`) and the Python references (`LIDARTRACK_PYTHON`, or
//! `.venv/`), and says when a test skips.

mod common;

mod bags;
mod detection;
mod evaluation;
mod hostile;
mod kitti;
mod layering;
mod output;
mod profiles;
#[cfg(feature = "ros2")]
mod ros2;
mod run;
mod simulation;
mod tracking;
mod velodyne;
