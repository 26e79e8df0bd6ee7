//! Error metrics between a reference signal and a reconstruction, per probe over a
//! dense direction set, and their aggregation over probes.
//!
//! All per-probe metrics are solid-angle weighted over [`DirectionSet`] and averaged
//! over the R, G, B channels:
//! - `rmse` = √(Σ w |t − r|² / Σ w);
//! - `rel_rmse` = rmse / (Σ w r / Σ w), RMS over the weighted mean reference (the figures
//!   quoted from Probulator divide by the unweighted lat-long mean instead:
//!   `formats/peer-probulator.md`), 0 when both are 0; the mean is floored at
//!   [`MEAN_FLOOR`];
//! - `max_abs` = max |t − r|;
//! - `smape` = Σ w·2|t − r|/(|t| + |r|) / Σ w over samples where |t| + |r| > 0;
//! - `rmsle` = √(Σ w (ln(1 + max(t, 0)) − ln(1 + max(r, 0)))² / Σ w);
//! - `negative_fraction` = the weighted fraction of directions where any reconstructed
//!   channel is negative.

use serde::{Deserialize, Serialize};

/// A set of unit directions with solid-angle weights summing to 4π.
#[derive(Debug, Clone)]
pub struct DirectionSet {
    /// Unit directions.
    pub dirs: Vec<[f64; 3]>,
    /// Solid angles.
    pub weights: Vec<f64>,
}

/// Smallest mean used as the denominator of `rel_rmse`.
pub const MEAN_FLOOR: f64 = 1e-30;

/// Default number of directions per probe for error reports.
pub const DEFAULT_DIRECTIONS: usize = 2048;

impl DirectionSet {
    /// A Fibonacci sphere of `n` points, `zᵢ = 1 − (2i + 1)/n`, `φᵢ = i·π(3 − √5)`, each
    /// weighted 4π/n (the points are equal-area to within O(1/n)).
    pub fn fibonacci(n: usize) -> DirectionSet {
        let dirs = crate::basis::sg_axes_fibonacci(n);
        DirectionSet {
            weights: vec![4.0 * std::f64::consts::PI / n as f64; n],
            dirs,
        }
    }

    /// Directions as f32.
    pub fn dirs_f32(&self) -> Vec<[f32; 3]> {
        self.dirs.iter().map(|d| d.map(|x| x as f32)).collect()
    }
}

/// Per-probe error.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct ProbeError {
    /// Solid-angle weighted RMSE.
    pub rmse: f64,
    /// RMSE over the mean reference.
    pub rel_rmse: f64,
    /// Largest absolute error.
    pub max_abs: f64,
    /// Symmetric mean absolute percentage error (fraction, not %).
    pub smape: f64,
    /// RMS of the log(1 + x) difference.
    pub rmsle: f64,
    /// Weighted fraction of directions with a negative reconstructed channel.
    pub negative_fraction: f64,
}

/// Error of `test` against `reference`, both sampled at the directions of `set`.
pub fn probe_error(set: &DirectionSet, reference: &[[f64; 3]], test: &[[f64; 3]]) -> ProbeError {
    let (mut sw, mut se2, mut sref, mut smape_w, mut smape, mut sl2, mut neg) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let mut max_abs = 0.0f64;
    for ((&w, r), t) in set.weights.iter().zip(reference).zip(test) {
        sw += w;
        let mut any_neg = false;
        for c in 0..3 {
            let e = t[c] - r[c];
            se2 += w * e * e / 3.0;
            sref += w * r[c] / 3.0;
            max_abs = max_abs.max(e.abs());
            let den = t[c].abs() + r[c].abs();
            if den > 0.0 {
                smape += w * 2.0 * e.abs() / den;
                smape_w += w;
            }
            // ln(1 + t⁺) − ln(1 + r⁺) as one logarithm of the ratio (both sides ≥ 1).
            let l = ((1.0 + t[c].max(0.0)) / (1.0 + r[c].max(0.0))).ln();
            sl2 += w * l * l / 3.0;
            any_neg |= t[c] < 0.0;
        }
        if any_neg {
            neg += w;
        }
    }
    if sw == 0.0 {
        return ProbeError::default();
    }
    let rmse = (se2 / sw).sqrt();
    let mean = sref / sw;
    // The mean is floored at MEAN_FLOOR so a black probe with any error gets a huge but
    // finite relative error (JSON has no infinity).
    let rel_rmse = if rmse == 0.0 {
        0.0
    } else {
        rmse / mean.abs().max(MEAN_FLOOR)
    };
    ProbeError {
        rmse,
        rel_rmse,
        max_abs,
        smape: if smape_w > 0.0 { smape / smape_w } else { 0.0 },
        rmsle: (sl2 / sw).sqrt(),
        negative_fraction: neg / sw,
    }
}

