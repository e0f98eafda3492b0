//! How a person moves: where they are, which way they face and how far they have walked at any
//! time.
//!
//! In: a `[[person]]` entry. Out: a [`Motion`] that answers [`Motion::at`] with a
//! [`PathState`], the one thing the body model and the scene need to know about movement. The
//! scene holds a `Motion` rather than a [`Path`] so that a second kind of movement is one more
//! variant here, with the scene and the body left as they are: a recorded trajectory
//! ([`RecordedPath`], interpolated between its samples) is the second.

use super::interpolate::RecordedPath;
use super::{Path, PersonSpec};
use crate::error::Result;

/// Where a walker is at time `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathState {
    /// World x, metres.
    pub x_m: f64,
    /// World y, metres.
    pub y_m: f64,
    /// Heading, radians.
    pub yaw_rad: f64,
    /// Distance travelled so far, metres (drives the leg swing).
    pub travelled_m: f64,
}

/// A person's movement over the whole run.
#[derive(Debug, Clone)]
pub(super) enum Motion {
    /// Waypoints at scripted speeds with waits (`path`, `speed_mps`, … of the entry).
    Scripted(Path),
    /// A recorded trajectory, smoothly interpolated between its samples; the person exists only
    /// from the first sample to the last.
    Recorded(RecordedPath),
}

impl Motion {
    /// The movement `p` describes; `what` names the person in errors.
    pub(super) fn of_person(p: &PersonSpec, what: &str) -> Result<Self> {
        Ok(Motion::Scripted(Path::new(&p.walk(), what)?))
    }

    /// Where the person is at time `t`, seconds.
    #[inline]
    pub(super) fn at(&self, t: f64) -> PathState {
        match self {
            Motion::Scripted(path) => path.at(t),
            Motion::Recorded(path) => path.at(t),
        }
    }

    /// Whether the person is in the scene at time `t`, seconds (a scripted walker always is).
    #[inline]
    pub(super) fn present(&self, t: f64) -> bool {
        match self {
            Motion::Scripted(_) => true,
            Motion::Recorded(path) => path.present(t),
        }
    }
}
