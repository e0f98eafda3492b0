//! HDL-32E scene simulator with ground truth.
//!
//! In: a [`Scenario`] (terrain, static objects, walking people, the ego vehicle's path, sensor
//! and GPS parameters) and a seed. Out: one [`SimFrame`] per sensor revolution — the scan in the
//! sensor frame exactly as an HDL-32E in firing order would produce it, a ground-truth
//! [`Label`] per point, the true and the GPS/INS vehicle pose, and per object its world
//! position and how many of its points were seen.
//!
//! Timing: the scan of frame `i` starts at `t_i = i / rotation_hz`. Every ray carries its own
//! firing time (`time_offset_s` = cycle × 46.08 µs + laser × 1.152 µs) and azimuth. The sensor
//! moves during the revolution as a real one does (rolling shutter): each firing column is cast
//! from the true ego pose at the column's firing time ([`Simulator::column_pose`]; the 32
//! lasers of a column, 35.7 µs apart at most, share it: ≤ 0.15 mm at 4 m/s), so points are in
//! the sensor frame *of their own firing time* and a consumer must deskew them with the poses,
//! as with real data. The other objects are placed at `t_i` (people frozen for the revolution,
//! ≤ 0.2 m at 2 m/s), which is also the time of their ground truth. The sensor turns clockwise
//! seen from above, like the real one; a revolution starts and ends facing backwards (azimuth π
//! in the sensor frame).
//!
//! Speed: per frame each primitive's azimuth interval seen from the sensor is put into a bin
//! per firing column, so a ray is tested against the ground (analytic) and only the few solids
//! in its direction. Buffers are reused across frames ([`Simulator::frame_into`]).
//!
//! Randomness: ChaCha8 seeded by the seed, one stream per frame (range noise, dropouts) and one
//! per GPS sample, so any frame can be computed alone and a seed gives byte-identical output.
//!
//! Files: `frame` (what a frame holds), `simulator` (the ray caster: culling, ray casting,
//! noise), `gps` (the GPS/INS samples), `occlusion` (intervals in which a person was hidden,
//! from the ground truth), `scenario` (what is simulated), `geometry` (the solids), `hdl32e`
//! (the sensor's beam table and timing), `folder` (output folders), `truth` (ground truth as
//! the metrics see it), `source` (the simulator as a scan source with live GPS poses).

pub mod folder;
mod frame;
pub(crate) mod geometry;
mod gps;
pub mod hdl32e;
mod occlusion;
pub mod scenario;
pub mod sim_source;
mod simulator;
pub mod truth;

pub use folder::{read_folder, write_folder, SimFolder};
pub use frame::{GroundTruth, Label, SimFrame};
pub use occlusion::{occlusion_intervals, OcclusionInterval};
pub use scenario::{ObjectClass, Scenario, Scene};
pub use simulator::{run, SimRun, Simulator};
