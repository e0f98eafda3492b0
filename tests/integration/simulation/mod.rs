//! The simulator: scenario identities, output folders, the sensor model, ground truth, recorded trajectories.

mod output;
mod recorded;
mod scenario_identity;
mod sensor;
mod truth;
