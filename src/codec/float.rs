//! Uncompressed float textures: RGBA16F and RGBA32F (alpha unused, stored as 0).
//!
//! Value mapping: RGBA32F is the identity (exact); RGBA16F scales by a power of two
//! when the data exceed the half range ([`RangeMap::half_range`]), and clamps (counted)
//! a value that rounds just past it after mapping.

use super::{Clamps, Codec, PackOptions, RangeMap, Storage, Transfer};
use crate::error::Result;
use crate::texture::{clamp_to_half, Texture, TextureFormat, TextureShape};

/// An uncompressed RGBA float format.
#[derive(Debug, Clone, Copy)]
pub struct Float {
    half: bool,
}

/// RGBA16F (`rgba16f`).
pub const RGBA16F: Float = Float { half: true };

/// RGBA32F (`rgba32f`).
pub const RGBA32F: Float = Float { half: false };

impl Codec for Float {
    fn storage(&self) -> Storage {
        if self.half {
            Storage::Rgba16f
        } else {
            Storage::Rgba32f
        }
    }

    fn name(&self) -> &'static str {
        if self.half {
            "rgba16f"
        } else {
            "rgba32f"
        }
    }

    fn format(&self) -> TextureFormat {
        if self.half {
            TextureFormat::Rgba16Float
        } else {
            TextureFormat::Rgba32Float
        }
    }

    fn bytes_per_texel(&self) -> f64 {
        if self.half {
            8.0
        } else {
            16.0
        }
    }

    fn value_map(&self, texels: &[[f32; 3]], _: &PackOptions) -> Result<RangeMap> {
        Ok(if self.half {
            RangeMap::half_range(texels, false)
        } else {
            RangeMap::identity(Transfer::Linear)
        })
    }

    fn encode(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        _: &PackOptions,
        _name: &str,
    ) -> Result<(Texture, Clamps)> {
        let [w, h, d] = dims;
        let mut clamps = Clamps::default();
        let mut v = Vec::with_capacity(mapped.len() * 4);
        for m in mapped {
            v.extend_from_slice(&[m[0], m[1], m[2], 0.0]);
        }
        if self.half {
            // A value that rounds just past the half range after mapping.
            for x in v.iter_mut() {
                if clamp_to_half(x) {
                    clamps.above_max += 1;
                }
            }
        }
        let shape = TextureShape::Volume { depth: d };
        Ok((Texture::from_f32(self.format(), w, h, shape, &v)?, clamps))
    }

    fn decode(&self, t: &Texture) -> Result<Vec<[f32; 3]>> {
        Ok(t.to_f32()?
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2]])
            .collect())
    }
}
