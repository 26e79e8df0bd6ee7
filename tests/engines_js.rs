//! The engines' own loaders as the oracle: three.js (from npm, run under Node) loads
//! the `LightProbe` JSON we write with `ObjectLoader().parse` and evaluates it with its
//! own `SphericalHarmonics3.getAt`; we compare with our canonical radiance.
//!
//! Needs `node` and the `three` package, found at `$PROBEPACK_THREE` (a `three`
//! package folder) or `tests/js/node_modules/three` (`npm install --prefix tests/js
//! three`). Without them the test says it skipped, except under `CI=true` with
//! `PROBEPACK_ENGINES_JS=1`, where a missing loader is a failure.

use probepack::io;
use probepack::probe::{Convention, ProbeSet};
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
