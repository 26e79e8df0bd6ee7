//! The value mapping of a probe texture: `decoded = T⁻¹(stored)·scale + bias` per
//! channel, with `T` the identity or √ (BC1 only). The mapping takes the data's units
//! to what a texture format holds ([`RangeMap::fit`]: BC1's [0, 1];
//! [`RangeMap::half_range`]: the half range, for BC6H and RGBA16F).
//!
//! ```text
//! mapped  m = (x − bias[c]) / scale[c]
//! stored  s = m        (Transfer::Linear)
//!         s = √m       (Transfer::Sqrt; for signed data after biasing)
//! decoded x' = T⁻¹(s) · scale[c] + bias[c],   T⁻¹(s) = s or s²
//! ```

use crate::error::{Error, Location, Result};
use crate::texture::HALF_MAX;

/// Transfer function applied after the affine range map.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transfer {
    /// `s = m`.
    Linear,
    /// `s = √m`: more precision near the bottom of the range (near zero for
    /// non-negative data, near the minimum for signed data).
    Sqrt,
}

impl Transfer {
    /// Stable name: `linear`, `sqrt`.
    pub fn name(self) -> &'static str {
        match self {
            Transfer::Linear => "linear",
            Transfer::Sqrt => "sqrt",
        }
    }

    /// Inverse of [`Transfer::name`].
    pub fn from_name(name: &str) -> Result<Transfer> {
        match name {
            "linear" => Ok(Transfer::Linear),
            "sqrt" => Ok(Transfer::Sqrt),
            _ => Err(Error::UnknownName {
                kind: "BC1 transfer",
                name: name.into(),
                known: "linear, sqrt".into(),
            }),
        }
    }
}

impl std::str::FromStr for Transfer {
    type Err = Error;
    fn from_str(s: &str) -> Result<Transfer> {
        Transfer::from_name(s)
    }
}

/// Per-channel affine map plus transfer from the data's units to what a texture holds
/// (see the module docs for the exact formula). Scales are positive and finite.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RangeMap {
    /// `scale[c] > 0`: the width of channel `c`'s range.
    pub scale: [f32; 3],
    /// `bias[c]`: the value that maps to stored 0.
    pub bias: [f32; 3],
    /// Transfer applied after the affine map.
    pub transfer: Transfer,
}

pub(crate) fn non_finite(what: &str, i: usize, c: usize, v: f32) -> Error {
    Error::NonFinite {
        at: Location::new(what, format!("texel {i}, channel {c}")),
        found: format!("{v}"),
    }
}

impl RangeMap {
    /// The identity map (scale 1, bias 0) with `transfer`.
    pub fn identity(transfer: Transfer) -> RangeMap {
        RangeMap {
            scale: [1.0; 3],
            bias: [0.0; 3],
            transfer,
        }
    }

    /// Fits the map to `data` so every value maps into [0, 1]: per channel,
    /// `bias = 0, scale = max` if the channel has no negative values, else
    /// `bias = min, scale = max − min`; a constant (or all-zero) channel gets
    /// `scale = 1` if the rule gives 0. Errors on empty or non-finite data, or a
    /// range wider than f32 can hold.
    pub fn fit(data: &[[f32; 3]], transfer: Transfer) -> Result<RangeMap> {
        if data.is_empty() {
            return Err(Error::input(
                "<bc1 input>",
                "",
                "at least one texel",
                "none",
            ));
        }
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for (i, px) in data.iter().enumerate() {
            for c in 0..3 {
                let v = px[c];
                if !v.is_finite() {
                    return Err(non_finite("<bc1 input>", i, c, v));
                }
                lo[c] = lo[c].min(v);
                hi[c] = hi[c].max(v);
            }
        }
        let mut map = RangeMap::identity(transfer);
        for c in 0..3 {
            let bias = if lo[c] < 0.0 { lo[c] } else { 0.0 };
            let width = f64::from(hi[c]) - f64::from(bias);
            let mut scale = width as f32;
            if !scale.is_finite() {
                return Err(Error::Unsupported(format!(
                    "BC1 range map: channel {c} spans {}..{}, wider than f32 holds",
                    lo[c], hi[c]
                )));
            }
            if scale == 0.0 {
                scale = 1.0;
            }
            // Rounding `width` to f32 may have gone down: widen by an ulp until the
            // maximum maps to at most 1.
            while (f64::from(hi[c]) - f64::from(bias)) / f64::from(scale) > 1.0 {
                scale = f32::from_bits(scale.to_bits() + 1);
            }
            if !scale.is_finite() {
                return Err(Error::Unsupported(format!(
                    "BC1 range map: channel {c} spans {}..{}, wider than f32 holds",
                    lo[c], hi[c]
                )));
            }
            map.scale[c] = scale;
            map.bias[c] = bias;
        }
        Ok(map)
    }

