//! Lat-long (equirectangular) geometry, ICT convention, y up.
//!
//! Column `i` of a W×H map covers θ ∈ [θ_i, θ_{i+1}], θ_i = π(2i/W − 1); row `j` covers the
//! polar angle φ ∈ [φ_j, φ_{j+1}], φ_j = πj/H (so y = cos φ, row 0 at +y). Direction
//! ω(θ, φ) = (sin φ sin θ, cos φ, −sin φ cos θ); dω = dθ dy = sin φ dθ dφ.
//!
//! Texel integrals use a tensor Gauss–Legendre rule in (θ, φ) with weight sin φ. The
//! brief suggested (θ, y); we use φ because x and z carry a factor √(1 − y²), whose
//! branch point at the poles makes a rule in y converge only algebraically near them (an
//! order-4 rule in y misses ∫√(1 − y²) dy by 1.7e-3 relative on the pole rows of a
//! 256×128 map, 2.5e-6 on the next rows, 5e-13 ten rows down), while
//! every function that is smooth on the sphere is analytic in (θ, φ).

use super::quad::{adaptive, Gl};
use std::f64::consts::PI;

/// Edges θ_i of column `i` (i = 0..=W).
#[inline]
pub(crate) fn theta_edge(i: usize, w: usize) -> f64 {
    PI * (2.0 * i as f64 / w as f64 - 1.0)
}

/// Edges φ_j of row `j` (j = 0..=H).
#[inline]
pub(crate) fn phi_edge(j: usize, h: usize) -> f64 {
    PI * j as f64 / h as f64
}

/// The unit direction at (θ, φ).
#[inline]
pub(crate) fn direction(theta: f64, phi: f64) -> [f64; 3] {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    [sp * st, cp, -sp * ct]
}

/// Texel centre: θ and φ midpoints (pixel centre u = (i + ½)/W, v = (j + ½)/H).
pub(crate) fn centre(i: usize, j: usize, w: usize, h: usize) -> [f64; 3] {
    let theta = PI * (2.0 * (i as f64 + 0.5) / w as f64 - 1.0);
    let phi = PI * (j as f64 + 0.5) / h as f64;
    direction(theta, phi)
}

/// Closed-form solid angle of row `j`'s texels: Δθ (cos φ_j − cos φ_{j+1}), written
/// as Δθ · 2 sin φ_m sin(Δφ/2) to avoid cancellation.
pub(crate) fn solid_angle(j: usize, w: usize, h: usize) -> f64 {
    let dtheta = 2.0 * PI / w as f64;
    let dphi = PI / h as f64;
    let phim = PI * (j as f64 + 0.5) / h as f64;
    dtheta * 2.0 * phim.sin() * (0.5 * dphi).sin()
}

/// x − sin x without cancellation.
fn x_minus_sin(x: f64) -> f64 {
    if x.abs() < 0.5 {
        // Taylor series; the terms decay by ≥ 1/(4·6·7)·... each step, 8 terms ≪ ε.
        let x2 = x * x;
        let mut term = x * x2 / 6.0;
        let mut s = 0.0;
        let mut k = 3.0;
        for _ in 0..8 {
            s += term;
            term *= -x2 / ((k + 1.0) * (k + 2.0));
            k += 2.0;
        }
        s
    } else {
        x - x.sin()
    }
}

/// Closed-form first moment ∫_texel ω dω of texel (i, j).
pub(crate) fn moment(i: usize, j: usize, w: usize, h: usize) -> [f64; 3] {
    let dtheta = 2.0 * PI / w as f64;
    let dphi = PI / h as f64;
    let thm = PI * (2.0 * (i as f64 + 0.5) / w as f64 - 1.0);
    let phim = PI * (j as f64 + 0.5) / h as f64;
    let sh = (0.5 * dtheta).sin();
    // ∫ sin θ dθ = cos θ0 − cos θ1; ∫ cos θ dθ = sin θ1 − sin θ0.
    let int_sin_t = 2.0 * thm.sin() * sh;
    let int_cos_t = 2.0 * thm.cos() * sh;
    // ∫ sin²φ dφ = [Δφ − sin Δφ cos 2φm]/2; ∫ sin φ cos φ dφ = sin Δφ sin 2φm / 2.
    let s2 = 0.5 * (x_minus_sin(dphi) + 2.0 * dphi.sin() * phim.sin().powi(2));
    let sc = 0.5 * dphi.sin() * (2.0 * phim).sin();
    [s2 * int_sin_t, sc * dtheta, -s2 * int_cos_t]
}

