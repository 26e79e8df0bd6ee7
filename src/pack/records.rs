//! The serialised records of a packed volume: the manifest schema (`formats/manifest.md`)
//! and every record it holds (textures, measured errors, leave-outs, the budget search,
//! the per-brick section). Plain data with serde: this module imports nothing from the
//! code that fills the records (`pipeline`, `bricks`, `between`) or reads and writes
//! them (`manifest`), so each of those imports it and none imports another through it.

use super::{PackStats, TextureSlot};
use crate::budget::Budget;
use crate::codec::{RangeMap, Transfer};
use crate::error::Result;
use crate::metrics::Summary;
use serde::{Deserialize, Serialize};

/// Current manifest version.
pub const MANIFEST_VERSION: u32 = 1;

/// One texture file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestTexture {
    /// File name, relative to the manifest; `null` for a texture left out because it
    /// is constant (see `constant`).
    pub file: Option<String>,
    /// The value every texel of a left-out texture holds (a shader uses it instead of
    /// a fetch).
    #[serde(default)]
    pub constant: Option<[f32; 3]>,
    /// Which probe values its channels hold.
    #[serde(flatten)]
    pub slot: TextureSlot,
    /// Texture format name (`bc6h`, `bc6h-signed`, `bc1`, `rgba16f`, `rgba32f`).
    pub format: String,
    /// Width, height, depth in texels (= probes along x, y, z).
    pub size: [u32; 3],
    /// `decoded = T⁻¹(stored)·scale + bias`, per channel.
    pub scale: [f32; 3],
    /// See `scale`.
    pub bias: [f32; 3],
    /// `linear` or `sqrt` (T).
    pub transfer: String,
    /// The antipodal layout (manifest `layout: antipodal`): the lobe stored in slices
    /// `Z..2Z` (`size` is then [X, Y, 2Z]; `name`, `channels` and `meaning` describe
    /// slices `0..Z`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub far: Option<FarHalf>,
}

/// The far half of an antipodal texture (`formats/pack-layouts.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FarHalf {
    /// The per-lobe texture name of the far half (`c03`).
    pub name: String,
    /// Probe value offsets of its channels r, g, b (`null` = unused).
    pub channels: [Option<usize>; 3],
    /// What each channel holds, for humans.
    pub meaning: [String; 3],
    /// Unit direction v of the near half's lobe: a lookup in direction n reads slices
    /// `0..Z` where `n·v ≥ 0` and slices `Z..2Z` (the lobe around −v) elsewhere.
    pub axis: [f32; 3],
}

impl ManifestTexture {
    /// The value mapping.
    pub fn map(&self) -> Result<RangeMap> {
        Ok(RangeMap {
            scale: self.scale,
            bias: self.bias,
            transfer: Transfer::from_name(&self.transfer)?,
        })
    }
}

/// Errors of a packing, measured from the written files.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackError {
    /// Directions per probe.
    pub directions: usize,
    /// Converted float coefficients against the input's own reconstruction.
    pub conversion: Summary,
    /// Decoded textures against the converted float coefficients.
    pub compression: Summary,
    /// Decoded textures against the input.
    pub total: Summary,
    /// The same between probes (`formats/between.md`); absent for a probe set (no
    /// grid), and in manifests written before it was measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub between: Option<BetweenError>,
}

