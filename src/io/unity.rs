//! Unity `SphericalHarmonicsL2` (see `formats/unity.md`): 27 floats, planar
//! (`sh[c*9 + k]`, c = r, g, b), pre-scaled `u_k = L_k Â_l K_k / π` (so that
//! `E(d)/π = Σ u_k P_k(d)`), left-handed y-up (our x mirror, see [`crate::probe`]).
//!
//! Read from a JSON array of 27 numbers (or an array of such arrays), from a
//! text-serialised YAML asset (`sh[ 0]: ...` … `sh[26]: ...`, any number of probes),
//! and from the `unity_SHAr..SHC` shader constants. Written as JSON arrays and as
//! shader constants.

use super::{canonical_sh3, engine_set, json_error, Loaded, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{Convention, Frame, ProbeSet};
use serde_json::Value;
use std::path::Path;

/// Unity's convention: pre-scaled E/π monomial coefficients, left-handed y-up.
pub const fn convention() -> Convention {
    Convention::prescaled(Frame::Y_UP_LEFT)
}

/// Planar Unity order (`sh[c*9+k]`) → our interleaved order (`3k + c`).
fn planar_to_interleaved(p: &[f32]) -> Vec<f32> {
    let mut out = vec![0.0; 27];
    for c in 0..3 {
        for k in 0..9 {
            out[3 * k + c] = p[c * 9 + k];
        }
    }
    out
}

fn interleaved_to_planar(v: &[f32]) -> [f32; 27] {
    let mut out = [0.0; 27];
    for c in 0..3 {
        for k in 0..9 {
            out[c * 9 + k] = v[3 * k + c];
        }
    }
    out
}

fn numbers(path: &Path, v: &Value, at: &str, n: usize) -> Result<Vec<f32>> {
    let a = v
        .as_array()
        .filter(|a| a.len() == n)
        .ok_or_else(|| Error::input(path, at, format!("an array of {n} numbers"), short(v)))?;
    a.iter()
        .enumerate()
        .map(|(i, x)| {
            x.as_f64()
                .map(|f| f as f32)
                .ok_or_else(|| Error::input(path, format!("{at}[{i}]"), "a number", short(x)))
        })
        .collect()
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.len() > 60 {
        format!(
            "{}...",
            &s[..s.char_indices().nth(57).map_or(s.len(), |(i, _)| i)]
        )
    } else {
        s
    }
}

/// Reads a JSON array of 27 numbers, or an array of such arrays.
pub fn read_json(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| json_error(path, &e, "a JSON array of 27 numbers"))?;
    let arr = v
        .as_array()
        .ok_or_else(|| Error::input(path, "top level", "a JSON array", short(&v)))?;
    let probes: Vec<&Value> = if arr.first().is_some_and(|x| x.is_array()) {
        arr.iter().collect()
    } else {
        vec![&v]
    };
    let mut stored = Vec::with_capacity(probes.len() * 27);
    for (i, p) in probes.iter().enumerate() {
        let at = if probes.len() == 1 && !arr.first().is_some_and(|x| x.is_array()) {
            "top level".to_string()
        } else {
            format!("[{i}]")
        };
        stored.extend(planar_to_interleaved(&numbers(path, p, &at, 27)?));
    }
    engine_set(path, stored, convention(), None, opts)
}

/// Reads every `sh[ n]: value` field of a Unity YAML asset, in order, as groups of 27
/// (`sh[ 0]` … `sh[26]`). Any other line is ignored.
pub fn read_yaml(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let text = super::utf8_text(path, bytes)?;
    let mut planar = Vec::new();
    let mut stored = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let t = line.trim_start().trim_start_matches("- ").trim_start();
        let Some(rest) = t.strip_prefix("sh[") else {
            continue;
        };
        let bad = |what: &str| {
            Error::input(
                path,
                format!("line {}", ln + 1),
                what.to_string(),
                line.trim().to_string(),
            )
        };
        let close = rest.find(']').ok_or_else(|| bad("sh[<index>]: <number>"))?;
        let idx: usize = rest[..close]
            .trim()
            .parse()
            .map_err(|_| bad("sh[<index>]: <number>"))?;
        let val = rest[close + 1..]
            .trim_start()
            .strip_prefix(':')
            .ok_or_else(|| bad("sh[<index>]: <number>"))?
            .trim();
        let expect = planar.len();
        if idx != expect {
            return Err(bad(&format!(
                "sh[{expect:2}] (27 fields per probe, in order)"
            )));
        }
        let v: f32 = parse_yaml_float(val).ok_or_else(|| bad("a number after sh[n]:"))?;
        if !v.is_finite() && opts.non_finite == crate::probe::NonFinitePolicy::Reject {
            // Named here, as the file spells it (the planar index), not by the
            // interleaved coefficient the checked constructor would name.
            return Err(Error::NonFinite {
                at: crate::error::Location::new(
                    path,
                    format!("line {}, sh[{idx:2}] (probe {})", ln + 1, stored.len() / 27),
                ),
                found: val.to_string(),
            });
        }
        planar.push(v);
        if planar.len() == 27 {
            stored.extend(planar_to_interleaved(&planar));
            planar.clear();
        }
    }
    if !planar.is_empty() {
        return Err(Error::input(
            path,
            "end of file",
            "27 sh[n] fields per probe",
            format!("a last probe with {} fields", planar.len()),
        ));
    }
    if stored.is_empty() {
        return Err(Error::input(path, "", "sh[ n]: fields", "none"));
    }
    let positions = yaml_positions(path, text)?;
    if let Some(p) = &positions {
        if p.len() * 27 != stored.len() {
            return Err(Error::input(
                path,
                "m_Positions",
                format!("{} positions (one per probe)", stored.len() / 27),
                format!("{}", p.len()),
            ));
        }
    }
    engine_set(path, stored, convention(), positions, opts)
}

