//! `--signal`: the stored signal (radiance, irradiance, irradiance/π) against independent
//! formulas: numeric integration of the clamped cosine, brute-force irradiance of an SH
//! radiance, constants, round trips, the HDR irradiance fit; and the refusals.

use probepack::encoding::{Converter, Encoding};
use probepack::io::ProbeData;
use probepack::probe::{Convention, ProbeSet, Signal};
use probepack::sh;
use probepack::signal::{default_signal, to_signal, StoredSignal};
use std::f64::consts::PI;
use std::path::Path;

const ROOM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/room/room.json");

/// Gauss–Legendre integration of polynomials up to the degree of the rule: f64 rounding.
const QUAD_TOL: f64 = 1e-12;
/// f32 storage of coefficients (relative, with a floor of the signal's scale).
const F32_TOL: f64 = 2e-6;

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// Legendre P_l(t) by Bonnet's recurrence (independent of `sh`).
fn legendre(l: usize, t: f64) -> f64 {
    let (mut p0, mut p1) = (1.0, t);
    if l == 0 {
        return 1.0;
    }
    for n in 1..l {
        let p2 = ((2 * n + 1) as f64 * t * p1 - n as f64 * p0) / (n + 1) as f64;
        p0 = p1;
        p1 = p2;
    }
    p1
}

#[test]
fn a_hat_closed_form_matches_numeric_integration_of_the_clamped_cosine() {
    // Funk–Hecke: Â_l = 2π ∫_{-1}^{1} max(0, t) P_l(t) dt = 2π ∫_0^1 t P_l(t) dt; the
    // integrand is a polynomial of degree l + 1 on [0, 1], which a 16-point rule (on
    // [0, 1], weights summing to 1) integrates exactly.
    let (xs, ws) = probepack::quadrature::gauss_legendre(16);
    for l in 0..=20 {
        let num: f64 = xs
            .iter()
            .zip(&ws)
            .map(|(&t, &w)| w * t * legendre(l, t))
            .sum::<f64>()
            * 2.0
            * PI;
        let a = sh::irradiance_factor(l);
        assert!(
            (a - num).abs() <= QUAD_TOL,
            "l = {l}: closed form {a} vs numeric {num}"
        );
    }
}

fn sh3_set(coeffs: Vec<f32>, convention: Convention) -> ProbeData {
    ProbeData::Set(ProbeSet::new("sh3", convention, coeffs, 27, None).unwrap())
}

#[test]
fn irradiance_of_a_constant_radiance_is_pi_times_it() {
    let l = [0.7f64, 1.3, 2.0];
    let mut c = vec![0.0f32; 27];
    for ch in 0..3 {
        c[ch] = (l[ch] * 2.0 * PI.sqrt()) as f32; // L_00 = L / Y_00
    }
    let sh3 = Encoding::from_name("sh3").unwrap();
    for (s, factor) in [
        (StoredSignal::Irradiance, PI),
        (StoredSignal::IrradianceOverPi, 1.0),
        (StoredSignal::Radiance, 1.0),
    ] {
        let d = to_signal(sh3_set(c.clone(), Convention::canonical()), s).unwrap();
        assert_eq!(d.set().convention.signal, s.signal());
        assert_eq!(d.set().convention.scale, s.scale());
        for dir in [[0.0, 1.0, 0.0], [0.6, 0.0, -0.8], [-0.36, 0.48, 0.8]] {
            let e = sh3.eval_rgb(d.set().probe(0), dir);
            for ch in 0..3 {
                let want = factor * l[ch];
                assert!((e[ch] - want).abs() <= F32_TOL * want, "{s:?}: {e:?}");
            }
        }
        // The Ambient Dice RBF is a partition of unity: it holds the constant exactly.
        let rbf = Encoding::from_name("ad-rbf").unwrap();
        let conv = Converter::new(&sh3, &rbf);
        let src: Vec<f64> = d.set().coeffs.iter().map(|&v| v as f64).collect();
        let mut out = vec![0.0; rbf.coeffs_per_probe()];
        conv.apply(&src, &mut out);
        let e = rbf.eval_rgb(&out, [0.3, -0.9, 0.316227766]);
        for ch in 0..3 {
            let want = factor * l[ch];
            assert!((e[ch] - want).abs() <= 1e-5 * want, "ad-rbf {s:?}: {e:?}");
        }
    }
}

