//! The error between probes (`formats/between.md`) against oracles written here from
//! first principles: the 8-texel trilinear blend of the written textures' decoded
//! texels at the cell points, the value mapping applied by hand, and the lookup
//! evaluated direction by direction; for affine mappings, the bound by the blend of
//! the corner probes' errors.

mod common;

use probepack::budget::Budget;
use probepack::encoding::Encoding;
use probepack::io::{self, FormatKind, ProbeData};
use probepack::metrics::DirectionSet;
use probepack::pack::pipeline::{pack_file, PackFileOptions};
use probepack::pack::{PackOptions, RangeMap, Storage, Transfer};
use std::path::{Path, PathBuf};

const DIRS: usize = 256;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("probepack-between-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A lit SH3 volume with variation across it (written in the native binary format).
fn scene(dir: &Path, dims: [u32; 3], valid: impl Fn(u32, u32, u32) -> bool) -> PathBuf {
    let mut coeffs = Vec::new();
    let mut v = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                v.push(valid(x, y, z));
                let t = (x as f32 * 0.9 + y as f32 * 0.5 + z as f32 * 0.7).sin();
                for k in 0..9 {
                    for c in 0..3 {
                        let base = match k {
                            0 => 2.0 + 0.8 * t,
                            1..=3 => 0.6 * t * (k as f32 + c as f32).cos(),
                            _ => 0.2 * (t * k as f32).sin(),
                        };
                        coeffs.push(base * [1.0, 0.8, 0.6][c]);
                    }
                }
            }
        }
    }
    common::write_sh3_volume(dir, dims, coeffs, v)
}

fn opts(encoding: &str, storage: Storage, transfer: Transfer) -> PackFileOptions {
    let profile = probepack::pack::Profile::Fast;
    PackFileOptions {
        pack: PackOptions::with_profile(storage, profile, transfer),
        directions: DIRS,
        candidates: Vec::new(),
        signal: Some(probepack::signal::StoredSignal::Radiance),
        ..PackFileOptions::new(encoding.parse().unwrap(), storage, profile)
    }
}

/// The cell fractions sampled (the centre, then a tetrahedron), as the format note
/// lists them.
const FRACTIONS: [[f64; 3]; 5] = [
    [0.5, 0.5, 0.5],
    [0.25, 0.25, 0.25],
    [0.75, 0.75, 0.25],
    [0.75, 0.25, 0.75],
    [0.25, 0.75, 0.75],
];

/// RMSE over directions and channels, equal direction weights (a Fibonacci set).
fn rmse(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).powi(2)).sum::<f64>() / 3.0)
        .sum();
    (s / a.len() as f64).sqrt()
}

/// What the oracle needs of a packed volume: per texture its slot, map and decoded
/// stored texels (before the value mapping).
struct Written {
    enc: Encoding,
    textures: Vec<(probepack::pack::TextureSlot, RangeMap, Vec<[f32; 3]>)>,
}

fn written(manifest: &Path) -> Written {
    let m = probepack::pack::manifest::Manifest::read(manifest).unwrap();
    let dir = manifest.parent().unwrap();
    let textures = m
        .textures
        .iter()
        .map(|t| {
            let tex =
                probepack::container::read_texture(&dir.join(t.file.as_ref().unwrap())).unwrap();
            let raw = probepack::pack::decode_texture(&tex, &RangeMap::identity(Transfer::Linear))
                .unwrap();
            (t.slot.clone(), t.map().unwrap(), raw)
        })
        .collect();
    Written {
        enc: Encoding::from_name(&m.encoding).unwrap(),
        textures,
    }
}

/// T⁻¹(s)·scale + bias, by hand.
fn unmap(m: &RangeMap, s: f64, c: usize) -> f64 {
    let t = match m.transfer {
        Transfer::Linear => s,
        Transfer::Sqrt => s * s,
    };
    t * f64::from(m.scale[c]) + f64::from(m.bias[c])
}

/// Coefficients at cell `cell` + `f`: per texture, `filter_first` blends the stored
/// texels and then maps (the GPU), else maps each texel then blends (the blend of
/// the decoded probes).
fn oracle_coeffs(
    w: &Written,
    dims: [u32; 3],
    cell: [u32; 3],
    f: [f64; 3],
    filter_first: bool,
) -> Vec<f64> {
    let mut out = vec![0.0; w.enc.coeffs_per_probe()];
    for (slot, map, raw) in &w.textures {
        for (c, ch) in slot.channels.iter().enumerate() {
            let Some(k) = ch else { continue };
            let mut acc = 0.0;
            for dz in 0..2u32 {
                for dy in 0..2u32 {
                    for dx in 0..2u32 {
                        let d = [dx, dy, dz];
                        let wgt: f64 = (0..3)
                            .map(|a| if d[a] == 1 { f[a] } else { 1.0 - f[a] })
                            .product();
                        let q: [u32; 3] = [0, 1, 2].map(|a| (cell[a] + d[a]).min(dims[a] - 1));
                        let i = (q[0] + dims[0] * (q[1] + dims[1] * q[2])) as usize;
                        let s = f64::from(raw[i][c]);
                        acc += wgt * if filter_first { s } else { unmap(map, s, c) };
                    }
                }
            }
            out[*k] = if filter_first {
                unmap(map, acc, c)
            } else {
                acc
            };
        }
    }
    out
}

