//! The decoding kernels and the choice between them: one firing sequence in, its points out.
//!
//! In: the per-channel constants (from [`super::reference`]'s channel table, transposed into
//! [`Lanes`]), one firing sequence's channel records, its block azimuth and step, and the time
//! since the scan's start; the [`KernelChoice`] of the [`super::DecodeOptions`]. Out: the kept
//! returns as [`Point`]s in the spare capacity the assembler hands over, and their count.
//!
//! Three kernels compute the same points, bit for bit, as the reference decoder: the portable
//! one (`portable`, plain loops the compiler vectorises), AVX2 (`avx2`, 8 channels per
//! register) and AVX-512 (`avx512`, 16). The crate is built for baseline x86-64, so the SIMD
//! kernels are chosen at run time, once per decoder: `Auto` takes the best the CPU has, and an
//! explicit choice lets tests and fuzzers run every kernel the CPU has against the reference.
//! Kept apart from the assembler because none of this knows about scans, cuts or packet loss.

mod portable;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;

use std::fmt;
use std::mem::MaybeUninit;
use std::sync::OnceLock;

pub(super) use portable::Kernel;

use super::packet::CHANNELS;
use super::reference::Channel;
use crate::error::{Error, Result};
use crate::types::Point;

/// Which code decodes the returns ([`super::DecodeOptions::kernel`]). Every kernel gives the
/// same points, bit for bit; they differ only in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum KernelChoice {
    /// The fastest kernel the CPU has: AVX-512, else AVX2, else portable.
    #[default]
    Auto,
    /// Plain Rust loops, vectorised by the compiler for the build's target: runs anywhere.
    Portable,
    /// 256-bit AVX2 (x86-64 with AVX2).
    Avx2,
    /// 512-bit AVX-512 (x86-64 with AVX-512 F, BW and VBMI).
    Avx512,
    /// The reference decoder ([`super::reference`]): one return at a time, with no table and
    /// no SIMD; the statement the kernels are checked against, not meant for speed.
    Reference,
}

impl KernelChoice {
    /// The kernels (not `Auto`, not the reference) this CPU can run, the one `Auto` takes last.
    pub fn supported() -> Vec<KernelChoice> {
        [Self::Portable, Self::Avx2, Self::Avx512]
            .into_iter()
            .filter(|k| k.is_supported())
            .collect()
    }

    /// Whether this CPU can run the choice (`Auto`, `Portable` and `Reference` always can).
    pub fn is_supported(self) -> bool {
        match self {
            Self::Auto | Self::Portable | Self::Reference => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => avx512::available(),
            #[cfg(not(target_arch = "x86_64"))]
            Self::Avx2 | Self::Avx512 => false,
        }
    }

    /// The kernel `Auto` stands for on this CPU.
    pub fn best() -> KernelChoice {
        *Self::supported()
            .last()
            .expect("the portable kernel always runs")
    }

    /// The kernel to decode with: `Auto` resolved, a kernel the CPU lacks refused.
    pub(super) fn resolve(self) -> Result<KernelChoice> {
        if self == Self::Auto {
            return Ok(Self::best());
        }
        if !self.is_supported() {
            let needs = match self {
                Self::Avx512 => "an x86-64 CPU with AVX-512 F, BW and VBMI",
                _ => "an x86-64 CPU with AVX2",
            };
            let has: Vec<String> = Self::supported().iter().map(|k| k.to_string()).collect();
            return Err(Error::invalid(
                "velodyne kernel",
                format!(
                    "the {self} kernel needs {needs}, which this machine is not; it runs {} \
                     (auto picks the best of them)",
                    has.join(", ")
                ),
            ));
        }
        Ok(self)
    }
}

impl fmt::Display for KernelChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Auto => "auto",
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
            Self::Reference => "reference",
        })
    }
}

/// Azimuths on the sensor's 0.01° grid.
pub(super) const AZIMUTHS: usize = 36000;

/// `(cos, sin)` of every azimuth on the 0.01° grid: the values the reference decoder computes
/// per point, computed once.
pub(super) fn trig_table() -> &'static [(f32, f32); AZIMUTHS] {
    static TABLE: OnceLock<Box<[(f32, f32); AZIMUTHS]>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Box::new([(0f32, 0f32); AZIMUTHS]);
        for (i, e) in t.iter_mut().enumerate() {
            let a = (i as f64 * 0.01).to_radians();
            *e = (a.cos() as f32, a.sin() as f32);
        }
        t
    })
}