/// Mean, 95th percentile and maximum of one metric over probes, and the worst probe.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Mean over probes (Neumaier-compensated).
    pub mean: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Maximum.
    pub max: f64,
    /// Index of the probe with the maximum (first one on ties).
    pub worst: usize,
}

impl Stat {
    /// Aggregates `values` (one per probe). Empty → all zero.
    pub fn of(values: &[f64]) -> Stat {
        if values.is_empty() {
            return Stat::default();
        }
        let mut acc = crate::quadrature::Neumaier::default();
        let mut worst = 0;
        for (i, &v) in values.iter().enumerate() {
            acc.add(v);
            if v > values[worst] || (values[worst].is_nan() && !v.is_nan()) {
                worst = i;
            }
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let rank = ((0.95 * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
        Stat {
            mean: acc.sum() / values.len() as f64,
            p95: sorted[rank - 1],
            max: values[worst],
            worst,
        }
    }
}

/// Every metric aggregated over probes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Probes aggregated.
    pub probes: usize,
    /// RMSE.
    pub rmse: Stat,
    /// Relative RMSE.
    pub rel_rmse: Stat,
    /// Max abs.
    pub max_abs: Stat,
    /// sMAPE.
    pub smape: Stat,
    /// RMSLE.
    pub rmsle: Stat,
    /// Negative fraction.
    pub negative_fraction: Stat,
}

impl Summary {
    /// Aggregates per-probe errors.
    pub fn of(errors: &[ProbeError]) -> Summary {
        let col = |f: fn(&ProbeError) -> f64| Stat::of(&errors.iter().map(f).collect::<Vec<_>>());
        Summary {
            probes: errors.len(),
            rmse: col(|e| e.rmse),
            rel_rmse: col(|e| e.rel_rmse),
            max_abs: col(|e| e.max_abs),
            smape: col(|e| e.smape),
            rmsle: col(|e| e.rmsle),
            negative_fraction: col(|e| e.negative_fraction),
        }
    }
}

/// One error metric: the shared name of a column of [`ProbeError`] and [`Summary`], used
/// by budgets (`--budget`), `validate` thresholds and reports. Names are kebab-case
/// (`rel-rmse`); parsing an unknown name is an error listing [`Metric::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Metric {
    /// RMSE over the mean reference.
    RelRmse,
    /// Solid-angle weighted RMSE.
    Rmse,
    /// Largest absolute error.
    MaxAbs,
    /// Symmetric mean absolute percentage error.
    Smape,
    /// RMS of the log(1 + x) difference.
    Rmsle,
    /// Weighted fraction of directions with a negative reconstruction.
    NegativeFraction,
}

impl Metric {
    /// Every metric, in the order they are listed.
    pub const ALL: [Metric; 6] = [
        Metric::RelRmse,
        Metric::Rmse,
        Metric::MaxAbs,
        Metric::Smape,
        Metric::Rmsle,
        Metric::NegativeFraction,
    ];

    /// The kebab-case name (`rel-rmse`).
    pub fn name(self) -> &'static str {
        match self {
            Metric::RelRmse => "rel-rmse",
            Metric::Rmse => "rmse",
            Metric::MaxAbs => "max-abs",
            Metric::Smape => "smape",
            Metric::Rmsle => "rmsle",
            Metric::NegativeFraction => "negative-fraction",
        }
    }

