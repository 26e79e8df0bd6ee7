//! One fuzz input → one reader: the first byte picks the reader, the rest is the file.
//! Shared by the AFL target (`fuzz/src/bin/readers.rs`) and the corpus replay in
//! `cargo test` (`tests/fuzz_replay.rs`, which includes this file by path).

use probepack::io::{self, FormatKind, ReadOptions};
use std::path::Path;

/// The readers that are not a `FormatKind` read with its format given, in selector
/// order after them.
pub const EXTRA: [&str; 9] = [
    "detect-json",
    "detect",
    "dds",
    "ktx2",
    "manifest",
    "envmap-hdr",
    "envmap-exr",
    "raw-dump",
    "ppvol-stream-header",
];

/// Readers behind the selector byte, in order: every `FormatKind` with its format
/// given, then [`EXTRA`]: format detection (as `.json` and without extension), DDS and
/// KTX2 (container and texel decoding), the pack manifest, Radiance `.hdr` and OpenEXR
/// environment maps, a raw f32 dump under a layout taken from the input's first byte,
/// and the `PPVOL` header as the streamed conversion checks it.
pub const TARGETS: usize = FormatKind::ALL.len() + EXTRA.len();

/// The name of reader `sel` (`FormatKind::name` or an [`EXTRA`] name).
pub fn name(sel: usize) -> &'static str {
    let n = FormatKind::ALL.len();
    if sel < n {
        FormatKind::ALL[sel].name()
    } else {
        EXTRA[sel - n]
    }
}

/// The selector of reader `name`, if there is one.
pub fn selector(name: &str) -> Option<usize> {
    (0..TARGETS).find(|&s: &usize| self::name(s) == name)
}

/// Runs the reader `data[0] % TARGETS` on `data[1..]`. Any `Ok` or `Err` is fine; a
/// panic, a hang or a huge allocation is the finding.
pub fn one(data: &[u8]) {
    if let Some(&sel) = data.first() {
        run(sel as usize % TARGETS, &data[1..]);
    }
}

/// Runs reader `sel` on `bytes`.
pub fn run(sel: usize, bytes: &[u8]) {
    let opts = ReadOptions::default();
    let n = FormatKind::ALL.len();
    let policy = probepack::envmap::NonFinitePolicy::Reject;
    let _ = match sel.checked_sub(n).map(|e| EXTRA[e % EXTRA.len()]) {
        None => io::read_bytes(
            Path::new("fuzz.in"),
            bytes,
            Some(FormatKind::ALL[sel]),
            &opts,
        )
        .map(|_| ()),
        Some("detect-json") => {
            io::read_bytes(Path::new("fuzz.json"), bytes, None, &opts).map(|_| ())
        }
        Some("detect") => io::read_bytes(Path::new("fuzz"), bytes, None, &opts).map(|_| ()),
        Some("dds") => probepack::container::dds::decode_dds(bytes, Path::new("fuzz.dds"))
            .and_then(|t| t.to_f32())
            .map(|_| ()),
        Some("ktx2") => probepack::container::ktx2::decode_ktx2(bytes, Path::new("fuzz.ktx2"))
            .and_then(|t| t.to_f32())
            .map(|_| ()),
        Some("manifest") => {
            probepack::pack::manifest::Manifest::parse(Path::new("fuzz-manifest.json"), bytes)
                .and_then(|m| {
                    m.textures.iter().try_for_each(|t| t.map().map(|_| ()))?;
                    let _ = m.probes();
                    Ok(())
                })
        }
        Some("envmap-hdr") => {
            probepack::envmap::EnvMap::read_bytes(Path::new("fuzz.hdr"), bytes, policy).map(|_| ())
        }
        Some("envmap-exr") => {
            probepack::envmap::EnvMap::read_bytes(Path::new("fuzz.exr"), bytes, policy).map(|_| ())
        }
        Some("raw-dump") => raw_dump(bytes),
        _ => probepack::io::native_bin::parse_header(
            Path::new("fuzz.ppvol"),
            bytes,
            bytes.len() as u64,
        )
        .map(|_| ()),
    };
}

/// A raw f32 dump (`formats/raw.md`): byte 0 picks the SH order, channel and coefficient
/// order, byte 1 the stride's padding floats, byte 2 the probe count; the rest is the dump.
fn raw_dump(bytes: &[u8]) -> probepack::Result<()> {
    use probepack::io::raw::{decode, ChannelOrder, CoeffOrder, RawCount, RawLayout};
    let [a, b, c, dump @ ..] = bytes else {
        return Ok(());
    };
    let order = 1 + (*a as usize & 15) % 10; // 10 is out of range: the refusal is covered
    let per = 3 * order * order;
    let layout = RawLayout {
        count: RawCount::Probes(*c as usize),
        stride_floats: if *b == 0 { 0 } else { per + *b as usize },
        offset_bytes: (*a as usize >> 6) * 4,
        channel_order: if a & 16 == 0 {
            ChannelOrder::Rgb
        } else {
            ChannelOrder::Bgr
        },
        coeff_order: if a & 32 == 0 {
            CoeffOrder::Interleaved
        } else {
            CoeffOrder::Planar
        },
        sh_order: order,
        convention: probepack::probe::Convention::canonical(),
    };
    decode(
        Path::new("fuzz.bin"),
        dump,
        &layout,
        &ReadOptions::default(),
    )
    .map(|_| ())
}
