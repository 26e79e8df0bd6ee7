//! Per-probe normalised layouts (`norm-bc6h`, `norm-bc6h-signed`): a scale texture
//! holding each probe's largest coefficient magnitude, plus the coefficient textures
//! of the plain layout holding the coefficients divided by it (values in [−1, 1]),
//! in BC6H (`formats/pack-layouts.md`).
//!
//! Why: a BC6H block holds 16 probes; a bright probe sets the block's endpoints and
//! the dark ones get its absolute precision, so their relative error is large.
//! Normalised, every probe of a block has values of size ~1 and gets the same relative
//! precision.
//!
//! Scale texture: R16F, one channel, `s_p = max_k |c_{p,k}|` rounded up to the next
//! binary16 (so `|c/s| ≤ 1`), times a power of two where the scales exceed the half
//! range; a probe whose coefficients are all 0 stores 0 and values 0.
//!
//! Lookup: `c_k(x) = filter(scale)(x) · map_k(filter(values_k)(x))`. Hardware filters
//! the two textures separately, so between probes this is not the trilinear blend of
//! the probes' coefficients (`Σ w s · Σ w n ≠ Σ w s n`): [`Volume::coeffs_at`]
//! emulates it and [`Volume::between`] measures it against the blend.

use super::{PackOptions, RangeMap, Storage};
use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::pack::between::{self, BetweenError, FilterSet};
use crate::pack::pipeline::Prepared;
use crate::pack::PackedTexture;
use crate::texture::{Texture, TextureFormat, TextureShape, HALF_MAX};
use half::f16;

/// A per-probe normalised layout, by the storage of its value textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Normalised {
    /// Values in BC6H UF16 (biased by −1 per texture channel where negative).
    Bc6h,
    /// Values in BC6H SF16.
    Bc6hSigned,
}

/// Bytes per probe of the scale texture (R16F).
pub const SCALE_BYTES: f64 = 2.0;

impl Normalised {
    /// Every layout.
    pub const ALL: [Normalised; 2] = [Normalised::Bc6h, Normalised::Bc6hSigned];

    /// Name (`norm-bc6h`, `norm-bc6h-signed`), as `report` shows it.
    pub fn name(self) -> &'static str {
        match self {
            Normalised::Bc6h => "norm-bc6h",
            Normalised::Bc6hSigned => "norm-bc6h-signed",
        }
    }

    /// The names, comma separated.
    pub fn names() -> String {
        crate::error::join_names(Normalised::ALL.map(Normalised::name))
    }

    /// By name.
    pub fn from_name(s: &str) -> Result<Normalised> {
        Normalised::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "normalised layout",
                name: s.into(),
                known: Normalised::names(),
            })
    }

    /// The storage of the value textures.
    pub fn values(self) -> Storage {
        match self {
            Normalised::Bc6h => Storage::Bc6h,
            Normalised::Bc6hSigned => Storage::Bc6hSigned,
        }
    }

    /// Packs `prep` (see [`crate::pack::pipeline::prepare`]) of a `dims` volume:
    /// the scale texture, the value textures (encoded with `opts`' profile) and what
    /// a lookup decodes. `name` names the volume in errors.
    pub fn pack(
        self,
        prep: &Prepared,
        dims: [u32; 3],
        opts: &PackOptions,
        name: &str,
    ) -> Result<Volume> {
        let n = prep.stored.len() / prep.stored_cpp.max(1);
        let cpp = prep.stored_cpp;
        let raw: Vec<f32> = (0..n)
            .map(|p| {
                prep.stored[p * cpp..(p + 1) * cpp]
                    .iter()
                    .fold(0.0f32, |m, &v| m.max(v.abs()))
            })
            .collect();
        if let Some(p) = raw.iter().position(|s| !s.is_finite()) {
            return Err(Error::input(
                name,
                format!("probe {p}"),
                "finite coefficients",
                "a non-finite one",
            ));
        }
        // The power of two that brings the largest scale under the half range.
        let texels: Vec<[f32; 3]> = raw.iter().map(|&s| [s, 0.0, 0.0]).collect();
        let map = RangeMap::half_range(&texels, false);
        let stored: Vec<f32> = raw
            .iter()
            .map(|&s| round_up_half(s / map.scale[0]))
            .collect();
        let bytes: Vec<u8> = stored
            .iter()
            .flat_map(|&s| f16::from_f32(s).to_bits().to_le_bytes())
            .collect();
        let scale_texture = Texture::new(
            TextureFormat::R16Float,
            dims[0],
            dims[1],
            TextureShape::Volume { depth: dims[2] },
            bytes,
        )?;
        let scales: Vec<f32> = stored.iter().map(|&s| s * map.scale[0]).collect();
        let mut values = prep.clone();
        for (p, &s) in scales.iter().enumerate() {
            for v in &mut values.stored[p * cpp..(p + 1) * cpp] {
                // |v| ≤ s (s rounded up), so the quotient is in [−1, 1].
                *v = if s > 0.0 { *v / s } else { 0.0 };
            }
        }
        let vopts = PackOptions {
            storage: self.values(),
            ..*opts
        };
        let (textures, _) = values.pack(dims, &vopts)?;
        let written = textures.iter().filter(|t| t.texture.is_some()).count();
        let norm = values.decode(&textures, n)?;
        let ecpp = prep.encoding.coeffs_per_probe();
        let decoded: Vec<f32> = (0..n)
            .flat_map(|p| {
                let s = scales[p];
                norm[p * ecpp..(p + 1) * ecpp]
                    .iter()
                    .map(move |&v| (f64::from(v) * f64::from(s)) as f32)
            })
            .collect();
        let filter = FilterSet::from_packed(
            &prep.encoding,
            prep.stored_cpp,
            prep.chroma,
            &textures,
            dims,
        )?;
        Ok(Volume {
            dims,
            scale_map: map,
            scale_stored: stored,
            scale_texture,
            textures,
            filter,
            decoded,
            bytes_per_probe: written as f64 * self.values().bytes_per_texel() + SCALE_BYTES,
        })
    }
}

