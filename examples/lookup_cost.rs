//! Runs lookups for a fixed instruction-count measurement (no timing):
//! `cargo build --release --example lookup_cost` then
//! `valgrind --tool=callgrind target/release/examples/lookup_cost ENCODING single|batch N`
//! and subtract the same run with mode `none` (only the directions are generated).
//! Directions as in `benches/lookup.rs`.

use probepack::encoding::Encoding;
use probepack::lookup::Lookup;
use std::hint::black_box;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let enc = Encoding::from_name(&args[1]).expect("encoding name");
    let n: usize = args[3].parse().expect("count");
    let lk = Lookup::new(&enc);
    let probe: Vec<f32> = (0..enc.coeffs_per_probe())
        .map(|i| (i as f32 * 0.37).sin())
        .collect();
    let dirs = probepack::lookup::bench_directions(n);
    let mut acc = [0.0f32; 3];
    if args[2] == "single" {
        for d in &dirs {
            // All three channels, so that none is optimised away.
            let v = lk.eval(black_box(&probe), black_box(*d));
            for c in 0..3 {
                acc[c] += v[c];
            }
        }
    } else if args[2] == "batch" {
        let mut out = vec![[0.0f32; 3]; n];
        lk.eval_batch(black_box(&probe), &dirs, &mut out);
        acc = black_box(&out)[n / 2];
    } else {
        acc[0] = black_box(&dirs)[n / 2][0];
    }
    println!("{:?}", acc);
}
