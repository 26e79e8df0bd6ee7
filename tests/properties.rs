//! Property tests (proptest, 64 cases each): linearity and scale invariance of the
//! converters, rotation consistency of SH, idempotence of projection, and the f16/f32
//! storage round trip.

use half::f16;
use probepack::basis::Basis;
use probepack::encoding::{Converter, Encoding};
use probepack::projection::project_fn;
use probepack::sh;
use probepack::stability::normalize_direction;
use proptest::prelude::*;
use std::sync::OnceLock;

/// f64 conversion is a sum of ≤ 81 products per output: linearity holds to a few
/// hundred ulps of the magnitudes involved.
const LINEARITY_TOL: f64 = 1e-13;
/// Rotated SH vs evaluation at the rotated direction: both exact formulas, rounding only.
const ROTATION_TOL: f64 = 1e-12;
/// Projection of an in-span signal returns its coefficients: rounding times κ (≤ 204).
const IDEMPOTENCE_TOL: f64 = 1e-11;
/// f16 has an 11-bit significand: round to nearest is within 2⁻¹¹ relative (normal
/// range) and 2⁻²⁵ absolute (half the subnormal step 2⁻²⁴).
const F16_REL: f64 = 1.0 / 2048.0;
const F16_SUBNORMAL_ABS: f64 = 1.0 / 33_554_432.0;
/// Smallest normal f16.
const F16_MIN_NORMAL: f32 = 6.103_515_6e-5;

fn converters() -> &'static [Converter] {
    static C: OnceLock<Vec<Converter>> = OnceLock::new();
    C.get_or_init(|| {
        [
            ("sh3", "ad-rbf"),
            ("ad-ycocg", "sh3"),
            ("sh2", "ad-ycocg"),
            ("ambient-cube", "sh3"),
        ]
        .iter()
        .map(|(a, b)| {
            Converter::new(
                &Encoding::from_name(a).unwrap(),
                &Encoding::from_name(b).unwrap(),
            )
        })
        .collect()
    })
}

fn apply(c: &Converter, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; c.to().coeffs_per_probe()];
    c.apply(x, &mut y);
    y
}

fn probe(seed: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| seed[i % seed.len()] * (1.0 + 0.37 * i as f64).sin())
        .collect()
}

fn direction() -> impl Strategy<Value = [f64; 3]> {
    (-1.0f64..1.0, 0.0f64..std::f64::consts::TAU).prop_map(|(z, phi)| {
        let r = (1.0 - z * z).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    })
}

