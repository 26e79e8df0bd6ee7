//! Cube-map geometry (DirectX / OpenGL cube-face convention; see `formats/cubemap.md`).
//!
//! Faces in the order +x, −x, +y, −y, +z, −z. On a face with axis `m` and in-face
//! axes `u` (columns, left → right) and `v` (rows, top → bottom), the face coordinates
//! (a, b) ∈ [−1, 1]² give the direction normalise(m + a·u + b·v); texel (col, row) of an
//! N×N face covers a ∈ [−1 + 2col/N, −1 + 2(col+1)/N], b likewise with `row`.
//! dω = da db / (1 + a² + b²)^{3/2}.

/// (axis, u, v) of each face, in the order +x, −x, +y, −y, +z, −z.
pub(crate) const FRAMES: [[[f64; 3]; 3]; 6] = [
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, -1.0, 0.0]],
    [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
    [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
    [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
    [[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]],
];

/// Face names in file order.
pub const FACE_NAMES: [&str; 6] = ["px", "nx", "py", "ny", "pz", "nz"];

#[inline]
pub(crate) fn edge(k: usize, n: usize) -> f64 {
    -1.0 + 2.0 * k as f64 / n as f64
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn normalise(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// The (unnormalised) point m + a·u + b·v on face `f`.
#[inline]
pub(crate) fn face_point(f: usize, a: f64, b: f64) -> [f64; 3] {
    let [m, u, v] = FRAMES[f];
    [
        m[0] + a * u[0] + b * v[0],
        m[1] + a * u[1] + b * v[1],
        m[2] + a * u[2] + b * v[2],
    ]
}

/// Splits a texel index into (face, col, row).
#[inline]
pub(crate) fn split(t: usize, n: usize) -> (usize, usize, usize) {
    let f = t / (n * n);
    let r = t % (n * n);
    (f, r % n, r / n)
}

/// Texel centre direction.
pub(crate) fn centre(t: usize, n: usize) -> [f64; 3] {
    let (f, c, r) = split(t, n);
    let a = 0.5 * (edge(c, n) + edge(c + 1, n));
    let b = 0.5 * (edge(r, n) + edge(r + 1, n));
    normalise(face_point(f, a, b))
}

/// Solid angle of the spherical triangle with (unnormalised) vertices at face coordinates
/// `p`, `q`, `r` of face `f`, by Van Oosterom–Strackee:
/// tan(Ω/2) = |det(A, B, C)| / (|A||B||C| + (A·B)|C| + (B·C)|A| + (C·A)|B|),
/// with det(A, B, C) = det(A, B − A, C − A) and the differences taken in face
/// coordinates, so the result is accurate to rounding relative to Ω even for tiny texels.
fn triangle_solid_angle(f: usize, p: (f64, f64), q: (f64, f64), r: (f64, f64)) -> f64 {
    let [_, u, v] = FRAMES[f];
    let a = face_point(f, p.0, p.1);
    let b = face_point(f, q.0, q.1);
    let c = face_point(f, r.0, r.1);
    let diff = |x: (f64, f64)| {
        let (da, db) = (x.0 - p.0, x.1 - p.1);
        [
            da * u[0] + db * v[0],
            da * u[1] + db * v[1],
            da * u[2] + db * v[2],
        ]
    };
    let det = dot(a, cross(diff(q), diff(r))).abs();
    let (la, lb, lc) = (dot(a, a).sqrt(), dot(b, b).sqrt(), dot(c, c).sqrt());
    let den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb;
    2.0 * det.atan2(den)
}

/// Closed-form solid angle of texel `t` (two Van Oosterom–Strackee triangles).
pub(crate) fn solid_angle(t: usize, n: usize) -> f64 {
    let (f, c, r) = split(t, n);
    let (a0, a1) = (edge(c, n), edge(c + 1, n));
    let (b0, b1) = (edge(r, n), edge(r + 1, n));
    triangle_solid_angle(f, (a0, b0), (a1, b0), (a1, b1))
        + triangle_solid_angle(f, (a0, b0), (a1, b1), (a0, b1))
}

/// ∫ ω dω over the spherical polygon with the given vertices (unit vectors, in order
/// around the boundary), by the vector-irradiance (Lambert) formula
/// ½ Σ_edges angle(p, q) · normalise(p × q); the sign is fixed so that the result points
/// to the same side as `towards` (every point of a face region has ω·axis > 0).
fn polygon_moment(verts: &[[f64; 3]], towards: [f64; 3]) -> [f64; 3] {
    let mut s = [0.0; 3];
    let k = verts.len();
    for e in 0..k {
        let p = verts[e];
        let q = verts[(e + 1) % k];
        let c = cross(p, q);
        let sn = dot(c, c).sqrt();
        if sn == 0.0 {
            continue;
        }
        let ang = sn.atan2(dot(p, q));
        for d in 0..3 {
            s[d] += 0.5 * ang * c[d] / sn;
        }
    }
    if dot(s, towards) < 0.0 {
        s = [-s[0], -s[1], -s[2]];
    }
    s
}

/// Closed-form first moment ∫_texel ω dω.
pub(crate) fn moment(t: usize, n: usize) -> [f64; 3] {
    let (f, c, r) = split(t, n);
    let (a0, a1) = (edge(c, n), edge(c + 1, n));
    let (b0, b1) = (edge(r, n), edge(r + 1, n));
    let verts = [
        normalise(face_point(f, a0, b0)),
        normalise(face_point(f, a1, b0)),
        normalise(face_point(f, a1, b1)),
        normalise(face_point(f, a0, b1)),
    ];
    polygon_moment(&verts, FRAMES[f][0])
}

/// Angular radius of the smallest cap around the centre containing the texel's corners
/// (a geodesic quadrilateral lies in the cap of its vertices).
pub(crate) fn cap_radius(t: usize, n: usize) -> f64 {
    let (f, c, r) = split(t, n);
    let cen = centre(t, n);
    let mut mincos: f64 = 1.0;
    for (a, b) in [(c, r), (c + 1, r), (c + 1, r + 1), (c, r + 1)] {
        let p = normalise(face_point(f, edge(a, n), edge(b, n)));
        mincos = mincos.min(dot(p, cen));
    }
    mincos.clamp(-1.0, 1.0).acos()
}

/// ∫_texel max(0, n·ω) dω exactly: the horizon is a straight line in face coordinates,
/// so the positive part of the texel is a convex polygon (Sutherland–Hodgman clip of the
/// square by a half-plane), whose first moment has the closed form above.
pub(crate) fn clipped_weight(nrm: [f64; 3], t: usize, n: usize) -> f64 {
    let (f, c, r) = split(t, n);
    let [m, u, v] = FRAMES[f];
    let (al, be, ga) = (dot(nrm, m), dot(nrm, u), dot(nrm, v));
    let g = |p: (f64, f64)| al + be * p.0 + ga * p.1;
    let (a0, a1) = (edge(c, n), edge(c + 1, n));
    let (b0, b1) = (edge(r, n), edge(r + 1, n));
    let square = [(a0, b0), (a1, b0), (a1, b1), (a0, b1)];
    let mut poly: Vec<(f64, f64)> = Vec::with_capacity(6);
    for e in 0..4 {
        let p = square[e];
        let q = square[(e + 1) % 4];
        let (gp, gq) = (g(p), g(q));
        if gp >= 0.0 {
            poly.push(p);
        }
        if (gp > 0.0 && gq < 0.0) || (gp < 0.0 && gq > 0.0) {
            let s = gp / (gp - gq);
            poly.push((p.0 + s * (q.0 - p.0), p.1 + s * (q.1 - p.1)));
        }
    }
    if poly.len() < 3 {
        return 0.0;
    }
    let verts: Vec<[f64; 3]> = poly
        .iter()
        .map(|&(a, b)| normalise(face_point(f, a, b)))
        .collect();
    dot(nrm, polygon_moment(&verts, m)).max(0.0)
}

/// Face and face coordinates of a nonzero direction (ties go to x, then y, then z).
pub(crate) fn texel_of(d: [f64; 3], n: usize) -> usize {
    let ax = [d[0].abs(), d[1].abs(), d[2].abs()];
    let (axis, sign) = if ax[0] >= ax[1] && ax[0] >= ax[2] {
        (0, d[0] >= 0.0)
    } else if ax[1] >= ax[2] {
        (1, d[1] >= 0.0)
    } else {
        (2, d[2] >= 0.0)
    };
    let f = 2 * axis + usize::from(!sign);
    let [m, u, v] = FRAMES[f];
    let ma = dot(d, m);
    let (a, b) = if ma > 0.0 {
        (dot(d, u) / ma, dot(d, v) / ma)
    } else {
        (0.0, 0.0)
    };
    let col = (((a + 1.0) * 0.5 * n as f64).floor().max(0.0) as usize).min(n - 1);
    let row = (((b + 1.0) * 0.5 * n as f64).floor().max(0.0) as usize).min(n - 1);
    f * n * n + row * n + col
}

/// Tensor Gauss–Legendre tables in (a, b), shared by all faces.
#[derive(Debug)]
pub(crate) struct Tables {
    pub(crate) order: usize,
    pub(crate) size: usize,
    /// `[col * order + k] = (a, w_a)`, the same for rows (b).
    pub(crate) nodes: Vec<(f64, f64)>,
}

impl Tables {
    pub(crate) fn new(n: usize, order: usize) -> Self {
        let (x, w) = super::quad::gauss_legendre(order);
        let mut nodes = Vec::with_capacity(n * order);
        for c in 0..n {
            let (lo, hi) = (edge(c, n), edge(c + 1, n));
            let (mid, hw) = (0.5 * (lo + hi), 0.5 * (hi - lo));
            for k in 0..order {
                nodes.push((mid + hw * x[k], hw * w[k]));
            }
        }
        Tables {
            order,
            size: n,
            nodes,
        }
    }

    #[inline]
    pub(crate) fn for_each(&self, t: usize, f: &mut impl FnMut([f64; 3], f64)) {
        let (face, c, r) = split(t, self.size);
        let o = self.order;
        for &(b, wb) in &self.nodes[r * o..(r + 1) * o] {
            for &(a, wa) in &self.nodes[c * o..(c + 1) * o] {
                let p = face_point(face, a, b);
                let q = 1.0 + a * a + b * b;
                let l = q.sqrt();
                f([p[0] / l, p[1] / l, p[2] / l], wa * wb / (q * l));
            }
        }
    }
}
