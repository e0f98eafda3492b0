//! The decoding kernel in 512-bit AVX-512 registers, chosen at run time before the AVX2 one
//! when the CPU has AVX-512 F, BW and VBMI (see `Kernel` for the portable loop this must equal
//! bit for bit).
//!
//! Sixteen channels at a time: directions (the sin/cos table read with a two-register permute,
//! or a gather), returns (the 48 record bytes spread into lanes with one byte permute), and
//! then the sixteen points compacted and transposed at once: the kept points' lane numbers are
//! compressed into a permutation, which the first of three two-source permute stages applies,
//! so that the eight registers that come out hold the kept points in order, two per register,
//! written with eight 64-bit-aligned-free full stores. Every value is formed by the same IEEE
//! operations in the same order as in the reference loop (no fused multiply-add), so the output
//! is identical.

use std::arch::x86_64::*;
use std::mem::{offset_of, MaybeUninit};

use super::{Kernel, Lanes, AZIMUTHS, CHANNELS};
use crate::types::Point;

// The transposed store writes a point as eight 4-byte words in this order; `ring` is the low
// half of its word (little endian) and the high half is padding.
const _: () = {
    assert!(size_of::<Point>() == 32);
    assert!(offset_of!(Point, x) == 0);
    assert!(offset_of!(Point, y) == 4);
    assert!(offset_of!(Point, z) == 8);
    assert!(offset_of!(Point, intensity) == 12);
    assert!(offset_of!(Point, ring) == 16);
    assert!(offset_of!(Point, azimuth_rad) == 20);
    assert!(offset_of!(Point, range_m) == 24);
    assert!(offset_of!(Point, time_offset_s) == 28);
    // the table entries are read as one 8-byte (cos, sin) pair
    assert!(size_of::<(f32, f32)>() == 8);
    assert!(offset_of!((f32, f32), 0) == 0);
    assert!(offset_of!((f32, f32), 1) == 4);
};

/// Whether the CPU has what this kernel uses.
pub(super) fn available() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512vbmi")
}

/// Sixteen channels' direction: cos/sin of (azimuth − rotation correction), azimuth, time.
struct Rays {
    cw: __m512,
    sw: __m512,
    azimuth: __m512,
    time: __m512,
}

/// Sixteen consecutive entries of a per-channel array from channel `c` on.
#[inline]
#[target_feature(enable = "avx512f")]
fn ld(v: &[f32; CHANNELS], c: usize) -> __m512 {
    let v: &[f32; 16] = v[c..c + 16].try_into().unwrap();
    // SAFETY: `v` is 16 readable f32; the load has no alignment requirement.
    unsafe { _mm512_loadu_ps(v.as_ptr()) }
}

/// The directions and times of channels `c..c + 16` (see `Kernel::rays`).
#[inline]
#[target_feature(enable = "avx512f")]
fn rays(k: &Kernel, l: &Lanes, c: usize, a: __m512, step: __m512, base_dt: __m512) -> Rays {
    // trunc_small(a + step × frac + 0.5), which is `as i32` for 0 ≤ v < 2²³ (a < 2¹⁶ from a
    // u16, 0 ≤ step ≤ 500, 0 ≤ frac < 1): the truncating conversion
    let v = _mm512_add_ps(
        _mm512_add_ps(a, _mm512_mul_ps(step, ld(&l.frac, c))),
        _mm512_set1_ps(0.5),
    );
    let r = _mm512_cvttps_epi32(v);
    // az − 36000 where az ≥ 36000, clamped to the table
    let top = _mm512_set1_epi32(AZIMUTHS as i32 - 1);
    let wrap = _mm512_cmpgt_epi32_mask(r, top);
    let r = _mm512_mask_sub_epi32(r, wrap, r, _mm512_set1_epi32(AZIMUTHS as i32));
    let idx = _mm512_min_epi32(_mm512_max_epi32(r, _mm512_setzero_si512()), top);
    let (cos, sin) = trig(k.table, idx);
    let (cos_rot, sin_rot) = (ld(&l.cos_rot, c), ld(&l.sin_rot, c));
    let cw = _mm512_add_ps(_mm512_mul_ps(cos, cos_rot), _mm512_mul_ps(sin, sin_rot));
    let sw = _mm512_sub_ps(_mm512_mul_ps(sin, cos_rot), _mm512_mul_ps(cos, sin_rot));
    let az = _mm512_sub_ps(
        ld(&l.rot_rad, c),
        _mm512_mul_ps(_mm512_cvtepi32_ps(idx), _mm512_set1_ps(k.cdeg_to_rad)),
    );
    // if az < 0 { az += τ }; if az ≥ τ { az −= τ } (masked: adding 0 would turn −0 into +0)
    let tau = _mm512_set1_ps(std::f32::consts::TAU);
    let neg = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(az, _mm512_setzero_ps());
    let az = _mm512_mask_add_ps(az, neg, az, tau);
    let over = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(az, tau);
    let az = _mm512_mask_sub_ps(az, over, az, tau);
    Rays {
        cw,
        sw,
        azimuth: az,
        time: _mm512_add_ps(base_dt, ld(&l.offset_s, c)),
    }
}

