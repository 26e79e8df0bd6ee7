//! Engine formats checked against each engine's own documented formulas (ShadeSH9,
//! three.js `getIrradianceAt`, Babylon `FromHarmonics`, the definitions of the spec),
//! on real files where we have them, plus write → read identity and bad input.
// Index loops over coefficient/channel indices mirror the formulas being checked.
#![allow(clippy::needless_range_loop)]
// `.err().expect()` on purpose: `expect_err` would print the whole (large) Ok value.
#![allow(clippy::err_expect)]

use probepack::io::{self, ProbeData, ReadOptions};
use probepack::probe::{Convention, NonFinitePolicy, ProbeSet};
use probepack::sh;
use probepack::Error;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// f32 storage of O(1) values through a few f64 conversions.
const F32_TOL: f64 = 2e-6;
/// Engine formulas quoted with 6 significant digits (0.886227, 1.02333, ...).
const SIX_DIGIT_TOL: f64 = 2e-5;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures")
}

fn sample_l(seed: f64) -> Vec<f32> {
    (0..27)
        .map(|i| {
            let base = if i < 3 { 1.5 + 0.2 * i as f64 } else { 0.0 };
            (base + 0.6 * (i as f64 * 0.91 + seed).sin()) as f32
        })
        .collect()
}

fn canonical(l: Vec<f32>) -> ProbeSet {
    ProbeSet::new("sh3", Convention::canonical(), l, 27, None).unwrap()
}

fn dirs() -> Vec<[f64; 3]> {
    let mut v: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for i in 0..30 {
        let t = i as f64 * 0.73 + 0.05;
        let z = (t * 1.9).cos() * 0.97;
        let r = (1.0 - z * z).sqrt();
        v.push([r * (t * 2.7).cos(), r * (t * 2.7).sin(), z]);
    }
    v
}

/// Irradiance E(d) = Σ Â_l L_k Y_k(d) of canonical coefficients (rgb interleaved).
fn irradiance(l: &[f32], d: [f64; 3], ch: usize) -> f64 {
    let mut y = [0.0; 9];
    sh::eval(3, d, &mut y);
    (0..9)
        .map(|k| sh::irradiance_factor(sh::band_of(k).0) * l[3 * k + ch] as f64 * y[k])
        .sum()
}

fn radiance(l: &[f32], d: [f64; 3], ch: usize) -> f64 {
    let mut y = [0.0; 9];
    sh::eval(3, d, &mut y);
    (0..9).map(|k| l[3 * k + ch] as f64 * y[k]).sum()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} vs {b}");
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-io-eng-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

// ---------------------------------------------------------------- Unity

#[test]
fn unity_shadesh9_reproduces_irradiance() {
    let l = sample_l(0.3);
    let set = canonical(l.clone());
    let cs = io::unity::shader_constants(Path::new("u"), &set).unwrap();
    assert_eq!(cs.len(), 1);
    let c = cs[0];
    assert_eq!(c.shc[3], 1.0);
    for n in dirs() {
        // ShadeSH9 (UnityCG.cginc): SHEvalLinearL0L1 + SHEvalLinearL2, n in Unity's
        // (left-handed) world frame.
        let [x, y, z] = n;
        let vb = [x * y, y * z, z * z, z * x];
        for ch in 0..3 {
            let a = c.sha[ch].map(|v| v as f64);
            let b = c.shb[ch].map(|v| v as f64);
            let shade = a[0] * x
                + a[1] * y
                + a[2] * z
                + a[3]
                + b[0] * vb[0]
                + b[1] * vb[1]
                + b[2] * vb[2]
                + b[3] * vb[3]
                + c.shc[ch] as f64 * (x * x - y * y);
            // Unity's frame is the canonical one mirrored in x.
            let want = irradiance(&l, [-x, y, z], ch) / PI;
            close(shade, want, F32_TOL, "ShadeSH9");
        }
    }
}

