//! Environment maps: geometry, exact texel integration and ground-truth irradiance,
//! each checked against an oracle computed independently here (closed forms, a
//! different order of integration, spec tables, round trips).

// Index loops mirror the texel formulas; the reference integrator keeps its state explicit.
#![allow(clippy::needless_range_loop, clippy::too_many_arguments)]

use probepack::envmap::{
    heat_colour, latlong_directions, write_heatmap_png, write_latlong_png, EnvMap, Layout,
    NonFinitePolicy, FACE_NAMES, MAX_TEXELS,
};
use probepack::Error;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// Rounding of a sum of ≤ 6·128² positive solid angles in f64.
const SOLID_ANGLE_SUM_TOL: f64 = 1e-12;
/// Per-texel agreement of the quadrature weight sum with the closed form (relative):
/// the integrand is analytic, the order-4 rule error is far below rounding.
const TEXEL_RULE_REL_TOL: f64 = 1e-13;
/// project_rhs vs closed-form per-texel SH integrals, relative to Σ|L|Ω·max|Y|.
const RHS_REL_TOL: f64 = 1e-13;
/// Irradiance of exactly representable maps (constant, hemisphere), relative to π.
const IRR_EXACT_REL_TOL: f64 = 1e-12;
/// Per-texel clamped-cosine weight vs the slow reference, relative to the texel's solid
/// angle (both are exact up to rounding and the reference's 1e-17·Ω panel tolerance).
const TEXEL_WEIGHT_REL_TOL: f64 = 1e-13;
/// Irradiance vs the slow independent reference, relative to Σ L Ω (the reference's
/// adaptive tolerance is 1e-13 of that; the claim in the docs is 1e-13).
const IRR_REF_REL_TOL: f64 = 1e-11;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/probes")
        .join(name)
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-envmap-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// SplitMix64, for reproducible random maps and directions.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn dir(&mut self) -> [f64; 3] {
        let y = 2.0 * self.next() - 1.0;
        let t = 2.0 * PI * self.next();
        let s = (1.0 - y * y).sqrt();
        [s * t.cos(), y, s * t.sin()]
    }
    fn texels(&mut self, n: usize) -> Vec<[f32; 3]> {
        (0..n)
            .map(|_| {
                [
                    self.next() as f32,
                    (4.0 * self.next()) as f32,
                    (self.next() * self.next()) as f32,
                ]
            })
            .collect()
    }
}

fn constant_cube(size: usize, v: f32) -> EnvMap {
    EnvMap::cube(size, std::array::from_fn(|_| vec![[v; 3]; size * size])).unwrap()
}

// ---------------------------------------------------------------- real SH up to band 2

const C0: f64 = 0.282_094_791_773_878_14; // 1/(2√π)
fn c1() -> f64 {
    (3.0 / (4.0 * PI)).sqrt()
}
fn c2() -> f64 {
    (15.0 / (4.0 * PI)).sqrt()
}
fn c3() -> f64 {
    (5.0 / (16.0 * PI)).sqrt()
}
fn c4() -> f64 {
    (15.0 / (16.0 * PI)).sqrt()
}

/// The nine real SH (z as polar axis; any orthonormal set serves here).
fn sh9(d: [f64; 3], out: &mut [f64]) {
    let [x, y, z] = d;
    out[0] = C0;
    out[1] = c1() * y;
    out[2] = c1() * z;
    out[3] = c1() * x;
    out[4] = c2() * x * y;
    out[5] = c2() * y * z;
    out[6] = c3() * (3.0 * z * z - 1.0);
    out[7] = c2() * x * z;
    out[8] = c4() * (x * x - y * y);
}

/// Closed-form ∫_texel Y_k dω for lat-long texel (i, j), in (θ, y) with dω = dθ dy and
/// x = √(1−y²) sin θ, z = −√(1−y²) cos θ.
fn sh9_texel_closed_form(i: usize, j: usize, w: usize, h: usize) -> [f64; 9] {
    let t0 = PI * (2.0 * i as f64 / w as f64 - 1.0);
    let t1 = PI * (2.0 * (i + 1) as f64 / w as f64 - 1.0);
    let ya = (PI * (j + 1) as f64 / h as f64).cos(); // lower y
    let yb = (PI * j as f64 / h as f64).cos(); // upper y
    let dt = t1 - t0;
    let s_sin = t0.cos() - t1.cos(); // ∫ sin θ
    let s_cos = t1.sin() - t0.sin(); // ∫ cos θ
    let s_sin2 = 0.5 * dt - 0.25 * ((2.0 * t1).sin() - (2.0 * t0).sin());
    let s_cos2 = 0.5 * dt + 0.25 * ((2.0 * t1).sin() - (2.0 * t0).sin());
    let s_sc = 0.5 * (t1.sin().powi(2) - t0.sin().powi(2));
    let prim = |f: &dyn Fn(f64) -> f64| f(yb) - f(ya);
    let i1 = prim(&|y| y);
    let iy = prim(&|y| 0.5 * y * y);
    let iy2 = prim(&|y| y * y * y / 3.0);
    let is = prim(&|y| 0.5 * (y * (1.0 - y * y).max(0.0).sqrt() + y.clamp(-1.0, 1.0).asin()));
    let iys = prim(&|y| -(1.0 - y * y).max(0.0).powf(1.5) / 3.0);
    let i1my2 = i1 - iy2; // ∫ (1 − y²) dy
    let x = s_sin * is;
    let z = -s_cos * is;
    let xy = s_sin * iys;
    let yz = -s_cos * iys;
    let xx = s_sin2 * i1my2;
    let zz = s_cos2 * i1my2;
    let xz = -s_sc * i1my2;
    let yy = dt * iy2;
    let one = dt * i1;
    [
        C0 * one,
        c1() * dt * iy,
        c1() * z,
        c1() * x,
        c2() * xy,
        c2() * yz,
        c3() * (3.0 * zz - one),
        c2() * xz,
        c4() * (xx - yy),
    ]
}