/// The table's (cos, sin) at the sixteen indices `idx` (all in 0..AZIMUTHS), as two vectors.
///
/// The sixteen channels fire within a fraction of a block, so their indices usually lie within
/// 16 entries after the first one: those 16 entries (two registers) are loaded and each lane
/// picks its cos and its sin with a two-register permute. Otherwise (a fast rotation, a jump,
/// the wrap at 360°, the table's end) the entries are gathered.
#[inline]
#[target_feature(enable = "avx512f")]
fn trig(table: &[(f32, f32); AZIMUTHS], idx: __m512i) -> (__m512, __m512) {
    let first = _mm_cvtsi128_si32(_mm512_castsi512_si128(idx)) as usize;
    // offsets from the first index; as u32, a negative one is > 15 too
    let d = _mm512_sub_epi32(idx, _mm512_set1_epi32(first as i32));
    let far = _mm512_cmpgt_epu32_mask(d, _mm512_set1_epi32(15));
    if let (Some(w), 0) = (table.get(first..first + 16), far) {
        let w = w.as_ptr().cast::<f32>();
        // SAFETY: `w` points to 16 table entries, 32 f32 (entry layout asserted at the top);
        // the loads have no alignment requirement.
        let (lo, hi) = unsafe { (_mm512_loadu_ps(w), _mm512_loadu_ps(w.add(16))) };
        // entry d is word 2 d (cos) and 2 d + 1 (sin) of lo:hi; bit 4 of the index picks hi
        let ic = _mm512_add_epi32(d, d);
        let is = _mm512_add_epi32(ic, _mm512_set1_epi32(1));
        return (
            _mm512_permutex2var_ps(lo, ic, hi),
            _mm512_permutex2var_ps(lo, is, hi),
        );
    }
    let base = table.as_ptr().cast::<i64>();
    // SAFETY: every index is in 0..AZIMUTHS (the caller's promise, clamped there), and entry
    // i is the 8 bytes at base + 8 i of the table (size and field offsets asserted at the top).
    let (g0, g1) = unsafe {
        (
            _mm512_i32gather_epi64::<8>(_mm512_castsi512_si256(idx), base),
            _mm512_i32gather_epi64::<8>(_mm512_extracti64x4_epi64::<1>(idx), base),
        )
    };
    // [c0 s0 … c7 s7], [c8 s8 … c15 s15] → cos, sin in channel order
    let (g0, g1) = (_mm512_castsi512_ps(g0), _mm512_castsi512_ps(g1));
    let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    let odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
    (
        _mm512_permutex2var_ps(g0, even, g1),
        _mm512_permutex2var_ps(g0, odd, g1),
    )
}

