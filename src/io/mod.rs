//! Probe file formats: readers into canonical SH (radiance, CS phase, y-up
//! right-handed, see [`crate::probe`]) with the source [`Convention`] recorded, and
//! writers from canonical SH3 into each engine's convention.
//!
//! One file per format; each is documented in `formats/<name>.md` with its layout, its
//! conventions, the exact conversion to canonical and its source of truth.
//! [`detect`] guesses a format from magic bytes, the file name and (for JSON) a content
//! sniff; it returns `None` when it cannot tell, so the CLI can ask for `--from`.
//!
//! Every reader takes the whole file as bytes (read with [`crate::fsio::read_file`]),
//! checks every size against the byte count before allocating, and returns an `Err`
//! naming the file, the position and what was expected on bad input. Every writer goes
//! through [`crate::fsio::write_atomic`].

use crate::error::{Error, Result};
use crate::probe::{Convention, NonFinitePolicy, ProbeSet, ProbeVolume};
use std::path::Path;

pub mod babylon;
pub mod exr_volume;
pub mod filament;
pub mod gltf;
pub mod godot;
pub mod native_bin;
pub mod native_json;
pub mod raw;
pub mod source;
pub mod threejs;
pub mod unity;
pub mod unreal;

/// The file formats we know.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FormatKind {
    /// Unity `SphericalHarmonicsL2` as a JSON array of 27 numbers (or an array of them).
    UnityJson,
    /// Unity text-serialised YAML asset with `sh[ n]:` fields.
    UnityYaml,
    /// Unity `unity_SHAr..SHC` shader constants as JSON.
    UnityShaderConstants,
    /// Filament `cmgen` `sh.txt`.
    Filament,
    /// three.js `LightProbe` JSON.
    ThreeJs,
    /// glTF with `EXT_lights_image_based`.
    Gltf,
    /// Babylon `.env` (magic + JSON header).
    BabylonEnv,
    /// Babylon `.env` JSON header alone.
    BabylonJson,
    /// Godot 4 `LightmapGIData` `.tres`.
    Godot,
    /// Our JSON probe set/volume.
    NativeJson,
    /// Our binary volume (`PPVOL`).
    NativeBin,
    /// A JSON layout description of raw f32 dumps (like `room.json`).
    RawLayout,
    /// Coefficient volume as OpenEXR.
    ExrVolume,
    /// Source engine `CompressedLightCube` array (ambient cubes; no magic, so never
    /// detected: pass `--from source-cube`).
    SourceCube,
    /// Unreal volumetric lightmap voxel records (no magic: pass `--from unreal-voxels`).
    UnrealVoxels,
}

impl FormatKind {
    /// Every kind, in the order of [`FormatKind::name`].
    pub const ALL: [FormatKind; 15] = [
        FormatKind::UnityJson,
        FormatKind::UnityYaml,
        FormatKind::UnityShaderConstants,
        FormatKind::Filament,
        FormatKind::ThreeJs,
        FormatKind::Gltf,
        FormatKind::BabylonEnv,
        FormatKind::BabylonJson,
        FormatKind::Godot,
        FormatKind::NativeJson,
        FormatKind::NativeBin,
        FormatKind::RawLayout,
        FormatKind::ExrVolume,
        FormatKind::SourceCube,
        FormatKind::UnrealVoxels,
    ];

    /// The command-line name (`--from` / `--to`).
    pub fn name(&self) -> &'static str {
        match self {
            FormatKind::UnityJson => "unity-json",
            FormatKind::UnityYaml => "unity-yaml",
            FormatKind::UnityShaderConstants => "unity-shader",
            FormatKind::Filament => "filament",
            FormatKind::ThreeJs => "threejs",
            FormatKind::Gltf => "gltf",
            FormatKind::BabylonEnv => "babylon-env",
            FormatKind::BabylonJson => "babylon-json",
            FormatKind::Godot => "godot",
            FormatKind::NativeJson => "native-json",
            FormatKind::NativeBin => "native-bin",
            FormatKind::RawLayout => "raw-layout",
            FormatKind::ExrVolume => "exr-volume",
            FormatKind::SourceCube => "source-cube",
            FormatKind::UnrealVoxels => "unreal-voxels",
        }
    }

    /// The kind with command-line name `name`.
    pub fn from_name(name: &str) -> Result<FormatKind> {
        FormatKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "format",
                name: name.into(),
                known: FormatKind::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }
}

