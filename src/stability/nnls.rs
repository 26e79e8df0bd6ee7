//! Non-negative least squares (Lawson & Hanson 1974, algorithm NNLS, in normal-equation
//! form): minimise `Σₖ wₖ (vₖ − Σᵢ cᵢ wᵢ(dₖ))²` subject to `cᵢ ≥ 0`.
//!
//! Meaningful for bases whose weights are non-negative everywhere (Ambient Cube,
//! `ad-linear`, `ad-cos2`, `ad-rbf`, SG): then `c ≥ 0` makes the reconstruction
//! non-negative at every direction, not only at the samples. For SH, non-negative
//! coefficients do not imply a non-negative signal (use [`super::dering`] instead).
//!
//! The cost of the constraint is reported: [`NnlsInfo::rms_residual`] is directly
//! comparable with the plain least-squares residual of the same samples.

use crate::basis::{Basis, Sparse};
use crate::encoding::{ColorSpace, Encoding};
use crate::error::{Error, Result};
use crate::linalg::{Mat, SymSolver};
use rayon::prelude::*;
use serde::Serialize;

/// What the NNLS solve did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NnlsInfo {
    /// Outer iterations (coefficients freed).
    pub iterations: usize,
    /// Coefficients strictly positive in the answer (the passive set).
    pub active: usize,
    /// True when the Karush–Kuhn–Tucker conditions hold to the tolerance (every
    /// zero coefficient has a non-positive gradient); false only when the iteration
    /// cap `3n` was hit.
    pub converged: bool,
    /// `√(Σ wₖ rₖ² / Σ wₖ)`, the weighted RMS residual at the samples.
    pub rms_residual: f64,
    /// Smallest reconstructed value at the samples.
    pub min_value: f64,
}

/// Lawson–Hanson NNLS on the normal equations: minimises `½xᵀGx − hᵀx` over `x ≥ 0`
/// for a symmetric positive semi-definite `G` (`n × n`) and `h` (length `n`).
/// Returns the solution, the outer iteration count and whether it converged.
pub fn nnls_normal(g: &Mat, h: &[f64]) -> (Vec<f64>, usize, bool) {
    let n = h.len();
    assert_eq!((g.rows, g.cols), (n, n), "shape mismatch");
    let scale = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut x = vec![0.0; n];
    if scale == 0.0 {
        return (x, 0, true);
    }
    // Gradient threshold: far above the rounding of h − Gx (~n ε |h|), far below any
    // gradient that would change the fit.
    let tol = 1e-12 * scale * n as f64;
    let mut passive = vec![false; n];
    let max_iter = 3 * n;
    let mut iterations = 0;
    loop {
        let grad: Vec<f64> = (0..n)
            .map(|i| h[i] - (0..n).map(|j| g.get(i, j) * x[j]).sum::<f64>())
            .collect();
        let pick = (0..n)
            .filter(|&j| !passive[j])
            .max_by(|&a, &b| grad[a].total_cmp(&grad[b]));
        let t = match pick {
            Some(t) if grad[t] > tol => t,
            _ => return (x, iterations, true),
        };
        if iterations == max_iter {
            return (x, iterations, false);
        }
        iterations += 1;
        passive[t] = true;
        loop {
            let z = solve_passive(g, h, &passive);
            if (0..n).all(|j| !passive[j] || z[j] > 0.0) {
                x = z;
                break;
            }
            // Step from x towards z until the first passive coefficient reaches 0.
            let mut alpha = 1.0f64;
            for j in 0..n {
                if passive[j] && z[j] <= 0.0 {
                    let d = x[j] - z[j];
                    if d > 0.0 {
                        alpha = alpha.min(x[j] / d);
                    } else {
                        alpha = 0.0;
                    }
                }
            }
            for j in 0..n {
                x[j] += alpha * (z[j] - x[j]);
                if passive[j] && x[j] <= 1e-15 * scale {
                    x[j] = 0.0;
                    passive[j] = false;
                }
            }
            if !passive.iter().any(|&p| p) {
                break;
            }
        }
    }
}

/// The unconstrained least-squares solution on the passive set (zero elsewhere).
fn solve_passive(g: &Mat, h: &[f64], passive: &[bool]) -> Vec<f64> {
    let idx: Vec<usize> = (0..h.len()).filter(|&j| passive[j]).collect();
    let mut sub = Mat::zeros(idx.len(), idx.len());
    for (a, &i) in idx.iter().enumerate() {
        for (b, &j) in idx.iter().enumerate() {
            *sub.at(a, b) = g.get(i, j);
        }
    }
    let hs: Vec<f64> = idx.iter().map(|&i| h[i]).collect();
    let zs = SymSolver::new(&sub).inverse().mul_vec(&hs);
    let mut z = vec![0.0; h.len()];
    for (a, &i) in idx.iter().enumerate() {
        z[i] = zs[a];
    }
    z
}

