//! `probepack pack`: read, convert, pack, write, then decode the written files and
//! measure the error the packing added.

use super::evaluate::{evaluate_candidate, Against};
use super::manifest::{read_packed, write_manifest, write_packed, VolumeMeta};
use super::records::{Manifest, PackError};
use super::{PackOptions, PackedTexture, Profile, Storage};
use crate::budget::Budget;
use crate::container::ContainerKind;
use crate::encoding::Encoding;
use crate::error::Error;
use crate::error::Result;
use crate::io::{self, FormatKind, ProbeData, ReadOptions};
use crate::metrics::{compare_probes, summarize, DirectionSet};
use std::path::{Path, PathBuf};

/// Options of [`pack_file`].
#[derive(Debug, Clone)]
pub struct PackFileOptions {
    /// Input format (detected when `None`).
    pub from: Option<FormatKind>,
    /// Reader options.
    pub read: ReadOptions,
    /// Target encoding.
    pub encoding: Encoding,
    /// Encoder settings.
    pub pack: PackOptions,
    /// The texture file type.
    pub container: ContainerKind,
    /// The profile `pack` was built from, recorded in the manifest.
    pub profile: Profile,
    /// Directions per probe for the error measurement.
    pub directions: usize,
    /// Error budget: choose the cheapest of `candidates` that meets it.
    pub budget: Option<Budget>,
    /// Candidates for the budget search (encoding, storage).
    pub candidates: Vec<(Encoding, Storage)>,
    /// Choose per brick of this many probes per side instead of per volume
    /// (`pack::bricks`); needs `budget`.
    pub per_brick: Option<u32>,
    /// Signal to store (default: [`crate::signal::default_signal`] over the encoding, or
    /// over every budget candidate: one signal for the whole volume).
    pub signal: Option<crate::signal::StoredSignal>,
    /// Fit non-negative coefficients ([`crate::stability::nnls::nonnegative_fit`]): the
    /// encoding must support it; with a budget, every candidate that supports it is
    /// also tried with the non-negative fit (a budget dimension). Not with `per_brick`.
    pub nonnegative: bool,
    /// The textures' layout ([`super::Layout`]): per lobe, or antipodal pairs in
    /// double-depth textures (`pack::antipodal`; not with `budget` or `per_brick`).
    pub layout: super::Layout,
}

impl PackFileOptions {
    /// A pack of `encoding` into `storage` with `profile` (its codec settings,
    /// [`PackOptions::with_profile`], linear BC1 transfer) and the defaults of `probepack
    /// pack` otherwise: the input format detected, the default reader options, DDS files,
    /// [`crate::metrics::DEFAULT_DIRECTIONS`] directions, no budget (and the default
    /// candidates for one), per volume, the default signal, a least-squares fit.
    pub fn new(encoding: Encoding, storage: Storage, profile: Profile) -> PackFileOptions {
        PackFileOptions {
            from: None,
            read: ReadOptions::default(),
            encoding,
            pack: PackOptions::with_profile(storage, profile, crate::codec::Transfer::Linear),
            container: ContainerKind::Dds,
            profile,
            directions: crate::metrics::DEFAULT_DIRECTIONS,
            budget: None,
            candidates: default_candidates(),
            per_brick: None,
            signal: None,
            nonnegative: false,
            layout: super::Layout::PerLobe,
        }
    }
}

/// The budget search's default candidates: every default encoding
/// ([`crate::encoding::default_candidates`]) × every storage ([`Storage::ALL`]).
pub fn default_candidates() -> Vec<(Encoding, Storage)> {
    crate::encoding::default_candidates()
        .into_iter()
        .flat_map(|e| Storage::ALL.iter().map(move |s| (e.clone(), *s)))
        .collect()
}

/// One budget candidate written `ENCODING:TEXTURE` (`pack --candidates`).
pub fn parse_candidate(s: &str) -> Result<(Encoding, Storage)> {
    let (e, t) = s
        .split_once(':')
        .ok_or_else(|| Error::input("<argument --candidates>", "", "ENCODING:TEXTURE", s))?;
    Ok((e.parse()?, t.parse()?))
}

