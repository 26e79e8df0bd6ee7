//! BC6H: packing of every mode against bcdec_rs and our spec reference, encoder quality
//! and range handling, determinism, and the comparison with intel_tex_2 on grace.hdr.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

use half::f16;
use probepack::bc6h::metrics::{quality, Quality};
use probepack::bc6h::modes::{mode, MODES};
use probepack::bc6h::pack::{is_anchor, pack, reference_decode, unpack, Bc6hFields};
use probepack::bc6h::{
    decode_block, decode_surface, encode_block, encode_block_with, encode_surface, Bc6hMeasure,
    Bc6hProfile, Bc6hStats, Bc6hVariant, NonFinitePolicy,
};
use probepack::Error;

const VARIANTS: [Bc6hVariant; 2] = [Bc6hVariant::Unsigned, Bc6hVariant::Signed];
const PROFILES: [Bc6hProfile; 3] = [Bc6hProfile::Fast, Bc6hProfile::Default, Bc6hProfile::Best];

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn bcdec_half(block: &[u8; 16], signed: bool) -> [[u16; 3]; 16] {
    let mut out = [0u16; 48];
    bcdec_rs::bc6h_half(block, &mut out, 12, signed);
    let mut px = [[0u16; 3]; 16];
    for t in 0..16 {
        px[t] = [out[3 * t], out[3 * t + 1], out[3 * t + 2]];
    }
    px
}

/// Random fields of mode `m` in the mode's field widths (anchors' top bit clear).
fn random_fields(m: u8, rng: &mut Rng) -> Bc6hFields {
    let mi = mode(m);
    let mut f = Bc6hFields {
        mode: m,
        partition: if mi.two_region {
            (rng.next() % 32) as u8
        } else {
            0
        },
        ..Default::default()
    };
    for e in 0..mi.endpoints() {
        for c in 0..3 {
            let w = mi.field_width((e * 3 + c) as u8);
            f.endpoints[e][c] = (rng.next() & ((1u64 << w) - 1)) as u16;
        }
    }
    let ib = mi.index_bits();
    for t in 0..16 {
        let n = if is_anchor(mi, f.partition, t) {
            ib - 1
        } else {
            ib
        };
        f.indices[t] = (rng.next() & ((1 << n) - 1)) as u8;
    }
    f
}

/// Test 1: hand-built blocks of every mode and both variants: pack → bcdec_rs equals
/// our from-the-spec decode of the same fields, bit for bit; unpack(pack(f)) == f.
/// Random fields plus the extremes of every field (all zeros, all ones).
#[test]
fn every_mode_packs_bit_exactly() {
    let mut rng = Rng(0x9E3779B97F4A7C15);
    for mi in &MODES {
        for &signed in &[false, true] {
            let mut cases: Vec<Bc6hFields> = (0..3000)
                .map(|_| random_fields(mi.number, &mut rng))
                .collect();
            // All-zero and all-ones fields.
            let mut ones = random_fields(mi.number, &mut rng);
            for e in 0..mi.endpoints() {
                for c in 0..3 {
                    ones.endpoints[e][c] = ((1u32 << mi.field_width((e * 3 + c) as u8)) - 1) as u16;
                }
            }
            cases.push(ones);
            cases.push(Bc6hFields {
                mode: mi.number,
                ..Default::default()
            });
            for f in &cases {
                let block = pack(f);
                assert_eq!(unpack(&block).as_ref(), Some(f), "mode {}", mi.number);
                assert_eq!(
                    bcdec_half(&block, signed),
                    reference_decode(f, signed),
                    "mode {} signed {signed} fields {f:?}",
                    mi.number
                );
            }
        }
    }
}

/// A hand-built mode-11 block with known values decodes to the spec's closed form: the
/// endpoints 0 and 1023 (10 bits) unquantise to 0 and 0xFFFF, so index k gives
/// `(0xFFFF · w_k + 32) >> 6` scaled by 31/64.
#[test]
fn mode11_closed_form() {
    let mut f = Bc6hFields {
        mode: 11,
        ..Default::default()
    };
    f.endpoints[1] = [1023, 1023, 1023];
    for t in 0..16 {
        f.indices[t] = if t == 0 { 0 } else { t as u8 };
    }
    let d = bcdec_half(&pack(&f), false);
    let w = [0, 4, 9, 13, 17, 21, 26, 30, 34, 38, 43, 47, 51, 55, 60, 64];
    for t in 0..16 {
        let v = (((0xFFFF * w[t] + 32) >> 6) * 31) >> 6;
        assert_eq!(d[t], [v as u16; 3], "texel {t}");
    }
    assert_eq!(d[15][0], 0x7BFF, "full scale is 65504");
}

fn half_round(v: f32) -> f32 {
    f16::from_f32(v).to_f32()
}

/// Test 2a: constant blocks decode to exactly the nearest half float, every profile and
/// variant, including 0, values below the half range and half denormals.
#[test]
fn constant_blocks_are_exact() {
    let base = vec![
        0.0f32, 1e-30, 1e-40, 5.96e-8, 1.2e-7, 3.0e-5, 6.1e-5, 1e-3, 0.5, 1.0, 2.71, 3504.0,
        65504.0, 12345.678,
    ];
    for &p in &PROFILES {
        for &var in &VARIANTS {
            let mut values = base.clone();
            if var == Bc6hVariant::Signed {
                values.extend(base.iter().map(|v| -v));
            }
            for &v in &values {
                for rgb in [[v, v, v], [v, half_round(v * 0.5), 0.0]] {
                    let px = [rgb; 16];
                    let d = decode_block(&encode_block(&px, var, p), var);
                    let want = rgb.map(half_round);
                    for t in 0..16 {
                        assert_eq!(d[t], want, "{var:?} {p:?} value {v} texel {t}");
                    }
                }
            }
        }
    }
}

fn log2_err(a: f32, b: f32) -> f64 {
    // Sign-aware: compare magnitudes above a floor, and count a sign flip as the full
    // log distance across the floor.
    let fl = 1.0 / 16384.0f64;
    let la = (a.abs() as f64).max(fl).log2();
    let lb = (b.abs() as f64).max(fl).log2();
    if (a < 0.0) != (b < 0.0) && a.abs() as f64 > fl && b.abs() as f64 > fl {
        (la - fl.log2()) + (lb - fl.log2())
    } else {
        (la - lb).abs()
    }
}

