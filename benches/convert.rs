//! Bulk conversion of a 256×256×64 volume (4.2M probes) from `sh3` to `ad-rbf`, next to
//! a plain copy of the same bytes in the same run (the memory-bandwidth yardstick).
//!
//! `cargo bench --bench convert -- --warm-up-time 1 --measurement-time 5`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use probepack::encoding::{Converter, Encoding};
use rayon::prelude::*;

const PROBES: usize = 256 * 256 * 64;

fn bench(c: &mut Criterion) {
    let from = Encoding::from_name("sh3").unwrap();
    let to = Encoding::from_name("ad-rbf").unwrap();
    let conv = Converter::new(&from, &to);
    let src: Vec<f32> = (0..PROBES * 27)
        .map(|i| ((i % 977) as f32 * 0.013).sin())
        .collect();
    let mut dst = vec![0.0f32; PROBES * 36];
    let bytes = (src.len() + dst.len()) as u64 * 4;
    let mut g = c.benchmark_group("convert-256x256x64");
    g.sample_size(10);
    g.throughput(Throughput::Bytes(bytes));
    g.bench_function("sh3-to-ad-rbf", |b| {
        b.iter(|| {
            conv.apply_par(black_box(&src), &mut dst, &|_| {});
            black_box(dst[0])
        })
    });
    // The yardstick: read the source bytes and write as many bytes as the output has,
    // on all cores, in the same chunking.
    g.bench_function("copy-same-bytes", |b| {
        b.iter(|| {
            src.par_chunks(27 * 4096)
                .zip(dst.par_chunks_mut(36 * 4096))
                .for_each(|(s, d)| {
                    d[..s.len()].copy_from_slice(s);
                    let n = d.len() - s.len();
                    d[s.len()..].copy_from_slice(&s[..n.min(s.len())]);
                });
            black_box(dst[0])
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
