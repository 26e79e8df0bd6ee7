//! Replays the fuzz corpus (`fuzz/corpus/readers`) and every kept crash
//! (`fuzz/crashes`) through the same dispatcher the AFL target runs: each input must
//! return (Ok or Err) without a panic, within [`MAX_SECONDS`].
//!
//! `cargo test --test fuzz_replay -- --ignored write_seed_corpus` regenerates the seed
//! files from our writers (one per reader, small volumes).

#[path = "../fuzz/src/dispatch.rs"]
mod dispatch;

use probepack::io::{self, FormatKind, ProbeData, WriteOptions};
use probepack::probe::{AxisOrder, Convention, ProbeSet, ProbeVolume};
use std::path::Path;

/// The hang limit for one input (the debug-profile test build is opt-level 2).
const MAX_SECONDS: f64 = 1.0;

#[test]
fn corpus_and_crashes_replay_without_panic_or_hang() {
    let mut n = 0;
    for dir in ["fuzz/corpus/readers", "fuzz/crashes"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        let mut files: Vec<_> = entries.map(|e| e.unwrap().path()).collect();
        files.sort();
        for f in files.iter().filter(|f| f.is_file()) {
            if f.file_name().is_some_and(|n| n == "README.md") {
                continue;
            }
            let data = std::fs::read(f).unwrap();
            let t = std::time::Instant::now();
            let r = std::panic::catch_unwind(|| dispatch::one(&data));
            assert!(r.is_ok(), "{} panicked", f.display());
            let s = t.elapsed().as_secs_f64();
            assert!(s < MAX_SECONDS, "{} took {s:.2} s", f.display());
            n += 1;
        }
    }
    assert!(
        n >= FormatKind::ALL.len(),
        "the seed corpus is there ({n} files)"
    );
}

/// Every reader behind the dispatcher has corpus entries, so the replay (and a
/// campaign seeded from the corpus) reaches each one.
#[test]
fn every_reader_has_corpus_entries() {
    let mut seen = [0usize; dispatch::TARGETS];
    for e in std::fs::read_dir("fuzz/corpus/readers").unwrap() {
        let b = std::fs::read(e.unwrap().path()).unwrap();
        if let Some(&s) = b.first() {
            seen[s as usize % dispatch::TARGETS] += 1;
        }
    }
    for (s, &k) in seen.iter().enumerate() {
        assert!(k > 0, "no corpus entry for reader {}", dispatch::name(s));
    }
}

/// Deterministic mutations of every seed file (byte flips, truncations, insertions),
/// a cheap stand-in between coverage-guided runs: [`MUTANTS`] per file.
const MUTANTS: usize = 1000;

#[test]
fn mutants_of_the_corpus_never_panic() {
    let Ok(entries) = std::fs::read_dir("fuzz/corpus/readers") else {
        panic!("fuzz/corpus/readers is missing");
    };
    let mut rng = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    // The seeds only: the entries AFL found are replayed as they are.
    let mut files: Vec<_> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "seed"))
        .collect();
    files.sort();
    for f in files {
        let good = std::fs::read(&f).unwrap();
        for m in 0..MUTANTS {
            let mut b = good.clone();
            for _ in 0..1 + next() % 4 {
                let len = b.len().max(2);
                // Keep the selector byte: mutate the file, not the choice of reader.
                let i = 1 + (next() as usize) % (len - 1);
                match next() % 4 {
                    0 if i < b.len() => b[i] = next() as u8,
                    1 => b.truncate(i.min(b.len())),
                    2 => b.insert(i.min(b.len()), next() as u8),
                    _ if i < b.len() => {
                        b[i] = b"0123456789-+.eE,[]{}():\"n "[(next() % 26) as usize]
                    }
                    _ => {}
                }
            }
            let t = std::time::Instant::now();
            let r = std::panic::catch_unwind(|| dispatch::one(&b));
            assert!(r.is_ok(), "{} mutant {m} panicked", f.display());
            assert!(
                t.elapsed().as_secs_f64() < MAX_SECONDS,
                "{} mutant {m} hung",
                f.display()
            );
        }
    }
}

