//! Source engine ambient cubes (see `formats/source.md`): arrays of
//! `CompressedLightCube` (`public/bspfile.h`): 6 × `ColorRGBExp32` (r, g, b: u8,
//! exponent: i8; value = c·2^e/255), faces +X −X +Y −Y +Z −Z, each face storing
//! `E(axis)/π`; z-up right-handed (our [`Frame::Z_UP_RIGHT`]).
//!
//! Writing from SH3 is exact up to the 8-bit quantisation:
//! `C_axis = (1/π) Σ Â_l L_k Y_k(axis)` with the axis in the Source frame. Reading into
//! SH3 is a projection (lossy: the cube has no xy, yz, xz terms): the cube's function
//! `E(n)/π = Σ_i n_i² C(face_i(sign n_i))` is projected onto the SH exactly (closed-form
//! hemisphere moments) and divided by `Â_l/π`.

use super::{canonical_sh3, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{Convention, Frame, ProbeSet};
use crate::sh;
use std::f64::consts::PI;
use std::path::Path;

/// Bytes per cube.
pub const CUBE_BYTES: usize = 24;

/// Face axes in file order, in the Source frame.
pub const FACES: [[f64; 3]; 6] = [
    [1.0, 0.0, 0.0],
    [-1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 0.0, -1.0],
];

/// Decodes one `ColorRGBExp32`.
pub fn decode_rgbe(b: [u8; 4]) -> [f32; 3] {
    let e = b[3] as i8 as i32;
    let s = 2f64.powi(e) / 255.0;
    [b[0], b[1], b[2]].map(|c| (c as f64 * s) as f32)
}

/// Encodes a colour as `ColorRGBExp32` (negative components clamp to 0; the exponent
/// is the smallest with every channel ≤ 255).
pub fn encode_rgbe(v: [f32; 3]) -> [u8; 4] {
    let v = v.map(|c| {
        if c.is_finite() {
            (c as f64).max(0.0)
        } else {
            0.0
        }
    });
    let max = v[0].max(v[1]).max(v[2]);
    if max <= 0.0 {
        return [0, 0, 0, 0];
    }
    let mut e = max.log2().ceil().clamp(-128.0, 127.0) as i32;
    // Guard log2 rounding: 2^e must be ≥ max.
    if 2f64.powi(e) < max && e < 127 {
        e += 1;
    }
    let s = 255.0 / 2f64.powi(e);
    let c = v.map(|x| (x * s).round().clamp(0.0, 255.0) as u8);
    [c[0], c[1], c[2], e as i8 as u8]
}

/// Decodes an array of cubes: per cube, 6 faces of rgb `E/π`.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Vec<[[f32; 3]; 6]>> {
    if bytes.is_empty() || !bytes.len().is_multiple_of(CUBE_BYTES) {
        return Err(Error::input(
            path,
            format!("byte {}", bytes.len()),
            format!("a non-empty multiple of {CUBE_BYTES} bytes (6 ColorRGBExp32 per cube)"),
            format!("{} bytes", bytes.len()),
        ));
    }
    Ok(bytes
        .chunks_exact(CUBE_BYTES)
        .map(|c| {
            std::array::from_fn(|f| {
                decode_rgbe([c[4 * f], c[4 * f + 1], c[4 * f + 2], c[4 * f + 3]])
            })
        })
        .collect())
}

/// `∫ g_face(n) Y_k(n) dω` for `g_face(n) = n_a² [sign·n_a > 0]` (face axis a, sign),
/// k < 9, exactly: hemisphere moments of the polynomial `Y_k = K_k P_k`.
fn face_moments(face: usize) -> [f64; 9] {
    let axis = face / 2;
    let sign = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    let k = crate::probe::polynomial_constants();
    // Moments over the hemisphere {sign·n_a > 0} of n_a²·P_k, from
    // ∫_hemi n_a² = 2π/3, ∫_hemi n_a³ = π/2 (signed), ∫_hemi n_a⁴ = 2π/5,
    // ∫_hemi n_a² n_b² = 2π/15 (b ≠ a); odd powers of the other axes vanish.
    let m2 = 2.0 * PI / 3.0;
    let m3 = sign * PI / 2.0;
    let m4 = 2.0 * PI / 5.0;
    let m22 = 2.0 * PI / 15.0;
    // P = (1, y, z, x, xy, yz, 3z²−1, xz, x²−y²); index of each axis in P's band 1.
    let lin = [3usize, 1, 2]; // x, y, z
    let mut out = [0.0; 9];
    out[0] = m2;
    out[lin[axis]] = m3;
    // 3z² − 1: ∫ n_a² (3 n_z² − 1).
    out[6] = 3.0 * if axis == 2 { m4 } else { m22 } - m2;
    // x² − y².
    out[8] = match axis {
        0 => m4 - m22,
        1 => m22 - m4,
        _ => 0.0,
    };
    for (o, kk) in out.iter_mut().zip(k) {
        *o *= kk;
    }
    out
}

