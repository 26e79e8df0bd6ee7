//! The allocation of the volume's budget over the bricks ([`allocate`]): every brick
//! at its cheapest candidate meeting the per-brick limits, then moves to costlier
//! candidates, largest gain per byte first, while a limit over the volume fails.

use super::{BrickGrid, Trial};
use crate::budget::{Budget, Limit};
use crate::error::{Error, Result};
use crate::metrics::{summarize, ProbeError, Site, Statistic, Summary};

pub(super) fn brick_summary(errors: &[Option<ProbeError>]) -> Option<Summary> {
    errors
        .iter()
        .any(Option::is_some)
        .then(|| summarize(errors))
}

/// The value of `l`'s statistic over trial `t`'s own samples (its probe copies, or its
/// points between probes); `None` when it has none there.
pub(super) fn brick_value(l: &Limit, t: &Trial) -> Option<f64> {
    match l.at {
        Site::Probes => brick_summary(&t.errors).map(|s| Budget::measured(l, &s)),
        Site::Between => {
            (!t.between.is_empty()).then(|| Budget::measured(l, &Summary::of(&t.between)))
        }
    }
}

/// Every limit of `b` holds on trial `t`'s own samples (a site without samples holds).
fn brick_meets(b: &Budget, t: &Trial) -> bool {
    b.limits
        .iter()
        .all(|l| brick_value(l, t).is_none_or(|v| v <= l.value))
}

/// Fieldwise maximum of two probe errors (the worst copy, metric by metric).
pub fn worst_of_copies(a: ProbeError, b: ProbeError) -> ProbeError {
    ProbeError {
        rmse: a.rmse.max(b.rmse),
        rel_rmse: a.rel_rmse.max(b.rel_rmse),
        max_abs: a.max_abs.max(b.max_abs),
        smape: a.smape.max(b.smape),
        rmsle: a.rmsle.max(b.rmsle),
        negative_fraction: a.negative_fraction.max(b.negative_fraction),
    }
}

/// Weight of the hinge term (the summed excess over a p95 limit) beside the count of
/// samples over it: a tie-breaker, so moves that lower errors still over the limit
/// (e.g. one copy of a probe whose other copy is over too) are not worth nothing.
const HINGE_WEIGHT: f64 = 0.01;

/// Smallest byte difference a move is divided by (a move to a candidate of equal size
/// that helps is nearly free, not infinitely good).
const BYTE_EPS: f64 = 1e-3;

/// The result of [`allocate`].
pub(super) struct Allocation {
    /// Candidate per brick.
    pub(super) choice: Vec<usize>,
    /// Moves to a costlier candidate.
    pub(super) moves: usize,
    /// Bricks without a valid probe.
    pub(super) empty: usize,
}

