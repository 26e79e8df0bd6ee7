//! Encodes one shared HDR map (or `volume64` or `room-lobes`, the bench's synthetic
//! volume and the room's `ad-rbf` lobe textures) with BC6H (UF16) for a fixed
//! instruction-count measurement:
//! `cargo build --release --example bc6h_cost` then
//! `valgrind --tool=callgrind target/release/examples/bc6h_cost grace.hdr default`
//! and subtract the same run with profile `none` (only the image is loaded).
//! Prints a hash of the output bytes (to check that a change keeps them) and the RMSLE.
//! Profiles `intel-fast`, `intel-basic` and `intel-slow` run the peer instead.
//!
//! With a third argument ROUNDS it also times the encoder against intel_tex_2 `fast`
//! on one thread: ROUNDS interleaved rounds of each, best of each (a quick, steady
//! ratio on a loaded machine; the criterion bench `benches/bc6h.rs` is the record), and
//! the median and quartiles of the per-round ratios (steadier than the best when the
//! load from neighbours comes and goes):
//! `cargo run --release --example bc6h_cost -- volume64 default 20`.

use probepack::bc6h::metrics::quality;
use probepack::bc6h::{decode_surface, encode_surface, Bc6hProfile, Bc6hVariant, NonFinitePolicy};
use probepack::envmap::{EnvMap, Layout};
use std::path::Path;

#[path = "../benches/common/bc6h_inputs.rs"]
mod inputs;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("grace.hdr", |s| s.as_str());
    let profile = match args.get(2).map_or("default", |s| s.as_str()) {
        "fast" => Some(Bc6hProfile::Fast),
        "default" => Some(Bc6hProfile::Default),
        "best" => Some(Bc6hProfile::Best),
        "none" => None,
        "intel-fast" | "intel-basic" | "intel-slow" => None,
        p => {
            panic!("profile {p}: fast, default, best, intel-fast, intel-basic, intel-slow or none")
        }
    };
    let intel = args.get(2).and_then(|s| s.strip_prefix("intel-"));
    let (w, h, px) = if name == "volume64" {
        inputs::volume()
    } else if name == "room-lobes" {
        inputs::room_lobes()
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
    // The peer's input: the same texels as RGBA f16, alpha 1.
    let mut rgba = Vec::with_capacity(px.len() * 8);
    for p in &px {
        for v in [p[0], p[1], p[2], 1.0] {
            rgba.extend_from_slice(&half::f16::from_f32(v).to_bits().to_le_bytes());
        }
    }
    let peer = |settings: &str| {
        let settings = match settings {
            "fast" => intel_tex_2::bc6h::fast_settings(),
            "basic" => intel_tex_2::bc6h::basic_settings(),
            _ => intel_tex_2::bc6h::slow_settings(),
        };
        let surface = intel_tex_2::RgbaSurface {
            data: &rgba,
            width: w as u32,
            height: h as u32,
            stride: (w * 8) as u32,
        };
        intel_tex_2::bc6h::compress_blocks(&settings, &surface)
    };
    if let Some(settings) = intel {
        report(w, h, &px, &peer(settings), "intel");
        return;
    }
    let Some(profile) = profile else {
        println!("{w}x{h}");
        return;
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let ours = || {
        pool.install(|| {
            encode_surface(
                w,
                h,
                &px,
                Bc6hVariant::Unsigned,
                profile,
                NonFinitePolicy::Reject,
                name,
            )
        })
        .unwrap()
        .0
    };
    report(w, h, &px, &ours(), &format!("{profile:?}"));
    if let Some(rounds) = args.get(3) {
        let rounds: usize = rounds.parse().expect("ROUNDS: a count");
        let (mut best_ours, mut best_peer) = (f64::INFINITY, f64::INFINITY);
        let mut ratios = Vec::with_capacity(rounds);
        for _ in 0..rounds {
            let t = std::time::Instant::now();
            std::hint::black_box(ours());
            let a = t.elapsed().as_secs_f64();
            let t = std::time::Instant::now();
            std::hint::black_box(peer("fast"));
            let b = t.elapsed().as_secs_f64();
            best_ours = best_ours.min(a);
            best_peer = best_peer.min(b);
            ratios.push(b / a);
        }
        ratios.sort_by(f64::total_cmp);
        let q = |f: f64| ratios[((ratios.len() - 1) as f64 * f).round() as usize];
        let mpix = (w * h) as f64 / 1e6;
        println!(
            "best of {rounds}: {profile:?} {:.2} Mpix/s, intel fast {:.2} Mpix/s, ratio {:.3}",
            mpix / best_ours,
            mpix / best_peer,
            best_peer / best_ours
        );
        println!(
            "per-round ratio: median {:.3}, quartiles {:.3} {:.3}",
            q(0.5),
            q(0.25),
            q(0.75)
        );
    }
}

/// Prints the FNV-1a hash of `blocks` and their quality against `px`.
fn report(w: usize, h: usize, px: &[[f32; 3]], blocks: &[u8], what: &str) {
    let hash = blocks.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    });
    let dec = decode_surface(w, h, blocks, Bc6hVariant::Unsigned).unwrap();
    let q = quality(w, h, px, &dec).unwrap();
    println!(
        "{w}x{h} {what} hash {hash:016x} RMSLE {:.5} RMSE log2 {:.4} worst block {:.3}",
        q.rmsle, q.rmse_log2, q.worst_block_rmse_log2
    );
}
