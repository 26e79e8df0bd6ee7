//! WGSL text of the lookup shader of the antipodal layout (`crate::pack::antipodal`):
//! one double-depth texture per antipodal pair of lobes, the half picked by the sign of
//! `n·v` and read with one fetch whose z stays within that half's texel centres.

use super::wgsl::{
    bases_of, batch_entry, ident, to_rgb_return, vec3_lit, weight_functions, COMP, TEXMAP_STRUCT,
};
use super::{ShaderSpec, SAMPLER_BINDING, TEXTURE_BINDING0, UNIFORM_BINDING, VOLUME_GROUP};
use crate::bc1::Transfer;
use crate::pack::TextureSlot;
use std::fmt::Write;

/// The WGSL source of `spec` (antipodal layout; `far[k]` = texture k's far half and
/// its near lobe's axis).
pub(super) fn generate(spec: &ShaderSpec, far: &[(TextureSlot, [f64; 3])]) -> String {
    let slots = &spec.slots;
    let nt = slots.len();
    let enc = &spec.encoding;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "// probepack lookup shader `{}`: {nt} textures of double depth (antipodal pairs), generated\n// from the packed layout. Bindings and addressing: formats/shaders.md.",
        spec.entry()
    );
    let _ = writeln!(
        out,
        r#"
{TEXMAP_STRUCT}

struct ProbeVolume {{
    // xyz: world position of probe (0, 0, 0)
    origin: vec4<f32>,
    // xyz: 1 / probe spacing
    inv_spacing: vec4<f32>,
    // xyz: dims − 1 (the last logical texel of a half)
    last_texel: vec4<f32>,
    // xy: 1 / the width and height the textures were created at (BC: rounded up to 4);
    // z: 1 / Z, the probes along z (the textures have 2Z slices)
    inv_size: vec4<f32>,
    // unused here (single-chroma volumes have no antipodal layout)
    chroma: vec4<f32>,
    // per texture (both halves): decoded = T⁻¹(filtered) · scale + bias (xyz)
    maps: array<TexMap, {nt}>,
}}

@group({VOLUME_GROUP}) @binding({SAMPLER_BINDING}) var probe_sampler: sampler;
@group({VOLUME_GROUP}) @binding({UNIFORM_BINDING}) var<uniform> probe_volume: ProbeVolume;"#
    );
    for (k, s) in slots.iter().enumerate() {
        let _ = writeln!(
            out,
            "@group({VOLUME_GROUP}) @binding({}) var t_{}: texture_3d<f32>;",
            TEXTURE_BINDING0 as usize + k,
            s.name
        );
    }
    let _ = writeln!(
        out,
        r#"
// Texel coordinate of world position p in a half: clamped to the logical texel centres,
// so the filter never reaches the padding of BC blocks nor the other half.
fn probe_texel(p: vec3<f32>) -> vec3<f32> {{
    return clamp((p - probe_volume.origin.xyz) * probe_volume.inv_spacing.xyz, vec3<f32>(0.0), probe_volume.last_texel.xyz);
}}"#
    );
    weight_functions(&mut out, &[enc]);
    let _ = writeln!(
        out,
        r#"
// The RGB signal of the volume at world position `position` in direction `normal`. Each
// texture holds the lobe around v in slices 0..Z and the lobe around −v in Z..2Z; the
// lobe on the far side of n weighs 0, so one fetch of the near side's half per pair.
fn probe_lookup(position: vec3<f32>, normal: vec3<f32>) -> vec3<f32> {{
    let u = probe_texel(position);
    let d = normalize(normal);
    let xy = (u.xy + 0.5) * probe_volume.inv_size.xy;
    let half = probe_volume.last_texel.z + 1.0;
    let zs = 0.5 * probe_volume.inv_size.z;"#
    );
    let bases = bases_of(enc);
    let wname = |c: usize| {
        let i = bases
            .iter()
            .position(|b| b.name() == enc.channel(c).name())
            .unwrap_or(0);
        format!("w{i}")
    };
    let mut inv = vec![(0usize, 0usize); enc.coeffs_per_probe()];
    for c in 0..3 {
        for i in 0..enc.channel(c).len() {
            inv[enc.offset(c, i)] = (c, i);
        }
    }
    for (i, b) in bases.iter().enumerate() {
        let _ = writeln!(out, "    let w{i} = weights_{}(d);", ident(b));
    }
    let _ = writeln!(out, "    var acc = vec3<f32>(0.0);");
    for (k, s) in slots.iter().enumerate() {
        let (fs, axis) = &far[k];
        let _ = writeln!(
            out,
            "    let h{k} = select(0.0, half, dot(d, {}) < 0.0);",
            vec3_lit(*axis)
        );
        let _ = writeln!(
            out,
            "    let s{k} = textureSampleLevel(t_{}, probe_sampler, vec3<f32>(xy, (u.z + h{k} + 0.5) * zs), 0.0).xyz;",
            s.name
        );
        let stored = if spec.transfer == Transfer::Sqrt {
            format!("s{k} * s{k}")
        } else {
            format!("s{k}")
        };
        let m = format!("probe_volume.maps[{k}]");
        let _ = writeln!(
            out,
            "    let v{k} = {stored} * {m}.scale.xyz + {m}.bias.xyz;"
        );
        // (channel, near coefficient, far coefficient) of each texture channel; the
        // lobe that is not fetched weighs 0, so the sum of the two weights is the
        // fetched lobe's.
        let terms: Vec<Option<(usize, usize, usize)>> = s
            .channels
            .iter()
            .zip(&fs.channels)
            .map(|(a, b)| match (a, b) {
                (Some(a), Some(b)) => Some((inv[*a].0, inv[*a].1, inv[*b].1)),
                _ => None,
            })
            .collect();
        let vectorised = bases.len() == 1
            && terms.iter().enumerate().all(|(ch, t)| {
                matches!(t, Some((c, i, j)) if *c == ch && Some((*i, *j)) == terms[0].map(|x| (x.1, x.2)))
            });
        if let (true, Some((_, i, j))) = (vectorised, terms[0]) {
            let _ = writeln!(out, "    acc = acc + (w0[{i}] + w0[{j}]) * v{k};");
            continue;
        }
        for (ch, t) in terms.iter().enumerate() {
            if let Some((c, i, j)) = t {
                let w = wname(*c);
                let _ = writeln!(
                    out,
                    "    acc.{cc} = acc.{cc} + ({w}[{i}] + {w}[{j}]) * v{k}.{};",
                    COMP[ch],
                    cc = COMP[*c]
                );
            }
        }
    }
    to_rgb_return(&mut out, enc);
    let _ = writeln!(out, "}}");
    batch_entry(&mut out);
    out
}
