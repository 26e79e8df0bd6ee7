//! DDS files with the DX10 extension header, written and parsed with `ddsfile`.
//!
//! What is written, for one mip level of a [`Texture`]:
//! - magic `DDS `, the 124-byte header and the 20-byte DX10 header (fourCC `DX10`)
//!   always, so the exact DXGI format is stored: BC6H_UF16 = 95, BC6H_SF16 = 96,
//!   BC1_UNORM = 71, R16G16B16A16_FLOAT = 10, R32G32B32A32_FLOAT = 2,
//!   R16_FLOAT = 54, R32_FLOAT = 41, R11G11B10_FLOAT = 26, R9G9B9E5_SHAREDEXP = 67;
//! - [`TextureShape::Tex2D`]: resource dimension TEXTURE2D, array size 1;
//!   [`TextureShape::Array2D`]: TEXTURE2D with the layer count as array size;
//!   [`TextureShape::Volume`]: TEXTURE3D, the depth in `dwDepth` with `DDSD_DEPTH`,
//!   `DDSCAPS_COMPLEX` and `DDSCAPS2_VOLUME`, array size 1;
//! - `DDSD_LINEARSIZE` with the bytes of the whole top level (all depth slices) for
//!   BC formats, `DDSD_PITCH` with the bytes per row for uncompressed ones;
//! - alpha mode UNKNOWN (0): the fourth channel of RGBA formats is data.
//!
//! DDS has one limit KTX2 lacks: an array of one layer and a plain 2D texture are the
//! same file (array size 1), so [`read_dds`] returns `Array2D { layers: 1 }` as
//! [`TextureShape::Tex2D`].
//!
//! Byte offsets named in errors: magic 0, dwSize 4, dwFlags 8, dwHeight 12,
//! dwWidth 16, dwPitchOrLinearSize 20, dwDepth 24, dwMipMapCount 28, ddspf 76
//! (fourCC 84), dwCaps 108, dwCaps2 112, dxgiFormat 128, resourceDimension 132,
//! miscFlag 136, arraySize 140, miscFlags2 144, data 148.

use super::{bad, le_u32};
use crate::error::{Error, Result};
use crate::fsio;
use crate::texture::{Texture, TextureFormat, TextureShape, MAX_DIMENSION};
use ddsfile::{
    AlphaMode, Caps2, D3D10ResourceDimension, Dds, DxgiFormat, FourCC, MiscFlag, NewDxgiParams,
};
use std::path::Path;

/// Bytes before the texel data: magic, header, DX10 header.
pub const DDS_DATA_OFFSET: usize = 4 + 124 + 20;

const MAGIC: u32 = 0x2053_4444; // "DDS " little endian
const DDSD_DEPTH: u32 = 0x0080_0000;

fn dxgi_of(format: TextureFormat) -> DxgiFormat {
    match format {
        TextureFormat::Bc6hUf16 => DxgiFormat::BC6H_UF16,
        TextureFormat::Bc6hSf16 => DxgiFormat::BC6H_SF16,
        TextureFormat::Bc1Unorm => DxgiFormat::BC1_UNorm,
        TextureFormat::Rgba16Float => DxgiFormat::R16G16B16A16_Float,
        TextureFormat::Rgba32Float => DxgiFormat::R32G32B32A32_Float,
        TextureFormat::R16Float => DxgiFormat::R16_Float,
        TextureFormat::R32Float => DxgiFormat::R32_Float,
        TextureFormat::Rg11b10Float => DxgiFormat::R11G11B10_Float,
        TextureFormat::Rgb9e5Float => DxgiFormat::R9G9B9E5_SharedExp,
    }
}

/// The DXGI_FORMAT number stored for `format`.
pub fn dxgi_format_number(format: TextureFormat) -> u32 {
    dxgi_of(format) as u32
}

/// The complete DDS file for `tex`, in memory.
pub fn encode_dds(tex: &Texture) -> Result<Vec<u8>> {
    tex.checked_bytes()?;
    let mut out = dds_header(tex.format, tex.width, tex.height, tex.shape)?;
    out.extend_from_slice(&tex.data);
    Ok(out)
}

