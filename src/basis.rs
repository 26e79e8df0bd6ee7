//! Every scalar basis on the sphere, by stable name.
//!
//! A scalar basis is a set of `n` real functions `wᵢ(d)` of a unit direction; a signal
//! is `f(d) = Σ cᵢ wᵢ(d)`. Colour encodings (one basis per channel, or Y/Co/Cg) are
//! built on top in [`crate::encoding`]. Definitions follow `spec/ambient-dice.md`
//! exactly; the coefficient order, normalisation and frame of each basis are written
//! down in `formats/basis-*.md`.
//!
//! | name | n | weights | non-zero per direction |
//! |---|---|---|---|
//! | `sh1`…`sh30` | order² | real orthonormal SH, CS phase | all |
//! | `ambient-cube` | 6 | `max(0, ±d_axis)²`, order +x −x +y −y +z −z | 3 |
//! | `sg<N>[:λ]` | N | `exp(λ(μᵢ·d − 1))` | all |
//! | `ad-linear` | 12 | gnomonic barycentrics `bᵢ/Σb` | 3 |
//! | `ad-linear-sbb` | 12 | unnormalised `bᵢ` (Probulator's reading; not the table's) | 3 |
//! | `ad-cos2` | 12 | `½ max(0, d·v̂ᵢ)²` | 6 |
//! | `ad-rbf` | 12 | `(0.7c² + 0.3c⁴)/1.76`, `c = max(0, d·v̂ᵢ)` | 6 |
//! | `ad-rbf-talk` | 12 | `0.35c² + 0.25c⁴` (the talk's wording) | 6 |
//! | `ad-rgb` | 36 | hybrid cubic Bézier, value + two derivatives per vertex | 9 |

use crate::error::{Error, Result};
use crate::ico::{self, add, cross, dot, normalize, scale, sub};
use std::sync::OnceLock;

/// RBF lobe mix that reproduces the published table: α c² + β c⁴.
pub const RBF_ALPHA: f64 = 0.7;
/// See [`RBF_ALPHA`].
pub const RBF_BETA: f64 = 0.3;
/// Σᵢ (α cᵢ² + β cᵢ⁴) = 2α + 6β/5 for every direction (the 12 directions form a
/// spherical 5-design), so dividing by it makes the lobes a partition of unity.
pub const RBF_SUM: f64 = 2.0 * RBF_ALPHA + 6.0 * RBF_BETA / 5.0;
/// The talk's reading: 0.7·(½c²) + 0.3·(⅚c⁴).
pub const RBF_TALK_ALPHA: f64 = 0.35;
/// See [`RBF_TALK_ALPHA`].
pub const RBF_TALK_BETA: f64 = 0.25;

/// Bézier interior coefficients (spec): a0 = (√5 − 5)/40, a1 = (11√5 − 15)/40, a2 = √5/10.
fn bezier_interior() -> [f64; 3] {
    let s5 = 5f64.sqrt();
    [(s5 - 5.0) / 40.0, (11.0 * s5 - 15.0) / 40.0, s5 / 10.0]
}

pub use crate::names::MAX_SH_ORDER;

/// Default SG sharpness for `sgN` without `:λ`: λ = N/2 (λ = 6 for 12 lobes, whose
/// lobes then fall to e^(λ(cos 63.4° − 1)) ≈ 0.036 at the neighbouring lobe centres).
pub fn default_sg_sharpness(lobes: usize) -> f64 {
    lobes as f64 / 2.0
}

pub use crate::quadrature::Kinks;

