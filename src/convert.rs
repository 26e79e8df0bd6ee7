//! `probepack convert`: read probe data in any supported format, convert it to another
//! encoding by exact least-squares cross-projection, write it in any supported format.
//!
//! SH input in a non-canonical convention (an engine's pre-scaled irradiance, a z-up
//! frame…) is first brought to canonical SH (radiance, CS phase, right-handed y-up)
//! exactly; the conversion itself is linear in the signal, so the output stores the same
//! quantity as the canonical input.

use crate::encoding::{Converter, Encoding};
use crate::error::{Error, Result};
use crate::io::{self, FormatKind, ProbeData, ReadOptions, WriteOptions};
use crate::probe::ProbeSet;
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
    /// Largest Gram condition number among the target channels' solves.
    pub condition: f64,
    /// Whether a target Gram matrix was rank deficient (pseudo-inverse used).
    pub rank_deficient: bool,
    /// NaN/Inf values replaced (with `--sanitize`).
    pub replaced_non_finite: usize,
}

/// Brings SH data to canonical SH; other encodings pass through.
pub fn canonical(data: ProbeData) -> Result<ProbeData> {
    let set = data.set();
    if set.sh_order().is_none() || set.convention.is_canonical() {
        return Ok(data);
    }
    Ok(match data {
        ProbeData::Set(s) => ProbeData::Set(s.to_canonical_sh()?),
        ProbeData::Volume(v) => ProbeData::Volume(v.to_canonical_sh()?),
    })
}

/// Converts every probe of `data` to `to` (all cores; the same bytes for any thread
/// count). `progress` receives the number of probes finished per work item.
pub fn convert_data(
    data: ProbeData,
    to: &Encoding,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(ProbeData, Converter)> {
    let data = canonical(data)?;
    let set = data.set();
    let from = Encoding::from_name(&set.encoding)?;
    let conv = Converter::new(&from, to);
    let n = set.probe_count();
    let mut out = vec![0.0f32; n * to.coeffs_per_probe()];
    conv.apply_par(&set.coeffs, &mut out, progress);
    let mut convention = set.convention;
    convention.basis = crate::probe::BasisScale::Orthonormal;
    let new_set = ProbeSet::new(
        to.name(),
        convention,
        out,
        to.coeffs_per_probe(),
        set.positions.clone(),
    )?;
    let data = match data {
        ProbeData::Set(_) => ProbeData::Set(new_set),
        ProbeData::Volume(v) => ProbeData::Volume(crate::probe::ProbeVolume { set: new_set, ..v }),
    };
    Ok((data, conv))
}

/// Options of [`convert_file`].
#[derive(Debug, Clone, Default)]
pub struct ConvertOptions {
    /// Input format (detected when `None`).
    pub from: Option<FormatKind>,
    /// Target encoding (the input's when `None`).
    pub to: Option<String>,
    /// Output format (from the output extension when `None`).
    pub to_format: Option<FormatKind>,
    /// Reader options.
    pub read: ReadOptions,
    /// Writer options.
    pub write: WriteOptions,
}

/// An HDR environment map as one probe: the least-squares radiance projection onto the
/// target encoding (or SH3), every texel integrated exactly over its solid angle.
fn envmap_probe(input: &Path, opts: &ConvertOptions) -> Result<io::Loaded> {
    let policy = match opts.read.non_finite {
        crate::probe::NonFinitePolicy::Reject => crate::envmap::NonFinitePolicy::Reject,
        crate::probe::NonFinitePolicy::Zero => crate::envmap::NonFinitePolicy::Sanitize,
    };
    let (map, stats) = crate::envmap::EnvMap::read(input, policy)?;
    let enc = Encoding::from_name(opts.to.as_deref().unwrap_or("sh3"))?;
    let (c, _) = crate::envproj::project_radiance(&map, &enc);
    let set = ProbeSet::new(
        enc.name(),
        crate::probe::Convention::canonical(),
        c.iter().map(|&v| v as f32).collect(),
        enc.coeffs_per_probe(),
        None,
    )?;
    Ok(io::Loaded {
        data: ProbeData::Set(set),
        source: crate::probe::Convention::canonical(),
        replaced_non_finite: stats.non_finite,
    })
}

/// Reads `input`, converts, writes `output` (atomically).
pub fn convert_file(
    input: &Path,
    output: &Path,
    opts: &ConvertOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<ConvertReport> {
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
    let ext = input
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let loaded = if ext == "hdr" && opts.from.is_none() {
        envmap_probe(input, opts)?
    } else {
        io::read(input, opts.from, &opts.read)?
    };
    let from_format = match opts.from {
        Some(k) => k.name().to_string(),
        None => crate::fsio::read_file(input)
            .ok()
            .and_then(|b| io::detect(input, &b))
            .map_or("?".into(), |k| k.name().to_string()),
    };
    let from_encoding = loaded.data.set().encoding.clone();
    let to = Encoding::from_name(opts.to.as_deref().unwrap_or(&from_encoding))?;
    let probes = loaded.data.set().probe_count();
    let (data, conv) = convert_data(loaded.data, &to, progress)?;
    if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    io::write(output, kind, &data, &opts.write)?;
    Ok(ConvertReport {
        probes,
        from_format,
        from_encoding,
        to_encoding: to.name().to_string(),
        condition: conv.condition,
        rank_deficient: conv.rank_deficient,
        replaced_non_finite: loaded.replaced_non_finite,
    })
}
