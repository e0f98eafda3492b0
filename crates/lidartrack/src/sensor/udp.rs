//! Live Velodyne input and capture replay over UDP.
//!
//! - [`UdpSource`] (a [`ScanSource`]): receives data packets on a bound socket and assembles
//!   scans as the packets arrive; the receive time is the system clock (Unix seconds), which puts
//!   the sensor's µs-past-the-hour timestamps into their hour. Packets that arrive out of order
//!   are put back in order within a window ([`DEFAULT_REORDER_WINDOW`] packets, held back at
//!   most that long, or until the stream is quiet for 0.1 s); one later than the window is
//!   dropped and counted late. Lost packets are then found from gaps in the sensor timestamps
//!   and counted (`"lost packet (timestamp gap)"`), never fatal. A sender that restarts (its
//!   packets from another source port, or after more than a second of silence) is counted and
//!   the stream goes on: the tracker keeps its tracks, so objects still there keep their ids;
//!   what the sender did not send meanwhile is a timestamp gap, counted lost. A sender whose
//!   clock went back (a replay started over) is dropped as late until its time passes where it
//!   was: the pipeline's time only runs forward. All of it in [`UdpSource::stats`]. With an
//!   idle timeout the stream ends after that long without a packet (for tests and replays);
//!   without one it waits for the sensor until the stop flag of
//!   [`ScanSource::next_scan_until`] is set (Ctrl-C), which it checks at least every 0.1 s.
//! - Position packets: with [`UdpSource::with_position_socket`] a second socket (the sensor
//!   sends them to port 8308) is read between data packets, without blocking; their `$GPRMC`
//!   fixes become poses as they arrive ([`UdpSource::pose_track`]; the live track, dead-reckoned
//!   two seconds past the newest fix, is [`ScanSource::live_poses`]), bad ones counted.
//! - [`replay`]: sends a capture's data (and optionally position) packets with their original spacing
//!   (scaled by a rate factor), as a sensor would; [`replay_with_faults`] also drops, reorders
//!   or sends only a part of them ([`ReplayFaults`]), as a lossy network or a restarting sensor
//!   would.

use std::collections::VecDeque;
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::error::{Error, Result};
use crate::sensor::pcap::{CaptureFilter, PcapReader};
use crate::sensor::velodyne::packet::{DataPacket, HOUR_US};
use crate::sensor::velodyne::position::{parse_position_packet, PoseBuilder, PositionFix};
use crate::sensor::velodyne::{DecodeOptions, ScanAssembler};
use crate::source::{LiveStats, ScanSource, SkipCounts};
use crate::types::{PoseTrack, Scan, SensorModel};

/// Scans from Velodyne data packets arriving on a UDP socket.
pub struct UdpSource {
    socket: UdpSocket,
    asm: ScanAssembler,
    source: Option<std::net::Ipv4Addr>,
    idle_timeout: Option<Duration>,
    last_packet: Instant,
    buf: Vec<u8>,
    received: u64,
    skipped: SkipCounts,
    finished: bool,
    /// Non-blocking socket of position packets, if any.
    position: Option<UdpSocket>,
    fixes: Vec<PositionFix>,
    /// Ego poses from the fixes as they arrive.
    live_poses: PoseBuilder,
    /// Data packets since the position socket was last read.
    since_position_read: u32,
    /// Packets held back to be decoded in timestamp order.
    reorder: Reorder,
    /// Where the last data packet came from (a new one is a sender restart).
    last_from: Option<SocketAddr>,
    restarts: u64,
}

/// Data packets held back by default to be put in timestamp order before decoding: 32 HDL-32E
/// packets are 18 ms, well within a scan, and far more than a switch reorders.
pub const DEFAULT_REORDER_WINDOW: usize = 32;

/// A silence between two data packets longer than this is counted as a sender restart.
const RESTART_SILENCE: Duration = Duration::from_secs(1);

/// A packet held back by [`Reorder`].
struct Held {
    /// Sensor time, µs, unwrapped across the hour.
    key_us: i64,
    recv_s: f64,
    bytes: Vec<u8>,
}

