//! Small dense f64 matrices and the symmetric solves of least-squares projection.
//!
//! [`Mat`] is row-major and owns its data; nalgebra does the factorisations inside this
//! module only (its types stay out of the public API).

use nalgebra::{DMatrix, SymmetricEigen};

/// A dense row-major f64 matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Mat {
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// `rows × cols` values, row-major.
    pub data: Vec<f64>,
}

impl Mat {
    /// All zeros.
    pub fn zeros(rows: usize, cols: usize) -> Mat {
        Mat {
            rows,
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// The identity.
    pub fn identity(n: usize) -> Mat {
        let mut m = Mat::zeros(n, n);
        for i in 0..n {
            m.data[i * n + i] = 1.0;
        }
        m
    }

    /// From nested rows (all of equal length).
    pub fn from_rows(rows: &[Vec<f64>]) -> Mat {
        let cols = rows.first().map_or(0, |r| r.len());
        let mut data = Vec::with_capacity(rows.len() * cols);
        for r in rows {
            assert_eq!(r.len(), cols, "ragged rows");
            data.extend_from_slice(r);
        }
        Mat {
            rows: rows.len(),
            cols,
            data,
        }
    }

    /// Element `(i, j)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// Mutable element `(i, j)`.
    #[inline]
    pub fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.data[i * self.cols + j]
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The transpose.
    pub fn transpose(&self) -> Mat {
        let mut t = Mat::zeros(self.cols, self.rows);
        for i in 0..self.rows {
            for j in 0..self.cols {
                t.data[j * self.rows + i] = self.get(i, j);
            }
        }
        t
    }

    /// `self · o`.
    pub fn mul(&self, o: &Mat) -> Mat {
        assert_eq!(self.cols, o.rows, "shape mismatch");
        let mut r = Mat::zeros(self.rows, o.cols);
        for i in 0..self.rows {
            for k in 0..self.cols {
                let a = self.get(i, k);
                if a == 0.0 {
                    continue;
                }
                for j in 0..o.cols {
                    r.data[i * o.cols + j] += a * o.get(k, j);
                }
            }
        }
        r
    }

    /// `self · v`.
    pub fn mul_vec(&self, v: &[f64]) -> Vec<f64> {
        assert_eq!(self.cols, v.len(), "shape mismatch");
        (0..self.rows)
            .map(|i| self.row(i).iter().zip(v).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// `self − o`.
    pub fn sub(&self, o: &Mat) -> Mat {
        assert_eq!((self.rows, self.cols), (o.rows, o.cols));
        Mat {
            rows: self.rows,
            cols: self.cols,
            data: self.data.iter().zip(&o.data).map(|(a, b)| a - b).collect(),
        }
    }

    /// Frobenius norm.
    pub fn frobenius(&self) -> f64 {
        self.data.iter().map(|x| x * x).sum::<f64>().sqrt()
    }

    /// Largest absolute element.
    pub fn max_abs(&self) -> f64 {
        self.data.iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    fn to_na(&self) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.rows, self.cols, &self.data)
    }

    fn from_na(m: &DMatrix<f64>) -> Mat {
        let mut r = Mat::zeros(m.nrows(), m.ncols());
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                r.data[i * m.ncols() + j] = m[(i, j)];
            }
        }
        r
    }
}

/// Relative eigenvalue threshold below which a Gram matrix is treated as rank
/// deficient: eigenvalues `λ < RANK_TOL · λ_max` are dropped (pseudo-inverse). 1e-10 is
/// far above the ~1e-15 integration error of the Gram entries and far below the
/// smallest eigenvalue of every well-posed basis here (Bézier, κ ≈ 204).
pub const RANK_TOL: f64 = 1e-10;

/// How a system was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolveMethod {
    /// Cholesky factorisation (full rank).
    Cholesky,
    /// Eigen-decomposition pseudo-inverse with the [`RANK_TOL`] cut (rank deficient).
    PseudoInverse,
}

/// What a solve reports.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SolveInfo {
    /// 2-norm condition number `λ_max/λ_min` of the symmetric matrix (∞ if singular).
    pub condition: f64,
    /// Numerical rank (eigenvalues above the cut).
    pub rank: usize,
    /// Method used.
    pub method: SolveMethod,
}

