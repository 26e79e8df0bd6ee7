//! The exact L2 distance between the RGB signals of two encodings' coefficients: what a
//! conversion lost.
//!
//! A probe's RGB signal on encoding `e` is `f_r(ω) = Σ_s T_e[r][s] · w_{e,s}(ω)ᵀ c_s`
//! (`T_e` the colour space's to-RGB matrix, `w_{e,s}` channel `s`'s basis). For two
//! encodings `a`, `b` the squared distance summed over R, G, B is
//! `‖f_a − f_b‖² = c_aᵀ G_aa c_a − 2 c_aᵀ G_ab c_b + c_bᵀ G_bb c_b`, with the RGB Gram
//! blocks `G_xy[(s,i),(t,j)] = Σ_r T_x[r][s] T_y[r][t] ∫ w_{x,s,i} w_{y,t,j} dω` built
//! from the exact [`inner_products`] (quadrature that follows both bases' kinks, never
//! sampled). The distance of the actual stored output (after a non-negative refit, say)
//! is measured by [`SignalDistance::new`]. When the output is the [`Converter`]'s own
//! map `c_b = C c_a`, [`SignalDistance::of_map`] folds the three blocks into one,
//! `M = G_aa − G_ab C − Cᵀ G_abᵀ + Cᵀ G_bb C`, which keeps the colour channels' zeros
//! (one form of 9 entries per row for SH3 instead of three): the projection loss
//! `convert` prints, at about the cost of the conversion itself. That form leaves out
//! the output's f32 rounding (a relative 1e-8 of the signal).
//!
//! Preconditions: both coefficient vectors are in the orthonormal (canonical) basis
//! scale, probe-major, `coeffs_per_probe` values per probe.

use super::{Converter, Encoding};
use crate::linalg::Mat;
use crate::projection::{inner_products, Resolution};
use rayon::prelude::*;

/// The RGB Gram blocks of a pair of encodings.
#[derive(Debug, Clone)]
pub struct SignalDistance {
    na: usize,
    nb: usize,
    /// `G_aa` with the quadrature's residue of exact zeros dropped (it only scales).
    norm: SparseRows,
    diff: Diff,
}

#[derive(Debug, Clone)]
enum Diff {
    /// Any output: `G_aa`, `G_ab`, `G_bb`.
    General {
        g_aa: SparseRows,
        g_ab: SparseRows,
        g_bb: SparseRows,
    },
    /// The output is `C c_a`: the folded `M`.
    Map(SparseRows),
}

/// Entries of a Gram matrix (entries O(1)) below this are the quadrature's rounding of
/// exact zeros; dropped from the norm only, where they change it by ~1e-15.
const NORM_SNAP: f64 = 1e-14;

/// The RGB Gram matrix `G_xy` over the full probe vectors of `x` and `y`.
fn rgb_gram(x: &Encoding, y: &Encoding) -> Mat {
    let (tx, ty) = (x.space().to_rgb(), y.space().to_rgb());
    let mut g = Mat::zeros(x.coeffs_per_probe(), y.coeffs_per_probe());
    for s in 0..3 {
        for t in 0..3 {
            let mix: f64 = (0..3).map(|r| tx[r][s] * ty[r][t]).sum();
            if mix == 0.0 {
                continue;
            }
            let ip = inner_products(x.channel(s), y.channel(t), Resolution::Standard);
            for i in 0..ip.rows {
                for j in 0..ip.cols {
                    *g.at(x.offset(s, i), y.offset(t, j)) += mix * ip.get(i, j);
                }
            }
        }
    }
    g
}

/// A Gram block's non-zero entries by row (colour-separable encodings leave most of an
/// RGB block zero: `G[(3i + r), (3j + g)] = 0` for `r ≠ g`).
#[derive(Debug, Clone)]
struct SparseRows(Vec<Vec<(u32, f64)>>);

impl SparseRows {
    fn new(g: &Mat, snap: f64) -> SparseRows {
        SparseRows(
            (0..g.rows)
                .map(|i| {
                    g.row(i)
                        .iter()
                        .enumerate()
                        .filter(|(_, &v)| v.abs() > snap)
                        .map(|(j, &v)| (j as u32, v))
                        .collect()
                })
                .collect(),
        )
    }

