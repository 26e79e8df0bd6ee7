//! Exact lat-long irradiance in O(rows) per normal: the texels wholly above the horizon
//! summed by compensated prefix sums along each row.
//!
//! [`super::EnvMap::irradiance`] sums `L_t · w_t(n)` over every texel, with
//! `w_t(n) = n · M_t` (`M_t = ∫_t ω dω`) for a texel wholly above the horizon, 0 for one
//! wholly below and an exact clip for the texels the horizon crosses. Along row `j` the
//! centre's `n · c = A_j cos(θ − θ₀) + B_j` (`A_j = sin φ_j ·|n_xz|`, `B_j = n_y cos φ_j`,
//! `θ₀` the normal's azimuth), so the texels above (`n · c ≥ sin r_j`, `r_j` the row's cap
//! radius with its margin) form one arc of columns around `θ₀`, and those below one arc
//! around `θ₀ + π`. The arcs' inner parts (one column in from each analytic end) are
//! summed in closed form: `n · Σ L_t M_t` from prefix sums per row of the nine products
//! `L_c(t) M_k(t)`, kept as compensated (sum, correction) pairs so a difference of two
//! prefixes carries no more rounding than a compensated sum of the range itself. Every
//! other column of the row takes the per-texel path, which classifies it itself: a column
//! misjudged by the analytic ends (rounding ≪ the cap's 1e-9 rad margin) is still exact.
//! Rows where `A_j Δθ` is too small to place the arcs (normals along ±y) are summed texel
//! by texel. The result is the per-texel sum up to the order of additions.
//!
//! Memory: 18 f64 per texel; maps above [`MAX_ROW_SUM_TEXELS`] use the per-texel path.

use super::quad::Gl;
use super::{EnvMap, TexelGeom};
use crate::quadrature::Neumaier;
use std::f64::consts::PI;

/// Largest map (texels) given prefix sums: 2²¹ texels (a 2048×1024 map) take 302 MB.
pub(crate) const MAX_ROW_SUM_TEXELS: usize = 1 << 21;

/// Below this `A_j Δθ` (the change of `n · c` from one column to the next, at most) a
/// row's arcs are not placed analytically: the row is summed texel by texel.
const MIN_ROW_SLOPE: f64 = 1e-9;

/// Compensated prefix sums per row: entry `j·(W+1) + i` holds Σ over columns `< i` of
/// `L_c M_k` at index `3c + k`, as (sum, correction).
pub(super) struct RowSums {
    width: usize,
    sum: Vec<[f64; 9]>,
    corr: Vec<[f64; 9]>,
}

impl RowSums {
    pub(super) fn new(texels: &[[f32; 3]], geom: &[TexelGeom], width: usize) -> RowSums {
        let height = texels.len() / width;
        let mut sum = Vec::with_capacity(height * (width + 1));
        let mut corr = Vec::with_capacity(height * (width + 1));
        for j in 0..height {
            let mut acc = [Neumaier::default(); 9];
            let state = |acc: &[Neumaier; 9]| {
                (
                    std::array::from_fn(|q| acc[q].parts().0),
                    std::array::from_fn(|q| acc[q].parts().1),
                )
            };
            let (s, c) = state(&acc);
            sum.push(s);
            corr.push(c);
            for i in 0..width {
                let t = j * width + i;
                let m = geom[t].moment;
                for ch in 0..3 {
                    for k in 0..3 {
                        acc[3 * ch + k].add(texels[t][ch] as f64 * m[k]);
                    }
                }
                let (s, c) = state(&acc);
                sum.push(s);
                corr.push(c);
            }
        }
        RowSums { width, sum, corr }
    }

    /// Σ `L_c M_k` over `count` columns of row `j` from column `first` (wrapping).
    fn range(&self, j: usize, first: usize, count: usize) -> [f64; 9] {
        let base = j * (self.width + 1);
        let diff = |a: usize, b: usize| -> [f64; 9] {
            std::array::from_fn(|q| {
                (self.sum[base + b][q] - self.sum[base + a][q])
                    + (self.corr[base + b][q] - self.corr[base + a][q])
            })
        };
        if first + count <= self.width {
            diff(first, first + count)
        } else {
            let (x, y) = (diff(first, self.width), diff(0, first + count - self.width));
            std::array::from_fn(|q| x[q] + y[q])
        }
    }
}

