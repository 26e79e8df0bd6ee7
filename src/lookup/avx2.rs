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
            let pt =
                [0, 1, 2].map(|c| [0, 1, 2].map(|ch| slot_tabs(lk, |v| 9 * v + 3 * c + ch, probe)));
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
        // No batch kernel (SH of orders other than 2 and 3, or an encoding whose
        // kernel is not written for lanes): the caller runs the one-direction code.
        _ => return 0,
    }
    dirs.len() / W * W
}
