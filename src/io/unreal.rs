//! Unreal volumetric lightmap voxels (see `formats/unreal.md`): per voxel an
//! `AmbientVector` in R11G11B10F (`V0` per rgb) and 6 RGBA8 layers (R 1–4, R 5–8,
//! G 1–4, G 5–8, B 1–4, B 5–8) with `enc = 0.5 + 0.5·V_k/(V0·d_k)`; radiance on the CS
//! real SH; left-handed z-up ([`Frame::Z_UP_LEFT`]).
//!
//! File layout here (there is no standard file; this is one voxel per 28-byte record as
//! sampled from the brick textures): `u32` LE R11G11B10F, then the 6 layers' 4 bytes.
//! Newer engine versions swap R and B in the layers: `swap_rb`.

use super::{canonical_sh3, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{BasisScale, Convention, Frame, ProbeSet, Signal};
use std::path::Path;

/// Bytes per voxel record.
pub const VOXEL_BYTES: usize = 28;

/// Unreal's convention: radiance, CS, left-handed z-up.
pub const fn convention() -> Convention {
    Convention {
        signal: Signal::Radiance,
        scale: 1.0,
        cs_phase: true,
        frame: Frame::Z_UP_LEFT,
        basis: BasisScale::Orthonormal,
    }
}

/// `d_k` for k = 1..8: `|K_k| (band-2 m = 0 and m = 2 with their polynomial factors 4
/// and 2) / K_0`, from the spec.
pub fn d() -> [f64; 8] {
    let k0 = 0.282095;
    [
        0.488603,
        0.488603,
        0.488603,
        1.092548,
        1.092548,
        4.0 * 0.315392,
        1.092548,
        2.0 * 0.546274,
    ]
    .map(|v| v / k0)
}

fn decode_uf(bits: u32, mant_bits: u32) -> f32 {
    let m = bits & ((1 << mant_bits) - 1);
    let e = (bits >> mant_bits) & 31;
    let mf = m as f64 / (1u32 << mant_bits) as f64;
    let v = match e {
        0 => mf * 2f64.powi(-14),
        31 => {
            if m == 0 {
                f64::INFINITY
            } else {
                f64::NAN
            }
        }
        e => (1.0 + mf) * 2f64.powi(e as i32 - 15),
    };
    v as f32
}

fn encode_uf(v: f32, mant_bits: u32) -> u32 {
    let v = v as f64;
    if v.is_nan() || v <= 0.0 {
        return 0;
    }
    let scale = (1u32 << mant_bits) as f64;
    let max = (2.0 - 1.0 / scale) * 2f64.powi(15);
    if v >= max {
        return (30 << mant_bits) | ((1 << mant_bits) - 1);
    }
    let mut e = v.log2().floor() as i32;
    if e < -14 {
        let m = (v / 2f64.powi(-14) * scale).round() as u32;
        // Rounding up a denormal can reach the smallest normal (m == scale).
        return if m >= scale as u32 { 1 << mant_bits } else { m };
    }
    let mut m = ((v / 2f64.powi(e) - 1.0) * scale).round() as u32;
    if m >= scale as u32 {
        m = 0;
        e += 1;
    }
    (((e + 15) as u32) << mant_bits) | m
}

/// Decodes a packed R11G11B10F (`R` bits 0–10, `G` 11–21, `B` 22–31).
pub fn decode_r11g11b10(p: u32) -> [f32; 3] {
    [
        decode_uf(p & 0x7ff, 6),
        decode_uf((p >> 11) & 0x7ff, 6),
        decode_uf(p >> 22, 5),
    ]
}

/// Encodes R11G11B10F (round to nearest; negatives and NaN → 0; clamps to the maximum).
pub fn encode_r11g11b10(v: [f32; 3]) -> u32 {
    encode_uf(v[0], 6) | (encode_uf(v[1], 6) << 11) | (encode_uf(v[2], 5) << 22)
}

/// Decodes voxel records into SH3 coefficients in Unreal's convention (interleaved rgb).
pub fn decode(path: &Path, bytes: &[u8], swap_rb: bool) -> Result<Vec<f32>> {
    if bytes.is_empty() || !bytes.len().is_multiple_of(VOXEL_BYTES) {
        return Err(Error::input(
            path,
            format!("byte {}", bytes.len()),
            format!("a non-empty multiple of {VOXEL_BYTES} bytes (one voxel record each)"),
            format!("{} bytes", bytes.len()),
        ));
    }
    let dk = d();
    let mut out = Vec::with_capacity(bytes.len() / VOXEL_BYTES * 27);
    for rec in bytes.chunks_exact(VOXEL_BYTES) {
        let v0 = decode_r11g11b10(u32::from_le_bytes([rec[0], rec[1], rec[2], rec[3]]));
        let mut v = [0f32; 27];
        for ch in 0..3 {
            v[ch] = v0[ch];
            let layer_ch = if swap_rb { 2 - ch } else { ch };
            for k in 1..9 {
                let layer = 2 * layer_ch + (k - 1) / 4;
                let enc = rec[4 + 4 * layer + (k - 1) % 4] as f64 / 255.0;
                v[3 * k + ch] = ((2.0 * enc - 1.0) * v0[ch] as f64 * dk[k - 1]) as f32;
            }
        }
        out.extend_from_slice(&v);
    }
    Ok(out)
}

/// Reads voxel records into canonical SH3 (R/G/B layers in the classic order).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let stored = decode(path, bytes, false)?;
    let (set, replaced) =
        ProbeSet::new_checked("sh3", convention(), stored, 27, None, path, opts.non_finite)?;
    Ok(Loaded {
        data: ProbeData::Set(set.to_canonical_sh()?),
        source: convention(),
        replaced_non_finite: replaced,
    })
}

/// Voxel records of canonical SH3 `set` (8-bit quantised; ratios beyond ±1 clamp).
pub fn encode(path: &Path, set: &ProbeSet, swap_rb: bool) -> Result<Vec<u8>> {
    let u = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    let dk = d();
    let mut b = Vec::with_capacity(u.probe_count() * VOXEL_BYTES);
    for p in u.coeffs.chunks_exact(27) {
        let packed = encode_r11g11b10([p[0], p[1], p[2]]);
        // Decode V0 as stored so the ratios use the value the reader will see.
        let v0 = decode_r11g11b10(packed);
        b.extend_from_slice(&packed.to_le_bytes());
        let mut layers = [0u8; 24];
        for ch in 0..3 {
            let layer_ch = if swap_rb { 2 - ch } else { ch };
            for k in 1..9 {
                let ratio = if v0[ch] > 0.0 {
                    p[3 * k + ch] as f64 / (v0[ch] as f64 * dk[k - 1])
                } else {
                    0.0
                };
                let enc = (0.5 + 0.5 * ratio).clamp(0.0, 1.0);
                let layer = 2 * layer_ch + (k - 1) / 4;
                layers[4 * layer + (k - 1) % 4] = (enc * 255.0).round() as u8;
            }
        }
        b.extend_from_slice(&layers);
    }
    Ok(b)
}

/// Writes voxel records atomically (classic R/G/B layer order).
pub fn write(path: &Path, set: &ProbeSet) -> Result<()> {
    let b = encode(path, set, false)?;
    crate::fsio::write_atomic(path, &b)
}