/// The family of a basis.
#[derive(Debug, Clone, PartialEq)]
pub enum Kind {
    /// Real SH of the given order (order² functions).
    Sh(usize),
    /// Ambient Cube, 6 lobes.
    AmbientCube,
    /// Spherical Gaussians with unit lobe axes and sharpness λ.
    Sg {
        /// Lobe axes (unit).
        axes: Vec<[f64; 3]>,
        /// Sharpness λ > 0.
        lambda: f64,
    },
    /// Icosahedron linear, gnomonic barycentrics.
    AdLinear,
    /// Icosahedron linear with unnormalised spherical barycentrics.
    AdLinearSbb,
    /// Icosahedron ½cos².
    AdCos2,
    /// Ambient Dice RBF with lobe `α c² + β c⁴` scaled by `1/norm`.
    AdRbf {
        /// c² weight.
        alpha: f64,
        /// c⁴ weight.
        beta: f64,
        /// Divisor.
        norm: f64,
    },
    /// Ambient Dice hybrid Bézier (36).
    AdRgb,
}

impl Kind {
    /// Whether every weight of this kind is ≥ 0 at every direction, so `c ≥ 0` gives a
    /// function that is non-negative everywhere: Ambient Cube, SG and the linear, cos²
    /// and RBF (with non-negative lobe weights) Ambient Dice. Not SH nor `ad-rgb`
    /// (Bézier derivatives). A new kind states it here, beside its weights.
    pub fn nonnegative_weights(&self) -> bool {
        match self {
            Kind::AmbientCube | Kind::Sg { .. } | Kind::AdLinear | Kind::AdLinearSbb => true,
            Kind::AdCos2 => true,
            Kind::AdRbf { alpha, beta, norm } => *alpha >= 0.0 && *beta >= 0.0 && *norm > 0.0,
            Kind::Sh(_) | Kind::AdRgb => false,
        }
    }
}

/// A scalar basis on the sphere. Cheap to clone.
#[derive(Debug, Clone, PartialEq)]
pub struct Basis {
    kind: Kind,
    name: String,
}

/// Sparse weights: the indices and values of the non-zero weights at one direction.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sparse {
    /// Coefficient indices, ascending within each family's natural order.
    pub idx: Vec<usize>,
    /// Weights, same length as `idx`.
    pub w: Vec<f64>,
}

impl Sparse {
    fn clear(&mut self) {
        self.idx.clear();
        self.w.clear();
    }
    fn push(&mut self, i: usize, w: f64) {
        self.idx.push(i);
        self.w.push(w);
    }
}

/// The bases of the published table and the CLI defaults, in table order.
pub const TABLE_BASES: [&str; 6] = [
    "ambient-cube",
    "ad-linear",
    "ad-cos2",
    "ad-rbf",
    "ad-rbf-talk",
    "ad-rgb",
];

impl Basis {
    /// Real SH of `order` (1..=[`MAX_SH_ORDER`]).
    pub fn sh(order: usize) -> Basis {
        assert!(
            (1..=MAX_SH_ORDER).contains(&order),
            "SH order {order} out of range"
        );
        Basis {
            kind: Kind::Sh(order),
            name: format!("sh{order}"),
        }
    }

    /// Looks a basis up by its stable name (the families of [`crate::names::FAMILIES`]).
    pub fn from_name(name: &str) -> Result<Basis> {
        let unknown = || Error::UnknownName {
            kind: "basis",
            name: name.to_string(),
            known: crate::names::basis_names(),
        };
        let kind = match name {
            "ambient-cube" => Kind::AmbientCube,
            "ad-linear" => Kind::AdLinear,
            "ad-linear-sbb" => Kind::AdLinearSbb,
            "ad-cos2" => Kind::AdCos2,
            "ad-rbf" => Kind::AdRbf {
                alpha: RBF_ALPHA,
                beta: RBF_BETA,
                norm: RBF_SUM,
            },
            "ad-rbf-talk" => Kind::AdRbf {
                alpha: RBF_TALK_ALPHA,
                beta: RBF_TALK_BETA,
                norm: 1.0,
            },
            "ad-rgb" => Kind::AdRgb,
            _ if name.starts_with("sh") => {
                let o: usize = name[2..].parse().map_err(|_| unknown())?;
                if !(1..=MAX_SH_ORDER).contains(&o) {
                    return Err(unknown());
                }
                Kind::Sh(o)
            }
            _ if name.starts_with("sg") => {
                let rest = &name[2..];
                let (n, lambda) = match rest.split_once(':') {
                    Some((n, l)) => (n, Some(l)),
                    None => (rest, None),
                };
                let n: usize = n.parse().map_err(|_| unknown())?;
                if !(1..=4096).contains(&n) {
                    return Err(unknown());
                }
                let lambda = match lambda {
                    Some(l) => l.parse::<f64>().map_err(|_| unknown())?,
                    None => default_sg_sharpness(n),
                };
                if !(lambda.is_finite() && lambda > 0.0) {
                    return Err(unknown());
                }
                return Ok(Basis::sg(sg_axes(n), lambda, name.to_string()));
            }
            _ => return Err(unknown()),
        };
        Ok(Basis {
            kind,
            name: name.to_string(),
        })
    }