fn block_rmse_log2(a: &[[f32; 3]; 16], b: &[[f32; 3]; 16]) -> f64 {
    let mut s = 0.0;
    for t in 0..16 {
        for c in 0..3 {
            s += log2_err(a[t][c], b[t][c]).powi(2);
        }
    }
    (s / 48.0).sqrt()
}

/// Structured blocks: a smooth log-gradient, a two-colour edge, a hue ramp, a single
/// bright texel (sun) on a dim background.
fn structured_blocks(rng: &mut Rng, signed: bool) -> Vec<[[f32; 3]; 16]> {
    let mut out = Vec::new();
    for _ in 0..100 {
        let base = 2f64.powf(rng.unit() * 24.0 - 12.0);
        let gx = rng.unit() * 2.0 - 1.0;
        let gy = rng.unit() * 2.0 - 1.0;
        let tint = [rng.unit() + 0.2, rng.unit() + 0.2, rng.unit() + 0.2];
        let sgn = if signed && rng.next().is_multiple_of(2) {
            -1.0
        } else {
            1.0
        };
        let mut grad = [[0f32; 3]; 16];
        let mut edge = [[0f32; 3]; 16];
        let mut sun = [[0f32; 3]; 16];
        let other = [rng.unit() + 0.1, rng.unit() + 0.1, rng.unit() + 0.1];
        let sun_at = (rng.next() % 16) as usize;
        for t in 0..16 {
            let (x, y) = ((t % 4) as f64, (t / 4) as f64);
            let k = 2f64.powf(gx * x + gy * y);
            for c in 0..3 {
                grad[t][c] = (sgn * base * k * tint[c]) as f32;
                let colour = if x + y > 3.0 { other[c] } else { tint[c] };
                edge[t][c] = (sgn * base * colour) as f32;
                sun[t][c] = if t == sun_at {
                    3504.0 * tint[c] as f32
                } else {
                    (0.3 * tint[c]) as f32
                };
            }
        }
        out.extend([grad, edge, sun]);
    }
    out
}

/// Random blocks: each channel log-uniform over a factor of 4 around a random level
/// (independent channels: a cloud no two endpoints fit exactly).
fn random_blocks(rng: &mut Rng, signed: bool) -> Vec<[[f32; 3]; 16]> {
    (0..300)
        .map(|_| {
            let level = rng.unit() * 30.0 - 15.0;
            let mut b = [[0f32; 3]; 16];
            for t in b.iter_mut() {
                for v in t.iter_mut() {
                    let m = 2f64.powf(level + 2.0 * rng.unit()) as f32;
                    *v = if signed && rng.next().is_multiple_of(8) {
                        -m
                    } else {
                        m
                    };
                }
            }
            b
        })
        .collect()
}

/// Test 2b: encoder output decodes (with bcdec_rs) within named bounds.
#[test]
fn encoded_blocks_decode_within_bounds() {
    // Smooth and structured blocks (gradients, edges, a sun texel): mean block RMSE
    // log2 under 0.03 (an endpoint step of a 10-bit mode is ~0.03 log2; measured
    // 0.022-0.026), worst block under 0.25 (sun blocks span 13 stops; measured worst
    // 0.14 Fast SF16, 0.10 otherwise).
    const STRUCT_MEAN: f64 = 0.03;
    const STRUCT_WORST: f64 = 0.25;
    // Random clouds over a factor 4 (2 stops) per channel: 16 or 8 levels on a line
    // cannot fit 3 independent channels. Measured mean 0.40 Fast (one region only),
    // 0.31 Default and Best.
    const RANDOM_MEAN_FAST: f64 = 0.45;
    const RANDOM_MEAN: f64 = 0.35;
    let mut rng = Rng(77);
    for &var in &VARIANTS {
        let signed = var == Bc6hVariant::Signed;
        let sblocks = structured_blocks(&mut rng, signed);
        let rblocks = random_blocks(&mut rng, false);
        for &p in &PROFILES {
            let mut sum = 0.0;
            let mut worst: f64 = 0.0;
            for b in &sblocks {
                let d = decode_block(&encode_block(b, var, p), var);
                let e = block_rmse_log2(b, &d);
                sum += e;
                worst = worst.max(e);
            }
            let mean = sum / sblocks.len() as f64;
            eprintln!("{var:?} {p:?}: structured mean {mean:.4} worst {worst:.4}");
            assert!(mean < STRUCT_MEAN, "{var:?} {p:?} structured mean {mean}");
            assert!(
                worst < STRUCT_WORST,
                "{var:?} {p:?} structured worst {worst}"
            );
            let mut sum = 0.0;
            for b in &rblocks {
                let d = decode_block(&encode_block(b, var, p), var);
                sum += block_rmse_log2(b, &d);
            }
            let mean = sum / rblocks.len() as f64;
            eprintln!("{var:?} {p:?}: random mean {mean:.4}");
            let bound = if p == Bc6hProfile::Fast {
                RANDOM_MEAN_FAST
            } else {
                RANDOM_MEAN
            };
            assert!(mean < bound, "{var:?} {p:?} random mean {mean}");
        }
    }
}

/// How far Best's total may exceed Default's: Best searches every mode and partition
/// but block by block, with Default's fits before they were ordered by anchor (see
/// `src/bc6h/encode/batch.rs`), so on a few blocks Default's endpoints can land a
/// rounding step nearer (measured: Default 0.004% below Best on these blocks).
const BEST_VS_DEFAULT: f64 = 1e-3;

/// Best never loses to Fast or Default by the encoder's own measure on the same block,
/// up to ties: checked through the decoded log2 error on random blocks (Best searches a
/// superset of modes; its error may only exceed by rounding, see `BEST_VS_DEFAULT`).
#[test]
fn profiles_are_ordered() {
    let mut rng = Rng(5);
    let blocks = random_blocks(&mut rng, false);
    let mut tot = [0.0f64; 3];
    for b in &blocks {
        for (i, &p) in PROFILES.iter().enumerate() {
            let d = decode_block(
                &encode_block(b, Bc6hVariant::Unsigned, p),
                Bc6hVariant::Unsigned,
            );
            tot[i] += block_rmse_log2(b, &d);
        }
    }
    assert!(
        tot[2] <= tot[1] * (1.0 + BEST_VS_DEFAULT) && tot[1] <= tot[0],
        "Fast {} Default {} Best {}",
        tot[0],
        tot[1],
        tot[2]
    );
}