/// Brute force E(n) = ∫ max(0, n·ω) L(ω) dω over the hemisphere about n: Gauss–Legendre
/// in μ = n·ω ∈ [0, 1] times a uniform rule in φ: exact, since the φ rule integrates the
/// trigonometric terms of the polynomial integrand exactly and leaves a polynomial in μ.
fn brute_irradiance(l: &[f64], order: usize, n: [f64; 3]) -> f64 {
    let a = if n[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let dot = a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
    let t1 = {
        let v = [a[0] - dot * n[0], a[1] - dot * n[1], a[2] - dot * n[2]];
        let m = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        [v[0] / m, v[1] / m, v[2] / m]
    };
    let t2 = [
        n[1] * t1[2] - n[2] * t1[1],
        n[2] * t1[0] - n[0] * t1[2],
        n[0] * t1[1] - n[1] * t1[0],
    ];
    let (xs, ws) = probepack::quadrature::gauss_legendre(24);
    let nphi = 48;
    let mut y = vec![0.0; l.len()];
    let mut e = 0.0;
    for (&mu, &w) in xs.iter().zip(&ws) {
        let s = (1.0 - mu * mu).sqrt();
        for j in 0..nphi {
            let phi = 2.0 * PI * (j as f64 + 0.5) / nphi as f64;
            let (sp, cp) = phi.sin_cos();
            let d: [f64; 3] = std::array::from_fn(|i| s * (cp * t1[i] + sp * t2[i]) + mu * n[i]);
            sh::eval(order, d, &mut y);
            let lv: f64 = y.iter().zip(l).map(|(a, b)| a * b).sum();
            e += w * (2.0 * PI / nphi as f64) * mu * lv;
        }
    }
    e
}

#[test]
fn irradiance_of_an_sh_radiance_matches_brute_force_integration() {
    // A directional-ish lobe (sh3 of a clamped cosine towards d0, plus noise) and a
    // random sh5, whose odd band 3 the convolution removes.
    let mut r = rng(7);
    for order in [3usize, 5] {
        let n = order * order;
        let l: Vec<f64> = (0..n)
            .map(|k| {
                let band = sh::band_of(k).0;
                if band == 0 {
                    2.0
                } else {
                    r() / (band as f64)
                }
            })
            .collect();
        let mut stored = vec![0.0f32; 3 * n];
        for k in 0..n {
            for ch in 0..3 {
                stored[3 * k + ch] = (l[k] * (1.0 + 0.1 * ch as f64)) as f32;
            }
        }
        let lf: Vec<f64> = (0..n).map(|k| stored[3 * k] as f64).collect();
        let name = format!("sh{order}");
        let set =
            ProbeSet::new(name.as_str(), Convention::canonical(), stored, 3 * n, None).unwrap();
        let d = to_signal(ProbeData::Set(set), StoredSignal::Irradiance).unwrap();
        let enc = Encoding::from_name(&name).unwrap();
        let e0 = brute_irradiance(&lf, order, [0.0, 1.0, 0.0]).abs();
        for dir in [
            [0.0, 1.0, 0.0],
            [0.6, 0.0, -0.8],
            [-0.36, 0.48, 0.8],
            [0.0, -1.0, 0.0],
        ] {
            let want = brute_irradiance(&lf, order, dir);
            let got = enc.eval_rgb(d.set().probe(0), dir)[0];
            assert!(
                (got - want).abs() <= F32_TOL * e0,
                "{name} at {dir:?}: {got} vs brute force {want}"
            );
        }
    }
}

#[test]
fn radiance_irradiance_radiance_round_trip_is_exact_for_sh3() {
    let (src, _) =
        probepack::io::read_detected(Path::new(ROOM), None, &Default::default()).unwrap();
    let data = probepack::convert::canonical(src.data).unwrap();
    let l = data.set().coeffs.clone();
    for s in [StoredSignal::Irradiance, StoredSignal::IrradianceOverPi] {
        let e = to_signal(data.clone(), s).unwrap();
        let back = to_signal(e, StoredSignal::Radiance).unwrap();
        assert_eq!(back.set().convention, Convention::canonical());
        let scale = l.iter().fold(0.0f32, |m, v| m.max(v.abs())) as f64;
        for (a, b) in l.iter().zip(&back.set().coeffs) {
            assert!(((a - b).abs() as f64) <= F32_TOL * scale, "{a} vs {b}");
        }
    }
}

#[test]
fn irradiance_with_data_in_a_null_band_is_not_turned_back_into_radiance() {
    let irr = Convention {
        signal: Signal::Irradiance,
        ..Convention::canonical()
    };
    let mut c = vec![0.0f32; 48];
    c[0] = 1.0;
    c[3 * 10 + 1] = 0.25; // band 3 (k = 9..15), green
    let set = ProbeSet::new("sh4", irr, c.clone(), 48, None).unwrap();
    let e = to_signal(ProbeData::Set(set.clone()), StoredSignal::Radiance).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("--signal") && msg.contains("irradiance-over-pi"),
        "{msg}"
    );
    assert!(
        msg.contains("probe 0, coefficient 31") && msg.contains("band 3"),
        "{msg}"
    );
    // Irradiance to irradiance/π keeps band 3 as it is (no division by Â_3 = 0).
    let o = to_signal(ProbeData::Set(set), StoredSignal::IrradianceOverPi).unwrap();
    assert!((o.set().coeffs[31] as f64 - 0.25 / PI).abs() < 1e-8);
    // Without band-3 data the way back is open.
    c[31] = 0.0;
    let set = ProbeSet::new("sh4", irr, c, 48, None).unwrap();
    let r = to_signal(ProbeData::Set(set), StoredSignal::Radiance).unwrap();
    assert!((r.set().coeffs[0] as f64 - 1.0 / PI).abs() < 1e-7);
}

