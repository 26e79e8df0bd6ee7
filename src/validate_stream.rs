//! Streaming `validate` of a per-volume pack against a `PPVOL` input: the error is
//! recomputed a run of probes at a time, with memory bounded independently of the
//! volume's size, and the numbers are the in-memory path's ([`crate::validate`]) bit
//! for bit (tested for runs of one band to the whole volume, one and two threads).
//!
//! A run is a whole number of bands, a band being up to 4 rows of one z-slice (a row
//! of BC blocks), so every texture is read and decoded a band at a time
//! ([`crate::container::rows`]) and a run is a contiguous range of probes in the input
//! file. Per run: the input's values (non-finite values rejected or zeroed as the
//! reader does), brought to canonical form and to the stored signal, converted to the
//! manifest's encoding, the textures decoded and the three per-probe comparisons made
//! by the in-memory path's own functions; their summaries are accumulated exactly by
//! [`crate::stream_summary::SummaryStream`] (the 95th percentile by radix selection
//! over a temporary file of the per-probe values: no approximation).
//!
//! Between probes: the cells sampled ([`crate::pack::between`]) are chosen in a first
//! pass over the validity file (at most [`crate::pack::between::MAX_POINTS`] points),
//! their corner probes' input values and stored texels gathered during the runs into a
//! small volume of one 2 × 2 × 2 block per cell, and measured there with the in-memory
//! path's functions (the blend and the emulated fetch of a cell read only its corners).
//!
//! Falls back to the in-memory path ([`plan`] returns `None`): an input that is not
//! `PPVOL`, a per-brick manifest, an input in z-fastest probe order or SH input in
//! another frame (both permute the probes), and irradiance input measured as radiance.
//!
//! Memory: one run ([`RUN_PROBES`] probes, at least one band) of input, converted and
//! decoded values, the validity of two z-slices for the first pass, the gathered cells
//! and the histograms of the summaries (about 10 MB).

use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::io::native_bin::{Header, HEADER_BYTES};
use crate::io::{FormatKind, ProbeData, ReadOptions};
use crate::metrics::{compare_probes, DirectionSet, Metric};
use crate::pack::between::{self, FilterSet, FilterTexture, Point, INTERIOR};
use crate::pack::manifest::{Manifest, PackError};
use crate::probe::{sh_order, AxisOrder, NonFinitePolicy, ProbeSet};
use crate::signal::StoredSignal;
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

/// Probes per run (at least one band): large enough that the per-run set-up (direction
/// samplers, thread hand-off) is negligible, small enough for a bounded footprint.
pub const RUN_PROBES: usize = 1 << 16;

/// Rows per band: the block height of the BC formats (and a multiple of every other
/// format's, 1).
const BAND_ROWS: u32 = 4;

/// I/O buffer of the input reader.
const IO_BUFFER: usize = 1 << 20;

/// Per limit, the number of probes over it and the first 100 of them (per-probe
/// checks; empty lists otherwise).
pub type Failing = Vec<(usize, Vec<usize>)>;

/// What a streamed validation needs, checked up front.
pub struct Plan {
    input: PathBuf,
    header: Header,
    from: Encoding,
    policy: NonFinitePolicy,
    manifest: PathBuf,
    m: Manifest,
}

