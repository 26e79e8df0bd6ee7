//! The stability cases. Each `pub fn` runs one case and returns its [`CaseResult`];
//! every bound is a named `const` with the reason for its size. `tests/stability.rs`
//! runs each case as a test and adds independent oracles.

use super::dering::{self, WindowKind};
use super::nnls::{self, fit_nonnegative};
use super::{
    clamp_to_f16_range, count_f16_overflow, normalize_direction, sanitize, CaseResult,
    NonFinitePolicy, SanitizeStats, SplitMix, F16_MAX,
};
use crate::basis::{sg_axes, Basis, Sparse};
use crate::encoding::{Converter, Encoding};
use crate::ico::{self, cross, dot, normalize, FACES};
use crate::linalg::{Mat, SymSolver, RANK_TOL};
use crate::projection::{
    cross_projection, gram, project_fn, project_samples, rule_for, solve_rhs, solver, Resolution,
};
use crate::quadrature::{gauss_legendre, Neumaier, RuleSpec, SphereRule};
use nalgebra::{DMatrix, SymmetricEigen};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Normal-equation residual `∫ w_Q (f − Σ c w_Q)` relative to `‖w_Q‖‖f‖`, measured on
/// an independent rule ([`check_rule`]): both rules integrate to ~1e-15 and the solves have
/// κ ≤ ~300, so a correct least-squares answer sits near 1e-13; garbage is O(1).
pub const ORTHOGONALITY_TOL: f64 = 1e-10;
/// Minimum-norm answers compared with an independent SVD pseudo-inverse on another
/// rule: the truncated spectrum is the same, differences are rounding times κ_kept.
pub const PSEUDO_INVERSE_TOL: f64 = 1e-7;
/// Duplicated lobe: the closed form splits the coefficient in halves; the pseudo-inverse
/// reproduces it to rounding times the condition of the kept spectrum (~10).
pub const DUPLICATE_TOL: f64 = 1e-12;
/// Derivative scaling changes only the parameterisation: the fitted function agrees to
/// rounding times the condition numbers (≤ ~1e4 over the scanned range).
pub const SCALING_TOL: f64 = 1e-10;
/// The sky (1e-9 of the sun) must survive the sum with the sun in f64: its relative
/// error is ε·|c_sun|/|c_sky| ≈ 1e-16·1e9 ≈ 1e-7 at worst.
pub const SKY_TOL: f64 = 1e-5;
/// A tiny cap of radius r acts as a delta function up to O(r²) = 1e-6 relative terms
/// (times the curvature of the weights, ≤ ~10).
pub const TEXEL_TOL: f64 = 1e-4;
/// Constant signals on partition-of-unity bases: κ ≤ ~30 times rounding.
pub const CONSTANT_TOL: f64 = 1e-12;
/// SH3 of a 30° cap must ring below −1% of its peak (it reaches about −20%).
pub const RINGING_BOUND: f64 = -0.01;
/// Cap integrals of SH against the Legendre closed form: rounding only.
pub const CAP_CLOSED_FORM_TOL: f64 = 1e-13;
/// Scaling by 1e-30 (not a power of two) changes every rounding of the ~1e5-term
/// quadrature sums and the solve: √N·ε·κ (κ ≤ 204) ≈ 1e-13 at worst.
pub const TINY_TOL: f64 = 1e-12;
/// Weights at special directions must be continuous: a nudge of 1e-9 rad moves the
/// signal by at most Lipschitz (≤ ~50) × 1e-9 per unit of ‖c‖₁.
pub const GEOMETRY_TOL: f64 = 1e-6;
/// `normalize_direction` is within a few ulps of the exact unit vector.
pub const NORMALIZE_TOL: f64 = 1e-15;
/// Compensated sum of 4M f32 values in f64: exact to the last bit or two.
pub const SUM_TOL: f64 = 1e-15;
/// The naive f32 running sum of 4M values in [1, 2) must visibly drift (it loses
/// ~1e-6..1e-5 relative: at a sum of ~6e6 each addition keeps 1-2 fraction bits): a side
/// check that the case measures something.
pub const NAIVE_DRIFT_MIN: f64 = 1e-6;

fn b(name: &str) -> Basis {
    match Basis::from_name(name) {
        Ok(b) => b,
        Err(e) => panic!("battery basis {name}: {e}"),
    }
}

/// Every basis family the battery sweeps (SH of three orders, AC, SG, all dice).
pub fn every_basis() -> Vec<Basis> {
    [
        "sh2",
        "sh3",
        "sh9",
        "ambient-cube",
        "sg12",
        "sg32:50",
        "ad-linear",
        "ad-linear-sbb",
        "ad-cos2",
        "ad-rbf",
        "ad-rbf-talk",
        "ad-rgb",
    ]
    .iter()
    .map(|n| b(n))
    .collect()
}

/// The bases whose weights sum to 1 everywhere.
pub fn partition_of_unity_bases() -> Vec<Basis> {
    every_basis()
        .into_iter()
        .filter(|b| b.is_partition_of_unity())
        .collect()
}

/// Smallest and largest eigenvalue of a symmetric matrix.
pub fn eigen_extremes(g: &Mat) -> (f64, f64) {
    let m = DMatrix::from_row_slice(g.rows, g.cols, &g.data);
    let e = SymmetricEigen::new(m).eigenvalues;
    let lo = e.iter().fold(f64::INFINITY, |a, &x| a.min(x));
    let hi = e.iter().fold(f64::NEG_INFINITY, |a, &x| a.max(x));
    (lo, hi)
}

fn quad_form(g: &Mat, x: &[f64]) -> f64 {
    let gx = g.mul_vec(x);
    gx.iter().zip(x).map(|(a, b)| a * b).sum()
}

