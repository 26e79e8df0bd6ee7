//! Exact [`Summary`] statistics of a stream of per-probe errors, with memory bounded
//! independently of the number of probes.
//!
//! [`Summary::of`] over a slice holds every value and sorts a copy for the 95th
//! percentile. [`SummaryStream`] gets the values a run of probes at a time, in probe
//! order, and gives the same numbers, bit for bit:
//! - the mean is the same Neumaier-compensated sum taken in the same order;
//! - the maximum and its probe follow the same update rule (first probe on ties);
//! - the 95th percentile (nearest rank, [`f64::total_cmp`] order) is selected exactly
//!   by radix selection on the values' 64-bit order keys: a histogram of the top 16
//!   bits is kept while the values arrive, and the values themselves are spilled to a
//!   temporary file (8 bytes per value); each later pass over that file either
//!   histograms the next 16 bits inside the bucket that holds the rank, or, once that
//!   bucket holds at most [`COLLECT`] values, collects and sorts them. At most three
//!   passes; memory is the histograms (512 KiB per column) and one collected bucket.
//!
//! No sketch and no error bound: the result is the in-memory path's exactly (tested).

use crate::error::{Error, Result};
use crate::metrics::{Metric, ProbeError, Stat, Summary};
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::PathBuf;

/// Bits resolved per radix pass.
const DIGIT: u32 = 16;

/// A bucket of at most this many values is collected and sorted instead of split again.
pub const COLLECT: u64 = 1 << 16;

/// Values per probe and summary: every [`Metric`] of a [`ProbeError`], in [`Metric::ALL`]'s order.
const METRICS: usize = Metric::ALL.len();

/// I/O buffer for the spill file.
const IO_BUFFER: usize = 1 << 20;

/// A key whose unsigned order is [`f64::total_cmp`]'s order.
fn key(v: f64) -> u64 {
    let b = v.to_bits() as i64;
    let t = b ^ ((((b >> 63) as u64) >> 1) as i64);
    (t as u64) ^ (1 << 63)
}

/// The value of a [`key`].
fn unkey(k: u64) -> f64 {
    let t = (k ^ (1 << 63)) as i64;
    f64::from_bits((t ^ ((((t >> 63) as u64) >> 1) as i64)) as u64)
}

fn metrics(e: &ProbeError) -> [f64; METRICS] {
    Metric::ALL.map(|m| m.of(e))
}

/// One column (one metric of one summary).
struct Column {
    count: usize,
    sum: crate::quadrature::Neumaier,
    max: f64,
    worst: usize,
    hist: Vec<u64>,
}

impl Column {
    fn new() -> Column {
        Column {
            count: 0,
            sum: Default::default(),
            max: 0.0,
            worst: 0,
            hist: vec![0; 1 << DIGIT],
        }
    }

    fn push(&mut self, probe: usize, v: f64) {
        // Stat::of's rule: a larger value, or any number after a NaN maximum.
        if self.count == 0 || v > self.max || (self.max.is_nan() && !v.is_nan()) {
            self.max = v;
            self.worst = probe;
        }
        self.count += 1;
        self.sum.add(v);
        self.hist[(key(v) >> (64 - DIGIT)) as usize] += 1;
    }
}

/// The temporary file of spilled values, removed when dropped.
struct Spill {
    path: PathBuf,
    w: Option<BufWriter<std::fs::File>>,
}

impl Drop for Spill {
    fn drop(&mut self) {
        self.w = None;
        crate::fsio::remove_scratch(&self.path);
    }
}

/// Accumulates `k` summaries (e.g. conversion, compression, total) over probes given in
/// increasing probe order; see the module docs.
pub struct SummaryStream {
    cols: Vec<Column>,
    spill: Spill,
}

impl SummaryStream {
    /// A stream of `k` summaries; creates its spill file in the system's temporary
    /// folder (removed when the stream is dropped, and by the signal cleanup of
    /// [`crate::fsio`] when a run is interrupted).
    pub fn new(k: usize) -> Result<SummaryStream> {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        // Our temporaries' naming, registered so that an interrupted run removes it.
        let path =
            std::env::temp_dir().join(format!(".errors-{n}.probepack-{}.tmp", std::process::id()));
        let f = crate::fsio::create_scratch(&path).map_err(|e| Error::io(&path, e))?;
        Ok(SummaryStream {
            cols: (0..k * METRICS).map(|_| Column::new()).collect(),
            spill: Spill {
                path,
                w: Some(BufWriter::with_capacity(IO_BUFFER, f)),
            },
        })
    }

