//! Frame assembly: Velodyne data packets in, whole revolutions ([`Scan`]s) out.
//!
//! In: UDP payloads with the time they were received or recorded (seconds, any clock that is
//! within half an hour of the sensor's). Out: scans in the sensor frame whose points carry ring,
//! azimuth and the time of their firing, plus counted skips and warnings.
//!
//! - **Time.** A packet's timestamp counts µs past the hour. Its hour is taken from the receive
//!   time: the whole hour that puts the packet closest to it. So an hour rollover inside a
//!   capture is handled, and scan times are absolute (Unix seconds for a pcap) while their
//!   sub-hour part is the sensor's own clock. A point's time is the packet time plus the block
//!   and laser offsets of [`Timing`].
//! - **Azimuth.** Each laser's azimuth is interpolated between its block's azimuth and the next
//!   block's (in dual mode, the next block pair); the last block of a packet uses the step before
//!   it. Azimuths are rounded to the sensor's 0.01° grid for a sin/cos table.
//! - **Cut.** A scan ends where the azimuth (per firing sequence) wraps past the cut angle. The
//!   first scan of a stream is partial unless it starts within 1° after the cut; the last one,
//!   flushed by [`ScanAssembler::finish`], is partial; a scan that spans a gap of more than a
//!   second is ended there and flagged partial.
//! - **Model check.** The first [`PROBE_PACKETS`] packets are held until the model is decided:
//!   the product byte (or the configured model) is checked against the packet period and the
//!   block azimuth progression, which differ between models (VLP-16: 1327 µs per packet and two
//!   firings per block; HDL-32E: 553 µs). With [`ModelChoice::Auto`] a contradiction is an error;
//!   with [`ModelChoice::Fixed`] it is a warning and the configured model is used.
//! - **Loss.** A timestamp gap of more than 1.5 packet periods counts the missing packets under
//!   `"lost packet (timestamp gap)"`; loss is never fatal.

use std::collections::VecDeque;
use std::sync::OnceLock;

use super::calibration::Calibration;
use super::packet::{
    model_of_product_byte, DataPacket, ReturnMode, Timing, BLOCKS, CHANNELS, HOUR_US,
};
use crate::error::{Error, Result};
use crate::sensor::SkipCounts;
use crate::types::{Point, Scan, SensorModel};

/// Packets held back to decide the model.
pub const PROBE_PACKETS: usize = 8;

/// Skip reason for packets missing from the timestamp sequence.
pub const LOST_REASON: &str = "lost packet (timestamp gap)";

/// How the sensor model is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelChoice {
    /// From the product byte, checked against the data; a contradiction is an error.
    Auto,
    /// This model; a contradicting product byte or timing gives a warning.
    Fixed(SensorModel),
}

/// Decoder settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeOptions {
    /// Model selection.
    pub model: ModelChoice,
    /// Calibration; `None` = the model's built-in table.
    pub calibration: Option<Calibration>,
    /// Where a scan ends, degrees in the sensor's own azimuth (clockwise from forward, 0–360).
    pub cut_azimuth_deg: f64,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            model: ModelChoice::Auto,
            calibration: None,
            cut_azimuth_deg: 0.0,
        }
    }
}

struct Decoder {
    model: SensorModel,
    timing: Timing,
    calib: Calibration,
    /// Everything the hot loop needs per channel, precomputed once.
    chan: [Channel; CHANNELS],
}

/// Per-channel constants (f32) for the decoding loop.
#[derive(Debug, Clone, Copy, Default)]
struct Channel {
    /// Fraction of the block duration at which the channel fires.
    frac: f32,
    /// Firing time after the block's start, seconds.
    offset_s: f32,
    cos_rot: f32,
    sin_rot: f32,
    rot_rad: f32,
    sin_vert: f32,
    cos_vert: f32,
    vert_offset_m: f32,
    horiz_offset_m: f32,
    dist_correction_m: f32,
    ring: u16,
}

#[derive(Default)]
struct Building {
    points: Vec<Point>,
    start_s: Option<f64>,
    started_at_cut: bool,
    last_rel: Option<u32>,
    spans_gap: bool,
}