/// Test 3: negatives, overflow and NaN.
#[test]
fn range_handling() {
    // Signed mode reproduces a negative gradient as well as unsigned mode reproduces its
    // mirror image: R spans 4 stops with 16 levels, so ~(4/15)/√12 ≈ 0.08 log2 RMS is
    // the quantisation floor; allow 0.1. SF16 endpoints carry one magnitude bit less
    // than UF16 in every mode (measured 0.070 vs 0.056 here): allow 1.5×.
    const NEG_BOUND: f64 = 0.1;
    let mut px = [[0f32; 3]; 16];
    for t in 0..16 {
        px[t] = [-(1.0 + t as f32), -0.5 * (1.0 + t as f32), -2.0];
    }
    let mirror: Vec<[f32; 3]> = px.iter().map(|p| p.map(|v| -v)).collect();
    let (blocks, st) = encode_surface(
        4,
        4,
        &px,
        Bc6hVariant::Signed,
        Bc6hProfile::Default,
        NonFinitePolicy::Reject,
        "neg",
    )
    .unwrap();
    assert_eq!(
        st,
        Bc6hStats {
            blocks: 1,
            ..Default::default()
        }
    );
    let d = decode_surface(4, 4, &blocks, Bc6hVariant::Signed).unwrap();
    let mut a = [[0f32; 3]; 16];
    a.copy_from_slice(&d);
    let e = block_rmse_log2(&px, &a);
    let (mb, _) = encode_surface(
        4,
        4,
        &mirror,
        Bc6hVariant::Unsigned,
        Bc6hProfile::Default,
        NonFinitePolicy::Reject,
        "pos",
    )
    .unwrap();
    let md = decode_surface(4, 4, &mb, Bc6hVariant::Unsigned).unwrap();
    let (mut m, mut ma) = ([[0f32; 3]; 16], [[0f32; 3]; 16]);
    m.copy_from_slice(&mirror);
    ma.copy_from_slice(&md);
    let e_pos = block_rmse_log2(&m, &ma);
    assert!(e < NEG_BOUND, "signed negative gradient error {e}");
    assert!(e <= 1.5 * e_pos, "signed {e} vs unsigned mirror {e_pos}");
    assert!(a.iter().all(|p| p.iter().all(|&v| v < 0.0)));

    // Unsigned: negatives become 0 and are counted, per channel value.
    let (blocks, st) = encode_surface(
        4,
        4,
        &px,
        Bc6hVariant::Unsigned,
        Bc6hProfile::Default,
        NonFinitePolicy::Reject,
        "neg",
    )
    .unwrap();
    assert_eq!(st.negatives_clamped, 48);
    let d = decode_surface(4, 4, &blocks, Bc6hVariant::Unsigned).unwrap();
    assert!(d.iter().all(|p| *p == [0.0; 3]), "{d:?}");

    // Above 65504: clamped to 65504 and counted (both variants, both signs for SF16).
    let mut big = vec![[1e6f32, 65504.0, 70000.0]; 16];
    big[3] = [1.0, 1.0, 1.0];
    for &var in &VARIANTS {
        let (b, st) = encode_surface(
            4,
            4,
            &big,
            var,
            Bc6hProfile::Best,
            NonFinitePolicy::Reject,
            "big",
        )
        .unwrap();
        assert_eq!(st.above_max_clamped, 30, "{var:?}");
        let d = decode_surface(4, 4, &b, var).unwrap();
        assert_eq!(d[0], [65504.0; 3], "{var:?}");
    }
    let neg_big = vec![[-1e9f32, -65504.0, -3.0]; 16];
    let (b, st) = encode_surface(
        4,
        4,
        &neg_big,
        Bc6hVariant::Signed,
        Bc6hProfile::Best,
        NonFinitePolicy::Reject,
        "big",
    )
    .unwrap();
    assert_eq!(st.above_max_clamped, 16);
    let d = decode_surface(4, 4, &b, Bc6hVariant::Signed).unwrap();
    assert_eq!(d[5], [-65504.0, -65504.0, -3.0]);

    // NaN / Inf: an error naming the texel by default; zeroed and counted on request.
    let mut px = vec![[1.0f32; 3]; 6 * 5];
    px[2 * 6 + 4] = [1.0, f32::NAN, 1.0];
    px[4 * 6 + 1] = [f32::INFINITY, 1.0, f32::NEG_INFINITY];
    for &var in &VARIANTS {
        match encode_surface(
            6,
            5,
            &px,
            var,
            Bc6hProfile::Fast,
            NonFinitePolicy::Reject,
            "probe.hdr",
        ) {
            Err(Error::NonFinite { at, found }) => {
                assert_eq!(found, "NaN");
                assert_eq!(at.file, std::path::PathBuf::from("probe.hdr"));
                assert!(at.position.contains("x 4, y 2"), "{}", at.position);
            }
            other => panic!("expected NonFinite, got {other:?}"),
        }
        let (b, st) = encode_surface(
            6,
            5,
            &px,
            var,
            Bc6hProfile::Fast,
            NonFinitePolicy::Zero,
            "probe.hdr",
        )
        .unwrap();
        assert_eq!(st.non_finite_zeroed, 3);
        assert_eq!(st.blocks, 4);
        let d = decode_surface(6, 5, &b, var).unwrap();
        assert_eq!(d[2 * 6 + 4][1], 0.0);
        assert_eq!(d[4 * 6 + 1][0], 0.0);
        assert_eq!(d[4 * 6 + 1][2], 0.0);
        assert_eq!(d[0], [1.0; 3]);
    }
}

