//! Error between probes (`between`, `formats/between.md`): the volume measured where a
//! renderer reads it, inside the cells, with the texture fetches emulated as the GPU
//! does them.
//!
//! Sample points: every cell (the box between 2 × 2 × 2 neighbouring probes; an axis
//! with one probe has no extent and its fraction is 0) whose corner probes are all
//! valid, at the [`INTERIOR`] fractions of the cell (its centre first). Above
//! [`MAX_POINTS`] points, every k-th such cell is kept (cell order x fastest, then y,
//! then z; k the smallest that brings the count under the cap), so the set depends
//! only on the dims and the validity flags.
//!
//! Emulation of a fetch at cell (i, j, k) + f: the sampler is addressed at texel
//! centres, `uvw = (cell + f + ½)/size`, so hardware trilinear filtering blends the 8
//! texels of the cell's corners with weights `∏ (1 − f) or f`. The blend is of the
//! *stored* texel values (the codec's decoded values, before the value mapping); then
//! the texture's value mapping (`T⁻¹(s)·scale + bias`), the single-chroma expansion
//! and the lookup are applied, as the shader does. Filtering weights are exact here
//! (f64); hardware quantises them (8 fractional bits on common GPUs), which this does
//! not model.
//!
//! Reference at the same point: the trilinear blend of the input probes' coefficients
//! (the lookups are linear, so this is the blend of the probes' functions), in the
//! stored signal. `conversion` compares the blend converted to the stored encoding
//! with the blend of the input; `compression` the emulated fetch with the converted
//! blend; `total` the emulated fetch with the input's blend. For a layout whose value
//! mapping is affine per texture (float storages, BC6H, BC1 without `sqrt`), the
//! emulated fetch is exactly the blend of the decoded probes, so the total error at a
//! point is at most the blend of its corner probes' errors (the RMS error is a norm);
//! a layout storing a nonlinear mapping (BC1 `sqrt`: filtering √ values, then
//! squaring) or a product has no such bound, and this measures what it gives.

use super::records::Manifest;
use super::{PackedTexture, TextureSlot};
use crate::codec::{RangeMap, Storage};
use crate::encoding::{Converter, Encoding};
use crate::error::{Error, Result};
use crate::metrics::{probe_error, summarize, DirectionSet, ProbeError, Sampler};
use std::path::Path;

/// Fractions of a cell where it is sampled: the centre (farthest from the probes),
/// then a tetrahedron of four points halfway between the centre and four corners that
/// share no edge (each face pair of the cell gets two of them).
pub const INTERIOR: [[f64; 3]; 5] = [
    [0.5, 0.5, 0.5],
    [0.25, 0.25, 0.25],
    [0.75, 0.75, 0.25],
    [0.75, 0.25, 0.75],
    [0.25, 0.75, 0.75],
];

/// Largest number of sample points per volume (the probe count of a 32³ volume):
/// keeps the measurement within a few times the cost of the probe-position one.
pub const MAX_POINTS: usize = 1 << 15;

/// One sample point: a cell (its lowest corner probe) and the fraction inside it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Lowest corner probe (x, y, z) of the cell.
    pub cell: [u32; 3],
    /// Fraction inside the cell, each in [0, 1) (0 along an axis with one probe).
    pub f: [f64; 3],
}

/// The sample points of a volume (see the module docs) and the cell stride used.
pub fn sample_points(dims: [u32; 3], valid: Option<&[bool]>) -> (Vec<Point>, usize) {
    if dims.iter().all(|&d| d <= 1) || dims.contains(&0) {
        return (Vec::new(), 1);
    }
    let n = dims.map(|d| d.saturating_sub(1).max(1));
    let mut cells = Vec::new();
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                let c = [x, y, z];
                let ok = corners(dims, c).iter().all(|&p| valid.is_none_or(|v| v[p]));
                if ok {
                    cells.push(c);
                }
            }
        }
    }
    let per = INTERIOR.len();
    let stride = (cells.len() * per).div_ceil(MAX_POINTS).max(1);
    let mut points = Vec::new();
    for c in cells.into_iter().step_by(stride) {
        for f in INTERIOR {
            let f: [f64; 3] = [0, 1, 2].map(|a| if dims[a] > 1 { f[a] } else { 0.0 });
            points.push(Point { cell: c, f });
        }
    }
    (points, stride)
}

