//! Live Velodyne input and capture replay over UDP.
//!
//! - [`UdpSource`] (a [`ScanSource`]): receives data packets on a bound socket and assembles
//!   scans as the packets arrive; the receive time is the system clock (Unix seconds), which puts
//!   the sensor's µs-past-the-hour timestamps into their hour. Lost packets are found from gaps in
//!   the sensor timestamps and counted (`"lost packet (timestamp gap)"`), never fatal. With an
//!   idle timeout the stream ends after that long without a packet (for tests and replays);
//!   without one it waits for the sensor until the stop flag of
//!   [`ScanSource::next_scan_until`] is set (Ctrl-C), which it checks at least every 0.1 s.
//! - Position packets: with [`UdpSource::with_position_socket`] a second socket (the sensor
//!   sends them to port 8308) is read between data packets, without blocking; their `$GPRMC`
//!   fixes become poses as they arrive ([`UdpSource::pose_track`]; the live track, dead-reckoned
//!   two seconds past the newest fix, is [`ScanSource::live_poses`]), bad ones counted.
//! - [`replay`]: sends a capture's data (and optionally position) packets with their original spacing
//!   (scaled by a rate factor), as a sensor would.

use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::error::{Error, Result};
use crate::sensor::pcap::{CaptureFilter, PcapReader};
use crate::sensor::velodyne::position::{parse_position_packet, PoseBuilder, PositionFix};
use crate::sensor::velodyne::{DecodeOptions, ScanAssembler};
use crate::source::{ScanSource, SkipCounts};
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
}

/// Data packets between two reads of the position socket (about 20 ms of an HDL-32E): position
/// packets come a few times a second, so this keeps the extra system calls few.
const POSITION_READ_EVERY: u32 = 32;

const POLL: Duration = Duration::from_millis(100);

/// Poses (one per new `$GPRMC` fix, usually 1 Hz) in the track [`ScanSource::live_poses`]
/// hands out: enough to interpolate at the newest scans, without copying hours of them.
const LIVE_POSE_WINDOW: usize = 16;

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
        })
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

    /// A coarse ego pose track from the valid `$GPRMC` fixes received so far (all of them,
    /// projected around the first, dead-reckoned past the newest): the file rule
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
                self.finished = true;
                if let Err(e) = self.asm.finish() {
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
                    let now = unix_now_s();
                    if let Err(e) = self.asm.push_packet(now, &self.buf[..n]) {
                        self.finished = true;
                        return Some(Err(e));
                    }
                }
                Err(e)
                    if e.kind() == std::io::ErrorKind::WouldBlock
                        || e.kind() == std::io::ErrorKind::TimedOut =>
                {
                    self.read_positions();
                    if self
                        .idle_timeout
                        .is_some_and(|t| self.last_packet.elapsed() >= t)
                    {
                        self.finished = true;
                        if let Err(e) = self.asm.finish() {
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
}

fn unix_now_s() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// What a replay sent.
#[derive(Debug, Clone, Default)]
pub struct ReplayStats {
    /// Data packets sent.
    pub sent: u64,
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
    mut sent: impl FnMut(u64),
) -> Result<ReplayStats> {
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
        socket
            .send_to(d.payload, dest)
            .map_err(|e| Error::io(format!("udp send to {dest}"), e))?;
        if dest == to {
            stats.sent += 1;
        } else {
            stats.sent_positions += 1;
        }
        sent(stats.sent + stats.sent_positions);
    }
    stats.skipped.merge(reader.skipped());
    stats.capped_s = skipped_s;
    stats.duration_s = start.elapsed().as_secs_f64();
    Ok(stats)
}