/// Odd sizes: edge blocks pad by clamping; texels decode where they were; bad lengths
/// are errors, not panics.
#[test]
fn surfaces_of_any_size() {
    let (w, h) = (7, 5);
    // Every texel a different colour, all on one log-space line (R = 2^(s/16),
    // B = 2^(-s/16) with s = x + 4y), so each block is well fitted and a misplaced texel
    // shows.
    let px: Vec<[f32; 3]> = (0..w * h)
        .map(|i| {
            let s = ((i % w) + 4 * (i / w)) as f32 / 16.0;
            [s.exp2(), 1.0, (-s).exp2()]
        })
        .collect();
    let (b, st) = encode_surface(
        w,
        h,
        &px,
        Bc6hVariant::Unsigned,
        Bc6hProfile::Default,
        NonFinitePolicy::Reject,
        "odd",
    )
    .unwrap();
    assert_eq!(st.blocks, 4);
    assert_eq!(b.len(), 64);
    let d = decode_surface(w, h, &b, Bc6hVariant::Unsigned).unwrap();
    for (a, b) in px.iter().zip(&d) {
        for c in 0..3 {
            // 16 levels over < 2 stops per block: well under 0.1 stop per texel.
            assert!(log2_err(a[c], b[c]) < 0.1, "{a:?} vs {b:?}");
        }
    }
    assert!(decode_surface(w, h, &b[..63], Bc6hVariant::Unsigned).is_err());
    assert!(encode_surface(
        w,
        h,
        &px[1..],
        Bc6hVariant::Unsigned,
        Bc6hProfile::Fast,
        NonFinitePolicy::Reject,
        "odd"
    )
    .is_err());
    let (b, st) = encode_surface(
        0,
        3,
        &[],
        Bc6hVariant::Signed,
        Bc6hProfile::Fast,
        NonFinitePolicy::Reject,
        "empty",
    )
    .unwrap();
    assert!(b.is_empty());
    assert_eq!(st.blocks, 0);
}

fn load_hdr(name: &str) -> (usize, usize, Vec<[f32; 3]>) {
    let path = format!(
        "{}/../shared/data/probes/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let (map, _) = probepack::envmap::EnvMap::read(std::path::Path::new(&path), Default::default())
        .unwrap_or_else(|e| panic!("{e}"));
    let probepack::envmap::Layout::LatLong { width, height } = map.layout() else {
        panic!("{path}: not a lat-long map");
    };
    (width, height, map.texels().to_vec())
}

/// Test 4: the same bytes with one thread and with the global pool.
#[test]
fn deterministic_across_thread_counts() {
    let (w, h, px) = load_hdr("grace.hdr");
    let (w, h) = (w.min(64), h.min(32));
    let crop: Vec<[f32; 3]> = (0..h)
        .flat_map(|y| px[y * 256..y * 256 + w].to_vec())
        .collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    for &p in &PROFILES {
        let one = pool
            .install(|| {
                encode_surface(
                    w,
                    h,
                    &crop,
                    Bc6hVariant::Signed,
                    p,
                    NonFinitePolicy::Reject,
                    "grace",
                )
            })
            .unwrap();
        let many = encode_surface(
            w,
            h,
            &crop,
            Bc6hVariant::Signed,
            p,
            NonFinitePolicy::Reject,
            "grace",
        )
        .unwrap();
        assert_eq!(one, many, "{p:?}");
    }
}

fn intel(w: usize, h: usize, px: &[[f32; 3]], s: &intel_tex_2::bc6h::EncodeSettings) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(w * h * 8);
    for p in px {
        for v in [p[0], p[1], p[2], 1.0] {
            bytes.extend_from_slice(&f16::from_f32(v).to_bits().to_le_bytes());
        }
    }
    let surface = intel_tex_2::RgbaSurface {
        data: &bytes,
        width: w as u32,
        height: h as u32,
        stride: (w * 8) as u32,
    };
    intel_tex_2::bc6h::compress_blocks(s, &surface)
}

/// Test 5: quality against intel_tex_2 on grace.hdr (UF16), decoded with bcdec_rs.
#[test]
fn quality_vs_intel_on_grace() {
    let (w, h, px) = load_hdr("grace.hdr");
    let q = |b: &[u8], var| -> Quality {
        quality(w, h, &px, &decode_surface(w, h, b, var).unwrap()).unwrap()
    };
    let ours = |p, var| {
        let (b, _) = encode_surface(w, h, &px, var, p, NonFinitePolicy::Reject, "grace").unwrap();
        q(&b, var)
    };
    let uf = Bc6hVariant::Unsigned;
    let fast = ours(Bc6hProfile::Fast, uf);
    let default = ours(Bc6hProfile::Default, uf);
    let best = ours(Bc6hProfile::Best, uf);
    let default_sf = ours(Bc6hProfile::Default, Bc6hVariant::Signed);
    let i_basic = q(&intel(w, h, &px, &intel_tex_2::bc6h::basic_settings()), uf);
    let i_slow = q(&intel(w, h, &px, &intel_tex_2::bc6h::slow_settings()), uf);
    let i_fast = q(&intel(w, h, &px, &intel_tex_2::bc6h::fast_settings()), uf);
    for (name, r) in [
        ("ours fast", &fast),
        ("ours default", &default),
        ("ours best", &best),
        ("ours default SF16", &default_sf),
        ("intel fast", &i_fast),
        ("intel basic", &i_basic),
        ("intel slow", &i_slow),
    ] {
        eprintln!(
            "{name:>18}: RMSLE {:.5} RMSE log2 {:.4} worst block {:.3} at {:?}",
            r.rmsle, r.rmse_log2, r.worst_block_rmse_log2, r.worst_block
        );
    }
    assert!(
        default.rmsle <= i_basic.rmsle,
        "Default RMSLE {} > intel basic {}",
        default.rmsle,
        i_basic.rmsle
    );
    assert!(
        best.rmsle <= i_slow.rmsle,
        "Best RMSLE {} > intel slow {}",
        best.rmsle,
        i_slow.rmsle
    );
    assert!(best.rmsle <= default.rmsle && default.rmsle <= fast.rmsle);
    // No wrecked block: Best's and Default's worst blocks stay under one stop RMS
    // (intel slow's wrecked sun block is ~9.4). They are no longer compared with intel's
    // worst (0.61, block (23, 1)): since the error measure has a floor 5 stops below
    // the block's median level, a black texel among values of ~0.1 may decode as ~0.003
    // (block (33, 1)), which this log2 measure (floored at 2^-14) counts as 5.5 stops;
    // measured worst 0.95 Best, 0.86 Default.
    const WORST_BLOCK: f64 = 1.0;
    // The floor trades log2 accuracy of such texels for absolute accuracy (RMSLE): the
    // overall RMSE log2 stays within 5% of intel basic's (measured +3.1% Default: 0.0886
    // against 0.0859, since Default takes UF16 two-region candidates unrefined).
    const LOG2_VS_INTEL: f64 = 1.05;
    assert!(
        default.rmse_log2 <= LOG2_VS_INTEL * i_basic.rmse_log2,
        "Default RMSE log2 {} vs intel basic {}",
        default.rmse_log2,
        i_basic.rmse_log2
    );
    assert!(
        best.worst_block_rmse_log2 < WORST_BLOCK,
        "Best worst block {}",
        best.worst_block_rmse_log2
    );
    assert!(
        default.worst_block_rmse_log2 < WORST_BLOCK,
        "Default worst block {}",
        default.worst_block_rmse_log2
    );
    // SF16 spends a bit on the sign: within 10% of UF16 on non-negative data.
    assert!(
        default_sf.rmsle <= 1.10 * default.rmsle,
        "SF16 {} vs UF16 {}",
        default_sf.rmsle,
        default.rmsle
    );
}

