//! One candidate measured: a prepared volume ([`Prepared`]: converted, invalid probes
//! filled, single chroma found) packed in one storage, its textures decoded back, the
//! bytes it writes counted and its error measured at the probes and between them. The
//! budget search (`pipeline`) and `report` measure every candidate with
//! [`evaluate_candidate`]. The per-brick search (`bricks`) has its own trial on the same
//! measuring functions (`compare_probes`, `between::point_errors`): it encodes an atlas
//! of brick extents (boundary probes once per brick) with value mappings fixed over the
//! whole volume, and gives per-brick errors of every stored copy, not a volume's
//! summary (ARCHITECTURE.md, "Why the per-brick trial is not `evaluate_candidate`").

use super::between::{measure_volume, FilterSet};
use super::prepare::Prepared;
use super::records::BetweenError;
use super::{PackOptions, PackStats, PackedTexture};
use crate::encoding::Encoding;
use crate::error::Result;
use crate::metrics::{compare_probes, summarize, DirectionSet, Summary};

/// The input a candidate is measured against, and what is measured.
#[derive(Debug, Clone, Copy)]
pub struct Against<'a> {
    /// Encoding of `coeffs`.
    pub encoding: &'a Encoding,
    /// The input, probe-major, in the stored signal.
    pub coeffs: &'a [f32],
    /// Validity per probe (`None`: all valid); invalid probes are not measured.
    pub valid: Option<&'a [bool]>,
    /// Directions per probe (Fibonacci, [`DirectionSet::fibonacci`]).
    pub directions: usize,
    /// Summarise the decoded probes against the input ([`Evaluated::probes`]).
    pub probes: bool,
    /// Measure between probes ([`Evaluated::between`]); only for a volume (a grid).
    pub between: bool,
}

/// What [`evaluate_candidate`] gives.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The packed textures (a constant texture is left out, as `pack` writes it).
    pub textures: Vec<PackedTexture>,
    /// What packing clamped or rescaled.
    pub stats: PackStats,
    /// The textures decoded back to the encoding's coefficients, probe-major.
    pub decoded: Vec<f32>,
    /// Bytes per probe written (textures left out cost nothing).
    pub bytes_per_probe: f64,
    /// Decoded probes against the input, when asked for.
    pub probes: Option<Summary>,
    /// Between probes, when asked for and the volume has a cell with valid corners.
    pub between: Option<BetweenError>,
    /// The scale texture of a normalised layout (`textures` then hold the values).
    pub scale: Option<crate::codec::normalised::Scale>,
}

/// Packs `prep` (a `dims` volume) with `opts`, decodes the textures, counts the bytes
/// written and measures what `against` asks for.
pub fn evaluate_candidate(
    prep: &Prepared,
    dims: [u32; 3],
    opts: &PackOptions,
    against: Option<&Against<'_>>,
) -> Result<Evaluated> {
    if let Some(nl) = opts.storage.normalised() {
        return super::normalised::evaluate(nl, prep, dims, opts, against);
    }
    let probes = dims.iter().map(|&d| d as usize).product::<usize>();
    let (textures, stats) = prep.pack(dims, opts)?;
    let decoded = prep.decode(&textures, probes)?;
    let bytes_per_probe = prep.left_out(&textures, opts.storage).bytes_per_probe;
    let summary = against.filter(|a| a.probes).map(|a| {
        summarize(&compare_probes(
            &DirectionSet::fibonacci(a.directions),
            a.encoding,
            a.coeffs,
            &prep.encoding,
            &decoded,
            a.valid,
        ))
    });
    let between = match against.filter(|a| a.between) {
        Some(a) => {
            let fs = FilterSet::from_packed(
                &prep.encoding,
                prep.stored_cpp,
                prep.chroma,
                &textures,
                dims,
            )?;
            measure_volume(a.directions, a.encoding, a.coeffs, dims, a.valid, &fs)
        }
        None => None,
    };
    Ok(Evaluated {
        textures,
        stats,
        decoded,
        bytes_per_probe,
        probes: summary,
        between,
        scale: None,
    })
}
