//! `probepack convert`: read probe data in any supported format, convert it to another
//! encoding by exact least-squares cross-projection, write it in any supported format.
//!
//! SH input in an engine's convention (pre-scaled monomials, no CS phase, a z-up frame…)
//! is first brought to canonical form exactly (orthonormal CS SH, right-handed y-up),
//! keeping its signal and scale; then it is re-expressed in the stored signal
//! (`--signal`, [`crate::signal`]: radiance, irradiance or irradiance/π; exact for SH),
//! and the conversion, linear in the signal, stores that signal.

use crate::encoding::{Converter, Encoding};
use crate::error::{Error, Result};
use crate::io::{self, FormatKind, ProbeData, ReadOptions, WriteOptions};
use crate::probe::{Convention, ProbeSet};
use crate::signal::StoredSignal;
use std::path::Path;

/// Output format by file extension, for `--to-format` left out.
pub fn output_kind(path: &Path) -> Option<FormatKind> {
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
    Some(match ext.as_str() {
        "ppvol" | "bin" => FormatKind::NativeBin,
        "json" if name.ends_with(".threejs.json") => FormatKind::ThreeJs,
        "json" if name.ends_with(".unity.json") => FormatKind::UnityJson,
        "json" => FormatKind::NativeJson,
        "exr" => FormatKind::ExrVolume,
        "txt" => FormatKind::Filament,
        "gltf" => FormatKind::Gltf,
        "env" => FormatKind::BabylonEnv,
        "tres" => FormatKind::Godot,
        _ => return None,
    })
}

/// What a conversion did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ConvertReport {
    /// Probes converted.
    pub probes: usize,
    /// Input format.
    pub from_format: String,
    /// Input encoding.
    pub from_encoding: String,
    /// Output encoding.
    pub to_encoding: String,
    /// The signal the output stores ([`crate::signal::describe`]: `radiance`,
    /// `irradiance`, `irradiance-over-pi`; an engine format's own fixed one).
    pub signal: String,
    /// Largest Gram condition number among the target channels' solves.
    pub condition: f64,
    /// Whether a target Gram matrix was rank deficient (pseudo-inverse used).
    pub rank_deficient: bool,
    /// NaN/Inf values replaced (with `--sanitize`).
    pub replaced_non_finite: usize,
    /// What deringing cost, if applied.
    pub dering: Option<PolicyCost>,
    /// What the non-negative refit cost, if applied.
    pub nonnegative: Option<PolicyCost>,
    /// The conversion's exact loss per probe, `‖f_in − f_out‖ / ‖f_in‖` of the stored
    /// signal summed over R, G, B (`encoding::loss`); `None` for no probes.
    pub projection_loss: Option<crate::encoding::loss::LossSummary>,
}

pub use crate::io::canonical;

/// Converts every probe of `data` to `to` (all cores; the same bytes for any thread
/// count). `progress` receives the number of probes finished per work item.
pub fn convert_data(
    data: ProbeData,
    to: &Encoding,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(ProbeData, Converter)> {
    let data = canonical(data)?;
    let set = data.set();
    let conv = Converter::new(&set.encoding, to);
    let n = set.probe_count();
    let mut out = vec![0.0f32; n * to.coeffs_per_probe()];
    conv.apply_par(&set.coeffs, &mut out, progress);
    Ok((with_coeffs(data, to, out)?, conv))
}

/// `data` (canonical) with its coefficients replaced by `coeffs`, already converted
/// to `to` (probe-major), and its convention's basis scale set to orthonormal.
pub fn with_coeffs(data: ProbeData, to: &Encoding, out: Vec<f32>) -> Result<ProbeData> {
    let set = data.set();
    let mut convention = set.convention;
    convention.basis = crate::probe::BasisScale::Orthonormal;
    let new_set = ProbeSet::new(
        to,
        convention,
        out,
        to.coeffs_per_probe(),
        set.positions.clone(),
    )?;
    Ok(match data {
        ProbeData::Set(_) => ProbeData::Set(new_set),
        ProbeData::Volume(v) => ProbeData::Volume(crate::probe::ProbeVolume { set: new_set, ..v }),
    })
}

/// SH deringing before conversion (`--dering`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Dering {
    /// A fixed window.
    Window(crate::stability::dering::Window),
    /// Per probe and channel, the mildest window of this family that makes the SH
    /// reconstruction non-negative.
    Auto(crate::stability::dering::WindowKind),
}

