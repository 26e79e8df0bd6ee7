//! Stability battery: every case as a test with its documented bound (the bounds are
//! the named consts of `probepack::stability::cases`), plus independent oracles for the
//! pieces the cases rely on (QR least squares, brute-force NNLS, closed-form caps,
//! Parseval, the spec's condition numbers).

use nalgebra::DMatrix;
use probepack::basis::{sg_axes, Basis};
use probepack::linalg::Mat;
use probepack::projection::{cross_projection, gram, project_fn, rule_for, Resolution};
use probepack::quadrature::{RuleSpec, SphereRule};
use probepack::sh;
use probepack::stability::{
    self, cases, count_f16_overflow, dering, nnls, normalize_direction, render_text, sanitize,
    CaseResult, NonFinitePolicy, Window, WindowKind,
};
use std::f64::consts::PI;

fn check(r: CaseResult) {
    assert!(r.pass, "{}", render_text(std::slice::from_ref(&r)));
}

#[test]
fn battery_all_pass_and_serialises() {
    let mut results = Vec::new();
    for f in cases::CASES {
        let t = std::time::Instant::now();
        let r = f();
        println!("{:<36} {:?}", r.name, t.elapsed());
        results.push(r);
    }
    println!("{}", render_text(&results));
    assert!(results.iter().all(|c| c.pass), "{}", render_text(&results));
    // JSON: an array of objects with the documented keys; infinities become null.
    let v: serde_json::Value = serde_json::to_value(&results).unwrap();
    let arr = v.as_array().unwrap();
    assert_eq!(arr.len(), cases::CASES.len());
    for o in arr {
        for k in [
            "name",
            "condition",
            "amplification",
            "amplification_bound",
            "bound",
            "value",
            "pass",
            "note",
        ] {
            assert!(o.get(k).is_some(), "missing {k} in {o}");
        }
    }
    let names: Vec<&str> = results.iter().map(|r| r.name.as_str()).collect();
    let mut dedup = names.clone();
    dedup.sort();
    dedup.dedup();
    assert_eq!(dedup.len(), names.len(), "case names must be unique");
}

#[test]
fn verdict_is_computed_and_failures_are_reported() {
    let ok = CaseResult::new("t/ok", 1.0, 0.5, 1.0, 1.0, 1.0, true, String::new());
    let over = CaseResult::new("t/value", 1.0, 0.5, 1.0, 1.5, 1.0, true, String::new());
    let amp = CaseResult::new("t/amp", 1.0, 2.0, 1.0, 0.0, 1.0, true, String::new());
    let side = CaseResult::new("t/side", 1.0, 0.5, 1.0, 0.0, 1.0, false, String::new());
    let unb = CaseResult::new(
        "t/unb",
        1.0,
        1e9,
        f64::INFINITY,
        0.0,
        1.0,
        true,
        String::new(),
    );
    assert!(ok.pass && unb.pass);
    assert!(!over.pass && !amp.pass && !side.pass);
    let text = render_text(&[ok, over, amp, side, unb]);
    assert!(text.contains("3 failed") && text.contains("FAIL"), "{text}");
    // Infinite figures are null in JSON.
    let j = serde_json::to_value(CaseResult::new(
        "t",
        f64::INFINITY,
        1.0,
        1.0,
        0.0,
        1.0,
        true,
        String::new(),
    ))
    .unwrap();
    assert!(j["condition"].is_null());
}

#[test]
fn case_sg32_sharp() {
    check(cases::sg_sharp());
}

#[test]
fn case_cross_projections() {
    for (to, from) in [("ad-rbf", "sh9"), ("sh9", "ad-rbf"), ("ad-rgb", "sh9")] {
        check(cases::cross_case(to, from));
    }
}

#[test]
fn case_rank_deficient() {
    check(cases::rank_deficient_flat_sg());
    check(cases::rank_deficient_duplicate());
}

#[test]
fn case_rgb_scaling() {
    check(cases::rgb_derivative_scaling());
}

#[test]
fn case_extreme_signals() {
    check(cases::sun_on_sky());
    check(cases::bright_texel());
    check(cases::all_zero());
    check(cases::constant());
    check(cases::sh3_ringing());
    check(cases::tiny_values());
    check(cases::above_f16_max());
    check(cases::non_finite_input());
}

#[test]
fn case_geometry() {
    check(cases::special_geometry());
    check(cases::unnormalised_directions());
}

#[test]
fn case_precision() {
    check(cases::f32_vs_f64());
    check(cases::large_sum());
    check(cases::thread_determinism());
}

