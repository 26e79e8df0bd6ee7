//! Real spherical harmonics: orthonormal, Condon–Shortley phase, index `k = l*l + l + m`.
//!
//! "Order n" means bands `0..n`, `n²` coefficients (SH2 = 4, SH3 = 9, ..., SH9 = 81).
//! Directions are unit vectors; nothing here needs an "up" axis (the polar axis of the
//! recurrence is z, as in every reference).
//!
//! [`eval`] uses the fully normalised associated-Legendre recurrence (stable to high
//! order: every intermediate is O(1)); [`eval_reference`] is an independent slow path
//! (explicit Legendre polynomial coefficients, differentiated `m` times, factorial
//! normalisation, trigonometric azimuth) used only to test it.

use std::f64::consts::PI;

/// Largest order [`eval`] is tested for (bands 0..=29). Higher orders work but are not
/// checked against the reference.
pub const MAX_TESTED_ORDER: usize = 30;

/// Number of coefficients of SH order `order` (`order²`).
pub const fn len(order: usize) -> usize {
    order * order
}

/// Flat index of band `l`, degree `m` (`-l <= m <= l`).
pub const fn index(l: usize, m: i64) -> usize {
    (l as i64 * l as i64 + l as i64 + m) as usize
}

/// Band `l` and degree `m` of flat index `k`.
pub fn band_of(k: usize) -> (usize, i64) {
    let l = (k as f64).sqrt() as usize;
    // Guard the float square root against rounding near perfect squares.
    let l = if (l + 1) * (l + 1) <= k {
        l + 1
    } else if l * l > k {
        l - 1
    } else {
        l
    };
    (l, k as i64 - (l * l + l) as i64)
}

/// Order whose coefficient count is `n`, if `n` is a perfect square ≥ 1.
pub fn order_of_len(n: usize) -> Option<usize> {
    let o = (n as f64).sqrt().round() as usize;
    (o >= 1 && o * o == n).then_some(o)
}

/// Evaluates the `order²` real SH at unit direction `d` into `out[..order²]`.
///
/// Precondition: `d` has unit length (not checked; the result is then the polynomial
/// extension) and `out.len() >= order²`.
pub fn eval(order: usize, d: [f64; 3], out: &mut [f64]) {
    if order == 0 {
        return;
    }
    let [x, y, z] = d;
    // N_l^m = K_l^m * Q_l^m(z): the normalised Legendre factor without sin^m θ, which
    // is carried by Re/Im((x + iy)^m) instead.
    // N_0^0 = 1/sqrt(4π).
    let mut nmm = 0.5 / PI.sqrt();
    // (c, s) = Re, Im of (x + i y)^m.
    let (mut c, mut s) = (1.0f64, 0.0f64);
    for m in 0..order {
        if m > 0 {
            // N_m^m = -sqrt((2m+1)/(2m)) N_{m-1}^{m-1}  (CS phase in the sign).
            nmm *= -((2 * m + 1) as f64 / (2 * m) as f64).sqrt();
            let c2 = c * x - s * y;
            s = c * y + s * x;
            c = c2;
        }
        let mf = m as f64;
        let scale_c = if m == 0 {
            1.0
        } else {
            std::f64::consts::SQRT_2 * c
        };
        let scale_s = std::f64::consts::SQRT_2 * s;
        let mut put = |l: usize, n: f64| {
            if m == 0 {
                out[index(l, 0)] = n * scale_c;
            } else {
                out[index(l, m as i64)] = n * scale_c;
                out[index(l, -(m as i64))] = n * scale_s;
            }
        };
        put(m, nmm);
        if m + 1 >= order {
            continue;
        }
        // N_{m+1}^m = sqrt(2m+3) z N_m^m.
        let mut n_prev = nmm;
        let mut n_cur = (2.0 * mf + 3.0).sqrt() * z * nmm;
        put(m + 1, n_cur);
        for l in (m + 2)..order {
            let lf = l as f64;
            // a = sqrt((4l²-1)/(l²-m²)), b = sqrt(((l-1)²-m²)/(4(l-1)²-1)).
            let a = ((4.0 * lf * lf - 1.0) / (lf * lf - mf * mf)).sqrt();
            let b = (((lf - 1.0) * (lf - 1.0) - mf * mf) / (4.0 * (lf - 1.0) * (lf - 1.0) - 1.0))
                .sqrt();
            let n_next = a * (z * n_cur - b * n_prev);
            put(l, n_next);
            n_prev = n_cur;
            n_cur = n_next;
        }
    }
}

