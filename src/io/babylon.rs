//! Babylon.js `.env` (see `formats/babylon.md`): 8-byte magic
//! `86 16 87 96 F6 D6 96 36`, then a NUL-terminated JSON header whose `irradiance` is a
//! spherical polynomial `{x, y, z, xx, yy, zz, yz, zx, xy}` (each `[r, g, b]`);
//! left-handed y-up. Also reads the bare JSON header.
//!
//! Per the spec: `h = FromPolynomial(p)` (Babylon's constants, times π) is `E/π` on the
//! CS real SH, and `L = π·h/Â`. [`to_polynomial`] is the exact inverse of
//! [`from_polynomial`] (a linear map of the 9 terms, solved in closed form).

use super::{canonical_sh3, json_error, Loaded, ReadOptions, BABYLON_MAGIC};
use crate::error::{Error, Result};
use crate::probe::{BasisScale, Convention, Frame, ProbeSet, Signal};
use serde_json::Value;
use std::f64::consts::PI;
use std::path::Path;

/// The polynomial terms, in the order of [`from_polynomial`]'s argument.
pub const TERMS: [&str; 9] = ["x", "y", "z", "xx", "yy", "zz", "yz", "zx", "xy"];

// Babylon's `SphericalHarmonics.FromPolynomial` constants (sphericalPolynomial.ts, as
// quoted by the spec).
const C00: f64 = 0.376127;
const C1: f64 = 0.977204;
const C2: f64 = 1.16538;
const C20A: f64 = 1.34567;
const C20B: f64 = 0.672834;

/// The convention of `h`: `E/π`, CS, left-handed y-up.
pub const fn convention() -> Convention {
    Convention {
        signal: Signal::Irradiance,
        scale: 1.0 / PI,
        cs_phase: true,
        frame: Frame::Y_UP_LEFT,
        basis: BasisScale::Orthonormal,
    }
}

/// `h = FromPolynomial(p)` for one channel; `p` in [`TERMS`] order.
pub fn from_polynomial(p: [f64; 9]) -> [f64; 9] {
    let [x, y, z, xx, yy, zz, yz, zx, xy] = p;
    [
        C00 * (xx + yy + zz),
        -C1 * y,
        C1 * z,
        -C1 * x,
        C2 * xy,
        -C2 * yz,
        C20A * zz - C20B * (xx + yy),
        -C2 * zx,
        C2 * (xx - yy),
    ]
    .map(|v| v * PI)
}

/// The exact inverse of [`from_polynomial`]: with `S = xx + yy + zz = h0/(π C00)`,
/// `h6/π = C20A zz − C20B (S − zz)` gives `zz`, and `xx ± yy` follow.
pub fn to_polynomial(h: [f64; 9]) -> [f64; 9] {
    let h = h.map(|v| v / PI);
    let s = h[0] / C00;
    let zz = (h[6] + C20B * s) / (C20A + C20B);
    let d = h[8] / C2;
    let xx = (s - zz + d) / 2.0;
    let yy = (s - zz - d) / 2.0;
    [
        -h[3] / C1,
        -h[1] / C1,
        h[2] / C1,
        xx,
        yy,
        zz,
        -h[5] / C2,
        -h[7] / C2,
        h[4] / C2,
    ]
}

/// Reads the header JSON (`bytes` is the JSON text alone).
pub fn read_json(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| json_error(path, &e, "a Babylon .env JSON header"))?;
    let irr = v
        .get("irradiance")
        .ok_or_else(|| Error::input(path, "irradiance", "an irradiance polynomial", "nothing"))?;
    let mut p = [[0f64; 9]; 3];
    for (t, name) in TERMS.iter().enumerate() {
        let at = format!("irradiance.{name}");
        let rgb = irr
            .get(name)
            .and_then(|a| a.as_array())
            .filter(|a| a.len() == 3)
            .ok_or_else(|| {
                Error::input(
                    path,
                    &at,
                    "[r, g, b]",
                    irr.get(name).map_or("nothing".into(), |x| x.to_string()),
                )
            })?;
        for (c, x) in rgb.iter().enumerate() {
            p[c][t] = x.as_f64().ok_or_else(|| {
                Error::input(path, format!("{at}[{c}]"), "a number", x.to_string())
            })?;
        }
    }
    let mut stored = vec![0f32; 27];
    for (c, pc) in p.iter().enumerate() {
        let h = from_polynomial(*pc);
        for k in 0..9 {
            stored[3 * k + c] = h[k] as f32;
        }
    }
    super::engine_set(path, stored, convention(), None, opts)
}

