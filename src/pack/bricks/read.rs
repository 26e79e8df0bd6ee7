//! A per-brick volume read back from its files: the manifest section checked
//! ([`check`]), every atlas decoded ([`read_bricks`]), the lookup of a brick, and the
//! errors measured from the files ([`volume_error`]).

use super::allocate::worst_of_copies;
use super::{BrickEntry, BrickGrid, BrickGroup, BrickManifest, MAX_BRICK};
use crate::encoding::{Converter, Encoding};
use crate::error::{Error, Result};
use crate::metrics::{compare_probes, summarize, DirectionSet, ProbeError};
use crate::pack::between::{measure_points, raw_texels, sample_points, FilterSet, FilterTexture};
use crate::pack::records::{BetweenError, PackError};
use crate::pack::Storage;
use std::path::Path;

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
        Ok(Some(measure_points(
            directions,
            (input_enc, input, dims),
            (&points, stride),
            &self.encodings,
            &|i| reads[i].clone(),
        )))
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
