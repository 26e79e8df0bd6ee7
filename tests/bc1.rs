//! BC1 through texpresso: the range map, error bounds, profile ordering, exact
//! 5:6:5 constants, determinism, and errors for non-finite input.

// Channel index loops read clearer here: the index is also the map's channel.
#![allow(clippy::needless_range_loop)]

use probepack::bc1::{
    decode_bc1_mapped, decode_bc1_surface, encode_bc1_mapped, encode_bc1_surface, psnr_8bit,
    Bc1Profile, RangeMap, Transfer,
};

/// Round trip of the range map: f64 arithmetic with two f32 roundings (the stored
/// value, the decoded value), and for Sqrt the squaring doubles the stored value's
/// relative error; 4 ulps of the channel's magnitude cover all of it.
const MAP_ROUNDTRIP_ULPS: f32 = 4.0;

/// Largest per-channel error, in 8-bit steps, on the 2D gradient below (R ∝ x,
/// G ∝ y, B ∝ x + y): each 4×4 block spans 12.1 levels in R and G, a square that a
/// BC1 palette (four colours on one line) cannot follow: half the spread across the
/// line (6.1) + half a 5-bit endpoint step (4.1) + the input's 8-bit rounding (0.5).
const GRADIENT_2D_MAX_ABS_8BIT: f64 = 10.7;

/// RGB PSNR floor (dB) for the 2D gradient: the spread across the palette line
/// (≈ 2.5 levels RMS) and the 5-bit endpoint rounding (≈ 2.4 levels RMS) give
/// ≈ 3.5 levels RMS ≈ 37.3 dB.
const GRADIENT_2D_MIN_PSNR_DB: f64 = 36.0;

/// Largest per-channel error (8-bit steps) on a 1D gradient (every channel a
/// function of x only; the colours of a block lie on a line): half a 5-bit endpoint
/// step (4.1) + half the palette spacing of a 12-level block (2) + 8-bit rounding
/// (0.5) + the encoder's and decoder's different interpolant rounding (1).
const GRADIENT_1D_MAX_ABS_8BIT: f64 = 7.6;

/// Deterministic pseudo-random numbers in [0, 1).
fn lcg(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) as f32) / (1u64 << 24) as f32
    }
}

fn signed_data() -> Vec<[f32; 3]> {
    let mut r = lcg(1);
    (0..500)
        .map(|_| [r() * 8.0 - 3.0, r() * 0.02 - 0.01, -5.0 - r() * 100.0])
        .collect()
}

fn hdr_data() -> Vec<[f32; 3]> {
    let mut r = lcg(2);
    (0..500)
        .map(|_| [(r() * 20.0 - 10.0).exp2(), r() * 3500.0, 0.0])
        .collect()
}

#[test]
fn range_map_round_trip_is_exact_to_f32_precision() {
    for data in [signed_data(), hdr_data()] {
        for transfer in [Transfer::Linear, Transfer::Sqrt] {
            let map = RangeMap::fit(&data, transfer).unwrap();
            for px in &data {
                for c in 0..3 {
                    let s = map.encode_value(px[c], c);
                    assert!((0.0..=1.0).contains(&s), "stored {s} outside [0, 1]");
                    let back = map.decode_value(s, c);
                    let tol =
                        MAP_ROUNDTRIP_ULPS * f32::EPSILON * (map.bias[c].abs() + map.scale[c]);
                    assert!(
                        (back - px[c]).abs() <= tol,
                        "{transfer:?} c{c}: {} -> {s} -> {back}",
                        px[c]
                    );
                }
            }
        }
    }
}

