//! Filament `cmgen` `sh.txt` (see `formats/filament.md`): 9 lines `(r, g, b);` with an
//! optional `// comment`, pre-scaled `u_k = L_k Â_l K_k / π`, right-handed y-up, and
//! x-mirrored by default (`cmgen` without `--no-mirror`), which is our
//! [`Frame::Y_UP_LEFT`].

use super::{canonical_sh3, engine_set, Loaded, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{Convention, Frame, ProbeSet};
use std::path::Path;

/// Filament's convention; `mirrored` = `cmgen`'s default x mirror.
pub const fn convention(mirrored: bool) -> Convention {
    Convention::prescaled(if mirrored {
        Frame::Y_UP_LEFT
    } else {
        Frame::Y_UP_RIGHT
    })
}

const NAMES: [&str; 9] = [
    "L00", "L1-1", "L10", "L11", "L2-2", "L2-1", "L20", "L21", "L22",
];

/// Parses the 27 stored values (interleaved rgb) of a `sh.txt`.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Vec<f32>> {
    let text = super::utf8_text(path, bytes)?;
    let mut out = Vec::with_capacity(27);
    let mut lines = 0;
    for (ln, line) in text.lines().enumerate() {
        let body = line.split("//").next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let bad = || {
            Error::input(
                path,
                format!("line {}", ln + 1),
                "(r, g, b); with three numbers",
                line.trim().to_string(),
            )
        };
        let body = body.strip_suffix(';').unwrap_or(body).trim();
        let inner = body
            .strip_prefix('(')
            .and_then(|b| b.strip_suffix(')'))
            .ok_or_else(bad)?;
        let vals: Vec<&str> = inner.split(',').map(|s| s.trim()).collect();
        if vals.len() != 3 {
            return Err(bad());
        }
        if lines == 9 {
            return Err(Error::input(
                path,
                format!("line {}", ln + 1),
                "exactly 9 coefficient lines (3 bands)",
                "a 10th line",
            ));
        }
        for v in vals {
            out.push(v.parse::<f32>().map_err(|_| bad())?);
        }
        lines += 1;
    }
    if lines != 9 {
        return Err(Error::input(
            path,
            "end of file",
            "9 coefficient lines (3 bands)",
            format!("{lines} lines"),
        ));
    }
    Ok(out)
}

/// Reads a `sh.txt` into canonical SH3 (`opts.filament_mirrored` says whether the file
/// is x-mirrored, `cmgen`'s default).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let stored = parse(path, bytes)?;
    engine_set(path, stored, convention(opts.filament_mirrored), None, opts)
}

/// The text of a `sh.txt` for canonical SH3 `set` (exactly one probe).
pub fn encode(path: &Path, set: &ProbeSet, mirrored: bool) -> Result<String> {
    if set.probe_count() != 1 {
        return Err(Error::input(
            path,
            "probes",
            "exactly one probe (sh.txt holds one)",
            set.probe_count().to_string(),
        ));
    }
    let u = canonical_sh3(path, set)?.from_canonical_sh(&convention(mirrored))?;
    let mut s = String::new();
    for (k, name) in NAMES.iter().enumerate() {
        let c = &u.coeffs[3 * k..3 * k + 3];
        s.push_str(&format!(
            "({:?}, {:?}, {:?}); // {name}, irradiance, pre-scaled base\n",
            c[0], c[1], c[2]
        ));
    }
    Ok(s)
}

/// Writes a `sh.txt` atomically.
pub fn write(path: &Path, set: &ProbeSet, mirrored: bool) -> Result<()> {
    let s = encode(path, set, mirrored)?;
    crate::fsio::write_atomic(path, s.as_bytes())
}
