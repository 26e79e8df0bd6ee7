//! Numerical stability on stiff and extreme cases: a battery of checks with documented
//! bounds, the safe-input policies the CLI exposes, and the `probepack check` report.
//!
//! Every case ([`cases`]) returns a [`CaseResult`]: the condition number of the solve it
//! exercises, the measured error amplification, the measured quantity `value` and its
//! documented `bound` (a case passes when `value <= bound` and the amplification is
//! within its own bound). [`run_battery`] runs them all (a few seconds in the dev
//! profile); [`render_text`] prints the table; the JSON form is `serde_json` of the
//! `Vec<CaseResult>` (schema: `formats/check-json.md`).
//!
//! **Error amplification.** For a projection (sample values → coefficients) the input
//! perturbation is a random signal `δ(d) = Σ rᵢ wᵢ(d)` in the span of the basis (the
//! only part of any perturbation that reaches the coefficients) and the amplification is
//! `|Δc|₂ / |δ|_L2`; it is bounded by `1/√λ_min(G)` for every `δ`. For a
//! cross-projection it is `|Δf_Q|_L2 / |Δf_P|_L2 ≤ 1` (a least-squares projection never
//! amplifies in the L2 norm). Other cases state their own measure in their note.
//!
//! **Policies.** [`sanitize`] (non-finite input: an error by default, or replaced by 0
//! and counted), [`clamp_to_f16_range`] (the encoders' own f16 clamp) and
//! [`count_f16_overflow`] (f16 storage),
//! [`normalize_direction`] (robust to under/overflow), [`nnls::fit_nonnegative`]
//! (Lawson–Hanson non-negative least squares), [`dering::dering_sh`] (SH windowing).
//!
//! Units: directions are unit vectors (`normalize_direction` makes them), signal values
//! are radiance in any consistent unit, solid angles in steradians.

pub mod cases;
pub mod dering;
pub mod nnls;

use crate::error::{Error, Location, Result};
use serde::Serialize;

pub use cases::run_battery;
pub use dering::{dering_sh, nonnegative_window, Window, WindowKind};
pub use nnls::{fit_nonnegative, NnlsInfo};

pub use crate::texture::HALF_MAX as F16_MAX;

/// One stability case and its verdict.
#[derive(Debug, Clone, Serialize)]
pub struct CaseResult {
    /// Stable case name, `group/what`.
    pub name: String,
    /// Largest 2-norm condition number of the solves involved (1 when there is none;
    /// `null` in JSON when infinite, i.e. a singular matrix).
    pub condition: f64,
    /// Measured error amplification: output change per unit of input perturbation (see
    /// the module docs for the norms).
    pub amplification: f64,
    /// The bound the amplification must stay within (`null` in JSON when unbounded).
    pub amplification_bound: f64,
    /// The documented bound on `value`.
    pub bound: f64,
    /// The measured quantity; the case passes when `value <= bound`.
    pub value: f64,
    /// `value <= bound`, the amplification within its bound, and every side check held.
    pub pass: bool,
    /// What was measured, in words, with the figures behind the verdict.
    pub note: String,
}

impl CaseResult {
    /// A result whose verdict is computed from its figures and `side_checks` (the other
    /// conditions the case verified, folded into `pass`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: &str,
        condition: f64,
        amplification: f64,
        amplification_bound: f64,
        value: f64,
        bound: f64,
        side_checks: bool,
        note: String,
    ) -> CaseResult {
        // A relative slack of 1e-9 on the amplification bound: both sides are computed
        // in f64 from the same Gram matrix, so they can tie to rounding.
        let amp_ok = amplification.is_finite()
            && (amplification <= amplification_bound * (1.0 + 1e-9)
                || amplification_bound.is_infinite());
        let pass = value <= bound && amp_ok && side_checks;
        CaseResult {
            name: name.to_string(),
            condition,
            amplification,
            amplification_bound,
            bound,
            value,
            pass,
            note,
        }
    }
}

/// The text report: one line per case (condition, amplification and its bound, value and
/// its bound, verdict), the note on the next line, and a summary.
pub fn render_text(results: &[CaseResult]) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<34} {:>10} {:>10} {:>10} {:>11} {:>11}  {}\n",
        "case", "condition", "amplif.", "amp.bound", "value", "bound", "verdict"
    ));
    for r in results {
        s.push_str(&format!(
            "{:<34} {:>10} {:>10} {:>10} {:>11} {:>11}  {}\n",
            r.name,
            num(r.condition),
            num(r.amplification),
            num(r.amplification_bound),
            num(r.value),
            num(r.bound),
            if r.pass { "pass" } else { "FAIL" }
        ));
        s.push_str(&format!("    {}\n", r.note));
    }
    let failed = results.iter().filter(|r| !r.pass).count();
    s.push_str(&format!(
        "{} cases, {} passed, {} failed\n",
        results.len(),
        results.len() - failed,
        failed
    ));
    s
}

fn num(x: f64) -> String {
    if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if x == 0.0 {
        "0".to_string()
    } else if x.abs() >= 1e4 || x.abs() < 1e-2 {
        format!("{x:.2e}")
    } else {
        format!("{x:.4}")
    }
}

pub use crate::error::NonFinitePolicy;

/// What [`sanitize`] and [`clamp_to_f16_range`] changed. Nothing is changed silently.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct SanitizeStats {
    /// Non-finite values replaced by 0.
    pub replaced: u64,
    /// Values beyond ±[`F16_MAX`] (±Inf included) clamped to it (f16 storage only).
    pub clamped: u64,
}

