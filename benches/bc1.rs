//! BC1 throughput (Mpix/s on one thread) and quality (RGB PSNR, printed once) of
//! both texpresso profiles, on the data of `spec/anchors.md`:
//! - grace.hdr (256×128) tone-mapped to 8 bits with x / (1 + x) per channel;
//! - a smooth synthetic 64³ RGB volume spanning 1e-3..1e3, log-mapped to 8 bits
//!   with s = (log10 x + 3) / 6, compressed as 64 independent 64×64 slices.
//!
//! Run: `cargo bench --bench bc1 -- --measurement-time 3 --warm-up-time 1`.
//! Data are looked up in `shared/data`, `../shared/data` (relative to the crate) or
//! `$PROBEPACK_DATA`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use probepack::bc1::{decode_bc1_surface, encode_bc1_surface, psnr_8bit, Bc1Profile};
use std::path::PathBuf;

fn data_dir() -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut candidates = vec![root.join("shared/data"), root.join("../shared/data")];
    if let Ok(d) = std::env::var("PROBEPACK_DATA") {
        candidates.insert(0, PathBuf::from(d));
    }
    candidates
        .into_iter()
        .find(|d| d.join("probes/grace.hdr").exists())
        .expect("grace.hdr not found: set PROBEPACK_DATA to the shared data folder")
}

fn quantise(v: f32) -> f32 {
    (v.clamp(0.0, 1.0) * 255.0).round() / 255.0
}

/// grace.hdr tone-mapped with x / (1 + x) and quantised to 8 bits.
fn grace() -> (u32, u32, Vec<[f32; 3]>) {
    let img = image::ImageReader::open(data_dir().join("probes/grace.hdr"))
        .expect("open grace.hdr")
        .decode()
        .expect("decode grace.hdr")
        .to_rgb32f();
    let (w, h) = img.dimensions();
    let px = img
        .pixels()
        .map(|p| p.0.map(|x| quantise(x.max(0.0) / (1.0 + x.max(0.0)))))
        .collect();
    (w, h, px)
}

/// A smooth 64³ volume: per channel x = 10^(−3 + 6 f) with f a smooth function of
/// the texel position in [0, 1]; log-mapped back to f and quantised to 8 bits.
fn volume() -> (u32, u32, Vec<[f32; 3]>) {
    let n = 64usize;
    let mut px = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let (u, v, w) = (
                    x as f64 / (n - 1) as f64,
                    y as f64 / (n - 1) as f64,
                    z as f64 / (n - 1) as f64,
                );
                let f = [
                    (u + v + w) / 3.0,
                    0.5 + 0.5 * (std::f64::consts::PI * (2.0 * u - v)).sin() * (1.0 - 0.5 * w),
                    (0.3 + 0.7 * v * w + 0.2 * u * (1.0 - w)).min(1.0),
                ];
                let value = f.map(|f| 10f64.powf(-3.0 + 6.0 * f));
                px.push(value.map(|x| quantise(((x.log10() + 3.0) / 6.0) as f32)));
            }
        }
    }
    (n as u32, n as u32, px)
}

fn psnr(w: u32, h: u32, px: &[[f32; 3]], profile: Bc1Profile) -> f64 {
    let blocks = encode_bc1_surface(w, h, px, profile).expect("encode");
    let back = decode_bc1_surface(w, h, &blocks).expect("decode");
    let mut sq = 0f64;
    for (a, b) in px.iter().zip(&back) {
        for c in 0..3 {
            let e = (f64::from(a[c]) - f64::from(b[c])) * 255.0;
            sq += e * e;
        }
    }
    psnr_8bit(sq / (3 * px.len()) as f64)
}

/// texpresso's own whole-image API with its default (perceptual) channel weights,
/// on the same 8-bit data: the baseline the anchors were measured with.
fn texpresso_direct(w: u32, h: u32, rgba: &[u8], algorithm: texpresso::Algorithm) -> Vec<u8> {
    let params = texpresso::Params {
        algorithm,
        ..Default::default()
    };
    let slice = (w * h * 4) as usize;
    let per_out = texpresso::Format::Bc1.compressed_size(w as usize, h as usize);
    let mut out = vec![0u8; per_out * (rgba.len() / slice)];
    for (src, dst) in rgba.chunks_exact(slice).zip(out.chunks_exact_mut(per_out)) {
        texpresso::Format::Bc1.compress(src, w as usize, h as usize, params, dst);
    }
    out
}

fn texpresso_direct_psnr(w: u32, h: u32, rgba: &[u8], algorithm: texpresso::Algorithm) -> f64 {
    let blocks = texpresso_direct(w, h, rgba, algorithm);
    let slice = (w * h * 4) as usize;
    let per_out = blocks.len() / (rgba.len() / slice);
    let mut sq = 0f64;
    for (src, enc) in rgba.chunks_exact(slice).zip(blocks.chunks_exact(per_out)) {
        let mut dec = vec![0u8; slice];
        texpresso::Format::Bc1.decompress(enc, w as usize, h as usize, &mut dec);
        for (a, b) in src.chunks_exact(4).zip(dec.chunks_exact(4)) {
            for c in 0..3 {
                let e = f64::from(a[c]) - f64::from(b[c]);
                sq += e * e;
            }
        }
    }
    psnr_8bit(sq / (3 * rgba.len() / 4) as f64)
}

fn bench(c: &mut Criterion) {
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let sets = [("grace", grace()), ("volume64", volume())];
    let mut group = c.benchmark_group("bc1");
    group.sample_size(10);
    for (name, (w, h, px)) in &sets {
        group.throughput(Throughput::Elements(px.len() as u64));
        for profile in Bc1Profile::ALL {
            println!(
                "PSNR {name} {}: {:.2} dB ({} texels)",
                profile.name(),
                psnr(*w, *h, px, profile),
                px.len()
            );
            group.bench_function(format!("{name}/{}", profile.name()), |b| {
                b.iter(|| {
                    one_thread.install(|| encode_bc1_surface(*w, *h, px, profile).expect("encode"))
                })
            });
        }
        let rgba: Vec<u8> = px
            .iter()
            .flat_map(|p| [p[0], p[1], p[2], 1.0].map(|v| (v * 255.0).round() as u8))
            .collect();
        for (label, algorithm) in [
            ("range-fit", texpresso::Algorithm::RangeFit),
            ("cluster-fit", texpresso::Algorithm::ClusterFit),
        ] {
            println!(
                "PSNR {name} texpresso-direct-{label} (perceptual weights): {:.2} dB",
                texpresso_direct_psnr(*w, *h, &rgba, algorithm)
            );
            group.bench_function(format!("{name}/texpresso-direct-{label}"), |b| {
                b.iter(|| texpresso_direct(*w, *h, &rgba, algorithm))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
