//! Our own formats (native JSON/binary, raw layout, EXR volume), the room volume, format
//! detection and bad input.
// Index loops over coefficient/channel indices mirror the formulas being checked.
#![allow(clippy::needless_range_loop)]
// `.err().expect()` on purpose: `expect_err` would print the whole (large) Ok value.
#![allow(clippy::err_expect)]

use probepack::io::{self, FormatKind, Loaded, ProbeData, ReadOptions, WriteOptions};
use probepack::probe::{
    AxisOrder, BasisScale, Convention, Frame, NonFinitePolicy, ProbeSet, ProbeVolume, Signal,
};
use probepack::Error;
use std::path::{Path, PathBuf};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-io-native-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sample_volume(encoding: &str, cpp: usize, conv: Convention) -> ProbeVolume {
    let dims = [3u32, 2, 4];
    let n = 24;
    let coeffs: Vec<f32> = (0..n * cpp)
        .map(|i| ((i as f32) * 0.377).sin() * 3.0 + (i % 7) as f32 * 1e-3)
        .collect();
    let valid: Vec<bool> = (0..n).map(|i| i % 5 != 3).collect();
    let set = ProbeSet::new(encoding, conv, coeffs, cpp, None).unwrap();
    ProbeVolume::new(
        set,
        dims,
        [-1.0, 0.5, 2.0],
        [0.5, 0.25, 1.0],
        AxisOrder::Xyz,
        valid,
        Path::new("<test>"),
    )
    .unwrap()
}

fn odd_convention() -> Convention {
    Convention {
        signal: Signal::Irradiance,
        scale: 0.125,
        cs_phase: false,
        frame: Frame::Z_UP_LEFT,
        basis: BasisScale::Orthonormal,
    }
}

#[test]
fn native_bin_round_trip_is_bit_identical() {
    for (enc, cpp) in [("sh3", 27), ("ad-ycocg", 60), ("sg5", 15)] {
        let vol = sample_volume(enc, cpp, odd_convention());
        let data = ProbeData::Volume(vol.clone());
        let bytes = io::native_bin::encode(&data, false).unwrap();
        let back =
            io::native_bin::read(Path::new("t.ppvol"), &bytes, &ReadOptions::default()).unwrap();
        assert_eq!(back.data, data, "{enc}");
        assert_eq!(back.source, odd_convention());
        // SH data converts to canonical (exactly: back to the same function); others refuse.
        match back.canonical() {
            Ok(ProbeData::Volume(c)) => {
                assert_eq!(enc, "sh3");
                assert_eq!(c.set.convention, Convention::canonical());
                let there = c.from_canonical_sh(&odd_convention()).unwrap();
                for (a, b) in there.set.coeffs.iter().zip(&vol.set.coeffs) {
                    assert!((a - b).abs() < 1e-5 * (1.0 + b.abs()), "{a} {b}");
                }
            }
            Ok(_) => panic!("not a volume"),
            Err(e) => assert_ne!(enc, "sh3", "{e}"),
        }
    }
    // A probe set with positions.
    let set = ProbeSet::new(
        "sh2",
        Convention::canonical(),
        (0..24).map(|i| i as f32 * 0.5).collect(),
        12,
        Some(vec![[1.0, 2.0, 3.0], [-4.0, 5.5, 6.25]]),
    )
    .unwrap();
    let data = ProbeData::Set(set);
    let bytes = io::native_bin::encode(&data, false).unwrap();
    let back = io::native_bin::read(Path::new("t"), &bytes, &ReadOptions::default()).unwrap();
    assert_eq!(back.data, data);
}

