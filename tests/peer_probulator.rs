//! Irradiance of bases fitted to the three shared HDR probes, against Probulator's
//! figures (`shared/spec/anchors.md`), like for like.
//!
//! What Probulator does (kayru/Probulator, read for this test; none of its code is here):
//! every experiment works on the 256×128 lat-long image, texel centres
//! u = (i + ½)/256, v = (j + ½)/128. The reference ("MCIS") is a 5000-sample importance-
//! sampled Monte Carlo estimate of E/π: texels drawn by an alias table on Rec. 709
//! luminance × texel solid angle, std::mt19937 seeded with 0 for every texel (jitter
//! off), so all texels reuse one set of 5000 sample texels. SH L2 projects the radiance
//! image (texel solid-angle weights at the texel centres), convolves by Â_l and clamps the
//! irradiance at 0. The Ambient Dice experiments fit the *reference irradiance image*
//! itself: texel-solid-angle moments over the MC image, solved with a Gram matrix summed
//! over 32768 Hammersley points; Bézier YCoCg puts Co and Cg on the unnormalised-
//! barycentric linear basis (our `ad-linear-sbb`); SRBF uses lobes 0.35c² + 0.25c⁴ (our
//! `ad-rbf-talk`); none is clamped. The table's "relative RMS" is the solid-angle-
//! weighted RMS over the 256×128 texels (squares averaged over R, G, B) divided by the
//! *unweighted* mean of the reference image over its texels.
//!
//! [`replica`] rebuilds that pipeline and reproduces all 12 published figures and the
//! 9 absolute ones to their printed digits; this pins the definition.
//!
//! Like for like: ours are exact least-squares fits of the map's exact irradiance
//! (`project_irradiance`, SH clamped at 0 as Probulator does, Ambient Dice unclamped),
//! scored with that definition against the exact irradiance (`irradiance_many`) at the
//! same texel centres. Probulator's Ambient Dice figures are scored against the same MC
//! image they were fitted to, which flatters them; so the comparison that uses one
//! reference for both is Probulator's own coefficients re-scored against the exact
//! irradiance, and ours must be at or below that for every probe and method, on the same
//! basis. The published figures are printed beside (the run's stderr), and SH (whose
//! Probulator fit does not see the reference) must also be at or below them directly.

use probepack::basis::Basis;
use probepack::encoding::Encoding;
use probepack::envmap::{latlong_directions, EnvMap, NonFinitePolicy};
use probepack::envproj::project_irradiance;
use probepack::linalg::{Mat, SymSolver};
use probepack::metrics::{DirectionSet, Sampler};
use std::f64::consts::PI;

const W: usize = 256;
const H: usize = 128;

/// Published relative RMS: (map, [SH L2, AD Bézier, AD Bézier YCoCg, AD SRBF]).
const PUBLISHED: [(&str, [f64; 4]); 3] = [
    ("grace", [0.0557, 0.0342, 0.0459, 0.0680]),
    ("pisa", [0.0254, 0.0193, 0.0300, 0.0222]),
    ("uffizi", [0.0354, 0.0153, 0.0164, 0.0584]),
];

/// Published absolute RMS of E/π (unweighted over texels): [SH L2, AD Bézier, AD SRBF],
/// each with the half unit of its last printed digit.
const PUBLISHED_ABS: [[(f64, f64); 3]; 3] = [
    [(0.01324, 5e-6), (0.00771, 5e-6), (0.01484, 5e-6)],
    [(0.005104, 5e-7), (0.003644, 5e-7), (0.004273, 5e-7)],
    [(0.03877, 5e-6), (0.01827, 5e-6), (0.05691, 5e-6)],
];

/// Half a unit of the 4th decimal the relative figures are printed to.
const PRINTED_HALF_UNIT: f64 = 5e-5;

/// Relative slack of the replica beyond the printed digits: it sums in f64 where
/// Probulator sums in f32 (measured: pisa SH L2 0.0051045 against a printed 0.005104).
const REPLICA_SLACK: f64 = 2e-4;

const METHODS: [&str; 4] = ["SH L2", "AD Bézier", "AD Bézier YCoCg", "AD SRBF"];

fn map(name: &str) -> EnvMap {
    let p = format!(
        "{}/../shared/data/probes/{name}.hdr",
        env!("CARGO_MANIFEST_DIR")
    );
    EnvMap::read(std::path::Path::new(&p), NonFinitePolicy::Reject)
        .unwrap()
        .0
}

