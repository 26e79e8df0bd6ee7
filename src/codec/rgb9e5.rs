//! RGB9E5: three 9-bit mantissas sharing one 5-bit exponent in 32 bits
//! (DXGI_FORMAT_R9G9B9E5_SHAREDEXP, VK_FORMAT_E5B9G9R9_UFLOAT_PACK32: R in bits 0..9,
//! G 9..18, B 18..27, the exponent in 27..32).
//!
//! A texel decodes to `m_c · 2^(e − 15 − 9)` per channel (no implicit leading one,
//! no sign, no Inf/NaN); the largest value is `511/512 · 2^16 = 65408`. The encoder
//! is the conversion the Vulkan specification gives (section "Shared Exponent"; the
//! same as EXT_texture_shared_exponent and D3D): clamp to `[0, 65408]`, the shared
//! exponent from the largest channel, each mantissa `⌊x / 2^(e−24) + ½⌋` (round to
//! nearest, ties up).
//!
//! Value mapping: as R11G11B10F (a bias for channels with negative values, scale 1
//! unless the data exceed 65408). The channels share an exponent, so a texel's
//! small channels get the step of its largest one.

use super::r11g11b10f::Packed32;
use super::Storage;
use crate::texture::TextureFormat;

/// The RGB9E5 codec (`rgb9e5`), the registered instance.
pub const RGB9E5: Packed32 = Packed32::new(
    Storage::Rgb9e5,
    "rgb9e5",
    TextureFormat::Rgb9e5Float,
    || [MAX; 3],
    encode_texel,
    decode_texel,
);

/// Mantissa bits.
const N: i32 = 9;
/// Exponent bias.
const B: i32 = 15;

/// Largest value, `(2^9 − 1)/2^9 · 2^(31 − 15)` = 65408.
pub const MAX: f32 = 65408.0;

/// `⌊log2 x⌋` of a positive normal f32, exact from its bits.
fn floor_log2(x: f32) -> i32 {
    ((x.to_bits() >> 23) & 0xFF) as i32 - 127
}

/// The packed texel of `rgb` (finite; clamped to `[0, MAX]` first, as the
/// specification does).
pub fn encode_texel(rgb: [f32; 3]) -> u32 {
    let c = rgb.map(|v| if v > 0.0 { v.min(MAX) } else { 0.0 });
    let max_c = c[0].max(c[1]).max(c[2]);
    // f32 denormals are far below the smallest step (2^−24): treat as 0.
    let log = if max_c >= f32::MIN_POSITIVE {
        floor_log2(max_c)
    } else {
        -B - 1
    };
    let mut e = log.max(-B - 1) + 1 + B;
    let step = |e: i32| 2f64.powi(e - B - N);
    let max_s = (f64::from(max_c) / step(e) + 0.5).floor();
    if max_s == f64::from(1 << N) {
        e += 1;
    }
    let m = c.map(|v| (f64::from(v) / step(e) + 0.5).floor() as u32);
    (e as u32) << 27 | m[2] << 18 | m[1] << 9 | m[0]
}

/// The three values of a packed texel.
pub fn decode_texel(t: u32) -> [f32; 3] {
    let e = (t >> 27) as i32;
    let step = 2f32.powi(e - B - N);
    [0, 9, 18].map(|s| ((t >> s) & 0x1FF) as f32 * step)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force over every exponent and mantissa: the smallest exponent whose
    /// grid `{m · 2^(e−24) : m ≤ 511}` holds the largest channel within half a step,
    /// and per channel the nearest mantissa on it (ties up), all in f64.
    fn oracle(rgb: [f32; 3]) -> u32 {
        let c = rgb.map(|v| f64::from(v.clamp(0.0, MAX)));
        let max_c = c[0].max(c[1]).max(c[2]);
        let e = (0..32)
            .find(|&e| max_c < 511.5 * 2f64.powi(e - 24))
            .unwrap_or(31);
        let step = 2f64.powi(e - 24);
        let m = c.map(|v| {
            let mut best = 0u32;
            for k in 0..512u32 {
                let (d, db) = (
                    (f64::from(k) * step - v).abs(),
                    (f64::from(best) * step - v).abs(),
                );
                if d <= db {
                    best = k;
                }
                if f64::from(k) * step > v {
                    break;
                }
            }
            best
        });
        (e as u32) << 27 | m[2] << 18 | m[1] << 9 | m[0]
    }

    #[test]
    fn known_bit_patterns() {
        // 1.0 = 256 · 2^(16 − 24): exponent 16, mantissas 256.
        assert_eq!(
            encode_texel([1.0; 3]),
            16 << 27 | 256 << 18 | 256 << 9 | 256
        );
        assert_eq!(encode_texel([1.0; 3]), 0x8402_0100);
        // The largest value sets every bit.
        assert_eq!(encode_texel([MAX; 3]), 0xFFFF_FFFF);
        assert_eq!(decode_texel(0xFFFF_FFFF), [MAX; 3]);
        assert_eq!(encode_texel([0.0; 3]), 0);
        // Negative and above-range inputs clamp as the specification says.
        assert_eq!(
            encode_texel([-1.0, 1e9, 0.0]),
            encode_texel([0.0, MAX, 0.0])
        );
        // A largest channel that rounds up to 512 moves to the next exponent:
        // 511.75 · 2^−8 at exponent 16 would be mantissa 512.
        let x = 511.75 / 256.0;
        assert_eq!(encode_texel([x, 0.0, 0.0]), 17 << 27 | 256);
    }

    #[test]
    fn encode_matches_brute_force_over_exponents_and_mantissas() {
        // Deterministic inputs over many octaves, with values at exact ties and
        // shared-exponent cases where one channel is much smaller than another.
        let mut s = 0x2545_F491_4F6C_DD1Du64;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut n = 0;
        for _ in 0..3000 {
            let octave = (next() % 40) as i32 - 24;
            let rgb = [0, 1, 2].map(|_| {
                let r = (next() % 1_000_000) as f32 / 1_000_000.0;
                r * 2f32.powi(octave - (next() % 12) as i32)
            });
            assert_eq!(encode_texel(rgb), oracle(rgb), "{rgb:?}");
            n += 1;
        }
        for e in 0..31 {
            // Ties: (k + ½) steps, for the largest channel and a small one.
            let step = 2f32.powi(e - 24);
            let rgb = [300.5 * step, 2.5 * step, 0.0];
            assert_eq!(encode_texel(rgb), oracle(rgb), "{rgb:?}");
            n += 1;
        }
        assert_eq!(n, 3031);
    }

    #[test]
    fn round_trip_error_is_at_most_half_a_step_of_the_shared_exponent() {
        for rgb in [
            [0.3f32, 0.001, 7.0],
            [1e-6, 2e-6, 3e-6],
            [60000.0, 1.0, 0.5],
        ] {
            let t = encode_texel(rgb);
            let step = 2f32.powi((t >> 27) as i32 - 24);
            let back = decode_texel(t);
            for c in 0..3 {
                assert!((back[c] - rgb[c]).abs() <= step / 2.0, "{rgb:?} {back:?}");
            }
        }
    }
}
