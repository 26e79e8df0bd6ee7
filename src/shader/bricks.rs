//! Lookup shaders for per-brick volumes (`formats/manifest.md`, "Per-brick volumes";
//! `formats/shaders.md`, "Per-brick volumes").
//!
//! A brick table (one `vec4<u32>` per brick) says how each brick is stored: in the atlas
//! of group g (entry `(g, atlas x, y, z)`) or as a constant of the c-th constant
//! encoding (entry `(G + c, offset, 0, 0)`, its coefficients at `offset` in a float
//! buffer). The lookup picks the brick of the position exactly as the CPU reader does
//! (`b = min(⌊u⌋ div (S − 1), grid − 1)` on the integer part, so no division rounding can
//! move a position to the neighbouring brick), samples the group's atlas textures at
//! `atlas + (u − b(S − 1)) + ½` (inside the brick's S³ slot, so the filter never blends
//! two bricks) or evaluates the constant, and maps values as the per-volume shaders do.

use super::wgsl::{self, Fetch};
use super::{Lang, ShaderSpec, SAMPLER_BINDING, UNIFORM_BINDING, VOLUME_GROUP};
use crate::bc1::Transfer;
use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::pack::manifest::Manifest;
use crate::pack::Storage;
use std::fmt::Write;
use std::path::Path;

/// Binding of the brick table (`array<vec4<u32>>`, one entry per brick, x fastest).
pub const BRICK_TABLE_BINDING: u32 = 2;
/// Binding of the constant bricks' coefficients (`array<f32>`).
pub const BRICK_CONSTANTS_BINDING: u32 = 3;
/// Binding of the first atlas texture: the groups' textures in group order, each
/// group's in its layout's order.
pub const BRICK_TEXTURE_BINDING0: u32 = 4;
/// 32-bit words of the `ProbeBricks` uniform block before the groups (origin,
/// 1/spacing, last texel as f32; brick cells, last brick, grid as u32; one vec4 each).
pub const BRICK_UNIFORM_HEADER_WORDS: usize = 24;

/// The shader of a per-brick volume: one texture set per atlas group, one evaluator per
/// encoding that constant bricks use.
#[derive(Debug, Clone, PartialEq)]
pub struct BrickShaderSpec {
    groups: Vec<ShaderSpec>,
    constants: Vec<Encoding>,
}

impl BrickShaderSpec {
    /// The shader of a per-brick volume whose atlas bricks are all `encoding` in
    /// `storage` (one group) and whose constant bricks are `encoding` too.
    pub fn new(encoding: &str, storage: Storage, transfer: Transfer, mono: bool) -> Result<Self> {
        let g = ShaderSpec::new(encoding, storage, transfer, mono)?;
        let c = g.encoding().clone();
        Ok(BrickShaderSpec {
            groups: vec![g],
            constants: vec![c],
        })
    }

    /// The shader of the per-brick volume of manifest `m` (read from `path`): its groups
    /// in order, and the encodings of its constant bricks in order of first use. An error
    /// naming what is missing for a per-volume manifest or a group whose textures are
    /// not the layout `pack` writes.
    pub fn from_manifest(m: &Manifest, path: &Path) -> Result<Self> {
        let Some(b) = &m.bricks else {
            return Err(Error::input(
                path,
                "bricks",
                "a per-brick volume",
                "a per-volume manifest",
            ));
        };
        let mut groups = Vec::new();
        for (gi, g) in b.groups.iter().enumerate() {
            let at = format!("bricks.groups[{gi}]");
            let storage = Storage::from_name(&g.storage).map_err(|_| {
                Error::input(
                    path,
                    format!("{at}.storage"),
                    "a storage with a shader",
                    &g.storage,
                )
            })?;
            let transfer = super::volume_transfer(&g.textures, path, &format!("{at}.textures"))?;
            let spec = ShaderSpec::new(&g.encoding, storage, transfer, g.mono_chroma.is_some())?;
            super::check_layout(&spec, &g.textures, path, &format!("{at}.textures"))?;
            groups.push(spec);
        }
        let mut constants: Vec<Encoding> = Vec::new();
        for (i, e) in b.bricks.iter().enumerate() {
            if e.constant.is_some() && !constants.iter().any(|c| c.name() == e.encoding) {
                constants.push(Encoding::from_name(&e.encoding).map_err(|_| {
                    Error::input(
                        path,
                        format!("bricks.bricks[{i}].encoding"),
                        "an encoding",
                        &e.encoding,
                    )
                })?);
            }
        }
        Ok(BrickShaderSpec { groups, constants })
    }

