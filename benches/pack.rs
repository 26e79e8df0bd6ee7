//! Packing a 128×128×32 `ad-rbf` volume to BC6H, the full report of a 32×32×8
//! volume over every default encoding × storage (issue goals: figures in README), and
//! `pack`'s BC6H path on the room's `ad-rbf` irradiance textures against intel_tex_2
//! on the same mapped texels, one thread each, in the same run (a table first, then
//! criterion's group `pack-room-ad-rbf-1-thread`).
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

/// The room fixture's irradiance in `ad-rbf`, prepared as `pack` prepares it.
fn room_prepared() -> ([u32; 3], probepack::pack::pipeline::Prepared) {
    let room = format!("{}/fixtures/room/room.json", env!("CARGO_MANIFEST_DIR"));
    let l = probepack::io::read(std::path::Path::new(&room), None, &Default::default()).unwrap();
    let meta = probepack::pack::pipeline::volume_meta(&l.data);
    let (dims, valid) = (meta.dims, meta.valid);
    let data =
        probepack::signal::to_signal(l.data, probepack::signal::StoredSignal::Irradiance).unwrap();
    let sh3 = Encoding::from_name("sh3").unwrap();
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let src = &data.set().coeffs;
    let mut c = vec![0.0f32; src.len() / 27 * 36];
    Converter::new(&sh3, &rbf).apply_many_f32(src, &mut c);
    let prep = probepack::pack::pipeline::prepare(&rbf, &c, dims, valid.as_deref());
    (dims, prep)
}

/// Per texture, the texels `pack` maps (its value mapping of each texture).
fn mapped_textures(
    prep: &probepack::pack::pipeline::Prepared,
    packed: &[probepack::pack::PackedTexture],
) -> Vec<Vec<[f32; 3]>> {
    packed
        .iter()
        .map(|t| {
            prep.stored
                .chunks_exact(prep.stored_cpp)
                .map(|p| {
                    let v = t.slot.channels.map(|c| c.map_or(0.0, |i| p[i]));
                    [0, 1, 2].map(|c| t.map.encode_value(v[c], c))
                })
                .collect()
        })
        .collect()
}

/// One encoder's output: per texture, per slice, the BC6H UF16 blocks.
type Blocks = Vec<Vec<Vec<u8>>>;

/// Mean over probes of `sqrt(Σ (decoded − stored)²) / ℓ_p` over the probe's
/// coefficients (ℓ_p its largest magnitude), from the blocks by hand.
fn coeff_rel_err(
    dims: [u32; 3],
    prep: &probepack::pack::pipeline::Prepared,
    packed: &[probepack::pack::PackedTexture],
    blocks: &Blocks,
) -> f64 {
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let per = (dims[0] * dims[1]) as usize;
    let mut se = vec![0.0f64; n];
    for (t, tex) in packed.iter().zip(blocks) {
        for (z, b) in tex.iter().enumerate() {
            let d = probepack::bc6h::decode_surface(
                dims[0] as usize,
                dims[1] as usize,
                b,
                probepack::bc6h::Bc6hVariant::Unsigned,
            )
            .unwrap();
            for (k, px) in d.iter().enumerate() {
                let p = z * per + k;
                for (c, ch) in t.slot.channels.iter().enumerate() {
                    if let Some(i) = ch {
                        let v = f64::from(t.map.decode_value(px[c], c));
                        se[p] += (v - f64::from(prep.stored[p * prep.stored_cpp + i])).powi(2);
                    }
                }
            }
        }
    }
    let mut sum = 0.0;
    for (p, e) in se.iter().enumerate() {
        let l = prep.stored[p * prep.stored_cpp..(p + 1) * prep.stored_cpp]
            .iter()
            .fold(0.0f64, |m, &v| m.max(f64::from(v).abs()));
        sum += if l > 0.0 { e.sqrt() / l } else { 0.0 };
    }
    sum / n as f64
}

