//! The reference decoder: what decoding a Velodyne data packet means, one return at a time.
//!
//! In: a validated data packet ([`DataPacket`]) with the time it was received, and the sensor's
//! calibration and firing timing. Out: its returns as [`Point`]s in the sensor frame, with ring,
//! azimuth and firing time, handed one firing sequence at a time to a [`Sink`] (which says from
//! what time on the points' times count: the start of the scan they go into).
//!
//! Decoding, for every column of the packet (a block, or in dual mode a pair of blocks with the
//! same azimuth) and every firing sequence in it (two per block on the VLP-16, else one):
//! - **Time.** The packet's time is its µs past the hour put into the hour nearest the receive
//!   time ([`packet_time_s`]); a column fires `block_s` after the one before, and a channel
//!   `channel_offset_s[j]` after its column ([`Timing`]).
//! - **Azimuth.** A channel's azimuth is the column's azimuth advanced by the fraction of the
//!   step to the next column (the step before it for the last column, and the step before that
//!   again for a jump of more than 5°, which is corruption, not rotation) that had passed when
//!   it fired, on the sensor's 0.01° grid. The laser's rotation correction turns it into the
//!   ray's direction, counter-clockwise from +x.
//! - **Returns.** A distance count of 0 is no return. In dual mode the odd block holds the
//!   strongest return, which is dropped where it is the last return again (same distance and
//!   intensity). A return's range is the count times the resolution plus the laser's distance
//!   correction; the vertical angle and the vertical and horizontal offsets of the calibration
//!   place it in x, y, z.
//!
//! All arithmetic is f32 on f32 constants (`Channel`), in the order written here; the kernels
//! (`kernel/`) compute exactly these values with SIMD and tricks, and the tests
//! (`tests/velodyne_kernels.rs`) and the fuzz targets check them against this decoder bit for
//! bit, with [`first_difference`]. It is always compiled, not test-only, so that the fuzz crate
//! and the integration tests reach it through the ordinary library
//! ([`KernelChoice::Reference`](super::KernelChoice::Reference)) and it doubles as the
//! documentation of the format.

use super::calibration::Calibration;
use super::packet::{packet_time_s, DataPacket, ReturnMode, Timing, BLOCKS, CHANNELS};
use crate::error::{Error, Result};
use crate::types::{Point, Scan, SensorModel};

/// Where the reference decoder puts what it decodes.
pub trait Sink {
    /// A firing sequence starts, at the sensor azimuth `azimuth_cdeg` (0.01°, clockwise from
    /// forward, as in the packet) and the absolute time `time_s`. Returns the time its points'
    /// `time_offset_s` count from (the start of the scan they belong to).
    fn sequence(&mut self, azimuth_cdeg: u32, time_s: f64) -> f64;
    /// A return of the sequence last started.
    fn point(&mut self, point: Point);
}

/// The constants of one channel (a laser at its place in the firing order), in f32.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Channel {
    /// Fraction of the column's duration at which the channel fires.
    pub(super) frac: f32,
    /// Firing time after the column's start, seconds.
    pub(super) offset_s: f32,
    pub(super) cos_rot: f32,
    pub(super) sin_rot: f32,
    pub(super) rot_rad: f32,
    pub(super) sin_vert: f32,
    pub(super) cos_vert: f32,
    pub(super) vert_offset_m: f32,
    pub(super) horiz_offset_m: f32,
    pub(super) dist_correction_m: f32,
    pub(super) ring: u16,
}

/// Decodes data packets of one model and calibration, a return at a time.
#[derive(Debug, Clone)]
pub struct ReferenceDecoder {
    timing: Timing,
    /// Metres per distance count.
    res: f32,
    chan: [Channel; CHANNELS],
}

impl ReferenceDecoder {
    /// The decoder of `model`'s packets with `calibration` (which must have the model's lasers).
    pub fn new(model: SensorModel, calibration: &Calibration) -> Result<Self> {
        let timing = Timing::of(model).ok_or_else(|| {
            Error::invalid(
                "velodyne model",
                format!("{model} packets are not supported (hdl32e, vlp16, vlp32c)"),
            )
        })?;
        if calibration.num_lasers() != timing.lasers() {
            return Err(Error::invalid(
                "velodyne calibration",
                format!(
                    "calibration has {} lasers but a {model} has {}",
                    calibration.num_lasers(),
                    timing.lasers()
                ),
            ));
        }
        let mut chan = [Channel::default(); CHANNELS];
        for (j, c) in chan.iter_mut().enumerate() {
            let l = &calibration.lasers[timing.channel_laser[j]];
            *c = Channel {
                frac: (timing.channel_offset_s[j] / timing.block_s) as f32,
                offset_s: timing.channel_offset_s[j] as f32,
                cos_rot: l.rot_rad.cos() as f32,
                sin_rot: l.rot_rad.sin() as f32,
                rot_rad: l.rot_rad as f32,
                sin_vert: l.sin_vert as f32,
                cos_vert: l.cos_vert as f32,
                vert_offset_m: l.vert_offset_m as f32,
                horiz_offset_m: l.horiz_offset_m as f32,
                dist_correction_m: l.dist_correction_m as f32,
                ring: l.ring,
            };
        }
        Ok(Self {
            timing,
            res: calibration.distance_resolution_m as f32,
            chan,
        })
    }

