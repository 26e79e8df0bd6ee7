//! A per-probe normalised layout (`norm-bc6h`, `norm-bc6h-signed`,
//! [`crate::codec::normalised`]) as a `pack` candidate: packed, decoded and measured
//! as [`super::evaluate::evaluate_candidate`] measures the plain storages, with the
//! scale and the values filtered separately between probes
//! ([`crate::codec::normalised::Volume::coeffs_at`]).

use super::evaluate::{Against, Evaluated};
use super::prepare::Prepared;
use super::PackOptions;
use crate::codec::normalised::Normalised;
use crate::error::Result;
use crate::metrics::{compare_probes, summarize, DirectionSet};

/// [`super::evaluate::evaluate_candidate`] of layout `nl` (`opts.storage` is `nl`'s
/// storage; its profile encodes the value textures).
pub fn evaluate(
    nl: Normalised,
    prep: &Prepared,
    dims: [u32; 3],
    opts: &PackOptions,
    against: Option<&Against<'_>>,
) -> Result<Evaluated> {
    let vol = nl.pack(prep, dims, opts, "<pack input>")?;
    let probes = against.filter(|a| a.probes).map(|a| {
        summarize(&compare_probes(
            &DirectionSet::fibonacci(a.directions),
            a.encoding,
            a.coeffs,
            &prep.encoding,
            &vol.decoded,
            a.valid,
        ))
    });
    let between = against
        .filter(|a| a.between)
        .and_then(|a| vol.between(a.directions, a.encoding, a.coeffs, a.valid));
    Ok(Evaluated {
        bytes_per_probe: prep.left_out(&vol.textures, opts.storage).bytes_per_probe,
        textures: vol.textures,
        stats: vol.stats,
        decoded: vol.decoded,
        probes,
        between,
        scale: vol.scale,
    })
}
