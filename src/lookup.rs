//! Fast f32 lookups: the RGB signal of one stored probe at a direction, as a shader
//! would compute it. This is the code whose cost the lookup benchmark measures and the
//! report quotes; it is tested against the f64 reference path
//! ([`Encoding::eval_rgb`]).
//!
//! Precondition for every lookup: `d` is a unit vector and `probe` holds
//! `encoding.coeffs_per_probe()` values in the encoding's layout.
//!
//! Every encoding's arithmetic is written once, generic over `Lane`: `f32` for one
//! direction ([`Lookup::eval`]) and an 8-wide lane vector for [`Lookup::eval_batch`]
//! (AVX2, detected at run time; elsewhere the batch runs the one-direction code).
//! Both perform the same IEEE operations in the same order (no FMA contraction, selects
//! instead of branches), so every path returns the same bytes for the same input; the
//! tests check that bit for bit. The one-direction code fetches the selected
//! coefficients by computed index, the batch selects them by blends or in-register
//! table permutes (per-face tables built once per batch call) — the same values. On
//! x86_64 the one-direction sh2, sh3, ambient-cube, RBF and YCoCg lookups keep an RGB
//! triple (or a face's three slots) in one SSE vector (SSE2 is part of the target), so
//! each weighted term is one multiply and one add for all three channels, in the same
//! order as the per-channel code; elsewhere the per-channel code runs. SG lobes use
//! `exp_neg` (not libm's `exp`) on every path, four lobes per SSE step for one
//! direction. SH of orders other than 2 and 3 has no fast path: its batch runs the
//! one-direction code.

use crate::basis::Kind;
use crate::encoding::{ColorSpace, Encoding};
use crate::ico;
use std::ops::{Add, Div, Mul, Sub};

