//! Lookup shaders for packed probe volumes (`formats/shaders.md`).
//!
//! One description — the packed layout ([`crate::pack::layout`], or the single-chroma
//! layout of [`crate::pack::pipeline::prepare`]), the encoding's weight functions and
//! the storage's value mapping — generates WGSL text: a function
//! `probe_lookup(position, normal) -> vec3<f32>`, the bindings it reads, and a compute
//! entry point `probe_lookup_batch` that runs it over a buffer of queries (the tests run
//! exactly that on a GPU API). [`ShaderSpec::source`] validates the text with `naga` and
//! translates it to HLSL, GLSL or MSL.
//!
//! Texel addressing: `u = clamp((p − origin)/spacing, 0, dims − 1)` in texels, sampled at
//! `(u + ½)/allocated_size`, so the filter only ever blends logical texels (never the
//! padding of BC blocks, whose allocated width and height are multiples of 4). Value
//! mapping per texture: `decoded = T⁻¹(filtered)·scale + bias` (T⁻¹(s) = s² for BC1 with
//! the √ transfer): for the linear map this equals the trilinear blend of the decoded
//! texels, because the filter weights sum to 1. A texture that `pack` left out because
//! it is constant is bound as any texture (a 1×1×1 zero texture) with scale 0 and
//! bias = the constant.

mod antipodal;
mod bricks;
mod normalised;
mod translate;
mod wgsl;

use crate::bc1::Transfer;
use crate::encoding::{ColorSpace, Encoding};
use crate::error::{Error, Result};
use crate::pack::manifest::{Manifest, ManifestTexture};
use crate::pack::{Layout, Storage, TextureSlot};
use std::path::Path;

pub use bricks::BRICK_UNIFORM_HEADER_WORDS;
pub use bricks::{brick_entry, brick_table, brick_uniform_words, BrickShaderSpec};
pub use bricks::{check_texture_limit, MAX_TEXTURES_PER_STAGE};
pub use bricks::{BRICK_CONSTANTS_BINDING, BRICK_TABLE_BINDING, BRICK_TEXTURE_BINDING0};
pub use translate::{static_counts as wgsl_static_counts, Lang, StaticCounts, BATCH_ENTRY};

/// Bind group of the volume (sampler, uniform block, one texture per slot).
pub const VOLUME_GROUP: u32 = 0;
/// Binding of the sampler (linear min/mag, nearest mip, clamp to edge).
pub const SAMPLER_BINDING: u32 = 0;
/// Binding of the `ProbeVolume` uniform block.
pub const UNIFORM_BINDING: u32 = 1;
/// Binding of the first texture; texture k (manifest order) is at `TEXTURE_BINDING0 + k`.
pub const TEXTURE_BINDING0: u32 = 2;
/// Bind group of the batch entry point's buffers (queries, results, count).
pub const BATCH_GROUP: u32 = 1;
/// Workgroup size of `probe_lookup_batch`.
pub const BATCH_WORKGROUP: u32 = 64;
/// f32 values of the uniform block before the per-texture maps (origin, 1/spacing,
/// last texel, 1/allocated size, chroma: one vec4 each).
pub const UNIFORM_HEADER_FLOATS: usize = 20;
/// f32 values per texture in the uniform block (scale vec4, bias vec4).
pub const UNIFORM_FLOATS_PER_TEXTURE: usize = 8;

/// The suffix of a shader entry for the antipodal layout (`ad-rbf/bc6h/antipodal`).
pub const ANTIPODAL_SUFFIX: &str = "/antipodal";

/// Which shader reads a packed volume: encoding, storage (with BC1's transfer),
/// whether the volume is single-chroma (one scalar field times a chroma), and its
/// layout (per lobe, or antipodal pairs in double depth).
#[derive(Debug, Clone, PartialEq)]
pub struct ShaderSpec {
    encoding: Encoding,
    storage: Storage,
    transfer: Transfer,
    mono: bool,
    slots: Vec<TextureSlot>,
    /// The antipodal layout: per texture, the far half's slot and the near lobe's axis.
    far: Option<Vec<(TextureSlot, [f64; 3])>>,
}

