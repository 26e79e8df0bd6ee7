//! A coefficient volume as OpenEXR (see `formats/exr_volume.md`), f32, lossless (ZIP).
//!
//! One layer; for RGB encodings (`coeffs_per_probe` divisible by 3) coefficient `j` is
//! the channel set `cJJ.R`, `cJJ.G`, `cJJ.B` (`JJ` zero-padded to 2 or 3 digits), otherwise
//! channel `vJJJ` per value; plus a `valid` channel (1.0 = valid, 0.0 = invalid).
//! Tiling: the z slices are placed side by side, so the image is `dims[0]·dims[2]`
//! wide and `dims[1]` high, and probe `(x, y, z)` is pixel column `x + z·dims[0]`,
//! row `y` (row 0 first in the file). A text attribute `probepack` holds a JSON object
//! with the encoding, convention, dims, origin, spacing and axis order. Values are read
//! back bit-identical.

use super::native_json::{convention_to_doc, doc_to_convention, ConventionDoc};
use super::{Loaded, ProbeData, ReadOptions};
use crate::error::Result;
use crate::probe::{grid_count, AxisOrder, ProbeSet, ProbeVolume};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The attribute holding our metadata.
pub const META_ATTRIBUTE: &str = "probepack";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct Meta {
    version: u32,
    encoding: String,
    coeffs_per_probe: usize,
    convention: ConventionDoc,
    dims: [u32; 3],
    origin: [f32; 3],
    spacing: [f32; 3],
    axis_order: String,
}

fn channel_names(cpp: usize) -> Vec<String> {
    if cpp.is_multiple_of(3) {
        let w = if cpp / 3 > 100 { 3 } else { 2 };
        (0..cpp / 3)
            .flat_map(|j| ["R", "G", "B"].map(|c| format!("c{j:0w$}.{c}")))
            .collect()
    } else {
        (0..cpp).map(|j| format!("v{j:03}")).collect()
    }
}

/// The EXR bytes of `vol`.
pub fn encode(vol: &ProbeVolume) -> Result<Vec<u8>> {
    use crate::error::Error;
    use exr::prelude::*;
    let [nx, ny, nz] = vol.dims.map(|d| d as usize);
    let w = nx * nz;
    let h = ny;
    let cpp = vol.set.coeffs_per_probe;
    let names = channel_names(cpp);
    let mut planes = vec![vec![0f32; w * h]; cpp];
    let mut valid = vec![0f32; w * h];
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let i = vol.axis_order.index(vol.dims, x as u32, y as u32, z as u32);
                let px = y * w + x + z * nx;
                for (j, plane) in planes.iter_mut().enumerate() {
                    plane[px] = vol.set.coeffs[i * cpp + j];
                }
                valid[px] = if vol.valid[i] { 1.0 } else { 0.0 };
            }
        }
    }
    let mut chans: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    for (name, plane) in names.iter().zip(planes) {
        chans.push(AnyChannel::new(name.as_str(), FlatSamples::F32(plane)));
    }
    chans.push(AnyChannel::new("valid", FlatSamples::F32(valid)));
    let meta = Meta {
        version: 1,
        encoding: vol.set.encoding.name().to_string(),
        coeffs_per_probe: cpp,
        convention: convention_to_doc(&vol.set.convention),
        dims: vol.dims,
        origin: vol.origin,
        spacing: vol.spacing,
        axis_order: match vol.axis_order {
            AxisOrder::Xyz => "xyz".into(),
            AxisOrder::Zyx => "zyx".into(),
        },
    };
    let json =
        serde_json::to_string(&meta).map_err(|e| Error::Unsupported(format!("JSON: {e}")))?;
    let mut attrs = LayerAttributes::named("probes");
    let text = Text::new_or_none(&json)
        .ok_or_else(|| Error::Unsupported("non-Latin-1 metadata in EXR".into()))?;
    attrs
        .other
        .insert(Text::from(META_ATTRIBUTE), AttributeValue::Text(text));
    let layer = Layer::new(
        (w, h),
        attrs,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(chans),
    );
    let image = Image::from_layer(layer);
    let mut buf = std::io::Cursor::new(Vec::new());
    image
        .write()
        .to_buffered(&mut buf)
        .map_err(|e| Error::Unsupported(format!("EXR encoding: {e}")))?;
    Ok(buf.into_inner())
}

/// Writes `vol` as EXR atomically.
pub fn write(path: &Path, vol: &ProbeVolume) -> Result<()> {
    let b = encode(vol)?;
    crate::fsio::write_atomic(path, &b)
}

/// Largest decoded-to-file size ratio accepted (ZIP's maximum ratio is about 1032:1):
/// a header promising more is damage, checked before the pixels are allocated.
const MAX_EXPANSION: u64 = 1100;