#[test]
fn case_policies() {
    check(cases::nnls_policy());
    check(cases::dering_policy());
}

/// Independent QR least squares vs cached Gram-solve cross-projection: different rule,
/// different algorithm; both exact to ~1e-13 relative to the entries.
const QR_TOL: f64 = 1e-10;

fn qr_cross_projection(to: &Basis, from: &Basis, rule: &SphereRule) -> Mat {
    let (m, nq, np) = (rule.len(), to.len(), from.len());
    let mut a = DMatrix::<f64>::zeros(m, nq);
    let mut bm = DMatrix::<f64>::zeros(m, np);
    let (mut wq, mut wp) = (vec![0.0; nq], vec![0.0; np]);
    for (k, (p, &w)) in rule.points.iter().zip(&rule.weights).enumerate() {
        let s = w.sqrt();
        to.eval_dense(*p, &mut wq);
        from.eval_dense(*p, &mut wp);
        for j in 0..nq {
            a[(k, j)] = s * wq[j];
        }
        for j in 0..np {
            bm[(k, j)] = s * wp[j];
        }
    }
    let qr = a.qr();
    let qtb = qr.q().transpose() * bm;
    let x = qr.r().solve_upper_triangular(&qtb).unwrap();
    let mut out = Mat::zeros(nq, np);
    for i in 0..nq {
        for j in 0..np {
            *out.at(i, j) = x[(i, j)];
        }
    }
    out
}

#[test]
fn cross_projection_matches_independent_qr() {
    for (to, from) in [
        ("ad-rbf", "sh9"),
        ("ad-rgb", "sh5"),
        ("ambient-cube", "sh9"),
    ] {
        let (tb, fb) = (
            Basis::from_name(to).unwrap(),
            Basis::from_name(from).unwrap(),
        );
        // A rule the library never uses: 18 points per cell direction, one subdivision.
        let rule = SphereRule::build(RuleSpec {
            kinks: tb.kinks().union(fb.kinks()).into(),
            order: 18,
            subdiv: 1,
        });
        let qr = qr_cross_projection(&tb, &fb, &rule);
        let c = &cross_projection(&tb, &fb).matrix;
        let err = qr.sub(c).max_abs() / c.max_abs();
        assert!(err < QR_TOL, "{to} <- {from}: {err:e}");
    }
}

#[test]
fn pseudo_inverse_is_minimum_norm_among_least_squares_answers() {
    let mut axes = sg_axes(12);
    axes.push(axes[0]);
    let dup = Basis::sg(axes, 6.0, "sg12+dup0-test".into());
    let (c, info) = project_fn(&dup, cases::smooth_signal);
    assert_eq!(info.rank, 12);
    let rule = rule_for(&dup, &dup, Resolution::Fine);
    let residual = |c: &[f64]| -> f64 {
        rule.points
            .iter()
            .zip(&rule.weights)
            .map(|(p, w)| w * (cases::smooth_signal(*p) - dup.eval(c, *p)).powi(2))
            .sum()
    };
    let r0 = residual(&c);
    let n0: f64 = c.iter().map(|x| x * x).sum();
    for t in [-0.3, 0.01, 1.0] {
        // Moving along the null vector e0 − e12 keeps the fit and grows the norm.
        let mut d = c.clone();
        d[0] += t;
        d[12] -= t;
        assert!((residual(&d) - r0).abs() <= 1e-12 * r0.max(1e-300) + 1e-15);
        assert!(d.iter().map(|x| x * x).sum::<f64>() > n0);
    }
}

/// The spec's Bézier condition figures (`spec/ambient-dice.md`: 203.8 with unit
/// derivatives, "down to 9.8" with rescaled ones), to their printed precision.
const SPEC_RGB_CONDITION: f64 = 203.8;
const SPEC_RGB_MIN_CONDITION: f64 = 9.8;

#[test]
fn rgb_scaling_matches_spec_and_is_a_local_minimum() {
    let k1 = cases::scaled_rgb_condition(1.0);
    assert!((k1 - SPEC_RGB_CONDITION).abs() < 0.05, "{k1}");
    let opt = cases::optimal_rgb_scaling();
    let k = opt.condition;
    assert!((k - SPEC_RGB_MIN_CONDITION).abs() < 0.05, "{opt:?}");
    assert!(opt.s_low < opt.s_high);
    // A scan independent of the search: nothing below the minimum, the plateau flat,
    // and strictly worse just outside it.
    for i in 0..=400 {
        let s = 10f64.powf(-2.0 + 0.01 * i as f64);
        assert!(
            cases::scaled_rgb_condition(s) >= k * (1.0 - 1e-9),
            "below min at {s}"
        );
    }
    let mid = (opt.s_low * opt.s_high).sqrt();
    assert!((cases::scaled_rgb_condition(mid) - k).abs() <= 1e-9 * k);
    assert!(cases::scaled_rgb_condition(opt.s_low * 0.99) > k * (1.0 + 1e-9));
    assert!(cases::scaled_rgb_condition(opt.s_high * 1.01) > k * (1.0 + 1e-9));
    println!(
        "ad-rgb derivative scale: kappa {k:.4} for s in [{:.4}, {:.4}]",
        opt.s_low, opt.s_high
    );
}