/// The single-chroma layout of `enc` (the one `pack` writes for a grey or one-tint
/// scene), if the encoding has one.
fn mono_slots(enc: &Encoding) -> Option<Vec<TextureSlot>> {
    // A single grey probe is single-chroma for every RGB interleaved encoding; the
    // layout is the one `pack` derives, by the same code.
    let grey = vec![1.0f32; enc.coeffs_per_probe()];
    let p = crate::pack::pipeline::prepare(enc, &grey, [1, 1, 1], None);
    p.chroma.map(|_| p.slots)
}

impl ShaderSpec {
    /// The shader of `encoding` packed in `storage` (`transfer` must be linear except for
    /// BC1), in the full layout or (`mono`) the single-chroma one.
    pub fn new(encoding: &str, storage: Storage, transfer: Transfer, mono: bool) -> Result<Self> {
        let enc = Encoding::from_name(encoding)?;
        if transfer != Transfer::Linear && storage != Storage::Bc1 {
            return Err(Error::input(
                "<argument --transfer>",
                "",
                "linear (only bc1 has a sqrt transfer)",
                format!("{} with {}", transfer.name(), storage.name()),
            ));
        }
        let slots = if mono {
            mono_slots(&enc).ok_or_else(|| {
                Error::Unsupported(format!(
                    "no shader for a single-chroma {} volume: pack writes that layout only for RGB encodings",
                    enc.name()
                ))
            })?
        } else {
            crate::pack::layout(&enc)
        };
        Ok(ShaderSpec {
            encoding: enc,
            storage,
            transfer,
            mono,
            slots,
            far: None,
        })
    }

    /// The same shader for a volume in `layout`: an error naming why when the
    /// antipodal layout does not apply (single-chroma, or an encoding without
    /// antipodal lobes).
    pub fn with_layout(mut self, layout: Layout) -> Result<Self> {
        if layout == Layout::PerLobe {
            self.slots = if self.mono {
                self.slots
            } else {
                crate::pack::layout(&self.encoding)
            };
            self.far = None;
            return Ok(self);
        }
        if self.mono {
            return Err(Error::Unsupported(format!(
                "no antipodal shader for a single-chroma {} volume (its scalar textures hold three lobes each)",
                self.encoding.name()
            )));
        }
        let full = crate::pack::layout(&self.encoding);
        let pairs = crate::pack::antipodal::pairs(&self.encoding)?;
        self.slots = pairs
            .iter()
            .map(|p| TextureSlot {
                name: crate::pack::antipodal::pair_name(&full[p.near], &full[p.far]),
                ..full[p.near].clone()
            })
            .collect();
        self.far = Some(
            pairs
                .iter()
                .map(|p| (full[p.far].clone(), p.axis))
                .collect(),
        );
        Ok(self)
    }

    /// The layout the shader reads.
    pub fn layout(&self) -> Layout {
        if self.far.is_some() {
            Layout::Antipodal
        } else {
            Layout::PerLobe
        }
    }

    /// The texel size of the textures of a volume of `dims` probes in this layout
    /// (antipodal: twice the depth).
    pub fn texture_dims(&self, dims: [u32; 3]) -> [u32; 3] {
        match self.layout() {
            Layout::PerLobe => dims,
            Layout::Antipodal => [dims[0], dims[1], 2 * dims[2]],
        }
    }

    /// The shader that reads the volume of manifest `m` (read from `path`). An error
    /// naming what is missing when its layout has no shader: a per-brick volume, mixed
    /// transfers, or textures that are not the layout `pack` writes for its encoding.
    pub fn from_manifest(m: &Manifest, path: &Path) -> Result<Self> {
        if m.bricks.is_some() {
            return Err(Error::input(
                path,
                "bricks",
                "a per-volume layout (per-brick volumes: BrickShaderSpec)",
                "a per-brick volume",
            ));
        }
        let storage = Storage::from_name(&m.storage)
            .map_err(|_| Error::input(path, "storage", "a storage with a shader", &m.storage))?;
        let transfer = volume_transfer(&m.textures, path, "textures")?;
        let spec = ShaderSpec::new(&m.encoding, storage, transfer, m.mono_chroma.is_some())?
            .with_layout(Layout::of_manifest(m, path)?)?;
        check_layout(&spec, &m.textures, path, "textures")?;
        Ok(spec)
    }

