//! BC1 (DXT1) for targets that only take LDR textures, through `texpresso`.
//!
//! BC1 stores unsigned normalised RGB in [0, 1] with 5:6:5 endpoints, so HDR or
//! signed data (SH coefficients, irradiance) first goes through a per-channel
//! [`RangeMap`]:
//!
//! ```text
//! mapped  m = (x − bias[c]) / scale[c]          ∈ [0, 1]
//! stored  s = m        (Transfer::Linear)
//!         s = √m       (Transfer::Sqrt; for signed data after biasing)
//! decoded x' = T⁻¹(s) · scale[c] + bias[c],   T⁻¹(s) = s or s²
//! ```
//!
//! where `s` is what the GPU returns when sampling the BC1 texture (the unorm value,
//! `u8 / 255` for the decoded 8-bit texel) and `c` is the channel (R, G, B). A
//! shader reconstructs with `x = (sqrt ? s*s : s) * scale + bias`. [`RangeMap::fit`]
//! chooses `bias = 0, scale = max` for non-negative channels (zero stays exactly
//! zero) and `bias = min, scale = max − min` when a channel has negative values.
//!
//! Pipeline: map to [0, 1] → quantise to 8 bits (`round(255 s)`) → texpresso BC1
//! with uniform channel weights (these are data, not perceived colours) → decode
//! with `bcdec_rs` (an independent decoder; D3D rules, the 3-colour mode's index 3
//! is black) → map back. Surfaces are compressed block row by block row in parallel
//! (rayon); every block is independent, so the bytes do not depend on the thread
//! count. Volumes and arrays: slices of `width × height` one after another, each
//! compressed independently (BC blocks are 4×4×1).
//!
//! Units: input and decoded values are in the caller's units; [`Bc1Error`] gives
//! RMSE and max abs in those units and PSNR (dB) in the 8-bit stored domain.
//! Non-finite input is an error, never silently passed on.

use crate::codec::map::non_finite;
pub use crate::codec::map::{RangeMap, Transfer};
use crate::error::{Error, Result};
use rayon::prelude::*;

/// Bytes per BC1 block.
pub const BC1_BLOCK_BYTES: usize = 8;

/// texpresso fitting algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Bc1Profile {
    /// `Algorithm::RangeFit`: endpoints along the principal axis, fast.
    RangeFit,
    /// `Algorithm::ClusterFit`: searches index clusterings, slow, better.
    ClusterFit,
}

impl Bc1Profile {
    /// Both profiles.
    pub const ALL: [Bc1Profile; 2] = [Bc1Profile::RangeFit, Bc1Profile::ClusterFit];

    /// Stable name: `range-fit`, `cluster-fit`.
    pub fn name(self) -> &'static str {
        match self {
            Bc1Profile::RangeFit => "range-fit",
            Bc1Profile::ClusterFit => "cluster-fit",
        }
    }

    /// Inverse of [`Bc1Profile::name`].
    pub fn from_name(name: &str) -> Result<Bc1Profile> {
        Bc1Profile::ALL
            .into_iter()
            .find(|p| p.name() == name)
            .ok_or_else(|| Error::UnknownName {
                kind: "BC1 profile",
                name: name.into(),
                known: "range-fit, cluster-fit".into(),
            })
    }

    fn params(self) -> texpresso::Params {
        texpresso::Params {
            algorithm: match self {
                Bc1Profile::RangeFit => texpresso::Algorithm::RangeFit,
                Bc1Profile::ClusterFit => texpresso::Algorithm::ClusterFit,
            },
            weights: texpresso::COLOUR_WEIGHTS_UNIFORM,
            weigh_colour_by_alpha: false,
        }
    }
}

/// Error of a BC1 round trip.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Bc1Error {
    /// RMSE over all texels and the three channels, in the data's units (includes
    /// the 8-bit quantisation and the BC1 error).
    pub rmse: f64,
    /// RMSE per channel (R, G, B), in the data's units.
    pub rmse_per_channel: [f64; 3],
    /// Largest absolute error, in the data's units.
    pub max_abs: f64,
    /// RGB PSNR in dB of the decoded 8-bit texels against the 8-bit input the
    /// encoder saw: `10 log10(255² / MSE)`, MSE over all channels; `inf` when exact.
    pub psnr_db: f64,
}

