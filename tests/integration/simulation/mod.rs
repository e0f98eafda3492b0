//! The simulator: scenario identities, output folders, the sensor model, ground truth.

mod output;
mod scenario_identity;
mod sensor;
mod truth;
