//! Irradiance error of bases fitted to the shared HDR probes, in Probulator's units.
use probepack::encoding::Encoding;
use probepack::envmap::{latlong_directions, EnvMap, NonFinitePolicy};
use probepack::envproj::project_irradiance;
use probepack::metrics::*;
fn main() {
    let (w, h) = (256, 128);
    let dirs = latlong_directions(w, h);
    let unweighted = DirectionSet {
        weights: vec![1.0; dirs.len()],
        dirs: dirs.clone(),
    };
    let fib = DirectionSet::fibonacci(4096);
    for name in ["grace", "pisa", "uffizi"] {
        let (map, _) = EnvMap::read(
            std::path::Path::new(&format!("../shared/data/probes/{name}.hdr")),
            NonFinitePolicy::Reject,
        )
        .unwrap();
        let truth = map.irradiance_many(&dirs);
        let truth_f = map.irradiance_many(&fib.dirs);
        for enc in [
            "sh3",
            "ad-rgb",
            "ad-ycocg",
            "ad-rbf",
            "sh5",
            "ambient-cube",
            "sg12",
            "sh2",
        ] {
            let e = Encoding::from_name(enc).unwrap();
            let (c, _) = project_irradiance(&map, &e);
            let rec = Sampler::new(&e, &unweighted).reconstruct(&c);
            let eu = probe_error(&unweighted, &truth, &rec);
            let recf = Sampler::new(&e, &fib).reconstruct(&c);
            let ef = probe_error(&fib, &truth_f, &recf);
            println!("{name} {enc:<12} unweighted abs RMS(E/pi) {:.5} unweighted rel {:.4} | solid-angle rel {:.4}", eu.rmse / std::f64::consts::PI, eu.rel_rmse, ef.rel_rmse);
        }
    }
}
