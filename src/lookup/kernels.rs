//! The lookups' arithmetic, written once, generic over [`Lane`]: `f32` for one
//! direction (the portable path, and the fallback on every target) and the SIMD lanes
//! of `sse` and `avx2`. Every function performs the same IEEE operations in the same
//! order on every lane type (no FMA contraction, selects instead of branches).

use crate::ico;
use std::ops::{Add, Div, Mul, Sub};

/// The arithmetic the kernels need, on one value (`f32`) or one per SIMD lane.
///
/// The kernels avoid `array::map` and the like: the SIMD lane operations must inline
/// into the AVX2 batch function, which they cannot through generic library code.
pub(super) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    fn splat(v: f32) -> Self;
    /// `x > 0 ? x : +0` (−0.0 and NaN give +0.0).
    fn pos(self) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// `c > 0 ? a : b`.
    fn if_pos(c: Self, a: Self, b: Self) -> Self;
    /// `c < 0 ? a : b`.
    fn if_neg(c: Self, a: Self, b: Self) -> Self;
    /// `max(self, lo)` (`lo` where `self` is NaN).
    fn max_or(self, lo: Self) -> Self;
    /// `self` rounded to the nearest integer (ties to even), for |self| < 2²²: the
    /// 1.5·2²³ shift, the same IEEE operations on every path.
    fn round_int(self) -> Self {
        const SHIFT: f32 = 12_582_912.0; // 1.5 · 2²³
        (self + Self::splat(SHIFT)) - Self::splat(SHIFT)
    }
    /// `2^n` for an integer-valued `n` in −126..=127.
    fn pow2i(n: Self) -> Self;
}

/// `e^x` for `x <= 0` (the SG lobes' range), f32, the same operations on every path:
/// `x = n ln 2 + r` with `|r| <= ln 2 / 2` (Cody–Waite split of ln 2), `e^r` by its
/// degree-6 Taylor polynomial (truncation `|r|⁷/7! < 1.3e-7` relative), times `2^n`.
/// Below −87 (where `2^n` would leave the normal range) it returns about `1.6e-38`.
#[inline(always)]
pub(super) fn exp_neg<L: Lane>(x: L) -> L {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_145_75; // ln 2 to 16 bits, so n·LN2_HI is exact
    const LN2_LO: f32 = 1.428_606_8e-6; // ln 2 − LN2_HI
    let x = x.max_or(s(-87.0));
    let n = (x * s(LOG2E)).round_int();
    let r = (x - n * s(LN2_HI)) - n * s(LN2_LO);
    // 1 + r + r²/2! + … + r⁶/6!, Horner
    let mut p = s::<L>(1.0 / 720.0);
    for c in [1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0] {
        p = p * r + s(c);
    }
    p * L::pow2i(n)
}