/// Probulator's relative RMS: solid-angle-weighted RMS (RGB-averaged squares) over the
/// unweighted mean of the reference over the texels.
fn rel_rms(reference: &[[f64; 3]], test: &[[f64; 3]], solid_angle: &[f64]) -> f64 {
    let (mut se, mut sw, mut mean) = (0.0, 0.0, 0.0);
    for ((r, t), a) in reference.iter().zip(test).zip(solid_angle) {
        sw += a;
        for c in 0..3 {
            se += a * (t[c] - r[c]).powi(2) / 3.0;
            mean += r[c] / 3.0;
        }
    }
    (se / sw).sqrt() / (mean / reference.len() as f64)
}

/// Unweighted RMS over the texels (Probulator's own printed "RMS").
fn abs_rms(reference: &[[f64; 3]], test: &[[f64; 3]]) -> f64 {
    let se: f64 = reference
        .iter()
        .zip(test)
        .map(|(r, t)| (0..3).map(|c| (t[c] - r[c]).powi(2)).sum::<f64>() / 3.0)
        .sum();
    (se / reference.len() as f64).sqrt()
}

/// Our own rebuild of Probulator's pipeline (see the module docs), to pin the definition
/// of its figures and to re-score its fits against the exact irradiance.
mod replica {
    use super::*;

    /// The standard 32-bit Mersenne Twister (std::mt19937).
    pub struct Mt19937 {
        mt: [u32; 624],
        i: usize,
    }

    impl Mt19937 {
        pub fn new(seed: u32) -> Mt19937 {
            let mut mt = [0u32; 624];
            mt[0] = seed;
            for k in 1..624 {
                mt[k] = 1_812_433_253u32
                    .wrapping_mul(mt[k - 1] ^ (mt[k - 1] >> 30))
                    .wrapping_add(k as u32);
            }
            Mt19937 { mt, i: 624 }
        }

        pub fn next_u32(&mut self) -> u32 {
            if self.i >= 624 {
                for k in 0..624 {
                    let y = (self.mt[k] & 0x8000_0000) | (self.mt[(k + 1) % 624] & 0x7fff_ffff);
                    let mag = if y & 1 == 1 { 0x9908_b0df } else { 0 };
                    self.mt[k] = self.mt[(k + 397) % 624] ^ (y >> 1) ^ mag;
                }
                self.i = 0;
            }
            let mut y = self.mt[self.i];
            self.i += 1;
            y ^= y >> 11;
            y ^= (y << 7) & 0x9d2c_5680;
            y ^= (y << 15) & 0xefc6_0000;
            y ^ (y >> 18)
        }

        /// libstdc++'s uniform_real_distribution<float> on [0, 1): one draw / 2³²,
        /// kept below 1.
        pub fn uniform_f32(&mut self) -> f32 {
            let r = self.next_u32() as f32 / 4_294_967_296.0f32;
            if r >= 1.0 {
                1.0 - f32::EPSILON / 2.0
            } else {
                r
            }
        }
    }

    /// Walker's alias table, built in f32 in the order Probulator builds it.
    struct Alias {
        cells: Vec<(f32, usize)>,
    }

    impl Alias {
        fn new(weights: &[f32], sum: f32) -> Alias {
            let n = weights.len();
            let (mut large, mut small) = (Vec::new(), Vec::new());
            for (i, &w) in weights.iter().enumerate() {
                let p = w * n as f32 / sum;
                if p < 1.0 {
                    small.push((p, i));
                } else {
                    large.push((p, i));
                }
            }
            let mut cells = vec![(0.0f32, 0usize); n];
            while !large.is_empty() && !small.is_empty() {
                let l: (f32, usize) = small.pop().unwrap();
                let mut g: (f32, usize) = large.pop().unwrap();
                cells[l.1] = (l.0, g.1);
                g.0 = (l.0 + g.0) - 1.0;
                if g.0 < 1.0 {
                    small.push(g);
                } else {
                    large.push(g);
                }
            }
            for (_, i) in large.into_iter().chain(small) {
                cells[i].0 = 1.0;
            }
            Alias { cells }
        }

        fn sample(&self, rng: &mut Mt19937) -> usize {
            let i = rng.next_u32() as usize % self.cells.len();
            if rng.uniform_f32() <= self.cells[i].0 {
                i
            } else {
                self.cells[i].1
            }
        }
    }

