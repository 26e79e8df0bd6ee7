//! Exact least-squares projection and cross-projection between any two bases.
//!
//! For a basis with weights `w`, the least-squares coefficients of a signal `f` are
//! `c = G⁻¹ b` with `G = ∫ w wᵀ dω` and `b = ∫ w f dω`. Cross-projection from basis P
//! to basis Q is the matrix `C = G_Q⁻¹ ∫ w_Q w_Pᵀ dω` (`n_Q × n_P`). All integrals are
//! computed in f64 with [`SphereRule`]s whose cells follow the kinks of both bases, so
//! they are exact to ~1e-15 (never sampled). Solves go through [`SymSolver`]: Cholesky
//! when the Gram matrix has full numerical rank, else the minimum-norm pseudo-inverse
//! (threshold [`crate::linalg::RANK_TOL`]), with the condition number reported.
//! Matrices are cached per basis pair; building one takes milliseconds.

use crate::basis::{Basis, Kind, Sparse};
use crate::linalg::{Mat, SolveInfo, SymSolver};
use crate::quadrature::{RuleSpec, SphereRule};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Integration resolution. `Standard` is what every cached matrix uses; `Fine` is an
/// independent, finer rule (more Gauss points and one more subdivision level) used to
/// prove the standard one converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Resolution {
    /// 12 × 12 Gauss points per cell, one midpoint subdivision.
    Standard,
    /// 16 × 16 Gauss points per cell, two midpoint subdivisions.
    Fine,
}

/// The sphere rule for integrands built from `a` and `b`.
pub fn rule_for(a: &Basis, b: &Basis, res: Resolution) -> Arc<SphereRule> {
    let (order, subdiv) = match res {
        Resolution::Standard => (12, 1),
        Resolution::Fine => (16, 2),
    };
    SphereRule::cached(rule_spec(a, b, order, subdiv))
}

/// The rule spec for integrands built from `a` and `b`, starting from `order` Gauss
/// points per cell direction and `subdiv` subdivisions, raised as the bases need: both
/// bases' kinks are cuts; high SH orders get more points; sharp Gaussians smaller cells.
pub fn rule_spec(a: &Basis, b: &Basis, mut order: usize, mut subdiv: usize) -> RuleSpec {
    // High SH orders are polynomials of degree up to 2(o − 1) in the products: more
    // Gauss points per cell beyond degree 8.
    let sh_order = [a, b]
        .iter()
        .filter_map(|x| match x.kind() {
            Kind::Sh(o) => Some(*o),
            _ => None,
        })
        .max()
        .unwrap_or(0);
    order += (2 * sh_order.saturating_sub(1)).saturating_sub(8);
    // Sharp spherical Gaussians (lobe width ~ 1/√λ rad) need cells smaller than the
    // lobe: add levels until a cell edge (~1.1 rad / 2^s) is below ~2/√λ.
    let lambda = [a, b]
        .iter()
        .filter_map(|x| match x.kind() {
            Kind::Sg { lambda, .. } => Some(*lambda),
            _ => None,
        })
        .fold(0.0f64, f64::max);
    if lambda > 0.0 {
        let need = (0.55 * lambda.sqrt()).log2().ceil().max(0.0) as usize;
        subdiv += need;
    }
    RuleSpec {
        kinks: a.kinks().union(b.kinks()).into(),
        order,
        subdiv,
    }
}

/// Points per parallel chunk; fixed so sums are identical for any thread count.
const CHUNK: usize = 2048;

/// `∫ w_a w_bᵀ dω` (`n_a × n_b`), summed over a fixed chunking in a fixed order.
pub fn inner_products(a: &Basis, b: &Basis, res: Resolution) -> Mat {
    let rule = rule_for(a, b, res);
    let (na, nb) = (a.len(), b.len());
    let partial: Vec<Vec<f64>> = rule
        .points
        .par_chunks(CHUNK)
        .zip(rule.weights.par_chunks(CHUNK))
        .map(|(pts, ws)| {
            let mut acc = vec![0.0; na * nb];
            let (mut sa, mut sb) = (Sparse::default(), Sparse::default());
            for (p, &w) in pts.iter().zip(ws) {
                a.eval_sparse(*p, &mut sa);
                b.eval_sparse(*p, &mut sb);
                for (&i, &wa) in sa.idx.iter().zip(&sa.w) {
                    let f = w * wa;
                    let row = &mut acc[i * nb..(i + 1) * nb];
                    for (&j, &wb) in sb.idx.iter().zip(&sb.w) {
                        row[j] += f * wb;
                    }
                }
            }
            acc
        })
        .collect();
    let mut m = Mat::zeros(na, nb);
    for p in partial {
        for (x, y) in m.data.iter_mut().zip(p) {
            *x += y;
        }
    }
    m
}