/// SF16 blocks that cross zero, as SH coefficients do. BC6H interpolates half-float bit
/// patterns, so one line from −1 to +1 passes through tiny magnitudes, and delta modes
/// cannot reach across the sign (the bit patterns are ~2·15360 apart): the only
/// two-region mode left is mode 10, whose 6-bit signed endpoints step by ~1 stop. So
/// the encoder must keep every sign (it splits the signs with partition 0 here) but can
/// only promise half an endpoint step: RAMP_TEXEL = 0.5 stop per texel (measured
/// worst 0.36 Default, see the report).
#[test]
fn signed_ramp_through_zero() {
    const RAMP_TEXEL: f64 = 0.5;
    let mut px = [[0f32; 3]; 16];
    for t in 0..16 {
        let (x, y) = ((t % 4) as f32, (t / 4) as f32);
        let v = (2.0 * x / 3.0 - 1.0) * (1.0 + 0.1 * y);
        px[t] = [v, -0.5 * v, 0.25];
    }
    for p in [Bc6hProfile::Default, Bc6hProfile::Best] {
        let blk = encode_block(&px, Bc6hVariant::Signed, p);
        let d = decode_block(&blk, Bc6hVariant::Signed);
        let mut worst: f64 = 0.0;
        for t in 0..16 {
            for c in 0..3 {
                let (a, b) = (px[t][c], d[t][c]);
                assert!(
                    a.signum() == b.signum(),
                    "{p:?} texel {t} channel {c}: {a} vs {b}"
                );
                worst = worst.max(log2_err(a, b));
            }
        }
        let f = unpack(&blk).unwrap();
        eprintln!(
            "{p:?}: mode {} partition {}, worst texel {worst:.3} stops",
            f.mode, f.partition
        );
        assert!(worst < RAMP_TEXEL, "{p:?}: worst texel {worst}");
    }
}

/// The reproducer of the "bright texels lose a stop" bug: an 8×8 surface of a smooth
/// ramp `2·sin(0.05·p)` (p the row-major texel number, so up to ~2) with ±0.05
/// independent noise per channel. Blocks 0 and 3 hold a few values near 0 (−0.04 to
/// 0.03) next to values up to ~2; the pure half-bit (log) error measure made the
/// encoder spend the block on those tiny magnitudes and signs and decode texels of
/// ~1.87 as ~1.02 (abs. error ~0.87 SF16, ~1.03 UF16, Default and Best). Bounds are on
/// the largest absolute error over the surface.
fn reproducer_surface() -> Vec<[f32; 3]> {
    let mut s = 3u64;
    (0..64)
        .map(|p| {
            let base = (p as f32 * 0.05).sin() * 2.0;
            [0, 1, 2].map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let r = ((s >> 11) as f64 / (1u64 << 53) as f64) as f32;
                base + (r - 0.5) * 0.1
            })
        })
        .collect()
}

#[test]
fn reproducer_bright_texels_keep_their_level() {
    // Two-region profiles, UF16: the noise (±0.05 per channel, off any line) plus a
    // 3-bit palette over 0.74..1.98 (~1.4 stops, ~0.1 stop per half step, ~0.13 at 1.9);
    // measured 0.23 (Default, Best).
    const TWO_REGION_UF: f32 = 0.3;
    // SF16: block 0 also crosses zero (texel 0 is [−0.04, −0.02, 0.02]), which leaves
    // mode 10's 6-bit endpoints (see `signed_ramp_through_zero`); measured 0.35
    // Default, 0.29 Best.
    const TWO_REGION_SF: f32 = 0.45;
    // Fast has one region: a 16-level line from ~0 to ~2 in half-bit space steps by
    // ~0.4 stop; measured 0.66 SF16, 0.53 UF16. (Before the floor: 1.03 UF16 and 0.87
    // SF16 for Default and Best, 0.55 UF16 Fast.)
    const ONE_REGION: f32 = 0.8;
    let px = reproducer_surface();
    for &var in &VARIANTS {
        for &p in &PROFILES {
            let (b, _) =
                encode_surface(8, 8, &px, var, p, NonFinitePolicy::Reject, "repro").unwrap();
            let d = decode_surface(8, 8, &b, var).unwrap();
            let mut worst = 0f32;
            for i in 0..64 {
                for c in 0..3 {
                    let want = if var == Bc6hVariant::Unsigned {
                        px[i][c].max(0.0)
                    } else {
                        px[i][c]
                    };
                    worst = worst.max((want - d[i][c]).abs());
                }
            }
            let bound = match (p, var) {
                (Bc6hProfile::Fast, _) => ONE_REGION,
                (_, Bc6hVariant::Unsigned) => TWO_REGION_UF,
                (_, Bc6hVariant::Signed) => TWO_REGION_SF,
            };
            eprintln!("{var:?} {p:?}: reproducer worst abs error {worst:.4}");
            assert!(
                worst < bound,
                "{var:?} {p:?}: worst abs error {worst} >= {bound}"
            );
        }
    }
}