    /// The firing timing of the model.
    pub fn timing(&self) -> &Timing {
        &self.timing
    }

    /// Metres per distance count.
    pub(super) fn distance_resolution_m(&self) -> f32 {
        self.res
    }

    /// The channel constants, by channel.
    pub(super) fn channels(&self) -> &[Channel; CHANNELS] {
        &self.chan
    }

    /// The points of one packet, timed from the packet's own time (which is returned with
    /// them): decoding without scans.
    pub fn packet_points(&self, pkt: &DataPacket, recv_s: f64) -> (f64, Vec<Point>) {
        struct FromPacket {
            t0: f64,
            points: Vec<Point>,
        }
        impl Sink for FromPacket {
            fn sequence(&mut self, _azimuth_cdeg: u32, _time_s: f64) -> f64 {
                self.t0
            }
            fn point(&mut self, point: Point) {
                self.points.push(point);
            }
        }
        let mut sink = FromPacket {
            t0: packet_time_s(pkt.toh_us, recv_s),
            points: Vec::new(),
        };
        self.decode_packet(pkt, recv_s, &mut sink);
        (sink.t0, sink.points)
    }

    /// Decodes one packet received at `recv_s` into `sink` (see the module docs).
    pub fn decode_packet(&self, pkt: &DataPacket, recv_s: f64, sink: &mut impl Sink) {
        let t0 = packet_time_s(pkt.toh_us, recv_s);
        let dual = pkt.return_mode == ReturnMode::Dual;
        let stride = if dual { 2 } else { 1 };
        let columns = BLOCKS / stride;
        let seqs = self.timing.sequences_per_block;
        let per_seq = CHANNELS / seqs;
        let cdeg_to_rad = (0.01f64).to_radians() as f32;
        let mut prev_step = 0f32;
        for col in 0..columns {
            let b = col * stride;
            let a = pkt.azimuth_cdeg(b) as i32;
            let mut step = if col + 1 < columns {
                (pkt.azimuth_cdeg(b + stride) as i32 - a).rem_euclid(36000) as f32
            } else {
                prev_step
            };
            if step > 500.0 {
                step = prev_step;
            }
            prev_step = step;
            let col_t = t0 + col as f64 * self.timing.block_s;
            for seq in 0..seqs {
                let seq_az =
                    (a + (step * seq as f32 / seqs as f32).round() as i32).rem_euclid(36000) as u32;
                let start = sink.sequence(
                    seq_az,
                    col_t + seq as f64 * self.timing.block_s / seqs as f64,
                );
                let base_dt = (col_t - start) as f32;
                for j in seq * per_seq..(seq + 1) * per_seq {
                    let ch = &self.chan[j];
                    // Rounded half up by truncating x + 0.5 (x ≥ 0), not with f32::round: the
                    // two differ just below a half, and this is the rounding the kernels use.
                    let az = (a as f32 + step * ch.frac + 0.5) as u32 % 36000;
                    let rad = (az as f64 * 0.01).to_radians();
                    let (c, s) = (rad.cos() as f32, rad.sin() as f32);
                    // cos/sin of (azimuth − rotation correction)
                    let cw = c * ch.cos_rot + s * ch.sin_rot;
                    let sw = s * ch.cos_rot - c * ch.sin_rot;
                    // clockwise sensor azimuth to counter-clockwise ray direction, in [0, 2π)
                    let mut azimuth_rad = ch.rot_rad - az as f32 * cdeg_to_rad;
                    if azimuth_rad < 0.0 {
                        azimuth_rad += std::f32::consts::TAU;
                    }
                    if azimuth_rad >= std::f32::consts::TAU {
                        azimuth_rad -= std::f32::consts::TAU;
                    }
                    let time = base_dt + ch.offset_s;
                    for r in 0..stride {
                        let (d, intensity) = pkt.channel(b + r, j);
                        if d == 0 || (r == 1 && pkt.channel(b, j) == (d, intensity)) {
                            continue;
                        }
                        let range = d as f32 * self.res + ch.dist_correction_m;
                        let xy = range * ch.cos_vert - ch.vert_offset_m * ch.sin_vert;
                        sink.point(Point {
                            x: xy * cw + ch.horiz_offset_m * sw,
                            y: -xy * sw + ch.horiz_offset_m * cw,
                            z: range * ch.sin_vert + ch.vert_offset_m * ch.cos_vert,
                            intensity: intensity as f32,
                            ring: ch.ring,
                            azimuth_rad,
                            range_m: range,
                            time_offset_s: time,
                        });
                    }
                }
            }
        }
    }
}