/// Puts data packets back in timestamp order within a window of `window` packets: each packet
/// is held until `window` later ones have arrived (or the stream goes quiet), then decoded in
/// order. One that arrives after a later one was already decoded is late: dropped and counted
/// (decoding it would run the scan's time backwards). Memory: `window` packet buffers, reused.
struct Reorder {
    window: usize,
    /// Sorted by `key_us`, oldest first.
    held: VecDeque<Held>,
    spare: Vec<Vec<u8>>,
    /// The newest received packet's sensor time: raw, and unwrapped.
    last_toh: Option<u32>,
    last_key_us: i64,
    /// The sensor time of the last packet handed on.
    released_us: Option<i64>,
    reordered: u64,
    late: u64,
}

impl Reorder {
    fn new(window: usize) -> Self {
        Self {
            window,
            held: VecDeque::new(),
            spare: Vec::new(),
            last_toh: None,
            last_key_us: 0,
            released_us: None,
            reordered: 0,
            late: 0,
        }
    }

    /// The packet's sensor time in µs, unwrapped: the signed step from the packet received
    /// before it (consecutive packets are far less than half an hour apart).
    fn unwrap(&mut self, toh_us: u32) -> i64 {
        let key = match self.last_toh {
            None => toh_us as i64,
            Some(last) => {
                let hour = HOUR_US as i64;
                let d = (toh_us as i64 - last as i64).rem_euclid(hour);
                let d = if d > hour / 2 { d - hour } else { d };
                self.last_key_us + d
            }
        };
        self.last_toh = Some(toh_us);
        self.last_key_us = key;
        key
    }

    /// Takes a packet with sensor time `toh_us`; false when it is late (dropped, counted).
    fn push(&mut self, toh_us: u32, recv_s: f64, payload: &[u8]) -> bool {
        let key_us = self.unwrap(toh_us);
        if self.released_us.is_some_and(|r| key_us < r) {
            self.late += 1;
            return false;
        }
        let at = self.held.partition_point(|h| h.key_us <= key_us);
        if at < self.held.len() {
            self.reordered += 1;
        }
        let mut bytes = self.spare.pop().unwrap_or_default();
        bytes.clear();
        bytes.extend_from_slice(payload);
        self.held.insert(
            at,
            Held {
                key_us,
                recv_s,
                bytes,
            },
        );
        true
    }

    /// The oldest held packet, when more than the window are held (or any, with `all`).
    fn pop(&mut self, all: bool) -> Option<Held> {
        if self.held.len() > self.window || (all && !self.held.is_empty()) {
            let h = self.held.pop_front()?;
            self.released_us = Some(h.key_us);
            Some(h)
        } else {
            None
        }
    }

    /// Gives a popped packet's buffer back.
    fn recycle(&mut self, bytes: Vec<u8>) {
        if self.spare.len() <= self.window {
            self.spare.push(bytes);
        }
    }
}

/// Data packets between two reads of the position socket (about 20 ms of an HDL-32E): position
/// packets come a few times a second, so this keeps the extra system calls few.
const POSITION_READ_EVERY: u32 = 32;

const POLL: Duration = Duration::from_millis(100);

/// Poses (one per new `$GPRMC` fix, usually 1 Hz) in the track [`ScanSource::live_poses`]
/// hands out: enough to interpolate at the newest scans, without copying hours of them.
const LIVE_POSE_WINDOW: usize = 16;

/// Poses kept for [`UdpSource::pose_track`]: an hour of 1 Hz fixes (at most twice that is held;
/// the live track needs only [`LIVE_POSE_WINDOW`]).
const MAX_KEPT_POSES: usize = 3600;

/// Position fixes kept for [`UdpSource::positions`] (the sensor sends a few hundred a second
/// for hours; the poses are built as they arrive, so older fixes are not needed).
const MAX_KEPT_FIXES: usize = 4096;

