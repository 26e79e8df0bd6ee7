//! The in-memory GPU texture that the codecs produce and the containers store.
//!
//! A [`Texture`] is one mip level of a 2D texture, a 2D array or a volume, in one
//! [`TextureFormat`]. Its bytes are laid out exactly as DDS and KTX2 store them:
//! slices (array layers, or depth slices of a volume) one after another, each slice a
//! tightly packed surface of block rows from top to bottom, each block row of blocks
//! from left to right. Uncompressed formats have 1×1 "blocks" (texels); BC formats
//! have 4×4 blocks, and in a volume they are 4×4×1 per depth slice (each slice is
//! compressed independently, as D3D and Vulkan require). Partial blocks at the right
//! and bottom edges are stored whole.
//!
//! Units: widths, heights, depths and layer counts are texels/slices; sizes are bytes.
//! Float formats store IEEE binary16 or binary32, little endian, channels in R, G, B,
//! A order.

use crate::error::{Error, Result};

/// Largest width, height, depth or layer count accepted (2^16): well above every GPU
/// limit (D3D12: 16384 for 2D, 2048 for 3D), and small enough that sizes derived from
/// a damaged header are rejected before anything is allocated.
pub const MAX_DIMENSION: u32 = 1 << 16;

/// Largest finite half float (f16), 65504: the range of the half formats and of BC6H.
/// Finite f32 values of magnitude from 65520 up round to ±Inf in f16 (round to nearest
/// even; the step below the maximum is 32).
pub const HALF_MAX: f32 = 65504.0;

/// Clamps `v` to ±[`HALF_MAX`] when its magnitude is beyond it (±Inf included; the sign
/// is kept) and says whether it did; NaN and values in range are left alone. The one
/// f16 clamp: the RGBA16F and BC6H encoders and the stability battery
/// (`stability::clamp_to_f16_range`) call it.
#[inline]
pub fn clamp_to_half(v: &mut f32) -> bool {
    if v.abs() > HALF_MAX {
        *v = HALF_MAX.copysign(*v);
        true
    } else {
        false
    }
}

/// Pixel format of a [`Texture`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TextureFormat {
    /// BC6H, unsigned half-float RGB, 16 bytes per 4×4 block.
    Bc6hUf16,
    /// BC6H, signed half-float RGB, 16 bytes per 4×4 block.
    Bc6hSf16,
    /// BC1 (DXT1) RGB, unsigned normalised 5:6:5 endpoints, 8 bytes per 4×4 block.
    Bc1Unorm,
    /// Four binary16 channels, 8 bytes per texel.
    Rgba16Float,
    /// Four binary32 channels, 16 bytes per texel.
    Rgba32Float,
    /// One binary16 channel, 2 bytes per texel.
    R16Float,
    /// One binary32 channel, 4 bytes per texel.
    R32Float,
    /// Packed unsigned floats, 4 bytes per texel: R and G 11 bits (5-bit exponent,
    /// 6-bit mantissa), B 10 bits (5-bit mantissa), R in the lowest bits
    /// (DXGI_FORMAT_R11G11B10_FLOAT, VK_FORMAT_B10G11R11_UFLOAT_PACK32).
    Rg11b10Float,
    /// Three 9-bit mantissas sharing a 5-bit exponent, 4 bytes per texel, R in the
    /// lowest bits (DXGI_FORMAT_R9G9B9E5_SHAREDEXP, VK_FORMAT_E5B9G9R9_UFLOAT_PACK32).
    Rgb9e5Float,
}

impl TextureFormat {
    /// Every format, in declaration order.
    pub const ALL: [TextureFormat; 9] = [
        TextureFormat::Bc6hUf16,
        TextureFormat::Bc6hSf16,
        TextureFormat::Bc1Unorm,
        TextureFormat::Rgba16Float,
        TextureFormat::Rgba32Float,
        TextureFormat::R16Float,
        TextureFormat::R32Float,
        TextureFormat::Rg11b10Float,
        TextureFormat::Rgb9e5Float,
    ];

    /// Block width and height in texels: (4, 4) for BC formats, (1, 1) otherwise.
    pub fn block_dims(self) -> (u32, u32) {
        if self.is_block_compressed() {
            (4, 4)
        } else {
            (1, 1)
        }
    }