/// A factorised symmetric positive semi-definite matrix (a Gram matrix), ready to solve
/// `G x = b` in the least-squares, minimum-norm sense.
#[derive(Debug, Clone)]
pub struct SymSolver {
    inv: Mat,
    info: SolveInfo,
}

impl SymSolver {
    /// Factorises `g` (symmetric; only its symmetric part is used).
    pub fn new(g: &Mat) -> SymSolver {
        assert_eq!(g.rows, g.cols, "Gram matrix must be square");
        let n = g.rows;
        let mut sym = g.to_na();
        let t = sym.transpose();
        sym = (sym + t) * 0.5;
        let eig = SymmetricEigen::new(sym.clone());
        let lmax = eig.eigenvalues.iter().fold(0.0f64, |m, &x| m.max(x));
        let lmin = eig.eigenvalues.iter().fold(f64::INFINITY, |m, &x| m.min(x));
        let cut = RANK_TOL * lmax;
        let rank = eig.eigenvalues.iter().filter(|&&x| x > cut).count();
        let condition = if lmin > 0.0 {
            lmax / lmin
        } else {
            f64::INFINITY
        };
        if rank == n {
            if let Some(ch) = sym.clone().cholesky() {
                let inv = ch.inverse();
                return SymSolver {
                    inv: Mat::from_na(&inv),
                    info: SolveInfo {
                        condition,
                        rank,
                        method: SolveMethod::Cholesky,
                    },
                };
            }
        }
        // Pseudo-inverse: V diag(1/λ for λ > cut) Vᵀ.
        let v = &eig.eigenvectors;
        let mut inv = DMatrix::<f64>::zeros(n, n);
        for (k, &l) in eig.eigenvalues.iter().enumerate() {
            if l > cut {
                let col = v.column(k);
                inv += (col * col.transpose()) / l;
            }
        }
        SymSolver {
            inv: Mat::from_na(&inv),
            info: SolveInfo {
                condition,
                rank,
                method: SolveMethod::PseudoInverse,
            },
        }
    }

    /// The (pseudo-)inverse.
    pub fn inverse(&self) -> &Mat {
        &self.inv
    }

    /// What the factorisation found.
    pub fn info(&self) -> SolveInfo {
        self.info
    }

    /// `G⁺ b` for a right-hand side matrix.
    pub fn solve(&self, b: &Mat) -> Mat {
        self.inv.mul(b)
    }
}

/// 2-norm condition number of a symmetric matrix.
pub fn condition_number(g: &Mat) -> f64 {
    SymSolver::new(g).info().condition
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_reports_condition() {
        let g = Mat::from_rows(&[vec![4.0, 1.0], vec![1.0, 3.0]]);
        let s = SymSolver::new(&g);
        assert_eq!(s.info().method, SolveMethod::Cholesky);
        let x = s.inverse().mul(&g);
        assert!(x.sub(&Mat::identity(2)).max_abs() < 1e-15);
        // eigenvalues (7 ± √5)/2
        let e = (7.0 + 5f64.sqrt()) / (7.0 - 5f64.sqrt());
        assert!((s.info().condition - e).abs() < 1e-13);
    }

    #[test]
    fn rank_deficient_gives_minimum_norm_least_squares() {
        // G = a aᵀ with a = (1, 2): rank 1. G x = G y has min-norm solution
        // (a·y / |a|²) a.
        let g = Mat::from_rows(&[vec![1.0, 2.0], vec![2.0, 4.0]]);
        let s = SymSolver::new(&g);
        assert_eq!(s.info().method, SolveMethod::PseudoInverse);
        assert_eq!(s.info().rank, 1);
        let y = [3.0, -1.0];
        let b = Mat::from_rows(&[
            vec![g.get(0, 0) * y[0] + g.get(0, 1) * y[1]],
            vec![g.get(1, 0) * y[0] + g.get(1, 1) * y[1]],
        ]);
        let x = s.solve(&b);
        let k = (y[0] + 2.0 * y[1]) / 5.0;
        assert!((x.get(0, 0) - k).abs() < 1e-14 && (x.get(1, 0) - 2.0 * k).abs() < 1e-14);
    }
}
