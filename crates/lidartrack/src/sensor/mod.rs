//! Sensor drivers and transport: Velodyne packets from a capture file ([`pcap`]) or a live
//! socket ([`udp`]) in, [`crate::types::Scan`]s (points in the sensor frame, with ring, azimuth
//! and firing time) out, through the [`crate::source::ScanSource`] interface. Also what is known
//! of each sensor model's beams ([`rings`]: a ring index from a point's elevation, for clouds
//! that lost it) and how the sensor sits on the vehicle ([`SensorConfig`]).

pub mod pcap;
pub mod rings;
pub mod udp;
pub mod velodyne;

use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

use crate::types::SensorModel;

/// The sensor and how it sits on the vehicle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// Sensor model: `hdl32e` (the paper's), `vlp16`, `vlp32c`, `hdl64e` (KITTI) or `unknown`;
    /// decides the beam tables and firing timing.
    pub model: SensorModel,
    /// Height of the sensor's optical centre above the ground under the vehicle, metres. It
    /// places the sensor and the track boxes of `run --mcap` in height; ground removal finds
    /// the ground itself.
    pub height_m: f64,
    /// Forward offset of the sensor from the vehicle reference point, metres.
    pub offset_x_m: f64,
    /// Leftward offset of the sensor from the vehicle reference point, metres.
    pub offset_y_m: f64,
    /// Place each segment with the ego pose at its points' mean firing time (at 5 m/s the
    /// vehicle moves half a metre during one revolution): true for raw scans, real or simulated;
    /// false only for clouds already motion-compensated to the scan's timestamp.
    pub deskew: bool,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            model: SensorModel::Hdl32e,
            height_m: 1.8,
            offset_x_m: 0.0,
            offset_y_m: 0.0,
            deskew: true,
        }
    }
}
