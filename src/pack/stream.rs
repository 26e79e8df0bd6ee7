//! Streaming `pack` of a `PPVOL` volume, per volume: memory bounded independently of
//! the volume's size, and the files (textures, validity, manifest) are the in-memory
//! path's ([`super::pipeline::pack_file`]) byte for byte (tested for several storages,
//! both containers, runs of one band to the whole volume, one and two threads).
//!
//! What a texture's bytes depend on beyond its own block of probes is a property of the
//! whole volume, so the input is read in passes, a run of whole bands at a time (a band
//! being up to 4 rows of one z-slice: one row of BC blocks, which encode on their own).
//! Every run is converted by the in-memory path's own steps (canonical form, stored
//! signal, [`crate::convert::convert_data`]).
//! 1. Per texture slot, the per-channel minimum and maximum (the value mapping of every
//!    codec depends on these alone, [`range_only`]), whether every texel equals the
//!    first (a constant texture is left out), the largest probe level (the BC6H
//!    importance is relative to it, [`crate::codec::weighted`]); for an RGB encoding
//!    the sums of the single-chroma test ([`crate::budget::ChromaSums`]).
//! 2. For a chroma candidate, its check (stopping at the first probe that breaks it).
//! 3. For a single-chroma scene, pass 1's texture statistics of the projected values.
//! 4. Encoding: the container headers first (they depend on the sizes alone), then
//!    each run's bands encoded with the mappings fixed above and appended to every
//!    texture file in order.
//! 5. The error, by the streaming `validate` ([`crate::validate_stream`]): exact, the
//!    in-memory path's numbers (no sketch).
//!
//! Falls back to the in-memory path ([`plan`] says why): a budget, `--per-brick` or
//! `--nonnegative` (they compare or fit over the whole volume), an input that is not a
//! `PPVOL` volume, z-fastest probe order or SH in another frame (both permute the
//! probes), irradiance input stored as radiance, and **a volume with invalid probes**:
//! their fill ([`crate::budget::dilate_invalid`]) is a flood fill repeated until every
//! invalid probe has a value, so a probe's value can come from anywhere in the volume.
//!
//! Memory: one run ([`RUN_PROBES`] probes) of input, converted, stored and mapped
//! values, one encoded band per texture, the validity mask (`n/8` bytes), the writers'
//! buffers (1 MiB per texture) and the error statistics of [`crate::validate_stream`].

use super::manifest::{texture_entry, volume_manifest, write_manifest, Manifest, VolumeMeta};
use super::pipeline::PackFileOptions;
use super::prepare::{left_out_record, mono_slots, mono_values, CHROMA_TOL};
use super::{PackStats, PackedTexture, RangeMap, Storage, TextureSlot, Transfer};
use crate::budget::ChromaSums;
use crate::encoding::{ColorSpace, Encoding, Layout};
use crate::error::{Error, Location, Result};
use crate::io::native_bin::{self, Header, HEADER_BYTES};
use crate::io::{FormatKind, ProbeData, ReadOptions};
use crate::probe::{sh_order, AxisOrder, NonFinitePolicy, ProbeSet};
use crate::signal::StoredSignal;
use crate::texture::TextureShape;
use crate::validate_stream::{Runs, Segments};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Probes per run (at least one band): large enough for the encoders' parallelism and
/// a negligible per-run set-up, small enough for a bounded footprint.
pub const RUN_PROBES: usize = 1 << 16;

/// I/O buffer of the input reader.
const IO_BUFFER: usize = 1 << 20;

/// Whether a pack streams.
pub enum Streaming {
    /// It streams: [`Plan::pack`].
    Plan(Box<Plan>),
    /// The in-memory path packs; for a `PPVOL` volume, why (for the command's summary).
    InMemory(Option<String>),
}

/// What a streamed pack needs, checked up front.
pub struct Plan {
    input: PathBuf,
    header: Header,
    from: Encoding,
    signal: StoredSignal,
}

/// Whether a value mapping of `storage` depends on its texels' per-channel minimum and
/// maximum alone (so it is fixed from a pass of statistics). Every storage's
/// [`crate::codec::Codec::value_map`] is one of `RangeMap::fit`, `half_range`,
/// `float_range` or the identity; a storage added later is decided here.
pub fn range_only(storage: Storage) -> bool {
    match storage {
        Storage::Bc6h
        | Storage::Bc6hSigned
        | Storage::Bc1
        | Storage::Rgba16f
        | Storage::Rgba32f
        | Storage::R11g11b10f
        | Storage::Rgb9e5 => true,
        // The per-probe scale is each probe's own maximum, but the values' mapping is
        // fitted over the normalised texels: it streams only with a scale pass.
        Storage::NormBc6h | Storage::NormBc6hSigned => false,
    }
}

