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
//! with random normals, the same for every variant. The timing is the library's
//! (`probepack::gpu::Gpu::time_passes`, the harness of `report`'s `gpu ns` column).

use probepack::gpu::{best_and_median, random_queries, Gpu};
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{Layout, Profile, Storage};
use std::path::Path;

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");
const ENCODINGS: [(&str, Layout); 10] = [
    ("sh3", Layout::PerLobe),
    ("sh2", Layout::PerLobe),
    ("ambient-cube", Layout::PerLobe),
    ("ad-rbf", Layout::PerLobe),
    ("ad-rbf", Layout::Antipodal),
    ("ad-ycocg", Layout::PerLobe),
    ("ad-ycocg", Layout::Antipodal),
    ("sg12", Layout::PerLobe),
    ("ad-rgb", Layout::PerLobe),
    ("ad-rgb", Layout::Antipodal),
];
const STORAGES: [Storage; 2] = [Storage::Bc6h, Storage::Rgba16f];

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let lookups: usize = args.get(1).map_or(1 << 15, |s| s.parse().expect("LOOKUPS"));
    let rounds: usize = args.get(2).map_or(5, |s| s.parse().expect("ROUNDS"));
    let gpu = match Gpu::new() {
        Ok(g) => g,
        Err(e) => {
            eprintln!("no usable GPU adapter: {e}");
            std::process::exit(2);
        }
    };
    println!("adapter: {}", gpu.name());
    let dir = std::env::temp_dir().join(format!("probepack-gpu-time-{}", std::process::id()));
    let mut variants = Vec::new();
    for storage in STORAGES {
        for (enc, layout) in ENCODINGS {
            let opts = PackFileOptions {
                directions: 16,
                layout,
                ..PackFileOptions::new(enc.parse().unwrap(), storage, Profile::Fast)
            };
            let d = dir.join(format!("{enc}-{}-{}", storage.name(), layout.name()));
            let (path, _) = pack_file(Path::new(ROOM), &d, "v", &opts, &|_| {}).expect("pack");
            let (b, spec, m) = gpu.bind_manifest(&path).expect("bind");
            variants.push((enc, storage, b, spec, m, layout));
        }
    }
    // Random positions inside the volume, random unit normals.
    let m = &variants[0].4;
    let place = probepack::shader::VolumePlacement {
        origin: m.origin,
        spacing: m.spacing,
        dims: m.dims,
    };
    let queries = random_queries(&place, lookups, probepack::gpu::cost::GPU_QUERY_SEED);
    let batches: Vec<_> = variants
        .iter()
        .map(|v| gpu.batch(&v.2, &queries).expect("batch"))
        .collect();
    let passes: Vec<_> = variants.iter().map(|v| &v.2).zip(&batches).collect();
    let times = gpu.time_passes(&passes, rounds).expect("timed passes");
    println!("{lookups} lookups per pass, {rounds} rounds, interleaved; ns per lookup");
    println!("| storage | encoding | layout | textures | fetches | ALU ops | best ns | median ns | best / sh3 | median / sh3 |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let stat = |t: &Vec<f64>| best_and_median(t);
    for (i, (enc, storage, _, spec, m, layout)) in variants.iter().enumerate() {
        let base = variants
            .iter()
            .position(|v| v.0 == "sh3" && v.1 == *storage)
            .unwrap();
        let (best, med) = stat(&times[i]);
        let (b0, m0) = stat(&times[base]);
        let ns = |t: f64| t * 1e9 / lookups as f64;
        let c = spec.static_counts().expect("counts");
        println!(
            "| {} | {enc} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.2} |",
            storage.name(),
            layout.name(),
            m.textures.len(),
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