/// Angular radius of a cap around the texel centre that contains row `j`'s texels:
/// Δφ/2 + max sin φ · Δθ/2 (meridian leg then parallel leg).
pub(crate) fn cap_radius(j: usize, w: usize, h: usize) -> f64 {
    let dtheta = 2.0 * PI / w as f64;
    let p0 = phi_edge(j, h);
    let p1 = phi_edge(j + 1, h);
    let smax = if p0 <= 0.5 * PI && p1 >= 0.5 * PI {
        1.0
    } else {
        p0.sin().max(p1.sin())
    };
    0.5 * (p1 - p0) + smax * 0.5 * dtheta
}

/// ∫_{p0}^{p1} (a cos t + b sin t) sin t dt, written with Δ = p1 − p0 and Σ = p1 + p0 so
/// that rounding is relative to the result near both poles:
/// ½a sin Δ sin Σ + ½b [(Δ − sin Δ) + 2 sin Δ sin²(Σ/2)].
#[inline]
fn moment_diff(a: f64, b: f64, p0: f64, p1: f64) -> f64 {
    let d = p1 - p0;
    let sg = p1 + p0;
    let sd = d.sin();
    0.5 * a * sd * sg.sin() + 0.5 * b * (x_minus_sin(d) + 2.0 * sd * (0.5 * sg).sin().powi(2))
}

/// A row [p0, p1] of polar angles with the trigonometry the clamped inner integral
/// needs (0 ≤ p0 < p1 ≤ π, p1 − p0 < π).
pub(crate) struct Row {
    p0: f64,
    p1: f64,
    c0: f64,
    s0: f64,
    c1: f64,
    s1: f64,
    /// The full-row moment is a·ka + b·kb.
    ka: f64,
    kb: f64,
}

impl Row {
    pub(crate) fn new(p0: f64, p1: f64) -> Self {
        let (s0, c0) = p0.sin_cos();
        let (s1, c1) = p1.sin_cos();
        Row {
            p0,
            p1,
            c0,
            s0,
            c1,
            s1,
            ka: moment_diff(1.0, 0.0, p0, p1),
            kb: moment_diff(0.0, 1.0, p0, p1),
        }
    }

    /// ∫_{p0}^{p1} max(0, a cos φ + b sin φ) sin φ dφ, exactly.
    pub(crate) fn clamped(&self, a: f64, b: f64) -> f64 {
        let g0 = a * self.c0 + b * self.s0;
        let g1 = a * self.c1 + b * self.s1;
        if g0 >= 0.0 && g1 >= 0.0 {
            return a * self.ka + b * self.kb;
        }
        if g0 <= 0.0 && g1 <= 0.0 {
            return 0.0;
        }
        // One sign change: a cos φ + b sin φ = 0 ⇔ tan φ = −a/b, taken in [0, π).
        let mut z = a.atan2(-b);
        if z < 0.0 {
            z += PI;
        }
        let z = z.clamp(self.p0, self.p1);
        if g0 > 0.0 {
            moment_diff(a, b, self.p0, z)
        } else {
            moment_diff(a, b, z, self.p1)
        }
    }
}

/// ∫_{p0}^{p1} max(0, a cos φ + b sin φ) sin φ dφ, exactly (0 ≤ p0 < p1 ≤ π, p1 − p0 < π).
pub(crate) fn clamped_inner(a: f64, b: f64, p0: f64, p1: f64) -> f64 {
    Row::new(p0, p1).clamped(a, b)
}

