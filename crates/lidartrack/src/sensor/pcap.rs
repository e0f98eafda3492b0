//! Packet captures. In: a classic pcap or pcapng file (read with the `pcap-parser` crate) with
//! Ethernet (optionally VLAN-tagged), Linux cooked (SLL, SLL2), raw IPv4 or BSD loopback frames.
//! Out: IPv4 UDP datagrams with their record times ([`PcapReader`]), and, for Velodyne captures,
//! scans and GPS fixes ([`CaptureSource`], a [`ScanSource`]). Also writes classic pcap files of
//! UDP datagrams ([`PcapWriter`]).
//!
//! Bad input: a file that is not a capture, or whose header is cut short, is an error naming the
//! file and byte offset. Frames that are not IPv4 UDP, fragments, records cut short by the
//! snap length, and a truncated or corrupt tail are counted in [`SkipCounts`] (the tail also
//! gives a warning with its byte offset); everything before them is still read.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::net::{Ipv4Addr, SocketAddrV4};
use std::path::Path;

use pcap_parser::traits::PcapReaderIterator;
use pcap_parser::{Block, Linktype, PcapBlockOwned, PcapError};

use crate::error::{Error, Result};
use crate::sensor::velodyne::position::{parse_position_packet, pose_track, PositionFix};
use crate::sensor::velodyne::{DecodeOptions, ScanAssembler, VelodyneConfig};
use crate::sensor::SensorConfig;
use crate::source::{ScanSource, SkipCounts};
use crate::types::{PoseTrack, Scan, SensorModel};

const BUFFER: usize = 1 << 16;
const MAX_BUFFER: usize = 1 << 20;

/// One UDP datagram from a capture.
#[derive(Debug, Clone, Copy)]
pub struct Datagram<'a> {
    /// Record time, seconds (Unix time for captures made by tcpdump/Wireshark).
    pub time_s: f64,
    /// Source address and port.
    pub src: SocketAddrV4,
    /// Destination address and port.
    pub dst: SocketAddrV4,
    /// The UDP payload.
    pub payload: &'a [u8],
}

struct Interface {
    linktype: Linktype,
    resolution: u64,
    offset: u64,
}

/// What the blocks read so far say about the records to come: the link type and timestamp
/// precision of a legacy capture, the interfaces of the current pcapng section.
#[derive(Default)]
struct LinkLayers {
    legacy_link: Option<Linktype>,
    legacy_ns: bool,
    interfaces: Vec<Interface>,
}

/// Reads IPv4 UDP datagrams from a pcap or pcapng stream.
pub struct PcapReader {
    name: String,
    reader: Box<dyn PcapReaderIterator + Send>,
    links: LinkLayers,
    skipped: SkipCounts,
    warnings: Vec<String>,
    done: bool,
    /// Bytes of the record last returned, consumed at the next call: the datagram borrows its
    /// payload straight from the reader's buffer instead of a copy.
    unconsumed: usize,
    last_time: f64,
    /// A record has been returned (so `last_time` is a record's time).
    started: bool,
    /// Record times seen going backwards / jumping forward, for the warnings' first few.
    time_anomalies: [u64; 2],
}

/// A forward step between two record times longer than this, seconds, is warned about: a
/// sensor sends several packets a millisecond, so it is a paused, joined or corrupt capture
/// (a jump of 10⁶ s went unsaid before).
pub const MAX_RECORD_GAP_S: f64 = 60.0;

/// Record-time warnings named one by one, per kind; the rest are only counted.
const MAX_TIME_WARNINGS: u64 = 3;

