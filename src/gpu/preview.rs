//! Preview images of a packed volume, rendered through the shipped lookup shaders: the
//! middle z-slice of the volume as a grid of lit spheres, one per probe (each pixel of
//! a sphere is `probe_lookup(probe position, sphere normal there)`, seen along −z with
//! +x right and +y up), for the reference, the packed candidate and their difference
//! (`formats/shaders.md`, "Preview images").

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Pixels per probe in each direction.
pub const CELL_PX: u32 = 16;
/// Sphere radius in pixels (a one-pixel black gap between neighbouring spheres).
pub const SPHERE_RADIUS_PX: f32 = 7.0;
/// The difference image shows `DIFF_GAIN · |reference − packed| / white`, linear, per
/// channel: an error of 1/8 of the reference's brightest value is full scale, and an
/// error below `1/(2·255·DIFF_GAIN)` of it is black.
pub const DIFF_GAIN: f32 = 8.0;

/// Three RGB8 images (row-major, top row first) of the same size.
#[derive(Debug, Clone, PartialEq)]
pub struct Preview {
    /// `dims.x · CELL_PX`.
    pub width: u32,
    /// `dims.y · CELL_PX`.
    pub height: u32,
    /// The z index of the slice (`dims.z / 2`).
    pub slice: u32,
    /// The reference, sRGB, exposed so its brightest channel value is white.
    pub reference: Vec<u8>,
    /// The packed candidate, the reference's exposure.
    pub packed: Vec<u8>,
    /// [`DIFF_GAIN`] times the absolute difference over the reference's white, linear.
    pub difference: Vec<u8>,
}

/// One lookup of a preview: (position, normal).
pub type Query = ([f32; 3], [f32; 3]);

/// The lookups of a preview of a volume of `dims` probes at unit spacing (probe (i, j,
/// k) at (i, j, k)): per sphere pixel, its index in the image and the query (probe
/// position, outward normal). Also the image width, height and slice.
pub fn sphere_queries(dims: [u32; 3]) -> (u32, u32, u32, Vec<(usize, Query)>) {
    let (w, h, z) = (dims[0] * CELL_PX, dims[1] * CELL_PX, dims[2] / 2);
    let mut q = Vec::new();
    for j in 0..dims[1] {
        for i in 0..dims[0] {
            for py in 0..CELL_PX {
                for px in 0..CELL_PX {
                    let half = CELL_PX as f32 / 2.0;
                    let x = (px as f32 + 0.5 - half) / SPHERE_RADIUS_PX;
                    let y = (half - py as f32 - 0.5) / SPHERE_RADIUS_PX;
                    let r2 = x * x + y * y;
                    if r2 > 1.0 {
                        continue;
                    }
                    // +y up: probe row j = 0 at the bottom of the image.
                    let row = (dims[1] - 1 - j) * CELL_PX + py;
                    let col = i * CELL_PX + px;
                    let n = [x, y, (1.0 - r2).sqrt()];
                    q.push((
                        (row * w + col) as usize,
                        ([i as f32, j as f32, z as f32], n),
                    ));
                }
            }
        }
    }
    (w, h, z, q)
}

/// The three images from the reference's and the candidate's lookups at the `pixels`
/// of a `w` × `h` image (background black).
pub fn compose(
    w: u32,
    h: u32,
    slice: u32,
    pixels: &[usize],
    reference: &[[f32; 3]],
    packed: &[[f32; 3]],
) -> Preview {
    let white = reference
        .iter()
        .flat_map(|v| v.iter())
        .filter(|v| v.is_finite())
        .fold(0f32, |m, &v| m.max(v));
    let white = if white > 0.0 { white } else { 1.0 };
    let n = (w * h) as usize * 3;
    let (mut r, mut p, mut d) = (vec![0u8; n], vec![0u8; n], vec![0u8; n]);
    for ((&px, a), b) in pixels.iter().zip(reference).zip(packed) {
        for c in 0..3 {
            r[3 * px + c] = crate::envmap::srgb8(a[c] / white);
            p[3 * px + c] = crate::envmap::srgb8(b[c] / white);
            let e = DIFF_GAIN * (a[c] - b[c]).abs() / white;
            // NaN (a broken lookup) is full scale.
            d[3 * px + c] = if e.is_nan() {
                255
            } else {
                (e.min(1.0) * 255.0).round() as u8
            };
        }
    }
    Preview {
        width: w,
        height: h,
        slice,
        reference: r,
        packed: p,
        difference: d,
    }
}

/// Renders the preview of two bound volumes of `dims` probes at unit spacing (the
/// reference and the candidate) through their shaders.
#[cfg(feature = "gpu")]
pub fn render(
    gpu: &super::Gpu,
    reference: &super::Bound,
    packed: &super::Bound,
    dims: [u32; 3],
) -> Result<Preview> {
    let (w, h, z, q) = sphere_queries(dims);
    let pixels: Vec<usize> = q.iter().map(|x| x.0).collect();
    let queries: Vec<_> = q.into_iter().map(|x| x.1).collect();
    let rb = gpu.batch(reference, &queries)?;
    let a = gpu.run(reference, &rb)?;
    let pb = gpu.batch(packed, &queries)?;
    let b = gpu.run(packed, &pb)?;
    Ok(compose(w, h, z, &pixels, &a, &b))
}

/// Writes `stem_reference.png`, `stem_packed.png` and `stem_difference.png` into `dir`.
pub fn write(dir: &Path, stem: &str, p: &Preview) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for (what, px) in [
        ("reference", &p.reference),
        ("packed", &p.packed),
        ("difference", &p.difference),
    ] {
        let path = dir.join(format!("{stem}_{what}.png"));
        if px.len() != (p.width * p.height * 3) as usize || p.width == 0 || p.height == 0 {
            return Err(Error::Unsupported(format!(
                "{}: a {}×{} preview with {} bytes",
                path.display(),
                p.width,
                p.height,
                px.len()
            )));
        }
        crate::envmap::encode_png(&path, p.width, p.height, px)?;
        files.push(path);
    }
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spheres_face_the_viewer_and_the_difference_is_linear() {
        let (w, h, z, q) = sphere_queries([3, 2, 5]);
        assert_eq!((w, h, z), (48, 32, 2));
        // A disc of radius 7 on a 16 × 16 cell: π·7² ≈ 154 pixels per sphere.
        let per = q.len() / 6;
        assert!((140..=170).contains(&per), "{per}");
        for (_, (p, n)) in &q {
            let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            assert!((l - 1.0).abs() < 1e-5 && n[2] >= 0.0);
            assert_eq!(p[2], 2.0);
        }
        // The top-left pixel of the top-left sphere's cell is background; probe (0, 1)
        // is drawn in the top row of cells.
        let top_left = q
            .iter()
            .find(|(_, (p, _))| p[0] == 0.0 && p[1] == 1.0)
            .unwrap();
        assert!(top_left.0 < (CELL_PX * w) as usize);
        let pix: Vec<usize> = vec![0, 1];
        let p = compose(
            2,
            1,
            0,
            &pix,
            &[[1.0, 0.5, 0.0], [0.0; 3]],
            &[[1.0, 0.5, 0.0], [0.0, 1.0 / 16.0, 0.0]],
        );
        assert_eq!(&p.difference[..3], &[0, 0, 0]);
        // 8 · (1/16) / 1 = 0.5 of full scale.
        assert_eq!(p.difference[4], 128);
        assert_eq!(p.reference[0], 255);
    }
}
