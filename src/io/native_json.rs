//! Our JSON probe set / volume (small data; see `formats/native_json.md`).
//!
//! Holds any encoding in any [`Convention`]; values are read back exactly as written
//! (f32 written with the shortest round-tripping decimal). Unknown keys are rejected
//! with their name; the whole document is validated before anything is returned.

use super::{json_error, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{
    AxisOrder, BasisScale, Convention, Frame, Handedness, ProbeSet, ProbeVolume, Signal, UpAxis,
};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `format` field's value.
pub const FORMAT_TAG: &str = "probepack-probes";
/// The version this code writes and reads.
pub const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Doc {
    format: String,
    version: u32,
    encoding: String,
    convention: ConventionDoc,
    coeffs_per_probe: usize,
    probes: Vec<Vec<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    positions: Option<Vec<[f32; 3]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    volume: Option<VolumeDoc>,
}

/// A serialisable [`Convention`] (shared with the EXR and raw-layout metadata).
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ConventionDoc {
    signal: SignalDoc,
    scale: f64,
    cs_phase: bool,
    up: UpDoc,
    handedness: HandDoc,
    basis: BasisDoc,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum SignalDoc {
    Radiance,
    Irradiance,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum UpDoc {
    Y,
    Z,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum HandDoc {
    Right,
    Left,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum BasisDoc {
    Orthonormal,
    Polynomial,
}

#[derive(Serialize, Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum AxisDoc {
    Xyz,
    Zyx,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct VolumeDoc {
    dims: [u32; 3],
    origin: [f32; 3],
    spacing: [f32; 3],
    axis_order: AxisDoc,
    valid: Vec<bool>,
}

pub(crate) fn convention_to_doc(c: &Convention) -> ConventionDoc {
    ConventionDoc {
        signal: match c.signal {
            Signal::Radiance => SignalDoc::Radiance,
            Signal::Irradiance => SignalDoc::Irradiance,
        },
        scale: c.scale,
        cs_phase: c.cs_phase,
        up: match c.frame.up {
            UpAxis::Y => UpDoc::Y,
            UpAxis::Z => UpDoc::Z,
        },
        handedness: match c.frame.handedness {
            Handedness::Right => HandDoc::Right,
            Handedness::Left => HandDoc::Left,
        },
        basis: match c.basis {
            BasisScale::Orthonormal => BasisDoc::Orthonormal,
            BasisScale::Polynomial => BasisDoc::Polynomial,
        },
    }
}

/// The [`Convention`] of a JSON `convention` object, or serde's message.
pub(crate) fn convention_from_value(
    v: &serde_json::Value,
) -> std::result::Result<Convention, String> {
    ConventionDoc::deserialize(v)
        .map(|d| doc_to_convention(&d))
        .map_err(|e| e.to_string())
}

pub(crate) fn doc_to_convention(d: &ConventionDoc) -> Convention {
    Convention {
        signal: match d.signal {
            SignalDoc::Radiance => Signal::Radiance,
            SignalDoc::Irradiance => Signal::Irradiance,
        },
        scale: d.scale,
        cs_phase: d.cs_phase,
        frame: Frame {
            up: match d.up {
                UpDoc::Y => UpAxis::Y,
                UpDoc::Z => UpAxis::Z,
            },
            handedness: match d.handedness {
                HandDoc::Right => Handedness::Right,
                HandDoc::Left => Handedness::Left,
            },
        },
        basis: match d.basis {
            BasisDoc::Orthonormal => BasisScale::Orthonormal,
            BasisDoc::Polynomial => BasisScale::Polynomial,
        },
    }
}

/// Serialises `data` as our JSON document.
pub fn encode(data: &ProbeData) -> Result<String> {
    let set = data.set();
    let probes: Vec<Vec<f32>> = set
        .coeffs
        .chunks_exact(set.coeffs_per_probe.max(1))
        .map(|c| c.to_vec())
        .collect();
    let volume = match data {
        ProbeData::Set(_) => None,
        ProbeData::Volume(v) => Some(VolumeDoc {
            dims: v.dims,
            origin: v.origin,
            spacing: v.spacing,
            axis_order: match v.axis_order {
                AxisOrder::Xyz => AxisDoc::Xyz,
                AxisOrder::Zyx => AxisDoc::Zyx,
            },
            valid: v.valid.clone(),
        }),
    };
    let doc = Doc {
        format: FORMAT_TAG.into(),
        version: VERSION,
        encoding: set.encoding.name().to_string(),
        convention: convention_to_doc(&set.convention),
        coeffs_per_probe: set.coeffs_per_probe,
        probes,
        positions: set.positions.clone(),
        volume,
    };
    serde_json::to_string_pretty(&doc).map_err(|e| Error::Unsupported(format!("JSON: {e}")))
}

/// Writes `data` to `path` atomically.
pub fn write(path: &Path, data: &ProbeData) -> Result<()> {
    let s = encode(data)?;
    crate::fsio::write_atomic(path, s.as_bytes())
}

/// Reads our JSON document. The probes keep their stored convention (also returned as
/// `source`).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let doc: Doc = serde_json::from_slice(bytes).map_err(|e| {
        json_error(
            path,
            &e,
            "a probepack JSON document (formats/native_json.md)",
        )
    })?;
    if doc.format != FORMAT_TAG {
        return Err(Error::input(
            path,
            "format",
            format!("\"{FORMAT_TAG}\""),
            doc.format,
        ));
    }
    if doc.version != VERSION {
        return Err(Error::input(
            path,
            "version",
            format!("version {VERSION}"),
            doc.version.to_string(),
        ));
    }
    let cpp = doc.coeffs_per_probe;
    if cpp == 0 {
        return Err(Error::input(path, "coeffs_per_probe", "at least 1", "0"));
    }
    let mut coeffs = Vec::with_capacity(doc.probes.len().saturating_mul(cpp));
    for (i, p) in doc.probes.iter().enumerate() {
        if p.len() != cpp {
            return Err(Error::input(
                path,
                format!("probes[{i}]"),
                format!("{cpp} values (coeffs_per_probe)"),
                format!("{} values", p.len()),
            ));
        }
        coeffs.extend_from_slice(p);
    }
    let convention = doc_to_convention(&doc.convention);
    let (set, replaced) = ProbeSet::new_checked(
        doc.encoding,
        convention,
        coeffs,
        cpp,
        doc.positions,
        path,
        opts.non_finite,
    )?;
    let data = match doc.volume {
        None => ProbeData::Set(set),
        Some(v) => ProbeData::Volume(ProbeVolume::new(
            set,
            v.dims,
            v.origin,
            v.spacing,
            match v.axis_order {
                AxisDoc::Xyz => AxisOrder::Xyz,
                AxisDoc::Zyx => AxisOrder::Zyx,
            },
            v.valid,
            path,
        )?),
    };
    Ok(Loaded {
        data,
        source: convention,
        replaced_non_finite: replaced,
    })
}
