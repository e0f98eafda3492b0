//! Record times of a capture that run backwards or jump by 10^6 s (issue 32): `convert` and
//! `run` go on (the sensor's own packet times time the points) but warn, naming the capture and
//! the byte, and count them in the summary.

use super::{s, succeeds};

/// Adds `delta_s(k)` to the record time (whole seconds field) of every record `k` of a legacy
/// pcap.
fn shift_records(bytes: &mut [u8], delta_s: impl Fn(usize) -> i64) {
    let mut at = 24;
    let mut k = 0;
    while at + 16 <= bytes.len() {
        let sec = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as i64 + delta_s(k);
        bytes[at..at + 4].copy_from_slice(&(sec as u32).to_le_bytes());
        let incl = u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap()) as usize;
        at += 16 + incl;
        k += 1;
    }
}

#[test]
fn record_times_backwards_or_jumping_are_warned_about_and_counted() {
    let tmp = tempfile::tempdir().unwrap();
    let pcap = tmp.path().join("sim.pcap");
    succeeds(&[
        "simulate",
        "--scenario",
        "behind-pole",
        "--frames",
        "3",
        "--out",
        s(&tmp.path().join("sim")),
        "--pcap",
        s(&pcap),
    ]);
    let mut bytes = std::fs::read(&pcap).unwrap();
    assert_eq!(
        &bytes[0..4],
        &[0xd4, 0xc3, 0xb2, 0xa1],
        "a little-endian pcap"
    );
    // From 100 s on; record 100 a million seconds late, record 300 five seconds early.
    shift_records(&mut bytes, |k| match k {
        100 => 1_000_100,
        300 => 95,
        _ => 100,
    });
    std::fs::write(&pcap, &bytes).unwrap();

    let out = tmp.path().join("conv");
    let (_, stderr) = succeeds(&["convert", s(&pcap), "--out", s(&out)]);
    let name = s(&pcap);
    assert!(
        stderr.contains(&format!("warning: {name}: byte"))
            && stderr.contains("record time jumps forward by 1000000.0")
            && stderr.contains("s before the previous record's"),
        "{stderr}"
    );
    assert!(
        stderr.contains("record time going backwards (record kept)")
            && stderr.contains("1 record time jumping forward (record kept)"),
        "{stderr}"
    );

    let out = tmp.path().join("run");
    let (stdout, stderr) = succeeds(&["run", "--input", s(&pcap), "--out", s(&out)]);
    assert!(
        stderr.contains("record time jumps forward by 1000000.0"),
        "{stderr}"
    );
    assert!(
        stdout.contains("1 record time jumping forward (record kept)"),
        "{stdout}"
    );
}
