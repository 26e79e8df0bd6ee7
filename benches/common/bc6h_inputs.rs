//! Synthetic BC6H inputs shared by `benches/bc6h.rs` and `examples/bc6h_cost.rs`
//! (included by path in both): `(width, height, texels)`, texels row-major.

/// A smooth 64³ RGB volume, log10 of each channel a smooth function spanning -3..3,
/// stored as 64 slices of 64×64 stacked vertically (64 × 4096 texels).
pub fn volume() -> (usize, usize, Vec<[f32; 3]>) {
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

/// The 12 `ad-rbf` lobe textures of the room volume (18×10×18 probes each), each
/// channel shifted by its minimum so it is non-negative (as `pack` biases UF16 data),
/// slices stacked vertically and padded to a width of 20 by repeating the last column.
pub fn room_lobes() -> (usize, usize, Vec<[f32; 3]>) {
    let room = format!("{}/fixtures/room/room.json", env!("CARGO_MANIFEST_DIR"));
    let l = probepack::io::read(std::path::Path::new(&room), None, &Default::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let sh3 = probepack::encoding::Encoding::from_name("sh3").unwrap();
    let rbf = probepack::encoding::Encoding::from_name("ad-rbf").unwrap();
    let src = &l.data.set().coeffs;
    let n = src.len() / 27;
    let mut c = vec![0.0f32; n * 36];
    probepack::encoding::Converter::new(&sh3, &rbf).apply_many_f32(src, &mut c);
    let (w, pw) = (18usize, 20usize);
    let mut px = Vec::new();
    for k in 0..12 {
        let lobe: Vec<[f32; 3]> = (0..n)
            .map(|p| [0, 1, 2].map(|ch| c[p * 36 + 3 * k + ch]))
            .collect();
        let min = [0, 1, 2].map(|ch| {
            lobe.iter()
                .fold(f32::INFINITY, |m, t| m.min(t[ch]))
                .min(0.0)
        });
        for row in lobe.chunks(w) {
            for x in 0..pw {
                let t = row[x.min(w - 1)];
                px.push([0, 1, 2].map(|ch| t[ch] - min[ch]));
            }
        }
    }
    (pw, px.len() / pw, px)
}