fn slices_of(width: u32, height: u32, texels: usize, what: &str) -> Result<usize> {
    let per = (width as usize).checked_mul(height as usize).unwrap_or(0);
    if width == 0 || height == 0 || per == 0 || texels == 0 || !texels.is_multiple_of(per) {
        return Err(Error::input(
            what,
            "",
            format!("a non-zero multiple of {width}×{height} texels"),
            format!("{texels} texels"),
        ));
    }
    Ok(texels / per)
}

/// Bytes of `slices` BC1 surfaces of `width × height`.
pub fn bc1_bytes(width: u32, height: u32, slices: usize) -> usize {
    (width as usize).div_ceil(4) * (height as usize).div_ceil(4) * BC1_BLOCK_BYTES * slices
}

/// `round(255 v)` (ties up) for `v` in [0, 1], computed exactly in f64 (255 v is
/// exact there); truncation after +0.5 avoids a libm `round` call per channel.
fn quantise(v: f32) -> u8 {
    (f64::from(v) * 255.0 + 0.5) as u8
}

/// Checks `rgb` is finite and in [0, 1] and quantises to 8 bits.
fn to_u8(rgb: &[[f32; 3]]) -> Result<Vec<[u8; 3]>> {
    rgb.iter()
        .enumerate()
        .map(|(i, px)| {
            let mut q = [0u8; 3];
            for c in 0..3 {
                let v = px[c];
                if !v.is_finite() {
                    return Err(non_finite("<bc1 input>", i, c, v));
                }
                if !(0.0..=1.0).contains(&v) {
                    return Err(Error::input(
                        "<bc1 input>",
                        format!("texel {i}, channel {c}"),
                        "a value in [0, 1] (map HDR or signed data with RangeMap)",
                        format!("{v}"),
                    ));
                }
                q[c] = quantise(v);
            }
            Ok(q)
        })
        .collect()
}

/// 8-bit value of a 5-bit (`bits = 5`) or 6-bit endpoint channel `k`: the nearest
/// 8-bit value to the exact UNORM `k / (2^bits − 1)`, as `bcdec_rs` decodes it.
fn expand(k: u8, bits: u32) -> u8 {
    let max = (1u32 << bits) - 1;
    ((u32::from(k) * 255 * 2 + max) / (2 * max)) as u8
}

/// The 5:6:5 word of a block whose valid texels are all one colour exactly
/// representable in 5:6:5 (each 8-bit channel is [`expand`] of some endpoint value).
fn exact_565(rgba: &[[u8; 4]; 16], mask: u32) -> Option<u16> {
    let first = (0..16).find(|i| mask & (1 << i) != 0)?;
    let p = rgba[first];
    if (0..16).any(|i| mask & (1 << i) != 0 && rgba[i][..3] != p[..3]) {
        return None;
    }
    let nearest = |v: u8, bits: u32| -> Option<u8> {
        let max = (1u32 << bits) - 1;
        let k = ((u32::from(v) * max * 2 + 255) / 510) as u8;
        (expand(k, bits) == v).then_some(k)
    };
    let (r5, g6, b5) = (nearest(p[0], 5)?, nearest(p[1], 6)?, nearest(p[2], 5)?);
    Some(u16::from(r5) << 11 | u16::from(g6) << 5 | u16::from(b5))
}

