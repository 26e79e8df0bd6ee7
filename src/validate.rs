//! `probepack validate`: recompute the error of a packed volume from its files against
//! the original input, and fail when a threshold is exceeded.
//!
//! Exit codes (the CLI's contract, `formats/validate-json.md`): 0 every check passed,
//! 1 a threshold was exceeded, 2 bad input (unreadable or inconsistent files).

use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::io::{self, FormatKind, ReadOptions};
use crate::metrics::{
    compare_probes, summarize, DirectionSet, Metric, ProbeError, Site, Statistic,
};
use crate::pack::manifest::{read_packed, PackError};
use serde::Serialize;
use std::path::Path;

/// One threshold: the largest accepted value of a metric.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Threshold {
    /// The metric.
    pub metric: Metric,
    /// Largest accepted value (finite, non-negative; [`validate`] refuses others).
    pub value: f64,
}

/// Thresholds; an empty list checks only that the files agree with the manifest's
/// recorded error.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Thresholds {
    /// The thresholds, checked in this order.
    pub limits: Vec<Threshold>,
    /// Check every probe (the maximum over probes) instead of the mean over probes.
    pub per_probe: bool,
    /// The signal the manifest must store (`--signal`); another one is bad input.
    pub signal: Option<crate::signal::StoredSignal>,
    /// Limits in the budget syntax (`--check`, [`crate::budget::Budget::parse`]): any
    /// metric and statistic, at the probes or between them (`between-rel-rmse-p95`),
    /// on the total error. `brick-` caps are refused.
    pub checks: Vec<crate::budget::Limit>,
}

impl Thresholds {
    /// One threshold on the mean over probes.
    pub fn max(metric: Metric, value: f64) -> Thresholds {
        Thresholds {
            limits: vec![Threshold { metric, value }],
            ..Thresholds::default()
        }
    }
}

/// Largest relative difference accepted between the error recomputed from the files
/// and the manifest's record (at the record's direction count). Both are measured by
/// the same code from the same files in a deterministic order, so they agree to the
/// last bit; the margin only absorbs the JSON round trip of the record (serde_json's
/// default float parser may read a printed f64 back one ulp off, ~1e-16 relative).
pub const RECORD_TOLERANCE: f64 = 1e-9;

/// One threshold check.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Check {
    /// The metric (`rel-rmse`, `max-abs`, …: [`Metric`]).
    pub metric: Metric,
    /// `mean` (aggregate) or `max` (per probe), or a `--check` limit's statistic.
    pub statistic: Statistic,
    /// Where it was measured: `probes` or `between` (sample points between probes).
    pub at: Site,
    /// Measured value.
    pub value: f64,
    /// Threshold.
    pub threshold: f64,
    /// value ≤ threshold.
    pub pass: bool,
    /// Probes over the threshold (per-probe checks only; at most 100 listed).
    pub failing_probes: Vec<usize>,
    /// How many probes are over the threshold (per-probe checks).
    pub failing_count: usize,
}

/// The comparison of the recomputed error with the manifest's record.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RecordCheck {
    /// The files agree with the record within [`RECORD_TOLERANCE`].
    pub pass: bool,
    /// Directions the record was measured (and re-measured) with.
    pub directions: usize,
    /// Relative tolerance used.
    pub tolerance: f64,
    /// The first disagreement (`total rel-rmse max: recomputed X, recorded Y`), or why
    /// there is nothing to compare.
    pub disagreement: Option<String>,
}

/// The result of a validation.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Verdict {
    /// All checks passed and the files agree with the manifest's record.
    pub pass: bool,
    /// The manifest validated.
    pub manifest: String,
    /// Encoding and storage.
    pub encoding: String,
    /// Texture format.
    pub storage: String,
    /// The signal the manifest stores, on which the errors are measured.
    pub signal: String,
    /// Checks, in the order of the options.
    pub checks: Vec<Check>,
    /// The recomputed error against the manifest's record.
    pub record: RecordCheck,
    /// Errors recomputed from the files.
    pub error: PackError,
}

/// The error of the decoded files at a direction count, and per threshold of a
/// per-probe check the probes over it (count, first 100).
type Measure<'a> = dyn Fn(usize) -> Result<(PackError, crate::validate_stream::Failing)> + 'a;

