//! The layout of Velodyne UDP packets and the firing timing of each model. In: a UDP payload.
//! Out: its validated header fields ([`DataPacket`]) and the per-model timing tables used to give
//! every return its time and azimuth.
//!
//! Data packet (1206 bytes, port 2368): 12 blocks of 100 bytes — flag `FF EE`, azimuth u16 LE in
//! 0.01° (clockwise seen from above, 0 = sensor forward), 32 × (distance u16 LE, intensity u8) —
//! then the timestamp (u32 LE, µs past the hour, the first firing of the packet) and two factory
//! bytes: return mode (0x37 strongest, 0x38 last, 0x39 dual) and product id (0x21 HDL-32E,
//! 0x22 VLP-16, 0x28 VLP-32C).
//!
//! Firing timing (Velodyne manuals, as used by the ROS, velodyne_decoder and Nebula drivers):
//! - HDL-32E: one firing sequence per block, 46.08 µs; laser `j` fires at `j × 1.152 µs`.
//! - VLP-16: two sequences per block (channels 0–15 then 16–31 are lasers 0–15 again), 55.296 µs
//!   each; laser `j` at `j × 2.304 µs` into its sequence.
//! - VLP-32C: one sequence per block, 55.296 µs; lasers fire in pairs, channel `j` at
//!   `(j / 2) × 2.304 µs`; distance unit 4 mm (2 mm for the others).
//!
//! In dual-return mode the blocks come in pairs with the same azimuth and firing time: the even
//! block holds the last return, the odd one the strongest.

use crate::types::SensorModel;

/// Length of a data packet's UDP payload, bytes.
pub const DATA_PACKET_LEN: usize = 1206;
/// Length of a position (GPS) packet's UDP payload, bytes.
pub const POSITION_PACKET_LEN: usize = 512;
/// Blocks per data packet.
pub const BLOCKS: usize = 12;
/// Bytes per block.
pub const BLOCK_LEN: usize = 100;
/// Channels (distance/intensity pairs) per block.
pub const CHANNELS: usize = 32;
/// The block flag as it appears on the wire (bytes `FF EE`, u16 LE 0xEEFF).
const BLOCK_FLAG: u16 = 0xEEFF;
/// Offset of the timestamp in a data packet.
const TIMESTAMP_OFFSET: usize = 1200;
/// Microseconds in an hour: the timestamp wraps here.
pub const HOUR_US: u32 = 3_600_000_000;

/// Which returns a packet carries (factory byte 1204).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReturnMode {
    /// 0x37.
    Strongest,
    /// 0x38.
    Last,
    /// 0x39: blocks in pairs, last then strongest.
    Dual,
}

impl ReturnMode {
    /// The mode of a factory byte; old HDL-32E firmware writes 0, treated as strongest.
    pub fn from_byte(b: u8) -> Option<Self> {
        match b {
            0x37 | 0x00 => Some(ReturnMode::Strongest),
            0x38 => Some(ReturnMode::Last),
            0x39 => Some(ReturnMode::Dual),
            _ => None,
        }
    }

    /// The factory byte of the mode.
    pub fn to_byte(self) -> u8 {
        match self {
            ReturnMode::Strongest => 0x37,
            ReturnMode::Last => 0x38,
            ReturnMode::Dual => 0x39,
        }
    }
}

/// The model a product id byte (factory byte 1205) names, if it is one this decoder supports.
pub fn model_of_product_byte(b: u8) -> Option<SensorModel> {
    match b {
        0x21 => Some(SensorModel::Hdl32e),
        0x22 => Some(SensorModel::Vlp16),
        0x28 => Some(SensorModel::Vlp32c),
        _ => None,
    }
}

/// The product id byte of a model.
pub fn product_byte_of(model: SensorModel) -> Option<u8> {
    match model {
        SensorModel::Hdl32e => Some(0x21),
        SensorModel::Vlp16 => Some(0x22),
        SensorModel::Vlp32c => Some(0x28),
        _ => None,
    }
}

