//! The probe layouts two engines ship, emulated bit for bit on the CPU so `report` can
//! measure them next to ours on the same volume (`formats/pack-layouts.md`, "Engine
//! peers"). Each peer stores SH of one order per probe in the engine's textures; a
//! round trip quantises exactly as the engine's encoder and decodes as its shader does
//! at a probe (texel centre), giving our SH coefficients back.
//!
//! - **Unity Adaptive Probe Volumes** (`unity-apv-l1`, 16 B/probe; `unity-apv-l2`,
//!   32 B/probe). Sources: Unity-Technologies/Graphics,
//!   `Packages/com.unity.render-pipelines.core/Runtime/Lighting/ProbeVolume/DecodeSH.hlsl`
//!   (`EncodeSH`, `DecodeSH`, `EncodeSH_L2`, `DecodeSH_L2`) and `ProbeVolume.hlsl`
//!   (`SampleAPV`). Textures: `L0_L1Rx` RGBA16F = (L0.rgb, L1_R.x), `L1G_L1Ry` and
//!   `L1B_L1Rz` RGBA8 UNORM = (L1_G.xyz, L1_R.y), (L1_B.xyz, L1_R.z); L2 adds four
//!   RGBA8 (`L2_0..2` = L2 of R, G, B; `L2_3` = the x²−y² terms). L0 is the SH's mean
//!   (`c00·Y00`), L1 the linear polynomial `0.488603·(c11, c1−1, c10)` normalised as
//!   `l1 / (4·l0) + 0.5`; L2 the quadratic polynomial `(1.092548 c2−2, 1.092548 c2−1,
//!   0.315392 c20, 1.092548 c21)` and `0.546274 c22`, normalised as
//!   `l2 / (3.5777088·l0) + 0.5`.
//! - **Unreal volumetric lightmaps** (`unreal-vlm`, 28 B/probe). Sources: Unreal Engine
//!   4.19 (mirror Kryptexas/UE4-GameWorks-4.19.2)
//!   `Engine/Source/Programs/UnrealLightmass/Private/Lighting/AdaptiveVolumetricLightmap.cpp`
//!   (`FIrradianceBrickData::SetFromVolumeLightingSample`) and
//!   `Engine/Shaders/Private/VolumetricLightmapShared.ush` (`GetVolumetricLightmapSH3`).
//!   Ambient `c00` in R11G11B10F; per colour channel two RGBA8 UNORM textures holding
//!   `c1..c8 · s_i / max(c00, 1e−4) · 0.5 + 0.5`, rounded as `QuantizeRound`
//!   (`⌊255x + ½⌋`, clamped), with `s_i` = 0.282095 over the basis constant (×4 for
//!   c20, ×2 for c22); the shader multiplies by the decoded ambient.
//!
//! UNORM8 writes round to nearest (ties to even, as GPUs convert float to UNORM);
//! RGBA16F rounds to nearest even; R11G11B10F uses our codec (round to nearest even).
//! Values outside [0, 1] saturate in UNORM8, as the hardware does.
//! The sign convention of the SH basis does not matter here: every normalisation is
//! symmetric about 0.5.

use super::r11g11b10f;
use crate::encoding::Encoding;
use crate::error::{Error, Result};

/// An engine's probe layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Peer {
    /// Unity APV, L1 (SH2): 16 bytes per probe.
    UnityApvL1,
    /// Unity APV, L2 (SH3): 32 bytes per probe.
    UnityApvL2,
    /// Unreal volumetric lightmap (SH3): 28 bytes per probe.
    UnrealVlm,
}

const Y00: f32 = 0.282_095;
const K1: f32 = 0.488_603;
const K2: f32 = 1.092_548;
const K20: f32 = 0.315_392;
const K22: f32 = 0.546_274;
/// `APV_L1_ENCODING_SCALE` (DecodeSH.hlsl).
const APV_L1: f32 = 2.0;
/// `APV_L2_ENCODING_SCALE` (DecodeSH.hlsl).
const APV_L2: f32 = 3.577_708_8;