enum Frame {
    Udp(f64, SocketAddrV4, SocketAddrV4, usize, usize),
    Skip(&'static str),
    Other,
}

/// Bytes of the smallest pcapng section header block (a legacy pcap header is 24).
const PCAPNG_MIN_HEADER: usize = 28;

/// The header length of the capture format whose magic number `head` starts with, if any.
fn header_len(head: &[u8]) -> Option<usize> {
    let magic: [u8; 4] = head.get(..4)?.try_into().ok()?;
    match magic {
        // Legacy pcap, µs or ns timestamps, either byte order.
        [0xd4, 0xc3, 0xb2, 0xa1]
        | [0xa1, 0xb2, 0xc3, 0xd4]
        | [0x4d, 0x3c, 0xb2, 0xa1]
        | [0xa1, 0xb2, 0x3c, 0x4d] => Some(24),
        // pcapng section header block type.
        [0x0a, 0x0d, 0x0d, 0x0a] => Some(PCAPNG_MIN_HEADER),
        _ => None,
    }
}

/// Longest parser detail kept in a warning: the pcapng parser's errors can carry the raw bytes
/// of the block (kilobytes), which tell a user nothing the byte offset does not.
const MAX_DETAIL_CHARS: usize = 120;

fn cut_detail(detail: &str) -> String {
    match detail.char_indices().nth(MAX_DETAIL_CHARS) {
        Some((i, _)) => format!("{}… ({} characters cut)", &detail[..i], detail.len() - i),
        None => detail.to_string(),
    }
}

impl PcapReader {
    /// Opens a capture file.
    pub fn open(path: &Path) -> Result<Self> {
        let f = crate::error::open_regular_file(path)?;
        Self::from_reader(&path.display().to_string(), f)
    }

    /// Reads a capture from any byte stream; `name` is used in messages.
    pub fn from_reader<R: Read + Send + 'static>(name: &str, mut r: R) -> Result<Self> {
        // The parser calls a cut header an unknown magic number; the first bytes say which it is.
        let mut head = [0u8; PCAPNG_MIN_HEADER];
        let mut got = 0;
        while got < head.len() {
            match r.read(&mut head[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Error::io(name, e)),
            }
        }
        if let Some(needed) = header_len(&head[..got]) {
            if got < needed {
                return Err(Error::format(
                    format!("{name}: byte 0"),
                    format!(
                        "capture header cut short (truncated file: {got} of its {needed} bytes)"
                    ),
                ));
            }
        }
        let r = std::io::Cursor::new(head[..got].to_vec()).chain(r);
        let reader = pcap_parser::create_reader(BUFFER, r).map_err(|e| {
            let what = match e {
                PcapError::Eof => "empty file, no capture header".to_string(),
                PcapError::Incomplete(_) | PcapError::UnexpectedEof => {
                    "capture header cut short (truncated file)".to_string()
                }
                PcapError::HeaderNotRecognized => {
                    "not a pcap or pcapng capture (unknown magic number)".to_string()
                }
                other => format!("cannot read the capture header: {other}"),
            };
            Error::format(format!("{name}: byte 0"), what)
        })?;
        Ok(Self {
            name: name.to_string(),
            reader,
            links: LinkLayers::default(),
            skipped: SkipCounts::default(),
            warnings: Vec::new(),
            done: false,
            unconsumed: 0,
            last_time: 0.0,
            started: false,
            time_anomalies: [0; 2],
        })
    }

    /// Records skipped so far, by reason.
    pub fn skipped(&self) -> &SkipCounts {
        &self.skipped
    }

    /// Warnings (a truncated or corrupt tail, with its byte offset).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Warns about (and counts) a record time `t` before the previous record's, or more than
    /// [`MAX_RECORD_GAP_S`] after it. The record is kept: the sensor's own packet times, not the
    /// capture's, time the points.
    fn check_record_time(&mut self, t: f64) {
        let dt = t - self.last_time;
        let (kind, reason, detail) = if dt < 0.0 {
            (
                0,
                "record time going backwards (record kept)",
                format!(
                    "record time {t:.6} s is {:.6} s before the previous record's",
                    -dt
                ),
            )
        } else if dt > MAX_RECORD_GAP_S {
            (
                1,
                "record time jumping forward (record kept)",
                format!(
                    "record time jumps forward by {dt:.3} s (more than {MAX_RECORD_GAP_S} s) \
                     from the previous record's"
                ),
            )
        } else {
            return;
        };
        self.skipped.add(reason);
        self.time_anomalies[kind] += 1;
        if self.time_anomalies[kind] <= MAX_TIME_WARNINGS {
            self.warnings.push(format!(
                "{}: byte {}: {detail}; the record is kept",
                self.name,
                self.reader.consumed()
            ));
        }
    }

    fn stop(&mut self, reason: &'static str, detail: String) {
        self.skipped.add(reason);
        self.warnings.push(format!(
            "{}: byte {}: {detail}; reading stopped there",
            self.name,
            self.reader.consumed()
        ));
        self.done = true;
    }

