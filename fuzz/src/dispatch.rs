//! One fuzz input → one reader: the first byte picks the reader, the rest is the file.
//! Shared by the AFL target (`fuzz/src/bin/readers.rs`) and the corpus replay in
//! `cargo test` (`tests/fuzz_replay.rs`, which includes this file by path).

use probepack::io::{self, FormatKind, ReadOptions};
use std::path::Path;

/// Readers behind the selector byte, in order: every `FormatKind` with its format
/// given, then format detection (as `.json` and without extension), DDS, KTX2 and the
/// pack manifest.
pub const TARGETS: usize = FormatKind::ALL.len() + 5;

/// Runs the reader `data[0] % TARGETS` on `data[1..]`. Any `Ok` or `Err` is fine; a
/// panic, a hang or a huge allocation is the finding.
pub fn one(data: &[u8]) {
    let Some((&sel, bytes)) = data.split_first() else {
        return;
    };
    let sel = sel as usize % TARGETS;
    let opts = ReadOptions::default();
    let n = FormatKind::ALL.len();
    let _ = match sel {
        s if s < n => {
            io::read_bytes(Path::new("fuzz.in"), bytes, Some(FormatKind::ALL[s]), &opts).map(|_| ())
        }
        s if s == n => io::read_bytes(Path::new("fuzz.json"), bytes, None, &opts).map(|_| ()),
        s if s == n + 1 => io::read_bytes(Path::new("fuzz"), bytes, None, &opts).map(|_| ()),
        s if s == n + 2 => {
            probepack::container::dds::decode_dds(bytes, Path::new("fuzz.dds")).map(|_| ())
        }
        s if s == n + 3 => {
            probepack::container::ktx2::decode_ktx2(bytes, Path::new("fuzz.ktx2")).map(|_| ())
        }
        _ => probepack::pack::manifest::Manifest::parse(Path::new("fuzz-manifest.json"), bytes)
            .map(|_| ()),
    };
}