impl UdpSource {
    /// Binds `addr` (for example `0.0.0.0:2368`; port 0 for an ephemeral port).
    pub fn bind(addr: SocketAddr, options: DecodeOptions) -> Result<Self> {
        let socket = UdpSocket::bind(addr).map_err(|e| Error::io(format!("udp {addr}"), e))?;
        socket
            .set_read_timeout(Some(POLL))
            .map_err(|e| Error::io(format!("udp {addr}"), e))?;
        Ok(Self {
            socket,
            asm: ScanAssembler::new(options),
            source: None,
            idle_timeout: None,
            last_packet: Instant::now(),
            buf: vec![0u8; 65536],
            received: 0,
            skipped: SkipCounts::default(),
            finished: false,
            position: None,
            fixes: Vec::new(),
            live_poses: PoseBuilder::default(),
            since_position_read: 0,
            reorder: Reorder::new(DEFAULT_REORDER_WINDOW),
            last_from: None,
            restarts: 0,
        })
    }

    /// Holds up to `window` data packets back to decode them in timestamp order (default
    /// [`DEFAULT_REORDER_WINDOW`]; 0 decodes them as they come).
    pub fn with_reorder_window(mut self, window: usize) -> Self {
        self.reorder = Reorder::new(window);
        self
    }

    /// What the source saw of the stream so far.
    pub fn stats(&self) -> LiveStats {
        LiveStats {
            received: self.received,
            lost: self.asm.lost_packets(),
            reordered: self.reorder.reordered,
            late: self.reorder.late,
            restarts: self.restarts,
        }
    }

    /// Hands the held packets on: those beyond the window, or all (`all`: the stream is quiet or
    /// ends).
    fn release(&mut self, all: bool) -> Result<()> {
        while let Some(h) = self.reorder.pop(all) {
            let r = self.asm.push_packet(h.recv_s, &h.bytes);
            self.reorder.recycle(h.bytes);
            r?;
        }
        Ok(())
    }

    /// Ends the stream: every held packet decoded, the last scan flushed.
    fn end_stream(&mut self) -> Result<()> {
        self.finished = true;
        self.release(true)?;
        self.asm.finish()
    }

