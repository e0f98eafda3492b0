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

/// Encodes `scans` as HDL-32E packets at a rotation rate of `rate_hz` (5–20 Hz), all in
/// memory. The first packet's time is the first scan's timestamp. For long runs use
/// [`Hdl32eEncoder`], which hands each packet on as soon as it is complete.
pub fn encode_hdl32e(scans: &[Scan], rate_hz: f64) -> Result<Encoded> {
    let mut enc = Hdl32eEncoder::new(rate_hz)?;
    let mut packets = Vec::new();
    let mut keep = |time_s: f64, bytes: &[u8]| -> Result<()> {
        packets.push(EncodedPacket {
            time_s,
            bytes: bytes.to_vec(),
        });
        Ok(())
    };
    for scan in scans {
        enc.push_scan(scan, &mut keep)?;
    }
    let dropped = enc.finish(&mut keep)?;
    Ok(Encoded { packets, dropped })
}

/// Streaming HDL-32E encoder: one scan in at a time, each 1206-byte packet out (with the time
/// of its first firing, seconds) as soon as its twelve columns are filled. Memory is one
/// revolution's firing grid, whatever the length of the run. Scans are taken as consecutive
/// revolutions; the first packet's time is the first scan's timestamp.
#[derive(Debug)]
pub struct Hdl32eEncoder {
    timing: Timing,
    distance_resolution_m: f64,
    channel_of_ring: [usize; CHANNELS],
    n_cols: usize,
    step: f64,
    /// grid[col][channel] = (distance count, intensity); 0 = no return.
    grid: Vec<[(u16, u8); CHANNELS]>,
    t_first: Option<f64>,
    global_col: usize,
    packet: Vec<u8>,
    in_packet: usize,
    packet_t: f64,
    dropped: u64,
}

impl Hdl32eEncoder {
    /// An encoder for a rotation rate of `rate_hz` (5–20 Hz).
    pub fn new(rate_hz: f64) -> Result<Self> {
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
        Ok(Self {
            distance_resolution_m: calib.distance_resolution_m,
            channel_of_ring,
            n_cols,
            step: 36000.0 / n_cols as f64,
            grid: vec![[(0u16, 0u8); CHANNELS]; n_cols],
            t_first: None,
            global_col: 0,
            packet: vec![0u8; DATA_PACKET_LEN],
            in_packet: 0,
            packet_t: 0.0,
            dropped: 0,
            timing,
        })
    }

    /// Points dropped so far (slot taken, zero or too long range, ring out of range).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    fn col_az(&self, k: usize) -> u16 {
        ((k as f64 * self.step).round() as u32 % 36000) as u16
    }

    /// Encodes one revolution; `emit(time_s, bytes)` receives every packet completed by it.
    pub fn push_scan(
        &mut self,
        scan: &Scan,
        emit: &mut dyn FnMut(f64, &[u8]) -> Result<()>,
    ) -> Result<()> {
        let t_first = *self.t_first.get_or_insert(scan.timestamp_s);
        for g in self.grid.iter_mut() {
            *g = [(0, 0); CHANNELS];
        }
        let n_cols = self.n_cols;
        for p in &scan.points {
            let ring = p.ring as usize;
            let count = (p.range_m as f64 / self.distance_resolution_m).round();
            if ring >= CHANNELS || !(1.0..=65535.0).contains(&count) {
                self.dropped += 1;
                continue;
            }
            let ch = self.channel_of_ring[ring];
            let frac = self.timing.channel_offset_s[ch] / self.timing.block_s;
            // clockwise sensor azimuth, centidegrees
            let native = ((std::f64::consts::TAU - p.azimuth_rad as f64).to_degrees() * 100.0)
                .rem_euclid(36000.0);
            let k = ((native / self.step - frac).round() as i64).rem_euclid(n_cols as i64) as usize;
            let slot = &mut self.grid[k][ch];
            if slot.0 != 0 {
                self.dropped += 1;
                continue;
            }
            *slot = (count as u16, p.intensity.clamp(0.0, 255.0).round() as u8);
        }
        for k in 0..n_cols {
            if self.in_packet == 0 {
                self.packet_t = t_first + self.global_col as f64 * self.timing.block_s;
            }
            let az = self.col_az(k);
            let o = self.in_packet * BLOCK_LEN;
            self.packet[o] = 0xFF;
            self.packet[o + 1] = 0xEE;
            self.packet[o + 2..o + 4].copy_from_slice(&az.to_le_bytes());
            for (ch, &(d, i)) in self.grid[k].iter().enumerate() {
                let c = o + 4 + ch * 3;
                self.packet[c..c + 2].copy_from_slice(&d.to_le_bytes());
                self.packet[c + 2] = i;
            }
            self.in_packet += 1;
            self.global_col += 1;
            if self.in_packet == BLOCKS {
                finish_packet(&mut self.packet, self.packet_t);
                emit(self.packet_t, &self.packet)?;
                self.in_packet = 0;
            }
        }
        Ok(())
    }

    /// Completes the last packet with empty columns that keep the rotation going, emits it,
    /// and returns the number of points dropped over the run.
    pub fn finish(mut self, emit: &mut dyn FnMut(f64, &[u8]) -> Result<()>) -> Result<u64> {
        if self.in_packet > 0 {
            let mut k = self.global_col % self.n_cols;
            while self.in_packet < BLOCKS {
                let az = self.col_az(k);
                let o = self.in_packet * BLOCK_LEN;
                self.packet[o] = 0xFF;
                self.packet[o + 1] = 0xEE;
                self.packet[o + 2..o + 4].copy_from_slice(&az.to_le_bytes());
                self.packet[o + 4..o + BLOCK_LEN].fill(0);
                self.in_packet += 1;
                k = (k + 1) % self.n_cols;
            }
            finish_packet(&mut self.packet, self.packet_t);
            emit(self.packet_t, &self.packet)?;
        }
        Ok(self.dropped)
    }
}

fn finish_packet(packet: &mut [u8], t: f64) {
    let toh = ((t.rem_euclid(3600.0) * 1e6).round() as u64 % HOUR_US as u64) as u32;
    packet[1200..1204].copy_from_slice(&toh.to_le_bytes());
    packet[1204] = ReturnMode::Strongest.to_byte();
    packet[1205] = 0x21;
}