    /// `uᵀ G v`.
    fn form(&self, u: &[f32], v: &[f32]) -> f64 {
        let mut s = 0.0;
        for (row, &ui) in self.0.iter().zip(u) {
            if ui == 0.0 {
                continue;
            }
            let dot: f64 = row.iter().map(|&(j, g)| g * v[j as usize] as f64).sum();
            s += ui as f64 * dot;
        }
        s
    }
}

/// Per-probe relative losses, summarised.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LossSummary {
    /// Mean over the probes with a signal (`‖f_a‖ > 0`) of `‖f_a − f_b‖ / ‖f_a‖`.
    pub mean: f64,
    /// Largest relative loss.
    pub max: f64,
    /// Index of the probe with the largest loss.
    pub max_probe: usize,
    /// Probes with a signal, the mean's count (dark and invalid probes have none).
    pub probes: usize,
}

/// Probes per parallel work item; fixed, so the sums are the same for any thread count.
const CHUNK: usize = 4096;

impl LossSummary {
    /// Folds in the summary of the next `other.probes` probes, whose indices start at
    /// `first` (a streamed run). The mean is the probe-weighted mean of the two.
    pub fn merge(&mut self, other: &LossSummary, first: usize) {
        let n = self.probes + other.probes;
        if n == 0 {
            return;
        }
        self.mean = (self.mean * self.probes as f64 + other.mean * other.probes as f64) / n as f64;
        if other.max > self.max {
            (self.max, self.max_probe) = (other.max, first + other.max_probe);
        }
        self.probes = n;
    }

    /// No probes yet: the start of a merge.
    pub fn empty() -> LossSummary {
        LossSummary {
            mean: 0.0,
            max: -1.0,
            max_probe: 0,
            probes: 0,
        }
    }
}

impl SignalDistance {
    /// The Gram blocks for signals on `a` and `b` (milliseconds: three small quadratures).
    pub fn new(a: &Encoding, b: &Encoding) -> SignalDistance {
        let g_aa = rgb_gram(a, a);
        SignalDistance {
            na: a.coeffs_per_probe(),
            nb: b.coeffs_per_probe(),
            norm: SparseRows::new(&g_aa, NORM_SNAP),
            diff: Diff::General {
                g_aa: SparseRows::new(&g_aa, 0.0),
                g_ab: SparseRows::new(&rgb_gram(a, b), 0.0),
                g_bb: SparseRows::new(&rgb_gram(b, b), 0.0),
            },
        }
    }

    /// The distance of `conv`'s own output from its input: `cb` passed to
    /// [`SignalDistance::probe`] must be `conv` applied to `ca`.
    pub fn of_map(conv: &Converter) -> SignalDistance {
        let (a, b) = (&conv.from, &conv.to);
        let (na, nb) = (a.coeffs_per_probe(), b.coeffs_per_probe());
        let (g_aa, g_ab, g_bb) = (rgb_gram(a, a), rgb_gram(a, b), rgb_gram(b, b));
        // C as dense rows (n_b × n_a).
        let mut c = Mat::zeros(nb, na);
        for (i, row) in conv.rows.iter().enumerate() {
            for &(j, v) in row {
                *c.at(i, j as usize) = v;
            }
        }
        // K = G_ab C (n_a × n_a), L = G_bb C (n_b × n_a).
        let mul = |x: &Mat, y: &Mat| {
            let mut out = Mat::zeros(x.rows, y.cols);
            for i in 0..x.rows {
                for k in 0..x.cols {
                    let xik = x.get(i, k);
                    if xik == 0.0 {
                        continue;
                    }
                    for j in 0..y.cols {
                        *out.at(i, j) += xik * y.get(k, j);
                    }
                }
            }
            out
        };
        let (k, l) = (mul(&g_ab, &c), mul(&g_bb, &c));
        let mut m = Mat::zeros(na, na);
        for i in 0..na {
            for j in 0..na {
                let ctl: f64 = (0..nb).map(|t| c.get(t, i) * l.get(t, j)).sum();
                *m.at(i, j) = g_aa.get(i, j) - k.get(i, j) - k.get(j, i) + ctl;
            }
        }
        SignalDistance {
            na,
            nb,
            norm: SparseRows::new(&g_aa, NORM_SNAP),
            diff: Diff::Map(SparseRows::new(&m, 0.0)),
        }
    }