    /// Texel centre directions in f32 (ICT mapping).
    pub fn directions_f32() -> Vec<[f32; 3]> {
        let pi = std::f32::consts::PI;
        (0..W * H)
            .map(|p| {
                let u = ((p % W) as f32 + 0.5) / W as f32;
                let v = ((p / W) as f32 + 0.5) / H as f32;
                let (t, f) = (pi * (u * 2.0 - 1.0), pi * v);
                [f.sin() * t.sin(), f.cos(), -f.sin() * t.cos()]
            })
            .collect()
    }

    /// Texel solid angle in f32, Δθ·|sin φ1 − sin φ0|.
    pub fn areas_f32() -> Vec<f32> {
        let pi = std::f32::consts::PI;
        (0..W * H)
            .map(|p| {
                let (x, y) = (p % W, p / W);
                let t0 = pi * (x as f32 / W as f32 * 2.0 - 1.0);
                let t1 = pi * ((x + 1) as f32 / W as f32 * 2.0 - 1.0);
                let p0 = pi * (y as f32 / H as f32 - 0.5);
                let p1 = pi * ((y + 1) as f32 / H as f32 - 0.5);
                (t1 - t0).abs() * (p1.sin() - p0.sin()).abs()
            })
            .collect()
    }

    /// The 5000-sample MC reference image of E/π, in f32 like Probulator.
    pub fn mc_reference(m: &EnvMap, dirs: &[[f32; 3]], areas: &[f32]) -> Vec<[f64; 3]> {
        let px = m.texels();
        let weights: Vec<f32> = px
            .iter()
            .zip(areas)
            .map(|(p, a)| (0.2126f32 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]) * a)
            .collect();
        let sum = weights.iter().fold(0.0f32, |s, w| s + w);
        let alias = Alias::new(&weights, sum);
        // Seed 0 for every texel: one sample set shared by all.
        let mut rng = Mt19937::new(0);
        let samples: Vec<(usize, f32)> = (0..5000)
            .map(|_| {
                let s = alias.sample(&mut rng);
                (s, weights[s] / sum)
            })
            .collect();
        let scale = 5000.0f32 * std::f32::consts::PI;
        dirs.iter()
            .map(|n| {
                let mut acc = [0.0f32; 3];
                for &(s, prob) in &samples {
                    let d = dirs[s];
                    let c = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]).max(0.0);
                    for k in 0..3 {
                        acc[k] += px[s][k] * areas[s] * c / prob;
                    }
                }
                acc.map(|a| (a / scale) as f64)
            })
            .collect()
    }

    /// Gram matrix summed over 32768 Hammersley points (uniform sphere), 4π/N each.
    fn sampled_gram(b: &Basis) -> Mat {
        let n = 32768u32;
        let k = b.len();
        let mut g = Mat::zeros(k, k);
        let mut w = vec![0.0; k];
        for i in 0..n {
            let u = (i as f32 / n as f32) as f64;
            let v = (i.reverse_bits() as f32 * 2.328_306_4e-10) as f64;
            let z = 1.0 - 2.0 * u;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = 2.0 * PI * v;
            b.eval_dense([r * phi.cos(), r * phi.sin(), z], &mut w);
            for a in 0..k {
                for c in 0..k {
                    *g.at(a, c) += w[a] * w[c] * 4.0 * PI / n as f64;
                }
            }
        }
        g
    }

    /// Probulator's Ambient Dice solve of one scalar image: texel-area moments at the
    /// texel centres, sampled Gram.
    pub fn fit(b: &Basis, dirs: &[[f64; 3]], areas: &[f64], values: &[f64]) -> Vec<f64> {
        let k = b.len();
        let mut rhs = Mat::zeros(k, 1);
        let mut w = vec![0.0; k];
        for ((d, a), v) in dirs.iter().zip(areas).zip(values) {
            b.eval_dense(*d, &mut w);
            for j in 0..k {
                *rhs.at(j, 0) += w[j] * v * a;
            }
        }
        let x = SymSolver::new(&sampled_gram(b)).solve(&rhs);
        (0..k).map(|j| x.get(j, 0)).collect()
    }

    /// Probulator's SH L2 coefficients of E/π (per channel), from the radiance image.
    pub fn sh_l2(m: &EnvMap, dirs: &[[f64; 3]], areas: &[f64]) -> [Vec<f64>; 3] {
        let sh = Basis::sh(3);
        let mut out = [vec![0.0; 9], vec![0.0; 9], vec![0.0; 9]];
        let mut w = vec![0.0; 9];
        for ((d, a), px) in dirs.iter().zip(areas).zip(m.texels()) {
            sh.eval_dense(*d, &mut w);
            for (c, o) in out.iter_mut().enumerate() {
                for k in 0..9 {
                    o[k] += w[k] * px[c] as f64 * a;
                }
            }
        }
        for o in &mut out {
            for (k, v) in o.iter_mut().enumerate() {
                *v *= probepack::sh::irradiance_factor(probepack::sh::band_of(k).0) / PI;
            }
        }
        out
    }
}

