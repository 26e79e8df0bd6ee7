//! glTF 2.0 `EXT_lights_image_based` in a `.gltf` file (see `formats/gltf.md`):
//! `extensions.EXT_lights_image_based.lights[*]` with `irradianceCoefficients`
//! (9 × [r, g, b], irradiance `E_k` on the CS real SH, right-handed y-up), `intensity`
//! (default 1) and `rotation` (unit quaternion `[x, y, z, w]`, default identity).
//! `L = D(R(q)) · g · intensity / Â`: the rotation is applied as an exact SH rotation
//! ([`crate::sh::rotation`]) of the environment (`f'(d) = f(Rᵀ d)`). One probe per light.

use super::{canonical_sh3, json_error, Loaded, ProbeData, ReadOptions};
use crate::error::{Error, Result};
use crate::probe::{BasisScale, Convention, Frame, ProbeSet, Signal};
use serde_json::Value;
use std::path::Path;

/// glTF's convention at intensity 1.
pub const fn convention() -> Convention {
    Convention {
        signal: Signal::Irradiance,
        scale: 1.0,
        cs_phase: true,
        frame: Frame::Y_UP_RIGHT,
        basis: BasisScale::Orthonormal,
    }
}

/// Rotation matrix (row-major, column vectors) of the quaternion `[x, y, z, w]`,
/// normalised; `None` if it has zero or non-finite length.
pub fn quaternion_matrix(q: [f64; 4]) -> Option<[[f64; 3]; 3]> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !n.is_finite() || n == 0.0 {
        return None;
    }
    let [x, y, z, w] = q.map(|c| c / n);
    Some([
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ])
}

fn num(path: &Path, at: &str, v: &Value) -> Result<f64> {
    v.as_f64()
        .ok_or_else(|| Error::input(path, at, "a number", v.to_string()))
}

/// Reads every image-based light of a `.gltf` into canonical SH3 (one probe each).
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> Result<Loaded> {
    let v: Value =
        serde_json::from_slice(bytes).map_err(|e| json_error(path, &e, "a glTF JSON document"))?;
    let base = "extensions.EXT_lights_image_based.lights";
    let lights = v
        .get("extensions")
        .and_then(|e| e.get("EXT_lights_image_based"))
        .and_then(|e| e.get("lights"))
        .and_then(|l| l.as_array())
        .ok_or_else(|| Error::input(path, base, "an array of image-based lights", "nothing"))?;
    if lights.is_empty() {
        return Err(Error::input(
            path,
            base,
            "at least one light",
            "an empty array",
        ));
    }
    let mut out = Vec::with_capacity(lights.len() * 27);
    let mut replaced = 0;
    let mut intensities = Vec::new();
    for (li, light) in lights.iter().enumerate() {
        let at = format!("{base}[{li}]");
        let coeffs = light
            .get("irradianceCoefficients")
            .and_then(|c| c.as_array())
            .filter(|c| c.len() == 9)
            .ok_or_else(|| {
                Error::input(
                    path,
                    format!("{at}.irradianceCoefficients"),
                    "9 arrays of [r, g, b]",
                    light
                        .get("irradianceCoefficients")
                        .map_or("nothing".into(), |c| c.to_string()),
                )
            })?;
        let mut g = Vec::with_capacity(27);
        for (k, c) in coeffs.iter().enumerate() {
            let cat = format!("{at}.irradianceCoefficients[{k}]");
            let rgb = c
                .as_array()
                .filter(|a| a.len() == 3)
                .ok_or_else(|| Error::input(path, &cat, "[r, g, b]", c.to_string()))?;
            for (i, x) in rgb.iter().enumerate() {
                g.push(num(path, &format!("{cat}[{i}]"), x)? as f32);
            }
        }
        let intensity = match light.get("intensity") {
            None => 1.0,
            Some(i) => num(path, &format!("{at}.intensity"), i)?,
        };
        if !intensity.is_finite() {
            return Err(Error::input(
                path,
                format!("{at}.intensity"),
                "a finite number",
                intensity.to_string(),
            ));
        }
        intensities.push(intensity);
        let rot = match light.get("rotation") {
            None => None,
            Some(r) => {
                let a = r.as_array().filter(|a| a.len() == 4).ok_or_else(|| {
                    Error::input(
                        path,
                        format!("{at}.rotation"),
                        "a quaternion [x, y, z, w]",
                        r.to_string(),
                    )
                })?;
                let mut q = [0.0; 4];
                for (i, x) in a.iter().enumerate() {
                    q[i] = num(path, &format!("{at}.rotation[{i}]"), x)?;
                }
                Some(quaternion_matrix(q).ok_or_else(|| {
                    Error::input(
                        path,
                        format!("{at}.rotation"),
                        "a non-zero finite quaternion",
                        r.to_string(),
                    )
                })?)
            }
        };
        let (set, n) =
            ProbeSet::new_checked("sh3", convention(), g, 27, None, path, opts.non_finite)
                .map_err(|e| match e {
                    Error::NonFinite { mut at, found } => {
                        at.position = format!("light {li}: {}", at.position);
                        Error::NonFinite { at, found }
                    }
                    e => e,
                })?;
        replaced += n;
        let mut l: Vec<f64> = set
            .to_canonical_sh()?
            .coeffs
            .iter()
            .map(|&c| c as f64 * intensity)
            .collect();
        if let Some(r) = rot {
            let d = crate::sh::rotation(3, r);
            let mut rotated = vec![0.0; 27];
            for ch in 0..3 {
                for a in 0..9 {
                    rotated[3 * a + ch] = (0..9).map(|b| d[a * 9 + b] * l[3 * b + ch]).sum();
                }
            }
            l = rotated;
        }
        out.extend(l.iter().map(|&c| c as f32));
    }
    let mut source = convention();
    if intensities.iter().all(|&i| i == intensities[0]) && intensities[0] != 0.0 {
        source.scale = 1.0 / intensities[0];
    }
    let set = ProbeSet::new_checked(
        "sh3",
        Convention::canonical(),
        out,
        27,
        None,
        path,
        opts.non_finite,
    )?
    .0;
    Ok(Loaded {
        data: ProbeData::Set(set),
        source,
        replaced_non_finite: replaced,
    })
}