#[test]
fn cap_rule_closed_forms() {
    for r in [1e-3, 0.5, 30f64.to_radians(), 179f64.to_radians()] {
        let axis = cases::sun_axis();
        let (d, w) = cases::cap_rule(axis, r, 24, 48);
        let area: f64 = w.iter().sum();
        let exact = 4.0 * PI * (0.5 * r).sin().powi(2);
        assert!(
            (area - exact).abs() <= 1e-13 * exact,
            "{r}: {area} vs {exact}"
        );
        // ∫_cap cos θ dω = π sin² r.
        let m: f64 = d
            .iter()
            .zip(&w)
            .map(|(p, w)| w * (p[0] * axis[0] + p[1] * axis[1] + p[2] * axis[2]))
            .sum();
        let e = PI * r.sin().powi(2);
        // Cancellation near r = π: the error scales with the cap's area, not with e.
        assert!((m - e).abs() <= 1e-13 * exact, "{r}: {m} vs {e}");
    }
}

#[test]
fn cap_sh_closed_form_matches_quadrature_order9() {
    let basis = Basis::sh(9);
    for deg in [5.0f64, 30.0, 90.0, 150.0] {
        let r = deg.to_radians();
        let q = cases::cap_rhs(&basis, [0.0, 0.0, 1.0], r, 1.0);
        let e = cases::cap_sh_closed_form(9, r);
        let err = q
            .iter()
            .zip(&e)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-13, "{deg}: {err:e}");
    }
}

/// Brute-force NNLS: solve the unconstrained problem on every subset of coefficients,
/// keep the feasible ones, take the smallest objective.
fn brute_force_nnls(g: &Mat, h: &[f64]) -> (Vec<f64>, f64) {
    let n = h.len();
    let obj = |x: &[f64]| -> f64 {
        let gx = g.mul_vec(x);
        0.5 * gx.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
            - h.iter().zip(x).map(|(a, b)| a * b).sum::<f64>()
    };
    let mut best = (vec![0.0; n], 0.0);
    for mask in 1u32..(1 << n) {
        let idx: Vec<usize> = (0..n).filter(|i| mask >> i & 1 == 1).collect();
        let sub = DMatrix::from_fn(idx.len(), idx.len(), |a, b| g.get(idx[a], idx[b]));
        let rhs = nalgebra::DVector::from_fn(idx.len(), |a, _| h[idx[a]]);
        let Some(ch) = sub.cholesky() else { continue };
        let z = ch.solve(&rhs);
        if z.iter().any(|v| *v < 0.0) {
            continue;
        }
        let mut x = vec![0.0; n];
        for (a, &i) in idx.iter().enumerate() {
            x[i] = z[a];
        }
        let o = obj(&x);
        if o < best.1 {
            best = (x, o);
        }
    }
    best
}

#[test]
fn nnls_matches_brute_force() {
    for name in ["ambient-cube", "ad-linear"] {
        let basis = Basis::from_name(name).unwrap();
        let rule = rule_for(&basis, &basis, Resolution::Standard);
        // Lobe plus a negative offset: several coefficients want to go negative.
        let vals: Vec<f64> = rule.points.iter().map(|p| cases::lobe(*p) - 0.05).collect();
        let (c, info) = nnls::fit_nonnegative(&basis, &rule.points, &rule.weights, &vals);
        assert!(info.converged);
        let (g, h) = normal_equations(&basis, &rule.points, &rule.weights, &vals);
        let (x, _) = brute_force_nnls(&g, &h);
        let err = c
            .iter()
            .zip(&x)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "{name}: {c:?} vs {x:?}");
        assert!(c.contains(&0.0), "{name}: constraint never active");
    }
}

