//! Irradiance of bases fitted to the three shared HDR probes, against Probulator's
//! figures (`shared/spec/anchors.md`), in Probulator's own units: its error images are
//! lat-long images of E/π, and its relative RMS is the image RMS over the mean reference
//! image (unweighted over texels).
//!
//! Our fits are exact least squares of the exact irradiance; Probulator's reference is a
//! 5000-sample importance-sampled Monte Carlo estimate on a (p + ½)/(size − 1) lat-long
//! grid, so the two references differ by a few percent (its mean reference irradiance on
//! grace is 5% above the exact one). `PEER_TOL` is that reference discrepancy, measured:
//! it is not a margin on our error.

use probepack::encoding::Encoding;
use probepack::envmap::{latlong_directions, EnvMap, NonFinitePolicy};
use probepack::envproj::{project_irradiance, project_radiance};
use probepack::metrics::{probe_error, DirectionSet, Sampler};

/// Largest relative excess over Probulator's figures explained by the references
/// (uffizi AD Bézier: 15%).
const PEER_TOL: f64 = 0.17;

/// (map, encoding, Probulator relative RMS)
const PROBULATOR: [(&str, &str, f64); 12] = [
    ("grace", "sh3", 0.0557),
    ("pisa", "sh3", 0.0254),
    ("uffizi", "sh3", 0.0354),
    ("grace", "ad-rgb", 0.0342),
    ("pisa", "ad-rgb", 0.0193),
    ("uffizi", "ad-rgb", 0.0153),
    ("grace", "ad-ycocg", 0.0459),
    ("pisa", "ad-ycocg", 0.0300),
    ("uffizi", "ad-ycocg", 0.0164),
    ("grace", "ad-rbf", 0.0680),
    ("pisa", "ad-rbf", 0.0222),
    ("uffizi", "ad-rbf", 0.0584),
];

fn map(name: &str) -> EnvMap {
    let p = format!(
        "{}/../shared/data/probes/{name}.hdr",
        env!("CARGO_MANIFEST_DIR")
    );
    EnvMap::read(std::path::Path::new(&p), NonFinitePolicy::Reject)
        .unwrap()
        .0
}

#[test]
fn fitted_irradiance_against_probulator() {
    // 128 × 64 texel centres: Probulator's 256 × 128 image statistics to ~1%.
    let dirs = latlong_directions(128, 64);
    let grid = DirectionSet {
        weights: vec![1.0; dirs.len()],
        dirs: dirs.clone(),
    };
    let mut rows = Vec::new();
    for name in ["grace", "pisa", "uffizi"] {
        let m = map(name);
        let truth = m.irradiance_many(&dirs);
        let mut ours = std::collections::HashMap::new();
        for enc in ["sh3", "ad-rgb", "ad-ycocg", "ad-rbf"] {
            let e = Encoding::from_name(enc).unwrap();
            let (c, _) = project_irradiance(&m, &e);
            let rec = Sampler::new(&e, &grid).reconstruct(&c);
            ours.insert(enc, probe_error(&grid, &truth, &rec).rel_rmse);
        }
        // The SH route of every engine (project radiance, convolve by Â_l) is the same
        // least-squares fit of the irradiance: an independent check of the fit.
        let sh3 = Encoding::from_name("sh3").unwrap();
        let (rad, _) = project_radiance(&m, &sh3);
        let (irr, _) = project_irradiance(&m, &sh3);
        for k in 0..9 {
            let a = probepack::sh::irradiance_factor(probepack::sh::band_of(k).0);
            for c in 0..3 {
                // quadrature of the irradiance (C1 across the sun's horizon): 1e-4 of E0
                assert!(
                    (irr[3 * k + c] - a * rad[3 * k + c]).abs() < 1e-4 * irr[c].abs(),
                    "{name} k={k}"
                );
            }
        }
        // The paper's ordering on real probes: Bézier beats SH3.
        assert!(ours["ad-rgb"] < ours["sh3"], "{name}: {ours:?}");
        for (n, enc, p) in PROBULATOR.iter().filter(|r| r.0 == name) {
            rows.push(format!(
                "{n:<7} {enc:<9} ours {:.4}  probulator {p:.4}",
                ours[enc]
            ));
            assert!(
                ours[enc] <= p * (1.0 + PEER_TOL),
                "{n} {enc}: {} vs {p}",
                ours[enc]
            );
        }
    }
    eprintln!("{}", rows.join("\n"));
}
