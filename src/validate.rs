//! `probepack validate`: recompute the error of a packed volume from its files against
//! the original input, and fail when a threshold is exceeded.
//!
//! Exit codes (the CLI's contract, `formats/validate-json.md`): 0 every check passed,
//! 1 a threshold was exceeded, 2 bad input (unreadable or inconsistent files).

use crate::encoding::Encoding;
use crate::error::{Error, Result};
use crate::io::{self, FormatKind, ReadOptions};
use crate::metrics::{compare_probes, summarize, DirectionSet, ProbeError, Stat};
use crate::pack::manifest::{read_packed, PackError};
use serde::Serialize;
use std::path::Path;

/// Thresholds; `None` = not checked.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Thresholds {
    /// Largest relative RMSE.
    pub max_rel_rmse: Option<f64>,
    /// Largest absolute error.
    pub max_abs: Option<f64>,
    /// Largest fraction of directions with a negative reconstruction.
    pub max_negative_fraction: Option<f64>,
    /// Check every probe (the maximum over probes) instead of the mean over probes.
    pub per_probe: bool,
}

/// One threshold check.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Check {
    /// `rel_rmse`, `max_abs` or `negative_fraction`.
    pub metric: String,
    /// `mean` (aggregate) or `max` (per probe).
    pub statistic: String,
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

/// The result of a validation.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Verdict {
    /// All checks passed.
    pub pass: bool,
    /// The manifest validated.
    pub manifest: String,
    /// Encoding and storage.
    pub encoding: String,
    /// Texture format.
    pub storage: String,
    /// Checks, in the order of the options.
    pub checks: Vec<Check>,
    /// Errors recomputed from the files.
    pub error: PackError,
}

/// Validates the packed volume at `manifest` against `input`.
pub fn validate(
    input: &Path,
    from: Option<FormatKind>,
    read: &ReadOptions,
    manifest: &Path,
    t: &Thresholds,
    directions: usize,
) -> Result<Verdict> {
    let loaded = io::read(input, from, read)?;
    let data = crate::convert::canonical(loaded.data)?;
    let input_enc = data.set().encoding.clone();
    let m = crate::pack::manifest::Manifest::read(manifest)?;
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
    let input_coeffs = data.set().coeffs.clone();
    let (error, total_per) = if m.bricks.is_some() {
        // Every brick names its own encoding: compare each probe through its owner brick.
        let (_, parts, valid) = crate::pack::pipeline::read_packed_bricks(manifest)?;
        crate::pack::bricks::parts_error(
            directions,
            &input_enc,
            &input_coeffs,
            &parts,
            valid.as_deref(),
        )
    } else {
        let (_, decoded, valid) = read_packed(manifest)?;
        let enc = Encoding::from_name(&m.encoding)?;
        let (conv, _) = crate::convert::convert_data(data, &enc, &|_| {})?;
        let converted = &conv.set().coeffs;
        let set = DirectionSet::fibonacci(directions);
        let v = valid.as_deref();
        let total_per: Vec<Option<ProbeError>> =
            compare_probes(&set, &input_enc, &input_coeffs, &enc, &decoded, v);
        let error = PackError {
            directions,
            conversion: summarize(&compare_probes(
                &set,
                &input_enc,
                &input_coeffs,
                &enc,
                converted,
                v,
            )),
            compression: summarize(&compare_probes(&set, &enc, converted, &enc, &decoded, v)),
            total: summarize(&total_per),
        };
        (error, total_per)
    };
    let mut checks = Vec::new();
    let pick = |s: &Stat| if t.per_probe { s.max } else { s.mean };
    type Spec = (&'static str, Option<f64>, fn(&ProbeError) -> f64, Stat);
    let specs: [Spec; 3] = [
        (
            "rel_rmse",
            t.max_rel_rmse,
            |e| e.rel_rmse,
            error.total.rel_rmse,
        ),
        ("max_abs", t.max_abs, |e| e.max_abs, error.total.max_abs),
        (
            "negative_fraction",
            t.max_negative_fraction,
            |e| e.negative_fraction,
            error.total.negative_fraction,
        ),
    ];
    for (name, thr, get, stat) in specs {
        let Some(thr) = thr else { continue };
        let value = pick(&stat);
        let failing: Vec<usize> = if t.per_probe {
            total_per
                .iter()
                .enumerate()
                .filter(|(_, e)| e.is_some_and(|e| get(&e) > thr))
                .map(|(i, _)| i)
                .collect()
        } else {
            Vec::new()
        };
        checks.push(Check {
            metric: name.into(),
            statistic: if t.per_probe { "max" } else { "mean" }.into(),
            value,
            threshold: thr,
            pass: value <= thr,
            failing_count: failing.len(),
            failing_probes: failing.into_iter().take(100).collect(),
        });
    }
    Ok(Verdict {
        pass: checks.iter().all(|c| c.pass),
        manifest: manifest.display().to_string(),
        encoding: m.encoding.clone(),
        storage: m.storage.clone(),
        checks,
        error,
    })
}