fn norm2(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Projection amplification `|Δc|₂ / |δ|_L2` for a random in-span perturbation, computed
/// through the real solve path, and its bound `1/√λ_min` over the eigenvalues the solve
/// keeps (all of them for a full-rank Gram matrix; those above `RANK_TOL·λmax` for the
/// pseudo-inverse, which discards the rest).
pub fn projection_amplification(basis: &Basis, seed: u64) -> (f64, f64) {
    let g = gram(basis);
    let mut rng = SplitMix::new(seed);
    let r: Vec<f64> = (0..basis.len()).map(|_| rng.signed()).collect();
    let db = g.mul_vec(&r);
    let (dc, _) = solve_rhs(basis, &db);
    let amp = norm2(&dc) / quad_form(&g, &r).sqrt();
    let m = DMatrix::from_row_slice(g.rows, g.cols, &g.data);
    let e = SymmetricEigen::new(m).eigenvalues;
    let lmax = e.iter().fold(0.0f64, |a, &x| a.max(x));
    let kept = e
        .iter()
        .filter(|&&x| x > RANK_TOL * lmax)
        .fold(f64::INFINITY, |a, &x| a.min(x));
    (amp, 1.0 / kept.sqrt())
}

/// Cross-projection amplification `|Δf_Q|_L2 / |Δf_P|_L2` for a random source
/// perturbation; a least-squares projection is a contraction, so the bound is 1.
pub fn cross_amplification(to: &Basis, from: &Basis, seed: u64) -> f64 {
    let c = cross_projection(to, from);
    let mut rng = SplitMix::new(seed);
    let r: Vec<f64> = (0..from.len()).map(|_| rng.signed()).collect();
    let dq = c.matrix.mul_vec(&r);
    (quad_form(&gram(to), &dq) / quad_form(&gram(from), &r)).sqrt()
}

/// An orthonormal frame `(u, v)` perpendicular to unit `a`.
fn frame(a: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let k = (0..3)
        .min_by(|&i, &j| a[i].abs().total_cmp(&a[j].abs()))
        .unwrap_or(0);
    let mut e = [0.0; 3];
    e[k] = 1.0;
    let u = normalize(cross(a, e));
    (u, cross(a, u))
}

/// A product rule on the spherical cap of angular radius `r` around unit `axis`:
/// Gauss–Legendre in `cos θ` (nt points) × uniform in φ (nphi points). `1 − cos θ` is
/// formed as `2 sin²(r/2) x` so tiny caps keep full precision. Weights sum to the cap's
/// solid angle `4π sin²(r/2)`.
pub fn cap_rule(axis: [f64; 3], r: f64, nt: usize, nphi: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
    let (u, v) = frame(axis);
    let h = 2.0 * (0.5 * r).sin().powi(2); // 1 − cos r
    let (xs, ws) = gauss_legendre(nt);
    let mut dirs = Vec::with_capacity(nt * nphi);
    let mut wts = Vec::with_capacity(nt * nphi);
    for (&x, &w) in xs.iter().zip(&ws) {
        let om = h * x; // 1 − cos θ
        let ct = 1.0 - om;
        let st = (om * (2.0 - om)).sqrt();
        for k in 0..nphi {
            let phi = 2.0 * PI * (k as f64 + 0.5) / nphi as f64;
            let (s, c) = phi.sin_cos();
            dirs.push([
                ct * axis[0] + st * (c * u[0] + s * v[0]),
                ct * axis[1] + st * (c * u[1] + s * v[1]),
                ct * axis[2] + st * (c * u[2] + s * v[2]),
            ]);
            wts.push(h * w * 2.0 * PI / nphi as f64);
        }
    }
    (dirs, wts)
}

/// `∫_cap value · wᵢ dω` for every weight of `basis`.
pub fn cap_rhs(basis: &Basis, axis: [f64; 3], r: f64, value: f64) -> Vec<f64> {
    let (dirs, wts) = cap_rule(axis, r, 24, 48);
    let mut acc: Vec<Neumaier> = vec![Neumaier::default(); basis.len()];
    let mut s = Sparse::default();
    for (d, w) in dirs.iter().zip(&wts) {
        basis.eval_sparse(*d, &mut s);
        for (&i, &wi) in s.idx.iter().zip(&s.w) {
            acc[i].add(value * w * wi);
        }
    }
    acc.iter().map(|a| a.sum()).collect()
}

/// The direction the sun and texel cases use: the centre of icosahedron face 0,
/// `(1,1,1)/√3`, far from every kink (edges, vertex circles, coordinate planes).
pub fn sun_axis() -> [f64; 3] {
    let s = 1.0 / 3f64.sqrt();
    [s, s, s]
}

/// A smooth test signal (degree-2 polynomial, positive).
pub fn smooth_signal(d: [f64; 3]) -> f64 {
    1.0 + 0.5 * d[0] - 0.3 * d[1] + 0.25 * d[1] * d[2] + 0.2 * d[2] * d[2]
}

/// The rule the battery checks normal equations on: independent of the rules that built
/// the matrices (3 more Gauss points per cell direction than `Resolution::Standard`,
/// same subdivision and cuts), and cheaper than `Resolution::Fine` (which subdivides
/// once more: 4× the points).
pub fn check_rule(a: &Basis, b: &Basis) -> std::sync::Arc<SphereRule> {
    SphereRule::cached(crate::projection::rule_spec(a, b, 15, 1))
}

/// `max_i |∫ w_i (f − Σ c w)| / (‖w_i‖ ‖f‖)` on the [`check_rule`] of `basis`, and the
/// relative residual `‖f − Σ c w‖ / ‖f‖`.
pub fn orthogonality_residual(
    basis: &Basis,
    c: &[f64],
    f: impl Fn([f64; 3]) -> f64 + Sync,
) -> (f64, f64) {
    let rule = check_rule(basis, basis);
    let n = basis.len();
    let parts: Vec<(Vec<f64>, Vec<f64>, f64, f64)> = rule
        .points
        .par_chunks(4096)
        .zip(rule.weights.par_chunks(4096))
        .map(|(pts, ws)| {
            let mut r = vec![0.0; n];
            let mut wn = vec![0.0; n];
            let (mut ff, mut rr) = (0.0, 0.0);
            let mut s = Sparse::default();
            for (p, &w) in pts.iter().zip(ws) {
                basis.eval_sparse(*p, &mut s);
                let fv = f(*p);
                let rec: f64 = s.idx.iter().zip(&s.w).map(|(&i, &x)| c[i] * x).sum();
                let res = fv - rec;
                for (&i, &x) in s.idx.iter().zip(&s.w) {
                    r[i] += w * x * res;
                    wn[i] += w * x * x;
                }
                ff += w * fv * fv;
                rr += w * res * res;
            }
            (r, wn, ff, rr)
        })
        .collect();
    let (mut r, mut wn, mut ff, mut rr) = (vec![0.0; n], vec![0.0; n], 0.0, 0.0);
    for (a, b, c2, d) in parts {
        for i in 0..n {
            r[i] += a[i];
            wn[i] += b[i];
        }
        ff += c2;
        rr += d;
    }
    let worst = (0..n)
        .map(|i| r[i].abs() / (wn[i].sqrt() * ff.sqrt()))
        .fold(0.0, f64::max);
    (worst, (rr / ff).sqrt())
}

/// SG with 32 sharp lobes (λ = 50): condition number of the Gram matrix, and the
/// least-squares projection of a smooth signal satisfies the normal equations on an
/// independent rule with a residual no larger than the signal (Pythagoras).
pub fn sg_sharp() -> CaseResult {
    let basis = b("sg32:50");
    let (c, info) = project_fn(&basis, smooth_signal);
    let (orth, rel) = orthogonality_residual(&basis, &c, smooth_signal);
    let (amp, amp_bound) = projection_amplification(&basis, 1);
    // The sharpness sweep: wide lobes overlap and the Gram matrix degrades.
    let sweep: Vec<String> = ["sg32:1", "sg32:4", "sg32:16", "sg32:50"]
        .iter()
        .map(|n| format!("{n} {:.3e}", solver(&b(n)).info().condition))
        .collect();
    CaseResult::new(
        "ill-conditioned/sg32:50",
        info.condition,
        amp,
        amp_bound,
        orth,
        ORTHOGONALITY_TOL,
        rel <= 1.0 && c.iter().all(|x| x.is_finite()),
        format!(
            "Gram condition {:.3e}: lobes ~0.14 rad wide and ~0.63 rad apart are nearly \
             orthogonal, so sharp SG is well conditioned but sparse (condition by sharpness: \
             {}); smooth-signal relative L2 residual {rel:.3} <= 1; normal-equation \
             residual {orth:.2e} on the check rule",
            info.condition,
            sweep.join(", ")
        ),
    )
}

/// `C = P(to ← from)` is the least-squares answer: the residual of every source
/// function, `w_P,j − Σᵢ C_ij w_Q,i`, is orthogonal to every target weight on the
/// independent [`check_rule`]. Returns (max normalised residual, condition).
pub fn cross_orthogonality(to: &Basis, from: &Basis) -> (f64, f64) {
    let cp = cross_projection(to, from);
    let rule = check_rule(to, from);
    let (nq, np) = (to.len(), from.len());
    let parts: Vec<Vec<f64>> = rule
        .points
        .par_chunks(4096)
        .zip(rule.weights.par_chunks(4096))
        .map(|(pts, ws)| {
            let mut acc = vec![0.0; nq * np];
            let (mut sq, mut sp) = (Sparse::default(), Sparse::default());
            let mut wp = vec![0.0; np];
            let mut res = vec![0.0; np];
            for (p, &w) in pts.iter().zip(ws) {
                to.eval_sparse(*p, &mut sq);
                from.eval_sparse(*p, &mut sp);
                wp.fill(0.0);
                for (&j, &x) in sp.idx.iter().zip(&sp.w) {
                    wp[j] = x;
                }
                for (j, r) in res.iter_mut().enumerate() {
                    let rec: f64 = sq
                        .idx
                        .iter()
                        .zip(&sq.w)
                        .map(|(&i, &x)| cp.matrix.get(i, j) * x)
                        .sum();
                    *r = wp[j] - rec;
                }
                for (&i, &x) in sq.idx.iter().zip(&sq.w) {
                    let row = &mut acc[i * np..(i + 1) * np];
                    for (a, r) in row.iter_mut().zip(&res) {
                        *a += w * x * r;
                    }
                }
            }
            acc
        })
        .collect();
    let mut r = vec![0.0; nq * np];
    for p in parts {
        for (a, b) in r.iter_mut().zip(p) {
            *a += b;
        }
    }
    let (gq, gp) = (gram(to), gram(from));
    let mut worst: f64 = 0.0;
    for i in 0..nq {
        for j in 0..np {
            let scale = (gq.get(i, i) * gp.get(j, j)).sqrt();
            worst = worst.max(r[i * np + j].abs() / scale);
        }
    }
    (worst, cp.info.condition)
}

/// Cross-projection between SH9 and Ambient Dice (`to ← from`).
pub fn cross_case(to: &str, from: &str) -> CaseResult {
    let (to_b, from_b) = (b(to), b(from));
    let (orth, cond) = cross_orthogonality(&to_b, &from_b);
    let amp = cross_amplification(&to_b, &from_b, 2);
    let finite = cross_projection(&to_b, &from_b)
        .matrix
        .data
        .iter()
        .all(|x| x.is_finite());
    CaseResult::new(
        &format!("cross/{to}<-{from}"),
        cond,
        amp,
        1.0,
        orth,
        ORTHOGONALITY_TOL,
        finite,
        format!(
            "normal equations of the {}x{} cross-projection hold to {orth:.2e} on the check \
             rule; L2 amplification {amp:.3} <= 1 (a projection is a contraction)",
            to_b.len(),
            from_b.len()
        ),
    )
}

/// An independent minimum-norm least-squares fit: SVD pseudo-inverse of the weighted
/// design matrix on `rule`, singular values with `σ² ≤ RANK_TOL σ²_max` dropped (the same
/// cut the Gram pseudo-inverse applies to eigenvalues). Returns (coefficients, rank).
pub fn svd_min_norm_fit(
    basis: &Basis,
    rule: &SphereRule,
    f: impl Fn([f64; 3]) -> f64,
) -> (Vec<f64>, usize) {
    let (m, n) = (rule.len(), basis.len());
    let mut a = DMatrix::<f64>::zeros(m, n);
    let mut y = nalgebra::DVector::<f64>::zeros(m);
    let mut w = vec![0.0; n];
    for (k, (p, &wt)) in rule.points.iter().zip(&rule.weights).enumerate() {
        let s = wt.sqrt();
        basis.eval_dense(*p, &mut w);
        for j in 0..n {
            a[(k, j)] = s * w[j];
        }
        y[k] = s * f(*p);
    }
    let svd = a.svd(true, true);
    let smax = svd.singular_values.iter().fold(0.0f64, |x, &s| x.max(s));
    let (u, vt) = match (svd.u.as_ref(), svd.v_t.as_ref()) {
        (Some(u), Some(v)) => (u, v),
        _ => return (vec![f64::NAN; n], 0),
    };
    let mut c = vec![0.0; n];
    let mut rank = 0;
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s * s > RANK_TOL * smax * smax {
            rank += 1;
            let coef = u.column(k).dot(&y) / s;
            for j in 0..n {
                c[j] += coef * vt[(k, j)];
            }
        }
    }
    (c, rank)
}