impl Dering {
    /// `hanning:W`, `lanczos:W`, `auto` (= `auto-hanning`), `auto-lanczos`.
    pub fn parse(s: &str) -> Result<Dering> {
        use crate::stability::dering::{Window, WindowKind};
        let bad = || {
            Error::input(
                "<argument --dering>",
                "",
                "hanning:W, lanczos:W, auto or auto-lanczos",
                s,
            )
        };
        Ok(match s {
            "auto" | "auto-hanning" => Dering::Auto(WindowKind::Hanning),
            "auto-lanczos" => Dering::Auto(WindowKind::Lanczos),
            _ => {
                let (k, w) = s.split_once(':').ok_or_else(bad)?;
                let w: f64 = w.parse().ok().filter(|w: &f64| *w > 0.0).ok_or_else(bad)?;
                match k {
                    "hanning" => Dering::Window(Window::Hanning(w)),
                    "lanczos" => Dering::Window(Window::Lanczos(w)),
                    _ => return Err(bad()),
                }
            }
        })
    }
}

/// What a policy cost, aggregated over probes and channels.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PolicyCost {
    /// Probe-channels (dering) or probes (non-negative refit) changed.
    pub changed: usize,
    /// Mean RMS change of the signal it caused (same units as the signal).
    pub mean_rms_change: f64,
    /// Largest RMS change.
    pub max_rms_change: f64,
    /// Smallest reconstructed value before (over a 512-direction set).
    pub min_before: f64,
    /// Smallest reconstructed value after.
    pub min_after: f64,
}

/// Directions for the policies' non-negativity checks and NNLS fits.
const POLICY_DIRECTIONS: usize = 512;

/// Applies SH deringing to every probe (SH input only).
pub fn dering(data: &mut ProbeData, how: Dering) -> Result<PolicyCost> {
    use crate::stability::dering::{
        dering_sh, min_reconstruction, nonnegative_window, window_rms_change,
    };
    let set = match data {
        ProbeData::Set(s) => s,
        ProbeData::Volume(v) => &mut v.set,
    };
    let order = set.sh_order().ok_or_else(|| {
        Error::Unsupported(format!(
            "--dering of non-SH input ({})",
            set.encoding.name()
        ))
    })?;
    let dirs = crate::metrics::DirectionSet::fibonacci(POLICY_DIRECTIONS).dirs;
    let n = order * order;
    let mut cost = PolicyCost {
        min_before: f64::INFINITY,
        min_after: f64::INFINITY,
        ..Default::default()
    };
    let mut sum = 0.0;
    let cpp = set.coeffs_per_probe;
    for p in set.coeffs.chunks_exact_mut(cpp) {
        for c in 0..3 {
            let mut ch: Vec<f64> = (0..n).map(|k| p[3 * k + c] as f64).collect();
            if ch.iter().all(|&x| x == 0.0) {
                continue;
            }
            let before = min_reconstruction(&ch, order, &dirs);
            let w = match how {
                Dering::Window(w) => Some(w),
                Dering::Auto(kind) => nonnegative_window(&ch, order, kind, &dirs)
                    .map(|(w, _)| w)
                    .filter(|w| w.width().is_finite()),
            };
            if let Some(w) = w {
                let change = window_rms_change(&ch, order, w);
                dering_sh(&mut ch, order, w);
                for k in 0..n {
                    p[3 * k + c] = ch[k] as f32;
                }
                cost.changed += 1;
                sum += change;
                cost.max_rms_change = cost.max_rms_change.max(change);
            }
            cost.min_before = cost.min_before.min(before);
            cost.min_after = cost.min_after.min(min_reconstruction(&ch, order, &dirs));
        }
    }
    cost.mean_rms_change = if cost.changed > 0 {
        sum / cost.changed as f64
    } else {
        0.0
    };
    Ok(cost)
}

