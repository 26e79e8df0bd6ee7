//! Environment-map integration speed on a real 256×128 probe (grace.hdr):
//! project_rhs onto the 9 real SH (order-4 rule, 16 points per texel), ground-truth
//! irradiance for one normal, and for 256 normals in parallel.
use criterion::{criterion_group, criterion_main, Criterion};
use probepack::envmap::{EnvMap, NonFinitePolicy};
use std::path::Path;

fn sh9(d: [f64; 3], out: &mut [f64]) {
    let [x, y, z] = d;
    let (c0, c1, c2) = (
        0.282_094_791_773_878_14,
        0.488_602_511_902_919_9,
        1.092_548_430_592_079_2,
    );
    out[0] = c0;
    out[1] = c1 * y;
    out[2] = c1 * z;
    out[3] = c1 * x;
    out[4] = c2 * x * y;
    out[5] = c2 * y * z;
    out[6] = 0.315_391_565_252_520_05 * (3.0 * z * z - 1.0);
    out[7] = c2 * x * z;
    out[8] = 0.546_274_215_296_039_6 * (x * x - y * y);
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/probes/grace.hdr");
    let (map, _) = EnvMap::read(&path, NonFinitePolicy::Reject).expect("grace.hdr");
    let _ = map.project_rhs(9, 4, &sh9); // build and cache the rule
    let _ = map.irradiance([0.0, 1.0, 0.0]); // build the moments
    c.bench_function("project_rhs sh9 order4 256x128", |b| {
        b.iter(|| map.project_rhs(9, 4, &sh9))
    });
    c.bench_function("irradiance 1 normal 256x128", |b| {
        b.iter(|| map.irradiance([0.3, 0.5, -0.8]))
    });
    let dirs = probepack::envmap::latlong_directions(16, 16);
    c.bench_function("irradiance_many 256 normals 256x128", |b| {
        b.iter(|| map.irradiance_many(&dirs))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
