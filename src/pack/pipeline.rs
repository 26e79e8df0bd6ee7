//! `probepack pack`: read, convert, pack, write, then decode the written files and
//! measure the error the packing added.

use super::manifest::{read_packed, write_manifest, write_packed, Manifest, PackError, VolumeMeta};
use super::{pack, PackOptions};
use crate::encoding::Encoding;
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
    pub encoding: String,
    /// Encoder settings.
    pub pack: PackOptions,
    /// `dds` or `ktx2`.
    pub container: String,
    /// Profile name recorded in the manifest.
    pub profile_name: String,
    /// Directions per probe for the error measurement.
    pub directions: usize,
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
        },
        ProbeData::Set(s) => VolumeMeta {
            dims: [s.probe_count() as u32, 1, 1],
            origin: [0.0; 3],
            spacing: [1.0; 3],
            convention,
            valid: None,
        },
    }
}

/// The error of a packing, measured from the files at `manifest_path` against the
/// converted float coefficients and the input.
pub fn measure_packed(
    manifest_path: &Path,
    input_enc: &Encoding,
    input: &[f32],
    converted: &[f32],
    directions: usize,
) -> Result<(Manifest, PackError)> {
    let (m, decoded, valid) = read_packed(manifest_path)?;
    let enc = Encoding::from_name(&m.encoding)?;
    let set = DirectionSet::fibonacci(directions);
    let v = valid.as_deref();
    let conversion = summarize(&compare_probes(&set, input_enc, input, &enc, converted, v));
    let compression = summarize(&compare_probes(&set, &enc, converted, &enc, &decoded, v));
    let total = summarize(&compare_probes(&set, input_enc, input, &enc, &decoded, v));
    Ok((
        m,
        PackError {
            directions,
            conversion,
            compression,
            total,
        },
    ))
}

/// Reads `input`, converts it to `opts.encoding`, packs it into `dir` (textures and
/// `{stem}.json`), decodes the written files and records the measured error in the
/// manifest. Returns the manifest path and the manifest.
pub fn pack_file(
    input: &Path,
    dir: &Path,
    stem: &str,
    opts: &PackFileOptions,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(PathBuf, Manifest)> {
    let loaded = io::read(input, opts.from, &opts.read)?;
    let data = crate::convert::canonical(loaded.data)?;
    let input_enc = Encoding::from_name(&data.set().encoding)?;
    let input_coeffs = data.set().coeffs.clone();
    let to = Encoding::from_name(&opts.encoding)?;
    let (data, _conv) = crate::convert::convert_data(data, &to, progress)?;
    let converted = &data.set().coeffs;
    let meta = volume_meta(&data);
    let (textures, stats) = pack(meta.dims, &to, converted, &opts.pack)?;
    let (path, _) = write_packed(
        dir,
        stem,
        &to,
        &meta,
        opts.pack.storage,
        &opts.container,
        &opts.profile_name,
        &textures,
        &stats,
        None,
    )?;
    let (mut m, err) =
        measure_packed(&path, &input_enc, &input_coeffs, converted, opts.directions)?;
    m.error = Some(err);
    write_manifest(&path, &m)?;
    Ok((path, m))
}