    /// This metric of one probe.
    pub fn of(self, e: &ProbeError) -> f64 {
        match self {
            Metric::RelRmse => e.rel_rmse,
            Metric::Rmse => e.rmse,
            Metric::MaxAbs => e.max_abs,
            Metric::Smape => e.smape,
            Metric::Rmsle => e.rmsle,
            Metric::NegativeFraction => e.negative_fraction,
        }
    }

    /// This metric's aggregate over probes.
    pub fn stat(self, s: &Summary) -> &Stat {
        match self {
            Metric::RelRmse => &s.rel_rmse,
            Metric::Rmse => &s.rmse,
            Metric::MaxAbs => &s.max_abs,
            Metric::Smape => &s.smape,
            Metric::Rmsle => &s.rmsle,
            Metric::NegativeFraction => &s.negative_fraction,
        }
    }

    /// This metric's aggregate in `s`, to fill it.
    pub fn stat_mut(self, s: &mut Summary) -> &mut Stat {
        match self {
            Metric::RelRmse => &mut s.rel_rmse,
            Metric::Rmse => &mut s.rmse,
            Metric::MaxAbs => &mut s.max_abs,
            Metric::Smape => &mut s.smape,
            Metric::Rmsle => &mut s.rmsle,
            Metric::NegativeFraction => &mut s.negative_fraction,
        }
    }
}

impl std::fmt::Display for Metric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Metric {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> crate::error::Result<Metric> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| crate::error::Error::UnknownName {
                kind: "metric",
                name: s.into(),
                known: Metric::ALL.map(Metric::name).join(", "),
            })
    }
}

/// Where an error is measured: at the probe positions, or between them (inside the
/// cells, with the texture fetches emulated: `pack::between`, `formats/between.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Site {
    /// At the probe positions (per probe).
    #[default]
    Probes,
    /// Between probes (per sample point).
    Between,
}

impl Site {
    /// `probes` or `between`.
    pub fn name(self) -> &'static str {
        match self {
            Site::Probes => "probes",
            Site::Between => "between",
        }
    }

    /// True for [`Site::Probes`] (the default, left out when serialised).
    pub fn is_probes(&self) -> bool {
        *self == Site::Probes
    }
}

/// A statistic over probes of one [`Metric`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Statistic {
    /// Mean over probes.
    Mean,
    /// 95th percentile (nearest rank).
    P95,
    /// Maximum over probes.
    Max,
}

impl Statistic {
    /// Every statistic.
    pub const ALL: [Statistic; 3] = [Statistic::Mean, Statistic::P95, Statistic::Max];

    /// The name (`mean`, `p95`, `max`).
    pub fn name(self) -> &'static str {
        match self {
            Statistic::Mean => "mean",
            Statistic::P95 => "p95",
            Statistic::Max => "max",
        }
    }

    /// This statistic of `s`.
    pub fn of(self, s: &Stat) -> f64 {
        match self {
            Statistic::Mean => s.mean,
            Statistic::P95 => s.p95,
            Statistic::Max => s.max,
        }
    }
}

impl std::fmt::Display for Statistic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Statistic {
    type Err = crate::error::Error;
    fn from_str(s: &str) -> crate::error::Result<Statistic> {
        Statistic::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| crate::error::Error::UnknownName {
                kind: "statistic",
                name: s.into(),
                known: Statistic::ALL.map(Statistic::name).join(", "),
            })
    }
}

/// Smallest and largest `--directions`: 0 directions would measure no error at all
/// (a gate that always passes), and the upper bound keeps the direction table (24 bytes
/// per direction) and the per-probe work bounded.
pub const DIRECTIONS_RANGE: std::ops::RangeInclusive<usize> = 1..=1 << 20;