fn small_set(encoding: &str, cpp: usize, probes: usize) -> ProbeSet {
    let c: Vec<f32> = (0..cpp * probes)
        .map(|i| ((i as f32) * 0.7).sin() * 0.3 + if i % cpp < 3 { 1.0 } else { 0.0 })
        .collect();
    ProbeSet::new(encoding, Convention::canonical(), c, cpp, None).unwrap()
}

#[test]
#[ignore = "writes the seed corpus into fuzz/corpus/readers"]
fn write_seed_corpus() {
    let out = Path::new("fuzz/corpus/readers");
    std::fs::create_dir_all(out).unwrap();
    let tmp = std::env::temp_dir().join(format!("probepack-seeds-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    let one = ProbeData::Set(small_set("sh3", 27, 1));
    let two = ProbeData::Set(small_set("sh3", 27, 2));
    let vol = ProbeData::Volume(
        ProbeVolume::new(
            small_set("sh3", 27, 8),
            [2, 2, 2],
            [0.0; 3],
            [1.0; 3],
            AxisOrder::Xyz,
            vec![true, true, false, true, true, true, true, true],
            Path::new("seed"),
        )
        .unwrap(),
    );
    let seeds: [(FormatKind, &str, &ProbeData); 12] = [
        (FormatKind::UnityJson, "json", &two),
        (FormatKind::UnityShaderConstants, "json", &two),
        (FormatKind::Filament, "txt", &one),
        (FormatKind::ThreeJs, "json", &one),
        (FormatKind::Gltf, "gltf", &two),
        (FormatKind::BabylonEnv, "env", &one),
        (FormatKind::Godot, "tres", &two),
        (FormatKind::NativeJson, "json", &vol),
        (FormatKind::NativeBin, "ppvol", &vol),
        (FormatKind::ExrVolume, "exr", &vol),
        (FormatKind::SourceCube, "txt", &two),
        (FormatKind::UnrealVoxels, "txt", &two),
    ];
    let save = |kind_index: usize, name: &str, bytes: &[u8]| {
        let mut d = vec![kind_index as u8];
        d.extend_from_slice(bytes);
        std::fs::write(out.join(name), d).unwrap();
    };
    let index = |k: FormatKind| FormatKind::ALL.iter().position(|&x| x == k).unwrap();
    for (kind, ext, data) in seeds {
        let p = tmp.join(format!("seed.{ext}"));
        io::write(&p, kind, data, &WriteOptions::default()).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        save(index(kind), &format!("{}.seed", kind.name()), &bytes);
        if ext == "json" {
            // The same file through format detection.
            save(
                FormatKind::ALL.len(),
                &format!("{}-detect.seed", kind.name()),
                &bytes,
            );
        }
        if ext == "env" || ext == "ppvol" || ext == "exr" {
            // Detection by magic, without an extension.
            save(
                dispatch::selector("detect").unwrap(),
                &format!("{}-magic.seed", kind.name()),
                &bytes,
            );
        }
    }
    // The readers without a writer.
    let yaml = {
        let mut s = String::from("%YAML 1.1\nLightProbes:\n  m_BakedCoefficients:\n");
        for k in 0..27 {
            s.push_str(&format!("  - sh[{k:2}]: {}\n", 0.1 * k as f32));
        }
        s
    };
    save(
        index(FormatKind::UnityYaml),
        "unity-yaml.seed",
        yaml.as_bytes(),
    );
    let header =
        std::fs::read("../shared/data/legacy-sh/babylon_environment_env_header.json").unwrap();
    save(index(FormatKind::BabylonJson), "babylon-json.seed", &header);
    let room = std::fs::read("fixtures/room/room.json").unwrap();
    save(index(FormatKind::RawLayout), "raw-layout.seed", &room);
    // Environment maps: a lat-long map and a cube cross, RLE (.hdr) and f32/f16 (.exr).
    let sel = |name: &str| dispatch::selector(name).unwrap();
    let texel = |x: u32, y: u32| {
        [
            0.5 + x as f32 * 0.25,
            1.0 + y as f32,
            0.125 * (x * y) as f32,
        ]
    };
    for (w, h, name) in [(16u32, 8u32, "latlong"), (8, 6, "cross")] {
        let p = tmp.join(format!("{name}.hdr"));
        image::ImageBuffer::<image::Rgb<f32>, Vec<f32>>::from_fn(w, h, |x, y| {
            image::Rgb(texel(x, y))
        })
        .save(&p)
        .unwrap();
        save(
            sel("envmap-hdr"),
            &format!("envmap-hdr-{name}.seed"),
            &std::fs::read(&p).unwrap(),
        );
    }
    let p = tmp.join("f32.exr");
    exr::prelude::write_rgb_file(&p, 8, 4, |x, y| {
        let v = texel(x as u32, y as u32);
        (v[0], v[1], v[2])
    })
    .unwrap();
    save(
        sel("envmap-exr"),
        "envmap-exr-f32.seed",
        &std::fs::read(&p).unwrap(),
    );
    let p = tmp.join("f16.exr");
    exr::prelude::write_rgba_file(&p, 8, 6, |x, y| {
        let v = texel(x as u32, y as u32);
        let f = half::f16::from_f32;
        (f(v[0]), f(v[1]), f(v[2]), f(1.0))
    })
    .unwrap();
    save(
        sel("envmap-exr"),
        "envmap-exr-f16.seed",
        &std::fs::read(&p).unwrap(),
    );
    // A raw dump: SH3 interleaved RGB, 2 probes, tightly packed (dispatch::raw_dump).
    let mut dump = vec![2u8, 0, 2];
    for v in small_set("sh3", 27, 2).coeffs {
        dump.extend_from_slice(&v.to_le_bytes());
    }
    save(sel("raw-dump"), "raw-dump.seed", &dump);
    // The PPVOL header as the streamed conversion reads it.
    let p = tmp.join("stream.ppvol");
    io::write(&p, FormatKind::NativeBin, &vol, &WriteOptions::default()).unwrap();
    save(
        sel("ppvol-stream-header"),
        "ppvol-stream-header.seed",
        &std::fs::read(&p).unwrap(),
    );
    // A packed volume: its DDS, KTX2 and manifest.
    let vol_dir = tmp.join("vol");
    let json = tmp.join("vol.json");
    io::write(
        &json,
        FormatKind::NativeJson,
        &vol,
        &WriteOptions::default(),
    )
    .unwrap();
    for (container, sel) in [
        ("dds", FormatKind::ALL.len() + 2),
        ("ktx2", FormatKind::ALL.len() + 3),
    ] {
        let opts = probepack::pack::pipeline::PackFileOptions {
            container: container.parse().unwrap(),
            directions: 16,
            ..probepack::pack::pipeline::PackFileOptions::new(
                "sh2".parse().unwrap(),
                probepack::pack::Storage::Bc6h,
                probepack::pack::Profile::Fast,
            )
        };
        let d = vol_dir.join(container);
        let (manifest, m) =
            probepack::pack::pipeline::pack_file(&json, &d, "v", &opts, &|_| {}).unwrap();
        let tex = std::fs::read(d.join(m.textures[0].file.as_ref().unwrap())).unwrap();
        let mut b = vec![sel as u8];
        b.extend_from_slice(&tex);
        std::fs::write(out.join(format!("{container}.seed")), b).unwrap();
        if container == "dds" {
            save(
                FormatKind::ALL.len() + 4,
                "manifest.seed",
                &std::fs::read(manifest).unwrap(),
            );
        }
    }
    std::fs::remove_dir_all(&tmp).unwrap();
}

/// AFL's crash: an EXR header promising 67 M texels in 736 bytes allocated 805 MB
/// before reading; now refused at the header, naming the file.
#[test]
fn exr_header_larger_than_its_file_is_refused_before_allocating() {
    let b = std::fs::read("fuzz/crashes/envmap-exr-805mb-header").unwrap();
    let e = probepack::envmap::EnvMap::read_bytes(
        Path::new("fuzz.exr"),
        &b[1..],
        probepack::envmap::NonFinitePolicy::Reject,
    )
    .expect_err("refused")
    .to_string();
    assert!(e.contains("fuzz.exr") && e.contains("header"), "{e}");
}
