//! Fuzzes the Velodyne packet decoder and frame assembler: the input is cut into 1206-byte
//! packets. The first byte picks the model choice and whether block flags and azimuths are
//! forced valid (so the fuzzer spends its time in decoding, not in validation).
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::sensor::velodyne::{decode_packets, DecodeOptions, ModelChoice};
use lidartrack::types::SensorModel;

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let model = match (mode >> 1) & 3 {
        0 => ModelChoice::Auto,
        1 => ModelChoice::Fixed(SensorModel::Hdl32e),
        2 => ModelChoice::Fixed(SensorModel::Vlp16),
        _ => ModelChoice::Fixed(SensorModel::Vlp32c),
    };
    let force = mode & 1 == 1;
    let mut packets: Vec<Vec<u8>> = rest.chunks(1206).map(|c| c.to_vec()).collect();
    if force {
        for p in packets.iter_mut().filter(|p| p.len() == 1206) {
            for b in 0..12 {
                p[b * 100] = 0xFF;
                p[b * 100 + 1] = 0xEE;
                let az = u16::from_le_bytes([p[b * 100 + 2], p[b * 100 + 3]]) % 36000;
                p[b * 100 + 2..b * 100 + 4].copy_from_slice(&az.to_le_bytes());
            }
            let t = u32::from_le_bytes([p[1200], p[1201], p[1202], p[1203]]) % 3_600_000_000;
            p[1200..1204].copy_from_slice(&t.to_le_bytes());
            p[1204] = 0x37 + p[1204] % 3;
        }
    }
    let options = DecodeOptions {
        model,
        calibration: None,
        cut_azimuth_deg: (mode >> 3) as f64 * 20.0,
    };
    let _ = decode_packets(
        &options,
        packets
            .iter()
            .enumerate()
            .map(|(i, p)| (1.0e9 + i as f64 * 5e-4, p.as_slice())),
    );
});