// ------------------------------------------------------------------------- geometry

#[test]
fn solid_angles_sum_to_four_pi_and_match_the_rule() {
    for (w, h) in [(4, 2), (7, 3), (16, 8), (256, 128), (3, 64)] {
        let map = EnvMap::latlong(w, h, vec![[0.0; 3]; w * h]).unwrap();
        // Order 4 suffices for small texels; the 90°-tall rows of tiny maps need more.
        let rule = map.texel_rule(if h >= 32 { 4 } else { 12 });
        let mut total = 0.0;
        for t in 0..map.texel_count() {
            let om = map.texel_solid_angle(t);
            // Independent closed form: Δθ·|y_j − y_{j+1}|.
            let j = t / w;
            let oracle = 2.0 * PI / w as f64
                * ((PI * j as f64 / h as f64).cos() - (PI * (j + 1) as f64 / h as f64).cos());
            assert!(
                (om - oracle).abs() <= 1e-15 + 1e-13 * oracle,
                "{w}x{h} t={t}"
            );
            let mut q = 0.0;
            rule.for_each_point(t, |_, wt| q += wt);
            assert!(
                (q - om).abs() <= TEXEL_RULE_REL_TOL * om,
                "{w}x{h} t={t}: {q} vs {om}"
            );
            total += om;
        }
        assert!(
            (total - 4.0 * PI).abs() < SOLID_ANGLE_SUM_TOL,
            "{w}x{h}: {total}"
        );
    }
    for n in [1, 2, 3, 16, 64] {
        let map = constant_cube(n, 0.0);
        let rule = map.texel_rule(if n >= 16 { 5 } else { 24 });
        let mut total = 0.0;
        for t in 0..map.texel_count() {
            let om = map.texel_solid_angle(t);
            // Independent closed form: Σ± atan(ab/√(1+a²+b²)) at the corners (this one
            // cancels, so it is only accurate to ~1e-16 absolute).
            let corner = |a: f64, b: f64| (a * b).atan2((1.0 + a * a + b * b).sqrt());
            let (c, r) = ((t % (n * n)) % n, (t % (n * n)) / n);
            let e = |k: usize| -1.0 + 2.0 * k as f64 / n as f64;
            let oracle =
                corner(e(c + 1), e(r + 1)) - corner(e(c), e(r + 1)) - corner(e(c + 1), e(r))
                    + corner(e(c), e(r));
            assert!(
                (om - oracle).abs() < 1e-15,
                "cube {n} t={t}: {om} vs {oracle}"
            );
            let mut q = 0.0;
            rule.for_each_point(t, |_, wt| q += wt);
            // A whole face as one texel (a, b ∈ [−1, 1]) is far from the integrand's
            // poles at a, b = ±i√(1+·) only by a factor ~1.4: geometric convergence is slow.
            let tol = if n == 1 { 1e-8 } else { TEXEL_RULE_REL_TOL };
            assert!((q - om).abs() <= tol * om, "cube {n} t={t}: {q} vs {om}");
            total += om;
        }
        assert!(
            (total - 4.0 * PI).abs() < SOLID_ANGLE_SUM_TOL,
            "cube {n}: {total}"
        );
    }
}

#[test]
fn latlong_mapping_matches_the_ict_formulas() {
    let (w, h) = (16, 8);
    let map = EnvMap::latlong(w, h, vec![[0.0; 3]; w * h]).unwrap();
    let dirs = latlong_directions(w, h);
    for t in 0..w * h {
        let (i, j) = (t % w, t / w);
        let (u, v) = ((i as f64 + 0.5) / w as f64, (j as f64 + 0.5) / h as f64);
        let th = PI * (2.0 * u - 1.0);
        let want = [
            (PI * v).sin() * th.sin(),
            (PI * v).cos(),
            -(PI * v).sin() * th.cos(),
        ];
        let got = map.texel_direction(t);
        for c in 0..3 {
            assert!((got[c] - want[c]).abs() < 1e-15 && (dirs[t][c] - want[c]).abs() < 1e-15);
        }
        // Inverse mapping from the README.
        let ui = 0.5 * (1.0 + want[0].atan2(-want[2]) / PI);
        let vi = want[1].acos() / PI;
        assert!((ui - u).abs() < 1e-14 && (vi - v).abs() < 1e-14);
        assert_eq!(map.texel_index(got), t);
    }
}

#[test]
fn cube_faces_follow_the_directx_table() {
    // D3D/GL cube-map face selection: (major axis, s-axis sc, t-axis tc) with
    // s = (sc/|ma| + 1)/2 (columns), t = (tc/|ma| + 1)/2 (rows, top to bottom).
    let table: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([1., 0., 0.], [0., 0., -1.], [0., -1., 0.]),
        ([-1., 0., 0.], [0., 0., 1.], [0., -1., 0.]),
        ([0., 1., 0.], [1., 0., 0.], [0., 0., 1.]),
        ([0., -1., 0.], [1., 0., 0.], [0., 0., -1.]),
        ([0., 0., 1.], [1., 0., 0.], [0., -1., 0.]),
        ([0., 0., -1.], [-1., 0., 0.], [0., -1., 0.]),
    ];
    let n = 4;
    let map = constant_cube(n, 0.0);
    for (f, (m, sc, tc)) in table.iter().enumerate() {
        for r in 0..n {
            for c in 0..n {
                let t = f * n * n + r * n + c;
                let s = (c as f64 + 0.5) / n as f64;
                let tt = (r as f64 + 0.5) / n as f64;
                let p: Vec<f64> = (0..3)
                    .map(|k| m[k] + (2.0 * s - 1.0) * sc[k] + (2.0 * tt - 1.0) * tc[k])
                    .collect();
                let l = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                let got = map.texel_direction(t);
                for k in 0..3 {
                    assert!((got[k] - p[k] / l).abs() < 1e-15, "face {f} ({c},{r})");
                }
                assert_eq!(map.texel_index(got), t);
            }
        }
    }
    // Top-left texel of +x looks towards +y, +z (D3D documentation figure).
    let d = map.texel_direction(0);
    assert!(d[0] > 0.0 && d[1] > 0.0 && d[2] > 0.0);
}