#[test]
fn range_map_fit_follows_the_documented_rule() {
    let s = signed_data();
    let map = RangeMap::fit(&s, Transfer::Linear).unwrap();
    for c in 0..3 {
        let lo = s.iter().map(|p| p[c]).fold(f32::INFINITY, f32::min);
        let hi = s.iter().map(|p| p[c]).fold(f32::NEG_INFINITY, f32::max);
        // Signed channel: bias = min, and the extremes map to the ends of [0, 1].
        assert_eq!(map.bias[c], lo);
        assert_eq!(map.encode_value(lo, c), 0.0);
        let top = map.encode_value(hi, c);
        assert!(
            (1.0 - f32::EPSILON..=1.0).contains(&top),
            "max maps to {top}"
        );
    }
    let h = hdr_data();
    let map = RangeMap::fit(&h, Transfer::Sqrt).unwrap();
    // Non-negative channels keep bias 0 so 0 stays exactly 0; an all-zero channel
    // gets scale 1.
    assert_eq!(map.bias, [0.0; 3]);
    assert_eq!(map.scale[2], 1.0);
    assert_eq!(map.encode_value(0.0, 0), 0.0);
    assert_eq!(map.decode_value(0.0, 0), 0.0);
    let hi = h.iter().map(|p| p[1]).fold(0.0, f32::max);
    assert_eq!(map.scale[1], hi);
    // Sqrt: stored 0.5 is a quarter of the range.
    assert!((map.decode_value(0.5, 1) - 0.25 * hi).abs() <= 1e-6 * hi);
}

fn gradient(w: u32, h: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Vec<[f32; 3]> {
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| f(x, y))
        .collect()
}

#[test]
fn smooth_gradient_error_is_bounded() {
    let (w, h) = (64u32, 64u32);
    let two_d = gradient(w, h, |x, y| {
        [x as f32 / 63.0, y as f32 / 63.0, (x + y) as f32 / 126.0]
    });
    let one_d = gradient(w, h, |x, _| {
        let t = x as f32 / 63.0;
        [t, 1.0 - t, 0.25 + 0.5 * t]
    });
    for profile in Bc1Profile::ALL {
        let (blocks, map, err) =
            encode_bc1_mapped(w, h, &two_d, Transfer::Linear, profile).unwrap();
        assert_eq!(blocks.len(), 16 * 16 * 8);
        assert_eq!(map.scale, [1.0; 3], "data already span [0, 1]");
        let max8 = err.max_abs * 255.0;
        assert!(
            max8 <= GRADIENT_2D_MAX_ABS_8BIT,
            "{profile:?} 2D: max abs {max8} / 255"
        );
        assert!(
            err.psnr_db >= GRADIENT_2D_MIN_PSNR_DB,
            "{profile:?} 2D: {} dB",
            err.psnr_db
        );
        let (_, _, err) = encode_bc1_mapped(w, h, &one_d, Transfer::Linear, profile).unwrap();
        let max8 = err.max_abs * 255.0;
        assert!(
            max8 <= GRADIENT_1D_MAX_ABS_8BIT,
            "{profile:?} 1D: max abs {max8} / 255"
        );
    }
}

/// A colourful test image: smooth ramps plus noise and hard edges.
fn test_image(w: u32, h: u32) -> Vec<[f32; 3]> {
    let mut r = lcg(3);
    (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let edge = if (x / 5 + y / 3) % 2 == 0 { 0.3 } else { 0.0 };
            [
                (x as f32 / w as f32 * 0.6 + edge + 0.1 * r()).min(1.0),
                (y as f32 / h as f32 * 0.5 + 0.3 * r()).min(1.0),
                (0.5 + 0.4 * ((x * y) as f32 * 0.05).sin() * r()).clamp(0.0, 1.0),
            ]
        })
        .collect()
}

#[test]
fn cluster_fit_is_no_worse_than_range_fit() {
    let (w, h) = (48, 40);
    let img = test_image(w, h);
    let range = encode_bc1_mapped(w, h, &img, Transfer::Linear, Bc1Profile::RangeFit).unwrap();
    let cluster = encode_bc1_mapped(w, h, &img, Transfer::Linear, Bc1Profile::ClusterFit).unwrap();
    assert!(
        cluster.2.rmse <= range.2.rmse,
        "cluster {} > range {}",
        cluster.2.rmse,
        range.2.rmse
    );
    assert!(cluster.2.psnr_db >= range.2.psnr_db);
    assert_ne!(cluster.0, range.0, "the profiles are really different");
}