/// Applies `policy` to `values`. `what` names the data (a file, `<argument>`); an error
/// names it and the index of the first non-finite value (`value 17`).
/// This is [`NonFinitePolicy::apply`], the readers' own policy, with its error.
pub fn sanitize(values: &mut [f32], policy: NonFinitePolicy, what: &str) -> Result<SanitizeStats> {
    match policy.apply(values) {
        Ok(replaced) => Ok(SanitizeStats {
            replaced,
            clamped: 0,
        }),
        Err((i, v)) => Err(Error::NonFinite {
            at: Location::new(what, format!("value {i}")),
            found: format!("{v}"),
        }),
    }
}

/// Number of finite values that f16 cannot hold: `|v| ≥ 65520` rounds to ±Inf in f16
/// (round-to-nearest-even; 65504 is the largest finite f16 and the next step is 32).
pub fn count_f16_overflow(values: &[f32]) -> u64 {
    values
        .iter()
        .filter(|v| v.is_finite() && half::f16::from_f32(**v).is_infinite())
        .count() as u64
}

/// Clamps values beyond ±[`F16_MAX`] to ±[`F16_MAX`] before f16 storage, counting them
/// in `stats.clamped`: [`crate::texture::clamp_to_half`], the clamp the RGBA16F and BC6H
/// encoders run, value by value. ±Inf is clamped too, as the encoders do; NaN is left
/// alone (run [`sanitize`] first).
pub fn clamp_to_f16_range(values: &mut [f32], stats: &mut SanitizeStats) {
    for v in values.iter_mut() {
        if crate::texture::clamp_to_half(v) {
            stats.clamped += 1;
        }
    }
}

/// The unit vector along `d`, or `None` when `d` is zero or has a non-finite component.
///
/// Robust to under- and overflow: `d` is first divided by its largest absolute component
/// (exact up to one rounding per component), so any finite non-zero input, from
/// subnormal (~1e-320) to ~1e308, gives a unit vector to within a few ulps. Signs of
/// zero components are kept (`-0.0` stays `-0.0`). glam's `try_normalize` semantics.
pub fn normalize_direction(d: [f64; 3]) -> Option<[f64; 3]> {
    if !d.iter().all(|x| x.is_finite()) {
        return None;
    }
    let m = d[0].abs().max(d[1].abs()).max(d[2].abs());
    if m == 0.0 {
        return None;
    }
    let s = [d[0] / m, d[1] / m, d[2] / m];
    let n = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    Some([s[0] / n, s[1] / n, s[2] / n])
}

/// Alias of [`normalize_direction`] under glam's name.
pub fn try_normalize_direction(d: [f64; 3]) -> Option<[f64; 3]> {
    normalize_direction(d)
}

/// Deterministic SplitMix64 generator for the battery's perturbations (no global state,
/// so every run and every thread count sees the same numbers).
#[derive(Debug, Clone)]
pub(crate) struct SplitMix(u64);

impl SplitMix {
    pub(crate) fn new(seed: u64) -> SplitMix {
        SplitMix(seed)
    }
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [-1, 1).
    pub(crate) fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }
    /// Uniform on the unit sphere.
    pub(crate) fn direction(&mut self) -> [f64; 3] {
        let z = self.signed();
        let phi = 2.0 * std::f64::consts::PI * self.unit();
        let r = (1.0 - z * z).max(0.0).sqrt();
        [r * phi.cos(), r * phi.sin(), z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_handles_extremes() {
        for m in [1e-300, 1e-10, 1.0, 1e10, 1e300, 3e307] {
            let n = normalize_direction([3.0 * m, -4.0 * m, 0.0]).unwrap();
            // 3-4-5 triangle: exact answer (0.6, -0.8, 0); a few ulps of rounding.
            assert!(
                (n[0] - 0.6).abs() < 4e-16 && (n[1] + 0.8).abs() < 4e-16,
                "{m}: {n:?}"
            );
        }
        // Subnormal input: the stored components are rounded (spacing 2⁻¹⁰⁷⁴), but the
        // result is still a unit vector along them.
        let d = [3e-320, -4e-320, 1e-321];
        let n = normalize_direction(d).unwrap();
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 4e-16);
        assert!((n[0] / n[1] - d[0] / d[1]).abs() < 1e-15);
        // Overflowing input (4 × 1.7e308 = inf) is not finite: None.
        assert_eq!(normalize_direction([1.7e308 * 4.0, 0.0, 0.0]), None);
        assert_eq!(normalize_direction([0.0, -0.0, 0.0]), None);
        assert_eq!(normalize_direction([f64::NAN, 1.0, 0.0]), None);
        assert_eq!(normalize_direction([f64::INFINITY, 1.0, 0.0]), None);
        let n = normalize_direction([-0.0, 0.0, 2.0]).unwrap();
        assert!(n[0].is_sign_negative() && n[2] == 1.0);
    }

    #[test]
    fn sanitize_policies() {
        let mut v = vec![1.0, f32::NAN, 2.0, f32::NEG_INFINITY];
        let e = sanitize(&mut v.clone(), NonFinitePolicy::Reject, "probe.bin").unwrap_err();
        assert!(e.to_string().contains("value 1") && e.to_string().contains("NaN"));
        let s = sanitize(&mut v, NonFinitePolicy::Zero, "x").unwrap();
        assert_eq!(s.replaced, 2);
        assert_eq!(v, vec![1.0, 0.0, 2.0, 0.0]);
    }
}