/// Slow, independent evaluation for tests: Legendre polynomial coefficients from the
/// explicit sum, differentiated `m` times, with factorial normalisation and
/// trigonometric azimuth. Accurate to ~1e-12 up to order ~16.
pub fn eval_reference(order: usize, d: [f64; 3], out: &mut [f64]) {
    let [x, y, z] = d;
    let sin_theta = (x * x + y * y).sqrt();
    let phi = y.atan2(x);
    for l in 0..order {
        // P_l(t) = 2^-l Σ_k (-1)^k C(l,k) C(2l-2k, l) t^(l-2k)
        let mut coef = vec![0.0f64; l + 1];
        for k in 0..=l / 2 {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            coef[l - 2 * k] = sign * binom(l, k) * binom(2 * l - 2 * k, l) / 2f64.powi(l as i32);
        }
        for m in 0..=l {
            // m-th derivative of P_l at z.
            let mut dm = 0.0;
            for (p, &cp) in coef.iter().enumerate().skip(m) {
                dm += cp * falling(p, m) * z.powi((p - m) as i32);
            }
            let cs = if m % 2 == 0 { 1.0 } else { -1.0 };
            let plm = cs * sin_theta.powi(m as i32) * dm;
            let k = ((2 * l + 1) as f64 / (4.0 * PI) * factorial(l - m) / factorial(l + m)).sqrt();
            if m == 0 {
                out[index(l, 0)] = k * plm;
            } else {
                let mf = m as f64;
                out[index(l, m as i64)] = std::f64::consts::SQRT_2 * k * plm * (mf * phi).cos();
                out[index(l, -(m as i64))] = std::f64::consts::SQRT_2 * k * plm * (mf * phi).sin();
            }
        }
    }
}

fn factorial(n: usize) -> f64 {
    (1..=n).map(|i| i as f64).product()
}

fn falling(p: usize, m: usize) -> f64 {
    (0..m).map(|i| (p - i) as f64).product()
}

fn binom(n: usize, k: usize) -> f64 {
    (0..k).map(|i| (n - i) as f64 / (i + 1) as f64).product()
}

/// Â_l: the factor that turns radiance band `l` into irradiance band `l` (convolution
/// with the clamped cosine, Ramamoorthi & Hanrahan 2001):
/// Â_0 = π, Â_1 = 2π/3, Â_l = 0 for odd l > 1, and for even l
/// Â_l = 2π (-1)^(l/2-1) / ((l+2)(l-1)) · l! / (2^l ((l/2)!)²).
pub fn irradiance_factor(l: usize) -> f64 {
    match l {
        0 => PI,
        1 => 2.0 * PI / 3.0,
        l if l % 2 == 1 => 0.0,
        l => {
            let sign = if (l / 2 - 1) % 2 == 0 { 1.0 } else { -1.0 };
            let h = l / 2;
            2.0 * PI * sign / (((l + 2) * (l - 1)) as f64) * factorial(l)
                / (2f64.powi(l as i32) * factorial(h) * factorial(h))
        }
    }
}