/// Per point (cells in x-fastest order, [`FRACTIONS`] each): the total RMSE of the
/// oracle lookup against the blended input, and the blend of the corner probes'
/// decoded RMSEs.
fn oracle(input: &Path, manifest: &Path, filter_first: bool) -> (Vec<f64>, Vec<f64>) {
    let data = io::read(input, None, &Default::default()).unwrap().data;
    let ProbeData::Volume(v) = &data else {
        panic!("a volume")
    };
    let dims = v.dims;
    let (ienc, icoeffs) = (&v.set.encoding, &v.set.coeffs);
    let w = written(manifest);
    let set = DirectionSet::fibonacci(DIRS);
    let eval = |enc: &Encoding, c: &[f64]| -> Vec<[f64; 3]> {
        set.dirs.iter().map(|d| enc.eval_rgb(c, *d)).collect()
    };
    let probe = |p: usize| -> Vec<f64> {
        icoeffs[p * 27..(p + 1) * 27]
            .iter()
            .map(|&x| f64::from(x))
            .collect()
    };
    // Each probe's own decoded error (texel = probe).
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let probe_err: Vec<f64> = (0..n)
        .map(|p| {
            let q = [
                p as u32 % dims[0],
                (p as u32 / dims[0]) % dims[1],
                p as u32 / (dims[0] * dims[1]),
            ];
            let dec = oracle_coeffs(&w, dims, q, [0.0; 3], false);
            rmse(&eval(ienc, &probe(p)), &eval(&w.enc, &dec))
        })
        .collect();
    let (mut errs, mut bound) = (Vec::new(), Vec::new());
    for z in 0..dims[2] - 1 {
        for y in 0..dims[1] - 1 {
            for x in 0..dims[0] - 1 {
                let cell = [x, y, z];
                let idx = |d: [u32; 3]| {
                    ((x + d[0]) + dims[0] * ((y + d[1]) + dims[1] * (z + d[2]))) as usize
                };
                if (0..8).any(|i| !v.valid[idx([i & 1, (i >> 1) & 1, i >> 2])]) {
                    continue;
                }
                for f in FRACTIONS {
                    let mut r = vec![0.0; 27];
                    let mut b = 0.0;
                    for i in 0..8u32 {
                        let d = [i & 1, (i >> 1) & 1, i >> 2];
                        let wgt: f64 = (0..3)
                            .map(|a| if d[a] == 1 { f[a] } else { 1.0 - f[a] })
                            .product();
                        for (o, x) in r.iter_mut().zip(probe(idx(d))) {
                            *o += wgt * x;
                        }
                        b += wgt * probe_err[idx(d)];
                    }
                    let t = oracle_coeffs(&w, dims, cell, f, filter_first);
                    errs.push(rmse(&eval(ienc, &r), &eval(&w.enc, &t)));
                    bound.push(b);
                }
            }
        }
    }
    (errs, bound)
}

/// The module filters in f64 and rounds the filtered value to f32 (as a sampler
/// returns it), the oracle keeps f64: relative agreement of the means to f32 rounding
/// of O(1) values, summed over 27 coefficients.
const MEAN_TOL: f64 = 1e-5;

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn affine_layouts_are_bounded_by_the_blend_of_their_probes_errors() {
    let dir = tmp("affine");
    let dims = [6, 5, 4];
    let input = scene(&dir, dims, |x, y, z| !(x == 2 && y == 3 && z == 1));
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "v",
        &opts("sh3", Storage::Bc6h, Transfer::Linear),
        &|_| {},
    )
    .unwrap();
    let b = m.error.as_ref().unwrap().between.clone().expect("a volume");
    let (errs, bound) = oracle(&input, &path, true);
    // 5 × 4 × 3 cells, 8 of them touch the invalid probe.
    assert_eq!(b.points, (60 - 8) * 5);
    assert_eq!(errs.len(), b.points);
    let got = b.total.rmse.mean;
    assert!(
        (got - mean(&errs)).abs() <= MEAN_TOL * got,
        "{got} vs {}",
        mean(&errs)
    );
    // The RMS error is a norm: at every point at most the blend of the corners'.
    for (e, bd) in errs.iter().zip(&bound) {
        assert!(*e <= bd * (1.0 + 1e-9) + 1e-12, "{e} > {bd}");
    }
    assert!(b.total.rmse.max > 0.0);
    // validate re-measures it from the files and agrees with the record.
    let v = probepack::validate::validate(
        &input,
        None,
        &Default::default(),
        &path,
        &probepack::validate::Thresholds {
            checks: Budget::parse(&format!("between-rmse-mean={}", got * 0.5))
                .unwrap()
                .limits,
            ..Default::default()
        },
        DIRS,
    )
    .unwrap();
    assert!(v.record.pass, "{:?}", v.record);
    assert_eq!(v.error.between.as_ref().unwrap().total, b.total);
    assert!(
        !v.pass && !v.checks[0].pass,
        "half the measured mean must fail"
    );
}