/// Where two decodings of the same packets differ, or `None` if they agree bit for bit: scan
/// count, each scan's time, sensor and partial flag, and every field of every point. The
/// kernels' check against the reference decoder (tests and fuzz targets).
pub fn first_difference(decoded: &[Scan], reference: &[Scan]) -> Option<String> {
    if decoded.len() != reference.len() {
        return Some(format!(
            "{} scans, the reference has {}",
            decoded.len(),
            reference.len()
        ));
    }
    for (i, (f, s)) in decoded.iter().zip(reference).enumerate() {
        if f.timestamp_s.to_bits() != s.timestamp_s.to_bits()
            || (f.partial, f.sensor) != (s.partial, s.sensor)
        {
            return Some(format!(
                "scan {i}: time {} partial {} sensor {}, the reference's {} {} {}",
                f.timestamp_s, f.partial, f.sensor, s.timestamp_s, s.partial, s.sensor
            ));
        }
        if f.points.len() != s.points.len() {
            return Some(format!(
                "scan {i}: {} points, the reference's has {}",
                f.points.len(),
                s.points.len()
            ));
        }
        for (k, (a, b)) in f.points.iter().zip(&s.points).enumerate() {
            if bits(a) != bits(b) {
                return Some(format!("scan {i} point {k}: {a:?}, the reference's {b:?}"));
            }
        }
    }
    None
}

/// Every field of a point as its bits (so -0.0 ≠ 0.0 and NaNs compare).
fn bits(p: &Point) -> [u32; 8] {
    [
        p.x.to_bits(),
        p.y.to_bits(),
        p.z.to_bits(),
        p.intensity.to_bits(),
        p.ring as u32,
        p.azimuth_rad.to_bits(),
        p.range_m.to_bits(),
        p.time_offset_s.to_bits(),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor::velodyne::packet::{product_byte_of, BLOCK_LEN, DATA_PACKET_LEN};

    /// An HDL-32E packet whose blocks all point at 90° (sensor convention: to the right), with
    /// distance 500 (1 m) on every channel except channel 5 (no return), at 1000 µs past the
    /// hour.
    fn packet() -> Vec<u8> {
        let mut p = vec![0u8; DATA_PACKET_LEN];
        for b in 0..BLOCKS {
            let o = b * BLOCK_LEN;
            p[o..o + 4].copy_from_slice(&[0xFF, 0xEE, 0x28, 0x23]); // 9000 = 0x2328
            for j in 0..CHANNELS {
                let d: u16 = if j == 5 { 0 } else { 500 };
                p[o + 4 + 3 * j..o + 6 + 3 * j].copy_from_slice(&d.to_le_bytes());
                p[o + 6 + 3 * j] = j as u8;
            }
        }
        p[1200..1204].copy_from_slice(&1000u32.to_le_bytes());
        p[1204] = ReturnMode::Strongest.to_byte();
        p[1205] = product_byte_of(SensorModel::Hdl32e).unwrap();
        p
    }

    #[test]
    fn a_packet_decodes_to_rays_rings_and_firing_times() {
        let calib = Calibration::builtin(SensorModel::Hdl32e).unwrap();
        let dec = ReferenceDecoder::new(SensorModel::Hdl32e, &calib).unwrap();
        let bytes = packet();
        let pkt = DataPacket::parse(&bytes).unwrap();
        // received 2 h and a bit later: the packet belongs to the hour nearest its receipt
        let (t0, points) = dec.packet_points(&pkt, 7200.2);
        assert!((t0 - 7200.001).abs() < 1e-9, "{t0}");
        assert_eq!(points.len(), BLOCKS * (CHANNELS - 1));
        for (i, p) in points.iter().enumerate() {
            let (b, k) = (i / (CHANNELS - 1), i % (CHANNELS - 1));
            let j = if k < 5 { k } else { k + 1 };
            let laser = &calib.lasers[j];
            assert_eq!(p.intensity, j as f32);
            assert_eq!(p.ring, laser.ring);
            assert!((p.range_m - 1.0).abs() < 1e-6);
            // 90° clockwise is 270° counter-clockwise: the ray points along −y
            assert!((p.azimuth_rad - 1.5 * std::f32::consts::PI).abs() < 1e-6);
            assert!(p.x.abs() < 1e-6 && p.y < 0.0);
            assert!((p.z - laser.vert_rad.sin() as f32).abs() < 1e-6);
            let t = b as f64 * 46.08e-6 + j as f64 * 1.152e-6;
            assert!((p.time_offset_s as f64 - t).abs() < 1e-9, "{i}");
        }
    }

    #[test]
    fn a_calibration_of_another_model_is_refused() {
        let calib = Calibration::builtin(SensorModel::Vlp16).unwrap();
        let err = ReferenceDecoder::new(SensorModel::Hdl32e, &calib).unwrap_err();
        assert!(err.to_string().contains("16 lasers"), "{err}");
    }
}
