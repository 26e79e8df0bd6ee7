//! Quality figures for HDR block compression, as used in the BC6H comparisons:
//! RMSLE = √mean((ln(x+1) − ln(y+1))²) over all texels and RGB channels (the
//! knarkowicz/GPURealTimeBC6H metric), and RMSE of log2 with a floor
//! ([`LOG2_FLOOR`]). Both are for non-negative data: negative values count as 0.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

/// Values below this are taken as this in the log2 error: the smallest normal half
/// float (2^-14); below it halves are denormal and their log is mostly rounding.
pub const LOG2_FLOOR: f64 = 1.0 / 16384.0;

/// Quality of a decoded surface against its reference.
#[derive(Clone, Debug, PartialEq)]
pub struct Quality {
    /// √mean((ln(x+1) − ln(y+1))²) over RGB.
    pub rmsle: f64,
    /// √mean((log2 max(x, floor) − log2 max(y, floor))²) over RGB.
    pub rmse_log2: f64,
    /// The largest per-4×4-block RMSE of log2.
    pub worst_block_rmse_log2: f64,
    /// That block's (column, row) in blocks.
    pub worst_block: (usize, usize),
}

fn l2(v: f32) -> f64 {
    (v as f64).max(LOG2_FLOOR).log2()
}

fn ln1(v: f32) -> f64 {
    (v as f64).max(0.0).ln_1p()
}

/// Quality of `decoded` against `reference`, both `width × height` row-major RGB.
/// Returns `None` when the lengths do not match the size or the surface is empty.
pub fn quality(
    width: usize,
    height: usize,
    reference: &[[f32; 3]],
    decoded: &[[f32; 3]],
) -> Option<Quality> {
    let n = width.checked_mul(height)?;
    if n == 0 || reference.len() != n || decoded.len() != n {
        return None;
    }
    let (bw, bh) = (width.div_ceil(4), height.div_ceil(4));
    let mut block_sum = vec![(0f64, 0usize); bw * bh];
    let (mut sl, mut s2) = (0f64, 0f64);
    for y in 0..height {
        for x in 0..width {
            let (a, b) = (&reference[y * width + x], &decoded[y * width + x]);
            let bs = &mut block_sum[(y / 4) * bw + x / 4];
            for c in 0..3 {
                let dl = ln1(a[c]) - ln1(b[c]);
                let d2 = l2(a[c]) - l2(b[c]);
                sl += dl * dl;
                s2 += d2 * d2;
                bs.0 += d2 * d2;
                bs.1 += 1;
            }
        }
    }
    let mut worst = (0f64, 0usize);
    for (i, &(s, k)) in block_sum.iter().enumerate() {
        let r = (s / k.max(1) as f64).sqrt();
        if r > worst.0 {
            worst = (r, i);
        }
    }
    let m = (3 * n) as f64;
    Some(Quality {
        rmsle: (sl / m).sqrt(),
        rmse_log2: (s2 / m).sqrt(),
        worst_block_rmse_log2: worst.0,
        worst_block: (worst.1 % bw, worst.1 / bw),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Closed forms: a uniform factor-2 error gives RMSE log2 = 1, and identical data 0;
    /// RMSLE of 0 vs e−1 is 1.
    #[test]
    fn closed_forms() {
        let a = vec![[1.0f32, 2.0, 4.0]; 32];
        let b: Vec<[f32; 3]> = a
            .iter()
            .map(|p| [p[0] * 2.0, p[1] * 2.0, p[2] * 2.0])
            .collect();
        let q = quality(8, 4, &a, &b).unwrap();
        assert!((q.rmse_log2 - 1.0).abs() < 1e-12);
        assert!((q.worst_block_rmse_log2 - 1.0).abs() < 1e-12);
        assert_eq!(quality(8, 4, &a, &a).unwrap().rmse_log2, 0.0);
        let z = vec![[0.0f32; 3]; 16];
        let e = vec![[std::f32::consts::E - 1.0; 3]; 16];
        assert!((quality(4, 4, &z, &e).unwrap().rmsle - 1.0).abs() < 1e-6);
        assert!(quality(4, 4, &z, &e[..15]).is_none());
    }
}
