//! BC6H encode throughput (1 thread) and quality: our Fast/Default/Best against
//! intel_tex_2 fast/basic/slow on grace, pisa, uffizi and a smooth synthetic 64³ volume
//! spanning 1e-3..1e3, all UF16, decoded with bcdec_rs.
//!
//! Run: `cargo bench --bench bc6h -- --measurement-time 3 --warm-up-time 1`
//! A table (Mpix/s, ratio to intel_tex_2 fast, RMSLE, RMSE log2, worst block) is printed
//! first from its own timing loop; criterion's groups follow.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use half::f16;
use probepack::bc6h::metrics::quality;
use probepack::bc6h::{decode_surface, encode_surface, Bc6hProfile, Bc6hVariant, NonFinitePolicy};
use probepack::envmap::{EnvMap, Layout};
use std::path::Path;
use std::time::Instant;

struct Image {
    name: &'static str,
    w: usize,
    h: usize,
    px: Vec<[f32; 3]>,
    /// RGBA f16 bytes for intel_tex_2.
    rgba16: Vec<u8>,
}

fn rgba16(px: &[[f32; 3]]) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(px.len() * 8);
    for p in px {
        for v in [p[0], p[1], p[2], 1.0] {
            bytes.extend_from_slice(&f16::from_f32(v).to_bits().to_le_bytes());
        }
    }
    bytes
}

fn load(name: &'static str) -> Image {
    let path = format!(
        "{}/../shared/data/probes/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let (map, _) =
        EnvMap::read(Path::new(&path), Default::default()).unwrap_or_else(|e| panic!("{e}"));
    let Layout::LatLong {
        width: w,
        height: h,
    } = map.layout()
    else {
        panic!("{path}: not a lat-long map");
    };
    let px = map.texels().to_vec();
    Image {
        name,
        w,
        h,
        rgba16: rgba16(&px),
        px,
    }
}

#[path = "common/bc6h_inputs.rs"]
mod inputs;

fn volume() -> Image {
    let (w, h, px) = inputs::volume();
    Image {
        name: "volume64",
        w,
        h,
        rgba16: rgba16(&px),
        px,
    }
}

fn room_lobes() -> Image {
    let (w, h, px) = inputs::room_lobes();
    Image {
        name: "room ad-rbf lobes",
        w,
        h,
        rgba16: rgba16(&px),
        px,
    }
}

#[derive(Clone, Copy)]
enum Enc {
    Ours(Bc6hProfile),
    Intel(&'static str),
}

impl Enc {
    fn name(&self) -> String {
        match self {
            Enc::Ours(p) => format!("ours {p:?}"),
            Enc::Intel(s) => format!("intel {s}"),
        }
    }
    /// Encodes `img`; ours on the 1-thread `pool` (intel_tex_2 is single-threaded).
    fn run(&self, img: &Image, pool: &rayon::ThreadPool) -> Vec<u8> {
        match *self {
            Enc::Ours(p) => pool.install(|| {
                encode_surface(
                    img.w,
                    img.h,
                    &img.px,
                    Bc6hVariant::Unsigned,
                    p,
                    NonFinitePolicy::Reject,
                    img.name,
                )
                .unwrap()
                .0
            }),
            Enc::Intel(s) => {
                let settings = match s {
                    "fast" => intel_tex_2::bc6h::fast_settings(),
                    "basic" => intel_tex_2::bc6h::basic_settings(),
                    _ => intel_tex_2::bc6h::slow_settings(),
                };
                let surface = intel_tex_2::RgbaSurface {
                    data: &img.rgba16,
                    width: img.w as u32,
                    height: img.h as u32,
                    stride: (img.w * 8) as u32,
                };
                intel_tex_2::bc6h::compress_blocks(&settings, &surface)
            }
        }
    }
}

const ENCODERS: [Enc; 6] = [
    Enc::Ours(Bc6hProfile::Fast),
    Enc::Ours(Bc6hProfile::Default),
    Enc::Ours(Bc6hProfile::Best),
    Enc::Intel("fast"),
    Enc::Intel("basic"),
    Enc::Intel("slow"),
];

fn mpix_per_s(enc: Enc, img: &Image, pool: &rayon::ThreadPool) -> f64 {
    // At least 0.5 s and at least one run.
    let start = Instant::now();
    let mut runs = 0;
    while runs < 1 || start.elapsed().as_secs_f64() < 0.5 {
        std::hint::black_box(enc.run(img, pool));
        runs += 1;
    }
    (img.w * img.h * runs) as f64 / start.elapsed().as_secs_f64() / 1e6
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let images = [
        load("grace.hdr"),
        load("pisa.hdr"),
        load("uffizi.hdr"),
        volume(),
        room_lobes(),
    ];
    println!("| image | encoder | Mpix/s (1 thread) | ratio to intel fast | RMSLE | RMSE log2 | worst block RMSE log2 |");
    println!("|---|---|---|---|---|---|---|");
    for img in &images {
        let intel_fast = mpix_per_s(Enc::Intel("fast"), img, &pool);
        for enc in ENCODERS {
            let speed = if matches!(enc, Enc::Intel("fast")) {
                intel_fast
            } else {
                mpix_per_s(enc, img, &pool)
            };
            let blocks = enc.run(img, &pool);
            let dec = decode_surface(img.w, img.h, &blocks, Bc6hVariant::Unsigned).unwrap();
            let q = quality(img.w, img.h, &img.px, &dec).unwrap();
            println!(
                "| {} | {} | {:.2} | {:.3} | {:.5} | {:.4} | {:.3} |",
                img.name,
                enc.name(),
                speed,
                speed / intel_fast,
                q.rmsle,
                q.rmse_log2,
                q.worst_block_rmse_log2
            );
        }
    }
    for img in &images {
        let mut g = c.benchmark_group(format!("bc6h/{}", img.name));
        g.sample_size(10);
        g.throughput(Throughput::Elements((img.w * img.h) as u64));
        for enc in ENCODERS {
            // Best takes seconds per image: timed in the table above, and by criterion
            // on grace only, to keep the run short.
            if matches!(enc, Enc::Ours(Bc6hProfile::Best)) && img.name != "grace.hdr" {
                continue;
            }
            g.bench_function(enc.name(), |b| b.iter(|| enc.run(img, &pool)));
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