/// The `- {x: a, y: b, z: c}` entries of an `m_Positions:` list (LightProbes assets),
/// in Unity's frame, if the asset has one.
fn yaml_positions(path: &Path, text: &str) -> Result<Option<Vec<[f32; 3]>>> {
    let mut lines = text.lines().enumerate();
    let Some((_, head)) = lines.find(|(_, l)| l.trim() == "m_Positions:") else {
        return Ok(None);
    };
    let indent = head.len() - head.trim_start().len();
    let mut out = Vec::new();
    for (ln, line) in lines {
        let t = line.trim();
        let ind = line.len() - line.trim_start().len();
        let Some(body) = t.strip_prefix("- {").and_then(|b| b.strip_suffix('}')) else {
            // The list ends at the first line that is not an item at this depth.
            if t.starts_with('-') && ind >= indent {
                return Err(Error::input(
                    path,
                    format!("line {}", ln + 1),
                    "- {x: <n>, y: <n>, z: <n>}",
                    t.to_string(),
                ));
            }
            break;
        };
        let mut p = [0f32; 3];
        let mut seen = [false; 3];
        for part in body.split(',') {
            let (k, v) = part.split_once(':').unwrap_or(("", ""));
            let idx = match k.trim() {
                "x" => 0,
                "y" => 1,
                "z" => 2,
                _ => 3,
            };
            let val = parse_yaml_float(v.trim());
            match (idx, val) {
                (0..=2, Some(v)) => {
                    p[idx] = v;
                    seen[idx] = true;
                }
                _ => {
                    return Err(Error::input(
                        path,
                        format!("line {}", ln + 1),
                        "- {x: <n>, y: <n>, z: <n>}",
                        t.to_string(),
                    ))
                }
            }
        }
        if seen != [true; 3] {
            return Err(Error::input(
                path,
                format!("line {}", ln + 1),
                "- {x: <n>, y: <n>, z: <n>}",
                t.to_string(),
            ));
        }
        out.push(p);
    }
    Ok(Some(out))
}

/// YAML floats, including Unity's `.inf`, `-.inf`, `.nan` spellings (passed on as
/// non-finite for the sanitize policy to handle).
fn parse_yaml_float(s: &str) -> Option<f32> {
    match s {
        ".inf" | ".Inf" | ".INF" | "+.inf" => Some(f32::INFINITY),
        "-.inf" | "-.Inf" | "-.INF" => Some(f32::NEG_INFINITY),
        ".nan" | ".NaN" | ".NAN" => Some(f32::NAN),
        _ => s.parse().ok(),
    }
}

/// Unity's 27 planar floats per probe for canonical SH3 `set`.
pub fn to_unity(path: &Path, set: &ProbeSet) -> Result<Vec<[f32; 27]>> {
    let u = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    Ok(u.coeffs
        .chunks_exact(27)
        .map(interleaved_to_planar)
        .collect())
}

/// Writes the probes as JSON: one array of 27 numbers for one probe, an array of them
/// otherwise.
pub fn write_json(path: &Path, set: &ProbeSet) -> Result<()> {
    let probes = to_unity(path, set)?;
    let v = if probes.len() == 1 {
        serde_json::to_value(probes[0].to_vec())
    } else {
        serde_json::to_value(probes.iter().map(|p| p.to_vec()).collect::<Vec<_>>())
    }
    .map_err(|e| Error::Unsupported(format!("JSON: {e}")))?;
    crate::fsio::write_atomic(path, v.to_string().as_bytes())
}

/// The shader constants of one probe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShaderConstants {
    /// `unity_SHAr`, `unity_SHAg`, `unity_SHAb`: (u3, u1, u2, u0 − u6) per channel.
    pub sha: [[f32; 4]; 3],
    /// `unity_SHBr`, `unity_SHBg`, `unity_SHBb`: (u4, u5, 3·u6, u7) per channel.
    pub shb: [[f32; 4]; 3],
    /// `unity_SHC`: (u8r, u8g, u8b, 1).
    pub shc: [f32; 4],
}