#[test]
fn native_bin_f16_payload() {
    let vol = sample_volume("sh3", 27, Convention::canonical());
    let data = ProbeData::Volume(vol.clone());
    let bytes = io::native_bin::encode(&data, true).unwrap();
    let f32_bytes = io::native_bin::encode(&data, false).unwrap();
    // Payload halves: 24 probes × 27 values × 2 bytes saved.
    assert_eq!(f32_bytes.len() - bytes.len(), 24 * 27 * 2);
    let back = io::native_bin::read(Path::new("t"), &bytes, &ReadOptions::default()).unwrap();
    let ProbeData::Volume(b) = back.data else {
        panic!("not a volume")
    };
    for (a, x) in b.set.coeffs.iter().zip(&vol.set.coeffs) {
        // Exactly the f16 rounding of the original value (half's own conversion).
        assert_eq!(*a, half::f16::from_f32(*x).to_f32());
    }
    assert_eq!(b.valid, vol.valid);
    // Out of f16 range: refused, not written as inf.
    let mut big = vol.clone();
    big.set.coeffs[5] = 1e6;
    assert!(io::native_bin::encode(&ProbeData::Volume(big), true).is_err());
}

#[test]
fn native_bin_every_truncation_fails_cleanly() {
    let vol = sample_volume("sh3", 27, Convention::canonical());
    let bytes = io::native_bin::encode(&ProbeData::Volume(vol), false).unwrap();
    for len in 0..bytes.len() {
        let r = io::native_bin::read(
            Path::new("cut.ppvol"),
            &bytes[..len],
            &ReadOptions::default(),
        );
        let e = r.err().expect("truncated file accepted");
        let s = e.to_string();
        assert!(s.contains("cut.ppvol"), "{len}: {s}");
        assert!(s.contains("byte"), "{len}: {s}");
    }
    // One byte too many is damage too.
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(io::native_bin::read(Path::new("x"), &longer, &ReadOptions::default()).is_err());
}