/// A numerically rank-deficient basis, `sg40:0.05` (40 nearly constant lobes): solved by
/// the pseudo-inverse, rank < 40 reported, and the answer is the minimum-norm least-
/// squares one (compared with an SVD pseudo-inverse on an independent rule).
pub fn rank_deficient_flat_sg() -> CaseResult {
    let basis = b("sg40:0.05");
    let (c, info) = project_fn(&basis, smooth_signal);
    let rule = SphereRule::build(RuleSpec {
        kinks: crate::basis::Kinks::default().into(),
        order: 10,
        subdiv: 0,
    });
    let (c_svd, svd_rank) = svd_min_norm_fit(&basis, &rule, smooth_signal);
    let rel = norm2(&c.iter().zip(&c_svd).map(|(a, b)| a - b).collect::<Vec<_>>()) / norm2(&c_svd);
    let (orth, resid) = orthogonality_residual(&basis, &c, smooth_signal);
    let pinv = info.method == crate::linalg::SolveMethod::PseudoInverse;
    let (amp, amp_bound) = projection_amplification(&basis, 11);
    CaseResult::new(
        "rank-deficient/sg40:0.05",
        info.condition,
        amp,
        amp_bound,
        rel,
        PSEUDO_INVERSE_TOL,
        pinv && info.rank < basis.len() && orth <= ORTHOGONALITY_TOL,
        format!(
            "pseudo-inverse: rank {} of {} (SVD oracle rank {svd_rank}); |c - c_svd|/|c_svd| \
             = {rel:.2e}; normal-equation residual {orth:.2e}, relative L2 residual \
             {resid:.2e}; amplification bounded by 1/sqrt of the smallest kept eigenvalue",
            info.rank,
            basis.len()
        ),
    )
}

/// An exactly rank-deficient basis: `sg12` plus a duplicate of lobe 0. The minimum-norm
/// answer splits lobe 0's `sg12` coefficient equally between the two copies and keeps
/// every other coefficient (closed form).
pub fn rank_deficient_duplicate() -> CaseResult {
    let base = b("sg12");
    let mut axes = sg_axes(12);
    axes.push(axes[0]);
    let dup = Basis::sg(axes, 6.0, "sg12+dup0".into());
    let (c12, _) = project_fn(&base, smooth_signal);
    let (c13, info) = project_fn(&dup, smooth_signal);
    let mut expect = c12.clone();
    expect[0] *= 0.5;
    expect.push(c12[0] * 0.5);
    let err = c13
        .iter()
        .zip(&expect)
        .map(|(a, e)| (a - e).abs())
        .fold(0.0, f64::max)
        / c12.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (amp, amp_bound) = projection_amplification(&dup, 12);
    CaseResult::new(
        "rank-deficient/sg12+duplicate",
        info.condition,
        amp,
        amp_bound,
        err,
        DUPLICATE_TOL,
        info.rank == 12 && info.method == crate::linalg::SolveMethod::PseudoInverse,
        format!(
            "rank {} of 13 by pseudo-inverse; duplicate lobes share sg12's coefficient \
             equally (minimum norm) to {err:.2e}",
            info.rank
        ),
    )
}

/// The Gram matrix of `ad-rgb` with both derivative basis functions of every vertex
/// multiplied by `s` (`S G S`, `S = diag(1, s, s, 1, s, s, …)`). The same signal then
/// stores derivative coefficients divided by `s`: the stored value is `c_deriv / s`.
pub fn scaled_rgb_gram(s: f64) -> Mat {
    let g = gram(&b("ad-rgb"));
    let f = |i: usize| if i.is_multiple_of(3) { 1.0 } else { s };
    let mut m = (*g).clone();
    for i in 0..m.rows {
        for j in 0..m.cols {
            *m.at(i, j) *= f(i) * f(j);
        }
    }
    m
}

/// Condition number of [`scaled_rgb_gram`].
pub fn scaled_rgb_condition(s: f64) -> f64 {
    let (lo, hi) = eigen_extremes(&scaled_rgb_gram(s));
    hi / lo
}

/// Where the `ad-rgb` Gram condition number is smallest as a function of the derivative
/// scale `s`: the minimum is a plateau (over a range of `s` the extreme eigenvectors do
/// not involve the derivative coefficients), so both ends are reported.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RgbScaling {
    /// Smallest `s` on the plateau (relative tolerance 1e-9 on κ).
    pub s_low: f64,
    /// Largest `s` on the plateau.
    pub s_high: f64,
    /// The minimum condition number.
    pub condition: f64,
}