/// Turns a stream of data packets into scans. See the module docs.
pub struct ScanAssembler {
    options: DecodeOptions,
    cut_cdeg: u32,
    decoder: Option<Decoder>,
    /// The model being decoded, kept while `decoder` is taken out during a packet, so a scan
    /// flushed mid-packet is labelled with it and not with the default.
    decoding_model: Option<SensorModel>,
    pending: Vec<(f64, Vec<u8>)>,
    current: Building,
    ready: VecDeque<Scan>,
    skipped: SkipCounts,
    warnings: Vec<String>,
    last_toh: Option<u32>,
    last_capacity: usize,
    lost: u64,
    first_scan: bool,
}

fn trig_table() -> &'static [(f32, f32)] {
    static TABLE: OnceLock<Vec<(f32, f32)>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..36000)
            .map(|i| {
                let a = (i as f64 * 0.01).to_radians();
                (a.cos() as f32, a.sin() as f32)
            })
            .collect()
    })
}

/// The absolute time of a packet: its µs past the hour put into the hour nearest `recv_s`.
pub fn packet_time_s(toh_us: u32, recv_s: f64) -> f64 {
    let toh_s = toh_us as f64 * 1e-6;
    let hour = ((recv_s - toh_s) / 3600.0).round();
    hour * 3600.0 + toh_s
}

fn toh_diff_us(a: u32, b: u32) -> u32 {
    // b after a, modulo the hour
    ((b as u64 + HOUR_US as u64 - a as u64) % HOUR_US as u64) as u32
}

const CANDIDATES: [SensorModel; 3] = [SensorModel::Hdl32e, SensorModel::Vlp16, SensorModel::Vlp32c];

/// What the first packets say about the model.
struct Evidence {
    period_s: Option<f64>,
    /// Rotation rate measured from azimuth advance between packets over time, Hz.
    rate_hz: Option<f64>,
    /// Mean azimuth step between consecutive columns inside a packet, degrees.
    block_step_deg: Option<f64>,
    mode: ReturnMode,
}

impl Evidence {
    fn gather(pending: &[(f64, Vec<u8>)]) -> Self {
        let pk: Vec<DataPacket> = pending
            .iter()
            .filter_map(|(_, b)| DataPacket::parse(b).ok())
            .collect();
        let mode = pk
            .first()
            .map(|p| p.return_mode)
            .unwrap_or(ReturnMode::Strongest);
        let stride = if mode == ReturnMode::Dual { 2 } else { 1 };
        let mut period_us: Option<u32> = None;
        let mut rates = Vec::new();
        for w in pk.windows(2) {
            let dt = toh_diff_us(w[0].toh_us, w[1].toh_us);
            if dt == 0 || dt > 100_000 {
                continue;
            }
            period_us = Some(period_us.map_or(dt, |p| p.min(dt)));
            let da = (w[1].azimuth_cdeg(0) as i64 - w[0].azimuth_cdeg(0) as i64).rem_euclid(36000);
            rates.push(da as f64 / 100.0 / 360.0 / (dt as f64 * 1e-6));
        }
        let mut steps = Vec::new();
        for p in &pk {
            let mut b = 0;
            while b + stride < BLOCKS {
                let d = (p.azimuth_cdeg(b + stride) as i64 - p.azimuth_cdeg(b) as i64)
                    .rem_euclid(36000);
                if d < 1000 {
                    steps.push(d as f64 / 100.0);
                }
                b += stride;
            }
        }
        let median = |v: &mut Vec<f64>| -> Option<f64> {
            if v.is_empty() {
                return None;
            }
            v.sort_by(f64::total_cmp);
            Some(v[v.len() / 2])
        };
        Self {
            period_s: period_us.map(|p| p as f64 * 1e-6),
            rate_hz: median(&mut rates),
            block_step_deg: median(&mut steps),
            mode,
        }
    }