    /// The shader entry's name, as the manifest's `shader` field records it:
    /// `per-brick:` then the groups' entries and `ENCODING/constant` for each constant
    /// encoding, joined by `+` (e.g. `per-brick:sh3/bc6h+ad-rbf/bc6h+sh3/constant`).
    pub fn entry(&self) -> String {
        let mut parts: Vec<String> = self.groups.iter().map(ShaderSpec::entry).collect();
        parts.extend(
            self.constants
                .iter()
                .map(|e| format!("{}/constant", e.name())),
        );
        format!("per-brick:{}", parts.join("+"))
    }

    /// The atlas groups, in binding order.
    pub fn groups(&self) -> &[ShaderSpec] {
        &self.groups
    }

    /// Textures the shader binds: the sum of the groups' (a stage limit on the target:
    /// WebGPU guarantees 16, lavapipe allows 37).
    pub fn texture_count(&self) -> usize {
        self.groups.iter().map(|g| g.textures().len()).sum()
    }

    /// The encodings constant bricks use (kind `groups().len() + c` in the table).
    pub fn constants(&self) -> &[Encoding] {
        &self.constants
    }

    /// The WGSL source (not validated; [`BrickShaderSpec::source`] validates).
    pub fn wgsl(&self) -> String {
        generate(self)
    }

    /// The shader in `lang`, validated by `naga`.
    pub fn source(&self, lang: Lang) -> Result<String> {
        super::translate::translate(&self.wgsl(), lang, &self.entry())
    }

    /// Static counts of `probe_lookup` (every group's fetches: a `switch` holds them all).
    pub fn static_counts(&self) -> Result<super::StaticCounts> {
        super::translate::static_counts(&self.wgsl(), &self.entry())
    }
}

/// Sampled textures per shader stage that every WebGPU implementation allows
/// (`maxSampledTexturesPerShaderStage`'s default; Vulkan's
/// `maxPerStageDescriptorSampledImages`, D3D11 allows 128, lavapipe 37): the most a
/// per-brick shader may bind.
pub const MAX_TEXTURES_PER_STAGE: usize = 16;

/// An error naming the limit when the shader of a per-brick allocation, whose groups
/// (`ENCODING/STORAGE`, textures) are `groups`, binds more than
/// [`MAX_TEXTURES_PER_STAGE`] textures (the sum of its groups').
pub fn check_texture_limit(groups: &[(String, usize)]) -> Result<()> {
    let n: usize = groups.iter().map(|g| g.1).sum();
    if n <= MAX_TEXTURES_PER_STAGE {
        return Ok(());
    }
    let names: Vec<String> = groups.iter().map(|(g, k)| format!("{g} {k}")).collect();
    Err(Error::Unsupported(format!(
        "the per-brick allocation's shader binds {n} textures ({}); WebGPU guarantees {MAX_TEXTURES_PER_STAGE} sampled textures per shader stage (maxSampledTexturesPerShaderStage; Vulkan maxPerStageDescriptorSampledImages): give fewer candidates or candidates with fewer textures",
        names.join(" + ")
    )))
}

/// The manifest's `shader` entry of the per-brick volume `m` (see
/// [`BrickShaderSpec::entry`]).
pub fn brick_entry(m: &Manifest, path: &Path) -> Result<String> {
    BrickShaderSpec::from_manifest(m, path).map(|s| s.entry())
}

