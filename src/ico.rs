//! The icosahedron of Ambient Dice (Iwanicki & Sloan 2017), as `spec/ambient-dice.md`
//! defines it: vertex and face numbering, constant-time face lookup, spherical
//! barycentrics, and the per-vertex derivative frames of the Bézier bases.
//!
//! Φ = (√5 − 1)/2, the reciprocal of the golden ratio. Vertices (unnormalised):
//! A 0..3 = (±1, ±Φ, 0), B 4..7 = (0, ±1, ±Φ), C 8..11 = (±Φ, 0, ±1); index
//! `4·group + bit0 + 2·bit1`, bit0 the sign bit of the group's lower-numbered non-zero
//! axis, bit1 that of the higher. Neighbours satisfy `v̂ᵢ·v̂ⱼ = 1/√5`.

use std::sync::OnceLock;

/// Φ = (√5 − 1)/2.
pub const PHI: f64 = 0.618_033_988_749_894_8;

/// The 20 faces as vertex triples, in the spec's order.
pub const FACES: [[usize; 3]; 20] = [
    [0, 4, 8],
    [1, 4, 9],
    [2, 5, 8],
    [3, 5, 9],
    [0, 6, 10],
    [1, 6, 11],
    [2, 7, 10],
    [3, 7, 11],
    [8, 4, 9],
    [8, 5, 9],
    [10, 6, 11],
    [10, 7, 11],
    [2, 0, 8],
    [3, 1, 9],
    [2, 0, 10],
    [3, 1, 11],
    [0, 6, 4],
    [1, 6, 4],
    [2, 7, 5],
    [3, 7, 5],
];

/// Unnormalised vertex `i` (components 0, ±1, ±Φ).
pub fn vertex_unnormalised(i: usize) -> [f64; 3] {
    let group = i / 4;
    let s0 = if i & 1 == 1 { -1.0 } else { 1.0 };
    let s1 = if i & 2 == 2 { -1.0 } else { 1.0 };
    match group {
        0 => [s0, s1 * PHI, 0.0],
        1 => [0.0, s0, s1 * PHI],
        _ => [s0 * PHI, 0.0, s1],
    }
}

/// Precomputed geometry. Build once through [`geometry`].
#[derive(Debug)]
pub struct Geometry {
    /// Unit vertices v̂ᵢ.
    pub vertices: [[f64; 3]; 12],
    /// Per face, the dual basis rows Nᵢ of its three unit vertices (Nᵢ·v̂ⱼ = δᵢⱼ), so the
    /// spherical barycentrics are `bᵢ = d·Nᵢ`.
    pub dual: [[[f64; 3]; 3]; 20],
    /// Per vertex, ŝᵢ: the unit axis along which vertex i has its zero component.
    pub bitangent: [[f64; 3]; 12],
    /// Per vertex, t̂ᵢ = ŝᵢ × v̂ᵢ.
    pub tangent: [[f64; 3]; 12],
}

/// The shared, lazily built icosahedron geometry.
pub fn geometry() -> &'static Geometry {
    static G: OnceLock<Geometry> = OnceLock::new();
    G.get_or_init(|| {
        let mut vertices = [[0.0; 3]; 12];
        for (i, v) in vertices.iter_mut().enumerate() {
            *v = normalize(vertex_unnormalised(i));
        }
        let mut dual = [[[0.0; 3]; 3]; 20];
        for (f, tri) in FACES.iter().enumerate() {
            dual[f] = dual_basis([vertices[tri[0]], vertices[tri[1]], vertices[tri[2]]]);
        }
        let mut bitangent = [[0.0; 3]; 12];
        let mut tangent = [[0.0; 3]; 12];
        for i in 0..12 {
            let axis = match i / 4 {
                0 => [0.0, 0.0, 1.0],
                1 => [1.0, 0.0, 0.0],
                _ => [0.0, 1.0, 0.0],
            };
            bitangent[i] = axis;
            tangent[i] = cross(axis, vertices[i]);
        }
        Geometry {
            vertices,
            dual,
            bitangent,
            tangent,
        }
    })
}

/// Face containing direction `d` (any non-zero finite vector; need not be unit), by the
/// spec's constant-time test: octant from the sign bits (`x < 0`, so −0.0 counts as
/// positive), then the three edge planes of the octant's base face. On a boundary either
/// adjacent face may be returned; every face-based basis is continuous there.
#[inline]
pub fn face_of(d: [f64; 3]) -> usize {
    let bx = (d[0] < 0.0) as usize;
    let by = (d[1] < 0.0) as usize;
    let bz = (d[2] < 0.0) as usize;
    let (ax, ay, az) = (d[0].abs(), d[1].abs(), d[2].abs());
    const PHI2: f64 = PHI * PHI;
    let ta = ax + PHI2 * ay - PHI * az;
    let tb = -PHI * ax + ay + PHI2 * az;
    let tc = PHI2 * ax - PHI * ay + az;
    if ta < 0.0 {
        8 + by + 2 * bz
    } else if tb < 0.0 {
        12 + bx + 2 * bz
    } else if tc < 0.0 {
        16 + bx + 2 * by
    } else {
        bx + 2 * by + 4 * bz
    }
}