// ------------------------------------------------------------------- project_rhs

fn rhs_scale(map: &EnvMap) -> f64 {
    let ymax = 0.7; // ≥ max |Y_k| for k ≤ 8 (|Y_6| ≤ 2·√(5/16π) ≈ 0.631)
    (0..map.texel_count())
        .map(|t| {
            let p = map.texels()[t];
            (p[0].abs() + p[1].abs() + p[2].abs()) as f64 * map.texel_solid_angle(t)
        })
        .sum::<f64>()
        * ymax
}

#[test]
fn project_rhs_matches_closed_form_sh_integrals() {
    for (w, h) in [(256, 128), (12, 6)] {
        let mut rng = Rng(7 + w as u64);
        let map = EnvMap::latlong(w, h, rng.texels(w * h)).unwrap();
        let mut oracle = [[0.0f64; 3]; 9];
        for t in 0..w * h {
            let cf = sh9_texel_closed_form(t % w, t / w, w, h);
            let p = map.texels()[t];
            for k in 0..9 {
                for c in 0..3 {
                    oracle[k][c] += p[c] as f64 * cf[k];
                }
            }
        }
        let order = if w == 256 { 4 } else { 12 };
        let b = map.project_rhs(9, order, &sh9);
        let tol = RHS_REL_TOL * rhs_scale(&map);
        let worst = (0..27)
            .map(|q| (b[q / 3][q % 3] - oracle[q / 3][q % 3]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "project_rhs {w}x{h} order {order}: max |err| / scale = {:e}",
            worst / rhs_scale(&map)
        );
        for k in 0..9 {
            for c in 0..3 {
                let e = (b[k][c] - oracle[k][c]).abs();
                assert!(
                    e <= tol,
                    "{w}x{h} k={k} c={c}: {} vs {} (err {e:e})",
                    b[k][c],
                    oracle[k][c]
                );
            }
        }
    }
}

#[test]
fn project_rhs_of_a_constant_map_is_four_pi_times_the_mean() {
    let ll = EnvMap::latlong(64, 32, vec![[1.0; 3]; 64 * 32]).unwrap();
    let cb = constant_cube(16, 1.0);
    for map in [&ll, &cb] {
        let b = map.project_rhs(9, 4, &sh9);
        assert!((b[0][0] - 2.0 * PI.sqrt()).abs() < 1e-13, "{}", b[0][0]);
        for k in 1..9 {
            assert!(b[k][1].abs() < 1e-13, "k={k}: {}", b[k][1]);
        }
    }
}

#[test]
fn results_do_not_depend_on_thread_count() {
    let mut rng = Rng(99);
    let map = EnvMap::latlong(64, 32, rng.texels(64 * 32)).unwrap();
    let dirs: Vec<[f64; 3]> = (0..40).map(|_| rng.dir()).collect();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| (map.project_rhs(9, 4, &sh9), map.irradiance_many(&dirs)))
    };
    let (b1, e1) = run(1);
    let (b3, e3) = run(3);
    assert_eq!(format!("{b1:?}"), format!("{b3:?}"));
    assert_eq!(format!("{e1:?}"), format!("{e3:?}"));
    for (d, e) in dirs.iter().zip(&e1) {
        assert_eq!(map.irradiance(*d), *e);
    }
}

/// Lipschitz bounds (max tangential gradient on the unit sphere) of the nine SH above.
fn sh9_lipschitz() -> [f64; 9] {
    let (a, b, c, d) = (c1(), c2(), c3(), c4());
    [0.0, a, a, a, b, b, 6.0 * c, b, 2.0 * d]
}

#[test]
fn cube_and_latlong_projections_agree_within_the_discretisation_bound() {
    // f = 1 + 0.5 x + 0.3 y z; ∫ f Y_k is 2√π (k=0), 0.5·c1·4π/3 (x), 0.3·c2·4π/15 (yz).
    let f = |d: [f64; 3]| 1.0 + 0.5 * d[0] + 0.3 * d[1] * d[2];
    let lip_f = (0.25f64 + 0.09).sqrt(); // |(0.5, 0.3z, 0.3y)| ≤ √(0.25 + 0.09)
    let mut exact = [0.0; 9];
    exact[0] = 2.0 * PI.sqrt();
    exact[3] = 0.5 * c1() * 4.0 * PI / 3.0;
    exact[5] = 0.3 * c2() * 4.0 * PI / 15.0;
    // Fill each texel with f's exact texel mean (order-8 rule), so the map is the L²
    // projection of f onto piecewise constants; then for each k,
    // |b_k − ∫ f Y_k| = |Σ_t ∫_t (f − f̄_t)(Y_k − Ȳ_k)| ≤ 4π · L_f · L_k · diam².
    let fill = |map: &EnvMap| -> Vec<[f32; 3]> {
        let rule = map.texel_rule(8);
        (0..map.texel_count())
            .map(|t| {
                let mut s = 0.0;
                rule.for_each_point(t, |d, w| s += w * f(d));
                let v = (s / map.texel_solid_angle(t)) as f32;
                [v; 3]
            })
            .collect()
    };
    let (w, h) = (128, 64);
    let ll0 = EnvMap::latlong(w, h, vec![[0.0; 3]; w * h]).unwrap();
    let ll = EnvMap::latlong(w, h, fill(&ll0)).unwrap();
    let n = 32;
    let cb0 = constant_cube(n, 0.0);
    let tex = fill(&cb0);
    let faces: [Vec<[f32; 3]>; 6] =
        std::array::from_fn(|k| tex[k * n * n..(k + 1) * n * n].to_vec());
    let cb = EnvMap::cube(n, faces).unwrap();
    let diam_ll = PI / h as f64 + 2.0 * PI / w as f64;
    let diam_cb = 2.0 * (2f64.sqrt() / n as f64).asin();
    // f32 storage of the means adds ≤ 4π·|Y|max·|f|max·2⁻²⁴.
    let f32_slack = 4.0 * PI * 0.7 * 2.0 * 6e-8;
    let bl = ll.project_rhs(9, 4, &sh9);
    let bc = cb.project_rhs(9, 4, &sh9);
    let lip = sh9_lipschitz();
    for k in 0..9 {
        let bound_ll = 4.0 * PI * lip_f * lip[k] * diam_ll * diam_ll + f32_slack;
        let bound_cb = 4.0 * PI * lip_f * lip[k] * diam_cb * diam_cb + f32_slack;
        assert!(
            (bl[k][0] - exact[k]).abs() <= bound_ll,
            "latlong k={k}: {} vs {}",
            bl[k][0],
            exact[k]
        );
        assert!(
            (bc[k][0] - exact[k]).abs() <= bound_cb,
            "cube k={k}: {} vs {}",
            bc[k][0],
            exact[k]
        );
        assert!((bl[k][0] - bc[k][0]).abs() <= bound_ll + bound_cb);
    }
}

