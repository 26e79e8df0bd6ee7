//! The lookup shaders on a real GPU API: what `report` measures there (the GPU cost
//! column, [`cost`]) and shows (the preview PNGs, [`preview`]), and the device layer
//! both share with `tests/gpu.rs` and `examples/gpu_lookup_time.rs` ([`Gpu`], with the
//! `gpu` feature: wgpu on Vulkan, lavapipe where there is no GPU).
//!
//! Without the `gpu` feature, or without a usable adapter, every figure is `n/a` with
//! the reason; nothing here panics or fails a report.

pub mod cost;
#[cfg(feature = "gpu")]
mod device;
pub mod preview;

#[cfg(feature = "gpu")]
pub use device::{Batch, Bound, Gpu};

use crate::shader::VolumePlacement;

/// `n` queries (position, unit normal) at uniformly random positions inside the volume
/// at `place` (between its first and last probe) with uniformly random directions, the
/// same for a given `seed` on every machine.
pub fn random_queries(place: &VolumePlacement, n: usize, seed: u64) -> Vec<([f32; 3], [f32; 3])> {
    // 64-bit LCG (Knuth's MMIX constants); the top 24 bits as a float in [0, 1).
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 40) as f32 / (1u64 << 24) as f32
    };
    let mut q = Vec::with_capacity(n);
    while q.len() < n {
        let p = [0, 1, 2].map(|a| {
            place.origin[a] + next() * place.dims[a].saturating_sub(1) as f32 * place.spacing[a]
        });
        // Rejection sampling in the unit ball (away from 0) gives uniform directions.
        let d = [0; 3].map(|_| next() * 2.0 - 1.0);
        let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        if l > 0.1 && l <= 1.0 {
            q.push((p, d.map(|v| v / l)));
        }
    }
    q
}

/// Best and median of a pass's round times.
pub fn best_and_median(times: &[f64]) -> (f64, f64) {
    let mut v = times.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => (f64::NAN, f64::NAN),
        n => (v[0], v[n / 2]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn random_queries_lie_in_the_volume_with_unit_normals() {
        let place = VolumePlacement {
            origin: [-1.0, 2.0, 0.5],
            spacing: [0.5, 0.25, 2.0],
            dims: [5, 3, 1],
        };
        let q = random_queries(&place, 500, 7);
        assert_eq!(q.len(), 500);
        for (p, n) in &q {
            for a in 0..3 {
                let hi = place.origin[a] + (place.dims[a] - 1) as f32 * place.spacing[a];
                assert!(p[a] >= place.origin[a] && p[a] <= hi, "{p:?}");
            }
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((l - 1.0).abs() < 1e-6, "{n:?}");
        }
        // Uniform directions: the mean of 500 unit vectors is near 0 (|mean| has
        // standard deviation 1/√500 ≈ 0.045 per axis).
        let m: [f32; 3] =
            [0, 1, 2].map(|a| q.iter().map(|(_, n)| n[a]).sum::<f32>() / q.len() as f32);
        assert!(m.iter().all(|v| v.abs() < 0.2), "{m:?}");
        assert_eq!(q, random_queries(&place, 500, 7));
        assert_eq!(best_and_median(&[3.0, 1.0, 2.0]), (1.0, 2.0));
    }
}
