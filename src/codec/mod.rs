//! The texture codecs `pack` stores probe textures in, behind one seam.
//!
//! Each storage is one module implementing [`Codec`]: its texture format, its bytes per
//! texel, its value mapping (the [`RangeMap`] from the data's units to what the texture
//! holds), and encode/decode of a volume texture. [`Storage`] names them (CLI and
//! manifest names); [`Storage::codec`] is the one registration table. The packing code
//! (`crate::pack`) calls only through this seam.
//!
//! Adding a codec: a module here implementing [`Codec`], and one registration (a
//! [`Storage`] variant, its entry in [`Storage::ALL`] and its arm in [`Storage::codec`]).
//!
//! Settings: [`PackOptions`] carries every codec's settings (its profile, and the BC1
//! transfer), built from one [`Profile`] by [`PackOptions::with_profile`]; each codec
//! reads its own part (`Bc6hSettings`, `Bc1Settings`, the shape of ISPC's and bc7enc's
//! per-format settings with `fast()`, `default()`, `best()` presets).

pub mod bc1;
pub mod bc6h;
pub mod float;
pub mod map;
pub mod normalised;
pub mod peers;
pub mod r11g11b10f;
pub mod rgb9e5;
pub mod weighted;

pub use map::{RangeMap, Transfer};

use crate::bc1::Bc1Profile;
use crate::bc6h::Bc6hProfile;
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat};

/// What encoding changed, counted (never silent).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Clamps {
    /// Values raised to 0 (unsigned BC6H).
    pub negatives: u64,
    /// Values clamped to ±[`crate::texture::HALF_MAX`].
    pub above_max: u64,
}

/// One texture codec (see the module docs).
pub trait Codec: Sync {
    /// The storage this codec is registered as.
    fn storage(&self) -> Storage;

    /// CLI / manifest name (`bc6h`, `rgba16f`, …).
    fn name(&self) -> &'static str;

    /// The texture format it writes.
    fn format(&self) -> TextureFormat;

    /// Bytes per texel of one texture (block formats: per 4×4 block / 16).
    fn bytes_per_texel(&self) -> f64;

    /// The value mapping of one texture holding `texels` (it must cover their range).
    fn value_map(&self, texels: &[[f32; 3]], opts: &PackOptions) -> Result<RangeMap>;

    /// Encodes `mapped` texels (already through the value mapping; x fastest, then y,
    /// then z) of a `dims` = (width, height, depth) volume texture: the texture, and
    /// what was clamped. `name` names the texture in
    /// errors. Block formats encode each 4×4 block of each slice on its own.
    fn encode(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        opts: &PackOptions,
        name: &str,
    ) -> Result<(Texture, Clamps)>;

    /// [`Codec::encode`] with a per-texel importance (`importance[i]` for texel i, in
    /// the texel order of `mapped`; finite, ≥ 0): codecs that can weigh their error
    /// (BC6H) count each texel's squared error in proportion to it; the others ignore
    /// it. `None`: the same bytes as [`Codec::encode`].
    fn encode_weighted(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        importance: Option<&[f32]>,
        opts: &PackOptions,
        name: &str,
    ) -> Result<(Texture, Clamps)> {
        let _ = importance;
        self.encode(dims, mapped, opts, name)
    }

    /// Decodes a texture of this codec's format to stored (mapped) values, texel-major
    /// (x fastest, y, then slices).
    fn decode(&self, t: &Texture) -> Result<Vec<[f32; 3]>>;
}

/// The texture formats `pack` writes, by CLI name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Storage {
    /// BC6H UF16.
    Bc6h,
    /// BC6H SF16.
    Bc6hSigned,
    /// BC1 with a per-texture range mapping.
    Bc1,
    /// RGBA16F (alpha unused).
    Rgba16f,
    /// RGBA32F (alpha unused): exact.
    Rgba32f,
    /// R11G11B10F: unsigned 11/11/10-bit floats, 4 bytes per texel.
    R11g11b10f,
    /// RGB9E5: 9-bit mantissas with a shared exponent, 4 bytes per texel.
    Rgb9e5,
    /// Per-probe normalised (`norm-bc6h`, [`normalised`]): an R16F scale texture and
    /// the coefficients over it in BC6H UF16. Not a texture format: the value textures
    /// are [`Storage::Bc6h`] ([`Storage::values`]), and packing goes through
    /// [`normalised::Normalised::pack`], never through [`Storage::codec`] alone.
    NormBc6h,
    /// `norm-bc6h-signed`: as [`Storage::NormBc6h`] with the values in BC6H SF16.
    NormBc6hSigned,
}