/// Adds to `out` the θ in (t0, t1) (shifted by multiples of 2π) with θ ≡ base.
fn push_wrapped(out: &mut Vec<f64>, base: f64, t0: f64, t1: f64) {
    let two_pi = 2.0 * PI;
    let k = ((t0 - base) / two_pi).ceil();
    let mut t = base + k * two_pi;
    while t < t1 {
        if t > t0 {
            out.push(t);
        }
        t += two_pi;
    }
}

/// Relative tolerance of the adaptive outer θ integral of a horizon-crossed texel,
/// relative to the texel's solid angle (the integrand is analytic between breakpoints,
/// so this is reached at once in practice; see `formats/latlong-hdr.md`).
pub(crate) const CLIP_REL_TOL: f64 = 1e-15;

/// ∫_texel max(0, n·ω) dω for texel (i, j), for a unit `n`: the inner φ integral in
/// closed form, the outer θ integral by adaptive Gauss–Legendre split at the θ where
/// the horizon n·ω = 0 crosses the texel's parallels (and where it passes the poles),
/// so that the integrand is analytic on every piece.
pub(crate) fn clipped_weight(gl: &Gl, n: [f64; 3], i: usize, j: usize, w: usize, h: usize) -> f64 {
    let t0 = theta_edge(i, w);
    let t1 = theta_edge(i + 1, w);
    let p0 = phi_edge(j, h);
    let p1 = phi_edge(j + 1, h);
    let a = n[1];
    // n·ω = a cos φ + b(θ) sin φ with b(θ) = n_x sin θ − n_z cos θ = B sin(θ − θ_b).
    let bb = n[0].hypot(n[2]);
    let bfun = |t: f64| n[0] * t.sin() - n[2] * t.cos();
    if bb == 0.0 {
        // n = ±y: no θ dependence.
        return (t1 - t0) * clamped_inner(a, 0.0, p0, p1);
    }
    let tb = n[2].atan2(n[0]);
    let mut cuts: Vec<f64> = Vec::with_capacity(8);
    push_wrapped(&mut cuts, tb, t0, t1);
    push_wrapped(&mut cuts, tb + PI, t0, t1);
    let n_pole = cuts.len();
    let mut touches_corner = false;
    for pe in [p0, p1] {
        let s = pe.sin();
        if s <= 1e-300 || pe >= PI {
            continue; // the poles: no crossing parameter
        }
        // b(θ) = −a cot φ_e.
        let c = -a * pe.cos() / (s * bb);
        if c.abs() <= 1.0 {
            let asn = c.asin();
            push_wrapped(&mut cuts, tb + asn, t0, t1);
            push_wrapped(&mut cuts, tb + PI - asn, t0, t1);
            // A crossing exactly at a corner is no cut, but the texel is not one-sided.
            let mut at_corner = Vec::new();
            push_wrapped(&mut at_corner, tb + asn, t0 - 1e-12, t1 + 1e-12);
            push_wrapped(&mut at_corner, tb + PI - asn, t0 - 1e-12, t1 + 1e-12);
            touches_corner |= !at_corner.is_empty();
        }
    }
    let row = Row::new(p0, p1);
    // The horizon meets the texel only through its edges (a great circle does not fit
    // inside a texel narrower than a hemisphere): the parallels (the crossing θ found
    // above) or the meridians (a sign change of n·ω between the meridian's two ends).
    let crosses_parallel = cuts.len() > n_pole;
    let meridian_sign_change = |t: f64| {
        let b = bfun(t);
        let g0 = a * row.c0 + b * row.s0;
        let g1 = a * row.c1 + b * row.s1;
        // A zero at an end counts: the horizon may enter through that corner.
        (g0 > 0.0) != (g1 > 0.0) || g0 == 0.0 || g1 == 0.0
    };
    let one_sided = !crosses_parallel
        && !touches_corner
        && !meridian_sign_change(t0)
        && !meridian_sign_change(t1);
    if one_sided {
        // Wholly on one side: the sign at the centre decides; ∫ b dθ in closed form.
        let tm = 0.5 * (t0 + t1);
        let pm = 0.5 * (p0 + p1);
        if a * pm.cos() + bfun(tm) * pm.sin() <= 0.0 {
            return 0.0;
        }
        let (sh, (st, ct)) = ((0.5 * (t1 - t0)).sin(), tm.sin_cos());
        let int_b = n[0] * 2.0 * st * sh - n[2] * 2.0 * ct * sh;
        return a * row.ka * (t1 - t0) + row.kb * int_b;
    }
    cuts.push(t0);
    cuts.push(t1);
    cuts.sort_by(f64::total_cmp);
    let omega = (t1 - t0) * (p0.cos() - p1.cos());
    let tol = CLIP_REL_TOL * omega;
    let mut f = |t: f64| row.clamped(a, bfun(t));
    let mut total = 0.0;
    for k in 0..cuts.len() - 1 {
        let (lo, hi) = (cuts[k], cuts[k + 1]);
        if hi > lo {
            let frac = (hi - lo) / (t1 - t0);
            total += adaptive(gl, lo, hi, tol * frac, 24, &mut f);
        }
    }
    total
}