/// Validates the packed volume at `manifest` against `input`: checks the manifest
/// against itself and its files, recomputes the errors from the files, compares them
/// with the manifest's record and checks the thresholds.
///
/// Errors (bad input): `directions` outside [`crate::metrics::DIRECTIONS_RANGE`], a
/// threshold that is not finite and non-negative, an unreadable or inconsistent
/// manifest or file.
pub fn validate(
    input: &Path,
    from: Option<FormatKind>,
    read: &ReadOptions,
    manifest: &Path,
    t: &Thresholds,
    directions: usize,
) -> Result<Verdict> {
    validate_with(
        input,
        from,
        read,
        manifest,
        t,
        directions,
        &crate::progress::silent,
    )
}

/// [`validate`], reporting to `progress` a `"measuring"` phase per direction count
/// measured (the requested one, and the record's when it differs): one step per
/// measurement of the decoded files, named by what it measured, with steps of `n = 0`
/// through the measurement between probes.
pub fn validate_with(
    input: &Path,
    from: Option<FormatKind>,
    read: &ReadOptions,
    manifest: &Path,
    t: &Thresholds,
    directions: usize,
    progress: crate::progress::Progress<'_>,
) -> Result<Verdict> {
    crate::metrics::check_directions("<argument --directions>", directions)?;
    for l in &t.limits {
        crate::metrics::check_threshold(&format!("<argument --max-{}>", l.metric), l.value)?;
    }
    for l in &t.checks {
        crate::metrics::check_threshold(&format!("<argument --check {}>", l.key()), l.value)?;
        if l.per_brick {
            return Err(Error::input(
                "<argument --check>",
                l.key(),
                "a limit over the volume (brick- caps apply to pack --per-brick)",
                l.key(),
            ));
        }
    }
    let m = crate::pack::manifest::Manifest::read(manifest)?;
    m.check_files(manifest)?;
    // Per-probe limits, for the probes over them.
    let limits: Vec<(Metric, f64)> = if t.per_probe {
        t.limits.iter().map(|l| (l.metric, l.value)).collect()
    } else {
        Vec::new()
    };
    // A PPVOL input streams (`validate_stream`), with the same numbers.
    if let Some(plan) = crate::validate_stream::plan(input, from, read, manifest, &m)? {
        let stored = manifest_signal(manifest, &m.convention)?;
        check_signal(t, stored, manifest)?;
        if plan.streams_in(stored) {
            let measure: Box<Measure> = Box::new(move |d| {
                let phase = crate::progress::Phase::begin(progress, "measuring", 1);
                let r = plan.measure(stored, d, &limits);
                phase.step(1, "streamed the input and the files");
                r
            });
            return finish(manifest, &m, t, directions, stored, &*measure);
        }
    }
    let loaded = io::read(input, from, read)?;
    let data = crate::convert::canonical(loaded.data)?;
    if m.probes() != data.set().probe_count() {
        return Err(Error::input(
            manifest,
            "dims",
            format!(
                "{} probes, as in {}",
                data.set().probe_count(),
                input.display()
            ),
            format!("{:?} = {} probes", m.dims, m.probes()),
        ));
    }
    // The input, in the signal the manifest stores, is the reference.
    let stored = manifest_signal(manifest, &m.convention)?;
    check_signal(t, stored, manifest)?;
    let data = crate::signal::to_signal(data, stored)?;
    // Between probes is measured on volumes (a probe set has no grid).
    let is_volume = matches!(data, crate::io::ProbeData::Volume(_));
    let input_enc = data.set().encoding.clone();
    let input_coeffs = data.set().coeffs.clone();
    // Decode once; measure at the requested directions and, when the record used
    // other ones, again at the record's.
    let measure: Box<Measure> = if m.bricks.is_some() {
        // Every brick names its own encoding: compare each probe through its owner brick.
        let (_, vol, valid) = crate::pack::pipeline::read_packed_bricks(manifest)?;
        let input_enc = input_enc.clone();
        let input_coeffs = input_coeffs.clone();
        Box::new(move |d| {
            let phase = crate::progress::Phase::begin(progress, "measuring", 1);
            let (e, per) = crate::pack::bricks::volume_error(
                d,
                &input_enc,
                &input_coeffs,
                &vol,
                valid.as_deref(),
                is_volume,
            )?;
            phase.step(1, "errors at and between the probes, every stored copy");
            Ok((e, failing(&per, &limits)))
        })
    } else {
        let (_, decoded, valid) = read_packed(manifest)?;
        let fs = crate::pack::between::FilterSet::from_manifest(manifest, &m)?;
        // A normalised layout: the scale filtered apart from the values.
        let scaled = match m.probe_scale {
            Some(_) => Some(crate::codec::normalised::Volume::read(
                manifest,
                &m,
                fs.clone(),
                decoded.clone(),
            )?),
            None => None,
        };
        let dims = m.dims;
        let enc = Encoding::from_name(&m.encoding)?;
        let (conv, _) = crate::convert::convert_data(data, &enc, &|_| {})?;
        let converted = conv.set().coeffs.clone();
        let input_enc = input_enc.clone();
        let input_coeffs = input_coeffs.clone();
        Box::new(move |d| {
            let phase =
                crate::progress::Phase::begin(progress, "measuring", 3 + usize::from(is_volume));
            let set = DirectionSet::fibonacci(d);
            let v = valid.as_deref();
            let total_per: Vec<Option<ProbeError>> =
                compare_probes(&set, &input_enc, &input_coeffs, &enc, &decoded, v);
            phase.step(1, "total error at the probes");
            let conversion = summarize(&compare_probes(
                &set,
                &input_enc,
                &input_coeffs,
                &enc,
                &converted,
                v,
            ));
            phase.step(1, "conversion error at the probes");
            let compression = summarize(&compare_probes(&set, &enc, &converted, &enc, &decoded, v));
            phase.step(1, "compression error at the probes");
            let between = if let (true, Some(vol)) = (is_volume, &scaled) {
                let b = vol.between(d, &input_enc, &input_coeffs, v);
                phase.step(1, "between probes");
                b
            } else if is_volume {
                let b = crate::pack::between::measure_volume_with(
                    d,
                    &input_enc,
                    &input_coeffs,
                    dims,
                    v,
                    &fs,
                    &|k, n| phase.step(0, &format!("between probes: {k}/{n} points")),
                );
                phase.step(1, "between probes");
                b
            } else {
                None
            };
            Ok((
                PackError {
                    directions: d,
                    conversion,
                    compression,
                    total: summarize(&total_per),
                    between,
                },
                failing(&total_per, &limits),
            ))
        })
    };
    finish(manifest, &m, t, directions, stored, &*measure)
}