/// Refits every probe of converted data with non-negative least squares (targets whose
/// weights are all non-negative: ambient-cube, ad-linear, ad-cos2, ad-rbf, sgN) against
/// the source signal sampled at a 512-direction set; reports what it cost.
pub fn refit_nonnegative(source: &ProbeData, target: &mut ProbeData) -> Result<PolicyCost> {
    let src = source.set();
    let from = src.encoding.clone();
    let tset = match target {
        ProbeData::Set(s) => s,
        ProbeData::Volume(v) => &mut v.set,
    };
    let to = tset.encoding.clone();
    let b = to.channel(0).clone();
    let ok = to.space() == crate::encoding::ColorSpace::Rgb
        && matches!(
            b.kind(),
            crate::basis::Kind::AmbientCube
                | crate::basis::Kind::AdLinear
                | crate::basis::Kind::AdCos2
                | crate::basis::Kind::AdRbf { .. }
                | crate::basis::Kind::Sg { .. }
        );
    if !ok {
        return Err(Error::Unsupported(format!(
            "--nonnegative needs a basis with non-negative weights, not {}",
            to.name()
        )));
    }
    let set = crate::metrics::DirectionSet::fibonacci(POLICY_DIRECTIONS);
    let sampler = crate::metrics::Sampler::new(&from, &set);
    let tsampler = crate::metrics::Sampler::new(&to, &set);
    let n = b.len();
    let mut cost = PolicyCost {
        min_before: f64::INFINITY,
        min_after: f64::INFINITY,
        ..Default::default()
    };
    let mut sum = 0.0;
    let (scpp, tcpp) = (src.coeffs_per_probe, tset.coeffs_per_probe);
    for (sp, tp) in src
        .coeffs
        .chunks_exact(scpp)
        .zip(tset.coeffs.chunks_exact_mut(tcpp))
    {
        let signal = sampler.reconstruct(sp);
        let before = tsampler.reconstruct(&*tp);
        let mut changed = false;
        for c in 0..3 {
            let mb = before.iter().fold(f64::INFINITY, |m, v| m.min(v[c]));
            cost.min_before = cost.min_before.min(mb);
            if mb >= 0.0 {
                cost.min_after = cost.min_after.min(mb);
                continue;
            }
            let values: Vec<f64> = signal.iter().map(|v| v[c]).collect();
            let (x, info) = crate::stability::fit_nonnegative(&b, &set.dirs, &set.weights, &values);
            for k in 0..n {
                tp[3 * k + c] = x[k] as f32;
            }
            changed = true;
            cost.min_after = cost.min_after.min(info.min_value);
        }
        if changed {
            let after = tsampler.reconstruct(&*tp);
            let d: f64 = before
                .iter()
                .zip(&after)
                .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>() / 3.0)
                .sum::<f64>()
                / before.len() as f64;
            cost.changed += 1;
            sum += d.sqrt();
            cost.max_rms_change = cost.max_rms_change.max(d.sqrt());
        }
    }
    cost.mean_rms_change = if cost.changed > 0 {
        sum / cost.changed as f64
    } else {
        0.0
    };
    Ok(cost)
}

/// Options of [`convert_file`].
#[derive(Debug, Clone, Default)]
pub struct ConvertOptions {
    /// SH deringing of the input before conversion.
    pub dering: Option<Dering>,
    /// Refit the output with non-negative least squares.
    pub nonnegative: bool,
    /// Signal to store (default: [`crate::signal::default_signal`]).
    pub signal: Option<StoredSignal>,
    /// Input format (detected when `None`).
    pub from: Option<FormatKind>,
    /// Target encoding (the input's when `None`).
    pub to: Option<Encoding>,
    /// Output format (from the output extension when `None`).
    pub to_format: Option<FormatKind>,
    /// Reader options.
    pub read: ReadOptions,
    /// Writer options.
    pub write: WriteOptions,
}