/// A probe set or a probe volume.
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeData {
    /// Probes without a grid.
    Set(ProbeSet),
    /// Probes on a grid.
    Volume(ProbeVolume),
}

impl ProbeData {
    /// The probes.
    pub fn set(&self) -> &ProbeSet {
        match self {
            ProbeData::Set(s) => s,
            ProbeData::Volume(v) => &v.set,
        }
    }
}

/// What a reader returns.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    /// The probes: canonical SH for the engine formats; as stored (with the stored
    /// convention in the set) for our own formats, which may hold any encoding.
    pub data: ProbeData,
    /// The convention the file stored its numbers in.
    pub source: Convention,
    /// Non-finite values replaced by 0 under [`NonFinitePolicy::Zero`].
    pub replaced_non_finite: usize,
}

impl Loaded {
    /// The data in canonical SH: radiance, scale 1, CS phase, right-handed y-up,
    /// orthonormal (exactly; irradiance is divided by `Â_l`, refused where a band with
    /// `Â_l = 0` holds data). [`canonical`] keeps the signal and scale instead.
    /// `Error::Unsupported` for non-SH encodings.
    pub fn canonical(&self) -> Result<ProbeData> {
        let set = self.data.set();
        if set.sh_order().is_none() {
            return Err(Error::Unsupported(format!(
                "SH convention conversion of non-SH encoding {}",
                set.encoding.name()
            )));
        }
        Ok(match &self.data {
            ProbeData::Set(s) => ProbeData::Set(s.to_canonical_sh()?),
            ProbeData::Volume(v) => ProbeData::Volume(v.to_canonical_sh()?),
        })
    }
}

/// Brings SH data to canonical form (orthonormal, CS phase, right-handed y-up) exactly,
/// keeping its signal and scale (positions follow the frame); other encodings pass
/// through, and data already canonical is returned as it is.
pub fn canonical(data: ProbeData) -> Result<ProbeData> {
    let set = data.set();
    let c = set.convention;
    let target = Convention {
        signal: c.signal,
        scale: c.scale,
        ..Convention::canonical()
    };
    if set.sh_order().is_none() || c == target {
        return Ok(data);
    }
    Ok(match data {
        ProbeData::Set(s) => ProbeData::Set(s.convert(&target)?),
        ProbeData::Volume(v) => ProbeData::Volume(v.convert(&target)?),
    })
}

/// Options for readers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// NaN/Inf handling.
    pub non_finite: NonFinitePolicy,
    /// Filament `sh.txt`: the file is x-mirrored (`cmgen`'s default). Default true.
    pub filament_mirrored: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            non_finite: NonFinitePolicy::Reject,
            filament_mirrored: true,
        }
    }
}

/// Options for writers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteOptions {
    /// Filament `sh.txt`: write x-mirrored (`cmgen`'s default). Default true.
    pub filament_mirrored: bool,
    /// Native binary: store the payload as f16 instead of f32.
    pub half: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            filament_mirrored: true,
            half: false,
        }
    }
}