fn room_bench(c: &mut Criterion) {
    use probepack::bc6h::{Bc6hMeasure, Bc6hProfile, Bc6hSettings, Bc6hVariant, NonFinitePolicy};
    let (dims, prep) = room_prepared();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (prep, pool) = (&prep, &pool);
    let per = (dims[0] * dims[1]) as usize;
    let slices = dims[2] as usize;
    // `pack` itself (linear measure, probe importance, per-block search).
    let ours = |profile: probepack::pack::Profile| {
        let o =
            PackOptions::with_profile(Storage::Bc6h, profile, probepack::pack::Transfer::Linear);
        move || -> Blocks {
            let (t, _) = pool.install(|| prep.pack(dims, &o).unwrap());
            t.iter()
                .map(|t| {
                    let d = &t.texture.as_ref().unwrap().data;
                    d.chunks(d.len() / slices).map(<[u8]>::to_vec).collect()
                })
                .collect()
        }
    };
    let (packed, _) = prep
        .pack(
            dims,
            &PackOptions::with_profile(
                Storage::Bc6h,
                probepack::pack::Profile::Default,
                probepack::pack::Transfer::Linear,
            ),
        )
        .unwrap();
    let mapped = mapped_textures(prep, &packed);
    // The same mapped texels through the log measure's 16-blocks-in-lanes search.
    let log = |profile: Bc6hProfile| {
        let mapped = &mapped;
        move || -> Blocks {
            let s = Bc6hSettings {
                variant: Bc6hVariant::Unsigned,
                profile,
                measure: Bc6hMeasure::Log,
                non_finite: NonFinitePolicy::Reject,
            };
            pool.install(|| {
                mapped
                    .iter()
                    .map(|m| {
                        (0..slices)
                            .map(|z| {
                                probepack::bc6h::encode_surface_with(
                                    dims[0] as usize,
                                    dims[1] as usize,
                                    &m[z * per..(z + 1) * per],
                                    &s,
                                    "room",
                                )
                                .unwrap()
                                .0
                            })
                            .collect()
                    })
                    .collect()
            })
        }
    };
    // intel_tex_2 on the same texels as RGBA16F.
    let rgba: Vec<Vec<Vec<u8>>> = mapped
        .iter()
        .map(|m| {
            (0..slices)
                .map(|z| {
                    let mut bytes = Vec::with_capacity(per * 8);
                    for px in &m[z * per..(z + 1) * per] {
                        for v in [px[0], px[1], px[2], 0.0] {
                            bytes.extend_from_slice(&half::f16::from_f32(v).to_le_bytes());
                        }
                    }
                    bytes
                })
                .collect()
        })
        .collect();
    let intel = |which: &'static str| {
        let settings = match which {
            "fast" => intel_tex_2::bc6h::fast_settings(),
            "basic" => intel_tex_2::bc6h::basic_settings(),
            _ => intel_tex_2::bc6h::slow_settings(),
        };
        let rgba = &rgba;
        move || -> Blocks {
            rgba.iter()
                .map(|t| {
                    t.iter()
                        .map(|d| {
                            intel_tex_2::bc6h::compress_blocks(
                                &settings,
                                &intel_tex_2::RgbaSurface {
                                    data: d,
                                    width: dims[0],
                                    height: dims[1],
                                    stride: dims[0] * 8,
                                },
                            )
                        })
                        .collect()
                })
                .collect()
        }
    };
    let texels = (per * slices * packed.len()) as f64;
    // At least 0.5 s and one run each: Mtexel/s.
    fn rate(texels: f64, f: &dyn Fn() -> Blocks) -> f64 {
        let start = std::time::Instant::now();
        let mut runs = 0;
        while runs < 1 || start.elapsed().as_secs_f64() < 0.5 {
            black_box(f());
            runs += 1;
        }
        texels * runs as f64 / start.elapsed().as_secs_f64() / 1e6
    }
    let (fast, default) = (
        ours(probepack::pack::Profile::Fast),
        ours(probepack::pack::Profile::Default),
    );
    let (log_fast, log_default) = (log(Bc6hProfile::Fast), log(Bc6hProfile::Default));
    let (i_fast, i_basic, i_slow) = (intel("fast"), intel("basic"), intel("slow"));
    let rows: [(&str, &dyn Fn() -> Blocks); 7] = [
        ("intel fast", &i_fast),
        ("intel basic", &i_basic),
        ("intel slow", &i_slow),
        ("pack bc6h fast (linear, weighted)", &fast),
        ("pack bc6h default (linear, weighted)", &default),
        ("log measure fast (lanes)", &log_fast),
        ("log measure default (lanes)", &log_default),
    ];
    let speeds: Vec<f64> = rows.iter().map(|(_, f)| rate(texels, *f)).collect();
    println!(
        "| room ad-rbf irradiance, {} textures | Mtexel/s (1 thread) | ratio to intel fast | coefficient error / level (mean over probes) |",
        packed.len()
    );
    println!("|---|---|---|---|");
    for ((name, f), s) in rows.iter().zip(&speeds) {
        let e = coeff_rel_err(dims, prep, &packed, &f());
        println!("| {name} | {s:.3} | {:.3} | {e:.5} |", s / speeds[0]);
    }
    let mut g = c.benchmark_group("pack-room-ad-rbf-1-thread");
    g.sample_size(10);
    g.throughput(Throughput::Elements(texels as u64));
    for (name, f) in rows {
        g.bench_function(name, |b| b.iter(f));
    }
    g.finish();
}

criterion_group!(benches, bench, room_bench);
criterion_main!(benches);
