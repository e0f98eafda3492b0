//! Decoding throughput: the real HDL-32E capture, in memory, to scans of points.
//! `capture_to_points`: pcap bytes → records → UDP → packets → scans (whole path).
//! `packets_to_points`: pre-extracted 1206-byte payloads → scans (the decoder alone).
//! Needs the capture: LIDARTRACK_TEST_DATA (default `../shared/data`).
//! Run: `cargo bench --bench decode`.

use std::io::Cursor;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader};
use lidartrack::sensor::velodyne::{DecodeOptions, ScanAssembler};
use lidartrack::sensor::ScanSource;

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
    g.bench_function("capture_to_points_bytes", |b| {
        b.iter(|| {
            let reader = PcapReader::from_reader("bench", Cursor::new(bytes)).unwrap();
            let mut src = CaptureSource::from_reader(
                reader,
                DecodeOptions::default(),
                CaptureFilter::default(),
            );
            let mut n = 0usize;
            while let Some(s) = src.next_scan() {
                n += s.unwrap().points.len();
            }
            n
        })
    });
    g.throughput(Throughput::Elements(n_packets));
    g.bench_function("capture_to_points_packets", |b| {
        b.iter(|| {
            let reader = PcapReader::from_reader("bench", Cursor::new(bytes)).unwrap();
            let mut src = CaptureSource::from_reader(
                reader,
                DecodeOptions::default(),
                CaptureFilter::default(),
            );
            let mut n = 0usize;
            while let Some(s) = src.next_scan() {
                n += s.unwrap().points.len();
            }
            n
        })
    });
    g.bench_function("packets_to_points", |b| {
        b.iter(|| {
            let mut asm = ScanAssembler::new(DecodeOptions::default());
            let mut n = 0usize;
            for (t, p) in &packets {
                asm.push_packet(*t, p).unwrap();
                while let Some(s) = asm.pop_scan() {
                    n += s.points.len();
                }
            }
            asm.finish().unwrap();
            while let Some(s) = asm.pop_scan() {
                n += s.points.len();
            }
            n
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