/// Smooth, channel-correlated blocks `v = sign · k_c · (o + s · r(x, y))`, `r` a
/// bilinear ramp with corners uniform in [0, 1], `o` and `s` log-uniform in
/// [1e-3, 1e3], tints `k_c` in [0.9, 1.1] (SF16: either sign per block; no block crosses
/// zero, see `signed_ramp_through_zero` for that). Per block, the largest absolute
/// error must stay under `SMOOTH_RANGE · R + SMOOTH_ULPS · ulp`, with `R` the block's
/// range over all 48 values and `ulp` one half-float ulp at its largest magnitude.
///
/// Derivation. `ulp` term (near-constant blocks): the 12-bit delta mode 13 rounds an
/// endpoint to a step of 16 in the 16-bit interpolation domain, i.e. 16·31/64 = 7.75
/// half-bit units UF16, 16·31/32 = 15.5 SF16 (magnitude on 11 bits); half of that,
/// plus ½ ulp rounding of the input to half and 1 ulp of the decoder's final
/// truncation: 5.4 (UF16) and 9.25 (SF16) ulps → 6 and 10. `R` term: a 16-level
/// palette whose endpoints are S stops apart steps by S/15 stop (half-bit patterns are
/// log2-spaced), so a texel is within half a step, 2^(S/30) − 1 of its value; an
/// encoder may instead clamp texels more than S stops below the top (error ≤ 2^−S of
/// it): balancing the two at S ≈ 4.4 gives 10.7% of the top value, which for a block
/// of small relative range is instead ≈ R/30. The ±10% tints put the channels off one
/// line in half-bit space by the half format's piecewise-linear log2 (≤ 0.044 stop
/// between mantissas 10% apart, ~3%), and 10-bit endpoint rounding adds ≤ 1.1%: about
/// 0.15 · R in all, and the encoder minimises a sum of squares, not the maximum, so
/// SMOOTH_RANGE = 0.2. Measured: 0.135 UF16 / 0.158 SF16 Fast, 0.113–0.115 Default and Best.
#[test]
fn smooth_blocks_error_relative_to_range() {
    const SMOOTH_RANGE: f64 = 0.2;
    // [UF16, SF16], see above.
    const SMOOTH_ULPS: [f64; 2] = [6.0, 10.0];
    let mut rng = Rng(0xB6C6_0001);
    let mut worst = [[0f64; 3]; 2];
    for (vi, &var) in VARIANTS.iter().enumerate() {
        for _ in 0..400 {
            let o = 10f64.powf(rng.unit() * 6.0 - 3.0);
            let s = 10f64.powf(rng.unit() * 6.0 - 3.0);
            let sign = if var == Bc6hVariant::Signed && rng.next().is_multiple_of(2) {
                -1.0
            } else {
                1.0
            };
            let k = [
                0.9 + 0.2 * rng.unit(),
                0.9 + 0.2 * rng.unit(),
                0.9 + 0.2 * rng.unit(),
            ];
            let c = [rng.unit(), rng.unit(), rng.unit(), rng.unit()];
            let mut b = [[0f32; 3]; 16];
            for t in 0..16 {
                let (x, y) = ((t % 4) as f64 / 3.0, (t / 4) as f64 / 3.0);
                let r = c[0] * (1.0 - x) * (1.0 - y)
                    + c[1] * x * (1.0 - y)
                    + c[2] * (1.0 - x) * y
                    + c[3] * x * y;
                for ch in 0..3 {
                    b[t][ch] = (sign * k[ch] * (o + s * r)) as f32;
                }
            }
            let (mut lo, mut hi, mut amax) = (f64::MAX, f64::MIN, 0f64);
            for t in 0..16 {
                for ch in 0..3 {
                    let v = b[t][ch] as f64;
                    lo = lo.min(v);
                    hi = hi.max(v);
                    amax = amax.max(v.abs());
                }
            }
            let range = hi - lo;
            let ulp = 2f64.powi(amax.log2().floor() as i32 - 10);
            for (pi, &p) in PROFILES.iter().enumerate() {
                let d = decode_block(&encode_block(&b, var, p), var);
                let mut e = 0f64;
                for t in 0..16 {
                    for ch in 0..3 {
                        e = e.max((b[t][ch] as f64 - d[t][ch] as f64).abs());
                    }
                }
                let bound = SMOOTH_RANGE * range + SMOOTH_ULPS[vi] * ulp;
                assert!(
                    e < bound,
                    "{var:?} {p:?} o {o:e} s {s:e}: error {e} >= {bound} (range {range})"
                );
                let rel = (e - SMOOTH_ULPS[vi] * ulp).max(0.0) / range.max(f64::MIN_POSITIVE);
                worst[vi][pi] = worst[vi][pi].max(rel);
            }
        }
    }
    eprintln!("smooth blocks: worst (error − ulp term) / range, [UF16, SF16] × [Fast, Default, Best]: {worst:?}");
}

/// Signed half bits of `v` as an integer (magnitude with the sign applied).
fn signed_half_bits(v: f32) -> f64 {
    let b = f16::from_f32(v).to_bits();
    let m = (b & 0x7FFF) as f64;
    if b & 0x8000 != 0 {
        -m
    } else {
        m
    }
}

/// One half ulp (linear) at half-bit magnitude `m`: 2^(e − 25) for biased exponent e ≥ 1.
fn ulp_at_bits(m: f64) -> f64 {
    let e = ((m.min(f64::from(0x7BFF)) as i32) >> 10).max(1);
    2f64.powi(e - 25)
}

