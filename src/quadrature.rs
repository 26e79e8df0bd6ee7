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

use crate::ico::{self, add, cross, dot, norm, scale, sub};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Which kinks an integrand has (the union of its bases' [`crate::basis::Basis::kinks`]):
/// the cells of exact quadrature must not straddle them. Defined here, beside the rules
/// that follow them, so the quadrature imports nothing from the bases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Kinks {
    /// Non-smooth across the icosahedron edges (face-based bases).
    pub ico_edges: bool,
    /// Non-smooth across the great circles `d·v̂ᵢ = 0` (cos², RBF).
    pub vertex_circles: bool,
    /// Non-smooth across the coordinate planes (Ambient Cube).
    pub coordinate_planes: bool,
    /// Not smooth at the icosahedron vertices (the hybrid Bézier interior term).
    pub vertex_points: bool,
}

impl Kinks {
    /// The union of two kink sets.
    pub fn union(self, o: Kinks) -> Kinks {
        Kinks {
            ico_edges: self.ico_edges | o.ico_edges,
            vertex_circles: self.vertex_circles | o.vertex_circles,
            coordinate_planes: self.coordinate_planes | o.coordinate_planes,
            vertex_points: self.vertex_points | o.vertex_points,
        }
    }
}

/// How a [`SphereRule`] is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct RuleSpec {
    /// Kinks the cells must not straddle.
    pub kinks: KinkKey,
    /// Gauss–Legendre points per direction of each collapsed-square cell.
    pub order: usize,
    /// Levels of midpoint subdivision of each icosahedron face before cutting.
    pub subdiv: usize,
}

/// Hashable form of [`Kinks`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct KinkKey(u8);

impl From<Kinks> for KinkKey {
    fn from(k: Kinks) -> Self {
        KinkKey(
            k.ico_edges as u8
                | (k.vertex_circles as u8) << 1
                | (k.coordinate_planes as u8) << 2
                | (k.vertex_points as u8) << 3,
        )
    }
}

impl KinkKey {
    fn circles(self) -> bool {
        self.0 & 2 != 0
    }
    fn planes(self) -> bool {
        self.0 & 4 != 0
    }
}

/// A quadrature rule on the unit sphere: `∫ f dω ≈ Σ wᵢ f(pᵢ)`.
///
/// Construction (`spec/ambient-dice.md`, "Projection"): each of the 20 icosahedron faces
/// is taken as a planar triangle through its three unit vertices (the gnomonic image of
/// the spherical face; great circles map to straight lines), subdivided `subdiv` times
/// at edge midpoints, and cut by every kink great circle of the integrand into convex
/// polygons. Each polygon is fanned into triangles from its icosahedron vertex if it has
/// one (else from its first corner), and each triangle is integrated with an
/// `order × order` Gauss–Legendre rule on the collapsed square
/// `p(s, t) = A + s(B − A) + s t (C − B)` (Duffy), whose Jacobian `s` removes the
/// non-smoothness of the hybrid Bézier term at the apex. The map to the sphere,
/// `d = p/|p|`, has `dω = h |p|⁻³ dA` with `h` the plane's distance from the origin.
/// Integrands smooth on every cell are integrated to ~1e-15.
#[derive(Debug, Clone)]
pub struct SphereRule {
    /// Unit directions.
    pub points: Vec<[f64; 3]>,
    /// Solid-angle weights (sum 4π).
    pub weights: Vec<f64>,
}