    /// Whether the format is block compressed (BC1, BC6H).
    pub fn is_block_compressed(self) -> bool {
        matches!(
            self,
            TextureFormat::Bc6hUf16 | TextureFormat::Bc6hSf16 | TextureFormat::Bc1Unorm
        )
    }

    /// Bytes per block (per texel for uncompressed formats).
    pub fn bytes_per_block(self) -> u32 {
        match self {
            TextureFormat::Bc6hUf16 | TextureFormat::Bc6hSf16 => 16,
            TextureFormat::Bc1Unorm => 8,
            TextureFormat::Rgba16Float => 8,
            TextureFormat::Rgba32Float => 16,
            TextureFormat::R16Float => 2,
            TextureFormat::R32Float => 4,
            TextureFormat::Rg11b10Float | TextureFormat::Rgb9e5Float => 4,
        }
    }

    /// Whether the format packs its channels into one 32-bit word per texel
    /// (R11G11B10F, RGB9E5): no per-channel bytes, read and written by its codec.
    pub fn is_packed32(self) -> bool {
        matches!(
            self,
            TextureFormat::Rg11b10Float | TextureFormat::Rgb9e5Float
        )
    }

    /// Channels per texel for uncompressed formats with whole-byte channels; `None`
    /// for BC and packed formats.
    pub fn channels(self) -> Option<usize> {
        match self {
            TextureFormat::Rgba16Float | TextureFormat::Rgba32Float => Some(4),
            TextureFormat::R16Float | TextureFormat::R32Float => Some(1),
            _ => None,
        }
    }

    /// Bytes per channel for uncompressed formats (2 for half, 4 for float); `None`
    /// for BC and packed formats.
    pub fn channel_bytes(self) -> Option<usize> {
        match self {
            TextureFormat::Rgba16Float | TextureFormat::R16Float => Some(2),
            TextureFormat::Rgba32Float | TextureFormat::R32Float => Some(4),
            _ => None,
        }
    }

    /// Stable name used on the command line and in manifests.
    pub fn name(self) -> &'static str {
        match self {
            TextureFormat::Bc6hUf16 => "bc6h",
            TextureFormat::Bc6hSf16 => "bc6h-signed",
            TextureFormat::Bc1Unorm => "bc1",
            TextureFormat::Rgba16Float => "rgba16f",
            TextureFormat::Rgba32Float => "rgba32f",
            TextureFormat::R16Float => "r16f",
            TextureFormat::R32Float => "r32f",
            TextureFormat::Rg11b10Float => "r11g11b10f",
            TextureFormat::Rgb9e5Float => "rgb9e5",
        }
    }

    /// Inverse of [`TextureFormat::name`]; an [`Error::UnknownName`] lists the names.
    pub fn from_name(name: &str) -> Result<TextureFormat> {
        TextureFormat::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "texture format",
                name: name.to_string(),
                known: TextureFormat::ALL.map(|f| f.name()).join(", "),
            })
    }

    /// Bytes of one `width`×`height` surface (one slice): whole blocks, rows tightly
    /// packed. `None` if the size does not fit in `usize` (never for dimensions up to
    /// [`MAX_DIMENSION`]).
    pub fn surface_bytes(self, width: u32, height: u32) -> Option<usize> {
        let (bw, bh) = self.block_dims();
        let blocks_x = u64::from(width.div_ceil(bw));
        let blocks_y = u64::from(height.div_ceil(bh));
        let bytes = blocks_x
            .checked_mul(blocks_y)?
            .checked_mul(u64::from(self.bytes_per_block()))?;
        usize::try_from(bytes).ok()
    }

    /// Bytes of one row of blocks (the DDS "pitch").
    pub fn row_bytes(self, width: u32) -> Option<usize> {
        let (bw, _) = self.block_dims();
        let bytes = u64::from(width.div_ceil(bw)).checked_mul(u64::from(self.bytes_per_block()))?;
        usize::try_from(bytes).ok()
    }
}