    /// `None` if the data fit `model`, else why not.
    fn contradiction(&self, model: SensorModel) -> Option<String> {
        let t = Timing::of(model)?;
        let mut why = Vec::new();
        if let Some(p) = self.period_s {
            let expect = t.packet_period_s(self.mode);
            if (p / expect - 1.0).abs() > 0.03 {
                why.push(format!(
                    "packets arrive every {:.1} µs, a {model} sends one every {:.1} µs",
                    p * 1e6,
                    expect * 1e6
                ));
            }
        }
        if let (Some(rate), Some(step)) = (self.rate_hz, self.block_step_deg) {
            // Rotation rate the in-packet azimuth progression implies for this model.
            let implied = step / 360.0 / t.block_s;
            if rate > 0.0 && (implied / rate - 1.0).abs() > 0.25 {
                why.push(format!(
                    "blocks advance {step:.2}° each, which for a {model} means {implied:.1} Hz, \
                     but azimuth over time says {rate:.1} Hz"
                ));
            }
        }
        if why.is_empty() {
            None
        } else {
            Some(why.join("; "))
        }
    }

    fn fitting_model(&self) -> Option<SensorModel> {
        self.period_s?;
        let fits: Vec<SensorModel> = CANDIDATES
            .iter()
            .copied()
            .filter(|&m| self.contradiction(m).is_none())
            .collect();
        (fits.len() == 1).then(|| fits[0])
    }
}

impl ScanAssembler {
    /// A new assembler.
    pub fn new(options: DecodeOptions) -> Self {
        let cut = options.cut_azimuth_deg.rem_euclid(360.0);
        let cut_cdeg = ((cut * 100.0).round() as u32) % 36000;
        Self {
            options,
            cut_cdeg,
            decoder: None,
            decoding_model: None,
            pending: Vec::new(),
            current: Building::default(),
            ready: VecDeque::new(),
            skipped: SkipCounts::default(),
            warnings: Vec::new(),
            last_toh: None,
            last_capacity: 0,
            lost: 0,
            first_scan: true,
        }
    }

    /// The decided model, once known.
    pub fn model(&self) -> Option<SensorModel> {
        self.decoder.as_ref().map(|d| d.model)
    }

    /// Skips so far.
    pub fn skipped(&self) -> &SkipCounts {
        &self.skipped
    }

    /// Counts a skip from outside (the capture reader's own reasons).
    pub fn skip(&mut self, reason: &str) {
        self.skipped.add(reason);
    }

    /// Warnings so far (for example a product byte that contradicts the configured model).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Packets found missing from the timestamp sequence.
    pub fn lost_packets(&self) -> u64 {
        self.lost
    }

    /// The next finished scan.
    pub fn pop_scan(&mut self) -> Option<Scan> {
        self.ready.pop_front()
    }

    /// Feeds one UDP payload received at `recv_s`. Malformed packets are counted; the only error
    /// is a model that cannot be decided or that the data contradict (see the module docs).
    pub fn push_packet(&mut self, recv_s: f64, payload: &[u8]) -> Result<()> {
        let pkt = match DataPacket::parse(payload) {
            Ok(p) => p,
            Err(problem) => {
                self.skipped.add(problem.reason());
                return Ok(());
            }
        };
        if self.decoder.is_none() {
            self.pending.push((recv_s, payload.to_vec()));
            if self.pending.len() >= PROBE_PACKETS {
                self.decide()?;
            }
            return Ok(());
        }
        self.decode(&pkt, recv_s);
        Ok(())
    }

    /// Ends the stream: decides the model if still open and flushes the last scan (partial).
    pub fn finish(&mut self) -> Result<()> {
        if self.decoder.is_none() && !self.pending.is_empty() {
            self.decide()?;
        }
        self.flush(false);
        Ok(())
    }