/// The per-channel constants again, as structure of arrays (one array per quantity, indexed by
/// channel) so the decoding loops run over whole firing sequences in SIMD lanes.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Lanes {
    frac: [f32; CHANNELS],
    offset_s: [f32; CHANNELS],
    cos_rot: [f32; CHANNELS],
    sin_rot: [f32; CHANNELS],
    rot_rad: [f32; CHANNELS],
    sin_vert: [f32; CHANNELS],
    cos_vert: [f32; CHANNELS],
    /// vert_offset_m × sin_vert and × cos_vert: the same products the reference decoder forms per
    /// point, formed once.
    vert_sin: [f32; CHANNELS],
    vert_cos: [f32; CHANNELS],
    horiz_offset_m: [f32; CHANNELS],
    dist_correction_m: [f32; CHANNELS],
    ring: [u16; CHANNELS],
    /// `ring` as the 4-byte word that holds it in a stored `Point` (high half: padding).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    ring_word: [u32; CHANNELS],
}

impl Lanes {
    /// The channel table of the reference decoder, transposed.
    pub(super) fn of(chan: &[Channel; CHANNELS]) -> Self {
        let mut l = Lanes::default();
        for (j, c) in chan.iter().enumerate() {
            l.frac[j] = c.frac;
            l.offset_s[j] = c.offset_s;
            l.cos_rot[j] = c.cos_rot;
            l.sin_rot[j] = c.sin_rot;
            l.rot_rad[j] = c.rot_rad;
            l.sin_vert[j] = c.sin_vert;
            l.cos_vert[j] = c.cos_vert;
            l.vert_sin[j] = c.vert_offset_m * c.sin_vert;
            l.vert_cos[j] = c.vert_offset_m * c.cos_vert;
            l.horiz_offset_m[j] = c.horiz_offset_m;
            l.dist_correction_m[j] = c.dist_correction_m;
            l.ring[j] = c.ring;
            l.ring_word[j] = c.ring as u32;
        }
        l
    }
}

/// The kernel's working arrays for one firing sequence (the first `N` entries are used).
#[derive(Debug, Clone, Copy)]
pub(super) struct Scratch {
    idx: [i32; CHANNELS],
    cos: [f32; CHANNELS],
    sin: [f32; CHANNELS],
    /// cos/sin of (azimuth − rotation correction).
    cw: [f32; CHANNELS],
    sw: [f32; CHANNELS],
    azimuth_rad: [f32; CHANNELS],
    time_s: [f32; CHANNELS],
    d: [f32; CHANNELS],
    intensity: [f32; CHANNELS],
    range: [f32; CHANNELS],
    x: [f32; CHANNELS],
    y: [f32; CHANNELS],
    z: [f32; CHANNELS],
    keep: [[bool; CHANNELS]; 2],
}

impl Default for Scratch {
    fn default() -> Self {
        Self {
            idx: [0; CHANNELS],
            cos: [0.0; CHANNELS],
            sin: [0.0; CHANNELS],
            cw: [0.0; CHANNELS],
            sw: [0.0; CHANNELS],
            azimuth_rad: [0.0; CHANNELS],
            time_s: [0.0; CHANNELS],
            d: [0.0; CHANNELS],
            intensity: [0.0; CHANNELS],
            range: [0.0; CHANNELS],
            x: [0.0; CHANNELS],
            y: [0.0; CHANNELS],
            z: [0.0; CHANNELS],
            keep: [[false; CHANNELS]; 2],
        }
    }
}