/// Bound on the largest absolute error of a block `px` encoded as `enc` (its mode read
/// back), if the palette's endpoints sat at each channel's extremes: per channel `c`,
///
/// `b_c = ½ · gap · (H_c + 2 e) · ulp + e · ulp + 1.5 · ulp`.
///
/// Derivation. A channel's palette is evenly spaced in half bits (the weights are
/// k/7 or k/15 in 64ths), so entries are at most `gap · (H_c + 2e)` half-bit units
/// apart, `gap` the largest weight step (10/64 for 3-bit indices, 5/64 for 4-bit, the
/// R/14 and R/30 of a linear palette, widened by the 64ths' rounding), `H_c` the
/// channel's half-bit span and `e` the endpoint rounding: half a quantisation step of
/// the mode's endpoint precision, `2^(16 − bits)` in the interpolation domain, times
/// 31/64 (UF16) or 31/32 (SF16) into half bits. A half-bit unit is worth at most `ulp`,
/// the half ulp at the block's top magnitude (+ e), so the nearest entry is within half
/// a gap; each endpoint is off by at most `e`; ½ ulp for the input's half rounding and
/// 1 ulp for the decoder's truncation. The chosen index minimises the sum over the
/// three channels, so each channel is within `√(Σ b_c²)`; `off_line` adds the texels'
/// distance from one line through the block (their independent per-channel noise).
/// In one binade the half bits are affine in the value, so `H_c · ulp` is the
/// channel's linear range and the palette term is the R/30 (R/14) of a linear
/// palette; across binades (or through zero, SF16) it is looser.
fn linear_bound(px: &[[f32; 3]; 16], m: u8, var: Bc6hVariant, off_line: f64) -> f64 {
    let mi = mode(m);
    let signed = var == Bc6hVariant::Signed;
    let (gap, bits) = (
        if mi.two_region {
            10.0 / 64.0
        } else {
            5.0 / 64.0
        },
        mi.ep_bits as i32,
    );
    let e = if bits >= 15 {
        0.5
    } else {
        0.5 * 2f64.powi(16 - bits) * if signed { 31.0 / 32.0 } else { 31.0 / 64.0 }
    };
    let mut sum = 0f64;
    let mut top = 0f64;
    for t in 0..16 {
        for c in 0..3 {
            top = top.max(signed_half_bits(px[t][c]).abs());
        }
    }
    let ulp = ulp_at_bits(top + e);
    for c in 0..3 {
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for t in 0..16 {
            let h = signed_half_bits(px[t][c]);
            lo = lo.min(h);
            hi = hi.max(h);
        }
        let b = 0.5 * gap * (hi - lo + 2.0 * e) * ulp + e * ulp + 1.5 * ulp;
        sum += b * b;
    }
    sum.sqrt() + off_line
}

fn max_abs_err(a: &[[f32; 3]; 16], b: &[[f32; 3]; 16]) -> f64 {
    let mut e = 0f64;
    for t in 0..16 {
        for c in 0..3 {
            e = e.max((a[t][c] as f64 - b[t][c] as f64).abs());
        }
    }
    e
}

/// [`linear_bound`] for a noiseless block: of the mode `enc` uses, or, if larger, of
/// the most precise one-region mode whose deltas span the block. The encoder minimises
/// the sum of squares, not the largest error, and may prefer a delta mode whose deltas
/// are clamped short of the block's span when that sum is lower (seen: SF16, `Best`,
/// mode 14 at 1.6× its own bound, well within mode 13's).
fn smooth_bound(px: &[[f32; 3]; 16], enc: &[u8; 16], var: Bc6hVariant) -> f64 {
    let chosen = unpack(enc).expect("a valid block").mode;
    let per_unit = if var == Bc6hVariant::Signed {
        31.0 / 32.0
    } else {
        31.0 / 64.0
    };
    let span = (0..3)
        .map(|c| {
            let h = px.map(|t| signed_half_bits(t[c]));
            h.iter().fold(f64::MIN, |a, &b| a.max(b)) - h.iter().fold(f64::MAX, |a, &b| a.min(b))
        })
        .fold(0f64, f64::max);
    // 14, 13, 12 (most precise first), else 11 (no deltas).
    let fitting = [14u8, 13, 12]
        .into_iter()
        .find(|&m| {
            let mi = mode(m);
            let step = 2f64.powi(16 - mi.ep_bits as i32) * per_unit;
            let reach = (1u32 << (mi.delta_bits[0] - 1)) as f64 - 1.0;
            span / step + 1.0 <= reach
        })
        .unwrap_or(11);
    linear_bound(px, chosen, var, 0.0).max(linear_bound(px, fitting, var, 0.0))
}

/// Linear measure on smooth, channel-correlated blocks inside one binade
/// (`v = sign · k_c · (o + s · r(x, y))`, `r` a bilinear ramp, all 48 magnitudes in
/// `[2^j, 2^(j+1))`): every profile stays within [`linear_bound`] of the mode it
/// chose (no noise: the texels lie on one line in half-bit space), see [`smooth_bound`].
#[test]
fn linear_measure_smooth_blocks_within_quantisation_step() {
    let mut rng = Rng(0xB6C6_11AE);
    for &var in &VARIANTS {
        for _ in 0..300 {
            let j = (rng.unit() * 20.0) as i32 - 8; // 2^-8 ..= 2^11
            let lo = 2f64.powi(j);
            let sign = if var == Bc6hVariant::Signed && rng.next().is_multiple_of(2) {
                -1.0
            } else {
                1.0
            };
            // Spread up to the whole binade, tints keeping it inside [lo, 2 lo).
            let spread = 0.9 * rng.unit();
            let o = 1.0 + 0.05 * (0.9 - spread) * rng.unit();
            let k = [0, 1, 2].map(|_| 1.0 + 0.04 * rng.unit());
            let c = [rng.unit(), rng.unit(), rng.unit(), rng.unit()];
            let mut b = [[0f32; 3]; 16];
            for t in 0..16 {
                let (x, y) = ((t % 4) as f64 / 3.0, (t / 4) as f64 / 3.0);
                let r = c[0] * (1.0 - x) * (1.0 - y)
                    + c[1] * x * (1.0 - y)
                    + c[2] * (1.0 - x) * y
                    + c[3] * x * y;
                for ch in 0..3 {
                    let v = lo * k[ch] * (o + spread * r);
                    assert!(v >= lo && v < 2.0 * lo);
                    b[t][ch] = (sign * v) as f32;
                }
            }
            for &p in &PROFILES {
                let enc = encode_block_with(&b, var, p, Bc6hMeasure::Linear);
                let e = max_abs_err(&b, &decode_block(&enc, var));
                let bound = smooth_bound(&b, &enc, var);
                assert!(
                    e <= bound,
                    "{var:?} {p:?} lo {lo} spread {spread}: error {e} > {bound}"
                );
            }
        }
    }
}