/// Y, Co, Cg rows of the YCoCg transform, and back.
const TO_YCOCG: [[f64; 3]; 3] = [[0.25, 0.5, 0.25], [0.5, 0.0, -0.5], [-0.25, 0.5, -0.25]];

fn ycocg_to_rgb(y: f64, co: f64, cg: f64) -> [f64; 3] {
    [y + co - cg, y + cg, y - co - cg]
}

fn mix(p: [f64; 3], row: [f64; 3]) -> f64 {
    row[0] * p[0] + row[1] * p[1] + row[2] * p[2]
}

/// RGB field of per-channel coefficients of scalar basis `b`.
fn field(b: &Basis, c: &[Vec<f64>], dirs: &[[f64; 3]]) -> Vec<[f64; 3]> {
    dirs.iter()
        .map(|d| [0, 1, 2].map(|k| b.eval(&c[k], *d)))
        .collect()
}

/// YCoCg field: Y taken from the RGB field `bez`, Co and Cg from the RGB field `lin`.
fn ycocg_field(bez: &[[f64; 3]], lin: &[[f64; 3]]) -> Vec<[f64; 3]> {
    bez.iter()
        .zip(lin)
        .map(|(b, l)| {
            ycocg_to_rgb(
                mix(*b, TO_YCOCG[0]),
                mix(*l, TO_YCOCG[1]),
                mix(*l, TO_YCOCG[2]),
            )
        })
        .collect()
}

#[test]
fn mersenne_twister_matches_the_standard() {
    // C++11 [rand.predef]: the 10000th output of a default-constructed mt19937.
    let mut r = replica::Mt19937::new(5489);
    let v = (0..10000).map(|_| r.next_u32()).last();
    assert_eq!(v, Some(4_123_659_995));
}

