use probepack::encoding::Encoding;
use probepack::envmap::{EnvMap, NonFinitePolicy};
use probepack::envproj::*;
use probepack::metrics::*;
fn main() {
    let set = DirectionSet::fibonacci(2048);
    for name in ["grace", "pisa", "uffizi"] {
        let t = std::time::Instant::now();
        let (map, _) = EnvMap::read(
            std::path::Path::new(&format!("../shared/data/probes/{name}.hdr")),
            NonFinitePolicy::Reject,
        )
        .unwrap();
        let truth = map.irradiance_many(&set.dirs);
        let sh3 = Encoding::from_name("sh3").unwrap();
        let (rad, _) = project_radiance(&map, &sh3);
        let (irr, _) = project_irradiance(&map, &sh3);
        let mut maxd = 0.0f64;
        for k in 0..9 {
            let l = probepack::sh::band_of(k).0;
            for c in 0..3 {
                maxd = maxd.max(
                    (irr[3 * k + c] - probepack::sh::irradiance_factor(l) * rad[3 * k + c]).abs()
                        / irr[c].abs(),
                );
            }
        }
        println!(
            "{name}: sh3 irr vs Â·rad max rel diff {maxd:e} ({:?})",
            t.elapsed()
        );
        for enc in [
            "sh3",
            "sh5",
            "ad-rgb",
            "ad-ycocg",
            "ad-rbf",
            "ambient-cube",
            "sg12",
            "sh2",
        ] {
            let e = Encoding::from_name(enc).unwrap();
            let (c, _) = project_irradiance(&map, &e);
            let s = Sampler::new(&e, &set);
            let mut rec = s.reconstruct(&c);
            let err = probe_error(&set, &truth, &rec);
            for v in rec.iter_mut() {
                for x in v.iter_mut() {
                    *x = x.max(0.0);
                }
            }
            let errc = probe_error(&set, &truth, &rec);
            println!(
                "  {enc:<12} rel RMS {:.4} clamped {:.4}",
                err.rel_rmse, errc.rel_rmse
            );
        }
        println!("  {:?}", t.elapsed());
    }
}
