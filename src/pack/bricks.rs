//! Per-brick budgeted packing (`probepack pack --budget … --per-brick [S]`,
//! `formats/manifest.md`, "Bricks").
//!
//! The volume is cut into bricks of S × S × S probes covering S − 1 cells per axis;
//! neighbouring bricks share their boundary probes (each stores its own copy), as
//! Unity's Adaptive Probe Volumes do. A lookup then reads one brick, in one encoding,
//! and hardware trilinear filtering inside the brick's atlas slot is exactly the
//! trilinear blend of its probes. Each brick gets the cheapest candidate (encoding ×
//! storage; bytes per probe, then values fetched per lookup, then candidate order) that meets the budget on every probe it
//! stores; the cheapest candidates are *constant*: a brick whose probes are one
//! function to within the budget is stored as one coefficient vector in the manifest,
//! with no texture at all. Bricks without a valid probe are constant.
//!
//! Bricks of one (encoding, storage) share one 3D atlas per texture of the encoding's
//! layout (`pack::layout`). S is a multiple of 4, so a brick's slot covers whole 4 × 4
//! blocks of every slice; block encoders code every block on its own, and the value
//! mapping of an atlas texture is fixed from the whole volume before the search: a
//! brick encodes to the same bytes alone (during the search) and in its atlas, so the
//! error the search measured is the error of the written files. `validate` measures it
//! again from the files.
//!
//! Budget over the volume: each brick meets it on its own probes; the volume-wide
//! statistics (over each probe's owner copy, see [`BrickGrid::owner`]) are then checked,
//! and while they fail the brick with the worst value of a failing metric moves to its
//! next costlier candidate that lowers that value.

use super::between::{
    point_errors, raw_texels, sample_points, BetweenError, FilterSet, FilterTexture, Point,
};
use super::manifest::{ManifestTexture, PackError};
use super::pipeline::{prepare, Prepared};
use super::{encode_mapped, slot_map, PackOptions, PackStats, Storage};
use crate::budget::{dilate_invalid, Budget, Limit};
use crate::codec::RangeMap;
use crate::encoding::{ColorSpace, Converter, Encoding};
use crate::error::{Error, Result};
use crate::metrics::{
    compare_probes, summarize, DirectionSet, ProbeError, Site, Statistic, Summary,
};
use crate::texture::Texture;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Probes per brick side when `--per-brick` is given without a value (4 × 4 × 4 probes,
/// 3 cells per axis, as Unity APV).
pub const DEFAULT_BRICK: u32 = 4;

/// Largest accepted brick side.
pub const MAX_BRICK: u32 = 64;

/// The bricks of a volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BrickGrid {
    /// Probes along x, y, z.
    pub dims: [u32; 3],
    /// Probes per brick side (S).
    pub size: u32,
    /// Bricks along x, y, z: `max(1, ⌈(dims − 1)/(S − 1)⌉)`.
    pub bricks: [u32; 3],
}

impl BrickGrid {
    /// The bricks of `dims` with side `size`. Errors unless `size` is a multiple of 4 in
    /// `4..=MAX_BRICK` (whole texture blocks per brick).
    pub fn new(dims: [u32; 3], size: u32) -> Result<BrickGrid> {
        if size < 4 || !size.is_multiple_of(4) || size > MAX_BRICK {
            return Err(Error::input(
                "<argument --per-brick>",
                "",
                format!("a brick side that is a multiple of 4 in 4..={MAX_BRICK}"),
                size.to_string(),
            ));
        }
        if dims.contains(&0) {
            return Err(Error::input(
                "<volume>",
                "dims",
                "at least one probe per axis",
                format!("{dims:?}"),
            ));
        }
        let bricks = dims.map(|d| (d.saturating_sub(1)).div_ceil(size - 1).max(1));
        Ok(BrickGrid { dims, size, bricks })
    }

    /// Number of bricks.
    pub fn count(&self) -> usize {
        self.bricks.iter().map(|&b| b as usize).product()
    }

    /// Brick coordinates of brick `b` (x fastest).
    pub fn coords(&self, b: usize) -> [u32; 3] {
        let [bx, by, _] = self.bricks.map(|v| v as usize);
        [b % bx, (b / bx) % by, b / (bx * by)].map(|v| v as u32)
    }

    /// First probe (x, y, z) of brick `b`: `coords · (S − 1)`.
    pub fn origin(&self, b: usize) -> [u32; 3] {
        self.coords(b).map(|c| c * (self.size - 1))
    }

    /// The probe at local position `l` (each in `0..S`) of brick `b`; positions past the
    /// volume's last probe repeat it (a shader never samples them).
    pub fn probe_at(&self, b: usize, l: [u32; 3]) -> usize {
        let o = self.origin(b);
        let c: [usize; 3] = [0, 1, 2].map(|a| (o[a] + l[a]).min(self.dims[a] - 1) as usize);
        let [nx, ny, _] = self.dims.map(|v| v as usize);
        c[0] + nx * (c[1] + ny * c[2])
    }

    /// The probes brick `b` stores that lie in the volume, as (local texel index
    /// `lx + S(ly + S lz)`, probe index), in texel order.
    pub fn extent(&self, b: usize) -> Vec<(usize, usize)> {
        let o = self.origin(b);
        let s = self.size;
        let mut v = Vec::new();
        for lz in 0..s {
            for ly in 0..s {
                for lx in 0..s {
                    let l = [lx, ly, lz];
                    if (0..3).all(|a| o[a] + l[a] < self.dims[a]) {
                        let t = (lx + s * (ly + s * lz)) as usize;
                        v.push((t, self.probe_at(b, l)));
                    }
                }
            }
        }
        v
    }

    /// Index of probe `p` in [`BrickGrid::extent`] of brick `b`, if `b` stores it.
    pub fn extent_pos(&self, b: usize, p: usize) -> Option<usize> {
        let [nx, ny, _] = self.dims.map(|v| v as usize);
        let c = [p % nx, (p / nx) % ny, p / (nx * ny)];
        let o = self.origin(b).map(|v| v as usize);
        let s = self.size as usize;
        let ex: [usize; 3] = [0, 1, 2].map(|a| s.min(self.dims[a] as usize - o[a]));
        let l: [usize; 3] = [0, 1, 2].map(|a| c[a].wrapping_sub(o[a]));
        (0..3)
            .all(|a| l[a] < ex[a])
            .then(|| l[0] + ex[0] * (l[1] + ex[1] * l[2]))
    }