// -------------------------------------------------------------------- irradiance

#[test]
fn irradiance_of_a_constant_map_is_pi() {
    let mut rng = Rng(3);
    let maps = [
        EnvMap::latlong(256, 128, vec![[1.0; 3]; 256 * 128]).unwrap(),
        EnvMap::latlong(9, 4, vec![[1.0; 3]; 36]).unwrap(),
        EnvMap::latlong(1, 2, vec![[1.0; 3]; 2]).unwrap(),
        constant_cube(8, 1.0),
        constant_cube(1, 1.0),
    ];
    let mut dirs: Vec<[f64; 3]> = (0..20).map(|_| rng.dir()).collect();
    dirs.extend([
        [0., 1., 0.],
        [0., -1., 0.],
        [1., 0., 0.],
        [0., 0., 1.],
        [1., 1e-12, 0.],
    ]);
    for (m, map) in maps.iter().enumerate() {
        for d in &dirs {
            let e = map.irradiance(*d);
            for v in e {
                assert!(
                    (v - PI).abs() < IRR_EXACT_REL_TOL * PI,
                    "map {m} n={d:?}: {v}"
                );
            }
        }
    }
}

#[test]
fn irradiance_of_the_upper_hemisphere_is_pi_one_plus_cos_over_two() {
    let (w, h) = (64, 32);
    let ll: Vec<[f32; 3]> = (0..w * h)
        .map(|t| if t / w < h / 2 { [1.0; 3] } else { [0.0; 3] })
        .collect();
    let ll = EnvMap::latlong(w, h, ll).unwrap();
    let n = 8;
    let faces: [Vec<[f32; 3]>; 6] = std::array::from_fn(|f| {
        (0..n * n)
            .map(|t| {
                let upper = match f {
                    2 => true,
                    3 => false,
                    _ => t / n < n / 2, // rows from top: b < 0 ⇔ y > 0 on side faces
                };
                if upper {
                    [1.0; 3]
                } else {
                    [0.0; 3]
                }
            })
            .collect()
    });
    let cb = EnvMap::cube(n, faces).unwrap();
    let mut rng = Rng(5);
    let mut dirs: Vec<[f64; 3]> = (0..20).map(|_| rng.dir()).collect();
    dirs.extend([
        [0., 1., 0.],
        [0., -1., 0.],
        [1., 0., 0.],
        [0., 0., -1.],
        [0.6, 0.8, 0.],
    ]);
    for map in [&ll, &cb] {
        for d in &dirs {
            // Uniform sky: E = π (1 + cos α)/2, α the angle between n and +y.
            let want = 0.5 * PI * (1.0 + d[1]);
            let e = map.irradiance(*d)[0];
            assert!(
                (e - want).abs() < IRR_EXACT_REL_TOL * PI,
                "{:?} n={d:?}: {e} vs {want}",
                map.layout()
            );
        }
        assert!((map.irradiance([0., 1., 0.])[0] - PI).abs() < 1e-13);
        assert!(map.irradiance([0., -1., 0.])[0].abs() < 1e-13);
        assert!((map.irradiance([1., 0., 0.])[0] - 0.5 * PI).abs() < 1e-13);
    }
}