#[test]
fn fitted_irradiance_against_probulator() {
    let dirs = latlong_directions(W, H);
    let dirs32 = replica::directions_f32();
    let areas32 = replica::areas_f32();
    let pdirs: Vec<[f64; 3]> = dirs32.iter().map(|d| d.map(f64::from)).collect();
    let pareas: Vec<f64> = areas32.iter().map(|&a| a as f64).collect();
    let basis = |n: &str| Basis::from_name(n).unwrap();
    let (bez, sbb, talk) = (
        basis("ad-rgb"),
        basis("ad-linear-sbb"),
        basis("ad-rbf-talk"),
    );
    let mut rows = Vec::new();
    let mut above_published = Vec::new();
    for (pi_, (name, published)) in PUBLISHED.iter().enumerate() {
        let m = map(name);
        let solid: Vec<f64> = (0..W * H).map(|t| m.texel_solid_angle(t)).collect();

        // Probulator's pipeline, rebuilt.
        let mc = replica::mc_reference(&m, &dirs32, &areas32);
        let sh = replica::sh_l2(&m, &pdirs, &pareas);
        let per_rgb = |b: &Basis, img: &[[f64; 3]]| -> Vec<Vec<f64>> {
            (0..3)
                .map(|c| {
                    let v: Vec<f64> = img.iter().map(|p| p[c]).collect();
                    replica::fit(b, &pdirs, &pareas, &v)
                })
                .collect()
        };
        let (p_bez, p_sbb, p_srbf) = (per_rgb(&bez, &mc), per_rgb(&sbb, &mc), per_rgb(&talk, &mc));
        let clamp0 = |v: Vec<[f64; 3]>| -> Vec<[f64; 3]> {
            v.into_iter().map(|p| p.map(|x| x.max(0.0))).collect()
        };
        // Each method's field on Probulator's grid (pdirs) and on ours (dirs).
        let probulator = |d: &[[f64; 3]]| -> [Vec<[f64; 3]>; 4] {
            [
                clamp0(field(&Basis::sh(3), &sh, d)),
                field(&bez, &p_bez, d),
                ycocg_field(&field(&bez, &p_bez, d), &field(&sbb, &p_sbb, d)),
                field(&talk, &p_srbf, d),
            ]
        };
        let on_mc = probulator(&pdirs);
        for (k, f) in on_mc.iter().enumerate() {
            let r = rel_rms(&mc, f, &pareas);
            rows.push(format!("{name:<7} replica {:<16} {r:.6}", METHODS[k]));
            assert!(
                (r - published[k]).abs() <= PRINTED_HALF_UNIT + REPLICA_SLACK * published[k],
                "{name} {}: replica {r:.6} vs published {}",
                METHODS[k],
                published[k]
            );
        }
        for (k, f) in [&on_mc[0], &on_mc[1], &on_mc[3]].iter().enumerate() {
            let (p, half) = PUBLISHED_ABS[pi_][k];
            let a = abs_rms(&mc, f);
            rows.push(format!("{name:<7} replica abs {k} {a:.7}"));
            assert!(
                (a - p).abs() <= half + REPLICA_SLACK * p,
                "{name} abs {k}: {a:.7} vs {p}"
            );
        }

        // Probulator's coefficients, re-scored against the exact irradiance.
        let truth: Vec<[f64; 3]> = m
            .irradiance_many(&dirs)
            .into_iter()
            .map(|e| e.map(|x| x / PI))
            .collect();
        let rescored: Vec<f64> = probulator(&dirs)
            .iter()
            .map(|f| rel_rms(&truth, f, &solid))
            .collect();

        // Ours: exact least squares of the exact irradiance (E/π), fitted from the map.
        let set = DirectionSet {
            dirs: dirs.clone(),
            weights: solid.clone(),
        };
        let ours_field = |enc: &str| -> Vec<[f64; 3]> {
            let e = Encoding::from_name(enc).unwrap();
            let (c, _) = project_irradiance(&m, &e);
            let f: Vec<[f64; 3]> = Sampler::new(&e, &set)
                .reconstruct(&c)
                .into_iter()
                .map(|p| p.map(|x| x / PI))
                .collect();
            if enc.starts_with("sh") {
                clamp0(f)
            } else {
                f
            }
        };
        let (o_sh3, o_bez) = (ours_field("sh3"), ours_field("ad-rgb"));
        let (o_lin, o_sbb) = (ours_field("ad-linear"), ours_field("ad-linear-sbb"));
        let (o_rbf, o_talk) = (ours_field("ad-rbf"), ours_field("ad-rbf-talk"));
        // Least squares is linear, so Y fitted on the Bézier basis is the Y of the RGB
        // Bézier fit, and likewise Co, Cg: `ad-ycocg` is `o_ycocg`.
        let o_ycocg = ycocg_field(&o_bez, &o_lin);
        let o_ycocg_sbb = ycocg_field(&o_bez, &o_sbb);
        // That is the named encoding `ad-ycocg-sbb` (Probulator's chroma basis), whose
        // conversions tests/convert.rs checks against direct projection.
        let score = |f: &[[f64; 3]]| rel_rms(&truth, f, &solid);

        // (our encoding, its field, Probulator's method on the same basis)
        let cases: [(&str, &[[f64; 3]], usize); 6] = [
            ("sh3", &o_sh3, 0),
            ("ad-rgb", &o_bez, 1),
            ("ad-ycocg", &o_ycocg, 2),
            ("ad-ycocg-sbb", &o_ycocg_sbb, 2),
            ("ad-rbf", &o_rbf, 3),
            ("ad-rbf-talk", &o_talk, 3),
        ];
        for (enc, f, k) in cases {
            let ours = score(f);
            rows.push(format!(
                "{name:<7} {enc:<20} ours {ours:.5} | {:<16} re-scored {:.5} published {:.4}",
                METHODS[k], rescored[k], published[k]
            ));
            if ours > published[k] {
                above_published.push(format!("{name} {enc}"));
            }
            // Same reference, same metric, same basis: at or below Probulator's fit.
            // `ad-ycocg` keeps normalised chroma (a different basis from Probulator's):
            // it is reported, and its like-for-like encoding is `ad-ycocg-sbb`.
            if enc != "ad-ycocg" {
                assert!(
                    ours <= rescored[k],
                    "{name} {enc}: {ours} vs {}",
                    rescored[k]
                );
            }
        }
        // SH: Probulator's fit does not see its reference, so its published figure is
        // like for like up to that reference: ours is at or below it as published.
        assert!(score(&o_sh3) <= published[0], "{name} sh3");
        // The paper's ordering on real probes: Bézier beats SH3.
        assert!(score(&o_bez) < score(&o_sh3), "{name}");
    }
    eprintln!("{}", rows.join("\n"));
    eprintln!("above the published figure: {above_published:?}");
}