    /// The brick whose cells include cell `c` (its lowest corner probe): per axis
    /// `min(⌊c/(S − 1)⌋, bricks − 1)`; a lookup inside the cell reads that brick.
    pub fn cell_brick(&self, c: [u32; 3]) -> usize {
        let b: [usize; 3] =
            [0, 1, 2].map(|a| (c[a] / (self.size - 1)).min(self.bricks[a] - 1) as usize);
        let [bx, by, _] = self.bricks.map(|v| v as usize);
        b[0] + bx * (b[1] + by * b[2])
    }

    /// The brick a lookup at probe `p`'s position reads: per axis
    /// `min(⌊c/(S − 1)⌋, bricks − 1)`, the brick whose cells start at or before it.
    pub fn owner(&self, p: usize) -> usize {
        let [nx, ny, _] = self.dims.map(|v| v as usize);
        let c = [p % nx, (p / nx) % ny, p / (nx * ny)];
        let b: [usize; 3] =
            [0, 1, 2].map(|a| (c[a] / (self.size as usize - 1)).min(self.bricks[a] as usize - 1));
        let [bx, by, _] = self.bricks.map(|v| v as usize);
        b[0] + bx * (b[1] + by * b[2])
    }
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

/// One candidate of the per-brick search.
#[derive(Debug, Clone, Copy)]
struct Cand {
    enc: usize,
    /// `None` = constant.
    storage: Option<Storage>,
    bytes: f64,
    /// Lookup cost: values fetched per lookup (deterministic, unlike a timing).
    fetches: usize,
}

/// An encoding of the search: converter from the input and the prepared volume.
struct EncData {
    conv: Converter,
    prep: Prepared,
    /// Values fetched per lookup.
    fetches: usize,
    /// Per storage, the value mapping of each texture slot over the whole volume.
    maps: Vec<(Storage, Vec<RangeMap>)>,
}

/// The texel values of one slot of an atlas holding `bricks` (slot j at
/// [`slot_origin`]), taken from the prepared stored values.
fn atlas_texels(
    grid: &BrickGrid,
    prep: &Prepared,
    slot: &super::TextureSlot,
    bricks: &[usize],
    arr: [u32; 3],
) -> Vec<[f32; 3]> {
    let s = grid.size as usize;
    let [ax, ay, az] = arr.map(|v| v as usize);
    let (w, h, d) = (ax * s, ay * s, az * s);
    let cpp = prep.stored_cpp;
    let mut out = Vec::with_capacity(w * h * d);
    for z in 0..d {
        for y in 0..h {
            for x in 0..w {
                let j = x / s + ax * (y / s + ay * (z / s));
                // unused slots repeat the first brick (any in-range value would do)
                let b = bricks[if j < bricks.len() { j } else { 0 }];
                let l = [x % s, y % s, z % s].map(|v| v as u32);
                let p = grid.probe_at(b, l);
                out.push(
                    slot.channels
                        .map(|c| c.map_or(0.0, |i| prep.stored[p * cpp + i])),
                );
            }
        }
    }
    out
}

/// Texel offset of atlas slot `j` in an atlas of `arr` bricks.
fn slot_origin(j: usize, arr: [u32; 3], size: u32) -> [u32; 3] {
    let [ax, ay, _] = arr.map(|v| v as usize);
    [j % ax, (j / ax) % ay, j / (ax * ay)].map(|v| v as u32 * size)
}

/// A roughly cubic arrangement for `n` brick slots.
fn arrangement(n: usize) -> [u32; 3] {
    let ax = ((n as f64).cbrt().ceil() as usize).max(1);
    let ay = (((n.div_ceil(ax)) as f64).sqrt().ceil() as usize).max(1);
    let az = n.div_ceil(ax * ay).max(1);
    [ax as u32, ay as u32, az as u32]
}

struct Search<'a> {
    grid: BrickGrid,
    input_enc: &'a Encoding,
    input: &'a [f32],
    dilated: Vec<f32>,
    valid: Option<&'a [bool]>,
    set: DirectionSet,
    encs: Vec<EncData>,
    cands: Vec<Cand>,
    opts: PackOptions,
    /// Dims of the volume.
    dims: [u32; 3],
    /// Sample points between probes, and per brick the points inside it; empty when
    /// no limit is measured between probes (the trials then skip them).
    points: Vec<Point>,
    by_brick: Vec<Vec<usize>>,
}

/// What one candidate gives for one brick: the errors of its extent's probe copies,
/// and of the sample points between probes inside it.
struct Trial {
    errors: Vec<Option<ProbeError>>,
    between: Vec<ProbeError>,
}