    /// The next IPv4 UDP datagram, `None` at the end. Never fails after the header: problems
    /// are counted and end the stream where it cannot go on.
    pub fn next_datagram(&mut self) -> Option<Datagram<'_>> {
        if self.unconsumed > 0 {
            self.reader.consume(self.unconsumed);
            self.unconsumed = 0;
        }
        let mut grown = false;
        // `data_at`, the address of the returned record's data: the payload is found again in
        // the reader's buffer from it, without parsing the record a second time.
        let (t, src, dst, start, end, data_at) = loop {
            if self.done {
                return None;
            }
            let (frame, data_at) = match self.reader.next() {
                Ok((offset, block)) => {
                    let (f, data_at) = self.links.frame(block);
                    if matches!(f, Frame::Udp(..)) {
                        self.unconsumed = offset;
                    } else {
                        self.reader.consume(offset);
                    }
                    (f, data_at)
                }
                Err(PcapError::Eof) => {
                    self.done = true;
                    return None;
                }
                Err(PcapError::Incomplete(_)) => {
                    if self.reader.refill().is_err() {
                        self.stop("unreadable capture tail", "read error".into());
                    }
                    continue;
                }
                Err(PcapError::UnexpectedEof) => {
                    self.stop("truncated record", "the last record is cut short".into());
                    continue;
                }
                Err(PcapError::BufferTooSmall) if !grown => {
                    grown = true;
                    if !self.reader.grow(MAX_BUFFER) {
                        self.stop("corrupt record", "record larger than 1 MiB".into());
                    }
                    continue;
                }
                Err(PcapError::BufferTooSmall) => {
                    self.stop(
                        "corrupt record",
                        "record larger than the 1 MiB buffer (corrupt length field?)".into(),
                    );
                    continue;
                }
                Err(e) => {
                    let msg = format!("corrupt record ({})", cut_detail(&e.to_string()));
                    self.stop("corrupt record", msg);
                    continue;
                }
            };
            match frame {
                Frame::Udp(t, src, dst, start, end) => break (t, src, dst, start, end, data_at),
                Frame::Skip(reason) => self.skipped.add(reason),
                Frame::Other => {}
            }
        };
        let t = if t.is_finite() { t } else { self.last_time };
        if self.started {
            self.check_record_time(t);
        }
        self.started = true;
        self.last_time = t;
        // The record just parsed is still in the reader's buffer (it is consumed at the next
        // call), which has not moved since: its data start `data_at − buffer start` bytes in.
        // Returning the payload from inside the loop above would keep the reader borrowed
        // across iterations; a bounds-checked `get` keeps this safe even if that failed.
        let buf = self.reader.data();
        let rel = data_at.wrapping_sub(buf.as_ptr() as usize);
        let payload = rel
            .checked_add(start)
            .zip(rel.checked_add(end))
            .and_then(|(a, b)| buf.get(a..b));
        Some(Datagram {
            time_s: t,
            src,
            dst,
            payload: payload.unwrap_or_default(),
        })
    }
}