#[test]
fn non_sh_input_changes_scale_but_not_signal() {
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let irr = Convention {
        signal: Signal::Irradiance,
        ..Convention::canonical()
    };
    let c: Vec<f32> = (0..rbf.coeffs_per_probe())
        .map(|i| 1.0 + i as f32 * 0.1)
        .collect();
    let set = ProbeSet::new("ad-rbf", irr, c.clone(), rbf.coeffs_per_probe(), None).unwrap();
    let o = to_signal(ProbeData::Set(set.clone()), StoredSignal::IrradianceOverPi).unwrap();
    assert!((o.set().coeffs[5] as f64 - c[5] as f64 / PI).abs() < 1e-7);
    let e = to_signal(ProbeData::Set(set), StoredSignal::Radiance).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("--signal") && msg.contains("only SH input"),
        "{msg}"
    );
}

#[test]
fn unknown_signal_names_the_flag_and_the_choices() {
    let msg = StoredSignal::from_name("luminance")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("--signal"), "{msg}");
    for s in StoredSignal::ALL {
        assert!(msg.contains(s.name()), "{msg}");
        assert_eq!(StoredSignal::from_name(s.name()).unwrap(), s);
    }
}

#[test]
fn default_is_irradiance_for_targets_without_a_convolution() {
    let rad = Convention::canonical();
    let irr_pi = Convention::prescaled(probepack::probe::Frame::Y_UP_LEFT);
    let e = |n: &str| Encoding::from_name(n).unwrap();
    for n in ["ad-rbf", "ad-ycocg", "ambient-cube", "sg12", "ad-linear"] {
        assert_eq!(
            default_signal(&rad, [&e(n)]),
            StoredSignal::Irradiance,
            "{n}"
        );
        assert_eq!(
            default_signal(&irr_pi, [&e(n)]),
            StoredSignal::IrradianceOverPi
        );
    }
    assert_eq!(default_signal(&rad, [&e("sh3")]), StoredSignal::Radiance);
    assert_eq!(
        default_signal(&irr_pi, [&e("sh2")]),
        StoredSignal::IrradianceOverPi
    );
    // A budget search stores one signal: irradiance as soon as one candidate needs it.
    assert_eq!(
        default_signal(&rad, [&e("sh3"), &e("ad-rbf")]),
        StoredSignal::Irradiance
    );
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-signal-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn convert_stores_irradiance_for_ambient_dice_and_keeps_sh_radiance() {
    use probepack::convert::{convert_file, ConvertOptions};
    let dir = tmp("convert");
    let opts = |to: &str, s: Option<StoredSignal>| ConvertOptions {
        to: Some(to.parse().unwrap()),
        signal: s,
        ..Default::default()
    };
    let read = |p: &Path| {
        probepack::io::read_detected(p, None, &Default::default())
            .unwrap()
            .0
            .data
    };
    let room = read(Path::new(ROOM));
    let room = probepack::convert::canonical(room).unwrap();
    let sh3 = Encoding::from_name("sh3").unwrap();
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let conv = Converter::new(&sh3, &rbf);
    let p = 1009; // a lit probe
    let radiance: Vec<f64> = room.set().probe(p).iter().map(|&v| v as f64).collect();
    for (s, want_signal) in [
        (None, StoredSignal::Irradiance),
        (
            Some(StoredSignal::IrradianceOverPi),
            StoredSignal::IrradianceOverPi,
        ),
        (Some(StoredSignal::Radiance), StoredSignal::Radiance),
    ] {
        let out = dir.join(format!("rbf-{}.ppvol", want_signal.name()));
        let r = convert_file(Path::new(ROOM), &out, &opts("ad-rbf", s), &|_| {}).unwrap();
        assert_eq!(r.signal, want_signal.name());
        let got = read(&out);
        assert_eq!(StoredSignal::of(&got.set().convention), Some(want_signal));
        // Independent route: Â_l per band on the radiance, scale, then the projection.
        let input: Vec<f64> = (0..27)
            .map(|i| {
                let a = match want_signal {
                    StoredSignal::Radiance => 1.0,
                    _ => sh::irradiance_factor(sh::band_of(i / 3).0),
                };
                radiance[i] * a * want_signal.scale()
            })
            .collect();
        let mut want = vec![0.0; 18];
        conv.apply(&input, &mut want);
        let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (g, w) in got.set().probe(p).iter().zip(&want) {
            assert!(
                (*g as f64 - w).abs() <= 1e-5 * scale,
                "{want_signal:?}: {g} vs {w}"
            );
        }
    }
    // SH targets keep the input's signal.
    let out = dir.join("sh2.ppvol");
    let r = convert_file(Path::new(ROOM), &out, &opts("sh2", None), &|_| {}).unwrap();
    assert_eq!(r.signal, "radiance");
    // An engine format stores its own signal: another explicit one fails before writing.
    let out = dir.join("x.unity.json");
    let e = convert_file(
        Path::new(ROOM),
        &out,
        &opts("sh3", Some(StoredSignal::Radiance)),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("--signal") && e.contains("irradiance-over-pi"),
        "{e}"
    );
    assert!(!out.exists());
    // Irradiance Ambient Dice cannot give radiance back: refused before writing.
    let rbf_irr = dir.join("rbf-irradiance.ppvol");
    let out = dir.join("back.ppvol");
    let e = convert_file(
        &rbf_irr,
        &out,
        &opts("sh3", Some(StoredSignal::Radiance)),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--signal") && e.contains("only SH input"), "{e}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_hdr_map_converts_to_the_exact_irradiance_fit_report_uses() {
    use probepack::convert::{convert_file, ConvertOptions};
    let p = format!(
        "{}/../shared/data/probes/pisa.hdr",
        env!("CARGO_MANIFEST_DIR")
    );
    let (map, _) =
        probepack::envmap::EnvMap::read(Path::new(&p), probepack::envmap::NonFinitePolicy::Reject)
            .unwrap();
    let dir = tmp("hdr");
    let rbf = Encoding::from_name("ad-rbf").unwrap();
    let out = dir.join("pisa.json");
    let o = ConvertOptions {
        to: Some("ad-rbf".parse().unwrap()),
        ..Default::default()
    };
    let r = convert_file(Path::new(&p), &out, &o, &|_| {}).unwrap();
    assert_eq!(r.signal, "irradiance");
    let (got, _) = probepack::io::read_detected(&out, None, &Default::default()).unwrap();
    let (want, _) = probepack::envproj::project_irradiance(&map, &rbf);
    for (g, w) in got.data.set().coeffs.iter().zip(&want) {
        assert_eq!(*g, *w as f32);
    }
    // SH irradiance: the same fit, and Funk–Hecke (Â_l times the radiance fit) agrees to
    // the fit's quadrature accuracy (`envproj::IRRADIANCE_RULE_ORDER`: 1e-4 of E0).
    let sh3 = Encoding::from_name("sh3").unwrap();
    let out = dir.join("pisa_sh3.json");
    let o = ConvertOptions {
        to: Some("sh3".parse().unwrap()),
        signal: Some(StoredSignal::Irradiance),
        ..Default::default()
    };
    convert_file(Path::new(&p), &out, &o, &|_| {}).unwrap();
    let (got, _) = probepack::io::read_detected(&out, None, &Default::default()).unwrap();
    let (rad, _) = probepack::envproj::project_radiance(&map, &sh3);
    let e0 = PI * rad[0];
    for (i, g) in got.data.set().coeffs.iter().enumerate() {
        let fh = rad[i] * sh::irradiance_factor(sh::band_of(i / 3).0);
        assert!((*g as f64 - fh).abs() <= 1e-4 * e0, "{i}: {g} vs {fh}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn pack_records_the_signal_and_validate_measures_it() {
    use probepack::pack::pipeline::{pack_file, PackFileOptions};
    use probepack::pack::{Profile, Storage};
    let dir = tmp("pack");
    let opts = PackFileOptions {
        directions: 256,
        ..PackFileOptions::new(
            "ad-rbf".parse().unwrap(),
            Storage::Rgba16f,
            Profile::Default,
        )
    };
    let (path, m) = pack_file(Path::new(ROOM), &dir, "room", &opts, &|_| {}).unwrap();
    assert_eq!(m.convention["signal"], "irradiance");
    assert_eq!(m.convention["scale"], 1.0);
    let e = m.error.clone().unwrap();
    let v = probepack::validate::validate(
        Path::new(ROOM),
        None,
        &Default::default(),
        &path,
        &Default::default(),
        256,
    )
    .unwrap();
    assert_eq!(
        v.error, e,
        "validate measures the stored signal, as pack did"
    );
    let t = probepack::validate::Thresholds {
        signal: Some(StoredSignal::Radiance),
        ..Default::default()
    };
    let err =
        probepack::validate::validate(Path::new(ROOM), None, &Default::default(), &path, &t, 256)
            .unwrap_err()
            .to_string();
    assert!(
        err.contains("--signal") && err.contains("irradiance"),
        "{err}"
    );
    // The radiance of the same room, packed the same way, rings more: irradiance is
    // smoother, so its conversion to the lobes loses less.
    let (_, mr) = pack_file(
        Path::new(ROOM),
        &dir,
        "room_radiance",
        &PackFileOptions {
            signal: Some(StoredSignal::Radiance),
            ..opts
        },
        &|_| {},
    )
    .unwrap();
    assert_eq!(mr.convention["signal"], "radiance");
    let er = mr.error.unwrap();
    assert!(
        e.conversion.rel_rmse.mean < er.conversion.rel_rmse.mean,
        "irradiance {} vs radiance {}",
        e.conversion.rel_rmse.mean,
        er.conversion.rel_rmse.mean
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
