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
//! their minimum; BC1 maps each channel's range onto [0, 1] (see `codec::RangeMap`). Each storage is one codec of [`crate::codec`]: this module calls only through that seam.

pub use crate::codec::{PackOptions, Profile, RangeMap, Storage, Transfer};
use crate::encoding::{ColorSpace, Encoding};
use crate::error::{Error, Result};
use crate::texture::Texture;
pub use antipodal::Layout;
use serde::{Deserialize, Serialize};

pub mod antipodal;
pub mod between;
pub mod bricks;
pub mod evaluate;
pub mod manifest;
pub mod normalised;
pub mod pipeline;
pub mod prepare;
pub mod records;
pub mod stream;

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
pub(crate) fn gather(coeffs: &[f32], cpp: usize, slot: &TextureSlot) -> Vec<[f32; 3]> {
    coeffs
        .chunks_exact(cpp)
        .map(|p| slot.channels.map(|c| c.map_or(0.0, |i| p[i])))
        .collect()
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
    if opts.storage.normalised().is_some() {
        return Err(Error::Unsupported(format!(
            "{} through pack_slots: a normalised layout is packed by codec::normalised::Normalised::pack",
            opts.storage.name()
        )));
    }
    let [w, h, d] = dims;
    let mut stats = PackStats::default();
    let mut out = Vec::new();
    // Each probe's importance for the codecs that weigh texels (BC6H).
    let importance = crate::codec::weighted::importance(coeffs, cpp);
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
        let map = slot_map(opts, &texels)?;
        stats.textures_scaled += map.scale.iter().any(|&s| s != 1.0) as u64;
        stats.textures_biased += map.bias.iter().any(|&b| b != 0.0) as u64;
        let texture = encode_mapped_weighted(
            [w, h, d],
            &texels,
            &map,
            Some(&importance),
            opts,
            &slot.name,
            &mut stats,
        )?;
        out.push(PackedTexture {
            slot,
            texture: Some(texture),
            constant: None,
            map,
        });
    }
    Ok((out, stats))
}

/// The value mapping of one texture holding `texels` in `opts.storage`: its codec's
/// ([`crate::codec::Codec::value_map`]; see the module docs).
pub fn slot_map(opts: &PackOptions, texels: &[[f32; 3]]) -> Result<RangeMap> {
    opts.storage.codec().value_map(texels, opts)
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
    encode_mapped_weighted(dims, texels, map, None, opts, name, stats)
}

/// [`encode_mapped`] with a per-texel importance ([`crate::codec::Codec::encode_weighted`]).
pub fn encode_mapped_weighted(
    dims: [u32; 3],
    texels: &[[f32; 3]],
    map: &RangeMap,
    importance: Option<&[f32]>,
    opts: &PackOptions,
    name: &str,
    stats: &mut PackStats,
) -> Result<Texture> {
    let mapped: Vec<[f32; 3]> = texels
        .iter()
        .map(|t| [0, 1, 2].map(|c| map.encode_value(t[c], c)))
        .collect();
    let (texture, clamps) = opts
        .storage
        .codec()
        .encode_weighted(dims, &mapped, importance, opts, name)?;
    stats.negatives_clamped += clamps.negatives;
    stats.above_max_clamped += clamps.above_max;
    Ok(texture)
}

/// Decodes one texture to mapped-back values, texel-major (x fastest, y, z).
pub fn decode_texture(t: &Texture, map: &RangeMap) -> Result<Vec<[f32; 3]>> {
    let storage = Storage::for_format(t.format)
        .ok_or_else(|| Error::Unsupported(format!("probe textures in {}", t.format)))?;
    let raw = storage.codec().decode(t)?;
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