/// The 8 corner probes of cell `c` (index `dx + 2(dy + 2dz)`); an axis with one probe
/// repeats its probe.
pub fn corners(dims: [u32; 3], c: [u32; 3]) -> [usize; 8] {
    let [nx, ny, _] = dims.map(|d| d as usize);
    std::array::from_fn(|i| {
        let q: [usize; 3] =
            [0, 1, 2].map(|a| (c[a] + ((i >> a) & 1) as u32).min(dims[a] - 1) as usize);
        q[0] + nx * (q[1] + ny * q[2])
    })
}

/// Trilinear weights of the corners of [`corners`] at fraction `f`.
pub fn weights(f: [f64; 3]) -> [f64; 8] {
    std::array::from_fn(|i| {
        (0..3)
            .map(|a| if (i >> a) & 1 == 1 { f[a] } else { 1.0 - f[a] })
            .product()
    })
}

pub use super::records::BetweenError;

/// One texture as the sampler sees it: the stored (decoded, not yet mapped) texels of
/// a `size` grid, or the constant of a texture that was left out.
#[derive(Debug, Clone)]
pub struct FilterTexture {
    /// Which values its channels hold.
    pub slot: TextureSlot,
    /// Texels along x, y, z.
    pub size: [u32; 3],
    /// Stored texels, x fastest (`None` for a constant).
    pub raw: Option<Vec<[f32; 3]>>,
    /// The mapped value of a constant texture.
    pub constant: Option<[f32; 3]>,
    /// `decoded = T⁻¹(stored)·scale + bias`.
    pub map: RangeMap,
}

/// The textures of one encoding (a volume, or one atlas of a per-brick volume).
#[derive(Debug, Clone)]
pub struct FilterSet {
    /// The encoding the lookup evaluates.
    pub encoding: Encoding,
    /// Values stored per probe (`cpp`, or `cpp / 3` with a single chroma).
    pub stored_cpp: usize,
    /// Single chroma: stored values are scalars, `rgb = scalar · chroma`.
    pub chroma: Option<[f32; 3]>,
    /// The textures.
    pub textures: Vec<FilterTexture>,
}

