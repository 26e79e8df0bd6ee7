//! Damaged input never panics: every reader gets deterministic random mutations
//! (byte flips, truncations, insertions) of a valid file and must return Ok or Err.

use probepack::io::{self, FormatKind, ProbeData, ReadOptions};
use probepack::probe::{AxisOrder, Convention, ProbeSet, ProbeVolume};
use std::path::Path;

/// Deterministic xorshift generator (no external state).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
    let mut b = good.to_vec();
    let edits = 1 + rng.below(4);
    for _ in 0..edits {
        match rng.below(5) {
            0 if !b.is_empty() => {
                let i = rng.below(b.len());
                b[i] = rng.next() as u8;
            }
            1 if !b.is_empty() => {
                let i = rng.below(b.len());
                b.truncate(i);
            }
            2 => {
                let i = rng.below(b.len() + 1);
                b.insert(i, rng.next() as u8);
            }
            3 if !b.is_empty() => {
                // Printable damage for text formats: digits, signs, brackets.
                let i = rng.below(b.len());
                b[i] = b"0123456789-+.eE,[]{}():\"n "[rng.below(26)];
            }
            _ if !b.is_empty() => {
                let i = rng.below(b.len());
                b.remove(i);
            }
            _ => {}
        }
    }
    b
}

fn sample_set() -> ProbeSet {
    let l: Vec<f32> = (0..54)
        .map(|i| ((i as f32) * 0.7).sin() + if i % 27 < 3 { 2.0 } else { 0.0 })
        .collect();
    ProbeSet::new("sh3", Convention::canonical(), l, 27, None).unwrap()
}

fn one_probe() -> ProbeSet {
    let mut s = sample_set();
    s.coeffs.truncate(27);
    s
}

fn sample_volume() -> ProbeVolume {
    let dims = [2u32, 3, 2];
    let coeffs: Vec<f32> = (0..12 * 27).map(|i| ((i as f32) * 0.3).cos()).collect();
    let set = ProbeSet::new("sh3", Convention::canonical(), coeffs, 27, None).unwrap();
    ProbeVolume::new(
        set,
        dims,
        [0.0; 3],
        [1.0; 3],
        AxisOrder::Xyz,
        vec![true; 12],
        Path::new("v"),
    )
    .unwrap()
}

fn check(kind: FormatKind, good: Vec<u8>, rounds: usize, seed: u64) {
    let opts = ReadOptions::default();
    let p = Path::new("fuzz.input");
    let read = |b: &[u8]| -> bool {
        let r = match kind {
            FormatKind::UnityJson => io::unity::read_json(p, b, &opts),
            FormatKind::UnityYaml => io::unity::read_yaml(p, b, &opts),
            FormatKind::UnityShaderConstants => io::unity::read_shader_constants(p, b, &opts),
            FormatKind::Filament => io::filament::read(p, b, &opts),
            FormatKind::ThreeJs => io::threejs::read(p, b, &opts),
            FormatKind::Gltf => io::gltf::read(p, b, &opts),
            FormatKind::BabylonEnv => io::babylon::read_env(p, b, &opts),
            FormatKind::BabylonJson => io::babylon::read_json(p, b, &opts),
            FormatKind::Godot => io::godot::read(p, b, &opts),
            FormatKind::NativeJson => io::native_json::read(p, b, &opts),
            FormatKind::NativeBin => io::native_bin::read(p, b, &opts),
            FormatKind::RawLayout => io::raw::parse_layout(p, b).map(|_| unreachable_ok()),
            FormatKind::ExrVolume => io::exr_volume::read(p, b, &opts),
            FormatKind::SourceCube => io::source::read(p, b, &opts),
            FormatKind::UnrealVoxels => io::unreal::read(p, b, &opts),
        };
        r.is_ok()
    };
    assert!(read(&good), "{kind:?}: the unmutated file must read");
    let mut rng = Rng(seed);
    let mut rejected = 0;
    for _ in 0..rounds {
        let b = mutate(&mut rng, &good);
        if !read(&b) {
            rejected += 1;
        }
        let _ = io::detect(p, &b);
    }
    // Damage is noticed at least some of the time (a reader accepting everything
    // would not be checking).
    assert!(
        rejected > rounds / 10,
        "{kind:?}: only {rejected} of {rounds} rejected"
    );
    eprintln!("{kind:?}: {rejected}/{rounds} mutations rejected");
}

