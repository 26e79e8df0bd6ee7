//! The antipodal double-depth layout (`pack --layout antipodal`,
//! `formats/pack-layouts.md`): the two textures of an antipodal pair of lobes (v, −v)
//! stored as one 3D texture of depth 2Z, the lobe around v in slices `0..Z` (the near
//! half) and the lobe around −v in slices `Z..2Z` (the far half).
//!
//! Why it is exact: for the Ambient Dice bases (and the Ambient Cube) a lobe weighs 0
//! wherever its antipode weighs anything: `max(0, d·v)` and `max(0, −d·v)` are never both
//! positive (RBF, cos², cube), and a face's three vertices all have `d·v ≥ 1/√5`, so no
//! face holds both members of a pair (linear, Bézier, YCoCg). A lookup therefore needs
//! one half per pair, picked by the sign of `n·v`, and reads it with one fetch whose z is
//! clamped to the half's texel centres (the shader of `shader::antipodal`): half the
//! fetches of the per-lobe layout, each exactly the per-lobe trilinear blend.
//!
//! Packing: the pair's texels are one texture with one value mapping (fitted over both
//! halves); block formats encode each 4×4 block of each slice on its own, so the halves
//! are exactly the per-lobe encodings under that shared mapping. In memory the packed
//! volume stays per lobe ([`PackedTexture`]s in the per-lobe order, paired textures
//! sharing their map): decoding, the error between probes and the byte count are the
//! per-lobe ones, and [`physical`] merges the pairs into the textures that are written
//! and bound.

use super::records::{FarHalf, Manifest, ManifestTexture};
use super::{encode_mapped_weighted, Transfer};
use super::{gather, slot_map, PackOptions, PackStats, PackedTexture, RangeMap, TextureSlot};
use crate::basis::Kind;
use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureShape};

/// How the textures of a volume are laid out.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Layout {
    /// One texture per lobe (or per coefficient) of depth Z (`formats/pack-layouts.md`).
    #[default]
    PerLobe,
    /// Antipodal pairs in one texture of depth 2Z (this module).
    Antipodal,
}

/// The layout names, as `pack --layout` and the manifest's `layout` spell them.
pub const LAYOUT_NAMES: &str = "per-lobe, antipodal";

impl Layout {
    /// The name (`per-lobe`, `antipodal`).
    pub fn name(self) -> &'static str {
        match self {
            Layout::PerLobe => "per-lobe",
            Layout::Antipodal => "antipodal",
        }
    }

    /// Parses a layout name.
    pub fn from_name(s: &str) -> Result<Layout> {
        match s {
            "per-lobe" => Ok(Layout::PerLobe),
            "antipodal" => Ok(Layout::Antipodal),
            _ => Err(Error::input(
                "<layout>",
                "",
                format!("one of {LAYOUT_NAMES}"),
                s,
            )),
        }
    }

    /// The layout a manifest's `layout` field names (absent: per lobe).
    pub fn of_manifest(m: &super::manifest::Manifest, path: &std::path::Path) -> Result<Layout> {
        match &m.layout {
            None => Ok(Layout::PerLobe),
            Some(s) => Layout::from_name(s)
                .map_err(|_| Error::input(path, "layout", format!("one of {LAYOUT_NAMES}"), s)),
        }
    }
}

impl std::str::FromStr for Layout {
    type Err = Error;
    fn from_str(s: &str) -> Result<Layout> {
        Layout::from_name(s)
    }
}

/// One antipodal pair of the per-lobe layout: slot indices of the lobe around `axis`
/// (the near half) and of the lobe around −`axis` (the far half).
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    /// Index (per-lobe layout) of the texture stored in slices `0..Z`.
    pub near: usize,
    /// Index of the texture stored in slices `Z..2Z`.
    pub far: usize,
    /// Unit direction v of the near lobe: the near half is read where `n·v ≥ 0`.
    pub axis: [f64; 3],
}

/// The encodings with an antipodal layout, for error messages.
pub const ANTIPODAL_ENCODINGS: &str =
    "ad-rbf, ad-rbf-talk, ad-cos2, ad-linear, ad-linear-sbb, ad-rgb, ad-ycocg, ad-ycocg-sbb, ambient-cube";