/// Compresses 8-bit RGB `slices` (each `width × height`, rows top to bottom) to
/// BC1 blocks, parallel over block rows.
fn encode_u8(width: u32, height: u32, px: &[[u8; 3]], profile: Bc1Profile) -> Vec<u8> {
    let (w, h) = (width as usize, height as usize);
    let bx = w.div_ceil(4);
    let by = h.div_ceil(4);
    let slices = px.len() / (w * h);
    let row_bytes = bx * BC1_BLOCK_BYTES;
    let mut out = vec![0u8; bc1_bytes(width, height, slices)];
    let params = profile.params();
    out.par_chunks_mut(row_bytes)
        .enumerate()
        .for_each(|(row_index, row)| {
            let slice = row_index / by;
            let y0 = (row_index % by) * 4;
            let base = slice * w * h;
            for (x, block) in row.chunks_mut(BC1_BLOCK_BYTES).enumerate() {
                let mut rgba = [[0u8; 4]; 16];
                let mut mask = 0u32;
                for py in 0..4 {
                    for pxi in 0..4 {
                        let (sx, sy) = (4 * x + pxi, y0 + py);
                        if sx < w && sy < h {
                            let p = px[base + sy * w + sx];
                            rgba[4 * py + pxi] = [p[0], p[1], p[2], 255];
                            mask |= 1 << (4 * py + pxi);
                        }
                    }
                }
                if let Some(c) = exact_565(&rgba, mask) {
                    // One colour that 5:6:5 holds exactly: both endpoints on it and
                    // every index 0 decode exactly under any decoder's rounding
                    // (texpresso's single-colour tables may pick an interpolant that
                    // is exact only under its own truncating decoder).
                    block[..2].copy_from_slice(&c.to_le_bytes());
                    block[2..4].copy_from_slice(&c.to_le_bytes());
                    block[4..].fill(0);
                } else {
                    texpresso::Format::Bc1.compress_block_masked(rgba, mask, params, block);
                }
            }
        });
    out
}

/// Compresses RGB values already in [0, 1] to BC1: `rgb` holds one or more
/// `width × height` slices one after another (rows top to bottom), each compressed
/// independently; the output is the blocks of each slice in [`Texture`] layout.
/// Values are quantised to 8 bits (`round(255 v)`) first. Errors: a length that is
/// not a multiple of `width × height`, a non-finite value, a value outside [0, 1].
///
/// [`Texture`]: crate::texture::Texture
pub fn encode_bc1_surface(
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    profile: Bc1Profile,
) -> Result<Vec<u8>> {
    slices_of(width, height, rgb.len(), "<bc1 input>")?;
    let q = to_u8(rgb)?;
    Ok(encode_u8(width, height, &q, profile))
}

/// Decodes BC1 blocks of one or more `width × height` slices to 8-bit RGB.
fn decode_u8(width: u32, height: u32, blocks: &[u8]) -> Result<Vec<[u8; 3]>> {
    let (w, h) = (width as usize, height as usize);
    let per_slice = bc1_bytes(width, height, 1);
    if w == 0 || h == 0 || blocks.is_empty() || !blocks.len().is_multiple_of(per_slice) {
        return Err(Error::input(
            "<bc1 blocks>",
            "",
            format!("a non-zero multiple of {per_slice} bytes ({width}×{height} BC1)"),
            format!("{} bytes", blocks.len()),
        ));
    }
    let slices = blocks.len() / per_slice;
    let bx = w.div_ceil(4);
    let mut out = vec![[0u8; 3]; slices * w * h];
    for (s, slice_blocks) in blocks.chunks_exact(per_slice).enumerate() {
        for (i, block) in slice_blocks.chunks_exact(BC1_BLOCK_BYTES).enumerate() {
            let mut texels = [0u8; 64];
            bcdec_rs::bc1(block, &mut texels, 16);
            let (x0, y0) = ((i % bx) * 4, (i / bx) * 4);
            for py in 0..4 {
                for pxi in 0..4 {
                    let (sx, sy) = (x0 + pxi, y0 + py);
                    if sx < w && sy < h {
                        let t = &texels[16 * py + 4 * pxi..][..3];
                        out[s * w * h + sy * w + sx] = [t[0], t[1], t[2]];
                    }
                }
            }
        }
    }
    Ok(out)
}

/// Decodes BC1 blocks (one or more `width × height` slices) to RGB in [0, 1]
/// (`u8 / 255`, as a GPU samples BC1_UNORM).
pub fn decode_bc1_surface(width: u32, height: u32, blocks: &[u8]) -> Result<Vec<[f32; 3]>> {
    Ok(decode_u8(width, height, blocks)?
        .into_iter()
        .map(|p| p.map(|v| f32::from(v) / 255.0))
        .collect())
}

