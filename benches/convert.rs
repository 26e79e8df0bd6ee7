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

    // File to file, 128×128×64 (1M probes) in our binary format, against reading and
    // writing the same files without converting.
    let dims = [128u32, 128, 64];
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let set = probepack::probe::ProbeSet::new(
        "sh3",
        probepack::probe::Convention::canonical(),
        src[..n * 27].to_vec(),
        27,
        None,
    )
    .unwrap();
    let vol = probepack::probe::ProbeVolume::new(
        set,
        dims,
        [0.0; 3],
        [1.0; 3],
        probepack::probe::AxisOrder::Xyz,
        vec![true; n],
        std::path::Path::new("<bench>"),
    )
    .unwrap();
    let dir = std::env::temp_dir().join(format!("probepack-bench-convert-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("in.ppvol");
    let data = probepack::io::ProbeData::Volume(vol);
    probepack::io::write(
        &input,
        probepack::io::FormatKind::NativeBin,
        &data,
        &Default::default(),
    )
    .unwrap();
    let mut g = c.benchmark_group("file-128x128x64");
    g.sample_size(10);
    g.bench_function("read-write-sh3", |b| {
        b.iter(|| {
            let l = probepack::io::read(&input, None, &Default::default()).unwrap();
            probepack::io::write(
                &dir.join("copy.ppvol"),
                probepack::io::FormatKind::NativeBin,
                &l.data,
                &Default::default(),
            )
            .unwrap();
        })
    });
    let opts = probepack::convert::ConvertOptions {
        to: Some("ad-rbf".parse().unwrap()),
        ..Default::default()
    };
    g.bench_function("convert-sh3-to-ad-rbf", |b| {
        b.iter(|| {
            probepack::convert::convert_file(&input, &dir.join("out.ppvol"), &opts, &|_| {})
                .unwrap()
        })
    });
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
