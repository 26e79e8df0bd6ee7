//! SH deringing by windowing (Sloan, "Deringing Spherical Harmonics", SIGGRAPH Asia
//! 2017 Technical Briefs): every coefficient of band `l` is multiplied by a factor
//! `h_l ∈ [0, 1]` that falls from `h_0 = 1` to 0 at `l = w` (the window width, in bands,
//! any real `w > 0`):
//!
//! - Hanning: `h_l = (1 + cos(π l / w)) / 2` for `l < w`, else 0;
//! - Lanczos σ: `h_l = sin(π l / w) / (π l / w)` for `0 < l < w`, `h_0 = 1`, else 0.
//!
//! A smaller `w` filters more (and rings less). Windowing a band-limited signal is a
//! zonal convolution, so it commutes with rotation and keeps the DC term (the mean).
//! [`nonnegative_window`] finds the mildest window (the largest `w`) whose reconstruction
//! is non-negative on a given direction set; the RMS change it costs is the
//! `√(Σ (1 − h_l)² c_lm²)/√(4π)` L2 distance between the signals (Parseval).

use crate::sh;
use serde::Serialize;

/// A deringing window with its width in bands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Window {
    /// `(1 + cos(π l / w)) / 2` for `l < w`.
    Hanning(f64),
    /// `sinc(l / w) = sin(π l / w) / (π l / w)` for `l < w`.
    Lanczos(f64),
}

/// The window family, for [`nonnegative_window`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowKind {
    /// See [`Window::Hanning`].
    Hanning,
    /// See [`Window::Lanczos`].
    Lanczos,
}

impl WindowKind {
    /// This family at width `w`.
    pub fn with_width(self, w: f64) -> Window {
        match self {
            WindowKind::Hanning => Window::Hanning(w),
            WindowKind::Lanczos => Window::Lanczos(w),
        }
    }
}

impl Window {
    /// The factor `h_l` of band `l`. An infinite width is the identity (no filtering).
    pub fn factor(self, l: usize) -> f64 {
        let (w, hanning) = match self {
            Window::Hanning(w) => (w, true),
            Window::Lanczos(w) => (w, false),
        };
        let lf = l as f64;
        if l == 0 {
            return 1.0;
        }
        if lf >= w {
            return 0.0;
        }
        let x = std::f64::consts::PI * lf / w;
        if x == 0.0 {
            return 1.0;
        }
        if hanning {
            0.5 * (1.0 + x.cos())
        } else {
            x.sin() / x
        }
    }

    /// The width in bands.
    pub fn width(self) -> f64 {
        match self {
            Window::Hanning(w) | Window::Lanczos(w) => w,
        }
    }
}

/// Multiplies band `l` of the SH coefficients (`order²` of them, flat index
/// `l² + l + m`) by `window.factor(l)`.
pub fn dering_sh(coeffs: &mut [f64], order: usize, window: Window) {
    for l in 0..order {
        let f = window.factor(l);
        for c in &mut coeffs[l * l..(l + 1) * (l + 1)] {
            *c *= f;
        }
    }
}

/// The L2 (RMS over the sphere) distance between the signals before and after
/// windowing: `√(Σ (1 − h_l)² c_lm² / 4π)` (orthonormal SH, Parseval).
pub fn window_rms_change(coeffs: &[f64], order: usize, window: Window) -> f64 {
    let mut s = 0.0;
    for l in 0..order {
        let f = 1.0 - window.factor(l);
        for c in &coeffs[l * l..(l + 1) * (l + 1)] {
            s += f * f * c * c;
        }
    }
    (s / (4.0 * std::f64::consts::PI)).sqrt()
}

/// Per direction, the band signals `B_l(d) = Σ_m c_lm Y_lm(d)`.
fn band_signals(coeffs: &[f64], order: usize, dirs: &[[f64; 3]]) -> Vec<Vec<f64>> {
    let mut y = vec![0.0; order * order];
    dirs.iter()
        .map(|d| {
            sh::eval(order, *d, &mut y);
            (0..order)
                .map(|l| (l * l..(l + 1) * (l + 1)).map(|k| coeffs[k] * y[k]).sum())
                .collect()
        })
        .collect()
}

fn min_with(bands: &[Vec<f64>], window: Window) -> f64 {
    bands
        .iter()
        .map(|b| {
            b.iter()
                .enumerate()
                .map(|(l, v)| window.factor(l) * v)
                .sum::<f64>()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The minimum of the SH reconstruction over `dirs`.
pub fn min_reconstruction(coeffs: &[f64], order: usize, dirs: &[[f64; 3]]) -> f64 {
    min_with(
        &band_signals(coeffs, order, dirs),
        Window::Hanning(f64::INFINITY),
    )
}

/// The mildest window of `kind` (largest width `w`, i.e. the least filtering) whose
/// reconstruction is ≥ 0 at every direction of `dirs`, with that minimum. Returns width
/// ∞ when the signal is already non-negative there, and `None` when even `w = 1` (only
/// the DC term kept) is negative, i.e. the mean is negative.
///
/// Non-negativity is not monotone in `w` in general, so the search scans 64 widths
/// geometrically from `8·order` down to 1, takes the largest that passes, and bisects
/// (40 steps) between it and the failing width above it. The result always passes.
pub fn nonnegative_window(
    coeffs: &[f64],
    order: usize,
    kind: WindowKind,
    dirs: &[[f64; 3]],
) -> Option<(Window, f64)> {
    let bands = band_signals(coeffs, order, dirs);
    let none = Window::Hanning(f64::INFINITY);
    let m0 = min_with(&bands, none);
    if m0 >= 0.0 {
        return Some((kind.with_width(f64::INFINITY), m0));
    }
    let hi0 = 8.0 * order.max(1) as f64;
    const STEPS: usize = 64;
    let width = |k: usize| hi0 * (1.0 / hi0).powf(k as f64 / (STEPS - 1) as f64);
    let mut prev_fail = f64::INFINITY;
    for k in 0..STEPS {
        let w = width(k);
        let m = min_with(&bands, kind.with_width(w));
        if m >= 0.0 {
            let (mut lo, mut hi) = (w, prev_fail.min(2.0 * hi0));
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if min_with(&bands, kind.with_width(mid)) >= 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return Some((kind.with_width(lo), min_with(&bands, kind.with_width(lo))));
        }
        prev_fail = w;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_factors() {
        assert_eq!(Window::Hanning(4.0).factor(0), 1.0);
        assert!((Window::Hanning(4.0).factor(2) - 0.5).abs() < 1e-15);
        assert_eq!(Window::Hanning(4.0).factor(4), 0.0);
        // sinc(1/2) = 2/π
        let v = Window::Lanczos(2.0).factor(1);
        assert!((v - 2.0 / std::f64::consts::PI).abs() < 1e-15);
        assert_eq!(Window::Lanczos(f64::INFINITY).factor(5), 1.0);
    }
}