    /// Also receives position (GPS) packets on `addr`, for example `0.0.0.0:8308`.
    pub fn with_position_socket(mut self, addr: SocketAddr) -> Result<Self> {
        let socket = UdpSocket::bind(addr).map_err(|e| Error::io(format!("udp {addr}"), e))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| Error::io(format!("udp {addr}"), e))?;
        self.position = Some(socket);
        Ok(self)
    }

    /// The bound address of the position socket, if there is one.
    pub fn position_addr(&self) -> Option<SocketAddr> {
        self.position.as_ref().and_then(|s| s.local_addr().ok())
    }

    /// The most recent position fixes received (at most a few thousand; older ones are dropped
    /// once their poses are built).
    pub fn positions(&self) -> &[PositionFix] {
        &self.fixes
    }

    /// A coarse ego pose track from the valid `$GPRMC` fixes received so far (the last hour's
    /// at least, 3,600 fixes, projected around the first, dead-reckoned past the newest): the file rule
    /// ([`crate::sensor::velodyne::position::pose_track`]) on what has arrived.
    pub fn pose_track(&self) -> Option<PoseTrack> {
        self.live_poses.recent_track(usize::MAX)
    }

    /// Reads every position packet waiting on the position socket.
    fn read_positions(&mut self) {
        self.since_position_read = 0;
        let Some(socket) = &self.position else {
            return;
        };
        loop {
            match socket.recv_from(&mut self.buf) {
                Ok((n, from)) => {
                    let ok_source = match (self.source, from) {
                        (None, _) => true,
                        (Some(s), SocketAddr::V4(a)) => *a.ip() == s,
                        (Some(_), SocketAddr::V6(_)) => false,
                    };
                    if !ok_source {
                        self.skipped.add("packet from another source address");
                        continue;
                    }
                    match parse_position_packet(&self.buf[..n], unix_now_s()) {
                        Ok(fix) => {
                            self.live_poses.push(&fix);
                            self.live_poses.keep_recent(MAX_KEPT_POSES);
                            if self.fixes.len() == MAX_KEPT_FIXES {
                                self.fixes.drain(..MAX_KEPT_FIXES / 2);
                            }
                            self.fixes.push(fix);
                        }
                        Err(reason) => self.skipped.add(reason),
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return,
                Err(_) => {
                    self.skipped.add("position socket receive error");
                    return;
                }
            }
        }
    }

    /// Ends the stream after `timeout` without a packet (counted from the first packet, or from
    /// this call before any arrives).
    pub fn with_idle_timeout(mut self, timeout: Duration) -> Self {
        self.idle_timeout = Some(timeout);
        self.last_packet = Instant::now();
        self
    }

    /// Only accepts packets from `source`.
    pub fn with_source(mut self, source: std::net::Ipv4Addr) -> Self {
        self.source = Some(source);
        self
    }

    /// Applies the `[velodyne]` source filter (ports do not apply: the socket decides).
    pub fn with_filter(mut self, filter: &CaptureFilter) -> Self {
        self.source = filter.source;
        self
    }

    /// The bound address (to learn an ephemeral port).
    pub fn local_addr(&self) -> Result<SocketAddr> {
        self.socket
            .local_addr()
            .map_err(|e| Error::io("udp socket", e))
    }

    /// Datagrams received so far.
    pub fn received(&self) -> u64 {
        self.received
    }

    /// Packets found missing from the sensor's timestamp sequence.
    pub fn lost_packets(&self) -> u64 {
        self.asm.lost_packets()
    }

    /// Decoder warnings.
    pub fn warnings(&self) -> &[String] {
        self.asm.warnings()
    }

    /// The model being decoded, once decided.
    pub fn model(&self) -> Option<SensorModel> {
        self.asm.model()
    }
}

impl UdpSource {
    /// The receive loop of [`ScanSource::next_scan`] and [`ScanSource::next_scan_until`]. The
    /// socket's read timeout ([`POLL`]) bounds every wait, so `stop` is seen within 0.1 s even
    /// when no packet comes.
    fn receive(&mut self, stop: Option<&AtomicBool>) -> Option<Result<Scan>> {
        loop {
            if let Some(s) = self.asm.pop_scan() {
                return Some(Ok(s));
            }
            if self.finished {
                return None;
            }
            if stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                // As at the idle timeout: the partial revolution is handed out, then the end.
                if let Err(e) = self.end_stream() {
                    return Some(Err(e));
                }
                continue;
            }
            if self.since_position_read >= POSITION_READ_EVERY {
                self.read_positions();
            }
            match self.socket.recv_from(&mut self.buf) {
                Ok((n, from)) => {
                    self.since_position_read += 1;
                    let silence = self.last_packet.elapsed();
                    self.last_packet = Instant::now();
                    self.received += 1;
                    let ok_source = match (self.source, from) {
                        (None, _) => true,
                        (Some(s), SocketAddr::V4(a)) => *a.ip() == s,
                        (Some(_), SocketAddr::V6(_)) => false,
                    };
                    if !ok_source {
                        self.skipped.add("packet from another source address");
                        continue;
                    }
                    // A sender that comes back (another source port, or after a silence): the
                    // stream goes on; packets it never sent show as a timestamp gap (lost).
                    if self.last_from.is_some_and(|f| f != from)
                        || (self.received > 1 && silence > RESTART_SILENCE)
                    {
                        self.restarts += 1;
                    }
                    self.last_from = Some(from);
                    let now = unix_now_s();
                    let bytes = &self.buf[..n];
                    let toh = (self.reorder.window > 0)
                        .then(|| DataPacket::parse(bytes).ok().map(|p| p.toh_us))
                        .flatten();
                    let r = match toh {
                        Some(toh) => {
                            self.reorder.push(toh, now, bytes);
                            self.release(false)
                        }
                        // Not a data packet (the assembler counts why), or no reordering.
                        None => self.asm.push_packet(now, bytes),
                    };
                    if let Err(e) = r {
                        self.finished = true;
                        return Some(Err(e));
                    }
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut =>
                {
                    self.read_positions();
                    // Quiet for a poll: what is held is all there is for now.
                    if let Err(e) = self.release(true) {
                        self.finished = true;
                        return Some(Err(e));
                    }
                    if self
                        .idle_timeout
                        .is_some_and(|t| self.last_packet.elapsed() >= t)
                    {
                        if let Err(e) = self.end_stream() {
                            return Some(Err(e));
                        }
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => {
                    self.finished = true;
                    return Some(Err(Error::io("udp socket", e)));
                }
            }
        }
    }
}

impl ScanSource for UdpSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        self.receive(None)
    }

    fn next_scan_until(&mut self, stop: &AtomicBool) -> Option<Result<Scan>> {
        self.receive(Some(stop))
    }

    fn skipped(&self) -> SkipCounts {
        let mut s = self.skipped.clone();
        s.merge(self.asm.skipped());
        s
    }

    fn recycle(&mut self, scan: Scan) {
        self.asm.recycle(scan.points);
    }

    fn live_poses(&self) -> Option<PoseTrack> {
        self.live_poses.recent_track(LIVE_POSE_WINDOW)
    }

    fn live_stats(&self) -> Option<LiveStats> {
        Some(self.stats())
    }
}

fn unix_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Faults a replay puts into the stream, for testing a receiver (all off by default).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReplayFaults {
    /// Fraction of the data packets not sent, chosen at random (seeded), in [0, 1].
    pub drop_fraction: f64,
    /// Data packets sent in blocks of this many, each block in a random order (so no packet
    /// moves by more than this); 0 or 1 keeps the order.
    pub reorder_window: usize,
    /// Seed of the drops and the reordering.
    pub seed: u64,
    /// Data packets of the capture skipped before sending starts (a sender started mid-way):
    /// neither sent nor waited for, with the records between them.
    pub first_packet: u64,
    /// Stop after this many data packets of the capture (sent or dropped); `None`: to the end.
    pub max_packets: Option<u64>,
}

impl ReplayFaults {
    /// Checks ranges; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.drop_fraction) {
            return Err(Error::invalid(
                "replay drop fraction",
                format!("{} must be in [0, 1]", self.drop_fraction),
            ));
        }
        Ok(())
    }
}

