//! The portable decoding kernel: one firing sequence of one packet in, its points out.
//!
//! In: the per-channel constants as [`Lanes`], the azimuth of the block and its step to the next
//! one, the time since the scan's start, and the sequence's 3-byte channel records (two blocks'
//! worth in dual mode). Out: the kept returns as [`Point`]s, written into the first slots of
//! the room the assembler gives it, and how many were kept.
//!
//! Plain Rust that the compiler vectorises for whatever CPU the crate is built for; it runs
//! where neither SIMD kernel can, and it is the arithmetic the AVX2 and AVX-512 kernels copy
//! operation for operation. Separate from the dispatch (`kernel/mod.rs`) so that the loops can
//! be read, and compared with [`super::super::reference`], without the SIMD around them.

use std::mem::MaybeUninit;

use super::{Lanes, Scratch, AZIMUTHS, CHANNELS};
use crate::types::Point;

/// `v as i32` for `0 ≤ v < 2²³`, without the saturation checks that keep `as` from being
/// vectorised: adding 2²³ leaves `v` rounded to the nearest integer in the low mantissa bits,
/// and one comparison turns that rounding into truncation.
#[inline(always)]
fn trunc_small(v: f32) -> i32 {
    const TWO_23: f32 = 8_388_608.0;
    let r = (v + TWO_23).to_bits() as i32 - TWO_23.to_bits() as i32;
    r - (r as f32 > v) as i32
}

/// Where a kernel stores a point: a `Point` of the dual-mode pair buffers, or an uninitialised
/// slot of a scan's spare capacity.
trait Slot {
    fn put(&mut self, p: Point);
}

impl Slot for Point {
    #[inline(always)]
    fn put(&mut self, p: Point) {
        *self = p;
    }
}

impl Slot for MaybeUninit<Point> {
    #[inline(always)]
    fn put(&mut self, p: Point) {
        self.write(p);
    }
}

/// The per-return arithmetic of the decoder, over one firing sequence of `N` channels (32, or
/// 16 for the VLP-16) at a time: the directions first, then the returns, in loops over arrays
/// that the compiler turns into SIMD, and last the points, written without a branch that
/// depends on the data: every return is stored into the next free slot, and the slot index
/// only advances for a return that is kept (distance ≠ 0; in dual mode, a second return that
/// differs from the first). Dropped returns thus cost a few operations instead of a
/// mispredicted branch. The expressions are those of the reference decoder in the same order,
/// so the points are bit-identical to it.
pub(in crate::sensor::velodyne) struct Kernel {
    pub(super) table: &'static [(f32, f32); AZIMUTHS],
    /// Metres per distance count.
    pub(super) res: f32,
    pub(super) cdeg_to_rad: f32,
}

// The loops index several arrays in lockstep by channel; iterator zips of five or six slices
// would say the same less clearly.
#[allow(clippy::needless_range_loop)]
impl Kernel {
    /// The kernel for a calibration of `res` metres per distance count.
    #[inline]
    pub(in crate::sensor::velodyne) fn new(res: f32) -> Self {
        Self {
            table: super::trig_table(),
            res,
            cdeg_to_rad: (0.01f64).to_radians() as f32,
        }
    }