impl FilterSet {
    /// From textures packed in memory (`dims` texels each).
    pub fn from_packed(
        encoding: &Encoding,
        stored_cpp: usize,
        chroma: Option<[f32; 3]>,
        textures: &[PackedTexture],
        dims: [u32; 3],
    ) -> Result<FilterSet> {
        let textures = textures
            .iter()
            .map(|t| {
                Ok(FilterTexture {
                    slot: t.slot.clone(),
                    size: dims,
                    raw: t.texture.as_ref().map(raw_texels).transpose()?,
                    constant: t.constant,
                    map: t.map,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(FilterSet {
            encoding: encoding.clone(),
            stored_cpp,
            chroma,
            textures,
        })
    }

    /// From the files of a (per-volume) manifest at `path`, already read as `m`.
    pub fn from_manifest(path: &Path, m: &Manifest) -> Result<FilterSet> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let encoding = Encoding::from_name(&m.encoding)?;
        let mut textures = Vec::new();
        // Antipodal pairs: each half is filtered on its own, as the shader's z clamp
        // keeps the GPU's filter inside the half (`pack::antipodal`).
        let antipodal = super::Layout::of_manifest(m, path)? == super::Layout::Antipodal;
        if antipodal {
            for l in super::antipodal::read_lobes(path, m)? {
                textures.push(FilterTexture {
                    slot: l.slot,
                    size: m.dims,
                    raw: l.texture.as_ref().map(raw_texels).transpose()?,
                    constant: l.constant,
                    map: l.map,
                });
            }
        }
        for t in m.textures.iter().filter(|_| !antipodal) {
            let raw = match &t.file {
                Some(f) => {
                    let tp = dir.join(f);
                    let tex = crate::container::read_texture(&tp)?;
                    if [tex.width, tex.height, tex.shape.slices()] != t.size {
                        return Err(Error::input(
                            &tp,
                            "header",
                            format!("a texture of {:?}", t.size),
                            format!("{}×{}×{}", tex.width, tex.height, tex.shape.slices()),
                        ));
                    }
                    Some(raw_texels(&tex)?)
                }
                None => None,
            };
            textures.push(FilterTexture {
                slot: t.slot.clone(),
                size: t.size,
                raw,
                constant: t.constant,
                map: t.map()?,
            });
        }
        let cpp = encoding.coeffs_per_probe();
        Ok(FilterSet {
            stored_cpp: if m.mono_chroma.is_some() {
                cpp / 3
            } else {
                cpp
            },
            chroma: m.mono_chroma,
            encoding,
            textures,
        })
    }

    /// The coefficients (encoding layout, f64) a lookup gets at texel coordinate
    /// `base + f` (`base` the texel of the cell's lowest corner, `f` in [0, 1)): per
    /// texture the trilinear blend of the 8 stored texels `base + {0, 1}³` (an index
    /// past the texture's edge clamps, as clamp-to-edge addressing; its weight is 0
    /// wherever a shader can sample), then the value mapping and the chroma.
    pub fn coeffs_at(&self, base: [u32; 3], f: [f64; 3]) -> Vec<f64> {
        let w = weights(f);
        let mut stored = vec![0.0f64; self.stored_cpp];
        for t in &self.textures {
            let v: [f64; 3] = match (&t.raw, t.constant) {
                (Some(raw), _) => {
                    let [sx, sy, _] = t.size.map(|v| v as usize);
                    let mut acc = [0.0f64; 3];
                    for (i, &wi) in w.iter().enumerate() {
                        if wi == 0.0 {
                            continue;
                        }
                        let q: [usize; 3] = [0, 1, 2]
                            .map(|a| (base[a] + ((i >> a) & 1) as u32).min(t.size[a] - 1) as usize);
                        let s = raw[q[0] + sx * (q[1] + sy * q[2])];
                        for c in 0..3 {
                            acc[c] += wi * f64::from(s[c]);
                        }
                    }
                    // The filtered value leaves the sampler as f32.
                    [0, 1, 2].map(|c| f64::from(t.map.decode_value(acc[c] as f32, c)))
                }
                (None, Some(k)) => k.map(f64::from),
                (None, None) => [0.0; 3],
            };
            for (c, ch) in t.slot.channels.iter().enumerate() {
                if let Some(i) = *ch {
                    stored[i] = v[c];
                }
            }
        }
        match self.chroma {
            Some(ch) => stored
                .iter()
                .flat_map(|&s| ch.map(|k| s * f64::from(k)))
                .collect(),
            None => stored,
        }
    }
}

/// The stored values of a texture (its codec's decode, before the value mapping).
pub fn raw_texels(t: &crate::texture::Texture) -> Result<Vec<[f32; 3]>> {
    let storage = Storage::for_format(t.format)
        .ok_or_else(|| Error::Unsupported(format!("probe textures in {}", t.format)))?;
    storage.codec().decode(t)
}

/// The trilinear blend of the input's coefficients at `p`.
pub fn blend(dims: [u32; 3], cpp: usize, coeffs: &[f32], p: &Point) -> Vec<f64> {
    let mut out = vec![0.0f64; cpp];
    for (&q, w) in corners(dims, p.cell).iter().zip(weights(p.f)) {
        if w == 0.0 {
            continue;
        }
        for (o, &v) in out.iter_mut().zip(&coeffs[q * cpp..(q + 1) * cpp]) {
            *o += w * f64::from(v);
        }
    }
    out
}

/// Per-point errors (conversion, compression, total) of lookups `test` at `points`
/// against the blend of `input` (encoding `input_enc`, a `dims` volume). `test(i)`
/// returns the index into `encodings` of the encoding read at point `i` and its
/// coefficients there. Parallel over points, deterministic.
#[allow(clippy::type_complexity)]
pub fn point_errors(
    set: &DirectionSet,
    input_enc: &Encoding,
    input: &[f32],
    dims: [u32; 3],
    points: &[Point],
    encodings: &[Encoding],
    test: &(dyn Fn(usize) -> (usize, Vec<f64>) + Sync),
) -> Vec<[ProbeError; 3]> {
    use rayon::prelude::*;
    let icpp = input_enc.coeffs_per_probe();
    let rs = Sampler::new(input_enc, set);
    let per: Vec<(Converter, Sampler)> = encodings
        .iter()
        .map(|e| (Converter::new(input_enc, e), Sampler::new(e, set)))
        .collect();
    (0..points.len())
        .into_par_iter()
        .map(|i| {
            let r = blend(dims, icpp, input, &points[i]);
            let (k, t) = test(i);
            let (conv, ts) = &per[k];
            let mut c = vec![0.0f64; encodings[k].coeffs_per_probe()];
            conv.apply(&r, &mut c);
            let rv = rs.reconstruct(&r);
            let cv = ts.reconstruct(&c);
            let tv = ts.reconstruct(&t);
            [
                probe_error(set, &rv, &cv),
                probe_error(set, &cv, &tv),
                probe_error(set, &rv, &tv),
            ]
        })
        .collect()
}

/// [`BetweenError`] of per-point errors.
pub fn summarize_points(errors: &[[ProbeError; 3]], stride: usize) -> BetweenError {
    let col = |k: usize| -> Vec<Option<ProbeError>> { errors.iter().map(|e| Some(e[k])).collect() };
    BetweenError {
        points: errors.len(),
        stride,
        conversion: summarize(&col(0)),
        compression: summarize(&col(1)),
        total: summarize(&col(2)),
    }
}

/// The between error of one [`FilterSet`] covering a whole `dims` volume (texel =
/// probe); `None` when the volume has no cell with valid corners.
pub fn measure_volume(
    directions: usize,
    input_enc: &Encoding,
    input: &[f32],
    dims: [u32; 3],
    valid: Option<&[bool]>,
    fs: &FilterSet,
) -> Option<BetweenError> {
    measure_volume_with(directions, input_enc, input, dims, valid, fs, &|_, _| {})
}

/// Points per progress tick of [`measure_volume_with`] (a tick every few tens of
/// milliseconds at the default 1024 directions).
pub const BETWEEN_TICK: usize = 2048;

/// [`measure_volume`], calling `tick(done, total)` after each [`BETWEEN_TICK`] points.
/// The points are measured in the same order, so the result does not depend on it.
pub fn measure_volume_with(
    directions: usize,
    input_enc: &Encoding,
    input: &[f32],
    dims: [u32; 3],
    valid: Option<&[bool]>,
    fs: &FilterSet,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> Option<BetweenError> {
    let (points, stride) = sample_points(dims, valid);
    if points.is_empty() {
        return None;
    }
    let set = DirectionSet::fibonacci(directions);
    let mut errs = Vec::with_capacity(points.len());
    for (c, chunk) in points.chunks(BETWEEN_TICK).enumerate() {
        errs.extend(point_errors(
            &set,
            input_enc,
            input,
            dims,
            chunk,
            std::slice::from_ref(&fs.encoding),
            &|i| (0, fs.coeffs_at(chunk[i].cell, chunk[i].f)),
        ));
        tick(
            (c * BETWEEN_TICK + chunk.len()).min(points.len()),
            points.len(),
        );
    }
    Some(summarize_points(&errs, stride))
}

/// The between error at `points` (from [`sample_points`], `stride` apart) of a `dims`
/// volume against the blend of `input` (encoding `input_enc`), on `directions`
/// Fibonacci directions per point: [`point_errors`] summarised. `test` as there.
pub fn measure_points(
    directions: usize,
    (input_enc, input, dims): (&Encoding, &[f32], [u32; 3]),
    (points, stride): (&[Point], usize),
    encodings: &[Encoding],
    test: &(dyn Fn(usize) -> (usize, Vec<f64>) + Sync),
) -> BetweenError {
    let set = DirectionSet::fibonacci(directions);
    let errs = point_errors(&set, input_enc, input, dims, points, encodings, test);
    summarize_points(&errs, stride)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_cover_valid_cells_and_respect_the_cap() {
        let (p, s) = sample_points([3, 2, 1], None);
        // 2 × 1 cells in the plane, 5 points each, z fraction 0.
        assert_eq!((p.len(), s), (10, 1));
        assert!(p.iter().all(|q| q.f[2] == 0.0 && q.cell[2] == 0));
        // an invalid probe removes the cells it is a corner of
        let mut v = vec![true; 6];
        v[0] = false;
        assert_eq!(sample_points([3, 2, 1], Some(&v)).0.len(), 5);
        assert!(sample_points([1, 1, 1], None).0.is_empty());
        let (p, s) = sample_points([40, 40, 40], None);
        assert!(p.len() <= MAX_POINTS && s > 1, "{} {s}", p.len());
        // weights sum to one and reproduce the fraction
        for q in &p[..10] {
            let w = weights(q.f);
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
    }
}