#[test]
fn unity_json_yaml_and_constants_round_trip() {
    let mut l = sample_l(1.1);
    l.extend(sample_l(2.2));
    let set = canonical(l.clone());
    let d = tmp("unity");
    let opts = ReadOptions::default();
    let p = d.join("probes.json");
    io::unity::write_json(&p, &set).unwrap();
    let back = io::read(&p, None, &opts).unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "unity json");
    }
    assert_eq!(back.source, io::unity::convention());
    let p = d.join("constants.json");
    io::unity::write_shader_constants(&p, &set).unwrap();
    let back = io::read(&p, None, &opts).unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "unity constants");
    }
    // YAML: a LightProbes asset with two probes' m_BakedCoefficients.
    let u = io::unity::to_unity(Path::new("u"), &set).unwrap();
    let mut yaml = String::from(
        "%YAML 1.1\n--- !u!258 &25800000\nLightProbes:\n  m_Name: probes\n  m_BakedCoefficients:\n",
    );
    for p in &u {
        for (i, v) in p.iter().enumerate() {
            let lead = if i == 0 { "  - " } else { "    " };
            yaml.push_str(&format!("{lead}sh[{i:2}]: {v:?}\n"));
        }
    }
    yaml.push_str("  m_BakedLightOcclusion: []\n");
    // With positions (Unity's left-handed frame: canonical x is negated).
    let with_pos = yaml.replacen(
        "  m_BakedCoefficients:\n",
        "  m_Data:\n    m_Positions:\n    - {x: 1.5, y: 2, z: -3}\n    - {x: -0.25, y: 0, z: 4}\n    m_NonTetrahedralizedProbeSetIndexMap: {}\n  m_BakedCoefficients:\n",
        1,
    );
    let back = io::unity::read_yaml(Path::new("p.asset"), with_pos.as_bytes(), &opts).unwrap();
    assert_eq!(
        back.data.set().positions.as_ref().unwrap(),
        &vec![[-1.5, 2.0, -3.0], [0.25, 0.0, 4.0]]
    );
    let three = with_pos.replacen(
        "    - {x: -0.25",
        "    - {x: 9, y: 9, z: 9}\n    - {x: -0.25",
        1,
    );
    let e = io::unity::read_yaml(Path::new("p.asset"), three.as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("m_Positions"), "{e}");
    let back = io::unity::read_yaml(Path::new("a.asset"), yaml.as_bytes(), &opts).unwrap();
    assert_eq!(back.data.set().probe_count(), 2);
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "unity yaml");
    }
    // Planar layout: Unity's sh[9] is the green L00, sh[1] red L1-1 (pre-scaled).
    let kc = probepack::probe::polynomial_constants();
    close(u[0][9] as f64, l[1] as f64 * kc[0], F32_TOL, "green L00");
    // u_k = L_k Â_l K_k / π after the x mirror (which negates k = 3, keeps k = 1).
    close(
        u[0][1] as f64,
        l[3] as f64 * kc[1] * (2.0 / 3.0),
        F32_TOL,
        "red u1",
    );
    close(
        u[0][3] as f64,
        -(l[9] as f64) * kc[3] * (2.0 / 3.0),
        F32_TOL,
        "red u3",
    );
    // Bad input.
    let e = io::unity::read_json(Path::new("b.json"), b"[1, 2, 3]", &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("27"), "{e}");
    let cut = yaml.replacen("    sh[13]", "    sh[14]", 1);
    let e = io::unity::read_yaml(Path::new("b.asset"), cut.as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("line"), "{e}");
    let nan = yaml.replacen(&format!("sh[ 5]: {:?}", u[0][5]), "sh[ 5]: .nan", 1);
    assert_ne!(nan, yaml);
    let e = io::unity::read_yaml(Path::new("n.asset"), nan.as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let zero = ReadOptions {
        non_finite: NonFinitePolicy::Zero,
        ..opts
    };
    let l2 = io::unity::read_yaml(Path::new("n.asset"), nan.as_bytes(), &zero).unwrap();
    assert_eq!(l2.replaced_non_finite, 1);
    let e = io::unity::read_shader_constants(
        Path::new("c.json"),
        br#"{"unity_SHAr":[0,0,0,0],"unity_SHAg":[0,0,0,0],"unity_SHAb":[0,0,0,0],"unity_SHBr":[0,0,0,0],"unity_SHBg":[0,0,0,0],"unity_SHBb":[0,0,0,0],"unity_SHC":[0,0,0,1],"unity_SHD":[1]}"#,
        &opts,
    )
    .err().expect("accepted bad input");
    assert!(e.to_string().contains("unity_SHD"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

// ---------------------------------------------------------------- Filament

/// Independent parse of a cmgen sh.txt: the first three numbers of each line.
fn parse_sh_txt(text: &str) -> Vec<[f64; 3]> {
    text.lines()
        .filter(|l| l.trim_start().starts_with('('))
        .map(|l| {
            let inner = &l[l.find('(').unwrap() + 1..l.find(')').unwrap()];
            let v: Vec<f64> = inner
                .split(',')
                .map(|s| s.trim().parse().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

fn p_basis(d: [f64; 3]) -> [f64; 9] {
    let [x, y, z] = d;
    [
        1.0,
        y,
        z,
        x,
        x * y,
        y * z,
        3.0 * z * z - 1.0,
        x * z,
        x * x - y * y,
    ]
}

#[test]
fn filament_real_files_match_direct_evaluation() {
    for name in [
        "venetian_crossroads_2k_sh.txt",
        "flower_road_no_sun_2k_sh.txt",
    ] {
        let path = fixtures().join("legacy-sh").join(name);
        let text = std::fs::read_to_string(&path).unwrap();
        let u = parse_sh_txt(&text);
        assert_eq!(u.len(), 9);
        for mirrored in [true, false] {
            let opts = ReadOptions {
                filament_mirrored: mirrored,
                ..ReadOptions::default()
            };
            let l = io::read(&path, None, &opts).unwrap();
            let c = &l.data.set().coeffs;
            for d in dirs() {
                // The stored function is in the mirrored frame: evaluate at (−x, y, z).
                let ds = if mirrored { [-d[0], d[1], d[2]] } else { d };
                let p = p_basis(ds);
                for ch in 0..3 {
                    let want: f64 = (0..9).map(|k| u[k][ch] * p[k]).sum();
                    let got = irradiance(c, d, ch) / PI;
                    close(got, want, F32_TOL, name);
                }
            }
        }
    }
}

#[test]
fn filament_write_read_identity_and_bad_input() {
    let l = sample_l(0.7);
    let set = canonical(l.clone());
    let d = tmp("filament");
    for mirrored in [true, false] {
        let p = d.join("sh.txt");
        io::filament::write(&p, &set, mirrored).unwrap();
        let opts = ReadOptions {
            filament_mirrored: mirrored,
            ..ReadOptions::default()
        };
        let back = io::read(&p, None, &opts).unwrap();
        for (a, b) in back.data.set().coeffs.iter().zip(&l) {
            close(*a as f64, *b as f64, F32_TOL, "filament");
        }
    }
    let text =
        std::fs::read_to_string(fixtures().join("legacy-sh/flower_road_no_sun_2k_sh.txt")).unwrap();
    let opts = ReadOptions::default();
    let eight: String = text.lines().take(8).map(|l| format!("{l}\n")).collect();
    let e = io::filament::read(Path::new("s.txt"), eight.as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("8 lines"), "{e}");
    let broken = text.replacen("(-0.162924304604530", "(-0.16x", 1);
    let e = io::filament::read(Path::new("s.txt"), broken.as_bytes(), &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("line 2"), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

// ---------------------------------------------------------------- three.js

#[test]
fn threejs_get_irradiance_at_matches() {
    let l = sample_l(2.9);
    let set = canonical(l.clone());
    let text = io::threejs::encode(Path::new("t"), &set).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The toJSON form ObjectLoader reads.
    assert_eq!(v["object"]["type"], "LightProbe");
    assert_eq!(v["metadata"]["type"], "Object");
    let t: Vec<f64> = v["object"]["sh"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    for d in dirs() {
        let [x, y, z] = d;
        for ch in 0..3 {
            let c = |k: usize| t[3 * k + ch];
            // SphericalHarmonics3.getIrradianceAt (three.js, no CS phase, its constants).
            let e = c(0) * 0.886227
                + c(1) * 2.0 * 0.511664 * y
                + c(2) * 2.0 * 0.511664 * z
                + c(3) * 2.0 * 0.511664 * x
                + c(4) * 2.0 * 0.429043 * x * y
                + c(5) * 2.0 * 0.429043 * y * z
                + c(6) * (0.743125 * z * z - 0.247708)
                + c(7) * 2.0 * 0.429043 * x * z
                + c(8) * 0.429043 * (x * x - y * y);
            close(e, irradiance(&l, d, ch), SIX_DIGIT_TOL, "three.js");
            // getAt: radiance with its basis constants.
            let r = c(0) * 0.282095
                + c(1) * 0.488603 * y
                + c(2) * 0.488603 * z
                + c(3) * 0.488603 * x
                + c(4) * 1.092548 * x * y
                + c(5) * 1.092548 * y * z
                + c(6) * 0.315392 * (3.0 * z * z - 1.0)
                + c(7) * 1.092548 * x * z
                + c(8) * 0.546274 * (x * x - y * y);
            close(r, radiance(&l, d, ch), SIX_DIGIT_TOL, "three.js getAt");
        }
    }
    let back = io::threejs::read(
        Path::new("t.json"),
        text.as_bytes(),
        &ReadOptions::default(),
    )
    .unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "three.js round trip");
    }
    // Intensity multiplies, and the bare form is still read.
    let wrapped = serde_json::json!({"sh": v["object"]["sh"], "intensity": 2.5});
    let back = io::threejs::read(
        Path::new("t.json"),
        wrapped.to_string().as_bytes(),
        &ReadOptions::default(),
    )
    .unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, 2.5 * *b as f64, F32_TOL, "intensity");
    }
    let e = io::threejs::read(
        Path::new("t.json"),
        br#"{"sh": [1, 2], "intensity": 1}"#,
        &ReadOptions::default(),
    )
    .err()
    .expect("accepted bad input");
    assert!(e.to_string().contains("27"), "{e}");
}

// ---------------------------------------------------------------- glTF

/// Rodrigues rotation matrix about unit `axis` by `angle`.
fn axis_angle(axis: [f64; 3], angle: f64) -> [[f64; 3]; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let [x, y, z] = axis.map(|a| a / n);
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
    ]
}

#[test]
fn gltf_irradiance_intensity_and_rotation() {
    let l = sample_l(4.1);
    let set = canonical(l.clone());
    let text = io::gltf::encode(Path::new("g"), &set).unwrap();
    let mut doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let light = &doc["extensions"]["EXT_lights_image_based"]["lights"][0];
    // The stored coefficients are irradiance: Σ g_k Y_k(d) = E(d).
    let g: Vec<[f64; 3]> = light["irradianceCoefficients"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let a = c.as_array().unwrap();
            [0, 1, 2].map(|i| a[i].as_f64().unwrap())
        })
        .collect();
    for d in dirs() {
        let mut y = [0.0; 9];
        sh::eval(3, d, &mut y);
        for ch in 0..3 {
            let e: f64 = (0..9).map(|k| g[k][ch] * y[k]).sum();
            close(e, irradiance(&l, d, ch), F32_TOL, "glTF E");
        }
    }
    let opts = ReadOptions::default();
    let back = io::gltf::read(Path::new("a.gltf"), text.as_bytes(), &opts).unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "glTF round trip");
    }
    // Rotation (quaternion of 0.7 rad about (1, 2, 3)) and intensity 3.
    let axis = [1.0f64, 2.0, 3.0];
    let n = (14.0f64).sqrt();
    let (s, c) = (0.35f64).sin_cos();
    let q = [axis[0] / n * s, axis[1] / n * s, axis[2] / n * s, c];
    let light = &mut doc["extensions"]["EXT_lights_image_based"]["lights"][0];
    light["rotation"] = serde_json::json!(q);
    light["intensity"] = serde_json::json!(3.0);
    let rot = io::gltf::read(Path::new("r.gltf"), doc.to_string().as_bytes(), &opts).unwrap();
    let lr = &rot.data.set().coeffs;
    let r = axis_angle(axis, 0.7);
    for d in dirs() {
        // Rotated environment: f'(d) = f(Rᵀ d).
        let rtd = [
            r[0][0] * d[0] + r[1][0] * d[1] + r[2][0] * d[2],
            r[0][1] * d[0] + r[1][1] * d[1] + r[2][1] * d[2],
            r[0][2] * d[0] + r[1][2] * d[1] + r[2][2] * d[2],
        ];
        for ch in 0..3 {
            close(
                radiance(lr, d, ch),
                3.0 * radiance(&l, rtd, ch),
                1e-5,
                "glTF rotation",
            );
        }
    }
    // Bad input.
    let e = io::gltf::read(
        Path::new("b.gltf"),
        br#"{"asset": {"version": "2.0"}}"#,
        &opts,
    )
    .err()
    .expect("accepted bad input");
    assert!(e.to_string().contains("EXT_lights_image_based"), "{e}");
    light_bad(&doc, &opts);
}

fn light_bad(doc: &serde_json::Value, opts: &ReadOptions) {
    let mut d = doc.clone();
    d["extensions"]["EXT_lights_image_based"]["lights"][0]["irradianceCoefficients"]
        .as_array_mut()
        .unwrap()
        .pop();
    let e = io::gltf::read(Path::new("b.gltf"), d.to_string().as_bytes(), opts)
        .err()
        .expect("accepted bad input");
    assert!(
        e.to_string().contains("lights[0].irradianceCoefficients"),
        "{e}"
    );
    let mut d = doc.clone();
    d["extensions"]["EXT_lights_image_based"]["lights"][0]["rotation"] =
        serde_json::json!([0, 0, 0, 0]);
    assert!(io::gltf::read(Path::new("b.gltf"), d.to_string().as_bytes(), opts).is_err());
}

// ---------------------------------------------------------------- Babylon

/// Babylon's `SphericalPolynomial.FromHarmonics` (sphericalPolynomial.ts) of harmonics
/// `h` (one channel): its own constants, then `/π`.
fn babylon_from_harmonics(h: [f64; 9]) -> [f64; 9] {
    let [l00, l1_1, l10, l11, l2_2, l2_1, l20, l21, l22] = h;
    let x = -1.02333 * l11;
    let y = -1.02333 * l1_1;
    let z = 1.02333 * l10;
    let xx = 0.886227 * l00 - 0.247708 * l20 + 0.429043 * l22;
    let yy = 0.886227 * l00 - 0.247708 * l20 - 0.429043 * l22;
    let zz = 0.886227 * l00 + 0.495417 * l20;
    let yz = -0.858086 * l2_1;
    let zx = -0.858086 * l21;
    let xy = 0.858086 * l2_2;
    [x, y, z, xx, yy, zz, yz, zx, xy].map(|v| v / PI)
}

#[test]
fn babylon_header_and_env_round_trip() {
    let path = fixtures().join("legacy-sh/babylon_environment_env_header.json");
    let opts = ReadOptions::default();
    let l = io::read(&path, None, &opts).unwrap();
    let c = l.data.set().coeffs.clone();
    let header: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    // The file's polynomial is Babylon's FromHarmonics of h = E/π, where E is taken in
    // Babylon's left-handed frame (the canonical frame mirrored in x).
    let lh = l
        .data
        .set()
        .from_canonical_sh(&Convention {
            frame: probepack::probe::Frame::Y_UP_LEFT,
            ..Convention::canonical()
        })
        .unwrap();
    for ch in 0..3 {
        let mut h = [0.0; 9];
        for k in 0..9 {
            h[k] = sh::irradiance_factor(sh::band_of(k).0) * lh.coeffs[3 * k + ch] as f64 / PI;
        }
        let p = babylon_from_harmonics(h);
        for (t, name) in io::babylon::TERMS.iter().enumerate() {
            let want = header["irradiance"][name][ch].as_f64().unwrap();
            close(p[t], want, SIX_DIGIT_TOL, name);
        }
    }
    // Stock environment: positive irradiance everywhere (its SH3 radiance rings
    // slightly negative in blue, as band-limited real environments do).
    for d in dirs() {
        for ch in 0..3 {
            assert!(irradiance(&c, d, ch) > 0.0);
        }
    }
    // Inverse: to_polynomial ∘ from_polynomial = identity.
    for s in 0..5 {
        let p: [f64; 9] = std::array::from_fn(|i| ((i + 3 * s) as f64 * 1.37).sin());
        let back = io::babylon::to_polynomial(io::babylon::from_polynomial(p));
        for i in 0..9 {
            close(back[i], p[i], 1e-12, "to_polynomial");
        }
    }
    // .env writer → reader.
    let set = canonical(sample_l(5.5));
    let bytes = io::babylon::encode_env(Path::new("e.env"), &set).unwrap();
    assert_eq!(
        io::detect(Path::new("e.env"), &bytes),
        Some(io::FormatKind::BabylonEnv)
    );
    let back = io::babylon::read_env(Path::new("e.env"), &bytes, &opts).unwrap();
    for (a, b) in back.data.set().coeffs.iter().zip(&set.coeffs) {
        close(*a as f64, *b as f64, F32_TOL, "babylon env");
    }
    // Bad input: no NUL, bad magic, missing term.
    let e = io::babylon::read_env(Path::new("e.env"), &bytes[..bytes.len() - 1], &opts)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("NUL"), "{e}");
    assert!(io::babylon::read_env(Path::new("e.env"), &bytes[1..], &opts).is_err());
    assert!(io::babylon::read_env(Path::new("e.env"), &bytes[..4], &opts).is_err());
    let e = io::babylon::read_json(
        Path::new("h.json"),
        br#"{"irradiance": {"x": [1,2,3]}}"#,
        &opts,
    )
    .err()
    .expect("accepted bad input");
    assert!(e.to_string().contains("irradiance.y"), "{e}");
}

// ---------------------------------------------------------------- Godot

#[test]
fn godot_tres_definition_and_round_trip() {
    let mut l = sample_l(6.2);
    l.extend(sample_l(7.3));
    let pos = vec![[1.0f32, 2.0, 3.0], [-0.5, 0.25, 8.0]];
    let set = ProbeSet::new(
        "sh3",
        Convention::canonical(),
        l.clone(),
        27,
        Some(pos.clone()),
    )
    .unwrap();
    let text = io::godot::encode(Path::new("g"), &set).unwrap();
    // Parse the PackedColorArray independently: g_k = s_k L_k / π, alpha 1.
    let start = text.find("PackedColorArray(").unwrap() + "PackedColorArray(".len();
    let end = start + text[start..].find(')').unwrap();
    let nums: Vec<f64> = text[start..end]
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    assert_eq!(nums.len(), 2 * 36);
    let sign = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0];
    for p in 0..2 {
        for k in 0..9 {
            for ch in 0..3 {
                let want = sign[k] * l[27 * p + 3 * k + ch] as f64 / PI;
                close(nums[36 * p + 4 * k + ch], want, F32_TOL, "godot g");
            }
            assert_eq!(nums[36 * p + 4 * k + 3], 1.0);
        }
    }
    let back = io::godot::read(
        Path::new("l.tres"),
        text.as_bytes(),
        &ReadOptions::default(),
    )
    .unwrap();
    let s = back.data.set();
    for (a, b) in s.coeffs.iter().zip(&l) {
        close(*a as f64, *b as f64, F32_TOL, "godot round trip");
    }
    assert_eq!(s.positions.as_ref().unwrap(), &pos);
    // A Godot-style resource with other probe_data keys around.
    let wrapped = text.replace(
        "probe_data = {\n",
        "probe_data = {\n\"bsp\": PackedInt32Array(0, 1),\n\"interior\": false,\n",
    );
    assert!(io::godot::read(
        Path::new("l.tres"),
        wrapped.as_bytes(),
        &ReadOptions::default()
    )
    .is_ok());
    let bad = text.replacen("PackedColorArray(", "PackedColorArray(0.5, ", 1);
    let e = io::godot::read(Path::new("l.tres"), bad.as_bytes(), &ReadOptions::default())
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("36"), "{e}");
}

