//! GPU packing of probe volumes: which coefficient goes in which channel of which
//! texture, the value mapping of each texture, encoding to a texture format, and the
//! inverse (decoding textures back to coefficients).
//!
//! Layouts (documented for engines in `formats/pack-layouts.md`):
//! - every RGB encoding (`sh2`, `sh3`, `ambient-cube`, `ad-rbf`, `ad-linear`, `ad-cos2`,
//!   `ad-rgb`, `sgN`, …): one 3D texture per coefficient `k`, texel (x, y, z) = probe
//!   `x + X(y + Y z)`, channels (r, g, b) = (c_k.r, c_k.g, c_k.b). For `ad-rbf` that is one
//!   3D texture per lobe: hardware trilinear filtering of each lobe texture is then
//!   exactly the trilinear blend of the probes' functions (the lookup is linear in the
//!   coefficients and the coefficients are stored as they are). A 2D array with
//!   slices = z × lobe would need two fetches and a manual lerp in z for the same result.
//! - `ad-ycocg`: per vertex i a texture `y{i}` = (Y_i, ∂Y_i/∂t, ∂Y_i/∂s) and a texture
//!   `c{i}` = (Co_i, Cg_i, 0): a lookup touches its face's 3 vertices, 6 textures for its
//!   15 values (5 is the minimum in 3-channel textures, reachable only by duplicating
//!   chroma per face).
//!
//! Value mapping, per texture channel: `decoded = T⁻¹(stored)·scale + bias` with `T` the
//! identity or √ (BC1 only). Float formats use scale 1 unless the data exceed the half
//! range (then a power of two); unsigned BC6H biases channels with negative values by
//! their minimum; BC1 maps each channel's range onto [0, 1] (see `bc1::RangeMap`).

use crate::bc1::{self, Bc1Profile, RangeMap, Transfer};
use crate::bc6h::{self, Bc6hMeasure, Bc6hProfile, Bc6hVariant, NonFinitePolicy};
use crate::encoding::{ColorSpace, Encoding};
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat, TextureShape, HALF_MAX};
use serde::{Deserialize, Serialize};

pub mod bricks;
pub mod manifest;
pub mod pipeline;

/// One texture of a layout: which probe values go into its three channels.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TextureSlot {
    /// Stable texture name within the volume (`c03`, `y07`, …).
    pub name: String,
    /// Probe value offsets (in the encoding's per-probe layout) of channels r, g, b;
    /// `None` for an unused channel (stored as 0).
    pub channels: [Option<usize>; 3],
    /// What each channel holds, for humans (`c3.r`, `Y7`, `dY7/dt`, …).
    pub meaning: [String; 3],
}

/// The textures an encoding is packed into.
pub fn layout(enc: &Encoding) -> Vec<TextureSlot> {
    if enc.space() == ColorSpace::YCoCg {
        let mut v = Vec::new();
        for i in 0..12 {
            v.push(TextureSlot {
                name: format!("y{i:02}"),
                channels: [
                    Some(enc.offset(0, 3 * i)),
                    Some(enc.offset(0, 3 * i + 1)),
                    Some(enc.offset(0, 3 * i + 2)),
                ],
                meaning: [format!("Y{i}"), format!("dY{i}/dt"), format!("dY{i}/ds")],
            });
        }
        for i in 0..12 {
            v.push(TextureSlot {
                name: format!("c{i:02}"),
                channels: [Some(enc.offset(1, i)), Some(enc.offset(2, i)), None],
                meaning: [format!("Co{i}"), format!("Cg{i}"), "unused".into()],
            });
        }
        return v;
    }
    let n = enc.channel(0).len();
    (0..n)
        .map(|k| TextureSlot {
            name: format!("c{k:02}"),
            channels: [
                Some(enc.offset(0, k)),
                Some(enc.offset(1, k)),
                Some(enc.offset(2, k)),
            ],
            meaning: [format!("c{k}.r"), format!("c{k}.g"), format!("c{k}.b")],
        })
        .collect()
}

/// The texture formats `pack` writes, by CLI name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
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
}

impl Storage {
    /// Every storage, cheapest first.
    pub const ALL: [Storage; 5] = [
        Storage::Bc1,
        Storage::Bc6h,
        Storage::Bc6hSigned,
        Storage::Rgba16f,
        Storage::Rgba32f,
    ];

