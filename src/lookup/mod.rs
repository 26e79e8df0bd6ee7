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
//!
//! Files: `kernels.rs` (the generic arithmetic and its `f32` lane), `sse.rs` (the
//! one-direction SSE lookups of x86_64), `avx2.rs` (the 8-wide batch). The SSE paths
//! are chosen at compile time (SSE2 is part of the x86_64 target); the one run-time
//! choice is [`Lookup::eval_batch`]'s, from [`crate::isa::features`].

#[cfg(target_arch = "x86_64")]
mod avx2;
mod kernels;
#[cfg(target_arch = "x86_64")]
mod sse;

use crate::basis::Kind;
use crate::encoding::{ColorSpace, Encoding};
use crate::ico;
use kernels::*;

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
#[cfg(test)]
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