/// Finds [`RgbScaling`]: a scan of 41 values of log₁₀ s in [−2, 2], golden-section
/// refinement (60 steps) around the best, then bisection (50 steps each side, in log s)
/// for the ends of the plateau where κ ≤ κ_min (1 + 1e-9).
pub fn optimal_rgb_scaling() -> RgbScaling {
    let k = |t: f64| scaled_rgb_condition(10f64.powf(t));
    let mut best = (0.0, f64::INFINITY);
    for i in 0..=40 {
        let t = -2.0 + 0.1 * i as f64;
        let v = k(t);
        if v < best.1 {
            best = (t, v);
        }
    }
    let (mut lo, mut hi) = (best.0 - 0.1, best.0 + 0.1);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (k(x1), k(x2));
    for _ in 0..60 {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = k(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = k(x2);
        }
    }
    let t0 = 0.5 * (lo + hi);
    let kmin = k(t0);
    let on = |t: f64| k(t) <= kmin * (1.0 + 1e-9);
    let edge = |outward: f64| {
        let (mut a, mut b) = (t0, t0 + outward);
        for _ in 0..50 {
            let m = 0.5 * (a + b);
            if on(m) {
                a = m;
            } else {
                b = m;
            }
        }
        a
    };
    RgbScaling {
        s_low: 10f64.powf(edge(-1.0)),
        s_high: 10f64.powf(edge(1.0)),
        condition: kmin,
    }
}

/// `ad-rgb` derivative scaling: the condition number depends on the scale `s` of the
/// two derivative coefficients (minimum found numerically), the fitted function does
/// not (checked at s = s*, 0.1, 10 on 2000 directions).
pub fn rgb_derivative_scaling() -> CaseResult {
    let basis = b("ad-rgb");
    let (c, info) = project_fn(&basis, smooth_signal);
    let g = gram(&basis);
    let rhs = g.mul_vec(&c);
    let opt = optimal_rgb_scaling();
    let (s_opt, k_opt) = ((opt.s_low * opt.s_high).sqrt(), opt.condition);
    let dirs = sg_axes(2000);
    let mut worst: f64 = 0.0;
    let fmax = dirs
        .iter()
        .map(|d| basis.eval(&c, *d).abs())
        .fold(0.0, f64::max);
    for s in [s_opt, opt.s_low, 0.1, 10.0] {
        let f = |i: usize| if i.is_multiple_of(3) { 1.0 } else { s };
        let gs = scaled_rgb_gram(s);
        let rs: Vec<f64> = rhs.iter().enumerate().map(|(i, v)| v * f(i)).collect();
        let cs = SymSolver::new(&gs).inverse().mul_vec(&rs);
        // The scaled basis is s·w for derivative slots: coefficient cs_i multiplies f(i) w_i.
        let unscaled: Vec<f64> = cs.iter().enumerate().map(|(i, v)| v * f(i)).collect();
        for d in &dirs {
            worst = worst.max((basis.eval(&unscaled, *d) - basis.eval(&c, *d)).abs() / fmax);
        }
    }
    let (amp, amp_bound) = projection_amplification(&basis, 13);
    CaseResult::new(
        "ad-rgb/derivative-scaling",
        info.condition,
        amp,
        amp_bound,
        worst,
        SCALING_TOL,
        k_opt < info.condition && s_opt.is_finite(),
        format!(
            "derivative basis functions x s (stored derivative coefficients / s): Gram \
             condition {:.1} at s = 1, minimum {k_opt:.3} for s in [{:.3}, {:.3}] \
             (kappa(0.1) = {:.0}, kappa(10) = {:.0}); fitted function unchanged to {worst:.1e}",
            info.condition,
            opt.s_low,
            opt.s_high,
            scaled_rgb_condition(0.1),
            scaled_rgb_condition(10.0)
        ),
    )
}

/// Bases the extreme-signal cases project onto.
fn signal_bases() -> Vec<Basis> {
    [
        "sh3",
        "ambient-cube",
        "ad-linear",
        "ad-rbf",
        "ad-rgb",
        "sg12",
    ]
    .iter()
    .map(|n| b(n))
    .collect()
}

fn worst_amplification(bases: &[Basis]) -> (f64, f64, f64) {
    let mut out = (0.0f64, 0.0f64, 1.0f64);
    for (k, basis) in bases.iter().enumerate() {
        let (a, bd) = projection_amplification(basis, 10 + k as u64);
        // Compare ratios: report the basis closest to its bound.
        if a / bd >= out.0 / out.1.max(1e-300) || k == 0 {
            out.0 = a;
            out.1 = bd;
        }
        out.2 = out.2.max(solver(basis).info().condition);
    }
    out
}

/// A sun of 1e6 in a 0.5° cap on a 1e-3 sky: the sky's coefficients survive the sum in
/// f64 (c_total − c_sun = c_sky to [`SKY_TOL`]) on every basis, and every coefficient is
/// finite in f32.
pub fn sun_on_sky() -> CaseResult {
    let bases = signal_bases();
    let r = 0.5f64.to_radians();
    let mut worst: f64 = 0.0;
    let mut finite = true;
    let mut peak: f64 = 0.0;
    for basis in &bases {
        let (c_sky, _) = project_fn(basis, |_| 1e-3);
        let b_sun = cap_rhs(basis, sun_axis(), r, 1e6);
        let g = gram(basis);
        let b_sky = g.mul_vec(&c_sky);
        let b_tot: Vec<f64> = b_sun.iter().zip(&b_sky).map(|(a, b)| a + b).collect();
        let (c_tot, _) = solve_rhs(basis, &b_tot);
        let (c_sun, _) = solve_rhs(basis, &b_sun);
        let sky_norm = norm2(&c_sky);
        let diff: Vec<f64> = (0..basis.len())
            .map(|i| (c_tot[i] - c_sun[i]) - c_sky[i])
            .collect();
        worst = worst.max(norm2(&diff) / sky_norm);
        finite &= c_tot.iter().all(|x| (*x as f32).is_finite());
        peak = peak.max(c_tot.iter().fold(0.0f64, |m, x| m.max(x.abs())));
    }
    let (amp, bound, cond) = worst_amplification(&bases);
    CaseResult::new(
        "signal/sun-1e6-on-sky-1e-3",
        cond,
        amp,
        bound,
        worst,
        SKY_TOL,
        finite,
        format!(
            "{} bases; sky recovered from (sun + sky) − sun to {worst:.2e} relative; largest \
             coefficient {peak:.3e}, finite in f32",
            bases.len()
        ),
    )
}

/// A single bright texel (cap of radius 1e-3 rad, value 1e4) acts as a delta function:
/// `c ≈ v Ω G⁻¹ w(axis)` up to O(r²).
pub fn bright_texel() -> CaseResult {
    let bases = signal_bases();
    let (r, v): (f64, f64) = (1e-3, 1e4);
    let omega = 4.0 * PI * (0.5 * r).sin().powi(2);
    let mut worst: f64 = 0.0;
    let mut w = Vec::new();
    for basis in &bases {
        let (c, _) = solve_rhs(basis, &cap_rhs(basis, sun_axis(), r, v));
        w.resize(basis.len(), 0.0);
        basis.eval_dense(sun_axis(), &mut w);
        let bd: Vec<f64> = w.iter().map(|x| v * omega * x).collect();
        let (cd, _) = solve_rhs(basis, &bd);
        let diff: Vec<f64> = c.iter().zip(&cd).map(|(a, b)| a - b).collect();
        worst = worst.max(norm2(&diff) / norm2(&cd));
    }
    let (amp, bound, cond) = worst_amplification(&bases);
    CaseResult::new(
        "signal/bright-texel",
        cond,
        amp,
        bound,
        worst,
        TEXEL_TOL,
        true,
        format!(
            "cap r = 1e-3 rad, value 1e4 (Omega = {omega:.3e} sr) vs the delta-function \
             closed form v*Omega*G^-1 w(axis): {worst:.2e} relative"
        ),
    )
}

/// An all-zero signal gives exactly zero coefficients on every basis, through both the
/// projection and the converters (f64 and f32).
pub fn all_zero() -> CaseResult {
    let mut worst: f64 = 0.0;
    for basis in every_basis() {
        let (c, _) = project_fn(&basis, |_| 0.0);
        worst = worst.max(c.iter().fold(0.0f64, |m, x| m.max(x.abs())));
    }
    for (from, to) in [("sh3", "ad-rbf"), ("ad-ycocg", "sh3"), ("sh9", "ad-rgb")] {
        let (f, t) = (enc(from), enc(to));
        let conv = Converter::new(&f, &t);
        let mut out = vec![1.0; t.coeffs_per_probe()];
        conv.apply(&vec![0.0; f.coeffs_per_probe()], &mut out);
        worst = worst.max(out.iter().fold(0.0f64, |m, x| m.max(x.abs())));
        let mut out32 = vec![1.0f32; 2 * t.coeffs_per_probe()];
        conv.apply_many_f32(&vec![0.0; 2 * f.coeffs_per_probe()], &mut out32);
        worst = worst.max(out32.iter().fold(0.0f64, |m, x| m.max(x.abs() as f64)));
    }
    CaseResult::new(
        "signal/all-zero",
        1.0,
        0.0,
        0.0,
        worst,
        0.0,
        true,
        format!(
            "{} bases and 3 converters: largest output magnitude {worst:e} (must be exactly 0)",
            every_basis().len()
        ),
    )
}

