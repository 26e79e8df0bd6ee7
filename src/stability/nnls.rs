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
use crate::linalg::{Mat, SymSolver};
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

#[cfg(test)]
mod tests {
    use super::*;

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