#[test]
fn engine_writers_need_sh3_and_leave_nothing_on_failure() {
    let set = ProbeSet::new("sh2", Convention::canonical(), vec![0.5; 12], 12, None).unwrap();
    let d = tmp("sh2");
    let p = d.join("x.json");
    let e = io::unity::write_json(&p, &set)
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("sh3"), "{e}");
    let good = canonical(sample_l(0.1));
    let missing = d.join("nope/x.txt");
    for kind in [
        io::FormatKind::UnityJson,
        io::FormatKind::UnityShaderConstants,
        io::FormatKind::Filament,
        io::FormatKind::ThreeJs,
        io::FormatKind::Gltf,
        io::FormatKind::BabylonEnv,
        io::FormatKind::Godot,
    ] {
        assert!(io::write(
            &missing,
            kind,
            &ProbeData::Set(good.clone()),
            &Default::default()
        )
        .is_err());
    }
    assert!(std::fs::read_dir(&d).unwrap().next().is_none());
    std::fs::remove_dir_all(&d).unwrap();
}

// ---------------------------------------------------------------- Source ambient cube

#[test]
fn source_cube_write_is_exact_irradiance_at_axes() {
    let l = sample_l(8.8);
    let set = canonical(l.clone());
    let cubes = io::source::sh3_to_cubes(Path::new("s"), &set).unwrap();
    // Source is z-up right-handed: d_canonical = (x, z, −y).
    let m = probepack::probe::Frame::Z_UP_RIGHT.to_canonical();
    for (f, axis) in io::source::FACES.iter().enumerate() {
        let d = [0, 1, 2].map(|r| (0..3).map(|c| m[r][c] * axis[c]).sum::<f64>());
        for ch in 0..3 {
            close(
                cubes[0][f][ch] as f64,
                irradiance(&l, d, ch) / PI,
                F32_TOL,
                "cube face",
            );
        }
    }
    // The spec's closed form C(+X) with L in the Source frame.
    let ls = set
        .from_canonical_sh(&Convention {
            frame: probepack::probe::Frame::Z_UP_RIGHT,
            ..Convention::canonical()
        })
        .unwrap();
    let c = |k: usize| ls.coeffs[3 * k] as f64;
    let cx = 0.282095 * c(0) - 0.325735 * c(3) - 0.078848 * c(6) + 0.136569 * c(8);
    close(
        cubes[0][0][0] as f64,
        cx,
        SIX_DIGIT_TOL,
        "C(+X) closed form",
    );
    // Bytes: every face within 8-bit quantisation of its value.
    let bytes = io::source::encode(Path::new("s"), &set).unwrap();
    assert_eq!(bytes.len(), 24);
    let back = io::source::parse(Path::new("s"), &bytes).unwrap();
    for f in 0..6 {
        let max = cubes[0][f].iter().cloned().fold(0.0f32, f32::max) as f64;
        for ch in 0..3 {
            let want = (cubes[0][f][ch] as f64).max(0.0);
            // Half a step of 2^e/255 with 2^e < 2·max.
            assert!((back[0][f][ch] as f64 - want).abs() <= max / 255.0 + 1e-12);
        }
    }
    let e = io::source::read(Path::new("c.bin"), &bytes[..23], &ReadOptions::default())
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("24"), "{e}");
}

