//! The decoding kernel in 256-bit AVX2 registers, chosen at run time when the CPU has AVX2
//! (the crate itself is built for baseline x86-64; see `Kernel` for the portable loop this
//! must equal bit for bit).
//!
//! Eight channels at a time: directions (the sin/cos table read with a gather), returns, and
//! then the eight points transposed so that each [`Point`] (8 × 4 bytes) is one register,
//! written with one 32-byte store into the next free slot; the slot advances only for a kept
//! return, as in the portable kernel. Every value is formed by the same IEEE operations in the
//! same order as in the reference loop (no fused multiply-add), so the output is identical.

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

/// Eight channels' direction: cos/sin of (azimuth − rotation correction), azimuth, time.
struct Rays {
    cw: __m256,
    sw: __m256,
    azimuth: __m256,
    time: __m256,
}

/// Eight consecutive entries of a per-channel array from channel `c` on.
#[inline]
#[target_feature(enable = "avx2")]
fn ld(v: &[f32; CHANNELS], c: usize) -> __m256 {
    let v: &[f32; 8] = v[c..c + 8].try_into().unwrap();
    // SAFETY: `v` is 8 readable f32; the load has no alignment requirement.
    unsafe { _mm256_loadu_ps(v.as_ptr()) }
}

/// The directions and times of channels `c..c + 8` (see `Kernel::rays`).
#[inline]
#[target_feature(enable = "avx2")]
fn rays(k: &Kernel, l: &Lanes, c: usize, a: __m256, step: __m256, base_dt: __m256) -> Rays {
    // trunc_small(a + step × frac + 0.5), which is `as i32` for 0 ≤ v < 2²³ (a < 2¹⁶ from a
    // u16, 0 ≤ step ≤ 500, 0 ≤ frac < 1): the truncating conversion
    let v = _mm256_add_ps(
        _mm256_add_ps(a, _mm256_mul_ps(step, ld(&l.frac, c))),
        _mm256_set1_ps(0.5),
    );
    let r = _mm256_cvttps_epi32(v);
    // az − 36000 × (az ≥ 36000), clamped to the table
    let wrap = _mm256_cmpgt_epi32(r, _mm256_set1_epi32(AZIMUTHS as i32 - 1));
    let r = _mm256_sub_epi32(
        r,
        _mm256_and_si256(wrap, _mm256_set1_epi32(AZIMUTHS as i32)),
    );
    let idx = _mm256_min_epi32(
        _mm256_max_epi32(r, _mm256_setzero_si256()),
        _mm256_set1_epi32(AZIMUTHS as i32 - 1),
    );
    let (cos, sin) = trig(k.table, idx);
    let (cos_rot, sin_rot) = (ld(&l.cos_rot, c), ld(&l.sin_rot, c));
    let cw = _mm256_add_ps(_mm256_mul_ps(cos, cos_rot), _mm256_mul_ps(sin, sin_rot));
    let sw = _mm256_sub_ps(_mm256_mul_ps(sin, cos_rot), _mm256_mul_ps(cos, sin_rot));
    let az = _mm256_sub_ps(
        ld(&l.rot_rad, c),
        _mm256_mul_ps(_mm256_cvtepi32_ps(idx), _mm256_set1_ps(k.cdeg_to_rad)),
    );
    // if az < 0 { az += τ }; if az ≥ τ { az −= τ } (blends: adding 0 would turn −0 into +0)
    let tau = _mm256_set1_ps(std::f32::consts::TAU);
    let az = _mm256_blendv_ps(
        az,
        _mm256_add_ps(az, tau),
        _mm256_cmp_ps::<_CMP_LT_OQ>(az, _mm256_setzero_ps()),
    );
    let az = _mm256_blendv_ps(
        az,
        _mm256_sub_ps(az, tau),
        _mm256_cmp_ps::<_CMP_GE_OQ>(az, tau),
    );
    Rays {
        cw,
        sw,
        azimuth: az,
        time: _mm256_add_ps(base_dt, ld(&l.offset_s, c)),
    }
}