/// Nearest texel (i, j) for a direction (need not be unit, must be nonzero).
pub(crate) fn texel_of(d: [f64; 3], w: usize, h: usize) -> (usize, usize) {
    let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    let u = 0.5 * (1.0 + d[0].atan2(-d[2]) / PI);
    let v = if len > 0.0 {
        (d[1] / len).clamp(-1.0, 1.0).acos() / PI
    } else {
        0.0
    };
    let i = ((u * w as f64).floor().max(0.0) as usize).min(w - 1);
    let j = ((v * h as f64).floor().max(0.0) as usize).min(h - 1);
    (i, j)
}

/// Tensor Gauss–Legendre tables for lat-long texels: per column the θ nodes (sin, cos,
/// weight), per row the φ nodes (sin, cos, weight × sin φ).
#[derive(Debug)]
pub(crate) struct Tables {
    pub(crate) order: usize,
    pub(crate) width: usize,
    /// `[col * order + k] = (sin θ, cos θ, w_θ)`.
    pub(crate) cols: Vec<(f64, f64, f64)>,
    /// `[row * order + l] = (sin φ, cos φ, w_φ sin φ)`.
    pub(crate) rows: Vec<(f64, f64, f64)>,
}

impl Tables {
    pub(crate) fn new(w: usize, h: usize, order: usize) -> Self {
        let (x, wt) = super::quad::gauss_legendre(order);
        let mut cols = Vec::with_capacity(w * order);
        for i in 0..w {
            let (a, b) = (theta_edge(i, w), theta_edge(i + 1, w));
            let (m, hw) = (0.5 * (a + b), 0.5 * (b - a));
            for k in 0..order {
                let (s, c) = (m + hw * x[k]).sin_cos();
                cols.push((s, c, hw * wt[k]));
            }
        }
        let mut rows = Vec::with_capacity(h * order);
        for j in 0..h {
            let (a, b) = (phi_edge(j, h), phi_edge(j + 1, h));
            let (m, hw) = (0.5 * (a + b), 0.5 * (b - a));
            for l in 0..order {
                let (s, c) = (m + hw * x[l]).sin_cos();
                rows.push((s, c, hw * wt[l] * s));
            }
        }
        Tables {
            order,
            width: w,
            cols,
            rows,
        }
    }

    /// Calls `f(direction, weight)` for each point of texel `t`.
    #[inline]
    pub(crate) fn for_each(&self, t: usize, f: &mut impl FnMut([f64; 3], f64)) {
        let (j, i) = (t / self.width, t % self.width);
        let o = self.order;
        for &(sp, cp, wp) in &self.rows[j * o..(j + 1) * o] {
            for &(st, ct, wt) in &self.cols[i * o..(i + 1) * o] {
                f([sp * st, cp, -sp * ct], wp * wt);
            }
        }
    }
}
