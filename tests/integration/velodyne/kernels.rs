//! Every decoding kernel this CPU has against the reference decoder on the real captures
//! (HDL-32E drive, VLP-16 indoor, a VLP-16 capture with a wrong product byte), at two cut
//! angles: same scans, same points, bit for bit. Random packets of every model and return mode
//! are checked next to the kernels (`crates/lidartrack/src/sensor/velodyne/kernel/mod.rs`).

use std::path::Path;

use crate::common::data_file;
use lidartrack::sensor::pcap::PcapReader;
use lidartrack::sensor::velodyne::reference::first_difference;
use lidartrack::sensor::velodyne::{DecodeOptions, KernelChoice, ModelChoice, ScanAssembler};
use lidartrack::types::{Scan, SensorModel};

/// The data packets (port 2368) of a capture with their receive times.
fn capture_packets(path: &Path) -> Vec<(f64, Vec<u8>)> {
    let mut r = PcapReader::open(path).unwrap();
    let mut out = Vec::new();
    while let Some(d) = r.next_datagram() {
        if d.dst.port() == 2368 {
            out.push((d.time_s, d.payload.to_vec()));
        }
    }
    out
}

/// Decodes `packets`, handing every other scan's buffer back so that reused (dirty) buffers
/// are decoded into too.
fn run(options: &DecodeOptions, packets: &[(f64, Vec<u8>)]) -> Vec<Scan> {
    let mut asm = ScanAssembler::new(options.clone());
    let mut scans = Vec::new();
    for (t, p) in packets {
        asm.push_packet(*t, p).unwrap();
        while let Some(s) = asm.pop_scan() {
            if scans.len() % 2 == 1 {
                scans.push(Scan {
                    points: s.points.clone(),
                    ..s.clone()
                });
                asm.recycle(s.points);
            } else {
                scans.push(s);
            }
        }
    }
    asm.finish().unwrap();
    while let Some(s) = asm.pop_scan() {
        scans.push(s);
    }
    scans
}

fn real_captures(test: &str, kernels: &[KernelChoice]) {
    for (file, model) in [
        ("velodyne/hdl32e_drive.pcap", ModelChoice::Auto),
        ("velodyne/vlp16_indoor.pcap", ModelChoice::Auto),
        (
            "velodyne/vlp16_mislabelled_product.pcap",
            ModelChoice::Fixed(SensorModel::Vlp16),
        ),
    ] {
        let Some(path) = data_file(test, file) else {
            return;
        };
        let packets = capture_packets(&path);
        for cut in [0.0, 137.5] {
            let options = DecodeOptions {
                model,
                cut_azimuth_deg: cut,
                kernel: KernelChoice::Reference,
                ..DecodeOptions::default()
            };
            let reference = run(&options, &packets);
            let n: usize = reference.iter().map(|s| s.points.len()).sum();
            assert!(n > 10_000, "{file}: only {n} points");
            for &kernel in kernels {
                let scans = run(
                    &DecodeOptions {
                        kernel,
                        ..options.clone()
                    },
                    &packets,
                );
                if let Some(d) = first_difference(&scans, &reference) {
                    panic!("{file}, cut {cut}°, {kernel} kernel: {d}");
                }
            }
        }
    }
}

#[test]
fn every_kernel_matches_reference_on_real_captures() {
    let kernels = KernelChoice::supported();
    if !kernels.contains(&KernelChoice::Avx512) {
        eprintln!("no AVX-512 here: the AVX-512 kernel is not tested");
    }
    real_captures("every_kernel_matches_reference_on_real_captures", &kernels);
}
