//! Decoding throughput: the real HDL-32E capture, in memory, to scans of points.
//! - `capture_next_scan_*`: pcap bytes → records → UDP → packets → scans (the whole path), read
//!   with [`ScanSource::next_scan`]: every scan gets a fresh point buffer that the consumer drops.
//! - `capture_reuse_*`: the same whole path read with [`ScanSource::next_scan_into`], which hands
//!   the previous scan's buffer back for reuse (what a long-running consumer gets).
//! - `packets_to_points`: pre-extracted 1206-byte payloads → scans (the decoder alone, buffers
//!   recycled).
//!
//! Each whole-path bench is reported twice, as bytes of capture per second (`_bytes`) and as
//! data packets per second (`_packets`); an HDL-32E sends about 1,800 packets/s, so packets/s ÷
//! 1,800 is the factor over real time. Needs the capture: LIDARTRACK_TEST_DATA (default
//! `../shared/data`). Run: `cargo bench --bench decode`.

use std::io::Cursor;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader};
use lidartrack::sensor::velodyne::{DecodeOptions, ScanAssembler};
use lidartrack::source::ScanSource;
use lidartrack::types::Scan;

fn capture() -> Option<Vec<u8>> {
    let dir = std::env::var_os("LIDARTRACK_TEST_DATA")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data")));
    let path = dir.join("velodyne/hdl32e_drive.pcap");
    match std::fs::read(&path) {
        Ok(b) => Some(b),
        Err(e) => {
            eprintln!("SKIP decode bench: {}: {e}", path.display());
            None
        }
    }
}

fn source(bytes: &'static [u8]) -> CaptureSource {
    let reader = PcapReader::from_reader("bench", Cursor::new(bytes)).unwrap();
    CaptureSource::from_reader(reader, DecodeOptions::default(), CaptureFilter::default())
}

/// Whole path, a fresh buffer per scan.
fn next_scan_points(bytes: &'static [u8]) -> usize {
    let mut src = source(bytes);
    let mut n = 0usize;
    while let Some(s) = src.next_scan() {
        n += s.unwrap().points.len();
    }
    n
}

/// Whole path, buffers handed back: `src` is restarted on the capture (keeping its buffers) and
/// `scan` lives across iterations, as for one long stream.
fn reuse_points(bytes: &'static [u8], src: &mut CaptureSource, scan: &mut Scan) -> usize {
    src.restart(PcapReader::from_reader("bench", Cursor::new(bytes)).unwrap());
    let mut n = 0usize;
    while let Some(r) = src.next_scan_into(scan) {
        r.unwrap();
        n += scan.points.len();
    }
    n
}

fn bench(c: &mut Criterion) {
    let Some(bytes) = capture() else {
        return;
    };
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    let mut packets = Vec::new();
    let mut r = PcapReader::from_reader("bench", Cursor::new(bytes)).unwrap();
    while let Some(d) = r.next_datagram() {
        if d.dst.port() == 2368 {
            packets.push((d.time_s, d.payload.to_vec()));
        }
    }
    let n_packets = packets.len() as u64;

    let mut g = c.benchmark_group("hdl32e_capture");
    g.throughput(Throughput::Bytes(bytes.len() as u64));
    g.bench_function("capture_next_scan_bytes", |b| {
        b.iter(|| next_scan_points(bytes))
    });
    let mut src = source(bytes);
    let mut scan = Scan::default();
    g.bench_function("capture_reuse_bytes", |b| {
        b.iter(|| reuse_points(bytes, &mut src, &mut scan))
    });
    g.throughput(Throughput::Elements(n_packets));
    g.bench_function("capture_next_scan_packets", |b| {
        b.iter(|| next_scan_points(bytes))
    });
    g.bench_function("capture_reuse_packets", |b| {
        b.iter(|| reuse_points(bytes, &mut src, &mut scan))
    });
    let mut asm = ScanAssembler::new(DecodeOptions::default());
    g.bench_function("packets_to_points", |b| {
        b.iter(|| {
            asm.reset();
            let mut n = 0usize;
            for (t, p) in &packets {
                asm.push_packet(*t, p).unwrap();
                while let Some(s) = asm.pop_scan() {
                    n += s.points.len();
                    asm.recycle(s.points);
                }
            }
            asm.finish().unwrap();
            while let Some(s) = asm.pop_scan() {
                n += s.points.len();
                asm.recycle(s.points);
            }
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