impl Lane for f32 {
    #[inline(always)]
    fn splat(v: f32) -> f32 {
        v
    }
    #[inline(always)]
    fn pos(self) -> f32 {
        if self > 0.0 {
            self
        } else {
            0.0
        }
    }
    #[inline(always)]
    fn abs(self) -> f32 {
        f32::abs(self)
    }
    #[inline(always)]
    fn if_pos(c: f32, a: f32, b: f32) -> f32 {
        if c > 0.0 {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn if_neg(c: f32, a: f32, b: f32) -> f32 {
        if c < 0.0 {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max_or(self, lo: f32) -> f32 {
        // As maxps(self, lo): `self > lo ? self : lo`.
        if self > lo {
            self
        } else {
            lo
        }
    }
    #[inline(always)]
    fn pow2i(n: f32) -> f32 {
        f32::from_bits(((n as i32 + 127) as u32) << 23)
    }
}

#[inline(always)]
pub(super) fn s<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// `acc += w · p`, per colour channel.
#[inline(always)]
pub(super) fn acc3<L: Lane>(acc: &mut [L; 3], w: L, p: [L; 3]) {
    for c in 0..3 {
        acc[c] = acc[c] + w * p[c];
    }
}

pub(super) const K0: f32 = 0.282_094_8; // 1/(2√π)
pub(super) const K1: f32 = 0.488_602_5; // √(3/4π)
pub(super) const K2: f32 = 1.092_548_4; // √(15/4π)
pub(super) const K20: f32 = 0.315_391_57; // √(5/16π)
pub(super) const K22: f32 = 0.546_274_2; // √(15/16π)

#[inline(always)]
pub(super) fn sh2_w<L: Lane>(x: L, y: L, z: L) -> [L; 4] {
    [s(K0), s::<L>(-K1) * y, s::<L>(K1) * z, s::<L>(-K1) * x]
}

#[inline(always)]
pub(super) fn sh3_w<L: Lane>(x: L, y: L, z: L) -> [L; 9] {
    [
        s(K0),
        s::<L>(-K1) * y,
        s::<L>(K1) * z,
        s::<L>(-K1) * x,
        s::<L>(K2) * x * y,
        s::<L>(-K2) * y * z,
        s::<L>(K20) * (s::<L>(3.0) * z * z - s(1.0)),
        s::<L>(-K2) * x * z,
        s::<L>(K22) * (x * x - y * y),
    ]
}

/// The six great-circle dot products `d·v̂ᵢ` of the RBF pairs (vertex i, antipode
/// i^3), i in [`RBF_PAIRS`] order.
#[inline(always)]
pub(super) fn rbf_dots<L: Lane>(x: L, y: L, z: L) -> [L; 6] {
    const S: f32 = 0.850_650_8; // 1/√(1 + Φ²)
    const P: f32 = 0.525_731_1; // Φ/√(1 + Φ²)
    let (sx, py) = (s::<L>(S) * x, s::<L>(P) * y);
    let (sy, pz) = (s::<L>(S) * y, s::<L>(P) * z);
    let (px, sz) = (s::<L>(P) * x, s::<L>(S) * z);
    [sx + py, py - sx, sy + pz, pz - sy, px + sz, sz - px]
}

/// Vertex i of each RBF pair; its antipode is i^3.
pub(super) const RBF_PAIRS: [usize; 6] = [0, 1, 4, 5, 8, 9];

/// The lobe weight `c²(α + β c²)`: even in c, so one value serves the pair.
#[inline(always)]
pub(super) fn rbf_w<L: Lane>(c: L, a: f32, b: f32) -> L {
    let c2 = c * c;
    c2 * (s::<L>(a) + s::<L>(b) * c2)
}

/// The SG exponent `λ (a·d − 1)` of lobe axis `a`.
#[inline(always)]
pub(super) fn sg_arg<L: Lane>(a: [L; 3], lambda: L, x: L, y: L, z: L) -> L {
    lambda * (a[0] * x + a[1] * y + a[2] * z - s(1.0))
}

/// The edge-plane tests of the face lookup (see [`ico::face_of_f32`]).
#[inline(always)]
pub(super) fn face_tests<L: Lane>(x: L, y: L, z: L) -> [L; 3] {
    const P: f32 = ico::PHI as f32;
    const P2: f32 = (ico::PHI * ico::PHI) as f32;
    let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
    [
        ax + s::<L>(P2) * ay - s::<L>(P) * az,
        s::<L>(-P) * ax + ay + s::<L>(P2) * az,
        s::<L>(P2) * ax - s::<L>(P) * ay + az,
    ]
}

/// Clamped spherical barycentrics `max(0, d·Nᵢ)` given the face's dual rows.
#[inline(always)]
pub(super) fn bary<L: Lane>(n: [[L; 3]; 3], x: L, y: L, z: L) -> [L; 3] {
    let b = |i: usize| (n[i][0] * x + n[i][1] * y + n[i][2] * z).pos();
    [b(0), b(1), b(2)]
}

/// Gnomonic (normalised) linear weights.
#[inline(always)]
pub(super) fn linear_w<L: Lane>(b: [L; 3]) -> [L; 3] {
    let r = s::<L>(1.0) / (b[0] + b[1] + b[2]);
    [b[0] * r, b[1] * r, b[2] * r]
}

pub(super) const R5: f32 = 0.447_213_6; // 1/√5

/// Weights of the hybrid cubic Bézier on its control points, per local vertex a with
/// neighbours p = a+1, o = a+2 (mod 3): `[W_a, e_p, e_o]` at 3a for the corner
/// (value f_a) and the edge points near a towards p and o.
///
/// With `h_k = 6 b0 b1 b2 ω_k = 6 r q_k`, `q_k` the product of the other two
/// barycentrics and `r = b0 b1 b2 / Σq`, folding the interior terms into the points
/// they are made of gives `W_a = b_a³ + a0 (h_p + h_o)` and
/// `e_p = 3 b_a² b_p + a1 h_o + a2 h_p`.
#[inline(always)]
pub(super) fn bezier_cw<L: Lane>(b: [L; 3]) -> [L; 9] {
    // a0 = (√5 − 5)/40, a1 = (11√5 − 15)/40, a2 = √5/10, each × 6
    const A0: f32 = 6.0 * -0.069_098_3;
    const A1: f32 = 6.0 * 0.239_918_97;
    const A2: f32 = 6.0 * 0.223_606_8;
    let q = [b[1] * b[2], b[0] * b[2], b[0] * b[1]];
    let den = q[0] + q[1] + q[2];
    // The hybrid term vanishes at a vertex, where the denominator does too.
    let r = L::if_pos(den, b[0] * q[0] / den, s(0.0));
    let (s0, s1, s2) = (s::<L>(A0) * r, s::<L>(A1) * r, s::<L>(A2) * r);
    let m1 = [s1 * q[0], s1 * q[1], s1 * q[2]];
    let m2 = [s2 * q[0], s2 * q[1], s2 * q[2]];
    let mut w = [s(0.0); 9];
    for a in 0..3 {
        let (p, o) = ((a + 1) % 3, (a + 2) % 3);
        let sa = b[a] * b[a];
        let s3 = sa * s(3.0);
        w[3 * a] = sa * b[a] + s0 * (q[p] + q[o]);
        w[3 * a + 1] = s3 * b[p] + m1[o] + m2[p];
        w[3 * a + 2] = s3 * b[o] + m1[p] + m2[o];
    }
    w
}

/// Control points of local vertex a from its coefficients `v = (f, d/dt, d/ds)`:
/// the corner `f` and the edge points `f/√5 + t·∇f` towards p and o, where
/// `t = [u_p·t̂_a, u_p·ŝ_a, u_o·t̂_a, u_o·ŝ_a]·2/(3√5)` (a face constant).
#[inline(always)]
pub(super) fn bezier_cp<L: Lane>(v: [L; 3], t: [L; 4]) -> [L; 3] {
    let rf = s::<L>(R5) * v[0];
    [
        v[0],
        rf + t[0] * v[1] + t[1] * v[2],
        rf + t[2] * v[1] + t[3] * v[2],
    ]
}

/// The 9 local weights of the Bézier basis (vertex a, component value/d_t/d_s at
/// 3a + c): the control weights [`bezier_cw`] pushed through [`bezier_cp`].
#[inline(always)]
pub(super) fn bezier_w<L: Lane>(b: [L; 3], t: [[L; 4]; 3]) -> [L; 9] {
    let cw = bezier_cw(b);
    let mut w = [s(0.0); 9];
    for a in 0..3 {
        let (ep, eo) = (cw[3 * a + 1], cw[3 * a + 2]);
        w[3 * a] = cw[3 * a] + (ep + eo) * s(R5);
        w[3 * a + 1] = ep * t[a][0] + eo * t[a][2];
        w[3 * a + 2] = ep * t[a][1] + eo * t[a][3];
    }
    w
}

/// Ambient Dice YCoCg from the control weights `w`, the control points `cp[slot]`, the
/// linear weights `l` and the slots' Co and Cg values. Sums in a fixed tree order
/// (per slot, then slot 0 + slot 1, then slot 2), the order the SSE one-direction
/// code also keeps.
#[inline(always)]
pub(super) fn ycocg_combine<L: Lane>(
    w: [L; 9],
    cp: [[L; 3]; 3],
    l: [L; 3],
    co: [L; 3],
    cg: [L; 3],
) -> [L; 3] {
    let mut part = [s(0.0); 3];
    for k in 0..3 {
        part[k] = w[3 * k] * cp[k][0] + w[3 * k + 1] * cp[k][1] + w[3 * k + 2] * cp[k][2];
    }
    let yv = part[0] + part[1] + part[2];
    let co = l[0] * co[0] + l[1] * co[1] + l[2] * co[2];
    let cg = l[0] * cg[0] + l[1] * cg[1] + l[2] * cg[2];
    ycocg_rgb(yv, co, cg)
}

/// `[Y + Co − Cg, Y + Cg, Y − Co − Cg]`.
#[inline(always)]
pub(super) fn ycocg_rgb<L: Lane>(y: L, co: L, cg: L) -> [L; 3] {
    [y + co - cg, y + cg, y - co - cg]
}