/// The bytes of a DDS file for a `format` texture of `width` × `height` × `shape`
/// before its texel data (which follows at [`DDS_DATA_OFFSET`]): the header depends on
/// the sizes alone, so a writer can put it first and stream the texels after it.
pub fn dds_header(
    format: TextureFormat,
    width: u32,
    height: u32,
    shape: TextureShape,
) -> Result<Vec<u8>> {
    let expected = Texture::expected_bytes(format, width, height, shape)?;
    if u32::try_from(expected).is_err() {
        return Err(Error::Unsupported(format!(
            "DDS stores sizes in 32 bits; this texture has {expected} bytes"
        )));
    }
    let (depth, layers, caps2, dim) = match shape {
        TextureShape::Tex2D => (None, None, None, D3D10ResourceDimension::Texture2D),
        TextureShape::Array2D { layers } => {
            (None, Some(layers), None, D3D10ResourceDimension::Texture2D)
        }
        TextureShape::Volume { depth } => (
            Some(depth),
            None,
            Some(Caps2::VOLUME),
            D3D10ResourceDimension::Texture3D,
        ),
    };
    let mut dds = Dds::new_dxgi(NewDxgiParams {
        height,
        width,
        depth,
        format: dxgi_of(format),
        mipmap_levels: Some(1),
        array_layers: layers,
        caps2,
        is_cubemap: false,
        resource_dimension: dim,
        alpha_mode: AlphaMode::Unknown,
    })
    .map_err(|e| Error::Unsupported(format!("ddsfile cannot describe {format}: {e}")))?;
    if dds.data.len() != expected {
        return Err(Error::Unsupported(format!(
            "ddsfile sizes this {format} texture at {} bytes, we at {expected}",
            dds.data.len(),
        )));
    }
    // The header only: the texels are the caller's.
    dds.data = Vec::new();
    let mut out = Vec::with_capacity(DDS_DATA_OFFSET);
    dds.write(&mut out)
        .map_err(|e| Error::Unsupported(format!("ddsfile write failed: {e}")))?;
    debug_assert_eq!(out.len(), DDS_DATA_OFFSET);
    if matches!(shape, TextureShape::Volume { .. }) {
        // ddsfile sets DDSD_DEPTH only for depth > 1; a 1-slice volume needs it too.
        let flags = u32::from_le_bytes([out[8], out[9], out[10], out[11]]) | DDSD_DEPTH;
        out[8..12].copy_from_slice(&flags.to_le_bytes());
    }
    Ok(out)
}

/// Writes `tex` to `path` as DDS (atomically: no file is left on failure).
pub fn write_dds(path: &Path, tex: &Texture) -> Result<()> {
    let bytes = encode_dds(tex)?;
    fsio::write_atomic(path, &bytes)
}

/// Reads and validates a DDS file written by [`write_dds`] or an equivalent tool.
pub fn read_dds(path: &Path) -> Result<Texture> {
    let bytes = fsio::read_file(path)?;
    decode_dds(&bytes, path)
}

