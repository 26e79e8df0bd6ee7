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

/// Per texture and slice, the RGBA16F bytes intel_tex_2 encodes: the texels `pack`
/// maps (`pack`'s value mapping of each texture), slice by slice.
fn intel_surfaces(
    dims: [u32; 3],
    prep: &probepack::pack::pipeline::Prepared,
    packed: &[probepack::pack::PackedTexture],
) -> Vec<Vec<u8>> {
    let cpp = prep.stored_cpp;
    let per = (dims[0] * dims[1]) as usize;
    let mut out = Vec::new();
    for t in packed {
        let mapped: Vec<[f32; 3]> = prep
            .stored
            .chunks_exact(cpp)
            .map(|p| {
                let v = t.slot.channels.map(|c| c.map_or(0.0, |i| p[i]));
                [0, 1, 2].map(|c| t.map.encode_value(v[c], c))
            })
            .collect();
        for z in 0..dims[2] as usize {
            let mut bytes = Vec::with_capacity(per * 8);
            for px in &mapped[z * per..(z + 1) * per] {
                for v in [px[0], px[1], px[2], 0.0] {
                    bytes.extend_from_slice(&half::f16::from_f32(v).to_le_bytes());
                }
            }
            out.push(bytes);
        }
    }
    out
}

fn room_bench(c: &mut Criterion) {
    let (dims, prep) = room_prepared();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (prep, pool) = (&prep, &pool);
    let ours = |profile: probepack::pack::Profile| {
        let o =
            PackOptions::with_profile(Storage::Bc6h, profile, probepack::pack::Transfer::Linear);
        move || pool.install(|| prep.pack(dims, &o).unwrap())
    };
    let (packed, _) = ours(probepack::pack::Profile::Default)();
    let surfaces = intel_surfaces(dims, prep, &packed);
    let intel = |which: &'static str| {
        let settings = match which {
            "fast" => intel_tex_2::bc6h::fast_settings(),
            "basic" => intel_tex_2::bc6h::basic_settings(),
            _ => intel_tex_2::bc6h::slow_settings(),
        };
        let surfaces = &surfaces;
        move || {
            surfaces
                .iter()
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
                .collect::<Vec<_>>()
        }
    };
    let texels = (dims[0] * dims[1] * dims[2]) as f64 * packed.len() as f64;
    // At least 0.5 s and one run each: Mtexel/s.
    fn rate(texels: f64, f: &dyn Fn()) -> f64 {
        let start = std::time::Instant::now();
        let mut runs = 0;
        while runs < 1 || start.elapsed().as_secs_f64() < 0.5 {
            f();
            runs += 1;
        }
        texels * runs as f64 / start.elapsed().as_secs_f64() / 1e6
    }
    let fast = ours(probepack::pack::Profile::Fast);
    let default = ours(probepack::pack::Profile::Default);
    let (i_fast, i_basic, i_slow) = (intel("fast"), intel("basic"), intel("slow"));
    let rows: [(&str, &dyn Fn()); 5] = [
        ("pack bc6h fast", &|| drop(black_box(fast()))),
        ("pack bc6h default", &|| drop(black_box(default()))),
        ("intel fast", &|| drop(black_box(i_fast()))),
        ("intel basic", &|| drop(black_box(i_basic()))),
        ("intel slow", &|| drop(black_box(i_slow()))),
    ];
    let speeds: Vec<f64> = rows.iter().map(|(_, f)| rate(texels, *f)).collect();
    println!(
        "| room ad-rbf irradiance, {} textures | Mtexel/s (1 thread) | ratio to intel fast |",
        packed.len()
    );
    println!("|---|---|---|");
    for ((name, _), s) in rows.iter().zip(&speeds) {
        println!("| {name} | {s:.3} | {:.3} |", s / speeds[2]);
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