/// Whether validating `manifest` (read as `m`) against `input` can stream, and its
/// plan when it can (`None`: the in-memory path validates). Reads the input's header
/// only; a damaged header, or a probe count that differs from the manifest's, is the
/// in-memory path's error.
pub fn plan(
    input: &Path,
    from: Option<FormatKind>,
    read: &ReadOptions,
    manifest: &Path,
    m: &Manifest,
) -> Result<Option<Plan>> {
    // Normalised layouts (a scale texture) are validated in memory.
    if m.bricks.is_some()
        || m.probe_scale.is_some()
        || from.is_some_and(|k| k != FormatKind::NativeBin)
    {
        return Ok(None);
    }
    let Ok(f) = File::open(input) else {
        // The in-memory reader names the error.
        return Ok(None);
    };
    let Some(h) = crate::stream::read_header(input, f)? else {
        return Ok(None);
    };
    let frame_change = sh_order(&h.encoding).is_some() && !h.convention.frame.is_canonical();
    if frame_change || h.count == 0 || (h.is_volume && h.axis != AxisOrder::Xyz) {
        return Ok(None);
    }
    let from_enc = crate::stream::check_header(input, &h)?;
    if m.probes() != h.count {
        return Err(Error::input(
            manifest,
            "dims",
            format!("{} probes, as in {}", h.count, input.display()),
            format!("{:?} = {} probes", m.dims, m.probes()),
        ));
    }
    Ok(Some(Plan {
        input: input.to_path_buf(),
        header: h,
        from: from_enc,
        policy: read.non_finite,
        manifest: manifest.to_path_buf(),
        m: m.clone(),
    }))
}

impl Plan {
    /// Whether the input can be measured in `stored` a run at a time: irradiance SH
    /// taken back to radiance is refused at the first probe that cannot, which the
    /// in-memory path names by its index in the file.
    pub fn streams_in(&self, stored: StoredSignal) -> bool {
        !(self.header.convention.signal == crate::probe::Signal::Irradiance
            && stored == StoredSignal::Radiance)
    }

    /// The error of the files at `directions` against the input in `stored`, and for
    /// `per_probe` the probes over each of `limits` on the total error.
    pub fn measure(
        &self,
        stored: StoredSignal,
        directions: usize,
        limits: &[(Metric, f64)],
    ) -> Result<(PackError, Failing)> {
        self.measure_runs(stored, directions, limits, RUN_PROBES)
    }

