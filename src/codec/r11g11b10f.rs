//! R11G11B10F: three unsigned floats packed in 32 bits (DXGI_FORMAT_R11G11B10_FLOAT,
//! VK_FORMAT_B10G11R11_UFLOAT_PACK32; the same bits: R in bits 0..11, G in 11..22,
//! B in 22..32).
//!
//! R and G: 5-bit exponent (bias 15) and 6-bit mantissa; B: 5-bit exponent and 5-bit
//! mantissa. No sign bit. Exponent 0 holds denormals (`m / 2^M · 2^−14`), exponent 31
//! Inf/NaN (never written). Largest finite values: 65024 (11 bits), 64512 (10 bits).
//! The encoder rounds to nearest, ties to even (as f32 → f16 does).
//!
//! Value mapping: the format has no sign, so a channel with negative values gets a
//! bias (its minimum) as unsigned BC6H does ([`RangeMap::float_range`]); nothing is
//! clamped. Scale 1 unless the data exceed the channel's largest value.

use super::{Clamps, Codec, PackOptions, RangeMap, Storage};
use crate::error::{Error, Result};
use crate::texture::{Texture, TextureFormat, TextureShape};

/// A codec of 32-bit packed float texels (R11G11B10F here, RGB9E5 in `rgb9e5.rs`):
/// what differs between them is its registration, the channels' largest values and the
/// texel code; the value mapping, the counted clamps and the words are this one codec.
#[derive(Debug, Clone, Copy)]
pub struct Packed32 {
    storage: Storage,
    name: &'static str,
    format: TextureFormat,
    channel_max: fn() -> [f32; 3],
    encode_texel: fn([f32; 3]) -> u32,
    decode_texel: fn(u32) -> [f32; 3],
}

impl Packed32 {
    /// The codec of `format` (registered as `storage`, named `name`): texels clamped
    /// to `0..=channel_max()` per channel, then packed by `encode_texel` and read back
    /// by `decode_texel`.
    pub(crate) const fn new(
        storage: Storage,
        name: &'static str,
        format: TextureFormat,
        channel_max: fn() -> [f32; 3],
        encode_texel: fn([f32; 3]) -> u32,
        decode_texel: fn(u32) -> [f32; 3],
    ) -> Packed32 {
        Packed32 {
            storage,
            name,
            format,
            channel_max,
            encode_texel,
            decode_texel,
        }
    }
}

/// The R11G11B10F codec (`r11g11b10f`), the registered instance.
pub const R11G11B10F: Packed32 = Packed32::new(
    Storage::R11g11b10f,
    "r11g11b10f",
    TextureFormat::Rg11b10Float,
    channel_max,
    encode_texel,
    decode_texel,
);

/// Mantissa bits of the R, G and B fields.
pub const MANTISSA_BITS: [u32; 3] = [6, 6, 5];

/// Bit offsets of the R, G and B fields.
const SHIFT: [u32; 3] = [0, 11, 22];

/// Largest finite value of an unsigned float with 5 exponent bits and `m` mantissa
/// bits: `(2 − 2^−m) · 2^15`.
pub fn max_value(m: u32) -> f32 {
    (2.0 - 2f32.powi(-(m as i32))) * 32768.0
}

/// The `5 + m`-bit code of `x` (finite, ≥ 0; at most [`max_value`]`(m)`), rounded
/// to nearest, ties to even. Values above the maximum give the maximum's code.
pub fn encode_small_float(x: f32, m: u32) -> u32 {
    let max_code = (30 << m) | ((1 << m) - 1);
    if x.is_nan() || x <= 0.0 {
        return 0;
    }
    let bits = x.to_bits();
    let e = ((bits >> 23) & 0xFF) as i32 - 127;
    let code = if e < -14 {
        // Denormal (or below): a multiple of 2^(−14 − m); the product by a power of
        // two is exact in f64.
        (f64::from(x) * 2f64.powi(14 + m as i32)).round_ties_even() as u32
    } else {
        // Rebias the f32 to exponent bias 15 and drop 23 − m mantissa bits with
        // round to nearest even; a carry moves into the exponent as it should.
        let t = (((e + 15) as u32) << 23) | (bits & 0x7F_FFFF);
        let drop = 23 - m;
        (t + (1 << (drop - 1)) - 1 + ((t >> drop) & 1)) >> drop
    };
    code.min(max_code)
}