    /// CLI / manifest name.
    pub fn name(self) -> &'static str {
        match self {
            Storage::Bc6h => "bc6h",
            Storage::Bc6hSigned => "bc6h-signed",
            Storage::Bc1 => "bc1",
            Storage::Rgba16f => "rgba16f",
            Storage::Rgba32f => "rgba32f",
        }
    }

    /// The names, comma separated (for help texts and errors).
    pub fn names() -> String {
        crate::error::join_names(Storage::ALL.map(Storage::name))
    }

    /// By name.
    pub fn from_name(s: &str) -> Result<Storage> {
        Storage::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "texture format",
                name: s.into(),
                known: Storage::names(),
            })
    }

    /// The texture format.
    pub fn format(self) -> TextureFormat {
        match self {
            Storage::Bc6h => TextureFormat::Bc6hUf16,
            Storage::Bc6hSigned => TextureFormat::Bc6hSf16,
            Storage::Bc1 => TextureFormat::Bc1Unorm,
            Storage::Rgba16f => TextureFormat::Rgba16Float,
            Storage::Rgba32f => TextureFormat::Rgba32Float,
        }
    }

    /// Bytes per texel of one texture (BC: per 4×4 block / 16).
    pub fn bytes_per_texel(self) -> f64 {
        match self {
            Storage::Bc6h | Storage::Bc6hSigned => 1.0,
            Storage::Bc1 => 0.5,
            Storage::Rgba16f => 8.0,
            Storage::Rgba32f => 16.0,
        }
    }
}

impl std::str::FromStr for Storage {
    type Err = Error;
    fn from_str(s: &str) -> Result<Storage> {
        Storage::from_name(s)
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

/// One packed texture with its mapping.
#[derive(Debug, Clone)]
pub struct PackedTexture {
    /// Where the values come from.
    pub slot: TextureSlot,
    /// The encoded texture; `None` when every texel holds the same value
    /// ([`PackedTexture::constant`]): nothing references per-probe data there, so no
    /// texture is written and the lookup uses the constant.
    pub texture: Option<Texture>,
    /// The value of a texture left out because it is constant.
    pub constant: Option<[f32; 3]>,
    /// `decoded = T⁻¹(stored)·scale + bias`.
    pub map: RangeMap,
}

/// What packing changed, counted (never silent).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PackStats {
    /// Values raised to 0 by unsigned BC6H (should stay 0: the bias removes negatives).
    pub negatives_clamped: u64,
    /// Values clamped to ±65504.
    pub above_max_clamped: u64,
    /// Textures whose value range needed a scale ≠ 1.
    pub textures_scaled: u64,
    /// Textures with a bias ≠ 0.
    pub textures_biased: u64,
    /// Textures left out because every texel holds the same value.
    #[serde(default)]
    pub constant_textures: u64,
}

/// Gathers one texture's texels (probe-major = x fastest, then y, then z) from the
/// coefficient array.
fn gather(coeffs: &[f32], cpp: usize, slot: &TextureSlot) -> Vec<[f32; 3]> {
    coeffs
        .chunks_exact(cpp)
        .map(|p| slot.channels.map(|c| c.map_or(0.0, |i| p[i])))
        .collect()
}

fn pow2_scale(max_abs: f32) -> f32 {
    if max_abs <= HALF_MAX {
        1.0
    } else {
        2f32.powi((max_abs / HALF_MAX).log2().ceil() as i32)
    }
}

/// Packs `coeffs` (probe-major, `enc.coeffs_per_probe()` values per probe) of a volume
/// with `dims` = (X, Y, Z) probes into textures. Values must be finite.
pub fn pack(
    dims: [u32; 3],
    enc: &Encoding,
    coeffs: &[f32],
    opts: &PackOptions,
) -> Result<(Vec<PackedTexture>, PackStats)> {
    pack_slots(dims, &layout(enc), enc.coeffs_per_probe(), coeffs, opts)
}

impl PackedTexture {
    /// Decoded values (texel-major) of this texture, `probes` of them.
    pub fn decode(&self, probes: usize) -> Result<Vec<[f32; 3]>> {
        match (&self.texture, self.constant) {
            (Some(t), _) => decode_texture(t, &self.map),
            (None, Some(c)) => Ok(vec![c; probes]),
            (None, None) => Err(Error::Numeric(format!(
                "texture {} has neither data nor a constant",
                self.slot.name
            ))),
        }
    }
}

/// Packs `coeffs` (`cpp` values per probe) into the textures `slots` describe.
/// Textures whose texels are all equal are left out (recorded as constants), except
/// for a single probe.
pub fn pack_slots(
    dims: [u32; 3],
    slots: &[TextureSlot],
    cpp: usize,
    coeffs: &[f32],
    opts: &PackOptions,
) -> Result<(Vec<PackedTexture>, PackStats)> {
    let n = dims.iter().map(|&d| d as usize).product::<usize>();
    if coeffs.len() != n * cpp {
        return Err(Error::input(
            "<pack input>",
            "",
            format!("{n} probes × {cpp} values"),
            format!("{} values", coeffs.len()),
        ));
    }
    if let Some(i) = coeffs.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            at: crate::error::Location::new(
                "<pack input>",
                format!("probe {}, value {}", i / cpp, i % cpp),
            ),
            found: coeffs[i].to_string(),
        });
    }
    let [w, h, d] = dims;
    let mut stats = PackStats::default();
    let mut out = Vec::new();
    for slot in slots.iter().cloned() {
        let texels = gather(coeffs, cpp, &slot);
        // A single probe is trivially constant: it is stored as a texture so its
        // compression is real (and measured), not skipped.
        if let Some(first) = texels.first().filter(|_| texels.len() > 1) {
            if texels.iter().all(|t| t == first) {
                stats.constant_textures += 1;
                out.push(PackedTexture {
                    slot,
                    texture: None,
                    constant: Some(*first),
                    map: RangeMap::identity(Transfer::Linear),
                });
                continue;
            }
        }
        let map = slot_map(opts.storage, opts.bc1_transfer, &texels)?;
        stats.textures_scaled += map.scale.iter().any(|&s| s != 1.0) as u64;
        stats.textures_biased += map.bias.iter().any(|&b| b != 0.0) as u64;
        let texture = encode_mapped([w, h, d], &texels, &map, opts, &slot.name, &mut stats)?;
        out.push(PackedTexture {
            slot,
            texture: Some(texture),
            constant: None,
            map,
        });
    }
    Ok((out, stats))
}