    /// The shader entry's name, as the manifest's `shader` field records it:
    /// `ENCODING/STORAGE[-sqrt][/mono][/antipodal]` (e.g. `ad-rbf/bc6h`,
    /// `sh3/bc1-sqrt/mono`, `ad-rbf/bc6h/antipodal`).
    pub fn entry(&self) -> String {
        let e = entry_name(&self.encoding, self.storage, self.transfer, self.mono);
        match self.layout() {
            Layout::PerLobe => e,
            Layout::Antipodal => e + ANTIPODAL_SUFFIX,
        }
    }

    /// The encoding.
    pub fn encoding(&self) -> &Encoding {
        &self.encoding
    }

    /// The textures in binding order (texture k at [`TEXTURE_BINDING0`] + k).
    pub fn textures(&self) -> &[TextureSlot] {
        &self.slots
    }

    /// Whether the volume is single-chroma.
    pub fn mono(&self) -> bool {
        self.mono
    }

    /// The BC1 transfer (linear for every other storage).
    pub fn transfer(&self) -> Transfer {
        self.transfer
    }

    /// The WGSL source (not validated; [`ShaderSpec::source`] validates).
    pub fn wgsl(&self) -> String {
        match &self.far {
            None => wgsl::generate(self),
            Some(far) => antipodal::generate(self, far),
        }
    }

    /// The shader in `lang`, validated by `naga` (WGSL is parsed and validated too).
    pub fn source(&self, lang: Lang) -> Result<String> {
        translate::translate(&self.wgsl(), lang, &self.entry())
    }

    /// Static counts of `probe_lookup` (texture fetches, ALU operations) from naga's IR.
    pub fn static_counts(&self) -> Result<StaticCounts> {
        translate::static_counts(&self.wgsl(), &self.entry())
    }
}

/// The one transfer of `textures` (the written ones say it; textures left out as
/// constants carry the identity map), or an error naming the texture that differs.
fn volume_transfer(textures: &[ManifestTexture], path: &Path, at: &str) -> Result<Transfer> {
    let written = || {
        textures
            .iter()
            .enumerate()
            .filter(|(_, t)| t.file.is_some())
    };
    let transfer = match written().next() {
        Some((_, t)) => Transfer::from_name(&t.transfer)?,
        None => Transfer::Linear,
    };
    for (i, t) in written() {
        if t.transfer != transfer.name() {
            return Err(Error::input(
                path,
                format!("{at}[{i}].transfer"),
                format!("{} (one transfer per volume)", transfer.name()),
                &t.transfer,
            ));
        }
    }
    Ok(transfer)
}

/// Checks that `textures` are the layout of `spec`, naming the first that is not.
fn check_layout(
    spec: &ShaderSpec,
    textures: &[ManifestTexture],
    path: &Path,
    at: &str,
) -> Result<()> {
    if textures.len() != spec.slots.len() {
        return Err(Error::input(
            path,
            at,
            format!(
                "the {} textures of the {} layout",
                spec.slots.len(),
                spec.entry()
            ),
            format!("{} textures", textures.len()),
        ));
    }
    for (i, (t, s)) in textures.iter().zip(&spec.slots).enumerate() {
        let far_differs = match (&spec.far, &t.far) {
            (None, None) => false,
            (Some(f), Some(tf)) => f[i].0.name != tf.name || f[i].0.channels != tf.channels,
            _ => true,
        };
        if t.slot.name != s.name || t.slot.channels != s.channels || far_differs {
            return Err(Error::input(
                path,
                format!("{at}[{i}]"),
                format!(
                    "texture {} with channels {:?} (layout {})",
                    s.name,
                    s.channels,
                    spec.entry()
                ),
                format!("{} with channels {:?}", t.slot.name, t.slot.channels),
            ));
        }
    }
    Ok(())
}

/// The manifest's `shader` entry for a volume of `encoding` in `storage` with
/// `transfer`, single-chroma or not (see [`ShaderSpec::entry`]).
pub fn entry_name(encoding: &Encoding, storage: Storage, transfer: Transfer, mono: bool) -> String {
    let t = if transfer == Transfer::Sqrt {
        "-sqrt"
    } else {
        ""
    };
    let m = if mono { "/mono" } else { "" };
    format!("{}/{}{t}{m}", encoding.name(), storage.name())
}

