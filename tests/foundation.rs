//! Issue 2 acceptance: bases against `fixtures/spec/vectors.json` (an independent
//! implementation's values), exact integration, projection, and the published table.

use probepack::basis::{Basis, Sparse};
use probepack::ico::{self, FACES};
use probepack::linalg::Mat;
use probepack::projection::{self, cross_projection, gram, inner_products, Resolution};
use probepack::{sh, table};
use serde_json::Value;
use std::f64::consts::PI;

/// Closed-form weights evaluated two ways: only rounding separates them.
const WEIGHT_TOL: f64 = 1e-14;
/// The brief's accuracy target for Gram and projection matrices.
const MATRIX_TOL: f64 = 1e-12;
/// SH orthonormality target.
const ORTHO_TOL: f64 = 1e-13;

fn vectors() -> Value {
    let s = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/spec/vectors.json"
    ))
    .unwrap();
    serde_json::from_str(&s).unwrap()
}

fn v3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [
        a[0].as_f64().unwrap(),
        a[1].as_f64().unwrap(),
        a[2].as_f64().unwrap(),
    ]
}

fn vecf(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn mat(v: &Value) -> Mat {
    Mat::from_rows(&v.as_array().unwrap().iter().map(vecf).collect::<Vec<_>>())
}

/// (vectors.json key, our basis, scale from ours to theirs)
fn vector_bases() -> Vec<(&'static str, Basis, f64)> {
    vec![
        (
            "ambient_cube",
            Basis::from_name("ambient-cube").unwrap(),
            1.0,
        ),
        (
            "ico_linear_planar",
            Basis::from_name("ad-linear").unwrap(),
            1.0,
        ),
        (
            "ico_linear_sbb",
            Basis::from_name("ad-linear-sbb").unwrap(),
            1.0,
        ),
        ("ico_cos2", Basis::from_name("ad-cos2").unwrap(), 1.0),
        // rbf_table is the unnormalised 0.7c² + 0.3c⁴ (sum 1.76): ours × 1.76.
        (
            "rbf_table",
            Basis::from_name("ad-rbf").unwrap(),
            probepack::basis::RBF_SUM,
        ),
        ("rbf_pu", Basis::from_name("ad-rbf-talk").unwrap(), 1.0),
        ("bezier_sbb", Basis::from_name("ad-rgb").unwrap(), 1.0),
    ]
}

#[test]
fn geometry_matches_vectors() {
    let v = vectors();
    let c = &v["conventions"];
    let g = ico::geometry();
    for i in 0..12 {
        let e = v3(&c["vertices_unit"][i]);
        let t = v3(&c["tangent"][i]);
        let s = v3(&c["bitangent"][i]);
        for k in 0..3 {
            assert!((g.vertices[i][k] - e[k]).abs() < WEIGHT_TOL);
            assert!((g.tangent[i][k] - t[k]).abs() < WEIGHT_TOL, "tangent {i}");
            assert!(
                (g.bitangent[i][k] - s[k]).abs() < WEIGHT_TOL,
                "bitangent {i}"
            );
        }
    }
    for (f, tri) in FACES.iter().enumerate() {
        let e: Vec<usize> = c["faces"][f]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap() as usize)
            .collect();
        assert_eq!(&e[..], &tri[..], "face {f}");
    }
}

#[test]
fn directions_faces_barycentrics_and_sh3() {
    let v = vectors();
    for (k, dv) in v["directions"].as_array().unwrap().iter().enumerate() {
        let d = v3(&dv["d"]);
        let f = ico::face_of(d);
        let listed = dv["face"].as_u64().unwrap() as usize;
        let in_listed = ico::barycentrics(listed, d);
        if in_listed.iter().all(|&x| x > 1e-12) {
            assert_eq!(f, listed, "direction {k} {}", dv["name"]);
        } else {
            // On an edge or vertex either adjacent face is correct (rounding decides):
            // ours must contain d as well.
            let ours = ico::barycentrics(f, d);
            assert!(
                ours.iter().all(|&x| x > -WEIGHT_TOL),
                "direction {k}: face {f} {ours:?}"
            );
        }
        // The sign-bit reading is the other face on the boundary: it must contain d too.
        let f2 = dv["face_if_signbit_negative"].as_u64().unwrap() as usize;
        let b2 = ico::barycentrics(f2, d);
        assert!(b2.iter().all(|&x| x > -WEIGHT_TOL), "direction {k}");
        let b = ico::barycentrics(listed, d);
        let e = vecf(&dv["bary_sbb"]);
        let ep = vecf(&dv["bary_planar"]);
        let s: f64 = b.iter().sum();
        for i in 0..3 {
            assert!((b[i] - e[i]).abs() < WEIGHT_TOL, "direction {k}");
            assert!((b[i] / s - ep[i]).abs() < WEIGHT_TOL, "direction {k}");
        }
        let mut y = [0.0; 9];
        sh::eval(3, d, &mut y);
        for (i, e) in vecf(&dv["sh3"]).iter().enumerate() {
            assert!((y[i] - e).abs() < WEIGHT_TOL, "direction {k} sh {i}");
        }
    }
}

