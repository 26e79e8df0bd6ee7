//! Small numeric helpers private to the environment-map module: Gauss–Legendre nodes on
//! [−1, 1] and an adaptive 1-D Gauss–Legendre integrator (compensated sums: `crate::quadrature::Neumaier`).

/// Gauss–Legendre nodes (ascending) and weights on [−1, 1] for `n` ≥ 1 points:
/// [`crate::quadrature::gauss_legendre`] mapped from [0, 1].
pub(crate) fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let (x, w) = crate::quadrature::gauss_legendre(n.max(1));
    (
        x.iter().map(|&t| 2.0 * t - 1.0).collect(),
        w.iter().map(|&t| 2.0 * t).collect(),
    )
}

/// A fixed Gauss–Legendre rule used by [`adaptive`].
pub(crate) struct Gl {
    x: Vec<f64>,
    w: Vec<f64>,
}

impl Gl {
    pub(crate) fn new(n: usize) -> Self {
        let (x, w) = gauss_legendre(n);
        Gl { x, w }
    }

    /// ∫_a^b f by this rule.
    pub(crate) fn integrate(&self, a: f64, b: f64, f: &mut impl FnMut(f64) -> f64) -> f64 {
        let h = 0.5 * (b - a);
        let m = 0.5 * (a + b);
        let mut s = 0.0;
        for (x, w) in self.x.iter().zip(&self.w) {
            s += w * f(m + h * x);
        }
        s * h
    }
}

/// Relative agreement at which a panel is accepted whatever `tol` asks: below this the
/// difference is rounding, and insisting would bisect without end.
const ROUNDING_FLOOR: f64 = 1e-14;

/// ∫_a^b f by recursive bisection: a panel is accepted when the rule on it and on its
/// two halves agree to `tol` (absolute, split evenly between halves) or to
/// [`ROUNDING_FLOOR`] relative, or at `depth` 0.
pub(crate) fn adaptive(
    gl: &Gl,
    a: f64,
    b: f64,
    tol: f64,
    depth: u32,
    f: &mut impl FnMut(f64) -> f64,
) -> f64 {
    let whole = gl.integrate(a, b, f);
    adaptive_rec(gl, a, b, whole, tol, depth, f)
}

fn adaptive_rec(
    gl: &Gl,
    a: f64,
    b: f64,
    whole: f64,
    tol: f64,
    depth: u32,
    f: &mut impl FnMut(f64) -> f64,
) -> f64 {
    let m = 0.5 * (a + b);
    let left = gl.integrate(a, m, f);
    let right = gl.integrate(m, b, f);
    let halves = left + right;
    let diff = (halves - whole).abs();
    if depth == 0 || diff <= tol || diff <= ROUNDING_FLOOR * halves.abs() {
        return halves;
    }
    adaptive_rec(gl, a, m, left, 0.5 * tol, depth - 1, f)
        + adaptive_rec(gl, m, b, right, 0.5 * tol, depth - 1, f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Node/weight accuracy of the Newton iteration, relative to the integrals' size.
    const GL_TOL: f64 = 1e-14;

    #[test]
    fn gauss_legendre_is_exact_for_degree_2n_minus_1() {
        for n in 1..=20 {
            let (x, w) = gauss_legendre(n);
            for deg in 0..2 * n {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!(
                    (q - exact).abs() < GL_TOL,
                    "n={n} deg={deg}: {q} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn neumaier_recovers_cancelled_terms() {
        let mut s = crate::quadrature::Neumaier::default();
        for x in [1.0, 1e100, 1.0, -1e100] {
            s.add(x);
        }
        assert_eq!(s.sum(), 2.0);
    }

    #[test]
    fn adaptive_handles_a_kink() {
        // ∫_0^1 |x − 1/3| dx = (1/3)²/2 + (2/3)²/2 = 5/18.
        let gl = Gl::new(5);
        let q = adaptive(&gl, 0.0, 1.0, 1e-14, 40, &mut |x| (x - 1.0 / 3.0).abs());
        assert!((q - 5.0 / 18.0).abs() < 1e-13, "{q}");
    }
}