/// Babylon `.env` magic.
pub const BABYLON_MAGIC: [u8; 8] = [0x86, 0x16, 0x87, 0x96, 0xF6, 0xD6, 0x96, 0x36];
/// OpenEXR magic.
const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Guesses the format of `path` whose content is `bytes`: by magic (Babylon `.env`,
/// `PPVOL`, EXR), then by name (`.gltf`, `.tres`, `.asset`, `.txt` → Filament), then
/// for `.json` by content (three.js has `"sh"` and `"intensity"` or a `LightProbe`
/// object, native has `"encoding"`, a raw layout has `"payload"`, Unity shader constants
/// have `"unity_SHAr"`, a Babylon header has `"irradiance"`, a top-level array is Unity).
/// `None` when nothing or more than one thing matches.
pub fn detect(path: &Path, bytes: &[u8]) -> Option<FormatKind> {
    if bytes.starts_with(&BABYLON_MAGIC) {
        return Some(FormatKind::BabylonEnv);
    }
    if bytes.starts_with(&native_bin::MAGIC) {
        return Some(FormatKind::NativeBin);
    }
    if bytes.starts_with(&EXR_MAGIC) {
        return Some(FormatKind::ExrVolume);
    }
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "gltf" => return Some(FormatKind::Gltf),
        "tres" => return Some(FormatKind::Godot),
        "asset" => return Some(FormatKind::UnityYaml),
        "txt" => return Some(FormatKind::Filament),
        "json" => {}
        _ => return None,
    }
    let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
    if v.is_array() {
        return Some(FormatKind::UnityJson);
    }
    let o = v.as_object()?;
    let mut hits = Vec::new();
    let is_three = (o.contains_key("sh") && o.contains_key("intensity"))
        || o.get("object")
            .and_then(|x| x.get("type"))
            .and_then(|t| t.as_str())
            == Some("LightProbe");
    if is_three {
        hits.push(FormatKind::ThreeJs);
    }
    if o.contains_key("encoding") {
        hits.push(FormatKind::NativeJson);
    }
    if o.contains_key("payload") {
        hits.push(FormatKind::RawLayout);
    }
    if o.contains_key("unity_SHAr") || o.contains_key("probes") && is_unity_constants(o) {
        hits.push(FormatKind::UnityShaderConstants);
    }
    if o.contains_key("irradiance") {
        hits.push(FormatKind::BabylonJson);
    }
    if hits.len() == 1 {
        hits.pop()
    } else {
        None
    }
}

/// Godot binary resources (`RSRC` magic: `.res`, `.lmbake`) and Unity binary assets
/// (an `.asset` that is not YAML text) are refused with the fix, before any text
/// reader calls them "invalid UTF-8".
fn refuse_binary_resource(path: &Path, kind: Option<FormatKind>, bytes: &[u8]) -> Result<()> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    let godot = bytes.starts_with(b"RSRC")
        || bytes.starts_with(b"RSCC")
        || (matches!(ext.as_str(), "lmbake" | "res") && std::str::from_utf8(bytes).is_err());
    let unity = (kind == Some(FormatKind::UnityYaml) || (kind.is_none() && ext == "asset"))
        && !bytes.starts_with(b"%YAML")
        && std::str::from_utf8(bytes).is_err();
    let what = if godot {
        "a Godot binary resource (binary resources are not supported: re-save as text, .tres)"
    } else if unity {
        "a Unity binary asset (binary resources are not supported: re-save as text, Asset Serialization: Force Text)"
    } else {
        return Ok(());
    };
    Err(Error::input(path, "byte 0", "a text resource", what))
}

fn is_unity_constants(o: &serde_json::Map<String, serde_json::Value>) -> bool {
    o.get("probes")
        .and_then(|p| p.as_array())
        .and_then(|a| a.first())
        .and_then(|f| f.get("unity_SHAr"))
        .is_some()
}

/// Reads `path` as `kind` (or the detected kind).
pub fn read(path: &Path, kind: Option<FormatKind>, opts: &ReadOptions) -> Result<Loaded> {
    read_detected(path, kind, opts).map(|(l, _)| l)
}

/// [`read`], also returning the format read (`kind`, or the one detected), from one
/// read of the file.
pub fn read_detected(
    path: &Path,
    kind: Option<FormatKind>,
    opts: &ReadOptions,
) -> Result<(Loaded, FormatKind)> {
    let all = crate::fsio::read_file(path)?;
    read_bytes(path, &all, kind, opts)
}

