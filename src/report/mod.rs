//! `probepack report`: for every candidate encoding × storage, the error of the
//! conversion and of the compression (and against ground truth when the input has
//! more than the target: an HDR map's exact irradiance), the run time of each step, the
//! lookup cost, the bytes per probe, and the Pareto fronts of error against lookup cost
//! and against bytes. Outputs: terminal table, JSON (`formats/report-json.md`), CSV,
//! Markdown, an SVG plot and PNG heat maps.

mod gpu;
mod input;
mod output;

pub use input::ENVMAP_FROM;
pub use output::write_outputs;

pub use crate::codec::normalised::Normalised;
pub use crate::codec::peers::Peer;
use crate::encoding::{Converter, Encoding};
use crate::envmap::EnvMap;
use crate::error::Result;
use crate::metrics::{probe_error, DirectionSet, ProbeError, Sampler, Summary};
use crate::pack::{self, PackOptions, Storage};
use crate::probe::{Convention, ProbeSet};
use crate::signal::StoredSignal;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// What is being reported on.
#[derive(Debug, Clone)]
// One value per report: the size difference of the variants does not matter.
#[allow(clippy::large_enum_variant)]
pub enum Input {
    /// Probes in some encoding (a set is an N × 1 × 1 volume).
    Probes {
        /// Encoding of `coeffs`.
        encoding: Encoding,
        /// Probe-major coefficients.
        coeffs: Vec<f32>,
        /// Grid size.
        dims: [u32; 3],
        /// Validity per probe (`None` = all valid). `Some` marks a volume: only then
        /// is the error between probes measured (a probe set has no grid).
        valid: Option<Vec<bool>>,
        /// What the coefficients store (signal, scale; canonical frame for SH).
        convention: Convention,
    },
    /// An HDR environment map: one probe whose ground truth is its exact irradiance.
    EnvMap(Box<EnvMap>),
}

/// One storage × profile (or engine peer layout) of a candidate encoding: its name,
/// profile, decoded coefficients, compression ms, bytes per probe written, error between
/// probes (volumes; not measured for the engine layouts).
type Stored = (
    &'static str,
    Option<&'static str>,
    Vec<f32>,
    f64,
    f64,
    Option<crate::pack::between::BetweenError>,
);
/// The report's storage name of `st` in the antipodal layout.
fn antipodal_name(st: Storage) -> &'static str {
    match st {
        Storage::Bc6h => "antipodal-bc6h",
        Storage::Bc6hSigned => "antipodal-bc6h-signed",
        Storage::Bc1 => "antipodal-bc1",
        Storage::Rgba16f => "antipodal-rgba16f",
        Storage::Rgba32f => "antipodal-rgba32f",
        Storage::R11g11b10f => "antipodal-r11g11b10f",
        Storage::Rgb9e5 => "antipodal-rgb9e5",
        // `report` takes no normalised layout in `--storages` (they are `--normalised`).
        Storage::NormBc6h => "antipodal-norm-bc6h",
        Storage::NormBc6hSigned => "antipodal-norm-bc6h-signed",
    }
}

/// Per probe: the conversion error and, per storage, (compression, total) errors.
type ProbeErrors = Option<(ProbeError, Vec<(ProbeError, ProbeError)>)>;

