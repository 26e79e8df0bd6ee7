//! BC1 as a probe-texture codec; the encoder is [`crate::bc1`] (texpresso).
//!
//! Value mapping: each channel's range onto [0, 1] through the transfer
//! ([`RangeMap::fit`]).

use super::{Clamps, Codec, PackOptions, Profile, RangeMap, Storage, Transfer};
use crate::bc1::{self as enc, Bc1Profile};
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat, TextureShape};

/// BC1 encoder settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bc1Settings {
    /// Endpoint fit.
    pub profile: Bc1Profile,
    /// Transfer after the range map.
    pub transfer: Transfer,
}

impl Bc1Settings {
    /// The settings of `profile`, linear transfer.
    pub fn with_profile(profile: Profile) -> Bc1Settings {
        Bc1Settings {
            profile: profile.bc1(),
            transfer: Transfer::Linear,
        }
    }

    /// Range fit.
    pub fn fast() -> Bc1Settings {
        Self::with_profile(Profile::Fast)
    }

    /// Cluster fit.
    pub fn best() -> Bc1Settings {
        Self::with_profile(Profile::Best)
    }
}

impl Default for Bc1Settings {
    /// Range fit, linear.
    fn default() -> Bc1Settings {
        Self::with_profile(Profile::Default)
    }
}

/// BC1 UNORM (`bc1`).
#[derive(Debug, Clone, Copy)]
pub struct Bc1;

/// The registered instance.
pub const BC1: Bc1 = Bc1;

impl Bc1 {
    /// The settings `opts` holds for BC1.
    pub fn settings(&self, opts: &PackOptions) -> Bc1Settings {
        Bc1Settings {
            profile: opts.bc1_profile,
            transfer: opts.bc1_transfer,
        }
    }
}

impl Codec for Bc1 {
    fn storage(&self) -> Storage {
        Storage::Bc1
    }

    fn name(&self) -> &'static str {
        "bc1"
    }

    fn format(&self) -> TextureFormat {
        TextureFormat::Bc1Unorm
    }

    fn bytes_per_texel(&self) -> f64 {
        0.5
    }

    fn value_map(&self, texels: &[[f32; 3]], opts: &PackOptions) -> Result<RangeMap> {
        RangeMap::fit(texels, self.settings(opts).transfer)
    }

    fn encode(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        opts: &PackOptions,
        _name: &str,
    ) -> Result<(Texture, Clamps)> {
        let [w, h, d] = dims;
        let blocks = enc::encode_bc1_stored(w, h, mapped, self.settings(opts).profile)?;
        let shape = TextureShape::Volume { depth: d };
        let t = Texture::new(self.format(), w, h, shape, blocks)?;
        Ok((t, Clamps::default()))
    }

    fn decode(&self, t: &Texture) -> Result<Vec<[f32; 3]>> {
        let (w, h) = (t.width, t.height);
        let slices = t.shape.slices();
        let mut v = Vec::with_capacity((w * h * slices) as usize);
        for z in 0..slices {
            let s = t.slice(z).ok_or_else(|| {
                Error::input("<texture>", format!("slice {z}"), "a slice", "none")
            })?;
            v.extend(enc::decode_bc1_surface(w, h, s)?);
        }
        Ok(v)
    }
}