/// splitmix64: the replay's drops and orders, reproducible from the seed.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// What a replay sent.
#[derive(Debug, Clone, Default)]
pub struct ReplayStats {
    /// Data packets sent.
    pub sent: u64,
    /// Data packets dropped on purpose ([`ReplayFaults::drop_fraction`]).
    pub dropped: u64,
    /// Data packets sent after a later one of the capture ([`ReplayFaults::reorder_window`]).
    pub reordered: u64,
    /// Position packets sent (with a position address).
    pub sent_positions: u64,
    /// Datagrams of the capture not sent (other ports, undecodable frames), by reason.
    pub skipped: SkipCounts,
    /// Wall-clock duration of the replay, seconds.
    pub duration_s: f64,
    /// Gaps between consecutive records longer than the cap, which were shortened to it.
    pub capped_gaps: u64,
    /// Recorded time skipped by shortening those gaps, seconds (before the rate).
    pub capped_s: f64,
}

/// The longest pause `replay` makes between two records by default, seconds (recorded time):
/// a sensor never pauses for longer while running, so a longer gap is a capture that was
/// paused, cut and joined, or a record with a broken timestamp (one record stamped 10⁶ s later
/// would otherwise stall the replay for days).
pub const DEFAULT_MAX_GAP_S: f64 = 1.0;

