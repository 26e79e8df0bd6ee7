//! Encodes one shared HDR map (or `volume64`, the bench's synthetic volume) with BC6H (UF16) for a fixed instruction-count measurement
//! (no timing):
//! `cargo build --release --example bc6h_cost` then
//! `valgrind --tool=callgrind target/release/examples/bc6h_cost grace.hdr default`
//! and subtract the same run with profile `none` (only the image is loaded).
//! Prints a hash of the output bytes (to check that a change keeps them) and the RMSLE.

use probepack::bc6h::metrics::quality;
use probepack::bc6h::{decode_surface, encode_surface, Bc6hProfile, Bc6hVariant, NonFinitePolicy};
use probepack::envmap::{EnvMap, Layout};
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("grace.hdr", |s| s.as_str());
    let profile = match args.get(2).map_or("default", |s| s.as_str()) {
        "fast" => Some(Bc6hProfile::Fast),
        "default" => Some(Bc6hProfile::Default),
        "best" => Some(Bc6hProfile::Best),
        "none" => None,
        p => panic!("profile {p}: fast, default, best or none"),
    };
    let (w, h, px) = if name == "volume64" {
        volume()
    } else {
        let path = format!(
            "{}/../shared/data/probes/{name}",
            env!("CARGO_MANIFEST_DIR")
        );
        let (map, _) =
            EnvMap::read(Path::new(&path), Default::default()).unwrap_or_else(|e| panic!("{e}"));
        let Layout::LatLong { width, height } = map.layout() else {
            panic!("{path}: not a lat-long map");
        };
        (width, height, map.texels().to_vec())
    };
    let Some(profile) = profile else {
        println!("{w}x{h}");
        return;
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (blocks, _) = pool
        .install(|| {
            encode_surface(
                w,
                h,
                &px,
                Bc6hVariant::Unsigned,
                profile,
                NonFinitePolicy::Error,
                name,
            )
        })
        .unwrap();
    // FNV-1a over the output bytes.
    let hash = blocks.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let dec = decode_surface(w, h, &blocks, Bc6hVariant::Unsigned).unwrap();
    let q = quality(w, h, &px, &dec).unwrap();
    println!(
        "{w}x{h} {profile:?} hash {hash:016x} RMSLE {:.5} RMSE log2 {:.4} worst block {:.3}",
        q.rmsle, q.rmse_log2, q.worst_block_rmse_log2
    );
}

/// The bench's synthetic volume (`benches/bc6h.rs`, `volume`): 64 slices of 64×64,
/// log10 of each channel a smooth function spanning -3..3, stacked vertically.
fn volume() -> (usize, usize, Vec<[f32; 3]>) {
    let n = 64;
    let mut px = Vec::with_capacity(n * n * n);
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let (fx, fy, fz) = (x as f64 / 63.0, y as f64 / 63.0, z as f64 / 63.0);
                let mut p = [0f32; 3];
                for (c, v) in p.iter_mut().enumerate() {
                    let ph = c as f64 * 2.1;
                    let s = ((fx * 2.0 + fy * 1.3 + fz * 0.7 + 0.2 * c as f64)
                        * std::f64::consts::PI
                        + ph)
                        .sin()
                        * ((fy * 1.1 - fz * 1.7) * std::f64::consts::PI + ph).cos();
                    *v = 10f64.powf(3.0 * s) as f32;
                }
                px.push(p);
            }
        }
    }
    (n, n * n, px)
}
