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
    check_name(set.encoding.name())?;
    let header = header_of(data, half);
    let mut b = header.to_bytes();
    b.reserve(count.div_ceil(8) + count * set.coeffs_per_probe * 4);
    let mask_at = b.len();
    b.resize(mask_at + count.div_ceil(8), 0);
    let mask = &mut b[mask_at..];
    match data {
        ProbeData::Set(_) => (0..count).for_each(|i| mask[i / 8] |= 1 << (i % 8)),
        ProbeData::Volume(v) => {
            for (i, ok) in v.valid.iter().enumerate() {
                if *ok {
                    mask[i / 8] |= 1 << (i % 8);
                }
            }
        }
    }
    push_payload(&mut b, &set.coeffs, set.coeffs_per_probe, 0, half)?;
    if let Some(ps) = &set.positions {
        for v in ps.as_flattened() {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(b)
}

/// The header that [`encode`] writes for `data`.
pub fn header_of(data: &ProbeData, half: bool) -> Header {
    let set = data.set();
    let (is_volume, dims, origin, spacing, axis) = match data {
        ProbeData::Set(_) => (false, [0u32; 3], [0f32; 3], [0f32; 3], AxisOrder::Xyz),
        ProbeData::Volume(v) => (true, v.dims, v.origin, v.spacing, v.axis_order),
    };
    Header {
        is_volume,
        has_positions: set.positions.is_some(),
        dims,
        origin,
        spacing,
        encoding: set.encoding.name().to_string(),
        axis,
        half,
        convention: set.convention,
        coeffs_per_probe: set.coeffs_per_probe,
        count: set.probe_count(),
    }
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

/// The fixed header of a `PPVOL` file, checked against the file's length: every
/// section size below is known to fit in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Grid fields are meaningful (bit 0 of the flags).
    pub is_volume: bool,
    /// Positions follow the payload (bit 1 of the flags).
    pub has_positions: bool,
    /// Grid size (0 for a probe set).
    pub dims: [u32; 3],
    /// World position of probe (0, 0, 0).
    pub origin: [f32; 3],
    /// Distance between neighbouring probes.
    pub spacing: [f32; 3],
    /// Encoding name as stored.
    pub encoding: String,
    /// Order of probes in the flat arrays.
    pub axis: AxisOrder,
    /// Payload stored as f16.
    pub half: bool,
    /// The stored convention.
    pub convention: Convention,
    /// Values per probe (at least 1).
    pub coeffs_per_probe: usize,
    /// Probes.
    pub count: usize,
}

impl Header {
    /// Bytes of the validity mask.
    pub fn mask_bytes(&self) -> usize {
        self.count.div_ceil(8)
    }

    /// Bytes per stored value (2 or 4).
    pub fn value_bytes(&self) -> usize {
        if self.half {
            2
        } else {
            4
        }
    }

    /// The 128 header bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let c = &self.convention;
        let mut flags = 0u32;
        if self.is_volume {
            flags |= FLAG_VOLUME;
        }
        if self.has_positions {
            flags |= FLAG_POSITIONS;
        }
        let mut b = Vec::with_capacity(HEADER_BYTES as usize);
        b.extend_from_slice(&MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        b.extend_from_slice(&HEADER_BYTES.to_le_bytes());
        b.extend_from_slice(&flags.to_le_bytes());
        for d in self.dims {
            b.extend_from_slice(&d.to_le_bytes());
        }
        for v in self.origin.iter().chain(self.spacing.iter()) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&c.scale.to_le_bytes());
        let name = self.encoding.as_bytes();
        let mut nm = [0u8; NAME_BYTES];
        nm[..name.len()].copy_from_slice(name);
        b.extend_from_slice(&nm);
        b.push(match self.axis {
            AxisOrder::Xyz => 0,
            AxisOrder::Zyx => 1,
        });
        b.push(self.half as u8);
        b.push((c.signal == Signal::Irradiance) as u8);
        b.push(c.cs_phase as u8);
        b.push((c.frame.up == UpAxis::Z) as u8);
        b.push((c.frame.handedness == Handedness::Left) as u8);
        b.push((c.basis == BasisScale::Polynomial) as u8);
        b.push(0);
        b.extend_from_slice(&(self.coeffs_per_probe as u32).to_le_bytes());
        b.extend_from_slice(&(self.count as u64).to_le_bytes());
        b.resize(HEADER_BYTES as usize, 0);
        b
    }
}

/// Checks that `name` fits the header's encoding field.
fn check_name(name: &str) -> Result<()> {
    if name.len() >= NAME_BYTES || !name.is_ascii() {
        return Err(Error::Unsupported(format!(
            "encoding name '{}' longer than {} ASCII bytes",
            name,
            NAME_BYTES - 1
        )));
    }
    Ok(())
}