/// [`read_detected`] of a file's bytes already in memory: `path` names the file in
/// errors and gives the extension for detection (a raw layout still reads its payload
/// from beside `path`). The entry point of the fuzz targets.
pub fn read_bytes(
    path: &Path,
    all: &[u8],
    kind: Option<FormatKind>,
    opts: &ReadOptions,
) -> Result<(Loaded, FormatKind)> {
    // A UTF-8 byte-order mark (editors on Windows write one) is not part of the text.
    let bytes = all.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(all);
    refuse_binary_resource(path, kind, bytes)?;
    let kind = match kind.or_else(|| detect(path, bytes)) {
        Some(k) => k,
        None => {
            let ext = path
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase())
                .unwrap_or_default();
            if ext == "json" {
                // Say where the JSON breaks rather than that its kind is unknown.
                if let Err(e) = serde_json::from_slice::<serde_json::Value>(bytes) {
                    return Err(json_error(path, &e, "a JSON document"));
                }
            }
            return Err(Error::input(
                path,
                "",
                format!(
                    "a file whose format can be recognised (pass --from: {})",
                    FormatKind::ALL.map(|k| k.name()).join(", ")
                ),
                "an unknown or ambiguous format",
            ));
        }
    };
    let loaded = match kind {
        FormatKind::UnityJson => unity::read_json(path, bytes, opts),
        FormatKind::UnityYaml => unity::read_yaml(path, bytes, opts),
        FormatKind::UnityShaderConstants => unity::read_shader_constants(path, bytes, opts),
        FormatKind::Filament => filament::read(path, bytes, opts),
        FormatKind::ThreeJs => threejs::read(path, bytes, opts),
        FormatKind::Gltf => gltf::read(path, bytes, opts),
        FormatKind::BabylonEnv => babylon::read_env(path, bytes, opts),
        FormatKind::BabylonJson => babylon::read_json(path, bytes, opts),
        FormatKind::Godot => godot::read(path, bytes, opts),
        FormatKind::NativeJson => native_json::read(path, bytes, opts),
        FormatKind::NativeBin => native_bin::read(path, bytes, opts),
        FormatKind::RawLayout => raw::read_layout_file(path, bytes, opts),
        FormatKind::ExrVolume => exr_volume::read(path, bytes, opts),
        FormatKind::SourceCube => source::read(path, bytes, opts),
        FormatKind::UnrealVoxels => unreal::read(path, bytes, opts),
    }
    .map_err(|e| match e {
        // A name read from the file (an encoding in a .ppvol header, …): say which file.
        Error::UnknownName { kind, name, known } => Error::input(
            path,
            kind,
            format!("a known {kind} ({known})"),
            format!("'{name}'"),
        ),
        e => relocate(e, path),
    })?;
    Ok((loaded, kind))
}

/// Writes `data` to `path` as `kind`. Engine formats need SH3 (any convention: it is
/// converted to canonical first).
pub fn write(path: &Path, kind: FormatKind, data: &ProbeData, opts: &WriteOptions) -> Result<()> {
    if opts.half && kind != FormatKind::NativeBin {
        // Only our binary format stores f16; silently writing f32 would ignore the flag.
        return Err(Error::input(
            "<argument --half>",
            "",
            "an output format that stores f16 payloads (native-bin, .ppvol)",
            kind.name(),
        ));
    }
    match kind {
        FormatKind::UnityJson => unity::write_json(path, data.set()),
        FormatKind::UnityShaderConstants => unity::write_shader_constants(path, data.set()),
        FormatKind::Filament => filament::write(path, data.set(), opts.filament_mirrored),
        FormatKind::ThreeJs => threejs::write(path, data.set()),
        FormatKind::Gltf => gltf::write(path, data.set()),
        FormatKind::BabylonEnv => babylon::write_env(path, data.set()),
        FormatKind::Godot => godot::write(path, data.set()),
        FormatKind::NativeJson => native_json::write(path, data),
        FormatKind::NativeBin => native_bin::write(path, data, opts.half),
        FormatKind::RawLayout => match data {
            ProbeData::Volume(v) => raw::write_layout(path, v),
            ProbeData::Set(_) => Err(Error::Unsupported(
                "raw layout output of a probe set without a grid".into(),
            )),
        },
        FormatKind::ExrVolume => match data {
            ProbeData::Volume(v) => exr_volume::write(path, v),
            ProbeData::Set(_) => Err(Error::Unsupported(
                "EXR output of a probe set without a grid".into(),
            )),
        },
        FormatKind::SourceCube => source::write(path, data.set()),
        FormatKind::UnrealVoxels => unreal::write(path, data.set()),
        FormatKind::UnityYaml | FormatKind::BabylonJson => Err(Error::Unsupported(format!(
            "writing {} (read-only format)",
            kind.name()
        ))),
    }
}

