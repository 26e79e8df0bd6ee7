//! The one instruction-set detection of the crate: which SIMD extensions this CPU has,
//! detected once and shared by the lookups (`lookup`: AVX2 batches), the conversion
//! (`encoding`: the AVX kernel) and the BC6H encoder (`bc6h`: AVX2 + FMA, AVX-512).
//! Every SIMD path computes the same IEEE operations as the portable one, so what is
//! detected changes the speed, never the bytes.

use std::sync::OnceLock;

/// The SIMD extensions this CPU has (all `false` off x86-64).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Features {
    /// AVX (256-bit float lanes).
    pub avx: bool,
    /// AVX2 (256-bit integer lanes, gathers).
    pub avx2: bool,
    /// FMA3 (the BC6H kernels are compiled with it enabled; they do not contract).
    pub fma: bool,
    /// AVX-512 F, BW, DQ and VL together.
    pub avx512: bool,
}

/// What this CPU has, detected on the first call.
pub fn features() -> Features {
    static DETECTED: OnceLock<Features> = OnceLock::new();
    *DETECTED.get_or_init(detect)
}

fn detect() -> Features {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        Features {
            avx: has!("avx"),
            avx2: has!("avx2"),
            fma: has!("fma"),
            avx512: has!("avx512f") && has!("avx512bw") && has!("avx512dq") && has!("avx512vl"),
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    Features::default()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The cached value is what a fresh detection finds, on every thread.
    #[test]
    fn features_are_detected_once_for_every_thread() {
        let here = features();
        assert_eq!(here, detect());
        let there = std::thread::spawn(features).join().unwrap();
        assert_eq!(here, there);
    }
}
