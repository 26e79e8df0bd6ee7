//! Raw little-endian f32 SH dumps described by a [`RawLayout`], and the JSON layout
//! description a custom engine export comes with (like `room.json`; see
//! `formats/raw.md`).

use super::{Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{
    grid_count, sh_encoding, AxisOrder, BasisScale, Convention, Frame, Handedness, ProbeSet,
    ProbeVolume, Signal, UpAxis,
};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// Order of the colour channels in the dump.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelOrder {
    /// r, g, b.
    Rgb,
    /// b, g, r.
    Bgr,
}

/// Order of the values of one probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoeffOrder {
    /// `c0.rgb c1.rgb ...` (coefficient-major).
    Interleaved,
    /// all coefficients of the first channel, then the second, then the third.
    Planar,
}

/// How many probes, and where (a grid or a plain list).
#[derive(Debug, Clone, PartialEq)]
pub enum RawCount {
    /// A list of probes.
    Probes(usize),
    /// A grid.
    Grid {
        /// Grid size.
        dims: [u32; 3],
        /// Position of probe (0,0,0).
        origin: [f32; 3],
        /// Probe spacing per axis.
        spacing: [f32; 3],
        /// Order of probes in the file.
        axis_order: AxisOrder,
    },
}

/// Description of a raw f32 dump.
#[derive(Debug, Clone, PartialEq)]
pub struct RawLayout {
    /// Probe count or grid.
    pub count: RawCount,
    /// Floats from the start of one probe to the next; `0` = tightly packed (3·order²).
    pub stride_floats: usize,
    /// Bytes skipped at the start of the file.
    pub offset_bytes: usize,
    /// Channel order.
    pub channel_order: ChannelOrder,
    /// Coefficient order.
    pub coeff_order: CoeffOrder,
    /// SH order (bands 0..order).
    pub sh_order: usize,
    /// Convention of the stored values.
    pub convention: Convention,
}

impl RawLayout {
    fn probes(&self) -> Option<usize> {
        match &self.count {
            RawCount::Probes(n) => Some(*n),
            RawCount::Grid { dims, .. } => grid_count(*dims),
        }
    }
}

/// Decodes a dump into a probe set in `layout.convention` (rgb interleaved), checking
/// the size first. Returns the set and the count of replaced non-finite values.
pub fn decode(
    path: &Path,
    bytes: &[u8],
    layout: &RawLayout,
    opts: &ReadOptions,
) -> Result<(ProbeSet, usize)> {
    if !(1..=9).contains(&layout.sh_order) {
        return Err(Error::input(
            path,
            "layout",
            "SH order 1..=9",
            layout.sh_order.to_string(),
        ));
    }
    let n = layout.sh_order * layout.sh_order;
    let per = 3 * n;
    let stride = if layout.stride_floats == 0 {
        per
    } else {
        layout.stride_floats
    };
    if stride < per {
        return Err(Error::input(
            path,
            "layout stride",
            format!("a stride of at least {per} floats"),
            stride.to_string(),
        ));
    }
    let count = layout.probes().ok_or_else(|| {
        Error::input(
            path,
            "layout",
            "a probe count that fits in memory",
            "overflow",
        )
    })?;
    // The last probe needs only `per` floats, not a whole stride.
    let need = count
        .checked_sub(1)
        .map(|c| {
            c.checked_mul(stride)
                .and_then(|v| v.checked_add(per))
                .and_then(|v| v.checked_mul(4))
        })
        .unwrap_or(Some(0))
        .and_then(|v| v.checked_add(layout.offset_bytes));
    match need {
        Some(need) if need <= bytes.len() => {
            if layout.stride_floats == 0 && need != bytes.len() {
                return Err(Error::input(
                    path,
                    format!("byte {}", bytes.len()),
                    format!(
                        "{need} bytes ({count} probes × {per} f32 + offset {})",
                        layout.offset_bytes
                    ),
                    format!("{} bytes", bytes.len()),
                ));
            }
        }
        _ => {
            return Err(Error::input(
                path,
                format!("byte {}", bytes.len()),
                match need {
                    Some(need) => format!("at least {need} bytes ({count} probes × {per} f32)"),
                    None => format!("a representable size for {count} probes"),
                },
                format!("{} bytes", bytes.len()),
            ))
        }
    }
    let mut coeffs = vec![0f32; count * per];
    let ch_map = match layout.channel_order {
        ChannelOrder::Rgb => [0, 1, 2],
        ChannelOrder::Bgr => [2, 1, 0],
    };
    for p in 0..count {
        let base = layout.offset_bytes + p * stride * 4;
        for j in 0..per {
            let o = base + 4 * j;
            let v = f32::from_le_bytes([bytes[o], bytes[o + 1], bytes[o + 2], bytes[o + 3]]);
            let (k, ch) = match layout.coeff_order {
                CoeffOrder::Interleaved => (j / 3, j % 3),
                CoeffOrder::Planar => (j % n, j / n),
            };
            coeffs[p * per + 3 * k + ch_map[ch]] = v;
        }
    }
    ProbeSet::new_checked(
        sh_encoding(layout.sh_order),
        layout.convention,
        coeffs,
        per,
        None,
        path,
        opts.non_finite,
    )
}