/// Distances and intensities (as i32 lanes) of sixteen returns, `rec`: 16 × (u16 LE, u8).
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
fn read(rec: &[u8]) -> (__m512i, __m512i) {
    let rec: &[u8; 48] = rec[..48].try_into().unwrap();
    // SAFETY: the mask reads bytes 0..48 only, which are readable; no alignment requirement
    // (masked-off bytes are not accessed and cannot fault).
    let v = unsafe { _mm512_maskz_loadu_epi8((1u64 << 48) - 1, rec.as_ptr().cast()) };
    // lane j: bytes 3 j, 3 j + 1 (distance) and 3 j + 2 (intensity); the masks zero the rest
    let spread = _mm512_set_epi32(
        0x2F2E_2E2D,
        0x2C2B_2B2A,
        0x2928_2827,
        0x2625_2524,
        0x2322_2221,
        0x201F_1F1E,
        0x1D1C_1C1B,
        0x1A19_1918,
        0x1716_1615,
        0x1413_1312,
        0x1110_100F,
        0x0E0D_0D0C,
        0x0B0A_0A09,
        0x0807_0706,
        0x0504_0403,
        0x0201_0100,
    );
    // bytes of lane j from `spread`: 3 j, 3 j + 1, 3 j + 1, 3 j + 2 (low to high); the
    // distance keeps bytes 0 and 1 of each lane, the intensity is byte 3 moved down
    let dist = _mm512_maskz_permutexvar_epi8(0x3333_3333_3333_3333, spread, v);
    let inten = _mm512_srli_epi32::<24>(_mm512_permutexvar_epi8(spread, v));
    (dist, inten)
}

/// The sixteen points' fields of returns (`d`, `i`) at directions `r`, channels `c..c + 16`,
/// in `Point` order (see `Kernel::returns` for the arithmetic).
#[inline]
#[target_feature(enable = "avx512f")]
fn fields(k: &Kernel, l: &Lanes, c: usize, r: &Rays, d: __m512i, i: __m512i) -> [__m512; 8] {
    let range = _mm512_add_ps(
        _mm512_mul_ps(_mm512_cvtepi32_ps(d), _mm512_set1_ps(k.res)),
        ld(&l.dist_correction_m, c),
    );
    let xy = _mm512_sub_ps(_mm512_mul_ps(range, ld(&l.cos_vert, c)), ld(&l.vert_sin, c));
    let horiz = ld(&l.horiz_offset_m, c);
    let x = _mm512_add_ps(_mm512_mul_ps(xy, r.cw), _mm512_mul_ps(horiz, r.sw));
    let neg_xy = _mm512_castsi512_ps(_mm512_xor_si512(
        _mm512_castps_si512(xy),
        _mm512_set1_epi32(i32::MIN),
    ));
    let y = _mm512_add_ps(_mm512_mul_ps(neg_xy, r.sw), _mm512_mul_ps(horiz, r.cw));
    let z = _mm512_add_ps(_mm512_mul_ps(range, ld(&l.sin_vert, c)), ld(&l.vert_cos, c));
    let ring: &[u32; 16] = l.ring_word[c..c + 16].try_into().unwrap();
    // SAFETY: 16 readable u32; no alignment requirement.
    let ring = _mm512_castsi512_ps(unsafe { _mm512_loadu_si512(ring.as_ptr().cast()) });
    [
        x,
        y,
        z,
        _mm512_cvtepi32_ps(i),
        ring,
        r.azimuth,
        range,
        r.time,
    ]
}

/// Index vectors of the transpose stages (see [`compact`]), from the lane formulas there.
const fn stage(s: u32, h: u32) -> [i32; 16] {
    let mut v = [0i32; 16];
    let mut l = 0u32;
    while l < 16 {
        v[l as usize] = match s {
            // source f0 = ℓ bit 3; source lane (virtual point) h·8 + ℓ mod 8
            1 => (((l >> 3) << 4) | (h * 8 + (l & 7))) as i32,
            // source f1 = ℓ bit 3; source lane f0·8 + h·4 + p mod 4 (f0 = ℓ bit 2)
            2 => (((l >> 3) << 4) | (((l >> 2) & 1) * 8 + h * 4 + (l & 3))) as i32,
            // source f2 = ℓ bit 2; source lane f1·8 + f0·4 + h·2 + p0
            _ => {
                ((((l >> 2) & 1) << 4) | (((l >> 1) & 1) * 8 + (l & 1) * 4 + h * 2 + (l >> 3)))
                    as i32
            }
        };
        l += 1;
    }
    v
}