/// The table's (cos, sin) at the eight indices `idx` (all in 0..AZIMUTHS), as two vectors.
///
/// The eight channels fire within a fraction of a block, so their indices usually lie within
/// 8 entries after the first one: those 8 entries (two registers) are loaded and each lane
/// picks its entry with a permute, which is cheaper than a gather. Otherwise (a fast rotation,
/// a jump, the wrap at 360°, the table's end) the entries are gathered.
#[inline]
#[target_feature(enable = "avx2")]
fn trig(table: &[(f32, f32); AZIMUTHS], idx: __m256i) -> (__m256, __m256) {
    let first = _mm256_cvtsi256_si32(idx) as usize;
    // offsets from the first index; as u32, a negative one is ≥ 8 too
    let d = _mm256_sub_epi32(idx, _mm256_broadcastd_epi32(_mm256_castsi256_si128(idx)));
    let near = _mm256_cmpeq_epi32(_mm256_min_epu32(d, _mm256_set1_epi32(7)), d);
    if let (Some(w), true) = (
        table.get(first..first + 8),
        _mm256_movemask_ps(_mm256_castsi256_ps(near)) == 0xFF,
    ) {
        let w = w.as_ptr().cast::<f32>();
        // SAFETY: `w` points to 8 table entries, 16 f32 (entry layout asserted at the top);
        // the loads have no alignment requirement.
        let (lo, hi) = unsafe { (_mm256_loadu_ps(w), _mm256_loadu_ps(w.add(8))) };
        // entry d is word 2 d (cos) and 2 d + 1 (sin) of lo (d < 4) or of hi (d ≥ 4); the
        // permute uses the low 3 bits of the word index, and bit 2 of d (moved to the sign
        // bit) chooses the register
        let ic = _mm256_add_epi32(d, d);
        let is = _mm256_add_epi32(ic, _mm256_set1_epi32(1));
        let hi_half = _mm256_castsi256_ps(_mm256_slli_epi32::<29>(d));
        let pick = |i: __m256i| {
            _mm256_blendv_ps(
                _mm256_permutevar8x32_ps(lo, i),
                _mm256_permutevar8x32_ps(hi, i),
                hi_half,
            )
        };
        return (pick(ic), pick(is));
    }
    let base = table.as_ptr().cast::<i64>();
    // SAFETY: every index is in 0..AZIMUTHS (the caller's promise, clamped there), and entry
    // i is the 8 bytes at base + 8 i of the table (size and field offsets asserted at the top).
    let (g0, g1) = unsafe {
        (
            _mm256_i32gather_epi64::<8>(base, _mm256_castsi256_si128(idx)),
            _mm256_i32gather_epi64::<8>(base, _mm256_extracti128_si256::<1>(idx)),
        )
    };
    // [c0 s0 c1 s1 | c2 s2 c3 s3], [c4 s4 c5 s5 | c6 s6 c7 s7] → cos, sin in channel order
    let (g0, g1) = (_mm256_castsi256_ps(g0), _mm256_castsi256_ps(g1));
    (
        order(_mm256_shuffle_ps::<0b10_00_10_00>(g0, g1)),
        order(_mm256_shuffle_ps::<0b11_01_11_01>(g0, g1)),
    )
}

/// `[v0 v1 v4 v5 | v2 v3 v6 v7]` → `[v0 … v7]`.
#[inline]
#[target_feature(enable = "avx2")]
fn order(v: __m256) -> __m256 {
    _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)))
}

/// Distances and intensities (as i32 lanes) of eight returns, `rec`: 8 × (u16 LE, u8).
#[inline]
#[target_feature(enable = "avx2")]
fn read(rec: &[u8]) -> (__m256i, __m256i) {
    let rec: &[u8; 24] = rec[..24].try_into().unwrap();
    // SAFETY: bytes 0..16 and 8..24 of the 24 readable bytes; no alignment requirement.
    let (lo, hi) = unsafe {
        (
            _mm_loadu_si128(rec.as_ptr().cast()),
            _mm_loadu_si128(rec.as_ptr().add(8).cast()),
        )
    };
    // low lane: records 0–3 at bytes 0, 3, 6, 9; high lane (from byte 8): records 4–7 at 4, 7, 10, 13
    let v = _mm256_set_m128i(hi, lo);
    const Z: i8 = -128;
    let dist = _mm256_setr_epi8(
        0, 1, Z, Z, 3, 4, Z, Z, 6, 7, Z, Z, 9, 10, Z, Z, //
        4, 5, Z, Z, 7, 8, Z, Z, 10, 11, Z, Z, 13, 14, Z, Z,
    );
    let inten = _mm256_setr_epi8(
        2, Z, Z, Z, 5, Z, Z, Z, 8, Z, Z, Z, 11, Z, Z, Z, //
        6, Z, Z, Z, 9, Z, Z, Z, 12, Z, Z, Z, 15, Z, Z, Z,
    );
    (_mm256_shuffle_epi8(v, dist), _mm256_shuffle_epi8(v, inten))
}