/// Report settings.
#[derive(Debug, Clone)]
pub struct ReportOptions {
    /// Candidate encodings.
    pub encodings: Vec<Encoding>,
    /// Candidate storages (float = RGBA32F is always included as the reference).
    pub storages: Vec<Storage>,
    /// Directions per probe.
    pub directions: usize,
    /// Encoder settings for the compressed storages (BC1 transfer; the profiles come
    /// from `profiles`).
    pub pack: PackOptions,
    /// Encoder profiles: each compressed storage is measured once per profile.
    pub profiles: Vec<Profile>,
    /// Signal stored and measured (default: per candidate, what `convert` and `pack`
    /// store; for an HDR map, the irradiance).
    pub signal: Option<StoredSignal>,
    /// Lookups timed per candidate.
    pub lookup_samples: usize,
    /// Engine layouts measured next to the storages, for the candidate encodings they
    /// store (`sh2`: Unity APV L1; `sh3`: Unity APV L2, Unreal VLM).
    pub peers: Vec<Peer>,
    /// Per-probe normalised layouts (a scale texture times normalised values),
    /// measured once per profile, between probes included (`formats/pack-layouts.md`).
    pub normalised: Vec<Normalised>,
    /// Lookups per timed GPU pass (`gpu` column, [`crate::gpu::cost`]); 0: not timed.
    pub gpu_lookups: usize,
    /// Time the passes on a software adapter too (lavapipe: seconds of CPU per
    /// report); without it the column says why it is not timed there.
    pub gpu_software: bool,
    /// Also measure the encodings that have it in the antipodal layout (`pack --layout
    /// antipodal`): rows `antipodal-STORAGE` for every storage × profile.
    pub antipodal: bool,
    /// Render preview PNGs of each candidate of a volume through its shader
    /// ([`crate::gpu::preview`]; needs an adapter, else the report says why).
    pub preview: bool,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            encodings: crate::encoding::default_candidates(),
            storages: vec![
                Storage::Rgba32f,
                Storage::Rgba16f,
                Storage::R11g11b10f,
                Storage::Rgb9e5,
                Storage::Bc6h,
                Storage::Bc6hSigned,
                Storage::Bc1,
            ],
            directions: 512,
            pack: PackOptions::default(),
            profiles: vec![Profile::Default],
            signal: None,
            lookup_samples: 200_000,
            peers: Peer::ALL.to_vec(),
            normalised: Normalised::ALL.to_vec(),
            gpu_lookups: 0,
            gpu_software: false,
            antipodal: false,
            preview: false,
        }
    }
}

/// An encoder profile (`fast`, `default`, `best`), as `pack --profile` names it.
pub use crate::codec::Profile;

/// Whether `storage`'s encoder has profiles (the block-compressed ones).
fn has_profiles(storage: Storage) -> bool {
    storage.name().starts_with("bc")
}

/// One encoding × storage (× encoder profile for compressed storages).
#[derive(Debug, Clone, Serialize)]
pub struct Candidate {
    /// Encoding name.
    pub encoding: String,
    /// Storage name (`rgba32f` is the float reference).
    pub storage: String,
    /// Encoder profile (compressed storages; `null` for the float ones).
    pub profile: Option<String>,
    /// Signal stored and measured (`radiance`, `irradiance`, `irradiance-over-pi`).
    pub signal: String,
    /// Bytes per probe in GPU memory, as `pack` writes them (after its leave-outs).
    pub bytes_per_probe: f64,
    /// Values fetched per lookup.
    pub fetches_per_lookup: usize,
    /// Textures sampled per lookup (the worst case over directions).
    pub textures: usize,
    /// Measured CPU ns per RGB lookup (this machine, one thread, f32).
    pub lookup_ns: f64,
    /// GPU cost of the candidate's shipped shader: ns per lookup on the report's
    /// adapter and static counts (`n/a` with the reason where not measured).
    pub gpu: crate::gpu::cost::GpuCost,
    /// Conversion (or fitting) time, ms, all probes.
    pub convert_ms: f64,
    /// Compression time (encode) plus decode, ms, all probes.
    pub compress_ms: f64,
    /// Float coefficients vs the input's own reconstruction (probe input), or vs the
    /// ground truth (HDR map input).
    pub conversion: Summary,
    /// Stored (decoded) vs float coefficients.
    pub compression: Summary,
    /// Stored vs the input (or ground truth).
    pub total: Summary,
    /// Between probes, the fetches emulated (`formats/between.md`); `null` for a probe
    /// set or an HDR map (no grid).
    pub between: Option<crate::pack::between::BetweenError>,
    /// On the Pareto front of total mean rel-RMSE against lookup ns.
    pub pareto_lookup: bool,
    /// On the Pareto front of total mean rel-RMSE against bytes per probe.
    pub pareto_bytes: bool,
}