impl Search<'_> {
    fn maps(&self, e: usize, st: Storage) -> &[RangeMap] {
        &self.encs[e]
            .maps
            .iter()
            .find(|(s, _)| *s == st)
            .expect("maps are built for every candidate storage")
            .1
    }

    /// The constant of brick `b` in encoding `e`: the mean of the brick's valid probes
    /// (all of them if none is valid), converted.
    fn constant(&self, e: usize, b: usize) -> Vec<f32> {
        let icpp = self.input_enc.coeffs_per_probe();
        let ext = self.grid.extent(b);
        let ok: Vec<usize> = ext
            .iter()
            .map(|&(_, p)| p)
            .filter(|&p| self.valid.is_none_or(|v| v[p]))
            .collect();
        let use_: Vec<usize> = if ok.is_empty() {
            ext.iter().map(|&(_, p)| p).collect()
        } else {
            ok
        };
        let mut mean = vec![0.0f64; icpp];
        for &p in &use_ {
            for (m, v) in mean.iter_mut().zip(&self.dilated[p * icpp..(p + 1) * icpp]) {
                *m += f64::from(*v);
            }
        }
        mean.iter_mut().for_each(|m| *m /= use_.len() as f64);
        let enc = &self.encs[e].prep.encoding;
        let mut out = vec![0.0f64; enc.coeffs_per_probe()];
        self.encs[e].conv.apply(&mean, &mut out);
        out.iter().map(|&v| v as f32).collect()
    }

    /// Decodes candidate `c` for `bricks` (side by side in one atlas, slot j at x = jS):
    /// per brick the coefficients of each probe of its extent (texel order), and the
    /// atlas as the sampler sees it (`None` for constant bricks).
    #[allow(clippy::type_complexity)]
    fn decode(&self, c: Cand, bricks: &[usize]) -> Result<(Vec<Vec<Vec<f32>>>, Option<FilterSet>)> {
        let ed = &self.encs[c.enc];
        let Some(st) = c.storage else {
            return Ok((
                bricks
                    .iter()
                    .map(|&b| {
                        let k = self.constant(c.enc, b);
                        vec![k; self.grid.extent(b).len()]
                    })
                    .collect(),
                None,
            ));
        };
        let arr = [bricks.len() as u32, 1, 1];
        let s = self.grid.size;
        let dims = arr.map(|a| a * s);
        let opts = PackOptions {
            storage: st,
            ..self.opts
        };
        let maps = self.maps(c.enc, st);
        let mut stats = PackStats::default();
        let mut textures = Vec::new();
        for (slot, map) in ed.prep.slots.iter().zip(maps) {
            let texels = atlas_texels(&self.grid, &ed.prep, slot, bricks, arr);
            let tex = encode_mapped(dims, &texels, map, &opts, &slot.name, &mut stats)?;
            textures.push(FilterTexture {
                slot: slot.clone(),
                size: dims,
                raw: Some(raw_texels(&tex)?),
                constant: None,
                map: *map,
            });
        }
        let fs = FilterSet {
            encoding: ed.prep.encoding.clone(),
            stored_cpp: ed.prep.stored_cpp,
            chroma: ed.prep.chroma,
            textures,
        };
        let copies = bricks
            .iter()
            .enumerate()
            .map(|(j, &b)| {
                let o = slot_origin(j, arr, s);
                self.grid
                    .extent(b)
                    .iter()
                    .map(|&(t, _)| {
                        let t = t as u32;
                        let l = [t % s, (t / s) % s, t / (s * s)];
                        let at = [0, 1, 2].map(|a| o[a] + l[a]);
                        fs.coeffs_at(at, [0.0; 3])
                            .into_iter()
                            .map(|v| v as f32)
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Ok((copies, Some(fs)))
    }

    /// Decodes and measures candidate `c` for `bricks`.
    fn trial(&self, c: Cand, bricks: &[usize]) -> Result<Vec<Trial>> {
        let (decoded, fs) = self.decode(c, bricks)?;
        let enc = &self.encs[c.enc].prep.encoding;
        let icpp = self.input_enc.coeffs_per_probe();
        let mut reference = Vec::new();
        let mut test = Vec::new();
        let mut valid = Vec::new();
        for (&b, dec) in bricks.iter().zip(&decoded) {
            for (&(_, p), d) in self.grid.extent(b).iter().zip(dec) {
                reference.extend_from_slice(&self.input[p * icpp..(p + 1) * icpp]);
                test.extend_from_slice(d);
                valid.push(self.valid.is_none_or(|v| v[p]));
            }
        }
        let errs = compare_probes(
            &self.set,
            self.input_enc,
            &reference,
            enc,
            &test,
            Some(&valid),
        );
        // Between probes: each point read from its brick's atlas slot (or constant).
        let mut between: Vec<Vec<ProbeError>> = vec![Vec::new(); bricks.len()];
        if !self.points.is_empty() {
            let mut pts: Vec<(usize, usize)> = Vec::new(); // (brick position j, point)
            for (j, &b) in bricks.iter().enumerate() {
                pts.extend(self.by_brick[b].iter().map(|&i| (j, i)));
            }
            let sub: Vec<Point> = pts.iter().map(|&(_, i)| self.points[i]).collect();
            let consts: Vec<Option<Vec<f64>>> = bricks
                .iter()
                .map(|&b| {
                    fs.is_none()
                        .then(|| self.constant(c.enc, b).into_iter().map(f64::from).collect())
                })
                .collect();
            let s = self.grid.size;
            let errs = point_errors(
                &self.set,
                self.input_enc,
                self.input,
                self.dims,
                &sub,
                std::slice::from_ref(enc),
                &|k| {
                    let (j, i) = pts[k];
                    if let Some(kc) = &consts[j] {
                        return (0, kc.clone());
                    }
                    let p = self.points[i];
                    let o = self.grid.origin(bricks[j]);
                    let so = slot_origin(j, [bricks.len() as u32, 1, 1], s);
                    let at = [0, 1, 2].map(|a| so[a] + p.cell[a] - o[a]);
                    let fs = fs.as_ref().expect("a textured candidate has an atlas");
                    (0, fs.coeffs_at(at, p.f))
                },
            );
            for (&(j, _), e) in pts.iter().zip(errs) {
                between[j].push(e[2]);
            }
        }
        let mut at = 0;
        Ok(decoded
            .into_iter()
            .zip(between)
            .map(|(coeffs, between)| {
                let n = coeffs.len();
                at += n;
                Trial {
                    errors: errs[at - n..at].to_vec(),
                    between,
                }
            })
            .collect())
    }
}

fn brick_summary(errors: &[Option<ProbeError>]) -> Option<Summary> {
    errors
        .iter()
        .any(Option::is_some)
        .then(|| summarize(errors))
}

/// The result of [`pack_bricks`]: what to write.
pub struct BrickPack {
    /// The manifest section (without texture file names filled in until written).
    pub manifest: BrickManifest,
    /// Per group, its textures in slot order.
    pub textures: Vec<Vec<(ManifestTexture, Texture)>>,
    /// What packing clamped.
    pub stats: PackStats,
    /// Invalid probes filled before fitting.
    pub filled: usize,
}

/// Chooses, per brick of side `size`, the cheapest of `candidates` that meets `budget`
/// (constant bricks first), and encodes the atlases. `input` is probe-major in
/// `input_enc`; `valid` flags probes to measure (invalid ones are filled by dilation
/// and not measured). `per_volume_bytes` is recorded for comparison. `progress` gets a
/// `"candidates"` phase: one step per candidate measured on every brick, named by it.
#[allow(clippy::too_many_arguments)]
pub fn pack_bricks(
    input_enc: &Encoding,
    input: &[f32],
    dims: [u32; 3],
    valid: Option<&[bool]>,
    size: u32,
    budget: &Budget,
    candidates: &[(Encoding, Storage)],
    opts: &PackOptions,
    directions: usize,
    per_volume_bytes: Option<f64>,
    progress: crate::progress::Progress<'_>,
) -> Result<BrickPack> {
    let grid = BrickGrid::new(dims, size)?;
    let icpp = input_enc.coeffs_per_probe();
    let probes = input.len() / icpp;
    let mut dilated = input.to_vec();
    let filled = valid.map_or(0, |v| dilate_invalid(dims, icpp, &mut dilated, v));
    let mut encs: Vec<EncData> = Vec::new();
    let mut cands = Vec::new();
    for (enc, st) in candidates {
        let e = match encs
            .iter()
            .position(|d| d.prep.encoding.name() == enc.name())
        {
            Some(e) => e,
            None => {
                let conv = Converter::new(input_enc, enc);
                let mut c = vec![0.0f32; probes * enc.coeffs_per_probe()];
                conv.apply_par(&dilated, &mut c, &|_| {});
                let prep = prepare(enc, &c, dims, None);
                let fetches = enc.fetches_per_lookup();
                let cpp = enc.coeffs_per_probe() as f64;
                encs.push(EncData {
                    conv,
                    prep,
                    fetches,
                    maps: Vec::new(),
                });
                let e = encs.len() - 1;
                // A constant brick stores its coefficients once.
                cands.push(Cand {
                    enc: e,
                    storage: None,
                    bytes: 4.0 * cpp / f64::from(size).powi(3),
                    fetches,
                });
                e
            }
        };
        if !encs[e].maps.iter().any(|(s, _)| s == st) {
            let prep = &encs[e].prep;
            let maps = prep
                .slots
                .iter()
                .map(|slot| {
                    let texels: Vec<[f32; 3]> = prep
                        .stored
                        .chunks_exact(prep.stored_cpp)
                        .map(|p| slot.channels.map(|c| c.map_or(0.0, |i| p[i])))
                        .collect();
                    slot_map(
                        &PackOptions {
                            storage: *st,
                            ..*opts
                        },
                        &texels,
                    )
                })
                .collect::<Result<Vec<_>>>()?;
            encs[e].maps.push((*st, maps));
            cands.push(Cand {
                enc: e,
                storage: Some(*st),
                bytes: encs[e].prep.slots.len() as f64 * st.bytes_per_texel(),
                fetches: encs[e].fetches,
            });
        }
    }
    cands.sort_by(|a, b| a.bytes.total_cmp(&b.bytes).then(a.fetches.cmp(&b.fetches)));
    let (points, by_brick) = if budget.has_between() {
        let (points, _) = sample_points(dims, valid);
        let mut by = vec![Vec::new(); grid.count()];
        for (i, p) in points.iter().enumerate() {
            by[grid.cell_brick(p.cell)].push(i);
        }
        (points, by)
    } else {
        (Vec::new(), vec![Vec::new(); grid.count()])
    };
    let search = Search {
        grid,
        input_enc,
        input,
        dilated,
        valid,
        set: DirectionSet::fibonacci(directions),
        encs,
        cands,
        opts: *opts,
        dims,
        points,
        by_brick,
    };
    let nb = grid.count();
    let all: Vec<usize> = (0..nb).collect();
    // Every candidate measured on every brick (one atlas per candidate), a step each.
    let phase = crate::progress::Phase::begin(progress, "candidates", search.cands.len());
    let table: Vec<Vec<Trial>> = search
        .cands
        .iter()
        .map(|&c| {
            let t = search.trial(c, &all);
            let enc = search.encs[c.enc].prep.encoding.name();
            phase.step(
                1,
                &format!("{enc} {}", c.storage.map_or("constant", |s| s.name())),
            );
            t
        })
        .collect::<Result<_>>()?;
    drop(phase);
    let brick_bytes: Vec<f64> = search
        .cands
        .iter()
        .map(|c| c.bytes * f64::from(size).powi(3))
        .collect();
    let alloc = allocate(&grid, valid, budget, &table, &brick_bytes)?;
    let (choice, upgrades, empty) = (alloc.choice, alloc.moves, alloc.empty);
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
    for (ci, c) in search.cands.iter().enumerate() {
        let bricks: Vec<usize> = (0..nb).filter(|&b| choice[b] == ci).collect();
        if bricks.is_empty() {
            continue;
        }
        let ed = &search.encs[c.enc];
        let enc = &ed.prep.encoding;
        let Some(st) = c.storage else {
            let mut bytes = 0u64;
            for &b in &bricks {
                let k = search.constant(c.enc, b);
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
        for (slot, map) in ed.prep.slots.iter().zip(search.maps(c.enc, st)) {
            let texels = atlas_texels(&grid, &ed.prep, slot, &bricks, arr);
            let tex = encode_mapped(dims_t, &texels, map, &popts, &slot.name, &mut stats)?;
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
        filled,
    })
}

/// The value of `l`'s statistic over trial `t`'s own samples (its probe copies, or its
/// points between probes); `None` when it has none there.
fn brick_value(l: &Limit, t: &Trial) -> Option<f64> {
    match l.at {
        Site::Probes => brick_summary(&t.errors).map(|s| Budget::measured(l, &s)),
        Site::Between => {
            (!t.between.is_empty()).then(|| Budget::measured(l, &Summary::of(&t.between)))
        }
    }
}

/// Every limit of `b` holds on trial `t`'s own samples (a site without samples holds).
fn brick_meets(b: &Budget, t: &Trial) -> bool {
    b.limits
        .iter()
        .all(|l| brick_value(l, t).is_none_or(|v| v <= l.value))
}

/// Fieldwise maximum of two probe errors (the worst copy, metric by metric).
pub fn worst_of_copies(a: ProbeError, b: ProbeError) -> ProbeError {
    ProbeError {
        rmse: a.rmse.max(b.rmse),
        rel_rmse: a.rel_rmse.max(b.rel_rmse),
        max_abs: a.max_abs.max(b.max_abs),
        smape: a.smape.max(b.smape),
        rmsle: a.rmsle.max(b.rmsle),
        negative_fraction: a.negative_fraction.max(b.negative_fraction),
    }
}

/// Weight of the hinge term (the summed excess over a p95 limit) beside the count of
/// samples over it: a tie-breaker, so moves that lower errors still over the limit
/// (e.g. one copy of a probe whose other copy is over too) are not worth nothing.
const HINGE_WEIGHT: f64 = 0.01;

/// Smallest byte difference a move is divided by (a move to a candidate of equal size
/// that helps is nearly free, not infinitely good).
const BYTE_EPS: f64 = 1e-3;

/// The result of [`allocate`].
struct Allocation {
    /// Candidate per brick.
    choice: Vec<usize>,
    /// Moves to a costlier candidate.
    moves: usize,
    /// Bricks without a valid probe.
    empty: usize,
}

/// Allocates the volume's budget over the bricks (`table[c][b]`: candidate `c`
/// measured on brick `b`; `bytes[c]` its bytes per brick; candidates cheapest first).
///
/// A limit on the maximum holds over the volume exactly when it holds on every brick,
/// so it is, with every `brick-` cap, a constraint on each brick's own samples.
/// Every brick starts at its cheapest candidate meeting those. While a mean or p95
/// limit fails over the volume (probes: each probe's worst stored copy; between:
/// every point, read from its brick), the move of one brick to a costlier candidate
/// with the largest gain per byte is made; the gain of a move is, summed over the
/// failing limits, the part of the limit's excess it removes (mean: the summed metric
/// above `n·limit`; p95: the samples above the limit beyond the 5% allowed, plus
/// [`HINGE_WEIGHT`] times its share of their summed excess). Moves only go to costlier
/// candidates, so the loop ends; ties go to the lower brick, then the cheaper
/// candidate (deterministic).
fn allocate(
    grid: &BrickGrid,
    valid: Option<&[bool]>,
    budget: &Budget,
    table: &[Vec<Trial>],
    bytes: &[f64],
) -> Result<Allocation> {
    let nb = grid.count();
    let nc = table.len();
    let probes: usize = grid.dims.iter().map(|&d| d as usize).product();
    let ok = |p: usize| valid.is_none_or(|v| v[p]);
    let hard = Budget {
        limits: budget
            .limits
            .iter()
            .filter(|l| l.stat == Statistic::Max || l.per_brick)
            .cloned()
            .collect(),
    };
    let soft: Vec<&Limit> = budget
        .limits
        .iter()
        .filter(|l| l.stat != Statistic::Max && !l.per_brick)
        .collect();
    let mut choice = vec![0usize; nb];
    let mut empty = 0;
    for (b, ch) in choice.iter_mut().enumerate() {
        if !grid.extent(b).iter().any(|&(_, p)| ok(p)) {
            empty += 1;
            continue;
        }
        *ch = (0..nc)
            .find(|&c| brick_meets(&hard, &table[c][b]))
            .ok_or_else(|| {
                Error::input(
                    "<argument --budget>",
                    format!(
                        "brick {:?} (probes from {:?})",
                        grid.coords(b),
                        grid.origin(b)
                    ),
                    format!(
                        "a budget some candidate meets on this brick ({nc} candidates tried; maxima and --brick-cap hold per brick)"
                    ),
                    "every candidate over it",
                )
            })?;
    }
    // Every stored copy of each valid probe: (brick, position in its extent).
    let mut copies: Vec<Vec<(usize, usize)>> = vec![Vec::new(); probes];
    for b in 0..nb {
        for (pos, &(_, p)) in grid.extent(b).iter().enumerate() {
            if ok(p) {
                copies[p].push((b, pos));
            }
        }
    }
    let metric_at = |l: &Limit, c: usize, b: usize, pos: usize| -> f64 {
        table[c][b].errors[pos].map_or(f64::NAN, |e| l.metric.of(&e))
    };
    // Per probe: its worst copy under `choice` (all metrics); the points' errors.
    let volume = |choice: &[usize]| -> (Summary, Option<Summary>) {
        let per: Vec<Option<ProbeError>> = copies
            .iter()
            .map(|cs| {
                cs.iter()
                    .filter_map(|&(b, pos)| table[choice[b]][b].errors[pos])
                    .reduce(worst_of_copies)
            })
            .collect();
        let pts: Vec<ProbeError> = (0..nb)
            .flat_map(|b| table[choice[b]][b].between.iter().copied())
            .collect();
        (
            summarize(&per),
            (!pts.is_empty()).then(|| Summary::of(&pts)),
        )
    };
    let mut moves = 0;
    loop {
        let (ps, bs) = volume(&choice);
        let failing: Vec<&Limit> = soft
            .iter()
            .copied()
            .filter(|l| Budget::value(l, &ps, bs.as_ref()).is_none_or(|v| v > l.value))
            .collect();
        if failing.is_empty() {
            return Ok(Allocation {
                choice,
                moves,
                empty,
            });
        }
        // Per failing limit: its excess and summed hinge now.
        struct State {
            excess: f64,
            hinge: f64,
        }
        let states: Vec<State> = failing
            .iter()
            .map(|l| {
                let values: Vec<f64> = match l.at {
                    Site::Probes => copies
                        .iter()
                        .filter(|cs| !cs.is_empty())
                        .map(|cs| {
                            cs.iter()
                                .map(|&(b, pos)| metric_at(l, choice[b], b, pos))
                                .fold(f64::NEG_INFINITY, f64::max)
                        })
                        .collect(),
                    Site::Between => (0..nb)
                        .flat_map(|b| table[choice[b]][b].between.iter().map(|e| l.metric.of(e)))
                        .collect(),
                };
                let n = values.len() as f64;
                let excess = match l.stat {
                    Statistic::Mean => values.iter().sum::<f64>() - n * l.value,
                    _ => {
                        let rank = ((0.95 * n).ceil()).clamp(1.0, n.max(1.0));
                        values.iter().filter(|&&v| v > l.value).count() as f64 - (n - rank)
                    }
                };
                let hinge = values.iter().map(|&v| (v - l.value).max(0.0)).sum();
                State {
                    excess: excess.max(f64::MIN_POSITIVE),
                    hinge,
                }
            })
            .collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for b in 0..nb {
            let cur = choice[b];
            let ext = grid.extent(b);
            // Per failing limit, per extent position: the worst of the probe's other
            // copies (−∞ for none or an invalid probe).
            let others: Vec<Vec<f64>> = failing
                .iter()
                .map(|l| {
                    ext.iter()
                        .map(|&(_, p)| {
                            copies[p]
                                .iter()
                                .filter(|&&(b2, _)| b2 != b)
                                .map(|&(b2, pos2)| metric_at(l, choice[b2], b2, pos2))
                                .fold(f64::NEG_INFINITY, f64::max)
                        })
                        .collect()
                })
                .collect();
            for c in cur + 1..nc {
                if !brick_meets(&hard, &table[c][b]) {
                    continue;
                }
                let mut gain = 0.0;
                for (k, l) in failing.iter().enumerate() {
                    let (mut dsum, mut dcount, mut dhinge) = (0.0, 0.0, 0.0);
                    let mut add = |old: f64, new: f64| {
                        dsum += new - old;
                        dcount +=
                            f64::from(u8::from(new > l.value)) - f64::from(u8::from(old > l.value));
                        dhinge += (new - l.value).max(0.0) - (old - l.value).max(0.0);
                    };
                    match l.at {
                        Site::Probes => {
                            for (pos, &(_, p)) in ext.iter().enumerate() {
                                if !ok(p) {
                                    continue;
                                }
                                let o = others[k][pos];
                                let old = o.max(metric_at(l, cur, b, pos));
                                let new = o.max(metric_at(l, c, b, pos));
                                add(old, new);
                            }
                        }
                        Site::Between => {
                            for (eo, en) in table[cur][b].between.iter().zip(&table[c][b].between) {
                                add(l.metric.of(eo), l.metric.of(en));
                            }
                        }
                    }
                    let st = &states[k];
                    gain += match l.stat {
                        Statistic::Mean => (-dsum).min(st.excess) / st.excess,
                        _ => {
                            (-dcount).min(st.excess) / st.excess
                                + HINGE_WEIGHT * (-dhinge) / st.hinge.max(f64::MIN_POSITIVE)
                        }
                    };
                }
                if gain <= 0.0 {
                    continue;
                }
                let ratio = gain / (bytes[c] - bytes[cur]).max(BYTE_EPS);
                if best.is_none_or(|(r, _, _)| ratio > r) {
                    best = Some((ratio, b, c));
                }
            }
        }
        let Some((_, b, c)) = best else {
            let l = failing[0];
            return Err(Error::input(
                "<argument --budget>",
                l.key(),
                "a budget the bricks can meet over the whole volume",
                format!(
                    "{} after {moves} moves (no move lowers it)",
                    Budget::value(l, &ps, bs.as_ref()).unwrap_or(f64::NAN)
                ),
            ));
        };
        choice[b] = c;
        moves += 1;
    }
}

fn color_space_name(enc: &Encoding) -> &'static str {
    match enc.space() {
        ColorSpace::Rgb => "rgb",
        ColorSpace::YCoCg => "ycocg",
    }
}

/// Probes of one encoding read back from a per-brick volume.
#[derive(Debug, Clone)]
pub struct Part {
    /// The encoding.
    pub encoding: Encoding,
    /// Probe indices, one per stored copy (a boundary probe appears once per brick
    /// storing it).
    pub probes: Vec<usize>,
    /// Their coefficients, probe after probe.
    pub coeffs: Vec<f32>,
}

/// Checks the per-brick section of the manifest at `path` against `dims`.
pub fn check(path: &Path, dims: [u32; 3], b: &BrickManifest) -> Result<()> {
    let grid = BrickGrid::new(dims, b.size).map_err(|_| {
        Error::input(
            path,
            "bricks.size",
            format!("a multiple of 4 in 4..={MAX_BRICK}"),
            b.size.to_string(),
        )
    })?;
    if grid.bricks != b.grid || b.bricks.len() != grid.count() {
        return Err(Error::input(
            path,
            "bricks.grid",
            format!("{:?} bricks ({} entries)", grid.bricks, grid.count()),
            format!("{:?} ({} entries)", b.grid, b.bricks.len()),
        ));
    }
    for (gi, g) in b.groups.iter().enumerate() {
        let enc = Encoding::from_name(&g.encoding)?;
        let scpp = if g.mono_chroma.is_some() {
            enc.coeffs_per_probe() / 3
        } else {
            enc.coeffs_per_probe()
        };
        let size = g.atlas_bricks.map(|a| a.saturating_mul(b.size));
        if g.coeffs_per_probe != enc.coeffs_per_probe() || g.atlas_bricks.contains(&0) {
            return Err(Error::input(
                path,
                format!("bricks.groups[{gi}]"),
                format!(
                    "{} values per probe, a non-empty atlas",
                    enc.coeffs_per_probe()
                ),
                format!("{} values, atlas {:?}", g.coeffs_per_probe, g.atlas_bricks),
            ));
        }
        for (ti, t) in g.textures.iter().enumerate() {
            let at = format!("bricks.groups[{gi}].textures[{ti}]");
            if t.size != size
                || t.slot.channels.iter().flatten().any(|&c| c >= scpp)
                || t.file
                    .as_deref()
                    .is_none_or(|f| Path::new(f).components().count() != 1)
            {
                return Err(Error::input(
                    path,
                    at,
                    format!("a plain file name, size {size:?}, channels below {scpp}"),
                    format!("{:?}, {:?}, {:?}", t.file, t.size, t.slot.channels),
                ));
            }
        }
    }
    let slots_of =
        |g: &BrickGroup| -> u64 { g.atlas_bricks.iter().map(|&a| u64::from(a)).product() };
    for (i, e) in b.bricks.iter().enumerate() {
        let at = format!("bricks.bricks[{i}]");
        let enc = Encoding::from_name(&e.encoding)?;
        let ok = match (e.group, e.atlas, &e.constant) {
            (Some(g), Some(a), None) => b.groups.get(g).is_some_and(|g| {
                g.encoding == e.encoding
                    && (0..3).all(|k| a[k] % b.size == 0 && a[k] / b.size < g.atlas_bricks[k])
                    && slots_of(g) > 0
            }),
            (None, None, Some(k)) => {
                k.len() == enc.coeffs_per_probe() && k.iter().all(|v| v.is_finite())
            }
            _ => false,
        };
        if !ok {
            return Err(Error::input(
                path,
                at,
                "an atlas slot of a group of its encoding, or a finite constant of its encoding",
                format!("{e:?}"),
            ));
        }
    }
    Ok(())
}

/// A per-brick volume read from its files: the grid, the bricks and every atlas as
/// the sampler sees it.
#[derive(Debug, Clone)]
pub struct BrickVolume {
    /// The bricks.
    pub grid: BrickGrid,
    /// Every brick's entry (x fastest).
    pub entries: Vec<BrickEntry>,
    /// Per group, its atlas.
    pub groups: Vec<FilterSet>,
    /// The encodings the bricks use, and per brick the index of its own.
    pub encodings: Vec<Encoding>,
    /// Index into `encodings` per brick.
    pub brick_encoding: Vec<usize>,
}

impl BrickVolume {
    /// What a lookup inside brick `b` at its local texel coordinate `l + f` reads: the
    /// brick's encoding and coefficients (its constant, or its atlas slot filtered).
    /// The encoding is an index into `encodings`.
    pub fn lookup(&self, b: usize, l: [u32; 3], f: [f64; 3]) -> Result<(usize, Vec<f64>)> {
        let e = &self.entries[b];
        let k = self.brick_encoding[b];
        match (e.group, e.atlas, &e.constant) {
            (_, _, Some(c)) => Ok((k, c.iter().map(|&v| f64::from(v)).collect())),
            (Some(g), Some(a), None) => {
                let fs = &self.groups[g];
                let at = [0, 1, 2].map(|k| a[k] + l[k]);
                Ok((k, fs.coeffs_at(at, f)))
            }
            _ => Err(Error::Numeric(format!(
                "brick {b}: neither an atlas slot nor a constant"
            ))),
        }
    }

    /// Every stored copy of every probe (a probe on a brick boundary is stored by each
    /// brick it bounds, and a lookup reads its own brick's copy), grouped by encoding in
    /// order of first use.
    pub fn parts(&self) -> Result<Vec<Part>> {
        let mut parts: Vec<Part> = Vec::new();
        for b in 0..self.grid.count() {
            let s = self.grid.size;
            for &(t, p) in &self.grid.extent(b) {
                let t = t as u32;
                let l = [t % s, (t / s) % s, t / (s * s)];
                let (k, c) = self.lookup(b, l, [0.0; 3])?;
                let enc = &self.encodings[k];
                let coeffs: Vec<f32> = c.iter().map(|&v| v as f32).collect();
                match parts.iter_mut().find(|q| q.encoding.name() == enc.name()) {
                    Some(q) => {
                        q.probes.push(p);
                        q.coeffs.extend_from_slice(&coeffs);
                    }
                    None => parts.push(Part {
                        encoding: enc.clone(),
                        probes: vec![p],
                        coeffs,
                    }),
                }
            }
        }
        Ok(parts)
    }

    /// The error between probes (`pack::between`): each sample point read from the
    /// brick whose cells hold it. `None` without a cell with valid corners.
    pub fn between(
        &self,
        directions: usize,
        input_enc: &Encoding,
        input: &[f32],
        valid: Option<&[bool]>,
    ) -> Result<Option<BetweenError>> {
        let dims = self.grid.dims;
        let (points, stride) = sample_points(dims, valid);
        if points.is_empty() {
            return Ok(None);
        }
        let mut reads = Vec::with_capacity(points.len());
        for p in &points {
            let b = self.grid.cell_brick(p.cell);
            let o = self.grid.origin(b);
            let l = [0, 1, 2].map(|a| p.cell[a] - o[a]);
            reads.push(self.lookup(b, l, p.f)?);
        }
        let set = DirectionSet::fibonacci(directions);
        let errs = point_errors(
            &set,
            input_enc,
            input,
            dims,
            &points,
            &self.encodings,
            &|i| reads[i].clone(),
        );
        Ok(Some(super::between::summarize_points(&errs, stride)))
    }
}

/// Reads a per-brick volume from its files (every atlas decoded).
pub fn read_bricks(path: &Path, dims: [u32; 3], b: &BrickManifest) -> Result<BrickVolume> {
    check(path, dims, b)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let grid = BrickGrid::new(dims, b.size)?;
    let mut groups = Vec::new();
    for g in &b.groups {
        let mut textures = Vec::new();
        for t in &g.textures {
            let tp = dir.join(t.file.as_deref().unwrap_or_default());
            let tex = crate::container::read_texture(&tp)?;
            if [tex.width, tex.height, tex.shape.slices()] != t.size
                || tex.format.name() != Storage::from_name(&t.format)?.format().name()
            {
                return Err(Error::input(
                    &tp,
                    "header",
                    format!("a {} texture of {:?}", t.format, t.size),
                    format!(
                        "{} of {}×{}×{}",
                        tex.format.name(),
                        tex.width,
                        tex.height,
                        tex.shape.slices()
                    ),
                ));
            }
            textures.push(FilterTexture {
                slot: t.slot.clone(),
                size: t.size,
                raw: Some(raw_texels(&tex)?),
                constant: None,
                map: t.map()?,
            });
        }
        let enc = Encoding::from_name(&g.encoding)?;
        let cpp = enc.coeffs_per_probe();
        groups.push(FilterSet {
            stored_cpp: if g.mono_chroma.is_some() {
                cpp / 3
            } else {
                cpp
            },
            chroma: g.mono_chroma,
            encoding: enc,
            textures,
        });
    }
    let mut encodings: Vec<Encoding> = Vec::new();
    let mut brick_encoding = Vec::with_capacity(b.bricks.len());
    for e in &b.bricks {
        let k = match encodings.iter().position(|x| x.name() == e.encoding) {
            Some(k) => k,
            None => {
                encodings.push(Encoding::from_name(&e.encoding)?);
                encodings.len() - 1
            }
        };
        brick_encoding.push(k);
    }
    Ok(BrickVolume {
        grid,
        entries: b.bricks.clone(),
        groups,
        encodings,
        brick_encoding,
    })
}

/// Errors of a per-brick volume read back as `parts`, per probe of the volume (`None`
/// for invalid probes): (conversion, compression, total); a probe stored in several
/// bricks gets the worst of its copies, metric by metric ([`worst_of_copies`]).
pub fn compare_parts(
    set: &DirectionSet,
    input_enc: &Encoding,
    input: &[f32],
    parts: &[Part],
    valid: Option<&[bool]>,
) -> [Vec<Option<ProbeError>>; 3] {
    let icpp = input_enc.coeffs_per_probe();
    let probes = input.len() / icpp;
    let mut out = [vec![None; probes], vec![None; probes], vec![None; probes]];
    for part in parts {
        let reference: Vec<f32> = part
            .probes
            .iter()
            .flat_map(|&p| input[p * icpp..(p + 1) * icpp].iter().copied())
            .collect();
        let v: Option<Vec<bool>> = valid.map(|v| part.probes.iter().map(|&p| v[p]).collect());
        let conv = Converter::new(input_enc, &part.encoding);
        let mut converted = vec![0.0f32; part.probes.len() * part.encoding.coeffs_per_probe()];
        conv.apply_par(&reference, &mut converted, &|_| {});
        let e = &part.encoding;
        let errs = [
            compare_probes(set, input_enc, &reference, e, &converted, v.as_deref()),
            compare_probes(set, e, &converted, e, &part.coeffs, v.as_deref()),
            compare_probes(set, input_enc, &reference, e, &part.coeffs, v.as_deref()),
        ];
        for (k, errs) in errs.into_iter().enumerate() {
            for (&p, err) in part.probes.iter().zip(errs) {
                out[k][p] = match (out[k][p], err) {
                    (Some(a), Some(b)) => Some(worst_of_copies(a, b)),
                    (a, b) => a.or(b),
                };
            }
        }
    }
    out
}

/// [`PackError`] of a per-brick volume `vol` (every copy of each probe, and between
/// probes when `between`: the input is a volume); also the per-probe total.
pub fn volume_error(
    directions: usize,
    input_enc: &Encoding,
    input: &[f32],
    vol: &BrickVolume,
    valid: Option<&[bool]>,
    between: bool,
) -> Result<(PackError, Vec<Option<ProbeError>>)> {
    let set = DirectionSet::fibonacci(directions);
    let parts = vol.parts()?;
    let [conversion, compression, total] = compare_parts(&set, input_enc, input, &parts, valid);
    let between = if between {
        vol.between(directions, input_enc, input, valid)?
    } else {
        None
    };
    Ok((
        PackError {
            directions,
            conversion: summarize(&conversion),
            compression: summarize(&compression),
            total: summarize(&total),
            between,
        },
        total,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_shares_boundaries_and_owns_every_probe_once() {
        let g = BrickGrid::new([10, 4, 1], 4).unwrap();
        // x: 9 cells / 3 = 3 bricks; y: 3 cells = 1 brick; z: one probe → 1 brick.
        assert_eq!(g.bricks, [3, 1, 1]);
        assert_eq!(g.origin(1), [3, 0, 0]);
        // probe 3 is stored by bricks 0 (as its last x) and 1 (its first), owned by 1.
        assert_eq!(g.probe_at(0, [3, 0, 0]), 3);
        assert_eq!(g.probe_at(1, [0, 0, 0]), 3);
        assert_eq!(g.owner(3), 1);
        // the last probe (x = 9) is brick 2's last x; past it, positions repeat it.
        assert_eq!(g.owner(9), 2);
        assert_eq!(g.probe_at(2, [3, 0, 0]), 9);
        assert_eq!(g.probe_at(0, [0, 0, 3]), 0);
        // every probe's owner stores it
        for g in [g, BrickGrid::new([11, 6, 5], 4).unwrap()] {
            let n: usize = g.dims.iter().map(|&d| d as usize).product();
            for p in 0..n {
                let b = g.owner(p);
                let ext = g.extent(b);
                let pos = g.extent_pos(b, p).expect("owner stores it");
                assert_eq!(ext[pos].1, p);
                // and every brick storing p finds it at its position
                for b in 0..g.count() {
                    let want = ext_pos_slow(&g.extent(b), p);
                    assert_eq!(g.extent_pos(b, p), want, "{p} in {b}");
                }
            }
        }
        // a brick sticking out: 11 probes → bricks start 0, 3, 6, 9 (last holds 9, 10)
        let g = BrickGrid::new([11, 1, 1], 4).unwrap();
        assert_eq!(g.bricks, [4, 1, 1]);
        assert_eq!(g.extent(3).len(), 2);
        for bad in [0, 2, 3, 5, 68] {
            assert!(BrickGrid::new([8, 8, 8], bad).is_err(), "{bad}");
        }
    }

    fn ext_pos_slow(ext: &[(usize, usize)], p: usize) -> Option<usize> {
        ext.iter().position(|&(_, q)| q == p)
    }

    #[test]
    fn arrangement_holds_every_slot() {
        for n in 1..200 {
            let a = arrangement(n);
            let cap: u32 = a.iter().product();
            assert!(cap as usize >= n, "{n}");
            // no more than one spare layer
            assert!(
                ((a[0] * a[1]) as usize) * (a[2] as usize - 1) < n,
                "{n} {a:?}"
            );
        }
    }
}
