//! Encoding conversion: SH2/SH3 → every Ambient Dice variant and back, any → any,
//! against independent computations.

mod common;

use probepack::basis::Basis;
use probepack::encoding::{ColorSpace, Converter, Encoding};
use probepack::projection::project_fn;
use probepack::table;

/// Projection solves amplify the ~1e-15 integration error by the condition number
/// (≤ 204 here): 1e-11 leaves two orders of margin.
const PROJ_TOL: f64 = 1e-11;

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

const AD: [&str; 7] = [
    "ad-linear",
    "ad-cos2",
    "ad-rbf",
    "ad-rbf-talk",
    "ad-rgb",
    "ad-ycocg",
    "ad-ycocg-sbb",
];

#[test]
fn sh_to_every_ambient_dice_equals_direct_projection_of_the_signal() {
    let mut r = rng(1);
    for sh in ["sh2", "sh3"] {
        let from = Encoding::from_name(sh).unwrap();
        let probe: Vec<f64> = (0..from.coeffs_per_probe()).map(|_| r()).collect();
        for to_name in AD {
            let to = Encoding::from_name(to_name).unwrap();
            let conv = Converter::new(&from, &to);
            let mut out = vec![0.0; to.coeffs_per_probe()];
            conv.apply(&probe, &mut out);
            // Independent path: integrate each target channel's signal (the SH RGB
            // signal mixed into the target colour space) against the target basis.
            let m = to.space().from_rgb();
            for c in 0..3 {
                let basis = to.channel(c);
                let (direct, _) = project_fn(basis, |d| {
                    let rgb = from.eval_rgb(&probe, d);
                    m[c][0] * rgb[0] + m[c][1] * rgb[1] + m[c][2] * rgb[2]
                });
                for (i, e) in direct.iter().enumerate() {
                    let o = out[to.offset(c, i)];
                    assert!(
                        (o - e).abs() < PROJ_TOL,
                        "{sh}->{to_name} ch{c} coef{i}: {o} vs {e}"
                    );
                }
            }
        }
    }
}

#[test]
fn round_trip_error_is_bounded_by_the_reproduction_metric() {
    let mut r = rng(2);
    for sh in [2usize, 3] {
        let from = Encoding::from_name(&format!("sh{sh}")).unwrap();
        for to_name in ["ad-linear", "ad-cos2", "ad-rbf", "ad-rgb"] {
            let to = Encoding::from_name(to_name).unwrap();
            let there = Converter::new(&from, &to);
            let back = Converter::new(&to, &from);
            let e = table::plain(&Basis::from_name(to_name).unwrap(), sh);
            for _ in 0..10 {
                let p: Vec<f64> = (0..from.coeffs_per_probe()).map(|_| r()).collect();
                let mut mid = vec![0.0; to.coeffs_per_probe()];
                let mut q = vec![0.0; p.len()];
                there.apply(&p, &mut mid);
                back.apply(&mid, &mut q);
                // per channel: |(M − I)c| ≤ |M − I|_2 |c| ≤ e_n |c|
                for c in 0..3 {
                    let (mut dn, mut pn) = (0.0, 0.0);
                    for k in 0..sh * sh {
                        dn += (q[3 * k + c] - p[3 * k + c]).powi(2);
                        pn += p[3 * k + c].powi(2);
                    }
                    assert!(
                        dn.sqrt() <= e * pn.sqrt() * (1.0 + 1e-9) + 1e-13,
                        "sh{sh}<->{to_name}"
                    );
                }
            }
        }
    }
}

#[test]
fn ycocg_round_trip_of_its_own_signal_is_exact() {
    // A YCoCg probe converted to RGB Bézier + linear... the signal is exactly
    // representable in ad-ycocg, so ad-ycocg -> ad-ycocg through a rich basis returns it.
    let mut r = rng(3);
    let y = Encoding::from_name("ad-ycocg").unwrap();
    let p: Vec<f64> = (0..60).map(|_| r()).collect();
    let same = Converter::new(&y, &y);
    let mut q = vec![0.0; 60];
    same.apply(&p, &mut q);
    for (a, b) in p.iter().zip(&q) {
        assert!((a - b).abs() < PROJ_TOL);
    }
    assert_eq!(y.space(), ColorSpace::YCoCg);
}

#[test]
fn f32_bulk_path_matches_f64() {
    let mut r = rng(4);
    let from = Encoding::from_name("sh3").unwrap();
    let to = Encoding::from_name("ad-rbf").unwrap();
    let conv = Converter::new(&from, &to);
    let n = 100;
    let src: Vec<f32> = (0..27 * n).map(|_| r() as f32).collect();
    let mut dst = vec![0.0f32; 36 * n];
    conv.apply_many_f32(&src, &mut dst);
    for p in 0..n {
        let s64: Vec<f64> = src[27 * p..27 * (p + 1)]
            .iter()
            .map(|&v| v as f64)
            .collect();
        let mut d64 = vec![0.0; 36];
        conv.apply(&s64, &mut d64);
        for k in 0..36 {
            // f32 accumulation of 9 terms of O(1): a few ulps
            assert!((dst[36 * p + k] as f64 - d64[k]).abs() < 1e-5);
        }
    }
}