/// The smallest binary16 at or above `v` (`v` ≥ 0, at most [`HALF_MAX`]), as f32.
fn round_up_half(v: f32) -> f32 {
    let h = f16::from_f32(v);
    if h.to_f32() >= v {
        h.to_f32()
    } else {
        f16::from_bits(h.to_bits() + 1).to_f32().min(HALF_MAX)
    }
}

/// A packed normalised volume.
#[derive(Debug, Clone)]
pub struct Volume {
    /// Probes along x, y, z (= texels of every texture).
    pub dims: [u32; 3],
    /// The scale texture's value mapping (`scale = stored · map.scale[0]`).
    pub scale_map: RangeMap,
    /// Stored scale per probe (the R16F texels).
    pub scale_stored: Vec<f32>,
    /// The scale texture (R16F).
    pub scale_texture: Texture,
    /// The value textures (the plain layout's, holding the normalised values).
    pub textures: Vec<PackedTexture>,
    /// The value textures as the sampler sees them.
    pub filter: FilterSet,
    /// Decoded coefficients at the probes (encoding layout, probe-major).
    pub decoded: Vec<f32>,
    /// Bytes per probe: the value textures written plus the scale.
    pub bytes_per_probe: f64,
}

impl Volume {
    /// The coefficients a lookup gets at texel coordinate `base + f` (see
    /// [`FilterSet::coeffs_at`]): the filtered scale (rounded to f32 as it leaves the
    /// sampler, then mapped) times the filtered, mapped values.
    pub fn coeffs_at(&self, base: [u32; 3], f: [f64; 3]) -> Vec<f64> {
        let w = between::weights(f);
        let [sx, sy, _] = self.dims.map(|v| v as usize);
        let mut acc = 0.0f64;
        for (i, &wi) in w.iter().enumerate() {
            if wi == 0.0 {
                continue;
            }
            let q: [usize; 3] =
                [0, 1, 2].map(|a| (base[a] + ((i >> a) & 1) as u32).min(self.dims[a] - 1) as usize);
            acc += wi * f64::from(self.scale_stored[q[0] + sx * (q[1] + sy * q[2])]);
        }
        let s = f64::from(self.scale_map.decode_value(acc as f32, 0));
        let mut v = self.filter.coeffs_at(base, f);
        for x in &mut v {
            *x *= s;
        }
        v
    }

    /// The error between probes (`formats/between.md`) of this volume against the
    /// blend of `input` (encoding `input_enc`, in the stored signal), `directions`
    /// per point; `None` without a cell of valid corners.
    pub fn between(
        &self,
        directions: usize,
        input_enc: &Encoding,
        input: &[f32],
        valid: Option<&[bool]>,
    ) -> Option<BetweenError> {
        let (points, stride) = between::sample_points(self.dims, valid);
        if points.is_empty() {
            return None;
        }
        let set = crate::metrics::DirectionSet::fibonacci(directions);
        let errs = between::point_errors(
            &set,
            input_enc,
            input,
            self.dims,
            &points,
            std::slice::from_ref(&self.filter.encoding),
            &|i| (0, self.coeffs_at(points[i].cell, points[i].f)),
        );
        Some(between::summarize_points(&errs, stride))
    }
}

impl std::str::FromStr for Normalised {
    type Err = Error;
    fn from_str(s: &str) -> Result<Normalised> {
        Normalised::from_name(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_round_up_to_the_next_half() {
        for v in [0.0f32, 1.0, 1.0001, 2.71, 1e-6, 65000.0] {
            let r = round_up_half(v);
            assert!(r >= v, "{v} -> {r}");
            // r is a half and the half below it is below v
            let h = f16::from_f32(r);
            assert_eq!(h.to_f32(), r);
            if h.to_bits() > 0 {
                assert!(f16::from_bits(h.to_bits() - 1).to_f32() < v, "{v}");
            }
        }
    }
}
