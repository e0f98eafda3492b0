//! Fuzzes the capture reader (pcap / pcapng, link layers, IPv4 UDP) and the Velodyne capture
//! source behind it: any bytes must give an error or scans, never a panic or a hang; and every
//! decoding kernel this CPU has must give the reference decoder's scans, bit for bit.
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::sensor::pcap::{CaptureFilter, CaptureSource, PcapReader};
use lidartrack::sensor::velodyne::reference::first_difference;
use lidartrack::sensor::velodyne::{DecodeOptions, KernelChoice};
use lidartrack::source::{ScanSource, SkipCounts};
use lidartrack::types::Scan;

/// What reading the capture with `kernel` gives: the scans up to the first error (and the
/// error), and the skips; `None` if the bytes are no capture.
fn read(data: &[u8], kernel: KernelChoice) -> Option<(Vec<Scan>, Option<String>, SkipCounts)> {
    let reader = PcapReader::from_reader("fuzz.pcap", std::io::Cursor::new(data.to_vec())).ok()?;
    let options = DecodeOptions {
        kernel,
        ..DecodeOptions::default()
    };
    let mut src = CaptureSource::from_reader(reader, options, CaptureFilter::default());
    let (mut scans, mut error) = (Vec::new(), None);
    while let Some(s) = src.next_scan() {
        match s {
            Ok(s) => scans.push(s),
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
        if scans.len() > 10_000 {
            break;
        }
    }
    let _ = src.pose_track();
    Some((scans, error, src.skipped()))
}

fuzz_target!(|data: &[u8]| {
    let Some(reference) = read(data, KernelChoice::Reference) else {
        return;
    };
    for kernel in KernelChoice::supported() {
        let (scans, error, skipped) = read(data, kernel).expect("read once already");
        if let Some(d) = first_difference(&scans, &reference.0) {
            panic!("{kernel} kernel: {d}");
        }
        assert_eq!(error, reference.1, "{kernel} kernel: error");
        assert_eq!(skipped, reference.2, "{kernel} kernel: skips");
    }
});