/// A `.gltf` text holding one image-based light per probe of canonical SH3 `set`
/// (intensity 1, identity rotation), with the extension's required specular cube:
/// one mip of 1×1 faces (`specularImageSize` 1), each face the RGBD-encoded PNG of
/// `E(n)/π` at the face's normal `n` (the radiance a fully rough surface reflects,
/// clamped at 0), and scene 0 referencing light 0 so a loader uses it.
pub fn encode(path: &Path, set: &ProbeSet) -> Result<String> {
    let g = canonical_sh3(path, set)?.from_canonical_sh(&convention())?;
    const FACES: [[f64; 3]; 6] = [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    let mut images = Vec::new();
    let mut lights = Vec::new();
    for (i, p) in g.coeffs.chunks_exact(27).enumerate() {
        let coeffs: Vec<[f32; 3]> = p.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let mut faces = Vec::with_capacity(6);
        for n in FACES {
            let mut y = [0.0f64; 9];
            crate::sh::eval(3, n, &mut y);
            let rgb: [f64; 3] = std::array::from_fn(|c| {
                let e: f64 = (0..9).map(|k| y[k] * p[3 * k + c] as f64).sum();
                (e / std::f64::consts::PI).max(0.0)
            });
            faces.push(images.len());
            images.push(serde_json::json!({
                "uri": format!("data:image/png;base64,{}", base64(&png_rgba_1x1(rgbd(rgb))?)),
            }));
        }
        lights.push(serde_json::json!({
            "name": format!("probe{i}"),
            "intensity": 1.0,
            "rotation": [0.0, 0.0, 0.0, 1.0],
            "irradianceCoefficients": coeffs,
            "specularImageSize": 1,
            "specularImages": [faces],
        }));
    }
    let doc = serde_json::json!({
        "asset": { "version": "2.0", "generator": "probepack" },
        "extensionsUsed": ["EXT_lights_image_based"],
        "extensions": { "EXT_lights_image_based": { "lights": lights } },
        "images": images,
        "scene": 0,
        "scenes": [ { "extensions": { "EXT_lights_image_based": { "light": 0 } } } ],
    });
    serde_json::to_string_pretty(&doc).map_err(|e| Error::Unsupported(format!("JSON: {e}")))
}

/// RGBD as Babylon.js writes it (`toRGBD`, `rgbdMaxRange` 255): `D = ⌊max(255/max(rgb),
/// 1)⌋/255` in alpha, `rgb·D` gamma-encoded (1/2.2) in the colour channels; decoding
/// is `linear(rgb)/D`.
pub fn rgbd(rgb: [f64; 3]) -> [u8; 4] {
    let m = rgb[0].max(rgb[1]).max(rgb[2]).max(1e-6);
    let d = ((255.0 / m).max(1.0).floor() / 255.0).clamp(1.0 / 255.0, 1.0);
    let q = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u8;
    [
        q((rgb[0] * d).powf(1.0 / 2.2)),
        q((rgb[1] * d).powf(1.0 / 2.2)),
        q((rgb[2] * d).powf(1.0 / 2.2)),
        q(d),
    ]
}

fn png_rgba_1x1(px: [u8; 4]) -> Result<Vec<u8>> {
    let img = image::RgbaImage::from_pixel(1, 1, image::Rgba(px));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| Error::Unsupported(format!("PNG encoding: {e}")))?;
    Ok(out.into_inner())
}

/// Standard base64 (RFC 4648, with padding), for `data:` URIs.
fn base64(b: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(b.len().div_ceil(3) * 4);
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k)) as usize & 63] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// Writes the `.gltf` atomically.
pub fn write(path: &Path, set: &ProbeSet) -> Result<()> {
    let s = encode(path, set)?;
    crate::fsio::write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (i, o) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(i.as_bytes()), o);
        }
    }

    /// One 8-bit step of the gamma-encoded channel, relative, at the top of the range:
    /// 2.2/255 ≈ 0.9%; darker values lose more, so the check uses bright ones.
    const RGBD_TOL: f64 = 0.02;

    #[test]
    fn rgbd_decodes_to_the_value_it_encodes() {
        for rgb in [[0.5, 0.25, 0.75], [3.0, 2.0, 1.5], [40.0, 30.0, 35.0]] {
            let p = rgbd(rgb);
            let d = p[3] as f64 / 255.0;
            let back = |c: u8| (c as f64 / 255.0).powf(2.2) / d;
            let m = rgb[0].max(rgb[1]).max(rgb[2]);
            for c in 0..3 {
                assert!(
                    (back(p[c]) - rgb[c]).abs() <= RGBD_TOL * m,
                    "{rgb:?} -> {p:?}"
                );
            }
        }
    }
}
