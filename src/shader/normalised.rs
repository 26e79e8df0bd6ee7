//! The WGSL of the per-probe normalised layouts (`norm-bc6h`, `norm-bc6h-signed`,
//! `formats/pack-layouts.md`): one more texture, the R16F scale, bound after the value
//! textures (binding [`super::TEXTURE_BINDING0`] + number of value textures), with its
//! multiplier in one more `TexMap` (`maps[n].scale.x`). The lookup filters the scale
//! and the values separately and multiplies the accumulated signal by the filtered
//! scale: the lookup is linear in the coefficients, so that equals scaling each
//! coefficient (what `codec::normalised::Volume::coeffs_at` emulates).

use super::{ShaderSpec, TEXTURE_BINDING0, VOLUME_GROUP};
use std::fmt::Write;

/// Whether `spec` reads a normalised layout.
pub(super) fn is_normalised(spec: &ShaderSpec) -> bool {
    spec.storage.normalised().is_some()
}

/// `TexMap` entries of the uniform block: one per value texture, plus the scale's.
pub(super) fn map_count(spec: &ShaderSpec) -> usize {
    spec.slots.len() + usize::from(is_normalised(spec))
}

/// The scale texture's binding declaration (nothing for other layouts).
pub(super) fn binding(out: &mut String, spec: &ShaderSpec) {
    if is_normalised(spec) {
        let _ = writeln!(
            out,
            "// Per-probe scale (R16F, dims texels, not padded to blocks).\n@group({VOLUME_GROUP}) @binding({}) var t_scale: texture_3d<f32>;",
            TEXTURE_BINDING0 as usize + spec.slots.len()
        );
    }
}

/// Statements defining `probe_scale`, the filtered scale at `uvw` (nothing for other
/// layouts). The scale texture has the logical size, so its coordinate is
/// `(u + ½)/dims`, recovered from `uvw = (u + ½)/allocated size`.
pub(super) fn fetch(out: &mut String, spec: &ShaderSpec) {
    if is_normalised(spec) {
        let _ = writeln!(
            out,
            "    let uvw_scale = uvw / (probe_volume.inv_size.xyz * (probe_volume.last_texel.xyz + 1.0));\n    let probe_scale = textureSampleLevel(t_scale, probe_sampler, uvw_scale, 0.0).x * probe_volume.maps[{}].scale.x;",
            spec.slots.len()
        );
    }
}

/// The statement scaling the accumulated signal `acc` (nothing for other layouts).
pub(super) fn scale_acc(out: &mut String, spec: &ShaderSpec) {
    if is_normalised(spec) {
        let _ = writeln!(out, "    acc = acc * probe_scale;");
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Lang, ShaderSpec};
    use crate::bc1::Transfer;
    use crate::pack::Storage;

    #[test]
    fn normalised_shaders_validate_in_every_language() {
        for storage in Storage::NORMALISED {
            for (enc, mono) in [("ad-rbf", false), ("sh3", true), ("ad-ycocg", false)] {
                let s = ShaderSpec::new(enc, storage, Transfer::Linear, mono).unwrap();
                let w = s.wgsl();
                assert!(w.contains("var t_scale: texture_3d<f32>"), "{w}");
                assert!(w.contains("acc = acc * probe_scale;"), "{w}");
                for lang in Lang::ALL {
                    s.source(lang)
                        .unwrap_or_else(|e| panic!("{} {lang:?}: {e}", s.entry()));
                }
                // One more texture fetch than the value textures: the scale.
                let plain = ShaderSpec::new(enc, storage.values(), Transfer::Linear, mono).unwrap();
                assert_eq!(
                    s.static_counts().unwrap().texture_fetches,
                    plain.static_counts().unwrap().texture_fetches + 1
                );
            }
        }
    }
}
