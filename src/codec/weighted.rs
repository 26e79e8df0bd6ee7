//! BC6H weighted by each probe's level (`bc6h-weighted`, `bc6h-signed-weighted`):
//! the plain layout and value mapping of `bc6h` / `bc6h-signed`, encoded so that
//! each block minimises the *relative* error of its 16 probes rather than the
//! absolute one (`formats/pack-layouts.md`).
//!
//! Importance of probe p: `1 / max(ℓ_p, ℓ_min)²` (up to a common factor) with `ℓ_p = max_k |c_{p,k}|` (the
//! scale of the normalised layouts) and `ℓ_min = 10⁻⁶ · max_p ℓ_p` (so a black probe
//! weighs finitely). Every texture of the probe gets the same importance: the lookup
//! sums the textures, so the probe's relative error is the sum of their errors over
//! its level. Hardware filters the textures as the plain layout (an affine mapping
//! per texture): between probes the error is a blend of the probes' errors.

use super::{bc6h, PackOptions, Storage};
use crate::error::Result;
use crate::pack::pipeline::Prepared;
use crate::pack::{PackedTexture, TextureSlot};

/// A weighted BC6H storage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Weighted {
    /// BC6H UF16 (`bc6h`'s mapping).
    Bc6h,
    /// BC6H SF16.
    Bc6hSigned,
}

/// Least level, relative to the volume's largest, that sets a probe's importance.
pub const MIN_LEVEL: f32 = 1e-6;

impl Weighted {
    /// Every weighted storage.
    pub const ALL: [Weighted; 2] = [Weighted::Bc6h, Weighted::Bc6hSigned];

    /// Name (`bc6h-weighted`, `bc6h-signed-weighted`), as `report` shows it.
    pub fn name(self) -> &'static str {
        match self {
            Weighted::Bc6h => "bc6h-weighted",
            Weighted::Bc6hSigned => "bc6h-signed-weighted",
        }
    }

    /// The names, comma separated.
    pub fn names() -> String {
        crate::error::join_names(Weighted::ALL.map(Weighted::name))
    }

    /// By name.
    pub fn from_name(s: &str) -> Result<Weighted> {
        Weighted::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| crate::error::Error::UnknownName {
                kind: "weighted storage",
                name: s.into(),
                known: Weighted::names(),
            })
    }

    /// The plain storage whose texture format and mapping it uses.
    pub fn storage(self) -> Storage {
        match self {
            Weighted::Bc6h => Storage::Bc6h,
            Weighted::Bc6hSigned => Storage::Bc6hSigned,
        }
    }

    /// Packs `prep` of a `dims` volume (every slot a texture) with `opts`' profile:
    /// the textures and the decoded coefficients at the probes.
    pub fn pack(
        self,
        prep: &Prepared,
        dims: [u32; 3],
        opts: &PackOptions,
        name: &str,
    ) -> Result<(Vec<PackedTexture>, Vec<f32>)> {
        let cpp = prep.stored_cpp.max(1);
        let n = prep.stored.len() / cpp;
        let iw = importance(&prep.stored, cpp);
        let codec = match self {
            Weighted::Bc6h => &bc6h::UF16,
            Weighted::Bc6hSigned => &bc6h::SF16,
        };
        let o = PackOptions {
            storage: self.storage(),
            ..*opts
        };
        let mut textures = Vec::new();
        for slot in &prep.slots {
            let texels = gather(&prep.stored, cpp, slot);
            let map = crate::pack::slot_map(&o, &texels)?;
            let mapped: Vec<[f32; 3]> = texels
                .iter()
                .map(|t| [0, 1, 2].map(|c| map.encode_value(t[c], c)))
                .collect();
            let what = format!("{name}: {}", slot.name);
            let (tex, _) = codec.encode_weighted(dims, &mapped, Some(&iw), &o, &what)?;
            textures.push(PackedTexture {
                slot: slot.clone(),
                texture: Some(tex),
                constant: None,
                map,
            });
        }
        let decoded = prep.decode(&textures, n)?;
        Ok((textures, decoded))
    }
}

/// Per-probe importance of `stored` (`cpp` values per probe): see the module docs.
pub fn importance(stored: &[f32], cpp: usize) -> Vec<f32> {
    let level: Vec<f32> = stored
        .chunks_exact(cpp)
        .map(|p| p.iter().fold(0.0f32, |m, &v| m.max(v.abs())))
        .collect();
    // Relative to the largest level (a common factor, which the encoder normalises
    // away), so that the weights stay in f32's range: at most 1/MIN_LEVEL².
    let top = level.iter().fold(0.0f32, |m, &v| m.max(v));
    let floor = top * MIN_LEVEL;
    level
        .iter()
        .map(|&l| {
            if top > 0.0 {
                let r = top / l.max(floor);
                r * r
            } else {
                1.0
            }
        })
        .collect()
}

fn gather(stored: &[f32], cpp: usize, slot: &TextureSlot) -> Vec<[f32; 3]> {
    stored
        .chunks_exact(cpp)
        .map(|p| slot.channels.map(|c| c.map_or(0.0, |i| p[i])))
        .collect()
}