/// The 4×4 blocks of [`reproducer_surface`] (the data of tests/pack.rs), UF16 biased by
/// the surface's minimum as the packer does, and SF16.
fn reproducer_blocks(var: Bc6hVariant) -> Vec<[[f32; 3]; 16]> {
    let px = reproducer_surface();
    let bias = px.iter().flatten().fold(0f32, |m, &v| m.min(v));
    (0..4)
        .map(|i| {
            let (bx, by) = (i % 2, i / 2);
            let mut b = [[0f32; 3]; 16];
            for t in 0..16 {
                let p = px[(by * 4 + t / 4) * 8 + bx * 4 + t % 4];
                b[t] = p.map(|v| {
                    if var == Bc6hVariant::Unsigned {
                        v - bias
                    } else {
                        v
                    }
                });
            }
            b
        })
        .collect()
}

/// Linear measure on the reproducer's blocks: within [`linear_bound`] (off the line by
/// the noise, at most ±0.05 per channel, so √3 · 0.05), and a smaller largest error
/// than the log measure, for every profile.
#[test]
fn linear_measure_on_reproducer_blocks() {
    // The reproducer's noise: (r − 0.5) · 0.1 per channel, independently.
    const OFF_LINE: f64 = 0.05 * 1.732_050_9;
    for &var in &VARIANTS {
        for &p in &PROFILES {
            let (mut lin_max, mut log_max) = (0f64, 0f64);
            for b in reproducer_blocks(var) {
                let enc = encode_block_with(&b, var, p, Bc6hMeasure::Linear);
                let e = max_abs_err(&b, &decode_block(&enc, var));
                let m = unpack(&enc).expect("a valid block").mode;
                let bound = linear_bound(&b, m, var, OFF_LINE);
                assert!(e <= bound, "{var:?} {p:?}: error {e} > {bound}");
                lin_max = lin_max.max(e);
                let el = max_abs_err(&b, &decode_block(&encode_block(&b, var, p), var));
                log_max = log_max.max(el);
            }
            eprintln!(
                "{var:?} {p:?}: reproducer max abs error linear {lin_max:.4}, log {log_max:.4}"
            );
            assert!(
                lin_max < log_max,
                "{var:?} {p:?}: linear {lin_max} !< log {log_max}"
            );
        }
    }
}

/// A 16 × 16 surface whose texels span 10⁴ in level within every block (a bright
/// texel beside dark ones), with smooth colour variation: the absolute measure spends
/// the block's precision on the bright texels.
fn mixed_levels(rng: &mut Rng) -> (Vec<[f32; 3]>, Vec<f32>) {
    let mut px = Vec::new();
    let mut level = Vec::new();
    for y in 0..16 {
        for x in 0..16 {
            let l = 10f64.powf(4.0 * rng.unit()) as f32 * 0.01;
            let t = (x as f32 * 0.3 + y as f32 * 0.2).sin();
            px.push([l * (1.0 + 0.2 * t), l * (0.8 - 0.1 * t), l * 0.6]);
            level.push(l);
        }
    }
    (px, level)
}

#[test]
fn importance_weights_trade_absolute_for_relative_error() {
    use probepack::bc6h::{encode_surface_weighted, encode_surface_with, Bc6hSettings};
    let mut rng = Rng(0x5eed_1234_abcd_0001);
    let (px, level) = mixed_levels(&mut rng);
    let iw: Vec<f32> = level.iter().map(|l| 1.0 / (l * l)).collect();
    for variant in VARIANTS {
        for profile in [Bc6hProfile::Fast, Bc6hProfile::Default] {
            let s = Bc6hSettings {
                variant,
                profile,
                measure: Bc6hMeasure::Linear,
                non_finite: NonFinitePolicy::Reject,
            };
            // No weights: the same bytes as the unweighted entry point.
            let (plain, _) = encode_surface_with(16, 16, &px, &s, "mixed").unwrap();
            let (same, _) = encode_surface_weighted(16, 16, &px, None, &s, "mixed").unwrap();
            assert_eq!(plain, same);
            // Uniform weights change nothing either (they are normalised per block).
            let ones = vec![3.0f32; 256];
            let (u, _) = encode_surface_weighted(16, 16, &px, Some(&ones), &s, "m").unwrap();
            assert_eq!(plain, u, "{variant:?} {profile:?}");
            let (wt, _) = encode_surface_weighted(16, 16, &px, Some(&iw), &s, "m").unwrap();
            // The relative error per texel, by hand from the decode.
            let rel = |blocks: &[u8]| -> (f64, f64) {
                let d = decode_surface(16, 16, blocks, variant).unwrap();
                let e: Vec<f64> = (0..256)
                    .map(|i| {
                        let se: f64 = (0..3)
                            .map(|c| (f64::from(d[i][c]) - f64::from(px[i][c])).powi(2))
                            .sum();
                        (se / 3.0).sqrt() / f64::from(level[i])
                    })
                    .collect();
                let mean = e.iter().sum::<f64>() / 256.0;
                (mean, e.iter().fold(0.0f64, |m, &x| m.max(x)))
            };
            let (pm, px_max) = rel(&plain);
            let (wm, w_max) = rel(&wt);
            // Weighted by 1/level², the block minimises the relative error: both its
            // mean and its worst texel must come out lower, by a margin.
            assert!(wm < 0.8 * pm, "{variant:?} {profile:?}: mean {wm} vs {pm}");
            assert!(
                w_max < px_max,
                "{variant:?} {profile:?}: max {w_max} vs {px_max}"
            );
        }
    }
    // Bad weights are refused, naming the texel.
    let s = probepack::bc6h::Bc6hSettings::default();
    let mut bad = vec![1.0f32; 256];
    bad[37] = f32::NAN;
    let e = encode_surface_weighted(16, 16, &px, Some(&bad), &s, "mixed")
        .unwrap_err()
        .to_string();
    assert!(e.contains("texel 37") && e.contains("mixed"), "{e}");
    let e = encode_surface_weighted(16, 16, &px, Some(&bad[..10]), &s, "mixed")
        .unwrap_err()
        .to_string();
    assert!(e.contains("256 weights"), "{e}");
}