/// A placeholder value for `parse_layout`, which returns the layout, not probes.
fn unreachable_ok() -> io::Loaded {
    io::Loaded {
        data: ProbeData::Set(one_probe()),
        source: Convention::canonical(),
        replaced_non_finite: 0,
    }
}

#[test]
fn damaged_files_never_panic() {
    let set = sample_set();
    let p = Path::new("x");
    let tmp = |s: String| s.into_bytes();
    let u = io::unity::to_unity(p, &set).unwrap();
    let mut yaml = String::from("LightProbes:\n  m_BakedCoefficients:\n");
    for pr in &u {
        for (i, v) in pr.iter().enumerate() {
            yaml.push_str(&format!(
                "{}sh[{i:2}]: {v:?}\n",
                if i == 0 { "  - " } else { "    " }
            ));
        }
    }
    let unity_json =
        serde_json::to_string(&u.iter().map(|a| a.to_vec()).collect::<Vec<_>>()).unwrap();
    let d = std::env::temp_dir().join(format!("probepack-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let cpath = d.join("c.json");
    io::unity::write_shader_constants(&cpath, &set).unwrap();
    let constants = std::fs::read(&cpath).unwrap();
    std::fs::remove_dir_all(&d).unwrap();
    let room = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/room/room.json"))
        .unwrap();
    let babylon = std::fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fixtures/legacy-sh/babylon_environment_env_header.json"),
    )
    .unwrap();
    let vol = ProbeData::Volume(sample_volume());
    let cases: Vec<(FormatKind, Vec<u8>, usize)> = vec![
        (FormatKind::UnityJson, tmp(unity_json), 1500),
        (FormatKind::UnityYaml, tmp(yaml), 1500),
        (FormatKind::UnityShaderConstants, constants, 1500),
        (
            FormatKind::Filament,
            tmp(io::filament::encode(p, &one_probe(), true).unwrap()),
            1500,
        ),
        (
            FormatKind::ThreeJs,
            tmp(io::threejs::encode(p, &one_probe()).unwrap()),
            1500,
        ),
        (
            FormatKind::Gltf,
            tmp(io::gltf::encode(p, &set).unwrap()),
            1500,
        ),
        (
            FormatKind::BabylonEnv,
            io::babylon::encode_env(p, &one_probe()).unwrap(),
            1500,
        ),
        (FormatKind::BabylonJson, babylon, 1500),
        (
            FormatKind::Godot,
            tmp(io::godot::encode(p, &set).unwrap()),
            1500,
        ),
        (
            FormatKind::NativeJson,
            tmp(io::native_json::encode(&vol).unwrap()),
            1500,
        ),
        (
            FormatKind::NativeBin,
            io::native_bin::encode(&vol, false).unwrap(),
            3000,
        ),
        (FormatKind::RawLayout, room, 1500),
        (
            FormatKind::ExrVolume,
            io::exr_volume::encode(&sample_volume()).unwrap(),
            400,
        ),
        (
            FormatKind::SourceCube,
            io::source::encode(p, &set).unwrap(),
            1000,
        ),
        (
            FormatKind::UnrealVoxels,
            io::unreal::encode(p, &set, false).unwrap(),
            1000,
        ),
    ];
    for (i, (kind, good, rounds)) in cases.into_iter().enumerate() {
        check(kind, good, rounds, 0x9E37_79B9_7F4A_7C15 ^ (i as u64 + 1));
    }
}