impl Storage {
    /// Every storage, cheapest first.
    pub const ALL: [Storage; 7] = [
        Storage::Bc1,
        Storage::Bc6h,
        Storage::Bc6hSigned,
        Storage::R11g11b10f,
        Storage::Rgb9e5,
        Storage::Rgba16f,
        Storage::Rgba32f,
    ];

    /// The per-probe normalised layouts `pack` writes (not in [`Storage::ALL`]: they
    /// are no texture format of their own; `pack --texture`, `--candidates`).
    pub const NORMALISED: [Storage; 2] = [Storage::NormBc6h, Storage::NormBc6hSigned];

    /// The normalised layout this storage stands for, if it is one.
    pub fn normalised(self) -> Option<normalised::Normalised> {
        match self {
            Storage::NormBc6h => Some(normalised::Normalised::Bc6h),
            Storage::NormBc6hSigned => Some(normalised::Normalised::Bc6hSigned),
            _ => None,
        }
    }

    /// The storage of the value textures: itself, or a normalised layout's.
    pub fn values(self) -> Storage {
        self.normalised()
            .map_or(self, normalised::Normalised::values)
    }

    /// Bytes per probe of `textures` value textures written in this storage (plus the
    /// scale texture of a normalised layout).
    pub fn bytes_per_probe(self, textures: usize) -> f64 {
        let scale = if self.normalised().is_some() {
            normalised::SCALE_BYTES
        } else {
            0.0
        };
        textures as f64 * self.bytes_per_texel() + scale
    }

    /// The codec registered for this storage: the one table of the seam (for a
    /// normalised layout, its value textures' codec).
    pub fn codec(self) -> &'static dyn Codec {
        match self {
            Storage::Bc6h | Storage::NormBc6h => &bc6h::UF16,
            Storage::Bc6hSigned | Storage::NormBc6hSigned => &bc6h::SF16,
            Storage::Bc1 => &bc1::BC1,
            Storage::Rgba16f => &float::RGBA16F,
            Storage::Rgba32f => &float::RGBA32F,
            Storage::R11g11b10f => &r11g11b10f::R11G11B10F,
            Storage::Rgb9e5 => &rgb9e5::RGB9E5,
        }
    }

    /// The storage that writes texture format `format`, if any.
    pub fn for_format(format: TextureFormat) -> Option<Storage> {
        Storage::ALL.into_iter().find(|s| s.format() == format)
    }

    /// CLI / manifest name.
    pub fn name(self) -> &'static str {
        match self.normalised() {
            Some(n) => n.name(),
            None => self.codec().name(),
        }
    }

    /// The names, comma separated (for help texts and errors): the texture formats,
    /// then the normalised layouts.
    pub fn names() -> String {
        crate::error::join_names(
            Storage::ALL
                .into_iter()
                .chain(Storage::NORMALISED)
                .map(Storage::name),
        )
    }

    /// By name (a texture format or a normalised layout).
    pub fn from_name(s: &str) -> Result<Storage> {
        Storage::ALL
            .into_iter()
            .chain(Storage::NORMALISED)
            .find(|x| x.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "texture format",
                name: s.into(),
                known: Storage::names(),
            })
    }

    /// The texture format.
    pub fn format(self) -> TextureFormat {
        self.codec().format()
    }

    /// Bytes per texel of one texture (BC: per 4×4 block / 16).
    pub fn bytes_per_texel(self) -> f64 {
        self.codec().bytes_per_texel()
    }
}

impl std::str::FromStr for Storage {
    type Err = Error;
    fn from_str(s: &str) -> Result<Storage> {
        Storage::from_name(s)
    }
}

impl std::fmt::Display for Storage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Encoder effort, one name for every codec.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Profile {
    /// Quick: BC6H [`Bc6hProfile::Fast`], BC1 range fit.
    Fast,
    /// BC6H [`Bc6hProfile::Default`], BC1 range fit.
    #[default]
    Default,
    /// Slowest: BC6H [`Bc6hProfile::Best`], BC1 cluster fit.
    Best,
}

impl Profile {
    /// Every profile, quickest first.
    pub const ALL: [Profile; 3] = [Profile::Fast, Profile::Default, Profile::Best];