impl std::fmt::Display for TextureFormat {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How the slices of a [`Texture`] are to be interpreted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TextureShape {
    /// A single 2D surface.
    Tex2D,
    /// `layers` 2D surfaces addressed by layer index (no filtering between layers).
    Array2D {
        /// Number of layers, at least 1.
        layers: u32,
    },
    /// A 3D texture of `depth` slices (filtered between slices).
    Volume {
        /// Number of depth slices, at least 1.
        depth: u32,
    },
}

impl TextureShape {
    /// Number of stored slices: 1, the layer count, or the depth.
    pub fn slices(self) -> u32 {
        match self {
            TextureShape::Tex2D => 1,
            TextureShape::Array2D { layers } => layers,
            TextureShape::Volume { depth } => depth,
        }
    }
}

/// One mip level of a texture with its bytes (see the module docs for the layout).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Texture {
    /// Pixel format.
    pub format: TextureFormat,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// 2D, array or volume.
    pub shape: TextureShape,
    /// Slices one after another, each [`TextureFormat::surface_bytes`] long.
    pub data: Vec<u8>,
}

impl Texture {
    /// The byte count of this texture's format and size, or an error when `data` does
    /// not hold exactly that many bytes (the fields are public: a container writer
    /// checks before writing).
    pub fn checked_bytes(&self) -> Result<usize> {
        let expected = Self::expected_bytes(self.format, self.width, self.height, self.shape)?;
        if self.data.len() != expected {
            return Err(Error::input(
                "<texture>",
                "data",
                format!(
                    "{expected} bytes ({} slice(s) of {}×{} {})",
                    self.shape.slices(),
                    self.width,
                    self.height,
                    self.format
                ),
                format!("{} bytes", self.data.len()),
            ));
        }
        Ok(expected)
    }

    /// A texture from its parts, checking that every dimension is in
    /// `1..=MAX_DIMENSION` and that `data.len()` is exactly
    /// `slices × surface_bytes(width, height)`.
    pub fn new(
        format: TextureFormat,
        width: u32,
        height: u32,
        shape: TextureShape,
        data: Vec<u8>,
    ) -> Result<Texture> {
        let t = Texture {
            format,
            width,
            height,
            shape,
            data,
        };
        t.checked_bytes()?;
        Ok(t)
    }

    /// The byte length a texture of this format, size and shape must have; an error
    /// if a dimension is 0 or above [`MAX_DIMENSION`].
    pub fn expected_bytes(
        format: TextureFormat,
        width: u32,
        height: u32,
        shape: TextureShape,
    ) -> Result<usize> {
        let dims = [
            ("width", width),
            ("height", height),
            (
                match shape {
                    TextureShape::Volume { .. } => "depth",
                    _ => "layers",
                },
                shape.slices(),
            ),
        ];
        for (what, v) in dims {
            if v == 0 || v > MAX_DIMENSION {
                return Err(Error::input(
                    "<texture>",
                    what,
                    format!("1..={MAX_DIMENSION}"),
                    v.to_string(),
                ));
            }
        }
        format
            .surface_bytes(width, height)
            .and_then(|s| s.checked_mul(shape.slices() as usize))
            .ok_or_else(|| {
                Error::Unsupported(format!(
                    "a {width}×{height}×{} {format} texture does not fit in memory",
                    shape.slices()
                ))
            })
    }

    /// Bytes of one slice.
    pub fn slice_bytes(&self) -> usize {
        self.data.len() / self.shape.slices().max(1) as usize
    }

    /// The bytes of slice `i` (array layer or depth slice), `None` if out of range.
    pub fn slice(&self, i: u32) -> Option<&[u8]> {
        let n = self.slice_bytes();
        let start = (i as usize).checked_mul(n)?;
        self.data.get(start..start.checked_add(n)?)
    }

