//! KTX 2.0 files, written and parsed by our own code (no crate writes KTX2).
//!
//! File layout written (KTX 2.0 specification, Khronos; all fields little endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0..12 | identifier `«KTX 20»\r\n\x1A\n` |
//! | 12..48 | vkFormat, typeSize, pixelWidth, pixelHeight, pixelDepth, layerCount, faceCount = 1, levelCount = 1, supercompressionScheme = 0 (u32 each) |
//! | 48..80 | dfdByteOffset, dfdByteLength, kvdByteOffset, kvdByteLength (u32), sgdByteOffset = 0, sgdByteLength = 0 (u64) |
//! | 80..104 | level 0: byteOffset, byteLength, uncompressedByteLength (u64) |
//! | 104.. | DFD: dfdTotalSize (u32) + one Basic Data Format Descriptor block |
//! | then | key/value data (entries sorted by key, each padded to 4 bytes) |
//! | then | zero padding up to lcm(texel block size, 4), then the level data |
//!
//! vkFormat: BC6H_UFLOAT_BLOCK 143, BC6H_SFLOAT_BLOCK 144, BC1_RGB_UNORM_BLOCK 131,
//! R16G16B16A16_SFLOAT 97, R32G32B32A32_SFLOAT 109, R16_SFLOAT 76, R32_SFLOAT 100,
//! B10G11R11_UFLOAT_PACK32 122, E5B9G9R9_UFLOAT_PACK32 123.
//! typeSize is 1 for block formats, 4 for the PACK32 formats, else the channel size
//! (2 or 4).
//! pixelDepth is 0 unless a volume; layerCount is 0 unless an array (an array of
//! one layer is `layerCount = 1`).
//!
//! The DFD follows the Khronos Data Format Specification 1.3 (as `dfdutils` writes
//! it): vendor Khronos (0), descriptor type 0, version 2, colour model
//! KHR_DF_MODEL_BC6H (133) / KHR_DF_MODEL_BC1A (128) / KHR_DF_MODEL_RGBSDA (1),
//! primaries BT709 (1), transfer LINEAR (1), flags ALPHA_STRAIGHT (0), texel block
//! dimensions (stored minus one) 4×4 or 1×1, bytesPlane0 = bytes per block; one
//! sample for BC formats (128 or 64 bits, channel COLOR = 0), one per channel for
//! RGBSDA (R 0, G 1, B 2, A 15). Float samples carry the FLOAT qualifier (0x80), and
//! signed ones SIGNED (0x40); sampleLower/Upper are −1.0f/1.0f for signed floats,
//! 0.0f/1.0f for BC6H UFLOAT, 0/0xFFFFFFFF for BC1.

use super::{bad, le_u32, le_u64, truncated};
use crate::error::{Error, Result};
use crate::fsio;
use crate::texture::{Texture, TextureFormat, TextureShape, MAX_DIMENSION};
use std::path::Path;

/// The 12-byte KTX 2.0 file identifier.
pub const KTX2_IDENTIFIER: [u8; 12] = [
    0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A,
];

const HEADER_LEN: usize = 80;
const LEVEL_INDEX_LEN: usize = 24;
const DFD_OFFSET: usize = HEADER_LEN + LEVEL_INDEX_LEN;
const DFD_BASIC_HEADER_LEN: usize = 24;
const DFD_SAMPLE_LEN: usize = 16;