    /// Name (`fast`, `default`, `best`), as recorded in manifests.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Fast => "fast",
            Profile::Default => "default",
            Profile::Best => "best",
        }
    }

    /// The names, comma separated (for help texts and errors).
    pub fn names() -> String {
        crate::error::join_names(Profile::ALL.map(Profile::name))
    }

    /// The BC6H search effort of this profile.
    pub fn bc6h(self) -> Bc6hProfile {
        match self {
            Profile::Fast => Bc6hProfile::Fast,
            Profile::Default => Bc6hProfile::Default,
            Profile::Best => Bc6hProfile::Best,
        }
    }

    /// The BC1 endpoint fit of this profile: cluster fit for `best` only.
    pub fn bc1(self) -> Bc1Profile {
        match self {
            Profile::Fast | Profile::Default => Bc1Profile::RangeFit,
            Profile::Best => Bc1Profile::ClusterFit,
        }
    }
}

impl std::str::FromStr for Profile {
    type Err = Error;
    fn from_str(s: &str) -> Result<Profile> {
        Profile::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "profile",
                name: s.to_string(),
                known: Profile::names(),
            })
    }
}

/// Encoder settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PackOptions {
    /// Texture format.
    pub storage: Storage,
    /// BC6H search effort.
    pub bc6h_profile: Bc6hProfile,
    /// BC1 endpoint fit.
    pub bc1_profile: Bc1Profile,
    /// BC1 transfer (linear or √).
    pub bc1_transfer: Transfer,
}

impl PackOptions {
    /// The settings of `profile` for `storage` with BC1 transfer `bc1_transfer`.
    pub fn with_profile(storage: Storage, profile: Profile, bc1_transfer: Transfer) -> Self {
        PackOptions {
            storage,
            bc6h_profile: profile.bc6h(),
            bc1_profile: profile.bc1(),
            bc1_transfer,
        }
    }
}

impl Default for PackOptions {
    fn default() -> Self {
        PackOptions {
            storage: Storage::Bc6h,
            bc6h_profile: Bc6hProfile::Default,
            bc1_profile: Bc1Profile::RangeFit,
            bc1_transfer: Transfer::Linear,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_storage_is_registered_once_under_its_own_name_and_format() {
        for s in Storage::ALL {
            let c = s.codec();
            assert_eq!(c.storage(), s);
            assert_eq!(s.name().parse::<Storage>().unwrap(), s);
            assert_eq!(Storage::for_format(s.format()), Some(s));
            assert_eq!(
                Storage::ALL.iter().filter(|t| t.name() == s.name()).count(),
                1
            );
        }
        let e = "bc7".parse::<Storage>().unwrap_err().to_string();
        assert!(e.contains(&Storage::names()), "{e}");
        for s in Storage::NORMALISED {
            let n = s.normalised().unwrap();
            assert_eq!(s.name(), n.name());
            assert_eq!(s.name().parse::<Storage>().unwrap(), s);
            assert!(!Storage::ALL.contains(&s), "not a texture format");
            assert_eq!(s.values(), n.values());
            assert_eq!(s.format(), n.values().format());
            // 12 BC6H value textures and the R16F scale.
            assert_eq!(s.bytes_per_probe(12), 14.0);
        }
        assert_eq!(Storage::Bc6h.bytes_per_probe(12), 12.0);
    }

    #[test]
    fn half_range_scales_by_the_smallest_power_of_two_and_biases_only_when_asked() {
        // 3 × HALF_MAX needs a scale of 4 (2 would leave 1.5 × HALF_MAX).
        let t = [[3.0 * crate::texture::HALF_MAX, -1.0, 0.5]];
        let m = RangeMap::half_range(&t, true);
        assert_eq!(m.scale, [4.0, 1.0, 1.0]);
        assert_eq!(m.bias, [0.0, -1.0, 0.0]);
        let m = RangeMap::half_range(&t, false);
        assert_eq!(m.scale, [4.0, 1.0, 1.0]);
        assert_eq!(m.bias, [0.0; 3]);
    }

    #[test]
    fn profiles_parse_and_best_means_cluster_fit() {
        for p in Profile::ALL {
            assert_eq!(p.name().parse::<Profile>().unwrap(), p);
        }
        assert_eq!(Profile::Best.bc1(), Bc1Profile::ClusterFit);
        assert_eq!(Profile::Default.bc1(), Bc1Profile::RangeFit);
        assert!("slow".parse::<Profile>().is_err());
    }
}
