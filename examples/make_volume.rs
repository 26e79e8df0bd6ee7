//! Writes a synthetic SH3 `PPVOL` volume of any size without holding it in memory, for
//! the streaming benchmarks (`benches/convert_vs_cp.sh`).
//!
//! `cargo run --release --example make_volume -- NX NY NZ OUT.ppvol`
//!
//! Probes: a smooth ambient term plus deterministic noise in the higher bands, all valid.

use probepack::io::native_bin::Header;
use probepack::probe::{AxisOrder, Convention};
use std::io::Write;

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    if a.len() != 4 {
        eprintln!("usage: make_volume NX NY NZ OUT.ppvol");
        std::process::exit(2);
    }
    let dims: [u32; 3] = [0, 1, 2].map(|i| a[i].parse().expect("a whole number"));
    let count = dims.iter().map(|&d| d as usize).product::<usize>();
    let h = Header {
        is_volume: true,
        has_positions: false,
        dims,
        origin: [0.0; 3],
        spacing: [0.5; 3],
        encoding: "sh3".into(),
        axis: AxisOrder::Xyz,
        half: false,
        convention: Convention::canonical(),
        coeffs_per_probe: 27,
        count,
    };
    let f = std::fs::File::create(&a[3]).expect("create the output");
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    w.write_all(&h.to_bytes()).unwrap();
    let mask = vec![0xffu8; count.div_ceil(8)];
    w.write_all(&mask).unwrap();
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    let mut probe = [0u8; 27 * 4];
    for _ in 0..count {
        for k in 0..27 {
            x ^= x >> 12;
            x ^= x << 25;
            x ^= x >> 27;
            let r = (x.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32;
            let v = if k < 3 { 1.0 + r } else { 0.3 * (r - 0.5) };
            probe[4 * k..4 * k + 4].copy_from_slice(&v.to_le_bytes());
        }
        w.write_all(&probe).unwrap();
    }
    w.flush().unwrap();
}
