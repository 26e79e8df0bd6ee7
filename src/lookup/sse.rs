//! One-direction lookups in SSE lanes (SSE2 is part of x86_64): RGB triples of
//! coefficients, the three face slots of YCoCg (the arithmetic of [`bezier_cw`],
//! [`bezier_cp`], [`linear_w`] and [`ycocg_combine`], value for value), four SG
//! lobes' exponentials at a time ([`exp_neg`] on [`W4`] lanes).

use super::*;
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Sub};

// SAFETY (all intrinsics here): SSE2 is always available on x86_64.

/// Four f32 lanes.
#[derive(Clone, Copy, Debug)]
pub(super) struct W4(__m128);

macro_rules! w4_binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for W4 {
            type Output = W4;
            #[inline(always)]
            fn $f(self, o: W4) -> W4 {
                W4(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
w4_binop!(Add, add, _mm_add_ps);
w4_binop!(Sub, sub, _mm_sub_ps);
w4_binop!(Mul, mul, _mm_mul_ps);
w4_binop!(Div, div, _mm_div_ps);

impl Lane for W4 {
    #[inline(always)]
    fn splat(v: f32) -> W4 {
        W4(unsafe { _mm_set1_ps(v) })
    }
    #[inline(always)]
    fn pos(self) -> W4 {
        W4(unsafe { _mm_max_ps(self.0, _mm_setzero_ps()) })
    }
    #[inline(always)]
    fn abs(self) -> W4 {
        W4(unsafe { _mm_andnot_ps(_mm_set1_ps(-0.0), self.0) })
    }
    #[inline(always)]
    fn if_pos(c: W4, a: W4, b: W4) -> W4 {
        W4(unsafe {
            let m = _mm_cmpgt_ps(c.0, _mm_setzero_ps());
            _mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0))
        })
    }
    #[inline(always)]
    fn if_neg(c: W4, a: W4, b: W4) -> W4 {
        W4(unsafe {
            let m = _mm_cmplt_ps(c.0, _mm_setzero_ps());
            _mm_or_ps(_mm_and_ps(m, a.0), _mm_andnot_ps(m, b.0))
        })
    }
    #[inline(always)]
    fn max_or(self, lo: W4) -> W4 {
        W4(unsafe { _mm_max_ps(self.0, lo.0) })
    }
    #[inline(always)]
    fn pow2i(n: W4) -> W4 {
        W4(unsafe {
            let e = _mm_add_epi32(_mm_cvttps_epi32(n.0), _mm_set1_epi32(127));
            _mm_castsi128_ps(_mm_slli_epi32::<23>(e))
        })
    }
}

/// SG with `n >= 2` lobes: four exponentials per step, then `Σ_k w_k · p[3k..3k+3]`
/// in k order from zero, the last triple loaded one value early and shifted.
#[inline(always)]
pub(super) fn sg(
    axes4: &[[[f32; 4]; 3]],
    n: usize,
    lambda: f32,
    probe: &[f32],
    x: f32,
    y: f32,
    z: f32,
) -> [f32; 3] {
    let p = &probe[..3 * n];
    let (xv, yv, zv, l) = (W4::splat(x), W4::splat(y), W4::splat(z), W4::splat(lambda));
    unsafe {
        let mut acc = _mm_setzero_ps();
        for (c, ax) in axes4.iter().enumerate() {
            let a = ax.map(|v| W4(_mm_loadu_ps(v.as_ptr())));
            let w = exp_neg(sg_arg(a, l, xv, yv, zv));
            let mut wl = [0.0f32; 4];
            _mm_storeu_ps(wl.as_mut_ptr(), w.0);
            for (i, &wk) in wl.iter().enumerate().take(n - 4 * c) {
                let k = 4 * c + i;
                // In bounds: 3k + 4 <= 3n − 2 before the last; the last (k >= 1, as
                // n >= 2) ends at 3n.
                let v = if k + 1 < n {
                    triple(p, 3 * k)
                } else {
                    triple_at_end(p, 3 * k)
                };
                acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(wk), v));
            }
        }
        rgb(acc)
    }
}