/// KHR_DF_MODEL_RGBSDA.
pub const KHR_DF_MODEL_RGBSDA: u8 = 1;
/// KHR_DF_MODEL_BC1A.
pub const KHR_DF_MODEL_BC1A: u8 = 128;
/// KHR_DF_MODEL_BC6H.
pub const KHR_DF_MODEL_BC6H: u8 = 133;
/// KHR_DF_PRIMARIES_BT709.
pub const KHR_DF_PRIMARIES_BT709: u8 = 1;
/// KHR_DF_TRANSFER_LINEAR.
pub const KHR_DF_TRANSFER_LINEAR: u8 = 1;
/// KHR_DF_VERSIONNUMBER_1_3.
pub const KHR_DF_VERSIONNUMBER_1_3: u16 = 2;
/// Sample qualifier bit (in the channelType byte): the sample is a float.
pub const KHR_DF_SAMPLE_DATATYPE_FLOAT: u8 = 0x80;
/// Sample qualifier bit (in the channelType byte): the sample is an exponent.
pub const KHR_DF_SAMPLE_DATATYPE_EXPONENT: u8 = 0x20;
/// Sample qualifier bit (in the channelType byte): the sample is signed.
pub const KHR_DF_SAMPLE_DATATYPE_SIGNED: u8 = 0x40;

const F32_ONE: u32 = 0x3F80_0000;
const F32_MINUS_ONE: u32 = 0xBF80_0000;

/// One key/value pair of the KTX2 key/value data. `value` is stored as given
/// (text values such as `KTXwriter` should end with a NUL byte).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct KeyValue {
    /// UTF-8 key without NUL.
    pub key: String,
    /// Raw value bytes.
    pub value: Vec<u8>,
}

impl KeyValue {
    /// The `KTXwriter` entry naming this library and its version.
    pub fn writer() -> KeyValue {
        KeyValue {
            key: "KTXwriter".into(),
            value: format!("probepack {}\0", env!("CARGO_PKG_VERSION")).into_bytes(),
        }
    }
}

/// The Vulkan format number stored as vkFormat for `format`.
pub fn vk_format(format: TextureFormat) -> u32 {
    match format {
        TextureFormat::Bc6hUf16 => 143,
        TextureFormat::Bc6hSf16 => 144,
        TextureFormat::Bc1Unorm => 131,
        TextureFormat::Rgba16Float => 97,
        TextureFormat::Rgba32Float => 109,
        TextureFormat::R16Float => 76,
        TextureFormat::R32Float => 100,
        TextureFormat::Rg11b10Float => 122,
        TextureFormat::Rgb9e5Float => 123,
    }
}

/// typeSize for `format`: 1 for block-compressed formats, 4 for the `*_PACK32`
/// formats, else bytes per channel.
pub fn type_size(format: TextureFormat) -> u32 {
    if format.is_packed32() {
        return 4;
    }
    format.channel_bytes().map_or(1, |b| b as u32)
}