/// The matrix `D` (row-major, `order² × order²`, block-diagonal by band) that rotates SH
/// coefficients: if `f'(d) = f(Rᵀ d)` (the function rotated by `R`), then `c' = D c`.
///
/// `r` is a 3×3 orthogonal matrix, row-major, acting on column vectors. Computed exactly
/// (to rounding) as `D_l[m][m'] = ∫ Y_lm(d) Y_lm'(Rᵀ d) dω` with a product rule
/// (Gauss–Legendre in z × uniform in φ) that integrates spherical polynomials of degree
/// `2(order-1)` exactly. An improper `r` (a reflection) works too.
pub fn rotation(order: usize, r: [[f64; 3]; 3]) -> Vec<f64> {
    let n = len(order);
    let mut out = vec![0.0; n * n];
    if order == 0 {
        return out;
    }
    let nz = order + 1;
    let nphi = 2 * order + 2;
    let (zs, wz) = crate::quadrature::gauss_legendre(nz);
    let mut ya = vec![0.0; n];
    let mut yb = vec![0.0; n];
    for (iz, &zm) in zs.iter().enumerate() {
        let z = 2.0 * zm - 1.0;
        let sz = (1.0 - z * z).max(0.0).sqrt();
        for ip in 0..nphi {
            let phi = 2.0 * PI * (ip as f64 + 0.5) / nphi as f64;
            let d = [sz * phi.cos(), sz * phi.sin(), z];
            // Rᵀ d
            let rd = [
                r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2],
                r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
                r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2],
            ];
            eval(order, d, &mut ya);
            eval(order, rd, &mut yb);
            // weight: 2 (z from [0,1]) * wz * 2π/nphi
            let w = 2.0 * wz[iz] * 2.0 * PI / nphi as f64;
            for l in 0..order {
                let lo = l * l;
                let hi = lo + 2 * l + 1;
                for a in lo..hi {
                    for b in lo..hi {
                        out[a * n + b] += w * ya[a] * yb[b];
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Recurrence vs reference: both are exact formulas; residue is rounding, growing
    /// slowly with order.
    const REF_TOL: f64 = 1e-11;

    fn dirs() -> Vec<[f64; 3]> {
        let mut v = vec![
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        for i in 0..50 {
            let t = i as f64 * 0.37 + 0.1;
            let z = (t * 1.3).sin() * 0.999;
            let r = (1.0 - z * z).sqrt();
            v.push([r * (t * 2.1).cos(), r * (t * 2.1).sin(), z]);
        }
        v
    }

    #[test]
    fn closed_forms_band_0_to_2() {
        // Constants as closed forms: Y00 = 1/(2√π), Y1 = √(3/4π), Y2 = √(15/4π) etc.
        let c0 = 0.5 / PI.sqrt();
        let c1 = (3.0 / (4.0 * PI)).sqrt();
        let c2 = (15.0 / (4.0 * PI)).sqrt();
        let c20 = (5.0 / (16.0 * PI)).sqrt();
        let c22 = (15.0 / (16.0 * PI)).sqrt();
        for d in dirs() {
            let [x, y, z] = d;
            let mut o = [0.0; 9];
            eval(3, d, &mut o);
            let e = [
                c0,
                -c1 * y,
                c1 * z,
                -c1 * x,
                c2 * x * y,
                -c2 * y * z,
                c20 * (3.0 * z * z - 1.0),
                -c2 * x * z,
                c22 * (x * x - y * y),
            ];
            for k in 0..9 {
                assert!((o[k] - e[k]).abs() < 1e-14, "k={k} {} vs {}", o[k], e[k]);
            }
        }
    }

    #[test]
    fn band_3_closed_forms() {
        // Y3-3 = √(35/32π) y(3x²-y²) ... with CS signs; Y30 = √(7/16π) z(5z²-3).
        for d in dirs() {
            let [x, y, z] = d;
            let mut o = [0.0; 16];
            eval(4, d, &mut o);
            let e30 = (7.0 / (16.0 * PI)).sqrt() * z * (5.0 * z * z - 3.0);
            let e3m3 = -(35.0 / (32.0 * PI)).sqrt() * y * (3.0 * x * x - y * y);
            let e33 = -(35.0 / (32.0 * PI)).sqrt() * x * (x * x - 3.0 * y * y);
            let e3m2 = (105.0 / (4.0 * PI)).sqrt() * x * y * z;
            assert!((o[index(3, 0)] - e30).abs() < 1e-14);
            assert!((o[index(3, -3)] - e3m3).abs() < 1e-14);
            assert!((o[index(3, 3)] - e33).abs() < 1e-14);
            assert!((o[index(3, -2)] - e3m2).abs() < 1e-14);
        }
    }

    #[test]
    fn recurrence_matches_reference_to_order_16() {
        let order = 16;
        let mut a = vec![0.0; len(order)];
        let mut b = vec![0.0; len(order)];
        for d in dirs() {
            eval(order, d, &mut a);
            eval_reference(order, d, &mut b);
            for k in 0..len(order) {
                assert!(
                    (a[k] - b[k]).abs() < REF_TOL * (1.0 + b[k].abs()),
                    "k={k} {:?}",
                    d
                );
            }
        }
    }

    #[test]
    fn high_order_stays_finite_and_normalised() {
        // Addition theorem: Σ_m Y_lm(d)² = (2l+1)/(4π) for every d and l.
        let order = 60;
        let mut a = vec![0.0; len(order)];
        for d in dirs() {
            eval(order, d, &mut a);
            for l in 0..order {
                let s: f64 = (l * l..(l + 1) * (l + 1)).map(|k| a[k] * a[k]).sum();
                let e = (2 * l + 1) as f64 / (4.0 * PI);
                assert!((s - e).abs() < 1e-11 * e, "l={l}: {s} vs {e}");
            }
        }
    }

    #[test]
    fn irradiance_factors_match_closed_forms() {
        assert_eq!(irradiance_factor(0), PI);
        assert!((irradiance_factor(1) - 2.0 * PI / 3.0).abs() < 1e-15);
        assert!((irradiance_factor(2) - PI / 4.0).abs() < 1e-15);
        assert_eq!(irradiance_factor(3), 0.0);
        assert!((irradiance_factor(4) + PI / 24.0).abs() < 1e-15);
        // l = 6: π/64 from the published table (R&H 2001: Â_6 = π/64).
        assert!((irradiance_factor(6) - PI / 64.0).abs() < 1e-15);
    }

    #[test]
    fn rotation_matches_direct_evaluation() {
        let order = 6;
        let n = len(order);
        // rotation about an oblique axis by 0.7 rad, and z-up -> y-up, and a mirror.
        let (s, c) = 0.7f64.sin_cos();
        let a = [1.0 / 3f64.sqrt(); 3];
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let cross = match (i, j) {
                    (0, 1) => -a[2],
                    (0, 2) => a[1],
                    (1, 0) => a[2],
                    (1, 2) => -a[0],
                    (2, 0) => -a[1],
                    (2, 1) => a[0],
                    _ => 0.0,
                };
                r[i][j] = c * if i == j { 1.0 } else { 0.0 } + s * cross + (1.0 - c) * a[i] * a[j];
            }
        }
        let mirror = [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for rot in [r, mirror] {
            let dm = rotation(order, rot);
            // f = Y_k for each k; f'(d) = f(Rᵀd) must equal Σ D[:,k] Y(d).
            let mut y = vec![0.0; n];
            let mut yr = vec![0.0; n];
            for d in dirs() {
                let rd = [
                    rot[0][0] * d[0] + rot[1][0] * d[1] + rot[2][0] * d[2],
                    rot[0][1] * d[0] + rot[1][1] * d[1] + rot[2][1] * d[2],
                    rot[0][2] * d[0] + rot[1][2] * d[1] + rot[2][2] * d[2],
                ];
                eval(order, d, &mut y);
                eval(order, rd, &mut yr);
                for k in 0..n {
                    let v: f64 = (0..n).map(|j| dm[j * n + k] * y[j]).sum();
                    assert!((v - yr[k]).abs() < 1e-12, "k={k}");
                }
            }
        }
        // Mirror x negates exactly the k with odd m>0 parity pattern: k = 3, 4, 7 in SH3.
        let dm = rotation(3, mirror);
        for k in 0..9 {
            let expect = if [3, 4, 7].contains(&k) { -1.0 } else { 1.0 };
            assert!((dm[k * 9 + k] - expect).abs() < 1e-13);
        }
    }

    #[test]
    fn band_index_round_trip() {
        for k in 0..400 {
            let (l, m) = band_of(k);
            assert_eq!(index(l, m), k);
            assert!(m.unsigned_abs() as usize <= l);
        }
    }
}