impl LinkLayers {
    /// What `block` holds, learning the link layers it declares, and the address of its data
    /// (0 when it has none).
    fn frame(&mut self, block: PcapBlockOwned<'_>) -> (Frame, usize) {
        let mut data_at = 0usize;
        let frame = match block {
            PcapBlockOwned::LegacyHeader(h) => {
                self.legacy_link = Some(h.network);
                self.legacy_ns = h.is_nanosecond_precision();
                Frame::Other
            }
            PcapBlockOwned::Legacy(b) => {
                let t =
                    b.ts_sec as f64 + b.ts_usec as f64 * if self.legacy_ns { 1e-9 } else { 1e-6 };
                let link = self.legacy_link.unwrap_or(Linktype::ETHERNET);
                // The fraction is below one second; a larger one (0xFFFFFFFF µs is 71 minutes)
                // would shift the scan times silently.
                let frac_limit = if self.legacy_ns {
                    1_000_000_000
                } else {
                    1_000_000
                };
                if b.ts_usec >= frac_limit {
                    Frame::Skip("record timestamp fraction of a second or more")
                } else if b.caplen < b.origlen {
                    Frame::Skip("truncated record (snap length)")
                } else {
                    let len = (b.caplen as usize).min(b.data.len());
                    data_at = b.data.as_ptr() as usize;
                    parse_frame(link, &b.data[..len], t)
                }
            }
            PcapBlockOwned::NG(Block::SectionHeader(_)) => {
                self.interfaces.clear();
                Frame::Other
            }
            PcapBlockOwned::NG(Block::InterfaceDescription(idb)) => {
                self.interfaces.push(Interface {
                    linktype: idb.linktype,
                    resolution: idb.ts_resolution().unwrap_or(1_000_000),
                    offset: idb.ts_offset().max(0) as u64,
                });
                Frame::Other
            }
            PcapBlockOwned::NG(Block::EnhancedPacket(epb)) => {
                match self.interfaces.get(epb.if_id as usize) {
                    None => Frame::Skip("packet on an undeclared interface"),
                    Some(_) if epb.caplen < epb.origlen => {
                        Frame::Skip("truncated record (snap length)")
                    }
                    Some(i) => {
                        let t = epb.decode_ts_f64(i.offset, i.resolution.max(1));
                        let len = (epb.caplen as usize).min(epb.data.len());
                        data_at = epb.data.as_ptr() as usize;
                        parse_frame(i.linktype, &epb.data[..len], t)
                    }
                }
            }
            PcapBlockOwned::NG(Block::SimplePacket(spb)) => match self.interfaces.first() {
                None => Frame::Skip("packet on an undeclared interface"),
                Some(i) => {
                    let len = (spb.origlen as usize).min(spb.data.len());
                    data_at = spb.data.as_ptr() as usize;
                    parse_frame(i.linktype, &spb.data[..len], f64::NAN)
                }
            },
            PcapBlockOwned::NG(_) => Frame::Other,
        };
        (frame, data_at)
    }
}

fn be16(d: &[u8], o: usize) -> u16 {
    u16::from_be_bytes([d[o], d[o + 1]])
}

/// Finds the IPv4 UDP payload in a link-layer frame: its byte range in `data`.
fn parse_frame(link: Linktype, data: &[u8], t: f64) -> Frame {
    const TRUNC: Frame = Frame::Skip("truncated record");
    let ip_off = match link {
        Linktype::ETHERNET => {
            if data.len() < 14 {
                return TRUNC;
            }
            let mut et = be16(data, 12);
            let mut off = 14;
            while et == 0x8100 || et == 0x88A8 {
                if data.len() < off + 4 {
                    return TRUNC;
                }
                et = be16(data, off + 2);
                off += 4;
            }
            if et != 0x0800 {
                return Frame::Skip("non-IPv4 frame");
            }
            off
        }
        Linktype::LINUX_SLL => {
            if data.len() < 16 {
                return TRUNC;
            }
            if be16(data, 14) != 0x0800 {
                return Frame::Skip("non-IPv4 frame");
            }
            16
        }
        Linktype::LINUX_SLL2 => {
            if data.len() < 20 {
                return TRUNC;
            }
            if be16(data, 0) != 0x0800 {
                return Frame::Skip("non-IPv4 frame");
            }
            20
        }
        Linktype::RAW | Linktype::IPV4 => 0,
        Linktype::NULL => {
            if data.len() < 4 {
                return TRUNC;
            }
            let fam_le = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
            let fam_be = u32::from_be_bytes([data[0], data[1], data[2], data[3]]);
            if fam_le != 2 && fam_be != 2 {
                return Frame::Skip("non-IPv4 frame");
            }
            4
        }
        _ => return Frame::Skip("unsupported link type"),
    };
    let ip = &data[ip_off..];
    if ip.len() < 20 {
        return TRUNC;
    }
    if ip[0] >> 4 != 4 {
        return Frame::Skip("non-IPv4 frame");
    }
    let ihl = (ip[0] & 0x0F) as usize * 4;
    let total = be16(ip, 2) as usize;
    if ihl < 20 || total < ihl || ip.len() < ihl {
        return Frame::Skip("malformed IPv4 header");
    }
    if ip.len() < total {
        return TRUNC;
    }
    if ip[9] != 17 {
        return Frame::Skip("non-UDP packet");
    }
    if be16(ip, 6) & 0x3FFF != 0 {
        return Frame::Skip("IP fragment");
    }
    let src_ip = Ipv4Addr::new(ip[12], ip[13], ip[14], ip[15]);
    let dst_ip = Ipv4Addr::new(ip[16], ip[17], ip[18], ip[19]);
    let udp = &ip[ihl..total];
    if udp.len() < 8 {
        return TRUNC;
    }
    let ulen = be16(udp, 4) as usize;
    if ulen < 8 || ulen > udp.len() {
        return Frame::Skip("malformed UDP header");
    }
    let udp_off = ip_off + ihl;
    Frame::Udp(
        t,
        SocketAddrV4::new(src_ip, be16(udp, 0)),
        SocketAddrV4::new(dst_ip, be16(udp, 2)),
        udp_off + 8,
        udp_off + ulen,
    )
}