fn enc(name: &str) -> Encoding {
    match Encoding::from_name(name) {
        Ok(e) => e,
        Err(e) => panic!("battery encoding {name}: {e}"),
    }
}

/// A constant signal is stored exactly (to rounding) as its value in every coefficient
/// of a partition-of-unity basis, and as `k√(4π)` in SH's DC term (zero elsewhere).
pub fn constant() -> CaseResult {
    let k = 3.7;
    let mut worst: f64 = 0.0;
    let mut cond: f64 = 1.0;
    let pou = partition_of_unity_bases();
    for basis in &pou {
        let (c, info) = project_fn(basis, |_| k);
        cond = cond.max(info.condition);
        worst = worst.max(c.iter().map(|x| (x - k).abs() / k).fold(0.0, f64::max));
    }
    for o in [2, 3, 9] {
        let (c, _) = project_fn(&Basis::sh(o), |_| k);
        let dc = k * (4.0 * PI).sqrt();
        worst = worst.max((c[0] - dc).abs() / dc);
        worst = worst.max(c[1..].iter().map(|x| x.abs() / dc).fold(0.0, f64::max));
    }
    let (amp, bound, _) = worst_amplification(&pou);
    CaseResult::new(
        "signal/constant",
        cond,
        amp,
        bound,
        worst,
        CONSTANT_TOL,
        pou.len() >= 4,
        format!(
            "{} partition-of-unity bases ({}) store k in every coefficient, SH stores \
             k*sqrt(4pi) in c0: worst relative error {worst:.2e}",
            pou.len(),
            pou.iter().map(|b| b.name()).collect::<Vec<_>>().join(", ")
        ),
    )
}

/// Legendre polynomial `P_l(t)` by the three-term recurrence.
pub fn legendre(l: usize, t: f64) -> f64 {
    let (mut p0, mut p1) = (1.0, t);
    if l == 0 {
        return 1.0;
    }
    for k in 2..=l {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * t * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    p1
}

/// Closed-form SH coefficients of the indicator of the cap of radius `r` around +z:
/// only `m = 0`; `c_l0 = 2π √((2l+1)/4π) ∫_{cos r}^1 P_l(t) dt` with
/// `∫_a^1 P_l = (P_{l−1}(a) − P_{l+1}(a)) / (2l + 1)` for `l ≥ 1` and `1 − a` for `l = 0`.
pub fn cap_sh_closed_form(order: usize, r: f64) -> Vec<f64> {
    let a = r.cos();
    let mut c = vec![0.0; order * order];
    for l in 0..order {
        let integral = if l == 0 {
            2.0 * (0.5 * r).sin().powi(2)
        } else {
            (legendre(l - 1, a) - legendre(l + 1, a)) / (2 * l + 1) as f64
        };
        c[l * l + l] = 2.0 * PI * ((2 * l + 1) as f64 / (4.0 * PI)).sqrt() * integral;
    }
    c
}

/// SH3 of a sharp 30° cap rings negative: the minimum of the reconstruction over 4000
/// directions, relative to its peak, is below [`RINGING_BOUND`]. The projection is
/// checked against the Legendre closed form.
pub fn sh3_ringing() -> CaseResult {
    let basis = Basis::sh(3);
    let r = 30f64.to_radians();
    let (c, info) = solve_rhs(&basis, &cap_rhs(&basis, [0.0, 0.0, 1.0], r, 1.0));
    let exact = cap_sh_closed_form(3, r);
    let cf_err = c
        .iter()
        .zip(&exact)
        .map(|(a, e)| (a - e).abs())
        .fold(0.0, f64::max)
        / norm2(&exact);
    let dirs = sg_axes(4000);
    let min = dering::min_reconstruction(&c, 3, &dirs);
    let peak = basis.eval(&c, [0.0, 0.0, 1.0]);
    let (amp, bound) = projection_amplification(&basis, 3);
    CaseResult::new(
        "signal/sh3-ringing",
        info.condition,
        amp,
        bound,
        min / peak,
        RINGING_BOUND,
        cf_err <= CAP_CLOSED_FORM_TOL,
        format!(
            "30 deg cap of 1: SH3 reconstruction peaks at {peak:.4} and dips to {min:.4} \
             ({:.1}% of peak); coefficients match the Legendre closed form to {cf_err:.1e}",
            100.0 * min / peak
        ),
    )
}

/// Exact f32 conversion error bound per output: `(terms + 2) · 2⁻²⁴ · Σ_j |M_ij x_j|`
/// (one rounding of each stored matrix entry, one per product and per addition; Higham
/// γ_n with n ≪ 2²⁴), plus `(terms + 1) · 2⁻¹⁴⁹` for subnormal underflow.
fn f32_bound(conv: &Converter, x: &[f64], i: usize) -> f64 {
    let m = conv.matrix();
    let row = m.row(i);
    let terms = row.iter().filter(|v| **v != 0.0).count() as f64;
    let mag: f64 = row.iter().zip(x).map(|(a, b)| (a * b).abs()).sum();
    (terms + 2.0) * 2f64.powi(-24) * mag * (1.0 + 1e-6) + (terms + 1.0) * 2f64.powi(-149)
}

/// Tiny values: scaling the signal by 2⁻¹⁰⁰ scales every coefficient exactly
/// (bit-identical), by 1e-30 to a few ulps; f32 conversion of probes scaled to f32
/// subnormals (2⁻¹⁴⁰) is not flushed to zero and stays within the subnormal bound.
pub fn tiny_values() -> CaseResult {
    let p2 = 2f64.powi(-100);
    let mut bit_exact = true;
    let mut rel: f64 = 0.0;
    for basis in every_basis() {
        let (c, _) = project_fn(&basis, smooth_signal);
        let (c2, _) = project_fn(&basis, |d| p2 * smooth_signal(d));
        let (c3, _) = project_fn(&basis, |d| 1e-30 * smooth_signal(d));
        bit_exact &= c
            .iter()
            .zip(&c2)
            .all(|(a, b)| (a * p2).to_bits() == b.to_bits());
        let cmax = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        rel = rel.max(
            c.iter()
                .zip(&c3)
                .map(|(a, b)| (a * 1e-30 - b).abs() / (1e-30 * cmax))
                .fold(0.0, f64::max),
        );
    }
    // f32 subnormals through the bulk converter.
    let (f, t) = (enc("sh3"), enc("ad-rbf"));
    let conv = Converter::new(&f, &t);
    let mut rng = SplitMix::new(4);
    let scale = 2f32.powi(-140);
    let x: Vec<f32> = (0..f.coeffs_per_probe())
        .map(|_| (rng.signed() as f32) * scale * 64.0)
        .collect();
    let xd: Vec<f64> = x.iter().map(|v| *v as f64).collect();
    let mut y32 = vec![0.0f32; t.coeffs_per_probe()];
    conv.apply_many_f32(&x, &mut y32);
    let mut y64 = vec![0.0; t.coeffs_per_probe()];
    conv.apply(&xd, &mut y64);
    let mut sub_ok = true;
    let mut nonzero = 0;
    for i in 0..y64.len() {
        sub_ok &= ((y32[i] as f64) - y64[i]).abs() <= f32_bound(&conv, &xd, i);
        nonzero += (y32[i] != 0.0) as usize;
    }
    let no_flush = nonzero > y64.len() / 2;
    let (amp, amp_bound, cond) = worst_amplification(&every_basis());
    CaseResult::new(
        "signal/tiny-1e-30-and-subnormal",
        cond,
        amp,
        amp_bound,
        rel,
        TINY_TOL,
        bit_exact && sub_ok && no_flush,
        format!(
            "x 2^-100: bit-identical scaling on every basis = {bit_exact}; x 1e-30: {rel:.1e} \
             relative; f32 subnormal probes (~2^-134): {nonzero}/{} outputs non-zero (no \
             flush to zero), within the subnormal error bound = {sub_ok}",
            y64.len()
        ),
    )
}

/// Values above the f16 maximum in f32 output are counted, and clamping them is counted.
pub fn above_f16_max() -> CaseResult {
    // A 1e9 sun: its coefficients reach ~1e5, beyond f16's 65504.
    let mut values: Vec<f32> = Vec::new();
    for basis in signal_bases() {
        let (c, _) = solve_rhs(
            &basis,
            &cap_rhs(&basis, sun_axis(), 0.5f64.to_radians(), 1e9),
        );
        values.extend(c.iter().map(|x| *x as f32));
    }
    let counted = count_f16_overflow(&values);
    // Oracle: round-to-nearest-even overflows from the midpoint 65504 + 16 = 65520 up.
    let oracle = values.iter().filter(|v| v.abs() >= 65520.0).count() as u64;
    let beyond = values.iter().filter(|v| v.abs() > F16_MAX).count() as u64;
    let mut stats = SanitizeStats::default();
    let mut clamped = values.clone();
    clamp_to_f16_range(&mut clamped, &mut stats);
    let clamp_ok = stats.clamped == beyond
        && clamped
            .iter()
            .all(|v| half::f16::from_f32(*v).to_f32().is_finite());
    CaseResult::new(
        "signal/above-f16-max",
        1.0,
        1.0,
        f64::INFINITY,
        (counted as f64 - oracle as f64).abs(),
        0.0,
        counted > 0 && clamp_ok,
        format!(
            "1e9 sun: {counted} of {} f32 coefficients would overflow f16 (|v| >= 65520); \
             {beyond} exceed 65504 and clamping counts them ({} clamped)",
            values.len(),
            stats.clamped
        ),
    )
}

/// NaN and ±Inf in input: an error naming the first one by default; replaced by 0 and
/// counted under the sanitize policy, finite values untouched.
pub fn non_finite_input() -> CaseResult {
    let mut rng = SplitMix::new(5);
    let mut v: Vec<f32> = (0..1000).map(|_| rng.signed() as f32).collect();
    let bad = [
        (17, f32::NAN),
        (400, f32::INFINITY),
        (401, f32::NEG_INFINITY),
        (999, -f32::NAN),
    ];
    for (i, x) in bad {
        v[i] = x;
    }
    let orig = v.clone();
    let err = sanitize(&mut v.clone(), NonFinitePolicy::Reject, "<battery>");
    let err_ok = matches!(&err, Err(crate::Error::NonFinite { at, found })
        if at.position == "value 17" && found == "NaN");
    let stats = sanitize(&mut v, NonFinitePolicy::Zero, "<battery>");
    let (replaced, finite_ok) = match stats {
        Ok(s) => (
            s.replaced,
            v.iter().zip(&orig).all(|(a, o)| {
                if o.is_finite() {
                    a.to_bits() == o.to_bits()
                } else {
                    *a == 0.0
                }
            }),
        ),
        Err(_) => (0, false),
    };
    let mismatch = (replaced as f64 - bad.len() as f64).abs();
    // Why the policy exists: one NaN sample reaches every coefficient of a projection
    // through the dense G⁻¹ (even for bases with local support).
    let basis = b("ad-rbf");
    let rule = rule_for(&basis, &basis, Resolution::Standard);
    let mut vals: Vec<f64> = rule.points.iter().map(|p| smooth_signal(*p)).collect();
    vals[0] = f64::NAN;
    let (c, _) = project_samples(&basis, &rule.points, &rule.weights, &vals);
    let poisoned = c.iter().filter(|x| x.is_nan()).count();
    CaseResult::new(
        "signal/non-finite",
        1.0,
        1.0,
        1.0,
        mismatch,
        0.0,
        err_ok && finite_ok && poisoned > 0,
        format!(
            "default policy: error at value 17 (NaN) = {err_ok}; sanitize: {replaced} of {} \
             replaced by 0 and counted, finite values bit-identical = {finite_ok}; unchecked, \
             one NaN sample makes {poisoned} of {} ad-rbf coefficients NaN",
            bad.len(),
            basis.len()
        ),
    )
}

/// The 30 icosahedron edges as vertex pairs.
pub fn ico_edges() -> Vec<(usize, usize)> {
    let mut e = Vec::new();
    for f in FACES {
        for k in 0..3 {
            let (a, b) = (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]));
            if !e.contains(&(a, b)) {
                e.push((a, b));
            }
        }
    }
    e
}