/// The manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// Format version ([`MANIFEST_VERSION`]).
    pub probepack_manifest: u32,
    /// Encoding name (`formats/basis-*.md`).
    pub encoding: String,
    /// Values per probe in the encoding's layout.
    pub coeffs_per_probe: usize,
    /// `rgb` or `ycocg`.
    pub color_space: String,
    /// Probes along x, y, z.
    pub dims: [u32; 3],
    /// World position of probe (0, 0, 0).
    pub origin: [f32; 3],
    /// Distance between probes along x, y, z.
    pub spacing: [f32; 3],
    /// Always `x fastest, then y, then z` (texel (x, y, z) = probe x + X(y + Y z)).
    pub probe_order: String,
    /// The signal convention of the stored coefficients (radiance/irradiance, scale,
    /// frame), as the input declared it.
    pub convention: serde_json::Value,
    /// Texture format of every texture.
    pub storage: String,
    /// `dds` or `ktx2`.
    pub container: String,
    /// Encoder profile used.
    pub profile: String,
    /// The textures.
    pub textures: Vec<ManifestTexture>,
    /// File with one byte per probe (1 valid, 0 invalid), if the input had flags.
    pub validity: Option<String>,
    /// What packing clamped or rescaled.
    pub stats: PackStats,
    /// Measured error (from the files).
    pub error: Option<PackError>,
    /// A scene with one chroma is stored as one scalar field: the textures' channels
    /// then index the scalar coefficients (`coeffs_per_probe / 3` of them, three per
    /// texture) and `rgb = scalar · mono_chroma`.
    #[serde(default)]
    pub mono_chroma: Option<[f32; 3]>,
    /// What was left out, with what it saved.
    #[serde(default)]
    pub left_out: Option<LeftOut>,
    /// The budget, the candidates tried and the choice.
    #[serde(default)]
    pub budget: Option<BudgetRecord>,
    /// A per-brick volume (`--per-brick`): the bricks, their atlases and constants.
    /// `encoding` and `storage` are then `per-brick`, `textures` is empty and every
    /// brick names its own encoding.
    #[serde(default)]
    pub bricks: Option<BrickManifest>,
    /// The shader entry that reads this volume (`formats/shaders.md`; `probepack shader
    /// --manifest` prints it): `ENCODING/STORAGE[-sqrt][/mono]`. `null` for a per-brick
    /// volume and absent in manifests written before shaders were shipped.
    #[serde(default)]
    pub shader: Option<String>,
    /// `antipodal` for the double-depth layout of antipodal pairs (`pack --layout
    /// antipodal`); absent for one texture per lobe.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<String>,
    /// The scale texture of a per-probe normalised volume (`storage` `norm-bc6h` or
    /// `norm-bc6h-signed`); absent otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probe_scale: Option<ProbeScale>,
}

/// The scale texture of a per-probe normalised volume (`formats/pack-layouts.md`): one
/// R16F texel per probe; the probe's coefficients are `texel · scale` times its value
/// textures' decoded values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeScale {
    /// File name, relative to the manifest.
    pub file: String,
    /// Always `r16f`.
    pub format: String,
    /// Width, height, depth in texels (= the dims).
    pub size: [u32; 3],
    /// A power of two: the probe's scale is `texel · scale`.
    pub scale: f32,
}

/// The errors between probes: sample counts and the three summaries over points.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BetweenError {
    /// Sample points measured (cells × [`INTERIOR`] points).
    pub points: usize,
    /// Every `stride`-th cell of those with valid corners was sampled (1 = all).
    pub stride: usize,
    /// The converted blend against the input's blend.
    pub conversion: Summary,
    /// The emulated fetch against the converted blend.
    pub compression: Summary,
    /// The emulated fetch against the input's blend.
    pub total: Summary,
}

/// What a pack left out because the scene does not need it, with what it saved.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeftOut {
    /// Invalid probes (inside geometry): not measured, filled by dilation from valid
    /// neighbours so trilinear filtering does not bleed zeros into valid probes.
    pub invalid_probes_filled: usize,
    /// The scene has a single chroma (grey, or one tint): stored as one scalar field.
    pub single_chroma: Option<[f32; 3]>,
    /// Textures saved by storing one channel instead of three.
    pub textures_saved_by_chroma: usize,
    /// Textures left out because every texel holds the same value.
    pub constant_textures: usize,
    /// Bricks stored as one value (`--per-brick`).
    #[serde(default)]
    pub constant_bricks: usize,
    /// Bytes per probe of the full layout.
    pub full_bytes_per_probe: f64,
    /// Bytes per probe written.
    pub bytes_per_probe: f64,
}