/// The size a GPU texture of `dims` texels in `storage` is created at: BC formats round
/// width and height up to whole 4×4 blocks (the file's blocks cover them), other
/// formats are `dims`.
pub fn allocated_size(storage: Storage, dims: [u32; 3]) -> [u32; 3] {
    let (bw, bh) = storage.format().block_dims();
    [
        dims[0].div_ceil(bw) * bw,
        dims[1].div_ceil(bh) * bh,
        dims[2],
    ]
}

/// The `ProbeVolume` uniform block of manifest `m` as f32 values (std140 layout:
/// 5 vec4 then a scale and a bias vec4 per texture), for textures created at
/// [`allocated_size`]. A texture left out as constant gets scale 0 and its constant as
/// bias; bind any texture there (a 1×1×1 zero texture).
pub fn uniform_values(m: &Manifest) -> Result<Vec<f32>> {
    let storage = Storage::from_name(&m.storage)?;
    let maps: Vec<TextureValues> = m
        .textures
        .iter()
        .map(|t| match t.constant {
            Some(c) if t.file.is_none() => TextureValues::Constant(c),
            _ => TextureValues::Mapped {
                scale: t.scale,
                bias: t.bias,
            },
        })
        .chain(m.probe_scale.as_ref().map(|s| TextureValues::Mapped {
            scale: [s.scale, 0.0, 0.0],
            bias: [0.0; 3],
        }))
        .collect();
    Ok(uniform_block(
        &VolumePlacement {
            origin: m.origin,
            spacing: m.spacing,
            dims: m.dims,
        },
        storage,
        m.mono_chroma,
        &maps,
    ))
}

/// Where a volume's probes are: probe (0, 0, 0) at `origin`, `spacing` apart, `dims`
/// of them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VolumePlacement {
    /// World position of probe (0, 0, 0).
    pub origin: [f32; 3],
    /// Distance between neighbouring probes per axis (> 0).
    pub spacing: [f32; 3],
    /// Probes per axis (≥ 1).
    pub dims: [u32; 3],
}

/// How the shader maps one texture's filtered values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TextureValues {
    /// `decoded = T⁻¹(filtered)·scale + bias`.
    Mapped {
        /// Per channel.
        scale: [f32; 3],
        /// Per channel.
        bias: [f32; 3],
    },
    /// Left out: every texel holds this value (bound as any texture, scale 0).
    Constant([f32; 3]),
}

/// The `ProbeVolume` uniform block (see [`uniform_values`]) of a volume at `place`
/// stored in `storage`, single-chroma with `chroma`, one entry of `maps` per texture.
pub fn uniform_block(
    place: &VolumePlacement,
    storage: Storage,
    chroma: Option<[f32; 3]>,
    maps: &[TextureValues],
) -> Vec<f32> {
    let alloc = allocated_size(storage, place.dims);
    let mut v = Vec::with_capacity(UNIFORM_HEADER_FLOATS + UNIFORM_FLOATS_PER_TEXTURE * maps.len());
    v.extend(place.origin);
    v.push(0.0);
    v.extend(place.spacing.map(|s| 1.0 / s));
    v.push(0.0);
    v.extend(place.dims.map(|d| d.saturating_sub(1) as f32));
    v.push(0.0);
    v.extend(alloc.map(|d| 1.0 / d as f32));
    v.push(0.0);
    v.extend(chroma.unwrap_or([1.0; 3]));
    v.push(0.0);
    for t in maps {
        let (scale, bias) = match *t {
            TextureValues::Constant(c) => ([0.0; 3], c),
            TextureValues::Mapped { scale, bias } => (scale, bias),
        };
        v.extend(scale);
        v.push(0.0);
        v.extend(bias);
        v.push(0.0);
    }
    v
}

/// What `probepack shader` was asked for.
#[derive(Debug, Clone, Default)]
pub struct ShaderRequest {
    /// A manifest written by `pack`: its layout decides (the flags below must be unset).
    pub manifest: Option<std::path::PathBuf>,
    /// Encoding name.
    pub encoding: Option<String>,
    /// Storage name (`bc6h`, `bc6h-signed`, `bc1`, `rgba16f`, `rgba32f`).
    pub texture: Option<String>,
    /// BC1 transfer name (`linear`, `sqrt`).
    pub transfer: Option<String>,
    /// The single-chroma layout.
    pub mono: bool,
    /// The per-brick layout (one atlas group of the encoding and storage, and constant
    /// bricks of the encoding).
    pub per_brick: bool,
    /// Layout name (`per-lobe`, `antipodal`; default per lobe).
    pub layout: Option<String>,
    /// Output language name.
    pub lang: String,
}