#[test]
fn source_cube_read_is_the_exact_projection() {
    // Cube faces (E/π), one probe.
    let cube: [[f32; 3]; 6] = [
        [0.9, 0.5, 0.1],
        [0.2, 0.3, 0.4],
        [1.5, 1.2, 0.8],
        [0.05, 0.1, 0.2],
        [0.7, 0.6, 0.5],
        [0.3, 0.2, 0.1],
    ];
    let set = io::source::cubes_to_sh3(&[cube]).unwrap();
    let ls = set
        .from_canonical_sh(&Convention {
            frame: probepack::probe::Frame::Z_UP_RIGHT,
            ..Convention::canonical()
        })
        .unwrap();
    // Brute-force projection of E(n)/π = Σ n_i² C(face) onto Y_k, midpoint rule in
    // (cos θ, φ) (exact in φ for these low-degree trigonometric terms, O(h²) in z).
    const NZ: usize = 2000;
    const NP: usize = 64;
    // Midpoint rule in z on functions with a kink at z = 0 (face switch): O(1/NZ²).
    const QUAD_TOL: f64 = 1e-5;
    let mut proj = [[0.0f64; 3]; 9];
    let mut y = [0.0; 9];
    for iz in 0..NZ {
        let z = -1.0 + (iz as f64 + 0.5) * 2.0 / NZ as f64;
        let r = (1.0 - z * z).sqrt();
        for ip in 0..NP {
            let phi = 2.0 * PI * (ip as f64 + 0.5) / NP as f64;
            let n = [r * phi.cos(), r * phi.sin(), z];
            let w = (2.0 / NZ as f64) * (2.0 * PI / NP as f64);
            sh::eval(3, n, &mut y);
            for ch in 0..3 {
                let mut g = 0.0;
                for a in 0..3 {
                    let f = 2 * a + if n[a] >= 0.0 { 0 } else { 1 };
                    g += n[a] * n[a] * cube[f][ch] as f64;
                }
                for k in 0..9 {
                    proj[k][ch] += w * g * y[k];
                }
            }
        }
    }
    for k in 0..9 {
        let a = sh::irradiance_factor(sh::band_of(k).0);
        for ch in 0..3 {
            // The reader's L: π · projection / Â.
            let got = ls.coeffs[3 * k + ch] as f64 * a / PI;
            close(got, proj[k][ch], QUAD_TOL, "cube projection");
        }
    }
}