const S1: [[i32; 16]; 2] = [stage(1, 0), stage(1, 1)];
const S2: [[i32; 16]; 2] = [stage(2, 0), stage(2, 1)];
const S3: [[i32; 16]; 2] = [stage(3, 0), stage(3, 1)];

#[inline]
#[target_feature(enable = "avx512f")]
fn vec(v: &[i32; 16]) -> __m512i {
    // SAFETY: 16 readable i32; no alignment requirement.
    unsafe { _mm512_loadu_si512(v.as_ptr().cast()) }
}

/// The kept points (bit j of `keep`: point j) of `f[field][point]`, in order, as point rows:
/// register m holds output points 2 m and 2 m + 1 (eight words each, `Point` layout); the
/// rows past the kept ones hold copies of some point.
///
/// A 16 × 8 transpose in three two-source permute stages, each exchanging one bit of the
/// register number (field f2 f1 f0 at the start) with one of the lane number (point
/// p3 p2 p1 p0): f0 ↔ p3, f1 ↔ p2, f2 ↔ p1, after which register p3 p2 p1 holds lanes
/// p0 f2 f1 f0. The first stage reads its points through the compaction: output point p is
/// source point σ(p), the p-th kept one.
#[inline]
#[target_feature(enable = "avx512f")]
fn compact(f: &[__m512; 8], keep: __mmask16) -> [__m512; 8] {
    let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    let sigma = _mm512_maskz_compress_epi32(keep, iota);
    let sel = _mm512_set1_epi32(16);
    let sel = _mm512_maskz_mov_epi32(0xFF00, sel);
    // stage 1 indices through σ: source lane σ(h·8 + ℓ mod 8), source register bit ℓ bit 3
    let i1 = [
        _mm512_or_si512(_mm512_permutexvar_epi32(vec(&S1[0]), sigma), sel),
        _mm512_or_si512(_mm512_permutexvar_epi32(vec(&S1[1]), sigma), sel),
    ];
    let s1: [__m512; 8] = std::array::from_fn(|r| {
        _mm512_permutex2var_ps(f[2 * (r / 2)], i1[r % 2], f[2 * (r / 2) + 1])
    });
    // s1[2 i + p3]: registers (f2 f1, p3); stage 2 pairs f1 = 0 / 1 at the same (f2, p3)
    let i2 = [vec(&S2[0]), vec(&S2[1])];
    let s2: [__m512; 8] = std::array::from_fn(|r| {
        // r = f2·4 + p3·2 + p2
        let (f2, p3, h) = (r / 4, (r / 2) % 2, r % 2);
        _mm512_permutex2var_ps(s1[f2 * 4 + p3], i2[h], s1[f2 * 4 + 2 + p3])
    });
    // s2[f2·4 + p3·2 + p2]; stage 3 pairs f2 = 0 / 1 at the same (p3, p2)
    let i3 = [vec(&S3[0]), vec(&S3[1])];
    std::array::from_fn(|m| {
        // m = p3·4 + p2·2 + p1
        let (pp, h) = (m / 2, m % 2);
        _mm512_permutex2var_ps(s2[pp], i3[h], s2[4 + pp])
    })
}

/// Writes the rows of [`compact`] over `out` (16 slots).
#[inline]
#[target_feature(enable = "avx512f")]
fn store(out: &mut [MaybeUninit<Point>], rows: &[__m512; 8]) {
    let out: &mut [MaybeUninit<Point>; 16] = (&mut out[..16]).try_into().unwrap();
    let p = out.as_mut_ptr().cast::<f32>();
    for (m, row) in rows.iter().enumerate() {
        // SAFETY: row m is slots 2 m and 2 m + 1 of the 16 of `out`, 64 writable bytes (Point
        // size asserted above; plain f32/u16 data: any bits are valid); no alignment needed.
        unsafe { _mm512_storeu_ps(p.add(16 * m), *row) };
    }
}