    /// Adds probe `probe`'s errors, one per summary.
    pub fn push(&mut self, probe: usize, errors: &[ProbeError]) -> Result<()> {
        debug_assert_eq!(errors.len() * METRICS, self.cols.len());
        let w = self.spill.w.as_mut().expect("open until finish");
        let mut row = [0u8; 8 * METRICS];
        for (s, e) in errors.iter().enumerate() {
            for (m, v) in metrics(e).into_iter().enumerate() {
                self.cols[s * METRICS + m].push(probe, v);
                row[8 * m..8 * m + 8].copy_from_slice(&v.to_le_bytes());
            }
            w.write_all(&row)
                .map_err(|e| Error::io(&self.spill.path, e))?;
        }
        Ok(())
    }

    /// The summaries, in the order of the errors given to [`SummaryStream::push`].
    pub fn finish(mut self) -> Result<Vec<Summary>> {
        let path = self.spill.path.clone();
        let mut w = self.spill.w.take().expect("open until finish");
        w.flush().map_err(|e| Error::io(&path, e))?;
        drop(w);
        let p95 = self.select(&path)?;
        let k = self.cols.len() / METRICS;
        Ok((0..k)
            .map(|s| {
                let st = |m: usize| {
                    let c = &self.cols[s * METRICS + m];
                    if c.count == 0 {
                        return Stat::default();
                    }
                    Stat {
                        mean: c.sum.sum() / c.count as f64,
                        p95: p95[s * METRICS + m],
                        max: c.max,
                        worst: c.worst,
                    }
                };
                let mut summary = Summary {
                    probes: self.cols[s * METRICS].count,
                    ..Summary::default()
                };
                for (m, metric) in Metric::ALL.into_iter().enumerate() {
                    *metric.stat_mut(&mut summary) = st(m);
                }
                summary
            })
            .collect())
    }

