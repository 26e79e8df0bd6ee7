//! DDS and KTX2 containers: write → read identity for every format × shape, the
//! written files checked field by field by independent readers (`ddsfile`, the
//! `ktx2` crate) against the specifications' values, and damaged files rejected
//! with an error (never a panic).

use probepack::container::{
    decode_dds, decode_ktx2, decode_ktx2_with_key_values, encode_dds, encode_ktx2, read_dds,
    read_ktx2, read_texture, write_dds, write_ktx2, write_texture, KeyValue,
};
use probepack::texture::{Texture, TextureFormat, TextureShape};
use std::path::{Path, PathBuf};

const SHAPES: [TextureShape; 5] = [
    TextureShape::Tex2D,
    TextureShape::Array2D { layers: 1 },
    TextureShape::Array2D { layers: 3 },
    TextureShape::Volume { depth: 1 },
    TextureShape::Volume { depth: 5 },
];

/// (width, height): one with partial edge blocks, one of whole blocks.
const SIZES: [(u32, u32); 2] = [(5, 3), (8, 4)];

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-container-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Deterministic bytes (a 64-bit LCG): containers carry bytes, so any pattern works.
fn texture(format: TextureFormat, w: u32, h: u32, shape: TextureShape, seed: u64) -> Texture {
    let n = Texture::expected_bytes(format, w, h, shape).unwrap();
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let data = (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 56) as u8
        })
        .collect();
    Texture::new(format, w, h, shape, data).unwrap()
}

fn all_textures() -> Vec<Texture> {
    let mut v = Vec::new();
    for (i, f) in TextureFormat::ALL.into_iter().enumerate() {
        for (j, shape) in SHAPES.into_iter().enumerate() {
            for (k, (w, h)) in SIZES.into_iter().enumerate() {
                v.push(texture(f, w, h, shape, (i * 100 + j * 10 + k) as u64));
            }
        }
    }
    v
}

/// DDS cannot tell a 1-layer array from a 2D texture (both have arraySize 1).
fn dds_shape(shape: TextureShape) -> TextureShape {
    match shape {
        TextureShape::Array2D { layers: 1 } => TextureShape::Tex2D,
        s => s,
    }
}

