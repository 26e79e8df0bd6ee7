//! Our binary probe volume / probe set, `PPVOL` (see `formats/native_bin.md`).
//!
//! Little-endian, a fixed 128-byte header, a validity bitmask, the payload (f32 or f16)
//! and optional positions. The reader checks every size against the file length before
//! allocating anything and requires the file to end exactly where the header says.

use super::{Cursor, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{
    grid_count, AxisOrder, BasisScale, Convention, Frame, Handedness, ProbeSet, ProbeVolume,
    Signal, UpAxis,
};
use std::path::Path;

/// File magic: `PPVOL\0\0\x01`.
pub const MAGIC: [u8; 8] = *b"PPVOL\0\0\x01";
/// Format version written and read.
pub const VERSION: u32 = 1;
/// Header size in bytes.
pub const HEADER_BYTES: u32 = 128;
/// Bytes reserved for the encoding name (NUL padded, at least one NUL).
pub const NAME_BYTES: usize = 32;

const FLAG_VOLUME: u32 = 1;
const FLAG_POSITIONS: u32 = 2;

/// Serialises `data`; `half` stores the payload as IEEE f16 (errors if a value is out of
/// the f16 range).
pub fn encode(data: &ProbeData, half: bool) -> Result<Vec<u8>> {
    let set = data.set();
    let count = set.probe_count();
    let name = set.encoding.name().as_bytes();
    if name.len() >= NAME_BYTES || !set.encoding.name().is_ascii() {
        return Err(Error::Unsupported(format!(
            "encoding name '{}' longer than {} ASCII bytes",
            set.encoding.name(),
            NAME_BYTES - 1
        )));
    }
    let (mut flags, dims, origin, spacing, axis, valid): (u32, _, _, _, _, Vec<bool>) = match data {
        ProbeData::Set(_) => (
            0,
            [0u32; 3],
            [0f32; 3],
            [0f32; 3],
            AxisOrder::Xyz,
            vec![true; count],
        ),
        ProbeData::Volume(v) => (
            FLAG_VOLUME,
            v.dims,
            v.origin,
            v.spacing,
            v.axis_order,
            v.valid.clone(),
        ),
    };
    if set.positions.is_some() {
        flags |= FLAG_POSITIONS;
    }
    let c = &set.convention;
    let mut b = Vec::with_capacity(HEADER_BYTES as usize + count * set.coeffs_per_probe * 4);
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&HEADER_BYTES.to_le_bytes());
    b.extend_from_slice(&flags.to_le_bytes());
    for d in dims {
        b.extend_from_slice(&d.to_le_bytes());
    }
    for v in origin.iter().chain(spacing.iter()) {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&c.scale.to_le_bytes());
    let mut nm = [0u8; NAME_BYTES];
    nm[..name.len()].copy_from_slice(name);
    b.extend_from_slice(&nm);
    b.push(match axis {
        AxisOrder::Xyz => 0,
        AxisOrder::Zyx => 1,
    });
    b.push(half as u8);
    b.push((c.signal == Signal::Irradiance) as u8);
    b.push(c.cs_phase as u8);
    b.push((c.frame.up == UpAxis::Z) as u8);
    b.push((c.frame.handedness == Handedness::Left) as u8);
    b.push((c.basis == BasisScale::Polynomial) as u8);
    b.push(0);
    b.extend_from_slice(&(set.coeffs_per_probe as u32).to_le_bytes());
    b.extend_from_slice(&(count as u64).to_le_bytes());
    b.resize(HEADER_BYTES as usize, 0);
    let mut mask = vec![0u8; count.div_ceil(8)];
    for (i, v) in valid.iter().enumerate() {
        if *v {
            mask[i / 8] |= 1 << (i % 8);
        }
    }
    b.extend_from_slice(&mask);
    for (i, v) in set.coeffs.iter().enumerate() {
        if half {
            let h = half::f16::from_f32(*v);
            if !h.is_finite() {
                return Err(Error::Unsupported(format!(
                    "value {v} (probe {}, coefficient {}) outside the f16 range",
                    i / set.coeffs_per_probe,
                    i % set.coeffs_per_probe
                )));
            }
            b.extend_from_slice(&h.to_bits().to_le_bytes());
        } else {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    if let Some(ps) = &set.positions {
        for v in ps.as_flattened() {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(b)
}

/// Writes `data` to `path` atomically.
pub fn write(path: &Path, data: &ProbeData, half: bool) -> Result<()> {
    let b = encode(data, half)?;
    crate::fsio::write_atomic(path, &b)
}

fn flag_byte(c: &mut Cursor, what: &str, max: u8) -> Result<u8> {
    let at = c.pos;
    let v = c.u8(what)?;
    if v > max {
        return Err(Error::input(
            c.path,
            format!("byte {at} ({what})"),
            format!("0..={max}"),
            v.to_string(),
        ));
    }
    Ok(v)
}

/// Reads a `PPVOL` file (content `bytes`, named `path` in errors). The probes keep
/// their stored convention (also returned as `source`).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let mut c = Cursor::new(path, bytes);
    let magic = c.take(8, "magic")?;
    if magic != MAGIC {
        return Err(Error::input(
            path,
            "byte 0",
            "the magic PPVOL\\0\\0\\x01",
            format!("{magic:02x?}"),
        ));
    }
    let version = c.u32("version")?;
    if version != VERSION {
        return Err(Error::input(
            path,
            "byte 8 (version)",
            format!("version {VERSION}"),
            version.to_string(),
        ));
    }
    let hb = c.u32("header size")?;
    if hb != HEADER_BYTES {
        return Err(Error::input(
            path,
            "byte 12 (header size)",
            format!("{HEADER_BYTES}"),
            hb.to_string(),
        ));
    }
    // The whole fixed header must be present before any field is interpreted.
    if bytes.len() < HEADER_BYTES as usize {
        return Err(Error::input(
            path,
            format!("byte {}", bytes.len()),
            format!("a {HEADER_BYTES}-byte header"),
            format!("a {}-byte file", bytes.len()),
        ));
    }
    let flags = c.u32("flags")?;
    if flags & !(FLAG_VOLUME | FLAG_POSITIONS) != 0 {
        return Err(Error::input(
            path,
            "byte 16 (flags)",
            "flags with only bits 0 (volume) and 1 (positions)",
            format!("{flags:#x}"),
        ));
    }
    let dims = [c.u32("dims")?, c.u32("dims")?, c.u32("dims")?];
    let origin = [c.f32("origin")?, c.f32("origin")?, c.f32("origin")?];
    let spacing = [c.f32("spacing")?, c.f32("spacing")?, c.f32("spacing")?];
    let scale = c.f64("scale")?;
    let name_at = c.pos;
    let name = c.take(NAME_BYTES, "encoding name")?;
    let end = name.iter().position(|&b| b == 0).ok_or_else(|| {
        Error::input(
            path,
            format!("byte {name_at} (encoding name)"),
            "a NUL-terminated name",
            "no NUL",
        )
    })?;
    let encoding = std::str::from_utf8(&name[..end])
        .ok()
        .filter(|s| s.is_ascii())
        .ok_or_else(|| {
            Error::input(
                path,
                format!("byte {name_at} (encoding name)"),
                "an ASCII name",
                format!("{:02x?}", &name[..end]),
            )
        })?
        .to_string();
    let axis = flag_byte(&mut c, "axis order", 1)?;
    let half = flag_byte(&mut c, "payload type", 1)? == 1;
    let signal = flag_byte(&mut c, "signal", 1)?;
    let cs = flag_byte(&mut c, "cs phase", 1)?;
    let up = flag_byte(&mut c, "up axis", 1)?;
    let hand = flag_byte(&mut c, "handedness", 1)?;
    let basis = flag_byte(&mut c, "basis scale", 1)?;
    flag_byte(&mut c, "reserved", 0)?;
    let cpp_at = c.pos;
    let cpp = c.u32("coeffs per probe")? as u64;
    let count_at = c.pos;
    let count = c.u64("probe count")?;
    let reserved = c.take(HEADER_BYTES as usize - c.pos, "reserved header bytes")?;
    if reserved.iter().any(|&b| b != 0) {
        return Err(Error::input(
            path,
            format!("byte {count_at}+8 (reserved)"),
            "zero bytes",
            "non-zero bytes",
        ));
    }
    if cpp == 0 {
        return Err(Error::input(
            path,
            format!("byte {cpp_at} (coeffs per probe)"),
            "at least 1",
            "0",
        ));
    }
    let is_volume = flags & FLAG_VOLUME != 0;
    if is_volume {
        let n = grid_count(dims).map(|n| n as u64);
        if n != Some(count) {
            return Err(Error::input(
                path,
                format!("byte {count_at} (probe count)"),
                format!("dims {dims:?} to multiply to the probe count"),
                format!("probe count {count}"),
            ));
        }
    }
    // Sizes, in u64 with overflow checks, against the file length.
    let elem = if half { 2u64 } else { 4 };
    let mask_len = count.div_ceil(8);
    let values = count.checked_mul(cpp);
    let payload = values.and_then(|v| v.checked_mul(elem));
    let pos_len = if flags & FLAG_POSITIONS != 0 {
        count.checked_mul(12)
    } else {
        Some(0)
    };
    let total = payload.zip(pos_len).and_then(|(p, q)| {
        (HEADER_BYTES as u64 + mask_len)
            .checked_add(p)?
            .checked_add(q)
    });
    match total {
        Some(t) if t == bytes.len() as u64 => {}
        _ => {
            return Err(Error::input(
                path,
                format!("byte {}", bytes.len()),
                match total {
                    Some(t) => format!(
                        "a file of {t} bytes ({count} probes × {cpp} values × {elem} bytes + mask + header)"
                    ),
                    None => format!("a representable size for {count} probes × {cpp} values"),
                },
                format!("{} bytes", bytes.len()),
            ))
        }
    }
    // Now every size is known to fit in the file (so in memory).
    let count = count as usize;
    let cpp = cpp as usize;
    let mask = c.take(mask_len as usize, "validity mask")?;
    let valid: Vec<bool> = (0..count)
        .map(|i| mask[i / 8] & (1 << (i % 8)) != 0)
        .collect();
    let raw = c.take(count * cpp * elem as usize, "payload")?;
    let coeffs: Vec<f32> = if half {
        raw.chunks_exact(2)
            .map(|b| half::f16::from_bits(u16::from_le_bytes([b[0], b[1]])).to_f32())
            .collect()
    } else {
        raw.chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    };
    let positions = if flags & FLAG_POSITIONS != 0 {
        let raw = c.take(count * 12, "positions")?;
        let f: Vec<f32> = raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Some(f.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
    } else {
        None
    };
    let convention = Convention {
        signal: if signal == 1 {
            Signal::Irradiance
        } else {
            Signal::Radiance
        },
        scale,
        cs_phase: cs == 1,
        frame: Frame {
            up: if up == 1 { UpAxis::Z } else { UpAxis::Y },
            handedness: if hand == 1 {
                Handedness::Left
            } else {
                Handedness::Right
            },
        },
        basis: if basis == 1 {
            BasisScale::Polynomial
        } else {
            BasisScale::Orthonormal
        },
    };
    let (set, replaced) = ProbeSet::new_checked(
        encoding,
        convention,
        coeffs,
        cpp,
        positions,
        path,
        opts.non_finite,
    )?;
    let data = if is_volume {
        ProbeData::Volume(ProbeVolume::new(
            set,
            dims,
            origin,
            spacing,
            if axis == 1 {
                AxisOrder::Zyx
            } else {
                AxisOrder::Xyz
            },
            valid,
            path,
        )?)
    } else {
        ProbeData::Set(set)
    };
    Ok(Loaded {
        data,
        source: convention,
        replaced_non_finite: replaced,
    })
}