#[test]
fn weights_at_the_15_directions() {
    let v = vectors();
    let dirs = v["directions"].as_array().unwrap();
    for (key, basis, scale) in vector_bases() {
        let entries = v["bases"][key]["weights"].as_array().unwrap();
        assert_eq!(entries.len(), 15, "{key}");
        for e in entries {
            let k = e["direction"].as_u64().unwrap() as usize;
            let d = v3(&dirs[k]["d"]);
            let mut dense = vec![0.0; basis.len()];
            basis.eval_dense(d, &mut dense);
            let expect = vecf(&e["dense"]);
            for (i, (a, b)) in dense.iter().zip(&expect).enumerate() {
                assert!(
                    (a * scale - b).abs() < WEIGHT_TOL,
                    "{key} dir {k} w{i}: {} vs {b}",
                    a * scale
                );
            }
            // Sparse: exactly the non-zero ones (vectors snap |w| < 1e-14 to zero).
            let mut s = Sparse::default();
            basis.eval_sparse(d, &mut s);
            let nz: Vec<usize> = e["nonzero"]
                .as_array()
                .unwrap()
                .iter()
                .map(|p| p[0].as_u64().unwrap() as usize)
                .collect();
            for i in &nz {
                assert!(s.idx.contains(i), "{key} dir {k}: sparse misses {i}");
            }
            for (&i, &w) in s.idx.iter().zip(&s.w) {
                assert!(
                    nz.contains(&i) || w.abs() < WEIGHT_TOL,
                    "{key} dir {k}: extra {i}={w}"
                );
            }
            assert!(s.idx.len() <= basis.max_nonzero());
            let sum: f64 = dense.iter().sum::<f64>() * scale;
            assert!(
                (sum - e["sum"].as_f64().unwrap()).abs() < WEIGHT_TOL,
                "{key} dir {k}"
            );
        }
    }
}

#[test]
fn gram_projection_and_metrics_match_vectors() {
    let v = vectors();
    let sh3 = Basis::sh(3);
    for (key, basis, scale) in vector_bases() {
        let b = &v["bases"][key];
        let g = gram(&basis);
        let ge = mat(&b["gram"]);
        let diff = Mat {
            rows: g.rows,
            cols: g.cols,
            data: g.data.iter().map(|x| x * scale * scale).collect(),
        }
        .sub(&ge)
        .max_abs();
        assert!(diff < MATRIX_TOL, "{key} gram off by {diff:e}");
        let pb = cross_projection(&basis, &sh3);
        let pe = mat(&b["P_basis_from_sh3"]);
        let diff = Mat {
            rows: pb.matrix.rows,
            cols: pb.matrix.cols,
            data: pb.matrix.data.iter().map(|x| x / scale).collect(),
        }
        .sub(&pe)
        .max_abs();
        assert!(diff < MATRIX_TOL, "{key} P(basis<-sh3) off by {diff:e}");
        let ps = cross_projection(&sh3, &basis);
        let pe = mat(&b["P_sh3_from_basis"]);
        let diff = Mat {
            rows: ps.matrix.rows,
            cols: ps.matrix.cols,
            data: ps.matrix.data.iter().map(|x| x * scale).collect(),
        }
        .sub(&pe)
        .max_abs();
        assert!(diff < MATRIX_TOL, "{key} P(sh3<-basis) off by {diff:e}");
        let cond = b["cond_gram"].as_f64().unwrap();
        let ours = projection::solver(&basis).info().condition;
        assert!(
            (ours - cond).abs() < 1e-9 * cond,
            "{key} cond {ours} vs {cond}"
        );
        for (i, (p, c)) in vecf(&b["metric_plain"])
            .iter()
            .zip(vecf(&b["metric_cumulative"]))
            .enumerate()
        {
            let o = i + 2;
            assert!(
                (table::plain(&basis, o) - p).abs() < 1e-10 * p.max(1e-3),
                "{key} plain SH{o}"
            );
            assert!(
                (table::cumulative(&basis, o) - c).abs() < 1e-10 * c.max(1e-3),
                "{key} cumulative SH{o}"
            );
        }
    }
}