/// Decodes one firing sequence with `kernel` (resolved: a SIMD kernel only where the CPU has
/// it; anything other than AVX2 or AVX-512 runs the portable kernel): channels `lo..lo + per_seq`
/// of `first` (and, in dual mode, of `second`, the strongest-return block), at block azimuth
/// `a` with `step` to the next column and `base_dt` seconds after the scan's start. `out` has
/// room for `2 per_seq` points (dual mode needs all of it).
///
/// Returns how many points were kept; every kernel writes `out[..kept]`, and kept ≤ out.len().
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn firing_sequence(
    kernel: KernelChoice,
    k: &Kernel,
    l: &Lanes,
    sc: &mut Scratch,
    pair: &mut [[Point; CHANNELS]; 2],
    dual: bool,
    per_seq: usize,
    lo: usize,
    out: &mut [MaybeUninit<Point>],
    first: &[u8],
    second: &[u8],
    a: f32,
    step: f32,
    base_dt: f32,
) -> usize {
    // The four instances (return mode × sequence width) of one SIMD kernel module.
    #[cfg(target_arch = "x86_64")]
    macro_rules! run_simd {
        ($m:ident) => {
            match (dual, per_seq) {
                (false, 32) => $m::single::<32>(k, l, lo, out, first, a, step, base_dt),
                (false, _) => $m::single::<16>(k, l, lo, out, first, a, step, base_dt),
                (true, 32) => $m::dual::<32>(k, l, lo, out, first, second, a, step, base_dt),
                (true, _) => $m::dual::<16>(k, l, lo, out, first, second, a, step, base_dt),
            }
        };
    }
    #[cfg(target_arch = "x86_64")]
    if kernel == KernelChoice::Avx512 {
        // SAFETY: a resolved choice is only Avx512 where the CPU has AVX-512 F, BW and VBMI
        // (`KernelChoice::resolve`, `avx512::available`).
        return unsafe { run_simd!(avx512) };
    }
    #[cfg(target_arch = "x86_64")]
    if kernel == KernelChoice::Avx2 {
        // SAFETY: a resolved choice is only Avx2 where the CPU has AVX2 (`KernelChoice::resolve`).
        return unsafe { run_simd!(avx2) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = kernel;
    match (dual, per_seq) {
        (false, 32) => k.single::<32>(l, sc, lo, out, first, a, step, base_dt),
        (false, _) => k.single::<16>(l, sc, lo, out, first, a, step, base_dt),
        (true, 32) => k.dual::<32>(l, sc, pair, lo, out, first, second, a, step, base_dt),
        (true, _) => k.dual::<16>(l, sc, pair, lo, out, first, second, a, step, base_dt),
    }
}

#[cfg(test)]
mod tests {
    //! Every kernel this CPU has against the reference decoder, on random packets of every model
    //! and return mode: same scans, same points, bit for bit (the real captures are in
    //! tests/velodyne_kernels.rs). And which kernel runs.

    use super::*;
    use crate::sensor::velodyne::calibration::Calibration;
    use crate::sensor::velodyne::packet::{
        product_byte_of, ReturnMode, Timing, BLOCK_LEN, DATA_PACKET_LEN,
    };
    use crate::sensor::velodyne::reference::first_difference;
    use crate::sensor::velodyne::{DecodeOptions, ModelChoice, ScanAssembler};
    use crate::types::{Scan, SensorModel};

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
        assert_eq!(asm.kernel(), Some(options.kernel.resolve().unwrap()));
        while let Some(s) = asm.pop_scan() {
            scans.push(s);
        }
        scans
    }

    /// A small deterministic generator (xorshift), so the random packets are reproducible.
    pub(super) struct Rng(pub(super) u64);

    impl Rng {
        pub(super) fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        pub(super) fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
    }

    /// Random but well-formed packets of `model`: azimuth advancing with jitter, occasional
    /// jumps and wraps, distances with many zeros, dual-mode pairs that often repeat.
    fn random_packets(rng: &mut Rng, model: SensorModel, mode: ReturnMode) -> Vec<(f64, Vec<u8>)> {
        let timing = Timing::of(model).unwrap();
        let period_us = timing.packet_period_s(mode) * 1e6;
        let cols = if mode == ReturnMode::Dual { 6 } else { 12 };
        let step = (timing.block_s * 10.0 * 36000.0).round() as u64; // 10 Hz
        let mut az = rng.below(36000);
        let mut toh = 3_599_000_000u64; // crosses the hour
        let mut out = Vec::new();
        for i in 0..600 {
            let mut p = vec![0u8; DATA_PACKET_LEN];
            for c in 0..cols {
                let a = if rng.below(200) == 0 {
                    rng.below(36000) // a corrupt jump
                } else {
                    az
                };
                az = (az + step + rng.below(3)) % 36000;
                let blocks = if mode == ReturnMode::Dual {
                    vec![2 * c, 2 * c + 1]
                } else {
                    vec![c]
                };
                let mut prev = [0u8; 96];
                for (r, &b) in blocks.iter().enumerate() {
                    let o = b * BLOCK_LEN;
                    p[o] = 0xFF;
                    p[o + 1] = 0xEE;
                    p[o + 2..o + 4].copy_from_slice(&(a as u16).to_le_bytes());
                    for j in 0..96 {
                        p[o + 4 + j] = if r == 1 && rng.below(2) == 0 {
                            prev[j]
                        } else if j % 3 != 2 && rng.below(4) == 0 {
                            0
                        } else {
                            rng.below(256) as u8
                        };
                    }
                    prev.copy_from_slice(&p[o + 4..o + 100]);
                }
            }
            p[1200..1204].copy_from_slice(&((toh % 3_600_000_000) as u32).to_le_bytes());
            p[1204] = mode.to_byte();
            p[1205] = product_byte_of(model).unwrap();
            // occasional loss and duplicates
            toh += match rng.below(50) {
                0 => 3 * period_us as u64,
                1 => 0,
                _ => period_us.round() as u64,
            };
            out.push((1_700_000_000.0 + i as f64 * period_us * 1e-6, p));
        }
        out
    }

    #[test]
    fn every_kernel_matches_reference_on_random_packets() {
        for kernel in KernelChoice::supported() {
            let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
            for model in [SensorModel::Hdl32e, SensorModel::Vlp16, SensorModel::Vlp32c] {
                for mode in [ReturnMode::Strongest, ReturnMode::Last, ReturnMode::Dual] {
                    // a calibration with rotation, distance and offset corrections on every laser
                    let mut calib = Calibration::builtin(model).unwrap();
                    for l in &mut calib.lasers {
                        l.rot_rad = (rng.below(2000) as f64 - 1000.0) * 1e-4;
                        l.dist_correction_m = (rng.below(200) as f64 - 100.0) * 1e-3;
                        l.vert_offset_m = rng.below(50) as f64 * 1e-3;
                        l.horiz_offset_m = (rng.below(100) as f64 - 50.0) * 1e-3;
                    }
                    for calibration in [None, Some(calib)] {
                        let options = DecodeOptions {
                            model: ModelChoice::Fixed(model),
                            calibration: calibration.clone(),
                            cut_azimuth_deg: rng.below(360) as f64,
                            kernel,
                        };
                        let packets = random_packets(&mut rng, model, mode);
                        let what = format!(
                            "{kernel}: {model} {mode:?} calibrated {}",
                            calibration.is_some()
                        );
                        let scans = run(&options, &packets);
                        let reference = run(
                            &DecodeOptions {
                                kernel: KernelChoice::Reference,
                                ..options
                            },
                            &packets,
                        );
                        if let Some(d) = first_difference(&scans, &reference) {
                            panic!("{what}: {d}");
                        }
                        let n: usize = scans.iter().map(|s| s.points.len()).sum();
                        assert!(n > 100_000, "{what}: only {n} points");
                    }
                }
            }
        }
    }

    /// `Auto` is the AVX-512 kernel where the CPU has it: say so when it does not, so a test run
    /// is known to have checked it or not.
    #[test]
    fn auto_picks_the_best_kernel() {
        let supported = KernelChoice::supported();
        assert_eq!(supported[0], KernelChoice::Portable);
        assert_eq!(KernelChoice::Auto.resolve().unwrap(), KernelChoice::best());
        assert_eq!(KernelChoice::best(), *supported.last().unwrap());
        #[cfg(target_arch = "x86_64")]
        {
            assert_eq!(
                KernelChoice::best() == KernelChoice::Avx512,
                avx512::available()
            );
            assert_eq!(
                KernelChoice::Avx2.is_supported(),
                std::arch::is_x86_feature_detected!("avx2")
            );
        }
        for k in [KernelChoice::Portable, KernelChoice::Reference] {
            assert_eq!(k.resolve().unwrap(), k);
        }
        if !KernelChoice::Avx512.is_supported() {
            eprintln!("no AVX-512 here: the AVX-512 kernel is not tested");
        }
    }

    #[test]
    fn a_kernel_the_cpu_lacks_is_refused() {
        let packets = random_packets(&mut Rng(7), SensorModel::Hdl32e, ReturnMode::Strongest);
        for kernel in [KernelChoice::Avx2, KernelChoice::Avx512] {
            if kernel.is_supported() {
                continue;
            }
            let mut asm = ScanAssembler::new(DecodeOptions {
                kernel,
                ..DecodeOptions::default()
            });
            let err = packets
                .iter()
                .find_map(|(t, p)| asm.push_packet(*t, p).err())
                .expect("refused when the first packets are decoded");
            let msg = err.to_string();
            assert!(msg.contains(&format!("the {kernel} kernel needs")), "{msg}");
            assert!(msg.contains("portable"), "{msg}");
        }
    }
}
