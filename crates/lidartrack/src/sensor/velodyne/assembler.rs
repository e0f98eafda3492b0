//! Scan assembly: Velodyne data packets in, whole revolutions ([`Scan`]s) out.
//!
//! In: UDP payloads with the time they were received or recorded (seconds, any clock that is
//! within half an hour of the sensor's). Out: scans in the sensor frame whose points carry ring,
//! azimuth and the time of their firing, plus counted skips and warnings.
//!
//! The assembler is the part with state across packets: it holds the first packets back for
//! the model check ([`super::model_check`]), times packets, counts loss, cuts revolutions and
//! manages the point buffers. What a firing sequence's returns become is not its business: the
//! points come from a decoding kernel (`kernel`) or, with [`KernelChoice::Reference`], from
//! the reference decoder ([`super::reference`], which states the per-point arithmetic).
//!
//! - **Time.** A packet's time is its µs past the hour put into the hour nearest the receive
//!   time ([`packet_time_s`]), so scan times are absolute. A point's `time_offset_s` counts
//!   from its scan's start.
//! - **Cut.** A scan ends where the azimuth (per firing sequence) wraps past the cut angle. The
//!   first scan of a stream is partial unless it starts within 1° after the cut; the last one,
//!   flushed by [`ScanAssembler::finish`], is partial; a scan that spans a gap of more than a
//!   second is ended there and flagged partial.
//! - **Loss.** A timestamp gap of more than 1.5 packet periods counts the missing packets under
//!   [`LOST_REASON`]; loss is never fatal.
//! - **Buffers.** Scan point buffers handed back with [`ScanAssembler::recycle`] are reused for
//!   later scans, so a consumer that recycles decodes without allocating (and without zeroing:
//!   the kernels write into a buffer's spare capacity).

use std::collections::VecDeque;
use std::mem::MaybeUninit;

use super::calibration::Calibration;
use super::kernel::{self, Kernel, KernelChoice, Lanes, Scratch};
use super::model_check::{self, ModelChoice, PROBE_PACKETS};
use super::packet::{
    packet_time_s, toh_diff_us, DataPacket, ReturnMode, BLOCKS, BLOCK_LEN, CHANNELS, HOUR_US,
};
use super::reference::{ReferenceDecoder, Sink};
use crate::error::Result;
use crate::source::SkipCounts;
use crate::types::{Point, Scan, SensorModel};

/// Skip reason for packets missing from the timestamp sequence.
pub(crate) const LOST_REASON: &str = "lost packet (timestamp gap)";

/// Decoder settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeOptions {
    /// Model selection.
    pub model: ModelChoice,
    /// Calibration; `None` = the model's built-in table.
    pub calibration: Option<Calibration>,
    /// Where a scan ends, degrees in the sensor's own azimuth (clockwise from forward, 0–360).
    pub cut_azimuth_deg: f64,
    /// Which kernel decodes the returns; a kernel the CPU lacks is an error when the model is
    /// decided (the first packets).
    pub kernel: KernelChoice,
}

impl Default for DecodeOptions {
    fn default() -> Self {
        Self {
            model: ModelChoice::Auto,
            calibration: None,
            cut_azimuth_deg: 0.0,
            kernel: KernelChoice::Auto,
        }
    }
}

struct Decoder {
    model: SensorModel,
    /// The model's constants, and the decoder for `KernelChoice::Reference`.
    reference: ReferenceDecoder,
    /// The reference's channel constants as the kernels read them.
    lanes: Lanes,
    /// Working arrays of the kernel, kept so they are not zeroed for every firing sequence.
    scratch: Scratch,
    /// Dual mode: the two returns of each channel before they are interleaved.
    pair: [[Point; CHANNELS]; 2],
    /// The kernel to decode with, resolved once when the decoder is made (never `Auto`).
    kernel: KernelChoice,
}

#[derive(Default)]
struct Building {
    /// The scan's points so far. The decoder writes each firing sequence into the spare
    /// capacity past them (no capacity check per point, and no zeroing of a buffer before it is
    /// overwritten) and then lengthens the vector over the points it kept.
    points: Vec<Point>,
    start_s: Option<f64>,
    started_at_cut: bool,
    last_rel: Option<u32>,
    spans_gap: bool,
}

