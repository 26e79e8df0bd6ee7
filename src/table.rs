//! The SH-reproduction metric of `spec/ambient-dice.md`.
//!
//! For a basis B and SH order n, `M_n = P(SH←B)·P(B←SH)` on SH order n and the plain
//! metric is `e_n = ‖M_n − I‖_F` (radiance SH, no cosine convolution). The published
//! icosahedral rows are the cumulative form `c_n = √(Σ_{k=1..n} e_k²)`; the Ambient Cube
//! row is plain. Published values are not in the code: they are read from
//! `fixtures/spec/published-table.json` (the paper's table as printed), embedded at
//! build time.

use crate::basis::Basis;
use crate::error::{Error, Result};
use crate::linalg::Mat;
use crate::projection::cross_projection;
use serde::Serialize;

/// One row of `probepack table`.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct MetricRow {
    /// Basis name.
    pub basis: String,
    /// SH order n.
    pub order: usize,
    /// `e_n`.
    pub plain: f64,
    /// `c_n`.
    pub cumulative: f64,
    /// The published value (in the form the paper used for this basis), if any.
    pub published: Option<f64>,
}

/// `M_n − I` for basis `b` and SH order `order`.
pub fn reproduction_residual(b: &Basis, order: usize) -> Mat {
    let sh = Basis::sh(order);
    let to_b = cross_projection(b, &sh);
    let to_sh = cross_projection(&sh, b);
    to_sh.matrix.mul(&to_b.matrix).sub(&Mat::identity(sh.len()))
}

/// The plain metric `e_n`.
pub fn plain(b: &Basis, order: usize) -> f64 {
    reproduction_residual(b, order).frobenius()
}

/// The cumulative metric `c_n = √(Σ_{k=1..n} e_k²)`.
pub fn cumulative(b: &Basis, order: usize) -> f64 {
    (1..=order).map(|k| plain(b, k).powi(2)).sum::<f64>().sqrt()
}

/// A published entry: value, its printed text, and whether it is the cumulative form.
#[derive(Debug, Clone, PartialEq)]
pub struct Published {
    /// Value.
    pub value: f64,
    /// As printed.
    pub printed: String,
    /// Cumulative (icosahedral rows) or plain (Ambient Cube).
    pub cumulative: bool,
}

const PUBLISHED_JSON: &str = include_str!("../fixtures/spec/published-table.json");

/// The published value for `basis` at `order`, if the paper printed one.
pub fn published(basis: &str, order: usize) -> Option<Published> {
    let v: serde_json::Value = serde_json::from_str(PUBLISHED_JSON).ok()?;
    let row = v["rows"].as_array()?.iter().find(|r| r["basis"] == basis)?;
    let printed = row["values"][order.to_string()].as_str()?.to_string();
    Some(Published {
        value: printed.parse().ok()?,
        printed,
        cumulative: row["form"] == "cumulative",
    })
}

/// Rows for every basis × order.
pub fn table(bases: &[Basis], orders: &[usize]) -> Result<Vec<MetricRow>> {
    if let Some(&o) = orders.iter().find(|&&o| !(1..=9).contains(&o)) {
        return Err(Error::input(
            "<argument --orders>",
            "",
            "SH orders between 1 and 9",
            o.to_string(),
        ));
    }
    let mut rows = Vec::new();
    for b in bases {
        let max = orders.iter().copied().max().unwrap_or(0);
        let plains: Vec<f64> = (1..=max).map(|k| plain(b, k)).collect();
        for &o in orders {
            let cum = plains[..o].iter().map(|e| e * e).sum::<f64>().sqrt();
            rows.push(MetricRow {
                basis: b.name().to_string(),
                order: o,
                plain: plains[o - 1],
                cumulative: cum,
                published: published(b.name(), o).map(|p| p.value),
            });
        }
    }
    Ok(rows)
}

/// Renders rows as an aligned text table: plain and cumulative metrics, the published
/// value (in the paper's form for that basis) and ours minus it.
pub fn render_text(rows: &[MetricRow], show_cumulative: bool) -> String {
    let mut s = String::new();
    let head = if show_cumulative {
        format!(
            "{:<14} {:>5} {:>14} {:>14} {:>12} {:>12}\n",
            "basis", "order", "plain", "cumulative", "published", "ours-pub"
        )
    } else {
        format!(
            "{:<14} {:>5} {:>14} {:>12} {:>12}\n",
            "basis", "order", "plain", "published", "ours-pub"
        )
    };
    s.push_str(&head);
    for r in rows {
        let p = published(&r.basis, r.order);
        let (pubs, diff) = match &p {
            Some(p) => {
                let ours = if p.cumulative { r.cumulative } else { r.plain };
                let tag = if p.cumulative { "c" } else { "" };
                (
                    format!("{}{tag}", p.printed),
                    format!("{:+.2e}", ours - p.value),
                )
            }
            None => ("-".into(), "-".into()),
        };
        if show_cumulative {
            s.push_str(&format!(
                "{:<14} {:>5} {:>14.7e} {:>14.7e} {:>12} {:>12}\n",
                r.basis,
                format!("SH{}", r.order),
                r.plain,
                r.cumulative,
                pubs,
                diff
            ));
        } else {
            s.push_str(&format!(
                "{:<14} {:>5} {:>14.7e} {:>12} {:>12}\n",
                r.basis,
                format!("SH{}", r.order),
                r.plain,
                pubs,
                diff
            ));
        }
    }
    s.push_str("published: the paper's table; 'c' marks its cumulative form sqrt(sum_k e_k^2) (icosahedral rows).\n");
    s
}

/// `probepack table --orders`: SH orders as a comma-separated list of orders and ranges
/// (`2..5`, `2..=5`, `2,3,9`). An error names the part that is neither, or an empty list.
pub fn parse_orders(s: &str) -> Result<Vec<usize>> {
    let bad = |part: &str, what: &str| Error::input("<argument --orders>", "", what, part);
    let mut v = Vec::new();
    for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
        if let Some((a, b)) = part.split_once("..") {
            let a: usize = a
                .trim()
                .parse()
                .map_err(|_| bad(part, "a range like 2..5"))?;
            let b: usize = b
                .trim()
                .trim_start_matches('=')
                .parse()
                .map_err(|_| bad(part, "a range like 2..5"))?;
            v.extend(a..=b);
        } else {
            v.push(part.parse().map_err(|_| bad(part, "an SH order"))?);
        }
    }
    if v.is_empty() {
        return Err(bad(s, "at least one SH order"));
    }
    Ok(v)
}

/// `probepack table --bases`: the named bases, or [`crate::basis::TABLE_BASES`] when
/// `names` is empty.
pub fn bases(names: &[String]) -> Result<Vec<Basis>> {
    if names.is_empty() {
        crate::basis::TABLE_BASES
            .iter()
            .map(|n| Basis::from_name(n))
            .collect()
    } else {
        names.iter().map(|n| Basis::from_name(n)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orders_parse_lists_and_ranges_and_refuse_the_rest() {
        assert_eq!(parse_orders("2..5").unwrap(), [2, 3, 4, 5]);
        assert_eq!(parse_orders("2..=4, 9").unwrap(), [2, 3, 4, 9]);
        assert_eq!(parse_orders("3").unwrap(), [3]);
        for bad in ["", " , ", "2..x", "two", "1..2..3"] {
            let e = parse_orders(bad).unwrap_err().to_string();
            assert!(e.contains("--orders"), "{bad:?}: {e}");
        }
    }
}