/// [`Kernel::single`] in AVX-512: one firing sequence of channels `lo..lo + N`, single
/// return. Returns the number of points kept, `out[..kept]`, which are all written.
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
#[allow(clippy::too_many_arguments)]
pub(super) fn single<const N: usize>(
    k: &Kernel,
    l: &Lanes,
    lo: usize,
    out: &mut [MaybeUninit<Point>],
    data: &[u8],
    a: f32,
    step: f32,
    base_dt: f32,
) -> usize {
    const { assert!(N.is_power_of_two() && N >= 16) };
    let data = &data[..3 * N];
    let Some(out) = out.get_mut(..N) else {
        return 0;
    };
    assert!(lo + N <= CHANNELS);
    let (a, step, base_dt) = (
        _mm512_set1_ps(a),
        _mm512_set1_ps(step),
        _mm512_set1_ps(base_dt),
    );
    let mut n = 0;
    for g in 0..N / 16 {
        let c = lo + 16 * g;
        let r = rays(k, l, c, a, step, base_dt);
        let (d, i) = read(&data[48 * g..]);
        let keep = _mm512_test_epi32_mask(d, d);
        let rows = compact(&fields(k, l, c, &r, d, i), keep);
        // n ≤ 16 g, so n + 16 ≤ N (checked anyway)
        store(&mut out[n..], &rows);
        n += keep.count_ones() as usize;
    }
    n
}

/// Spreads the low 8 bits of `m` to the even bits (bit j → bit 2 j).
#[inline]
fn spread(m: u32) -> u32 {
    let m = m & 0xFF;
    let m = (m | (m << 4)) & 0x0F0F;
    let m = (m | (m << 2)) & 0x3333;
    (m | (m << 1)) & 0x5555
}