/// One candidate the budget search measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tried {
    /// Encoding.
    pub encoding: String,
    /// Storage.
    pub storage: String,
    /// Bytes per probe (after leave-outs).
    pub bytes_per_probe: f64,
    /// Measured ns per lookup.
    pub lookup_ns: f64,
    /// Every limit held.
    pub met: bool,
    /// Measured value of each limit, in budget order.
    pub measured: Vec<f64>,
    /// Fitted with non-negative coefficients (`pack --nonnegative`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub nonnegative: bool,
}

/// The budget record of a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BudgetRecord {
    /// The limits.
    pub budget: Budget,
    /// Candidates measured, cheapest first, until one met the budget.
    pub tried: Vec<Tried>,
    /// Index into `tried` of the choice.
    pub chosen: usize,
    /// With `--per-brick`: the allocation over bricks, measured and not written
    /// because it needs at least the bytes of this per-volume choice (or meets no
    /// budget).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per_brick: Option<PerBrickTried>,
}

/// A per-brick allocation that lost to the per-volume choice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerBrickTried {
    /// Probes per brick side.
    pub size: u32,
    /// Bytes per probe it would have written (`None` when it met no budget).
    pub bytes_per_probe: Option<f64>,
    /// Why no allocation met the budget, if none did.
    pub failed: Option<String>,
}

/// One atlas: the bricks of one encoding × storage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrickGroup {
    /// Encoding name.
    pub encoding: String,
    /// Values per probe in the encoding's layout.
    pub coeffs_per_probe: usize,
    /// `rgb` or `ycocg`.
    pub color_space: String,
    /// Texture format.
    pub storage: String,
    /// One chroma for the whole volume: texture channels index the scalar field,
    /// `rgb = scalar · mono_chroma` (as the top-level `mono_chroma`).
    #[serde(default)]
    pub mono_chroma: Option<[f32; 3]>,
    /// Brick slots along x, y, z of the atlas (slot j at `(j mod ax, ⌊j/ax⌋ mod ay,
    /// ⌊j/(ax·ay)⌋)`).
    pub atlas_bricks: [u32; 3],
    /// The atlas textures (`size` = `atlas_bricks · S` texels).
    pub textures: Vec<ManifestTexture>,
}

/// How one brick is stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrickEntry {
    /// Encoding of the brick.
    pub encoding: String,
    /// Index into `groups`, for a brick stored in an atlas.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub group: Option<usize>,
    /// Texel offset of the brick's slot in its atlas.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub atlas: Option<[u32; 3]>,
    /// The one coefficient vector of a constant brick (encoding layout, f32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub constant: Option<Vec<f32>>,
}

/// How many bricks took one candidate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrickChoice {
    /// Encoding.
    pub encoding: String,
    /// Storage name, or `constant`.
    pub storage: String,
    /// Bricks.
    pub bricks: usize,
    /// Bytes written for them (atlas textures including unused slots, or the constants).
    pub bytes: u64,
    /// What it cost: per budget limit (in budget order), the worst value among these
    /// bricks of the limit's statistic over each brick's valid probes.
    pub worst: Vec<f64>,
}

/// The per-brick section of a manifest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrickManifest {
    /// Probes per brick side (S); bricks cover S − 1 cells and share boundary probes.
    pub size: u32,
    /// Bricks along x, y, z (brick (i, j, k) starts at probe `(i, j, k)·(S − 1)`).
    pub grid: [u32; 3],
    /// The atlases.
    pub groups: Vec<BrickGroup>,
    /// Every brick, x fastest.
    pub bricks: Vec<BrickEntry>,
    /// The budget.
    pub budget: Budget,
    /// Bricks per candidate, in cost order.
    pub choices: Vec<BrickChoice>,
    /// Bricks stored as one value.
    pub constant_bricks: usize,
    /// Bricks without a valid probe (stored as one value).
    pub empty_bricks: usize,
    /// Bricks moved to a costlier candidate to meet the budget over the whole volume.
    pub upgrades: usize,
    /// Bytes written (textures and constants) per probe of the volume.
    pub bytes_per_probe: f64,
    /// Bytes per probe of the cheapest single choice for the whole volume that meets
    /// the budget (for comparison), if one does.
    pub per_volume_bytes_per_probe: Option<f64>,
}
