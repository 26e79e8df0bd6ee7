//! Error-budgeted packing: the cheapest encoding × storage whose decoded textures meet
//! a stated error budget, and the leave-outs that make a scene cheaper without
//! spending budget (invalid probes, colour and detail the scene does not have).
//!
//! A budget is a list of limits `METRIC-STAT=VALUE`, comma separated, e.g.
//! `rel-rmse-p95=0.02,negative-fraction-max=0.01`; METRIC ∈ `rel-rmse`, `rmse`,
//! `max-abs`, `smape`, `rmsle`, `negative-fraction`; STAT ∈ `mean`, `p95`, `max` (over
//! probes); a `between-` prefix (`between-rel-rmse-p95=0.05`) puts the limit on the
//! error between probes (over sample points, `pack::between`). Errors are the total error (decoded textures against the input), measured
//! as in [`crate::metrics`]. "Cheapest" means fewest bytes per probe, then the fewest values fetched per
//! lookup (deterministic; the measured lookup time is recorded beside it).

use crate::error::{Error, Result};
use crate::metrics::{Metric, Site, Statistic, Summary};
use serde::{Deserialize, Serialize};

/// One limit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limit {
    /// The metric.
    pub metric: Metric,
    /// The statistic over probes (or sample points).
    pub stat: Statistic,
    /// Largest accepted value (finite, non-negative).
    pub value: f64,
    /// Where it is measured (`probes` when absent).
    #[serde(default, skip_serializing_if = "Site::is_probes")]
    pub at: Site,
    /// A cap on every brick's own samples (`brick-` prefix, `pack --per-brick` only),
    /// not a limit over the volume.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub per_brick: bool,
}

impl Limit {
    /// The limit's name as parsed (`between-rel-rmse-p95`).
    pub fn key(&self) -> String {
        let pre = match self.at {
            Site::Probes => "",
            Site::Between => "between-",
        };
        let brick = if self.per_brick { "brick-" } else { "" };
        format!("{brick}{pre}{}-{}", self.metric, self.stat)
    }
}

/// A budget: every limit must hold.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Budget {
    /// The limits.
    pub limits: Vec<Limit>,
}

impl Budget {
    /// Parses `[brick-][between-]METRIC-STAT=VALUE[,…]`.
    pub fn parse(s: &str) -> Result<Budget> {
        let arg = "<argument --budget>";
        let mut limits = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, val) = part.split_once('=').ok_or_else(|| {
                Error::input(arg, part, "METRIC-STAT=VALUE, e.g. rel-rmse-p95=0.02", part)
            })?;
            let (per_brick, key) = match key.strip_prefix("brick-") {
                Some(k) => (true, k),
                None => (false, key),
            };
            let (at, k) = match key.strip_prefix("between-") {
                Some(k) => (Site::Between, k),
                None => (Site::Probes, key),
            };
            let (metric, stat) = k
                .rsplit_once('-')
                .and_then(|(m, st)| {
                    Some((m.parse::<Metric>().ok()?, st.parse::<Statistic>().ok()?))
                })
                .ok_or_else(|| {
                    Error::input(
                        arg,
                        part,
                        format!(
                            "a metric of {} and a statistic of {}",
                            Metric::ALL.map(Metric::name).join("/"),
                            Statistic::ALL.map(Statistic::name).join("/")
                        ),
                        key,
                    )
                })?;
            let value: f64 = val
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| Error::input(arg, part, "a finite, non-negative number", val))?;
            limits.push(Limit {
                metric,
                stat,
                value,
                at,
                per_brick,
            });
        }
        if limits.is_empty() {
            return Err(Error::input(arg, "", "at least one limit", "nothing"));
        }
        Ok(Budget { limits })
    }

    /// The measured value of `limit`'s metric and statistic in `s` (whatever its site).
    pub fn measured(limit: &Limit, s: &Summary) -> f64 {
        limit.stat.of(limit.metric.stat(s))
    }

    /// The measured value of `limit` from the summary at its site (`None` for a
    /// between limit without a between summary).
    pub fn value(limit: &Limit, probes: &Summary, between: Option<&Summary>) -> Option<f64> {
        match limit.at {
            Site::Probes => Some(Self::measured(limit, probes)),
            Site::Between => between.map(|b| Self::measured(limit, b)),
        }
    }

    /// True when every limit over the volume holds (`brick-` caps are checked per
    /// brick, not here); a between limit without a between summary fails.
    pub fn met_at(&self, probes: &Summary, between: Option<&Summary>) -> bool {
        self.limits
            .iter()
            .filter(|l| !l.per_brick)
            .all(|l| Self::value(l, probes, between).is_some_and(|v| v <= l.value))
    }

    /// True when some limit is a per-brick cap (`brick-`).
    pub fn has_brick_caps(&self) -> bool {
        self.limits.iter().any(|l| l.per_brick)
    }

    /// True when every limit holds for `s` at the probes (a between limit fails: use
    /// [`Budget::met_at`]).
    pub fn met(&self, s: &Summary) -> bool {
        self.met_at(s, None)
    }

    /// True when some limit is measured between probes.
    pub fn has_between(&self) -> bool {
        self.limits.iter().any(|l| l.at == Site::Between)
    }
}