/// [`face_of`] in f32 for lookups, branch-free (selects instead of jumps, since the
/// outcome is unpredictable for scattered directions). Same tests, same boundary rule.
#[inline]
pub fn face_of_f32(d: [f32; 3]) -> usize {
    const P: f32 = PHI as f32;
    const P2: f32 = (PHI * PHI) as f32;
    let bx = (d[0] < 0.0) as usize;
    let by = (d[1] < 0.0) as usize;
    let bz = (d[2] < 0.0) as usize;
    let (ax, ay, az) = (d[0].abs(), d[1].abs(), d[2].abs());
    let ta = ax + P2 * ay - P * az;
    let tb = -P * ax + ay + P2 * az;
    let tc = P2 * ax - P * ay + az;
    let base = bx + 2 * by + 4 * bz;
    let fc = if tc < 0.0 { 16 + bx + 2 * by } else { base };
    let fb = if tb < 0.0 { 12 + bx + 2 * bz } else { fc };
    if ta < 0.0 {
        8 + by + 2 * bz
    } else {
        fb
    }
}

/// Face by brute force: the face whose three spherical barycentrics have the largest
/// minimum (the face that contains `d`, or the nearest one on a boundary). Slow; the
/// oracle for [`face_of`].
pub fn face_of_brute_force(d: [f64; 3]) -> usize {
    let g = geometry();
    let mut best = (f64::NEG_INFINITY, 0);
    for f in 0..20 {
        let b = barycentrics(f, d);
        let m = b[0].min(b[1]).min(b[2]);
        if m > best.0 {
            best = (m, f);
        }
    }
    let _ = g;
    best.1
}

/// Spherical (unnormalised) barycentrics of `d` in face `f`: `bᵢ = d·Nᵢ`, so
/// `d = Σ bᵢ v̂ᵢ` exactly. Inside the face all are ≥ 0, and for unit `d`,
/// `b0 + b1 + b2 ≥ 1` with equality only at vertices.
#[inline]
pub fn barycentrics(f: usize, d: [f64; 3]) -> [f64; 3] {
    let n = &geometry().dual[f];
    [dot(n[0], d), dot(n[1], d), dot(n[2], d)]
}

/// Rows of the inverse of the matrix whose columns are `v`.
pub fn dual_basis(v: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let c0 = cross(v[1], v[2]);
    let c1 = cross(v[2], v[0]);
    let c2 = cross(v[0], v[1]);
    let det = dot(v[0], c0);
    [
        scale(c0, 1.0 / det),
        scale(c1, 1.0 / det),
        scale(c2, 1.0 / det),
    ]
}

#[inline]
pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline]
pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

#[inline]
pub(crate) fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbours_are_at_one_over_sqrt5() {
        let g = geometry();
        let inv5 = 1.0 / 5f64.sqrt();
        for tri in FACES {
            for (a, b) in [(0, 1), (1, 2), (0, 2)] {
                let c = dot(g.vertices[tri[a]], g.vertices[tri[b]]);
                assert!((c - inv5).abs() < 1e-15, "{tri:?}");
            }
        }
    }

    #[test]
    fn five_design_sums() {
        let g = geometry();
        for i in 0..200 {
            let t = i as f64 * 0.731;
            let d = normalize([t.sin(), (t * 1.7).cos(), (t * 0.3).sin() - 0.2]);
            let (mut s2, mut s4) = (0.0, 0.0);
            for v in &g.vertices {
                let c = dot(*v, d).max(0.0);
                s2 += c * c;
                s4 += c * c * c * c;
            }
            assert!((s2 - 2.0).abs() < 1e-14 && (s4 - 1.2).abs() < 1e-14);
        }
    }

    #[test]
    fn f32_lookup_returns_a_containing_face() {
        let mut s = 77u64;
        for _ in 0..200_000 {
            let mut u = [0.0f64; 3];
            for x in u.iter_mut() {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                *x = ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
            }
            let d = normalize(u);
            let f = face_of_f32(d.map(|x| x as f32));
            // f32 rounding of the edge tests: a point within ~1e-7 of an edge may go
            // to the neighbour face.
            assert!(barycentrics(f, d).iter().all(|&b| b > -1e-6), "{d:?}");
            if barycentrics(face_of(d), d).iter().all(|&b| b > 1e-6) {
                assert_eq!(f, face_of(d));
            }
        }
    }

    #[test]
    fn faces_are_counter_clockwise_outward_or_consistent() {
        // Every face's barycentrics at its own centroid are positive.
        let g = geometry();
        for (f, tri) in FACES.iter().enumerate() {
            let c = normalize(add(
                add(g.vertices[tri[0]], g.vertices[tri[1]]),
                g.vertices[tri[2]],
            ));
            let b = barycentrics(f, c);
            assert!(b.iter().all(|&x| x > 0.3), "face {f}: {b:?}");
            assert_eq!(face_of(c), f);
        }
    }
}