/// Rotation matrix from an axis and angle (Rodrigues).
fn rotation(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let [x, y, z] = axis;
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

const BASES: [&str; 8] = [
    "sh3",
    "sh5",
    "ambient-cube",
    "sg12",
    "ad-linear",
    "ad-cos2",
    "ad-rbf",
    "ad-rgb",
];

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn conversion_is_linear(
        k in 0usize..4,
        a in -10.0f64..10.0,
        bb in -10.0f64..10.0,
        sx in prop::collection::vec(-1.0f64..1.0, 8),
        sy in prop::collection::vec(-1.0f64..1.0, 8),
    ) {
        let c = &converters()[k];
        let n = c.from().coeffs_per_probe();
        let (x, y) = (probe(&sx, n), probe(&sy, n));
        let mix: Vec<f64> = x.iter().zip(&y).map(|(p, q)| a * p + bb * q).collect();
        let lhs = apply(c, &mix);
        let (cx, cy) = (apply(c, &x), apply(c, &y));
        let scale = 1.0 + a.abs() + bb.abs();
        let m = c.matrix().max_abs() * n as f64;
        for i in 0..lhs.len() {
            let rhs = a * cx[i] + bb * cy[i];
            prop_assert!((lhs[i] - rhs).abs() <= LINEARITY_TOL * scale * m, "{} vs {}", lhs[i], rhs);
        }
    }

    #[test]
    fn conversion_is_scale_invariant(
        k in 0usize..4,
        e in -60i32..60,
        sx in prop::collection::vec(-1.0f64..1.0, 8),
    ) {
        // Power-of-two scales commute with every rounding: bit-identical, f64 and f32.
        let c = &converters()[k];
        let n = c.from().coeffs_per_probe();
        let x = probe(&sx, n);
        let s = 2f64.powi(e);
        let xs: Vec<f64> = x.iter().map(|v| v * s).collect();
        let (y, ys) = (apply(c, &x), apply(c, &xs));
        for (a, b) in y.iter().zip(&ys) {
            prop_assert_eq!((a * s).to_bits(), b.to_bits());
        }
        let e32 = e.clamp(-30, 30);
        let s32 = 2f32.powi(e32);
        let x32: Vec<f32> = x.iter().map(|v| *v as f32).collect();
        let x32s: Vec<f32> = x32.iter().map(|v| v * s32).collect();
        let m = c.to().coeffs_per_probe();
        let (mut y32, mut y32s) = (vec![0.0f32; m], vec![0.0f32; m]);
        c.apply_many_f32(&x32, &mut y32);
        c.apply_many_f32(&x32s, &mut y32s);
        for (a, b) in y32.iter().zip(&y32s) {
            prop_assert_eq!((a * s32).to_bits(), b.to_bits());
        }
    }

    #[test]
    fn normalize_direction_is_scale_invariant(d in direction(), e in -900i32..1000) {
        // Scaling by 2^e is exact and the max-component prescale removes it again.
        let s = 2f64.powi(e);
        let n = normalize_direction(d).unwrap();
        let ns = normalize_direction([d[0] * s, d[1] * s, d[2] * s]).unwrap();
        prop_assert_eq!(n, ns);
    }

    #[test]
    fn sh_rotation_matches_rotated_evaluation(
        order in 2usize..6,
        axis in direction(),
        angle in -3.2f64..3.2,
        d in direction(),
        seed in prop::collection::vec(-1.0f64..1.0, 8),
    ) {
        let n = order * order;
        let c = probe(&seed, n);
        let r = rotation(axis, angle);
        let dm = sh::rotation(order, r);
        let cr: Vec<f64> = (0..n).map(|i| (0..n).map(|j| dm[i * n + j] * c[j]).sum()).collect();
        // f'(d) = f(Rᵀ d).
        let rtd = [
            r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2],
            r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
            r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2],
        ];
        let b = Basis::sh(order);
        let (lhs, rhs) = (b.eval(&cr, d), b.eval(&c, rtd));
        let scale: f64 = c.iter().map(|x| x.abs()).sum();
        prop_assert!((lhs - rhs).abs() <= ROTATION_TOL * scale, "{lhs} vs {rhs}");
    }

    #[test]
    fn projection_is_idempotent(
        k in 0usize..8,
        seed in prop::collection::vec(-1.0f64..1.0, 8),
    ) {
        // Project a signal already in the basis's span: its own coefficients come back.
        let b = Basis::from_name(BASES[k]).unwrap();
        let c = probe(&seed, b.len());
        let (p, _) = project_fn(&b, |d| b.eval(&c, d));
        let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (a, e) in p.iter().zip(&c) {
            prop_assert!((a - e).abs() <= IDEMPOTENCE_TOL * scale, "{}: {a} vs {e}", BASES[k]);
        }
        // And projecting the projection changes nothing more.
        let (pp, _) = project_fn(&b, |d| b.eval(&p, d));
        for (a, e) in pp.iter().zip(&p) {
            prop_assert!((a - e).abs() <= IDEMPOTENCE_TOL * scale);
        }
    }

    #[test]
    fn f16_round_trip_within_precision(v in -70000.0f32..70000.0, tiny in -1e-4f32..1e-4) {
        for x in [v, tiny] {
            let h = f16::from_f32(x);
            let back = h.to_f32();
            if x.abs() > 65504.0 {
                // Beyond f16's range: rounds to ±65504 or overflows to ±Inf, never wraps.
                prop_assert!(back.abs() >= 65504.0 && back.signum() == x.signum());
                continue;
            }
            let err = (back as f64 - x as f64).abs();
            if x.abs() >= F16_MIN_NORMAL {
                prop_assert!(err <= F16_REL * x.abs() as f64, "{x} -> {back}");
            } else {
                prop_assert!(err <= F16_SUBNORMAL_ABS, "{x} -> {back}");
            }
            // A stored f16 survives f32 → f16 again bit for bit.
            prop_assert_eq!(f16::from_f32(back).to_bits(), h.to_bits());
        }
    }

    #[test]
    fn converted_probe_survives_f16_storage(
        k in 0usize..4,
        sx in prop::collection::vec(-100.0f64..100.0, 8),
    ) {
        let c = &converters()[k];
        let x: Vec<f32> = probe(&sx, c.from().coeffs_per_probe()).iter().map(|v| *v as f32).collect();
        let mut y = vec![0.0f32; c.to().coeffs_per_probe()];
        c.apply_many_f32(&x, &mut y);
        for v in y {
            let back = f16::from_f32(v).to_f32();
            let err = (back - v).abs() as f64;
            prop_assert!(err <= F16_REL * v.abs() as f64 + F16_SUBNORMAL_ABS, "{v} -> {back}");
        }
    }
}
