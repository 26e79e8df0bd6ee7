//! HDR maps projected onto bases: SH3 then converted equals projecting the SH3
//! reconstruction directly; convert accepts .hdr input.

use probepack::encoding::{Converter, Encoding};
use probepack::envmap::{EnvMap, NonFinitePolicy};
use probepack::envproj::project_radiance;
use probepack::projection::project_fn;

/// Two exact projections of the same SH3 function (matrix vs integration): rounding of
/// O(1) sums times the ad-rbf condition number 16.
const TOL: f64 = 1e-10;

#[test]
fn sh3_of_each_probe_converted_to_ad_rbf_equals_projecting_its_reconstruction() {
    let sh3 = Encoding::from_name("sh3").unwrap();
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let conv = Converter::new(&sh3, &rbf);
    for name in ["grace", "pisa", "uffizi"] {
        let p = format!(
            "{}/../shared/data/probes/{name}.hdr",
            env!("CARGO_MANIFEST_DIR")
        );
        let (map, _) = EnvMap::read(std::path::Path::new(&p), NonFinitePolicy::Reject).unwrap();
        let (c, _) = project_radiance(&map, &sh3);
        let mut via = vec![0.0; 36];
        conv.apply(&c, &mut via);
        let scale = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for ch in 0..3 {
            let (direct, _) = project_fn(rbf.channel(ch), |d| sh3.eval_rgb(&c, d)[ch]);
            for (k, e) in direct.iter().enumerate() {
                assert!(
                    (via[3 * k + ch] - e).abs() < TOL * scale,
                    "{name} ch{ch} k{k}: {} vs {e}",
                    via[3 * k + ch]
                );
            }
        }
    }
}

#[test]
fn convert_reads_hdr_maps() {
    let dir = std::env::temp_dir().join(format!("probepack-envproj-{}", std::process::id()));
    let input = std::path::PathBuf::from(format!(
        "{}/../shared/data/probes/pisa.hdr",
        env!("CARGO_MANIFEST_DIR")
    ));
    let out = dir.join("pisa.json");
    let opts = probepack::convert::ConvertOptions {
        to: Some("ad-rgb".parse().unwrap()),
        ..Default::default()
    };
    let r = probepack::convert::convert_file(&input, &out, &opts, &|_| {}).unwrap();
    assert_eq!((r.probes, r.to_encoding.as_str()), (1, "ad-rgb"));
    let back = probepack::io::read(&out, None, &Default::default()).unwrap();
    assert_eq!(back.data.set().coeffs.len(), 108);
    std::fs::remove_dir_all(&dir).unwrap();
}