    /// [`Plan::measure`] with runs of about `run_probes` probes (tests use small runs).
    pub(crate) fn measure_runs(
        &self,
        stored: StoredSignal,
        directions: usize,
        limits: &[(Metric, f64)],
        run_probes: usize,
    ) -> Result<(PackError, Failing)> {
        let (h, m) = (&self.header, &self.m);
        let dir = self.manifest.parent().unwrap_or(Path::new("."));
        let enc = Encoding::from_name(&m.encoding)?;
        let [nx, ny, nz] = m.dims;
        let slice = nx as usize * ny as usize;
        let cpp = enc.coeffs_per_probe();
        let stored_cpp = if m.mono_chroma.is_some() {
            cpp / 3
        } else {
            cpp
        };
        // Textures: open files (checked against the manifest) or constants.
        let mut files = Vec::new();
        for t in &m.textures {
            let map = t.map()?;
            let rows = match &t.file {
                Some(f) => {
                    let format = crate::codec::Storage::from_name(&t.format)?.format();
                    let tp = dir.join(f);
                    let r = crate::container::rows::TextureRows::open(&tp, format, m.dims)?;
                    Some(r)
                }
                None => None,
            };
            files.push((rows, map));
        }
        let validity = m.validity.as_ref().map(|f| dir.join(f));
        // Between probes: the sampled cells, from the validity file alone.
        let cells = if h.is_volume {
            Some(between_cells(m.dims, validity.as_deref())?)
        } else {
            None
        };
        let gather = cells.as_ref().map(|(c, _)| Gather::new(m.dims, c));
        let mut gather = gather.filter(|g| !g.cells.is_empty());

        let set = DirectionSet::fibonacci(directions);
        let mut sums = crate::stream_summary::SummaryStream::new(3)?;
        let mut failing: Failing = vec![(0, Vec::new()); limits.len()];
        let in_probe_bytes = h.coeffs_per_probe * h.value_bytes();
        let file = File::open(&self.input).map_err(|e| Error::io(&self.input, e))?;
        let mut r = BufReader::with_capacity(IO_BUFFER, file);
        r.seek(SeekFrom::Start(
            u64::from(HEADER_BYTES) + h.mask_bytes() as u64,
        ))
        .map_err(|e| Error::io(&self.input, e))?;
        let mut vr = match &validity {
            Some(p) => Some(BufReader::with_capacity(
                IO_BUFFER,
                File::open(p).map_err(|e| Error::io(p, e))?,
            )),
            None => None,
        };
        let mut input_enc = None;
        let (mut raw, mut vals, mut vbytes) = (Vec::new(), Vec::new(), Vec::new());
        let mut runs = Runs::new(m.dims, run_probes);
        let mut first = 0usize;
        while let Some((n, segs)) = runs.next_run() {
            raw.resize(n * in_probe_bytes, 0);
            r.read_exact(&mut raw)
                .map_err(|e| Error::io(&self.input, e))?;
            crate::stream::finite_values(
                &self.input,
                &raw,
                h.half,
                h.coeffs_per_probe,
                first,
                self.policy,
                &mut vals,
            )?;
            let data = ProbeData::Set(ProbeSet {
                encoding: self.from.clone(),
                convention: h.convention,
                coeffs: std::mem::take(&mut vals),
                coeffs_per_probe: h.coeffs_per_probe,
                positions: None,
            });
            // The in-memory path's steps, in its order (validate::validate).
            let data = crate::convert::canonical(data)?;
            let data = crate::signal::to_signal(data, stored)?;
            let ienc = data.set().encoding.clone();
            let input_coeffs = data.set().coeffs.clone();
            let (conv, _) = crate::convert::convert_data(data, &enc, &|_| {})?;
            let converted = &conv.set().coeffs;
            // The textures' stored texels of this run, and their mapped values.
            let mut stored_texels: Vec<Option<Vec<[f32; 3]>>> = Vec::new();
            let mut decoded = Vec::new();
            for ((rows, map), t) in files.iter_mut().zip(&m.textures) {
                match rows {
                    Some(rows) => {
                        let mut st = Vec::with_capacity(n);
                        for &(z, y0, y1) in &segs {
                            st.extend(between::raw_texels(&rows.rows(z, y0, y1)?)?);
                        }
                        let mapped = st
                            .iter()
                            .map(|s| [0, 1, 2].map(|c| map.decode_value(s[c], c)))
                            .collect();
                        decoded.push((t.slot.clone(), mapped));
                        stored_texels.push(Some(st));
                    }
                    None => {
                        decoded.push((t.slot.clone(), vec![t.constant.unwrap_or_default(); n]));
                        stored_texels.push(None);
                    }
                }
            }
            let dec = crate::pack::unpack(n, stored_cpp, &decoded)?;
            let dec: Vec<f32> = match m.mono_chroma {
                Some(ch) => dec
                    .iter()
                    .flat_map(|&v| [v * ch[0], v * ch[1], v * ch[2]])
                    .collect(),
                None => dec,
            };
            let valid = match (&mut vr, &validity) {
                (Some(vr), Some(vp)) => {
                    vbytes.resize(n, 0);
                    vr.read_exact(&mut vbytes).map_err(|e| Error::io(vp, e))?;
                    check_validity_bytes(vp, &vbytes, first)?;
                    Some(vbytes.iter().map(|&b| b == 1).collect::<Vec<bool>>())
                }
                _ => None,
            };
            let v = valid.as_deref();
            let conversion = compare_probes(&set, &ienc, &input_coeffs, &enc, converted, v);
            let compression = compare_probes(&set, &enc, converted, &enc, &dec, v);
            let total = compare_probes(&set, &ienc, &input_coeffs, &enc, &dec, v);
            for (i, ((a, b), c)) in conversion.iter().zip(&compression).zip(&total).enumerate() {
                if let (Some(a), Some(b), Some(c)) = (a, b, c) {
                    sums.push(first + i, &[*a, *b, *c])?;
                    for ((metric, thr), f) in limits.iter().zip(&mut failing) {
                        if metric.of(c) > *thr {
                            f.0 += 1;
                            if f.1.len() < 100 {
                                f.1.push(first + i);
                            }
                        }
                    }
                }
            }
            if let Some(g) = &mut gather {
                g.take(
                    first,
                    n,
                    &input_coeffs,
                    ienc.coeffs_per_probe(),
                    &stored_texels,
                );
            }
            input_enc.get_or_insert(ienc);
            first += n;
        }
        debug_assert_eq!(first, slice * nz as usize);
        let [conversion, compression, total]: [crate::metrics::Summary; 3] =
            sums.finish()?.try_into().expect("three summaries");
        let input_enc = input_enc.expect("at least one probe");
        let between = match (gather, cells) {
            (Some(g), Some((_, stride))) => {
                let fs = FilterSet {
                    encoding: enc.clone(),
                    stored_cpp,
                    chroma: m.mono_chroma,
                    textures: m
                        .textures
                        .iter()
                        .zip(g.texels)
                        .zip(&files)
                        .map(|((t, raw), (_, map))| FilterTexture {
                            slot: t.slot.clone(),
                            size: g.size,
                            raw,
                            constant: t.constant,
                            map: *map,
                        })
                        .collect(),
                };
                let errs = between::point_errors(
                    &set,
                    &input_enc,
                    &g.input,
                    g.size,
                    &g.points,
                    std::slice::from_ref(&fs.encoding),
                    &|i| (0, fs.coeffs_at(g.points[i].cell, g.points[i].f)),
                );
                Some(between::summarize_points(&errs, stride))
            }
            _ => None,
        };
        Ok((
            PackError {
                directions,
                conversion,
                compression,
                total,
                between,
            },
            failing,
        ))
    }
}