/// Whether `pack input` with `opts` streams. Reads the input's header and validity mask
/// only; a damaged header is the in-memory path's error.
pub fn plan(input: &Path, opts: &PackFileOptions) -> Result<Streaming> {
    let no = |why: &str| Ok(Streaming::InMemory(Some(why.to_string())));
    if opts.from.is_some_and(|k| k != FormatKind::NativeBin) {
        return Ok(Streaming::InMemory(None));
    }
    let Ok(mut f) = File::open(input) else {
        // The in-memory reader names the error.
        return Ok(Streaming::InMemory(None));
    };
    let len = f.metadata().map_err(|e| Error::io(input, e))?.len();
    let mut head = Vec::with_capacity(HEADER_BYTES as usize);
    (&mut f)
        .take(u64::from(HEADER_BYTES))
        .read_to_end(&mut head)
        .map_err(|e| Error::io(input, e))?;
    if !head.starts_with(&native_bin::MAGIC) {
        return Ok(Streaming::InMemory(None));
    }
    let h = native_bin::parse_header(input, &head, len)?;
    if !h.is_volume || h.count == 0 {
        return Ok(Streaming::InMemory(None));
    }
    if opts.budget.is_some() || opts.per_brick.is_some() || opts.nonnegative {
        return no("a budget, --per-brick or --nonnegative compares or fits over the whole volume");
    }
    if opts.layout != crate::pack::Layout::PerLobe {
        return no("the antipodal layout (its textures hold two lobes each)");
    }
    if !range_only(opts.pack.storage) {
        return no("this storage's value mapping needs every texel");
    }
    if h.axis != AxisOrder::Xyz {
        return no("z-fastest probe order (the probes are reordered)");
    }
    if sh_order(&h.encoding).is_some() && !h.convention.frame.is_canonical() {
        return no("SH in another frame (the grid is permuted)");
    }
    let signal = opts
        .signal
        .unwrap_or_else(|| crate::signal::default_signal(&h.convention, [&opts.encoding]));
    if h.convention.signal == crate::probe::Signal::Irradiance && signal == StoredSignal::Radiance {
        return no("irradiance input stored as radiance (refused at the first probe that cannot, named by the in-memory reader)");
    }
    crate::stream::check_grid(input, &h)?;
    let from = ProbeSet::new_checked(
        h.encoding.clone(),
        h.convention,
        Vec::new(),
        h.coeffs_per_probe,
        None,
        input,
        NonFinitePolicy::Reject,
    )?
    .0
    .encoding;
    let mut mask = vec![0u8; h.mask_bytes()];
    f.read_exact(&mut mask).map_err(|e| Error::io(input, e))?;
    let all_valid = (0..h.count).all(|i| mask[i / 8] & (1 << (i % 8)) != 0);
    if !all_valid {
        return no("the volume has invalid probes: their fill (a flood fill from the valid ones) can reach across the whole volume");
    }
    Ok(Streaming::Plan(Box::new(Plan {
        input: input.to_path_buf(),
        header: h,
        from,
        signal,
    })))
}

/// Pass 1's statistics of one texture slot.
#[derive(Clone)]
struct SlotStats {
    lo: [f32; 3],
    hi: [f32; 3],
    first: Option<[f32; 3]>,
    constant: bool,
}

/// Pass 1's statistics of a layout.
struct Stats {
    slots: Vec<SlotStats>,
    /// The largest probe level of the stored values.
    top: f32,
    /// The first non-finite stored value: (index in the volume's values, value).
    bad: Option<(usize, f32)>,
}

impl Stats {
    fn new(n: usize) -> Stats {
        Stats {
            slots: vec![
                SlotStats {
                    lo: [f32::INFINITY; 3],
                    hi: [f32::NEG_INFINITY; 3],
                    first: None,
                    constant: true,
                };
                n
            ],
            top: 0.0,
            bad: None,
        }
    }