fn generate(spec: &BrickShaderSpec) -> String {
    let mut out = String::new();
    let ng = spec.groups.len();
    let _ = writeln!(
        out,
        "// probepack lookup shader `{}`: {} atlas groups, {} constant encodings, generated\n// from the packed layouts. Bindings and addressing: formats/shaders.md.",
        spec.entry(),
        ng,
        spec.constants.len()
    );
    let _ = writeln!(out, "\n{}", wgsl::TEXMAP_STRUCT);
    for (g, s) in spec.groups.iter().enumerate() {
        let _ = writeln!(
            out,
            "
// Atlas group {g} (`{}`).
struct BrickGroup{g} {{
    // xyz: 1 / the atlas size in texels
    inv_size: vec4<f32>,
    // xyz: the chroma of a single-chroma group
    chroma: vec4<f32>,
    // per texture: decoded = T⁻¹(filtered) · scale + bias (xyz)
    maps: array<TexMap, {}>,
}}",
            s.entry(),
            s.textures().len()
        );
    }
    let _ = writeln!(
        out,
        "
struct ProbeBricks {{
    // xyz: world position of probe (0, 0, 0)
    origin: vec4<f32>,
    // xyz: 1 / probe spacing
    inv_spacing: vec4<f32>,
    // xyz: dims − 1 (the last probe)
    last_texel: vec4<f32>,
    // xyz: S − 1, the cells a brick covers per axis
    brick_cells: vec4<u32>,
    // xyz: bricks − 1 per axis
    last_brick: vec4<u32>,
    // xyz: bricks per axis
    grid: vec4<u32>,"
    );
    for g in 0..ng {
        let _ = writeln!(out, "    group{g}: BrickGroup{g},");
    }
    let _ = writeln!(
        out,
        "}}

@group({VOLUME_GROUP}) @binding({SAMPLER_BINDING}) var probe_sampler: sampler;
@group({VOLUME_GROUP}) @binding({UNIFORM_BINDING}) var<uniform> probe_bricks: ProbeBricks;
// Per brick: (g, atlas x, y, z) for atlas group g, (G + c, offset, 0, 0) for a constant.
@group({VOLUME_GROUP}) @binding({BRICK_TABLE_BINDING}) var<storage, read> probe_brick_table: array<vec4<u32>>;"
    );
    if !spec.constants.is_empty() {
        let _ = writeln!(
            out,
            "@group({VOLUME_GROUP}) @binding({BRICK_CONSTANTS_BINDING}) var<storage, read> probe_brick_constants: array<f32>;"
        );
    }
    let mut binding = BRICK_TEXTURE_BINDING0;
    for (g, s) in spec.groups.iter().enumerate() {
        for t in s.textures() {
            let _ = writeln!(
                out,
                "@group({VOLUME_GROUP}) @binding({binding}) var t_g{g}_{}: texture_3d<f32>;",
                t.name
            );
            binding += 1;
        }
    }
    let mut encs: Vec<&Encoding> = spec.groups.iter().map(|s| s.encoding()).collect();
    encs.extend(spec.constants.iter());
    wgsl::weight_functions(&mut out, &encs);
    for (g, s) in spec.groups.iter().enumerate() {
        let _ = writeln!(
            out,
            "
// Atlas group {g} at texel coordinate t (its slot's origin + local position).
fn brick_group{g}(t: vec3<f32>, d: vec3<f32>) -> vec3<f32> {{
    let uvw = (t + 0.5) * probe_bricks.group{g}.inv_size.xyz;"
        );
        let texture = |k: usize| format!("t_g{g}_{}", s.textures()[k].name);
        let map = |k: usize| format!("probe_bricks.group{g}.maps[{k}]");
        wgsl::fetch_and_return(
            &mut out,
            &Fetch {
                spec: s,
                texture: &texture,
                map: &map,
                chroma: format!("probe_bricks.group{g}.chroma"),
            },
        );
        let _ = writeln!(out, "}}");
    }
    for (c, e) in spec.constants.iter().enumerate() {
        let _ = writeln!(
            out,
            "
// A constant brick of `{}`: its coefficients from probe_brick_constants[o].
fn brick_constant{c}(o: u32, d: vec3<f32>) -> vec3<f32> {{",
            e.name()
        );
        wgsl::constant_and_return(&mut out, e, "probe_brick_constants");
        let _ = writeln!(out, "}}");
    }
    let _ = writeln!(
        out,
        "
// The RGB signal of the volume at world position `position` in direction `normal`.
fn probe_lookup(position: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {{
    let u = clamp((position - probe_bricks.origin.xyz) * probe_bricks.inv_spacing.xyz, vec3<f32>(0.0), probe_bricks.last_texel.xyz);
    let cells = probe_bricks.brick_cells.xyz;
    let b = min(vec3<u32>(floor(u)) / cells, probe_bricks.last_brick.xyz);
    let l = u - vec3<f32>(b * cells);
    let e = probe_brick_table[b.x + probe_bricks.grid.x * (b.y + probe_bricks.grid.y * b.z)];
    let d = normalize(normal);
    var r = vec3<f32>(0.0);
    switch e.x {{"
    );
    for g in 0..ng {
        let _ = writeln!(
            out,
            "        case {g}u: {{ r = brick_group{g}(vec3<f32>(e.yzw) + l, d); }}"
        );
    }
    for c in 0..spec.constants.len() {
        let _ = writeln!(
            out,
            "        case {}u: {{ r = brick_constant{c}(e.y, d); }}",
            ng + c
        );
    }
    let _ = writeln!(
        out,
        "        default: {{}}
    }}
    return r;
}}"
    );
    wgsl::batch_entry(&mut out);
    out
}

fn words3(v: [f32; 3]) -> [u32; 4] {
    [v[0].to_bits(), v[1].to_bits(), v[2].to_bits(), 0]
}

/// The `ProbeBricks` uniform block of the per-brick manifest `m` as 32-bit words (f32
/// fields as their bits; std140: the header, then per group its 1/atlas size, chroma,
/// and a scale and a bias vec4 per texture).
pub fn brick_uniform_words(m: &Manifest, spec: &BrickShaderSpec) -> Result<Vec<u32>> {
    let b = m
        .bricks
        .as_ref()
        .ok_or_else(|| Error::Unsupported("brick uniform block of a per-volume manifest".into()))?;
    let mut v = Vec::with_capacity(BRICK_UNIFORM_HEADER_WORDS);
    v.extend(words3(m.origin));
    v.extend(words3(m.spacing.map(|s| 1.0 / s)));
    v.extend(words3(m.dims.map(|d| (d - 1) as f32)));
    let cells = b.size - 1;
    v.extend([cells, cells, cells, 0]);
    v.extend([b.grid[0] - 1, b.grid[1] - 1, b.grid[2] - 1, 0]);
    v.extend([b.grid[0], b.grid[1], b.grid[2], 0]);
    for (g, s) in b.groups.iter().zip(&spec.groups) {
        let size = g.atlas_bricks.map(|a| a * b.size);
        v.extend(words3(size.map(|d| 1.0 / d as f32)));
        v.extend(words3(g.mono_chroma.unwrap_or([1.0; 3])));
        for t in g.textures.iter().take(s.textures().len()) {
            v.extend(words3(t.scale));
            v.extend(words3(t.bias));
        }
    }
    Ok(v)
}

/// The brick table of `m` for `spec` (four words per brick, x fastest) and the constant
/// bricks' coefficients (at least four values: a storage buffer may not be empty).
pub fn brick_table(m: &Manifest, spec: &BrickShaderSpec) -> Result<(Vec<u32>, Vec<f32>)> {
    let b = m
        .bricks
        .as_ref()
        .ok_or_else(|| Error::Unsupported("brick table of a per-volume manifest".into()))?;
    let ng = spec.groups.len() as u32;
    let mut table = Vec::with_capacity(4 * b.bricks.len());
    let mut values = Vec::new();
    for e in &b.bricks {
        match (e.group, e.atlas, &e.constant) {
            (Some(g), Some(a), None) => table.extend([g as u32, a[0], a[1], a[2]]),
            (None, None, Some(k)) => {
                let c = spec
                    .constants
                    .iter()
                    .position(|c| c.name() == e.encoding)
                    .ok_or_else(|| {
                        Error::Unsupported(format!(
                            "constant encoding {} not in the shader",
                            e.encoding
                        ))
                    })?;
                table.extend([ng + c as u32, values.len() as u32, 0, 0]);
                values.extend_from_slice(k);
            }
            _ => {
                return Err(Error::Unsupported(format!(
                    "brick entry neither atlas nor constant: {e:?}"
                )))
            }
        }
    }
    if values.len() < 4 {
        values.resize(4, 0.0);
    }
    Ok((table, values))
}