/// Lanes `[1, 2, 0, 3]`: slot k gets slot k+1.
#[inline(always)]
fn rot1(v: __m128) -> __m128 {
    unsafe { _mm_shuffle_ps::<0b11_00_10_01>(v, v) }
}

/// Lanes `[2, 0, 1, 3]`: slot k gets slot k+2.
#[inline(always)]
fn rot2(v: __m128) -> __m128 {
    unsafe { _mm_shuffle_ps::<0b11_01_00_10>(v, v) }
}

#[inline(always)]
fn bcast0(v: __m128) -> __m128 {
    unsafe { _mm_shuffle_ps::<0>(v, v) }
}

/// `(v0 + v1) + v2` in lane 0.
#[inline(always)]
fn sum3(v: __m128) -> __m128 {
    unsafe { _mm_add_ss(_mm_add_ss(v, rot1(v)), rot2(v)) }
}

/// Offsets of the RBF pairs' coefficients by sign bit, in [`RBF_PAIRS`] order: vertex
/// i at 3i, its antipode at 3(i^3); pair 4 (vertices 8, 11) one value early, so that
/// vertex 11's four-value load stays inside the probe, and shifted back after.
const RBF_OFF: [[usize; 2]; 6] = [[0, 9], [3, 6], [12, 21], [15, 18], [23, 32], [27, 30]];

/// [`RBF_OFF`] of all six pairs for every 6-bit sign mask (one byte load per pair).
static RBF_OFFS: [[u8; 8]; 64] = {
    let mut t = [[0u8; 8]; 64];
    let mut m = 0;
    while m < 64 {
        let mut j = 0;
        while j < 6 {
            t[m][j] = RBF_OFF[j][(m >> j) & 1] as u8;
            j += 1;
        }
        m += 1;
    }
    t
};

/// One-direction RBF with the six dot products in SSE lanes and each picked
/// coefficient triple in one vector: the arithmetic of [`rbf_dots`], [`rbf_w`] and
/// [`acc3`] over the pairs in order, value for value.
#[inline(always)]
pub(super) fn rbf(probe: &[f32], x: f32, y: f32, z: f32, a: f32, b: f32) -> [f32; 3] {
    const S: f32 = 0.850_650_8; // 1/√(1 + Φ²), as in `rbf_dots`
    const P: f32 = 0.525_731_1; // Φ/√(1 + Φ²)
    let p: &[f32; 36] = probe[..36].try_into().unwrap();
    unsafe {
        // lo: [sx + py, py − sx, sy + pz, pz − sy]; hi: [px + sz, sz − px, 0, 0]:
        // products m = [sx, py, sy, pz], h = [px, sz, 0, 0], each plus or minus
        // its pair-swapped self (x + y = y + x exactly, x − y = x + (−y)).
        let d = _mm_setr_ps(x, y, z, 0.0);
        let m = _mm_mul_ps(
            _mm_shuffle_ps::<0b10_01_01_00>(d, d),
            _mm_setr_ps(S, P, S, P),
        );
        let h = _mm_mul_ps(
            _mm_shuffle_ps::<0b11_11_10_00>(d, d),
            _mm_setr_ps(P, S, 0.0, 0.0),
        );
        let neg = _mm_setr_ps(0.0, -0.0, 0.0, -0.0);
        let lo = _mm_add_ps(m, _mm_xor_ps(_mm_shuffle_ps::<0b10_11_00_01>(m, m), neg));
        let hi = _mm_add_ps(h, _mm_xor_ps(_mm_shuffle_ps::<0b10_11_00_01>(h, h), neg));
        let signs = (_mm_movemask_ps(lo) | (_mm_movemask_ps(hi) << 4)) as usize;
        let w = |c: __m128| {
            let c2 = _mm_mul_ps(c, c);
            _mm_mul_ps(
                c2,
                _mm_add_ps(_mm_set1_ps(a), _mm_mul_ps(_mm_set1_ps(b), c2)),
            )
        };
        let (wl, wh) = (w(lo), w(hi));
        let ws = [
            _mm_shuffle_ps::<0x00>(wl, wl),
            _mm_shuffle_ps::<0x55>(wl, wl),
            _mm_shuffle_ps::<0xAA>(wl, wl),
            _mm_shuffle_ps::<0xFF>(wl, wl),
            _mm_shuffle_ps::<0x00>(wh, wh),
            _mm_shuffle_ps::<0x55>(wh, wh),
        ];
        let mut acc = _mm_setzero_ps();
        let offs = &RBF_OFFS[signs & 63];
        for j in 0..6 {
            let o = offs[j] as usize;
            // Every offset is at most 32 and `p` holds 36 values; pair 4's are
            // one value early.
            let v = if j == 4 {
                triple_at_end(p, o + 1)
            } else {
                triple(p, o)
            };
            acc = _mm_add_ps(acc, _mm_mul_ps(ws[j], v));
        }
        rgb(acc)
    }
}