#[test]
fn a_sqrt_mapping_filters_the_stored_values_not_the_probes() {
    let dir = tmp("sqrt");
    let dims = [6, 5, 4];
    let input = scene(&dir, dims, |_, _, _| true);
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "v",
        &opts("sh2", Storage::Bc1, Transfer::Sqrt),
        &|_| {},
    )
    .unwrap();
    let b = m.error.unwrap().between.unwrap();
    let (gpu, _) = oracle(&input, &path, true);
    let (blend, _) = oracle(&input, &path, false);
    let got = b.total.rmse.mean;
    assert!(
        (got - mean(&gpu)).abs() <= MEAN_TOL * got,
        "{got} vs {}",
        mean(&gpu)
    );
    // Filtering √ values then squaring is not the blend of the squared probes: the
    // figure is the hardware's, not the (wrong) blend of decoded probes.
    let d = (mean(&gpu) - mean(&blend)).abs();
    assert!(
        d > 100.0 * MEAN_TOL * got,
        "sqrt filtering changed nothing: {d}"
    );
}

#[test]
fn between_limits_in_a_budget_are_met_on_the_files() {
    let dir = tmp("budget");
    let input = scene(&dir, [6, 5, 4], |_, _, _| true);
    let cands: Vec<(Encoding, Storage)> = ["sh2", "sh3"]
        .iter()
        .flat_map(|e| {
            [Storage::Bc1, Storage::Bc6h, Storage::Rgba16f].map(|s| (e.parse().unwrap(), s))
        })
        .collect();
    let base = PackFileOptions {
        candidates: cands,
        ..opts("sh3", Storage::Bc6h, Transfer::Linear)
    };
    let run = |budget: &str, name: &str| {
        let o = PackFileOptions {
            budget: Some(Budget::parse(budget).unwrap()),
            ..base.clone()
        };
        pack_file(&input, &dir.join(name), name, &o, &|_| {})
            .unwrap()
            .1
    };
    let loose = run("rel-rmse-p95=1", "loose");
    let lb = loose
        .error
        .as_ref()
        .unwrap()
        .between
        .as_ref()
        .unwrap()
        .total
        .rel_rmse
        .p95;
    // A between limit below what the loose choice gives picks another candidate
    // that meets it on the written files.
    let limit = lb * 0.5;
    let tight = run(
        &format!("rel-rmse-p95=1,between-rel-rmse-p95={limit}"),
        "tight",
    );
    let tb = tight.error.unwrap().between.unwrap().total.rel_rmse.p95;
    assert!(tb <= limit, "{tb} > {limit}");
    let rec = tight.budget.unwrap();
    assert!(rec.tried.len() > 1 && rec.tried[rec.chosen].met);
    assert!(rec.tried[0].measured[1] > limit);
    // a probe set has no grid: a between limit is refused before anything is written
    let set_in = dir.join("set.json");
    let data = io::read(&input, None, &Default::default()).unwrap().data;
    io::write(
        &set_in,
        FormatKind::NativeJson,
        &ProbeData::Set(data.set().clone()),
        &Default::default(),
    )
    .unwrap();
    let o = PackFileOptions {
        budget: Some(Budget::parse("between-rmse-mean=1").unwrap()),
        ..base.clone()
    };
    let e = pack_file(&set_in, &dir.join("set"), "s", &o, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("between"), "{e}");
    assert!(!dir.join("set").join("s.json").exists());
}

/// The record's sums and the oracle's take the same terms in different orders: f64
/// rounding of O(1) values.
const SUM_TOL: f64 = 1e-9;