/// Writes a classic pcap (Ethernet, µs timestamps) of UDP datagrams.
pub struct PcapWriter<W: Write> {
    w: W,
    name: String,
    frame: Vec<u8>,
}

impl PcapWriter<BufWriter<File>> {
    /// Creates (or truncates) `path`.
    pub fn create(path: &Path) -> Result<Self> {
        let f = File::create(path).map_err(|e| Error::io(path, e))?;
        Self::new(BufWriter::new(f), &path.display().to_string())
    }
}

impl<W: Write> PcapWriter<W> {
    /// Starts a capture on `w` (writes the file header).
    pub fn new(mut w: W, name: &str) -> Result<Self> {
        let mut h = Vec::with_capacity(24);
        h.extend_from_slice(&0xa1b2_c3d4u32.to_le_bytes());
        h.extend_from_slice(&2u16.to_le_bytes());
        h.extend_from_slice(&4u16.to_le_bytes());
        h.extend_from_slice(&0i32.to_le_bytes());
        h.extend_from_slice(&0u32.to_le_bytes());
        h.extend_from_slice(&65535u32.to_le_bytes());
        h.extend_from_slice(&1u32.to_le_bytes()); // Ethernet
        w.write_all(&h).map_err(|e| Error::io(name, e))?;
        Ok(Self {
            w,
            name: name.to_string(),
            frame: Vec::with_capacity(2048),
        })
    }

    /// Appends one UDP datagram recorded at `time_s` (≥ 0).
    pub fn write_udp(
        &mut self,
        time_s: f64,
        src: SocketAddrV4,
        dst: SocketAddrV4,
        payload: &[u8],
    ) -> Result<()> {
        if payload.len() > 65_507 || time_s.is_nan() || time_s < 0.0 {
            return Err(Error::invalid(
                "pcap record",
                "payload over 65507 bytes or negative time",
            ));
        }
        let f = &mut self.frame;
        f.clear();
        f.extend_from_slice(&[0xFF; 6]); // broadcast, as Velodyne sensors send
        f.extend_from_slice(&[0x60, 0x76, 0x88, 0x00, 0x00, 0x01]);
        f.extend_from_slice(&0x0800u16.to_be_bytes());
        let total = (20 + 8 + payload.len()) as u16;
        let ip_start = f.len();
        f.extend_from_slice(&[0x45, 0]);
        f.extend_from_slice(&total.to_be_bytes());
        f.extend_from_slice(&[0, 0, 0x40, 0, 64, 17, 0, 0]);
        f.extend_from_slice(&src.ip().octets());
        f.extend_from_slice(&dst.ip().octets());
        let mut sum: u32 = 0;
        for c in f[ip_start..ip_start + 20].chunks(2) {
            sum += u16::from_be_bytes([c[0], c[1]]) as u32;
        }
        while sum > 0xFFFF {
            sum = (sum & 0xFFFF) + (sum >> 16);
        }
        let cs = !(sum as u16);
        f[ip_start + 10..ip_start + 12].copy_from_slice(&cs.to_be_bytes());
        f.extend_from_slice(&src.port().to_be_bytes());
        f.extend_from_slice(&dst.port().to_be_bytes());
        f.extend_from_slice(&(8 + payload.len() as u16).to_be_bytes());
        f.extend_from_slice(&[0, 0]); // no UDP checksum (allowed for IPv4)
        f.extend_from_slice(payload);
        let secs = time_s.floor();
        let usec = ((time_s - secs) * 1e6).round().min(999_999.0) as u32;
        let mut rec = Vec::with_capacity(16);
        rec.extend_from_slice(&(secs as u32).to_le_bytes());
        rec.extend_from_slice(&usec.to_le_bytes());
        rec.extend_from_slice(&(f.len() as u32).to_le_bytes());
        rec.extend_from_slice(&(f.len() as u32).to_le_bytes());
        self.w
            .write_all(&rec)
            .map_err(|e| Error::io(&self.name, e))?;
        self.w.write_all(f).map_err(|e| Error::io(&self.name, e))
    }