/// `Σ_k w_k · p[3k..3k+3]` with each triple in one vector, in k order (as
/// [`acc3`] from zero); the last triple is loaded one value early and shifted.
#[inline(always)]
pub(super) fn weighted_rgb<const N: usize, const M: usize>(p: &[f32; M], w: &[f32; N]) -> [f32; 3] {
    const { assert!(M == 3 * N && N >= 2) };
    unsafe {
        let mut acc = _mm_setzero_ps();
        for k in 0..N - 1 {
            // 3k + 4 <= 3N - 2 < M.
            let v = triple(p, 3 * k);
            acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w[k]), v));
        }
        let v = triple_at_end(p, 3 * (N - 1));
        acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w[N - 1]), v));
        rgb(acc)
    }
}

/// Ambient Cube: `Σ_a w_a · p[3k_a..3k_a+3]` in axis order from zero; the z faces
/// (the last two triples) are loaded one value early and shifted.
#[inline(always)]
pub(super) fn cube(p: &[f32; 18], w: [f32; 3], k: [usize; 3]) -> [f32; 3] {
    unsafe {
        // k[0] <= 1 and k[1] <= 3 end their loads by 3·3 + 4 = 13; k[2] is 4 or 5,
        // loaded from 3·k[2] − 1 <= 14, ending at 18.
        let v0 = triple(p, 3 * k[0]);
        let v1 = triple(p, 3 * k[1]);
        let v2 = triple_at_end(p, 3 * k[2]);
        let mut acc = _mm_add_ps(_mm_setzero_ps(), _mm_mul_ps(_mm_set1_ps(w[0]), v0));
        acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w[1]), v1));
        acc = _mm_add_ps(acc, _mm_mul_ps(_mm_set1_ps(w[2]), v2));
        rgb(acc)
    }
}

/// `p[i..i + 3]` in lanes 0..3 (lane 3 is `p[i + 3]`).
///
/// # Safety
/// `i + 4 <= p.len()`.
#[inline(always)]
unsafe fn triple(p: &[f32], i: usize) -> __m128 {
    debug_assert!(i + 4 <= p.len());
    // SAFETY: the caller's precondition.
    unsafe { _mm_loadu_ps(p.as_ptr().add(i)) }
}

/// `p[i..i + 3]` in lanes 0..3 for a triple that may end the slice: loaded from
/// `i − 1` and shifted down one lane.
///
/// # Safety
/// `1 <= i` and `i + 3 <= p.len()`.
#[inline(always)]
unsafe fn triple_at_end(p: &[f32], i: usize) -> __m128 {
    debug_assert!(i >= 1 && i + 3 <= p.len());
    // SAFETY: the caller's precondition.
    let v = unsafe { _mm_loadu_ps(p.as_ptr().add(i - 1)) };
    unsafe { _mm_shuffle_ps::<0b11_11_10_01>(v, v) }
}

/// The first three lanes.
#[inline(always)]
fn rgb(v: __m128) -> [f32; 3] {
    let mut out = [0.0f32; 4];
    // SAFETY: SSE2.
    unsafe { _mm_storeu_ps(out.as_mut_ptr(), v) };
    [out[0], out[1], out[2]]
}