// ---------------------------------------------------------------- Unreal voxels

#[test]
fn r11g11b10_matches_half_float_bits() {
    // R11/G11 are f16 without sign and the low 4 mantissa bits; B10 without the low 5.
    for bits in (0u32..2048).step_by(3) {
        let want = half::f16::from_bits((bits as u16) << 4).to_f32();
        let got = io::unreal::decode_r11g11b10(bits)[0];
        assert!(got == want || (got.is_nan() && want.is_nan()), "{bits}");
        let got_g = io::unreal::decode_r11g11b10(bits << 11)[1];
        assert!(got_g == want || (got_g.is_nan() && want.is_nan()));
    }
    for bits in 0u32..1024 {
        let want = half::f16::from_bits((bits as u16) << 5).to_f32();
        let got = io::unreal::decode_r11g11b10(bits << 22)[2];
        assert!(got == want || (got.is_nan() && want.is_nan()), "{bits}");
    }
    // Encoding rounds to nearest: relative error ≤ half an ulp (2^-7 for 6 mantissa
    // bits, 2^-6 for 5) in the normal range.
    for i in 0..500 {
        let v = (1.07f32).powi(i - 250);
        let d = io::unreal::decode_r11g11b10(io::unreal::encode_r11g11b10([v, v, v]));
        if v > 1e-4 && v < 6e4 {
            assert!(((d[0] - v) / v).abs() <= 1.0 / 128.0 + 1e-7, "{v} {}", d[0]);
            assert!(((d[2] - v) / v).abs() <= 1.0 / 64.0 + 1e-7, "{v} {}", d[2]);
        }
    }
}