    /// Flushes and returns the inner writer.
    pub fn finish(mut self) -> Result<W> {
        self.w.flush().map_err(|e| Error::io(&self.name, e))?;
        Ok(self.w)
    }
}

/// Which datagrams of a capture are Velodyne packets.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CaptureFilter {
    /// Destination port of data packets.
    pub data_port: u16,
    /// Destination port of position packets.
    pub position_port: u16,
    /// Only this source address, if set.
    pub source: Option<Ipv4Addr>,
}

impl Default for CaptureFilter {
    fn default() -> Self {
        Self {
            data_port: 2368,
            position_port: 8308,
            source: None,
        }
    }
}

impl CaptureFilter {
    /// The filter of the `[velodyne]` configuration section.
    pub fn from_config(v: &VelodyneConfig) -> Result<Self> {
        let source = if v.source_address.is_empty() {
            None
        } else {
            Some(v.source_address.parse().map_err(|_| {
                Error::invalid(
                    "velodyne.source_address",
                    format!("'{}' is not an IPv4 address", v.source_address),
                )
            })?)
        };
        Ok(Self {
            data_port: v.data_port,
            position_port: v.position_port,
            source,
        })
    }
}

/// Velodyne scans from a capture file, with its GPS fixes.
pub struct CaptureSource {
    reader: PcapReader,
    asm: ScanAssembler,
    filter: CaptureFilter,
    fixes: Vec<PositionFix>,
    skipped: SkipCounts,
    finished: bool,
}

impl CaptureSource {
    /// Opens `path` for decoding.
    pub fn open(path: &Path, options: DecodeOptions, filter: CaptureFilter) -> Result<Self> {
        Ok(Self::from_reader(PcapReader::open(path)?, options, filter))
    }

    /// Decodes from an already opened reader.
    pub fn from_reader(reader: PcapReader, options: DecodeOptions, filter: CaptureFilter) -> Self {
        Self {
            reader,
            asm: ScanAssembler::new(options),
            filter,
            fixes: Vec::new(),
            skipped: SkipCounts::default(),
            finished: false,
        }
    }

    /// Starts decoding another capture (for example the next file of a recording split into
    /// several) with the same settings, as a new source would, but reusing the point buffers
    /// already allocated. Fixes, skips, warnings and unread scans of the previous capture are
    /// dropped.
    pub fn restart(&mut self, reader: PcapReader) {
        self.reader = reader;
        self.asm.reset();
        self.fixes.clear();
        self.skipped = SkipCounts::default();
        self.finished = false;
    }

    /// Opens `path` with the configuration's `[velodyne]` and `[sensor]` settings.
    pub fn from_config(
        path: &Path,
        velodyne: &VelodyneConfig,
        sensor: &SensorConfig,
    ) -> Result<Self> {
        Self::open(
            path,
            DecodeOptions::from_config(velodyne, sensor)?,
            CaptureFilter::from_config(velodyne)?,
        )
    }

    /// GPS fixes read so far (all of them once the scans are exhausted).
    pub fn positions(&self) -> &[PositionFix] {
        &self.fixes
    }

    /// A coarse ego pose track from the valid `$GPRMC` fixes read so far.
    pub fn pose_track(&self) -> Option<PoseTrack> {
        pose_track(&self.fixes)
    }

    /// The model being decoded, once decided.
    pub fn model(&self) -> Option<SensorModel> {
        self.asm.model()
    }

