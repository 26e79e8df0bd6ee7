//! Readers: Radiance `.hdr` (via `image`) and OpenEXR `.exr` (via `exr`), as a lat-long
//! map, a horizontal cube cross, or a folder of six cube faces.

use super::{cube::FACE_NAMES, EnvMap, Layout, NonFinitePolicy, ReadStats};
use crate::error::{Error, Location, Result};
use std::io::Cursor;
use std::path::Path;

/// Largest texel count accepted from a file header (2²⁶ ≈ 67 M texels, 768 MiB as f32
/// RGB): anything larger is taken as damage and rejected before allocating.
pub const MAX_TEXELS: usize = 1 << 26;

/// Largest compression ratio of any OpenEXR codec (deflate's, about 1032:1, for ZIP;
/// RLE, PIZ, PXR24 and B44 compress less).
const EXR_MAX_RATIO: usize = 1032;

/// A decoded image: row-major f32 RGB, row 0 at the top.
struct Raw {
    width: usize,
    height: usize,
    texels: Vec<[f32; 3]>,
}

fn check_size(path: &Path, width: usize, height: usize) -> Result<()> {
    let n = width.checked_mul(height);
    match n {
        Some(n) if n > 0 && n <= MAX_TEXELS => Ok(()),
        _ => Err(Error::input(
            path,
            "header",
            format!("image dimensions with 1 to {MAX_TEXELS} texels"),
            format!("{width}×{height}"),
        )),
    }
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

fn read_image(path: &Path) -> Result<Raw> {
    let bytes = crate::fsio::read_file(path)?;
    decode_image(path, &bytes)
}

fn decode_image(path: &Path, bytes: &[u8]) -> Result<Raw> {
    match extension(path).as_deref() {
        Some("hdr") => read_hdr(path, bytes),
        Some("exr") => read_exr(path, bytes),
        _ => Err(Error::input(
            path,
            "file name",
            "a file ending in .hdr or .exr (or a folder of six cube faces)",
            format!(
                "extension {:?}",
                path.extension().map(|e| e.to_string_lossy().into_owned())
            ),
        )),
    }
}

fn read_hdr(path: &Path, bytes: &[u8]) -> Result<Raw> {
    use image::ImageDecoder;
    let dec = image::codecs::hdr::HdrDecoder::new(Cursor::new(bytes)).map_err(|e| {
        Error::input(
            path,
            "header",
            "a Radiance RGBE (.hdr) header",
            e.to_string(),
        )
    })?;
    let (w, h) = dec.dimensions();
    let (width, height) = (w as usize, h as usize);
    check_size(path, width, height)?;
    // Each RLE scanline takes at least 4 + 4·2·⌈W/127⌉ bytes, a flat one 4·W: a header
    // promising more scanlines than the file can hold is damage (checked before the
    // width·height·12-byte allocation).
    let min_line = (4 + 8 * width.div_ceil(127)).min(4 * width);
    if height.saturating_mul(min_line) > bytes.len() {
        return Err(Error::input(
            path,
            "header",
            format!(
                "at least {} bytes of pixel data for {width}×{height}",
                height * min_line
            ),
            format!("a file of {} bytes", bytes.len()),
        ));
    }
    let mut buf = vec![0u8; width * height * 12];
    dec.read_image(&mut buf).map_err(|e| {
        Error::input(
            path,
            "pixel data",
            format!("{width}×{height} RGBE scanlines"),
            e.to_string(),
        )
    })?;
    let texels = buf
        .chunks_exact(12)
        .map(|c| {
            let f = |k: usize| f32::from_ne_bytes([c[k], c[k + 1], c[k + 2], c[k + 3]]);
            [f(0), f(4), f(8)]
        })
        .collect();
    Ok(Raw {
        width,
        height,
        texels,
    })
}

fn read_exr(path: &Path, bytes: &[u8]) -> Result<Raw> {
    let bad = |pos: &str, expected: &str, found: String| Error::input(path, pos, expected, found);
    let meta = exr::meta::MetaData::read_from_buffered(Cursor::new(bytes), false)
        .map_err(|e| bad("header", "an OpenEXR header", e.to_string()))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| bad("header", "at least one layer", "none".into()))?;
    let (width, height) = (header.layer_size.width(), header.layer_size.height());
    check_size(path, width, height)?;
    for ch in ["R", "G", "B"] {
        if !header.channels.list.iter().any(|c| c.name.eq(ch)) {
            let names: Vec<String> = header
                .channels
                .list
                .iter()
                .map(|c| c.name.to_string())
                .collect();
            return Err(bad(
                "first layer",
                "channels R, G and B",
                format!("channels [{}] (no {ch})", names.join(", ")),
            ));
        }
    }
    // The pixel data a header promises must fit the file before it is allocated: one
    // byte of file holds at most EXR_MAX_RATIO bytes of samples (deflate's limit, the
    // highest of the codecs), and exactly one when uncompressed.
    let sample_bytes: usize = header
        .channels
        .list
        .iter()
        .map(|c| c.sample_type.bytes_per_sample())
        .sum();
    let ratio = match header.compression {
        exr::compression::Compression::Uncompressed => 1,
        _ => EXR_MAX_RATIO,
    };
    let need = (width * height).saturating_mul(sample_bytes);
    if need > bytes.len().saturating_mul(ratio) {
        return Err(bad(
            "header",
            &format!(
                "a file that can hold {width}×{height} texels of {sample_bytes} bytes ({need} bytes, at most {ratio}× compressed)"
            ),
            format!("a file of {} bytes", bytes.len()),
        ));
    }
    use exr::prelude::{ReadChannels as _, ReadLayers as _};
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .rgb_channels(
            |res, _| vec![[0f32; 3]; res.width() * res.height()],
            move |px: &mut Vec<[f32; 3]>, pos, (r, g, b): (f32, f32, f32)| {
                if let Some(p) = px.get_mut(pos.y() * width + pos.x()) {
                    *p = [r, g, b];
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| bad("pixel data", "readable R, G, B channels", e.to_string()))?;
    let size = image.layer_data.size;
    if size.width() != width || size.height() != height {
        return Err(bad(
            "first layer",
            &format!("a {width}×{height} layer with R, G, B"),
            format!("{}×{}", size.width(), size.height()),
        ));
    }
    Ok(Raw {
        width,
        height,
        texels: image.layer_data.channel_data.pixels,
    })
}

/// Applies the non-finite policy and counts negatives; positions are named in `path`.
fn screen(
    path: &Path,
    raw: &mut Raw,
    policy: NonFinitePolicy,
    stats: &mut ReadStats,
) -> Result<()> {
    let w = raw.width;
    match policy.apply(raw.texels.as_flattened_mut()) {
        Ok(replaced) => stats.non_finite += replaced as usize,
        Err((i, v)) => {
            let (t, c) = (i / 3, i % 3);
            return Err(Error::NonFinite {
                at: Location::new(
                    path,
                    format!("texel (x {}, y {}), channel {c}", t % w, t / w),
                ),
                found: format!("{v}"),
            });
        }
    }
    // Replaced values are 0: the negatives are the finite input's.
    for &v in raw.texels.as_flattened() {
        if v < 0.0 {
            stats.negative += 1;
            stats.most_negative = stats.most_negative.min(v);
        }
    }
    Ok(())
}

/// Copies face `f` of a horizontal cross (layout in `formats/cubemap.md`).
fn cross_face(raw: &Raw, n: usize, f: usize) -> Vec<[f32; 3]> {
    // (column, row) of each face's N×N block in the 4×3 grid.
    const BLOCKS: [(usize, usize); 6] = [(2, 1), (0, 1), (1, 0), (1, 2), (1, 1), (3, 1)];
    let (bc, br) = BLOCKS[f];
    let mut out = Vec::with_capacity(n * n);
    for r in 0..n {
        let start = (br * n + r) * raw.width + bc * n;
        out.extend_from_slice(&raw.texels[start..start + n]);
    }
    out
}

pub(super) fn read(path: &Path, policy: NonFinitePolicy) -> Result<(EnvMap, ReadStats)> {
    if path.is_dir() {
        return read_faces(path, policy);
    }
    let raw = read_image(path)?;
    from_raw(path, raw, policy)
}

/// [`read`] on the bytes of one `.hdr` or `.exr` file (`path` picks the decoder by
/// its extension and names the file in errors).
pub(super) fn read_bytes(
    path: &Path,
    bytes: &[u8],
    policy: NonFinitePolicy,
) -> Result<(EnvMap, ReadStats)> {
    let raw = decode_image(path, bytes)?;
    from_raw(path, raw, policy)
}

fn from_raw(path: &Path, mut raw: Raw, policy: NonFinitePolicy) -> Result<(EnvMap, ReadStats)> {
    let mut stats = ReadStats::default();
    screen(path, &mut raw, policy, &mut stats)?;
    let (w, h) = (raw.width, raw.height);
    if w == 2 * h {
        let map = EnvMap::from_parts(
            Layout::LatLong {
                width: w,
                height: h,
            },
            raw.texels,
        );
        return Ok((map, stats));
    }
    if w % 4 == 0 && 3 * w == 4 * h {
        let n = w / 4;
        let faces: [Vec<[f32; 3]>; 6] = std::array::from_fn(|f| cross_face(&raw, n, f));
        let texels = faces.concat();
        return Ok((EnvMap::from_parts(Layout::Cube { size: n }, texels), stats));
    }
    Err(Error::input(
        path,
        "dimensions",
        "a 2:1 lat-long map or a 4:3 horizontal cube cross",
        format!("{w}×{h}"),
    ))
}

fn read_faces(dir: &Path, policy: NonFinitePolicy) -> Result<(EnvMap, ReadStats)> {
    let mut stats = ReadStats::default();
    let mut faces: Vec<Vec<[f32; 3]>> = Vec::with_capacity(6);
    let mut size = None;
    for name in FACE_NAMES {
        let found: Vec<_> = ["hdr", "exr", "HDR", "EXR"]
            .iter()
            .map(|e| dir.join(format!("{name}.{e}")))
            .filter(|p| p.is_file())
            .collect();
        let p = match found.as_slice() {
            [p] => p.clone(),
            [] => {
                return Err(Error::input(
                    dir,
                    format!("face {name}"),
                    format!("a file {name}.hdr or {name}.exr"),
                    "none",
                ))
            }
            _ => {
                return Err(Error::input(
                    dir,
                    format!("face {name}"),
                    format!("exactly one file {name}.hdr or {name}.exr"),
                    format!("{} candidates", found.len()),
                ))
            }
        };
        let mut raw = read_image(&p)?;
        screen(&p, &mut raw, policy, &mut stats)?;
        if raw.width != raw.height || size.is_some_and(|s| s != raw.width) {
            return Err(Error::input(
                &p,
                "dimensions",
                format!(
                    "a square face{}",
                    size.map(|s| format!(" of {s}×{s}")).unwrap_or_default()
                ),
                format!("{}×{}", raw.width, raw.height),
            ));
        }
        size = Some(raw.width);
        faces.push(raw.texels);
    }
    let n = size.unwrap_or(0);
    let texels = faces.concat();
    Ok((EnvMap::from_parts(Layout::Cube { size: n }, texels), stats))
}