fn normal_equations(
    basis: &Basis,
    dirs: &[[f64; 3]],
    weights: &[f64],
    values: &[f64],
) -> (Mat, Vec<f64>) {
    let n = basis.len();
    let mut g = Mat::zeros(n, n);
    let mut h = vec![0.0; n];
    let mut w = vec![0.0; n];
    for ((d, &wt), &v) in dirs.iter().zip(weights).zip(values) {
        basis.eval_dense(*d, &mut w);
        for i in 0..n {
            h[i] += wt * w[i] * v;
            for j in 0..n {
                *g.at(i, j) += wt * w[i] * w[j];
            }
        }
    }
    (g, h)
}

#[test]
fn nnls_kkt_conditions() {
    for name in ["ad-cos2", "ad-rbf", "sg12"] {
        let basis = Basis::from_name(name).unwrap();
        let rule = rule_for(&basis, &basis, Resolution::Standard);
        let vals: Vec<f64> = rule.points.iter().map(|p| cases::lobe(*p)).collect();
        let (c, info) = nnls::fit_nonnegative(&basis, &rule.points, &rule.weights, &vals);
        let (g, h) = normal_equations(&basis, &rule.points, &rule.weights, &vals);
        let gc = g.mul_vec(&c);
        let scale = h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..c.len() {
            let grad = h[i] - gc[i];
            assert!(c[i] >= 0.0);
            if c[i] > 0.0 {
                assert!(grad.abs() < 1e-10 * scale, "{name} {i}: {grad:e}");
            } else {
                assert!(grad < 1e-10 * scale, "{name} {i}: {grad:e}");
            }
        }
        assert!(info.min_value >= 0.0);
    }
}

#[test]
fn dering_rms_change_is_parseval_and_window_commutes_with_rotation() {
    let order = 9;
    let c = cases::cap_sh_closed_form(order, 40f64.to_radians());
    let w = Window::Hanning(6.5);
    let mut cw = c.clone();
    dering::dering_sh(&mut cw, order, w);
    // Direct RMS over an exact rule (degree ≤ 16 polynomial).
    let b = Basis::sh(order);
    let rule = rule_for(&b, &b, Resolution::Standard);
    let ms: f64 = rule
        .points
        .iter()
        .zip(&rule.weights)
        .map(|(p, wt)| wt * (b.eval(&c, *p) - b.eval(&cw, *p)).powi(2))
        .sum();
    let direct = (ms / (4.0 * PI)).sqrt();
    let parseval = dering::window_rms_change(&c, order, w);
    assert!((direct - parseval).abs() < 1e-13, "{direct} vs {parseval}");
    // Rotation: D·window(c) = window(D·c).
    let (a, s) = (0.7f64, 0.3f64);
    let r = [
        [a.cos(), -a.sin(), 0.0],
        [a.sin() * s.cos(), a.cos() * s.cos(), -s.sin()],
        [a.sin() * s.sin(), a.cos() * s.sin(), s.cos()],
    ];
    let d = sh::rotation(order, r);
    let n = order * order;
    let rot = |x: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| (0..n).map(|j| d[i * n + j] * x[j]).sum())
            .collect()
    };
    let lhs = rot(&cw);
    let mut rhs = rot(&c);
    dering::dering_sh(&mut rhs, order, w);
    for (x, y) in lhs.iter().zip(&rhs) {
        assert!((x - y).abs() < 1e-13);
    }
}

#[test]
fn nonnegative_window_is_the_mildest() {
    let dirs = sg_axes(4000);
    for (order, deg) in [(3, 30.0f64), (9, 90.0), (5, 60.0)] {
        let c = cases::cap_sh_closed_form(order, deg.to_radians());
        for kind in [WindowKind::Hanning, WindowKind::Lanczos] {
            let (w, m) = dering::nonnegative_window(&c, order, kind, &dirs).unwrap();
            assert!(m >= 0.0);
            let mut cw = c.clone();
            dering::dering_sh(&mut cw, order, w);
            assert!(dering::min_reconstruction(&cw, order, &dirs) >= 0.0);
            // A slightly milder window rings again (the bisection's bracket).
            let milder = kind.with_width(w.width() * 1.001);
            let mut cm = c.clone();
            dering::dering_sh(&mut cm, order, milder);
            assert!(
                dering::min_reconstruction(&cm, order, &dirs) < 0.0,
                "{order} {deg} {kind:?}: w {} not the mildest",
                w.width()
            );
        }
    }
    // A non-negative signal needs no window.
    let c = cases::cap_sh_closed_form(2, 3.0);
    let (w, _) = dering::nonnegative_window(&c, 2, WindowKind::Hanning, &dirs).unwrap();
    assert!(w.width().is_infinite());
}