/// Sends the data packets (destination port `filter.data_port`, optional source filter) of the
/// capture at `path` to `to`, spaced as recorded divided by `rate` (2.0 = twice as fast); with
/// `positions_to`, also its position packets (port `filter.position_port`) to that address,
/// interleaved in their recorded order. A gap between records longer than `max_gap_s`
/// (recorded seconds; `None` = honour every gap) is shortened to it and counted in the stats.
pub fn replay(
    path: &Path,
    to: SocketAddr,
    positions_to: Option<SocketAddr>,
    rate: f64,
    max_gap_s: Option<f64>,
    filter: &CaptureFilter,
) -> Result<ReplayStats> {
    replay_with_progress(path, to, positions_to, rate, max_gap_s, filter, |_| {})
}

/// [`replay`], calling `sent(n)` after each packet sent with the number sent so far (data and
/// position packets), for a progress display; it runs between sends, so it must be quick.
pub fn replay_with_progress(
    path: &Path,
    to: SocketAddr,
    positions_to: Option<SocketAddr>,
    rate: f64,
    max_gap_s: Option<f64>,
    filter: &CaptureFilter,
    sent: impl FnMut(u64),
) -> Result<ReplayStats> {
    replay_with_faults(
        path,
        to,
        positions_to,
        rate,
        max_gap_s,
        filter,
        &ReplayFaults::default(),
        sent,
    )
}

