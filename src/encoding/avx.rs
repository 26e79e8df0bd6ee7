//! AVX version of the fixed-size RGB → RGB bulk kernel ([`super::rgb_kernel_fixed`]):
//! eight probes per step, one probe per lane.
//!
//! Why hand SIMD: the scalar kernel can only vectorise across one probe's target
//! coefficients (12 for ad-rbf: one and a half AVX registers, then a scalar interleave of
//! R, G, B into the output), and probes are stored whole, back to back (27 and 36 values
//! for sh3 and ad-rbf, not multiples of the lane count), so the compiler cannot vectorise
//! across probes by itself. Doing so needs the 8 × 8 register transposes written here;
//! `std::simd` is nightly-only and the stable SIMD crates offer no strided transpose, so
//! `std::arch` with runtime detection is the plain way. Without AVX (or on other
//! architectures) the scalar kernel runs.
//!
//! Same bytes as the scalar kernel: every target value is `Σ_k w_k · v_k` accumulated from
//! +0 in the same order (k ascending), with a separate multiply and add per term (no FMA),
//! so each lane does exactly the scalar kernel's IEEE operations.
//!
//! `unsafe`: the only precondition is AVX, checked by the caller; every load and store is
//! of a 4-value subslice, bounds-checked before its pointer is taken.

use std::arch::x86_64::*;

/// Most coefficients per channel (either side) this kernel takes.
pub(super) const MAX: usize = 36;

/// Whether this CPU can run [`rgb_kernel`].
pub(super) fn available() -> bool {
    crate::isa::features().avx
}

/// `lo[..4]` in the low half, `hi[..4]` in the high half.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn halves(lo: &[f32], hi: &[f32]) -> __m256 {
    let (lo, hi) = (&lo[..4], &hi[..4]);
    // SAFETY: `lo` and `hi` are 4-value slices (bounds-checked); AVX is enabled here.
    unsafe {
        _mm256_insertf128_ps::<1>(
            _mm256_castps128_ps256(_mm_loadu_ps(lo.as_ptr())),
            _mm_loadu_ps(hi.as_ptr()),
        )
    }
}

/// Columns `j..j + 4` of 8 probes stored `n` values apart in `s`: `out[q]` lane `p` is
/// `s[p * n + j + q]`. Rows are loaded as halves (probe p and p + 4 in one register), so
/// only an in-lane 4 × 4 transpose is needed.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn load_cols4(s: &[f32], n: usize, j: usize) -> [__m256; 4] {
    let s = &s[..7 * n + j + 4];
    // Probe p's 4 values and probe p + 4's in one register.
    let a0 = halves(&s[j..], &s[4 * n + j..]);
    let a1 = halves(&s[n + j..], &s[5 * n + j..]);
    let a2 = halves(&s[2 * n + j..], &s[6 * n + j..]);
    let a3 = halves(&s[3 * n + j..], &s[7 * n + j..]);
    let t0 = _mm256_unpacklo_ps(a0, a1);
    let t1 = _mm256_unpackhi_ps(a0, a1);
    let t2 = _mm256_unpacklo_ps(a2, a3);
    let t3 = _mm256_unpackhi_ps(a2, a3);
    [
        _mm256_shuffle_ps::<0x44>(t0, t2),
        _mm256_shuffle_ps::<0xEE>(t0, t2),
        _mm256_shuffle_ps::<0x44>(t1, t3),
        _mm256_shuffle_ps::<0xEE>(t1, t3),
    ]
}

/// The inverse of [`load_cols4`]: `d[p * n + j + q]` = `c[q]` lane `p`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn store_cols4(d: &mut [f32], n: usize, j: usize, c: [__m256; 4]) {
    let d = &mut d[..7 * n + j + 4];
    let t0 = _mm256_unpacklo_ps(c[0], c[1]);
    let t1 = _mm256_unpackhi_ps(c[0], c[1]);
    let t2 = _mm256_unpacklo_ps(c[2], c[3]);
    let t3 = _mm256_unpackhi_ps(c[2], c[3]);
    // Lane half 0 holds probe q, half 1 probe q + 4.
    let r = [
        _mm256_shuffle_ps::<0x44>(t0, t2),
        _mm256_shuffle_ps::<0xEE>(t0, t2),
        _mm256_shuffle_ps::<0x44>(t1, t3),
        _mm256_shuffle_ps::<0xEE>(t1, t3),
    ];
    for (q, &v) in r.iter().enumerate() {
        let lo = &mut d[q * n + j..q * n + j + 4];
        // SAFETY: `lo` is a 4-value slice (bounds-checked); AVX is enabled here.
        unsafe { _mm_storeu_ps(lo.as_mut_ptr(), _mm256_castps256_ps128(v)) };
        let hi = &mut d[(q + 4) * n + j..(q + 4) * n + j + 4];
        // SAFETY: as above.
        unsafe { _mm_storeu_ps(hi.as_mut_ptr(), _mm256_extractf128_ps::<1>(v)) };
    }
}