/// Checks a direction count (`arg` names it in the error, e.g. `<argument --directions>`).
pub fn check_directions(arg: &str, n: usize) -> crate::error::Result<usize> {
    if DIRECTIONS_RANGE.contains(&n) {
        Ok(n)
    } else {
        Err(crate::error::Error::input(
            arg,
            "",
            format!(
                "{} to {} directions",
                DIRECTIONS_RANGE.start(),
                DIRECTIONS_RANGE.end()
            ),
            n.to_string(),
        ))
    }
}

/// Checks a threshold or limit value: finite and non-negative (NaN would compare false
/// and infinity would pass everything, so both would switch the check off).
pub fn check_threshold(arg: &str, v: f64) -> crate::error::Result<f64> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(crate::error::Error::input(
            arg,
            "",
            "a finite, non-negative number",
            v.to_string(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_names_round_trip_and_unknown_names_fail() {
        for m in Metric::ALL {
            assert_eq!(m.name().parse::<Metric>().unwrap(), m);
            // serde writes the same name the parser reads.
            assert_eq!(
                serde_json::to_string(&m).unwrap(),
                format!("\"{}\"", m.name())
            );
        }
        let e = "rel_rmse".parse::<Metric>().unwrap_err().to_string();
        assert!(
            e.contains("rel-rmse") && e.contains("negative-fraction"),
            "{e}"
        );
        assert!("p50".parse::<Statistic>().is_err());
        // Each metric reads its own column.
        let p = ProbeError {
            rmse: 1.0,
            rel_rmse: 2.0,
            max_abs: 3.0,
            smape: 4.0,
            rmsle: 5.0,
            negative_fraction: 6.0,
        };
        let got: Vec<f64> = Metric::ALL.iter().map(|m| m.of(&p)).collect();
        assert_eq!(got, [2.0, 1.0, 3.0, 4.0, 5.0, 6.0]);
        let s = Summary::of(&[p]);
        for m in Metric::ALL {
            assert_eq!(m.stat(&s).mean, m.of(&p));
        }
    }

    #[test]
    fn directions_and_thresholds_that_switch_a_check_off_are_refused() {
        assert!(check_directions("d", 0).is_err());
        assert!(check_directions("d", (1 << 20) + 1).is_err());
        assert_eq!(check_directions("d", 1).unwrap(), 1);
        for bad in [f64::NAN, f64::INFINITY, -1e-9, f64::NEG_INFINITY] {
            assert!(check_threshold("t", bad).is_err(), "{bad}");
        }
        assert_eq!(check_threshold("t", 0.0).unwrap(), 0.0);
    }

    /// The sampler's sums and `eval_rgb`'s take the same terms in different orders and
    /// groupings: f64 rounding of O(1) values.
    const RECON_TOL: f64 = 1e-13;

    #[test]
    fn sampler_matches_direct_evaluation_dense_and_sparse() {
        let set = DirectionSet::fibonacci(500);
        for (name, sparse) in [
            ("sh3", false),
            ("sg12", false),
            ("ambient-cube", true),
            ("ad-rbf", true),
            ("ad-rgb", true),
            ("ad-ycocg", true),
        ] {
            let enc = crate::encoding::Encoding::from_name(name).unwrap();
            let s = Sampler::new(&enc, &set);
            assert_eq!(
                matches!(s.weights[0], Weights::Sparse { .. }),
                sparse,
                "{name}"
            );
            let probe: Vec<f64> = (0..enc.coeffs_per_probe())
                .map(|i| ((i * 7 + 3) as f64 * 0.61).sin())
                .collect();
            for (d, got) in set.dirs.iter().zip(s.reconstruct(&probe)) {
                let want = enc.eval_rgb(&probe, *d);
                for c in 0..3 {
                    assert!((got[c] - want[c]).abs() < RECON_TOL, "{name} {d:?}");
                }
            }
        }
    }

    #[test]
    fn fibonacci_weights_integrate_low_order_polynomials() {
        let s = DirectionSet::fibonacci(4096);
        let total: f64 = s.weights.iter().sum();
        assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-12);
        // ∫ z² dω = 4π/3; equal-area points integrate it to O(1/n).
        let z2: f64 = s
            .dirs
            .iter()
            .zip(&s.weights)
            .map(|(d, w)| w * d[2] * d[2])
            .sum();
        assert!((z2 - 4.0 * std::f64::consts::PI / 3.0).abs() < 1e-3);
    }

    /// Sums of 100 equal weights: rounding of a few ulps.
    const SUM_TOL: f64 = 1e-13;

    #[test]
    fn metrics_of_known_differences() {
        let s = DirectionSet::fibonacci(100);
        let r = vec![[2.0, 2.0, 2.0]; 100];
        let t = vec![[2.5, 1.5, 2.5]; 100];
        let e = probe_error(&s, &r, &t);
        assert!((e.rmse - 0.5).abs() < SUM_TOL);
        assert!((e.rel_rmse - 0.25).abs() < SUM_TOL);
        assert_eq!(e.max_abs, 0.5);
        // smape: (2·0.5/4.5 + 2·0.5/3.5 + 2·0.5/4.5)/3
        let sm = (1.0 / 4.5 + 1.0 / 3.5 + 1.0 / 4.5) / 3.0;
        assert!((e.smape - sm).abs() < SUM_TOL);
        assert_eq!(e.negative_fraction, 0.0);
        let mut t2 = t.clone();
        for v in t2.iter_mut().take(25) {
            v[1] = -1.0;
        }
        assert!((probe_error(&s, &r, &t2).negative_fraction - 0.25).abs() < SUM_TOL);
        assert_eq!(
            probe_error(&s, &r, &r),
            ProbeError {
                smape: 0.0,
                ..Default::default()
            }
        );
    }

    #[test]
    fn stats_mean_p95_max_worst() {
        let v: Vec<f64> = (1..=100).map(|i| i as f64).collect();
        let s = Stat::of(&v);
        assert_eq!((s.mean, s.p95, s.max, s.worst), (50.5, 95.0, 100.0, 99));
    }
}

/// Reconstructs probes of one encoding at the directions of a [`DirectionSet`] in f64,
/// with the basis weights evaluated once for all probes.
#[derive(Debug, Clone)]
pub struct Sampler {
    enc: crate::encoding::Encoding,
    /// Per channel, the weights at every direction.
    weights: [Weights; 3],
    ndirs: usize,
}

/// One channel's weights at every direction: dense rows, or only the non-zero ones
/// (the Ambient Dice and Ambient Cube bases have 3–9 of 12–36 at any direction).
#[derive(Debug, Clone)]
enum Weights {
    /// `ndirs × n`, row-major.
    Dense { w: Vec<f64>, n: usize },
    /// Row `i` is `idx/w[start[i]..start[i + 1]]`, indices increasing.
    Sparse {
        start: Vec<usize>,
        idx: Vec<u32>,
        w: Vec<f64>,
    },
}

/// Sparse rows pay for themselves below this fraction of non-zero weights (an index
/// load per term against a contiguous row).
const SPARSE_BELOW: f64 = 0.6;

impl Weights {
    fn new(b: &crate::basis::Basis, set: &DirectionSet) -> Weights {
        let n = b.len();
        let mut w = vec![0.0; set.dirs.len() * n];
        for (i, d) in set.dirs.iter().enumerate() {
            b.eval_dense(*d, &mut w[i * n..(i + 1) * n]);
        }
        let nnz = w.iter().filter(|&&v| v != 0.0).count();
        if (nnz as f64) >= SPARSE_BELOW * w.len() as f64 {
            return Weights::Dense { w, n };
        }
        let mut start = Vec::with_capacity(set.dirs.len() + 1);
        let (mut idx, mut sw) = (Vec::with_capacity(nnz), Vec::with_capacity(nnz));
        start.push(0);
        for row in w.chunks_exact(n) {
            for (j, &v) in row.iter().enumerate() {
                if v != 0.0 {
                    idx.push(j as u32);
                    sw.push(v);
                }
            }
            start.push(idx.len());
        }
        Weights::Sparse { start, idx, w: sw }
    }

    /// `out[i] = Σ_j w[i][j] · x[j]`, in increasing `j` (the sparse rows skip terms that
    /// are exactly zero, which leave the sum's value unchanged).
    fn apply(&self, x: &[f64], out: &mut [f64]) {
        match self {
            Weights::Dense { w, n } => {
                for (o, row) in out.iter_mut().zip(w.chunks_exact(*n)) {
                    *o = row.iter().zip(x).map(|(w, x)| w * x).sum();
                }
            }
            Weights::Sparse { start, idx, w } => {
                for (i, o) in out.iter_mut().enumerate() {
                    let r = start[i]..start[i + 1];
                    *o = idx[r.clone()]
                        .iter()
                        .zip(&w[r])
                        .map(|(&j, w)| w * x[j as usize])
                        .sum();
                }
            }
        }
    }
}

impl Sampler {
    /// Prepares the weights of `enc` at `set`'s directions.
    pub fn new(enc: &crate::encoding::Encoding, set: &DirectionSet) -> Sampler {
        Sampler {
            enc: enc.clone(),
            weights: [0, 1, 2].map(|c| Weights::new(enc.channel(c), set)),
            ndirs: set.dirs.len(),
        }
    }

    /// The RGB signal of one probe at every direction.
    pub fn reconstruct<T: Copy + Into<f64>>(&self, probe: &[T]) -> Vec<[f64; 3]> {
        let mut ch = [
            vec![0.0; self.ndirs],
            vec![0.0; self.ndirs],
            vec![0.0; self.ndirs],
        ];
        for (c, out) in ch.iter_mut().enumerate() {
            self.weights[c].apply(&self.enc.channel_coeffs(probe, c), out);
        }
        let m = self.enc.space().to_rgb();
        (0..self.ndirs)
            .map(|i| {
                [0, 1, 2].map(|r| m[r][0] * ch[0][i] + m[r][1] * ch[1][i] + m[r][2] * ch[2][i])
            })
            .collect()
    }
}

/// Per-probe errors of `test` (encoding `test_enc`) against `reference` (encoding
/// `ref_enc`), both probe-major, over `set`; probes with `valid[p] == false` are
/// skipped (their entry is `None`). Parallel over probes, deterministic.
pub fn compare_probes(
    set: &DirectionSet,
    ref_enc: &crate::encoding::Encoding,
    reference: &[f32],
    test_enc: &crate::encoding::Encoding,
    test: &[f32],
    valid: Option<&[bool]>,
) -> Vec<Option<ProbeError>> {
    use rayon::prelude::*;
    let rs = Sampler::new(ref_enc, set);
    let ts = Sampler::new(test_enc, set);
    let (rn, tn) = (ref_enc.coeffs_per_probe(), test_enc.coeffs_per_probe());
    let n = reference.len() / rn;
    (0..n)
        .into_par_iter()
        .map(|p| {
            if valid.is_some_and(|v| !v[p]) {
                return None;
            }
            let r = rs.reconstruct(&reference[p * rn..(p + 1) * rn]);
            let t = ts.reconstruct(&test[p * tn..(p + 1) * tn]);
            Some(probe_error(set, &r, &t))
        })
        .collect()
}

/// [`Summary`] of the probes that were compared.
pub fn summarize(errors: &[Option<ProbeError>]) -> Summary {
    let v: Vec<ProbeError> = errors.iter().flatten().copied().collect();
    let mut s = Summary::of(&v);
    // `worst` indexes the compared probes: map it back to the volume's probe index.
    let idx: Vec<usize> = errors
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_some())
        .map(|(i, _)| i)
        .collect();
    for st in [
        &mut s.rmse,
        &mut s.rel_rmse,
        &mut s.max_abs,
        &mut s.smape,
        &mut s.rmsle,
        &mut s.negative_fraction,
    ] {
        if let Some(&i) = idx.get(st.worst) {
            st.worst = i;
        }
    }
    s
}