    /// Spherical Gaussians with the given unit axes and sharpness, under `name`.
    pub fn sg(axes: Vec<[f64; 3]>, lambda: f64, name: String) -> Basis {
        Basis {
            kind: Kind::Sg { axes, lambda },
            name,
        }
    }

    /// The stable name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The family and its parameters.
    pub fn kind(&self) -> &Kind {
        &self.kind
    }

    /// Number of functions.
    pub fn len(&self) -> usize {
        match &self.kind {
            Kind::Sh(o) => o * o,
            Kind::AmbientCube => 6,
            Kind::Sg { axes, .. } => axes.len(),
            Kind::AdLinear | Kind::AdLinearSbb | Kind::AdCos2 | Kind::AdRbf { .. } => 12,
            Kind::AdRgb => 36,
        }
    }

    /// Never true: every basis has at least one function.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Largest number of non-zero weights at any direction (coefficients fetched per
    /// lookup, per channel; the Bézier basis fetches 3 vertices × 3 values).
    pub fn max_nonzero(&self) -> usize {
        match &self.kind {
            Kind::AmbientCube => 3,
            Kind::AdLinear | Kind::AdLinearSbb => 3,
            Kind::AdCos2 | Kind::AdRbf { .. } => 6,
            Kind::AdRgb => 9,
            _ => self.len(),
        }
    }

    /// True when the weights sum to 1 at every direction, so a constant signal is
    /// stored as its value in every coefficient.
    pub fn is_partition_of_unity(&self) -> bool {
        match &self.kind {
            Kind::AmbientCube | Kind::AdLinear | Kind::AdCos2 => true,
            Kind::AdRbf { alpha, beta, norm } => {
                ((2.0 * alpha + 1.2 * beta) / norm - 1.0).abs() < 1e-15
            }
            _ => false,
        }
    }

    /// Kinks of the weight functions (where exact quadrature must cut cells).
    pub fn kinks(&self) -> Kinks {
        match &self.kind {
            Kind::Sh(_) | Kind::Sg { .. } => Kinks::default(),
            Kind::AmbientCube => Kinks {
                coordinate_planes: true,
                ..Kinks::default()
            },
            Kind::AdLinear | Kind::AdLinearSbb => Kinks {
                ico_edges: true,
                ..Kinks::default()
            },
            Kind::AdCos2 | Kind::AdRbf { .. } => Kinks {
                vertex_circles: true,
                ..Kinks::default()
            },
            Kind::AdRgb => Kinks {
                ico_edges: true,
                vertex_points: true,
                ..Kinks::default()
            },
        }
    }

    /// Writes all `len()` weights at unit direction `d` into `out[..len()]`.
    pub fn eval_dense(&self, d: [f64; 3], out: &mut [f64]) {
        let n = self.len();
        match &self.kind {
            Kind::Sh(o) => crate::sh::eval(*o, d, out),
            Kind::Sg { axes, lambda } => {
                for (o, a) in out.iter_mut().zip(axes) {
                    *o = (lambda * (dot(*a, d) - 1.0)).exp();
                }
            }
            _ => {
                out[..n].fill(0.0);
                let mut s = Sparse::default();
                self.eval_sparse(d, &mut s);
                for (&i, &w) in s.idx.iter().zip(&s.w) {
                    out[i] = w;
                }
            }
        }
    }