/// The value of a `5 + m`-bit unsigned float code (Inf or NaN for exponent 31).
pub fn decode_small_float(code: u32, m: u32) -> f32 {
    let e = (code >> m) & 0x1F;
    let f = code & ((1 << m) - 1);
    let scale = 2f32.powi(-(m as i32));
    match e {
        0 => f as f32 * scale * 2f32.powi(-14),
        31 if f == 0 => f32::INFINITY,
        31 => f32::NAN,
        _ => (1.0 + f as f32 * scale) * 2f32.powi(e as i32 - 15),
    }
}

/// The packed texel of `rgb` (each finite, in 0..=max of its field).
pub fn encode_texel(rgb: [f32; 3]) -> u32 {
    (0..3).fold(0, |acc, c| {
        acc | encode_small_float(rgb[c], MANTISSA_BITS[c]) << SHIFT[c]
    })
}

/// The three values of a packed texel.
pub fn decode_texel(t: u32) -> [f32; 3] {
    [0, 1, 2].map(|c| {
        let width = 5 + MANTISSA_BITS[c];
        decode_small_float((t >> SHIFT[c]) & ((1 << width) - 1), MANTISSA_BITS[c])
    })
}

/// The largest finite value of each channel.
pub fn channel_max() -> [f32; 3] {
    MANTISSA_BITS.map(max_value)
}

/// Clamps `m` into `0..=max` per channel, counting what moved (round-off of the
/// value mapping only: the mapping fits the range).
pub(crate) fn clamp_counted(m: [f32; 3], max: [f32; 3], clamps: &mut Clamps) -> [f32; 3] {
    [0, 1, 2].map(|c| {
        if m[c] < 0.0 {
            clamps.negatives += 1;
            0.0
        } else if m[c] > max[c] {
            clamps.above_max += 1;
            max[c]
        } else {
            m[c]
        }
    })
}

/// Checks that every mapped value is finite (the pipeline checked its input; this
/// guards direct callers).
pub(crate) fn check_finite(mapped: &[[f32; 3]], name: &str) -> Result<()> {
    for (i, t) in mapped.iter().enumerate() {
        for (c, v) in t.iter().enumerate() {
            if !v.is_finite() {
                return Err(super::map::non_finite(name, i, c, *v));
            }
        }
    }
    Ok(())
}

/// Builds a volume texture of 32-bit packed texels.
pub(crate) fn packed_texture(
    format: TextureFormat,
    dims: [u32; 3],
    words: impl Iterator<Item = u32>,
) -> Result<Texture> {
    let [w, h, d] = dims;
    let data: Vec<u8> = words.flat_map(u32::to_le_bytes).collect();
    Texture::new(format, w, h, TextureShape::Volume { depth: d }, data)
}