    /// Directions and times of channels `lo..lo + N` into `sc`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn rays<const N: usize>(
        &self,
        l: &Lanes,
        sc: &mut Scratch,
        lo: usize,
        a: f32,
        step: f32,
        base_dt: f32,
    ) {
        let frac = &l.frac[lo..lo + N];
        for j in 0..N {
            // a ≥ 0 and step ≥ 0 and the sum < 36500: truncating x + 0.5 rounds (cheaper than
            // f32::round); `trunc_small` truncates like `as usize` on that range, in SIMD lanes.
            let az = trunc_small(a + step * frac[j] + 0.5);
            let az = az - AZIMUTHS as i32 * (az >= AZIMUTHS as i32) as i32;
            sc.idx[j] = az.clamp(0, AZIMUTHS as i32 - 1);
        }
        for j in 0..N {
            (sc.cos[j], sc.sin[j]) = self.table[(sc.idx[j] as usize).min(AZIMUTHS - 1)];
        }
        let (cos_rot, sin_rot) = (&l.cos_rot[lo..lo + N], &l.sin_rot[lo..lo + N]);
        let (rot_rad, offset_s) = (&l.rot_rad[lo..lo + N], &l.offset_s[lo..lo + N]);
        for j in 0..N {
            let (c, s) = (sc.cos[j], sc.sin[j]);
            sc.cw[j] = c * cos_rot[j] + s * sin_rot[j];
            sc.sw[j] = s * cos_rot[j] - c * sin_rot[j];
            let mut az = rot_rad[j] - sc.idx[j] as f32 * self.cdeg_to_rad;
            if az < 0.0 {
                az += std::f32::consts::TAU;
            }
            if az >= std::f32::consts::TAU {
                az -= std::f32::consts::TAU;
            }
            sc.azimuth_rad[j] = az;
            sc.time_s[j] = base_dt + offset_s[j];
        }
    }

    /// The returns of one block's `N` channels (`data`: N × (distance u16 LE, intensity)) at
    /// the directions in `sc`, written from `out[0]` on (room for `N`); how many were kept
    /// (`out[..kept]` are all written). With `drop_zero`, a return of distance 0 is overwritten
    /// by the next one; without, every return is kept.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn returns<const N: usize>(
        &self,
        l: &Lanes,
        sc: &mut Scratch,
        lo: usize,
        data: &[u8],
        drop_zero: bool,
        out: &mut [impl Slot],
    ) -> usize {
        const { assert!(N.is_power_of_two()) };
        let data = &data[..3 * N];
        let Some(out) = out.get_mut(..N) else {
            return 0;
        };
        for j in 0..N {
            sc.d[j] = u16::from_le_bytes([data[3 * j], data[3 * j + 1]]) as f32;
            sc.intensity[j] = data[3 * j + 2] as f32;
        }
        let (cos_vert, sin_vert) = (&l.cos_vert[lo..lo + N], &l.sin_vert[lo..lo + N]);
        let (vert_sin, vert_cos) = (&l.vert_sin[lo..lo + N], &l.vert_cos[lo..lo + N]);
        let horiz = &l.horiz_offset_m[lo..lo + N];
        let dist = &l.dist_correction_m[lo..lo + N];
        for j in 0..N {
            let range = sc.d[j] * self.res + dist[j];
            let xy = range * cos_vert[j] - vert_sin[j];
            sc.x[j] = xy * sc.cw[j] + horiz[j] * sc.sw[j];
            sc.y[j] = -xy * sc.sw[j] + horiz[j] * sc.cw[j];
            sc.z[j] = range * sin_vert[j] + vert_cos[j];
            sc.range[j] = range;
        }
        let ring = &l.ring[lo..lo + N];
        let mut n = 0;
        for j in 0..N {
            // n ≤ j < N, a power of two, so the mask changes nothing but lets the compiler
            // drop the bounds check from the store loop.
            out[n & (N - 1)].put(Point {
                x: sc.x[j],
                y: sc.y[j],
                z: sc.z[j],
                intensity: sc.intensity[j],
                ring: ring[j],
                azimuth_rad: sc.azimuth_rad[j],
                range_m: sc.range[j],
                time_offset_s: sc.time_s[j],
            });
            n += if drop_zero {
                (sc.d[j] != 0.0) as usize
            } else {
                1
            };
        }
        n
    }

    /// One firing sequence of channels `lo..lo + N`, single return; `out` has room for `N`
    /// points. Returns the number of points kept, `out[..kept]`, which are all written.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn single<const N: usize>(
        &self,
        l: &Lanes,
        sc: &mut Scratch,
        lo: usize,
        out: &mut [MaybeUninit<Point>],
        data: &[u8],
        a: f32,
        step: f32,
        base_dt: f32,
    ) -> usize {
        self.rays::<N>(l, sc, lo, a, step, base_dt);
        self.returns::<N>(l, sc, lo, data, true, out)
    }

    /// One firing sequence, dual return: `last` and `strongest` are the two blocks' channel
    /// data (even block = last return, odd = strongest); a strongest return equal to the last
    /// one is the same echo and is not repeated. `out` has room for `2 N` points, written in
    /// the reference order (per channel, last then strongest).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn dual<const N: usize>(
        &self,
        l: &Lanes,
        sc: &mut Scratch,
        pair: &mut [[Point; CHANNELS]; 2],
        lo: usize,
        out: &mut [MaybeUninit<Point>],
        last: &[u8],
        strongest: &[u8],
        a: f32,
        step: f32,
        base_dt: f32,
    ) -> usize {
        self.rays::<N>(l, sc, lo, a, step, base_dt);
        let (r0, r1) = (&last[..3 * N], &strongest[..3 * N]);
        for j in 0..N {
            let d0 = u16::from_le_bytes([r0[3 * j], r0[3 * j + 1]]);
            let d1 = u16::from_le_bytes([r1[3 * j], r1[3 * j + 1]]);
            sc.keep[0][j] = d0 != 0;
            sc.keep[1][j] = d1 != 0 && (d1 != d0 || r1[3 * j + 2] != r0[3 * j + 2]);
        }
        // both returns of every channel into the pair buffers, then interleaved per channel
        let [p0, p1] = pair;
        self.returns::<N>(l, sc, lo, r0, false, p0);
        self.returns::<N>(l, sc, lo, r1, false, p1);
        let Some(out) = out.get_mut(..2 * N) else {
            return 0;
        };
        let mut n = 0;
        for j in 0..N {
            // n ≤ 2 j + 1 < 2 N, a power of two: the mask only drops the bounds checks
            out[n & (2 * N - 1)].write(p0[j]);
            n += sc.keep[0][j] as usize;
            out[n & (2 * N - 1)].write(p1[j]);
            n += sc.keep[1][j] as usize;
        }
        n
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::Rng;
    use super::*;

    #[test]
    fn trunc_small_truncates_like_as() {
        let mut rng = Rng(12345);
        let check = |v: f32| assert_eq!(trunc_small(v), v as i32, "{v}");
        for i in 0..80_000 {
            let f = i as f32;
            for v in [f, f + 0.5, f - 0.5, f + 0.25, f + 0.75] {
                if v >= 0.0 {
                    check(v);
                    check(f32::from_bits(v.to_bits() + 1));
                    if v > 0.0 {
                        check(f32::from_bits(v.to_bits() - 1));
                    }
                }
            }
        }
        for _ in 0..1_000_000 {
            let v = (f32::from_bits(rng.next() as u32) % 40_000.0).abs();
            if v.is_finite() {
                check(v);
            }
            check((rng.below(36_000) as f32 + (rng.below(500) as f32) * 0.025) + 0.5);
        }
        check(0.0);
        check(8_388_607.5);
    }
}
