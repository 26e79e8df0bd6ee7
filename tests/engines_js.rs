//! The engines' own loaders as the oracle: three.js (from npm, run under Node) loads
//! the `LightProbe` JSON we write with `ObjectLoader().parse` and evaluates it with its
//! own `SphericalHarmonics3.getAt`; we compare with our canonical radiance. Babylon.js
//! loads our glTF (`EXT_lights_image_based`) with its own glTF loader on a `NullEngine`
//! and our `.env` header with its own `GetEnvInfo`/`UploadEnvSpherical`; we compare the
//! spherical harmonics it ends up with (its `SphericalHarmonics.FromPolynomial` of the
//! environment texture's polynomial) with our coefficients.
//!
//! Needs `node` and the packages, found at `$PROBEPACK_THREE` (a `three` package folder)
//! or `tests/js/node_modules/three`, and `$PROBEPACK_BABYLON` (a folder holding `core`
//! and `loaders`) or `tests/js/node_modules/@babylonjs` (`npm install --prefix tests/js
//! three @babylonjs/core @babylonjs/loaders`). Without them each test says it skipped,
//! except with `PROBEPACK_ENGINES_JS=1`, where a missing loader is a failure.

use probepack::io;
use probepack::probe::{Convention, ProbeSet};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::Command;

/// three.js's SH constants are printed to 6 digits (`0.282095`, `0.488603`, …):
/// relative error up to ~2e-6 of each basis value, times a handful of terms.
const THREE_CONST_TOL: f64 = 1e-5;

fn three_dir() -> Option<PathBuf> {
    let p = std::env::var_os("PROBEPACK_THREE")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new("tests/js/node_modules/three").to_path_buf());
    let p = std::fs::canonicalize(&p).ok()?;
    p.join("build/three.cjs").exists().then_some(p)
}