/// Fills invalid probes so they do not bleed into valid neighbours under trilinear
/// filtering: repeated 6-neighbour dilation, each pass setting every still-unfilled
/// probe that has filled neighbours to their mean (computed from the previous pass,
/// in index order, so the result is deterministic). Returns the probes filled. A
/// volume without any valid probe is left as it is.
pub fn dilate_invalid(dims: [u32; 3], cpp: usize, coeffs: &mut [f32], valid: &[bool]) -> usize {
    let [nx, ny, nz] = dims.map(|d| d as usize);
    let mut filled: Vec<bool> = valid.to_vec();
    if !filled.iter().any(|&v| v) {
        return 0;
    }
    let mut count = 0;
    loop {
        let mut updates: Vec<(usize, Vec<f32>)> = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let i = x + nx * (y + ny * z);
                    if filled[i] {
                        continue;
                    }
                    let mut acc = vec![0.0f32; cpp];
                    let mut k = 0;
                    let nb = [
                        (x > 0).then(|| i - 1),
                        (x + 1 < nx).then(|| i + 1),
                        (y > 0).then(|| i - nx),
                        (y + 1 < ny).then(|| i + nx),
                        (z > 0).then(|| i - nx * ny),
                        (z + 1 < nz).then(|| i + nx * ny),
                    ];
                    for j in nb.into_iter().flatten() {
                        if filled[j] {
                            for (a, v) in acc.iter_mut().zip(&coeffs[j * cpp..(j + 1) * cpp]) {
                                *a += v;
                            }
                            k += 1;
                        }
                    }
                    if k > 0 {
                        acc.iter_mut().for_each(|a| *a /= k as f32);
                        updates.push((i, acc));
                    }
                }
            }
        }
        if updates.is_empty() {
            return count;
        }
        for (i, v) in updates {
            coeffs[i * cpp..(i + 1) * cpp].copy_from_slice(&v);
            filled[i] = true;
            count += 1;
        }
    }
}

/// The single chroma of an RGB-interleaved volume, if every coefficient's (r, g, b) is
/// a multiple of one colour to within `tol` of the largest coefficient magnitude (a
/// grey scene has chroma (1, 1, 1)). The chroma is normalised so its largest component
/// is 1. Probes with `valid == false` are ignored.
pub fn single_chroma(
    coeffs: &[f32],
    cpp: usize,
    valid: Option<&[bool]>,
    tol: f64,
) -> Option<[f32; 3]> {
    let mut sums = ChromaSums::default();
    sums.add(coeffs, cpp, valid);
    let chroma = sums.chroma()?;
    sums.holds(chroma, coeffs, cpp, valid, tol)
        .then(|| chroma.map(|c| c as f32))
}

/// The two passes of [`single_chroma`], for data given a run of probes at a time (in
/// probe order, so the sums are the same): [`ChromaSums::add`] every run, then
/// [`ChromaSums::holds`] every run with the [`ChromaSums::chroma`] found.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct ChromaSums {
    sum: [f64; 3],
    maxabs: f64,
}

impl ChromaSums {
    /// Adds the coefficients of the valid probes of `coeffs` (`cpp` values per probe).
    pub(crate) fn add(&mut self, coeffs: &[f32], cpp: usize, valid: Option<&[bool]>) {
        let probes = coeffs.len() / cpp.max(1);
        let ok = |p: usize| valid.is_none_or(|v| v[p]);
        // The dominant colour: the sum of |r|, |g|, |b| weighted by sign of the largest.
        for p in (0..probes).filter(|&p| ok(p)) {
            for t in coeffs[p * cpp..(p + 1) * cpp].chunks_exact(3) {
                let s = if t[0].abs() >= t[1].abs() && t[0].abs() >= t[2].abs() {
                    t[0].signum()
                } else if t[1].abs() >= t[2].abs() {
                    t[1].signum()
                } else {
                    t[2].signum()
                } as f64;
                for c in 0..3 {
                    self.sum[c] += s * t[c] as f64;
                    self.maxabs = self.maxabs.max(t[c].abs() as f64);
                }
            }
        }
    }