impl SphereRule {
    /// Builds a rule (uncached; see [`SphereRule::cached`]).
    pub fn build(spec: RuleSpec) -> SphereRule {
        let g = ico::geometry();
        let mut planes: Vec<[f64; 3]> = Vec::new();
        if spec.kinks.circles() {
            // One circle per antipodal pair: vertex i and i ^ 3 share it.
            for i in 0..12 {
                if (i & 3) < 2 {
                    planes.push(g.vertices[i]);
                }
            }
        }
        if spec.kinks.planes() {
            planes.extend([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        }
        let (gx, gw) = gauss_legendre(spec.order);
        let mut points = Vec::new();
        let mut weights = Vec::new();
        for tri in ico::FACES {
            let corners = [g.vertices[tri[0]], g.vertices[tri[1]], g.vertices[tri[2]]];
            let nrm = cross(sub(corners[1], corners[0]), sub(corners[2], corners[0]));
            let nhat = scale(nrm, 1.0 / norm(nrm));
            let h = dot(nhat, corners[0]).abs();
            let mut polys: Vec<Vec<[f64; 3]>> = vec![corners.to_vec()];
            for _ in 0..spec.subdiv {
                let mut next = Vec::with_capacity(polys.len() * 4);
                for p in &polys {
                    let (a, b, c) = (p[0], p[1], p[2]);
                    let ab = scale(add(a, b), 0.5);
                    let bc = scale(add(b, c), 0.5);
                    let ca = scale(add(c, a), 0.5);
                    next.push(vec![a, ab, ca]);
                    next.push(vec![ab, b, bc]);
                    next.push(vec![ca, bc, c]);
                    next.push(vec![ab, bc, ca]);
                }
                polys = next;
            }
            for pl in &planes {
                let mut next = Vec::with_capacity(polys.len() * 2);
                for p in polys {
                    let (a, b) = split_polygon(&p, *pl);
                    next.extend(a);
                    next.extend(b);
                }
                polys = next;
            }
            for p in &polys {
                let apex = p
                    .iter()
                    .position(|q| corners.iter().any(|c| norm(sub(*q, *c)) < 1e-12))
                    .unwrap_or(0);
                let k = p.len();
                let a = p[apex];
                for j in 1..k - 1 {
                    let b = p[(apex + j) % k];
                    let c = p[(apex + j + 1) % k];
                    let area2 = norm(cross(sub(b, a), sub(c, b)));
                    if area2 < 1e-300 {
                        continue;
                    }
                    for (&s, &ws) in gx.iter().zip(&gw) {
                        for (&t, &wt) in gx.iter().zip(&gw) {
                            let q = add(add(a, scale(sub(b, a), s)), scale(sub(c, b), s * t));
                            let r = norm(q);
                            points.push(scale(q, 1.0 / r));
                            weights.push(ws * wt * s * area2 * h / (r * r * r));
                        }
                    }
                }
            }
        }
        SphereRule { points, weights }
    }

    /// A shared, lazily built rule for `spec`.
    pub fn cached(spec: RuleSpec) -> Arc<SphereRule> {
        static CACHE: OnceLock<Mutex<HashMap<RuleSpec, Arc<SphereRule>>>> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        if let Some(r) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&spec) {
            return r.clone();
        }
        let r = Arc::new(SphereRule::build(spec));
        cache
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry(spec)
            .or_insert(r)
            .clone()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True for a rule without points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// `Σ wᵢ f(pᵢ)`, summed in a fixed order with Neumaier compensation.
    pub fn integrate(&self, f: impl Fn([f64; 3]) -> f64) -> f64 {
        let mut acc = Neumaier::default();
        for (p, w) in self.points.iter().zip(&self.weights) {
            acc.add(w * f(*p));
        }
        acc.sum()
    }
}

/// Splits a convex polygon by the plane `n·p = 0` into the parts on either side.
/// Points within a relative 1e-13 of the plane count as on it (so a polygon that only
/// touches the plane is not split).
type Polygon = Vec<[f64; 3]>;

fn split_polygon(p: &[[f64; 3]], n: [f64; 3]) -> (Option<Polygon>, Option<Polygon>) {
    const ON_PLANE: f64 = 1e-13;
    let s: Vec<f64> = p
        .iter()
        .map(|q| {
            let v = dot(*q, n);
            if v.abs() < ON_PLANE {
                0.0
            } else {
                v
            }
        })
        .collect();
    if s.iter().all(|&v| v >= 0.0) || s.iter().all(|&v| v <= 0.0) {
        return (Some(p.to_vec()), None);
    }
    let mut pos = Vec::new();
    let mut neg = Vec::new();
    let k = p.len();
    for i in 0..k {
        let j = (i + 1) % k;
        let (a, b) = (p[i], p[j]);
        let (sa, sb) = (s[i], s[j]);
        if sa >= 0.0 {
            pos.push(a);
        }
        if sa <= 0.0 {
            neg.push(a);
        }
        if (sa > 0.0 && sb < 0.0) || (sa < 0.0 && sb > 0.0) {
            let t = sa / (sa - sb);
            let x = add(a, scale(sub(b, a), t));
            pos.push(x);
            neg.push(x);
        }
    }
    let keep = |v: Vec<[f64; 3]>| (v.len() >= 3).then_some(v);
    (keep(pos), keep(neg))
}

/// Neumaier (improved Kahan) compensated summation.
#[derive(Debug, Default, Clone, Copy)]
pub struct Neumaier {
    sum: f64,
    c: f64,
}

impl Neumaier {
    /// Adds `x`.
    #[inline]
    pub fn add(&mut self, x: f64) {
        let t = self.sum + x;
        if self.sum.abs() >= x.abs() {
            self.c += (self.sum - t) + x;
        } else {
            self.c += (x - t) + self.sum;
        }
        self.sum = t;
    }
    /// The compensated sum.
    pub fn sum(&self) -> f64 {
        self.sum + self.c
    }
    /// The running sum and its correction, unrounded into one.
    pub fn parts(&self) -> (f64, f64) {
        (self.sum, self.c)
    }
}

#[cfg(test)]
mod sphere_tests {
    use super::*;

    fn spec(k: u8, order: usize, subdiv: usize) -> RuleSpec {
        RuleSpec {
            kinks: KinkKey(k),
            order,
            subdiv,
        }
    }

    #[test]
    fn weights_sum_to_four_pi_and_points_are_unit() {
        for k in [0u8, 1, 2, 4, 15] {
            let r = SphereRule::build(spec(k, 12, 1));
            let s = r.integrate(|_| 1.0);
            assert!(
                (s - 4.0 * std::f64::consts::PI).abs() < 1e-13,
                "kinks {k}: {s}"
            );
            assert!(r.points.iter().all(|p| (norm(*p) - 1.0).abs() < 1e-15));
        }
    }

    #[test]
    fn polynomial_moments_closed_form() {
        // ∫ x^2 y^2 z^4 dω = 4π · (1·1·3) / (3·5·7·9) = 4π/315 (double-factorial moments).
        let r = SphereRule::build(spec(15, 12, 1));
        let v = r.integrate(|d| d[0] * d[0] * d[1] * d[1] * d[2].powi(4));
        assert!((v - 4.0 * std::f64::consts::PI / 315.0).abs() < 1e-15);
        // ∫ max(0, x)^2 dω = 2π/3 (half of ∫ x²): a kink the planes cut exactly.
        let r = SphereRule::build(spec(4, 12, 1));
        let v = r.integrate(|d| d[0].max(0.0).powi(2));
        assert!((v - 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-14, "{v}");
    }
}