/// The eight points of returns (`d`, `i`) at directions `r`, channels `c..c + 8`, each as one
/// register in `Point` layout (see `Kernel::returns` for the arithmetic).
#[inline]
#[target_feature(enable = "avx2")]
fn points(k: &Kernel, l: &Lanes, c: usize, r: &Rays, d: __m256i, i: __m256i) -> [__m256; 8] {
    let range = _mm256_add_ps(
        _mm256_mul_ps(_mm256_cvtepi32_ps(d), _mm256_set1_ps(k.res)),
        ld(&l.dist_correction_m, c),
    );
    let xy = _mm256_sub_ps(_mm256_mul_ps(range, ld(&l.cos_vert, c)), ld(&l.vert_sin, c));
    let horiz = ld(&l.horiz_offset_m, c);
    let x = _mm256_add_ps(_mm256_mul_ps(xy, r.cw), _mm256_mul_ps(horiz, r.sw));
    let neg_xy = _mm256_xor_ps(xy, _mm256_set1_ps(-0.0));
    let y = _mm256_add_ps(_mm256_mul_ps(neg_xy, r.sw), _mm256_mul_ps(horiz, r.cw));
    let z = _mm256_add_ps(_mm256_mul_ps(range, ld(&l.sin_vert, c)), ld(&l.vert_cos, c));
    let ring: &[u32; 8] = l.ring_word[c..c + 8].try_into().unwrap();
    // SAFETY: 8 readable u32; no alignment requirement.
    let ring = _mm256_castsi256_ps(unsafe { _mm256_loadu_si256(ring.as_ptr().cast()) });
    half_transpose([
        x,
        y,
        z,
        _mm256_cvtepi32_ps(i),
        ring,
        r.azimuth,
        range,
        r.time,
    ])
}

/// Two 4 × 4 transposes per lane of `f[field][point]`: entry `k` of the result holds the
/// first four fields of point `k` (low lane) and of point `k + 4` (high lane), entry `k + 4`
/// the last four fields of the same points.
#[inline]
#[target_feature(enable = "avx2")]
fn half_transpose(f: [__m256; 8]) -> [__m256; 8] {
    let t0 = _mm256_unpacklo_ps(f[0], f[1]);
    let t1 = _mm256_unpackhi_ps(f[0], f[1]);
    let t2 = _mm256_unpacklo_ps(f[2], f[3]);
    let t3 = _mm256_unpackhi_ps(f[2], f[3]);
    let t4 = _mm256_unpacklo_ps(f[4], f[5]);
    let t5 = _mm256_unpackhi_ps(f[4], f[5]);
    let t6 = _mm256_unpacklo_ps(f[6], f[7]);
    let t7 = _mm256_unpackhi_ps(f[6], f[7]);
    let s0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let s1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let s2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let s3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let s4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let s5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let s6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let s7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [s0, s1, s2, s3, s4, s5, s6, s7]
}

/// Writes point `j` (0–7) of `h` (from [`half_transpose`]) over `slot`.
#[inline]
#[target_feature(enable = "avx2")]
fn store(slot: &mut MaybeUninit<Point>, h: &[__m256; 8], j: usize) {
    // SAFETY: `slot` is one point's 32 writable bytes.
    unsafe { put(slot.as_mut_ptr(), h, j) }
}

/// Writes point `j` (0–7) of `h` (from [`half_transpose`]) at `p`, as two 16-byte halves
/// (the compiler may join them), which initialises every field of the point there (plain
/// f32/u16 data: any bits are valid).
///
/// # Safety
/// `p` is valid for writing 32 bytes (one `Point`, size asserted above); no alignment needed.
#[inline]
#[target_feature(enable = "avx2")]
unsafe fn put(p: *mut Point, h: &[__m256; 8], j: usize) {
    let p = p.cast::<f32>();
    let (a, b) = (h[j % 4], h[j % 4 + 4]);
    // SAFETY: p..p + 8 f32 are writable (the caller's promise).
    unsafe {
        if j < 4 {
            _mm_storeu_ps(p, _mm256_castps256_ps128(a));
            _mm_storeu_ps(p.add(4), _mm256_castps256_ps128(b));
        } else {
            _mm_storeu_ps(p, _mm256_extractf128_ps::<1>(a));
            _mm_storeu_ps(p.add(4), _mm256_extractf128_ps::<1>(b));
        }
    }
}

/// Where the points of a group of eight go, by the mask of the kept ones (bit j: point j):
/// byte `j` < 8 is the byte offset of point `j`'s slot past the group's first free one (32 ×
/// the number of kept points before it, at most 7 × 32), byte 8 the number kept. A point
/// after a dropped one goes into its slot, as in the portable kernel.
static PLACES: [[u8; 16]; 256] = {
    let mut t = [[0u8; 16]; 256];
    let mut m = 0;
    while m < 256 {
        let mut kept = 0u8;
        let mut j = 0;
        while j < 8 {
            t[m][j] = 32 * kept;
            kept += ((m >> j) & 1) as u8;
            j += 1;
        }
        t[m][8] = kept;
        m += 1;
    }
    t
};

/// Bit `j` set where lane `j` of `v` is not zero.
#[inline]
#[target_feature(enable = "avx2")]
fn nonzero(v: __m256i) -> u32 {
    let zero = _mm256_cmpeq_epi32(v, _mm256_setzero_si256());
    !(_mm256_movemask_ps(_mm256_castsi256_ps(zero)) as u32) & 0xFF
}