/// Slow reference for a lat-long texel, integrating in the other order: the inner θ
/// integral of the clamped sinusoid c + A sin(θ − θ_b) in closed form, the outer y
/// integral by blind adaptive Simpson (no knowledge of the kinks).
fn ref_latlong_texel(n: [f64; 3], i: usize, j: usize, w: usize, h: usize, tol: f64) -> f64 {
    let t0 = PI * (2.0 * i as f64 / w as f64 - 1.0);
    let t1 = PI * (2.0 * (i + 1) as f64 / w as f64 - 1.0);
    let ylo = (PI * (j + 1) as f64 / h as f64).cos();
    let yhi = (PI * j as f64 / h as f64).cos();
    let inner = |y: f64| -> f64 {
        // n·ω = n_y y + s (n_x sin θ − n_z cos θ), s = √(1 − y²).
        let s = (1.0 - y * y).max(0.0).sqrt();
        let c = n[1] * y;
        let (p, q) = (s * n[0], -s * n[2]); // p sin θ + q cos θ
        let g = |t: f64| c + p * t.sin() + q * t.cos();
        let prim = |t: f64| c * t - p * t.cos() + q * t.sin();
        // Zeros of g in (t0, t1): p sin θ + q cos θ = −c.
        let a = p.hypot(q);
        let mut cuts = vec![t0, t1];
        if a > 0.0 && (c / a).abs() < 1.0 {
            let ph = q.atan2(p); // p sin θ + q cos θ = a sin(θ + ph)
            let r = (-c / a).asin();
            for base in [r - ph, PI - r - ph] {
                for k in -3..=3 {
                    let t = base + 2.0 * PI * k as f64;
                    if t > t0 && t < t1 {
                        cuts.push(t);
                    }
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        let mut s_ = 0.0;
        for k in 0..cuts.len() - 1 {
            let (lo, hi) = (cuts[k], cuts[k + 1]);
            if g(0.5 * (lo + hi)) > 0.0 {
                s_ += prim(hi) - prim(lo);
            }
        }
        s_
    };
    adaptive_simpson(&inner, ylo, yhi, tol, 40)
}

fn adaptive_simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64, depth: u32) -> f64 {
    fn rec(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        tol: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        let diff = (left + right - whole).abs();
        // Absolute tolerance per panel (not halved), or rounding-level agreement.
        if depth == 0 || diff <= 15.0 * tol || diff <= 1e-14 * (left + right).abs() {
            return left + right + (left + right - whole) / 15.0;
        }
        rec(f, a, m, fa, flm, fm, left, tol, depth - 1)
            + rec(f, m, b, fm, frm, fb, right, tol, depth - 1)
    }
    let (fa, fb, fm) = (f(a), f(b), f(0.5 * (a + b)));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    rec(f, a, b, fa, fm, fb, whole, tol, depth)
}

/// Slow reference for a cube texel: dω·(n·ω)₊ = (α + β a + γ b)₊ / (1 + a² + b²)² da db;
/// inner a-integral in closed form, outer b-integral by blind adaptive Simpson.
fn ref_cube_texel(nrm: [f64; 3], t: usize, n: usize, tol: f64) -> f64 {
    let frames: [[[f64; 3]; 3]; 6] = [
        [[1., 0., 0.], [0., 0., -1.], [0., -1., 0.]],
        [[-1., 0., 0.], [0., 0., 1.], [0., -1., 0.]],
        [[0., 1., 0.], [1., 0., 0.], [0., 0., 1.]],
        [[0., -1., 0.], [1., 0., 0.], [0., 0., -1.]],
        [[0., 0., 1.], [1., 0., 0.], [0., -1., 0.]],
        [[0., 0., -1.], [-1., 0., 0.], [0., -1., 0.]],
    ];
    let (f, r, c) = (t / (n * n), (t % (n * n)) / n, t % n);
    let e = |k: usize| -1.0 + 2.0 * k as f64 / n as f64;
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let [m, u, v] = frames[f];
    let (al, be, ga) = (dot(nrm, m), dot(nrm, u), dot(nrm, v));
    let (a0, a1) = (e(c), e(c + 1));
    let inner = |b: f64| -> f64 {
        let cc = 1.0 + b * b; // c²
        let k = al + ga * b; // integrand (k + β a)/(c² + a²)²
        let sq = cc.sqrt();
        let prim = |a: f64| {
            let q = cc + a * a;
            k * (a / (2.0 * cc * q) + (a / sq).atan() / (2.0 * cc * sq)) - be / (2.0 * q)
        };
        let mut lo = a0;
        let mut hi = a1;
        if be != 0.0 {
            let z = -k / be;
            if be > 0.0 {
                lo = lo.max(z);
            } else {
                hi = hi.min(z);
            }
        } else if k <= 0.0 {
            return 0.0;
        }
        if hi > lo {
            prim(hi) - prim(lo)
        } else {
            0.0
        }
    };
    adaptive_simpson(&inner, e(r), e(r + 1), tol, 40)
}

#[test]
fn irradiance_matches_a_slow_independent_reference() {
    let mut rng = Rng(11);
    let mut dirs: Vec<[f64; 3]> = (0..6).map(|_| rng.dir()).collect();
    // Hard cases: horizon through the poles, grazing the poles, along a parallel,
    // through texel corners.
    dirs.extend([
        [0., 0., 1.],
        [1., 1e-9, 0.],
        [1e-9, 1., 0.],
        [0.3, -1e-7, 0.9],
        [1., 1., 1.],
        [(PI / 7.0).cos(), 0.0, (PI / 7.0).sin()],
    ]);
    // Horizons through two opposite corners of a 12×6 texel (also corners at 24×12).
    let corner = |i: usize, j: usize| {
        let (t, p) = (PI * (2.0 * i as f64 / 12.0 - 1.0), PI * j as f64 / 6.0);
        [p.sin() * t.sin(), p.cos(), -p.sin() * t.cos()]
    };
    for (i, j) in [(3, 1), (7, 4), (0, 2)] {
        let (p, q) = (corner(i, j), corner(i + 1, j + 1));
        dirs.push([
            p[1] * q[2] - p[2] * q[1],
            p[2] * q[0] - p[0] * q[2],
            p[0] * q[1] - p[1] * q[0],
        ]);
    }
    for (w, h) in [(12, 6), (24, 12), (5, 3)] {
        let map = EnvMap::latlong(w, h, rng.texels(w * h)).unwrap();
        let scale: f64 = (0..w * h)
            .map(|t| map.texels()[t][1] as f64 * map.texel_solid_angle(t))
            .sum();
        for d in &dirs {
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let nn = [d[0] / l, d[1] / l, d[2] / l];
            let mut want = 0.0;
            let mut worst_t: f64 = 0.0;
            for t in 0..w * h {
                let wt =
                    ref_latlong_texel(nn, t % w, t / w, w, h, 1e-17 * map.texel_solid_angle(t));
                assert!(
                    (map.texel_cosine_weight(t, *d) - wt).abs()
                        <= TEXEL_WEIGHT_REL_TOL * map.texel_solid_angle(t),
                    "{w}x{h} n={d:?} t={t}: {} vs {wt}",
                    map.texel_cosine_weight(t, *d)
                );
                worst_t = worst_t
                    .max((map.texel_cosine_weight(t, *d) - wt).abs() / map.texel_solid_angle(t));
                want += map.texels()[t][1] as f64 * wt;
            }
            let got = map.irradiance(*d)[1];
            eprintln!(
                "{w}x{h} n={d:?}: |E − ref|/ΣLΩ = {:e}, worst texel |w − ref|/Ω = {worst_t:e}",
                (got - want).abs() / scale
            );
            assert!(
                (got - want).abs() <= IRR_REF_REL_TOL * scale,
                "{w}x{h} n={d:?}: {got} vs {want}"
            );
        }
    }
    for n in [3, 6] {
        let faces: [Vec<[f32; 3]>; 6] = std::array::from_fn(|_| rng.texels(n * n));
        let map = EnvMap::cube(n, faces).unwrap();
        let scale: f64 = (0..map.texel_count())
            .map(|t| map.texels()[t][0] as f64 * map.texel_solid_angle(t))
            .sum();
        for d in &dirs {
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let nn = [d[0] / l, d[1] / l, d[2] / l];
            let mut want = 0.0;
            for t in 0..map.texel_count() {
                let wt = ref_cube_texel(nn, t, n, 1e-17 * map.texel_solid_angle(t));
                assert!(
                    (map.texel_cosine_weight(t, *d) - wt).abs()
                        <= TEXEL_WEIGHT_REL_TOL * map.texel_solid_angle(t),
                    "cube {n} n={d:?} t={t}: {} vs {wt}",
                    map.texel_cosine_weight(t, *d)
                );
                want += map.texels()[t][0] as f64 * wt;
            }
            let got = map.irradiance(*d)[0];
            assert!(
                (got - want).abs() <= IRR_REF_REL_TOL * scale,
                "cube {n} n={d:?}: {got} vs {want}"
            );
        }
    }
}

// ------------------------------------------------------------------------- files

#[test]
fn the_real_probes_load() {
    for name in ["grace.hdr", "pisa.hdr", "uffizi.hdr"] {
        let (map, stats) = EnvMap::read(&data(name), NonFinitePolicy::Reject).unwrap();
        assert_eq!(
            map.layout(),
            Layout::LatLong {
                width: 256,
                height: 128
            },
            "{name}"
        );
        assert_eq!(stats.non_finite, 0);
        assert_eq!(stats.negative, 0, "RGBE cannot encode negatives");
        assert!(map
            .texels()
            .iter()
            .flatten()
            .all(|v| v.is_finite() && *v >= 0.0));
        let max = map.texels().iter().flatten().fold(0.0f32, |a, &b| a.max(b));
        if name == "grace.hdr" {
            assert!(max > 1000.0, "grace's sun: max {max}");
        } else {
            assert!(max > 1.0, "{name}: max {max}");
        }
        // Irradiance is positive and bounded by π·max.
        let e = map.irradiance([0.0, 1.0, 0.0]);
        assert!(e.iter().all(|&v| v > 0.0 && v < PI * max as f64));
    }
}

#[test]
fn exr_round_trip_f32_and_f16() {
    let dir = tmpdir("exr");
    let (w, h) = (16usize, 8usize);
    let val = |x: usize, y: usize| {
        [
            x as f32 * 0.25 + 0.5,
            y as f32 * 1.5,
            (x * y) as f32 * 0.125,
        ]
    };
    let p32 = dir.join("map32.exr");
    exr::prelude::write_rgb_file(&p32, w, h, |x, y| {
        let v = val(x, y);
        (v[0], v[1], v[2])
    })
    .unwrap();
    let (map, stats) = EnvMap::read(&p32, NonFinitePolicy::Reject).unwrap();
    assert_eq!(
        map.layout(),
        Layout::LatLong {
            width: w,
            height: h
        }
    );
    assert_eq!(stats.non_finite + stats.negative, 0);
    for t in 0..w * h {
        assert_eq!(map.texels()[t], val(t % w, t / w), "texel {t}");
    }
    // f16 channels with an alpha channel (ignored): values are exact in f16.
    let p16 = dir.join("map16.exr");
    exr::prelude::write_rgba_file(&p16, w, h, |x, y| {
        let v = val(x, y);
        let f = half::f16::from_f32;
        (f(v[0]), f(v[1]), f(v[2]), f(1.0))
    })
    .unwrap();
    let (map16, _) = EnvMap::read(&p16, NonFinitePolicy::Reject).unwrap();
    assert_eq!(map16.texels(), map.texels());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exr_non_finite_and_negative_values_follow_the_policy() {
    let dir = tmpdir("nan");
    let p = dir.join("bad.exr");
    exr::prelude::write_rgb_file(&p, 8, 4, |x, y| match (x, y) {
        (3, 2) => (1.0f32, f32::NAN, 1.0f32),
        (5, 1) => (f32::INFINITY, 1.0, 1.0),
        (0, 0) => (-0.5, 1.0, 1.0),
        _ => (1.0, 1.0, 1.0),
    })
    .unwrap();
    let err = EnvMap::read(&p, NonFinitePolicy::Reject).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, Error::NonFinite { .. }), "{msg}");
    assert!(msg.contains("bad.exr") && msg.contains("x 5, y 1"), "{msg}");
    let (map, stats) = EnvMap::read(&p, NonFinitePolicy::Zero).unwrap();
    assert_eq!(stats.non_finite, 2);
    assert_eq!(stats.negative, 1);
    assert_eq!(stats.most_negative, -0.5);
    assert_eq!(map.texels()[2 * 8 + 3], [1.0, 0.0, 1.0]);
    assert_eq!(map.texels()[8 + 5], [0.0, 1.0, 1.0]);
    assert_eq!(map.texels()[0], [-0.5, 1.0, 1.0], "negatives are kept");
    let mut m = map.clone();
    assert_eq!(m.clamp_negative(), 1);
    assert_eq!(m.texels()[0], [0.0, 1.0, 1.0]);
    // In-memory constructor rejects non-finite texels too.
    assert!(matches!(
        EnvMap::latlong(2, 2, vec![[0.0, f32::NAN, 0.0]; 4]),
        Err(Error::NonFinite { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn exr_without_rgb_is_rejected_naming_the_file() {
    let dir = tmpdir("lum");
    let p = dir.join("lum.exr");
    use exr::prelude::*;
    let px = SpecificChannels::build()
        .with_channel("Y")
        .with_pixel_fn(|_| (0.5f32,));
    Image::from_channels((8, 4), px)
        .write()
        .to_file(&p)
        .unwrap();
    let msg = EnvMap::read(&p, NonFinitePolicy::Reject)
        .unwrap_err()
        .to_string();
    assert!(msg.contains("lum.exr") && msg.contains("no R"), "{msg}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn damaged_files_give_errors_naming_the_file() {
    let dir = tmpdir("damaged");
    let good = std::fs::read(data("grace.hdr")).unwrap();
    let header_len = good.windows(2).position(|w| w == b"\n\n").unwrap() + 2;
    for len in [
        0,
        5,
        11,
        header_len - 3,
        header_len,
        header_len + 20,
        good.len() / 2,
        good.len() - 1,
    ] {
        let p = dir.join(format!("cut{len}.hdr"));
        std::fs::write(&p, &good[..len]).unwrap();
        let err = EnvMap::read(&p, NonFinitePolicy::Reject)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("cut{len}.hdr")), "{len}: {err}");
    }
    let garbage: Vec<u8> = (0..4000u32)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    for name in ["garbage.exr", "garbage.hdr"] {
        let p = dir.join(name);
        std::fs::write(&p, &garbage).unwrap();
        let err = EnvMap::read(&p, NonFinitePolicy::Reject)
            .unwrap_err()
            .to_string();
        assert!(err.contains(name), "{err}");
    }
    // EXR magic followed by garbage.
    let p = dir.join("magic.exr");
    let mut bytes = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    bytes.extend(&garbage);
    std::fs::write(&p, &bytes).unwrap();
    assert!(EnvMap::read(&p, NonFinitePolicy::Reject)
        .unwrap_err()
        .to_string()
        .contains("magic.exr"));
    // Right content, wrong extension; and the wrong decoder for the content.
    for name in ["grace.png", "grace.exr", "noext"] {
        let p = dir.join(name);
        std::fs::write(&p, &good).unwrap();
        let err = EnvMap::read(&p, NonFinitePolicy::Reject)
            .unwrap_err()
            .to_string();
        assert!(err.contains(name), "{err}");
    }
    // Absurd sizes are refused from the header, before allocating.
    for (hh, ww) in [(100_000u64, 100_000u64), (4096, 8192)] {
        let p = dir.join(format!("huge{ww}.hdr"));
        let mut b = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n".to_vec();
        b.extend(format!("-Y {hh} +X {ww}\n").as_bytes());
        b.extend([2, 2, 0, 0]);
        std::fs::write(&p, &b).unwrap();
        let err = EnvMap::read(&p, NonFinitePolicy::Reject)
            .unwrap_err()
            .to_string();
        assert!(err.contains(&format!("huge{ww}.hdr")), "{err}");
        assert!(
            (hh * ww) as usize > MAX_TEXELS || err.contains("bytes"),
            "{err}"
        );
    }
    // An EXR whose dataWindow claims 2³⁰ × 2³⁰ texels.
    let p = dir.join("hugewin.exr");
    exr::prelude::write_rgb_file(&p, 8, 4, |_, _| (1f32, 1f32, 1f32)).unwrap();
    let mut b = std::fs::read(&p).unwrap();
    let key = b"dataWindow\0box2i\0";
    let at = b.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
    b[at + 8..at + 12].copy_from_slice(&(1i32 << 30).to_le_bytes());
    b[at + 12..at + 16].copy_from_slice(&(1i32 << 30).to_le_bytes());
    std::fs::write(&p, &b).unwrap();
    let err = EnvMap::read(&p, NonFinitePolicy::Reject)
        .unwrap_err()
        .to_string();
    assert!(err.contains("hugewin.exr"), "{err}");
    // A missing file.
    assert!(
        EnvMap::read(&dir.join("missing.hdr"), NonFinitePolicy::Reject)
            .unwrap_err()
            .to_string()
            .contains("missing.hdr")
    );
    // A 3:1 image is neither lat-long nor a cross.
    let p = dir.join("wide.exr");
    exr::prelude::write_rgb_file(&p, 12, 4, |_, _| (1f32, 1f32, 1f32)).unwrap();
    let err = EnvMap::read(&p, NonFinitePolicy::Reject)
        .unwrap_err()
        .to_string();
    assert!(err.contains("wide.exr") && err.contains("12×4"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cube_maps_read_from_a_cross_and_from_six_faces() {
    let dir = tmpdir("cube");
    let n = 4usize;
    // Each texel stores (face, col, row) of the face it should land on.
    let blocks = [(2usize, 1usize), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
    let cross = dir.join("cross.exr");
    exr::prelude::write_rgb_file(&cross, 4 * n, 3 * n, |x, y| {
        let (bx, by) = (x / n, y / n);
        match blocks.iter().position(|&b| b == (bx, by)) {
            Some(f) => (f as f32, (x % n) as f32, (y % n) as f32),
            None => (-1.0, -1.0, -1.0),
        }
    })
    .unwrap();
    let (map, _) = EnvMap::read(&cross, NonFinitePolicy::Reject).unwrap();
    assert_eq!(map.layout(), Layout::Cube { size: n });
    for t in 0..map.texel_count() {
        let (f, r, c) = (t / (n * n), (t % (n * n)) / n, t % n);
        assert_eq!(map.texels()[t], [f as f32, c as f32, r as f32], "texel {t}");
    }
    // Neighbouring blocks of the cross are neighbouring directions: the right column
    // of +z meets the left column of +x, the bottom row of +y meets the top row of +z.
    let texel_angle = 2.0 * (2f64.sqrt() / n as f64).asin();
    let ang = |a: [f64; 3], b: [f64; 3]| {
        (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            .clamp(-1.0, 1.0)
            .acos()
    };
    for r in 0..n {
        let pz = map.texel_direction(4 * n * n + r * n + (n - 1));
        let px = map.texel_direction(r * n);
        assert!(ang(pz, px) < texel_angle, "row {r}");
        let py = map.texel_direction(2 * n * n + (n - 1) * n + r);
        let pz_top = map.texel_direction(4 * n * n + r);
        assert!(ang(py, pz_top) < texel_angle, "col {r}");
    }
    // Six faces in a folder, as .exr and .hdr.
    let faces = dir.join("faces");
    std::fs::create_dir_all(&faces).unwrap();
    for (f, name) in FACE_NAMES.iter().enumerate() {
        let p = faces.join(format!("{name}.exr"));
        exr::prelude::write_rgb_file(&p, n, n, |x, y| (f as f32, x as f32, y as f32)).unwrap();
    }
    let (map2, _) = EnvMap::read(&faces, NonFinitePolicy::Reject).unwrap();
    assert_eq!(map2.texels(), map.texels());
    std::fs::remove_file(faces.join("nz.exr")).unwrap();
    let err = EnvMap::read(&faces, NonFinitePolicy::Reject)
        .unwrap_err()
        .to_string();
    assert!(err.contains("nz"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn png_writers_round_trip() {
    let dir = tmpdir("png");
    let p = dir.join("ll.png");
    let rgb = vec![[0.0, 0.5, 1.0], [2.0, 0.25, 0.0], [0.0; 3], [1.0; 3]];
    write_latlong_png(&p, 2, 2, &rgb, 0.0).unwrap();
    let img = image::open(&p).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (2, 2));
    // sRGB(0.5) = 0.7354 → 188; sRGB(0.25) = 0.5371 → 137; 2.0 clamps to 255.
    assert_eq!(img.get_pixel(0, 0).0, [0, 188, 255]);
    assert_eq!(img.get_pixel(1, 0).0, [255, 137, 0]);
    write_latlong_png(&p, 2, 2, &rgb, -1.0).unwrap();
    let img = image::open(&p).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(1, 0).0[0], 255, "2.0 · 2⁻¹ = 1");
    assert_eq!(img.get_pixel(0, 0).0[2], 188, "1.0 · 2⁻¹ = 0.5");
    let h = dir.join("heat.png");
    write_heatmap_png(&h, 3, 1, &[0.0, 10.0, f32::NAN], 10.0).unwrap();
    let img = image::open(&h).unwrap().to_rgb8();
    assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
    assert_eq!(img.get_pixel(1, 0).0, [255, 255, 255]);
    assert_eq!(img.get_pixel(2, 0).0, [255, 0, 255]);
    assert_eq!(
        heat_colour(5.0, 10.0),
        [0, 255, 0],
        "the ramp's midpoint is green"
    );
    assert!(write_heatmap_png(&h, 2, 2, &[0.0; 3], 1.0).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The exact irradiance fit reports its normals as it goes (every
/// `IRRADIANCE_TICK`, up to the rule's size), and a map computes the irradiance at a
/// rule once: a second encoding on the same rule (SH2 after SH3) ticks no more and gets
/// bit for bit the coefficients a fresh map gives.
#[test]
fn irradiance_fit_ticks_and_shares_its_rule_between_encodings() {
    use probepack::envmap::IRRADIANCE_TICK;
    use probepack::envproj::project_irradiance_with;
    use std::sync::Mutex;
    let mut rng = Rng(11);
    let texels: Vec<[f32; 3]> = (0..32 * 16)
        .map(|_| {
            [
                rng.next() as f32,
                rng.next() as f32,
                4.0 * rng.next() as f32,
            ]
        })
        .collect();
    let map = EnvMap::latlong(32, 16, texels).unwrap();
    let ticks = Mutex::new(Vec::new());
    let tick = |d: usize, t: usize| ticks.lock().unwrap().push((d, t));
    let sh3 = "sh3".parse().unwrap();
    let sh2 = "sh2".parse().unwrap();
    project_irradiance_with(&map, &sh3, &tick);
    let mut got = std::mem::take(&mut *ticks.lock().unwrap());
    got.sort();
    let total = got.last().unwrap().1;
    assert!(total > IRRADIANCE_TICK, "a rule of {total} points");
    assert_eq!(got.len(), total.div_ceil(IRRADIANCE_TICK));
    assert!(got.iter().all(|&(_, t)| t == total));
    // Counts done so far, from whichever thread finished a chunk: distinct, at most a
    // chunk apart, the last one the whole rule.
    assert!(got
        .windows(2)
        .all(|w| w[0].0 < w[1].0 && w[1].0 - w[0].0 <= IRRADIANCE_TICK));
    assert!(got[0].0 <= IRRADIANCE_TICK);
    let (shared, _) = project_irradiance_with(&map, &sh2, &tick);
    assert!(
        ticks.lock().unwrap().is_empty(),
        "SH2 re-evaluated SH3's rule"
    );
    let (fresh, _) = project_irradiance_with(&map.clone(), &sh2, &|_, _| {});
    assert_eq!(shared, fresh);
}
