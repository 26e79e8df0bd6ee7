//! Fast f32 lookups: the RGB signal of one stored probe at a direction, as a shader
//! would compute it. This is the code whose cost the lookup benchmark measures and the
//! report quotes; it is tested against the f64 reference path
//! ([`Encoding::eval_rgb`]).
//!
//! Precondition for every lookup: `d` is a unit vector and `probe` holds
//! `encoding.coeffs_per_probe()` values in the encoding's layout.

use crate::basis::Kind;
use crate::encoding::{ColorSpace, Encoding};
use crate::ico;

/// Per-face constants of the face-based lookups.
///
/// The Bézier weights are computed through effective control-point weights: folding
/// the interior terms `h_k = 6 b0 b1 b2 ω_k` into the points they are made of gives, for
/// corner a and edge point a→b (third vertex c),
/// `W_a = b_a³ + a0 (h_b + h_c)` and `W_ab = 3 b_a² b_b + a1 h_c + a2 h_b`; then
/// `value_a = W_a + (W_ab + W_ac)/√5` and `grad_a = (2/(3√5)) Σ_{e=ab,ac} W_e (u_e·t̂_a, u_e·ŝ_a)`.
/// The last factors (`tdot`) are per-face constants. Tested against the f64 reference.
#[derive(Debug, Clone)]
struct FaceConst {
    verts: [u32; 3],
    /// For local vertex a and its edges to a+1 and a+2 (mod 3):
    /// `(2/(3√5))·(u·t̂_a, u·ŝ_a)`.
    tdot: [[[f32; 2]; 2]; 3],
}

#[derive(Debug, Clone)]
enum Fast {
    Sh2,
    Sh3,
    ShN(usize),
    AmbientCube,
    /// (α, β, divisor) of the cos²/cos⁴ lobe
    Rbf(f32, f32),
    Linear {
        normalise: bool,
    },
    Bezier,
    YCoCg,
    Sg {
        axes: Vec<[f32; 3]>,
        lambda: f32,
    },
}

/// A prepared fast evaluator for one encoding.
#[derive(Debug, Clone)]
pub struct Lookup {
    fast: Fast,
    faces: Vec<FaceConst>,
    dual: [[[f32; 3]; 3]; 20],
    fetches: usize,
}

const K0: f32 = 0.282_094_8; // 1/(2√π)
const K1: f32 = 0.488_602_5; // √(3/4π)
const K2: f32 = 1.092_548_4; // √(15/4π)
const K20: f32 = 0.315_391_57; // √(5/16π)
const K22: f32 = 0.546_274_2; // √(15/16π)