/// Source's convention for the SH that the cube is projected from / evaluated with.
pub const fn frame() -> Frame {
    Frame::Z_UP_RIGHT
}

/// Projects cubes (faces of rgb `E/π`) onto canonical SH3 radiance.
pub fn cubes_to_sh3(cubes: &[[[f32; 3]; 6]]) -> Result<ProbeSet> {
    let mut stored = Vec::with_capacity(cubes.len() * 27);
    let moments: Vec<[f64; 9]> = (0..6).map(face_moments).collect();
    for cube in cubes {
        let mut v = [0f64; 27];
        for (f, m) in moments.iter().enumerate() {
            for k in 0..9 {
                for ch in 0..3 {
                    v[3 * k + ch] += cube[f][ch] as f64 * m[k];
                }
            }
        }
        // v = projection of E/π: radiance L = π v / Â (in the Source frame).
        for k in 0..9 {
            let a = sh::irradiance_factor(sh::band_of(k).0);
            for ch in 0..3 {
                stored.push((PI * v[3 * k + ch] / a) as f32);
            }
        }
    }
    let conv = Convention {
        frame: frame(),
        ..Convention::canonical()
    };
    ProbeSet::new("sh3", conv, stored, 27, None)?.to_canonical_sh()
}

/// Reads an array of `CompressedLightCube` into canonical SH3 (a projection).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let cubes = parse(path, bytes)?;
    let set = cubes_to_sh3(&cubes).map_err(|e| super::relocate(e, path))?;
    let _ = opts;
    Ok(Loaded {
        data: ProbeData::Set(set),
        // The stored basis is the ambient cube, which a Convention cannot name: this
        // records what the faces hold (E/π, Source frame).
        source: Convention {
            signal: crate::probe::Signal::Irradiance,
            scale: 1.0 / PI,
            frame: frame(),
            ..Convention::canonical()
        },
        replaced_non_finite: 0,
    })
}

/// Exact ambient cube faces (rgb `E(axis)/π`, Source frame) of canonical SH3 `set`.
pub fn sh3_to_cubes(path: &Path, set: &ProbeSet) -> Result<Vec<[[f32; 3]; 6]>> {
    let conv = Convention {
        frame: frame(),
        ..Convention::canonical()
    };
    let s = canonical_sh3(path, set)?.from_canonical_sh(&conv)?;
    let mut y = [[0f64; 9]; 6];
    for (f, axis) in FACES.iter().enumerate() {
        sh::eval(3, *axis, &mut y[f]);
    }
    Ok(s.coeffs
        .chunks_exact(27)
        .map(|l| {
            std::array::from_fn(|f| {
                std::array::from_fn(|ch| {
                    let e: f64 = (0..9)
                        .map(|k| {
                            sh::irradiance_factor(sh::band_of(k).0) * l[3 * k + ch] as f64 * y[f][k]
                        })
                        .sum();
                    (e / PI) as f32
                })
            })
        })
        .collect())
}

/// The bytes of the cubes of canonical SH3 `set`.
pub fn encode(path: &Path, set: &ProbeSet) -> Result<Vec<u8>> {
    let cubes = sh3_to_cubes(path, set)?;
    let mut b = Vec::with_capacity(cubes.len() * CUBE_BYTES);
    for c in &cubes {
        for face in c {
            b.extend_from_slice(&encode_rgbe(*face));
        }
    }
    Ok(b)
}

/// Writes the cubes atomically.
pub fn write(path: &Path, set: &ProbeSet) -> Result<()> {
    let b = encode(path, set)?;
    crate::fsio::write_atomic(path, &b)
}