/// Refuses a `--signal` other than the one the manifest stores.
fn check_signal(
    t: &Thresholds,
    stored: crate::signal::StoredSignal,
    manifest: &Path,
) -> Result<()> {
    match t.signal.filter(|w| *w != stored) {
        Some(want) => Err(Error::input(
            "<argument --signal>",
            "",
            format!("{} (what {} stores)", stored.name(), manifest.display()),
            want.name(),
        )),
        None => Ok(()),
    }
}

/// Per limit, the probes of `per` over it: their count and the first 100.
fn failing(
    per: &[Option<ProbeError>],
    limits: &[(Metric, f64)],
) -> crate::validate_stream::Failing {
    limits
        .iter()
        .map(|&(metric, thr)| {
            let over: Vec<usize> = per
                .iter()
                .enumerate()
                .filter(|(_, e)| e.is_some_and(|e| metric.of(&e) > thr))
                .map(|(i, _)| i)
                .collect();
            (over.len(), over.into_iter().take(100).collect())
        })
        .collect()
}

/// The record check and the threshold checks of a measured pack.
fn finish(
    manifest: &Path,
    m: &crate::pack::manifest::Manifest,
    t: &Thresholds,
    directions: usize,
    stored: crate::signal::StoredSignal,
    measure: &Measure,
) -> Result<Verdict> {
    let (error, failing_per) = measure(directions)?;
    let record = match &m.error {
        None => RecordCheck {
            pass: false,
            directions,
            tolerance: RECORD_TOLERANCE,
            disagreement: Some(
                "the manifest records no error (an unfinished or hand-made pack)".into(),
            ),
        },
        Some(rec) => {
            let d = crate::metrics::check_directions(
                &format!("{} (error.directions)", manifest.display()),
                rec.directions,
            )?;
            let again;
            let now = if d == directions {
                &error
            } else {
                again = measure(d)?.0;
                &again
            };
            let disagreement = record_disagreement(now, rec);
            RecordCheck {
                pass: disagreement.is_none(),
                directions: d,
                tolerance: RECORD_TOLERANCE,
                disagreement,
            }
        }
    };
    let mut checks = Vec::new();
    let statistic = if t.per_probe {
        Statistic::Max
    } else {
        Statistic::Mean
    };
    for (k, l) in t.limits.iter().enumerate() {
        let (metric, thr) = (l.metric, l.value);
        let value = statistic.of(metric.stat(&error.total));
        let (failing_count, failing_probes) = failing_per.get(k).cloned().unwrap_or_default();
        checks.push(Check {
            metric,
            statistic,
            at: Site::Probes,
            value,
            threshold: thr,
            pass: value <= thr,
            failing_count,
            failing_probes,
        });
    }
    for l in &t.checks {
        let between = error.between.as_ref().map(|b| &b.total);
        let value = crate::budget::Budget::value(l, &error.total, between).ok_or_else(|| {
            Error::input(
                "<argument --check>",
                l.key(),
                "a volume input with a cell whose corner probes are valid (between is measured inside cells)",
                "nothing measured between probes",
            )
        })?;
        checks.push(Check {
            metric: l.metric,
            statistic: l.stat,
            at: l.at,
            value,
            threshold: l.value,
            pass: value <= l.value,
            failing_count: 0,
            failing_probes: Vec::new(),
        });
    }
    Ok(Verdict {
        pass: checks.iter().all(|c| c.pass) && record.pass,
        manifest: manifest.display().to_string(),
        encoding: m.encoding.clone(),
        storage: m.storage.clone(),
        signal: stored.name().into(),
        checks,
        record,
        error,
    })
}