fn field<'a>(path: &Path, v: &'a Value, key: &str) -> Result<&'a Value> {
    v.get(key)
        .ok_or_else(|| Error::input(path, key, format!("a \"{key}\" field"), "nothing"))
}

fn text<'a>(path: &Path, v: &'a Value, key: &str) -> Result<&'a str> {
    field(path, v, key)?
        .as_str()
        .ok_or_else(|| Error::input(path, key, "a string", v[key].to_string()))
}

fn num3(path: &Path, v: &Value, key: &str, allow_scalar: bool) -> Result<[f64; 3]> {
    let f = field(path, v, key)?;
    if allow_scalar {
        if let Some(x) = f.as_f64() {
            return Ok([x; 3]);
        }
    }
    let a = f
        .as_array()
        .filter(|a| a.len() == 3)
        .ok_or_else(|| Error::input(path, key, "an array of 3 numbers", f.to_string()))?;
    let mut out = [0.0; 3];
    for (i, x) in a.iter().enumerate() {
        out[i] = x
            .as_f64()
            .ok_or_else(|| Error::input(path, format!("{key}[{i}]"), "a number", x.to_string()))?;
    }
    Ok(out)
}

/// Parses the free-text convention of a layout description: `signal` mentions
/// radiance or irradiance; `basis` mentions Condon–Shortley (or "no Condon"/"no CS");
/// `frame` says right-/left-handed and y/z up. Optional numeric `scale` (default 1).
fn parse_convention(path: &Path, c: &Value) -> Result<Convention> {
    let signal = text(path, c, "signal")?.to_ascii_lowercase();
    let signal = if signal.contains("irradiance") {
        Signal::Irradiance
    } else if signal.contains("radiance") {
        Signal::Radiance
    } else {
        return Err(Error::input(
            path,
            "convention.signal",
            "radiance or irradiance",
            signal,
        ));
    };
    let basis = text(path, c, "basis")?.to_ascii_lowercase();
    let no_cs = [
        "no condon",
        "without condon",
        "no cs",
        "no-cs",
        "without cs",
    ];
    let cs_phase = if no_cs.iter().any(|s| basis.contains(s)) {
        false
    } else if basis.contains("condon") || basis.contains("cs phase") {
        true
    } else {
        return Err(Error::input(
            path,
            "convention.basis",
            "a basis naming its phase (\"Condon-Shortley phase\" or \"no Condon-Shortley phase\")",
            basis,
        ));
    };
    if !basis.contains("orthonormal") {
        return Err(Error::input(
            path,
            "convention.basis",
            "real orthonormal SH",
            basis,
        ));
    }
    let frame = text(path, c, "frame")?.to_ascii_lowercase();
    let handedness = if frame.contains("right-handed") || frame.contains("right handed") {
        Handedness::Right
    } else if frame.contains("left-handed") || frame.contains("left handed") {
        Handedness::Left
    } else {
        return Err(Error::input(
            path,
            "convention.frame",
            "right-handed or left-handed",
            frame,
        ));
    };
    let up = if frame.contains("y up") || frame.contains("y-up") {
        UpAxis::Y
    } else if frame.contains("z up") || frame.contains("z-up") {
        UpAxis::Z
    } else {
        return Err(Error::input(
            path,
            "convention.frame",
            "y up or z up",
            frame,
        ));
    };
    let scale = match c.get("scale") {
        None => 1.0,
        Some(s) => s
            .as_f64()
            .ok_or_else(|| Error::input(path, "convention.scale", "a number", s.to_string()))?,
    };
    Ok(Convention {
        signal,
        scale,
        cs_phase,
        frame: Frame { up, handedness },
        basis: BasisScale::Orthonormal,
    })
}

/// A parsed layout description: the layout plus the files it names.
#[derive(Debug, Clone, PartialEq)]
pub struct LayoutFile {
    /// The layout.
    pub layout: RawLayout,
    /// Payload file (resolved against the description's folder).
    pub payload: PathBuf,
    /// Payload size the description states, if it does.
    pub payload_bytes: Option<u64>,
    /// Validity file (u8 per probe), if any.
    pub validity: Option<PathBuf>,
}