/// A cached cross-projection.
#[derive(Debug, Clone)]
pub struct CrossProjection {
    /// `n_to × n_from` matrix: `c_to = matrix · c_from`.
    pub matrix: Mat,
    /// The solve of the target Gram matrix.
    pub info: SolveInfo,
}

type Cache<T> = OnceLock<Mutex<HashMap<(String, String), Arc<T>>>>;

fn cached<T>(cache: &'static Cache<T>, key: (String, String), make: impl FnOnce() -> T) -> Arc<T> {
    let c = cache.get_or_init(Default::default);
    if let Some(v) = c.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        return v.clone();
    }
    let v = Arc::new(make());
    c.lock()
        .unwrap_or_else(|e| e.into_inner())
        .entry(key)
        .or_insert(v)
        .clone()
}

/// The Gram matrix `∫ w wᵀ dω` of `b` (cached).
pub fn gram(b: &Basis) -> Arc<Mat> {
    static C: Cache<Mat> = OnceLock::new();
    cached(&C, (b.name().into(), String::new()), || {
        let mut g = inner_products(b, b, Resolution::Standard);
        symmetrize(&mut g);
        g
    })
}

fn symmetrize(g: &mut Mat) {
    for i in 0..g.rows {
        for j in 0..i {
            let v = 0.5 * (g.get(i, j) + g.get(j, i));
            *g.at(i, j) = v;
            *g.at(j, i) = v;
        }
    }
}

/// The factorised Gram matrix of `b` (cached).
pub fn solver(b: &Basis) -> Arc<SymSolver> {
    static C: Cache<SymSolver> = OnceLock::new();
    cached(&C, (b.name().into(), String::new()), || {
        SymSolver::new(&gram(b))
    })
}

/// The cross-projection from `from` to `to` (cached): `G_to⁺ ∫ w_to w_fromᵀ dω`.
pub fn cross_projection(to: &Basis, from: &Basis) -> Arc<CrossProjection> {
    static C: Cache<CrossProjection> = OnceLock::new();
    cached(&C, (to.name().into(), from.name().into()), || {
        let s = solver(to);
        let b = inner_products(to, from, Resolution::Standard);
        CrossProjection {
            matrix: s.solve(&b),
            info: s.info(),
        }
    })
}

/// Coefficients from a right-hand side `b = ∫ w f dω` (length `basis.len()`).
pub fn solve_rhs(basis: &Basis, b: &[f64]) -> (Vec<f64>, SolveInfo) {
    let s = solver(basis);
    (s.inverse().mul_vec(b), s.info())
}

/// Least-squares projection of a function of direction onto `basis`. `f` is integrated
/// with the basis's own rule, so it should be smooth on that rule's cells (any
/// polynomial, SH, or a function of another basis with the same kinks); for other
/// signals integrate `b` yourself and call [`solve_rhs`].
pub fn project_fn(basis: &Basis, f: impl Fn([f64; 3]) -> f64 + Sync) -> (Vec<f64>, SolveInfo) {
    let rule = rule_for(basis, basis, Resolution::Standard);
    let n = basis.len();
    let partial: Vec<Vec<f64>> = rule
        .points
        .par_chunks(CHUNK)
        .zip(rule.weights.par_chunks(CHUNK))
        .map(|(pts, ws)| {
            let mut acc = vec![0.0; n];
            let mut s = Sparse::default();
            for (p, &w) in pts.iter().zip(ws) {
                let v = w * f(*p);
                basis.eval_sparse(*p, &mut s);
                for (&i, &wi) in s.idx.iter().zip(&s.w) {
                    acc[i] += v * wi;
                }
            }
            acc
        })
        .collect();
    let mut b = vec![0.0; n];
    for p in partial {
        for (x, y) in b.iter_mut().zip(p) {
            *x += y;
        }
    }
    solve_rhs(basis, &b)
}

/// Least-squares fit to weighted samples: minimises `Σ wₖ (f(dₖ) − Σ cᵢ wᵢ(dₖ))²`
/// (the weights are solid angles for a quadrature-like sample set). Uses the sample
/// Gram matrix, so it is exact for the samples given, not for the sphere.
pub fn project_samples(
    basis: &Basis,
    dirs: &[[f64; 3]],
    weights: &[f64],
    values: &[f64],
) -> (Vec<f64>, SolveInfo) {
    let n = basis.len();
    let mut g = Mat::zeros(n, n);
    let mut b = vec![0.0; n];
    let mut s = Sparse::default();
    for ((d, &w), &v) in dirs.iter().zip(weights).zip(values) {
        basis.eval_sparse(*d, &mut s);
        for (&i, &wi) in s.idx.iter().zip(&s.w) {
            b[i] += w * wi * v;
            for (&j, &wj) in s.idx.iter().zip(&s.w) {
                *g.at(i, j) += w * wi * wj;
            }
        }
    }
    let solver = SymSolver::new(&g);
    (solver.inverse().mul_vec(&b), solver.info())
}
