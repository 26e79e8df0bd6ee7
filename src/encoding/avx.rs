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
//! of an 8-value subslice, bounds-checked before its pointer is taken.

use std::arch::x86_64::*;

/// Most coefficients per channel (either side) this kernel takes.
pub(super) const MAX: usize = 36;

/// Whether this CPU can run [`rgb_kernel`].
pub(super) fn available() -> bool {
    is_x86_feature_detected!("avx")
}

#[inline]
#[target_feature(enable = "avx")]
unsafe fn load8(s: &[f32]) -> __m256 {
    let s = &s[..8];
    _mm256_loadu_ps(s.as_ptr())
}

#[inline]
#[target_feature(enable = "avx")]
unsafe fn store8(d: &mut [f32], v: __m256) {
    let d = &mut d[..8];
    _mm256_storeu_ps(d.as_mut_ptr(), v)
}

/// 8 × 8 transpose: `out[j]` lane `p` = `r[p]` lane `j`.
#[inline]
#[target_feature(enable = "avx")]
unsafe fn transpose8(r: [__m256; 8]) -> [__m256; 8] {
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(u0, u4),
        _mm256_permute2f128_ps::<0x20>(u1, u5),
        _mm256_permute2f128_ps::<0x20>(u2, u6),
        _mm256_permute2f128_ps::<0x20>(u3, u7),
        _mm256_permute2f128_ps::<0x31>(u0, u4),
        _mm256_permute2f128_ps::<0x31>(u1, u5),
        _mm256_permute2f128_ps::<0x31>(u2, u6),
        _mm256_permute2f128_ps::<0x31>(u3, u7),
    ]
}

/// Converts the leading whole blocks of 8 probes (`NF` source, `NT` target coefficients
/// per channel, RGB interleaved; `mt` column-major `NT × NF`), exactly as
/// [`super::rgb_kernel_fixed`] would; returns the number of probes converted (a multiple
/// of 8), leaving the rest to the scalar kernel.
///
/// # Safety
/// The CPU must support AVX ([`available`]). Requires `8 <= 3 NF, 3 NT` and `NF, NT <= MAX`
/// (checked).
#[target_feature(enable = "avx")]
pub(super) unsafe fn rgb_kernel<const NT: usize, const NF: usize>(
    mt: &[f32],
    src: &[f32],
    dst: &mut [f32],
) -> usize {
    let (ns, nd) = (3 * NF, 3 * NT);
    assert!(ns >= 8 && nd >= 8 && NF <= MAX && NT <= MAX);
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
    let mut done = 0;
    for (s, d) in src.chunks_exact(8 * ns).zip(dst.chunks_exact_mut(8 * nd)) {
        // Columns in tiles of 8; the last tile ends at the probe's end and may overlap
        // the one before.
        let mut j0 = 0;
        loop {
            let j = j0.min(ns - 8);
            let rows = [
                load8(&s[j..]),
                load8(&s[ns + j..]),
                load8(&s[2 * ns + j..]),
                load8(&s[3 * ns + j..]),
                load8(&s[4 * ns + j..]),
                load8(&s[5 * ns + j..]),
                load8(&s[6 * ns + j..]),
                load8(&s[7 * ns + j..]),
            ];
            sc[j..j + 8].copy_from_slice(&transpose8(rows));
            if j + 8 >= ns {
                break;
            }
            j0 += 8;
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
        let mut j0 = 0;
        loop {
            let j = j0.min(nd - 8);
            let cols = [
                tc[j],
                tc[j + 1],
                tc[j + 2],
                tc[j + 3],
                tc[j + 4],
                tc[j + 5],
                tc[j + 6],
                tc[j + 7],
            ];
            let rows = transpose8(cols);
            for (p, &r) in rows.iter().enumerate() {
                store8(&mut d[p * nd + j..], r);
            }
            if j + 8 >= nd {
                break;
            }
            j0 += 8;
        }
        done += 8;
    }
    done
}