/// [`Kernel::dual`] in AVX-512: `last` and `strongest` are the two blocks' channel data; `out`
/// has room for `2 N` points, written per channel, last then strongest (when it differs).
/// Returns the number kept, `out[..kept]`, all written.
#[target_feature(enable = "avx512f,avx512bw,avx512vbmi")]
#[allow(clippy::too_many_arguments)]
pub(super) fn dual<const N: usize>(
    k: &Kernel,
    l: &Lanes,
    lo: usize,
    out: &mut [MaybeUninit<Point>],
    last: &[u8],
    strongest: &[u8],
    a: f32,
    step: f32,
    base_dt: f32,
) -> usize {
    const { assert!(N.is_power_of_two() && N >= 16) };
    let (r0, r1) = (&last[..3 * N], &strongest[..3 * N]);
    let Some(out) = out.get_mut(..2 * N) else {
        return 0;
    };
    assert!(lo + N <= CHANNELS);
    let (a, step, base_dt) = (
        _mm512_set1_ps(a),
        _mm512_set1_ps(step),
        _mm512_set1_ps(base_dt),
    );
    // interleaving channels j of the two returns: lanes 0, 16, 1, 17, … (low / high half)
    let lo_half = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
    let hi_half = _mm512_add_epi32(lo_half, _mm512_set1_epi32(8));
    let mut n = 0;
    for g in 0..N / 16 {
        let c = lo + 16 * g;
        let r = rays(k, l, c, a, step, base_dt);
        let (d0, i0) = read(&r0[48 * g..]);
        let (d1, i1) = read(&r1[48 * g..]);
        let keep0 = _mm512_test_epi32_mask(d0, d0) as u32;
        // the strongest return is kept if it is not zero and not the last one again
        let same = _mm512_cmpeq_epi32_mask(d0, d1) & _mm512_cmpeq_epi32_mask(i0, i1);
        let keep1 = (_mm512_test_epi32_mask(d1, d1) & !same) as u32;
        let f0 = fields(k, l, c, &r, d0, i0);
        let f1 = fields(k, l, c, &r, d1, i1);
        for (half, idx) in [lo_half, hi_half].into_iter().enumerate() {
            let f: [__m512; 8] = std::array::from_fn(|q| _mm512_permutex2var_ps(f0[q], idx, f1[q]));
            let keep = spread(keep0 >> (8 * half)) | spread(keep1 >> (8 * half)) << 1;
            let rows = compact(&f, keep as __mmask16);
            // n ≤ 32 g + 16 half ≤ 2 N − 16 (checked anyway)
            store(&mut out[n..], &rows);
            n += keep.count_ones() as usize;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `trig` against the table itself, on indices near each other (the permute path) and far
    /// apart, decreasing, or at the table's end (the gather path).
    #[test]
    fn trig_reads_the_table_entries() {
        if !available() {
            return;
        }
        let table = super::super::trig_table();
        let mut x = 0x2545_F491_4F6C_DD1Du64;
        let mut next = |n: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x % n) as i32
        };
        for case in 0..20_000 {
            let first = match case % 4 {
                0 => AZIMUTHS as i32 - 1 - next(20),
                _ => next(AZIMUTHS as i32 as u64),
            };
            let mut idx = [0i32; 16];
            for (j, v) in idx.iter_mut().enumerate() {
                let off = match case % 3 {
                    0 => next(16),
                    1 => j as i32 * next(2),
                    _ => next(40) - 20,
                };
                *v = (first + off).clamp(0, AZIMUTHS as i32 - 1);
            }
            // SAFETY: AVX-512 F is available (checked above); the loads/stores are of local
            // arrays.
            let (c, s) = unsafe {
                let (c, s) = trig(table, _mm512_loadu_si512(idx.as_ptr().cast()));
                let (mut cv, mut sv) = ([0f32; 16], [0f32; 16]);
                _mm512_storeu_ps(cv.as_mut_ptr(), c);
                _mm512_storeu_ps(sv.as_mut_ptr(), s);
                (cv, sv)
            };
            for j in 0..16 {
                let (tc, ts) = table[idx[j] as usize];
                assert_eq!(
                    (c[j].to_bits(), s[j].to_bits()),
                    (tc.to_bits(), ts.to_bits()),
                    "{idx:?} lane {j}"
                );
            }
        }
    }

    /// `compact` keeps exactly the masked points, in order, as rows of eight fields.
    #[test]
    fn compact_transposes_the_kept_points() {
        if !available() {
            return;
        }
        for keep in (0..=0xFFFFu32).step_by(7).chain([0xFFFF, 0, 1, 0x8000]) {
            let mut f = [[0f32; 16]; 8];
            for (q, row) in f.iter_mut().enumerate() {
                for (p, v) in row.iter_mut().enumerate() {
                    *v = (100 * q + p) as f32;
                }
            }
            let mut got = [[0f32; 8]; 16];
            // SAFETY: AVX-512 F is available (checked above); the loads/stores are of local
            // arrays (16 × 8 f32 = 8 × 16).
            unsafe {
                let fv: [__m512; 8] = std::array::from_fn(|q| _mm512_loadu_ps(f[q].as_ptr()));
                let rows = compact(&fv, keep as __mmask16);
                for (m, r) in rows.iter().enumerate() {
                    _mm512_storeu_ps(got.as_mut_ptr().cast::<f32>().add(16 * m), *r);
                }
            }
            let kept: Vec<usize> = (0..16).filter(|j| keep >> j & 1 == 1).collect();
            for (o, &p) in kept.iter().enumerate() {
                for q in 0..8 {
                    assert_eq!(got[o][q], f[q][p], "keep {keep:#x} out {o} field {q}");
                }
            }
        }
    }

    #[test]
    fn spread_moves_bits_to_even_places() {
        for m in 0..256u32 {
            let mut want = 0;
            for j in 0..8 {
                want |= (m >> j & 1) << (2 * j);
            }
            assert_eq!(spread(m), want);
        }
    }
}