#[test]
fn unreal_voxel_layout_and_round_trip() {
    // Hand-built record: V0 = 1 in every channel; red layer 0 byte 0 (V1 red) = 255,
    // green layer 1 byte 2 (V7 green) = 0, everything else 128.
    let one_r = 15u32 << 6;
    let one_b = 15u32 << 5;
    let packed = one_r | (one_r << 11) | (one_b << 22);
    let mut rec = packed.to_le_bytes().to_vec();
    let mut layers = [128u8; 24];
    layers[0] = 255;
    layers[4 * 3 + 2] = 0;
    rec.extend_from_slice(&layers);
    let v = io::unreal::decode(Path::new("v"), &rec, false).unwrap();
    let k0 = 0.282095;
    assert_eq!(v[0], 1.0);
    close(v[3] as f64, 0.488603 / k0, F32_TOL, "V1 red = d1");
    close(
        v[3 * 7 + 1] as f64,
        -1.092548 / k0,
        F32_TOL,
        "V7 green = -d7",
    );
    close(
        v[3 * 6 + 2] as f64,
        (1.0 / 255.0) * 4.0 * 0.315392 / k0,
        F32_TOL,
        "V6 blue",
    );
    // swap_rb: the red coefficients come from the blue layers.
    let s = io::unreal::decode(Path::new("v"), &rec, true).unwrap();
    close(s[3 + 2] as f64, 0.488603 / k0, F32_TOL, "swapped");
    // Write → read within the 8-bit quantisation of each ratio (in Unreal's frame).
    let set = canonical(sample_l(9.4));
    let bytes = io::unreal::encode(Path::new("u"), &set, false).unwrap();
    let back = io::unreal::read(Path::new("u"), &bytes, &ReadOptions::default()).unwrap();
    let conv = io::unreal::convention();
    let a = set.from_canonical_sh(&conv).unwrap().coeffs;
    let b = back.data.set().from_canonical_sh(&conv).unwrap().coeffs;
    let dk = io::unreal::d();
    for ch in 0..3 {
        close(b[ch] as f64, a[ch] as f64, 1.0 / 128.0, "V0 (R11G11B10F)");
        for k in 1..9 {
            let step = b[ch] as f64 * dk[k - 1] / 255.0;
            assert!(
                (b[3 * k + ch] as f64 - a[3 * k + ch] as f64).abs() <= step * 1.0001,
                "k={k} ch={ch}"
            );
        }
    }
    let e = io::unreal::read(Path::new("u"), &bytes[..27], &ReadOptions::default())
        .err()
        .expect("accepted bad input");
    assert!(e.to_string().contains("28"), "{e}");
}