#[test]
fn two_independent_resolutions_agree() {
    let mut bases: Vec<Basis> = vector_bases().into_iter().map(|b| b.1).collect();
    bases.push(Basis::from_name("sg12").unwrap());
    bases.push(Basis::sh(5));
    for a in &bases {
        for b in [
            Basis::sh(4),
            a.clone(),
            Basis::from_name("ad-rgb").unwrap(),
            Basis::from_name("ambient-cube").unwrap(),
        ] {
            let s = inner_products(a, &b, Resolution::Standard);
            let f = inner_products(a, &b, Resolution::Fine);
            let d = s.sub(&f).max_abs();
            assert!(d < MATRIX_TOL, "{} x {}: {d:e}", a.name(), b.name());
        }
    }
}

#[test]
fn ambient_cube_gram_closed_form() {
    // diagonal ∫ x⁴ over a hemisphere = 2π/5, opposite faces 0, others ∫ x²y² over a
    // quarter... = π/15.
    let g = gram(&Basis::from_name("ambient-cube").unwrap());
    for i in 0..6 {
        for j in 0..6 {
            let e = if i == j {
                2.0 * PI / 5.0
            } else if i / 2 == j / 2 {
                0.0
            } else {
                PI / 15.0
            };
            assert!(
                (g.get(i, j) - e).abs() < MATRIX_TOL,
                "({i},{j}) {} vs {e}",
                g.get(i, j)
            );
        }
    }
}

#[test]
fn sh_is_orthonormal_to_order_9() {
    let g = gram(&Basis::sh(9));
    let d = g.sub(&Mat::identity(81)).max_abs();
    assert!(d < ORTHO_TOL, "{d:e}");
}

#[test]
fn partition_of_unity_rows_sum_to_one() {
    let mut rng = 12345u64;
    for name in [
        "ambient-cube",
        "ad-linear",
        "ad-cos2",
        "ad-rbf",
        "ad-rbf-talk",
    ] {
        let b = Basis::from_name(name).unwrap();
        assert!(b.is_partition_of_unity());
        let mut w = vec![0.0; b.len()];
        for _ in 0..10000 {
            let d = random_dir(&mut rng);
            b.eval_dense(d, &mut w);
            let s: f64 = w.iter().sum();
            assert!((s - 1.0).abs() < 1e-15, "{name}: {s}");
        }
        // Integrated: Σ_j G_ij = ∫ w_i dω, and Σ_i ∫ w_i = 4π.
        let g = gram(&b);
        let total: f64 = g.data.iter().sum();
        assert!((total - 4.0 * PI).abs() < MATRIX_TOL, "{name}: {total}");
    }
    assert!(!Basis::from_name("ad-rgb").unwrap().is_partition_of_unity());
    assert!(!Basis::from_name("ad-linear-sbb")
        .unwrap()
        .is_partition_of_unity());
}

fn random_dir(state: &mut u64) -> [f64; 3] {
    loop {
        let mut u = [0.0; 3];
        for x in u.iter_mut() {
            *state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *x = ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
        }
        let n = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        if n > 0.05 && n <= 1.0 {
            return [u[0] / n, u[1] / n, u[2] / n];
        }
    }
}

