//! Encoding: scans (points with ring, azimuth, range, intensity) in, HDL-32E strongest-return
//! data packets out, so simulated scenes can be replayed through the real decoding path.
//!
//! The scans are taken as consecutive revolutions at `rate_hz`. Each revolution has
//! `N = round(1 / (rate_hz × 46.08 µs))` firing columns at evenly spaced azimuths; a point goes
//! to the column whose decoded azimuth for its laser (block azimuth plus the laser's share of the
//! block step, as the decoder interpolates) is nearest its own, and to the channel of its ring.
//! Distances are quantised to 2 mm. A point that finds its slot taken (two points on one ray), a
//! zero range or a range beyond 131 m is dropped and counted. Decoded points then agree with the
//! input within 1 mm of range (plus float rounding) and half a column step of azimuth (0.083° at
//! 10 Hz) plus the 0.01° packet resolution.

use super::calibration::Calibration;
use super::packet::{ReturnMode, Timing, BLOCKS, BLOCK_LEN, CHANNELS, DATA_PACKET_LEN, HOUR_US};
use crate::error::{Error, Result};
use crate::types::{Scan, SensorModel};

/// One encoded data packet.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedPacket {
    /// Time of the packet's first firing, seconds (the pcap record time).
    pub time_s: f64,
    /// The 1206-byte payload.
    pub bytes: Vec<u8>,
}

/// Packets plus what could not be encoded.
#[derive(Debug, Clone, Default)]
pub struct Encoded {
    /// Data packets in time order.
    pub packets: Vec<EncodedPacket>,
    /// Points dropped (slot taken, zero or too long range, ring out of range).
    pub dropped: u64,
}

/// Encodes `scans` as HDL-32E packets at a rotation rate of `rate_hz` (5–20 Hz). The first
/// packet's time is the first scan's timestamp.
pub fn encode_hdl32e(scans: &[Scan], rate_hz: f64) -> Result<Encoded> {
    if !(5.0..=20.0).contains(&rate_hz) {
        return Err(Error::invalid(
            "rotation rate",
            format!("{rate_hz} Hz is outside the HDL-32E's 5–20 Hz"),
        ));
    }
    let timing = Timing::of(SensorModel::Hdl32e).expect("HDL-32E timing");
    let calib = Calibration::builtin(SensorModel::Hdl32e)?;
    let mut channel_of_ring = [0usize; CHANNELS];
    for (ch, l) in calib.lasers.iter().enumerate() {
        channel_of_ring[l.ring as usize] = ch;
    }
    let n_cols = (1.0 / (rate_hz * timing.block_s)).round() as usize;
    let step = 36000.0 / n_cols as f64;
    let col_az = |k: usize| ((k as f64 * step).round() as u32 % 36000) as u16;
    let mut out = Encoded::default();
    let Some(first) = scans.first() else {
        return Ok(out);
    };
    let t_first = first.timestamp_s;
    // grid[col][channel] = (distance count, intensity); 0 = no return.
    let mut grid = vec![[(0u16, 0u8); CHANNELS]; n_cols];
    let mut global_col = 0usize;
    let mut packet = vec![0u8; DATA_PACKET_LEN];
    let mut in_packet = 0usize;
    let mut packet_t = 0.0;
    for scan in scans {
        for g in grid.iter_mut() {
            *g = [(0, 0); CHANNELS];
        }
        for p in &scan.points {
            let ring = p.ring as usize;
            let count = (p.range_m as f64 / calib.distance_resolution_m).round();
            if ring >= CHANNELS || !(1.0..=65535.0).contains(&count) {
                out.dropped += 1;
                continue;
            }
            let ch = channel_of_ring[ring];
            let frac = timing.channel_offset_s[ch] / timing.block_s;
            // clockwise sensor azimuth, centidegrees
            let native = ((std::f64::consts::TAU - p.azimuth_rad as f64).to_degrees() * 100.0)
                .rem_euclid(36000.0);
            let k = ((native / step - frac).round() as i64).rem_euclid(n_cols as i64) as usize;
            let slot = &mut grid[k][ch];
            if slot.0 != 0 {
                out.dropped += 1;
                continue;
            }
            *slot = (count as u16, p.intensity.clamp(0.0, 255.0).round() as u8);
        }
        for (k, col) in grid.iter().enumerate() {
            if in_packet == 0 {
                packet_t = t_first + global_col as f64 * timing.block_s;
            }
            let o = in_packet * BLOCK_LEN;
            packet[o] = 0xFF;
            packet[o + 1] = 0xEE;
            packet[o + 2..o + 4].copy_from_slice(&col_az(k).to_le_bytes());
            for (ch, &(d, i)) in col.iter().enumerate() {
                let c = o + 4 + ch * 3;
                packet[c..c + 2].copy_from_slice(&d.to_le_bytes());
                packet[c + 2] = i;
            }
            in_packet += 1;
            global_col += 1;
            if in_packet == BLOCKS {
                finish_packet(&mut packet, packet_t);
                out.packets.push(EncodedPacket {
                    time_s: packet_t,
                    bytes: packet.clone(),
                });
                in_packet = 0;
            }
        }
    }
    // Complete the last packet with empty columns that keep the rotation going.
    if in_packet > 0 {
        let mut k = global_col % n_cols;
        while in_packet < BLOCKS {
            let o = in_packet * BLOCK_LEN;
            packet[o] = 0xFF;
            packet[o + 1] = 0xEE;
            packet[o + 2..o + 4].copy_from_slice(&col_az(k).to_le_bytes());
            packet[o + 4..o + BLOCK_LEN].fill(0);
            in_packet += 1;
            k = (k + 1) % n_cols;
        }
        finish_packet(&mut packet, packet_t);
        out.packets.push(EncodedPacket {
            time_s: packet_t,
            bytes: packet,
        });
    }
    Ok(out)
}

fn finish_packet(packet: &mut [u8], t: f64) {
    let toh = ((t.rem_euclid(3600.0) * 1e6).round() as u64 % HOUR_US as u64) as u32;
    packet[1200..1204].copy_from_slice(&toh.to_le_bytes());
    packet[1204] = ReturnMode::Strongest.to_byte();
    packet[1205] = 0x21;
}