/// An HDR environment map as one probe in encoding `enc`, storing `--signal` (default
/// [`crate::signal::default_signal`] of a radiance input): see [`envmap_coeffs`].
fn envmap_probe(
    input: &Path,
    opts: &ConvertOptions,
    enc: &Encoding,
    events: crate::progress::Progress<'_>,
) -> Result<io::Loaded> {
    let policy = opts.read.non_finite;
    let (map, stats) = crate::envmap::EnvMap::read(input, policy)?;
    let signal = opts
        .signal
        .unwrap_or_else(|| crate::signal::default_signal(&Convention::canonical(), [enc]));
    let c = envmap_coeffs_with(&map, enc, signal, &|done, total| {
        events(crate::progress::Event::Advance {
            n: 0,
            item: &format!("exact irradiance: {done}/{total} normals"),
        })
    });
    let set = ProbeSet::new(
        enc,
        signal.on(&Convention::canonical()),
        c.iter().map(|&v| v as f32).collect(),
        enc.coeffs_per_probe(),
        None,
    )?;
    Ok(io::Loaded {
        data: ProbeData::Set(set),
        source: Convention::canonical(),
        replaced_non_finite: stats.non_finite,
    })
}

/// The coefficients of `map` in `enc` storing `signal`: the least-squares fit of the
/// map's radiance (every texel integrated exactly over its solid angle,
/// [`crate::envproj::project_radiance`]), or of its exact irradiance
/// ([`crate::envproj::project_irradiance`], the fit `report` measures), times the scale.
pub fn envmap_coeffs(
    map: &crate::envmap::EnvMap,
    enc: &Encoding,
    signal: StoredSignal,
) -> Vec<f64> {
    envmap_coeffs_with(map, enc, signal, &|_, _| {})
}

/// [`envmap_coeffs`], calling `tick(done, total)` through the exact irradiance fit
/// (normals done of the fit's rule; see [`crate::envproj::project_irradiance_with`]).
pub fn envmap_coeffs_with(
    map: &crate::envmap::EnvMap,
    enc: &Encoding,
    signal: StoredSignal,
    tick: &(dyn Fn(usize, usize) + Sync),
) -> Vec<f64> {
    let mut c = match signal {
        StoredSignal::Radiance => crate::envproj::project_radiance(map, enc).0,
        _ => crate::envproj::project_irradiance_with(map, enc, tick).0,
    };
    c.iter_mut().for_each(|v| *v *= signal.scale());
    c
}

/// The convention an engine format stores whatever it is given (its writer re-expresses
/// SH exactly), or `None` for our formats, which record the convention they hold.
pub fn fixed_convention(kind: FormatKind) -> Option<Convention> {
    Some(match kind {
        FormatKind::UnityJson | FormatKind::UnityShaderConstants | FormatKind::UnityYaml => {
            io::unity::convention()
        }
        FormatKind::Filament => io::filament::convention(true),
        FormatKind::ThreeJs => io::threejs::convention(),
        FormatKind::Gltf => io::gltf::convention(),
        FormatKind::BabylonEnv | FormatKind::BabylonJson => io::babylon::convention(),
        FormatKind::Godot => io::godot::convention(),
        FormatKind::UnrealVoxels => io::unreal::convention(),
        FormatKind::SourceCube => Convention {
            signal: crate::probe::Signal::Irradiance,
            scale: 1.0 / std::f64::consts::PI,
            ..Convention::canonical()
        },
        // The raw layout (`room.json` style) always holds canonical radiance SH.
        FormatKind::RawLayout => Convention::canonical(),
        FormatKind::NativeJson | FormatKind::NativeBin | FormatKind::ExrVolume => return None,
    })
}

/// Canonical `data` re-expressed in the signal the output stores: `signal`, or the
/// default for target `to` ([`crate::signal::default_signal`]). Per probe, so the
/// streaming path runs it a run of probes at a time.
pub fn stored_signal(
    data: ProbeData,
    to: &Encoding,
    signal: Option<StoredSignal>,
) -> Result<ProbeData> {
    let signal =
        signal.unwrap_or_else(|| crate::signal::default_signal(&data.set().convention, [to]));
    crate::signal::to_signal(data, signal)
}