/// The direction and the per-direction component of the lobe behind offset `o` of
/// `enc`: (channel's basis index, component, direction); `None` for a basis whose
/// lobes are not zero opposite their antipodes (SH, SG).
fn lobe_of(enc: &Encoding, o: usize) -> Option<(usize, usize, [f64; 3])> {
    let (c, i) = (0..3).find_map(|c| {
        (0..enc.channel(c).len())
            .find(|&i| enc.offset(c, i) == o)
            .map(|i| (c, i))
    })?;
    let g = crate::ico::geometry();
    let (vertex, j) = match enc.channel(c).kind() {
        Kind::AdRbf { .. } | Kind::AdCos2 | Kind::AdLinear | Kind::AdLinearSbb => (i, 0),
        Kind::AdRgb => (i / 3, i % 3),
        Kind::AmbientCube => {
            let mut a = [0.0; 3];
            a[i / 2] = if i % 2 == 0 { 1.0 } else { -1.0 };
            return Some((c, 0, a));
        }
        Kind::Sh(_) | Kind::Sg { .. } => return None,
    };
    Some((c, j, g.vertices[vertex]))
}

/// The antipodal pairs of `enc`'s per-lobe layout ([`super::layout`]), in the order of
/// their near textures, or an error naming the encodings that have one.
pub fn pairs(enc: &Encoding) -> Result<Vec<Pair>> {
    let slots = super::layout(enc);
    let unsupported = || {
        Error::Unsupported(format!(
            "the antipodal layout needs lobes that weigh 0 opposite their antipodes ({ANTIPODAL_ENCODINGS}); {} has none",
            enc.name()
        ))
    };
    // Per slot: the (colour channel, component) of each used channel, and the one
    // direction all of them share.
    type Key = (Vec<Option<(usize, usize)>>, [f64; 3]);
    let keys = slots
        .iter()
        .map(|s| -> Option<Key> {
            let mut dir = None;
            let mut cj = Vec::new();
            for ch in &s.channels {
                match ch {
                    None => cj.push(None),
                    Some(o) => {
                        let (c, j, a) = lobe_of(enc, *o)?;
                        if dir.is_some_and(|d| d != a) {
                            return None;
                        }
                        dir = Some(a);
                        cj.push(Some((c, j)));
                    }
                }
            }
            Some((cj, dir?))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(unsupported)?;
    let mut used = vec![false; slots.len()];
    let mut out = Vec::new();
    for a in 0..slots.len() {
        if used[a] {
            continue;
        }
        let (ca, va) = &keys[a];
        let b = (0..slots.len())
            .find(|&b| {
                let (cb, vb) = &keys[b];
                !used[b] && b != a && cb == ca && (0..3).all(|k| vb[k] == -va[k])
            })
            .ok_or_else(unsupported)?;
        let va = *va;
        used[a] = true;
        used[b] = true;
        out.push(Pair {
            near: a,
            far: b,
            axis: va,
        });
    }
    Ok(out)
}

/// The name of a pair's texture: the near and far slot names joined by `_`
/// (`c00_c03`, `y00_y03`).
pub fn pair_name(near: &TextureSlot, far: &TextureSlot) -> String {
    format!("{}_{}", near.name, far.name)
}

/// Packs `coeffs` (`cpp` values per probe, `slots` the per-lobe layout of `enc`) of a
/// `dims` volume in the antipodal layout: one texture of depth 2Z and one value mapping
/// per pair, returned as the per-lobe textures (layout order) that share their pair's
/// mapping. A pair whose texels are all equal is left out (both halves constant).
pub fn pack(
    dims: [u32; 3],
    enc: &Encoding,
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
    let importance = crate::codec::weighted::importance(coeffs, cpp);
    let importance2: Vec<f32> = importance.iter().chain(&importance).copied().collect();
    let mut stats = PackStats::default();
    let mut out: Vec<Option<PackedTexture>> = vec![None; slots.len()];
    for p in pairs(enc)? {
        let (sn, sf) = (&slots[p.near], &slots[p.far]);
        let mut texels = gather(coeffs, cpp, sn);
        texels.extend(gather(coeffs, cpp, sf));
        let first = texels[0];
        if n > 1 && texels.iter().all(|t| *t == first) {
            stats.constant_textures += 1;
            for s in [sn, sf] {
                out[if s == sn { p.near } else { p.far }] = Some(PackedTexture {
                    slot: s.clone(),
                    texture: None,
                    constant: Some(first),
                    map: RangeMap::identity(Transfer::Linear),
                });
            }
            continue;
        }
        let map = slot_map(opts, &texels)?;
        stats.textures_scaled += map.scale.iter().any(|&s| s != 1.0) as u64;
        stats.textures_biased += map.bias.iter().any(|&b| b != 0.0) as u64;
        let merged = encode_mapped_weighted(
            [w, h, 2 * d],
            &texels,
            &map,
            Some(&importance2),
            opts,
            &pair_name(sn, sf),
            &mut stats,
        )?;
        let (tn, tf) = split(&merged)?;
        out[p.near] = Some(PackedTexture {
            slot: sn.clone(),
            texture: Some(tn),
            constant: None,
            map,
        });
        out[p.far] = Some(PackedTexture {
            slot: sf.clone(),
            texture: Some(tf),
            constant: None,
            map,
        });
    }
    let out = out
        .into_iter()
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| Error::Numeric("antipodal pairs do not cover the layout".into()))?;
    Ok((out, stats))
}

/// A texture of depth 2Z from its halves (same format, width, height and depth Z).
pub fn merge(near: &Texture, far: &Texture) -> Result<Texture> {
    if (near.format, near.width, near.height, near.shape)
        != (far.format, far.width, far.height, far.shape)
    {
        return Err(Error::Numeric(
            "antipodal halves of different formats or sizes".into(),
        ));
    }
    let mut data = near.data.clone();
    data.extend_from_slice(&far.data);
    Texture::new(
        near.format,
        near.width,
        near.height,
        TextureShape::Volume {
            depth: 2 * near.shape.slices(),
        },
        data,
    )
}

/// The two halves (slices `0..Z`, `Z..2Z`) of a texture of even depth 2Z.
pub fn split(t: &Texture) -> Result<(Texture, Texture)> {
    let depth = t.shape.slices();
    if !depth.is_multiple_of(2) || !matches!(t.shape, TextureShape::Volume { .. }) {
        return Err(Error::Numeric(format!(
            "an antipodal texture has an even depth (found {depth})"
        )));
    }
    let half = t.data.len() / 2;
    let mk = |data: &[u8]| {
        Texture::new(
            t.format,
            t.width,
            t.height,
            TextureShape::Volume { depth: depth / 2 },
            data.to_vec(),
        )
    };
    Ok((mk(&t.data[..half])?, mk(&t.data[half..])?))
}

/// One texture as written and bound: a pair merged (the near half's slot under the
/// pair's name), with the far half's slot and the near lobe's axis.
#[derive(Debug, Clone)]
pub struct PhysicalTexture {
    /// The merged texture (slot `name` = [`pair_name`], channels = the near half's).
    pub packed: PackedTexture,
    /// The far half's slot.
    pub far: TextureSlot,
    /// The near lobe's direction.
    pub axis: [f64; 3],
}

/// The per-lobe textures `textures` (the layout order of `enc`, from [`pack`]) merged
/// into the pairs' textures, in pair order.
pub fn physical(enc: &Encoding, textures: &[PackedTexture]) -> Result<Vec<PhysicalTexture>> {
    let ps = pairs(enc)?;
    if textures.len() != super::layout(enc).len() {
        return Err(Error::Numeric(format!(
            "{} textures for the {} textures of {}",
            textures.len(),
            super::layout(enc).len(),
            enc.name()
        )));
    }
    ps.iter()
        .map(|p| {
            let (n, f) = (&textures[p.near], &textures[p.far]);
            let texture = match (&n.texture, &f.texture) {
                (Some(a), Some(b)) => Some(merge(a, b)?),
                (None, None) if n.constant.is_some() && n.constant == f.constant => None,
                _ => {
                    return Err(Error::Numeric(format!(
                        "antipodal pair {}/{}: one half left out, the other not",
                        n.slot.name, f.slot.name
                    )))
                }
            };
            if texture.is_some() && n.map != f.map {
                return Err(Error::Numeric(format!(
                    "antipodal pair {}/{}: the halves' value maps differ",
                    n.slot.name, f.slot.name
                )));
            }
            let mut slot = n.slot.clone();
            slot.name = pair_name(&n.slot, &f.slot);
            Ok(PhysicalTexture {
                packed: PackedTexture {
                    slot,
                    texture,
                    constant: n.constant,
                    map: n.map,
                },
                far: f.slot.clone(),
                axis: p.axis,
            })
        })
        .collect()
}

/// Writes the pairs' textures of `textures` (per lobe, from [`pack`]) into `dir` as
/// `{stem}_{near}_{far}.{container}` and returns their manifest entries.
pub fn write_textures(
    dir: &std::path::Path,
    stem: &str,
    enc: &Encoding,
    storage: super::Storage,
    container: &str,
    dims: [u32; 3],
    textures: &[PackedTexture],
) -> Result<Vec<ManifestTexture>> {
    let mut entries = Vec::new();
    for p in physical(enc, textures)? {
        let t = &p.packed;
        let file = match &t.texture {
            Some(tex) => {
                let file = format!("{stem}_{}.{container}", t.slot.name);
                crate::container::write_texture(&dir.join(&file), tex)?;
                Some(file)
            }
            None => None,
        };
        entries.push(ManifestTexture {
            file,
            constant: t.constant,
            slot: t.slot.clone(),
            format: storage.name().into(),
            size: [dims[0], dims[1], 2 * dims[2]],
            scale: t.map.scale,
            bias: t.map.bias,
            transfer: t.map.transfer.name().into(),
            far: Some(FarHalf {
                name: p.far.name.clone(),
                channels: p.far.channels,
                meaning: p.far.meaning.clone(),
                axis: p.axis.map(|v| v as f32),
            }),
        });
    }
    Ok(entries)
}

/// One lobe of an antipodal volume read back: its slot, its half of the texture (or
/// the pair's constant) and the pair's value mapping.
#[derive(Debug, Clone)]
pub struct Lobe {
    /// Which probe values its channels hold (the per-lobe slot).
    pub slot: TextureSlot,
    /// Its half, `None` for a pair left out as constant.
    pub texture: Option<Texture>,
    /// The pair's constant.
    pub constant: Option<[f32; 3]>,
    /// The pair's value mapping.
    pub map: RangeMap,
}

/// Reads the textures of the antipodal manifest `m` (at `path`), checks each file's
/// format and size ([X, Y, 2Z]) and splits it into its two lobes (near, far per
/// texture, in manifest order).
pub fn read_lobes(path: &std::path::Path, m: &Manifest) -> Result<Vec<Lobe>> {
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    let mut out = Vec::new();
    for (i, t) in m.textures.iter().enumerate() {
        let far = t.far.as_ref().ok_or_else(|| {
            Error::input(path, format!("textures[{i}].far"), "a far half", "none")
        })?;
        let near_name = t
            .slot
            .name
            .strip_suffix(&format!("_{}", far.name))
            .unwrap_or(&t.slot.name);
        let near_slot = TextureSlot {
            name: near_name.into(),
            ..t.slot.clone()
        };
        let far_slot = TextureSlot {
            name: far.name.clone(),
            channels: far.channels,
            meaning: far.meaning.clone(),
        };
        let map = t.map()?;
        let (a, b) = match &t.file {
            None => (None, None),
            Some(f) => {
                let tp = dir.join(f);
                let tex = crate::container::read_texture(&tp)?;
                let found = [tex.width, tex.height, tex.shape.slices()];
                if found != t.size
                    || tex.format.name() != super::Storage::from_name(&t.format)?.format().name()
                {
                    return Err(Error::input(
                        &tp,
                        "header",
                        format!(
                            "a {} texture of {:?} (manifest textures[{i}], antipodal halves)",
                            t.format, t.size
                        ),
                        format!(
                            "{} of {}×{}×{}",
                            tex.format.name(),
                            found[0],
                            found[1],
                            found[2]
                        ),
                    ));
                }
                let (a, b) = split(&tex)?;
                (Some(a), Some(b))
            }
        };
        out.push(Lobe {
            slot: near_slot,
            texture: a,
            constant: t.constant,
            map,
        });
        out.push(Lobe {
            slot: far_slot,
            texture: b,
            constant: t.constant,
            map,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Storage;

    /// Every lobe of a pair weighs 0 where its antipode weighs anything (the basis
    /// weights of `crate::basis`, evaluated in f64), and the one that weighs is the one
    /// the sign of `d·axis` picks; checked on random directions and on directions within
    /// 1e-9 of the plane `d·axis = 0`.
    #[test]
    fn the_far_lobe_weighs_zero() {
        let mut s = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for name in ANTIPODAL_ENCODINGS.split(", ") {
            let enc = Encoding::from_name(name).unwrap();
            let ps = pairs(&enc).unwrap();
            let slots = super::super::layout(&enc);
            assert_eq!(2 * ps.len(), slots.len(), "{name}");
            let w: Vec<Vec<f64>> = (0..3).map(|c| vec![0.0; enc.channel(c).len()]).collect();
            let mut dirs = Vec::new();
            for _ in 0..2000 {
                dirs.push([next(), next(), next()]);
            }
            // Near the boundary of each pair: a tangent direction nudged by ±1e-9.
            for p in &ps {
                for e in [-1e-9, 0.0, 1e-9] {
                    let t = crate::ico::normalize([next(), next(), next()]);
                    let a = p.axis;
                    let dt = crate::ico::dot(t, a);
                    dirs.push([0, 1, 2].map(|k| t[k] - dt * a[k] + e * a[k]));
                }
            }
            for d in dirs {
                let l = crate::ico::dot(d, d).sqrt();
                if l < 1e-3 {
                    continue;
                }
                let d = d.map(|x| x / l);
                let mut w = w.clone();
                for (c, wc) in w.iter_mut().enumerate() {
                    enc.channel(c).eval_dense(d, wc);
                }
                // Offset → weight.
                let weight = |o: usize| {
                    (0..3)
                        .find_map(|c| {
                            (0..enc.channel(c).len())
                                .find(|&i| enc.offset(c, i) == o)
                                .map(|i| w[c][i])
                        })
                        .unwrap()
                };
                for p in &ps {
                    let near_side = crate::ico::dot(d, p.axis) >= 0.0;
                    let unread = if near_side { p.far } else { p.near };
                    for o in slots[unread].channels.iter().flatten() {
                        assert_eq!(weight(*o), 0.0, "{name}: {d:?} pair {p:?}");
                    }
                }
            }
        }
        for name in ["sh3", "sg12"] {
            let e = pairs(&Encoding::from_name(name).unwrap()).unwrap_err();
            assert!(e.to_string().contains("ad-rbf"), "{e}");
        }
    }

    /// A pair's halves are exactly the per-lobe textures encoded under the pair's
    /// mapping (each slice's blocks are encoded on their own), and merging them back
    /// gives the written texture.
    #[test]
    fn halves_are_the_per_lobe_encodings_under_the_shared_map() {
        let enc = Encoding::from_name("ad-rbf").unwrap();
        let dims = [6, 5, 3];
        let n = 90;
        let cpp = enc.coeffs_per_probe();
        let coeffs: Vec<f32> = (0..n * cpp)
            .map(|i| ((i * 7919) % 1000) as f32 / 250.0 - 1.0)
            .collect();
        let opts = PackOptions {
            storage: Storage::Bc6h,
            ..Default::default()
        };
        let slots = super::super::layout(&enc);
        let (tex, _) = pack(dims, &enc, &slots, cpp, &coeffs, &opts).unwrap();
        let imp = crate::codec::weighted::importance(&coeffs, cpp);
        for p in pairs(&enc).unwrap() {
            let t = &tex[p.near];
            assert_eq!(t.map, tex[p.far].map);
            for k in [p.near, p.far] {
                let texels = gather(&coeffs, cpp, &slots[k]);
                let alone = encode_mapped_weighted(
                    dims,
                    &texels,
                    &t.map,
                    Some(&imp),
                    &opts,
                    "x",
                    &mut PackStats::default(),
                )
                .unwrap();
                assert_eq!(Some(&alone), tex[k].texture.as_ref(), "{}", slots[k].name);
            }
        }
        let phys = physical(&enc, &tex).unwrap();
        assert_eq!(phys.len(), 6);
        let (a, b) = split(phys[0].packed.texture.as_ref().unwrap()).unwrap();
        assert_eq!(Some(&a), tex[0].texture.as_ref());
        assert_eq!(
            Some(&b),
            tex[3].texture.as_ref(),
            "vertex 0's antipode is 3"
        );
        assert_eq!(phys[0].packed.slot.name, "c00_c03");
    }
}