/// The 32-bit words of a packed texture, or an error for another format.
pub(crate) fn packed_words(t: &Texture, format: TextureFormat) -> Result<Vec<u32>> {
    if t.format != format {
        return Err(Error::Unsupported(format!(
            "decoding {} as {format}",
            t.format
        )));
    }
    Ok(t.data
        .chunks_exact(4)
        .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

impl Codec for Packed32 {
    fn storage(&self) -> Storage {
        self.storage
    }

    fn name(&self) -> &'static str {
        self.name
    }

    fn format(&self) -> TextureFormat {
        self.format
    }

    fn bytes_per_texel(&self) -> f64 {
        4.0
    }

    fn value_map(&self, texels: &[[f32; 3]], _: &PackOptions) -> Result<RangeMap> {
        Ok(RangeMap::float_range(texels, true, (self.channel_max)()))
    }

    fn encode(
        &self,
        dims: [u32; 3],
        mapped: &[[f32; 3]],
        _: &PackOptions,
        name: &str,
    ) -> Result<(Texture, Clamps)> {
        check_finite(mapped, name)?;
        let mut clamps = Clamps::default();
        let max = (self.channel_max)();
        let words: Vec<u32> = mapped
            .iter()
            .map(|&m| (self.encode_texel)(clamp_counted(m, max, &mut clamps)))
            .collect();
        let t = packed_texture(self.format, dims, words.into_iter())?;
        Ok((t, clamps))
    }

    fn decode(&self, t: &Texture) -> Result<Vec<[f32; 3]>> {
        Ok(packed_words(t, self.format)?
            .into_iter()
            .map(self.decode_texel)
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every finite code of a `5 + m`-bit float, with its value (f64, exact).
    fn finite_codes(m: u32) -> Vec<(u32, f64)> {
        (0..(31u32 << m))
            .map(|c| (c, f64::from(decode_small_float(c, m))))
            .collect()
    }

    /// Brute force: the code nearest to `x`, ties to the even code.
    fn nearest(codes: &[(u32, f64)], x: f64) -> u32 {
        let mut best = codes[0];
        for &(c, v) in codes {
            let (d, db) = ((v - x).abs(), (best.1 - x).abs());
            if d < db || (d == db && c % 2 == 0) {
                best = (c, v);
            }
        }
        best.0
    }

    #[test]
    fn decode_matches_binary16_with_the_low_mantissa_bits_zero() {
        // An unsigned 5-exponent-bit float is binary16 with a shorter mantissa: the
        // `half` crate is an independent decoder.
        for m in [6, 5] {
            for code in 0..(1u32 << (5 + m)) {
                let h = half::f16::from_bits((code << (10 - m)) as u16).to_f32();
                let v = decode_small_float(code, m);
                assert!(v == h || (v.is_nan() && h.is_nan()), "{m} {code:#x}");
            }
            assert_eq!(
                decode_small_float((30 << m) | ((1 << m) - 1), m),
                max_value(m)
            );
        }
        assert_eq!(max_value(6), 65024.0);
        assert_eq!(max_value(5), 64512.0);
    }

    #[test]
    fn encode_is_round_to_nearest_even_against_brute_force() {
        for m in [6, 5] {
            let codes = finite_codes(m);
            let mut inputs = vec![0.0f32, 1e-30, 1e-9, max_value(m), 70000.0];
            // Every midpoint between neighbours (the ties), and one f32 ulp on each
            // side of it, plus every representable value.
            for w in codes.windows(2) {
                let mid = ((w[0].1 + w[1].1) / 2.0) as f32;
                assert_eq!(f64::from(mid), (w[0].1 + w[1].1) / 2.0, "exact midpoint");
                inputs.extend([
                    mid,
                    f32::from_bits(mid.to_bits() - 1),
                    f32::from_bits(mid.to_bits() + 1),
                    w[0].1 as f32,
                ]);
            }
            for x in inputs {
                let want = nearest(&codes, f64::from(x));
                assert_eq!(encode_small_float(x, m), want, "m {m} x {x:e}");
            }
        }
    }

    #[test]
    fn packed_bits_follow_the_d3d_layout() {
        // 1.0 is exponent 15, mantissa 0: 0x3C0 in 11 bits, 0x1E0 in 10 bits, so
        // (1, 1, 1) packs to 0x3C0 | 0x3C0 << 11 | 0x1E0 << 22.
        assert_eq!(encode_texel([1.0; 3]), 0x781E_03C0);
        // Red alone in the low bits, blue alone in the top ten.
        assert_eq!(encode_texel([2.0, 0.0, 0.0]), 16 << 6);
        assert_eq!(encode_texel([0.0, 0.0, 0.5]), (14 << 5) << 22);
        assert_eq!(decode_texel(0x781E_03C0), [1.0; 3]);
        // The largest finite values in every field.
        let t = encode_texel(channel_max());
        assert_eq!(t, 0x7BF | 0x7BF << 11 | 0x3DF << 22);
    }

    #[test]
    fn codec_round_trips_mapped_texels_and_counts_clamps() {
        let opts = PackOptions::default();
        let texels = [[-2.0f32, 0.25, 3.0], [1.0, 0.5, 100.0]];
        let map = R11G11B10F.value_map(&texels, &opts).unwrap();
        assert_eq!(map.bias, [-2.0, 0.0, 0.0]);
        let mapped: Vec<[f32; 3]> = texels
            .iter()
            .map(|t| [0, 1, 2].map(|c| map.encode_value(t[c], c)))
            .collect();
        let (tex, clamps) = R11G11B10F.encode([2, 1, 1], &mapped, &opts, "t").unwrap();
        assert_eq!(clamps, Clamps::default());
        assert_eq!(tex.data.len(), 8);
        let back = R11G11B10F.decode(&tex).unwrap();
        // These values are all representable: exact.
        for (b, m) in back.iter().zip(&mapped) {
            assert_eq!(b, m);
        }
        let (_, clamps) = R11G11B10F
            .encode([1, 1, 1], &[[-1.0, 1e6, 0.0]], &opts, "t")
            .unwrap();
        assert_eq!((clamps.negatives, clamps.above_max), (1, 1));
        assert!(R11G11B10F
            .encode([1, 1, 1], &[[f32::NAN, 0.0, 0.0]], &opts, "t")
            .is_err());
    }
}