/// Reads `input`, converts, writes `output` (atomically). `progress` is called with the
/// number of probes finished per work item.
pub fn convert_file(
    input: &Path,
    output: &Path,
    opts: &ConvertOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<ConvertReport> {
    convert_file_with(input, output, opts, &|e| {
        if let crate::progress::Event::Advance { n, .. } = e {
            progress(n as usize)
        }
    })
}

/// [`convert_file`] with its progress as events: `Advance` per work item of probes
/// (`n` probes), and for an environment map, steps of `n = 0` naming how far the exact
/// irradiance fit is (`"exact irradiance: DONE/TOTAL normals"`), which takes seconds.
pub fn convert_file_with(
    input: &Path,
    output: &Path,
    opts: &ConvertOptions,
    events: crate::progress::Progress<'_>,
) -> Result<ConvertReport> {
    let progress = &|n: usize| {
        events(crate::progress::Event::Advance {
            n: n as u64,
            item: "",
        })
    };
    crate::fsio::ensure_not_input(input, output)?;
    crate::fsio::output_target(output)?;
    let kind = match opts.to_format.or_else(|| output_kind(output)) {
        Some(k) => k,
        None => {
            return Err(Error::input(
                output,
                "extension",
                "an output extension that names a format (.ppvol, .json, .exr, .txt, .gltf, .env, .tres) or --to-format",
                output.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default(),
            ))
        }
    };
    // An engine format stores its own fixed signal: a different explicit one fails here.
    let fixed = fixed_convention(kind);
    if let (Some(f), Some(s)) = (fixed, opts.signal) {
        if StoredSignal::of(&f) != Some(s) {
            return Err(Error::input(
                "<argument --signal>",
                "",
                format!(
                    "{} (format {} always stores {}; choose a probepack format to store {})",
                    crate::signal::describe(&f),
                    kind.name(),
                    crate::signal::describe(&f),
                    s.name()
                ),
                s.name(),
            ));
        }
    }
    let ext = input
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    // PPVOL to PPVOL streams a run of probes at a time (same bytes, bounded memory).
    if ext != "hdr" {
        if let Some((h, to)) = crate::stream::streamable(input, kind, opts)? {
            if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            }
            return crate::stream::convert_ppvol(input, &h, output, &to, opts, progress);
        }
    }
    let (loaded, from_format) = if ext == "hdr" && opts.from.is_none() {
        let enc = opts
            .to
            .clone()
            .unwrap_or_else(|| crate::probe::sh_encoding(3));
        (envmap_probe(input, opts, &enc, events)?, "hdr".to_string())
    } else {
        let (l, k) = io::read_detected(input, opts.from, &opts.read)?;
        (l, k.name().to_string())
    };
    let from_encoding = loaded.data.set().encoding.name().to_string();
    let to = opts
        .to
        .clone()
        .unwrap_or_else(|| loaded.data.set().encoding.clone());
    // A target the output cannot hold fails before the conversion, not after it.
    crate::probe::stored_coeffs(&to)?;
    let probes = loaded.data.set().probe_count();
    let mut input_data = canonical(loaded.data)?;
    let dering_cost = match opts.dering {
        Some(d) => Some(dering(&mut input_data, d)?),
        None => None,
    };
    let input_data = stored_signal(input_data, &to, opts.signal)?;
    let source = input_data.clone();
    let (mut data, conv) = convert_data(input_data, &to, progress)?;
    let nn_cost = match opts.nonnegative {
        true => Some(refit_nonnegative(&source, &mut data)?),
        false => None,
    };
    // Measured on the stored output (after a non-negative refit), in the orthonormal
    // scale both sides have here.
    let dist = match opts.nonnegative {
        true => crate::encoding::loss::SignalDistance::new(&source.set().encoding, &to),
        false => crate::encoding::loss::SignalDistance::of_map(&conv),
    };
    let projection_loss = dist.summarise(&source.set().coeffs, &data.set().coeffs);
    drop(source);
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    io::write(output, kind, &data, &opts.write)?;
    Ok(ConvertReport {
        probes,
        from_format,
        from_encoding,
        to_encoding: to.name().to_string(),
        signal: crate::signal::describe(&fixed.unwrap_or(data.set().convention)),
        condition: conv.condition,
        rank_deficient: conv.rank_deficient,
        replaced_non_finite: loaded.replaced_non_finite,
        dering: dering_cost,
        nonnegative: nn_cost,
        projection_loss,
    })
}