/// The value mapping of one texture holding `texels` in `storage` (see the module
/// docs): BC1 maps each channel's range onto [0, 1] through `transfer`; unsigned BC6H
/// biases channels with negative values by their minimum; the half formats scale by a
/// power of two when the data exceed the half range; RGBA32F is the identity.
pub fn slot_map(storage: Storage, transfer: Transfer, texels: &[[f32; 3]]) -> Result<RangeMap> {
    if storage == Storage::Bc1 {
        return RangeMap::fit(texels, transfer);
    }
    let mut map = RangeMap::identity(Transfer::Linear);
    for c in 0..3 {
        let (lo, hi) = texels
            .iter()
            .fold((0.0f32, 0.0f32), |(a, b), t| (a.min(t[c]), b.max(t[c])));
        if storage == Storage::Bc6h && lo < 0.0 {
            map.bias[c] = lo;
        }
        if storage != Storage::Rgba32f {
            map.scale[c] = pow2_scale((hi - map.bias[c]).max(-(lo - map.bias[c])));
        }
    }
    Ok(map)
}

/// Encodes `texels` (x fastest, then y, then z; `dims` = width, height, depth) of one
/// volume texture in `opts.storage` with a given value mapping `map` (which must cover
/// the texels' range, e.g. from [`slot_map`] over these or more texels). Block formats
/// encode every 4×4 block of every slice on its own, so a region aligned to blocks
/// encodes to the same bytes wherever it sits. Clamps are counted in `stats`.
pub fn encode_mapped(
    dims: [u32; 3],
    texels: &[[f32; 3]],
    map: &RangeMap,
    opts: &PackOptions,
    name: &str,
    stats: &mut PackStats,
) -> Result<Texture> {
    let [w, h, d] = dims;
    let shape = TextureShape::Volume { depth: d };
    let mapped: Vec<[f32; 3]> = texels
        .iter()
        .map(|t| [0, 1, 2].map(|c| map.encode_value(t[c], c)))
        .collect();
    match opts.storage {
        Storage::Bc1 => {
            let blocks = bc1::encode_bc1_stored(w, h, &mapped, opts.bc1_profile)?;
            Texture::new(opts.storage.format(), w, h, shape, blocks)
        }
        Storage::Rgba16f | Storage::Rgba32f => {
            let mut v = Vec::with_capacity(mapped.len() * 4);
            for m in &mapped {
                v.extend_from_slice(&[m[0], m[1], m[2], 0.0]);
            }
            // A value that rounds just past the half range after mapping.
            if opts.storage == Storage::Rgba16f {
                for x in v.iter_mut() {
                    if x.abs() > HALF_MAX {
                        *x = x.clamp(-HALF_MAX, HALF_MAX);
                        stats.above_max_clamped += 1;
                    }
                }
            }
            Texture::from_f32(opts.storage.format(), w, h, shape, &v)
        }
        Storage::Bc6h | Storage::Bc6hSigned => {
            let variant = if opts.storage == Storage::Bc6h {
                Bc6hVariant::Unsigned
            } else {
                Bc6hVariant::Signed
            };
            let per = (w as usize) * (h as usize);
            let mut data = Vec::new();
            for z in 0..d as usize {
                // Coefficients are weighted and summed by the shader: their absolute
                // error matters, not a log-like one.
                let (blocks, s) = bc6h::encode_surface_with(
                    w as usize,
                    h as usize,
                    &mapped[z * per..(z + 1) * per],
                    variant,
                    opts.bc6h_profile,
                    NonFinitePolicy::Reject,
                    name,
                    Bc6hMeasure::Linear,
                )?;
                stats.negatives_clamped += s.negatives_clamped;
                stats.above_max_clamped += s.above_max_clamped;
                data.extend_from_slice(&blocks);
            }
            Texture::new(opts.storage.format(), w, h, shape, data)
        }
    }
}

