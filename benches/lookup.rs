//! Lookup cost per direction for every encoding, one direction at a time and batched
//! over 10⁶ directions, in one run so the ratios to `sh3` are comparable.
//!
//! `cargo bench --bench lookup -- --warm-up-time 1 --measurement-time 3`
//! then `python3 benches/ratios.py lookup` prints the table quoted in README.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use probepack::encoding::Encoding;
use probepack::lookup::Lookup;

const ENCODINGS: [&str; 9] = [
    "ambient-cube",
    "sh2",
    "ad-rbf",
    "sh3",
    "ad-linear",
    "ad-ycocg",
    "sg12",
    "ad-rgb",
    "ad-cos2",
];

fn dirs(n: usize) -> Vec<[f32; 3]> {
    probepack::lookup::bench_directions(n)
}

fn bench(c: &mut Criterion) {
    let batch = dirs(1_000_000);
    let single = dirs(probepack::lookup::BENCH_DIRECTIONS);
    // One direction per call, 1024 calls per iteration: criterion's per-iteration
    // overhead (~5 ns here) would otherwise be added to every lookup and pull every
    // ratio toward 1.
    let mut g1 = c.benchmark_group("lookup-single");
    g1.throughput(Throughput::Elements(single.len() as u64));
    for name in ENCODINGS {
        let enc = Encoding::from_name(name).unwrap();
        let lk = Lookup::new(&enc);
        let probe = probepack::lookup::bench_probe(&enc);
        // The harness `report` times (`lookup::lookup_ns`): the same function, the same
        // directions and probe.
        g1.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| probepack::lookup::single_pass(&lk, &probe, &single))
        });
    }
    g1.finish();
    let mut g2 = c.benchmark_group("lookup-batch-1e6");
    g2.throughput(Throughput::Elements(batch.len() as u64));
    g2.sample_size(10);
    for name in ENCODINGS {
        let enc = Encoding::from_name(name).unwrap();
        let lk = Lookup::new(&enc);
        let probe = probepack::lookup::bench_probe(&enc);
        let mut out = vec![[0.0f32; 3]; batch.len()];
        g2.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                lk.eval_batch(black_box(&probe), &batch, &mut out);
                black_box(out[0])
            })
        });
    }
    g2.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