/// Allocates the volume's budget over the bricks (`table[c][b]`: candidate `c`
/// measured on brick `b`; `bytes[c]` its bytes per brick; candidates cheapest first).
///
/// A limit on the maximum holds over the volume exactly when it holds on every brick,
/// so it is, with every `brick-` cap, a constraint on each brick's own samples.
/// Every brick starts at its cheapest candidate meeting those. While a mean or p95
/// limit fails over the volume (probes: each probe's worst stored copy; between:
/// every point, read from its brick), the move of one brick to a costlier candidate
/// with the largest gain per byte is made; the gain of a move is, summed over the
/// failing limits, the part of the limit's excess it removes (mean: the summed metric
/// above `n·limit`; p95: the samples above the limit beyond the 5% allowed, plus
/// [`HINGE_WEIGHT`] times its share of their summed excess). Moves only go to costlier
/// candidates, so the loop ends; ties go to the lower brick, then the cheaper
/// candidate (deterministic).
pub(super) fn allocate(
    grid: &BrickGrid,
    valid: Option<&[bool]>,
    budget: &Budget,
    table: &[Vec<Trial>],
    bytes: &[f64],
) -> Result<Allocation> {
    let nb = grid.count();
    let nc = table.len();
    let probes: usize = grid.dims.iter().map(|&d| d as usize).product();
    let ok = |p: usize| valid.is_none_or(|v| v[p]);
    let hard = Budget {
        limits: budget
            .limits
            .iter()
            .filter(|l| l.stat == Statistic::Max || l.per_brick)
            .cloned()
            .collect(),
    };
    let soft: Vec<&Limit> = budget
        .limits
        .iter()
        .filter(|l| l.stat != Statistic::Max && !l.per_brick)
        .collect();
    let mut choice = vec![0usize; nb];
    let mut empty = 0;
    for (b, ch) in choice.iter_mut().enumerate() {
        if !grid.extent(b).iter().any(|&(_, p)| ok(p)) {
            empty += 1;
            continue;
        }
        *ch = (0..nc)
            .find(|&c| brick_meets(&hard, &table[c][b]))
            .ok_or_else(|| {
                Error::input(
                    "<argument --budget>",
                    format!(
                        "brick {:?} (probes from {:?})",
                        grid.coords(b),
                        grid.origin(b)
                    ),
                    format!(
                        "a budget some candidate meets on this brick ({nc} candidates tried; maxima and --brick-cap hold per brick)"
                    ),
                    "every candidate over it",
                )
            })?;
    }
    // Every stored copy of each valid probe: (brick, position in its extent).
    let mut copies: Vec<Vec<(usize, usize)>> = vec![Vec::new(); probes];
    for b in 0..nb {
        for (pos, &(_, p)) in grid.extent(b).iter().enumerate() {
            if ok(p) {
                copies[p].push((b, pos));
            }
        }
    }
    let metric_at = |l: &Limit, c: usize, b: usize, pos: usize| -> f64 {
        table[c][b].errors[pos].map_or(f64::NAN, |e| l.metric.of(&e))
    };
    // Per probe: its worst copy under `choice` (all metrics); the points' errors.
    let volume = |choice: &[usize]| -> (Summary, Option<Summary>) {
        let per: Vec<Option<ProbeError>> = copies
            .iter()
            .map(|cs| {
                cs.iter()
                    .filter_map(|&(b, pos)| table[choice[b]][b].errors[pos])
                    .reduce(worst_of_copies)
            })
            .collect();
        let pts: Vec<ProbeError> = (0..nb)
            .flat_map(|b| table[choice[b]][b].between.iter().copied())
            .collect();
        (
            summarize(&per),
            (!pts.is_empty()).then(|| Summary::of(&pts)),
        )
    };
    let mut moves = 0;
    loop {
        let (ps, bs) = volume(&choice);
        let failing: Vec<&Limit> = soft
            .iter()
            .copied()
            .filter(|l| Budget::value(l, &ps, bs.as_ref()).is_none_or(|v| v > l.value))
            .collect();
        if failing.is_empty() {
            return Ok(Allocation {
                choice,
                moves,
                empty,
            });
        }
        // Per failing limit: its excess and summed hinge now.
        struct State {
            excess: f64,
            hinge: f64,
        }
        let states: Vec<State> = failing
            .iter()
            .map(|l| {
                let values: Vec<f64> = match l.at {
                    Site::Probes => copies
                        .iter()
                        .filter(|cs| !cs.is_empty())
                        .map(|cs| {
                            cs.iter()
                                .map(|&(b, pos)| metric_at(l, choice[b], b, pos))
                                .fold(f64::NEG_INFINITY, f64::max)
                        })
                        .collect(),
                    Site::Between => (0..nb)
                        .flat_map(|b| table[choice[b]][b].between.iter().map(|e| l.metric.of(e)))
                        .collect(),
                };
                let n = values.len() as f64;
                let excess = match l.stat {
                    Statistic::Mean => values.iter().sum::<f64>() - n * l.value,
                    _ => {
                        let rank = ((0.95 * n).ceil()).clamp(1.0, n.max(1.0));
                        values.iter().filter(|&&v| v > l.value).count() as f64 - (n - rank)
                    }
                };
                let hinge = values.iter().map(|&v| (v - l.value).max(0.0)).sum();
                State {
                    excess: excess.max(f64::MIN_POSITIVE),
                    hinge,
                }
            })
            .collect();
        let mut best: Option<(f64, usize, usize)> = None;
        for b in 0..nb {
            let cur = choice[b];
            let ext = grid.extent(b);
            // Per failing limit, per extent position: the worst of the probe's other
            // copies (−∞ for none or an invalid probe).
            let others: Vec<Vec<f64>> = failing
                .iter()
                .map(|l| {
                    ext.iter()
                        .map(|&(_, p)| {
                            copies[p]
                                .iter()
                                .filter(|&&(b2, _)| b2 != b)
                                .map(|&(b2, pos2)| metric_at(l, choice[b2], b2, pos2))
                                .fold(f64::NEG_INFINITY, f64::max)
                        })
                        .collect()
                })
                .collect();
            for c in cur + 1..nc {
                if !brick_meets(&hard, &table[c][b]) {
                    continue;
                }
                let mut gain = 0.0;
                for (k, l) in failing.iter().enumerate() {
                    let (mut dsum, mut dcount, mut dhinge) = (0.0, 0.0, 0.0);
                    let mut add = |old: f64, new: f64| {
                        dsum += new - old;
                        dcount +=
                            f64::from(u8::from(new > l.value)) - f64::from(u8::from(old > l.value));
                        dhinge += (new - l.value).max(0.0) - (old - l.value).max(0.0);
                    };
                    match l.at {
                        Site::Probes => {
                            for (pos, &(_, p)) in ext.iter().enumerate() {
                                if !ok(p) {
                                    continue;
                                }
                                let o = others[k][pos];
                                let old = o.max(metric_at(l, cur, b, pos));
                                let new = o.max(metric_at(l, c, b, pos));
                                add(old, new);
                            }
                        }
                        Site::Between => {
                            for (eo, en) in table[cur][b].between.iter().zip(&table[c][b].between) {
                                add(l.metric.of(eo), l.metric.of(en));
                            }
                        }
                    }
                    let st = &states[k];
                    gain += match l.stat {
                        Statistic::Mean => (-dsum).min(st.excess) / st.excess,
                        _ => {
                            (-dcount).min(st.excess) / st.excess
                                + HINGE_WEIGHT * (-dhinge) / st.hinge.max(f64::MIN_POSITIVE)
                        }
                    };
                }
                if gain <= 0.0 {
                    continue;
                }
                let ratio = gain / (bytes[c] - bytes[cur]).max(BYTE_EPS);
                if best.is_none_or(|(r, _, _)| ratio > r) {
                    best = Some((ratio, b, c));
                }
            }
        }
        let Some((_, b, c)) = best else {
            let l = failing[0];
            return Err(Error::input(
                "<argument --budget>",
                l.key(),
                "a budget the bricks can meet over the whole volume",
                format!(
                    "{} after {moves} moves (no move lowers it)",
                    Budget::value(l, &ps, bs.as_ref()).unwrap_or(f64::NAN)
                ),
            ));
        };
        choice[b] = c;
        moves += 1;
    }
}