/// Directions on every kink: the 12 vertices, points along the 30 edges, points on the
/// coordinate planes and axes, each also with its zero components as `-0.0`.
pub fn special_directions() -> Vec<[f64; 3]> {
    let g = ico::geometry();
    let mut v: Vec<[f64; 3]> = g.vertices.to_vec();
    for (a, bb) in ico_edges() {
        for t in [0.5, 0.1, 0.9, 1e-9] {
            let (va, vb) = (g.vertices[a], g.vertices[bb]);
            v.push(normalize([
                (1.0 - t) * va[0] + t * vb[0],
                (1.0 - t) * va[1] + t * vb[1],
                (1.0 - t) * va[2] + t * vb[2],
            ]));
        }
    }
    for k in 0..16 {
        let phi = 2.0 * PI * k as f64 / 16.0 + 0.1;
        let (s, c) = phi.sin_cos();
        v.push([c, s, 0.0]);
        v.push([0.0, c, s]);
        v.push([s, 0.0, c]);
    }
    for a in 0..3 {
        let mut p = [0.0; 3];
        p[a] = 1.0;
        v.push(p);
        p[a] = -1.0;
        v.push(p);
    }
    // ±0.0 variants of every exact zero component.
    let n = v.len();
    for i in 0..n {
        let d = v[i];
        if d.contains(&0.0) {
            v.push(d.map(|x| if x == 0.0 { -0.0 } else { x }));
        }
    }
    v
}

/// Every basis returns finite weights on every special direction, the signal there
/// agrees with the `-0.0` variant and with 1e-9 rad nudges in 4 directions (continuity).
pub fn special_geometry() -> CaseResult {
    let dirs = special_directions();
    let mut rng = SplitMix::new(6);
    let mut finite = true;
    let mut worst: f64 = 0.0;
    for basis in every_basis() {
        let c: Vec<f64> = (0..basis.len()).map(|_| rng.signed()).collect();
        let c1: f64 = c.iter().map(|x| x.abs()).sum();
        let mut w = vec![0.0; basis.len()];
        for d in &dirs {
            basis.eval_dense(*d, &mut w);
            finite &= w.iter().all(|x| x.is_finite());
            let f0 = basis.eval(&c, *d);
            finite &= f0.is_finite();
            let flipped = d.map(|x| if x == 0.0 { -x } else { x });
            worst = worst.max((basis.eval(&c, flipped) - f0).abs() / c1);
            let (u, v) = frame(*d);
            for (a, bb) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
                let e = 1e-9;
                let p = normalize([
                    d[0] + e * (a * u[0] + bb * v[0]),
                    d[1] + e * (a * u[1] + bb * v[1]),
                    d[2] + e * (a * u[2] + bb * v[2]),
                ]);
                worst = worst.max((basis.eval(&c, p) - f0).abs() / c1);
            }
        }
    }
    CaseResult::new(
        "geometry/edges-vertices-planes",
        1.0,
        worst / 1e-9,
        f64::INFINITY,
        worst,
        GEOMETRY_TOL,
        finite,
        format!(
            "{} special directions x {} bases: all weights finite = {finite}; largest signal \
             jump under a -0.0 flip or a 1e-9 rad nudge {worst:.2e} per unit |c|_1 \
             (amplification = jump per radian)",
            dirs.len(),
            every_basis().len()
        ),
    )
}

