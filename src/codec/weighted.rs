//! The per-probe importance `pack` gives the codecs that weigh their texels (BC6H,
//! [`super::Codec::encode_weighted`]): each block then minimises the *relative*
//! error of its 16 probes rather than the absolute one, whatever their levels
//! (`formats/pack-layouts.md`).
//!
//! Importance of probe p: `1 / max(ℓ_p, ℓ_min)²` (up to a common factor) with `ℓ_p = max_k |c_{p,k}|` (the
//! scale of the normalised layouts) and `ℓ_min = 10⁻⁶ · max_p ℓ_p` (so a black probe
//! weighs finitely). Every texture of the probe gets the same importance: the lookup
//! sums the textures, so the probe's relative error is the sum of their errors over
//! its level. Layout, value mapping and filtering are unchanged (an affine mapping
//! per texture): between probes the error is a blend of the probes' errors.

/// Least level, relative to the volume's largest, that sets a probe's importance.
pub const MIN_LEVEL: f32 = 1e-6;

/// Per-probe importance of `stored` (`cpp` values per probe): see the module docs.
pub fn importance(stored: &[f32], cpp: usize) -> Vec<f32> {
    let top = top_level(stored, cpp);
    importance_under(stored, cpp, top)
}

/// The largest probe level `max_p max_k |c_{p,k}|` of `stored` (`cpp` values per
/// probe): what [`importance`] is relative to.
pub fn top_level(stored: &[f32], cpp: usize) -> f32 {
    stored
        .chunks_exact(cpp)
        .map(|p| p.iter().fold(0.0f32, |m, &v| m.max(v.abs())))
        .fold(0.0f32, |m, v| m.max(v))
}

/// [`importance`] of some probes of a volume whose [`top_level`] is `top` (so a run of
/// probes gets the weights it has in the whole volume).
pub fn importance_under(stored: &[f32], cpp: usize, top: f32) -> Vec<f32> {
    // Relative to the largest level (a common factor, which the encoder normalises
    // away), so that the weights stay in f32's range: at most 1/MIN_LEVEL².
    let floor = top * MIN_LEVEL;
    stored
        .chunks_exact(cpp)
        .map(|p| {
            let l = p.iter().fold(0.0f32, |m, &v| m.max(v.abs()));
            if top > 0.0 {
                let r = top / l.max(floor);
                r * r
            } else {
                1.0
            }
        })
        .collect()
}