/// Why a UDP payload is not a usable data packet (also the [`crate::source::SkipCounts`] reason).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PacketProblem {
    /// Not 1206 bytes.
    WrongLength,
    /// A block does not start with `FF EE`.
    BadBlockFlag,
    /// A block azimuth is 36000 or more.
    AzimuthOutOfRange,
    /// The timestamp is an hour or more.
    TimestampOutOfRange,
    /// The return-mode byte is not 0x37, 0x38, 0x39 (or 0).
    UnknownReturnMode,
}

impl PacketProblem {
    /// The skip-count reason.
    pub fn reason(self) -> &'static str {
        match self {
            PacketProblem::WrongLength => "wrong-length data packet",
            PacketProblem::BadBlockFlag => "bad block flag",
            PacketProblem::AzimuthOutOfRange => "azimuth out of range (>= 36000)",
            PacketProblem::TimestampOutOfRange => "timestamp out of range (>= 1 h)",
            PacketProblem::UnknownReturnMode => "unknown return mode byte",
        }
    }
}

/// A validated data packet: borrowed bytes plus the header fields.
#[derive(Debug, Clone, Copy)]
pub struct DataPacket<'a> {
    /// The 1206 bytes.
    pub bytes: &'a [u8],
    /// Microseconds past the hour of the first firing.
    pub toh_us: u32,
    /// Return mode.
    pub return_mode: ReturnMode,
    /// Product id byte as sent (may lie: the decoder checks it against the packets' timing).
    pub product: u8,
}

impl<'a> DataPacket<'a> {
    /// Validates a payload: length, every block flag and azimuth, timestamp, return mode.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, PacketProblem> {
        if bytes.len() != DATA_PACKET_LEN {
            return Err(PacketProblem::WrongLength);
        }
        for b in 0..BLOCKS {
            let o = b * BLOCK_LEN;
            if u16::from_le_bytes([bytes[o], bytes[o + 1]]) != BLOCK_FLAG {
                return Err(PacketProblem::BadBlockFlag);
            }
            if u16::from_le_bytes([bytes[o + 2], bytes[o + 3]]) >= 36000 {
                return Err(PacketProblem::AzimuthOutOfRange);
            }
        }
        let t = TIMESTAMP_OFFSET;
        let toh_us = u32::from_le_bytes([bytes[t], bytes[t + 1], bytes[t + 2], bytes[t + 3]]);
        if toh_us >= HOUR_US {
            return Err(PacketProblem::TimestampOutOfRange);
        }
        let return_mode =
            ReturnMode::from_byte(bytes[1204]).ok_or(PacketProblem::UnknownReturnMode)?;
        Ok(Self {
            bytes,
            toh_us,
            return_mode,
            product: bytes[1205],
        })
    }

    /// Azimuth of block `b` (< 12), 0.01° units, clockwise.
    #[inline]
    pub fn azimuth_cdeg(&self, b: usize) -> u16 {
        let o = b * BLOCK_LEN + 2;
        u16::from_le_bytes([self.bytes[o], self.bytes[o + 1]])
    }

    /// Raw (distance count, intensity) of channel `c` (< 32) of block `b` (< 12).
    #[inline]
    pub fn channel(&self, b: usize, c: usize) -> (u16, u8) {
        let o = b * BLOCK_LEN + 4 + c * 3;
        (
            u16::from_le_bytes([self.bytes[o], self.bytes[o + 1]]),
            self.bytes[o + 2],
        )
    }
}

/// Firing timing of one model.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    /// Duration of one block's firings (one or two sequences), seconds.
    pub block_s: f64,
    /// Firing sequences per block (2 for the VLP-16).
    pub sequences_per_block: usize,
    /// Time of channel `j` after the block's first firing, seconds.
    pub channel_offset_s: [f64; CHANNELS],
    /// Laser index (into the calibration) of channel `j`.
    pub channel_laser: [usize; CHANNELS],
}