    /// The candidate chroma (largest component 1), `None` for all-zero data.
    pub(crate) fn chroma(&self) -> Option<[f64; 3]> {
        let m = self.sum.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
        if m == 0.0 || self.maxabs == 0.0 {
            return None;
        }
        Some(self.sum.map(|v| v / m))
    }

    /// Whether every coefficient triple of the valid probes of `coeffs` is a multiple of
    /// `chroma` to within `tol` of the largest magnitude.
    pub(crate) fn holds(
        &self,
        chroma: [f64; 3],
        coeffs: &[f32],
        cpp: usize,
        valid: Option<&[bool]>,
        tol: f64,
    ) -> bool {
        let probes = coeffs.len() / cpp.max(1);
        let ok = |p: usize| valid.is_none_or(|v| v[p]);
        let n2: f64 = chroma.iter().map(|c| c * c).sum();
        for p in (0..probes).filter(|&p| ok(p)) {
            for t in coeffs[p * cpp..(p + 1) * cpp].chunks_exact(3) {
                let s = (0..3).map(|c| t[c] as f64 * chroma[c]).sum::<f64>() / n2;
                if (0..3).any(|c| (t[c] as f64 - s * chroma[c]).abs() > tol * self.maxabs) {
                    return false;
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_budgets_and_rejects_nonsense() {
        let b = Budget::parse("rel-rmse-p95=0.02, negative-fraction-max=0").unwrap();
        assert_eq!(b.limits.len(), 2);
        assert_eq!(b.limits[1].metric, Metric::NegativeFraction);
        assert_eq!(b.limits[1].stat, Statistic::Max);
        assert_eq!(b.limits[0].at, Site::Probes);
        let b = Budget::parse("between-rel-rmse-p95=0.05").unwrap();
        assert_eq!(b.limits[0].at, Site::Between);
        assert_eq!(b.limits[0].key(), "between-rel-rmse-p95");
        assert!(b.has_between());
        let b = Budget::parse("rel-rmse-p95=0.2,brick-between-rel-rmse-max=0.5").unwrap();
        assert!(b.limits[1].per_brick && b.limits[1].at == Site::Between);
        assert_eq!(b.limits[1].key(), "brick-between-rel-rmse-max");
        assert!(b.has_brick_caps());
        for bad in [
            "rel-rmse=0.1",
            "foo-p95=1",
            "rel-rmse-p50=1",
            "rel_rmse-p95=1",
            "negative-fractions-max=1",
            "between-=1",
            "brick-brick-rmse-max=1",
            "between-brick-rmse-max=1",
            "between-between-rmse-max=1",
            "rel-rmse-p95=inf",
            "rel-rmse-p95=-1",
            "rel-rmse-p95=nan",
            "",
        ] {
            assert!(Budget::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn dilation_fills_from_valid_neighbours() {
        // 3 x 1 x 1: [valid 1.0, invalid, valid 3.0] -> middle becomes 2.0.
        let mut c = vec![1.0, 0.0, 3.0];
        assert_eq!(
            dilate_invalid([3, 1, 1], 1, &mut c, &[true, false, true]),
            1
        );
        assert_eq!(c, vec![1.0, 2.0, 3.0]);
        // chain: [v=4, x, x] -> 4, 4, 4
        let mut c = vec![4.0, 0.0, 0.0];
        assert_eq!(
            dilate_invalid([3, 1, 1], 1, &mut c, &[true, false, false]),
            2
        );
        assert_eq!(c, vec![4.0, 4.0, 4.0]);
    }

    #[test]
    fn single_chroma_detects_grey_and_tinted_scenes() {
        let grey: Vec<f32> = (0..30).map(|i| ((i / 3) as f32 * 0.3).sin()).collect();
        assert_eq!(single_chroma(&grey, 6, None, 1e-6), Some([1.0, 1.0, 1.0]));
        let tint: Vec<f32> = grey
            .chunks(3)
            .flat_map(|t| [t[0], 0.5 * t[1], 0.25 * t[2]])
            .collect();
        let c = single_chroma(&tint, 6, None, 1e-6).unwrap();
        assert!((c[1] - 0.5).abs() < 1e-6 && (c[2] - 0.25).abs() < 1e-6);
        let mut coloured = grey.clone();
        coloured[4] += 0.1;
        assert_eq!(single_chroma(&coloured, 6, None, 1e-6), None);
    }
}