impl Peer {
    /// Every peer.
    pub const ALL: [Peer; 3] = [Peer::UnityApvL1, Peer::UnityApvL2, Peer::UnrealVlm];

    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            Peer::UnityApvL1 => "unity-apv-l1",
            Peer::UnityApvL2 => "unity-apv-l2",
            Peer::UnrealVlm => "unreal-vlm",
        }
    }

    /// The names, comma separated.
    pub fn names() -> String {
        crate::error::join_names(Peer::ALL.map(Peer::name))
    }

    /// By name.
    pub fn from_name(s: &str) -> Result<Peer> {
        Peer::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| Error::UnknownName {
                kind: "engine peer layout",
                name: s.into(),
                known: Peer::names(),
            })
    }

    /// The SH order it stores: 2 (`sh2`) or 3 (`sh3`).
    pub fn sh_order(self) -> usize {
        match self {
            Peer::UnityApvL1 => 2,
            Peer::UnityApvL2 | Peer::UnrealVlm => 3,
        }
    }

    /// Whether it stores `enc` (plain RGB SH of its order).
    pub fn applies_to(self, enc: &Encoding) -> bool {
        enc.name() == format!("sh{}", self.sh_order())
    }

    /// Bytes per probe in GPU memory.
    pub fn bytes_per_probe(self) -> f64 {
        match self {
            Peer::UnityApvL1 => 16.0,
            Peer::UnityApvL2 => 32.0,
            Peer::UnrealVlm => 28.0,
        }
    }

    /// Textures a lookup samples.
    pub fn textures(self) -> usize {
        match self {
            Peer::UnityApvL1 => 3,
            Peer::UnityApvL2 => 7,
            Peer::UnrealVlm => 7,
        }
    }

    /// Stores `coeffs` (probe-major, in `enc`'s layout, which must be the peer's SH
    /// order) as the engine does and decodes them as its shader does at the probes:
    /// the coefficients the engine's lookup sees, in the same layout.
    pub fn round_trip(self, enc: &Encoding, coeffs: &[f32]) -> Result<Vec<f32>> {
        if !self.applies_to(enc) {
            return Err(Error::Unsupported(format!(
                "{} stores sh{}, not {}",
                self.name(),
                self.sh_order(),
                enc.name()
            )));
        }
        let cpp = enc.coeffs_per_probe();
        let n = self.sh_order() * self.sh_order();
        let mut out = coeffs.to_vec();
        for (p, probe) in out.chunks_exact_mut(cpp).enumerate() {
            // sh[c][k]: coefficient k of colour channel c.
            let mut sh = [[0f32; 9]; 3];
            for (c, row) in sh.iter_mut().enumerate() {
                for (k, v) in row.iter_mut().enumerate().take(n) {
                    *v = coeffs[p * cpp + enc.offset(c, k)];
                }
            }
            let back = match self {
                Peer::UnityApvL1 => apv(sh, false),
                Peer::UnityApvL2 => apv(sh, true),
                Peer::UnrealVlm => vlm(sh),
            };
            for (c, row) in back.iter().enumerate() {
                for (k, v) in row.iter().enumerate().take(n) {
                    probe[enc.offset(c, k)] = *v;
                }
            }
        }
        Ok(out)
    }
}

/// A float written to an RGBA8 UNORM texel and read back: saturate, ×255, round to
/// nearest even, /255.
pub fn unorm8(x: f32) -> f32 {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    (x * 255.0).round_ties_even() / 255.0
}

/// A float written to an RGBA16F texel and read back.
fn f16(x: f32) -> f32 {
    half::f16::from_f32(x).to_f32()
}

/// Unreal's `FLinearColor::QuantizeRound` of one channel, read back by the shader.
fn quantize_round(x: f32) -> f32 {
    ((x * 255.0 + 0.5).floor().clamp(0.0, 255.0)) / 255.0
}

/// APV's `EncodeSH` (float path) of one channel's linear term.
fn apv_encode_l1(l0: f32, l1: f32) -> f32 {
    if l0 == 0.0 {
        0.5
    } else {
        l1 / l0 / (2.0 * APV_L1) + 0.5
    }
}

