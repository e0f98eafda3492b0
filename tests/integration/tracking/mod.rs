//! Tracking: the Kalman filter against filterpy, and synthetic crossing scenarios.

mod filterpy;
mod motion;
mod scenarios;