#[test]
fn f16_overflow_threshold() {
    let v = [
        65504.0f32,
        65519.99,
        65520.0,
        -65520.0,
        1e5,
        f32::INFINITY,
        f32::NAN,
        1.0,
    ];
    // 65520 is the rounding midpoint to infinity (ties to even go up to 2^16 = inf).
    assert_eq!(count_f16_overflow(&v), 3);
}

#[test]
fn f16_clamp_is_the_encoders() {
    // Spec values: beyond ±65504 (±Inf included) becomes ±65504 and is counted; NaN and
    // values in range are untouched.
    let mut v = [
        65504.0f32,
        65504.01,
        -1e5,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        -1.5,
    ];
    let mut stats = stability::SanitizeStats::default();
    stability::clamp_to_f16_range(&mut v, &mut stats);
    assert_eq!(stats.clamped, 4);
    assert_eq!(&v[..5], &[65504.0, 65504.0, -65504.0, 65504.0, -65504.0]);
    assert!(v[5].is_nan());
    assert_eq!(v[6], -1.5);
    // The RGBA16F encoder clamps the same values and counts the same number.
    let texels = [[65504.01f32, -1e5, f32::INFINITY], [-1.5, 0.0, 65504.0]];
    let codec = probepack::Storage::Rgba16f.codec();
    let opts = probepack::PackOptions::default();
    let (tex, clamps) = codec.encode([2, 1, 1], &texels, &opts, "t").unwrap();
    assert_eq!(clamps.above_max, 3);
    let back = codec.decode(&tex).unwrap();
    assert_eq!(
        back,
        vec![[65504.0, -65504.0, 65504.0], [-1.5, 0.0, 65504.0]]
    );
}

#[test]
fn sanitize_error_names_file_and_index() {
    let mut v = vec![0.5f32, 1.0, f32::INFINITY];
    let e = sanitize(&mut v, NonFinitePolicy::Reject, "probes.bin").unwrap_err();
    let s = e.to_string();
    assert!(
        s.contains("probes.bin") && s.contains("value 2") && s.contains("inf"),
        "{s}"
    );
    assert_eq!(v[2], f32::INFINITY, "the error policy changes nothing");
}

#[test]
fn normalize_direction_subnormal_and_huge() {
    assert_eq!(
        normalize_direction([5e-324, 0.0, 0.0]),
        Some([1.0, 0.0, 0.0])
    );
    assert_eq!(
        normalize_direction([0.0, -f64::MAX, 0.0]),
        Some([0.0, -1.0, 0.0])
    );
    let n = normalize_direction([f64::MAX, f64::MAX, f64::MAX]).unwrap();
    let e = 1.0 / 3f64.sqrt();
    assert!(n.iter().all(|x| (x - e).abs() < 2e-16));
}

#[test]
fn gram_condition_numbers_match_spec() {
    // spec/ambient-dice.md: AC 2.5, linear 3.97, cos² 27.2, RBF 16.0 (printed digits).
    for (name, k, tol) in [
        ("ambient-cube", 2.5, 0.05),
        ("ad-linear", 3.97, 0.005),
        ("ad-cos2", 27.2, 0.05),
        ("ad-rbf", 16.0, 0.05),
    ] {
        let (lo, hi) = cases::eigen_extremes(&gram(&Basis::from_name(name).unwrap()));
        assert!((hi / lo - k).abs() < tol, "{name}: {}", hi / lo);
    }
}

#[test]
fn normal_equation_check_detects_a_wrong_answer() {
    // The battery's orthogonality measure is near 1e-15 for the least-squares answer and
    // far above ORTHOGONALITY_TOL for an answer perturbed by 1e-6 (so the check can fail).
    for name in ["sg32:50", "ad-rgb", "sh3"] {
        let b = Basis::from_name(name).unwrap();
        let (c, _) = project_fn(&b, cases::smooth_signal);
        let (good, _) = cases::orthogonality_residual(&b, &c, cases::smooth_signal);
        let mut bad = c.clone();
        bad[1] += 1e-6 * c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let (worse, _) = cases::orthogonality_residual(&b, &bad, cases::smooth_signal);
        assert!(
            good < cases::ORTHOGONALITY_TOL && worse > cases::ORTHOGONALITY_TOL,
            "{name}: {good:e} {worse:e}"
        );
    }
}

#[test]
fn battery_report_is_deterministic() {
    // Same input, same bytes: two runs give identical JSON (fixed seeds, fixed chunking).
    let a = serde_json::to_string(&stability::run_battery()).unwrap();
    let b = serde_json::to_string(&stability::run_battery()).unwrap();
    assert_eq!(a, b);
}