/// [`replay_with_progress`] with `faults` put into the data packets' stream.
#[allow(clippy::too_many_arguments)]
pub fn replay_with_faults(
    path: &Path,
    to: SocketAddr,
    positions_to: Option<SocketAddr>,
    rate: f64,
    max_gap_s: Option<f64>,
    filter: &CaptureFilter,
    faults: &ReplayFaults,
    mut sent: impl FnMut(u64),
) -> Result<ReplayStats> {
    faults.validate()?;
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(Error::invalid(
            "replay rate",
            format!("{rate} must be a positive number"),
        ));
    }
    if let Some(g) = max_gap_s {
        if !(g >= 0.0 && g.is_finite()) {
            return Err(Error::invalid(
                "replay gap cap",
                format!("{g} s must be a finite number ≥ 0"),
            ));
        }
    }
    let mut reader = PcapReader::open(path)?;
    let bind: SocketAddr = if to.is_ipv4() {
        "0.0.0.0:0".parse().expect("literal")
    } else {
        "[::]:0".parse().expect("literal")
    };
    let socket = UdpSocket::bind(bind).map_err(|e| Error::io(format!("udp {bind}"), e))?;
    let mut stats = ReplayStats::default();
    let start = Instant::now();
    let mut first: Option<f64> = None;
    let mut prev: Option<f64> = None;
    // Recorded time taken out of the schedule by capped gaps.
    let mut skipped_s = 0.0;
    let mut rng = SplitMix(faults.seed);
    // Data packets of the capture seen so far, and the block being reordered (capture index,
    // payload).
    let mut data_seen = 0u64;
    let mut block: Vec<(u64, Vec<u8>)> = Vec::new();
    let mut max_sent_index: Option<u64> = None;
    let send_block = |block: &mut Vec<(u64, Vec<u8>)>,
                      rng: &mut SplitMix,
                      stats: &mut ReplayStats,
                      max_sent_index: &mut Option<u64>|
     -> Result<()> {
        // Fisher–Yates, then in that order.
        for i in (1..block.len()).rev() {
            let j = (rng.next() % (i as u64 + 1)) as usize;
            block.swap(i, j);
        }
        for (index, payload) in block.drain(..) {
            socket
                .send_to(&payload, to)
                .map_err(|e| Error::io(format!("udp send to {to}"), e))?;
            stats.sent += 1;
            if max_sent_index.is_some_and(|m| index < m) {
                stats.reordered += 1;
            }
            *max_sent_index = Some(max_sent_index.map_or(index, |m| m.max(index)));
        }
        Ok(())
    };
    while let Some(d) = reader.next_datagram() {
        let from_source = filter.source.is_none_or(|s| s == *d.src.ip());
        let dest = match positions_to {
            Some(p) if from_source && d.dst.port() == filter.position_port => p,
            _ if from_source && d.dst.port() == filter.data_port => to,
            _ => {
                stats.skipped.add("not a data packet of the filter");
                continue;
            }
        };
        let is_data = dest == to;
        if is_data {
            data_seen += 1;
            if faults
                .max_packets
                .is_some_and(|m| data_seen > faults.first_packet + m)
            {
                break;
            }
        }
        if data_seen <= faults.first_packet {
            // Before the sender's start: position packets of that time are not sent either.
            stats.skipped.add("before the replay's first packet");
            continue;
        }
        let t0 = *first.get_or_insert(d.time_s);
        if let (Some(p), Some(cap)) = (prev, max_gap_s) {
            let gap = d.time_s - p;
            if gap > cap {
                skipped_s += gap - cap;
                stats.capped_gaps += 1;
            }
        }
        prev = Some(d.time_s);
        let due_s = ((d.time_s - t0 - skipped_s) / rate).max(0.0);
        let due = Duration::try_from_secs_f64(due_s).map_err(|_| {
            Error::invalid(
                path.display().to_string(),
                format!(
                    "a record is due {due_s:.3e} s after the first: too far to wait for \
                     (cap the gaps)"
                ),
            )
        })?;
        let now = start.elapsed();
        if due > now {
            std::thread::sleep(due - now);
        }
        if is_data && faults.drop_fraction > 0.0 && rng.unit() < faults.drop_fraction {
            stats.dropped += 1;
            continue;
        }
        if is_data && faults.reorder_window > 1 {
            block.push((data_seen, d.payload.to_vec()));
            if block.len() >= faults.reorder_window {
                send_block(&mut block, &mut rng, &mut stats, &mut max_sent_index)?;
            }
        } else if is_data {
            socket
                .send_to(d.payload, dest)
                .map_err(|e| Error::io(format!("udp send to {dest}"), e))?;
            stats.sent += 1;
        } else {
            socket
                .send_to(d.payload, dest)
                .map_err(|e| Error::io(format!("udp send to {dest}"), e))?;
            stats.sent_positions += 1;
        }
        sent(stats.sent + stats.sent_positions);
    }
    send_block(&mut block, &mut rng, &mut stats, &mut max_sent_index)?;
    stats.skipped.merge(reader.skipped());
    stats.capped_s = skipped_s;
    stats.duration_s = start.elapsed().as_secs_f64();
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order(window: usize, tohs: &[u32]) -> (Vec<u32>, u64, u64) {
        let mut r = Reorder::new(window);
        let mut out = Vec::new();
        for &t in tohs {
            r.push(t, 0.0, &t.to_le_bytes());
            while let Some(h) = r.pop(false) {
                out.push(u32::from_le_bytes(h.bytes[..4].try_into().unwrap()));
                r.recycle(h.bytes);
            }
        }
        while let Some(h) = r.pop(true) {
            out.push(u32::from_le_bytes(h.bytes[..4].try_into().unwrap()));
        }
        (out, r.reordered, r.late)
    }

    #[test]
    fn packets_out_of_order_within_the_window_come_out_sorted() {
        let (out, reordered, late) = order(4, &[10, 30, 20, 50, 40, 60, 70]);
        assert_eq!(out, [10, 20, 30, 40, 50, 60, 70]);
        assert_eq!((reordered, late), (2, 0));
    }

    #[test]
    fn a_packet_later_than_the_window_is_dropped_as_late() {
        // 10 comes after 20, 30 and 40 were held and 20 handed on (window 2).
        let (out, reordered, late) = order(2, &[20, 30, 40, 10, 50]);
        assert_eq!(out, [20, 30, 40, 50]);
        assert_eq!((reordered, late), (0, 1));
    }

    #[test]
    fn order_holds_across_the_hour() {
        let h = HOUR_US;
        let (out, reordered, late) = order(4, &[h - 20, h - 10, 5, h - 5, 15]);
        assert_eq!(out, [h - 20, h - 10, h - 5, 5, 15]);
        assert_eq!((reordered, late), (1, 0));
    }
}