/// Maps `rgb` (any finite values, one or more `width × height` slices) with a
/// [`RangeMap`] fitted to it, compresses to BC1, decodes and reports the error.
/// Returns the blocks, the map (to record in the manifest) and the error.
pub fn encode_bc1_mapped(
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    transfer: Transfer,
    profile: Bc1Profile,
) -> Result<(Vec<u8>, RangeMap, Bc1Error)> {
    slices_of(width, height, rgb.len(), "<bc1 input>")?;
    let map = RangeMap::fit(rgb, transfer)?;
    let stored = map.encode(rgb);
    let q = to_u8(&stored)?;
    let blocks = encode_u8(width, height, &q, profile);
    let decoded_q = decode_u8(width, height, &blocks)?;
    let mut sq = [0f64; 3];
    let mut max_abs = 0f64;
    let mut sq8 = 0f64;
    for ((x, d), qi) in rgb.iter().zip(&decoded_q).zip(&q) {
        for c in 0..3 {
            let back = map.decode_value(f32::from(d[c]) / 255.0, c);
            let e = f64::from(back) - f64::from(x[c]);
            sq[c] += e * e;
            max_abs = max_abs.max(e.abs());
            let e8 = f64::from(d[c]) - f64::from(qi[c]);
            sq8 += e8 * e8;
        }
    }
    let n = rgb.len() as f64;
    let rmse_per_channel = sq.map(|s| (s / n).sqrt());
    let mse8 = sq8 / (3.0 * n);
    let err = Bc1Error {
        rmse: (sq.iter().sum::<f64>() / (3.0 * n)).sqrt(),
        rmse_per_channel,
        max_abs,
        psnr_db: psnr_8bit(mse8),
    };
    Ok((blocks, map, err))
}

/// Compresses already-mapped values (every one in [0, 1], e.g. from
/// [`RangeMap::encode`]) of one or more `width × height` slices to BC1 blocks, slice
/// after slice. Each 4×4 block is encoded on its own.
pub fn encode_bc1_stored(
    width: u32,
    height: u32,
    stored: &[[f32; 3]],
    profile: Bc1Profile,
) -> Result<Vec<u8>> {
    slices_of(width, height, stored.len(), "<bc1 input>")?;
    let q = to_u8(stored)?;
    Ok(encode_u8(width, height, &q, profile))
}

/// `10 log10(255² / mse)`; `inf` for `mse == 0`.
pub fn psnr_8bit(mse: f64) -> f64 {
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// Decodes BC1 blocks made by [`encode_bc1_mapped`] back to the data's units.
pub fn decode_bc1_mapped(
    width: u32,
    height: u32,
    blocks: &[u8],
    map: &RangeMap,
) -> Result<Vec<[f32; 3]>> {
    Ok(map.decode(&decode_bc1_surface(width, height, blocks)?))
}

/// [`encode_bc1_mapped`] packaged as a [`Texture`] of format
/// [`TextureFormat::Bc1Unorm`]: `rgb` holds `shape.slices()` slices of
/// `width × height` texels.
///
/// [`Texture`]: crate::texture::Texture
/// [`TextureFormat::Bc1Unorm`]: crate::texture::TextureFormat::Bc1Unorm
pub fn encode_bc1_texture(
    width: u32,
    height: u32,
    shape: crate::texture::TextureShape,
    rgb: &[[f32; 3]],
    transfer: Transfer,
    profile: Bc1Profile,
) -> Result<(crate::texture::Texture, RangeMap, Bc1Error)> {
    let expected = (width as usize)
        .checked_mul(height as usize)
        .and_then(|n| n.checked_mul(shape.slices() as usize));
    if expected != Some(rgb.len()) {
        return Err(Error::input(
            "<bc1 input>",
            "",
            format!("{width}×{height}×{} texels", shape.slices()),
            format!("{} texels", rgb.len()),
        ));
    }
    let (blocks, map, err) = encode_bc1_mapped(width, height, rgb, transfer, profile)?;
    let tex = crate::texture::Texture::new(
        crate::texture::TextureFormat::Bc1Unorm,
        width,
        height,
        shape,
        blocks,
    )?;
    Ok((tex, map, err))
}
