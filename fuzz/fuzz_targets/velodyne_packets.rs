//! Fuzzes the Velodyne packet decoder and frame assembler: any bytes must decode without a
//! panic, and every kernel this CPU has must give what the reference decoder gives, bit for
//! bit (scans, points, skips, warnings, model, or the same error).
//!
//! Input: a header of two bytes, then 1206-byte packets. Header byte 0 picks the model choice
//! (bits 1–2), whether block flags, azimuths, timestamps and return mode are forced valid (bit
//! 0, so the fuzzer spends its time in decoding, not in validation), and the cut angle (bits
//! 3–7, × 20°). Header byte 1, when not 0, seeds rotation, distance and offset corrections for
//! every laser of the built-in calibration (the kernels hold each correction in its own lane).
#![no_main]

use libfuzzer_sys::fuzz_target;
use lidartrack::error::Result;
use lidartrack::sensor::velodyne::packet::model_of_product_byte;
use lidartrack::sensor::velodyne::reference::first_difference;
use lidartrack::sensor::velodyne::{
    decode_packets, Calibration, DecodeOptions, Decoded, KernelChoice, ModelChoice,
};
use lidartrack::types::SensorModel;

/// The built-in calibration of `model` with corrections drawn from `seed` (an xorshift).
fn calibration(model: SensorModel, seed: u8) -> Option<Calibration> {
    let mut calib = Calibration::builtin(model).ok()?;
    let mut x = 0x9E37_79B9_7F4A_7C15u64 ^ seed as u64;
    let mut below = |n: u64| {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x % n
    };
    for l in &mut calib.lasers {
        l.rot_rad = (below(2000) as f64 - 1000.0) * 1e-4;
        l.dist_correction_m = (below(200) as f64 - 100.0) * 1e-3;
        l.vert_offset_m = below(50) as f64 * 1e-3;
        l.horiz_offset_m = (below(100) as f64 - 50.0) * 1e-3;
    }
    Some(calib)
}

fn decode(options: &DecodeOptions, packets: &[Vec<u8>]) -> Result<Decoded> {
    decode_packets(
        options,
        packets
            .iter()
            .enumerate()
            .map(|(i, p)| (1.0e9 + i as f64 * 5e-4, p.as_slice())),
    )
}

fuzz_target!(|data: &[u8]| {
    let [mode, seed, rest @ ..] = data else {
        return;
    };
    let (mode, seed) = (*mode, *seed);
    let fixed = match (mode >> 1) & 3 {
        0 => None,
        1 => Some(SensorModel::Hdl32e),
        2 => Some(SensorModel::Vlp16),
        _ => Some(SensorModel::Vlp32c),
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
    // A calibration is per model: with the model from the product byte, take the first
    // packet's (an HDL-32E's when it names none; a mismatch is then an error for all kernels).
    let calibration_model = fixed
        .or_else(|| model_of_product_byte(*packets.first()?.get(1205)?))
        .unwrap_or(SensorModel::Hdl32e);
    let options = DecodeOptions {
        model: fixed.map_or(ModelChoice::Auto, ModelChoice::Fixed),
        calibration: if seed == 0 {
            None
        } else {
            calibration(calibration_model, seed)
        },
        cut_azimuth_deg: (mode >> 3) as f64 * 20.0,
        kernel: KernelChoice::Reference,
    };
    let reference = decode(&options, &packets);
    for kernel in KernelChoice::supported() {
        let got = decode(
            &DecodeOptions {
                kernel,
                ..options.clone()
            },
            &packets,
        );
        match (&got, &reference) {
            (Ok(g), Ok(r)) => {
                if let Some(d) = first_difference(&g.scans, &r.scans) {
                    panic!("{kernel} kernel: {d}");
                }
                assert_eq!(g.skipped, r.skipped, "{kernel} kernel: skips");
                assert_eq!(g.warnings, r.warnings, "{kernel} kernel: warnings");
                assert_eq!(g.model, r.model, "{kernel} kernel: model");
            }
            (Err(g), Err(r)) => assert_eq!(g.to_string(), r.to_string(), "{kernel} kernel"),
            _ => panic!(
                "{kernel} kernel: {:?}, the reference: {:?}",
                got.as_ref().map(|d| d.scans.len()),
                reference.as_ref().map(|d| d.scans.len())
            ),
        }
    }
});