    /// Stored value (in [0, 1] for values inside the fitted range) of `x` in
    /// channel `c` (0..3): `T((x − bias) / scale)`, in f64.
    pub fn encode_value(&self, x: f32, c: usize) -> f32 {
        let m = (f64::from(x) - f64::from(self.bias[c])) / f64::from(self.scale[c]);
        match self.transfer {
            Transfer::Linear => m as f32,
            Transfer::Sqrt => m.max(0.0).sqrt() as f32,
        }
    }

    /// Value in the data's units of stored `s` in channel `c`:
    /// `T⁻¹(s) · scale + bias`, in f64. Inverse of [`RangeMap::encode_value`] to f32
    /// precision.
    pub fn decode_value(&self, s: f32, c: usize) -> f32 {
        let s = f64::from(s);
        let m = match self.transfer {
            Transfer::Linear => s,
            Transfer::Sqrt => s * s,
        };
        (m * f64::from(self.scale[c]) + f64::from(self.bias[c])) as f32
    }

    /// Maps every texel; values are clamped into [0, 1] only against round-off
    /// (the caller fitted the map to these data).
    pub fn encode(&self, data: &[[f32; 3]]) -> Vec<[f32; 3]> {
        data.iter()
            .map(|px| std::array::from_fn(|c| self.encode_value(px[c], c).clamp(0.0, 1.0)))
            .collect()
    }

    /// Maps every stored texel back to the data's units.
    pub fn decode(&self, stored: &[[f32; 3]]) -> Vec<[f32; 3]> {
        stored
            .iter()
            .map(|px| std::array::from_fn(|c| self.decode_value(px[c], c)))
            .collect()
    }
}

/// The smallest power of two `s ≥ 1` with `max_abs / s` at most `max`.
fn pow2_scale(max_abs: f32, max: f32) -> f32 {
    let mut s = 1.0f32;
    // Doubling is exact, and `max_abs / s` is then exact too: the first s that
    // brings it under `max` is the smallest power of two that does.
    while max_abs / s > max && s < 2f32.powi(127) {
        s *= 2.0;
    }
    s
}

impl RangeMap {
    /// The mapping into the half range (linear transfer): per channel, `bias = min`
    /// when `bias_negatives` and the channel has negative values (unsigned BC6H), else
    /// 0; `scale` = the smallest power of two that brings the biased range within
    /// ±[`HALF_MAX`] (1 for data inside it).
    pub fn half_range(texels: &[[f32; 3]], bias_negatives: bool) -> RangeMap {
        RangeMap::float_range(texels, bias_negatives, [HALF_MAX; 3])
    }

    /// As [`RangeMap::half_range`], into ±`max[c]` per channel (the largest finite
    /// value of the channel's float format: 65024 for an 11-bit float, …).
    pub fn float_range(texels: &[[f32; 3]], bias_negatives: bool, max: [f32; 3]) -> RangeMap {
        let mut map = RangeMap::identity(Transfer::Linear);
        for c in 0..3 {
            let (lo, hi) = texels
                .iter()
                .fold((0.0f32, 0.0f32), |(a, b), t| (a.min(t[c]), b.max(t[c])));
            if bias_negatives && lo < 0.0 {
                map.bias[c] = lo;
            }
            let span = (f64::from(hi) - f64::from(map.bias[c]))
                .max(-(f64::from(lo) - f64::from(map.bias[c])));
            // Round the span up to f32 so the scale covers it.
            let mut span32 = span as f32;
            if !span32.is_finite() {
                span32 = f32::MAX;
            } else if f64::from(span32) < span {
                span32 = f32::from_bits(span32.to_bits() + 1);
            }
            map.scale[c] = pow2_scale(span32, max[c]);
        }
        map
    }
}