/// Reads a `.env` file: magic, then the NUL-terminated JSON header.
pub fn read_env(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    if !bytes.starts_with(&BABYLON_MAGIC) {
        return Err(Error::input(
            path,
            "byte 0",
            "the .env magic 86 16 87 96 F6 D6 96 36",
            format!("{:02x?}", &bytes[..bytes.len().min(8)]),
        ));
    }
    let rest = &bytes[8..];
    let end = rest.iter().position(|&b| b == 0).ok_or_else(|| {
        Error::input(
            path,
            format!("byte {}", bytes.len()),
            "a NUL byte ending the JSON header",
            "end of file",
        )
    })?;
    let header = &rest[..end];
    check_mip_lengths(path, header, (8 + end + 1) as u64, bytes.len() as u64)?;
    read_json(path, header, opts)
}

/// The header lists the specular mips as `specular.mipmaps[i] = {position, length}`
/// (bytes from the end of the header's NUL): every mip must lie inside the file, so a
/// truncated `.env` is refused rather than read as a complete one.
fn check_mip_lengths(path: &Path, header: &[u8], data_start: u64, file_len: u64) -> Result<()> {
    let Ok(v) = serde_json::from_slice::<Value>(header) else {
        // read_json reports the syntax error with its line and column.
        return Ok(());
    };
    let Some(mips) = v.pointer("/specular/mipmaps") else {
        return Ok(());
    };
    let mips = mips.as_array().ok_or_else(|| {
        Error::input(
            path,
            "specular.mipmaps",
            "an array of {position, length}",
            mips.to_string(),
        )
    })?;
    let data_len = file_len - data_start;
    for (i, m) in mips.iter().enumerate() {
        let field = |k: &str| {
            m.get(k).and_then(|x| x.as_u64()).ok_or_else(|| {
                Error::input(
                    path,
                    format!("specular.mipmaps[{i}].{k}"),
                    "a non-negative whole number of bytes",
                    m.get(k).map_or("nothing".into(), |x| x.to_string()),
                )
            })
        };
        let (pos, len) = (field("position")?, field("length")?);
        let end = pos.checked_add(len).filter(|&e| e <= data_len);
        if end.is_none() {
            return Err(Error::input(
                path,
                format!("specular.mipmaps[{i}]"),
                format!(
                    "{len} bytes at byte {} (position {pos} after the header), inside the file",
                    data_start.saturating_add(pos)
                ),
                format!("a file of {file_len} bytes (truncated?)"),
            ));
        }
    }
    Ok(())
}

/// The `.env` bytes (magic + JSON header with the irradiance polynomial, version 1, no
/// specular data) for canonical SH3 `set` (one probe).
pub fn encode_env(path: &Path, set: &ProbeSet) -> Result<Vec<u8>> {
    if set.probe_count() != 1 {
        return Err(Error::input(
            path,
            "probes",
            "exactly one probe (an .env holds one)",
            set.probe_count().to_string(),
        ));
    }
    let h = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    let mut irr = serde_json::Map::new();
    let mut polys = [[0f64; 9]; 3];
    for (c, poly) in polys.iter_mut().enumerate() {
        let hc: [f64; 9] = std::array::from_fn(|k| h.coeffs[3 * k + c] as f64);
        *poly = to_polynomial(hc);
    }
    for (t, name) in TERMS.iter().enumerate() {
        irr.insert(
            (*name).into(),
            serde_json::json!([polys[0][t], polys[1][t], polys[2][t]]),
        );
    }
    let doc = serde_json::json!({ "version": 1, "irradiance": Value::Object(irr) });
    let mut b = BABYLON_MAGIC.to_vec();
    b.extend_from_slice(doc.to_string().as_bytes());
    b.push(0);
    Ok(b)
}

/// Writes a minimal `.env` atomically.
pub fn write_env(path: &Path, set: &ProbeSet) -> Result<()> {
    let b = encode_env(path, set)?;
    crate::fsio::write_atomic(path, &b)
}