/// Weighted sample Gram matrix `Σ wₖ φ(dₖ)φ(dₖ)ᵀ` and right-hand side `Σ wₖ vₖ φ(dₖ)`.
pub(crate) fn sample_normal_equations(
    basis: &Basis,
    dirs: &[[f64; 3]],
    weights: &[f64],
    values: &[f64],
) -> (Mat, Vec<f64>) {
    let n = basis.len();
    let mut g = Mat::zeros(n, n);
    let mut h = vec![0.0; n];
    let mut s = Sparse::default();
    for ((d, &w), &v) in dirs.iter().zip(weights).zip(values) {
        basis.eval_sparse(*d, &mut s);
        for (&i, &wi) in s.idx.iter().zip(&s.w) {
            h[i] += w * wi * v;
            for (&j, &wj) in s.idx.iter().zip(&s.w) {
                *g.at(i, j) += w * wi * wj;
            }
        }
    }
    (g, h)
}

/// Weighted RMS residual and minimum reconstruction of `coeffs` at the samples.
pub fn sample_residual(
    basis: &Basis,
    coeffs: &[f64],
    dirs: &[[f64; 3]],
    weights: &[f64],
    values: &[f64],
) -> (f64, f64) {
    let (mut num, mut den, mut min) = (0.0, 0.0, f64::INFINITY);
    for ((d, &w), &v) in dirs.iter().zip(weights).zip(values) {
        let f = basis.eval(coeffs, *d);
        num += w * (v - f) * (v - f);
        den += w;
        min = min.min(f);
    }
    ((num / den).sqrt(), min)
}

/// Non-negative least-squares fit of weighted samples (`weights` are solid angles for
/// a quadrature-like sample set; all slices of equal length, directions unit).
pub fn fit_nonnegative(
    basis: &Basis,
    dirs: &[[f64; 3]],
    weights: &[f64],
    values: &[f64],
) -> (Vec<f64>, NnlsInfo) {
    let (g, h) = sample_normal_equations(basis, dirs, weights, values);
    let (c, iterations, converged) = nnls_normal(&g, &h);
    let (rms_residual, min_value) = sample_residual(basis, &c, dirs, weights, values);
    let info = NnlsInfo {
        iterations,
        active: c.iter().filter(|&&x| x > 0.0).count(),
        converged,
        rms_residual,
        min_value,
    };
    (c, info)
}

/// Whether every weight of `basis` is ≥ 0 at every direction, so `c ≥ 0` gives a
/// function that is non-negative everywhere ([`crate::basis::Kind::nonnegative_weights`]).
pub fn has_nonnegative_weights(basis: &Basis) -> bool {
    basis.kind().nonnegative_weights()
}

/// Whether [`nonnegative_fit`] accepts `enc`: RGB over a basis with non-negative
/// weights.
pub fn supports_nonnegative(enc: &Encoding) -> bool {
    enc.space() == ColorSpace::Rgb && (0..3).all(|c| has_nonnegative_weights(enc.channel(c)))
}