#[test]
fn face_lookup_equals_brute_force_on_a_million_directions() {
    let mut rng = 7u64;
    for _ in 0..1_000_000 {
        let d = random_dir(&mut rng);
        let f = ico::face_of(d);
        let bf = ico::face_of_brute_force(d);
        if f != bf {
            // Only allowed on a boundary, where both faces contain d.
            let b = ico::barycentrics(f, d);
            assert!(b.iter().all(|&x| x > -1e-15), "{d:?}: {f} vs {bf}");
        }
    }
}

/// Every edge (as the 30 distinct vertex pairs of the faces) and every vertex, with
/// ±0.0 variants of zero components: the face returned contains the point.
#[test]
fn face_lookup_on_edges_and_vertices_with_signed_zeros() {
    let g = ico::geometry();
    let mut edges = std::collections::BTreeSet::new();
    for t in FACES {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[0], t[2])] {
            edges.insert((a.min(b), a.max(b)));
        }
    }
    assert_eq!(edges.len(), 30);
    let mut pts = Vec::new();
    for &(a, b) in &edges {
        for k in 0..=16 {
            let t = k as f64 / 16.0;
            let p = ico::geometry().vertices[a].map(|x| x * (1.0 - t));
            let q = g.vertices[b].map(|x| x * t);
            pts.push([p[0] + q[0], p[1] + q[1], p[2] + q[2]]);
        }
    }
    pts.extend(g.vertices.iter().copied());
    pts.extend([
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 1.0],
        [1.0, 0.0, 1.0],
    ]);
    let mut all = Vec::new();
    for p in pts {
        // every sign combination, and -0.0 for zero components
        for s in 0..8 {
            let q = [0, 1, 2].map(|i| if s >> i & 1 == 1 { -p[i] } else { p[i] });
            all.push(q);
        }
    }
    for d in all {
        let f = ico::face_of(d);
        assert!(f < 20);
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let b = ico::barycentrics(f, d.map(|x| x / n));
        assert!(b.iter().all(|&x| x > -1e-14), "{d:?} -> face {f}: {b:?}");
    }
}

#[test]
fn lookup_is_finite_for_any_finite_nonzero_input() {
    let bases: Vec<Basis> = vector_bases().into_iter().map(|b| b.1).collect();
    for scale in [1e-300, 1e-20, 1.0, 1e20, 1e300] {
        for d in [
            [1.0, 0.0, 0.0],
            [-0.0, 1.0, -0.0],
            [0.3, -0.4, 0.5],
            [1.0, 1.0, 1.0],
        ] {
            let d = d.map(|x: f64| x * scale);
            let f = ico::face_of(d);
            assert!(f < 20);
            assert!(ico::barycentrics(f, d).iter().all(|x| x.is_finite()));
            // normalise without under/overflow: scale by the largest component first
            let m = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let e = d.map(|x| x / m);
            let n = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt();
            let u = e.map(|x| x / n);
            for b in &bases {
                let mut w = vec![0.0; b.len()];
                b.eval_dense(u, &mut w);
                assert!(w.iter().all(|x| x.is_finite()), "{} at {d:?}", b.name());
            }
        }
    }
}

/// Evaluates `basis` with coefficient vector `c` at `d`.
fn f_at(basis: &Basis, c: &[f64], d: [f64; 3]) -> f64 {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    basis.eval(c, d.map(|x| x / n))
}

/// Across every edge: value jump (C0) and derivative jump (C1), by one-sided finite
/// differences of step h; a kink leaves an O(1) derivative jump, smoothness an O(h) one.
fn edge_jumps(basis: &Basis, c: &[f64]) -> (f64, f64) {
    let g = ico::geometry();
    let (mut jump0, mut jump1) = (0.0f64, 0.0f64);
    let h = 1e-5;
    for (f, tri) in FACES.iter().enumerate() {
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let (va, vb) = (g.vertices[tri[a]], g.vertices[tri[b]]);
            // the face's third vertex tells which side is inside
            let vc = g.vertices[tri[3 - a - b]];
            let nrm = probepack::basis::cross3(va, vb);
            let side = if nrm[0] * vc[0] + nrm[1] * vc[1] + nrm[2] * vc[2] > 0.0 {
                1.0
            } else {
                -1.0
            };
            for k in 1..8 {
                let t = k as f64 / 8.0;
                let p = [0, 1, 2].map(|i| va[i] * (1.0 - t) + vb[i] * t);
                let at = |s: f64| f_at(basis, c, [0, 1, 2].map(|i| p[i] + side * s * nrm[i]));
                let _ = f;
                let (m2, m1, z, p1, p2) = (at(-2.0 * h), at(-h), at(0.0), at(h), at(2.0 * h));
                jump0 = jump0.max((p1 - m1).abs() / 2.0 - (p2 - m2).abs() / 4.0);
                let din = (p2 - p1) / h;
                let dout = (m1 - m2) / h;
                let _ = z;
                jump1 = jump1.max((din - dout).abs());
            }
        }
    }
    (jump0, jump1)
}

