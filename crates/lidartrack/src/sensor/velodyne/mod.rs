//! Velodyne HDL-32E, VLP-16 and VLP-32C input. In: raw UDP payloads (1206-byte data packets,
//! 512-byte position packets) with their receive times, from a capture ([`crate::sensor::pcap`]),
//! a socket ([`crate::sensor::udp`]) or a ROS bag (via [`decode_packets`]). Out: [`Scan`]s in the
//! sensor frame (x forward, y left, z up, metres) whose points keep ring (0 = lowest beam),
//! azimuth (radians, counter-clockwise from +x) and firing time; GPS fixes and a coarse pose track.
//!
//! - [`packet`]: packet layout, validation, packet times, per-model firing timing.
//! - [`calibration`]: built-in tables and the ROS driver's YAML calibration.
//! - `assembler`: packets to scans: revolution cuts, loss counting, point buffers.
//! - `model_check`: which model the first packets are from (the product byte is checked).
//! - [`mod@reference`]: the reference decoder, the plain statement of packet bytes → points.
//! - `kernel`: the fast decoding kernels (portable, AVX2, AVX-512) and the choice between them.
//! - [`position`]: position packets, `$GPRMC`, pose track.
//! - [`encode`]: scans back into HDL-32E packets (for simulated captures).
//!
//! See `docs/velodyne.md` for the sensor facts and the choices made.

pub(crate) mod assembler;
pub mod calibration;
pub mod encode;
mod kernel;
pub(crate) mod model_check;
pub mod packet;
pub mod position;
pub mod reference;

use std::path::PathBuf;

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

pub use assembler::{DecodeOptions, ScanAssembler};
pub use calibration::Calibration;
pub use kernel::KernelChoice;
pub use model_check::ModelChoice;
pub use packet::packet_time_s;
pub use reference::ReferenceDecoder;

use crate::error::Result;
use crate::sensor::SensorConfig;
use crate::source::SkipCounts;
use crate::types::{Scan, SensorModel};

/// `[velodyne]`: how Velodyne packets are read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct VelodyneConfig {
    /// true: take the model from each capture's product byte, checked against the packets'
    /// timing (a contradiction is an error); false: use `[sensor] model`, and contradictions
    /// only warn.
    pub use_product_byte: bool,
    /// Path of a ROS velodyne driver calibration YAML (radians, metres); empty for the model's
    /// built-in table.
    pub calibration: String,
    /// A scan ends where the azimuth wraps past this angle: degrees, sensor convention
    /// (clockwise seen from above, 0 = forward).
    pub cut_azimuth_deg: f64,
    /// UDP port of data packets (1206 bytes).
    pub data_port: u16,
    /// UDP port of position packets (512 bytes, `$GPRMC`).
    pub position_port: u16,
    /// Only packets from this IPv4 source address; empty for any.
    pub source_address: String,
}

impl Default for VelodyneConfig {
    fn default() -> Self {
        Self {
            use_product_byte: true,
            calibration: String::new(),
            cut_azimuth_deg: 0.0,
            data_port: 2368,
            position_port: 8308,
            source_address: String::new(),
        }
    }
}

impl DecodeOptions {
    /// Decoder options from the `[velodyne]` section, with `[sensor] model` for captures whose
    /// product byte is not trusted and for the calibration file (reads it if one is named).
    pub fn from_config(velodyne: &VelodyneConfig, sensor: &SensorConfig) -> Result<Self> {
        let model = if velodyne.use_product_byte {
            ModelChoice::Auto
        } else {
            ModelChoice::Fixed(sensor.model)
        };
        let calibration = if velodyne.calibration.is_empty() {
            None
        } else {
            Some(Calibration::from_ros_yaml(
                &PathBuf::from(&velodyne.calibration),
                sensor.model,
            )?)
        };
        Ok(Self {
            model,
            calibration,
            cut_azimuth_deg: velodyne.cut_azimuth_deg,
            kernel: KernelChoice::Auto,
        })
    }
}

/// The result of decoding a packet sequence.
#[derive(Debug, Clone, Default)]
pub struct Decoded {
    /// Scans in time order; the first and last are usually partial.
    pub scans: Vec<Scan>,
    /// What was skipped, by reason.
    pub skipped: SkipCounts,
    /// Warnings (model contradictions the configuration overrode, unchecked product bytes).
    pub warnings: Vec<String>,
    /// The model used.
    pub model: Option<SensorModel>,
}

/// Decodes a sequence of raw data-packet payloads `(receive time s, bytes)` into scans: the
/// entry point for readers that bring their own packets (ROS bags). Bytes that are not valid
/// data packets are counted in [`Decoded::skipped`].
pub fn decode_packets<'a, I>(options: &DecodeOptions, packets: I) -> Result<Decoded>
where
    I: IntoIterator<Item = (f64, &'a [u8])>,
{
    let mut asm = ScanAssembler::new(options.clone());
    let mut scans = Vec::new();
    for (t, bytes) in packets {
        asm.push_packet(t, bytes)?;
        while let Some(s) = asm.pop_scan() {
            scans.push(s);
        }
    }
    asm.finish()?;
    while let Some(s) = asm.pop_scan() {
        scans.push(s);
    }
    Ok(Decoded {
        scans,
        skipped: asm.skipped().clone(),
        warnings: asm.warnings().to_vec(),
        model: asm.model(),
    })
}