    fn decide(&mut self) -> Result<()> {
        let ev = Evidence::gather(&self.pending);
        let product = self.pending.first().map(|(_, b)| b[1205]).unwrap_or(0);
        let named = model_of_product_byte(product);
        let model = match self.options.model {
            ModelChoice::Fixed(m) => {
                if Timing::of(m).is_none() {
                    return Err(Error::invalid(
                        "velodyne model",
                        format!("{m} packets are not supported (hdl32e, vlp16, vlp32c)"),
                    ));
                }
                if let Some(why) = ev.contradiction(m) {
                    self.warnings.push(format!(
                        "the data do not look like the configured {m}: {why}; decoding as {m} anyway"
                    ));
                } else if named != Some(m) {
                    self.warnings.push(format!(
                        "product byte 0x{product:02x} does not name the configured {m}; the timing fits {m}, decoding as {m}"
                    ));
                }
                m
            }
            ModelChoice::Auto => match named {
                Some(m) => {
                    if let Some(why) = ev.contradiction(m) {
                        let hint = ev
                            .fitting_model()
                            .map(|f| format!(" The data fit a {f}."))
                            .unwrap_or_default();
                        return Err(Error::invalid(
                            "velodyne model",
                            format!(
                                "product byte 0x{product:02x} says {m}, but {why}.{hint} Set the model \
                                 ([sensor] model with [velodyne] use_product_byte = false, or --model) \
                                 to decode this capture"
                            ),
                        ));
                    }
                    if ev.period_s.is_none() {
                        self.warnings.push(format!(
                            "too few packets to check product byte 0x{product:02x} ({m}) against the timing"
                        ));
                    }
                    m
                }
                None => match ev.fitting_model() {
                    Some(f) => {
                        self.warnings.push(format!(
                            "unknown product byte 0x{product:02x}; packet timing and azimuth progression fit a {f}, decoding as {f}"
                        ));
                        f
                    }
                    None => {
                        return Err(Error::invalid(
                            "velodyne model",
                            format!(
                                "unknown product byte 0x{product:02x} and the timing fits no supported \
                                 model; set the model ([sensor] model with [velodyne] use_product_byte = false, or --model)"
                            ),
                        ))
                    }
                },
            },
        };
        let timing = Timing::of(model).expect("checked above");
        let calib = match &self.options.calibration {
            Some(c) => c.clone(),
            None => Calibration::builtin(model)?,
        };
        if calib.num_lasers() != timing.lasers() {
            return Err(Error::invalid(
                "velodyne calibration",
                format!(
                    "calibration has {} lasers but a {model} has {}",
                    calib.num_lasers(),
                    timing.lasers()
                ),
            ));
        }
        let mut chan = [Channel::default(); CHANNELS];
        for (j, c) in chan.iter_mut().enumerate() {
            let l = &calib.lasers[timing.channel_laser[j]];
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
        self.decoder = Some(Decoder {
            model,
            timing,
            calib,
            chan,
        });
        let pending = std::mem::take(&mut self.pending);
        for (recv, bytes) in &pending {
            if let Ok(p) = DataPacket::parse(bytes) {
                self.decode(&p, *recv);
            }
        }
        Ok(())
    }

    fn flush(&mut self, ended_at_cut: bool) {
        let b = std::mem::take(&mut self.current);
        if let Some(start) = b.start_s {
            let partial = !(b.started_at_cut && ended_at_cut) || b.spans_gap;
            if partial && b.points.is_empty() {
                // a stub of firings without returns (the tail of the stream): not a scan
                self.current.points = b.points;
                return;
            }
            self.last_capacity = b.points.len();
            self.ready.push_back(Scan {
                timestamp_s: start,
                sensor: self.model().or(self.decoding_model).unwrap_or_default(),
                points: b.points,
                partial,
            });
            self.first_scan = false;
        }
        self.current.points = Vec::with_capacity(self.last_capacity + self.last_capacity / 8);
    }

    fn decode(&mut self, pkt: &DataPacket, recv_s: f64) {
        let Some(dec) = self.decoder.take() else {
            return;
        };
        self.decoding_model = Some(dec.model);
        let period_us = dec.timing.packet_period_s(pkt.return_mode) * 1e6;
        if let Some(last) = self.last_toh {
            let dt = toh_diff_us(last, pkt.toh_us);
            if dt == 0 {
                self.skipped.add("duplicate packet (same timestamp)");
                self.decoder = Some(dec);
                return;
            }
            let dt = dt as f64;
            if dt < 1.0e6 {
                if dt > 1.5 * period_us {
                    let missing = (dt / period_us).round() as u64 - 1;
                    self.lost += missing;
                    for _ in 0..missing {
                        self.skipped.add(LOST_REASON);
                    }
                    self.current.spans_gap = true;
                }
            } else if dt < (HOUR_US / 2) as f64 {
                // more than a second without data: do not let a scan span it
                self.skipped.add("timestamp jump (> 1 s)");
                self.current.spans_gap = true;
                self.flush(false);
            }
        }
        self.last_toh = Some(pkt.toh_us);

        let t0 = packet_time_s(pkt.toh_us, recv_s);
        let dual = pkt.return_mode == ReturnMode::Dual;
        let stride = if dual { 2 } else { 1 };
        let ncols = BLOCKS / stride;
        let seqs = dec.timing.sequences_per_block;
        let per_seq = CHANNELS / seqs;
        let res = dec.calib.distance_resolution_m as f32;
        let table = trig_table();
        let cdeg_to_rad = (0.01f64).to_radians() as f32;
        let mut prev_step = 0f32;
        for col in 0..ncols {
            let b = col * stride;
            let a = pkt.azimuth_cdeg(b) as i32;
            let mut step = if col + 1 < ncols {
                (pkt.azimuth_cdeg(b + stride) as i32 - a).rem_euclid(36000) as f32
            } else {
                prev_step
            };
            // A jump of more than 5° between blocks is not rotation (corrupt or reordered data).
            if step > 500.0 {
                step = prev_step;
            }
            prev_step = step;
            let col_t = t0 + col as f64 * dec.timing.block_s;
            for seq in 0..seqs {
                let seq_az =
                    (a + (step * seq as f32 / seqs as f32).round() as i32).rem_euclid(36000) as u32;
                self.cut_check(
                    seq_az,
                    col_t + seq as f64 * dec.timing.block_s / seqs as f64,
                );
                let start = self.current.start_s.unwrap_or(col_t);
                let base_dt = (col_t - start) as f32;
                for j in seq * per_seq..(seq + 1) * per_seq {
                    let ch = &dec.chan[j];
                    // a ≥ 0 and step ≥ 0: truncating x + 0.5 rounds (cheaper than f32::round)
                    let mut az = (a as f32 + step * ch.frac + 0.5) as usize;
                    if az >= 36000 {
                        az -= 36000;
                    }
                    let (c, s) = table[az % 36000];
                    // cos/sin of (azimuth − rot_correction)
                    let cw = c * ch.cos_rot + s * ch.sin_rot;
                    let sw = s * ch.cos_rot - c * ch.sin_rot;
                    let mut azimuth_rad = ch.rot_rad - az as f32 * cdeg_to_rad;
                    if azimuth_rad < 0.0 {
                        azimuth_rad += std::f32::consts::TAU;
                    }
                    if azimuth_rad >= std::f32::consts::TAU {
                        azimuth_rad -= std::f32::consts::TAU;
                    }
                    let time = base_dt + ch.offset_s;
                    let returns = if dual { 2 } else { 1 };
                    for r in 0..returns {
                        let (d, inten) = pkt.channel(b + r, j);
                        if d == 0 || (r == 1 && pkt.channel(b, j) == (d, inten)) {
                            continue;
                        }
                        let range = d as f32 * res + ch.dist_correction_m;
                        let xy = range * ch.cos_vert - ch.vert_offset_m * ch.sin_vert;
                        self.current.points.push(Point {
                            x: xy * cw + ch.horiz_offset_m * sw,
                            y: -xy * sw + ch.horiz_offset_m * cw,
                            z: range * ch.sin_vert + ch.vert_offset_m * ch.cos_vert,
                            intensity: inten as f32,
                            ring: ch.ring,
                            azimuth_rad,
                            range_m: range,
                            time_offset_s: time,
                        });
                    }
                }
            }
        }
        self.decoder = Some(dec);
    }

    /// Ends the scan when the sequence azimuth wraps past the cut; starts one if none is open.
    fn cut_check(&mut self, az_cdeg: u32, t: f64) {
        let rel = (az_cdeg + 36000 - self.cut_cdeg) % 36000;
        if let Some(prev) = self.current.last_rel {
            // Only a wrap by more than half a turn counts; small backward jitter does not.
            if rel < prev && prev - rel > 18000 {
                self.flush(true);
                self.current.started_at_cut = true;
            }
        } else if self.current.start_s.is_none() && self.first_scan {
            self.current.started_at_cut = rel < 100;
        }
        if self.current.start_s.is_none() {
            self.current.start_s = Some(t);
            if !self.first_scan && self.current.last_rel.is_none() && !self.current.started_at_cut {
                self.current.started_at_cut = rel < 100;
            }
        }
        self.current.last_rel = Some(rel);
    }
}