impl Building {
    /// Appends one point (the reference decoder's way; the kernels write into the slack).
    fn push(&mut self, p: Point) {
        if self.points.capacity() == 0 {
            self.points.reserve(1000);
        }
        self.points.push(p);
    }
}

/// Turns a stream of data packets into scans. See the module docs.
pub struct ScanAssembler {
    options: DecodeOptions,
    cut_cdeg: u32,
    /// Boxed: it is taken out and put back for every packet.
    decoder: Option<Box<Decoder>>,
    /// The model being decoded, kept while `decoder` is taken out during a packet, so a scan
    /// flushed mid-packet is labelled with it and not with the default.
    decoding_model: Option<SensorModel>,
    pending: Vec<(f64, Vec<u8>)>,
    current: Building,
    ready: VecDeque<Scan>,
    /// Point buffers handed back by consumers ([`ScanAssembler::recycle`]), reused for new scans
    /// so that a long stream does not allocate (and page-fault in) a fresh buffer per scan.
    pool: Vec<Vec<Point>>,
    skipped: SkipCounts,
    warnings: Vec<String>,
    last_toh: Option<u32>,
    last_capacity: usize,
    lost: u64,
    first_scan: bool,
}

/// Buffers kept for reuse; more would only hold memory (a consumer recycles one per scan).
const POOL_MAX: usize = 4;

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
            pool: Vec::new(),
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

    /// Hands a scan's point buffer back for reuse by a later scan (its contents are
    /// overwritten). Consumers that recycle every buffer make decoding allocation-free.
    pub fn recycle(&mut self, points: Vec<Point>) {
        if self.pool.len() < POOL_MAX && points.capacity() > 0 {
            self.pool.push(points);
        }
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

    /// The kernel decoding the returns, once the model is decided (never `Auto`).
    pub fn kernel(&self) -> Option<KernelChoice> {
        self.decoder.as_ref().map(|d| d.kernel)
    }

    /// Decides the model from the held-back packets, makes the decoder, and decodes them.
    fn decide(&mut self) -> Result<()> {
        let kernel = self.options.kernel.resolve()?;
        let model = model_check::decide(self.options.model, &self.pending, &mut self.warnings)?;
        let calib = match &self.options.calibration {
            Some(c) => c.clone(),
            None => Calibration::builtin(model)?,
        };
        let reference = ReferenceDecoder::new(model, &calib)?;
        self.decoder = Some(Box::new(Decoder {
            model,
            lanes: Lanes::of(reference.channels()),
            reference,
            scratch: Scratch::default(),
            pair: [[Point::default(); CHANNELS]; 2],
            kernel,
        }));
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
        } else {
            // nothing started: keep the buffer
            self.current.points = b.points;
        }
        // the next scan's buffer is taken when its first points are written (`room`)
    }

    /// `n` slots for more points in the current scan, past its points: a buffer from the pool
    /// (or a new one sized like the last scan) for a scan's first points; growth past the
    /// capacity otherwise. A kernel writes into them and [`Self::commit`] keeps what it wrote.
    #[inline]
    fn room(&mut self, n: usize) -> &mut [MaybeUninit<Point>] {
        let points = &mut self.current.points;
        if points.capacity() == 0 {
            *points = self
                .pool
                .pop()
                .unwrap_or_else(|| Vec::with_capacity(self.last_capacity + self.last_capacity / 8));
            points.clear();
        }
        points.reserve(n);
        &mut points.spare_capacity_mut()[..n]
    }

    /// Adds the first `kept` slots of the last [`Self::room`] to the scan.
    ///
    /// # Safety
    /// Those slots have been written (every kernel writes the slots below the count it returns)
    /// and `kept` is at most the room's size.
    #[inline]
    unsafe fn commit(&mut self, kept: usize) {
        let points = &mut self.current.points;
        debug_assert!(points.len() + kept <= points.capacity());
        // SAFETY: by the caller's promise, `kept` ≤ the room, which is within the capacity,
        // and the slots up to the new length are initialised.
        unsafe { points.set_len(points.len() + kept) };
    }

    /// Starts over for a new stream (another capture) as a fresh assembler with the same
    /// options would, but keeps the point buffers for reuse; scans not yet popped are dropped.
    pub fn reset(&mut self) {
        let mut fresh = ScanAssembler::new(self.options.clone());
        fresh.last_capacity = self.last_capacity;
        let mut buffers = std::mem::take(&mut self.pool);
        buffers.push(std::mem::take(&mut self.current.points));
        buffers.extend(self.ready.drain(..).map(|s| s.points));
        *self = fresh;
        for b in buffers {
            self.recycle(b);
        }
    }

    /// Decodes one packet into the current scan (ending scans at the cut).
    fn decode(&mut self, pkt: &DataPacket, recv_s: f64) {
        let Some(mut dec) = self.decoder.take() else {
            return;
        };
        if !self.account(&dec, pkt) {
            self.decoder = Some(dec);
            return;
        }
        if dec.kernel == KernelChoice::Reference {
            dec.reference
                .decode_packet(pkt, recv_s, &mut Assembling(self));
            self.decoder = Some(dec);
            return;
        }
        // The loop below is the reference decoder's column and sequence loop (its arithmetic in
        // the same order, so scans are cut at the same returns); only the returns of a firing
        // sequence go to a kernel.
        let t0 = packet_time_s(pkt.toh_us, recv_s);
        let dual = pkt.return_mode == ReturnMode::Dual;
        let stride = if dual { 2 } else { 1 };
        let ncols = BLOCKS / stride;
        let timing = dec.reference.timing();
        let (block_s, seqs) = (timing.block_s, timing.sequences_per_block);
        let per_seq = CHANNELS / seqs;
        let k = Kernel::new(dec.reference.distance_resolution_m());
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
            let col_t = t0 + col as f64 * block_s;
            for seq in 0..seqs {
                // (sequence 0 is at the block azimuth; no f32::round call for it)
                let seq_az = if seq == 0 {
                    a as u32
                } else {
                    (a + (step * seq as f32 / seqs as f32).round() as i32).rem_euclid(36000) as u32
                };
                self.cut_check(seq_az, col_t + seq as f64 * block_s / seqs as f64);
                let start = self.current.start_s.unwrap_or(col_t);
                let base_dt = (col_t - start) as f32;
                let lo = seq * per_seq;
                let first = &pkt.bytes[b * BLOCK_LEN + 4 + lo * 3..];
                let second = &pkt.bytes[(b + 1).min(BLOCKS - 1) * BLOCK_LEN + 4 + lo * 3..];
                let (a, l) = (a as f32, &dec.lanes);
                let (sc, pair) = (&mut dec.scratch, &mut dec.pair);
                // room for every return of this sequence past the points written so far
                let out = self.room(2 * per_seq);
                let kept = kernel::firing_sequence(
                    dec.kernel, &k, l, sc, pair, dual, per_seq, lo, out, first, second, a, step,
                    base_dt,
                );
                // SAFETY: every kernel writes `out[..kept]`, kept ≤ out.len()
                // (`kernel::firing_sequence`).
                unsafe { self.commit(kept) };
            }
        }
        self.decoder = Some(dec);
    }

    /// Loss and duplicate accounting before a packet is decoded; `false` to drop the packet.
    fn account(&mut self, dec: &Decoder, pkt: &DataPacket) -> bool {
        self.decoding_model = Some(dec.model);
        let period_us = dec.reference.timing().packet_period_s(pkt.return_mode) * 1e6;
        if let Some(last) = self.last_toh {
            let dt = toh_diff_us(last, pkt.toh_us);
            if dt == 0 {
                self.skipped.add("duplicate packet (same timestamp)");
                return false;
            }
            let dt = dt as f64;
            if dt < 1.0e6 {
                if dt > 1.5 * period_us {
                    let missing = (dt / period_us).round() as u64 - 1;
                    self.lost += missing;
                    self.skipped.add_n(LOST_REASON, missing);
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
        true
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

/// The assembler as the reference decoder's sink: sequences are cut into scans as in
/// [`ScanAssembler::decode`], points appended one at a time.
struct Assembling<'a>(&'a mut ScanAssembler);

impl Sink for Assembling<'_> {
    fn sequence(&mut self, azimuth_cdeg: u32, time_s: f64) -> f64 {
        self.0.cut_check(azimuth_cdeg, time_s);
        self.0.current.start_s.expect("cut_check opens a scan")
    }

    fn point(&mut self, point: Point) {
        self.0.current.push(point);
    }
}
