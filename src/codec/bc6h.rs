//! BC6H (UF16 and SF16) as a probe-texture codec; the encoder is [`crate::bc6h`].
//!
//! Value mapping: unsigned BC6H biases each channel with negative values by its
//! minimum; both variants scale by a power of two when the data exceed the half range
//! ([`RangeMap::half_range`]). Texels are encoded minimising the linear error
//! ([`Bc6hMeasure::Linear`]): a shader weights and sums the coefficients, so their
//! absolute error matters, not a log-like one. `pack` weighs each texel by its
//! probe's importance ([`Codec::encode_weighted`], `crate::codec::weighted`), so that
//! a block minimises its probes' relative errors.

use super::{Clamps, Codec, PackOptions, RangeMap, Storage};
use crate::bc6h::{self, Bc6hMeasure, Bc6hSettings, Bc6hVariant, NonFinitePolicy};
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat, TextureShape};

/// BC6H in one variant.
#[derive(Debug, Clone, Copy)]
pub struct Bc6h {
    variant: Bc6hVariant,
}

/// BC6H UF16 (`bc6h`).
pub const UF16: Bc6h = Bc6h {
    variant: Bc6hVariant::Unsigned,
};

/// BC6H SF16 (`bc6h-signed`).
pub const SF16: Bc6h = Bc6h {
    variant: Bc6hVariant::Signed,
};

impl Bc6h {
    /// The encoder settings `pack` uses: `opts.bc6h_profile`, the linear measure,
    /// non-finite values refused (the packer checked them already).
    pub fn settings(&self, opts: &PackOptions) -> Bc6hSettings {
        Bc6hSettings {
            variant: self.variant,
            profile: opts.bc6h_profile,
            measure: Bc6hMeasure::Linear,
            non_finite: NonFinitePolicy::Reject,
        }
    }
}

impl Codec for Bc6h {
    fn storage(&self) -> Storage {
        match self.variant {
            Bc6hVariant::Unsigned => Storage::Bc6h,
            Bc6hVariant::Signed => Storage::Bc6hSigned,
        }
    }

    fn name(&self) -> &'static str {
        match self.variant {
            Bc6hVariant::Unsigned => "bc6h",
            Bc6hVariant::Signed => "bc6h-signed",
        }
    }

    fn format(&self) -> TextureFormat {
        match self.variant {
            Bc6hVariant::Unsigned => TextureFormat::Bc6hUf16,
            Bc6hVariant::Signed => TextureFormat::Bc6hSf16,
        }
    }

    fn bytes_per_texel(&self) -> f64 {
        1.0
    }

    fn value_map(&self, texels: &[[f32; 3]], _: &PackOptions) -> Result<RangeMap> {
        Ok(RangeMap::half_range(
            texels,
            self.variant == Bc6hVariant::Unsigned,
        ))
    }

    fn encode(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        opts: &PackOptions,
        name: &str,
    ) -> Result<(Texture, Clamps)> {
        self.encode_weighted(dims, mapped, None, opts, name)
    }

    fn decode(&self, t: &Texture) -> Result<Vec<[f32; 3]>> {
        self.decode_texels(t)
    }

    /// Within each block a texel's squared error counts in proportion to its
    /// importance ([`bc6h::encode_surface_weighted`]).
    fn encode_weighted(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        importance: Option<&[f32]>,
        opts: &PackOptions,
        name: &str,
    ) -> Result<(Texture, Clamps)> {
        let [w, h, d] = dims;
        if importance.is_some_and(|iw| iw.len() != mapped.len()) {
            return Err(Error::input(
                name,
                "importance",
                format!("{} weights", mapped.len()),
                "another count",
            ));
        }
        let settings = self.settings(opts);
        let per = (w as usize) * (h as usize);
        let mut data = Vec::new();
        let mut clamps = Clamps::default();
        for z in 0..d as usize {
            let (blocks, s) = bc6h::encode_surface_weighted(
                w as usize,
                h as usize,
                &mapped[z * per..(z + 1) * per],
                importance.map(|iw| &iw[z * per..(z + 1) * per]),
                &settings,
                name,
            )?;
            clamps.negatives += s.negatives_clamped;
            clamps.above_max += s.above_max_clamped;
            data.extend_from_slice(&blocks);
        }
        let shape = TextureShape::Volume { depth: d };
        Ok((Texture::new(self.format(), w, h, shape, data)?, clamps))
    }
}

impl Bc6h {
    fn decode_texels(&self, t: &Texture) -> Result<Vec<[f32; 3]>> {
        let (w, h) = (t.width, t.height);
        let slices = t.shape.slices();
        let mut v = Vec::with_capacity((w * h * slices) as usize);
        for z in 0..slices {
            let s = t.slice(z).ok_or_else(|| {
                Error::input("<texture>", format!("slice {z}"), "a slice", "none")
            })?;
            v.extend(bc6h::decode_surface(
                w as usize,
                h as usize,
                s,
                self.variant,
            )?);
        }
        Ok(v)
    }
}