    /// The nearest-rank 95th percentile of every column (0 for an empty one).
    fn select(&mut self, path: &std::path::Path) -> Result<Vec<f64>> {
        enum State {
            /// The bucket `prefix` (its top `bits` bits) holds the `rank`-th value
            /// (1-based within the bucket) among its `count`.
            Open {
                prefix: u64,
                bits: u32,
                rank: u64,
                count: u64,
            },
            Done(f64),
        }
        // Picks the bucket of `hist` holding `rank`: (bucket, rank in it, its count).
        let pick = |hist: &[u64], rank: u64| -> (u64, u64, u64) {
            let mut before = 0u64;
            for (b, &c) in hist.iter().enumerate() {
                if before + c >= rank {
                    return (b as u64, rank - before, c);
                }
                before += c;
            }
            unreachable!("the rank is at most the count")
        };
        let mut states: Vec<State> = self
            .cols
            .iter()
            .map(|c| {
                if c.count == 0 {
                    return State::Done(0.0);
                }
                let n = c.count;
                let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n) as u64;
                let (b, rank, count) = pick(&c.hist, rank);
                State::Open {
                    prefix: b << (64 - DIGIT),
                    bits: DIGIT,
                    rank,
                    count,
                }
            })
            .collect();
        for c in &mut self.cols {
            c.hist = Vec::new();
        }
        let ncols = self.cols.len();
        while states.iter().any(|s| matches!(s, State::Open { .. })) {
            // Per open column: a histogram of the next digit, or the collected bucket.
            let mut hists: Vec<Option<Vec<u64>>> = states
                .iter()
                .map(|s| match s {
                    State::Open { count, .. } if *count > COLLECT => Some(vec![0; 1 << DIGIT]),
                    _ => None,
                })
                .collect();
            let mut bags: Vec<Vec<u64>> = vec![Vec::new(); ncols];
            let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
            let mut r = BufReader::with_capacity(IO_BUFFER, f);
            let mut row = vec![0u8; 8 * METRICS];
            let per_probe = ncols / METRICS;
            let probes = self.cols[0].count;
            for i in 0..probes * per_probe {
                r.read_exact(&mut row).map_err(|e| Error::io(path, e))?;
                let s = i % per_probe;
                for (m, b) in row.chunks_exact(8).enumerate() {
                    let c = s * METRICS + m;
                    let State::Open { prefix, bits, .. } = states[c] else {
                        continue;
                    };
                    let k = key(f64::from_le_bytes(b.try_into().expect("8 bytes")));
                    if k >> (64 - bits) != prefix >> (64 - bits) {
                        continue;
                    }
                    match &mut hists[c] {
                        Some(h) => h[((k >> (64 - bits - DIGIT)) & 0xffff) as usize] += 1,
                        None => bags[c].push(k),
                    }
                }
            }
            for c in 0..ncols {
                let State::Open {
                    prefix, bits, rank, ..
                } = states[c]
                else {
                    continue;
                };
                states[c] = match &hists[c] {
                    None => {
                        let bag = &mut bags[c];
                        bag.sort_unstable();
                        State::Done(unkey(bag[rank as usize - 1]))
                    }
                    Some(h) => {
                        let (b, rank, count) = pick(h, rank);
                        let prefix = prefix | (b << (64 - bits - DIGIT));
                        let bits = bits + DIGIT;
                        if bits == 64 {
                            State::Done(unkey(prefix))
                        } else {
                            State::Open {
                                prefix,
                                bits,
                                rank,
                                count,
                            }
                        }
                    }
                };
            }
        }
        Ok(states
            .into_iter()
            .map(|s| match s {
                State::Done(v) => v,
                State::Open { .. } => unreachable!(),
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spill_file_is_a_registered_temporary_until_dropped() {
        // Registered: the signal cleanup of an interrupted run removes it.
        let st = SummaryStream::new(1).unwrap();
        let path = st.spill.path.clone();
        assert!(path.exists() && crate::fsio::is_registered(&path));
        drop(st);
        assert!(!path.exists() && !crate::fsio::is_registered(&path));
    }

    /// Deterministic values (xorshift64*), in [0, 1).
    fn values(seed: u64, n: usize) -> Vec<f64> {
        crate::testutil::xorshift64star(seed)
            .take(n)
            .map(|r| (r >> 11) as f64 / (1u64 << 53) as f64)
            .collect()
    }

    fn errors(v: &[f64], shift: f64) -> Vec<ProbeError> {
        v.iter()
            .map(|&x| ProbeError {
                rmse: x,
                rel_rmse: x * x + shift,
                max_abs: (x * 8.0).floor(),
                smape: -x,
                rmsle: 0.25,
                negative_fraction: if x < 0.5 { 0.0 } else { x },
            })
            .collect()
    }

    /// The stream against `Summary::of` over the same values (the in-memory oracle).
    fn check(a: &[ProbeError], b: &[ProbeError]) {
        let mut s = SummaryStream::new(2).unwrap();
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            s.push(i, &[*x, *y]).unwrap();
        }
        let got = s.finish().unwrap();
        assert_eq!(got, vec![Summary::of(a), Summary::of(b)]);
    }

    #[test]
    fn keys_follow_total_order_and_invert() {
        let v = [
            f64::NEG_INFINITY,
            -2.5,
            -0.0,
            0.0,
            1e-300,
            1.0,
            f64::INFINITY,
            f64::NAN,
        ];
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]), "{w:?}");
        }
        for x in v {
            assert_eq!(unkey(key(x)).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn streamed_summaries_equal_the_in_memory_ones() {
        for n in [0, 1, 2, 19, 20, 21, 1000] {
            check(&errors(&values(3, n), 0.0), &errors(&values(5, n), 1.0));
        }
        // Buckets over COLLECT values: histogram passes down to the last bit (many
        // equal values), and a wide bucket split once before it is collected.
        let n = COLLECT as usize + 3000;
        let mut a = errors(&values(9, n), 0.0);
        for (i, e) in a.iter_mut().enumerate() {
            e.rmse = 1.0 + (i % 7) as f64 * f64::EPSILON;
        }
        check(&a, &errors(&values(11, n), 2.0));
    }
}