#[test]
fn reported_error_matches_a_brute_force_recomputation() {
    let (w, h) = (13, 7); // partial blocks on both edges
    let img: Vec<[f32; 3]> = signed_data().into_iter().take((w * h) as usize).collect();
    for transfer in [Transfer::Linear, Transfer::Sqrt] {
        let (blocks, map, err) =
            encode_bc1_mapped(w, h, &img, transfer, Bc1Profile::ClusterFit).unwrap();
        let back = decode_bc1_mapped(w, h, &blocks, &map).unwrap();
        let mut sq = 0f64;
        let mut max = 0f64;
        for (a, b) in img.iter().zip(&back) {
            for c in 0..3 {
                let e = f64::from(a[c]) - f64::from(b[c]);
                sq += e * e;
                max = max.max(e.abs());
            }
        }
        let rmse = (sq / (3 * img.len()) as f64).sqrt();
        assert!(
            (rmse - err.rmse).abs() <= 1e-9 * rmse.max(1.0),
            "{rmse} vs {}",
            err.rmse
        );
        assert_eq!(max, err.max_abs);
        assert!(err.psnr_db.is_finite() && err.psnr_db > 10.0);
    }
    assert_eq!(psnr_8bit(0.0), f64::INFINITY);
    // One 8-bit step RMS is 20 log10(255) dB.
    assert!((psnr_8bit(1.0) - 20.0 * 255f64.log10()).abs() < 1e-12);
}

#[test]
fn constant_565_colours_decode_exactly() {
    for profile in Bc1Profile::ALL {
        for r5 in 0u32..32 {
            let g6 = (r5 * 7 + 3) % 64;
            let b5 = 31 - r5;
            // Exactly representable: the 8-bit values nearest r5/31, g6/63, b5/31,
            // which is what a decoder rounding the exact UNORM value returns.
            let e8 = [(r5, 31.0), (g6, 63.0), (b5, 31.0)]
                .map(|(k, max)| (f64::from(k) * 255.0 / max).round());
            let v = e8.map(|e| e as f32 / 255.0);
            let (w, h) = (5, 3);
            let rgb = vec![v; (w * h) as usize];
            let blocks = encode_bc1_surface(w, h, &rgb, profile).unwrap();
            let back = decode_bc1_surface(w, h, &blocks).unwrap();
            assert!(
                back.iter().all(|p| *p == v),
                "{profile:?} 565 ({r5},{g6},{b5}): {:?}",
                back[0]
            );
        }
    }
}

#[test]
fn output_is_independent_of_thread_count_and_slices_are_independent() {
    let (w, h) = (24, 20);
    let a = test_image(w, h);
    let b: Vec<[f32; 3]> = a.iter().rev().copied().collect();
    let both: Vec<[f32; 3]> = a.iter().chain(&b).copied().collect();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| encode_bc1_surface(w, h, &both, Bc1Profile::ClusterFit).unwrap())
    };
    let one = run(1);
    assert_eq!(one, run(3));
    let sa = encode_bc1_surface(w, h, &a, Bc1Profile::ClusterFit).unwrap();
    let sb = encode_bc1_surface(w, h, &b, Bc1Profile::ClusterFit).unwrap();
    assert_eq!(one, [sa, sb].concat(), "two slices = each slice on its own");
    assert_eq!(decode_bc1_surface(w, h, &one).unwrap().len(), both.len());
}