/// Unnormalised and extreme-magnitude directions (1e-320 … 1e300): `normalize_direction`
/// gives the unit vector to a few ulps (naive `d/|d|` fails at both ends), zero and
/// non-finite inputs give `None`, and every basis is finite and agrees with the
/// reference unit direction.
pub fn unnormalised_directions() -> CaseResult {
    let mut rng = SplitMix::new(7);
    let mut worst: f64 = 0.0;
    let mut naive_fail = 0;
    let mut finite = true;
    let mut amp: f64 = 0.0;
    let bases = every_basis();
    let mags = [1e-320, 1e-300, 1e-150, 1e-20, 1.0, 1e20, 1e150, 1e300];
    let mut count = 0;
    for _ in 0..32 {
        let u = rng.direction();
        for &m in &mags {
            let d = [u[0] * m, u[1] * m, u[2] * m];
            count += 1;
            let Some(n) = normalize_direction(d) else {
                finite = false;
                continue;
            };
            // Reference: u itself, up to the rounding of u·m (relative 2⁻⁵³ per
            // component, or absolute 2⁻¹⁰⁷⁴/m for subnormal m).
            let e = ((n[0] - u[0]).powi(2) + (n[1] - u[1]).powi(2) + (n[2] - u[2]).powi(2)).sqrt();
            if m >= 1e-300 {
                worst = worst.max(e);
            }
            let nn = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let naive = [d[0] / nn, d[1] / nn, d[2] / nn];
            if !naive.iter().all(|x| x.is_finite())
                || ((naive[0] - u[0]).abs() + (naive[1] - u[1]).abs()) > 1e-6
            {
                naive_fail += 1;
            }
            for basis in &bases {
                let mut w = vec![0.0; basis.len()];
                basis.eval_dense(n, &mut w);
                finite &= w.iter().all(|x| x.is_finite());
            }
            // Amplification: relative input perturbation → output change.
            let (t, _) = frame(u);
            let eps = 1e-7;
            let dp = [
                d[0] + eps * m * t[0],
                d[1] + eps * m * t[1],
                d[2] + eps * m * t[2],
            ];
            if let Some(np) = normalize_direction(dp) {
                let dn = ((np[0] - n[0]).powi(2) + (np[1] - n[1]).powi(2) + (np[2] - n[2]).powi(2))
                    .sqrt();
                if m >= 1e-300 {
                    amp = amp.max(dn / eps);
                }
            }
        }
    }
    let none_ok = [
        [0.0, 0.0, 0.0],
        [-0.0, 0.0, -0.0],
        [f64::NAN, 1.0, 0.0],
        [1.0, f64::INFINITY, 0.0],
    ]
    .iter()
    .all(|d| normalize_direction(*d).is_none());
    CaseResult::new(
        "geometry/unnormalised-directions",
        1.0,
        amp,
        1.0 + 1e-6,
        worst,
        NORMALIZE_TOL,
        finite && none_ok && naive_fail > 0,
        format!(
            "{count} directions at magnitudes 1e-320..1e300: unit to {worst:.1e} (normal \
             range), every basis finite = {finite}; naive d/|d| wrong or non-finite on \
             {naive_fail}; zero/NaN/Inf -> None = {none_ok}; amplification = |dn| per \
             relative |dd|"
        ),
    )
}

/// f32 bulk conversion vs f64: every output within the rounding bound
/// `(terms + 2)·2⁻²⁴·Σ|M_ij x_j|`; the value is the worst error / bound ratio (≤ 1).
pub fn f32_vs_f64() -> CaseResult {
    let pairs = [
        ("sh3", "ad-rbf"),
        ("ad-ycocg", "sh3"),
        ("sh9", "ad-rgb"),
        ("sh3", "ad-ycocg"),
    ];
    let mut worst: f64 = 0.0;
    let mut rel_mag: f64 = 0.0;
    let mut amp: f64 = 0.0;
    let mut amp_bound: f64 = 0.0;
    let mut cond: f64 = 1.0;
    let mut rng = SplitMix::new(8);
    for (from, to) in pairs {
        let (f, t) = (enc(from), enc(to));
        let conv = Converter::new(&f, &t);
        cond = cond.max(conv.condition);
        let (ns, nt) = (f.coeffs_per_probe(), t.coeffs_per_probe());
        let probes = 200;
        let x: Vec<f32> = (0..ns * probes)
            .map(|_| (rng.signed() * 100.0) as f32)
            .collect();
        let mut y32 = vec![0.0f32; nt * probes];
        conv.apply_many_f32(&x, &mut y32);
        let m = conv.matrix();
        for p in 0..probes {
            let xd: Vec<f64> = x[p * ns..(p + 1) * ns].iter().map(|v| *v as f64).collect();
            let mut y64 = vec![0.0; nt];
            conv.apply(&xd, &mut y64);
            let ymax = y64.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for i in 0..nt {
                let e = (y32[p * nt + i] as f64 - y64[i]).abs();
                worst = worst.max(e / f32_bound(&conv, &xd, i));
                rel_mag = rel_mag.max(e / ymax);
            }
        }
        // Amplification of the linear map: |M δ| / |δ| vs ‖M‖₂.
        let d: Vec<f64> = (0..ns).map(|_| rng.signed()).collect();
        amp = amp.max(norm2(&m.mul_vec(&d)) / norm2(&d));
        let (_, hi) = eigen_extremes(&m.transpose().mul(&m));
        amp_bound = amp_bound.max(hi.sqrt());
    }
    CaseResult::new(
        "precision/f32-vs-f64",
        cond,
        amp,
        amp_bound,
        worst,
        1.0,
        true,
        format!(
            "4 converters x 200 probes: worst f32 error is {worst:.3} of the rounding bound \
             (terms+2)*2^-24*sum|M x|; worst error relative to the probe's largest \
             coefficient {rel_mag:.1e}; amplification vs ||M||_2"
        ),
    )
}

/// Mean of 4M probe values: f32 values in [1, 2) (naive f32 running sum drifts, the
/// Neumaier f64 sum is exact) and f64 values in [1, 2) with 52-bit fractions (the plain
/// f64 running sum drifts, Neumaier stays within an ulp). Oracles: exact integer sums of
/// the fractions (the values are generated as integers times 2⁻²³ / 2⁻⁵²).
pub fn large_sum() -> CaseResult {
    const N: usize = 1 << 22;
    let mut rng = SplitMix::new(9);
    let (mut units32, mut units64) = (0u128, 0u128);
    let mut naive32 = 0.0f32;
    let mut naive64 = 0.0f64;
    let (mut comp32, mut comp64) = (Neumaier::default(), Neumaier::default());
    for _ in 0..N {
        let k = rng.next_u64() >> 41; // 23 bits
        let v = (1.0 + k as f64 * 2f64.powi(-23)) as f32; // exact
        units32 += k as u128;
        naive32 += v;
        comp32.add(v as f64);
        let k = rng.next_u64() >> 12; // 52 bits
        let v = 1.0 + k as f64 * 2f64.powi(-52); // exact
        units64 += k as u128;
        naive64 += v;
        comp64.add(v);
    }
    let n = N as f64;
    // mean = 1 + units·2^-b / N; the fractional part is formed exactly in u128 first.
    let exact = |units: u128, bits: i32| 1.0 + units as f64 * 2f64.powi(-bits) / n;
    let (e32, e64) = (exact(units32, 23), exact(units64, 52));
    let rel = |m: f64, e: f64| (m - e).abs() / e;
    let naive32_rel = rel(naive32 as f64 / n, e32);
    let naive64_rel = rel(naive64 / n, e64);
    let comp32_rel = rel(comp32.sum() / n, e32);
    let comp64_rel = rel(comp64.sum() / n, e64);
    CaseResult::new(
        "precision/large-sum-4M",
        1.0,
        1.0,
        1.0,
        comp32_rel.max(comp64_rel),
        SUM_TOL,
        naive32_rel >= NAIVE_DRIFT_MIN && naive64_rel > comp64_rel,
        format!(
            "mean of {N} values: f32 data: naive f32 running sum off by {naive32_rel:.2e}, \
             Neumaier f64 by {comp32_rel:.1e}; f64 data (52-bit fractions): naive f64 off \
             by {naive64_rel:.1e}, Neumaier by {comp64_rel:.1e}; exact integer oracles; \
             amplification of a mean is 1"
        ),
    )
}