/// Copies `s` to `d` (the same length, a multiple of 4; `d` 16-byte aligned) with
/// non-temporal stores, in address order so each cache line is filled whole.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn stream_copy(s: &[f32], d: &mut [f32]) {
    debug_assert!(s.len() == d.len() && (d.as_ptr() as usize).is_multiple_of(16));
    for (a, b) in s.chunks_exact(4).zip(d.chunks_exact_mut(4)) {
        // SAFETY: `a` and `b` are 4-value slices; `b` is 16-byte aligned (`d` is, and `b`
        // starts a multiple of 16 bytes into it); AVX is enabled here.
        unsafe { _mm_stream_ps(b.as_mut_ptr(), _mm_loadu_ps(a.as_ptr())) };
    }
}

/// Converts the leading whole blocks of 8 probes (`NF` source, `NT` target coefficients
/// per channel, RGB interleaved; `mt` column-major `NT × NF`), exactly as
/// [`super::rgb_kernel_fixed`] would; returns the number of probes converted (a multiple
/// of 8), leaving the rest to the scalar kernel. With `stream` (for output larger than
/// the caches), each block's output is assembled in L1 and written with non-temporal
/// stores, which skip reading the destination lines in first; only where the output is
/// 16-byte aligned, ordinary stores otherwise.
///
/// # Safety
/// The CPU must support AVX ([`available`]). Requires `NF, NT <= MAX`
/// (checked).
#[target_feature(enable = "avx")]
pub(super) unsafe fn rgb_kernel<const NT: usize, const NF: usize>(
    mt: &[f32],
    src: &[f32],
    dst: &mut [f32],
    stream: bool,
) -> usize {
    let (ns, nd) = (3 * NF, 3 * NT);
    assert!(NF <= MAX && NT <= MAX);
    // Every 4-value group written starts at a multiple of 4 values from `dst`'s start.
    let stream = stream && nd % 4 == 0 && (dst.as_ptr() as usize).is_multiple_of(16);
    let mt = &mt[..NT * NF];
    // Target coefficients are done in blocks of at most 12 accumulators (they, the source
    // value and a broadcast weight fit the 16 registers); the last block may overlap the
    // one before, recomputing the same values.
    const ACC: usize = 12;
    let blocks = NT.div_ceil(ACC);
    let b = NT.div_ceil(blocks);
    // Source column j of the 8 probes, lane p = probe p; likewise the target columns.
    let mut sc = [_mm256_setzero_ps(); 3 * MAX];
    let mut tc = [_mm256_setzero_ps(); 3 * MAX];
    // One block's output, when streaming.
    let mut stage = [0.0f32; 8 * 3 * MAX];
    let mut done = 0;
    for (s, d) in src.chunks_exact(8 * ns).zip(dst.chunks_exact_mut(8 * nd)) {
        // Columns in groups of 4; the last group ends at the probe's end and may overlap
        // the one before.
        for g in 0..ns.div_ceil(4) {
            let j = (4 * g).min(ns - 4);
            sc[j..j + 4].copy_from_slice(&load_cols4(s, ns, j));
        }
        for c in 0..3 {
            for blk in 0..blocks {
                let i0 = (blk * b).min(NT - b);
                let mut acc = [_mm256_setzero_ps(); ACC];
                for k in 0..NF {
                    let v = sc[3 * k + c];
                    let col = &mt[k * NT + i0..k * NT + i0 + b];
                    for i in 0..b {
                        acc[i] = _mm256_add_ps(acc[i], _mm256_mul_ps(_mm256_set1_ps(col[i]), v));
                    }
                }
                for i in 0..b {
                    tc[3 * (i0 + i) + c] = acc[i];
                }
            }
        }
        let out = if stream {
            &mut stage[..8 * nd]
        } else {
            &mut d[..]
        };
        for g in 0..nd.div_ceil(4) {
            let j = (4 * g).min(nd - 4);
            store_cols4(out, nd, j, [tc[j], tc[j + 1], tc[j + 2], tc[j + 3]]);
        }
        if stream {
            stream_copy(&stage[..8 * nd], d);
        }
        done += 8;
    }
    if stream {
        // Non-temporal stores are weakly ordered: make them visible before returning.
        _mm_sfence();
    }
    done
}