/// The first statistic where `now` and `rec` differ by more than [`RECORD_TOLERANCE`]
/// (relative to the larger magnitude), described for a human; `None` when they agree.
pub fn record_disagreement(now: &PackError, rec: &PackError) -> Option<String> {
    let mut parts = vec![
        ("total", &now.total, &rec.total),
        ("compression", &now.compression, &rec.compression),
        ("conversion", &now.conversion, &rec.conversion),
    ];
    // Between probes: compared where the manifest records it (older manifests do not).
    match (&now.between, &rec.between) {
        (Some(a), Some(b)) => {
            if (a.points, a.stride) != (b.points, b.stride) {
                return Some(format!(
                    "between: {} points (stride {}) measured, {} (stride {}) recorded",
                    a.points, a.stride, b.points, b.stride
                ));
            }
            parts.extend([
                ("between total", &a.total, &b.total),
                ("between compression", &a.compression, &b.compression),
                ("between conversion", &a.conversion, &b.conversion),
            ]);
        }
        (None, Some(_)) => {
            return Some("between: recorded, but the input has no cell to measure".into())
        }
        _ => {}
    }
    for (what, a, b) in parts {
        if a.probes != b.probes {
            return Some(format!(
                "{what}: {} probes measured, {} recorded",
                a.probes, b.probes
            ));
        }
        for metric in Metric::ALL {
            for st in Statistic::ALL {
                let (x, y) = (st.of(metric.stat(a)), st.of(metric.stat(b)));
                let scale = x.abs().max(y.abs());
                let agree = (x - y).abs() <= RECORD_TOLERANCE * scale || (x.is_nan() && y.is_nan());
                if !agree {
                    return Some(format!(
                        "{what} {metric} {st}: recomputed from the files {x:.6e}, recorded {y:.6e}"
                    ));
                }
            }
        }
    }
    None
}

/// The signal a manifest's `convention` records (radiance for a manifest without one).
pub(crate) fn manifest_signal(
    path: &Path,
    c: &serde_json::Value,
) -> Result<crate::signal::StoredSignal> {
    use crate::signal::StoredSignal;
    if c.is_null() {
        return Ok(StoredSignal::Radiance);
    }
    let conv = crate::io::native_json::convention_from_value(c).map_err(|e| {
        Error::input(
            path,
            "convention",
            "a convention object (formats/manifest.md)",
            e,
        )
    })?;
    StoredSignal::of(&conv).ok_or_else(|| {
        Error::input(
            path,
            "convention",
            format!("a stored signal ({})", crate::signal::CHOICES),
            crate::signal::describe(&conv),
        )
    })
}