/// Reads an EXR volume written by [`write()`]. The probes keep their stored convention.
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    use crate::error::{Error, Result};
    use exr::prelude::*;
    let bad_exr =
        |e: exr::error::Error| Error::input(path, "", "a readable OpenEXR file", e.to_string());
    let meta_data = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false)
        .map_err(bad_exr)?;
    let header = meta_data
        .headers
        .first()
        .ok_or_else(|| Error::input(path, "header", "one layer", "none"))?;
    let size = header.layer_size;
    let decoded = (size.0 as u64)
        .saturating_mul(size.1 as u64)
        .saturating_mul(header.channels.list.len() as u64)
        .saturating_mul(4);
    if decoded > MAX_EXPANSION.saturating_mul(bytes.len() as u64) + (1 << 20) {
        return Err(Error::input(
            path,
            "header",
            format!("an image whose pixels fit the {}-byte file", bytes.len()),
            format!(
                "{}×{} with {} channels",
                size.0,
                size.1,
                header.channels.list.len()
            ),
        ));
    }
    let meta_text = header
        .own_attributes
        .other
        .get(&Text::from(META_ATTRIBUTE))
        .and_then(|a| match a {
            AttributeValue::Text(t) => Some(t.to_string()),
            _ => None,
        })
        .ok_or_else(|| {
            Error::input(
                path,
                "header",
                format!("a text attribute '{META_ATTRIBUTE}'"),
                "none",
            )
        })?;
    let meta: Meta = serde_json::from_str(&meta_text).map_err(|e| {
        Error::input(
            path,
            format!("attribute {META_ATTRIBUTE}"),
            "probepack EXR metadata",
            e.to_string(),
        )
    })?;
    if meta.version != 1 {
        return Err(Error::input(
            path,
            format!("attribute {META_ATTRIBUTE}"),
            "version 1",
            meta.version.to_string(),
        ));
    }
    let axis_order = match meta.axis_order.as_str() {
        "xyz" => AxisOrder::Xyz,
        "zyx" => AxisOrder::Zyx,
        o => {
            return Err(Error::input(
                path,
                format!("attribute {META_ATTRIBUTE}: axis_order"),
                "xyz or zyx",
                o,
            ))
        }
    };
    let [nx, ny, nz] = meta.dims.map(|d| d as usize);
    let count = grid_count(meta.dims).ok_or_else(|| {
        Error::input(
            path,
            "dims",
            "a grid that fits in memory",
            format!("{:?}", meta.dims),
        )
    })?;
    let (w, h) = (nx.saturating_mul(nz), ny);
    if (size.0, size.1) != (w, h) {
        return Err(Error::input(
            path,
            "image size",
            format!("{w}×{h} (dims {:?}, z slices side by side)", meta.dims),
            format!("{}×{}", size.0, size.1),
        ));
    }
    let cpp = meta.coeffs_per_probe;
    // Every value needs its own channel (plus `valid`): bounds cpp before allocating.
    if cpp == 0 || cpp >= header.channels.list.len() {
        return Err(Error::input(
            path,
            format!("attribute {META_ATTRIBUTE}: coeffs_per_probe"),
            format!(
                "1..{} (one channel per value, plus 'valid')",
                header.channels.list.len().saturating_sub(1)
            ),
            cpp.to_string(),
        ));
    }
    let names = channel_names(cpp);
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(bad_exr)?;
    let list = &image.layer_data.channel_data.list;
    let plane = |name: &str| -> Result<Vec<f32>> {
        let ch = list
            .iter()
            .find(|c| c.name.to_string() == name)
            .ok_or_else(|| Error::input(path, "channels", format!("a channel '{name}'"), "none"))?;
        match &ch.sample_data {
            FlatSamples::F32(v) if v.len() == w * h => Ok(v.clone()),
            _ => Err(Error::input(
                path,
                format!("channel {name}"),
                format!("{} f32 samples", w * h),
                "another sample type or count",
            )),
        }
    };
    let mut coeffs = vec![0f32; count.saturating_mul(cpp)];
    let valid_plane = plane("valid")?;
    let mut valid = vec![false; count];
    for (j, name) in names.iter().enumerate() {
        let p = plane(name)?;
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let i = axis_order.index(meta.dims, x as u32, y as u32, z as u32);
                    coeffs[i * cpp + j] = p[y * w + x + z * nx];
                }
            }
        }
    }
    for z in 0..nz {
        for y in 0..ny {
            for x in 0..nx {
                let i = axis_order.index(meta.dims, x as u32, y as u32, z as u32);
                valid[i] = valid_plane[y * w + x + z * nx] != 0.0;
            }
        }
    }
    let convention = doc_to_convention(&meta.convention);
    let (set, replaced) = ProbeSet::new_checked(
        meta.encoding,
        convention,
        coeffs,
        cpp,
        None,
        path,
        opts.non_finite,
    )?;
    let vol = ProbeVolume::new(
        set,
        meta.dims,
        meta.origin,
        meta.spacing,
        axis_order,
        valid,
        path,
    )?;
    Ok(Loaded {
        data: ProbeData::Volume(vol),
        source: convention,
        replaced_non_finite: replaced,
    })
}