#[inline(always)]
pub(super) fn ycocg(fc: &Face, probe: &[f32], x: f32, y: f32, z: f32, normalise: bool) -> [f32; 3] {
    const A0: f32 = 6.0 * -0.069_098_3;
    const A1: f32 = 6.0 * 0.239_918_97;
    const A2: f32 = 6.0 * 0.223_606_8;
    let v = fc.v.map(|v| v as usize);
    let (py, pco, pcg) = (&probe[..36], &probe[36..48], &probe[48..60]);
    let (y0, y1, y2) = (
        three(py, 3 * v[0]),
        three(py, 3 * v[1]),
        three(py, 3 * v[2]),
    );
    let (co, cg) = (v.map(|v| pco[v]), v.map(|v| pcg[v]));
    unsafe {
        let ld = |a: &[f32; 4]| _mm_loadu_ps(a.as_ptr());
        let zero = _mm_setzero_ps();
        let b = _mm_add_ps(
            _mm_add_ps(
                _mm_mul_ps(ld(&fc.nt[0]), _mm_set1_ps(x)),
                _mm_mul_ps(ld(&fc.nt[1]), _mm_set1_ps(y)),
            ),
            _mm_mul_ps(ld(&fc.nt[2]), _mm_set1_ps(z)),
        );
        let b = _mm_max_ps(b, zero);
        let (b1, b2) = (rot1(b), rot2(b));
        let q = _mm_mul_ps(b1, b2);
        let (q1, q2) = (rot1(q), rot2(q));
        let den = sum3(q);
        let r = _mm_div_ss(_mm_mul_ss(b, q), den);
        let r = bcast0(_mm_and_ps(r, _mm_cmpgt_ss(den, zero)));
        let s0 = _mm_mul_ps(_mm_set1_ps(A0), r);
        let m1 = _mm_mul_ps(q, _mm_mul_ps(_mm_set1_ps(A1), r));
        let m2 = _mm_mul_ps(q, _mm_mul_ps(_mm_set1_ps(A2), r));
        let sa = _mm_mul_ps(b, b);
        let s3 = _mm_mul_ps(sa, _mm_set1_ps(3.0));
        let w0 = _mm_add_ps(_mm_mul_ps(sa, b), _mm_mul_ps(s0, _mm_add_ps(q1, q2)));
        let wp = _mm_add_ps(_mm_add_ps(_mm_mul_ps(s3, b1), rot2(m1)), rot1(m2));
        let wo = _mm_add_ps(_mm_add_ps(_mm_mul_ps(s3, b2), rot1(m1)), rot2(m2));
        let f = _mm_setr_ps(y0[0], y1[0], y2[0], 0.0);
        let gt = _mm_setr_ps(y0[1], y1[1], y2[1], 0.0);
        let gs = _mm_setr_ps(y0[2], y1[2], y2[2], 0.0);
        let rf = _mm_mul_ps(_mm_set1_ps(R5), f);
        let ep = _mm_add_ps(
            _mm_add_ps(rf, _mm_mul_ps(ld(&fc.tt[0]), gt)),
            _mm_mul_ps(ld(&fc.tt[1]), gs),
        );
        let eo = _mm_add_ps(
            _mm_add_ps(rf, _mm_mul_ps(ld(&fc.tt[2]), gt)),
            _mm_mul_ps(ld(&fc.tt[3]), gs),
        );
        let part = _mm_add_ps(
            _mm_add_ps(_mm_mul_ps(w0, f), _mm_mul_ps(wp, ep)),
            _mm_mul_ps(wo, eo),
        );
        let yv = _mm_cvtss_f32(sum3(part));
        let l = if normalise {
            _mm_mul_ps(b, bcast0(_mm_div_ss(_mm_set_ss(1.0), sum3(b))))
        } else {
            b
        };
        let co = _mm_cvtss_f32(sum3(_mm_mul_ps(l, _mm_setr_ps(co[0], co[1], co[2], 0.0))));
        let cg = _mm_cvtss_f32(sum3(_mm_mul_ps(l, _mm_setr_ps(cg[0], cg[1], cg[2], 0.0))));
        ycocg_rgb(yv, co, cg)
    }
}