/// The arithmetic the kernels need, on one value (`f32`) or one per SIMD lane.
///
/// The kernels avoid `array::map` and the like: the SIMD lane operations must inline
/// into the AVX2 batch function, which they cannot through generic library code.
trait Lane:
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
fn exp_neg<L: Lane>(x: L) -> L {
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
fn s<L: Lane>(v: f32) -> L {
    L::splat(v)
}

/// `acc += w · p`, per colour channel.
#[inline(always)]
fn acc3<L: Lane>(acc: &mut [L; 3], w: L, p: [L; 3]) {
    for c in 0..3 {
        acc[c] = acc[c] + w * p[c];
    }
}

const K0: f32 = 0.282_094_8; // 1/(2√π)
const K1: f32 = 0.488_602_5; // √(3/4π)
const K2: f32 = 1.092_548_4; // √(15/4π)
const K20: f32 = 0.315_391_57; // √(5/16π)
const K22: f32 = 0.546_274_2; // √(15/16π)

#[inline(always)]
fn sh2_w<L: Lane>(x: L, y: L, z: L) -> [L; 4] {
    [s(K0), s::<L>(-K1) * y, s::<L>(K1) * z, s::<L>(-K1) * x]
}

#[inline(always)]
fn sh3_w<L: Lane>(x: L, y: L, z: L) -> [L; 9] {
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
fn rbf_dots<L: Lane>(x: L, y: L, z: L) -> [L; 6] {
    const S: f32 = 0.850_650_8; // 1/√(1 + Φ²)
    const P: f32 = 0.525_731_1; // Φ/√(1 + Φ²)
    let (sx, py) = (s::<L>(S) * x, s::<L>(P) * y);
    let (sy, pz) = (s::<L>(S) * y, s::<L>(P) * z);
    let (px, sz) = (s::<L>(P) * x, s::<L>(S) * z);
    [sx + py, py - sx, sy + pz, pz - sy, px + sz, sz - px]
}

/// Vertex i of each RBF pair; its antipode is i^3.
const RBF_PAIRS: [usize; 6] = [0, 1, 4, 5, 8, 9];

/// The lobe weight `c²(α + β c²)`: even in c, so one value serves the pair.
#[inline(always)]
fn rbf_w<L: Lane>(c: L, a: f32, b: f32) -> L {
    let c2 = c * c;
    c2 * (s::<L>(a) + s::<L>(b) * c2)
}

/// The SG exponent `λ (a·d − 1)` of lobe axis `a`.
#[inline(always)]
fn sg_arg<L: Lane>(a: [L; 3], lambda: L, x: L, y: L, z: L) -> L {
    lambda * (a[0] * x + a[1] * y + a[2] * z - s(1.0))
}

/// The edge-plane tests of the face lookup (see [`ico::face_of_f32`]).
#[inline(always)]
fn face_tests<L: Lane>(x: L, y: L, z: L) -> [L; 3] {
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
fn bary<L: Lane>(n: [[L; 3]; 3], x: L, y: L, z: L) -> [L; 3] {
    let b = |i: usize| (n[i][0] * x + n[i][1] * y + n[i][2] * z).pos();
    [b(0), b(1), b(2)]
}

/// Gnomonic (normalised) linear weights.
#[inline(always)]
fn linear_w<L: Lane>(b: [L; 3]) -> [L; 3] {
    let r = s::<L>(1.0) / (b[0] + b[1] + b[2]);
    [b[0] * r, b[1] * r, b[2] * r]
}

const R5: f32 = 0.447_213_6; // 1/√5

/// Weights of the hybrid cubic Bézier on its control points, per local vertex a with
/// neighbours p = a+1, o = a+2 (mod 3): `[W_a, e_p, e_o]` at 3a for the corner
/// (value f_a) and the edge points near a towards p and o.
///
/// With `h_k = 6 b0 b1 b2 ω_k = 6 r q_k`, `q_k` the product of the other two
/// barycentrics and `r = b0 b1 b2 / Σq`, folding the interior terms into the points
/// they are made of gives `W_a = b_a³ + a0 (h_p + h_o)` and
/// `e_p = 3 b_a² b_p + a1 h_o + a2 h_p`.
#[inline(always)]
fn bezier_cw<L: Lane>(b: [L; 3]) -> [L; 9] {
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
fn bezier_cp<L: Lane>(v: [L; 3], t: [L; 4]) -> [L; 3] {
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
fn bezier_w<L: Lane>(b: [L; 3], t: [[L; 4]; 3]) -> [L; 9] {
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
fn ycocg_combine<L: Lane>(w: [L; 9], cp: [[L; 3]; 3], l: [L; 3], co: [L; 3], cg: [L; 3]) -> [L; 3] {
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
fn ycocg_rgb<L: Lane>(y: L, co: L, cg: L) -> [L; 3] {
    [y + co - cg, y + cg, y - co - cg]
}

/// Per-face constants of the face-based lookups, contiguous per face.
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(32))]
struct Face {
    /// Dual rows Nᵢ of the face's unit vertices: `bᵢ = d·Nᵢ`.
    n: [[f32; 3]; 3],
    /// Per local vertex a: the Bézier edge constants of [`bezier_w`].
    t: [[f32; 4]; 3],
    /// The three vertex indices.
    v: [u32; 3],
    /// `n` and `t` transposed, one SSE vector per component (slots in lanes 0..3).
    nt: [[f32; 4]; 3],
    tt: [[f32; 4]; 4],
}

#[derive(Debug, Clone)]
enum Fast {
    Sh2,
    Sh3,
    ShN(usize),
    AmbientCube,
    /// α, β of the lobe `c²(α + β c²)`, divisor folded in
    Rbf(f32, f32),
    Linear {
        normalise: bool,
    },
    Bezier,
    /// Y on the Bézier basis, Co and Cg on the linear one (normalised, or the raw
    /// barycentrics of `ad-ycocg-sbb`).
    YCoCg {
        normalise: bool,
    },
    Sg {
        axes: Vec<[f32; 3]>,
        /// The axes by component, four lobes per entry (zero-padded): the lanes of the
        /// one-direction SSE lookup.
        axes4: Vec<[[f32; 4]; 3]>,
        lambda: f32,
    },
}

/// Directions of one timed pass of the lookup harness ([`single_pass`]): few enough
/// that they stay in L1 (12 KiB), so a pass times the lookup's arithmetic, not memory.
pub const BENCH_DIRECTIONS: usize = 1024;

/// The probe every lookup timing evaluates: `coeffs_per_probe` values `sin(0.37 i)`
/// (non-zero, of both signs, the same on every run).
pub fn bench_probe(enc: &Encoding) -> Vec<f32> {
    (0..enc.coeffs_per_probe())
        .map(|i| (i as f32 * 0.37).sin())
        .collect()
}

/// The lookup harness: one lookup per direction of `dirs`, one direction at a time. The
/// probe and a reference to each direction are black-boxed (the compiler can neither
/// hoist the lookup out of the loop nor drop its channels) and each result is consumed.
/// [`lookup_ns`] (`report`'s `lookup_ns`, the budget's record), `benches/lookup.rs`
/// (`lookup-single`) and `examples/lookup_time.rs` all time this function, so their
/// figures measure the same code.
#[inline(never)]
pub fn single_pass(lk: &Lookup, probe: &[f32], dirs: &[[f32; 3]]) {
    for d in dirs {
        std::hint::black_box(lk.eval(std::hint::black_box(probe), *std::hint::black_box(d)));
    }
}

/// Nanoseconds per lookup of one timed [`single_pass`] of `lk` over `dirs`.
pub fn time_single_pass(lk: &Lookup, probe: &[f32], dirs: &[[f32; 3]]) -> f64 {
    let t = std::time::Instant::now();
    single_pass(lk, probe, dirs);
    t.elapsed().as_secs_f64() * 1e9 / dirs.len().max(1) as f64
}

/// Measured ns per lookup of `enc`: one thread, one direction at a time, the best of
/// `samples / BENCH_DIRECTIONS` (at least 1) passes of [`single_pass`] over
/// [`bench_directions`]`(BENCH_DIRECTIONS)` on [`bench_probe`], after one untimed pass.
/// The best pass is the one least disturbed by other work on the machine, as README's
/// lookup table (`examples/lookup_time.rs`, best of 100 rounds).
pub fn lookup_ns(enc: &Encoding, samples: usize) -> f64 {
    let lk = Lookup::new(enc);
    let probe = bench_probe(enc);
    let dirs = bench_directions(BENCH_DIRECTIONS);
    single_pass(&lk, &probe, &dirs);
    (0..samples.div_ceil(BENCH_DIRECTIONS).max(1))
        .map(|_| time_single_pass(&lk, &probe, &dirs))
        .fold(f64::INFINITY, f64::min)
}

/// `n` unit directions, uniform on the sphere and the same on every run (a 64-bit LCG,
/// rejection from the cube): the directions the lookup benchmark and its instruction
/// counter time.
pub fn bench_directions(n: usize) -> Vec<[f32; 3]> {
    let mut s = 42u64;
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let mut u = [0.0f32; 3];
        for x in u.iter_mut() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *x = ((s >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0;
        }
        let l = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if l > 0.1 && l <= 1.0 {
            out.push(u.map(|v| v / l));
        }
    }
    out
}

/// A prepared fast evaluator for one encoding.
#[derive(Debug, Clone)]
pub struct Lookup {
    fast: Fast,
    faces: [Face; 20],
    fetches: usize,
}

/// The face of `d` from the edge-plane tests `t` (as [`ico::face_of_f32`]): octant
/// `bx + 2by + 4bz`, or the straddling face across the first failing edge plane.
#[inline(always)]
fn face_index(x: f32, y: f32, z: f32, t: [f32; 3]) -> usize {
    let bx = (x < 0.0) as usize;
    let by = (y < 0.0) as usize;
    let bz = (z < 0.0) as usize;
    let base = bx + 2 * by + 4 * bz;
    let fc = if t[2] < 0.0 { 16 + bx + 2 * by } else { base };
    let fb = if t[1] < 0.0 { 12 + bx + 2 * bz } else { fc };
    if t[0] < 0.0 {
        8 + by + 2 * bz
    } else {
        fb
    }
}

/// The representative faces of the four fold classes: the base face of the first
/// octant and the faces straddling x = 0, y = 0, z = 0 next to it.
const FOLD_REP: [usize; 4] = [0, 8, 12, 16];

/// Face `f` as (fold class j, sign bits): `f` is face `FOLD_REP[j]` with the coordinates
/// whose bit is set negated. A straddling face keeps its straddled coordinate: it
/// contains both signs of it, and its vertex order then matches the representative's.
fn fold_of(f: usize) -> (usize, usize) {
    match f {
        0..=7 => (0, f),
        8..=11 => (1, (f - 8) << 1),
        12..=15 => (2, ((f - 12) & 1) | (((f - 12) >> 1) << 2)),
        _ => (3, f - 16),
    }
}

/// Three consecutive values of `p` from `i`.
#[inline(always)]
fn three(p: &[f32], i: usize) -> [f32; 3] {
    // One bounds check for the three.
    p[i..i + 3].try_into().unwrap()
}

/// `Σ_k w_k · p[3k..3k+3]`, summed in k order from zero as [`acc3`] does.
#[inline(always)]
fn weighted_rgb<const N: usize, const M: usize>(p: &[f32; M], w: &[f32; N]) -> [f32; 3] {
    #[cfg(target_arch = "x86_64")]
    return sse::weighted_rgb(p, w);
    #[cfg(not(target_arch = "x86_64"))]
    {
        let mut acc = [0.0f32; 3];
        for k in 0..N {
            acc3(&mut acc, w[k], three(p, 3 * k));
        }
        acc
    }
}

impl Lookup {
    /// Prepares the evaluator.
    pub fn new(enc: &Encoding) -> Lookup {
        let b = enc.channel(0);
        let fast = if enc.space() == ColorSpace::YCoCg {
            Fast::YCoCg {
                normalise: *enc.channel(1).kind() != Kind::AdLinearSbb,
            }
        } else {
            match b.kind() {
                Kind::Sh(2) => Fast::Sh2,
                Kind::Sh(3) => Fast::Sh3,
                Kind::Sh(o) => Fast::ShN(*o),
                Kind::AmbientCube => Fast::AmbientCube,
                Kind::AdCos2 => Fast::Rbf(0.5, 0.0),
                Kind::AdRbf { alpha, beta, norm } => {
                    Fast::Rbf((alpha / norm) as f32, (beta / norm) as f32)
                }
                Kind::AdLinear => Fast::Linear { normalise: true },
                Kind::AdLinearSbb => Fast::Linear { normalise: false },
                Kind::AdRgb => Fast::Bezier,
                Kind::Sg { axes, lambda } => {
                    let axes: Vec<[f32; 3]> = axes.iter().map(|a| a.map(|x| x as f32)).collect();
                    let axes4 = axes
                        .chunks(4)
                        .map(|ch| {
                            let mut t = [[0.0f32; 4]; 3];
                            for (i, a) in ch.iter().enumerate() {
                                for c in 0..3 {
                                    t[c][i] = a[c];
                                }
                            }
                            t
                        })
                        .collect();
                    Fast::Sg {
                        axes,
                        axes4,
                        lambda: *lambda as f32,
                    }
                }
            }
        };
        let g = ico::geometry();
        let k = 2.0 / (3.0 * 5f64.sqrt());
        let mut faces = [Face::default(); 20];
        for (f, face) in faces.iter_mut().enumerate() {
            let tri = ico::FACES[f];
            // The dual rows are those of the face's representative in the first
            // octant with the components of the folded coordinates negated (exactly),
            // so that the batch path may compute them from folded coordinates.
            let (j, bits) = fold_of(f);
            for i in 0..3 {
                for c in 0..3 {
                    let n = g.dual[FOLD_REP[j]][i][c] as f32;
                    face.n[i][c] = if (bits >> c) & 1 == 1 { -n } else { n };
                }
                face.v[i] = tri[i] as u32;
            }
            for i in 0..3 {
                for c in 0..3 {
                    face.nt[c][i] = face.n[i][c];
                }
            }
            for a in 0..3 {
                let va = g.vertices[tri[a]];
                for (e, b) in [(a + 1) % 3, (a + 2) % 3].into_iter().enumerate() {
                    let vb = g.vertices[tri[b]];
                    let c = ico::dot(va, vb);
                    let u = ico::normalize(ico::sub(vb, ico::scale(va, c)));
                    face.t[a][2 * e] = (k * ico::dot(u, g.tangent[tri[a]])) as f32;
                    face.t[a][2 * e + 1] = (k * ico::dot(u, g.bitangent[tri[a]])) as f32;
                }
            }
        }
        for face in faces.iter_mut() {
            for a in 0..3 {
                for j in 0..4 {
                    face.tt[j][a] = face.t[a][j];
                }
            }
        }
        Lookup {
            fast,
            faces,
            fetches: enc.fetches_per_lookup(),
        }
    }

    /// Values fetched from the probe per lookup.
    pub fn fetches(&self) -> usize {
        self.fetches
    }

    /// The RGB signal of `probe` at unit direction `d`.
    #[inline]
    pub fn eval(&self, probe: &[f32], d: [f32; 3]) -> [f32; 3] {
        let [x, y, z] = d;
        let mut acc = [0.0f32; 3];
        match &self.fast {
            Fast::Sh2 => {
                let p: &[f32; 12] = probe[..12].try_into().unwrap();
                return weighted_rgb(p, &sh2_w(x, y, z));
            }
            Fast::Sh3 => {
                let p: &[f32; 27] = probe[..27].try_into().unwrap();
                return weighted_rgb(p, &sh3_w(x, y, z));
            }
            Fast::ShN(o) => {
                let mut w = vec![0.0f64; o * o];
                crate::sh::eval(*o, d.map(|v| v as f64), &mut w);
                for (k, &wk) in w.iter().enumerate() {
                    acc3(&mut acc, wk as f32, three(probe, 3 * k));
                }
            }
            Fast::AmbientCube => {
                let p: &[f32; 18] = probe[..18].try_into().unwrap();
                let k = [
                    (x < 0.0) as usize,
                    2 + (y < 0.0) as usize,
                    4 + (z < 0.0) as usize,
                ];
                #[cfg(target_arch = "x86_64")]
                return sse::cube(p, [x * x, y * y, z * z], k);
                #[cfg(not(target_arch = "x86_64"))]
                for (a, v) in [x, y, z].into_iter().enumerate() {
                    acc3(&mut acc, v * v, three(p, 3 * k[a]));
                }
            }
            Fast::Rbf(a, b) => {
                #[cfg(target_arch = "x86_64")]
                return sse::rbf(probe, x, y, z, *a, *b);
                // Antipodal vertices i and i^3 share a great circle: 6 dot products,
                // and of each pair exactly the one on d's side has a positive lobe.
                #[cfg(not(target_arch = "x86_64"))]
                let p: &[f32; 36] = probe[..36].try_into().unwrap();
                #[cfg(not(target_arch = "x86_64"))]
                {
                    let c = rbf_dots(x, y, z);
                    for j in 0..6 {
                        // The sign bit picks the antipode (at c = ±0 the weight is 0).
                        let k = RBF_PAIRS[j] ^ (3 * (c[j].to_bits() >> 31) as usize);
                        acc3(&mut acc, rbf_w(c[j], *a, *b), three(p, 3 * k));
                    }
                }
            }
            Fast::Linear { normalise } => {
                let fc = &self.faces[face_index(x, y, z, face_tests(x, y, z))];
                let b = bary(fc.n, x, y, z);
                let w = if *normalise { linear_w(b) } else { b };
                for k in 0..3 {
                    acc3(&mut acc, w[k], three(probe, 3 * fc.v[k] as usize));
                }
            }
            Fast::Bezier => {
                let fc = &self.faces[face_index(x, y, z, face_tests(x, y, z))];
                let b = bary(fc.n, x, y, z);
                let w = bezier_w(b, fc.t);
                for k in 0..3 {
                    let v = 9 * fc.v[k] as usize;
                    let p: &[f32; 9] = probe[v..v + 9].try_into().unwrap();
                    for c in 0..3 {
                        acc3(&mut acc, w[3 * k + c], three(p, 3 * c));
                    }
                }
            }
            Fast::YCoCg { normalise } => {
                let fc = &self.faces[face_index(x, y, z, face_tests(x, y, z))];
                #[cfg(target_arch = "x86_64")]
                return sse::ycocg(fc, probe, x, y, z, *normalise);
                #[cfg(not(target_arch = "x86_64"))]
                {
                    // One channel on the Bézier basis: cheaper through the control
                    // points.
                    let b = bary(fc.n, x, y, z);
                    let (py, pco, pcg) = (&probe[..36], &probe[36..48], &probe[48..60]);
                    let v = fc.v.map(|v| v as usize);
                    let cp = [0, 1, 2].map(|k| bezier_cp(three(py, 3 * v[k]), fc.t[k]));
                    return ycocg_combine(
                        bezier_cw(b),
                        cp,
                        if *normalise { linear_w(b) } else { b },
                        v.map(|v| pco[v]),
                        v.map(|v| pcg[v]),
                    );
                }
            }
            Fast::Sg {
                axes,
                axes4,
                lambda,
            } => {
                #[cfg(target_arch = "x86_64")]
                if axes.len() >= 2 {
                    return sse::sg(axes4, axes.len(), *lambda, probe, x, y, z);
                }
                for (k, a) in axes.iter().enumerate() {
                    let w = exp_neg(sg_arg(*a, *lambda, x, y, z));
                    acc3(&mut acc, w, three(probe, 3 * k));
                }
            }
        }
        acc
    }

    /// Evaluates one probe at many directions: `out[i] = eval(probe, dirs[i])`, byte for
    /// byte, for `i < min(dirs.len(), out.len())`. With AVX2 (detected at run time) the
    /// directions go 8 at a time through the same arithmetic in SIMD lanes.
    pub fn eval_batch(&self, probe: &[f32], dirs: &[[f32; 3]], out: &mut [[f32; 3]]) {
        let n = dirs.len().min(out.len());
        let (dirs, out) = (&dirs[..n], &mut out[..n]);
        let mut done = 0;
        #[cfg(target_arch = "x86_64")]
        if !matches!(self.fast, Fast::ShN(_)) && crate::isa::features().avx2 {
            // SAFETY: AVX2 is available on this CPU.
            done = unsafe { avx2::batch(self, probe, dirs, out) };
        }
        for (o, d) in out[done..].iter_mut().zip(&dirs[done..]) {
            *o = self.eval(probe, *d);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod sse {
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
    pub(super) fn weighted_rgb<const N: usize, const M: usize>(
        p: &[f32; M],
        w: &[f32; N],
    ) -> [f32; 3] {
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
    pub(super) fn ycocg(
        fc: &Face,
        probe: &[f32],
        x: f32,
        y: f32,
        z: f32,
        normalise: bool,
    ) -> [f32; 3] {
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
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    //! The batch path: 8 directions per step, the kernels' arithmetic on [`V`] lanes
    //! (auto-vectorised under AVX2), face constants and face-selected probe values
    //! fetched by in-register permutes of 24-entry tables.

    use super::*;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    /// Directions per batch step.
    pub(super) const W: usize = 8;

    /// One value per lane. Only built and used inside `#[target_feature(enable =
    /// "avx2")]` functions (into which these `#[inline(always)]` operations inline).
    #[derive(Clone, Copy, Debug)]
    pub(super) struct V(__m256);

    macro_rules! lane_binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for V {
                type Output = V;
                #[inline(always)]
                fn $f(self, o: V) -> V {
                    // SAFETY: V exists only on CPUs with AVX2 (see `batch`).
                    V(unsafe { $intr(self.0, o.0) })
                }
            }
        };
    }
    lane_binop!(Add, add, _mm256_add_ps);
    lane_binop!(Sub, sub, _mm256_sub_ps);
    lane_binop!(Mul, mul, _mm256_mul_ps);
    lane_binop!(Div, div, _mm256_div_ps);

    // SAFETY (every block below): V exists only on CPUs with AVX2 (see `batch`).
    impl Lane for V {
        #[inline(always)]
        fn splat(v: f32) -> V {
            V(unsafe { _mm256_set1_ps(v) })
        }
        #[inline(always)]
        fn pos(self) -> V {
            // maxps(a, b) is `a > b ? a : b`: NaN and −0.0 give +0.0, as for f32.
            V(unsafe { _mm256_max_ps(self.0, _mm256_setzero_ps()) })
        }
        #[inline(always)]
        fn abs(self) -> V {
            V(unsafe { _mm256_andnot_ps(_mm256_set1_ps(-0.0), self.0) })
        }
        #[inline(always)]
        fn if_pos(c: V, a: V, b: V) -> V {
            V(unsafe {
                let m = _mm256_cmp_ps::<_CMP_GT_OQ>(c.0, _mm256_setzero_ps());
                _mm256_blendv_ps(b.0, a.0, m)
            })
        }
        #[inline(always)]
        fn if_neg(c: V, a: V, b: V) -> V {
            V(unsafe {
                let m = _mm256_cmp_ps::<_CMP_LT_OQ>(c.0, _mm256_setzero_ps());
                _mm256_blendv_ps(b.0, a.0, m)
            })
        }
        #[inline(always)]
        fn max_or(self, lo: V) -> V {
            V(unsafe { _mm256_max_ps(self.0, lo.0) })
        }
        #[inline(always)]
        fn pow2i(n: V) -> V {
            V(unsafe {
                let e = _mm256_add_epi32(_mm256_cvttps_epi32(n.0), _mm256_set1_epi32(127));
                _mm256_castsi256_ps(_mm256_slli_epi32::<23>(e))
            })
        }
    }

    /// One value per face (20, padded to 24), for [`lut`].
    type Tab = [f32; 24];

    fn tab(f: impl Fn(usize) -> f32) -> Tab {
        let mut t = [0.0; 24];
        for (i, v) in t.iter_mut().enumerate().take(20) {
            *v = f(i);
        }
        t
    }

    /// Face indices of the lanes, the masks `f > 7`, `f > 15` that pick the table third,
    /// the fold class of [`fold_of`] and the folded coordinates (absolute values but
    /// for a straddling face's straddled coordinate).
    #[derive(Clone, Copy)]
    struct Sel(__m256i, __m256, __m256, __m256i, [V; 3]);

    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn face_sel(x: V, y: V, z: V) -> Sel {
        let t = face_tests(x, y, z);
        // Same selection as `face_index`, on small integers held exactly in f32.
        let (one, zero, two) = (V::splat(1.0), V::splat(0.0), V::splat(2.0));
        let bx = V::if_neg(x, one, zero);
        let by = V::if_neg(y, one, zero);
        let bz = V::if_neg(z, one, zero);
        let base = bx + two * by + V::splat(4.0) * bz;
        let fc = V::if_neg(t[2], V::splat(16.0) + bx + two * by, base);
        let fb = V::if_neg(t[1], V::splat(12.0) + bx + two * bz, fc);
        let f = V::if_neg(t[0], V::splat(8.0) + by + two * bz, fb);
        let fi = _mm256_cvttps_epi32(f.0);
        let m8 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(fi, _mm256_set1_epi32(7)));
        let m16 = _mm256_castsi256_ps(_mm256_cmpgt_epi32(fi, _mm256_set1_epi32(15)));
        let j = V::if_neg(
            t[0],
            one,
            V::if_neg(t[1], two, V::if_neg(t[2], V::splat(3.0), zero)),
        );
        let (ax, ay, az) = (x.abs(), y.abs(), z.abs());
        let a = [
            V::if_neg(t[0], x, ax),
            V::if_neg(t[0], ay, V::if_neg(t[1], y, ay)),
            V::if_neg(t[0], az, V::if_neg(t[1], az, V::if_neg(t[2], z, az))),
        ];
        Sel(fi, m8, m16, _mm256_cvttps_epi32(j.0), a)
    }

    /// `t[f]` per lane.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn lut(t: &Tab, s: Sel) -> V {
        let p = t.as_ptr();
        let lo = _mm256_permutevar8x32_ps(_mm256_loadu_ps(p), s.0);
        let mid = _mm256_permutevar8x32_ps(_mm256_loadu_ps(p.add(8)), s.0);
        let hi = _mm256_permutevar8x32_ps(_mm256_loadu_ps(p.add(16)), s.0);
        V(_mm256_blendv_ps(_mm256_blendv_ps(lo, mid, s.1), hi, s.2))
    }

    // No closures in the `target_feature` functions below: a closure there inherits
    // AVX2, and so cannot be inlined into the generic code that would call it
    // (`array::map`), leaving a call per element.

    /// The face constants as lane tables.
    struct FaceTabs {
        /// Dual rows of the four fold representatives, by fold class.
        n: [[[f32; 8]; 3]; 3],
        t: [[Tab; 4]; 3],
    }

    impl FaceTabs {
        fn new(lk: &Lookup) -> FaceTabs {
            let f = &lk.faces;
            FaceTabs {
                n: [0, 1, 2].map(|i| {
                    [0, 1, 2].map(|c| {
                        let mut t = [0.0; 8];
                        for j in 0..4 {
                            t[j] = f[FOLD_REP[j]].n[i][c];
                        }
                        t
                    })
                }),
                t: [0, 1, 2].map(|a| [0, 1, 2, 3].map(|j| tab(|k| f[k].t[a][j]))),
            }
        }

        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn bary(&self, s: Sel) -> [V; 3] {
            // `(σ N)·d = N·(σ d)` exactly for sign flips σ; and where σ d differs from
            // the folded coordinate (−0.0 against +0.0) the term is a zero either way.
            let mut n = [[s.4[0]; 3]; 3];
            for i in 0..3 {
                for c in 0..3 {
                    let t = _mm256_loadu_ps(self.n[i][c].as_ptr());
                    n[i][c] = V(_mm256_permutevar8x32_ps(t, s.3));
                }
            }
            bary(n, s.4[0], s.4[1], s.4[2])
        }

        #[inline]
        #[target_feature(enable = "avx2")]
        unsafe fn tdot(&self, s: Sel) -> [[V; 4]; 3] {
            let mut t = [[V::splat(0.0); 4]; 3];
            for a in 0..3 {
                for j in 0..4 {
                    t[a][j] = lut(&self.t[a][j], s);
                }
            }
            t
        }
    }

    /// `probe[at(vertex of face slot k)]` for every face, per slot k.
    fn slot_tabs(lk: &Lookup, at: impl Fn(usize) -> usize, probe: &[f32]) -> [Tab; 3] {
        [0, 1, 2].map(|k| tab(|f| probe[at(lk.faces[f].v[k] as usize)]))
    }

    /// `_mm256_permutevar8x32_ps` by lane indices (lane 0 first).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn perm(v: __m256, i: [i32; 8]) -> __m256 {
        let i = _mm256_setr_epi32(i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[7]);
        _mm256_permutevar8x32_ps(v, i)
    }

    /// Eight directions (24 floats, AoS) as x, y, z lanes.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn load(d: &[[f32; 3]]) -> (V, V, V) {
        assert!(d.len() >= W);
        let p = d.as_ptr() as *const f32;
        let (a, b, c) = (
            _mm256_loadu_ps(p),
            _mm256_loadu_ps(p.add(8)),
            _mm256_loadu_ps(p.add(16)),
        );
        // a = x0 y0 z0 x1 y1 z1 x2 y2, b = z2 x3 y3 z3 x4 y4 z4 x5, c = y5 z5 x6 y6 z6 x7 y7 z7
        let x = _mm256_blend_ps::<0b1100_0000>(
            _mm256_blend_ps::<0b0011_1000>(
                perm(a, [0, 3, 6, 0, 0, 0, 0, 0]),
                perm(b, [0, 0, 0, 1, 4, 7, 0, 0]),
            ),
            perm(c, [0, 0, 0, 0, 0, 0, 2, 5]),
        );
        let y = _mm256_blend_ps::<0b1110_0000>(
            _mm256_blend_ps::<0b0001_1000>(
                perm(a, [1, 4, 7, 0, 0, 0, 0, 0]),
                perm(b, [0, 0, 0, 2, 5, 0, 0, 0]),
            ),
            perm(c, [0, 0, 0, 0, 0, 0, 3, 6]),
        );
        let z = _mm256_blend_ps::<0b1110_0000>(
            _mm256_blend_ps::<0b0001_1100>(
                perm(a, [2, 5, 0, 0, 0, 0, 0, 0]),
                perm(b, [0, 0, 0, 3, 6, 0, 0, 0]),
            ),
            perm(c, [0, 0, 0, 0, 0, 1, 4, 7]),
        );
        (V(x), V(y), V(z))
    }

    /// r, g, b lanes stored as eight RGB triples.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn store(o: &mut [[f32; 3]], v: [V; 3]) {
        assert!(o.len() >= W);
        let [r, g, b] = [v[0].0, v[1].0, v[2].0];
        // a = r0 g0 b0 r1 g1 b1 r2 g2
        let a = _mm256_blend_ps::<0b0010_0100>(
            _mm256_blend_ps::<0b1001_0010>(
                perm(r, [0, 0, 0, 1, 0, 0, 2, 0]),
                perm(g, [0, 0, 0, 0, 1, 0, 0, 2]),
            ),
            perm(b, [0, 0, 0, 0, 0, 1, 0, 0]),
        );
        // b2 r3 g3 b3 r4 g4 b4 r5
        let m = _mm256_blend_ps::<0b0010_0100>(
            _mm256_blend_ps::<0b1001_0010>(
                perm(b, [2, 0, 0, 3, 0, 0, 4, 0]),
                perm(r, [0, 3, 0, 0, 4, 0, 0, 5]),
            ),
            perm(g, [0, 0, 3, 0, 0, 4, 0, 0]),
        );
        // g5 b5 r6 g6 b6 r7 g7 b7
        let c = _mm256_blend_ps::<0b0010_0100>(
            _mm256_blend_ps::<0b1001_0010>(
                perm(g, [5, 0, 0, 6, 0, 0, 7, 0]),
                perm(b, [0, 5, 0, 0, 6, 0, 0, 7]),
            ),
            perm(r, [0, 0, 6, 0, 0, 7, 0, 0]),
        );
        let p = o.as_mut_ptr() as *mut f32;
        _mm256_storeu_ps(p, a);
        _mm256_storeu_ps(p.add(8), m);
        _mm256_storeu_ps(p.add(16), c);
    }

    /// Splatted RGB coefficients `[c][channel]`.
    fn splat_rgb<const N: usize>(probe: &[f32]) -> [[V; 3]; N] {
        std::array::from_fn(|k| [0, 1, 2].map(|c| V::splat(probe[3 * k + c])))
    }

    macro_rules! lanes {
        ($dirs:ident, $out:ident, |$x:ident, $y:ident, $z:ident| $body:block) => {{
            for (d, o) in $dirs.chunks_exact(W).zip($out.chunks_exact_mut(W)) {
                let ($x, $y, $z) = load(d);
                let r: [V; 3] = $body;
                store(o, r);
            }
        }};
    }

    /// Runs the lanes over the whole multiple of 8 of `dirs`; returns how many it did.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn batch(
        lk: &Lookup,
        probe: &[f32],
        dirs: &[[f32; 3]],
        out: &mut [[f32; 3]],
    ) -> usize {
        let zero = V::splat(0.0);
        match &lk.fast {
            Fast::Sh2 => {
                let p = splat_rgb::<4>(probe);
                lanes!(dirs, out, |x, y, z| {
                    let w = sh2_w(x, y, z);
                    let mut acc = [zero; 3];
                    for k in 0..4 {
                        acc3(&mut acc, w[k], p[k]);
                    }
                    acc
                })
            }
            Fast::Sh3 => {
                let p = splat_rgb::<9>(probe);
                lanes!(dirs, out, |x, y, z| {
                    let w = sh3_w(x, y, z);
                    let mut acc = [zero; 3];
                    for k in 0..9 {
                        acc3(&mut acc, w[k], p[k]);
                    }
                    acc
                })
            }
            Fast::AmbientCube => {
                let p = splat_rgb::<6>(probe);
                lanes!(dirs, out, |x, y, z| {
                    let mut acc = [zero; 3];
                    for (a, v) in [x, y, z].into_iter().enumerate() {
                        let (n, q) = (&p[2 * a + 1], &p[2 * a]);
                        let c = [
                            V::if_neg(v, n[0], q[0]),
                            V::if_neg(v, n[1], q[1]),
                            V::if_neg(v, n[2], q[2]),
                        ];
                        acc3(&mut acc, v * v, c);
                    }
                    acc
                })
            }
            Fast::Rbf(a, b) => {
                // Per pair and channel the two coefficients [lobe i, antipode i^3] in
                // each 128-bit half, picked by the sign bit of c with one in-lane
                // permute (cheaper than a blend; the single lookup uses the same bit).
                let mut pairs = [[[0.0f32; 8]; 3]; 6];
                for j in 0..6 {
                    let i = RBF_PAIRS[j];
                    for ch in 0..3 {
                        for h in [0, 4] {
                            pairs[j][ch][h] = probe[3 * i + ch];
                            pairs[j][ch][h + 1] = probe[3 * (i ^ 3) + ch];
                        }
                    }
                }
                let (a, b) = (*a, *b);
                lanes!(dirs, out, |x, y, z| {
                    let c = rbf_dots(x, y, z);
                    let mut acc = [zero; 3];
                    for j in 0..6 {
                        let sign = _mm256_srli_epi32::<31>(_mm256_castps_si256(c[j].0));
                        let t = &pairs[j];
                        let v = [
                            V(_mm256_permutevar_ps(_mm256_loadu_ps(t[0].as_ptr()), sign)),
                            V(_mm256_permutevar_ps(_mm256_loadu_ps(t[1].as_ptr()), sign)),
                            V(_mm256_permutevar_ps(_mm256_loadu_ps(t[2].as_ptr()), sign)),
                        ];
                        acc3(&mut acc, rbf_w(c[j], a, b), v);
                    }
                    acc
                })
            }
            Fast::Linear { normalise } => {
                let ft = FaceTabs::new(lk);
                let pt = [0, 1, 2].map(|ch| slot_tabs(lk, |v| 3 * v + ch, probe));
                let normalise = *normalise;
                lanes!(dirs, out, |x, y, z| {
                    let s = face_sel(x, y, z);
                    let b = ft.bary(s);
                    let w = if normalise { linear_w(b) } else { b };
                    let mut acc = [zero; 3];
                    for k in 0..3 {
                        let c = [lut(&pt[0][k], s), lut(&pt[1][k], s), lut(&pt[2][k], s)];
                        acc3(&mut acc, w[k], c);
                    }
                    acc
                })
            }
            Fast::Bezier => {
                let ft = FaceTabs::new(lk);
                // [component][channel][slot]
                let pt = [0, 1, 2]
                    .map(|c| [0, 1, 2].map(|ch| slot_tabs(lk, |v| 9 * v + 3 * c + ch, probe)));
                lanes!(dirs, out, |x, y, z| {
                    let s = face_sel(x, y, z);
                    let b = ft.bary(s);
                    let w = bezier_w(b, ft.tdot(s));
                    let mut acc = [zero; 3];
                    for k in 0..3 {
                        for c in 0..3 {
                            let t = &pt[c];
                            let v = [lut(&t[0][k], s), lut(&t[1][k], s), lut(&t[2][k], s)];
                            acc3(&mut acc, w[3 * k + c], v);
                        }
                    }
                    acc
                })
            }
            Fast::YCoCg { normalise } => {
                let normalise = *normalise;
                let ft = FaceTabs::new(lk);
                // The Y control points of every face, once per batch, by the same f32
                // arithmetic as the single lookup: [point][slot].
                let cp = |f: usize, k: usize| {
                    let v = 3 * lk.faces[f].v[k] as usize;
                    bezier_cp(three(probe, v), lk.faces[f].t[k])
                };
                let py = [0, 1, 2].map(|j| [0, 1, 2].map(|k| tab(|f| cp(f, k)[j])));
                let pco = slot_tabs(lk, |v| 36 + v, probe);
                let pcg = slot_tabs(lk, |v| 48 + v, probe);
                lanes!(dirs, out, |x, y, z| {
                    let s = face_sel(x, y, z);
                    let b = ft.bary(s);
                    let mut cp = [[zero; 3]; 3];
                    let (mut co, mut cg) = ([zero; 3], [zero; 3]);
                    for k in 0..3 {
                        for j in 0..3 {
                            cp[k][j] = lut(&py[j][k], s);
                        }
                        co[k] = lut(&pco[k], s);
                        cg[k] = lut(&pcg[k], s);
                    }
                    let l = if normalise { linear_w(b) } else { b };
                    ycocg_combine(bezier_cw(b), cp, l, co, cg)
                })
            }
            Fast::Sg { axes, lambda, .. } => {
                let ax: Vec<[V; 3]> = axes
                    .iter()
                    .map(|a| [0, 1, 2].map(|c| V::splat(a[c])))
                    .collect();
                let p: Vec<[V; 3]> = (0..axes.len())
                    .map(|k| [0, 1, 2].map(|c| V::splat(probe[3 * k + c])))
                    .collect();
                let lambda = V::splat(*lambda);
                lanes!(dirs, out, |x, y, z| {
                    let mut acc = [zero; 3];
                    for (a, pk) in ax.iter().zip(&p) {
                        let w = exp_neg(sg_arg(*a, lambda, x, y, z));
                        acc3(&mut acc, w, *pk);
                    }
                    acc
                })
            }
            Fast::ShN(_) => return 0,
        }
        dirs.len() / W * W
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f32 arithmetic on O(1) coefficients: a few ulps of the largest term.
    const F32_TOL: f64 = 2e-5;

    const NAMES: [&str; 13] = [
        "sh2",
        "sh3",
        "sh5",
        "ambient-cube",
        "ad-cos2",
        "ad-rbf",
        "ad-rbf-talk",
        "ad-linear",
        "ad-linear-sbb",
        "ad-rgb",
        "ad-ycocg",
        "ad-ycocg-sbb",
        "sg12",
    ];

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        }
    }

    /// Random unit directions after the awkward ones: the 12 vertices, the 30 edge
    /// midpoints, the 20 face centres, the axes and coordinate-plane diagonals with
    /// every combination of ±0.0.
    fn directions(n: usize, rnd: &mut impl FnMut() -> f64) -> Vec<[f64; 3]> {
        let g = ico::geometry();
        let mut out: Vec<[f64; 3]> = g.vertices.to_vec();
        for tri in ico::FACES {
            let v = tri.map(|i| g.vertices[i]);
            out.push(ico::add(ico::add(v[0], v[1]), v[2]));
            for (a, b) in [(0, 1), (1, 2), (0, 2)] {
                out.push(ico::add(v[a], v[b]));
            }
        }
        for m in 0..27 {
            let base = [m % 3, (m / 3) % 3, m / 9].map(|c| [0.0, 1.0, -1.0][c]);
            if base == [0.0; 3] {
                continue;
            }
            for zs in 0..8 {
                let mut d = base;
                for c in 0..3 {
                    if d[c] == 0.0 && (zs >> c) & 1 == 1 {
                        d[c] = -0.0;
                    }
                }
                out.push(d);
            }
        }
        while out.len() < n {
            out.push([rnd(), rnd(), rnd()]);
        }
        out.into_iter()
            .map(|d| {
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                d.map(|v| v / n)
            })
            .collect()
    }

    #[test]
    fn fast_lookup_matches_f64_reference_for_every_encoding() {
        let mut rnd = rng(11);
        for name in NAMES {
            let enc = Encoding::from_name(name).unwrap();
            let lk = Lookup::new(&enc);
            let probe: Vec<f32> = (0..enc.coeffs_per_probe()).map(|_| rnd() as f32).collect();
            let dirs = directions(3000, &mut rnd);
            let d32: Vec<[f32; 3]> = dirs.iter().map(|d| d.map(|v| v as f32)).collect();
            let mut batch = vec![[0.0f32; 3]; d32.len()];
            lk.eval_batch(&probe, &d32, &mut batch);
            for (i, d) in dirs.iter().enumerate() {
                let e = enc.eval_rgb(&probe, *d);
                let o = lk.eval(&probe, d32[i]);
                for c in 0..3 {
                    assert!(
                        (o[c] as f64 - e[c]).abs() < F32_TOL,
                        "{name} {d:?}: {o:?} vs {e:?}"
                    );
                }
                assert_eq!(
                    o.map(f32::to_bits),
                    batch[i].map(f32::to_bits),
                    "{name} {:?}: single {o:?} vs batch {:?}",
                    d32[i],
                    batch[i]
                );
            }
        }
    }

    #[test]
    fn batch_is_bitwise_the_single_lookup_at_every_length_and_offset() {
        let mut rnd = rng(5);
        for name in NAMES {
            let enc = Encoding::from_name(name).unwrap();
            let lk = Lookup::new(&enc);
            let probe: Vec<f32> = (0..enc.coeffs_per_probe())
                .map(|_| (rnd() * 3.0) as f32)
                .collect();
            let dirs: Vec<[f32; 3]> = directions(80, &mut rnd)
                .into_iter()
                .map(|d| d.map(|v| v as f32))
                .collect();
            for start in [0, 1, 3] {
                for len in [0, 1, 7, 8, 9, 15, 16, 17, 40, 77 - start] {
                    let d = &dirs[start..start + len];
                    // A shorter output bounds the work; a longer one is left untouched.
                    let mut out = vec![[7.0f32; 3]; len + 2];
                    lk.eval_batch(&probe, d, &mut out);
                    for (i, di) in d.iter().enumerate() {
                        let o = lk.eval(&probe, *di);
                        assert_eq!(o.map(f32::to_bits), out[i].map(f32::to_bits), "{name}");
                    }
                    assert_eq!(out[len..], [[7.0f32; 3]; 2], "{name}");
                    let mut short = vec![[0.0f32; 3]; len / 2];
                    lk.eval_batch(&probe, d, &mut short);
                    for (i, o) in short.iter().enumerate() {
                        assert_eq!(lk.eval(&probe, d[i]).map(f32::to_bits), o.map(f32::to_bits));
                    }
                }
            }
        }
    }

    /// [`exp_neg`]'s degree-6 polynomial truncates at `|r|⁷/7! < 1.3e-7` relative, plus a
    /// few f32 roundings of the reduction and Horner steps.
    const EXP_REL_TOL: f64 = 4e-7;

    #[test]
    fn exp_neg_matches_f64_exp_and_is_one_at_zero() {
        assert_eq!(exp_neg(0.0f32), 1.0);
        assert_eq!(exp_neg(-0.0f32), 1.0);
        let mut worst = 0.0f64;
        for i in 0..=200_000 {
            let x = -87.0f32 * i as f32 / 200_000.0;
            let (got, want) = (exp_neg(x) as f64, (x as f64).exp());
            worst = worst.max((got - want).abs() / want);
        }
        assert!(worst < EXP_REL_TOL, "{worst}");
        // Below the normal range: a tiny positive value, never NaN or a wrapped power.
        for x in [-87.5f32, -100.0, -1e4, f32::NEG_INFINITY] {
            let e = exp_neg(x);
            assert!(e > 0.0 && e < 2e-38, "{x}: {e}");
        }
    }

    #[test]
    fn face_index_is_the_f32_face_lookup() {
        let mut rnd = rng(3);
        for d in directions(20_000, &mut rnd) {
            let d = d.map(|v| v as f32);
            let [x, y, z] = d;
            assert_eq!(
                face_index(x, y, z, face_tests(x, y, z)),
                ico::face_of_f32(d)
            );
        }
    }
}