fn node_ok() -> bool {
    Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

fn skip(why: &str) {
    let required = std::env::var("PROBEPACK_ENGINES_JS").as_deref() == Ok("1");
    assert!(!required, "engine loader test required but {why}");
    eprintln!("engines_js skipped: {why}");
}

#[test]
fn threejs_object_loader_reads_our_light_probe_and_evaluates_our_radiance() {
    if !node_ok() {
        return skip("node is not installed");
    }
    let Some(three) = three_dir() else {
        return skip(
            "the three npm package is not installed (npm install --prefix tests/js three)",
        );
    };
    // One canonical SH3 radiance probe with every coefficient non-zero.
    let l: Vec<f32> = (0..27)
        .map(|i| ((i as f32) * 0.37).sin() * 0.5 + if i < 3 { 1.5 } else { 0.0 })
        .collect();
    let set = ProbeSet::new("sh3", Convention::canonical(), l.clone(), 27, None).unwrap();
    let dir = std::env::temp_dir().join(format!("probepack-js-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("probe.json");
    io::threejs::write(&file, &set).unwrap();
    let dirs: Vec<[f64; 3]> = (0..50)
        .map(|i| {
            let z = 1.0 - (2.0 * i as f64 + 1.0) / 50.0;
            let r = (1.0 - z * z).sqrt();
            let phi = i as f64 * 2.399963229728653;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect();
    let script = format!(
        r#"
const THREE = require({three:?});
const json = JSON.parse(require("fs").readFileSync({file:?}, "utf8"));
const probe = new THREE.ObjectLoader().parse(json);
const dirs = {dirs};
const values = dirs.map(d => {{
  const c = probe.sh.getAt(new THREE.Vector3(d[0], d[1], d[2]), new THREE.Vector3());
  return [c.x * probe.intensity, c.y * probe.intensity, c.z * probe.intensity];
}});
console.log(JSON.stringify({{ type: probe.type, isLightProbe: probe.isLightProbe === true, values }}));
"#,
        three = three.join("build/three.cjs").to_string_lossy(),
        file = file.to_string_lossy(),
        dirs = serde_json::to_string(&dirs).unwrap(),
    );
    let out = Command::new("node")
        .arg("-e")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "three.js failed on our file: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["type"], "LightProbe");
    assert_eq!(v["isLightProbe"], true);
    let scale = l.iter().fold(0.0f64, |a, &b| a.max(b.abs() as f64));
    for (d, got) in dirs.iter().zip(v["values"].as_array().unwrap()) {
        let mut y = [0.0f64; 9];
        probepack::sh::eval(3, *d, &mut y);
        for ch in 0..3 {
            let want: f64 = (0..9).map(|k| y[k] * l[3 * k + ch] as f64).sum();
            let g = got[ch].as_f64().unwrap();
            assert!(
                (g - want).abs() <= THREE_CONST_TOL * scale,
                "{d:?} channel {ch}: three.js {g}, ours {want}"
            );
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn babylon_dir() -> Option<PathBuf> {
    let p = std::env::var_os("PROBEPACK_BABYLON")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new("tests/js/node_modules/@babylonjs").to_path_buf());
    let p = std::fs::canonicalize(&p).ok()?;
    (p.join("core/index.js").exists() && p.join("loaders/glTF/index.js").exists()).then_some(p)
}

/// Babylon's polynomial ↔ harmonics constants have 6 digits, and its `FromHarmonics`
/// band-0 constant is 0.886277 where π·Y₀₀ = 0.886227 (5.6e-5 relative): the glTF path
/// goes through both, so coefficients agree to 1e-4 of the largest.
const BABYLON_CONST_TOL: f64 = 1e-4;

/// Babylon's harmonics order (`l00, l1_1, l10, l11, l2_2, l2_1, l20, l21, l22`) is ours.
const BABYLON_SCRIPT: &str = r#"
const [dir, gltfPath, envPath] = process.argv.slice(2);
const core = await import(dir + "/core/index.js");
await import(dir + "/loaders/glTF/index.js");
const fs = await import("fs");
const engine = new core.NullEngine();
// A NullEngine has no GL context: the specular cube's upload is replaced by a texture
// that keeps the spherical polynomial the loader computed. The SH path (FromArray,
// scaleInPlace(intensity), convertIrradianceToLambertianRadiance, FromHarmonics) is
// Babylon's own.
engine.createRawCubeTexture = function (data, size) {
  const t = new core.InternalTexture(this, core.InternalTextureSource.CubeRaw);
  t.width = t.height = size; t.isCube = true; t.isReady = true;
  return t;
};
core.RawCubeTexture.prototype.updateRGBDAsync = async function (data, sp) {
  this._texture._sphericalPolynomial = sp;
  return this;
};
const scene = new core.Scene(engine);
const data = fs.readFileSync(gltfPath, "utf8");
await core.SceneLoader.AppendAsync("", "data:" + data, scene, undefined, ".gltf");
const harm = (sp) => {
  const h = core.SphericalHarmonics.FromPolynomial(sp);
  return ["l00", "l1_1", "l10", "l11", "l2_2", "l2_1", "l20", "l21", "l22"]
    .map(k => [h[k].x, h[k].y, h[k].z]);
};
const t = scene.environmentTexture;
const out = { gltf: t ? { level: t.level, harmonics: harm(t.sphericalPolynomial) } : null };
const info = core.GetEnvInfo(fs.readFileSync(envPath));
const holder = {};
core.UploadEnvSpherical(holder, info);
out.env = harm(holder._sphericalPolynomial);
console.log(JSON.stringify(out));
"#;

#[test]
fn babylon_gltf_loader_and_env_reader_get_our_spherical_harmonics() {
    if !node_ok() {
        return skip("node is not installed");
    }
    let Some(babylon) = babylon_dir() else {
        return skip(
            "the @babylonjs/core and @babylonjs/loaders npm packages are not installed \
             (npm install --prefix tests/js @babylonjs/core @babylonjs/loaders)",
        );
    };
    let l: Vec<f32> = (0..27)
        .map(|i| ((i as f32) * 0.61).cos() * 0.4 + if i < 3 { 1.2 } else { 0.0 })
        .collect();
    let set = ProbeSet::new("sh3", Convention::canonical(), l.clone(), 27, None).unwrap();
    let dir = std::env::temp_dir().join(format!("probepack-babylon-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (gltf, env, script) = (
        dir.join("probe.gltf"),
        dir.join("probe.env"),
        dir.join("load.mjs"),
    );
    io::gltf::write(&gltf, &set).unwrap();
    io::babylon::write_env(&env, &set).unwrap();
    std::fs::write(&script, BABYLON_SCRIPT).unwrap();
    let out = Command::new("node")
        .arg(&script)
        .arg(babylon.to_string_lossy().as_ref())
        .arg(&gltf)
        .arg(&env)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "Babylon.js failed on our files: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Babylon logs a banner line first; the result is the last line.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let last = stdout.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(last).unwrap();
    assert!(
        !v["gltf"].is_null(),
        "Babylon's glTF loader set no environment texture"
    );
    assert_eq!(v["gltf"]["level"], 1.0, "the light's intensity");
    // What Babylon holds is E/π (formats/gltf.md, formats/babylon-env.md): the
    // irradiance E_lm = Â_l L_lm of our canonical radiance, divided by π.
    let a_hat = [PI, 2.0 * PI / 3.0, PI / 4.0];
    let band = [0, 1, 1, 1, 2, 2, 2, 2, 2];
    let h = |k: usize, c: usize| a_hat[band[k]] * l[3 * k + c] as f64 / PI;
    let scale = (0..27).fold(0.0f64, |a, i| a.max(h(i / 3, i % 3).abs()));
    // The .env is in Babylon's left-handed frame, x mirrored: the terms odd in x
    // (l11 ∝ x, l2_2 ∝ xy, l21 ∝ xz) change sign.
    let x_odd = [3usize, 4, 7];
    for (what, got, mirror) in [
        ("glTF", &v["gltf"]["harmonics"], false),
        (".env", &v["env"], true),
    ] {
        for k in 0..9 {
            for c in 0..3 {
                let sign = if mirror && x_odd.contains(&k) {
                    -1.0
                } else {
                    1.0
                };
                let want = sign * h(k, c);
                let g = got[k][c].as_f64().unwrap();
                assert!(
                    (g - want).abs() <= BABYLON_CONST_TOL * scale,
                    "{what}: coefficient {k} channel {c}: Babylon {g}, ours {want}"
                );
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