/// Unity APV: SH2 or SH3 per colour channel (`sh[c][k]`, our basis) through the
/// textures and `DecodeSH` / `DecodeSH_L2`.
fn apv(sh: [[f32; 9]; 3], l2: bool) -> [[f32; 9]; 3] {
    let mut out = [[0f32; 9]; 3];
    // L0: the mean, the same in L1 and L2 mode (EncodeSH_L2 adds the c20 term that
    // the polynomial form moves out of L0 back in).
    let l0 = sh.map(|c| c[0] * Y00);
    let l0h = l0.map(f16);
    for c in 0..3 {
        // The polynomial L1 terms in x, y, z order: c11, c1−1, c10.
        let v = [sh[c][3] * K1, sh[c][1] * K1, sh[c][2] * K1];
        let e = v.map(|x| apv_encode_l1(l0[c], x));
        // L1_R.x sits in the alpha of the RGBA16F texture; the rest in RGBA8.
        let stored: [f32; 3] = std::array::from_fn(|i| {
            if c == 0 && i == 0 {
                f16(e[i])
            } else {
                unorm8(e[i])
            }
        });
        let d = stored.map(|s| (s - 0.5) * (2.0 * APV_L1 * l0h[c]));
        out[c][0] = l0h[c] / Y00;
        out[c][3] = d[0] / K1;
        out[c][1] = d[1] / K1;
        out[c][2] = d[2] / K1;
        if l2 {
            let rcp = if l0[c] == 0.0 { 0.0 } else { 1.0 / l0[c] };
            let q = [
                sh[c][4] * K2,
                sh[c][5] * K2,
                sh[c][6] * K20,
                sh[c][7] * K2,
                sh[c][8] * K22,
            ];
            let s = q.map(|x| unorm8(0.5 + x * (1.0 / APV_L2) * rcp));
            let dq = s.map(|x| (x - 0.5) * (APV_L2 * l0h[c]));
            out[c][4] = dq[0] / K2;
            out[c][5] = dq[1] / K2;
            out[c][6] = dq[2] / K20;
            out[c][7] = dq[3] / K2;
            out[c][8] = dq[4] / K22;
        }
    }
    out
}