    /// `(‖f_a − f_b‖², ‖f_a‖²)` of one probe (`ca`: `a`'s coefficients, `cb`: `b`'s). The
    /// first is clamped at 0 (it is a difference of sums that can round below it).
    pub fn probe(&self, ca: &[f32], cb: &[f32]) -> (f64, f64) {
        let d = match &self.diff {
            Diff::General { g_aa, g_ab, g_bb } => {
                g_aa.form(ca, ca) - 2.0 * g_ab.form(ca, cb) + g_bb.form(cb, cb)
            }
            Diff::Map(m) => m.form(ca, ca),
        };
        (d.max(0.0), self.norm.form(ca, ca))
    }

    /// Relative loss of each probe, `‖f_a − f_b‖ / ‖f_a‖`, summarised over all probes of
    /// the probe-major vectors `a` and `b` (all cores, the same result for any thread
    /// count). `None` when no probe has a signal.
    pub fn summarise(&self, a: &[f32], b: &[f32]) -> Option<LossSummary> {
        let n = a.len() / self.na.max(1);
        if n == 0 || a.len() != n * self.na || b.len() != n * self.nb {
            return None;
        }
        let parts: Vec<(f64, f64, usize, usize)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|k| {
                let (mut sum, mut max, mut at, mut lit) = (0.0, -1.0, 0, 0);
                for p in k * CHUNK..((k + 1) * CHUNK).min(n) {
                    let (d, f) = self.probe(
                        &a[p * self.na..(p + 1) * self.na],
                        &b[p * self.nb..(p + 1) * self.nb],
                    );
                    if f <= 0.0 {
                        continue;
                    }
                    let rel = (d / f).sqrt();
                    sum += rel;
                    lit += 1;
                    if rel > max {
                        (max, at) = (rel, p);
                    }
                }
                (sum, max, at, lit)
            })
            .collect();
        let mut out = LossSummary::empty();
        for (s, m, at, lit) in parts {
            out.mean += s;
            out.probes += lit;
            if m > out.max {
                (out.max, out.max_probe) = (m, at);
            }
        }
        if out.probes == 0 {
            return None;
        }
        out.mean /= out.probes as f64;
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::{DirectionSet, Sampler};

    /// Agreement of the exact distance with a 20k-point equal-weight Fibonacci sum: the
    /// sampled sum's own error for these smooth (and piecewise-smooth) signals.
    const SAMPLED_REL_TOL: f64 = 2e-3;