    /// Adds the stored values `v` (`cpp` per probe) of the probes from `first` on.
    fn add(&mut self, first: usize, v: &[f32], cpp: usize, slots: &[TextureSlot]) {
        if self.bad.is_none() {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                self.bad = Some((first * cpp + i, v[i]));
            }
        }
        self.top = self.top.max(crate::codec::weighted::top_level(v, cpp));
        for (s, slot) in self.slots.iter_mut().zip(slots) {
            for t in super::gather(v, cpp, slot) {
                let f = *s.first.get_or_insert(t);
                s.constant &= t == f;
                for c in 0..3 {
                    s.lo[c] = s.lo[c].min(t[c]);
                    s.hi[c] = s.hi[c].max(t[c]);
                }
            }
        }
    }
}

impl Plan {
    /// Calls `f` with every run of the input (its first probe, its segments and its
    /// probes converted to `to`), in probe order, until `f` returns `false`.
    fn each_run(
        &self,
        read: &ReadOptions,
        to: &Encoding,
        run_probes: usize,
        f: &mut dyn FnMut(usize, &Segments, &ProbeSet) -> Result<bool>,
    ) -> Result<()> {
        let h = &self.header;
        let file = File::open(&self.input).map_err(|e| Error::io(&self.input, e))?;
        let mut r = BufReader::with_capacity(IO_BUFFER, file);
        r.seek(SeekFrom::Start(
            u64::from(HEADER_BYTES) + h.mask_bytes() as u64,
        ))
        .map_err(|e| Error::io(&self.input, e))?;
        let in_probe_bytes = h.coeffs_per_probe * h.value_bytes();
        let (mut raw, mut vals) = (Vec::new(), Vec::new());
        let mut runs = Runs::new(h.dims, run_probes);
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
                read.non_finite,
                &mut vals,
            )?;
            let data = ProbeData::Set(ProbeSet {
                encoding: self.from.clone(),
                convention: h.convention,
                coeffs: std::mem::take(&mut vals),
                coeffs_per_probe: h.coeffs_per_probe,
                positions: None,
            });
            // The in-memory path's steps, in its order (pipeline::pack_file_with).
            let data = crate::convert::canonical(data)?;
            let data = crate::signal::to_signal(data, self.signal)?;
            let (conv, _) = crate::convert::convert_data(data, to, &|_| {})?;
            if !f(first, &segs, conv.set())? {
                break;
            }
            first += n;
        }
        Ok(())
    }

    /// Packs the input into `dir` (textures, validity and `{stem}.json`, through a
    /// temporary folder moved into place with the manifest last) with `opts`, as
    /// [`super::pipeline::pack_file_with`] does (its `"probes"` phase counts the probes
    /// encoded). `opts` must be the options [`plan`] was given.
    pub fn pack(
        &self,
        dir: &Path,
        stem: &str,
        opts: &PackFileOptions,
        progress: crate::progress::Progress<'_>,
    ) -> Result<(PathBuf, Manifest)> {
        self.pack_runs(dir, stem, opts, progress, RUN_PROBES)
    }

    /// [`Plan::pack`] with runs of about `run_probes` probes (tests use small runs).
    pub(crate) fn pack_runs(
        &self,
        dir: &Path,
        stem: &str,
        opts: &PackFileOptions,
        progress: crate::progress::Progress<'_>,
        run_probes: usize,
    ) -> Result<(PathBuf, Manifest)> {
        let h = &self.header;
        let to = &opts.encoding;
        let cpp = to.coeffs_per_probe();
        let [nx, ny, nz] = h.dims;
        let rgb = to.space() == ColorSpace::Rgb && to.layout() == Layout::Interleaved;
        // Pass 1: statistics of the full layout, and the chroma sums.
        let full = super::layout(to);
        let mut stats = Stats::new(full.len());
        let mut sums = ChromaSums::default();
        let mut convention = None;
        self.each_run(&opts.read, to, run_probes, &mut |first, _, set| {
            if rgb {
                sums.add(&set.coeffs, cpp, None);
            }
            stats.add(first, &set.coeffs, cpp, &full);
            convention.get_or_insert(set.convention);
            Ok(true)
        })?;
        // Pass 2: the chroma candidate checked.
        let mut chroma = None;
        if let Some(ch) = sums.chroma().filter(|_| rgb) {
            let mut holds = true;
            self.each_run(&opts.read, to, run_probes, &mut |_, _, set| {
                holds = sums.holds(ch, &set.coeffs, cpp, None, CHROMA_TOL);
                Ok(holds)
            })?;
            chroma = holds.then(|| ch.map(|c| c as f32));
        }
        // Pass 3: a single-chroma scene's statistics, of its projected values.
        let (slots, stored_cpp) = match chroma {
            Some(ch) => {
                let n = cpp / 3;
                let slots = mono_slots(n);
                stats = Stats::new(slots.len());
                self.each_run(&opts.read, to, run_probes, &mut |first, _, set| {
                    stats.add(first, &mono_values(&set.coeffs, ch), n, &slots);
                    Ok(true)
                })?;
                (slots, n)
            }
            None => (full, cpp),
        };
        if let Some((i, v)) = stats.bad {
            return Err(Error::NonFinite {
                at: Location::new(
                    "<pack input>",
                    format!("probe {}, value {}", i / stored_cpp, i % stored_cpp),
                ),
                found: v.to_string(),
            });
        }
        // The textures: constants left out (not for a single probe), mappings fixed.
        let probes = h.count;
        let mut pstats = PackStats::default();
        let mut textures = Vec::new();
        for (slot, s) in slots.iter().zip(&stats.slots) {
            let first = s.first.expect("at least one probe");
            if s.constant && probes > 1 {
                pstats.constant_textures += 1;
                textures.push(PackedTexture {
                    slot: slot.clone(),
                    texture: None,
                    constant: Some(first),
                    map: RangeMap::identity(Transfer::Linear),
                });
                continue;
            }
            // Every mapping depends on the per-channel range alone (`range_only`).
            let map = super::slot_map(&opts.pack, &[s.lo, s.hi])?;
            pstats.textures_scaled += map.scale.iter().any(|&s| s != 1.0) as u64;
            pstats.textures_biased += map.bias.iter().any(|&b| b != 0.0) as u64;
            textures.push(PackedTexture {
                slot: slot.clone(),
                texture: None,
                constant: None,
                map,
            });
        }
        // Pass 4: the files, headers first and bands in order.
        let set = crate::fsio::OutputSet::create(dir, stem)?;
        let tmp = set.path();
        let storage = opts.pack.storage;
        let container = opts.container.name();
        let entries: Vec<_> = textures
            .iter()
            .map(|t| texture_entry(stem, container, storage, h.dims, t, t.constant.is_none()))
            .collect();
        let mut writers = Vec::new();
        for e in &entries {
            writers.push(match &e.file {
                Some(f) => Some(crate::container::rows::TextureWriter::create(
                    &tmp.join(f),
                    storage.format(),
                    nx,
                    ny,
                    TextureShape::Volume { depth: nz },
                )?),
                None => None,
            });
        }
        let phase = crate::progress::Phase::begin(progress, "probes", probes);
        let top = stats.top;
        self.each_run(&opts.read, to, run_probes, &mut |_, segs, set| {
            let stored = match chroma {
                Some(ch) => mono_values(&set.coeffs, ch),
                None => set.coeffs.clone(),
            };
            let importance = crate::codec::weighted::importance_under(&stored, stored_cpp, top);
            let mut at = 0usize;
            for &(_, y0, y1) in segs {
                let np = (y1 - y0) as usize * nx as usize;
                let v = &stored[at * stored_cpp..(at + np) * stored_cpp];
                let imp = &importance[at..at + np];
                for (t, w) in textures.iter().zip(&mut writers) {
                    let Some(w) = w else { continue };
                    let texels = super::gather(v, stored_cpp, &t.slot);
                    let tex = super::encode_mapped_weighted(
                        [nx, y1 - y0, 1],
                        &texels,
                        &t.map,
                        Some(imp),
                        &opts.pack,
                        &t.slot.name,
                        &mut pstats,
                    )?;
                    w.write(&tex.data)?;
                }
                at += np;
                phase.step(np, "");
            }
            Ok(true)
        })?;
        drop(phase);
        let written = writers.iter().flatten().count();
        for w in writers.into_iter().flatten() {
            w.finish()?;
        }
        // Every probe is valid (`plan`): the validity file is all ones.
        let validity = format!("{stem}_validity.u8");
        write_ones(&tmp.join(&validity), probes)?;
        let convention = convention.expect("at least one run");
        let meta = VolumeMeta {
            dims: h.dims,
            origin: h.origin,
            spacing: h.spacing,
            convention: serde_json::to_value(crate::io::native_json::convention_to_doc(
                &convention,
            ))
            .unwrap_or(serde_json::Value::Null),
            valid: None,
            mono_chroma: chroma,
            layout: Default::default(),
        };
        let mut m = volume_manifest(
            to,
            &meta,
            storage,
            container,
            opts.profile.name(),
            entries,
            Some(validity),
            &pstats,
            None,
            None,
        );
        let name = format!("{stem}.json");
        let path = tmp.join(&name);
        write_manifest(&path, &m)?;
        // The error, measured from the files by the streaming validate.
        let v = crate::validate_stream::plan(
            &self.input,
            Some(FormatKind::NativeBin),
            &opts.read,
            &path,
            &m,
        )?
        .ok_or_else(|| Error::Numeric("a streamed pack that validate cannot stream".into()))?;
        let (err, _) = v.measure(self.signal, opts.directions, &[])?;
        m.error = Some(err);
        m.left_out = Some(left_out_record(
            to,
            0,
            chroma,
            slots.len(),
            textures.len(),
            written,
            storage,
            1,
        ));
        write_manifest(&path, &m)?;
        set.commit(&name, &[&self.input])?;
        Ok((dir.join(name), m))
    }
}