/// [`Kernel::single`] in AVX2: one firing sequence of channels `lo..lo + N`, single return.
/// Returns the number of points kept, `out[..kept]`, which are all written (a slot is written
/// before the count can pass it).
#[target_feature(enable = "avx2")]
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
    const { assert!(N.is_power_of_two() && N >= 8) };
    let data = &data[..3 * N];
    let Some(out) = out.get_mut(..N) else {
        return 0;
    };
    assert!(lo + N <= CHANNELS);
    let (a, step, base_dt) = (
        _mm256_set1_ps(a),
        _mm256_set1_ps(step),
        _mm256_set1_ps(base_dt),
    );
    let mut n = 0;
    for g in 0..N / 8 {
        let c = lo + 8 * g;
        let r = rays(k, l, c, a, step, base_dt);
        let (d, i) = read(&data[24 * g..]);
        let keep = nonzero(d);
        let h = points(k, l, c, &r, d, i);
        // n ≤ 8 g (a group keeps at most 8), so this is within `out` (checked anyway)
        let group = &mut out[n..n + 8];
        let place = &PLACES[keep as usize & 0xFF];
        let base = group.as_mut_ptr().cast::<u8>();
        for (j, &at) in place[..8].iter().enumerate() {
            // SAFETY: at ≤ 7 × 32, so the 32 bytes at base + at are one slot of `group`
            // (8 slots of 32 bytes).
            unsafe { put(base.add(at as usize).cast(), &h, j) };
        }
        n += place[8] as usize;
    }
    n
}

/// [`Kernel::dual`] in AVX2: `last` and `strongest` are the two blocks' channel data; `out`
/// has room for `2 N` points, written per channel, last then strongest (when it differs).
/// Returns the number kept, `out[..kept]`, all written.
#[target_feature(enable = "avx2")]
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
    const { assert!(N.is_power_of_two() && N >= 8) };
    let (r0, r1) = (&last[..3 * N], &strongest[..3 * N]);
    let Some(out) = out.get_mut(..2 * N) else {
        return 0;
    };
    assert!(lo + N <= CHANNELS);
    let (a, step, base_dt) = (
        _mm256_set1_ps(a),
        _mm256_set1_ps(step),
        _mm256_set1_ps(base_dt),
    );
    let mut n = 0;
    for g in 0..N / 8 {
        let c = lo + 8 * g;
        let r = rays(k, l, c, a, step, base_dt);
        let (d0, i0) = read(&r0[24 * g..]);
        let (d1, i1) = read(&r1[24 * g..]);
        let keep0 = nonzero(d0);
        // the strongest return is kept if it is not zero and not the last one again
        let same = _mm256_and_si256(_mm256_cmpeq_epi32(d0, d1), _mm256_cmpeq_epi32(i0, i1));
        let same = _mm256_movemask_ps(_mm256_castsi256_ps(same)) as u32;
        let keep1 = nonzero(d1) & !same;
        let p0 = points(k, l, c, &r, d0, i0);
        let p1 = points(k, l, c, &r, d1, i1);
        for j in 0..8 {
            // n ≤ 2 (8 g + j) + 1 < 2 N, a power of two: the mask only drops the bounds checks
            store(&mut out[n & (2 * N - 1)], &p0, j);
            n += (keep0 >> j) as usize & 1;
            store(&mut out[n & (2 * N - 1)], &p1, j);
            n += (keep1 >> j) as usize & 1;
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
        if !std::arch::is_x86_feature_detected!("avx2") {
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
                0 => AZIMUTHS as i32 - 1 - next(12),
                _ => next(AZIMUTHS as i32 as u64),
            };
            let mut idx = [0i32; 8];
            for (j, v) in idx.iter_mut().enumerate() {
                let off = match case % 3 {
                    0 => next(8),
                    1 => j as i32 * next(3),
                    _ => next(40) - 20,
                };
                *v = (first + off).clamp(0, AZIMUTHS as i32 - 1);
            }
            // SAFETY: AVX2 is available (checked above); the loads/stores are of local arrays.
            let (c, s) = unsafe {
                let (c, s) = trig(table, _mm256_loadu_si256(idx.as_ptr().cast()));
                let (mut cv, mut sv) = ([0f32; 8], [0f32; 8]);
                _mm256_storeu_ps(cv.as_mut_ptr(), c);
                _mm256_storeu_ps(sv.as_mut_ptr(), s);
                (cv, sv)
            };
            for j in 0..8 {
                let (tc, ts) = table[idx[j] as usize];
                assert_eq!(
                    (c[j].to_bits(), s[j].to_bits()),
                    (tc.to_bits(), ts.to_bits()),
                    "{idx:?} lane {j}"
                );
            }
        }
    }
}