impl Lookup {
    /// Prepares the evaluator.
    pub fn new(enc: &Encoding) -> Lookup {
        let b = enc.channel(0);
        let fast = if enc.space() == ColorSpace::YCoCg {
            Fast::YCoCg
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
                Kind::Sg { axes, lambda } => Fast::Sg {
                    axes: axes.iter().map(|a| a.map(|x| x as f32)).collect(),
                    lambda: *lambda as f32,
                },
            }
        };
        let g = ico::geometry();
        let mut dual = [[[0.0f32; 3]; 3]; 20];
        for f in 0..20 {
            for i in 0..3 {
                dual[f][i] = g.dual[f][i].map(|x| x as f32);
            }
        }
        let k = 2.0 / (3.0 * 5f64.sqrt());
        let faces = (0..20)
            .map(|f| {
                let tri = ico::FACES[f];
                let mut tdot = [[[0.0f32; 2]; 2]; 3];
                for a in 0..3 {
                    let va = g.vertices[tri[a]];
                    for (e, b) in [(a + 1) % 3, (a + 2) % 3].into_iter().enumerate() {
                        let vb = g.vertices[tri[b]];
                        let c = ico::dot(va, vb);
                        let u = ico::normalize(ico::sub(vb, ico::scale(va, c)));
                        tdot[a][e] = [
                            (k * ico::dot(u, g.tangent[tri[a]])) as f32,
                            (k * ico::dot(u, g.bitangent[tri[a]])) as f32,
                        ];
                    }
                }
                FaceConst {
                    verts: tri.map(|v| v as u32),
                    tdot,
                }
            })
            .collect();
        Lookup {
            fast,
            faces,
            dual,
            fetches: enc.fetches_per_lookup(),
        }
    }

    /// Values fetched from the probe per lookup.
    pub fn fetches(&self) -> usize {
        self.fetches
    }

    #[inline]
    fn face_bary(&self, d: [f32; 3]) -> (usize, [f32; 3]) {
        let f = ico::face_of_f32(d);
        let n = &self.dual[f];
        let b = [0, 1, 2].map(|i| (n[i][0] * d[0] + n[i][1] * d[1] + n[i][2] * d[2]).max(0.0));
        (f, b)
    }

    #[inline]
    fn bezier_weights(&self, f: usize, b: [f32; 3]) -> [f32; 9] {
        // a0 = (√5 − 5)/40, a1 = (11√5 − 15)/40, a2 = √5/10, 1/√5
        const A0: f32 = -0.069_098_3;
        const A1: f32 = 0.239_918_97;
        const A2: f32 = 0.223_606_8;
        const R5: f32 = 0.447_213_6;
        let den = b[1] * b[2] + b[0] * b[2] + b[0] * b[1];
        let t6 = 6.0 * b[0] * b[1] * b[2];
        let r = if den > 0.0 { t6 / den } else { 0.0 };
        let h = [r * b[1] * b[2], r * b[0] * b[2], r * b[0] * b[1]];
        let fc = &self.faces[f];
        let mut w = [0.0f32; 9];
        for a in 0..3 {
            let (p, q) = ((a + 1) % 3, (a + 2) % 3);
            let wa = b[a] * b[a] * b[a] + A0 * (h[p] + h[q]);
            let e_p = 3.0 * b[a] * b[a] * b[p] + A1 * h[q] + A2 * h[p];
            let e_q = 3.0 * b[a] * b[a] * b[q] + A1 * h[p] + A2 * h[q];
            let t = &fc.tdot[a];
            w[3 * a] = wa + (e_p + e_q) * R5;
            w[3 * a + 1] = e_p * t[0][0] + e_q * t[1][0];
            w[3 * a + 2] = e_p * t[0][1] + e_q * t[1][1];
        }
        w
    }

    /// The RGB signal of `probe` at unit direction `d`.
    #[inline]
    pub fn eval(&self, probe: &[f32], d: [f32; 3]) -> [f32; 3] {
        let [x, y, z] = d;
        let rgb = |acc: &mut [f32; 3], w: f32, k: usize| {
            acc[0] += w * probe[3 * k];
            acc[1] += w * probe[3 * k + 1];
            acc[2] += w * probe[3 * k + 2];
        };
        let mut acc = [0.0f32; 3];
        match &self.fast {
            Fast::Sh2 => {
                let w = [K0, -K1 * y, K1 * z, -K1 * x];
                for (k, &wk) in w.iter().enumerate() {
                    rgb(&mut acc, wk, k);
                }
            }
            Fast::Sh3 => {
                let w = [
                    K0,
                    -K1 * y,
                    K1 * z,
                    -K1 * x,
                    K2 * x * y,
                    -K2 * y * z,
                    K20 * (3.0 * z * z - 1.0),
                    -K2 * x * z,
                    K22 * (x * x - y * y),
                ];
                for (k, &wk) in w.iter().enumerate() {
                    rgb(&mut acc, wk, k);
                }
            }
            Fast::ShN(o) => {
                let mut w = vec![0.0f64; o * o];
                crate::sh::eval(*o, d.map(|v| v as f64), &mut w);
                for (k, &wk) in w.iter().enumerate() {
                    rgb(&mut acc, wk as f32, k);
                }
            }
            Fast::AmbientCube => {
                let (ix, iy, iz) = (
                    (x < 0.0) as usize,
                    2 + (y < 0.0) as usize,
                    4 + (z < 0.0) as usize,
                );
                rgb(&mut acc, x * x, ix);
                rgb(&mut acc, y * y, iy);
                rgb(&mut acc, z * z, iz);
            }
            Fast::Rbf(a, b) => {
                // Antipodal vertices i and i^3 share a great circle: 6 dot products,
                // and of each pair exactly the one on d's side has a positive lobe.
                const S: f32 = 0.850_650_8; // 1/√(1 + Φ²)
                const P: f32 = 0.525_731_1; // Φ/√(1 + Φ²)
                let dots = [
                    (0usize, S * x + P * y),
                    (1, -S * x + P * y),
                    (4, S * y + P * z),
                    (5, -S * y + P * z),
                    (8, P * x + S * z),
                    (9, -P * x + S * z),
                ];
                for (i, c) in dots {
                    let (k, c) = if c >= 0.0 { (i, c) } else { (i ^ 3, -c) };
                    let c2 = c * c;
                    rgb(&mut acc, c2 * (a + b * c2), k);
                }
            }
            Fast::Linear { normalise } => {
                let (f, bb) = self.face_bary(d);
                let s = if *normalise {
                    1.0 / (bb[0] + bb[1] + bb[2])
                } else {
                    1.0
                };
                for k in 0..3 {
                    rgb(&mut acc, bb[k] * s, self.faces[f].verts[k] as usize);
                }
            }
            Fast::Bezier => {
                let (f, bb) = self.face_bary(d);
                let w = self.bezier_weights(f, bb);
                for k in 0..3 {
                    let v = self.faces[f].verts[k] as usize;
                    for c in 0..3 {
                        rgb(&mut acc, w[3 * k + c], 3 * v + c);
                    }
                }
            }
            Fast::YCoCg => {
                let (f, bb) = self.face_bary(d);
                let w = self.bezier_weights(f, bb);
                let s = 1.0 / (bb[0] + bb[1] + bb[2]);
                let (mut yv, mut co, mut cg) = (0.0f32, 0.0f32, 0.0f32);
                for k in 0..3 {
                    let v = self.faces[f].verts[k] as usize;
                    yv += w[3 * k] * probe[3 * v]
                        + w[3 * k + 1] * probe[3 * v + 1]
                        + w[3 * k + 2] * probe[3 * v + 2];
                    let l = bb[k] * s;
                    co += l * probe[36 + v];
                    cg += l * probe[48 + v];
                }
                return [yv + co - cg, yv + cg, yv - co - cg];
            }
            Fast::Sg { axes, lambda } => {
                for (k, a) in axes.iter().enumerate() {
                    let w = (lambda * (a[0] * x + a[1] * y + a[2] * z - 1.0)).exp();
                    rgb(&mut acc, w, k);
                }
            }
        }
        acc
    }

    /// Evaluates one probe at many directions.
    pub fn eval_batch(&self, probe: &[f32], dirs: &[[f32; 3]], out: &mut [[f32; 3]]) {
        for (o, d) in out.iter_mut().zip(dirs) {
            *o = self.eval(probe, *d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f32 arithmetic on O(1) coefficients: a few ulps of the largest term.
    const F32_TOL: f64 = 2e-5;

    #[test]
    fn fast_lookup_matches_f64_reference_for_every_encoding() {
        let names = [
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
            "sg12",
        ];
        let mut s = 11u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for name in names {
            let enc = Encoding::from_name(name).unwrap();
            let lk = Lookup::new(&enc);
            let probe: Vec<f32> = (0..enc.coeffs_per_probe()).map(|_| rnd() as f32).collect();
            for i in 0..2000 {
                let mut d = [rnd(), rnd(), rnd()];
                if i < 12 {
                    d = ico::geometry().vertices[i];
                }
                let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let d = d.map(|v| v / n);
                let e = enc.eval_rgb(&probe, d);
                let o = lk.eval(&probe, d.map(|v| v as f32));
                for c in 0..3 {
                    assert!(
                        (o[c] as f64 - e[c]).abs() < F32_TOL,
                        "{name} {d:?}: {o:?} vs {e:?}"
                    );
                }
            }
        }
    }
}
