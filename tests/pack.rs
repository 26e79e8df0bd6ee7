//! Packing layouts and value mappings: pack → decode → unpack against the input.

use probepack::encoding::Encoding;
use probepack::pack::{self, PackOptions, Storage};

fn volume(enc: &Encoding, dims: [u32; 3], seed: u64) -> Vec<f32> {
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let mut s = seed;
    (0..n * enc.coeffs_per_probe())
        .map(|i| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = ((s >> 11) as f64 / (1u64 << 53) as f64) as f32;
            // smooth in the probe index plus a little noise, signed
            ((i / enc.coeffs_per_probe()) as f32 * 0.05).sin() * 2.0 + (r - 0.5) * 0.1
        })
        .collect()
}

fn round_trip(enc: &Encoding, dims: [u32; 3], coeffs: &[f32], storage: Storage) -> Vec<f32> {
    let opts = PackOptions {
        storage,
        ..Default::default()
    };
    let (textures, stats) = pack::pack(dims, enc, coeffs, &opts).unwrap();
    assert_eq!(
        stats.negatives_clamped, 0,
        "unsigned BC6H data are biased, never clamped"
    );
    let decoded: Vec<_> = textures
        .iter()
        .map(|t| {
            (
                t.slot.clone(),
                t.decode((dims[0] * dims[1] * dims[2]) as usize).unwrap(),
            )
        })
        .collect();
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    pack::unpack(n, enc.coeffs_per_probe(), &decoded).unwrap()
}

#[test]
fn every_value_has_exactly_one_channel() {
    for name in [
        "sh2",
        "sh3",
        "ambient-cube",
        "ad-rbf",
        "ad-rgb",
        "ad-ycocg",
        "ad-ycocg-sbb",
        "sg12",
    ] {
        let enc = Encoding::from_name(name).unwrap();
        let mut seen = vec![0; enc.coeffs_per_probe()];
        for t in pack::layout(&enc) {
            for i in t.channels.into_iter().flatten() {
                seen[i] += 1;
            }
        }
        assert!(seen.iter().all(|&c| c == 1), "{name}: {seen:?}");
    }
    assert_eq!(
        pack::layout(&Encoding::from_name("ad-rbf").unwrap()).len(),
        12
    );
    assert_eq!(
        pack::layout(&Encoding::from_name("ad-ycocg").unwrap()).len(),
        24
    );
}

#[test]
fn rgba32f_is_exact_and_rgba16f_within_half_precision() {
    let dims = [5, 3, 2];
    for name in ["sh3", "ad-ycocg", "ad-ycocg-sbb"] {
        let enc = Encoding::from_name(name).unwrap();
        let c = volume(&enc, dims, 1);
        assert_eq!(round_trip(&enc, dims, &c, Storage::Rgba32f), c, "{name}");
        let h = round_trip(&enc, dims, &c, Storage::Rgba16f);
        for (a, b) in c.iter().zip(&h) {
            // binary16 rounding: half an ulp = 2^-11 relative
            assert!(
                (a - b).abs() <= a.abs() * 2f32.powi(-11) + 1e-7,
                "{a} vs {b}"
            );
        }
    }
}

#[test]
fn values_beyond_the_half_range_are_scaled_not_clamped() {
    let dims = [4, 4, 1];
    let enc = Encoding::from_name("sh2").unwrap();
    let mut c = volume(&enc, dims, 2);
    c[0] = 2.0e5;
    let h = round_trip(&enc, dims, &c, Storage::Rgba16f);
    assert!((h[0] - 2.0e5).abs() < 2.0e5 * 1e-3, "{}", h[0]);
}

/// [`round_trip`] without `pack`'s per-probe importance: each texture through
/// `encode_mapped` (the codec's plain absolute-error encode).
fn round_trip_unweighted(
    enc: &Encoding,
    dims: [u32; 3],
    coeffs: &[f32],
    storage: Storage,
) -> Vec<f32> {
    let opts = PackOptions {
        storage,
        ..Default::default()
    };
    let cpp = enc.coeffs_per_probe();
    let mut out = vec![0.0f32; coeffs.len()];
    for slot in pack::layout(enc) {
        let texels: Vec<[f32; 3]> = coeffs
            .chunks(cpp)
            .map(|p| slot.channels.map(|c| c.map_or(0.0, |i| p[i])))
            .collect();
        let map = pack::slot_map(&opts, &texels).unwrap();
        let mut stats = pack::PackStats::default();
        let tex = pack::encode_mapped(dims, &texels, &map, &opts, &slot.name, &mut stats).unwrap();
        for (p, d) in pack::decode_texture(&tex, &map).unwrap().iter().enumerate() {
            for (c, ch) in slot.channels.iter().enumerate() {
                if let Some(i) = ch {
                    out[p * cpp + i] = d[c];
                }
            }
        }
    }
    out
}

/// The largest absolute error, and the largest over probes of the probe's largest
/// error over its level (its largest input magnitude).
fn max_errors(cpp: usize, c: &[f32], r: &[f32]) -> (f32, f32) {
    let abs = c
        .iter()
        .zip(r)
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    let rel = c
        .chunks(cpp)
        .zip(r.chunks(cpp))
        .map(|(a, b)| {
            let l = a.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            a.iter()
                .zip(b)
                .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()))
                / l
        })
        .fold(0.0f32, f32::max);
    (abs, rel)
}

#[test]
fn bc6h_unsigned_and_signed_reproduce_signed_coefficients() {
    let dims = [8, 8, 2];
    let enc = Encoding::from_name("ad-rbf").unwrap();
    let c = volume(&enc, dims, 3);
    let range = 4.2f32; // the data span about [-2.05, 2.05]
    let cpp = enc.coeffs_per_probe();

    // Bounds as fractions of `range`, linear-measure BC6H, Default profile, without
    // the importance weights (absolute error minimised).
    // UF16: a biased block can span over a stop, where the half-bit palette's top
    // steps are ~2× its mean step, plus the ±0.05 noise off the line; measured 0.061.
    const UF16_MAX: f32 = 0.075;
    // SF16: blocks crossing zero interpolate through the denormals, steps uneven in
    // value (tests/bc6h.rs `signed_ramp_through_zero`); measured 0.104.
    const SF16_MAX: f32 = 0.125;
    for (storage, bound) in [(Storage::Bc6h, UF16_MAX), (Storage::Bc6hSigned, SF16_MAX)] {
        let plain = round_trip_unweighted(&enc, dims, &c, storage);
        let (abs, plain_rel) = max_errors(cpp, &c, &plain);
        assert!(abs < bound * range, "{}: max error {abs}", storage.name());
        // `pack` weighs each probe by 1/level²: this volume's levels span 40× (0.05
        // of noise where the sine crosses 0, to 2), and the worst probe's error over
        // its level must come out lower than without the weights.
        let weighted = round_trip(&enc, dims, &c, storage);
        let (_, rel) = max_errors(cpp, &c, &weighted);
        assert!(
            rel < plain_rel,
            "{}: worst relative error {rel} vs {plain_rel}",
            storage.name()
        );
    }
}

#[test]
fn bc1_reproduces_within_its_eight_bit_range() {
    let dims = [8, 4, 1];
    let enc = Encoding::from_name("sh2").unwrap();
    let c = volume(&enc, dims, 4);
    let r = round_trip(&enc, dims, &c, Storage::Bc1);
    let max = c
        .iter()
        .zip(&r)
        .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
    // 5:6:5 endpoints over a 4.2 range and 2-bit interpolation: ~1/16 of the range.
    assert!(max < 4.2 / 8.0, "max error {max}");
}
