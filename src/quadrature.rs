//! Numerical integration in f64.
//!
//! [`gauss_legendre`] gives Gauss–Legendre nodes and weights on [0, 1]. Sphere rules for
//! Gram and cross-projection matrices are built on cells where the integrand is smooth
//! (see [`SphereRule`]).

/// Gauss–Legendre rule with `n` nodes on [0, 1]: nodes ascending, weights summing to 1.
/// Exact for polynomials of degree `2n - 1`. Nodes by Newton iteration on `P_n` from
/// Tricomi's initial guess, converged to rounding.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut xs = vec![0.0; n];
    let mut ws = vec![0.0; n];
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        // Initial guess (Tricomi): cos(π (i + 3/4) / (n + 1/2)).
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (p, d) = legendre_and_derivative(n, x);
            dp = d;
            let dx = p / d;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, d) = legendre_and_derivative(n, x);
        dp = if d != 0.0 { d } else { dp };
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        // map [-1,1] -> [0,1]
        xs[i] = (1.0 - x) * 0.5;
        xs[n - 1 - i] = (1.0 + x) * 0.5;
        ws[i] = w * 0.5;
        ws[n - 1 - i] = w * 0.5;
    }
    (xs, ws)
}

fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_legendre_integrates_monomials_exactly() {
        for n in [1, 2, 5, 12, 20, 40] {
            let (x, w) = gauss_legendre(n);
            for p in 0..(2 * n) {
                let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(p as i32)).sum();
                let e = 1.0 / (p as f64 + 1.0);
                assert!((s - e).abs() < 1e-14, "n={n} p={p}: {s} vs {e}");
            }
            // Not exact one degree higher (the rule is Gauss, not better): a check that
            // the test can fail.
            let p = 2 * n;
            let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(p as i32)).sum();
            assert!((s - 1.0 / (p as f64 + 1.0)).abs() > 1e-17);
        }
    }
}
