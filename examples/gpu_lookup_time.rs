//! GPU cost of the shipped lookup shaders: the time of one compute pass of many
//! `probe_lookup` calls per encoding × storage on the adapter at hand (lavapipe where
//! there is no GPU), variants interleaved in one process, best and median of the rounds,
//! and the ratio to `sh3` in the same storage measured in the same run, beside the
//! shader's static counts from naga's IR (texture fetches, ALU operations; loop bodies
//! count once).
//!
//! `cargo run --release --example gpu_lookup_time [-- LOOKUPS ROUNDS]`
//! (defaults 32768 lookups, 5 rounds). Packs `fixtures/room/room.json` (18×10×18
//! probes) with `pack`'s library API; queries are random positions inside the volume
//! with random normals, the same for every variant.

#[path = "../tests/gpu/harness.rs"]
mod harness;

use probepack::bc1::{Bc1Profile, Transfer};
use probepack::bc6h::Bc6hProfile;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{PackOptions, Storage};
use std::path::Path;
use std::time::Instant;

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");
const ENCODINGS: [&str; 7] = [
    "sh3",
    "sh2",
    "ambient-cube",
    "ad-rbf",
    "ad-ycocg",
    "sg12",
    "ad-rgb",
];
const STORAGES: [Storage; 2] = [Storage::Bc6h, Storage::Rgba16f];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lookups: usize = args.get(1).map_or(1 << 15, |s| s.parse().expect("LOOKUPS"));
    let rounds: usize = args.get(2).map_or(5, |s| s.parse().expect("ROUNDS"));
    let gpu = match harness::gpu() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no usable GPU adapter: {e}");
            std::process::exit(2);
        }
    };
    println!("adapter: {}", gpu.name);
    let dir = std::env::temp_dir().join(format!("probepack-gpu-time-{}", std::process::id()));
    let mut variants = Vec::new();
    for storage in STORAGES {
        for enc in ENCODINGS {
            let opts = PackFileOptions {
                from: None,
                read: Default::default(),
                encoding: enc.parse().unwrap(),
                pack: PackOptions {
                    storage,
                    bc6h_profile: Bc6hProfile::Fast,
                    bc1_profile: Bc1Profile::RangeFit,
                    bc1_transfer: Transfer::Linear,
                },
                container: probepack::container::ContainerKind::Dds,
                profile: probepack::pack::Profile::Fast,
                directions: 16,
                budget: None,
                candidates: Vec::new(),
                per_brick: None,
                signal: None,
                nonnegative: false,
            };
            let d = dir.join(format!("{enc}-{}", storage.name()));
            let (path, _) = pack_file(Path::new(ROOM), &d, "v", &opts, &|_| {}).expect("pack");
            variants.push((enc, storage, harness::bind(&gpu, &path)));
        }
    }
    // Random positions inside the volume (18×10×18 probes, spacing 0.5, origin −0.25),
    // random unit normals.
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let m = &variants[0].2.manifest;
    let (dims, origin, spacing) = (m.dims, m.origin, m.spacing);
    let mut queries = Vec::with_capacity(lookups);
    while queries.len() < lookups {
        let p = [0, 1, 2].map(|a| origin[a] + next() * (dims[a] - 1) as f32 * spacing[a]);
        let n = [0; 3].map(|_| next() * 2.0 - 1.0);
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        if l > 0.1 && l <= 1.0 {
            queries.push((p, n.map(|v| v / l)));
        }
    }
    let batches: Vec<_> = variants
        .iter()
        .map(|(_, _, b)| harness::batch(&gpu, b, &queries))
        .collect();
    // Warm up: the driver compiles each pipeline's variant on first use.
    for ((_, _, b), batch) in variants.iter().zip(&batches) {
        harness::dispatch(&gpu, b, batch, false);
    }
    let mut times = vec![Vec::new(); variants.len()];
    for _ in 0..rounds {
        for (i, ((_, _, b), batch)) in variants.iter().zip(&batches).enumerate() {
            let t = Instant::now();
            harness::dispatch(&gpu, b, batch, false);
            times[i].push(t.elapsed().as_secs_f64());
        }
    }
    println!("{lookups} lookups per pass, {rounds} rounds, interleaved; ns per lookup");
    println!("| storage | encoding | textures | fetches | ALU ops | best ns | median ns | best / sh3 | median / sh3 |");
    println!("|---|---|---|---|---|---|---|---|---|");
    let stat = |t: &Vec<f64>| {
        let mut v = t.clone();
        v.sort_by(f64::total_cmp);
        (v[0], v[v.len() / 2])
    };
    for (i, (enc, storage, b)) in variants.iter().enumerate() {
        let base = variants
            .iter()
            .position(|(e, s, _)| *e == "sh3" && s == storage)
            .unwrap();
        let (best, med) = stat(&times[i]);
        let (b0, m0) = stat(&times[base]);
        let ns = |t: f64| t * 1e9 / lookups as f64;
        let c = b.spec.static_counts().expect("counts");
        println!(
            "| {} | {enc} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} |",
            storage.name(),
            b.manifest.textures.len(),
            c.texture_fetches,
            c.alu_ops,
            ns(best),
            ns(med),
            best / b0,
            med / m0
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