/// A volume's probes in runs of whole bands (in probe order), a band being up to
/// [`BAND_ROWS`] rows of one z-slice: each run is a contiguous range of probes, and its
/// segments (z, first row, end row) are whole rows of BC blocks of each slice.
pub(crate) struct Runs {
    dims: [u32; 3],
    run_probes: usize,
    band: usize,
}

/// The segments of a run: (z, first row, end row).
pub(crate) type Segments = Vec<(u32, u32, u32)>;

impl Runs {
    /// The runs of about `run_probes` probes (at least one band each) of a `dims` volume.
    pub(crate) fn new(dims: [u32; 3], run_probes: usize) -> Runs {
        Runs {
            dims,
            run_probes,
            band: 0,
        }
    }

    /// The next run: its probe count and segments.
    pub(crate) fn next_run(&mut self) -> Option<(usize, Segments)> {
        let [nx, ny, nz] = self.dims;
        let bands_per_slice = ny.div_ceil(BAND_ROWS) as usize;
        let nbands = bands_per_slice * nz as usize;
        if self.band >= nbands {
            return None;
        }
        let mut segs: Segments = Vec::new();
        let mut n = 0usize;
        while self.band < nbands
            && (n == 0 || n + BAND_ROWS as usize * nx as usize <= self.run_probes)
        {
            let z = (self.band / bands_per_slice) as u32;
            let y0 = (self.band % bands_per_slice) as u32 * BAND_ROWS;
            let y1 = (y0 + BAND_ROWS).min(ny);
            match segs.last_mut() {
                Some(s) if s.0 == z && s.2 == y0 => s.2 = y1,
                _ => segs.push((z, y0, y1)),
            }
            n += (y1 - y0) as usize * nx as usize;
            self.band += 1;
        }
        Some((n, segs))
    }
}

/// The in-memory reader's check of validity bytes (`first`: the index of `b[0]`).
fn check_validity_bytes(path: &Path, b: &[u8], first: usize) -> Result<()> {
    match b.iter().position(|&x| x > 1) {
        Some(i) => Err(Error::input(
            path,
            format!("byte {}", first + i),
            "0 (invalid) or 1 (valid)",
            b[i].to_string(),
        )),
        None => Ok(()),
    }
}

