//! Projection of HDR environment maps onto any encoding, and their exact irradiance.
//!
//! - [`project_radiance`]: least squares of the map's radiance, every texel integrated
//!   exactly over its solid angle (Gauss–Legendre per texel, [`EnvMap::project_rhs`]).
//! - [`project_irradiance`]: least squares of the map's exact irradiance
//!   `E(n) = ∫ L(ω) max(0, n·ω) dω` ([`EnvMap::irradiance`]), integrated with the
//!   basis's own cell rule (the kink-aware [`crate::quadrature::SphereRule`]). For SH this
//!   equals the Funk–Hecke convolution `Â_l L_lm` of the radiance projection (tested):
//!   that is how SH stores irradiance; the Ambient Dice bases store irradiance directly.

use crate::encoding::Encoding;
use crate::envmap::EnvMap;
use crate::linalg::SolveInfo;
use crate::projection::solve_rhs;

/// Gauss points per cell side for the irradiance fit. Each point costs a full exact
/// irradiance evaluation (every texel), and the irradiance is smooth (C1), so a
/// 6 × 6 rule on the basis's cells suffices: the SH3 fit agrees with the Funk–Hecke
/// route to 1e-4 of E0 on the sunlit probes (tested).
pub const IRRADIANCE_RULE_ORDER: usize = 6;

/// Gauss–Legendre points per texel side for radiance projection (4² per texel: exact
/// to ~1e-13 for smooth bases on 256×128 maps, see `envmap`).
pub const TEXEL_ORDER: usize = 4;

fn solve_channels(
    enc: &Encoding,
    rhs_of: impl Fn(&crate::basis::Basis) -> Vec<[f64; 3]>,
) -> (Vec<f64>, SolveInfo) {
    let m = enc.space().from_rgb();
    let mut out = vec![0.0; enc.coeffs_per_probe()];
    let mut info = None::<SolveInfo>;
    let mut cache: Vec<(String, Vec<[f64; 3]>)> = Vec::new();
    for c in 0..3 {
        let b = enc.channel(c);
        if !cache.iter().any(|(n, _)| n == b.name()) {
            cache.push((b.name().to_string(), rhs_of(b)));
        }
        let rhs = &cache.iter().find(|(n, _)| n == b.name()).expect("cached").1;
        let bc: Vec<f64> = rhs
            .iter()
            .map(|r| m[c][0] * r[0] + m[c][1] * r[1] + m[c][2] * r[2])
            .collect();
        let (x, i) = solve_rhs(b, &bc);
        for (k, v) in x.into_iter().enumerate() {
            out[enc.offset(c, k)] = v;
        }
        info = Some(match info {
            Some(p) if p.condition >= i.condition => p,
            _ => i,
        });
    }
    (out, info.expect("three channels"))
}

/// Least-squares coefficients (in `enc`'s layout) of the map's radiance.
pub fn project_radiance(map: &EnvMap, enc: &Encoding) -> (Vec<f64>, SolveInfo) {
    solve_channels(enc, |b| {
        map.project_rhs(b.len(), TEXEL_ORDER, &|d, out| b.eval_dense(d, out))
    })
}

/// Least-squares coefficients (in `enc`'s layout) of the map's exact irradiance.
pub fn project_irradiance(map: &EnvMap, enc: &Encoding) -> (Vec<f64>, SolveInfo) {
    project_irradiance_with(map, enc, &|_, _| {})
}

/// [`project_irradiance`], calling `tick(done, total)` as the exact irradiance at the
/// rule's points is computed (none when the map already holds them: the values at a
/// rule are computed once per map, [`EnvMap`]'s cache).
pub fn project_irradiance_with(
    map: &EnvMap,
    enc: &Encoding,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> (Vec<f64>, SolveInfo) {
    solve_channels(enc, |b| {
        let spec = crate::quadrature::RuleSpec {
            kinks: b.kinks().into(),
            order: IRRADIANCE_RULE_ORDER,
            subdiv: 1,
        };
        let rule = crate::quadrature::SphereRule::cached(spec);
        let e = map.irradiance_at_rule(spec, &rule.points, tick);
        let n = b.len();
        let mut rhs = vec![[0.0f64; 3]; n];
        let mut w = vec![0.0; n];
        for ((p, &wt), ev) in rule.points.iter().zip(&rule.weights).zip(e.iter()) {
            b.eval_dense(*p, &mut w);
            for k in 0..n {
                for c in 0..3 {
                    rhs[k][c] += wt * w[k] * ev[c];
                }
            }
        }
        rhs
    })
}