    /// The non-zero weights at unit direction `d` (all of them for SH and SG).
    pub fn eval_sparse(&self, d: [f64; 3], out: &mut Sparse) {
        out.clear();
        match &self.kind {
            Kind::Sh(_) | Kind::Sg { .. } => {
                let mut dense = vec![0.0; self.len()];
                self.eval_dense(d, &mut dense);
                for (i, w) in dense.into_iter().enumerate() {
                    out.push(i, w);
                }
            }
            Kind::AmbientCube => {
                for axis in 0..3 {
                    let v = d[axis];
                    // +axis at 2·axis, −axis at 2·axis + 1; a zero component gives no
                    // weight on either side.
                    if v > 0.0 {
                        out.push(2 * axis, v * v);
                    } else if v < 0.0 {
                        out.push(2 * axis + 1, v * v);
                    }
                }
            }
            Kind::AdLinear | Kind::AdLinearSbb => {
                let f = ico::face_of(d);
                let b = ico::barycentrics(f, d).map(|x| x.max(0.0));
                let s = if self.kind == Kind::AdLinear {
                    1.0 / (b[0] + b[1] + b[2])
                } else {
                    1.0
                };
                for k in 0..3 {
                    out.push(ico::FACES[f][k], b[k] * s);
                }
            }
            Kind::AdCos2 | Kind::AdRbf { .. } => {
                let (a, b, nrm) = match self.kind {
                    Kind::AdCos2 => (0.5, 0.0, 1.0),
                    Kind::AdRbf { alpha, beta, norm } => (alpha, beta, norm),
                    _ => unreachable!(),
                };
                let g = ico::geometry();
                for (i, v) in g.vertices.iter().enumerate() {
                    let c = dot(*v, d);
                    if c > 0.0 {
                        let c2 = c * c;
                        out.push(i, (a * c2 + b * c2 * c2) / nrm);
                    }
                }
            }
            Kind::AdRgb => {
                let f = ico::face_of(d);
                let b = ico::barycentrics(f, d).map(|x| x.max(0.0));
                let w = bezier_local_weights(f, b);
                for k in 0..3 {
                    let v = ico::FACES[f][k];
                    for c in 0..3 {
                        out.push(3 * v + c, w[3 * k + c]);
                    }
                }
            }
        }
    }

    /// `Σ cᵢ wᵢ(d)`: the signal stored in `coeffs` at unit direction `d`.
    pub fn eval(&self, coeffs: &[f64], d: [f64; 3]) -> f64 {
        let mut s = Sparse::default();
        self.eval_sparse(d, &mut s);
        s.idx.iter().zip(&s.w).map(|(&i, &w)| coeffs[i] * w).sum()
    }
}

/// SG lobe axes: the 12 icosahedron vertices for N = 12 (documented: `sg12` uses them in
/// vertex order), otherwise a Fibonacci sphere of N points,
/// `z = 1 − (2i + 1)/N`, `φ = 2π i / golden ratio²`.
pub fn sg_axes(n: usize) -> Vec<[f64; 3]> {
    if n == 12 {
        return ico::geometry().vertices.to_vec();
    }
    sg_axes_fibonacci(n)
}

/// A Fibonacci sphere of `n` unit directions: `zᵢ = 1 − (2i + 1)/n`,
/// `φᵢ = i·π(3 − √5)`.
pub fn sg_axes_fibonacci(n: usize) -> Vec<[f64; 3]> {
    let ga = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = ga * i as f64;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect()
}

/// Per face of the Bézier basis: the 12 × 9 matrix from the face's local coefficients
/// (vertex k ∈ 0..3, component value/d_t/d_s at 3k + c) to the 12 control terms
/// c300, c030, c003, c210, c120, c201, c102, c021, c012, c111⁽⁰⁾, c111⁽¹⁾, c111⁽²⁾.
type FaceMatrix = [[f64; 9]; 12];