/// The cells [`between::sample_points`] samples (their lowest corners, in its order)
/// and its stride, from the validity file read two z-slices at a time.
fn between_cells(dims: [u32; 3], validity: Option<&Path>) -> Result<(Vec<[u32; 3]>, usize)> {
    if dims.iter().all(|&d| d <= 1) || dims.contains(&0) {
        return Ok((Vec::new(), 1));
    }
    let slice = dims[0] as usize * dims[1] as usize;
    let n = dims.map(|d| d.saturating_sub(1).max(1));
    // Calls `f` with every cell whose corners are valid, in cell order.
    let each = |f: &mut dyn FnMut([u32; 3])| -> Result<()> {
        let mut file = match validity {
            Some(p) => Some((
                BufReader::with_capacity(IO_BUFFER, File::open(p).map_err(|e| Error::io(p, e))?),
                p,
            )),
            None => None,
        };
        let all_valid = file.is_none();
        let mut read = |z: u32, buf: &mut Vec<u8>| -> Result<()> {
            if let Some((r, p)) = &mut file {
                let p: &Path = p;
                buf.resize(slice, 0);
                r.read_exact(buf).map_err(|e| Error::io(p, e))?;
                check_validity_bytes(p, buf, z as usize * slice)?;
            }
            Ok(())
        };
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        read(0, &mut lo)?;
        if dims[2] > 1 {
            read(1, &mut hi)?;
        }
        for z in 0..n[2] {
            if z > 0 {
                std::mem::swap(&mut lo, &mut hi);
                read(z + 1, &mut hi)?;
            }
            for y in 0..n[1] {
                for x in 0..n[0] {
                    let c = [x, y, z];
                    let ok = all_valid
                        || between::corners(dims, c).iter().all(|&p| {
                            let (s, i) = (p / slice, p % slice);
                            if s == z as usize {
                                lo[i] == 1
                            } else {
                                hi[i] == 1
                            }
                        });
                    if ok {
                        f(c);
                    }
                }
            }
        }
        Ok(())
    };
    let mut count = 0usize;
    each(&mut |_| count += 1)?;
    let stride = (count * INTERIOR.len())
        .div_ceil(between::MAX_POINTS)
        .max(1);
    let mut cells = Vec::new();
    let mut k = 0usize;
    each(&mut |c| {
        if k.is_multiple_of(stride) {
            cells.push(c);
        }
        k += 1;
    })?;
    Ok((cells, stride))
}

/// The sampled cells as a small volume of one block of corner probes per cell (2 along
/// an axis with several probes, 1 along one with a single probe), filled from the runs.
struct Gather {
    cells: Vec<[u32; 3]>,
    /// The small volume's size.
    size: [u32; 3],
    /// (probe index in the volume, index in the small volume), by probe index.
    needed: Vec<(usize, usize)>,
    next: usize,
    points: Vec<Point>,
    input: Vec<f32>,
    texels: Vec<Option<Vec<[f32; 3]>>>,
}

impl Gather {
    fn new(dims: [u32; 3], cells: &[[u32; 3]]) -> Gather {
        let b = dims.map(|d| d.min(2));
        let size = [b[0], b[1], b[2] * cells.len() as u32];
        let [nx, ny, _] = dims.map(|d| d as usize);
        let mut needed = Vec::new();
        let mut points = Vec::new();
        for (ci, c) in cells.iter().enumerate() {
            for dz in 0..b[2] {
                for dy in 0..b[1] {
                    for dx in 0..b[0] {
                        let orig = (c[0] + dx) as usize
                            + nx * ((c[1] + dy) as usize + ny * (c[2] + dz) as usize);
                        let local = dx as usize
                            + b[0] as usize
                                * (dy as usize
                                    + b[1] as usize * (ci * b[2] as usize + dz as usize));
                        needed.push((orig, local));
                    }
                }
            }
            for f in INTERIOR {
                let f: [f64; 3] = [0, 1, 2].map(|a| if dims[a] > 1 { f[a] } else { 0.0 });
                points.push(Point {
                    cell: [0, 0, ci as u32 * b[2]],
                    f,
                });
            }
        }
        needed.sort_unstable();
        Gather {
            cells: cells.to_vec(),
            size,
            needed,
            next: 0,
            points,
            input: Vec::new(),
            texels: Vec::new(),
        }
    }