    /// Warnings of the capture reader and the decoder.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = self.reader.warnings().to_vec();
        w.extend_from_slice(self.asm.warnings());
        w
    }

    /// Packets found missing from the sensor's timestamp sequence.
    pub fn lost_packets(&self) -> u64 {
        self.asm.lost_packets()
    }

    fn step(&mut self) -> Result<bool> {
        let Some(d) = self.reader.next_datagram() else {
            return Ok(false);
        };
        if self.filter.source.is_some_and(|s| s != *d.src.ip()) {
            self.skipped.add("packet from another source address");
        } else if d.dst.port() == self.filter.data_port {
            self.asm.push_packet(d.time_s, d.payload)?;
        } else if d.dst.port() == self.filter.position_port {
            match parse_position_packet(d.payload, d.time_s) {
                Ok(fix) => self.fixes.push(fix),
                Err(reason) => self.skipped.add(reason),
            }
        } else {
            self.skipped.add("non-Velodyne UDP packet (other port)");
        }
        Ok(true)
    }
}

impl ScanSource for CaptureSource {
    fn next_scan(&mut self) -> Option<Result<Scan>> {
        loop {
            if let Some(s) = self.asm.pop_scan() {
                return Some(Ok(s));
            }
            if self.finished {
                return None;
            }
            match self.step() {
                Ok(true) => {}
                Ok(false) => {
                    self.finished = true;
                    if let Err(e) = self.asm.finish() {
                        return Some(Err(e));
                    }
                }
                Err(e) => {
                    self.finished = true;
                    return Some(Err(e));
                }
            }
        }
    }

    fn warnings(&self) -> Vec<String> {
        CaptureSource::warnings(self)
    }

    fn skipped(&self) -> SkipCounts {
        let mut s = self.reader.skipped().clone();
        s.merge(&self.skipped);
        s.merge(self.asm.skipped());
        s
    }

    fn recycle(&mut self, scan: Scan) {
        self.asm.recycle(scan.points);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn timestamp_fractions_of_a_second_or_more_are_skipped_and_counted() {
        use std::net::{Ipv4Addr, SocketAddrV4};
        let a = SocketAddrV4::new(Ipv4Addr::new(192, 168, 1, 201), 2368);
        let mut w = super::PcapWriter::new(Vec::new(), "mem").unwrap();
        w.write_udp(1.0, a, a, &[1u8; 10]).unwrap();
        w.write_udp(2.0, a, a, &[2u8; 10]).unwrap();
        let mut bytes = w.finish().unwrap();
        // First record header after the 24-byte file header: ts_sec, then ts_usec.
        bytes[28..32].copy_from_slice(&u32::MAX.to_le_bytes());
        let mut r = super::PcapReader::from_reader("t.pcap", std::io::Cursor::new(bytes)).unwrap();
        let d = r.next_datagram().expect("the second record");
        assert_eq!((d.payload[0], d.time_s), (2, 2.0));
        assert!(r.next_datagram().is_none());
        assert_eq!(r.skipped().total(), 1, "{}", r.skipped());
        assert!(r.skipped().to_string().contains("fraction of a second"));
    }

    #[test]
    fn a_cut_header_is_called_cut_and_a_foreign_file_foreign() {
        let open = |b: &[u8]| {
            super::PcapReader::from_reader("t.cap", std::io::Cursor::new(b.to_vec()))
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default()
        };
        let pcap = super::PcapWriter::new(Vec::new(), "mem")
            .unwrap()
            .finish()
            .unwrap();
        assert_eq!(pcap.len(), 24);
        assert_eq!(
            open(&pcap),
            "",
            "a header-only pcap is a capture without records"
        );
        let e = open(&pcap[..10]);
        assert!(
            e.contains("t.cap: byte 0") && e.contains("10 of its 24 bytes"),
            "{e}"
        );
        // The start of a pcapng section header block: type, length 28, byte-order magic.
        let ng = [0x0a, 0x0d, 0x0d, 0x0a, 28, 0, 0, 0, 0x4d, 0x3c, 0x2b, 0x1a];
        let e = open(&ng);
        assert!(e.contains("12 of its 28 bytes"), "{e}");
        assert!(open(b"GIF89a and more bytes of a picture").contains("unknown magic number"));
        assert!(open(b"").contains("empty file"));
    }

    #[test]
    fn long_parser_details_are_cut() {
        let long = "ab".repeat(2000);
        let cut = super::cut_detail(&long);
        assert!(
            cut.len() < 200 && cut.ends_with("(3880 characters cut)"),
            "{cut}"
        );
        assert_eq!(super::cut_detail("short"), "short");
    }
}
