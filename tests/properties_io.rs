//! Property: a round trip through every probe file format we write preserves the values
//! within that format's precision.

use probepack::io::{self, FormatKind, ProbeData};
use probepack::probe::{AxisOrder, Convention, ProbeSet, ProbeVolume};
use proptest::prelude::*;
use std::path::Path;

/// f32 storage after a few exact-in-f64 convention conversions (pre-scaling, CS signs,
/// mirror rotation): a few f32 ulps of the largest coefficient.
const F32_REL: f32 = 2e-6;
/// binary16: half an ulp is 2^-11 relative.
const F16_REL: f32 = 4.9e-4;

fn tmpdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-propio-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn check(kind: FormatKind, ext: &str, data: &ProbeData, half: bool, rel: f32, case: u64) {
    let p = tmpdir().join(format!("case{case}-{}.{ext}", kind.name()));
    let w = io::WriteOptions {
        half,
        ..Default::default()
    };
    io::write(&p, kind, data, &w).unwrap();
    let back = io::read(&p, Some(kind), &Default::default()).unwrap();
    let a = &data.set().coeffs;
    let b = &back.data.set().coeffs;
    assert_eq!(a.len(), b.len(), "{}", kind.name());
    let scale = a.iter().fold(0.0f32, |m, x| m.max(x.abs())).max(1e-30);
    for (x, y) in a.iter().zip(b) {
        assert!((x - y).abs() <= rel * scale, "{}: {x} vs {y}", kind.name());
    }
    std::fs::remove_file(&p).unwrap();
}

fn sh3(coeffs: Vec<f32>) -> ProbeData {
    ProbeData::Set(ProbeSet::new("sh3", Convention::canonical(), coeffs, 27, None).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn engine_and_native_formats_round_trip(
        dc in 0.1f32..100.0,
        rest in proptest::collection::vec(-1.0f32..1.0, 24),
        case in any::<u64>(),
    ) {
        // One SH3 probe: positive DC, the rest up to the DC's size.
        let mut c = vec![dc, dc * 0.9, dc * 1.1];
        c.extend(rest.iter().map(|r| r * dc));
        let data = sh3(c);
        for (kind, ext) in [
            (FormatKind::NativeJson, "json"),
            (FormatKind::NativeBin, "ppvol"),
            (FormatKind::UnityJson, "json"),
            (FormatKind::Filament, "txt"),
            (FormatKind::ThreeJs, "json"),
            (FormatKind::Gltf, "gltf"),
            (FormatKind::BabylonEnv, "env"),
            (FormatKind::Godot, "tres"),
        ] {
            check(kind, ext, &data, false, F32_REL, case);
        }
        check(FormatKind::NativeBin, "ppvol", &data, true, F16_REL, case);
    }

    #[test]
    fn volume_formats_round_trip(
        vals in proptest::collection::vec(-50.0f32..50.0, 2 * 3 * 2 * 27),
        case in any::<u64>(),
    ) {
        let set = ProbeSet::new("sh3", Convention::canonical(), vals, 27, None).unwrap();
        let vol = ProbeVolume::new(set, [2, 3, 2], [0.0; 3], [1.0; 3], AxisOrder::Xyz, vec![true; 12], Path::new("<test>")).unwrap();
        let data = ProbeData::Volume(vol);
        // EXR and our binary store f32 exactly.
        for (kind, ext) in [(FormatKind::ExrVolume, "exr"), (FormatKind::NativeBin, "ppvol"), (FormatKind::NativeJson, "json")] {
            check(kind, ext, &data, false, 0.0, case);
        }
    }
}