/// Parses the bytes of a DDS file; `file` names it in errors. Accepts one mip level
/// of a supported DXGI format as TEXTURE2D (array size ≥ 1) or TEXTURE3D (with
/// `DDSCAPS2_VOLUME`), no cube maps; the data must be exactly the size the header
/// implies.
pub fn decode_dds(bytes: &[u8], file: &Path) -> Result<Texture> {
    let magic = le_u32(bytes, 0, file, "magic")?;
    if magic != MAGIC {
        return Err(bad(file, 0, "magic", "\"DDS \"", format!("0x{magic:08x}")));
    }
    let size = le_u32(bytes, 4, file, "dwSize")?;
    if size != 124 {
        return Err(bad(file, 4, "dwSize", "124", size.to_string()));
    }
    let pf_flags = le_u32(bytes, 80, file, "ddspf.dwFlags")?;
    let fourcc = le_u32(bytes, 84, file, "ddspf.dwFourCC")?;
    if pf_flags & 0x4 == 0 || fourcc != FourCC::DX10 {
        return Err(bad(
            file,
            84,
            "ddspf.dwFourCC",
            "a DX10 extension header (DDPF_FOURCC with fourCC \"DX10\")",
            format!("flags 0x{pf_flags:x}, fourCC 0x{fourcc:08x}"),
        ));
    }
    let dxgi_raw = le_u32(bytes, 128, file, "dxgiFormat")?;
    let _ = le_u32(bytes, 144, file, "miscFlags2")?; // the whole DX10 header is present
    let format = TextureFormat::ALL
        .into_iter()
        .find(|&f| dxgi_format_number(f) == dxgi_raw)
        .ok_or_else(|| {
            bad(
                file,
                128,
                "dxgiFormat",
                "one of 95 (BC6H_UF16), 96 (BC6H_SF16), 71 (BC1_UNORM), 10, 2, 54, 41, 26, 67",
                dxgi_raw.to_string(),
            )
        })?;
    let dds = Dds::read(bytes).map_err(|e| {
        bad(
            file,
            0,
            "header",
            "a DDS header ddsfile can parse",
            e.to_string(),
        )
    })?;
    let h10 = dds
        .header10
        .as_ref()
        .ok_or_else(|| bad(file, 84, "ddspf.dwFourCC", "DX10", "no DX10 header"))?;

    let width = dds.header.width;
    let height = dds.header.height;
    for (off, field, v) in [(16, "dwWidth", width), (12, "dwHeight", height)] {
        if v == 0 || v > MAX_DIMENSION {
            return Err(bad(
                file,
                off,
                field,
                format!("1..={MAX_DIMENSION}"),
                v.to_string(),
            ));
        }
    }
    let mips = dds.header.mip_map_count.unwrap_or(1);
    if mips > 1 {
        return Err(bad(
            file,
            28,
            "dwMipMapCount",
            "1 (one mip level)",
            mips.to_string(),
        ));
    }
    if h10.misc_flag.contains(MiscFlag::TEXTURECUBE) {
        return Err(bad(
            file,
            136,
            "miscFlag",
            "no TEXTURECUBE (cube maps unsupported)",
            "TEXTURECUBE",
        ));
    }
    if dds
        .header
        .caps2
        .intersects(Caps2::CUBEMAP | Caps2::CUBEMAP_ALLFACES)
    {
        return Err(bad(
            file,
            112,
            "dwCaps2",
            "no cube map faces",
            format!("{:?}", dds.header.caps2),
        ));
    }
    let volume_flag = dds.header.caps2.contains(Caps2::VOLUME);
    let depth = dds.header.depth.unwrap_or(1);
    let shape = match h10.resource_dimension {
        D3D10ResourceDimension::Texture2D => {
            if volume_flag {
                return Err(bad(
                    file,
                    112,
                    "dwCaps2",
                    "no DDSCAPS2_VOLUME for TEXTURE2D",
                    "VOLUME",
                ));
            }
            if depth != 1 {
                return Err(bad(
                    file,
                    24,
                    "dwDepth",
                    "1 for TEXTURE2D",
                    depth.to_string(),
                ));
            }
            let layers = h10.array_size;
            if layers == 0 || layers > MAX_DIMENSION {
                return Err(bad(
                    file,
                    140,
                    "arraySize",
                    format!("1..={MAX_DIMENSION}"),
                    layers.to_string(),
                ));
            }
            if layers == 1 {
                TextureShape::Tex2D
            } else {
                TextureShape::Array2D { layers }
            }
        }
        D3D10ResourceDimension::Texture3D => {
            if !volume_flag {
                return Err(bad(
                    file,
                    112,
                    "dwCaps2",
                    "DDSCAPS2_VOLUME for TEXTURE3D",
                    "no VOLUME",
                ));
            }
            if depth == 0 || depth > MAX_DIMENSION {
                return Err(bad(
                    file,
                    24,
                    "dwDepth",
                    format!("1..={MAX_DIMENSION}"),
                    depth.to_string(),
                ));
            }
            if h10.array_size != 1 {
                return Err(bad(
                    file,
                    140,
                    "arraySize",
                    "1 for TEXTURE3D",
                    h10.array_size.to_string(),
                ));
            }
            TextureShape::Volume { depth }
        }
        other => {
            return Err(bad(
                file,
                132,
                "resourceDimension",
                "3 (TEXTURE2D) or 4 (TEXTURE3D)",
                format!("{other:?}"),
            ));
        }
    };

    let expected = Texture::expected_bytes(format, width, height, shape)?;
    // Pitch / linear size: optional, but if given it must agree with what we read.
    let row = format.row_bytes(width).unwrap_or(usize::MAX);
    let slice = format.surface_bytes(width, height).unwrap_or(usize::MAX);
    let top_level = slice.saturating_mul(depth as usize);
    if let Some(p) = dds.header.pitch {
        if format.is_block_compressed() || p as usize != row {
            return Err(bad(
                file,
                20,
                "dwPitchOrLinearSize (pitch)",
                format!("{row} bytes per row, uncompressed formats only"),
                p.to_string(),
            ));
        }
    }
    if let Some(ls) = dds.header.linear_size {
        if !format.is_block_compressed() || ls as usize != top_level {
            return Err(bad(
                file,
                20,
                "dwPitchOrLinearSize (linear size)",
                format!("{top_level} bytes, BC formats only"),
                ls.to_string(),
            ));
        }
    }
    if dds.data.len() != expected {
        return Err(bad(
            file,
            DDS_DATA_OFFSET,
            "data",
            format!(
                "{expected} bytes of {width}×{height}×{} {format}",
                shape.slices()
            ),
            format!("{} bytes", dds.data.len()),
        ));
    }
    Texture::new(format, width, height, shape, dds.data)
}