    /// Copies the corner probes among probes `first..first + n` of a run.
    fn take(
        &mut self,
        first: usize,
        n: usize,
        input: &[f32],
        icpp: usize,
        texels: &[Option<Vec<[f32; 3]>>],
    ) {
        let local_n = self.size.iter().map(|&s| s as usize).product::<usize>();
        if self.input.is_empty() {
            self.input = vec![0.0; local_n * icpp];
            self.texels = texels
                .iter()
                .map(|t| t.as_ref().map(|_| vec![[0.0; 3]; local_n]))
                .collect();
        }
        while let Some(&(orig, local)) = self.needed.get(self.next) {
            if orig >= first + n {
                break;
            }
            let i = orig - first;
            self.input[local * icpp..(local + 1) * icpp]
                .copy_from_slice(&input[i * icpp..(i + 1) * icpp]);
            for (dst, src) in self.texels.iter_mut().zip(texels) {
                if let (Some(d), Some(s)) = (dst, src) {
                    d[local] = s[i];
                }
            }
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::Storage;
    use crate::io::native_bin;
    use crate::pack::pipeline::{pack_file, PackFileOptions};
    use crate::probe::{Convention, ProbeVolume};
    use crate::validate::{validate, Thresholds};

    /// Few directions keep the debug-profile test quick; both paths use the same.
    const DIRS: usize = 40;

    /// Deterministic values in [0, 1) (xorshift64*).
    fn values(seed: u64, n: usize) -> Vec<f32> {
        crate::testutil::unit_f32(seed, n)
    }

    /// A 6×9×5 SH3 volume (9 rows: bands of 4, 4 and 1) with a few invalid probes, as
    /// PPVOL; `grey` makes every probe's three channels equal (a single chroma).
    fn volume(path: &Path, grey: bool) {
        let dims = [6u32, 9, 5];
        let n = 6 * 9 * 5;
        let mut c = values(17, n * 27);
        for (i, v) in c.iter_mut().enumerate() {
            // A positive DC term and smaller higher bands: a plausible radiance.
            *v = if i % 27 < 3 {
                1.0 + *v
            } else {
                0.3 * (*v - 0.5)
            };
        }
        if grey {
            for p in c.chunks_exact_mut(3) {
                p[1] = p[0];
                p[2] = p[0];
            }
        }
        let set = ProbeSet::new("sh3", Convention::canonical(), c, 27, None).unwrap();
        let valid = (0..n).map(|i| i % 23 != 5).collect();
        let v =
            ProbeVolume::new(set, dims, [0.0; 3], [1.0; 3], AxisOrder::Xyz, valid, path).unwrap();
        native_bin::write(path, &ProbeData::Volume(v), false).unwrap();
    }

    fn opts(encoding: &str, storage: Storage, container: &str) -> PackFileOptions {
        PackFileOptions {
            container: container.parse().unwrap(),
            directions: DIRS,
            layout: Default::default(),
            ..PackFileOptions::new(
                encoding.parse().unwrap(),
                storage,
                crate::codec::Profile::Fast,
            )
        }
    }

    #[test]
    fn streamed_validation_equals_the_in_memory_one_for_any_run_and_thread_count() {
        let d = std::env::temp_dir().join(format!("probepack-vstream-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let cases = [
            (false, "ad-rbf", Storage::Bc6h, "dds"),
            (false, "sh3", Storage::Bc1, "ktx2"),
            (true, "ad-rbf", Storage::Rgba16f, "ktx2"),
        ];
        for (k, (grey, enc, storage, container)) in cases.into_iter().enumerate() {
            let input = d.join(format!("in{k}.ppvol"));
            volume(&input, grey);
            let out = d.join(format!("out{k}"));
            let (manifest, m) =
                pack_file(&input, &out, "v", &opts(enc, storage, container), &|_| {}).unwrap();
            assert_eq!(m.mono_chroma.is_some(), grey, "case {k}");
            // The in-memory path: the same probes from our JSON format (never streamed).
            let loaded =
                native_bin::read(&input, &std::fs::read(&input).unwrap(), &Default::default())
                    .unwrap();
            let json = d.join(format!("in{k}.json"));
            crate::io::write(
                &json,
                FormatKind::NativeJson,
                &loaded.data,
                &Default::default(),
            )
            .unwrap();
            let mut t = Thresholds::max(Metric::RelRmse, 0.0);
            t.limits.push(crate::validate::Threshold {
                metric: Metric::MaxAbs,
                value: 1e-3,
            });
            t.per_probe = true;
            let read = ReadOptions::default();
            let want = validate(&json, None, &read, &manifest, &t, DIRS).unwrap();
            assert!(want.record.pass, "case {k}: {:?}", want.record);
            assert!(want.error.between.is_some());
            let plan = plan(&input, None, &read, &manifest, &m)
                .unwrap()
                .expect("streams");
            let stored = crate::validate::manifest_signal(&manifest, &m.convention).unwrap();
            let limits: Vec<(Metric, f64)> = t.limits.iter().map(|l| (l.metric, l.value)).collect();
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    // The whole verdict through validate's own dispatch.
                    let got = validate(&input, None, &read, &manifest, &t, DIRS).unwrap();
                    assert_eq!(got, want, "case {k}, threads {threads}");
                    // Runs of one band (24 probes or 6 at a slice's end), of a few
                    // bands across slices, and of the whole volume.
                    for run in [1, 60, 1 << 20] {
                        let (e, f) = plan.measure_runs(stored, DIRS, &limits, run).unwrap();
                        assert_eq!(e, want.error, "case {k}, run {run}, threads {threads}");
                        for (c, (count, first)) in want.checks.iter().zip(&f) {
                            assert_eq!((c.failing_count, &c.failing_probes), (*count, first));
                        }
                    }
                });
            }
            // Another direction count than the record's: measured twice, same verdict.
            let want = validate(&json, None, &read, &manifest, &t, DIRS + 3).unwrap();
            let got = validate(&input, None, &read, &manifest, &t, DIRS + 3).unwrap();
            assert_eq!(got, want, "case {k}");
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn damaged_textures_and_validity_are_bad_input_naming_the_file() {
        let d = std::env::temp_dir().join(format!("probepack-vstream-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let input = d.join("in.ppvol");
        volume(&input, false);
        let out = d.join("out");
        let (manifest, m) = pack_file(
            &input,
            &out,
            "v",
            &opts("ad-rbf", Storage::Rgba16f, "dds"),
            &|_| {},
        )
        .unwrap();
        let read = ReadOptions::default();
        let t = Thresholds::default();
        // A validity byte that is neither 0 nor 1, named by its index.
        let vp = out.join(m.validity.as_ref().unwrap());
        let mut vb = std::fs::read(&vp).unwrap();
        vb[100] = 7;
        std::fs::write(&vp, &vb).unwrap();
        let e = validate(&input, None, &read, &manifest, &t, DIRS)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("byte 100") && e.contains("0 (invalid) or 1 (valid)"),
            "{e}"
        );
        vb[100] = 1;
        std::fs::write(&vp, &vb).unwrap();
        // A texture whose header names another width.
        let tp = out.join(m.textures[0].file.as_ref().unwrap());
        let mut tb = std::fs::read(&tp).unwrap();
        tb[16] ^= 1;
        std::fs::write(&tp, &tb).unwrap();
        let e = validate(&input, None, &read, &manifest, &t, DIRS)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(&*tp.file_name().unwrap().to_string_lossy()) && e.contains("dwWidth"),
            "{e}"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }
}