/// Writes `n` bytes of 1 to `path`, a chunk at a time.
fn write_ones(path: &Path, n: usize) -> Result<()> {
    let chunk = vec![1u8; IO_BUFFER.min(n.max(1))];
    let mut f = File::create(path).map_err(|e| Error::io(path, e))?;
    let mut left = n;
    while left > 0 {
        let k = left.min(chunk.len());
        f.write_all(&chunk[..k]).map_err(|e| Error::io(path, e))?;
        left -= k;
    }
    f.sync_all().map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::codec::{PackOptions, Storage};
    use crate::pack::pipeline::pack_file;
    use crate::probe::{Convention, ProbeVolume};

    /// Few directions keep the debug-profile test quick; both paths use the same.
    const DIRS: usize = 24;

    /// Deterministic values in [0, 1) (xorshift64*).
    fn values(seed: u64, n: usize) -> Vec<f32> {
        let mut x = seed | 1;
        (0..n)
            .map(|_| {
                x ^= x >> 12;
                x ^= x << 25;
                x ^= x >> 27;
                (x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
            })
            .collect()
    }

    /// A 6×9×5 SH3 volume (9 rows: bands of 4, 4 and 1) as PPVOL, every probe valid
    /// unless `invalid`; `grey` makes every probe's three channels equal (a single
    /// chroma); coefficient 8 is 0.25 everywhere (a constant SH texture).
    fn volume(path: &Path, grey: bool, invalid: bool) {
        let dims = [6u32, 9, 5];
        let n = 6 * 9 * 5;
        let mut c = values(29, n * 27);
        for (i, v) in c.iter_mut().enumerate() {
            // A positive DC term and smaller higher bands: a plausible radiance.
            *v = match i % 27 {
                0..3 => 1.0 + *v,
                24..27 => 0.25,
                _ => 0.3 * (*v - 0.5),
            };
        }
        if grey {
            for p in c.chunks_exact_mut(3) {
                p[1] = p[0];
                p[2] = p[0];
            }
        }
        let set = ProbeSet::new("sh3", Convention::canonical(), c, 27, None).unwrap();
        let valid = (0..n).map(|i| !invalid || i % 23 != 5).collect();
        let v =
            ProbeVolume::new(set, dims, [0.5; 3], [0.25; 3], AxisOrder::Xyz, valid, path).unwrap();
        native_bin::write(path, &ProbeData::Volume(v), false).unwrap();
    }

    fn opts(encoding: &str, storage: Storage, container: &str) -> PackFileOptions {
        PackFileOptions {
            pack: PackOptions {
                storage,
                bc6h_profile: crate::bc6h::Bc6hProfile::Fast,
                ..PackOptions::default()
            },
            container: container.parse().unwrap(),
            directions: DIRS,
            candidates: Vec::new(),
            ..PackFileOptions::new(
                encoding.parse().unwrap(),
                storage,
                crate::codec::Profile::Fast,
            )
        }
    }

    /// Every file of a packed folder, by name.
    fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    }

    /// The same probes as our JSON format (which never streams): the in-memory path.
    fn as_json(input: &Path) -> PathBuf {
        let loaded =
            native_bin::read(input, &std::fs::read(input).unwrap(), &Default::default()).unwrap();
        let json = input.with_extension("json");
        crate::io::write(
            &json,
            FormatKind::NativeJson,
            &loaded.data,
            &Default::default(),
        )
        .unwrap();
        json
    }

    #[test]
    fn streamed_bc6h_packs_write_the_in_memory_files_for_any_run_and_thread_count() {
        same_files(
            "bc6h",
            &[
                (false, "ad-rbf", Storage::Bc6h, "dds"),
                (false, "sh3", Storage::Bc6hSigned, "ktx2"),
            ],
        );
    }

    #[test]
    fn streamed_bc1_and_float_packs_write_the_in_memory_files_for_any_run_and_thread_count() {
        same_files(
            "other",
            &[
                (false, "sh3", Storage::Bc1, "ktx2"),
                (true, "ad-rbf", Storage::Rgba16f, "dds"),
            ],
        );
    }

    #[test]
    fn a_streamed_ycocg_pack_writes_the_in_memory_files_for_any_run_and_thread_count() {
        same_files("ycocg", &[(false, "ad-ycocg", Storage::Rgba16f, "ktx2")]);
    }

    /// Packs each case (grey input, encoding, storage, container) in memory (from the
    /// JSON copy) and streamed, and compares every file.
    fn same_files(tag: &str, cases: &[(bool, &str, Storage, &str)]) {
        let d =
            std::env::temp_dir().join(format!("probepack-pstream-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for (k, &(grey, enc, storage, container)) in cases.iter().enumerate() {
            let input = d.join(format!("in{k}.ppvol"));
            volume(&input, grey, false);
            let o = opts(enc, storage, container);
            let json = as_json(&input);
            let mem = d.join(format!("mem{k}"));
            let (_, want_m) = pack_file(&json, &mem, "v", &o, &|_| {}).unwrap();
            let want = files(&mem);
            assert_eq!(want_m.mono_chroma.is_some(), grey, "case {k}");
            assert!(want.len() > 2, "case {k}: textures, validity and manifest");
            let Streaming::Plan(p) = plan(&input, &o).unwrap() else {
                panic!("case {k} streams")
            };
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    // Through pack_file's own dispatch (one run: the whole volume),
                    // then runs of one band (24 probes, or 6 at a slice's end) and of
                    // bands across slices.
                    let out = d.join(format!("s{k}"));
                    pack_file(&input, &out, "v", &o, &|_| {}).unwrap();
                    assert!(files(&out) == want, "case {k}, threads {threads}");
                    for run in [1, 60] {
                        let out = d.join(format!("s{k}-{run}"));
                        p.pack_runs(&out, "v", &o, &crate::progress::silent, run)
                            .unwrap();
                        let got = files(&out);
                        for ((gn, gb), (wn, wb)) in got.iter().zip(&want) {
                            assert!(
                                gn == wn && gb == wb,
                                "case {k}, run {run}, threads {threads}: {gn} vs {wn}"
                            );
                        }
                        assert_eq!(got.len(), want.len());
                    }
                });
            }
            // The constant SH coefficient is left out, recorded as such.
            if enc == "sh3" {
                assert_eq!(want_m.stats.constant_textures, 1, "case {k}");
            }
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn invalid_probes_and_whole_volume_options_pack_in_memory_and_say_why() {
        let d = std::env::temp_dir().join(format!("probepack-pstream-no-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let input = d.join("in.ppvol");
        volume(&input, false, true);
        let o = opts("ad-rbf", Storage::Bc6h, "dds");
        let Streaming::InMemory(Some(why)) = plan(&input, &o).unwrap() else {
            panic!("invalid probes do not stream")
        };
        assert!(why.contains("invalid probes"), "{why}");
        // The in-memory path packs it, as it packs the JSON copy.
        let (_, m) = pack_file(&input, &d.join("a"), "v", &o, &|_| {}).unwrap();
        assert!(m.left_out.unwrap().invalid_probes_filled > 0);
        let json = as_json(&input);
        pack_file(&json, &d.join("b"), "v", &o, &|_| {}).unwrap();
        assert!(files(&d.join("a")) == files(&d.join("b")));
        volume(&input, false, false);
        let nn = PackFileOptions {
            nonnegative: true,
            ..o.clone()
        };
        assert!(matches!(
            plan(&input, &nn).unwrap(),
            Streaming::InMemory(Some(_))
        ));
        assert!(matches!(
            plan(&json, &o).unwrap(),
            Streaming::InMemory(None)
        ));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