#[test]
fn parallel_conversion_is_bit_identical_for_any_thread_count() {
    let mut r = rng(5);
    for (a, b) in [("sh3", "ad-rbf"), ("sh3", "ad-ycocg"), ("ad-ycocg", "sh2")] {
        let from = Encoding::from_name(a).unwrap();
        let to = Encoding::from_name(b).unwrap();
        let conv = Converter::new(&from, &to);
        let n = 10_000;
        let src: Vec<f32> = (0..from.coeffs_per_probe() * n)
            .map(|_| r() as f32)
            .collect();
        let mut serial = vec![0.0f32; to.coeffs_per_probe() * n];
        conv.apply_many_f32(&src, &mut serial);
        let mut one = vec![0.0f32; serial.len()];
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        pool.install(|| conv.apply_par(&src, &mut one, &|_| {}));
        let mut many = vec![0.0f32; serial.len()];
        let count = std::sync::atomic::AtomicUsize::new(0);
        conv.apply_par(&src, &mut many, &|k| {
            count.fetch_add(k, std::sync::atomic::Ordering::Relaxed);
        });
        assert_eq!(count.into_inner(), n, "progress counts every probe once");
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&serial), bits(&one), "{a}->{b}");
        assert_eq!(bits(&one), bits(&many), "{a}->{b}");
    }
}

/// Converter output agrees with the stored file to f32 rounding of a few operations.
const FILE_TOL: f32 = 1e-5;

#[test]
fn every_storable_encoding_name_converts_to_a_file_and_back() {
    use probepack::convert::{convert_file, ConvertOptions};
    use std::path::Path;
    let room = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fixtures/room/room.json"
    ));
    let dir = std::env::temp_dir().join(format!("probepack-names-{}", std::process::id()));
    let to = |name: &str| ConvertOptions {
        to: Some(name.parse().unwrap()),
        ..Default::default()
    };
    // Names the converter accepts beyond the plain basis list: the unnormalised linear
    // basis, SG with its sharpness, SG of any lobe count.
    for name in [
        "ad-linear-sbb",
        "sg12:8",
        "sg7",
        "ad-rbf-talk",
        "ad-ycocg-sbb",
    ] {
        let out = dir.join(format!("{}.ppvol", name.replace(':', "_")));
        let r = convert_file(room, &out, &to(name), &|_| {}).unwrap();
        assert_eq!(r.to_encoding, name);
        let back = convert_file(&out, &dir.join("back.ppvol"), &to("sh3"), &|_| {}).unwrap();
        assert_eq!(back.from_encoding, name);
        // The stored coefficients are the converter's, value for value.
        let (stored, _) = probepack::io::read_detected(&out, None, &Default::default()).unwrap();
        let set = stored.data.set();
        let (src, _) = probepack::io::read_detected(room, None, &Default::default()).unwrap();
        let src = probepack::convert::canonical(src.data).unwrap();
        let enc = Encoding::from_name(name).unwrap();
        let conv = Converter::new(&Encoding::from_name("sh3").unwrap(), &enc);
        let p = 1009; // a lit probe
                      // None of these is SH, so the default stores the irradiance: Â_l per band.
        let input: Vec<f64> = src.set().coeffs[p * 27..(p + 1) * 27]
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                v as f64 * probepack::sh::irradiance_factor(probepack::sh::band_of(i / 3).0)
            })
            .collect();
        let mut want = vec![0.0f64; enc.coeffs_per_probe()];
        conv.apply(&input, &mut want);
        let got = &set.coeffs[p * want.len()..(p + 1) * want.len()];
        for (g, w) in got.iter().zip(&want) {
            let w = *w as f32;
            assert!(
                (g - w).abs() <= FILE_TOL * (1.0 + w.abs()),
                "{name}: {g} vs {w}"
            );
        }
    }
    // A target no probe file can hold fails before anything is written.
    let out = dir.join("sh12.ppvol");
    assert!(convert_file(room, &out, &to("sh12"), &|_| {}).is_err());
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn convert_reports_the_exact_projection_loss_streamed_and_in_memory() {
    use probepack::convert::{convert_file, ConvertOptions};
    // Closed form: orthonormal SH3 -> SH2 loses exactly band 2, per probe
    // sqrt(Σ band-2 c² / Σ c²) over R, G, B (radiance kept: SH targets keep the signal).
    const LOSS_TOL: f64 = 1e-9; // f64 quadrature of exact SH Gram blocks, f32 inputs
    let dir = std::env::temp_dir().join(format!("probepack-loss-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut next = rng(41);
    let coeffs: Vec<f32> = (0..27 * 24).map(|_| next() as f32).collect();
    let input = common::write_sh3_volume(&dir, [4, 3, 2], coeffs.clone(), vec![true; 24]);
    let rel: Vec<f64> = coeffs
        .chunks(27)
        .map(|p| {
            let sq = |s: &[f32]| s.iter().map(|&x| (x as f64).powi(2)).sum::<f64>();
            (sq(&p[12..]) / sq(p)).sqrt()
        })
        .collect();
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    let (worst, max) = rel
        .iter()
        .enumerate()
        .fold((0, -1.0), |a, (i, &r)| if r > a.1 { (i, r) } else { a });
    let opts = ConvertOptions {
        to: Some("sh2".parse().unwrap()),
        ..Default::default()
    };
    // .ppvol to .ppvol streams; .ppvol to native JSON is the in-memory path.
    for out in ["sh2.ppvol", "sh2.json"] {
        let r = convert_file(&input, &dir.join(out), &opts, &|_| {}).unwrap();
        let l = r.projection_loss.expect("a loss for 24 probes");
        assert_eq!((l.probes, l.max_probe), (24, worst), "{out}");
        assert!(
            (l.mean - mean).abs() <= LOSS_TOL && (l.max - max).abs() <= LOSS_TOL,
            "{out}: {l:?} vs {mean} {max}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