/// Parses a layout description (see `formats/raw.md`).
pub fn parse_layout(path: &Path, bytes: &[u8]) -> Result<LayoutFile> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| super::json_error(path, &e, "a JSON layout description"))?;
    let dims_f = num3(path, &v, "dims", false)?;
    let mut dims = [0u32; 3];
    for (i, d) in dims_f.iter().enumerate() {
        if d.fract() != 0.0 || *d < 1.0 || *d > u32::MAX as f64 {
            return Err(Error::input(
                path,
                format!("dims[{i}]"),
                "a positive integer",
                d.to_string(),
            ));
        }
        dims[i] = *d as u32;
    }
    let origin = num3(path, &v, "origin", false)?.map(|x| x as f32);
    let spacing = num3(path, &v, "spacing", true)?.map(|x| x as f32);
    let order_text = text(path, &v, "probe_order")?.to_ascii_lowercase();
    let axis_order = if order_text.contains("x fastest") {
        AxisOrder::Xyz
    } else if order_text.contains("z fastest") {
        AxisOrder::Zyx
    } else {
        return Err(Error::input(
            path,
            "probe_order",
            "\"x fastest ...\" or \"z fastest ...\"",
            order_text,
        ));
    };
    let payload = field(path, &v, "payload")?;
    let file = text(path, payload, "file")?;
    let ty = text(path, payload, "type")?.to_ascii_lowercase();
    if !(ty.contains("float32") || ty.contains("f32")) || !ty.contains("little") {
        return Err(Error::input(
            path,
            "payload.type",
            "float32 little-endian",
            ty,
        ));
    }
    let per = text(path, payload, "per_probe")?.to_ascii_lowercase();
    let first_int = per
        .split(|c: char| !c.is_ascii_digit())
        .find(|s| !s.is_empty())
        .and_then(|s| s.parse::<usize>().ok());
    let sh_order = first_int
        .and_then(crate::sh::order_of_len)
        .filter(|o| (1..=9).contains(o))
        .ok_or_else(|| {
            Error::input(
                path,
                "payload.per_probe",
                "a coefficient count n² (n = 1..9) first, e.g. \"9 SH coefficients x 3 channels\"",
                per.clone(),
            )
        })?;
    if !per.contains("3 channels") {
        return Err(Error::input(path, "payload.per_probe", "3 channels", per));
    }
    let coeff_order = if per.contains("planar") || per.contains("channel-major") {
        CoeffOrder::Planar
    } else if per.contains("interleaved") || per.contains("coefficient-major") {
        CoeffOrder::Interleaved
    } else {
        return Err(Error::input(
            path,
            "payload.per_probe",
            "\"coefficient-major\"/\"interleaved\" or \"channel-major\"/\"planar\"",
            per,
        ));
    };
    let channel_order = if per.contains("bgr") {
        ChannelOrder::Bgr
    } else {
        ChannelOrder::Rgb
    };
    let usize_opt = |key: &str| -> Result<usize> {
        match payload.get(key) {
            None => Ok(0),
            Some(x) => x.as_u64().map(|x| x as usize).ok_or_else(|| {
                Error::input(
                    path,
                    format!("payload.{key}"),
                    "a non-negative integer",
                    x.to_string(),
                )
            }),
        }
    };
    let offset_bytes = usize_opt("offset_bytes")?;
    let stride_floats = usize_opt("stride_floats")?;
    let payload_bytes = match payload.get("bytes") {
        None => None,
        Some(b) => Some(b.as_u64().ok_or_else(|| {
            Error::input(
                path,
                "payload.bytes",
                "a non-negative integer",
                b.to_string(),
            )
        })?),
    };
    let convention = parse_convention(path, field(path, &v, "convention")?)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let validity = match v.get("validity") {
        None => None,
        Some(val) => {
            let ty = text(path, val, "type")?.to_ascii_lowercase();
            if !ty.contains("uint8") && !ty.contains("u8") {
                return Err(Error::input(path, "validity.type", "uint8 per probe", ty));
            }
            Some(dir.join(text(path, val, "file")?))
        }
    };
    Ok(LayoutFile {
        layout: RawLayout {
            count: RawCount::Grid {
                dims,
                origin,
                spacing,
                axis_order,
            },
            stride_floats,
            offset_bytes,
            channel_order,
            coeff_order,
            sh_order,
            convention,
        },
        payload: dir.join(file),
        payload_bytes,
        validity,
    })
}