/// An arc of columns of one row: `count` columns from `first` (wrapping).
#[derive(Debug, Clone, Copy)]
struct Arc {
    first: usize,
    count: usize,
}

/// Columns whose centres lie within `half` (radians) of azimuth `u` measured from −π,
/// narrowed (`grow = −1`) or widened (`grow = 1`) by one column at each end.
fn arc(u: f64, half: f64, width: usize, grow: i64) -> Arc {
    let w = width as i64;
    if half >= PI {
        return Arc {
            first: 0,
            count: width,
        };
    }
    let dt = 2.0 * PI / width as f64;
    // Column i's centre is at (i + ½) Δθ.
    let lo = ((u - half) / dt - 0.5).ceil() as i64 - grow;
    let hi = ((u + half) / dt - 0.5).floor() as i64 + grow;
    let count = (hi - lo + 1).clamp(0, w);
    Arc {
        first: lo.rem_euclid(w) as usize,
        count: count as usize,
    }
}

impl EnvMap {
    /// [`EnvMap::irradiance`] of a lat-long map through its row sums (module docs).
    pub(super) fn irradiance_rows(
        &self,
        gl: &Gl,
        geom: &[TexelGeom],
        sums: &RowSums,
        n: [f64; 3],
        width: usize,
        height: usize,
    ) -> [f64; 3] {
        let mut acc = [Neumaier::default(); 3];
        let texel = |acc: &mut [Neumaier; 3], t: usize| {
            let px = self.texels[t];
            if px[0] == 0.0 && px[1] == 0.0 && px[2] == 0.0 {
                return;
            }
            let w = self.cosine_weight(gl, geom, t, n);
            if w != 0.0 {
                for ch in 0..3 {
                    acc[ch].add(px[ch] as f64 * w);
                }
            }
        };
        let r = (n[0] * n[0] + n[2] * n[2]).sqrt();
        // n_x sin θ − n_z cos θ = r cos(θ − θ₀); azimuth from −π: u = θ₀ + π.
        let u = n[0].atan2(-n[2]) + PI;
        let dt = 2.0 * PI / width as f64;
        for j in 0..height {
            let phim = PI * (j as f64 + 0.5) / height as f64;
            let (a, b) = (phim.sin() * r, n[1] * phim.cos());
            let s = geom[j * width].sin_radius;
            if a * dt < MIN_ROW_SLOPE || s > 1.0 {
                for i in 0..width {
                    texel(&mut acc, j * width + i);
                }
                continue;
            }
            // Below: n·c ≤ −s, i.e. cos(θ − θ₀) ≤ q_below; the whole row when q_below ≥ 1.
            let q_below = (-s - b) / a;
            if q_below >= 1.0 {
                continue;
            }
            // Above: cos(θ − θ₀) ≥ q_above.
            let q_above = (s - b) / a;
            let above = if q_above > 1.0 {
                Arc { first: 0, count: 0 }
            } else if q_above <= -1.0 {
                arc(u, PI, width, 0)
            } else {
                arc(u, q_above.acos(), width, -1)
            };
            if above.count > 0 {
                let m = sums.range(j, above.first, above.count);
                for ch in 0..3 {
                    acc[ch].add(n[0] * m[3 * ch] + n[1] * m[3 * ch + 1] + n[2] * m[3 * ch + 2]);
                }
            }
            // Everything not below's inner part and not above's inner part, texel by texel.
            let rest = if q_below <= -1.0 {
                arc(u, PI, width, 0)
            } else {
                arc(u, q_below.acos(), width, 1)
            };
            // `rest` contains `above` (its ends are one column out, above's one in):
            // walk rest's columns, skipping above's.
            let (w, af, ac) = (width, above.first, above.count);
            let skip = |i: usize| ac > 0 && (i + w - af) % w < ac;
            let count = if rest.count >= w { w } else { rest.count };
            let start = if rest.count >= w && ac > 0 {
                (af + ac) % w
            } else {
                rest.first
            };
            for k in 0..count {
                let i = (start + k) % w;
                if !skip(i) {
                    texel(&mut acc, j * width + i);
                }
            }
        }
        [acc[0].sum(), acc[1].sum(), acc[2].sum()]
    }
}

