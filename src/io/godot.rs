//! Godot 4 `LightmapGIData` text resource (`.tres`, see `formats/godot.md`):
//! `probe_data = { ..., "points": PackedVector3Array(x, y, z, ...), "sh":
//! PackedColorArray(r, g, b, a, ...) }`: 9 Colors per probe (alpha unused), storing
//! `L_noCS / π` (radiance on the no-CS real SH, divided by π) in baked-exposure units,
//! right-handed y-up; `L = π·s·g`. `points` (if present) become positions.

use super::{canonical_sh3, engine_set, Loaded, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{BasisScale, Convention, Frame, ProbeSet, Signal};
use std::path::Path;

/// Godot's convention.
pub const fn convention() -> Convention {
    Convention {
        signal: Signal::Radiance,
        scale: 1.0 / std::f64::consts::PI,
        cs_phase: false,
        frame: Frame::Y_UP_RIGHT,
        basis: BasisScale::Orthonormal,
    }
}

fn line_of(text: &str, byte: usize) -> usize {
    text[..byte.min(text.len())].matches('\n').count() + 1
}

/// The numbers of `"key": Type(...)` in `text`, or `None` if the key is absent.
fn packed(path: &Path, text: &str, key: &str, ty: &str) -> Result<Option<Vec<f32>>> {
    let needle = format!("\"{key}\"");
    let Some(at) = text.find(&needle) else {
        return Ok(None);
    };
    let after = &text[at + needle.len()..];
    let bad = |what: String| {
        Error::input(
            path,
            format!("line {}", line_of(text, at)),
            what,
            format!("\"{key}\" without it"),
        )
    };
    let after = after
        .trim_start()
        .strip_prefix(':')
        .ok_or_else(|| bad(format!("\"{key}\": {ty}(...)")))?;
    let after = after.trim_start();
    let body = after
        .strip_prefix(ty)
        .and_then(|r| r.trim_start().strip_prefix('('))
        .ok_or_else(|| bad(format!("\"{key}\": {ty}(...)")))?;
    let close = body
        .find(')')
        .ok_or_else(|| bad(format!("a ')' closing {ty}(")))?;
    let inner = body[..close].trim();
    if inner.is_empty() {
        return Ok(Some(Vec::new()));
    }
    let base = text.len() - body.len();
    let mut out = Vec::new();
    let mut off = 0;
    for tok in inner.split(',') {
        let t = tok.trim();
        let v = match t {
            "inf" => f32::INFINITY,
            "-inf" | "inf_neg" => f32::NEG_INFINITY,
            "nan" => f32::NAN,
            _ => t.parse::<f32>().map_err(|_| {
                Error::input(
                    path,
                    format!(
                        "line {}, value {} of \"{key}\"",
                        line_of(text, base + off),
                        out.len()
                    ),
                    "a number",
                    t.to_string(),
                )
            })?,
        };
        out.push(v);
        off += tok.len() + 1;
    }
    Ok(Some(out))
}

/// Reads the probes of a `LightmapGIData` `.tres` into canonical SH3.
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let text = super::utf8_text(path, bytes)?;
    let sh = packed(path, text, "sh", "PackedColorArray")?.ok_or_else(|| {
        Error::input(
            path,
            "probe_data",
            "a \"sh\": PackedColorArray(...) entry",
            "none",
        )
    })?;
    if sh.is_empty() || sh.len() % 36 != 0 {
        return Err(Error::input(
            path,
            "\"sh\"",
            "a multiple of 36 numbers (9 Colors × rgba per probe)",
            format!("{} numbers", sh.len()),
        ));
    }
    let count = sh.len() / 36;
    let mut stored = Vec::with_capacity(count * 27);
    for p in sh.chunks_exact(36) {
        for c in p.chunks_exact(4) {
            stored.extend_from_slice(&c[..3]);
        }
    }
    let positions = match packed(path, text, "points", "PackedVector3Array")? {
        None => None,
        Some(v) => {
            if v.len() != 3 * count {
                return Err(Error::input(
                    path,
                    "\"points\"",
                    format!("{} numbers (one point per probe)", 3 * count),
                    format!("{} numbers", v.len()),
                ));
            }
            Some(v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
        }
    };
    engine_set(path, stored, convention(), positions, opts)
}

/// The `.tres` text for canonical SH3 `set` (with `points` if it has positions).
pub fn encode(path: &Path, set: &ProbeSet) -> Result<String> {
    let g = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    let mut sh = Vec::with_capacity(g.coeffs.len() / 3 * 4);
    for c in g.coeffs.chunks_exact(3) {
        sh.extend(c.iter().map(|v| format!("{v:?}")));
        sh.push("1.0".into());
    }
    let mut s = String::from(
        "[gd_resource type=\"LightmapGIData\" format=3]\n\n[resource]\nprobe_data = {\n",
    );
    if let Some(ps) = &g.positions {
        let pts: Vec<String> = ps.as_flattened().iter().map(|v| format!("{v:?}")).collect();
        s.push_str(&format!(
            "\"points\": PackedVector3Array({}),\n",
            pts.join(", ")
        ));
    }
    s.push_str(&format!(
        "\"sh\": PackedColorArray({})\n}}\n",
        sh.join(", ")
    ));
    Ok(s)
}

/// Writes a minimal `.tres` atomically.
pub fn write(path: &Path, set: &ProbeSet) -> Result<()> {
    let s = encode(path, set)?;
    crate::fsio::write_atomic(path, s.as_bytes())
}