    /// Builds an uncompressed float texture from `values`: texels in slice, row,
    /// column order, [`TextureFormat::channels`] values per texel. Errors: a BC
    /// format, a wrong length, a non-finite value ([`Error::NonFinite`]), or a value
    /// outside ±65504 for a half format (it would become infinite).
    pub fn from_f32(
        format: TextureFormat,
        width: u32,
        height: u32,
        shape: TextureShape,
        values: &[f32],
    ) -> Result<Texture> {
        let (Some(channels), Some(cb)) = (format.channels(), format.channel_bytes()) else {
            return Err(Error::Unsupported(format!(
                "Texture::from_f32 builds uncompressed formats only, not {format}"
            )));
        };
        let bytes = Self::expected_bytes(format, width, height, shape)?;
        let count = bytes / cb;
        if values.len() != count {
            return Err(Error::input(
                "<texture values>",
                "",
                format!(
                    "{count} values ({} slice(s) × {width}×{height} × {channels} channel(s))",
                    shape.slices()
                ),
                format!("{} values", values.len()),
            ));
        }
        let mut data = Vec::with_capacity(bytes);
        for (i, &v) in values.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    at: crate::error::Location::new("<texture values>", format!("value {i}")),
                    found: format!("{v}"),
                });
            }
            if cb == 2 {
                if v.abs() > HALF_MAX {
                    return Err(Error::input(
                        "<texture values>",
                        format!("value {i}"),
                        format!("a value within ±{HALF_MAX} for {format}"),
                        format!("{v}"),
                    ));
                }
                data.extend_from_slice(&half::f16::from_f32(v).to_le_bytes());
            } else {
                data.extend_from_slice(&v.to_le_bytes());
            }
        }
        Texture::new(format, width, height, shape, data)
    }

    /// Reads an uncompressed float texture back to f32 values (the inverse of
    /// [`Texture::from_f32`], exact for binary32 and for values representable in
    /// binary16). An [`Error::Unsupported`] for BC formats: decode those with their
    /// codec.
    pub fn to_f32(&self) -> Result<Vec<f32>> {
        match self.format.channel_bytes() {
            Some(2) => Ok(self
                .data
                .chunks_exact(2)
                .map(|c| half::f16::from_le_bytes([c[0], c[1]]).to_f32())
                .collect()),
            Some(4) => Ok(self
                .data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect()),
            _ => Err(Error::Unsupported(format!(
                "Texture::to_f32 reads uncompressed formats only, not {}",
                self.format
            ))),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_unknown_is_err() {
        for f in TextureFormat::ALL {
            assert_eq!(TextureFormat::from_name(f.name()).unwrap(), f);
        }
        assert!(TextureFormat::from_name("bc7").is_err());
    }

    #[test]
    fn surface_bytes_counts_partial_blocks() {
        // 5×3 BC1: 2×1 blocks of 8 bytes, counted by hand.
        assert_eq!(TextureFormat::Bc1Unorm.surface_bytes(5, 3), Some(16));
        assert_eq!(TextureFormat::Bc6hUf16.surface_bytes(8, 8), Some(64));
        assert_eq!(TextureFormat::Rgba16Float.surface_bytes(3, 2), Some(48));
        assert_eq!(TextureFormat::R16Float.surface_bytes(3, 3), Some(18));
    }

    #[test]
    fn new_rejects_wrong_length_and_zero_dims() {
        let f = TextureFormat::R32Float;
        assert!(Texture::new(f, 2, 2, TextureShape::Tex2D, vec![0; 16]).is_ok());
        assert!(Texture::new(f, 2, 2, TextureShape::Tex2D, vec![0; 15]).is_err());
        assert!(Texture::new(f, 0, 2, TextureShape::Tex2D, vec![]).is_err());
        assert!(Texture::new(f, 2, 2, TextureShape::Volume { depth: 0 }, vec![]).is_err());
        let big = MAX_DIMENSION + 1;
        assert!(Texture::new(f, big, 1, TextureShape::Tex2D, vec![]).is_err());
    }

    #[test]
    fn f32_round_trip_and_checks() {
        let vals: Vec<f32> = (0..2 * 3 * 2 * 4).map(|i| i as f32 * 0.25 - 3.0).collect();
        for f in [TextureFormat::Rgba16Float, TextureFormat::Rgba32Float] {
            let t = Texture::from_f32(f, 2, 3, TextureShape::Array2D { layers: 2 }, &vals).unwrap();
            // Quarter steps of small integers are exact in binary16.
            assert_eq!(t.to_f32().unwrap(), vals);
        }
        let shape = TextureShape::Tex2D;
        assert!(Texture::from_f32(TextureFormat::R16Float, 1, 1, shape, &[70000.0]).is_err());
        assert!(Texture::from_f32(TextureFormat::R32Float, 1, 1, shape, &[f32::NAN]).is_err());
        assert!(Texture::from_f32(TextureFormat::R32Float, 1, 1, shape, &[1.0, 2.0]).is_err());
        assert!(Texture::from_f32(TextureFormat::Bc1Unorm, 4, 4, shape, &[0.0; 48]).is_err());
    }
}