#[test]
fn per_brick_records_the_worst_stored_copy_of_every_probe() {
    // Black for x < 30 (constant bricks, so per brick is written), lit beyond in BC6H:
    // boundary probes are stored by 2 to 4 bricks, each copy coded in its own blocks.
    let dir = tmp("copies");
    let dims = [32, 7, 5];
    let input = {
        let p = scene(&dir, dims, |_, _, _| true);
        let data = io::read(&p, None, &Default::default()).unwrap().data;
        let ProbeData::Volume(mut v) = data else {
            panic!()
        };
        for (i, c) in v.set.coeffs.chunks_exact_mut(27).enumerate() {
            if (i as u32 % dims[0]) < 30 {
                c.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        io::write(
            &p,
            FormatKind::NativeBin,
            &ProbeData::Volume(v),
            &Default::default(),
        )
        .unwrap();
        p
    };
    let o = PackFileOptions {
        per_brick: Some(4),
        // absolute: black probes beside lit ones in one BC6H brick have a tiny error
        // that is huge relative to their zero mean
        budget: Some(Budget::parse("rmse-p95=0.05").unwrap()),
        candidates: vec![("sh3".parse().unwrap(), Storage::Bc6h)],
        ..opts("sh3", Storage::Bc6h, Transfer::Linear)
    };
    let (path, m) = pack_file(&input, &dir.join("out"), "b", &o, &|_| {}).unwrap();
    let b = m.bricks.clone().expect("per brick is written");
    let grid = probepack::pack::bricks::BrickGrid::new(dims, 4).unwrap();
    let data = io::read(&input, None, &Default::default()).unwrap().data;
    let coeffs = &data.set().coeffs;
    let set = DirectionSet::fibonacci(DIRS);
    let enc: Encoding = "sh3".parse().unwrap();
    let g = &b.groups[0];
    let texs: Vec<_> = g
        .textures
        .iter()
        .map(|t| {
            let tex = probepack::container::read_texture(
                &path.parent().unwrap().join(t.file.as_ref().unwrap()),
            )
            .unwrap();
            (
                t.slot.clone(),
                probepack::pack::decode_texture(&tex, &t.map().unwrap()).unwrap(),
                t.size,
            )
        })
        .collect();
    // RMSE of every stored copy, brute force; per probe the worst.
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let mut worst = vec![0.0f64; n];
    let mut shared = 0;
    for (bi, e) in b.bricks.iter().enumerate() {
        for (t, p) in grid.extent(bi) {
            let dec: Vec<f64> = match (e.atlas, &e.constant) {
                (Some(a), _) => {
                    let l = [t % 4, (t / 4) % 4, t / 16].map(|v| v as u32);
                    let mut c = vec![0.0; 27];
                    for (slot, texels, size) in &texs {
                        let [x, y, z] = [0, 1, 2].map(|k| a[k] + l[k]);
                        let i = (x + size[0] * (y + size[1] * z)) as usize;
                        for (ch, k) in slot.channels.iter().enumerate() {
                            if let Some(k) = k {
                                c[*k] = f64::from(texels[i][ch]);
                            }
                        }
                    }
                    c
                }
                (None, Some(k)) => k.iter().map(|&v| f64::from(v)).collect(),
                _ => unreachable!(),
            };
            let r: Vec<f64> = coeffs[p * 27..(p + 1) * 27]
                .iter()
                .map(|&v| f64::from(v))
                .collect();
            let rv: Vec<[f64; 3]> = set.dirs.iter().map(|d| enc.eval_rgb(&r, *d)).collect();
            let tv: Vec<[f64; 3]> = set.dirs.iter().map(|d| enc.eval_rgb(&dec, *d)).collect();
            let e = rmse(&rv, &tv);
            if worst[p] != 0.0 && e != worst[p] {
                shared += 1;
            }
            worst[p] = worst[p].max(e);
        }
    }
    assert!(shared > 0, "copies of a boundary probe decode differently");
    let max = worst.iter().copied().fold(0.0f64, f64::max);
    let err = m.error.unwrap();
    let rec = err.total.rmse.max;
    assert!(
        (rec - max).abs() <= SUM_TOL * max,
        "recorded {rec}, worst copy {max}"
    );
    let mean = worst.iter().sum::<f64>() / n as f64;
    let rec_mean = err.total.rmse.mean;
    assert!(
        (rec_mean - mean).abs() <= SUM_TOL * mean,
        "recorded {rec_mean}, {mean}"
    );
    assert!(err.between.is_some());
}

/// An in-memory SH3 volume whose level spans 10³ along x (so neighbouring probes'
/// scales differ by ~2.7×), probe-major.
fn graded(dims: [u32; 3]) -> Vec<f32> {
    let mut c = Vec::new();
    for z in 0..dims[2] {
        for y in 0..dims[1] {
            for x in 0..dims[0] {
                let level = 10f32.powf(x as f32 * 3.0 / (dims[0] - 1) as f32);
                let t = (x as f32 * 0.9 + y as f32 * 0.5 + z as f32 * 0.7).sin();
                for k in 0..9 {
                    for ch in 0..3 {
                        let base = match k {
                            0 => 2.0 + 0.8 * t,
                            1..=3 => 0.6 * t * (k as f32 + ch as f32).cos(),
                            _ => 0.2 * (t * k as f32).sin(),
                        };
                        c.push(level * base * [1.0, 0.8, 0.6][ch]);
                    }
                }
            }
        }
    }
    c
}

#[test]
fn normalised_layout_filters_scale_and_values_separately() {
    use probepack::codec::normalised::Normalised;
    let dims = [7, 5, 2];
    let enc: Encoding = "sh3".parse().unwrap();
    let cpp = 27;
    let coeffs = graded(dims);
    let n = coeffs.len() / cpp;
    let prep = probepack::pack::pipeline::prepare(&enc, &coeffs, dims, None);
    for layout in [Normalised::Bc6h, Normalised::Bc6hSigned] {
        assert!(layout.applies_to(&enc) && !Normalised::YcocgChromaBc1.applies_to(&enc));
        let o = PackOptions::with_profile(
            layout.values(),
            probepack::pack::Profile::Fast,
            Transfer::Linear,
        );
        let vol = layout.pack(&prep, dims, &o, "graded").unwrap();
        assert_eq!(vol.bytes_per_probe, 9.0 + 2.0, "{}", layout.name());
        // The scale texture by hand: little-endian binary16 per probe, times the map.
        let sc = vol.scale.as_ref().unwrap();
        let t = &sc.texture;
        assert_eq!(t.format, probepack::texture::TextureFormat::R16Float);
        assert_eq!(t.data.len(), 2 * n);
        let scale: Vec<f64> = t
            .data
            .chunks(2)
            .map(|b| {
                f64::from(half::f16::from_le_bytes([b[0], b[1]]).to_f32())
                    * f64::from(sc.map.scale[0])
            })
            .collect();
        for p in 0..n {
            let m = coeffs[p * cpp..(p + 1) * cpp]
                .iter()
                .fold(0f64, |m, &v| m.max(f64::from(v).abs()));
            // Rounded up to the next half: at least the maximum, within one half ulp.
            assert!(
                scale[p] >= m && scale[p] <= m * (1.0 + 1.0 / 1024.0),
                "probe {p}"
            );
        }
        // The value textures by hand: BC6H decode per slice, then the value mapping.
        let per = (dims[0] * dims[1]) as usize;
        let mut raw = Vec::new();
        for pt in &vol.textures {
            let tex = pt.texture.as_ref().unwrap();
            let variant = match layout {
                Normalised::Bc6h => probepack::bc6h::Bc6hVariant::Unsigned,
                _ => probepack::bc6h::Bc6hVariant::Signed,
            };
            let mut v = Vec::new();
            for z in 0..dims[2] as usize {
                let bytes = tex.data.len() / dims[2] as usize;
                v.extend(
                    probepack::bc6h::decode_surface(
                        dims[0] as usize,
                        dims[1] as usize,
                        &tex.data[z * bytes..(z + 1) * bytes],
                        variant,
                    )
                    .unwrap(),
                );
            }
            assert_eq!(v.len(), per * dims[2] as usize);
            raw.push((pt.slot.clone(), pt.map, v));
        }
        // At the probes: scale × mapped value; normalised values stay near [−1, 1].
        for p in 0..n {
            for (slot, map, v) in &raw {
                for (c, ch) in slot.channels.iter().enumerate() {
                    let i = ch.unwrap();
                    let nv = unmap(map, f64::from(v[p][c]), c);
                    assert!(nv.abs() <= 1.05, "{} probe {p}: {nv}", layout.name());
                    let want = nv * scale[p];
                    let got = f64::from(vol.decoded[p * cpp + i]);
                    assert!((got - want).abs() <= 1e-6 * scale[p], "probe {p} {i}");
                }
            }
        }
        // Between: (Σ w·scale)·map(Σ w·raw), not the blend of the decoded probes.
        let mut far = 0f64;
        for cell in [[0, 0, 0], [2, 1, 0], [5, 3, 0]] {
            for f in FRACTIONS {
                let w = probepack::pack::between::weights(f);
                let corners = probepack::pack::between::corners(dims, cell);
                let s: f64 = corners.iter().zip(w).map(|(&q, wi)| wi * scale[q]).sum();
                let got = vol.coeffs_at(cell, f);
                for (slot, map, v) in &raw {
                    for (c, ch) in slot.channels.iter().enumerate() {
                        let i = ch.unwrap();
                        let fr: f64 = corners
                            .iter()
                            .zip(w)
                            .map(|(&q, wi)| wi * f64::from(v[q][c]))
                            .sum();
                        let want = s * unmap(map, fr, c);
                        // f32 rounding of the filtered values as they leave the sampler.
                        let tol = 1e-6 * s.abs().max(1.0);
                        assert!((got[i] - want).abs() <= tol, "{cell:?} {f:?} {i}");
                        let blend: f64 = corners
                            .iter()
                            .zip(w)
                            .map(|(&q, wi)| wi * f64::from(vol.decoded[q * cpp + i]))
                            .sum();
                        far = far.max((got[i] - blend).abs() / s);
                    }
                }
            }
        }
        // With scales 2.7× apart per probe, the product differs from the blend by far
        // more than compression error (values near 1).
        assert!(far > 0.05, "{}: {far}", layout.name());
    }
}

#[test]
fn report_csv_carries_the_between_columns_of_the_json() {
    use probepack::report::{self, Input, Normalised, ReportOptions};
    let dims = [5, 4, 3];
    let enc: Encoding = "sh3".parse().unwrap();
    let coeffs = graded(dims);
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    let input = Input::Probes {
        encoding: enc.clone(),
        coeffs,
        dims,
        valid: Some(vec![true; n]),
        convention: Default::default(),
    };
    let opts = ReportOptions {
        encodings: vec![enc],
        storages: vec![Storage::Rgba32f, Storage::Bc6hSigned],
        directions: 64,
        profiles: vec![probepack::pack::Profile::Fast],
        signal: Some(probepack::signal::StoredSignal::Radiance),
        lookup_samples: 1000,
        peers: Vec::new(),
        normalised: vec![Normalised::Bc6hSigned],
        ..Default::default()
    };
    let r = report::run(&input, "graded", &opts).unwrap();
    let dir = tmp("csv");
    report::write_outputs(&dir, &r).unwrap();
    let csv = std::fs::read_to_string(dir.join("report.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (st, pts, tot) = (
        col("storage"),
        col("between_points"),
        col("between_total_rel_rmse_mean"),
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 3);
    for (row, c) in rows.iter().zip(&r.candidates) {
        assert_eq!(row.len(), head.len());
        assert_eq!(row[st], c.storage);
        let b = c.between.as_ref().unwrap();
        assert_eq!(row[pts].parse::<usize>().unwrap(), b.points);
        assert_eq!(row[tot].parse::<f64>().unwrap(), b.total.rel_rmse.mean);
    }
    let norm = &r.candidates[2];
    assert_eq!(norm.storage, "norm-bc6h-signed");
    assert_eq!((norm.bytes_per_probe, norm.textures), (11.0, 10));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn chroma_over_y_multiplies_the_filtered_ratio_by_the_filtered_y() {
    use probepack::codec::normalised::Normalised;
    let dims = [6, 5, 2];
    let sh3: Encoding = "sh3".parse().unwrap();
    let enc: Encoding = "ad-ycocg".parse().unwrap();
    let src = graded(dims);
    let cpp = enc.coeffs_per_probe();
    let n = src.len() / 27;
    let mut coeffs = vec![0.0f32; n * cpp];
    probepack::encoding::Converter::new(&sh3, &enc).apply_many_f32(&src, &mut coeffs);
    let layout = Normalised::YcocgChromaBc1;
    assert!(layout.applies_to(&enc));
    let prep = probepack::pack::pipeline::prepare(&enc, &coeffs, dims, None);
    let o = PackOptions::with_profile(
        Storage::Bc6h,
        probepack::pack::Profile::Fast,
        Transfer::Linear,
    );
    let vol = layout.pack(&prep, dims, &o, "graded").unwrap();
    // 12 Y textures in BC6H (1 B) and 12 chroma textures in BC1 (0.5 B).
    assert_eq!(vol.bytes_per_probe, 18.0);
    assert!(vol.scale.is_none());
    let raw: Vec<_> = vol
        .textures
        .iter()
        .map(|t| {
            let tex = t.texture.as_ref().unwrap();
            let want = if t.slot.channels[2].is_some() {
                probepack::texture::TextureFormat::Bc6hUf16
            } else {
                probepack::texture::TextureFormat::Bc1Unorm
            };
            assert_eq!(tex.format, want, "{}", t.slot.name);
            let r = probepack::pack::decode_texture(tex, &RangeMap::identity(Transfer::Linear))
                .unwrap();
            (t.slot.clone(), t.map, r)
        })
        .collect();
    // The stored value at position i of probe p (Y, or a ratio), mapped by hand, and
    // its blend over a cell (filtering the stored texels, then mapping).
    let at = |i: usize, texel: &dyn Fn(&[[f32; 3]], usize) -> f64| -> f64 {
        for (slot, map, r) in &raw {
            for (c, ch) in slot.channels.iter().enumerate() {
                if *ch == Some(i) {
                    return unmap(map, texel(r, c), c);
                }
            }
        }
        panic!("position {i} not stored")
    };
    let mut chroma_err = 0.0f64;
    let mut count = 0usize;
    for p in 0..n {
        // The probe's luminance level: its largest vertex Y.
        let ymax = (0..12)
            .map(|v| f64::from(coeffs[p * cpp + enc.offset(0, 3 * v)]))
            .fold(0.0f64, f64::max);
        for v in 0..12 {
            let (y, c) = (enc.offset(0, 3 * v), [enc.offset(1, v), enc.offset(2, v)]);
            let yd = at(y, &|r, ch| f64::from(r[p][ch]));
            for (k, &ci) in c.iter().enumerate() {
                let ratio = at(ci, &|r, ch| f64::from(r[p][ch]));
                // BC1's range mapping covers the clamped ratios.
                assert!(ratio.abs() <= [2.0, 1.0][k] + 1e-3, "probe {p} vertex {v}");
                let got = f64::from(vol.decoded[p * cpp + ci]);
                assert!((got - ratio * yd).abs() <= 1e-5 * yd.abs().max(1.0));
                if ymax > 0.0 {
                    chroma_err += (got - f64::from(coeffs[p * cpp + ci])).abs() / ymax;
                    count += 1;
                }
            }
        }
    }
    // BC1's 5–6-bit endpoints over each texture's ratio range (|ratio| ≤ 2): a few
    // percent of the probe's luminance.
    const CHROMA_TOL: f64 = 0.05;
    assert!(
        chroma_err / (count as f64) < CHROMA_TOL,
        "{}",
        chroma_err / count as f64
    );
    for cell in [[0, 0, 0], [3, 2, 0]] {
        for f in FRACTIONS {
            let w = probepack::pack::between::weights(f);
            let corners = probepack::pack::between::corners(dims, cell);
            let blend = |i: usize| {
                at(i, &|r, ch| {
                    corners
                        .iter()
                        .zip(w)
                        .map(|(&q, wi)| wi * f64::from(r[q][ch]))
                        .sum()
                })
            };
            let got = vol.coeffs_at(cell, f);
            for v in 0..12 {
                let (y, c) = (enc.offset(0, 3 * v), [enc.offset(1, v), enc.offset(2, v)]);
                let yf = blend(y);
                assert!((got[y] - yf).abs() <= 1e-5 * yf.abs().max(1.0));
                for ci in c {
                    let want = blend(ci) * yf;
                    assert!(
                        (got[ci] - want).abs() <= 1e-5 * yf.abs().max(1.0),
                        "{cell:?} {f:?}"
                    );
                }
            }
        }
    }
}

/// The between measurement reports its points in chunks (`BETWEEN_TICK`) and gets the
/// numbers of one pass over every point; `validate_with` reports a `measuring` phase
/// that ends, with the same verdict as `validate`.
#[test]
fn between_ticks_through_its_points_without_changing_them() {
    use probepack::pack::between::{self, FilterSet, BETWEEN_TICK};
    use probepack::progress::Event;
    use std::sync::Mutex;
    let dir = tmp("ticks");
    let dims = [14, 14, 4];
    let input = scene(&dir, dims, |_, _, _| true);
    let (path, m) = pack_file(
        &input,
        &dir.join("out"),
        "v",
        &opts("sh3", Storage::Rgba16f, Transfer::Linear),
        &|_| {},
    )
    .unwrap();
    let fs = FilterSet::from_manifest(&path, &m).unwrap();
    let loaded = io::read(&input, None, &Default::default()).unwrap();
    let set = loaded.data.set();
    let (points, stride) = between::sample_points(dims, None);
    assert!(points.len() > BETWEEN_TICK, "{} points", points.len());
    let ticks = Mutex::new(Vec::new());
    let got = between::measure_volume_with(
        DIRS,
        &set.encoding,
        &set.coeffs,
        dims,
        None,
        &fs,
        &|d, t| ticks.lock().unwrap().push((d, t)),
    )
    .unwrap();
    let n = points.len();
    assert_eq!(
        ticks.into_inner().unwrap(),
        (1..=n.div_ceil(BETWEEN_TICK))
            .map(|k| ((k * BETWEEN_TICK).min(n), n))
            .collect::<Vec<_>>()
    );
    let all = between::point_errors(
        &DirectionSet::fibonacci(DIRS),
        &set.encoding,
        &set.coeffs,
        dims,
        &points,
        std::slice::from_ref(&fs.encoding),
        &|i| (0, fs.coeffs_at(points[i].cell, points[i].f)),
    );
    let want = between::summarize_points(&all, stride);
    assert_eq!(
        serde_json::to_string(&got).unwrap(),
        serde_json::to_string(&want).unwrap()
    );
    let log = Mutex::new(Vec::new());
    let v = probepack::validate::validate_with(
        &input,
        None,
        &Default::default(),
        &path,
        &Default::default(),
        DIRS,
        &|e| {
            log.lock().unwrap().push(match e {
                Event::Begin { phase, .. } => format!("begin {phase}"),
                Event::Advance { n, .. } => format!("advance {n}"),
                Event::End => "end".into(),
            })
        },
    )
    .unwrap();
    let log = log.into_inner().unwrap();
    assert_eq!(log.first().map(String::as_str), Some("begin measuring"));
    assert_eq!(log.last().map(String::as_str), Some("end"));
    // The input streams (`.ppvol`): one step for the pass over input and files.
    assert!(log.iter().any(|e| e == "advance 1"), "{log:?}");
    assert!(v.pass && v.record.pass, "{:?}", v.record);
}

/// BC6H blocks of one slice decoded by bcdec's half-float path (not the crate's f32
/// path that `pack` uses): texel-major f32, `w × h` texels.
fn bc6h_slice_by_halves(data: &[u8], w: usize, h: usize, signed: bool) -> Vec<[f32; 3]> {
    let bx = w.div_ceil(4);
    let mut out = vec![[0.0f32; 3]; w * h];
    for (b, block) in data.chunks_exact(16).enumerate() {
        let mut px = [0u16; 48];
        bcdec_rs::bc6h_half(block, &mut px, 12, signed);
        let (x0, y0) = (4 * (b % bx), 4 * (b / bx));
        for j in 0..4 {
            for i in 0..4 {
                if x0 + i < w && y0 + j < h {
                    let t = &px[3 * (4 * j + i)..3 * (4 * j + i) + 3];
                    out[(y0 + j) * w + x0 + i] =
                        [0, 1, 2].map(|c| half::f16::from_bits(t[c]).to_f32());
                }
            }
        }
    }
    out
}

/// Decoded values against the independent reconstruction: f32 rounding of a product
/// of O(1) values with the scale (relative).
const NORM_DECODE_TOL: f64 = 1e-6;

#[test]
fn normalised_layouts_pack_validate_and_decode_as_scale_times_values() {
    let dir = tmp("norm-pack");
    let dims = [6, 5, 4];
    let input = scene(&dir, dims, |x, y, z| !(x == 2 && y == 3 && z == 1));
    let n = (dims[0] * dims[1] * dims[2]) as usize;
    for (storage, container) in [
        (Storage::NormBc6h, "dds"),
        (Storage::NormBc6hSigned, "ktx2"),
    ] {
        let o = PackFileOptions {
            container: container.parse().unwrap(),
            ..opts("ad-rbf", storage, Transfer::Linear)
        };
        let out = dir.join(storage.name());
        let (path, m) = pack_file(&input, &out, "v", &o, &|_| {}).unwrap();
        assert_eq!(m.storage, storage.name());
        assert_eq!(
            m.shader.as_deref(),
            Some(&*format!("ad-rbf/{}", storage.name()))
        );
        assert!(m
            .textures
            .iter()
            .all(|t| t.format == storage.values().name()));
        let lo = m.left_out.as_ref().unwrap();
        let written = m.textures.iter().filter(|t| t.file.is_some()).count();
        assert_eq!(
            lo.bytes_per_probe,
            written as f64 + 2.0,
            "values + R16F scale"
        );
        let ps = m.probe_scale.clone().expect("a scale texture");
        assert_eq!((ps.format.as_str(), ps.size), ("r16f", dims));
        // validate recomputes the manifest's record from the files, between included.
        let v = probepack::validate::validate(
            &input,
            None,
            &Default::default(),
            &path,
            &Default::default(),
            DIRS,
        )
        .unwrap();
        assert!(v.pass);
        assert_eq!(&v.error, m.error.as_ref().unwrap());
        let b = v.error.between.as_ref().expect("a volume");
        assert_eq!(b.points, (60 - 8) * 5);
        // Independent reconstruction: the R16F texels as little-endian halves from
        // the file's payload, each BC6H texture by bcdec's half path, the manifest's
        // value mapping, then scale × value.
        let st = probepack::container::read_texture(&out.join(&ps.file)).unwrap();
        assert_eq!(st.data.len(), 2 * n);
        let scale: Vec<f64> = st
            .data
            .chunks_exact(2)
            .map(|b| {
                f64::from(half::f16::from_le_bytes([b[0], b[1]]).to_f32()) * f64::from(ps.scale)
            })
            .collect();
        let (_, decoded, _) = probepack::pack::manifest::read_packed(&path).unwrap();
        let cpp = m.coeffs_per_probe;
        let mut checked = 0;
        for t in &m.textures {
            let Some(f) = &t.file else { continue };
            let tex = probepack::container::read_texture(&out.join(f)).unwrap();
            let per = tex.data.len() / dims[2] as usize;
            let signed = storage == Storage::NormBc6hSigned;
            let texels: Vec<[f32; 3]> = (0..dims[2] as usize)
                .flat_map(|z| {
                    bc6h_slice_by_halves(
                        &tex.data[z * per..(z + 1) * per],
                        dims[0] as usize,
                        dims[1] as usize,
                        signed,
                    )
                })
                .collect();
            for p in 0..n {
                for (c, ch) in t.slot.channels.iter().enumerate() {
                    let Some(i) = *ch else { continue };
                    let value =
                        f64::from(texels[p][c]) * f64::from(t.scale[c]) + f64::from(t.bias[c]);
                    let want = scale[p] * value;
                    let got = f64::from(decoded[p * cpp + i]);
                    assert!(
                        (got - want).abs() <= NORM_DECODE_TOL * scale[p].max(1e-30),
                        "{} probe {p} value {i}: {got} vs {want}",
                        storage.name()
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= n * 3 * 6, "{checked}");
        // A scale texture that is not the dims is refused, naming the manifest field.
        let mut bad = m.clone();
        bad.probe_scale.as_mut().unwrap().size = [1, 1, 1];
        let bp = out.join("bad.json");
        probepack::pack::manifest::write_manifest(&bp, &bad).unwrap();
        let e = probepack::pack::manifest::read_packed(&bp)
            .unwrap_err()
            .to_string();
        assert!(e.contains("probe_scale"), "{e}");
        // Without the scale texture the manifest is refused.
        bad.probe_scale = None;
        probepack::pack::manifest::write_manifest(&bp, &bad).unwrap();
        let e = probepack::pack::manifest::Manifest::read(&bp)
            .unwrap_err()
            .to_string();
        assert!(e.contains("probe_scale"), "{e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn budgets_choose_normalised_layouts_by_bytes_and_per_brick_refuses_them() {
    let dir = tmp("norm-budget");
    let dims = [6, 5, 4];
    let input = scene(&dir, dims, |_, _, _| true);
    let cands = |s: &str| {
        s.split(',')
            .map(|c| probepack::pack::pipeline::parse_candidate(c).unwrap())
            .collect::<Vec<_>>()
    };
    // A budget every candidate meets: the cheapest wins, the R16F scale counted.
    let o = PackFileOptions {
        budget: Some(Budget::parse("rel-rmse-p95=10").unwrap()),
        candidates: cands("sh3:rgba16f,sh3:norm-bc6h-signed,sh3:bc6h"),
        ..opts("sh3", Storage::Bc6h, Transfer::Linear)
    };
    let (path, m) = pack_file(&input, &dir.join("a"), "v", &o, &|_| {}).unwrap();
    let rec = m.budget.as_ref().unwrap();
    assert_eq!(rec.tried[rec.chosen].storage, "bc6h");
    // Without the 9-byte storage the 11-byte normalised layout is chosen and written.
    let o2 = PackFileOptions {
        candidates: cands("sh3:rgba16f,sh3:norm-bc6h-signed"),
        ..o.clone()
    };
    let (path2, m2) = pack_file(&input, &dir.join("b"), "v", &o2, &|_| {}).unwrap();
    let rec = m2.budget.as_ref().unwrap();
    assert_eq!(rec.tried.len(), 1);
    assert_eq!(
        (rec.tried[0].storage.as_str(), rec.tried[0].bytes_per_probe),
        ("norm-bc6h-signed", 11.0)
    );
    assert_eq!(m2.storage, "norm-bc6h-signed");
    assert!(m2.probe_scale.is_some());
    let v = probepack::validate::validate(
        &input,
        None,
        &Default::default(),
        &path2,
        &Default::default(),
        DIRS,
    )
    .unwrap();
    assert_eq!(&v.error, m2.error.as_ref().unwrap());
    let _ = path;
    // Per brick: a normalised candidate is refused (exit 2), naming it.
    let o3 = PackFileOptions {
        per_brick: Some(4),
        ..o2
    };
    let e = pack_file(&input, &dir.join("c"), "v", &o3, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("sh3:norm-bc6h-signed"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
