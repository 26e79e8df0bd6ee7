//! The last phase of the per-brick search: the chosen candidate of every brick
//! assembled into the manifest's per-brick section, one atlas per textured candidate
//! (its bricks' slots encoded with the value mapping fixed over the volume) and the
//! constant bricks inline.

use super::allocate::{brick_value, Allocation};
use super::{
    arrangement, atlas_texels, color_space_name, slot_origin, BrickChoice, BrickEntry, BrickGroup,
    BrickManifest, BrickPack, Search, Trial,
};
use crate::budget::Budget;
use crate::error::Result;
use crate::pack::records::ManifestTexture;
use crate::pack::{encode_mapped_weighted, PackOptions, PackStats};

impl Search<'_> {
    /// Encodes the atlases of `alloc`'s choice (`table` as measured) and builds the
    /// per-brick section; `per_volume_bytes` is recorded for comparison.
    pub(super) fn assemble(
        &self,
        budget: &Budget,
        table: &[Vec<Trial>],
        alloc: &Allocation,
        per_volume_bytes: Option<f64>,
    ) -> Result<BrickPack> {
        let (grid, size, opts) = (&self.grid, self.grid.size, &self.opts);
        let nb = grid.count();
        let probes = self.input.len() / self.input_enc.coeffs_per_probe();
        let (choice, upgrades, empty) = (&alloc.choice, alloc.moves, alloc.empty);
        let trials: Vec<&Trial> = (0..nb).map(|b| &table[choice[b]][b]).collect();
        // The worst measured value of every limit over `bricks`.
        let worst_of = |bricks: &[usize]| -> Vec<f64> {
            budget
                .limits
                .iter()
                .map(|l| {
                    bricks
                        .iter()
                        .filter_map(|&b| brick_value(l, trials[b]))
                        .fold(0.0f64, f64::max)
                })
                .collect()
        };
        // Assemble: atlases per textured candidate, constants inline.
        let mut entries: Vec<Option<BrickEntry>> = vec![None; nb];
        let mut groups = Vec::new();
        let mut textures = Vec::new();
        let mut stats = PackStats::default();
        let mut choices = Vec::new();
        let mut total_bytes = 0u64;
        let mut constant_bricks = 0;
        for (ci, c) in self.cands.iter().enumerate() {
            let bricks: Vec<usize> = (0..nb).filter(|&b| choice[b] == ci).collect();
            if bricks.is_empty() {
                continue;
            }
            let ed = &self.encs[c.enc];
            let enc = &ed.prep.encoding;
            let Some(st) = c.storage else {
                let mut bytes = 0u64;
                for &b in &bricks {
                    let k = self.constant(c.enc, b);
                    bytes += 4 * k.len() as u64;
                    entries[b] = Some(BrickEntry {
                        encoding: enc.name().into(),
                        group: None,
                        atlas: None,
                        constant: Some(k),
                    });
                }
                constant_bricks += bricks.len();
                total_bytes += bytes;
                choices.push(BrickChoice {
                    encoding: enc.name().into(),
                    storage: "constant".into(),
                    bricks: bricks.len(),
                    bytes,
                    worst: worst_of(&bricks),
                });
                continue;
            };
            let arr = arrangement(bricks.len());
            let dims_t = arr.map(|a| a * size);
            let popts = PackOptions {
                storage: st,
                ..*opts
            };
            let mut texs = Vec::new();
            let mut bytes = 0u64;
            let iw = super::atlas_importance(grid, &ed.importance, &bricks, arr);
            for (slot, map) in ed.prep.slots.iter().zip(self.maps(c.enc, st)) {
                let texels = atlas_texels(grid, &ed.prep, slot, &bricks, arr);
                let tex = encode_mapped_weighted(
                    dims_t,
                    &texels,
                    map,
                    Some(&iw),
                    &popts,
                    &slot.name,
                    &mut stats,
                )?;
                stats.textures_scaled += map.scale.iter().any(|&s| s != 1.0) as u64;
                stats.textures_biased += map.bias.iter().any(|&b| b != 0.0) as u64;
                bytes += tex.data.len() as u64;
                texs.push((
                    ManifestTexture {
                        file: None,
                        constant: None,
                        slot: slot.clone(),
                        format: st.name().into(),
                        size: dims_t,
                        scale: map.scale,
                        bias: map.bias,
                        transfer: map.transfer.name().into(),
                        far: None,
                    },
                    tex,
                ));
            }
            let g = groups.len();
            for (j, &b) in bricks.iter().enumerate() {
                entries[b] = Some(BrickEntry {
                    encoding: enc.name().into(),
                    group: Some(g),
                    atlas: Some(slot_origin(j, arr, size)),
                    constant: None,
                });
            }
            groups.push(BrickGroup {
                encoding: enc.name().into(),
                coeffs_per_probe: enc.coeffs_per_probe(),
                color_space: color_space_name(enc).into(),
                storage: st.name().into(),
                mono_chroma: ed.prep.chroma,
                atlas_bricks: arr,
                textures: Vec::new(),
            });
            textures.push(texs);
            total_bytes += bytes;
            choices.push(BrickChoice {
                encoding: enc.name().into(),
                storage: st.name().into(),
                bricks: bricks.len(),
                bytes,
                worst: worst_of(&bricks),
            });
        }
        Ok(BrickPack {
            manifest: BrickManifest {
                size,
                grid: grid.bricks,
                groups,
                bricks: entries.into_iter().flatten().collect(),
                budget: budget.clone(),
                choices,
                constant_bricks,
                empty_bricks: empty,
                upgrades,
                bytes_per_probe: total_bytes as f64 / probes as f64,
                per_volume_bytes_per_probe: per_volume_bytes,
            },
            textures,
            stats,
            filled: self.filled,
        })
    }
}