/// A probe set becomes an N × 1 × 1 volume; a volume keeps its grid.
pub fn volume_meta(data: &ProbeData) -> VolumeMeta {
    let convention = serde_json::to_value(crate::io::native_json::convention_to_doc(
        &data.set().convention,
    ))
    .unwrap_or(serde_json::Value::Null);
    match data {
        ProbeData::Volume(v) => VolumeMeta {
            dims: v.dims,
            origin: v.origin,
            spacing: v.spacing,
            convention,
            valid: Some(v.valid.clone()),
            mono_chroma: None,
            layout: super::Layout::PerLobe,
        },
        ProbeData::Set(s) => VolumeMeta {
            dims: [s.probe_count() as u32, 1, 1],
            origin: [0.0; 3],
            spacing: [1.0; 3],
            convention,
            valid: None,
            mono_chroma: None,
            layout: super::Layout::PerLobe,
        },
    }
}

/// The error of a packing, measured from the files at `manifest_path` against the
/// converted float coefficients and the input; with `between` (the input is a volume,
/// not a probe set) also between probes (`pack::between`).
pub fn measure_packed(
    manifest_path: &Path,
    input_enc: &Encoding,
    input: &[f32],
    converted: &[f32],
    directions: usize,
    between: bool,
) -> Result<(Manifest, PackError)> {
    measure_packed_with(
        manifest_path,
        input_enc,
        input,
        converted,
        directions,
        between,
        &crate::progress::silent,
    )
}

/// [`measure_packed`], reporting a `"measuring"` phase to `progress`: one step per
/// measurement, named by what it measured (the files decoded, between probes, then
/// the conversion, compression and total errors at the probes).
pub fn measure_packed_with(
    manifest_path: &Path,
    input_enc: &Encoding,
    input: &[f32],
    converted: &[f32],
    directions: usize,
    between: bool,
    progress: crate::progress::Progress<'_>,
) -> Result<(Manifest, PackError)> {
    let phase = crate::progress::Phase::begin(progress, "measuring", 4 + usize::from(between));
    let (m, decoded, valid) = read_packed(manifest_path)?;
    phase.step(1, "decoded the written files");
    let between = if between {
        let b = between_from_files(
            manifest_path,
            &m,
            &decoded,
            directions,
            input_enc,
            input,
            valid.as_deref(),
            &|d, t| phase.step(0, &format!("between probes: {d}/{t} points")),
        )?;
        phase.step(1, "between probes");
        b
    } else {
        None
    };
    let enc = Encoding::from_name(&m.encoding)?;
    let set = DirectionSet::fibonacci(directions);
    let v = valid.as_deref();
    let conversion = summarize(&compare_probes(&set, input_enc, input, &enc, converted, v));
    phase.step(1, "conversion error at the probes");
    let compression = summarize(&compare_probes(&set, &enc, converted, &enc, &decoded, v));
    phase.step(1, "compression error at the probes");
    let total = summarize(&compare_probes(&set, input_enc, input, &enc, &decoded, v));
    phase.step(1, "total error at the probes");
    Ok((
        m,
        PackError {
            directions,
            conversion,
            compression,
            total,
            between,
        },
    ))
}