impl Candidate {
    /// `L+B`, `L`, `B` or empty: which Pareto fronts this candidate is on.
    pub fn front_label(&self) -> &'static str {
        match (self.pareto_lookup, self.pareto_bytes) {
            (true, true) => "L+B",
            (true, false) => "L",
            (false, true) => "B",
            _ => "",
        }
    }
}

/// The report.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Input description.
    pub input: String,
    /// `probes` or `envmap`.
    pub input_kind: String,
    /// Probes measured (valid ones).
    pub probes: usize,
    /// Directions per probe.
    pub directions: usize,
    /// Candidates, encodings in the order given, storages in the order given.
    pub candidates: Vec<Candidate>,
    /// Wall time of the whole report, s.
    pub seconds: f64,
    /// The adapter of the `gpu` column, or `n/a: ` and why there is none.
    pub gpu_adapter: String,
    /// Why no preview images were rendered (`null` when they were, or were not asked
    /// for).
    pub preview_na: Option<String>,
    /// Preview images per candidate (reference, packed, difference).
    #[serde(skip)]
    pub previews: Vec<(String, crate::gpu::preview::Preview)>,
    /// The worst probe per encoding (by total rel-RMSE of the float storage), for the
    /// heat maps.
    #[serde(skip)]
    pub heat: Vec<HeatProbe>,
}

