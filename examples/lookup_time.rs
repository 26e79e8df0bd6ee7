//! Best-of-N timing of lookups, interleaving encodings so that machine load hits all
//! of them alike (a cross-check of the criterion bench on a busy machine):
//! `cargo run --release --example lookup_time -- ENC...`
use probepack::encoding::Encoding;
use probepack::lookup::Lookup;
use std::hint::black_box;
use std::time::Instant;

fn main() {
    let names: Vec<String> = std::env::args().skip(1).collect();
    let single = probepack::lookup::bench_directions(probepack::lookup::BENCH_DIRECTIONS);
    let batch = probepack::lookup::bench_directions(1 << 20);
    let setups: Vec<(Lookup, Vec<f32>)> = names
        .iter()
        .map(|n| {
            let enc = Encoding::from_name(n).expect("encoding name");
            (Lookup::new(&enc), probepack::lookup::bench_probe(&enc))
        })
        .collect();
    let mut best_s = vec![f64::MAX; names.len()];
    let mut best_b = vec![f64::MAX; names.len()];
    let mut out = vec![[0.0f32; 3]; batch.len()];
    for _round in 0..100 {
        for (k, (lk, p)) in setups.iter().enumerate() {
            // The harness `report` times (`lookup::lookup_ns`): best pass of the round.
            for _ in 0..20 {
                best_s[k] = best_s[k].min(probepack::lookup::time_single_pass(lk, p, &single));
            }
            // Untimed first pass: whatever ran before (another encoding's code, the
            // previous round) must not be charged to this one.
            lk.eval_batch(black_box(p), &batch[..4096], &mut out[..4096]);
            let t = Instant::now();
            lk.eval_batch(black_box(p), &batch, &mut out);
            black_box(&out);
            best_b[k] = best_b[k].min(t.elapsed().as_secs_f64() * 1e9 / batch.len() as f64);
        }
    }
    let r = names.iter().position(|n| n == "sh3");
    for (k, n) in names.iter().enumerate() {
        let (rs, rb) = r.map_or((f64::NAN, f64::NAN), |r| (best_s[r], best_b[r]));
        println!(
            "{n:<14} single {:6.2} ns ({:4.2}x sh3)  batch {:6.3} ns ({:4.2}x sh3)",
            best_s[k],
            best_s[k] / rs,
            best_b[k],
            best_b[k] / rb
        );
    }
}