/// The error between probes of the per-volume manifest `m` at `path` (its decoded
/// coefficients `decoded`) against `input`: the filtered value textures, times the
/// filtered scale for a normalised layout (`codec::normalised::Volume::coeffs_at`).
#[allow(clippy::too_many_arguments)]
pub fn between_from_files(
    path: &Path,
    m: &Manifest,
    decoded: &[f32],
    directions: usize,
    input_enc: &Encoding,
    input: &[f32],
    valid: Option<&[bool]>,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> Result<Option<super::records::BetweenError>> {
    let fs = super::between::FilterSet::from_manifest(path, m)?;
    Ok(if m.probe_scale.is_some() {
        let vol = crate::codec::normalised::Volume::read(path, m, fs, decoded.to_vec())?;
        vol.between(directions, input_enc, input, valid)
    } else {
        super::between::measure_volume_with(directions, input_enc, input, m.dims, valid, &fs, tick)
    })
}

pub use super::prepare::{prepare, Prepared, CHROMA_TOL};
pub use super::records::{BudgetRecord, LeftOut, PerBrickTried, Tried};

/// The signal `pack` stores for `data` (canonical) with `opts`.
fn stored_signal(data: &ProbeData, opts: &PackFileOptions) -> Result<crate::signal::StoredSignal> {
    if let Some(s) = opts.signal {
        return Ok(s);
    }
    let targets = match &opts.budget {
        Some(_) => opts
            .candidates
            .iter()
            .map(|(e, _)| e.clone())
            .collect::<Vec<_>>(),
        None => vec![opts.encoding.clone()],
    };
    Ok(crate::signal::default_signal(
        &data.set().convention,
        &targets,
    ))
}

/// Reads `input`, converts it to `opts.encoding` (or, with a budget, to the cheapest
/// candidate that meets it), leaves out what the scene does not need, packs it into
/// `dir` (textures and `{stem}.json`), decodes the written files and records the
/// measured error in the manifest. Returns the manifest path and the manifest.
/// `progress` gets the steps of every phase (probes converted; with a budget,
/// candidates measured and bricks decided): [`pack_file_with`] tells them apart.
pub fn pack_file(
    input: &Path,
    dir: &Path,
    stem: &str,
    opts: &PackFileOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(PathBuf, Manifest)> {
    pack_file_with(input, dir, stem, opts, &|e| {
        if let crate::progress::Event::Advance { n, .. } = e {
            progress(n as usize)
        }
    })
}

/// [`pack_file`] with its phases reported to `progress`: `"probes"` (the conversion),
/// or with a budget `"candidates"` (each measured, cheapest first, until one meets the
/// budget; per volume also with `--per-brick`, for comparison) and `"bricks"`.
pub fn pack_file_with(
    input: &Path,
    dir: &Path,
    stem: &str,
    opts: &PackFileOptions,
    progress: crate::progress::Progress<'_>,
) -> Result<(PathBuf, Manifest)> {
    if !super::manifest::is_plain_name(stem) || stem.starts_with('.') {
        return Err(Error::input(
            "<argument --name>",
            "",
            "a plain file name stem (no folder, no `..`, not absolute, not hidden)",
            stem,
        ));
    }
    crate::metrics::check_directions("<argument --directions>", opts.directions)?;
    // A PPVOL volume packs a run of probes at a time where it can (`pack::stream`).
    if let super::stream::Streaming::Plan(p) = super::stream::plan(input, opts)? {
        return p.pack(dir, stem, opts, progress);
    }
    let loaded = io::read(input, opts.from, &opts.read)?;
    let data = crate::convert::canonical(loaded.data)?;
    let signal = stored_signal(&data, opts)?;
    let data = crate::signal::to_signal(data, signal)?;
    let input_enc = data.set().encoding.clone();
    let input_coeffs = data.set().coeffs.clone();
    let meta0 = volume_meta(&data);
    let probes = data.set().probe_count();
    if opts.nonnegative && opts.per_brick.is_some() {
        return Err(Error::input(
            "<argument --nonnegative>",
            "",
            "a per-volume pack (not with --per-brick)",
            "--per-brick",
        ));
    }
    if opts.layout == super::Layout::Antipodal {
        let with = if opts.per_brick.is_some() {
            Some("--per-brick")
        } else {
            opts.budget.as_ref().map(|_| "--budget")
        };
        if let Some(w) = with {
            return Err(Error::input(
                "<argument --layout>",
                "",
                "antipodal for one encoding (not with --budget or --per-brick)",
                w,
            ));
        }
        super::antipodal::pairs(&opts.encoding).map_err(|e| {
            Error::input(
                "<argument --layout>",
                "",
                "an encoding with antipodal lobes",
                e.to_string(),
            )
        })?;
    }
    // Between probes is measured on volumes (a probe set has no grid).
    let is_volume = matches!(data, ProbeData::Volume(_));
    if let Some(b) = opts.budget.as_ref().filter(|b| b.has_between()) {
        let (pts, _) = super::between::sample_points(meta0.dims, meta0.valid.as_deref());
        if !is_volume || pts.is_empty() {
            return Err(Error::input(
                "<argument --budget>",
                b.limits
                    .iter()
                    .find(|l| l.at == crate::metrics::Site::Between)
                    .map(|l| l.key())
                    .unwrap_or_default(),
                "a volume input with a cell whose corner probes are valid (between limits are measured inside cells)",
                if is_volume { "no such cell" } else { "a probe set (no grid)" },
            ));
        }
    }
    if let Some(size) = opts.per_brick {
        super::bricks::BrickGrid::new(meta0.dims, size)?;
        if let Some((e, st)) = opts
            .candidates
            .iter()
            .find(|(_, st)| st.normalised().is_some())
        {
            return Err(Error::input(
                "<argument --candidates>",
                format!("{}:{}", e.name(), st.name()),
                "storages of per-brick atlases (a normalised layout is per volume only)",
                st.name(),
            ));
        }
    }
    if opts.per_brick.is_some() && opts.budget.is_none() {
        return Err(Error::input(
            "<argument --per-brick>",
            "",
            "--budget (bricks are chosen against a budget)",
            "no budget",
        ));
    }
    if opts.per_brick.is_none() {
        if let Some(l) = opts
            .budget
            .as_ref()
            .and_then(|b| b.limits.iter().find(|l| l.per_brick))
        {
            return Err(Error::input(
                "<argument --budget>",
                l.key(),
                "--per-brick (a brick- limit caps each brick)",
                "no --per-brick",
            ));
        }
    }
    // Per brick: the allocation over bricks is written only when it needs fewer bytes
    // than the per-volume choice; otherwise the per-volume choice is, with the
    // per-brick figure recorded beside it.
    let mut searched: Option<(BudgetRecord, Chosen)> = None;
    if let (Some(size), Some(budget)) = (opts.per_brick, opts.budget.as_ref()) {
        let per_volume = search_budget_packed(
            &input_enc,
            &input_coeffs,
            &meta0,
            budget,
            &opts.candidates,
            &opts.pack,
            opts.directions,
            false,
            progress,
        );
        let pv_bytes = per_volume
            .as_ref()
            .ok()
            .map(|(r, _)| r.tried[r.chosen].bytes_per_probe);
        let bp = super::bricks::pack_bricks(
            &input_enc,
            &input_coeffs,
            meta0.dims,
            meta0.valid.as_deref(),
            size,
            budget,
            &opts.candidates,
            &opts.pack,
            opts.directions,
            pv_bytes,
            progress,
        );
        // A shader must bind every atlas: over the stage limit, per brick is refused
        // (its bytes still recorded).
        let over_limit = bp.as_ref().ok().and_then(|b| {
            let groups: Vec<(String, usize)> = (b.manifest.groups.iter().zip(&b.textures))
                .map(|(g, t)| (format!("{}/{}", g.encoding, g.storage), t.len()))
                .collect();
            crate::shader::check_texture_limit(&groups).err()
        });
        match bp {
            Ok(bp)
                if over_limit.is_none()
                    && pv_bytes.is_none_or(|v| bp.manifest.bytes_per_probe < v) =>
            {
                let set = crate::fsio::OutputSet::create(dir, stem)?;
                let (_, m) = pack_file_bricks(
                    set.path(),
                    stem,
                    opts,
                    &input_enc,
                    &input_coeffs,
                    &meta0,
                    bp,
                    is_volume,
                    progress,
                )?;
                let name = format!("{stem}.json");
                set.commit(&name, &[input])?;
                return Ok((dir.join(name), m));
            }
            bp => {
                let (mut rec, chosen) = match per_volume {
                    Ok(pv) => pv,
                    // Neither meets the budget: the per-brick error names the brick
                    // (or the texture limit that refused it).
                    Err(e) => return Err(bp.err().or(over_limit).unwrap_or(e)),
                };
                rec.per_brick = Some(PerBrickTried {
                    size,
                    bytes_per_probe: bp.as_ref().ok().map(|b| b.manifest.bytes_per_probe),
                    failed: bp.err().or(over_limit).map(|e| e.to_string()),
                });
                searched = Some((rec, chosen));
            }
        }
    }
    let (to, storage, record, data, prep, (textures, scale), stats) = match &opts.budget {
        None => {
            let to = opts.encoding.clone();
            let phase = crate::progress::Phase::begin(progress, "probes", probes);
            let (mut data, _conv) =
                crate::convert::convert_data(data, &to, &|n| phase.step(n, ""))?;
            drop(phase);
            if opts.nonnegative {
                let mut c = data.set().coeffs.clone();
                crate::stability::nnls::nonnegative_fit(&to, &mut c).map_err(|e| {
                    Error::input(
                        "<argument --nonnegative>",
                        "",
                        "an encoding it supports",
                        e.to_string(),
                    )
                })?;
                data = crate::convert::with_coeffs(data, &to, c)?;
            }
            let prep = prepare(&to, &data.set().coeffs, meta0.dims, meta0.valid.as_deref())
                .with_layout(opts.layout)
                .map_err(|e| {
                    Error::input(
                        "<argument --layout>",
                        "",
                        "a layout this volume has",
                        e.to_string(),
                    )
                })?;
            let (textures, scale, stats) = if opts.pack.storage.normalised().is_some() {
                if opts.layout != super::Layout::PerLobe {
                    return Err(Error::input(
                        "<argument --layout>",
                        "",
                        "per-lobe with a normalised storage (its scale texture has no antipodal form)",
                        opts.layout.name(),
                    ));
                }
                let ev = evaluate_candidate(&prep, meta0.dims, &opts.pack, None)?;
                (ev.textures, ev.scale, ev.stats)
            } else {
                let (t, s) = prep.pack(meta0.dims, &opts.pack)?;
                (t, None, s)
            };
            (
                to,
                opts.pack.storage,
                None,
                data,
                prep,
                (textures, scale),
                stats,
            )
        }
        Some(b) => {
            let (rec, chosen) = match searched.take() {
                Some(x) => x,
                None => search_budget_packed(
                    &input_enc,
                    &input_coeffs,
                    &meta0,
                    b,
                    &opts.candidates,
                    &opts.pack,
                    opts.directions,
                    opts.nonnegative,
                    progress,
                )?,
            };
            let t = &rec.tried[rec.chosen];
            let storage = Storage::from_name(&t.storage)?;
            let to = chosen.prep.encoding.clone();
            let data = crate::convert::with_coeffs(data, &to, chosen.converted)?;
            (
                to,
                storage,
                Some(rec),
                data,
                chosen.prep,
                (chosen.textures, chosen.scale),
                chosen.stats,
            )
        }
    };
    let converted = &data.set().coeffs;
    let mut meta = volume_meta(&data);
    meta.mono_chroma = prep.chroma;
    meta.layout = prep.layout;
    // The set is written, measured and completed in a temporary folder, then moved
    // into `dir` as a whole with the manifest last.
    let set = crate::fsio::OutputSet::create(dir, stem)?;
    let (path, _) = write_packed(
        set.path(),
        stem,
        &to,
        &meta,
        storage,
        opts.container.name(),
        opts.profile.name(),
        &textures,
        scale.as_ref(),
        &stats,
        None,
    )?;
    let (mut m, err) = measure_packed_with(
        &path,
        &input_enc,
        &input_coeffs,
        converted,
        opts.directions,
        is_volume,
        progress,
    )?;
    debug_assert_eq!(m.probes(), probes);
    m.error = Some(err);
    m.left_out = Some(prep.left_out(&textures, storage));
    m.budget = record;
    write_manifest(&path, &m)?;
    let name = format!("{stem}.json");
    set.commit(&name, &[input])?;
    Ok((dir.join(name), m))
}

/// Measures candidates cheapest first (bytes per probe after leave-outs, then values
/// fetched per lookup, then candidate order) and stops at the first whose decoded textures meet `budget`. An error when
/// none does.
pub fn search_budget(
    input_enc: &Encoding,
    input: &[f32],
    meta: &super::manifest::VolumeMeta,
    budget: &Budget,
    candidates: &[(Encoding, Storage)],
    pack_opts: &PackOptions,
    directions: usize,
) -> Result<BudgetRecord> {
    search_budget_packed(
        input_enc,
        input,
        meta,
        budget,
        candidates,
        pack_opts,
        directions,
        false,
        &crate::progress::silent,
    )
    .map(|(r, _)| r)
}

/// The chosen candidate of a budget search, as packed during the search.
struct Chosen {
    prep: Prepared,
    converted: Vec<f32>,
    textures: Vec<PackedTexture>,
    scale: Option<crate::codec::normalised::Scale>,
    stats: super::PackStats,
}

/// [`search_budget`], also returning the chosen candidate's packing (so it is not
/// packed again); each candidate measured is a step of a `"candidates"` phase. With
/// `nonnegative`, each candidate whose encoding supports a non-negative fit is tried
/// twice: least squares first, then non-negative.
#[allow(clippy::too_many_arguments)]
fn search_budget_packed(
    input_enc: &Encoding,
    input: &[f32],
    meta: &super::manifest::VolumeMeta,
    budget: &Budget,
    candidates: &[(Encoding, Storage)],
    pack_opts: &PackOptions,
    directions: usize,
    nonnegative: bool,
    progress: crate::progress::Progress<'_>,
) -> Result<(BudgetRecord, Chosen)> {
    let valid = meta.valid.as_deref();
    let probes = input.len() / input_enc.coeffs_per_probe();
    let against = Against {
        encoding: input_enc,
        coeffs: input,
        valid,
        directions,
        probes: true,
        between: budget.has_between(),
    };
    // Convert and prepare each encoding (and fit) once; order candidates by cost.
    let mut preps: Vec<(Prepared, Vec<f32>, f64, bool)> = Vec::new();
    let mut order: Vec<(f64, f64, usize, Storage)> = Vec::new();
    for (enc, st) in candidates {
        let nn_ok = nonnegative && crate::stability::nnls::supports_nonnegative(enc);
        for nn in [false, true].into_iter().filter(|&nn| !nn || nn_ok) {
            let k = match preps
                .iter()
                .position(|(p, _, _, f)| p.encoding.name() == enc.name() && *f == nn)
            {
                Some(k) => k,
                None => {
                    let conv = crate::encoding::Converter::new(input_enc, enc);
                    let mut c = vec![0.0f32; probes * enc.coeffs_per_probe()];
                    conv.apply_par(input, &mut c, &|_| {});
                    if nn {
                        crate::stability::nnls::nonnegative_fit(enc, &mut c)?;
                    }
                    let ns = crate::lookup::lookup_ns(enc, 50_000);
                    preps.push((prepare(enc, &c, meta.dims, valid), c, ns, nn));
                    preps.len() - 1
                }
            };
            let bytes = st.bytes_per_probe(preps[k].0.slots.len());
            order.push((bytes, preps[k].2, k, *st));
        }
    }
    // Ties in bytes go to fewer values fetched per lookup, then to candidate order: a
    // deterministic lookup cost, so the same input packs to the same bytes (the measured
    // time is recorded, not used to choose).
    order.sort_by(|a, b| {
        a.0.total_cmp(&b.0).then(
            preps[a.2]
                .0
                .encoding
                .fetches_per_lookup()
                .cmp(&preps[b.2].0.encoding.fetches_per_lookup()),
        )
    });
    let mut tried = Vec::new();
    let phase = crate::progress::Phase::begin(progress, "candidates", order.len());
    for (bytes, ns, k, st) in order {
        let (prep, _, _, nn) = &preps[k];
        let ev = evaluate_candidate(
            prep,
            meta.dims,
            &PackOptions {
                storage: st,
                ..*pack_opts
            },
            Some(&against),
        )?;
        let s = ev
            .probes
            .expect("the budget search summarises every candidate at the probes");
        let between = ev.between.map(|b| b.total);
        let measured: Vec<f64> = budget
            .limits
            .iter()
            .map(|l| Budget::value(l, &s, between.as_ref()).unwrap_or(f64::NAN))
            .collect();
        let met = budget.met_at(&s, between.as_ref());
        phase.step(1, &format!("{} {}", prep.encoding.name(), st.name()));
        tried.push(Tried {
            encoding: prep.encoding.name().into(),
            storage: st.name().into(),
            bytes_per_probe: ev.bytes_per_probe.min(bytes),
            lookup_ns: ns,
            met,
            measured,
            nonnegative: *nn,
        });
        if met {
            let chosen = tried.len() - 1;
            let (prep, converted, _, _) = preps.swap_remove(k);
            return Ok((
                BudgetRecord {
                    budget: budget.clone(),
                    tried,
                    chosen,
                    per_brick: None,
                },
                Chosen {
                    prep,
                    converted,
                    textures: ev.textures,
                    scale: ev.scale,
                    stats: ev.stats,
                },
            ));
        }
    }
    let best = tried
        .iter()
        .map(|t| t.measured.clone())
        .next()
        .unwrap_or_default();
    Err(Error::input(
        "<argument --budget>",
        "",
        format!(
            "a budget some candidate meets ({} candidates tried)",
            tried.len()
        ),
        format!("every candidate over it (cheapest measured {best:?})"),
    ))
}

/// The `--per-brick` branch of [`pack_file`]: writes the allocation `bp`.
#[allow(clippy::too_many_arguments)]
fn pack_file_bricks(
    dir: &Path,
    stem: &str,
    opts: &PackFileOptions,
    input_enc: &Encoding,
    input: &[f32],
    meta: &VolumeMeta,
    bp: super::bricks::BrickPack,
    between: bool,
    progress: crate::progress::Progress<'_>,
) -> Result<(PathBuf, Manifest)> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut bm = bp.manifest;
    for (g, texs) in bm.groups.iter_mut().zip(bp.textures) {
        for (mut mt, tex) in texs {
            let file = format!(
                "{stem}_{}_{}_{}.{}",
                g.encoding,
                g.storage,
                mt.slot.name,
                opts.container.name()
            );
            crate::container::write_texture(&dir.join(&file), &tex)?;
            mt.file = Some(file);
            g.textures.push(mt);
        }
    }
    let validity = super::manifest::write_validity(dir, stem, meta.valid.as_deref())?;
    let probes = meta.dims.iter().map(|&d| d as usize).product::<usize>();
    let full = opts
        .candidates
        .iter()
        .map(|(e, st)| super::layout(e).len() as f64 * st.bytes_per_texel())
        .fold(0.0f64, f64::max);
    let left_out = LeftOut {
        invalid_probes_filled: bp.filled,
        single_chroma: None,
        textures_saved_by_chroma: 0,
        constant_textures: 0,
        constant_bricks: bm.constant_bricks,
        full_bytes_per_probe: full,
        bytes_per_probe: bm.bytes_per_probe,
    };
    let mut m = Manifest {
        probepack_manifest: super::manifest::MANIFEST_VERSION,
        encoding: "per-brick".into(),
        coeffs_per_probe: 0,
        color_space: "per-brick".into(),
        dims: meta.dims,
        origin: meta.origin,
        spacing: meta.spacing,
        probe_order: "x fastest, then y, then z".into(),
        convention: meta.convention.clone(),
        storage: "per-brick".into(),
        container: opts.container.name().into(),
        profile: opts.profile.name().into(),
        textures: Vec::new(),
        validity,
        stats: bp.stats,
        error: None,
        mono_chroma: None,
        left_out: Some(left_out),
        budget: None,
        bricks: Some(bm),
        shader: None,
        probe_scale: None,
        layout: None,
    };
    let path = dir.join(format!("{stem}.json"));
    m.shader = Some(crate::shader::brick_entry(&m, &path)?);
    write_manifest(&path, &m)?;
    // Measure from the files.
    let phase = crate::progress::Phase::begin(progress, "measuring", 2);
    let (m2, vol, valid) = read_packed_bricks(&path)?;
    phase.step(1, "decoded the written files");
    let (err, _) = super::bricks::volume_error(
        opts.directions,
        input_enc,
        input,
        &vol,
        valid.as_deref(),
        between,
    )?;
    phase.step(1, "errors at and between the probes, every stored copy");
    drop(phase);
    debug_assert_eq!(m2.probes(), probes);
    m.error = Some(err);
    write_manifest(&path, &m)?;
    Ok((path, m))
}

/// Reads a per-brick packed volume: the manifest, the decoded bricks and the validity
/// flags.
pub fn read_packed_bricks(
    path: &Path,
) -> Result<(Manifest, super::bricks::BrickVolume, Option<Vec<bool>>)> {
    let m = Manifest::read(path)?;
    let b = m
        .bricks
        .as_ref()
        .ok_or_else(|| Error::input(path, "bricks", "a per-brick manifest", "no bricks section"))?;
    let vol = super::bricks::read_bricks(path, m.dims, b)?;
    let valid = super::manifest::read_validity(path, &m)?;
    Ok((m, vol, valid))
}
