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
    /// `ad-ycocg` only: its Y textures in BC6H UF16 as `bc6h` stores them, its chroma
    /// textures holding Co/Y and Cg/Y in BC1 (no scale texture).
    YcocgChromaBc1,
}

/// Bytes per probe of the scale texture (R16F).
pub const SCALE_BYTES: f64 = 2.0;

impl Normalised {
    /// Every layout.
    pub const ALL: [Normalised; 3] = [
        Normalised::Bc6h,
        Normalised::Bc6hSigned,
        Normalised::YcocgChromaBc1,
    ];

    /// Name (`norm-bc6h`, `norm-bc6h-signed`), as `report` shows it.
    pub fn name(self) -> &'static str {
        match self {
            Normalised::Bc6h => "norm-bc6h",
            Normalised::Bc6hSigned => "norm-bc6h-signed",
            Normalised::YcocgChromaBc1 => "norm-ycocg-chroma-bc1",
        }
    }

    /// Whether it stores `enc`: the scale layouts every encoding, the chroma one the
    /// YCoCg encodings with per-vertex chroma textures (`ad-ycocg`).
    pub fn applies_to(self, enc: &Encoding) -> bool {
        match self {
            Normalised::YcocgChromaBc1 => {
                enc.space() == crate::encoding::ColorSpace::YCoCg
                    && enc.channel(0).len() == 3 * enc.channel(1).len()
            }
            _ => true,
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

    /// The [`Storage`] `pack` writes this layout as (the scale layouts; the chroma
    /// layout is a `report` candidate only).
    pub fn storage(self) -> Option<Storage> {
        Storage::NORMALISED
            .into_iter()
            .find(|s| s.normalised() == Some(self))
    }

    /// The storage of the value textures (the Y textures of the chroma layout).
    pub fn values(self) -> Storage {
        match self {
            Normalised::Bc6h | Normalised::YcocgChromaBc1 => Storage::Bc6h,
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
        if self == Normalised::YcocgChromaBc1 {
            return chroma_over_y(prep, dims, opts);
        }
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
        let (textures, stats) = values.pack(dims, &vopts)?;
        let written = textures.iter().filter(|t| t.texture.is_some()).count();
        let mut decoded = values.decode(&textures, n)?;
        let scale = Scale {
            map,
            stored,
            texture: scale_texture,
        };
        apply_scale(&mut decoded, prep.encoding.coeffs_per_probe(), &scale);
        let filter = FilterSet::from_packed(
            &prep.encoding,
            prep.stored_cpp,
            prep.chroma,
            &textures,
            dims,
        )?;
        Ok(Volume {
            dims,
            scale: Some(scale),
            chroma_over_y: Vec::new(),
            textures,
            stats,
            filter,
            decoded,
            bytes_per_probe: written as f64 * self.values().bytes_per_texel() + SCALE_BYTES,
        })
    }
}

/// Bounds of Co/Y and Cg/Y for non-negative RGB (`Y = R/4 + G/2 + B/4`, `Co = R/2 −
/// B/2`, `Cg = −R/4 + G/2 − B/4`: |Co| ≤ 2Y at pure red or blue, |Cg| ≤ Y).
pub const CHROMA_BOUNDS: [f32; 2] = [2.0, 1.0];

/// The chroma-over-luminance layout of `ad-ycocg` (see [`Normalised::YcocgChromaBc1`]).
fn chroma_over_y(prep: &Prepared, dims: [u32; 3], opts: &PackOptions) -> Result<Volume> {
    let enc = &prep.encoding;
    let cpp = prep.stored_cpp;
    let n = prep.stored.len() / cpp.max(1);
    // (Y_i, [Co_i, Cg_i]) positions per vertex.
    let pairs: Vec<(usize, [usize; 2])> = (0..enc.channel(1).len())
        .map(|i| (enc.offset(0, 3 * i), [enc.offset(1, i), enc.offset(2, i)]))
        .collect();
    let mut values = prep.clone();
    for p in 0..n {
        let v = &mut values.stored[p * cpp..(p + 1) * cpp];
        for &(y, c) in &pairs {
            for (k, &ci) in c.iter().enumerate() {
                // Y ≤ 0 (a vertex of a ringing fit) has no meaningful ratio: chroma 0.
                let b = CHROMA_BOUNDS[k];
                v[ci] = if v[y] > 0.0 {
                    (v[ci] / v[y]).clamp(-b, b)
                } else {
                    0.0
                };
            }
        }
    }
    let (ys, cs): (Vec<_>, Vec<_>) = prep
        .slots
        .iter()
        .cloned()
        .partition(|s| s.channels[2].is_some());
    let yo = PackOptions {
        storage: Storage::Bc6h,
        ..*opts
    };
    let co = PackOptions {
        storage: Storage::Bc1,
        bc1_transfer: super::Transfer::Linear,
        ..*opts
    };
    let (mut textures, mut stats) = crate::pack::pack_slots(dims, &ys, cpp, &values.stored, &yo)?;
    let (tc, sc) = crate::pack::pack_slots(dims, &cs, cpp, &values.stored, &co)?;
    stats.negatives_clamped += sc.negatives_clamped;
    stats.above_max_clamped += sc.above_max_clamped;
    stats.textures_scaled += sc.textures_scaled;
    stats.textures_biased += sc.textures_biased;
    stats.constant_textures += sc.constant_textures;
    let bytes_per_probe = textures.iter().filter(|t| t.texture.is_some()).count() as f64
        * Storage::Bc6h.bytes_per_texel()
        + tc.iter().filter(|t| t.texture.is_some()).count() as f64 * Storage::Bc1.bytes_per_texel();
    textures.extend(tc);
    let mut decoded = values.decode(&textures, n)?;
    for p in 0..n {
        let v = &mut decoded[p * cpp..(p + 1) * cpp];
        for &(y, c) in &pairs {
            for ci in c {
                v[ci] = (f64::from(v[ci]) * f64::from(v[y])) as f32;
            }
        }
    }
    let filter = FilterSet::from_packed(enc, cpp, None, &textures, dims)?;
    Ok(Volume {
        dims,
        scale: None,
        chroma_over_y: pairs,
        textures,
        stats,
        filter,
        decoded,
        bytes_per_probe,
    })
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

/// The scale texture of a scale layout.
#[derive(Debug, Clone)]
pub struct Scale {
    /// Its value mapping (`scale = stored · map.scale[0]`).
    pub map: RangeMap,
    /// Stored scale per probe (the R16F texels).
    pub stored: Vec<f32>,
    /// The texture (R16F).
    pub texture: Texture,
}

/// A packed normalised volume.
#[derive(Debug, Clone)]
pub struct Volume {
    /// Probes along x, y, z (= texels of every texture).
    pub dims: [u32; 3],
    /// The per-probe scale (the scale layouts).
    pub scale: Option<Scale>,
    /// The chroma layout: per vertex, the positions of Y and of (Co, Cg), whose
    /// textures hold Co/Y and Cg/Y.
    pub chroma_over_y: Vec<(usize, [usize; 2])>,
    /// The value textures (the plain layout's, holding the normalised values; empty
    /// for a volume read back by [`Volume::read`]).
    pub textures: Vec<PackedTexture>,
    /// What packing the value textures clamped or rescaled.
    pub stats: crate::pack::PackStats,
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
        let mut v = self.filter.coeffs_at(base, f);
        if let Some(sc) = &self.scale {
            let w = between::weights(f);
            let [sx, sy, _] = self.dims.map(|v| v as usize);
            let mut acc = 0.0f64;
            for (i, &wi) in w.iter().enumerate() {
                if wi == 0.0 {
                    continue;
                }
                let q: [usize; 3] = [0, 1, 2]
                    .map(|a| (base[a] + ((i >> a) & 1) as u32).min(self.dims[a] - 1) as usize);
                acc += wi * f64::from(sc.stored[q[0] + sx * (q[1] + sy * q[2])]);
            }
            let s = f64::from(sc.map.decode_value(acc as f32, 0));
            for x in &mut v {
                *x *= s;
            }
        }
        // The filtered ratios times the filtered Y (the shader's product).
        for &(y, c) in &self.chroma_over_y {
            for ci in c {
                v[ci] *= v[y];
            }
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

/// The format name of the scale texture in manifests.
pub const SCALE_FORMAT: &str = "r16f";

impl Scale {
    /// The manifest record of this scale texture, written to `file`.
    pub fn record(&self, file: String) -> crate::pack::records::ProbeScale {
        crate::pack::records::ProbeScale {
            file,
            format: SCALE_FORMAT.into(),
            size: [
                self.texture.width,
                self.texture.height,
                self.texture.shape.slices(),
            ],
            scale: self.map.scale[0],
        }
    }

    /// The scale texture a manifest at `path` names in `rec`, read and checked: an
    /// R16F volume texture of `dims` whose texels are finite and ≥ 0, and a finite
    /// positive `scale`.
    pub fn read(
        path: &std::path::Path,
        rec: &crate::pack::records::ProbeScale,
        dims: [u32; 3],
    ) -> Result<Scale> {
        if rec.format != SCALE_FORMAT || rec.size != dims {
            return Err(Error::input(
                path,
                "probe_scale",
                format!("format {SCALE_FORMAT}, size {dims:?} (the dims)"),
                format!("format {}, size {:?}", rec.format, rec.size),
            ));
        }
        if !(rec.scale.is_finite() && rec.scale > 0.0) {
            return Err(Error::input(
                path,
                "probe_scale.scale",
                "a finite positive number",
                rec.scale.to_string(),
            ));
        }
        let dir = path.parent().unwrap_or(std::path::Path::new("."));
        let tp = dir.join(&rec.file);
        let texture = crate::container::read_texture(&tp)?;
        if texture.format != TextureFormat::R16Float
            || [texture.width, texture.height, texture.shape.slices()] != dims
        {
            return Err(Error::input(
                &tp,
                "header",
                format!("an r16f texture of {dims:?} (manifest probe_scale)"),
                format!(
                    "{} of {}×{}×{}",
                    texture.format.name(),
                    texture.width,
                    texture.height,
                    texture.shape.slices()
                ),
            ));
        }
        let stored = texture.to_f32()?;
        if let Some(p) = stored.iter().position(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(Error::input(
                &tp,
                format!("texel {p}"),
                "a finite scale ≥ 0",
                stored[p].to_string(),
            ));
        }
        let mut map = RangeMap::identity(super::Transfer::Linear);
        map.scale[0] = rec.scale;
        Ok(Scale {
            map,
            stored,
            texture,
        })
    }

    /// The scale of probe `p` (`stored · map.scale`), as the packer multiplied.
    pub fn at(&self, p: usize) -> f32 {
        self.stored[p] * self.map.scale[0]
    }
}

/// `decoded` (value textures decoded, encoding layout, probe-major, `cpp` per probe)
/// times each probe's scale, in f64 rounded to f32: what [`Normalised::pack`] decodes.
pub fn apply_scale(decoded: &mut [f32], cpp: usize, scale: &Scale) {
    for (p, c) in decoded.chunks_exact_mut(cpp).enumerate() {
        let s = f64::from(scale.at(p));
        for v in c {
            *v = (f64::from(*v) * s) as f32;
        }
    }
}

impl Volume {
    /// A scale layout read back from a manifest at `path`: its value textures
    /// (`filter`, from [`FilterSet::from_manifest`]), its scale texture, and
    /// `decoded`, the coefficients as `pack::manifest::read_packed` gives them (value
    /// textures decoded, times the scale).
    pub fn read(
        path: &std::path::Path,
        m: &crate::pack::records::Manifest,
        filter: FilterSet,
        decoded: Vec<f32>,
    ) -> Result<Volume> {
        let rec = m
            .probe_scale
            .as_ref()
            .ok_or_else(|| Error::input(path, "probe_scale", "a scale texture", "none"))?;
        let scale = Scale::read(path, rec, m.dims)?;
        let storage = Storage::from_name(&m.storage)?;
        let written = m.textures.iter().filter(|t| t.file.is_some()).count();
        Ok(Volume {
            dims: m.dims,
            scale: Some(scale),
            chroma_over_y: Vec::new(),
            textures: Vec::new(),
            stats: m.stats.clone(),
            filter,
            decoded,
            bytes_per_probe: storage.bytes_per_probe(written),
        })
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