/// The shader text `probepack shader` prints for `req`, validated by naga. Errors name
/// what is missing: an unknown language, a layout without a shader, a manifest whose
/// textures are not a layout `pack` writes.
pub fn command_source(req: &ShaderRequest) -> Result<String> {
    let lang = Lang::from_name(&req.lang)?;
    if let Some(p) = &req.manifest {
        if req.encoding.is_some()
            || req.texture.is_some()
            || req.transfer.is_some()
            || req.mono
            || req.per_brick
            || req.layout.is_some()
        {
            return Err(Error::input(
                "<argument --manifest>",
                "",
                "either --manifest or --encoding/--texture/--transfer/--mono/--per-brick/--layout",
                "both",
            ));
        }
        let m = Manifest::read(p)?;
        return if m.bricks.is_some() {
            BrickShaderSpec::from_manifest(&m, p)?.source(lang)
        } else {
            ShaderSpec::from_manifest(&m, p)?.source(lang)
        };
    }
    let missing = |f: &str| {
        Error::input(
            format!("<argument {f}>"),
            "",
            format!("{f} (or --manifest)"),
            "nothing",
        )
    };
    let enc = req
        .encoding
        .as_deref()
        .ok_or_else(|| missing("--encoding"))?;
    let tex = req.texture.as_deref().ok_or_else(|| missing("--texture"))?;
    let transfer = Transfer::from_name(req.transfer.as_deref().unwrap_or("linear"))?;
    let storage = Storage::from_name(tex)?;
    if req.per_brick && storage.normalised().is_some() {
        return Err(Error::input(
            "<argument --texture>",
            "",
            "a storage of per-brick atlases (a normalised layout is per volume only)",
            tex,
        ));
    }
    let layout = Layout::from_name(req.layout.as_deref().unwrap_or("per-lobe")).map_err(|_| {
        Error::input(
            "<argument --layout>",
            "",
            format!("one of {}", crate::pack::antipodal::LAYOUT_NAMES),
            req.layout.clone().unwrap_or_default(),
        )
    })?;
    if req.per_brick {
        if layout != Layout::PerLobe {
            return Err(Error::input(
                "<argument --layout>",
                "",
                "per-lobe with --per-brick (atlases are per lobe)",
                layout.name(),
            ));
        }
        BrickShaderSpec::new(enc, storage, transfer, req.mono)?.source(lang)
    } else {
        ShaderSpec::new(enc, storage, transfer, req.mono)?
            .with_layout(layout)?
            .source(lang)
    }
}

/// Whether an encoding's colour space mixes channels (YCoCg) — the shader then ends
/// with the YCoCg → RGB matrix.
fn mixes(enc: &Encoding) -> bool {
    enc.space() == ColorSpace::YCoCg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entry_names_and_errors() {
        let s = ShaderSpec::new("ad-rbf", Storage::Bc6h, Transfer::Linear, false).unwrap();
        assert_eq!(s.entry(), "ad-rbf/bc6h");
        assert_eq!(s.textures().len(), 12);
        let m = ShaderSpec::new("sh3", Storage::Bc1, Transfer::Sqrt, true).unwrap();
        assert_eq!(m.entry(), "sh3/bc1-sqrt/mono");
        // 9 scalar coefficients, three per texture.
        assert_eq!(m.textures().len(), 3);
        assert!(ShaderSpec::new("ad-ycocg", Storage::Bc6h, Transfer::Linear, true).is_err());
        assert!(ShaderSpec::new("sh3", Storage::Bc6h, Transfer::Sqrt, false).is_err());
        assert_eq!(
            allocated_size(Storage::Bc1, [18, 10, 18]),
            [20, 12, 18],
            "BC width and height round up to blocks"
        );
        assert_eq!(allocated_size(Storage::Rgba16f, [18, 10, 18]), [18, 10, 18]);
    }
}