/// Decodes one texture to mapped-back values, texel-major (x fastest, y, z).
pub fn decode_texture(t: &Texture, map: &RangeMap) -> Result<Vec<[f32; 3]>> {
    let (w, h) = (t.width, t.height);
    let slices = t.shape.slices();
    let raw: Vec<[f32; 3]> = match t.format {
        TextureFormat::Bc6hUf16 | TextureFormat::Bc6hSf16 => {
            let variant = if t.format == TextureFormat::Bc6hUf16 {
                Bc6hVariant::Unsigned
            } else {
                Bc6hVariant::Signed
            };
            let mut v = Vec::with_capacity((w * h * slices) as usize);
            for z in 0..slices {
                let s = t.slice(z).ok_or_else(|| {
                    Error::input("<texture>", format!("slice {z}"), "a slice", "none")
                })?;
                v.extend(bc6h::decode_surface(w as usize, h as usize, s, variant)?);
            }
            v
        }
        TextureFormat::Bc1Unorm => {
            let mut v = Vec::with_capacity((w * h * slices) as usize);
            for z in 0..slices {
                let s = t.slice(z).ok_or_else(|| {
                    Error::input("<texture>", format!("slice {z}"), "a slice", "none")
                })?;
                v.extend(bc1::decode_bc1_surface(w, h, s)?);
            }
            v
        }
        TextureFormat::Rgba16Float | TextureFormat::Rgba32Float => t
            .to_f32()?
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2]])
            .collect(),
        other => return Err(Error::Unsupported(format!("probe textures in {other}"))),
    };
    Ok(raw
        .into_iter()
        .map(|s| [0, 1, 2].map(|c| map.decode_value(s[c], c)))
        .collect())
}

/// Scatters decoded textures back into probe-major coefficients (`cpp` values per probe).
pub fn unpack(
    probes: usize,
    cpp: usize,
    textures: &[(TextureSlot, Vec<[f32; 3]>)],
) -> Result<Vec<f32>> {
    let mut out = vec![0.0f32; probes * cpp];
    for (slot, texels) in textures {
        if texels.len() != probes {
            return Err(Error::input(
                format!("<texture {}>", slot.name),
                "",
                format!("{probes} texels"),
                format!("{}", texels.len()),
            ));
        }
        for (c, ch) in slot.channels.iter().enumerate() {
            if let Some(i) = *ch {
                if i >= cpp {
                    return Err(Error::input(
                        format!("<texture {}>", slot.name),
                        format!("channel {c}"),
                        format!("a value offset below {cpp}"),
                        i.to_string(),
                    ));
                }
                for (p, t) in texels.iter().enumerate() {
                    out[p * cpp + i] = t[c];
                }
            }
        }
    }
    Ok(out)
}