/// Runs `f` in a rayon pool with `threads` threads.
fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> Option<T> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .ok()
        .map(|p| p.install(f))
}

/// Conversion of many probes in parallel (fixed 256-probe chunks).
fn parallel_convert(conv: &Converter, src: &[f32]) -> Vec<f32> {
    let (ns, nt) = (conv.from().coeffs_per_probe(), conv.to().coeffs_per_probe());
    let chunks: Vec<Vec<f32>> = src
        .par_chunks(256 * ns)
        .map(|c| {
            let mut out = vec![0.0f32; c.len() / ns * nt];
            conv.apply_many_f32(c, &mut out);
            out
        })
        .collect();
    chunks.concat()
}

/// Fixed-chunk parallel mean: per-chunk Neumaier partials combined in chunk order.
fn parallel_mean(v: &[f32]) -> f64 {
    let parts: Vec<Neumaier> = v
        .par_chunks(65536)
        .map(|c| {
            let mut a = Neumaier::default();
            for x in c {
                a.add(*x as f64);
            }
            a
        })
        .collect();
    let mut a = Neumaier::default();
    for p in parts {
        a.add(p.sum());
    }
    a.sum() / v.len() as f64
}

/// Outputs are bit-identical for 1, 3 and the global pool's threads: a parallel bulk
/// conversion, a parallel compensated mean, and `project_fn` (rayon inside).
pub fn thread_determinism() -> CaseResult {
    let (f, t) = (enc("sh3"), enc("ad-rbf"));
    let conv = Converter::new(&f, &t);
    let mut rng = SplitMix::new(10);
    let src: Vec<f32> = (0..20_000 * f.coeffs_per_probe())
        .map(|_| rng.signed() as f32)
        .collect();
    let basis = b("ad-rgb");
    let run = || {
        let y = parallel_convert(&conv, &src);
        let mean = parallel_mean(&src);
        let (c, _) = project_fn(&basis, smooth_signal);
        let mut bytes: Vec<u8> = y.iter().flat_map(|v| v.to_le_bytes()).collect();
        bytes.extend(mean.to_le_bytes());
        bytes.extend(c.iter().flat_map(|v| v.to_le_bytes()));
        bytes
    };
    let global = run();
    let mut diff = 0usize;
    let mut ran = 0;
    for th in [1, 3] {
        match in_pool(th, run) {
            Some(v) => {
                ran += 1;
                diff += v.iter().zip(&global).filter(|(a, b)| a != b).count()
                    + v.len().abs_diff(global.len());
            }
            None => diff += 1,
        }
    }
    CaseResult::new(
        "precision/thread-determinism",
        1.0,
        1.0,
        f64::INFINITY,
        diff as f64,
        0.0,
        ran == 2,
        format!(
            "20000-probe f32 conversion, {}-value compensated mean, project_fn(ad-rgb): \
             {} bytes compared for 1 and 3 threads vs the global pool ({} threads): {diff} differ",
            src.len(),
            global.len(),
            rayon::current_num_threads()
        ),
    )
}

/// A positive sharp lobe `exp(12(d·a − 1))` sampled on a basis's own rule: the signal the
/// NNLS case fits.
pub fn lobe(d: [f64; 3]) -> f64 {
    (12.0 * (dot(d, sun_axis()) - 1.0)).exp()
}

/// NNLS vs plain least squares on non-negative bases: the cost (RMS residual) and the
/// gain (minimum reconstruction, ≥ 0 after NNLS on 4000 directions).
pub fn nnls_policy() -> CaseResult {
    let mut notes = Vec::new();
    let mut worst_min: f64 = f64::INFINITY;
    let mut ok = true;
    let check_dirs = sg_axes(4000);
    for name in ["ambient-cube", "ad-linear", "ad-cos2", "ad-rbf", "sg12"] {
        let basis = b(name);
        let rule = rule_for(&basis, &basis, Resolution::Standard);
        let vals: Vec<f64> = rule.points.iter().map(|p| lobe(*p)).collect();
        let (c_ls, _) = project_samples(&basis, &rule.points, &rule.weights, &vals);
        let (rms_ls, min_ls) =
            nnls::sample_residual(&basis, &c_ls, &rule.points, &rule.weights, &vals);
        let (c_nn, info) = fit_nonnegative(&basis, &rule.points, &rule.weights, &vals);
        let dense_min = check_dirs
            .iter()
            .map(|d| basis.eval(&c_nn, *d))
            .fold(f64::INFINITY, f64::min);
        worst_min = worst_min.min(dense_min.min(info.min_value));
        // LS is optimal: NNLS can only cost residual (to rounding).
        ok &= info.converged && info.rms_residual >= rms_ls * (1.0 - 1e-9);
        ok &= c_nn.iter().all(|x| *x >= 0.0);
        notes.push(format!(
            "{name}: LS rms {rms_ls:.4} min {min_ls:.4} -> NNLS rms {:.4} min {:.4}",
            info.rms_residual, info.min_value
        ));
    }
    CaseResult::new(
        "policy/nnls",
        1.0,
        1.0,
        f64::INFINITY,
        -worst_min,
        0.0,
        ok,
        format!("sharp lobe exp(12(d.a-1)); {}", notes.join("; ")),
    )
}

/// SH deringing: the mildest Hanning and Lanczos windows making SH3 / SH9 of a 30° and
/// a 90° cap non-negative on 4000 directions; min before/after and the RMS cost.
pub fn dering_policy() -> CaseResult {
    let dirs = sg_axes(4000);
    let mut notes = Vec::new();
    let mut worst_after: f64 = f64::INFINITY;
    let mut ok = true;
    for (order, deg) in [(3, 30.0f64), (9, 30.0), (3, 90.0), (9, 90.0)] {
        let c = cap_sh_closed_form(order, deg.to_radians());
        let before = dering::min_reconstruction(&c, order, &dirs);
        ok &= before < 0.0;
        for kind in [WindowKind::Hanning, WindowKind::Lanczos] {
            match dering::nonnegative_window(&c, order, kind, &dirs) {
                Some((w, _)) => {
                    let mut cw = c.clone();
                    dering::dering_sh(&mut cw, order, w);
                    let after = dering::min_reconstruction(&cw, order, &dirs);
                    let rms = dering::window_rms_change(&c, order, w);
                    worst_after = worst_after.min(after);
                    notes.push(format!(
                        "{deg} deg cap sh{order} {kind:?} w={:.3}: min {before:.4} -> {after:.2e}, rms cost {rms:.4}",
                        w.width()
                    ));
                }
                None => ok = false,
            }
        }
    }
    CaseResult::new(
        "policy/dering",
        1.0,
        1.0,
        1.0,
        -worst_after,
        0.0,
        ok,
        notes.join("; "),
    )
}

fn cross_rbf_from_sh9() -> CaseResult {
    cross_case("ad-rbf", "sh9")
}
fn cross_sh9_from_rbf() -> CaseResult {
    cross_case("sh9", "ad-rbf")
}
fn cross_rgb_from_sh9() -> CaseResult {
    cross_case("ad-rgb", "sh9")
}

/// Every case, in report order, as a function pointer (tests time and run them one by
/// one).
pub const CASES: &[fn() -> CaseResult] = &[
    sg_sharp,
    cross_rbf_from_sh9,
    cross_sh9_from_rbf,
    cross_rgb_from_sh9,
    rank_deficient_flat_sg,
    rank_deficient_duplicate,
    rgb_derivative_scaling,
    sun_on_sky,
    bright_texel,
    all_zero,
    constant,
    sh3_ringing,
    tiny_values,
    above_f16_max,
    non_finite_input,
    special_geometry,
    unnormalised_directions,
    f32_vs_f64,
    large_sum,
    thread_determinism,
    nnls_policy,
    dering_policy,
];

/// Runs every case of [`CASES`] in order.
pub fn run_battery() -> Vec<CaseResult> {
    CASES.iter().map(|f| f()).collect()
}