/// Unreal VLM: SH3 per colour channel through the ambient R11G11B10F texture, the six
/// RGBA8 textures and `GetVolumetricLightmapSH3`.
fn vlm(sh: [[f32; 9]; 3]) -> [[f32; 9]; 3] {
    // The normalisation scales of SetFromVolumeLightingSample; the shader's
    // denormalisation scales are their inverses.
    let scale: [f32; 8] = [
        Y00 / K1,
        Y00 / K1,
        Y00 / K1,
        Y00 / K2,
        Y00 / K2,
        Y00 / (4.0 * K20),
        Y00 / K2,
        Y00 / (2.0 * K22),
    ];
    let ambient = sh.map(|c| c[0]);
    let decoded_ambient = r11g11b10f::decode_texel(r11g11b10f::encode_texel(
        ambient.map(|a| a.clamp(0.0, r11g11b10f::max_value(5))),
    ));
    let mut out = [[0f32; 9]; 3];
    for c in 0..3 {
        let inv = 1.0 / ambient[c].max(1e-4);
        out[c][0] = decoded_ambient[c];
        for i in 0..8 {
            let n = sh[c][i + 1] * scale[i] * inv;
            let s = quantize_round(n * 0.5 + 0.5);
            out[c][i + 1] = (s * 2.0 - 1.0) * decoded_ambient[c] * (1.0 / scale[i]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(order: usize) -> Encoding {
        Encoding::from_name(&format!("sh{order}")).unwrap()
    }

    /// One probe's coefficients for a radiance that is `a + b·(direction · axis)` per
    /// channel, projected by hand: c00 = a·√(4π), c1m = b·√(4π/3)·axis component.
    fn linear_probe(enc: &Encoding, a: [f32; 3], b: f32, axis: [f32; 3]) -> Vec<f32> {
        let mut v = vec![0f32; enc.coeffs_per_probe()];
        let s0 = (4.0 * std::f32::consts::PI).sqrt();
        let s1 = (4.0 * std::f32::consts::PI / 3.0).sqrt();
        for c in 0..3 {
            v[enc.offset(c, 0)] = a[c] * s0;
            // k = 1, 2, 3: y, z, x (up to the basis's sign, irrelevant here).
            v[enc.offset(c, 1)] = b * s1 * axis[1];
            v[enc.offset(c, 2)] = b * s1 * axis[2];
            v[enc.offset(c, 3)] = b * s1 * axis[0];
        }
        v
    }

    #[test]
    fn unorm8_is_the_gpu_conversion() {
        assert_eq!(unorm8(0.5), 128.0 / 255.0); // 127.5 rounds to even 128
        assert_eq!(unorm8(-1.0), 0.0);
        assert_eq!(unorm8(2.0), 1.0);
        assert_eq!(unorm8(1.5 / 255.0), 2.0 / 255.0);
        assert_eq!(quantize_round(0.5), 128.0 / 255.0);
        assert_eq!(quantize_round(2.5 / 255.0), 3.0 / 255.0); // ties away
    }

    #[test]
    fn apv_l1_error_is_within_its_quantisation_step() {
        // L1 step: 4·l0/255 in the polynomial term, i.e. 4·c00·Y00/(255·K1) in c1m
        // (half of it after rounding), and the f16 step of L0.
        let enc = sh(2);
        let a = [0.8f32, 0.5, 0.3];
        let v = linear_probe(&enc, a, 0.2, [0.6, 0.0, 0.8]);
        let back = Peer::UnityApvL1.round_trip(&enc, &v).unwrap();
        for c in 0..3 {
            let c00 = v[enc.offset(c, 0)];
            let l0_step = 2f32.powi(-11) * c00;
            assert!((back[enc.offset(c, 0)] - c00).abs() <= l0_step, "{c}");
            let half_step = 0.5 * 4.0 * c00 * Y00 / (255.0 * K1);
            for k in 1..4 {
                let (x, y) = (v[enc.offset(c, k)], back[enc.offset(c, k)]);
                // The f16 rounding of L0 scales the decoded term too.
                let tol = half_step * 1.001 + x.abs() * 2f32.powi(-10);
                assert!((x - y).abs() <= tol, "{c} {k}: {x} {y}");
            }
        }
        // Red's x term is in the f16 alpha: the error is at most half an f16 step
        // of the encoded value (2^−12 just above 0.5) times 4·l0, plus the f16
        // rounding of L0 that scales it: 8× finer than the 8-bit terms.
        let k = enc.offset(0, 3);
        let l0 = v[enc.offset(0, 0)] * Y00;
        let tol = (2f32.powi(-12) * 4.0 * l0 + v[k].abs() * K1 * 2f32.powi(-10)) / K1;
        assert!(
            (back[k] - v[k]).abs() <= tol * 1.001,
            "{} {}",
            back[k],
            v[k]
        );
        assert!(tol < 0.5 * 4.0 * l0 / (255.0 * K1) / 4.0);
    }

    #[test]
    fn apv_saturates_a_linear_term_beyond_twice_the_mean() {
        // |L1|/L0 > 2 clamps in RGBA8: a term of 3·L0 decodes as 2·L0.
        let enc = sh(2);
        let mut v = vec![0f32; 12];
        for c in 0..3 {
            v[enc.offset(c, 0)] = 1.0;
            v[enc.offset(c, 1)] = 3.0 * Y00 / K1;
        }
        let back = Peer::UnityApvL1.round_trip(&enc, &v).unwrap();
        let got = back[enc.offset(1, 1)] * K1 / (back[enc.offset(1, 0)] * Y00);
        assert!((got - 2.0).abs() < 1e-6, "{got}");
    }

    #[test]
    fn vlm_keeps_a_delta_lobe_within_range_and_quantises_to_8_bits() {
        // A delta lobe's SH (the basis at one direction): ratios stay within the normalisation
        // (no clamping), so the error per coefficient is at most half an 8-bit step of
        // ambient / s_i, plus the ambient's 6- or 5-bit mantissa rounding.
        let enc = sh(3);
        let mut v = vec![0f32; 27];
        let d = [0.0f32, 0.6, 0.8];
        let basis = [
            Y00,
            K1 * d[1],
            K1 * d[2],
            K1 * d[0],
            K2 * d[0] * d[1],
            K2 * d[1] * d[2],
            K20 * (3.0 * d[2] * d[2] - 1.0),
            K2 * d[0] * d[2],
            K22 * (d[0] * d[0] - d[1] * d[1]),
        ];
        for c in 0..3 {
            for k in 0..9 {
                v[enc.offset(c, k)] = basis[k] * (1.0 + c as f32);
            }
        }
        let back = Peer::UnrealVlm.round_trip(&enc, &v).unwrap();
        for c in 0..3 {
            let a = v[enc.offset(c, 0)];
            let a_rel = if c == 2 { 2f32.powi(-6) } else { 2f32.powi(-7) };
            assert!(
                (back[enc.offset(c, 0)] - a).abs() <= a * a_rel,
                "ambient {c}"
            );
            for k in 1..9 {
                let (x, y) = (v[enc.offset(c, k)], back[enc.offset(c, k)]);
                let denorm = [K1, K1, K1, K2, K2, 4.0 * K20, K2, 2.0 * K22][k - 1] / Y00;
                let tol = a * denorm / 255.0 * 1.001 + x.abs() * a_rel;
                assert!((x - y).abs() <= tol, "{c} {k}: {x} {y} {tol}");
            }
        }
    }

    #[test]
    fn peers_refuse_other_encodings_and_names_round_trip() {
        for p in Peer::ALL {
            assert_eq!(Peer::from_name(p.name()).unwrap(), p);
            assert!(p.round_trip(&sh(4), &[0.0; 48]).is_err());
        }
        assert!(Peer::from_name("frostbite").is_err());
    }
}