#[test]
fn linear_is_c0_and_bezier_is_c1_across_every_edge() {
    let mut rng = 99u64;
    let lin = Basis::from_name("ad-linear").unwrap();
    let bez = Basis::from_name("ad-rgb").unwrap();
    let c_lin: Vec<f64> = (0..12).map(|_| random_dir(&mut rng)[0]).collect();
    let c_bez: Vec<f64> = (0..36).map(|_| random_dir(&mut rng)[0]).collect();
    let (j0, j1) = edge_jumps(&lin, &c_lin);
    // C0: the value jump is at rounding level; the derivative jump is O(1) (a kink).
    assert!(j0 < 1e-9, "linear value jump {j0:e}");
    assert!(j1 > 1e-2, "linear should have a kink: {j1:e}");
    let (j0, j1) = edge_jumps(&bez, &c_bez);
    assert!(j0 < 1e-9, "bezier value jump {j0:e}");
    // C1: derivative jump O(h) = 1e-5 times the second derivative (~1).
    assert!(j1 < 1e-3, "bezier derivative jump {j1:e}");
}

#[test]
fn bezier_interpolates_vertex_values_and_derivatives() {
    let g = ico::geometry();
    let bez = Basis::from_name("ad-rgb").unwrap();
    let mut rng = 5u64;
    let c: Vec<f64> = (0..36).map(|_| random_dir(&mut rng)[1]).collect();
    // The hybrid term is C1 but not C2 at a vertex (it behaves as r²·g(θ)), so a central
    // difference of step h is off by O(h): allow 10h.
    let h = 1e-7;
    for i in 0..12 {
        let v = g.vertices[i];
        assert!(
            (bez.eval(&c, v) - c[3 * i]).abs() < 1e-14,
            "value at vertex {i}"
        );
        for (comp, dir) in [(1, g.tangent[i]), (2, g.bitangent[i])] {
            let fp = bez.eval(&c, probepack::basis::geodesic(v, dir, h));
            let fm = bez.eval(&c, probepack::basis::geodesic(v, dir, -h));
            let deriv = (fp - fm) / (2.0 * h);
            // central difference: O(h²) truncation, O(1e-16/h) rounding
            assert!(
                (deriv - c[3 * i + comp]).abs() < 10.0 * h,
                "vertex {i} comp {comp}: {deriv} vs {}",
                c[3 * i + comp]
            );
        }
    }
}

#[test]
fn bezier_reproduces_linear_functions_not_constants() {
    let g = ico::geometry();
    let bez = Basis::from_name("ad-rgb").unwrap();
    let a = [0.3, -1.2, 0.7];
    let dot = |u: [f64; 3]| a[0] * u[0] + a[1] * u[1] + a[2] * u[2];
    let mut c = vec![0.0; 36];
    for i in 0..12 {
        c[3 * i] = dot(g.vertices[i]);
        c[3 * i + 1] = dot(g.tangent[i]);
        c[3 * i + 2] = dot(g.bitangent[i]);
    }
    let mut rng = 1u64;
    let mut const_err = 0.0f64;
    let ones: Vec<f64> = (0..36)
        .map(|k| if k % 3 == 0 { 1.0 } else { 0.0 })
        .collect();
    for _ in 0..20000 {
        let d = random_dir(&mut rng);
        assert!((bez.eval(&c, d) - dot(d)).abs() < 1e-14);
        const_err = const_err.max((bez.eval(&ones, d) - 1.0).abs());
    }
    // The spec: the constant is not reproduced; max error 0.062.
    assert!((const_err - 0.062).abs() < 0.002, "{const_err}");
}

