//! Tracking: the Kalman filter against filterpy, and synthetic crossing scenarios.

mod classes;
mod filterpy;
mod motion;
mod scenarios;