/// Reads a layout description and the files it names into canonical SH.
pub fn read_layout_file(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let lf = parse_layout(path, bytes)?;
    let raw = crate::fsio::read_file(&lf.payload)?;
    if let Some(b) = lf.payload_bytes {
        if b != raw.len() as u64 {
            return Err(Error::input(
                &lf.payload,
                format!("byte {}", raw.len()),
                format!("{b} bytes (payload.bytes in {})", path.display()),
                format!("{} bytes", raw.len()),
            ));
        }
    }
    let (set, replaced) = decode(&lf.payload, &raw, &lf.layout, opts)?;
    let count = set.probe_count();
    let valid = match &lf.validity {
        None => vec![true; count],
        Some(vp) => {
            let vb = crate::fsio::read_file(vp)?;
            if vb.len() != count {
                return Err(Error::input(
                    vp,
                    format!("byte {}", vb.len()),
                    format!("{count} bytes (one per probe)"),
                    format!("{} bytes", vb.len()),
                ));
            }
            let mut valid = Vec::with_capacity(count);
            for (i, b) in vb.iter().enumerate() {
                match b {
                    0 => valid.push(false),
                    1 => valid.push(true),
                    x => {
                        return Err(Error::input(
                            vp,
                            format!("byte {i}"),
                            "0 or 1",
                            x.to_string(),
                        ))
                    }
                }
            }
            valid
        }
    };
    let source = set.convention;
    let RawCount::Grid {
        dims,
        origin,
        spacing,
        axis_order,
    } = lf.layout.count
    else {
        return Err(Error::Unsupported("layout without a grid".into()));
    };
    let vol = ProbeVolume::new(set, dims, origin, spacing, axis_order, valid, path)?;
    check_stated_count(path, bytes, "probes", vol.probe_count())?;
    check_stated_count(path, bytes, "valid_probes", vol.valid_count())?;
    let vol = vol
        .to_canonical_sh()
        .map_err(|e| super::relocate(e, path))?;
    Ok(Loaded {
        data: ProbeData::Volume(vol),
        source,
        replaced_non_finite: replaced,
    })
}

/// If the description states `key` (a count), it must equal `actual`.
fn check_stated_count(path: &Path, bytes: &[u8], key: &str, actual: usize) -> Result<()> {
    let v: Value = serde_json::from_slice(bytes)
        .map_err(|e| super::json_error(path, &e, "a JSON layout description"))?;
    match v.get(key) {
        None => Ok(()),
        Some(n) if n.as_u64() == Some(actual as u64) => Ok(()),
        Some(n) => Err(Error::input(
            path,
            key,
            format!("{actual} (as counted in the data files)"),
            n.to_string(),
        )),
    }
}

/// Writes `vol` (converted to canonical SH) as a layout description at `path` plus
/// `<stem>_sh<order>.f32` and `<stem>_validity.u8` beside it, in the style of
/// `room.json`. The data files are written first, the description last.
pub fn write_layout(path: &Path, vol: &ProbeVolume) -> Result<()> {
    let order = vol.set.sh_order().ok_or_else(|| {
        Error::Unsupported(format!(
            "raw layout of non-SH encoding {}",
            vol.set.encoding.name()
        ))
    })?;
    let canon = vol.to_canonical_sh()?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "probes".into());
    let dir = path.parent().unwrap_or(Path::new(""));
    let payload_name = format!("{stem}_sh{order}.f32");
    let valid_name = format!("{stem}_validity.u8");
    let mut raw = Vec::with_capacity(canon.set.coeffs.len() * 4);
    for v in &canon.set.coeffs {
        raw.extend_from_slice(&v.to_le_bytes());
    }
    let validity: Vec<u8> = canon.valid.iter().map(|&v| v as u8).collect();
    let n = order * order;
    let doc = serde_json::json!({
        "dims": canon.dims,
        "origin": canon.origin,
        "spacing": canon.spacing,
        "probe_order": match canon.axis_order {
            AxisOrder::Xyz => "x fastest, then y, then z: index = x + dims[0]*(y + dims[1]*z)",
            AxisOrder::Zyx => "z fastest, then y, then x: index = z + dims[2]*(y + dims[1]*x)",
        },
        "payload": {
            "file": payload_name,
            "type": "float32 little-endian",
            "per_probe": format!("{n} SH coefficients x 3 channels, coefficient-major, rgb interleaved: c0.r c0.g c0.b c1.r ..."),
            "bytes": raw.len(),
        },
        "validity": {
            "file": valid_name,
            "type": "uint8 per probe, 1 = valid, 0 = invalid",
        },
        "convention": {
            "signal": "radiance",
            "basis": "real orthonormal SH, Condon-Shortley phase, index l*l+l+m",
            "frame": "right-handed, y up",
        },
        "probes": canon.probe_count(),
        "valid_probes": canon.valid_count(),
    });
    let text =
        serde_json::to_string_pretty(&doc).map_err(|e| Error::Unsupported(format!("JSON: {e}")))?;
    crate::fsio::write_atomic(&dir.join(&payload_name), &raw)?;
    crate::fsio::write_atomic(&dir.join(&valid_name), &validity)?;
    crate::fsio::write_atomic(path, text.as_bytes())
}