fn patch_u32(b: &mut [u8], at: usize, v: u32) {
    b[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

#[test]
fn native_bin_bad_headers() {
    let vol = sample_volume("sh3", 27, Convention::canonical());
    let good = io::native_bin::encode(&ProbeData::Volume(vol), false).unwrap();
    let opts = ReadOptions::default();
    let p = Path::new("bad.ppvol");
    // Absurd dims (2^20 each): rejected by size checks, naming what was expected.
    let mut b = good.clone();
    for i in 0..3 {
        patch_u32(&mut b, 20 + 4 * i, 1 << 20);
    }
    let e = io::native_bin::read(p, &b, &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("bad.ppvol") && e.contains("dims"), "{e}");
    // Absurd probe count matching absurd dims: caught by the file-length check.
    b[108..116].copy_from_slice(&(1u64 << 60).to_le_bytes());
    let e = io::native_bin::read(p, &b, &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("bytes"), "{e}");
    // Wrong version, magic, flag byte, coeffs per probe.
    let mut b = good.clone();
    patch_u32(&mut b, 8, 2);
    assert!(io::native_bin::read(p, &b, &opts)
        .err()
        .expect("accepted bad input")
        .to_string()
        .contains("version"));
    let mut b = good.clone();
    b[0] = b'Q';
    assert!(io::native_bin::read(p, &b, &opts).is_err());
    let mut b = good.clone();
    b[98] = 7;
    let e = io::native_bin::read(p, &b, &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("signal"), "{e}");
    let mut b = good.clone();
    patch_u32(&mut b, 104, 26);
    assert!(io::native_bin::read(p, &b, &opts).is_err());
    // A NaN in the payload: rejected with its probe and coefficient, or zeroed.
    let mut b = good.clone();
    let at = 128 + 3 + (2 * 27 + 4) * 4;
    b[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = io::native_bin::read(p, &b, &opts)
        .err()
        .expect("accepted bad input");
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    assert!(e.to_string().contains("probe 2, coefficient 4"), "{e}");
    let zero = ReadOptions {
        non_finite: NonFinitePolicy::Zero,
        ..ReadOptions::default()
    };
    let l = io::native_bin::read(p, &b, &zero).unwrap();
    assert_eq!(l.replaced_non_finite, 1);
    assert_eq!(l.data.set().coeffs[2 * 27 + 4], 0.0);
}

#[test]
fn native_json_round_trip_and_rejections() {
    for data in [
        ProbeData::Volume(sample_volume("sh3", 27, odd_convention())),
        ProbeData::Set(
            ProbeSet::new(
                "ambient-cube",
                Convention::canonical(),
                (0..36).map(|i| i as f32 / 7.0).collect(),
                18,
                Some(vec![[0.1, 0.2, 0.3], [1e-8, -2.5, 3e7]]),
            )
            .unwrap(),
        ),
    ] {
        let text = io::native_json::encode(&data).unwrap();
        let back = io::native_json::read(
            Path::new("a.json"),
            text.as_bytes(),
            &ReadOptions::default(),
        )
        .unwrap();
        assert_eq!(back.data, data);
    }
    let text = io::native_json::encode(&ProbeData::Volume(sample_volume(
        "sh3",
        27,
        Convention::canonical(),
    )))
    .unwrap();
    let p = Path::new("n.json");
    let opts = ReadOptions::default();
    // Unknown keys, at the top and inside the convention, are named.
    let bad = text.replacen("\"encoding\"", "\"colour\": 1, \"encoding\"", 1);
    let e = io::native_json::read(p, bad.as_bytes(), &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("colour") && e.contains("n.json"), "{e}");
    let bad = text.replacen("\"cs_phase\"", "\"gamma\": 2.2, \"cs_phase\"", 1);
    let e = io::native_json::read(p, bad.as_bytes(), &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("gamma"), "{e}");
    // Dims not matching the payload.
    let bad = text.replacen("\"dims\": [\n      3,", "\"dims\": [\n      5,", 1);
    assert_ne!(bad, text);
    let e = io::native_json::read(p, bad.as_bytes(), &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("dims"), "{e}");
    // A number that overflows f32 is a non-finite value.
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut v2 = v.clone();
    v2["probes"][1][2] = serde_json::json!(1e39);
    let e = io::native_json::read(p, v2.to_string().as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    assert!(e.to_string().contains("probe 1, coefficient 2"), "{e}");
    // Wrong count in one probe.
    let mut v3 = v.clone();
    v3["probes"][4].as_array_mut().unwrap().pop();
    let e = io::native_json::read(p, v3.to_string().as_bytes(), &opts)
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("probes[4]"), "{e}");
    // Truncated text.
    for cut in [0, 1, text.len() / 2, text.len() - 1] {
        assert!(io::native_json::read(p, &text.as_bytes()[..cut], &opts).is_err());
    }
}

fn load_room() -> Loaded {
    io::read(
        &fixtures().join("room/room.json"),
        None,
        &ReadOptions::default(),
    )
    .unwrap()
}

#[test]
fn room_volume_loads() {
    let l = load_room();
    let ProbeData::Volume(v) = &l.data else {
        panic!("room is a volume")
    };
    assert_eq!(v.probe_count(), 3240);
    assert_eq!(v.valid_count(), 2016);
    assert_eq!(v.dims, [18, 10, 18]);
    assert_eq!(v.spacing, [0.5; 3]);
    assert_eq!(v.origin, [-0.25; 3]);
    assert_eq!(v.set.encoding.name(), "sh3");
    assert_eq!(l.source, Convention::canonical());
    // Invalid probes are all zero; valid ones are not.
    for (i, ok) in v.valid.iter().enumerate() {
        let p = v.set.probe(i);
        if *ok {
            assert!(p.iter().any(|x| *x != 0.0), "valid probe {i} all zero");
        } else {
            assert!(p.iter().all(|x| *x == 0.0), "invalid probe {i} not zero");
        }
    }
    // Canonical already: the values are the file's f32, in file order.
    let raw = std::fs::read(fixtures().join("room/room_sh3.f32")).unwrap();
    for i in [0usize, 1234, 3240 * 27 - 1] {
        let f = f32::from_le_bytes(raw[4 * i..4 * i + 4].try_into().unwrap());
        assert_eq!(v.set.coeffs[i], f);
    }
}

#[test]
fn raw_layout_round_trip_and_dims_mismatch() {
    let l = load_room();
    let ProbeData::Volume(v) = &l.data else {
        panic!()
    };
    let d = tmp("raw");
    let p = d.join("copy.json");
    io::write(&p, FormatKind::RawLayout, &l.data, &WriteOptions::default()).unwrap();
    let back = io::read(&p, None, &ReadOptions::default()).unwrap();
    assert_eq!(&back.data, &l.data);
    // A stated valid count that the validity file contradicts.
    let text0 = std::fs::read_to_string(&p).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&text0).unwrap();
    j["valid_probes"] = serde_json::json!(2015);
    std::fs::write(&p, j.to_string()).unwrap();
    let e = io::read(&p, None, &ReadOptions::default())
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("valid_probes") && e.contains("2016"), "{e}");
    std::fs::write(&p, &text0).unwrap();
    // dims that do not match the payload: named.
    let text = std::fs::read_to_string(&p).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
    j["dims"] = serde_json::json!([18, 10, 17]);
    std::fs::write(&p, j.to_string()).unwrap();
    let e = io::read(&p, None, &ReadOptions::default())
        .err()
        .expect("accepted bad input")
        .to_string();
    assert!(e.contains("bytes"), "{e}");
    // A planar BGR layout decodes to the same interleaved RGB values.
    let n = 4;
    let mut planar = Vec::new();
    for pr in 0..n {
        for ch in [2usize, 1, 0] {
            for k in 0..9 {
                planar.extend_from_slice(&v.set.coeffs[(pr + 100) * 27 + 3 * k + ch].to_le_bytes());
            }
        }
    }
    let layout = io::raw::RawLayout {
        count: io::raw::RawCount::Probes(n),
        stride_floats: 0,
        offset_bytes: 0,
        channel_order: io::raw::ChannelOrder::Bgr,
        coeff_order: io::raw::CoeffOrder::Planar,
        sh_order: 3,
        convention: Convention::canonical(),
    };
    let (s, _) =
        io::raw::decode(Path::new("p"), &planar, &layout, &ReadOptions::default()).unwrap();
    assert_eq!(s.coeffs[..], v.set.coeffs[100 * 27..104 * 27]);
    assert!(io::raw::decode(
        Path::new("p"),
        &planar[..planar.len() - 4],
        &layout,
        &ReadOptions::default()
    )
    .is_err());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn exr_volume_round_trip() {
    let l = load_room();
    let ProbeData::Volume(v) = &l.data else {
        panic!()
    };
    let bytes = io::exr_volume::encode(v).unwrap();
    let p = Path::new("room.exr");
    assert_eq!(io::detect(p, &bytes), Some(FormatKind::ExrVolume));
    let back = io::exr_volume::read(p, &bytes, &ReadOptions::default()).unwrap();
    assert_eq!(&back.data, &l.data);
    // A z-fastest volume in an odd convention with a non-RGB channel count.
    let mut w = sample_volume("sh2", 12, odd_convention());
    w.axis_order = AxisOrder::Zyx;
    let bytes = io::exr_volume::encode(&w).unwrap();
    let back = io::exr_volume::read(p, &bytes, &ReadOptions::default()).unwrap();
    assert_eq!(back.data, ProbeData::Volume(w));
    // The documented tiling, checked with the exr crate directly: probe (x, y, z) is
    // column x + z·nx, row y; coefficient 4 (c01.G) of the room.
    let bytes_room = io::exr_volume::encode(v).unwrap();
    use exr::prelude::{ReadChannels, ReadLayers};
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(&bytes_room))
        .unwrap();
    let ch = image
        .layer_data
        .channel_data
        .list
        .iter()
        .find(|c| c.name.to_string() == "c01.G")
        .unwrap();
    let samples: Vec<f32> = ch.sample_data.values_as_f32().collect();
    let (nx, ny, nz) = (18usize, 10usize, 18usize);
    assert_eq!(samples.len(), nx * nz * ny);
    for (x, y, z) in [(0, 0, 0), (17, 9, 17), (5, 3, 11), (9, 4, 2)] {
        let i = x + nx * (y + ny * z);
        assert_eq!(samples[y * nx * nz + x + z * nx], v.set.coeffs[i * 27 + 4]);
    }
    // Damaged metadata (same length, so the EXR stays well-formed): caught by name.
    let patch = |from: &str, to: &str| -> String {
        let mut b = bytes_room.clone();
        let at = b
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .expect("metadata text present");
        b[at..at + from.len()].copy_from_slice(to.as_bytes());
        match io::exr_volume::read(p, &b, &ReadOptions::default()) {
            Ok(_) => panic!("accepted damaged metadata {to}"),
            Err(e) => e.to_string(),
        }
    };
    let e = patch("\"coeffs_per_probe\":27", "\"coeffs_per_probe\":99");
    assert!(e.contains("coeffs_per_probe"), "{e}");
    let e = patch("\"dims\":[18,10,18]", "\"dims\":[18,10,19]");
    assert!(e.contains("image size"), "{e}");
    for cut in [0usize, 10, 100, bytes.len() / 2] {
        assert!(io::exr_volume::read(p, &bytes[..cut], &ReadOptions::default()).is_err());
    }
}

#[test]
fn detection() {
    let f = fixtures();
    let det = |p: &Path| io::detect(p, &std::fs::read(p).unwrap());
    assert_eq!(det(&f.join("room/room.json")), Some(FormatKind::RawLayout));
    assert_eq!(
        det(&f.join("legacy-sh/venetian_crossroads_2k_sh.txt")),
        Some(FormatKind::Filament)
    );
    assert_eq!(
        det(&f.join("legacy-sh/babylon_environment_env_header.json")),
        Some(FormatKind::BabylonJson)
    );
    let j = |s: &str| io::detect(Path::new("x.json"), s.as_bytes());
    assert_eq!(
        j(r#"{"sh": [], "intensity": 1}"#),
        Some(FormatKind::ThreeJs)
    );
    assert_eq!(
        j(r#"{"object": {"type": "LightProbe", "sh": []}}"#),
        Some(FormatKind::ThreeJs)
    );
    assert_eq!(j(r#"{"encoding": "sh3"}"#), Some(FormatKind::NativeJson));
    assert_eq!(j("[1, 2, 3]"), Some(FormatKind::UnityJson));
    assert_eq!(
        j(r#"{"unity_SHAr": [0,0,0,0]}"#),
        Some(FormatKind::UnityShaderConstants)
    );
    // Ambiguous or unknown: None.
    assert_eq!(j(r#"{"encoding": "sh3", "payload": {}}"#), None);
    assert_eq!(j(r#"{"hello": 1}"#), None);
    assert_eq!(j("not json"), None);
    assert_eq!(io::detect(Path::new("x.bin"), b"abc"), None);
    let vol = sample_volume("sh3", 27, Convention::canonical());
    let b = io::native_bin::encode(&ProbeData::Volume(vol), false).unwrap();
    assert_eq!(
        io::detect(Path::new("any.name"), &b),
        Some(FormatKind::NativeBin)
    );
    assert_eq!(
        io::detect(Path::new("a.env"), &io::BABYLON_MAGIC),
        Some(FormatKind::BabylonEnv)
    );
    assert_eq!(
        io::detect(Path::new("a.gltf"), b"{}"),
        Some(FormatKind::Gltf)
    );
    assert_eq!(
        io::detect(Path::new("a.tres"), b""),
        Some(FormatKind::Godot)
    );
    assert_eq!(
        io::detect(Path::new("a.asset"), b""),
        Some(FormatKind::UnityYaml)
    );
    for k in FormatKind::ALL {
        assert_eq!(FormatKind::from_name(k.name()).unwrap(), k);
    }
    assert!(FormatKind::from_name("nope").is_err());
}

#[test]
fn writing_into_a_missing_directory_leaves_nothing() {
    let d = tmp("missing");
    let target = d.join("no/such/dir/out.ppvol");
    let data = ProbeData::Volume(sample_volume("sh3", 27, Convention::canonical()));
    for kind in [
        FormatKind::NativeBin,
        FormatKind::NativeJson,
        FormatKind::ExrVolume,
        FormatKind::RawLayout,
    ] {
        assert!(io::write(&target, kind, &data, &WriteOptions::default()).is_err());
    }
    let entries: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert!(entries.is_empty(), "{entries:?}");
    std::fs::remove_dir_all(&d).unwrap();
}
