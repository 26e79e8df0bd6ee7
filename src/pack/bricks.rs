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

mod allocate;
mod assemble;
mod read;

use super::between::{point_errors, raw_texels, sample_points, FilterSet, FilterTexture, Point};
use super::prepare::{prepare, Prepared};
use super::records::ManifestTexture;
use super::{encode_mapped_weighted, slot_map, PackOptions, PackStats, Storage};
use crate::budget::{dilate_invalid, Budget};
use crate::codec::RangeMap;
use crate::encoding::{ColorSpace, Converter, Encoding};
use crate::error::{Error, Result};
use crate::metrics::{compare_probes, DirectionSet, ProbeError};
use crate::texture::Texture;
use allocate::allocate;

pub use allocate::worst_of_copies;
pub use read::{check, compare_parts, read_bricks, volume_error, BrickVolume, Part};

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

pub use super::records::{BrickChoice, BrickEntry, BrickGroup, BrickManifest};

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
    /// Per probe, the BC6H importance over the whole volume (`codec::weighted`), so a
    /// brick encodes to the same bytes alone and in its atlas.
    importance: Vec<f32>,
}

/// The importance of each texel of an atlas holding `bricks` (as [`atlas_texels`]).
pub(crate) fn atlas_importance(
    grid: &BrickGrid,
    importance: &[f32],
    bricks: &[usize],
    arr: [u32; 3],
) -> Vec<f32> {
    let s = grid.size as usize;
    let [ax, ay, az] = arr.map(|v| v as usize);
    let (w, h, d) = (ax * s, ay * s, az * s);
    let mut out = Vec::with_capacity(w * h * d);
    for z in 0..d {
        for y in 0..h {
            for x in 0..w {
                let j = x / s + ax * (y / s + ay * (z / s));
                let b = bricks[if j < bricks.len() { j } else { 0 }];
                let l = [x % s, y % s, z % s].map(|v| v as u32);
                out.push(importance[grid.probe_at(b, l)]);
            }
        }
    }
    out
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
    /// The input with invalid probes filled by dilation.
    dilated: Vec<f32>,
    /// Invalid probes filled.
    filled: usize,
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
        let iw = atlas_importance(&self.grid, &ed.importance, bricks, arr);
        for (slot, map) in ed.prep.slots.iter().zip(maps) {
            let texels = atlas_texels(&self.grid, &ed.prep, slot, bricks, arr);
            let tex = encode_mapped_weighted(
                dims,
                &texels,
                map,
                Some(&iw),
                &opts,
                &slot.name,
                &mut stats,
            )?;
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
    let search = Search::new(
        grid, input_enc, input, valid, budget, candidates, opts, directions,
    )?;
    let table = search.measure(progress)?;
    let brick_bytes: Vec<f64> = search
        .cands
        .iter()
        .map(|c| c.bytes * f64::from(size).powi(3))
        .collect();
    let alloc = allocate(&grid, valid, budget, &table, &brick_bytes)?;
    search.assemble(budget, &table, &alloc, per_volume_bytes)
}

impl<'a> Search<'a> {
    /// The search's first phase: the input's invalid probes filled by dilation, each
    /// candidate encoding converted and prepared once, the value mapping of every
    /// texture slot fixed over the whole volume per storage, the candidates (a constant
    /// per encoding, then each storage) ordered by bytes per probe, then values fetched
    /// per lookup, and, with a limit between probes, the sample points of each brick.
    #[allow(clippy::too_many_arguments)]
    fn new(
        grid: BrickGrid,
        input_enc: &'a Encoding,
        input: &'a [f32],
        valid: Option<&'a [bool]>,
        budget: &Budget,
        candidates: &[(Encoding, Storage)],
        opts: &PackOptions,
        directions: usize,
    ) -> Result<Search<'a>> {
        let (dims, size) = (grid.dims, grid.size);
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
                    let importance =
                        crate::codec::weighted::importance(&prep.stored, prep.stored_cpp);
                    encs.push(EncData {
                        conv,
                        prep,
                        fetches,
                        maps: Vec::new(),
                        importance,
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
        Ok(Search {
            grid,
            input_enc,
            input,
            dilated,
            filled,
            valid,
            set: DirectionSet::fibonacci(directions),
            encs,
            cands,
            opts: *opts,
            dims,
            points,
            by_brick,
        })
    }

    /// The second phase: every candidate measured on every brick (one atlas per
    /// candidate), `table[c][b]`, a step of a `"candidates"` phase each.
    fn measure(&self, progress: crate::progress::Progress<'_>) -> Result<Vec<Vec<Trial>>> {
        let all: Vec<usize> = (0..self.grid.count()).collect();
        let phase = crate::progress::Phase::begin(progress, "candidates", self.cands.len());
        self.cands
            .iter()
            .map(|&c| {
                let t = self.trial(c, &all);
                let enc = self.encs[c.enc].prep.encoding.name();
                phase.step(
                    1,
                    &format!("{enc} {}", c.storage.map_or("constant", |s| s.name())),
                );
                t
            })
            .collect()
    }
}

fn color_space_name(enc: &Encoding) -> &'static str {
    match enc.space() {
        ColorSpace::Rgb => "rgb",
        ColorSpace::YCoCg => "ycocg",
    }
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