/// Reference, reconstruction and error of one probe on a lat-long grid.
#[derive(Debug, Clone)]
pub struct HeatProbe {
    /// Encoding.
    pub encoding: String,
    /// Probe index.
    pub probe: usize,
    /// Lat-long size.
    pub size: (usize, usize),
    /// Reference radiance/irradiance.
    pub reference: Vec<[f32; 3]>,
    /// Reconstruction (float storage).
    pub reconstruction: Vec<[f32; 3]>,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

pub use crate::lookup::lookup_ns;

/// The input in one stored signal: its coefficients (probe input) and the reference
/// values per probe at the directions.
struct SignalInput {
    signal: StoredSignal,
    /// Probe input in `signal` (empty for an HDR map).
    coeffs: Vec<f32>,
    reference: Vec<Vec<[f64; 3]>>,
    /// An HDR map's values at the heat-map texels, computed once per signal (every
    /// encoding's heat map shows the same reference).
    heat_reference: std::sync::OnceLock<Vec<[f32; 3]>>,
}

/// The signal a candidate stores: `opts.signal`, else what `convert`/`pack` store for
/// probe input, else (HDR map) the irradiance.
fn candidate_signal(input: &Input, enc: &Encoding, opts: &ReportOptions) -> StoredSignal {
    match (opts.signal, input) {
        (Some(s), _) => s,
        (None, Input::Probes { convention, .. }) => {
            crate::signal::default_signal(convention, [enc])
        }
        (None, Input::EnvMap(_)) => StoredSignal::Irradiance,
    }
}

/// Ground-truth values of an HDR map in `signal` at `dirs`: the texel radiance, or the
/// exact irradiance (over π).
fn map_values(
    map: &EnvMap,
    signal: StoredSignal,
    dirs: &[[f64; 3]],
    tick: &(dyn Fn(usize, usize) + Sync),
) -> Vec<[f64; 3]> {
    match signal {
        StoredSignal::Radiance => dirs.iter().map(|&d| map.sample(d)).collect(),
        s => map
            .irradiance_many_with(dirs, tick)
            .into_iter()
            .map(|v| v.map(|x| x * s.scale()))
            .collect(),
    }
}

/// The input in `signal` (see [`SignalInput`]); valid probes only get references.
fn signal_input(
    input: &Input,
    signal: StoredSignal,
    set: &DirectionSet,
    valid: &[bool],
    tick: &(dyn Fn(usize, usize) + Sync),
) -> Result<SignalInput> {
    Ok(match input {
        Input::Probes {
            encoding,
            coeffs,
            convention,
            ..
        } => {
            let cpp = encoding.coeffs_per_probe();
            let data = crate::io::ProbeData::Set(ProbeSet::new(
                encoding.name(),
                *convention,
                coeffs.clone(),
                cpp,
                None,
            )?);
            let data = crate::signal::to_signal(data, signal)?;
            let coeffs = data.set().coeffs.clone();
            let s = Sampler::new(encoding, set);
            let reference = (0..valid.len())
                .into_par_iter()
                .map(|p| {
                    if valid[p] {
                        s.reconstruct(&coeffs[p * cpp..(p + 1) * cpp])
                    } else {
                        Vec::new()
                    }
                })
                .collect();
            SignalInput {
                signal,
                coeffs,
                reference,
                heat_reference: Default::default(),
            }
        }
        Input::EnvMap(map) => SignalInput {
            signal,
            coeffs: Vec::new(),
            reference: vec![map_values(map, signal, &set.dirs, tick)],
            heat_reference: Default::default(),
        },
    })
}

/// Probes per progress step of the per-probe error pass (each probe reconstructs every
/// stored candidate at every direction: about a millisecond).
const PROBE_TICK: usize = 64;

/// Runs the report.
pub fn run(input: &Input, name: &str, opts: &ReportOptions) -> Result<Report> {
    run_with(input, name, opts, &crate::progress::silent)
}

/// [`run`], reporting a `"candidates"` phase to `progress`: one step per encoding ×
/// storage × profile measured, named `"ENCODING STORAGE[ PROFILE]"`.
pub fn run_with(
    input: &Input,
    name: &str,
    opts: &ReportOptions,
    progress: crate::progress::Progress<'_>,
) -> Result<Report> {
    let start = Instant::now();
    let set = DirectionSet::fibonacci(opts.directions);
    if let Some(st) = opts.storages.iter().find(|s| s.normalised().is_some()) {
        return Err(crate::error::Error::input(
            "<argument --storages>",
            st.name(),
            "texture formats (normalised layouts are --normalised candidates)",
            st.name(),
        ));
    }
    if opts.profiles.is_empty() {
        return Err(crate::error::Error::input(
            "<argument --profiles>",
            "",
            "at least one of fast, default, best",
            "none",
        ));
    }
    let (valid, dims, kind): (Vec<bool>, [u32; 3], &'static str) = match input {
        Input::Probes {
            encoding,
            coeffs,
            dims,
            valid,
            ..
        } => {
            let n = coeffs.len() / encoding.coeffs_per_probe();
            (
                valid.clone().unwrap_or_else(|| vec![true; n]),
                *dims,
                "probes",
            )
        }
        Input::EnvMap(_) => (vec![true], [1, 1, 1], "envmap"),
    };
    let nvalid = valid.iter().filter(|&&v| v).count();
    let per_encoding: usize = opts
        .storages
        .iter()
        .map(|&st| {
            if has_profiles(st) {
                opts.profiles.len()
            } else {
                1
            }
        })
        .sum::<usize>()
        + opts.normalised.len() * opts.profiles.len();
    let antipodal_encodings = opts
        .encodings
        .iter()
        .filter(|e| opts.antipodal && pack::antipodal::pairs(e).is_ok())
        .count();
    let per_storages = per_encoding - opts.normalised.len() * opts.profiles.len();
    let phase = crate::progress::Phase::begin(
        progress,
        "candidates",
        opts.encodings.len() * per_encoding + antipodal_encodings * per_storages,
    );
    let mut gpu = gpu::GpuSide::new(opts.gpu_lookups, opts.gpu_software, opts.preview, input);
    // The input in each signal some candidate stores, computed once per signal.
    let mut signals: Vec<SignalInput> = Vec::new();
    let mut candidates = Vec::new();
    let mut heat = Vec::new();
    for enc in &opts.encodings {
        let enc = enc.clone();
        let signal = candidate_signal(input, &enc, opts);
        let si = match signals.iter().position(|x| x.signal == signal) {
            Some(i) => i,
            None => {
                let tick = |done: usize, total: usize| {
                    phase.step(
                        0,
                        &format!("reference: exact irradiance {done}/{total} normals"),
                    )
                };
                signals.push(signal_input(input, signal, &set, &valid, &tick)?);
                signals.len() - 1
            }
        };
        let sig = &signals[si];
        let reference = &sig.reference;
        if let Input::Probes { encoding, .. } = input {
            gpu.reference(encoding, &sig.coeffs, dims, Some(valid.as_slice()));
        }
        let t = Instant::now();
        phase.step(0, &format!("{}: converting", enc.name()));
        let coeffs: Vec<f32> = match input {
            Input::Probes { encoding, .. } => {
                let conv = Converter::new(encoding, &enc);
                let mut out = vec![
                    0.0f32;
                    sig.coeffs.len() / encoding.coeffs_per_probe()
                        * enc.coeffs_per_probe()
                ];
                conv.apply_par(&sig.coeffs, &mut out, &|_| {});
                out
            }
            Input::EnvMap(map) => crate::convert::envmap_coeffs_with(map, &enc, signal, &|d, t| {
                phase.step(
                    0,
                    &format!("{}: exact irradiance fit {d}/{t} normals", enc.name()),
                )
            })
            .into_iter()
            .map(|v| v as f32)
            .collect(),
        };
        let convert_ms = ms(t);
        let cpp = enc.coeffs_per_probe();
        let sampler = Sampler::new(&enc, &set);
        phase.step(0, &format!("{}: timing the CPU lookup", enc.name()));
        let lk_ns = lookup_ns(&enc, opts.lookup_samples);
        let ntex = pack::layout(&enc).len();
        // What `pack` writes: invalid probes filled, a single chroma stored once.
        let prep = pack::pipeline::prepare(&enc, &coeffs, dims, Some(valid.as_slice()));
        // Decoded coefficients and bytes per probe written, per storage × profile.
        let mut stored: Vec<Stored> = Vec::new();
        let mut gpu_costs = Vec::new();
        // With `antipodal`, the encodings that have the layout are measured in it too
        // (rows `antipodal-STORAGE`, `pack --layout antipodal`).
        let antipodal = opts
            .antipodal
            .then(|| prep.clone().with_layout(pack::Layout::Antipodal).ok())
            .flatten();
        let layouts = std::iter::once(&prep).chain(antipodal.as_ref());
        for (prep, &st) in layouts.flat_map(|p| opts.storages.iter().map(move |s| (p, s))) {
            let ap = prep.layout == pack::Layout::Antipodal;
            let st_name = if ap { antipodal_name(st) } else { st.name() };
            let profiles: Vec<Option<Profile>> = if has_profiles(st) {
                opts.profiles.iter().copied().map(Some).collect()
            } else {
                vec![None]
            };
            for pr in profiles {
                let t = Instant::now();
                let base = PackOptions {
                    storage: st,
                    ..opts.pack
                };
                let o = pr.map_or(base, |p| {
                    PackOptions::with_profile(st, p, base.bc1_transfer)
                });
                // Between probes on a volume (a probe set has no validity flags and
                // no grid); the errors at the probes are measured below, in one pass.
                let against = match input {
                    Input::Probes {
                        encoding,
                        valid: Some(v),
                        ..
                    } => Some(pack::evaluate::Against {
                        encoding,
                        coeffs: &sig.coeffs,
                        valid: Some(v),
                        directions: opts.directions,
                        probes: false,
                        between: true,
                    }),
                    _ => None,
                };
                let ev = pack::evaluate::evaluate_candidate(prep, dims, &o, against.as_ref())?;
                let label = match pr {
                    Some(p) => format!("{}_{}_{}", enc.name(), st_name, p.name()),
                    None => format!("{}_{}", enc.name(), st_name),
                };
                gpu_costs.push(gpu.candidate(&label, prep, st, dims, &ev.textures));
                stored.push((
                    st_name,
                    pr.map(|p| p.name()),
                    ev.decoded,
                    ms(t),
                    ev.bytes_per_probe,
                    ev.between,
                ));
                phase.step(
                    1,
                    &match pr {
                        Some(p) => format!("{} {} {}", enc.name(), st_name, p.name()),
                        None => format!("{} {}", enc.name(), st_name),
                    },
                );
            }
        }
        // Per-probe normalised layouts: decoded at the probes, and between them with the
        // scale and the values filtered separately, as hardware does.
        for &nl in opts.normalised.iter().filter(|n| n.applies_to(&enc)) {
            for &pr in &opts.profiles {
                let t = Instant::now();
                let o = PackOptions::with_profile(nl.values(), pr, opts.pack.bc1_transfer);
                let vol = nl.pack(&prep, dims, &o, name)?;
                let between = match input {
                    Input::Probes {
                        encoding,
                        valid: Some(v),
                        ..
                    } => vol.between(opts.directions, encoding, &sig.coeffs, Some(v)),
                    _ => None,
                };
                let bytes = vol.bytes_per_probe;
                stored.push((
                    nl.name(),
                    Some(pr.name()),
                    vol.decoded,
                    ms(t),
                    bytes,
                    between,
                ));
                gpu_costs.push(crate::gpu::cost::GpuCost::na(
                    "normalised layout: not timed by report (shader: `shader --texture norm-bc6h`)",
                ));
                phase.step(1, &format!("{} {} {}", enc.name(), nl.name(), pr.name()));
            }
        }
        // Engine layouts, quantised and decoded as the engines do.
        for &peer in opts.peers.iter().filter(|p| p.applies_to(&enc)) {
            let t = Instant::now();
            let c = peer.round_trip(&enc, &coeffs)?;
            stored.push((peer.name(), None, c, ms(t), peer.bytes_per_probe(), None));
            gpu_costs.push(crate::gpu::cost::GpuCost::na(
                "engine layout: no shipped shader",
            ));
        }
        // One pass over probes: float reconstruction once, each storage once.
        phase.step(0, &format!("{}: errors at the probes", enc.name()));
        let measured = std::sync::atomic::AtomicUsize::new(0);
        let per_probe: Vec<ProbeErrors> = (0..reference.len())
            .into_par_iter()
            .map(|p| {
                if !valid[p] {
                    return None;
                }
                let k = measured.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if k.is_multiple_of(PROBE_TICK) {
                    phase.step(
                        0,
                        &format!("{}: errors at the probes {k}/{nvalid}", enc.name()),
                    );
                }
                let f = sampler.reconstruct(&coeffs[p * cpp..(p + 1) * cpp]);
                let conv = probe_error(&set, &reference[p], &f);
                let st = stored
                    .iter()
                    .map(|(_, _, c, _, _, _)| {
                        let s = sampler.reconstruct(&c[p * cpp..(p + 1) * cpp]);
                        (
                            probe_error(&set, &f, &s),
                            probe_error(&set, &reference[p], &s),
                        )
                    })
                    .collect();
                Some((conv, st))
            })
            .collect();
        let conv_errs: Vec<Option<ProbeError>> =
            per_probe.iter().map(|x| x.as_ref().map(|x| x.0)).collect();
        let conversion = crate::metrics::summarize(&conv_errs);
        for (k, (st, profile, _, cms, bytes, between)) in stored.iter().enumerate() {
            let comp: Vec<Option<ProbeError>> = per_probe
                .iter()
                .map(|x| x.as_ref().map(|x| x.1[k].0))
                .collect();
            let tot: Vec<Option<ProbeError>> = per_probe
                .iter()
                .map(|x| x.as_ref().map(|x| x.1[k].1))
                .collect();
            candidates.push(Candidate {
                encoding: enc.name().into(),
                storage: (*st).into(),
                profile: profile.map(String::from),
                signal: signal.name().into(),
                bytes_per_probe: *bytes,
                fetches_per_lookup: enc.fetches_per_lookup(),
                textures: match (Peer::from_name(st), Normalised::from_name(st)) {
                    (Ok(p), _) => p.textures(),
                    // The value textures and the scale.
                    (_, Ok(_)) => ntex + 1,
                    // Antipodal pairs share a texture.
                    _ if st.starts_with("antipodal-") => ntex / 2,
                    _ => ntex,
                },
                lookup_ns: lk_ns,
                gpu: gpu_costs[k].clone(),
                convert_ms,
                compress_ms: *cms,
                conversion,
                compression: crate::metrics::summarize(&comp),
                total: crate::metrics::summarize(&tot),
                between: between.clone(),
                pareto_lookup: false,
                pareto_bytes: false,
            });
        }
        // Heat map of the worst probe (by conversion rel-RMSE).
        let worst = conversion.rel_rmse.worst;
        if valid.get(worst).copied().unwrap_or(false) {
            phase.step(0, &format!("{}: heat map of probe {worst}", enc.name()));
            heat.push(heat_probe(
                input,
                sig,
                &enc,
                &coeffs[worst * cpp..(worst + 1) * cpp],
                worst,
                &|d, t| phase.step(0, &format!("heat map: exact irradiance {d}/{t} normals")),
            ));
        }
    }
    mark_pareto(&mut candidates);
    let (gpu_adapter, preview_na, previews) = gpu.finish();
    Ok(Report {
        input: name.into(),
        input_kind: kind.into(),
        probes: nvalid,
        directions: opts.directions,
        candidates,
        seconds: start.elapsed().as_secs_f64(),
        gpu_adapter,
        preview_na,
        previews,
        heat,
    })
}

/// Lat-long size of the heat maps.
pub const HEAT_SIZE: (usize, usize) = (64, 32);

fn heat_probe(
    input: &Input,
    sig: &SignalInput,
    enc: &Encoding,
    probe: &[f32],
    index: usize,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> HeatProbe {
    let (w, h) = HEAT_SIZE;
    let dirs = crate::envmap::latlong_directions(w, h);
    let reference: Vec<[f32; 3]> = match input {
        Input::Probes { encoding, .. } => {
            let cpp = encoding.coeffs_per_probe();
            let p = &sig.coeffs[index * cpp..(index + 1) * cpp];
            dirs.iter()
                .map(|d| encoding.eval_rgb(p, *d).map(|v| v as f32))
                .collect()
        }
        Input::EnvMap(map) => sig
            .heat_reference
            .get_or_init(|| {
                map_values(map, sig.signal, &dirs, tick)
                    .into_iter()
                    .map(|v| v.map(|x| x as f32))
                    .collect()
            })
            .clone(),
    };
    let reconstruction = dirs
        .iter()
        .map(|d| enc.eval_rgb(probe, *d).map(|v| v as f32))
        .collect();
    HeatProbe {
        encoding: enc.name().into(),
        probe: index,
        size: (w, h),
        reference,
        reconstruction,
    }
}

/// Marks the candidates that no other candidate beats on both error and cost.
pub fn mark_pareto(c: &mut [Candidate]) {
    let err: Vec<f64> = c.iter().map(|x| x.total.rel_rmse.mean).collect();
    let look: Vec<f64> = c.iter().map(|x| x.lookup_ns).collect();
    let bytes: Vec<f64> = c.iter().map(|x| x.bytes_per_probe).collect();
    let n = c.len();
    let front = |cost: &[f64], i: usize| {
        !(0..n).any(|j| {
            j != i
                && err[j] <= err[i]
                && cost[j] <= cost[i]
                && (err[j] < err[i] || cost[j] < cost[i])
        })
    };
    for i in 0..c.len() {
        c[i].pareto_lookup = front(&look, i);
        c[i].pareto_bytes = front(&bytes, i);
    }
}

/// One column of the report tables: header, terminal width (negative = left
/// aligned) and the formatted cell.
type Column = (&'static str, i32, fn(&Candidate) -> String);

/// The columns of the terminal table and the Markdown report (the CSV holds every
/// number unformatted).
pub(crate) const COLUMNS: [Column; 18] = [
    ("encoding", -13, |c| c.encoding.clone()),
    ("storage", -12, |c| c.storage.clone()),
    ("profile", -7, |c| c.profile.clone().unwrap_or_default()),
    ("signal", -18, |c| c.signal.clone()),
    ("B/probe", 7, |c| format!("{:.1}", c.bytes_per_probe)),
    ("fetch", 5, |c| c.fetches_per_lookup.to_string()),
    ("ns/look", 7, |c| format!("{:.1}", c.lookup_ns)),
    ("gpu ns", 7, |c| c.gpu.cell()),
    ("conv rel", 9, |c| {
        format!("{:.3e}", c.conversion.rel_rmse.mean)
    }),
    ("comp rel", 9, |c| {
        format!("{:.3e}", c.compression.rel_rmse.mean)
    }),
    ("total rel", 9, |c| format!("{:.3e}", c.total.rel_rmse.mean)),
    ("p95", 9, |c| format!("{:.3e}", c.total.rel_rmse.p95)),
    ("betw rel", 9, |c| {
        c.between
            .as_ref()
            .map_or("-".into(), |b| format!("{:.3e}", b.total.rel_rmse.mean))
    }),
    ("max @probe", 15, |c| {
        format!("{:.3e} @{}", c.total.rel_rmse.max, c.total.rel_rmse.worst)
    }),
    ("RMSLE", 9, |c| format!("{:.3e}", c.total.rmsle.mean)),
    ("comp ms", 8, |c| format!("{:.1}", c.compress_ms)),
    ("neg %", 6, |c| {
        format!("{:.2}", 100.0 * c.total.negative_fraction.mean)
    }),
    ("front", 5, |c| c.front_label().to_string()),
];

/// `cells` padded to the [`COLUMNS`] widths, space separated.
fn text_row(cells: impl Iterator<Item = String>) -> String {
    let mut line = String::new();
    for (&(_, w, _), cell) in COLUMNS.iter().zip(cells) {
        if !line.is_empty() {
            line.push(' ');
        }
        let n = w.unsigned_abs() as usize;
        if w < 0 {
            line.push_str(&format!("{cell:<n$}"));
        } else {
            line.push_str(&format!("{cell:>n$}"));
        }
    }
    line.push('\n');
    line
}

/// The terminal table.
pub fn render_text(r: &Report) -> String {
    let mut s = format!(
        "{} ({}, {} probes, {} directions, {:.1} s)\n",
        r.input, r.input_kind, r.probes, r.directions, r.seconds
    );
    s.push_str(&text_row(COLUMNS.iter().map(|c| c.0.to_string())));
    for c in &r.candidates {
        s.push_str(&text_row(COLUMNS.iter().map(|col| (col.2)(c))));
    }
    s.push_str(&format!(
        "gpu ns: one compute pass of the shipped shader per lookup on {}\n",
        r.gpu_adapter
    ));
    s.push_str("rel = relative RMSE (mean over probes; p95 and max over probes of the total); betw rel: total between probes, mean over sample points (formats/between.md); front: on the Pareto front of error vs lookup ns (L) / bytes (B)\n");
    s
}
