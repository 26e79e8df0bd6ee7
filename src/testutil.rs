//! Helpers of the unit tests (compiled for tests only).

/// The xorshift64* generator from `seed`: each item is the next state times the
/// multiplier (Vigna 2016), 64 uniform bits. Tests map its top bits to the range they
/// need, so their data are the same on every platform.
pub(crate) fn xorshift64star(seed: u64) -> impl Iterator<Item = u64> {
    let mut x = seed | 1;
    std::iter::repeat_with(move || {
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    })
}

/// `n` values in [0, 1) on a grid of 2^-24 (exact in f32) from [`xorshift64star`].
pub(crate) fn unit_f32(seed: u64, n: usize) -> Vec<f32> {
    xorshift64star(seed)
        .take(n)
        .map(|r| (r >> 40) as f32 / (1u64 << 24) as f32)
        .collect()
}