#[test]
fn bcdec_and_texpresso_decoders_agree() {
    // Two independent BC1 decoders on random blocks (both 4- and 3-colour modes).
    let mut r = lcg(4);
    for _ in 0..2000 {
        let block: [u8; 8] = std::array::from_fn(|_| (r() * 256.0) as u8);
        let tex = texpresso::Format::Bc1.decompress_block(&block);
        let dec = decode_bc1_surface(4, 4, &block).unwrap();
        for i in 0..16 {
            for c in 0..3 {
                let a = f32::from(tex[i][c]);
                let b = dec[i][c] * 255.0;
                // Interpolated colours: texpresso truncates (2a+b)/3, bcdec rounds.
                assert!(
                    (a - b).abs() <= 1.0,
                    "block {block:?} texel {i}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn non_finite_and_out_of_range_input_is_an_error() {
    let good = vec![[0.5f32; 3]; 16];
    for bad_value in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let mut v = good.clone();
        v[7][1] = bad_value;
        assert!(encode_bc1_surface(4, 4, &v, Bc1Profile::RangeFit).is_err());
        assert!(encode_bc1_mapped(4, 4, &v, Transfer::Linear, Bc1Profile::RangeFit).is_err());
        assert!(RangeMap::fit(&v, Transfer::Sqrt).is_err());
        let msg = RangeMap::fit(&v, Transfer::Linear).unwrap_err().to_string();
        assert!(msg.contains("texel 7, channel 1"), "{msg}");
    }
    let mut v = good.clone();
    v[0][0] = 1.5;
    assert!(
        encode_bc1_surface(4, 4, &v, Bc1Profile::RangeFit).is_err(),
        "> 1 unmapped"
    );
    assert!(encode_bc1_mapped(4, 4, &v, Transfer::Linear, Bc1Profile::RangeFit).is_ok());
    assert!(
        encode_bc1_surface(4, 4, &good[..15], Bc1Profile::RangeFit).is_err(),
        "length"
    );
    assert!(
        encode_bc1_surface(4, 4, &[], Bc1Profile::RangeFit).is_err(),
        "empty"
    );
    assert!(decode_bc1_surface(4, 4, &[0; 7]).is_err(), "short blocks");
    assert!(RangeMap::fit(&[], Transfer::Linear).is_err());
    assert!(RangeMap::fit(
        &[[f32::MAX, 0.0, 0.0], [-f32::MAX, 0.0, 0.0]],
        Transfer::Linear
    )
    .is_err());
}

#[test]
fn names_round_trip() {
    for p in Bc1Profile::ALL {
        assert_eq!(Bc1Profile::from_name(p.name()).unwrap(), p);
    }
    for t in [Transfer::Linear, Transfer::Sqrt] {
        assert_eq!(Transfer::from_name(t.name()).unwrap(), t);
    }
    assert!(Bc1Profile::from_name("fast").is_err());
}

#[test]
fn bc1_texture_round_trips_through_both_containers() {
    use probepack::bc1::encode_bc1_texture;
    use probepack::container::{decode_dds, decode_ktx2, encode_dds, encode_ktx2};
    use probepack::texture::{TextureFormat, TextureShape};
    let (w, h) = (9, 6);
    let shape = TextureShape::Volume { depth: 3 };
    let data: Vec<[f32; 3]> = signed_data().into_iter().take(9 * 6 * 3).collect();
    let (tex, map, _) =
        encode_bc1_texture(w, h, shape, &data, Transfer::Sqrt, Bc1Profile::RangeFit).unwrap();
    assert_eq!(tex.format, TextureFormat::Bc1Unorm);
    let p = std::path::Path::new("mem");
    let a = decode_dds(&encode_dds(&tex).unwrap(), p).unwrap();
    let b = decode_ktx2(&encode_ktx2(&tex, &[]).unwrap(), p).unwrap();
    assert_eq!(a, tex);
    assert_eq!(b, tex);
    let back = decode_bc1_mapped(w, h, &b.data, &map).unwrap();
    assert_eq!(back.len(), data.len());
    assert!(encode_bc1_texture(
        w,
        h,
        shape,
        &data[1..],
        Transfer::Sqrt,
        Bc1Profile::RangeFit
    )
    .is_err());
}