fn bezier_face_matrices() -> &'static [FaceMatrix; 20] {
    static M: OnceLock<[FaceMatrix; 20]> = OnceLock::new();
    M.get_or_init(|| {
        let g = ico::geometry();
        let s5 = 5f64.sqrt();
        let [a0, a1, a2] = bezier_interior();
        let mut all = [[[0.0; 9]; 12]; 20];
        for (f, tri) in ico::FACES.iter().enumerate() {
            let corner = |k: usize| {
                let mut r = [0.0; 9];
                r[3 * k] = 1.0;
                r
            };
            // Edge point near local vertex a towards b: (f_a + ⅔ u_ab·∇f_a)/√5.
            let edge = |a: usize, b: usize| {
                let va = g.vertices[tri[a]];
                let vb = g.vertices[tri[b]];
                let u = normalize(sub(vb, scale(va, dot(va, vb))));
                let mut r = [0.0; 9];
                r[3 * a] = 1.0 / s5;
                r[3 * a + 1] = 2.0 / (3.0 * s5) * dot(u, g.tangent[tri[a]]);
                r[3 * a + 2] = 2.0 / (3.0 * s5) * dot(u, g.bitangent[tri[a]]);
                r
            };
            let lin = |terms: &[(f64, [f64; 9])]| {
                let mut r = [0.0; 9];
                for (c, v) in terms {
                    for j in 0..9 {
                        r[j] += c * v[j];
                    }
                }
                r
            };
            let m = &mut all[f];
            m[0] = corner(0);
            m[1] = corner(1);
            m[2] = corner(2);
            m[3] = edge(0, 1); // c210
            m[4] = edge(1, 0); // c120
            m[5] = edge(0, 2); // c201
            m[6] = edge(2, 0); // c102
            m[7] = edge(1, 2); // c021
            m[8] = edge(2, 1); // c012
            for k in 0..3 {
                let (p, q) = ((k + 1) % 3, (k + 2) % 3);
                m[9 + k] = lin(&[
                    (a0, corner(p)),
                    (a0, corner(q)),
                    (a1, edge(p, q)),
                    (a1, edge(q, p)),
                    (a2, edge(p, k)),
                    (a2, edge(q, k)),
                ]);
            }
        }
        all
    })
}

/// The 12 control-term functions of the hybrid cubic at barycentrics `b`.
#[inline]
fn bezier_terms(b: [f64; 3]) -> [f64; 12] {
    let [b0, b1, b2] = b;
    let den = b1 * b2 + b0 * b2 + b0 * b1;
    let t = 6.0 * b0 * b1 * b2;
    // The hybrid term vanishes at a vertex, where the denominator does too.
    let (w0, w1, w2) = if den > 0.0 {
        (t * b1 * b2 / den, t * b0 * b2 / den, t * b0 * b1 / den)
    } else {
        (0.0, 0.0, 0.0)
    };
    [
        b0 * b0 * b0,
        b1 * b1 * b1,
        b2 * b2 * b2,
        3.0 * b0 * b0 * b1,
        3.0 * b0 * b1 * b1,
        3.0 * b0 * b0 * b2,
        3.0 * b0 * b2 * b2,
        3.0 * b1 * b1 * b2,
        3.0 * b1 * b2 * b2,
        w0,
        w1,
        w2,
    ]
}

/// The 9 local weights (vertex k, component c at 3k + c) of the Bézier basis in face
/// `f` at barycentrics `b`.
pub(crate) fn bezier_local_weights(f: usize, b: [f64; 3]) -> [f64; 9] {
    let m = &bezier_face_matrices()[f];
    let t = bezier_terms(b);
    let mut w = [0.0; 9];
    for (ti, row) in t.iter().zip(m.iter()) {
        for j in 0..9 {
            w[j] += ti * row[j];
        }
    }
    w
}

/// A direction moved by angle `eps` from unit `v` along unit tangent `t`.
pub fn geodesic(v: [f64; 3], t: [f64; 3], eps: f64) -> [f64; 3] {
    add(scale(v, eps.cos()), scale(t, eps.sin()))
}

/// Cross product, re-exported for tests of frames.
pub fn cross3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    cross(a, b)
}