#[test]
fn dds_write_read_identity_every_format_and_shape() {
    let dir = tmp_dir("dds-id");
    for (i, t) in all_textures().iter().enumerate() {
        let p = dir.join(format!("t{i}.dds"));
        write_dds(&p, t).unwrap();
        let back = read_dds(&p).unwrap();
        assert_eq!(back.format, t.format);
        assert_eq!((back.width, back.height), (t.width, t.height));
        assert_eq!(back.shape, dds_shape(t.shape), "{:?}", t.shape);
        assert_eq!(back.data, t.data);
        // Dispatch by extension gives the same.
        assert_eq!(read_texture(&p).unwrap(), back);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn ktx2_write_read_identity_every_format_and_shape() {
    let dir = tmp_dir("ktx2-id");
    for (i, t) in all_textures().iter().enumerate() {
        let p = dir.join(format!("t{i}.ktx2"));
        write_texture(&p, t).unwrap();
        assert_eq!(&read_ktx2(&p).unwrap(), t);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// DXGI_FORMAT numbers from the D3D documentation (dxgiformat.h).
fn spec_dxgi(f: TextureFormat) -> (u32, ddsfile::DxgiFormat) {
    use ddsfile::DxgiFormat as D;
    match f {
        TextureFormat::Bc6hUf16 => (95, D::BC6H_UF16),
        TextureFormat::Bc6hSf16 => (96, D::BC6H_SF16),
        TextureFormat::Bc1Unorm => (71, D::BC1_UNorm),
        TextureFormat::Rgba16Float => (10, D::R16G16B16A16_Float),
        TextureFormat::Rgba32Float => (2, D::R32G32B32A32_Float),
        TextureFormat::R16Float => (54, D::R16_Float),
        TextureFormat::R32Float => (41, D::R32_Float),
        TextureFormat::Rg11b10Float => (26, D::R11G11B10_Float),
        TextureFormat::Rgb9e5Float => (67, D::R9G9B9E5_SharedExp),
    }
}

#[test]
fn dds_files_read_by_ddsfile_match_the_spec() {
    use ddsfile::{Caps2, D3D10ResourceDimension, Dds};
    for t in all_textures() {
        let bytes = encode_dds(&t).unwrap();
        assert_eq!(&bytes[0..4], b"DDS ");
        assert_eq!(&bytes[84..88], b"DX10", "fourCC");
        let dds = Dds::read(bytes.as_slice()).unwrap();
        let h10 = dds.header10.as_ref().expect("DX10 header always");
        let (num, dxgi) = spec_dxgi(t.format);
        assert_eq!(h10.dxgi_format, dxgi);
        assert_eq!(u32::from_le_bytes(bytes[128..132].try_into().unwrap()), num);
        assert_eq!(dds.get_width(), t.width);
        assert_eq!(dds.get_height(), t.height);
        assert_eq!(dds.get_num_mipmap_levels(), 1);
        let row = t.format.row_bytes(t.width).unwrap() as u32;
        let slice = t.format.surface_bytes(t.width, t.height).unwrap() as u32;
        match t.shape {
            TextureShape::Volume { depth } => {
                assert_eq!(h10.resource_dimension, D3D10ResourceDimension::Texture3D);
                assert_eq!(dds.header.depth, Some(depth), "DDSD_DEPTH and dwDepth");
                assert!(dds.header.caps2.contains(Caps2::VOLUME));
                assert_eq!(h10.array_size, 1);
            }
            TextureShape::Array2D { layers } => {
                assert_eq!(h10.resource_dimension, D3D10ResourceDimension::Texture2D);
                assert_eq!(h10.array_size, layers);
                assert_eq!(dds.get_num_array_layers(), layers);
                assert!(!dds.header.caps2.contains(Caps2::VOLUME));
            }
            TextureShape::Tex2D => {
                assert_eq!(h10.resource_dimension, D3D10ResourceDimension::Texture2D);
                assert_eq!(h10.array_size, 1);
                assert_eq!(dds.header.depth, None);
                assert!(!dds.header.caps2.contains(Caps2::VOLUME));
            }
        }
        let depth = match t.shape {
            TextureShape::Volume { depth } => depth,
            _ => 1,
        };
        if t.format.is_block_compressed() {
            assert_eq!(dds.header.linear_size, Some(slice * depth), "linear size");
            assert_eq!(dds.header.pitch, None);
        } else {
            assert_eq!(dds.header.pitch, Some(row), "pitch");
            assert_eq!(dds.header.linear_size, None);
        }
        // ddsfile's own layer addressing agrees with ours.
        // (for a volume, ddsfile's one "layer" is all depth slices).
        if matches!(t.shape, TextureShape::Volume { .. }) {
            assert_eq!(dds.get_num_array_layers(), 1);
            assert_eq!(dds.get_data(0).unwrap(), t.data.as_slice());
        } else {
            for layer in 0..dds.get_num_array_layers() {
                assert_eq!(dds.get_data(layer).unwrap(), t.slice(layer).unwrap());
            }
        }
        assert_eq!(dds.data, t.data);
        assert_eq!(bytes.len(), 148 + t.data.len());
    }
}

/// The KTX2 and DFD values each format must carry, from the KTX 2.0 and Khronos
/// Data Format 1.3 specifications: (vkFormat, typeSize, color model, texel block
/// dims, bytesPlane0, samples (bitOffset, bitLength, channel, qualifiers, lower, upper)).
#[allow(clippy::type_complexity)]
fn spec_ktx2(
    f: TextureFormat,
) -> (
    ktx2::Format,
    u32,
    ktx2::ColorModel,
    [u8; 4],
    u8,
    Vec<(u16, u8, u8, ktx2::ChannelTypeQualifiers, u32, u32)>,
) {
    use ktx2::{ChannelTypeQualifiers as Q, ColorModel as M, Format as F};
    let fl = Q::FLOAT;
    let sf = Q::FLOAT | Q::SIGNED;
    let (minus_one, one, zero) = ((-1.0f32).to_bits(), 1.0f32.to_bits(), 0.0f32.to_bits());
    let rgba = |bits: u16| -> Vec<_> {
        [0u8, 1, 2, 15]
            .iter()
            .enumerate()
            .map(|(i, &c)| (i as u16 * bits, bits as u8, c, sf, minus_one, one))
            .collect()
    };
    match f {
        TextureFormat::Bc6hUf16 => (
            F::BC6H_UFLOAT_BLOCK,
            1,
            M::BC6H,
            [4, 4, 1, 1],
            16,
            vec![(0, 128, 0, fl, zero, one)],
        ),
        TextureFormat::Bc6hSf16 => (
            F::BC6H_SFLOAT_BLOCK,
            1,
            M::BC6H,
            [4, 4, 1, 1],
            16,
            vec![(0, 128, 0, sf, minus_one, one)],
        ),
        TextureFormat::Bc1Unorm => (
            F::BC1_RGB_UNORM_BLOCK,
            1,
            M::BC1A,
            [4, 4, 1, 1],
            8,
            vec![(0, 64, 0, Q::empty(), 0, u32::MAX)],
        ),
        TextureFormat::Rgba16Float => (F::R16G16B16A16_SFLOAT, 2, M::RGBSDA, [1; 4], 8, rgba(16)),
        TextureFormat::Rgba32Float => (F::R32G32B32A32_SFLOAT, 4, M::RGBSDA, [1; 4], 16, rgba(32)),
        TextureFormat::R16Float => (
            F::R16_SFLOAT,
            2,
            M::RGBSDA,
            [1; 4],
            2,
            vec![(0, 16, 0, sf, minus_one, one)],
        ),
        TextureFormat::R32Float => (
            F::R32_SFLOAT,
            4,
            M::RGBSDA,
            [1; 4],
            4,
            vec![(0, 32, 0, sf, minus_one, one)],
        ),
        // Bit fields from the format definitions (R lowest): 11, 11, 10 bits unsigned
        // float; 9-bit mantissas at 0, 9, 18 and the shared exponent at 27.
        TextureFormat::Rg11b10Float => (
            F::B10G11R11_UFLOAT_PACK32,
            4,
            M::RGBSDA,
            [1; 4],
            4,
            vec![
                (0, 11, 0, fl, zero, one),
                (11, 11, 1, fl, zero, one),
                (22, 10, 2, fl, zero, one),
            ],
        ),
        TextureFormat::Rgb9e5Float => (
            F::E5B9G9R9_UFLOAT_PACK32,
            4,
            M::RGBSDA,
            [1; 4],
            4,
            (0..3u8)
                .flat_map(|c| {
                    [
                        (9 * u16::from(c), 9, c, Q::empty(), 0, 256),
                        (27, 5, c, Q::EXPONENT, 0, 15),
                    ]
                })
                .collect(),
        ),
    }
}

#[test]
fn ktx2_spec_numbers_are_the_published_ones() {
    // vkFormat numbers from vulkan_core.h and model numbers from khr_df.h, typed here
    // by hand as an oracle independent of the ktx2 crate's tables.
    let expected = [
        (TextureFormat::Bc6hUf16, 143, 133),
        (TextureFormat::Bc6hSf16, 144, 133),
        (TextureFormat::Bc1Unorm, 131, 128),
        (TextureFormat::Rgba16Float, 97, 1),
        (TextureFormat::Rgba32Float, 109, 1),
        (TextureFormat::R16Float, 76, 1),
        (TextureFormat::R32Float, 100, 1),
        (TextureFormat::Rg11b10Float, 122, 1),
        (TextureFormat::Rgb9e5Float, 123, 1),
    ];
    for (f, vk, model) in expected {
        let (fmt, _, m, ..) = spec_ktx2(f);
        assert_eq!((fmt.value(), m.value()), (vk, model), "{f}");
    }
}

#[test]
fn ktx2_files_read_by_ktx2_crate_match_the_spec() {
    for t in all_textures() {
        let bytes = encode_ktx2(&t, &[KeyValue::writer()]).unwrap();
        let r = ktx2::Reader::new(bytes.as_slice()).unwrap();
        let h = r.header();
        let (fmt, type_size, model, dims, bytes_plane0, samples) = spec_ktx2(t.format);
        assert_eq!(
            &bytes[..12],
            &[0xAB, 0x4B, 0x54, 0x58, 0x20, 0x32, 0x30, 0xBB, 0x0D, 0x0A, 0x1A, 0x0A]
        );
        assert_eq!(h.format, Some(fmt));
        assert_eq!(h.type_size, type_size);
        assert_eq!(h.pixel_width, t.width);
        assert_eq!(h.pixel_height, t.height);
        let (depth, layers) = match t.shape {
            TextureShape::Tex2D => (0, 0),
            TextureShape::Array2D { layers } => (0, layers),
            TextureShape::Volume { depth } => (depth, 0),
        };
        assert_eq!(h.pixel_depth, depth);
        assert_eq!(h.layer_count, layers);
        assert_eq!(h.face_count, 1);
        assert_eq!(h.level_count, 1);
        assert_eq!(h.supercompression_scheme, None);

        // DFD immediately after the 80-byte header and the one 24-byte level index.
        let dfd_len = 4 + 24 + 16 * samples.len() as u32;
        assert_eq!(h.index.dfd_byte_offset, 104);
        assert_eq!(h.index.dfd_byte_length, dfd_len);
        assert_eq!(
            u32::from_le_bytes(bytes[104..108].try_into().unwrap()),
            dfd_len,
            "dfdTotalSize"
        );
        let blocks: Vec<_> = r.dfd_blocks().collect();
        assert_eq!(blocks.len(), 1);
        assert_eq!(blocks[0].header, ktx2::DfdHeader::BASIC);
        let basic = ktx2::DfdBlockBasic::parse(blocks[0].data).unwrap();
        assert_eq!(basic.header.color_model, Some(model));
        assert_eq!(
            basic.header.color_primaries,
            Some(ktx2::ColorPrimaries::BT709)
        );
        assert_eq!(
            basic.header.transfer_function,
            Some(ktx2::TransferFunction::Linear)
        );
        assert_eq!(basic.header.flags, ktx2::DataFormatFlags::STRAIGHT_ALPHA);
        assert_eq!(basic.header.texel_block_dimensions.map(|d| d.get()), dims);
        assert_eq!(
            basic.header.bytes_planes,
            [bytes_plane0, 0, 0, 0, 0, 0, 0, 0]
        );
        let got: Vec<_> = basic
            .sample_information()
            .map(|s| {
                assert_eq!(s.sample_positions, [0; 4]);
                (
                    s.bit_offset,
                    s.bit_length.get(),
                    s.channel_type,
                    s.channel_type_qualifiers,
                    s.lower,
                    s.upper,
                )
            })
            .collect();
        assert_eq!(got, samples, "{}", t.format);

        // Key/value data right after the DFD, 4-byte padded.
        let kv: Vec<_> = r.key_value_data().collect();
        let writer = KeyValue::writer();
        assert_eq!(kv, vec![("KTXwriter", writer.value.as_slice())]);
        assert!(writer.value.ends_with(&[0]), "NUL-terminated value");
        let kv_len = (4 + "KTXwriter".len() + 1 + writer.value.len()).div_ceil(4) * 4;
        assert_eq!(h.index.kvd_byte_offset, 104 + dfd_len);
        assert_eq!(h.index.kvd_byte_length as usize, kv_len);
        assert_eq!((h.index.sgd_byte_offset, h.index.sgd_byte_length), (0, 0));

        // One level, aligned to lcm(block size, 4), ending the file.
        let levels: Vec<_> = r.levels().collect();
        assert_eq!(levels.len(), 1);
        assert_eq!(levels[0].data, t.data.as_slice());
        assert_eq!(levels[0].uncompressed_byte_length, t.data.len() as u64);
        let level_off = u64::from_le_bytes(bytes[80..88].try_into().unwrap()) as usize;
        let align = match t.format.bytes_per_block() {
            16 => 16,
            8 => 8,
            _ => 4, // 2- and 4-byte texels: lcm with 4 is 4
        };
        assert_eq!(
            level_off % align,
            0,
            "{} level offset {level_off}",
            t.format
        );
        let unpadded = 104 + dfd_len as usize + kv_len;
        assert!(
            level_off >= unpadded && level_off < unpadded + align,
            "minimal padding"
        );
        assert!(
            bytes[unpadded..level_off].iter().all(|&b| b == 0),
            "zero padding"
        );
        assert_eq!(bytes.len(), level_off + t.data.len(), "total file size");
    }
}

#[test]
fn ktx2_without_key_values_and_with_several() {
    let t = texture(TextureFormat::Bc6hUf16, 8, 8, TextureShape::Tex2D, 7);
    let bytes = encode_ktx2(&t, &[]).unwrap();
    let r = ktx2::Reader::new(bytes.as_slice()).unwrap();
    assert_eq!(r.header().index.kvd_byte_length, 0);
    assert_eq!(r.header().index.kvd_byte_offset, 0);
    assert_eq!(decode_ktx2(&bytes, Path::new("x.ktx2")).unwrap(), t);

    let kvs = vec![
        KeyValue {
            key: "b".into(),
            value: vec![1, 2, 3],
        },
        KeyValue {
            key: "a".into(),
            value: vec![],
        },
        KeyValue::writer(),
    ];
    let bytes = encode_ktx2(&t, &kvs).unwrap();
    let r = ktx2::Reader::new(bytes.as_slice()).unwrap();
    let keys: Vec<_> = r.key_value_data().map(|(k, _)| k).collect();
    assert_eq!(keys, ["KTXwriter", "a", "b"], "sorted by byte value");
    let (back, kv) = decode_ktx2_with_key_values(&bytes, Path::new("x.ktx2")).unwrap();
    assert_eq!(back, t);
    assert_eq!(kv[2], kvs[0]);
    let dup = vec![KeyValue::writer(), KeyValue::writer()];
    assert!(encode_ktx2(&t, &dup).is_err(), "duplicate key");
}

fn small_files() -> Vec<(&'static str, Vec<u8>)> {
    let mut v = Vec::new();
    for (i, f) in TextureFormat::ALL.into_iter().enumerate() {
        let t = texture(f, 5, 3, TextureShape::Volume { depth: 2 }, i as u64);
        v.push(("dds", encode_dds(&t).unwrap()));
        v.push(("ktx2", encode_ktx2(&t, &[KeyValue::writer()]).unwrap()));
        let t = texture(f, 4, 4, TextureShape::Array2D { layers: 2 }, i as u64);
        v.push(("dds", encode_dds(&t).unwrap()));
        v.push(("ktx2", encode_ktx2(&t, &[KeyValue::writer()]).unwrap()));
    }
    v
}

fn decode(kind: &str, bytes: &[u8]) -> probepack::Result<Texture> {
    if kind == "dds" {
        decode_dds(bytes, Path::new("damaged.dds"))
    } else {
        decode_ktx2(bytes, Path::new("damaged.ktx2"))
    }
}

#[test]
fn truncated_files_are_errors_at_every_length() {
    for (kind, bytes) in small_files() {
        assert!(decode(kind, &bytes).is_ok());
        for len in 0..bytes.len() {
            let e = decode(kind, &bytes[..len]);
            assert!(
                e.is_err(),
                "{kind} truncated to {len} of {} bytes was accepted",
                bytes.len()
            );
            let msg = e.unwrap_err().to_string();
            assert!(msg.contains("damaged."), "error names the file: {msg}");
        }
        // One extra byte is a data length mismatch.
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(
            decode(kind, &longer).is_err(),
            "{kind} with a trailing byte"
        );
    }
}

#[test]
fn every_single_byte_corruption_is_ok_or_err_never_a_panic() {
    for (kind, bytes) in small_files() {
        for pos in 0..bytes.len() {
            for x in [0xFFu8, 0x01, 0x80] {
                let mut b = bytes.clone();
                b[pos] ^= x;
                if let Ok(t) = decode(kind, &b) {
                    // Whatever is accepted is self-consistent.
                    let n = Texture::expected_bytes(t.format, t.width, t.height, t.shape).unwrap();
                    assert_eq!(t.data.len(), n);
                }
            }
        }
    }
}

fn put_u32(b: &mut [u8], off: usize, v: u32) {
    b[off..off + 4].copy_from_slice(&v.to_le_bytes());
}

fn err_text(kind: &str, b: &[u8]) -> String {
    match decode(kind, b) {
        Ok(_) => panic!("{kind}: damaged file accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn dds_damage_is_named() {
    let t = texture(
        TextureFormat::Bc6hUf16,
        8,
        8,
        TextureShape::Volume { depth: 2 },
        1,
    );
    let good = encode_dds(&t).unwrap();
    let cases: Vec<(usize, u32, &str)> = vec![
        (0, 0x2053_4444 ^ 1, "magic"),
        (4, 100, "dwSize"),
        (16, 1 << 31, "dwWidth"),
        (12, 1 << 31, "dwHeight"),
        (24, 1 << 31, "dwDepth"),
        (24, 3, "dwPitchOrLinearSize"), // BC linear size covers all slices
        (128, 98, "dxgiFormat"),        // BC7: a valid DXGI format we do not store
        (128, 9999, "dxgiFormat"),
        (132, 2, "resourceDimension"),
        (112, 0, "dwCaps2"),
        (140, 2, "arraySize"),
        (20, 12345, "dwPitchOrLinearSize"),
    ];
    for (off, v, field) in cases {
        let mut b = good.clone();
        put_u32(&mut b, off, v);
        let msg = err_text("dds", &b);
        assert!(msg.contains(field), "byte {off} = {v}: {msg}");
    }
    // A mip count is only read with DDSD_MIPMAPCOUNT (0x20000) set.
    let mut b = good.clone();
    put_u32(&mut b, 28, 4);
    let flags = u32::from_le_bytes(b[8..12].try_into().unwrap());
    put_u32(&mut b, 8, flags | 0x20000);
    assert!(err_text("dds", &b).contains("dwMipMapCount"));
    // Depth of an uncompressed volume: only the data length can disagree.
    let t32 = texture(
        TextureFormat::Rgba32Float,
        3,
        2,
        TextureShape::Volume { depth: 2 },
        5,
    );
    let mut b = encode_dds(&t32).unwrap();
    put_u32(&mut b, 24, 3);
    assert!(err_text("dds", &b).contains("data"));
    // Both dimensions absurd at once.
    let mut b = good.clone();
    put_u32(&mut b, 12, 1 << 31);
    put_u32(&mut b, 16, 1 << 31);
    assert!(decode("dds", &b).is_err());
    // A legacy (non-DX10) header.
    let mut b = good.clone();
    b[84..88].copy_from_slice(b"DXT1");
    assert!(err_text("dds", &b).contains("DX10"));
}

#[test]
fn ktx2_damage_is_named() {
    let t = texture(
        TextureFormat::Rgba16Float,
        5,
        3,
        TextureShape::Array2D { layers: 2 },
        2,
    );
    let good = encode_ktx2(&t, &[KeyValue::writer()]).unwrap();
    let cases: Vec<(usize, u32, &str)> = vec![
        (0, 0, "identifier"),
        (12, 145, "vkFormat"), // BC7_UNORM_BLOCK: valid Vulkan, not ours
        (16, 4, "typeSize"),
        (20, 1 << 31, "pixelWidth"),
        (24, 1 << 31, "pixelHeight"),
        (24, 0, "pixelHeight"),
        (28, 2, "layerCount"), // a volume with layers
        (36, 6, "faceCount"),
        (40, 0, "levelCount"),
        (44, 2, "supercompressionScheme"),
        (48, 100, "dfdByteOffset"),
        (52, 1000, "dfdByteLength"),
        (56, 7, "kvdByteOffset"),
        (60, 1 << 30, "kvdByteLength"),
        (64, 1, "sgdByteOffset"),
        (80, 1, "level 0 byteOffset"),
        (88, 1, "level 0 byteLength"),
        (96, 1, "uncompressedByteLength"),
        (104, 7, "dfdTotalSize"),
        (108 + 8, 128, "colorModel"),
        (108 + 8, 133, "colorModel"),
        (108 + 8, 1 | 2 << 16, "transferFunction"), // sRGB
        (108 + 12, 3 | 3 << 8, "texelBlockDimension"),
        (108 + 16, 16, "bytesPlane"),
        (108 + 24, 16 << 16, "DFD sample 0"),
    ];
    for (off, v, field) in cases {
        let mut b = good.clone();
        // Write the low bytes of u64 fields too; the high half stays 0.
        put_u32(&mut b, off, v);
        let msg = err_text("ktx2", &b);
        assert!(msg.contains(field), "byte {off} = {v}: {msg}");
    }
    let mut b = good.clone();
    put_u32(&mut b, 20, 1 << 31);
    put_u32(&mut b, 24, 1 << 31);
    assert!(decode("ktx2", &b).is_err(), "2^31 × 2^31");
    // Level length consistent with a bigger texture but the file is short.
    let mut b = good.clone();
    put_u32(&mut b, 20, 6);
    assert!(err_text("ktx2", &b).contains("byteLength"));
}

#[test]
fn failed_writes_leave_no_file() {
    let t = texture(TextureFormat::Bc1Unorm, 8, 8, TextureShape::Tex2D, 3);
    let dir = tmp_dir("fail");
    let missing = dir.join("no-such-dir");
    for name in ["a.dds", "a.ktx2"] {
        assert!(write_texture(&missing.join(name), &t).is_err());
        assert!(!missing.exists());
    }
    // An inconsistent texture (public fields edited) is refused before anything is written.
    let mut bad = t.clone();
    bad.data.pop();
    assert!(write_dds(&dir.join("b.dds"), &bad).is_err());
    assert!(write_ktx2(&dir.join("b.ktx2"), &bad).is_err());
    assert!(
        write_texture(&dir.join("b.png"), &t).is_err(),
        "unknown extension"
    );
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert!(left.is_empty(), "files left behind: {left:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn read_errors_name_the_file() {
    let dir = tmp_dir("names");
    let t = texture(TextureFormat::R32Float, 4, 4, TextureShape::Tex2D, 4);
    for (name, bytes) in [
        ("cut.dds", encode_dds(&t).unwrap()),
        ("cut.ktx2", encode_ktx2(&t, &[]).unwrap()),
    ] {
        let p = dir.join(name);
        std::fs::write(&p, &bytes[..bytes.len() - 1]).unwrap();
        let msg = read_texture(&p).unwrap_err().to_string();
        assert!(msg.contains(name), "{msg}");
    }
    assert!(read_texture(&dir.join("missing.dds")).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
}

mod props {
    use super::*;
    use proptest::prelude::*;

    fn shape() -> impl Strategy<Value = TextureShape> {
        prop_oneof![
            Just(TextureShape::Tex2D),
            (1u32..5).prop_map(|layers| TextureShape::Array2D { layers }),
            (1u32..5).prop_map(|depth| TextureShape::Volume { depth }),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Any size, format and shape survives both containers byte for byte, and
        /// cutting the file anywhere is an error.
        #[test]
        fn round_trip_any_size(fi in 0usize..7, w in 1u32..20, h in 1u32..20, s in shape(),
                               seed in any::<u64>(), cut in any::<proptest::sample::Index>()) {
            let t = texture(TextureFormat::ALL[fi], w, h, s, seed);
            let p = Path::new("prop");
            let d = encode_dds(&t).unwrap();
            prop_assert_eq!(decode_dds(&d, p).unwrap(), Texture { shape: dds_shape(s), ..t.clone() });
            let k = encode_ktx2(&t, &[KeyValue::writer()]).unwrap();
            prop_assert_eq!(&decode_ktx2(&k, p).unwrap(), &t);
            prop_assert!(decode_dds(&d[..cut.index(d.len())], p).is_err());
            prop_assert!(decode_ktx2(&k[..cut.index(k.len())], p).is_err());
        }
    }
}