#[cfg(test)]
mod tests {
    use super::super::quad::Gl;
    use super::super::{EnvMap, CLIP_GL_ORDER};

    /// Row sums against the per-texel sum: the same exact terms added in another order,
    /// so they agree to the compensated sums' rounding, here relative to the map's total
    /// Σ L·Ω (the scale of every partial sum).
    const ORDER_TOL: f64 = 1e-13;

    fn map(w: usize, h: usize, seed: u64) -> EnvMap {
        let mut x = seed | 1;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut texels: Vec<[f32; 3]> = (0..w * h)
            .map(|_| [next() as f32, next() as f32 * 0.5, next() as f32 * 2.0])
            .collect();
        // A sun (10⁴ brighter), a dark patch and a row of zeros near a pole.
        texels[(h / 3) * w + w / 5] = [2e4, 1.5e4, 1e4];
        for t in texels.iter_mut().skip(h / 2 * w).take(w / 3) {
            *t = [0.0; 3];
        }
        for t in texels.iter_mut().skip(w).take(w) {
            *t = [0.0; 3];
        }
        EnvMap::latlong(w, h, texels).unwrap()
    }

    fn normals() -> Vec<[f64; 3]> {
        let mut out = vec![
            [1.0, 0.0, 0.0],
            [-1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            // Nearly along ±y: rows whose arcs are too flat to place analytically.
            [1e-12, 1.0, 0.0],
            [3e-7, -1.0, 2e-7],
            // In the equator's plane and through column edges.
            [
                std::f64::consts::FRAC_1_SQRT_2,
                0.0,
                std::f64::consts::FRAC_1_SQRT_2,
            ],
            [0.0, 0.5, -1.0],
        ];
        let dirs = crate::basis::sg_axes_fibonacci(300);
        out.extend(dirs);
        out
    }

    #[test]
    fn row_sums_equal_the_texel_by_texel_irradiance() {
        for (w, h, seed) in [(64, 32, 3), (256, 128, 9), (6, 3, 5), (100, 50, 11)] {
            let m = map(w, h, seed);
            let total: f64 = (0..w * h)
                .map(|t| {
                    m.texels[t].iter().map(|&v| v as f64).sum::<f64>() * m.texel_solid_angle(t)
                })
                .sum();
            let gl = Gl::new(CLIP_GL_ORDER);
            let geom = m.moments();
            let sums = m.row_sums().expect("a small lat-long map has row sums");
            for n in normals() {
                let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                let n = n.map(|v| v / l);
                let want = m.irradiance_texelwise(&gl, geom, n);
                let got = m.irradiance_rows(&gl, geom, sums, n, w, h);
                for c in 0..3 {
                    assert!(
                        (got[c] - want[c]).abs() <= ORDER_TOL * total,
                        "{w}x{h} n {n:?} ch {c}: {} vs {}",
                        got[c],
                        want[c]
                    );
                }
            }
        }
    }

    #[test]
    fn a_constant_map_gives_pi_times_its_radiance() {
        // Closed form: E(n) = π L for a uniform map, for every normal.
        const CLOSED_FORM_TOL: f64 = 1e-12;
        let m = EnvMap::latlong(96, 48, vec![[1.0, 2.0, 0.5]; 96 * 48]).unwrap();
        for n in normals() {
            let e = m.irradiance(n);
            for (c, l) in [1.0, 2.0, 0.5].iter().enumerate() {
                let want = std::f64::consts::PI * l;
                assert!(
                    (e[c] - want).abs() <= CLOSED_FORM_TOL * want,
                    "{n:?}: {e:?}"
                );
            }
        }
    }
}