/// Alignment of the level data: lcm(texel block size, 4).
pub fn level_alignment(format: TextureFormat) -> usize {
    let b = format.bytes_per_block() as usize;
    b / gcd(b, 4) * 4
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// One DFD sample as (bitOffset, bitLength, channelType byte, lower, upper).
type Sample = (u16, u32, u8, u32, u32);

fn dfd_model(format: TextureFormat) -> u8 {
    match format {
        TextureFormat::Bc6hUf16 | TextureFormat::Bc6hSf16 => KHR_DF_MODEL_BC6H,
        TextureFormat::Bc1Unorm => KHR_DF_MODEL_BC1A,
        _ => KHR_DF_MODEL_RGBSDA,
    }
}

fn dfd_samples(format: TextureFormat) -> Vec<Sample> {
    let float = KHR_DF_SAMPLE_DATATYPE_FLOAT;
    let signed = KHR_DF_SAMPLE_DATATYPE_SIGNED;
    match format {
        TextureFormat::Bc6hUf16 => vec![(0, 128, float, 0, F32_ONE)],
        TextureFormat::Bc6hSf16 => vec![(0, 128, float | signed, F32_MINUS_ONE, F32_ONE)],
        TextureFormat::Bc1Unorm => vec![(0, 64, 0, 0, u32::MAX)],
        // R 11, G 11, B 10 bits from bit 0 up, unsigned floats.
        TextureFormat::Rg11b10Float => [(0u16, 11u32, 0u8), (11, 11, 1), (22, 10, 2)]
            .map(|(o, b, c)| (o, b, c | float, 0, F32_ONE))
            .to_vec(),
        // Per channel a 9-bit unsigned mantissa (sampleLower 0, sampleUpper 256 = 1 << 8,
        // the mantissa of 1.0) and the shared 5-bit exponent at bit 27 with the EXPONENT
        // qualifier (sampleLower 0, sampleUpper the bias 15), the bounds of the Khronos
        // data-format example for this format (formats/ktx2.md).
        TextureFormat::Rgb9e5Float => (0..3u8)
            .flat_map(|c| {
                [
                    (9 * u16::from(c), 9, c, 0, 256),
                    (27, 5, c | KHR_DF_SAMPLE_DATATYPE_EXPONENT, 0, 15),
                ]
            })
            .collect(),
        _ => {
            let channels: &[u8] = if format.channels() == Some(4) {
                &[0, 1, 2, 15]
            } else {
                &[0]
            };
            let bits = 8 * format.channel_bytes().unwrap_or(4) as u16;
            channels
                .iter()
                .enumerate()
                .map(|(i, &c)| {
                    (
                        i as u16 * bits,
                        u32::from(bits),
                        c | float | signed,
                        F32_MINUS_ONE,
                        F32_ONE,
                    )
                })
                .collect()
        }
    }
}

/// The DFD (dfdTotalSize followed by the Basic descriptor block) for `format`.
pub fn dfd_bytes(format: TextureFormat) -> Vec<u8> {
    let samples = dfd_samples(format);
    let block_size = DFD_BASIC_HEADER_LEN + DFD_SAMPLE_LEN * samples.len();
    let (bw, bh) = format.block_dims();
    let mut w: Vec<u32> = vec![
        (4 + block_size) as u32,
        0, // vendorId KHR (0) | descriptorType BASICFORMAT (0) << 17
        u32::from(KHR_DF_VERSIONNUMBER_1_3) | ((block_size as u32) << 16),
        u32::from(dfd_model(format))
            | u32::from(KHR_DF_PRIMARIES_BT709) << 8
            | u32::from(KHR_DF_TRANSFER_LINEAR) << 16,
        (bw - 1) | (bh - 1) << 8,
        format.bytes_per_block(),
        0,
    ];
    for (offset, bits, channel, lower, upper) in samples {
        w.push(u32::from(offset) | (bits - 1) << 16 | u32::from(channel) << 24);
        w.push(0);
        w.push(lower);
        w.push(upper);
    }
    w.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn align(x: usize, a: usize) -> usize {
    x.div_ceil(a) * a
}

/// The complete KTX2 file for `tex` with the given key/value pairs (sorted by key
/// on output; keys must be unique, non-empty and without NUL).
pub fn encode_ktx2(tex: &Texture, key_values: &[KeyValue]) -> Result<Vec<u8>> {
    tex.checked_bytes()?;
    let mut out = ktx2_header(tex.format, tex.width, tex.height, tex.shape, key_values)?;
    out.extend_from_slice(&tex.data);
    Ok(out)
}

/// The bytes of a KTX2 file for a `format` texture of `width` × `height` × `shape`
/// with `key_values` before its one level's texel data (which ends the file): the
/// header, the level index, the data format descriptor and the key/value data depend
/// on the sizes alone, so a writer can put them first and stream the texels after.
pub fn ktx2_header(
    format: TextureFormat,
    width: u32,
    height: u32,
    shape: TextureShape,
    key_values: &[KeyValue],
) -> Result<Vec<u8>> {
    let expected = Texture::expected_bytes(format, width, height, shape)?;
    let mut kv: Vec<&KeyValue> = key_values.iter().collect();
    kv.sort_by(|a, b| a.key.as_bytes().cmp(b.key.as_bytes()));
    for (i, e) in kv.iter().enumerate() {
        if e.key.is_empty() || e.key.contains('\0') || (i > 0 && kv[i - 1].key == e.key) {
            return Err(Error::input(
                "<ktx2 key/value data>",
                format!("key '{}'", e.key),
                "unique non-empty keys without NUL",
                format!("'{}'", e.key.escape_debug()),
            ));
        }
    }
    let mut kvd = Vec::new();
    for e in &kv {
        let len = e.key.len() + 1 + e.value.len();
        kvd.extend_from_slice(&(len as u32).to_le_bytes());
        kvd.extend_from_slice(e.key.as_bytes());
        kvd.push(0);
        kvd.extend_from_slice(&e.value);
        kvd.resize(align(kvd.len(), 4), 0);
    }
    let dfd = dfd_bytes(format);
    let kvd_offset = DFD_OFFSET + dfd.len();
    let level_offset = align(kvd_offset + kvd.len(), level_alignment(format));

    let (depth, layers) = match shape {
        TextureShape::Tex2D => (0, 0),
        TextureShape::Array2D { layers } => (0, layers),
        TextureShape::Volume { depth } => (depth, 0),
    };
    let mut out = Vec::with_capacity(level_offset);
    out.extend_from_slice(&KTX2_IDENTIFIER);
    for v in [
        vk_format(format),
        type_size(format),
        width,
        height,
        depth,
        layers,
        1, // faceCount
        1, // levelCount
        0, // supercompressionScheme
        DFD_OFFSET as u32,
        dfd.len() as u32,
        if kvd.is_empty() { 0 } else { kvd_offset as u32 },
        kvd.len() as u32,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    for v in [
        0u64,
        0,
        level_offset as u64,
        expected as u64,
        expected as u64,
    ] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&dfd);
    out.extend_from_slice(&kvd);
    out.resize(level_offset, 0);
    Ok(out)
}

/// Writes `tex` to `path` as KTX2 with a `KTXwriter` entry (atomically: no file is
/// left on failure).
pub fn write_ktx2(path: &Path, tex: &Texture) -> Result<()> {
    write_ktx2_with(path, tex, &[KeyValue::writer()])
}

/// Writes `tex` to `path` as KTX2 with the given key/value pairs.
pub fn write_ktx2_with(path: &Path, tex: &Texture, key_values: &[KeyValue]) -> Result<()> {
    let bytes = encode_ktx2(tex, key_values)?;
    fsio::write_atomic(path, &bytes)
}

/// Reads and validates a KTX2 file written by [`write_ktx2`] or an equivalent tool.
pub fn read_ktx2(path: &Path) -> Result<Texture> {
    let bytes = fsio::read_file(path)?;
    decode_ktx2(&bytes, path)
}

/// Parses the bytes of a KTX2 file; `file` names it in errors.
pub fn decode_ktx2(bytes: &[u8], file: &Path) -> Result<Texture> {
    decode_ktx2_with_key_values(bytes, file).map(|(t, _)| t)
}

/// Parses a KTX2 file and returns its texture and key/value pairs (in file order).
///
/// Accepted: one mip level, one face, no supercompression, a supported vkFormat with
/// the matching typeSize and a Basic DFD that agrees with it (model, block
/// dimensions, bytesPlane0, samples' bit layout and float/signed qualifiers,
/// transfer LINEAR), well-formed sorted key/value data, a level at an aligned
/// offset with exactly the byte length its dimensions imply, and nothing after it.
pub fn decode_ktx2_with_key_values(bytes: &[u8], file: &Path) -> Result<(Texture, Vec<KeyValue>)> {
    let u32_at = |off: usize, field: &str| le_u32(bytes, off, file, field);
    let u64_at = |off: usize, field: &str| le_u64(bytes, off, file, field);
    let id = bytes
        .get(..12)
        .ok_or_else(|| truncated(file, 0, "identifier", bytes.len()))?;
    if id != KTX2_IDENTIFIER {
        return Err(bad(
            file,
            0,
            "identifier",
            "«KTX 20»\\r\\n\\x1A\\n",
            format!("{id:02x?}"),
        ));
    }
    let vk = u32_at(12, "vkFormat")?;
    let format = TextureFormat::ALL
        .into_iter()
        .find(|&f| vk_format(f) == vk)
        .ok_or_else(|| {
            bad(
                file,
                12,
                "vkFormat",
                "143, 144, 131, 97, 109, 76, 100, 122 or 123",
                vk.to_string(),
            )
        })?;
    let ts = u32_at(16, "typeSize")?;
    if ts != type_size(format) {
        return Err(bad(
            file,
            16,
            "typeSize",
            format!("{} for {format}", type_size(format)),
            ts.to_string(),
        ));
    }
    let width = u32_at(20, "pixelWidth")?;
    let height = u32_at(24, "pixelHeight")?;
    let depth = u32_at(28, "pixelDepth")?;
    let layers = u32_at(32, "layerCount")?;
    let faces = u32_at(36, "faceCount")?;
    let levels = u32_at(40, "levelCount")?;
    let scheme = u32_at(44, "supercompressionScheme")?;
    for (off, field, v, min) in [
        (20, "pixelWidth", width, 1),
        (24, "pixelHeight", height, 1),
        (28, "pixelDepth", depth, 0),
        (32, "layerCount", layers, 0),
    ] {
        if v < min || v > MAX_DIMENSION {
            return Err(bad(
                file,
                off,
                field,
                format!("{min}..={MAX_DIMENSION}"),
                v.to_string(),
            ));
        }
    }
    if faces != 1 {
        return Err(bad(
            file,
            36,
            "faceCount",
            "1 (cube maps unsupported)",
            faces.to_string(),
        ));
    }
    if levels != 1 {
        return Err(bad(
            file,
            40,
            "levelCount",
            "1 (one mip level)",
            levels.to_string(),
        ));
    }
    if scheme != 0 {
        return Err(bad(
            file,
            44,
            "supercompressionScheme",
            "0 (none)",
            scheme.to_string(),
        ));
    }
    let shape = match (depth, layers) {
        (0, 0) => TextureShape::Tex2D,
        (0, l) => TextureShape::Array2D { layers: l },
        (d, 0) => TextureShape::Volume { depth: d },
        _ => {
            return Err(bad(
                file,
                32,
                "layerCount",
                "0 for a volume (arrays of volumes unsupported)",
                layers.to_string(),
            ));
        }
    };
    let dfd_off = u32_at(48, "dfdByteOffset")? as usize;
    let dfd_len = u32_at(52, "dfdByteLength")? as usize;
    let kvd_off = u32_at(56, "kvdByteOffset")? as usize;
    let kvd_len = u32_at(60, "kvdByteLength")? as usize;
    let sgd_off = u64_at(64, "sgdByteOffset")?;
    let sgd_len = u64_at(72, "sgdByteLength")?;
    let level_off = u64_at(80, "level 0 byteOffset")?;
    let level_len = u64_at(88, "level 0 byteLength")?;
    let level_ulen = u64_at(96, "level 0 uncompressedByteLength")?;
    if sgd_off != 0 || sgd_len != 0 {
        return Err(bad(
            file,
            64,
            "sgdByteOffset/Length",
            "0 and 0 (no supercompression)",
            format!("{sgd_off}, {sgd_len}"),
        ));
    }

    // DFD: right after the level index.
    if dfd_off != DFD_OFFSET {
        return Err(bad(
            file,
            48,
            "dfdByteOffset",
            DFD_OFFSET.to_string(),
            dfd_off.to_string(),
        ));
    }
    let dfd = bytes
        .get(dfd_off..dfd_off.saturating_add(dfd_len))
        .ok_or_else(|| {
            bad(
                file,
                52,
                "dfdByteLength",
                format!("a DFD inside the {}-byte file", bytes.len()),
                dfd_len.to_string(),
            )
        })?;
    check_dfd(dfd, dfd_off, format, file)?;

    // Key/value data: right after the DFD.
    let mut key_values = Vec::new();
    let mut data_start = dfd_off + dfd_len;
    if kvd_len > 0 {
        if kvd_off != data_start {
            return Err(bad(
                file,
                56,
                "kvdByteOffset",
                data_start.to_string(),
                kvd_off.to_string(),
            ));
        }
        let kvd = bytes
            .get(kvd_off..kvd_off.saturating_add(kvd_len))
            .ok_or_else(|| {
                bad(
                    file,
                    60,
                    "kvdByteLength",
                    format!("key/value data inside the {}-byte file", bytes.len()),
                    kvd_len.to_string(),
                )
            })?;
        key_values = parse_kvd(kvd, kvd_off, file)?;
        data_start = kvd_off + kvd_len;
    } else if kvd_off != 0 && kvd_off != data_start {
        return Err(bad(
            file,
            56,
            "kvdByteOffset",
            format!("0 or {data_start} with kvdByteLength 0"),
            kvd_off.to_string(),
        ));
    }

    // The level.
    let expected = Texture::expected_bytes(format, width, height, shape)?;
    let align_to = level_alignment(format) as u64;
    if level_off < data_start as u64 || level_off % align_to != 0 {
        return Err(bad(
            file,
            80,
            "level 0 byteOffset",
            format!("a multiple of {align_to} at or after byte {data_start}"),
            level_off.to_string(),
        ));
    }
    if level_len != expected as u64 {
        return Err(bad(
            file,
            88,
            "level 0 byteLength",
            format!(
                "{expected} bytes for {width}×{height}×{} {format}",
                shape.slices()
            ),
            level_len.to_string(),
        ));
    }
    if level_ulen != level_len {
        return Err(bad(
            file,
            96,
            "level 0 uncompressedByteLength",
            level_len.to_string(),
            level_ulen.to_string(),
        ));
    }
    let end = level_off
        .checked_add(level_len)
        .filter(|&e| e == bytes.len() as u64);
    let Some(end) = end else {
        return Err(bad(
            file,
            level_off as usize,
            "level 0 data",
            format!(
                "a file of exactly {} bytes",
                level_off.saturating_add(level_len)
            ),
            format!("{} bytes", bytes.len()),
        ));
    };
    let data = bytes[level_off as usize..end as usize].to_vec();
    Ok((
        Texture::new(format, width, height, shape, data)?,
        key_values,
    ))
}

fn check_dfd(dfd: &[u8], base: usize, format: TextureFormat, file: &Path) -> Result<()> {
    let w = |i: usize, field: &str| -> Result<u32> {
        le_u32(dfd, 4 * i, file, field)
            .map_err(|_| truncated(file, base + 4 * i, field, base + dfd.len()))
    };
    let total = w(0, "dfdTotalSize")? as usize;
    if total != dfd.len() {
        return Err(bad(
            file,
            base,
            "dfdTotalSize",
            format!("{} (dfdByteLength)", dfd.len()),
            total.to_string(),
        ));
    }
    let w0 = w(1, "DFD vendorId/descriptorType")?;
    if w0 != 0 {
        return Err(bad(
            file,
            base + 4,
            "DFD vendorId/descriptorType",
            "0 (Khronos basic descriptor)",
            format!("0x{w0:08x}"),
        ));
    }
    let w1 = w(2, "DFD versionNumber/descriptorBlockSize")?;
    let version = (w1 & 0xFFFF) as u16;
    let block_size = (w1 >> 16) as usize;
    let expected_samples = dfd_samples(format);
    let expected_block = DFD_BASIC_HEADER_LEN + DFD_SAMPLE_LEN * expected_samples.len();
    if version != KHR_DF_VERSIONNUMBER_1_3
        || block_size != expected_block
        || 4 + block_size > dfd.len()
    {
        return Err(bad(
            file,
            base + 8,
            "DFD versionNumber/descriptorBlockSize",
            format!("version 2, block size {expected_block} within the DFD"),
            format!("version {version}, block size {block_size}"),
        ));
    }
    let w2 = w(3, "DFD colorModel")?;
    let model = (w2 & 0xFF) as u8;
    let transfer = ((w2 >> 16) & 0xFF) as u8;
    if model != dfd_model(format) {
        return Err(bad(
            file,
            base + 12,
            "DFD colorModel",
            format!("{} for {format}", dfd_model(format)),
            model.to_string(),
        ));
    }
    if transfer != KHR_DF_TRANSFER_LINEAR {
        return Err(bad(
            file,
            base + 14,
            "DFD transferFunction",
            "1 (linear)",
            transfer.to_string(),
        ));
    }
    let (bw, bh) = format.block_dims();
    let dims = w(4, "DFD texelBlockDimension")?;
    if dims != (bw - 1) | (bh - 1) << 8 {
        return Err(bad(
            file,
            base + 16,
            "DFD texelBlockDimension",
            format!("{bw}×{bh}×1×1"),
            format!("0x{dims:08x}"),
        ));
    }
    let planes = (w(5, "DFD bytesPlane0-3")?, w(6, "DFD bytesPlane4-7")?);
    if planes != (format.bytes_per_block(), 0) {
        return Err(bad(
            file,
            base + 20,
            "DFD bytesPlane",
            format!("bytesPlane0 = {}, others 0", format.bytes_per_block()),
            format!("0x{:08x} 0x{:08x}", planes.0, planes.1),
        ));
    }
    for (i, &(offset, bits, channel, _, _)) in expected_samples.iter().enumerate() {
        let word = 7 + 4 * i;
        let s = w(word, "DFD sample")?;
        let found = ((s & 0xFFFF) as u16, ((s >> 16) & 0xFF) + 1, (s >> 24) as u8);
        if found != (offset, bits, channel) {
            return Err(bad(
                file,
                base + 4 * word,
                &format!("DFD sample {i}"),
                format!("bitOffset {offset}, bitLength {bits}, channelType 0x{channel:02x}"),
                format!(
                    "bitOffset {}, bitLength {}, channelType 0x{:02x}",
                    found.0, found.1, found.2
                ),
            ));
        }
    }
    Ok(())
}

fn parse_kvd(kvd: &[u8], base: usize, file: &Path) -> Result<Vec<KeyValue>> {
    let mut out: Vec<KeyValue> = Vec::new();
    let mut p = 0usize;
    while p < kvd.len() {
        let len = le_u32(kvd, p, file, "keyAndValueByteLength")
            .map_err(|_| truncated(file, base + p, "keyAndValueByteLength", base + kvd.len()))?
            as usize;
        let entry = kvd.get(p + 4..(p + 4).saturating_add(len)).ok_or_else(|| {
            bad(
                file,
                base + p,
                "keyAndValueByteLength",
                format!("at most {} bytes", kvd.len() - p - 4),
                len.to_string(),
            )
        })?;
        let nul = entry
            .iter()
            .position(|&b| b == 0)
            .filter(|&n| n > 0)
            .ok_or_else(|| {
                bad(
                    file,
                    base + p + 4,
                    "key",
                    "a non-empty NUL-terminated key",
                    "no NUL or empty key",
                )
            })?;
        let key = std::str::from_utf8(&entry[..nul])
            .map_err(|_| bad(file, base + p + 4, "key", "UTF-8", "invalid UTF-8"))?
            .to_string();
        if let Some(prev) = out.last() {
            if prev.key.as_bytes() >= key.as_bytes() {
                return Err(bad(
                    file,
                    base + p + 4,
                    "key",
                    format!("keys sorted and unique (after '{}')", prev.key),
                    key,
                ));
            }
        }
        out.push(KeyValue {
            key,
            value: entry[nul + 1..].to_vec(),
        });
        p = align(p + 4 + len, 4);
        if p > kvd.len() {
            return Err(bad(
                file,
                base + kvd.len(),
                "valuePadding",
                "padding inside kvdByteLength",
                "end of key/value data",
            ));
        }
    }
    Ok(out)
}