/// Replaces each probe's least-squares coefficients (`coeffs`, probe-major, in `enc`)
/// by the non-negative least-squares fit of the same function over the whole sphere:
/// per probe and colour channel `argmin_{c ≥ 0} ∫ (f − Σ cᵢ wᵢ)² dω`. Since the
/// least-squares residual is orthogonal to the basis, that is
/// `argmin_{c ≥ 0} (c − c_ls)ᵀ G (c − c_ls)`, solved by [`nnls_normal`] with the exact
/// Gram matrix `G` and `h = G c_ls`, in f64. Each probe is independent (the same bytes
/// at any thread count). Returns how many coefficients the constraint moved to 0.
///
/// An error for an encoding [`supports_nonnegative`] rejects (SH, YCoCg, `ad-rgb`),
/// or when a solve hits its iteration cap.
pub fn nonnegative_fit(enc: &Encoding, coeffs: &mut [f32]) -> Result<u64> {
    if !supports_nonnegative(enc) {
        return Err(Error::Unsupported(format!(
            "a non-negative fit of {}: it needs RGB over a basis whose weights are \
             non-negative everywhere (ambient-cube, ad-linear, ad-cos2, ad-rbf, sgN)",
            enc.name()
        )));
    }
    let cpp = enc.coeffs_per_probe();
    let grams: Vec<std::sync::Arc<Mat>> = (0..3)
        .map(|c| crate::projection::gram(enc.channel(c)))
        .collect();
    let zeroed: Result<Vec<u64>> = coeffs
        .par_chunks_mut(cpp)
        .enumerate()
        .map(|(p, probe)| {
            let mut zeroed = 0;
            for (c, g) in grams.iter().enumerate() {
                let n = enc.channel(c).len();
                let ls: Vec<f64> = (0..n).map(|i| f64::from(probe[enc.offset(c, i)])).collect();
                if ls.iter().all(|&v| v >= 0.0) {
                    continue; // already the constrained optimum
                }
                let h = g.mul_vec(&ls);
                let (x, _, converged) = nnls_normal(g, &h);
                if !converged {
                    return Err(Error::Numeric(format!(
                        "non-negative fit of probe {p}, channel {c}: no convergence in {} \
                         iterations",
                        3 * n
                    )));
                }
                for (i, v) in x.iter().enumerate() {
                    zeroed += u64::from(*v == 0.0 && ls[i] != 0.0);
                    probe[enc.offset(c, i)] = *v as f32;
                }
            }
            Ok(zeroed)
        })
        .collect();
    Ok(zeroed?.iter().sum())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nonnegative_fit_meets_the_optimality_conditions() {
        // The Karush–Kuhn–Tucker conditions of min (c − c_ls)ᵀG(c − c_ls), c ≥ 0 are
        // necessary and sufficient (a convex problem): c ≥ 0, the gradient
        // G(c − c_ls) is ≥ 0 where c = 0 and = 0 where c > 0. Checked here from G
        // alone, independently of the solver.
        let sh3 = Encoding::from_name("sh3").unwrap();
        for name in ["ad-rbf", "ambient-cube", "sg12", "ad-linear"] {
            let enc = Encoding::from_name(name).unwrap();
            let conv = crate::encoding::Converter::new(&sh3, &enc);
            // A bright lobe along +z plus a dim ambient: SH3 ringing makes some
            // least-squares lobes negative.
            let mut src = vec![0f32; 27];
            for c in 0..3 {
                src[sh3.offset(c, 0)] = 1.0;
                src[sh3.offset(c, 2)] = 1.6;
                src[sh3.offset(c, 6)] = 0.9;
            }
            let mut c = vec![0f32; enc.coeffs_per_probe()];
            conv.apply_many_f32(&src, &mut c);
            let ls = c.clone();
            assert!(
                ls.iter().any(|&v| v < 0.0),
                "{name}: no negative lobe to fix"
            );
            let zeroed = nonnegative_fit(&enc, &mut c).unwrap();
            assert!(zeroed > 0, "{name}");
            // f32 storage of the answer: gradients to a tolerance of its rounding.
            const KKT_TOL: f64 = 1e-5;
            for ch in 0..3 {
                let g = crate::projection::gram(enc.channel(ch));
                let n = enc.channel(ch).len();
                let d: Vec<f64> = (0..n)
                    .map(|i| f64::from(c[enc.offset(ch, i)]) - f64::from(ls[enc.offset(ch, i)]))
                    .collect();
                let grad = g.mul_vec(&d);
                for i in 0..n {
                    let v = c[enc.offset(ch, i)];
                    assert!(v >= 0.0, "{name} {i}");
                    if v == 0.0 {
                        assert!(grad[i] >= -KKT_TOL, "{name} {i}: {}", grad[i]);
                    } else {
                        assert!(grad[i].abs() <= KKT_TOL, "{name} {i}: {}", grad[i]);
                    }
                }
            }
        }
        // A fit that is already non-negative stays bit for bit.
        let enc = Encoding::from_name("ad-rbf").unwrap();
        let mut c = vec![0.25f32; enc.coeffs_per_probe()];
        assert_eq!(nonnegative_fit(&enc, &mut c).unwrap(), 0);
        assert!(c.iter().all(|&v| v == 0.25));
        for bad in ["sh3", "ad-ycocg", "ad-rgb"] {
            let e = Encoding::from_name(bad).unwrap();
            let mut c = vec![0f32; e.coeffs_per_probe()];
            assert!(nonnegative_fit(&e, &mut c).is_err(), "{bad}");
        }
    }

    #[test]
    fn two_variable_closed_form() {
        // min |A x − b|² with A = I, b = (1, −2): answer (1, 0) by inspection.
        let g = Mat::identity(2);
        let (x, _, ok) = nnls_normal(&g, &[1.0, -2.0]);
        assert!(ok);
        assert_eq!(x, vec![1.0, 0.0]);
        // Coupled: G = [[2,1],[1,2]], h = (1, 3): unconstrained (−1/3, 5/3) → x0 = 0,
        // x1 = h1/G11 = 1.5.
        let g = Mat::from_rows(&[vec![2.0, 1.0], vec![1.0, 2.0]]);
        let (x, _, ok) = nnls_normal(&g, &[1.0, 3.0]);
        assert!(ok && x[0] == 0.0 && (x[1] - 1.5).abs() < 1e-15, "{x:?}");
    }
}
