//! Packing a 128×128×32 `ad-rbf` volume to BC6H, and the full report of a 32×32×8
//! volume over every default encoding × storage (issue goals: figures in README).
//!
//! `cargo bench --bench pack -- --warm-up-time 1 --measurement-time 5`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use probepack::encoding::{Converter, Encoding};
use probepack::pack::{pack, PackOptions, Storage};
use probepack::report::{run, Input, ReportOptions};

/// A smooth SH3 radiance volume with some spatial detail.
fn sh3_volume(dims: [u32; 3]) -> Vec<f32> {
    let mut v = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let t = (x as f32 * 0.11).sin() + (y as f32 * 0.07).cos() + z as f32 * 0.03;
                for k in 0..9 {
                    for c in 0..3 {
                        let base = if k == 0 {
                            2.0 + 0.5 * t
                        } else {
                            0.3 * (t + k as f32 * 0.7 + c as f32 * 0.2).sin()
                        };
                        v.push(base * (1.0 + 0.1 * c as f32));
                    }
                }
            }
        }
    }
    v
}

fn bench(c: &mut Criterion) {
    let sh3 = Encoding::from_name("sh3").unwrap();
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let dims = [128, 128, 32];
    let src = sh3_volume(dims);
    let mut coeffs = vec![0.0f32; src.len() / 27 * 36];
    Converter::new(&sh3, &rbf).apply_par(&src, &mut coeffs, &|_| {});
    let mut g = c.benchmark_group("pack-128x128x32-ad-rbf");
    g.sample_size(10);
    g.throughput(Throughput::Elements((128 * 128 * 32 * 12) as u64));
    for (name, profile) in [
        ("bc6h-fast", probepack::bc6h::Bc6hProfile::Fast),
        ("bc6h-default", probepack::bc6h::Bc6hProfile::Default),
    ] {
        let o = PackOptions {
            storage: Storage::Bc6h,
            bc6h_profile: profile,
            ..Default::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| black_box(pack(dims, &rbf, &coeffs, &o).unwrap()))
        });
    }
    g.finish();
    let rdims = [32, 32, 8];
    let input = Input::Probes {
        encoding: sh3.clone(),
        coeffs: sh3_volume(rdims),
        dims: rdims,
        valid: None,
        convention: probepack::probe::Convention::canonical(),
    };
    let mut g = c.benchmark_group("report-32x32x8");
    g.sample_size(10);
    g.bench_function("all-encodings-all-storages", |b| {
        b.iter(|| black_box(run(&input, "bench", &ReportOptions::default()).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