    fn probe_of(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| {
                let x = (i as u32).wrapping_mul(2_654_435_761).wrapping_add(seed);
                ((x >> 8) % 1000) as f32 / 500.0 - 0.6
            })
            .collect()
    }

    #[test]
    fn dropping_sh3_band_two_loses_exactly_its_energy() {
        // Orthonormal SH: the loss of sh3 -> sh2 is the energy of band 2 (closed form).
        let (sh3, sh2) = (
            Encoding::from_name("sh3").unwrap(),
            Encoding::from_name("sh2").unwrap(),
        );
        let c = probe_of(27, 7);
        let out: Vec<f32> = c[..12].to_vec();
        let (d, f) = SignalDistance::new(&sh3, &sh2).probe(&c, &out);
        let band2: f64 = c[12..].iter().map(|&x| (x as f64).powi(2)).sum();
        let all: f64 = c.iter().map(|&x| (x as f64).powi(2)).sum();
        assert!((d - band2).abs() < 1e-12 * all, "{d} vs {band2}");
        assert!((f - all).abs() < 1e-12 * all);
    }

    #[test]
    fn distance_matches_a_sampled_sum_across_colour_spaces() {
        let set = DirectionSet::fibonacci(20_000);
        for (a, b) in [
            ("sh3", "ad-ycocg"),
            ("ad-rgb", "ambient-cube"),
            ("sh2", "ad-rbf"),
        ] {
            let (ea, eb) = (
                Encoding::from_name(a).unwrap(),
                Encoding::from_name(b).unwrap(),
            );
            let ca = probe_of(ea.coeffs_per_probe(), 3);
            let cb = probe_of(eb.coeffs_per_probe(), 11);
            let (fa, fb) = (
                Sampler::new(&ea, &set).reconstruct(&ca),
                Sampler::new(&eb, &set).reconstruct(&cb),
            );
            let w = 4.0 * std::f64::consts::PI / set.dirs.len() as f64;
            let sampled: f64 = fa
                .iter()
                .zip(&fb)
                .map(|(x, y)| (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>() * w)
                .sum();
            let (d, _) = SignalDistance::new(&ea, &eb).probe(&ca, &cb);
            assert!(
                (d - sampled).abs() <= SAMPLED_REL_TOL * sampled,
                "{a}->{b}: exact {d} sampled {sampled}"
            );
        }
    }

    #[test]
    fn the_folded_map_form_equals_the_three_block_form() {
        // Relative agreement: both are exact, the folded one omits the output's f32
        // rounding (~1e-8 of the signal, squared into the distance's relative ~1e-7).
        const FOLD_REL_TOL: f64 = 1e-6;
        for (a, b) in [
            ("sh3", "ad-rbf"),
            ("sh3", "ad-ycocg"),
            ("ad-rgb", "sh2"),
            ("sh3", "sh3"),
        ] {
            let (ea, eb) = (
                Encoding::from_name(a).unwrap(),
                Encoding::from_name(b).unwrap(),
            );
            let conv = Converter::new(&ea, &eb);
            let ca = probe_of(ea.coeffs_per_probe(), 17);
            let src: Vec<f64> = ca.iter().map(|&x| x as f64).collect();
            let mut out = vec![0.0; eb.coeffs_per_probe()];
            conv.apply(&src, &mut out);
            let cb: Vec<f32> = out.iter().map(|&x| x as f32).collect();
            let (general, fa) = SignalDistance::new(&ea, &eb).probe(&ca, &cb);
            let (folded, fb) = SignalDistance::of_map(&conv).probe(&ca, &cb);
            assert!((fa - fb).abs() <= 1e-12 * fa);
            if a == b {
                // The identity loses nothing, up to the quadrature Gram's asymmetry in
                // its last bits (relative 1e-32 in the squared distance).
                assert!(folded <= 1e-28 * fa, "{a}: {folded}");
            } else {
                assert!(
                    (general - folded).abs() <= FOLD_REL_TOL * general,
                    "{a}->{b}: {general} vs {folded}"
                );
            }
        }
    }

    #[test]
    fn summary_is_zero_for_a_nested_basis_and_names_the_worst_probe() {
        let (sh2, sh3) = (
            Encoding::from_name("sh2").unwrap(),
            Encoding::from_name("sh3").unwrap(),
        );
        let dist = SignalDistance::new(&sh3, &sh2);
        let mut a = probe_of(27 * 3, 5);
        // Probe 1 carries only bands 0 and 1: nothing is lost for it.
        a[27 + 12..54].iter_mut().for_each(|x| *x = 0.0);
        // A dark probe (no signal) is left out of the mean and the count.
        a.extend([0.0; 27]);
        let b: Vec<f32> = a.chunks(27).flat_map(|p| p[..12].to_vec()).collect();
        let s = dist.summarise(&a, &b).unwrap();
        let rel = |p: usize| {
            let (d, f) = dist.probe(&a[p * 27..p * 27 + 27], &b[p * 12..p * 12 + 12]);
            (d / f).sqrt()
        };
        assert!(rel(1) < 1e-7);
        let want = [rel(0), rel(1), rel(2)];
        let worst = if want[0] >= want[2] { 0 } else { 2 };
        assert_eq!(s.max_probe, worst);
        assert!((s.mean - want.iter().sum::<f64>() / 3.0).abs() < 1e-12);
        assert_eq!(s.probes, 3);
        a.truncate(81);
        // Merged in two runs (probe 0, then probes 1 and 2): the same summary.
        let mut m = dist.summarise(&a[..27], &b[..12]).unwrap();
        m.merge(&dist.summarise(&a[27..], &b[12..36]).unwrap(), 1);
        assert_eq!((m.max_probe, m.probes), (s.max_probe, 3));
        assert!((m.mean - s.mean).abs() < 1e-12 && m.max == s.max);
    }
}