#[test]
fn projecting_a_basis_function_is_idempotent() {
    let mut rng = 3u64;
    let mut bases: Vec<Basis> = vector_bases().into_iter().map(|b| b.1).collect();
    bases.extend([
        Basis::sh(2),
        Basis::sh(3),
        Basis::sh(6),
        Basis::from_name("sg12").unwrap(),
        Basis::from_name("sg20:8").unwrap(),
    ]);
    for b in bases {
        let c: Vec<f64> = (0..b.len()).map(|_| random_dir(&mut rng)[2]).collect();
        let (p, info) = projection::project_fn(&b, |d| b.eval(&c, d));
        let err = p
            .iter()
            .zip(&c)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        // Condition number times integration error (~1e-15).
        assert!(
            err < 1e-12 * info.condition.max(1.0),
            "{}: {err:e}",
            b.name()
        );
    }
}

/// Printed precision of a published string: half a unit in its last digit.
fn half_ulp(printed: &str) -> f64 {
    let (mant, exp) = match printed.split_once('e') {
        Some((m, e)) => (m, e.parse::<i32>().unwrap()),
        None => (printed, 0),
    };
    let decimals = mant.split_once('.').map_or(0, |(_, f)| f.len()) as i32;
    0.5 * 10f64.powi(exp - decimals)
}

#[test]
fn published_table_is_reproduced() {
    // The spec's high-precision values for the three the paper mis-printed.
    let exceptions = [
        ("ad-linear", 2, 3.542313e-3),
        ("ad-rgb", 2, 3.858473e-4),
        ("ad-linear", 3, 0.1844469),
    ];
    let mut checked = 0;
    for name in ["ambient-cube", "ad-linear", "ad-cos2", "ad-rbf", "ad-rgb"] {
        let b = Basis::from_name(name).unwrap();
        for o in 2..=5 {
            let p = table::published(name, o).unwrap();
            let ours = if p.cumulative {
                table::cumulative(&b, o)
            } else {
                table::plain(&b, o)
            };
            if let Some(&(_, _, hp)) = exceptions.iter().find(|e| e.0 == name && e.1 == o) {
                assert!(
                    (ours - hp).abs() < 1e-6 * hp,
                    "{name} SH{o}: {ours} vs {hp}"
                );
                // and it really differs from the printed value beyond its precision
                assert!((ours - p.value).abs() > half_ulp(&p.printed));
            } else {
                assert!(
                    (ours - p.value).abs() <= half_ulp(&p.printed),
                    "{name} SH{o}: {ours} vs printed {}",
                    p.printed
                );
            }
            checked += 1;
        }
    }
    assert_eq!(checked, 20);
}

#[test]
fn plain_metric_matches_spec_table() {
    // spec/ambient-dice.md "plain" table (6-7 significant digits).
    let plain = [
        ("ambient-cube", [0.1082532f64, 1.735430, 3.162279, 4.358900]),
        ("ad-linear", [3.54231e-3, 0.184413, 2.00906, 3.60602]),
        ("ad-cos2", [2.22946e-3, 2.22946e-3, 2.00006, 3.60558]),
        ("ad-rbf", [3.97102e-4, 1.42600e-2, 2.00005, 3.60555]),
        ("ad-rgb", [2.72835e-4, 1.49009e-3, 2.77236e-2, 0.168740]),
    ];
    for (name, vals) in plain {
        let b = Basis::from_name(name).unwrap();
        for (i, e) in vals.iter().enumerate() {
            let o = i + 2;
            let ours = table::plain(&b, o);
            // 1e-6 relative, or half a unit of the table's 6 printed significant digits
            // where that is coarser.
            let printed = 0.5e-5 * 10f64.powi(e.log10().floor() as i32);
            assert!(
                (ours - e).abs() <= (1e-6 * e).max(printed),
                "{name} SH{o}: {ours} vs {e}"
            );
        }
    }
}

#[test]
fn matrices_build_fast_enough_to_cache_lazily() {
    // Not a timing test: a smoke check that the largest pair builds and is sane.
    let p = cross_projection(&Basis::from_name("ad-rgb").unwrap(), &Basis::sh(9));
    assert_eq!((p.matrix.rows, p.matrix.cols), (36, 81));
    assert!(p.matrix.data.iter().all(|x| x.is_finite()));
}