/// Appends probe-major `coeffs` (`per_probe` values each) as f32, or as f16 when `half`
/// (an error names the value's probe, counted from `first_probe`, if it is outside the
/// f16 range).
pub(crate) fn push_payload(
    b: &mut Vec<u8>,
    coeffs: &[f32],
    per_probe: usize,
    first_probe: usize,
    half: bool,
) -> Result<()> {
    let at = b.len();
    if !half {
        // Sized once and filled in place: a loop the compiler vectorises.
        b.resize(at + 4 * coeffs.len(), 0);
        for (d, v) in b[at..].chunks_exact_mut(4).zip(coeffs) {
            d.copy_from_slice(&v.to_le_bytes());
        }
        return Ok(());
    }
    b.resize(at + 2 * coeffs.len(), 0);
    for (i, (d, v)) in b[at..].chunks_exact_mut(2).zip(coeffs).enumerate() {
        let h = half::f16::from_f32(*v);
        if !h.is_finite() {
            b.truncate(at);
            return Err(Error::Unsupported(format!(
                "value {v} (probe {}, coefficient {}) outside the f16 range",
                first_probe + i / per_probe,
                i % per_probe
            )));
        }
        d.copy_from_slice(&h.to_bits().to_le_bytes());
    }
    Ok(())
}

/// Decodes stored payload bytes (f32 or f16, little-endian) to f32.
pub(crate) fn decode_payload(raw: &[u8], half: bool, out: &mut Vec<f32>) {
    let elem = if half { 2 } else { 4 };
    out.resize(raw.len() / elem, 0.0);
    if half {
        for (v, b) in out.iter_mut().zip(raw.chunks_exact(2)) {
            *v = half::f16::from_bits(u16::from_le_bytes([b[0], b[1]])).to_f32();
        }
    } else {
        for (v, b) in out.iter_mut().zip(raw.chunks_exact(4)) {
            *v = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
        }
    }
}

/// Parses and checks the header at the start of `bytes` (the first up to 128 bytes of a
/// file of `file_len` bytes named `path`): every field is range-checked and every
/// section size is computed (64-bit, overflow-checked) and compared with `file_len`.
pub fn parse_header(path: &Path, bytes: &[u8], file_len: u64) -> Result<Header> {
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
            format!("byte {file_len}"),
            format!("a {HEADER_BYTES}-byte header"),
            format!("a {file_len}-byte file"),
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
        Some(t) if t == file_len => {}
        _ => {
            return Err(Error::input(
                path,
                format!("byte {file_len}"),
                match total {
                    Some(t) => format!(
                        "a file of {t} bytes ({count} probes × {cpp} values × {elem} bytes + mask + header)"
                    ),
                    None => format!("a representable size for {count} probes × {cpp} values"),
                },
                format!("{file_len} bytes"),
            ))
        }
    }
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
    // The sizes fit in the file, so in memory.
    Ok(Header {
        is_volume,
        has_positions: flags & FLAG_POSITIONS != 0,
        dims,
        origin,
        spacing,
        encoding,
        axis: if axis == 1 {
            AxisOrder::Zyx
        } else {
            AxisOrder::Xyz
        },
        half,
        convention,
        coeffs_per_probe: cpp as usize,
        count: count as usize,
    })
}

/// Reads a `PPVOL` file (content `bytes`, named `path` in errors). The probes keep
/// their stored convention (also returned as `source`).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let h = parse_header(
        path,
        &bytes[..bytes.len().min(HEADER_BYTES as usize)],
        bytes.len() as u64,
    )?;
    let mut c = Cursor::new(path, bytes);
    c.pos = HEADER_BYTES as usize;
    let (count, cpp) = (h.count, h.coeffs_per_probe);
    let mask = c.take(h.mask_bytes(), "validity mask")?;
    let valid: Vec<bool> = (0..count)
        .map(|i| mask[i / 8] & (1 << (i % 8)) != 0)
        .collect();
    let raw = c.take(count * cpp * h.value_bytes(), "payload")?;
    let mut coeffs = Vec::new();
    decode_payload(raw, h.half, &mut coeffs);
    let positions = if h.has_positions {
        let raw = c.take(count * 12, "positions")?;
        let f: Vec<f32> = raw
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        Some(f.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
    } else {
        None
    };
    let (set, replaced) = ProbeSet::new_checked(
        h.encoding.clone(),
        h.convention,
        coeffs,
        cpp,
        positions,
        path,
        opts.non_finite,
    )?;
    let data = if h.is_volume {
        ProbeData::Volume(ProbeVolume::new(
            set, h.dims, h.origin, h.spacing, h.axis, valid, path,
        )?)
    } else {
        ProbeData::Set(set)
    };
    Ok(Loaded {
        data,
        source: h.convention,
        replaced_non_finite: replaced,
    })
}