impl Timing {
    /// The timing of `model`, or `None` for models this decoder does not read.
    pub fn of(model: SensorModel) -> Option<Self> {
        let mut off = [0.0; CHANNELS];
        let mut laser = [0usize; CHANNELS];
        let (block_s, seqs) = match model {
            SensorModel::Hdl32e => {
                for j in 0..CHANNELS {
                    off[j] = j as f64 * 1.152e-6;
                    laser[j] = j;
                }
                (46.08e-6, 1)
            }
            SensorModel::Vlp16 => {
                for j in 0..CHANNELS {
                    off[j] = (j / 16) as f64 * 55.296e-6 + (j % 16) as f64 * 2.304e-6;
                    laser[j] = j % 16;
                }
                (2.0 * 55.296e-6, 2)
            }
            SensorModel::Vlp32c => {
                for j in 0..CHANNELS {
                    off[j] = (j / 2) as f64 * 2.304e-6;
                    laser[j] = j;
                }
                (55.296e-6, 1)
            }
            _ => return None,
        };
        Some(Self {
            block_s,
            sequences_per_block: seqs,
            channel_offset_s: off,
            channel_laser: laser,
        })
    }

    /// Time between two packets, seconds: 12 blocks, or 6 block pairs in dual mode.
    pub fn packet_period_s(&self, mode: ReturnMode) -> f64 {
        match mode {
            ReturnMode::Dual => 6.0 * self.block_s,
            _ => 12.0 * self.block_s,
        }
    }

    /// Number of lasers the model has.
    pub fn lasers(&self) -> usize {
        if self.sequences_per_block == 2 {
            16
        } else {
            32
        }
    }
}

/// The absolute time of a packet: its µs past the hour put into the hour nearest `recv_s`. So
/// an hour rollover inside a capture is handled, and times are on the receiver's clock (Unix
/// seconds for a pcap) while their sub-hour part is the sensor's own.
pub fn packet_time_s(toh_us: u32, recv_s: f64) -> f64 {
    let toh_s = toh_us as f64 * 1e-6;
    let hour = ((recv_s - toh_s) / 3600.0).round();
    hour * 3600.0 + toh_s
}

/// µs from timestamp `a` to timestamp `b`, `b` taken to be after `a` modulo the hour.
pub(super) fn toh_diff_us(a: u32, b: u32) -> u32 {
    ((b as u64 + HOUR_US as u64 - a as u64) % HOUR_US as u64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blank_packet() -> Vec<u8> {
        let mut p = vec![0u8; DATA_PACKET_LEN];
        for b in 0..BLOCKS {
            p[b * BLOCK_LEN] = 0xFF;
            p[b * BLOCK_LEN + 1] = 0xEE;
        }
        p[1204] = 0x37;
        p[1205] = 0x21;
        p
    }

    #[test]
    fn validation_names_each_problem() {
        let p = blank_packet();
        assert!(DataPacket::parse(&p).is_ok());
        assert_eq!(
            DataPacket::parse(&p[..1205]).unwrap_err(),
            PacketProblem::WrongLength
        );
        let mut q = p.clone();
        q[500] = 0x00; // block 5 flag
        assert_eq!(
            DataPacket::parse(&q).unwrap_err(),
            PacketProblem::BadBlockFlag
        );
        let mut q = p.clone();
        q[302..304].copy_from_slice(&36000u16.to_le_bytes());
        assert_eq!(
            DataPacket::parse(&q).unwrap_err(),
            PacketProblem::AzimuthOutOfRange
        );
        let mut q = p.clone();
        q[1204] = 0x99;
        assert_eq!(
            DataPacket::parse(&q).unwrap_err(),
            PacketProblem::UnknownReturnMode
        );
    }

    #[test]
    fn timing_matches_the_manuals() {
        let h = Timing::of(SensorModel::Hdl32e).unwrap();
        // 12 × 46.08 µs = 552.96 µs per packet; last laser 31 × 1.152 µs.
        assert!((h.packet_period_s(ReturnMode::Strongest) - 552.96e-6).abs() < 1e-12);
        assert!((h.channel_offset_s[31] - 35.712e-6).abs() < 1e-12);
        let v = Timing::of(SensorModel::Vlp16).unwrap();
        assert!((v.packet_period_s(ReturnMode::Strongest) - 1327.104e-6).abs() < 1e-12);
        assert!((v.channel_offset_s[16] - 55.296e-6).abs() < 1e-12);
        assert_eq!(v.channel_laser[17], 1);
        let c = Timing::of(SensorModel::Vlp32c).unwrap();
        assert!((c.packet_period_s(ReturnMode::Strongest) - 663.552e-6).abs() < 1e-12);
        assert_eq!(c.channel_offset_s[2], c.channel_offset_s[3]);
    }
}