/// Packs pre-scaled planar Unity coefficients into shader constants (in f64, then f32).
pub fn pack(u: &[f32; 27]) -> ShaderConstants {
    let g = |c: usize, k: usize| u[c * 9 + k] as f64;
    let mut sha = [[0f32; 4]; 3];
    let mut shb = [[0f32; 4]; 3];
    for c in 0..3 {
        sha[c] = [g(c, 3), g(c, 1), g(c, 2), g(c, 0) - g(c, 6)].map(|x| x as f32);
        shb[c] = [g(c, 4), g(c, 5), 3.0 * g(c, 6), g(c, 7)].map(|x| x as f32);
    }
    ShaderConstants {
        sha,
        shb,
        shc: [u[8], u[17], u[26], 1.0],
    }
}

/// Unpacks shader constants into planar Unity coefficients (inverse of [`pack`]).
pub fn unpack(s: &ShaderConstants) -> [f32; 27] {
    let mut u = [0f32; 27];
    for c in 0..3 {
        let a = s.sha[c].map(|x| x as f64);
        let b = s.shb[c].map(|x| x as f64);
        let u6 = b[2] / 3.0;
        let vals = [
            a[3] + u6,
            a[1],
            a[2],
            a[0],
            b[0],
            b[1],
            u6,
            b[3],
            s.shc[c] as f64,
        ];
        for (k, v) in vals.iter().enumerate() {
            u[c * 9 + k] = *v as f32;
        }
    }
    u
}

const NAMES_A: [&str; 3] = ["unity_SHAr", "unity_SHAg", "unity_SHAb"];
const NAMES_B: [&str; 3] = ["unity_SHBr", "unity_SHBg", "unity_SHBb"];

fn constants_json(s: &ShaderConstants) -> Value {
    let mut m = serde_json::Map::new();
    for c in 0..3 {
        m.insert(NAMES_A[c].into(), serde_json::json!(s.sha[c]));
        m.insert(NAMES_B[c].into(), serde_json::json!(s.shb[c]));
    }
    m.insert("unity_SHC".into(), serde_json::json!(s.shc));
    Value::Object(m)
}

/// The shader constants of canonical SH3 `set`, one per probe.
pub fn shader_constants(path: &Path, set: &ProbeSet) -> Result<Vec<ShaderConstants>> {
    Ok(to_unity(path, set)?.iter().map(pack).collect())
}

/// Writes the shader constants as JSON: one object with the seven `unity_SH*` keys for
/// one probe, `{"probes": [...]}` otherwise.
pub fn write_shader_constants(path: &Path, set: &ProbeSet) -> Result<()> {
    let cs = shader_constants(path, set)?;
    let v = if cs.len() == 1 {
        constants_json(&cs[0])
    } else {
        serde_json::json!({ "probes": cs.iter().map(constants_json).collect::<Vec<_>>() })
    };
    crate::fsio::write_atomic(path, v.to_string().as_bytes())
}

/// Reads shader constants written by [`write_shader_constants`] (unknown keys rejected).
pub fn read_shader_constants(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| json_error(path, &e, "a JSON object of unity_SH* constants"))?;
    let objs: Vec<(String, &Value)> = match v.get("probes").and_then(|p| p.as_array()) {
        Some(a) => a
            .iter()
            .enumerate()
            .map(|(i, o)| (format!("probes[{i}]."), o))
            .collect(),
        None => vec![(String::new(), &v)],
    };
    let mut stored = Vec::with_capacity(objs.len() * 27);
    for (prefix, o) in objs {
        let m = o.as_object().ok_or_else(|| {
            Error::input(
                path,
                prefix.clone(),
                "an object of unity_SH* constants",
                short(o),
            )
        })?;
        for k in m.keys() {
            if !NAMES_A.contains(&k.as_str()) && !NAMES_B.contains(&k.as_str()) && k != "unity_SHC"
            {
                return Err(Error::input(
                    path,
                    format!("{prefix}{k}"),
                    "only the keys unity_SHAr/g/b, unity_SHBr/g/b, unity_SHC",
                    format!("unknown key \"{k}\""),
                ));
            }
        }
        let get = |name: &str| -> Result<[f32; 4]> {
            let x = m.get(name).ok_or_else(|| {
                Error::input(
                    path,
                    format!("{prefix}{name}"),
                    format!("a \"{name}\" key"),
                    "nothing",
                )
            })?;
            let n = numbers(path, x, &format!("{prefix}{name}"), 4)?;
            Ok([n[0], n[1], n[2], n[3]])
        };
        let s = ShaderConstants {
            sha: [get(NAMES_A[0])?, get(NAMES_A[1])?, get(NAMES_A[2])?],
            shb: [get(NAMES_B[0])?, get(NAMES_B[1])?, get(NAMES_B[2])?],
            shc: get("unity_SHC")?,
        };
        stored.extend(planar_to_interleaved(&unpack(&s)));
    }
    engine_set(path, stored, convention(), None, opts)
}