/// The canonical SH3 form of `set` for an engine writer, or an error naming `path`.
pub(crate) fn canonical_sh3(path: &Path, set: &ProbeSet) -> Result<ProbeSet> {
    if set.encoding.name() != "sh3" {
        return Err(Error::input(
            path,
            "encoding",
            "sh3 coefficients (the format holds 3 SH bands)",
            set.encoding.name(),
        ));
    }
    set.to_canonical_sh()
}

/// An `Err` for a JSON parse failure in `path`.
/// `bytes` as UTF-8 text, or an error naming the first invalid byte of `path`.
pub(crate) fn utf8_text<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        Error::input(
            path,
            format!("byte {}", e.valid_up_to()),
            "UTF-8 text",
            "invalid UTF-8",
        )
    })
}

pub(crate) fn json_error(path: &Path, e: &serde_json::Error, expected: &str) -> Error {
    Error::input(
        path,
        format!("line {}, column {}", e.line(), e.column()),
        expected,
        e.to_string(),
    )
}

/// Builds a canonical SH3 probe set from stored engine values in `source` convention.
pub(crate) fn engine_set(
    path: &Path,
    stored: Vec<f32>,
    source: Convention,
    positions: Option<Vec<[f32; 3]>>,
    opts: &ReadOptions,
) -> Result<Loaded> {
    let (set, replaced) =
        ProbeSet::new_checked("sh3", source, stored, 27, positions, path, opts.non_finite)?;
    let canon = set.to_canonical_sh().map_err(|e| relocate(e, path))?;
    Ok(Loaded {
        data: ProbeData::Set(canon),
        source,
        replaced_non_finite: replaced,
    })
}

/// Replaces the placeholder file name of an in-memory conversion error by `path`.
pub(crate) fn relocate(e: Error, path: &Path) -> Error {
    match e {
        Error::Input {
            mut at,
            expected,
            found,
        } if at.file.to_string_lossy().starts_with('<') => {
            at.file = path.to_path_buf();
            Error::Input {
                at,
                expected,
                found,
            }
        }
        Error::NonFinite { mut at, found } if at.file.to_string_lossy().starts_with('<') => {
            at.file = path.to_path_buf();
            Error::NonFinite { at, found }
        }
        e => e,
    }
}

/// A little-endian byte reader that names the file and byte offset in its errors.
pub(crate) struct Cursor<'a> {
    pub(crate) path: &'a Path,
    pub(crate) bytes: &'a [u8],
    pub(crate) pos: usize,
}

impl<'a> Cursor<'a> {
    pub(crate) fn new(path: &'a Path, bytes: &'a [u8]) -> Self {
        Cursor {
            path,
            bytes,
            pos: 0,
        }
    }

    pub(crate) fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        match end {
            Some(end) => {
                let s = &self.bytes[self.pos..end];
                self.pos = end;
                Ok(s)
            }
            None => Err(Error::input(
                self.path,
                format!("byte {}", self.pos),
                format!("{n} bytes of {what}"),
                format!("{} bytes left", self.bytes.len().saturating_sub(self.pos)),
            )),
        }
    }

    pub(crate) fn u8(&mut self, what: &str) -> Result<u8> {
        Ok(self.take(1, what)?[0])
    }

    pub(crate) fn u32(&mut self, what: &str) -> Result<u32> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    pub(crate) fn u64(&mut self, what: &str) -> Result<u64> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    pub(crate) fn f32(&mut self, what: &str) -> Result<f32> {
        Ok(f32::from_bits(self.u32(what)?))
    }

    pub(crate) fn f64(&mut self, what: &str) -> Result<f64> {
        Ok(f64::from_bits(self.u64(what)?))
    }
}
