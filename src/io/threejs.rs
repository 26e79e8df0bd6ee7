//! three.js `LightProbe` JSON (see `formats/threejs.md`): the `toJSON` form
//! `{"metadata": …, "object": {"type": "LightProbe", "sh": [...], "intensity": f}}` (written,
//! and read by three.js's `ObjectLoader`) or the bare `{"sh": [27 floats], "intensity": f}`
//! (read only).
//! The 27 floats are `SphericalHarmonics3.toArray()`: interleaved `c0.rgb c1.rgb ...`, radiance
//! on the **no-CS** real SH (`t_k = s_k L_k`), right-handed y-up; `L = s·t·intensity`.

use super::{canonical_sh3, json_error, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{BasisScale, Convention, Frame, ProbeSet, Signal};
use serde_json::Value;
use std::path::Path;

/// three.js's convention at `intensity` 1 (stored `t = s·L / intensity`).
pub const fn convention() -> Convention {
    Convention {
        signal: Signal::Radiance,
        scale: 1.0,
        cs_phase: false,
        frame: Frame::Y_UP_RIGHT,
        basis: BasisScale::Orthonormal,
    }
}

/// Reads a `LightProbe` JSON into canonical SH3.
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| json_error(path, &e, "a three.js LightProbe JSON object"))?;
    let (obj, prefix) = match v.get("object") {
        Some(o) => {
            let ty = o.get("type").and_then(|t| t.as_str());
            if ty != Some("LightProbe") {
                return Err(Error::input(
                    path,
                    "object.type",
                    "\"LightProbe\"",
                    o.get("type").map_or("nothing".into(), |t| t.to_string()),
                ));
            }
            (o, "object.")
        }
        None => (&v, ""),
    };
    let sh = obj.get("sh").and_then(|s| s.as_array()).ok_or_else(|| {
        Error::input(
            path,
            format!("{prefix}sh"),
            "an array of 27 numbers",
            "nothing",
        )
    })?;
    if sh.len() != 27 {
        return Err(Error::input(
            path,
            format!("{prefix}sh"),
            "27 numbers (9 coefficients × rgb)",
            format!("{} values", sh.len()),
        ));
    }
    let mut t = Vec::with_capacity(27);
    for (i, x) in sh.iter().enumerate() {
        t.push(x.as_f64().ok_or_else(|| {
            Error::input(path, format!("{prefix}sh[{i}]"), "a number", x.to_string())
        })? as f32);
    }
    let intensity = match obj.get("intensity") {
        None => 1.0,
        Some(i) => i.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
            Error::input(
                path,
                format!("{prefix}intensity"),
                "a finite number",
                i.to_string(),
            )
        })?,
    };
    let (set, replaced) =
        ProbeSet::new_checked("sh3", convention(), t, 27, None, path, opts.non_finite)?;
    let mut canon = set
        .to_canonical_sh()
        .map_err(|e| super::relocate(e, path))?;
    for c in &mut canon.coeffs {
        *c = (*c as f64 * intensity) as f32;
    }
    if canon.coeffs.iter().any(|c| !c.is_finite()) {
        return Err(Error::input(
            path,
            format!("{prefix}intensity"),
            "an intensity that keeps sh × intensity within f32",
            intensity.to_string(),
        ));
    }
    let mut source = convention();
    if intensity != 0.0 {
        source.scale = 1.0 / intensity;
    }
    Ok(Loaded {
        data: ProbeData::Set(canon),
        source,
        replaced_non_finite: replaced,
    })
}

/// The JSON text for canonical SH3 `set` (one probe), intensity 1, in the form
/// `LightProbe.toJSON()` writes and `ObjectLoader.parse` reads: `metadata` and
/// `object: {type: "LightProbe", layers, matrix, up, color, intensity, sh}` (no `uuid`:
/// the same input writes the same bytes; three.js assigns one when it loads).
pub fn encode(path: &Path, set: &ProbeSet) -> Result<String> {
    if set.probe_count() != 1 {
        return Err(Error::input(
            path,
            "probes",
            "exactly one probe (a LightProbe holds one)",
            set.probe_count().to_string(),
        ));
    }
    let t = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    let identity = [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    Ok(serde_json::json!({
        "metadata": { "version": 4.6, "type": "Object", "generator": "probepack" },
        "object": {
            "type": "LightProbe",
            "layers": 1,
            "matrix": identity,
            "up": [0.0, 1.0, 0.0],
            "color": 0xFFFFFF,
            "intensity": 1.0,
            "sh": t.coeffs,
        }
    })
    .to_string())
}

/// Writes a `LightProbe` JSON atomically.
pub fn write(path: &Path, set: &ProbeSet) -> Result<()> {
    let s = encode(path, set)?;
    crate::fsio::write_atomic(path, s.as_bytes())
}
