//! HDR environment maps: read them, integrate every texel exactly, ground-truth
//! irradiance.
//!
//! An [`EnvMap`] holds linear radiance (arbitrary but consistent units, e.g. W·sr⁻¹·m⁻²
//! or the file's own scale) as piecewise-constant RGB per texel, on one of two layouts:
//! - **lat-long** (ICT convention, y up; `formats/latlong-hdr.md`): W×H texels, row 0 at
//!   +y; texel `t = row·W + col`;
//! - **cube** (DirectX/OpenGL face orientation; `formats/cubemap.md`): six N×N faces
//!   +x, −x, +y, −y, +z, −z; texel `t = face·N² + row·N + col`.
//!
//! Directions are unit `[f64; 3]` vectors (x, y, z), y up. Solid angles are in
//! steradians and sum to 4π. Radiance is treated as constant over each texel, so every
//! integral below is an integral of that piecewise-constant function:
//! - [`EnvMap::project_rhs`]: b_k = Σ_t L_t ∫_t w_k dω by a per-texel tensor
//!   Gauss–Legendre rule (in (θ, φ) for lat-long, (a, b) for cube faces);
//! - [`EnvMap::irradiance`]: E(n) = ∫ L max(0, n·ω) dω, exact up to rounding (closed
//!   forms for texels on one side of the horizon, an exact clip for the texels it
//!   crosses); the bound reached is documented in `formats/latlong-hdr.md`.
//!
//! Results do not depend on the number of threads: work is split in fixed chunks of
//! texels, and partial sums are combined in chunk order with compensated summation.

mod cube;
mod latlong;
mod quad;
mod read;
mod rows;

pub use cube::FACE_NAMES;
pub use read::MAX_TEXELS;

use crate::error::{Error, Result};
use crate::quadrature::Neumaier;
use rayon::prelude::*;
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

/// Texels per parallel work item (fixed, so sums are grouped the same on any machine).
const CHUNK: usize = 1024;

/// Normals per progress tick of [`EnvMap::irradiance_many_with`]: one exact irradiance
/// costs about a millisecond on a 256×128 map, so a tick comes every few tens of ms.
pub const IRRADIANCE_TICK: usize = 16;

/// Gauss–Legendre order for the outer θ integral of horizon-crossed lat-long texels.
const CLIP_GL_ORDER: usize = 8;

/// Margin (radians) added to a texel's bounding-cap radius when deciding whether the
/// horizon may cross it: guards the rounding of the centre and radius (≪ 1e-12 rad).
const CAP_MARGIN: f64 = 1e-9;

/// The texel layout of an [`EnvMap`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// Equirectangular, `width` × `height` texels, row 0 at +y.
    LatLong {
        /// Columns (θ from −π to π).
        width: usize,
        /// Rows (from +y to −y).
        height: usize,
    },
    /// Six `size` × `size` faces, +x, −x, +y, −y, +z, −z.
    Cube {
        /// Texels along a face edge.
        size: usize,
    },
}

/// What to do with NaN or ±∞ texels found while reading: `Reject` fails naming the
/// file and the first such texel; `Zero` replaces each by 0 and counts it in
/// [`ReadStats`].
pub use crate::error::NonFinitePolicy;

/// What reading found in the file besides the texels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadStats {
    /// Channel values that were NaN or ±∞ and were replaced by 0 (only under
    /// [`NonFinitePolicy::Zero`]).
    pub non_finite: usize,
    /// Channel values that are negative. They are **kept as read** (radiance should be
    /// ≥ 0, but silently clamping would change integrals); call
    /// [`EnvMap::clamp_negative`] to clamp them to 0 explicitly.
    pub negative: usize,
    /// The most negative channel value found (0 when there is none).
    pub most_negative: f32,
}

/// Per-texel quadrature geometry for one rule order, built once and shared.
#[derive(Debug)]
pub struct TexelRule {
    inner: RuleTables,
}

#[derive(Debug)]
enum RuleTables {
    LatLong(latlong::Tables),
    Cube(cube::Tables),
}

impl TexelRule {
    /// Points per texel side (`order`² points per texel).
    pub fn order(&self) -> usize {
        match &self.inner {
            RuleTables::LatLong(t) => t.order,
            RuleTables::Cube(t) => t.order,
        }
    }

    /// Calls `f(direction, weight)` for each quadrature point of texel `t` (unit
    /// direction, weight in steradians; the weights of a texel sum to its solid angle
    /// up to the rule's error). `t` must be below the map's texel count.
    #[inline]
    pub fn for_each_point(&self, t: usize, mut f: impl FnMut([f64; 3], f64)) {
        match &self.inner {
            RuleTables::LatLong(tb) => tb.for_each(t, &mut f),
            RuleTables::Cube(tb) => tb.for_each(t, &mut f),
        }
    }
}

/// An HDR environment map (see the module docs for layout and units).
pub struct EnvMap {
    layout: Layout,
    texels: Vec<[f32; 3]>,
    rules: Mutex<Vec<Arc<TexelRule>>>,
    moments: OnceLock<Vec<TexelGeom>>,
    /// Lat-long prefix sums for [`EnvMap::irradiance`] (`rows.rs`); `None` for cube maps
    /// and maps above `rows::MAX_ROW_SUM_TEXELS`.
    row_sums: OnceLock<Option<rows::RowSums>>,
    /// The exact irradiance at the points of each cell rule an irradiance fit used
    /// ([`EnvMap::irradiance_at_rule`]): encodings whose bases share a rule (SH2 and
    /// SH3; the Ambient Dice family) evaluate it once per map.
    at_rules: Mutex<Vec<RuleIrradiance>>,
}

/// The exact irradiance at the points of one cell rule (see `EnvMap::at_rules`).
type RuleIrradiance = (crate::quadrature::RuleSpec, Arc<Vec<[f64; 3]>>);

/// Per-texel geometry for the irradiance classification, built once.
#[derive(Debug, Clone, Copy)]
struct TexelGeom {
    /// ∫_t ω dω (closed form).
    moment: [f64; 3],
    /// Centre direction of the bounding cap.
    centre: [f64; 3],
    /// sin of the cap radius (+ margin); > 1 when the cap is a hemisphere or more.
    sin_radius: f64,
}

impl Clone for EnvMap {
    fn clone(&self) -> Self {
        EnvMap {
            layout: self.layout,
            texels: self.texels.clone(),
            rules: Mutex::new(Vec::new()),
            moments: OnceLock::new(),
            row_sums: OnceLock::new(),
            at_rules: Mutex::new(Vec::new()),
        }
    }
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvMap")
            .field("layout", &self.layout)
            .field("texels", &self.texels.len())
            .finish()
    }
}

fn mem() -> &'static Path {
    Path::new("<texels>")
}

/// Checks that all values are finite; names the first offending texel.
fn check_finite(texels: &[[f32; 3]], name: impl Fn(usize) -> String) -> Result<()> {
    for (t, px) in texels.iter().enumerate() {
        for (c, v) in px.iter().enumerate() {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    at: crate::error::Location::new(mem(), format!("{}, channel {c}", name(t))),
                    found: format!("{v}"),
                });
            }
        }
    }
    Ok(())
}

impl EnvMap {
    /// A lat-long map from row-major texels (row 0 at +y). Requires `width` ≥ 1,
    /// `height` ≥ 2, `texels.len() == width·height` and finite values.
    pub fn latlong(width: usize, height: usize, texels: Vec<[f32; 3]>) -> Result<EnvMap> {
        if width == 0 || height < 2 {
            return Err(Error::input(
                mem(),
                "size",
                "a lat-long map of at least 1×2 texels",
                format!("{width}×{height}"),
            ));
        }
        if width.checked_mul(height) != Some(texels.len()) {
            return Err(Error::input(
                mem(),
                "texel count",
                format!("{width}×{height} texels"),
                format!("{}", texels.len()),
            ));
        }
        check_finite(&texels, |t| format!("texel ({}, {})", t % width, t / width))?;
        Ok(Self::from_parts(Layout::LatLong { width, height }, texels))
    }

    /// A cube map from six row-major `size`×`size` faces in the order +x, −x, +y, −y,
    /// +z, −z. Requires `size` ≥ 1 and finite values.
    pub fn cube(size: usize, faces: [Vec<[f32; 3]>; 6]) -> Result<EnvMap> {
        if size == 0 {
            return Err(Error::input(mem(), "size", "a face size ≥ 1", "0"));
        }
        let per = size.checked_mul(size).ok_or_else(|| {
            Error::input(
                mem(),
                "size",
                "a face size that fits in memory",
                size.to_string(),
            )
        })?;
        let mut texels = Vec::with_capacity(per.saturating_mul(6));
        for (f, face) in faces.into_iter().enumerate() {
            if face.len() != per {
                return Err(Error::input(
                    mem(),
                    format!("face {}", FACE_NAMES[f]),
                    format!("{size}×{size} texels"),
                    format!("{}", face.len()),
                ));
            }
            texels.extend(face);
        }
        check_finite(&texels, |t| {
            let (f, c, r) = cube::split(t, size);
            format!("face {} texel ({c}, {r})", FACE_NAMES[f])
        })?;
        Ok(Self::from_parts(Layout::Cube { size }, texels))
    }

    fn from_parts(layout: Layout, texels: Vec<[f32; 3]>) -> EnvMap {
        EnvMap {
            layout,
            texels,
            rules: Mutex::new(Vec::new()),
            moments: OnceLock::new(),
            row_sums: OnceLock::new(),
            at_rules: Mutex::new(Vec::new()),
        }
    }

    /// Reads a map: a `.hdr` (Radiance RGBE) or `.exr` file holding a 2:1 lat-long map
    /// or a 4:3 horizontal cube cross, or a folder holding six cube faces
    /// `px nx py ny pz nz` (`.hdr` or `.exr`). See `formats/*.md`.
    pub fn read(path: &Path, policy: NonFinitePolicy) -> Result<(EnvMap, ReadStats)> {
        read::read(path, policy)
    }

    /// [`EnvMap::read`] on the bytes of one `.hdr` or `.exr` file already in memory:
    /// `path`'s extension picks the decoder and `path` names the file in errors.
    pub fn read_bytes(
        path: &Path,
        bytes: &[u8],
        policy: NonFinitePolicy,
    ) -> Result<(EnvMap, ReadStats)> {
        read::read_bytes(path, bytes, policy)
    }

    /// The layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The texels (linear RGB radiance), in texel order.
    pub fn texels(&self) -> &[[f32; 3]] {
        &self.texels
    }

    /// Number of texels.
    pub fn texel_count(&self) -> usize {
        self.texels.len()
    }

    /// Sets negative channel values to 0; returns how many there were.
    pub fn clamp_negative(&mut self) -> usize {
        let mut n = 0;
        for px in &mut self.texels {
            for v in px.iter_mut() {
                if *v < 0.0 {
                    *v = 0.0;
                    n += 1;
                }
            }
        }
        n
    }

    /// Closed-form solid angle (sr) of texel `t` (`t < texel_count()`).
    pub fn texel_solid_angle(&self, t: usize) -> f64 {
        match self.layout {
            Layout::LatLong { width, height } => latlong::solid_angle(t / width, width, height),
            Layout::Cube { size } => cube::solid_angle(t, size),
        }
    }

    /// Unit direction of texel `t`'s centre: θ and φ midpoints for lat-long, face
    /// coordinate midpoints for cube maps.
    pub fn texel_direction(&self, t: usize) -> [f64; 3] {
        match self.layout {
            Layout::LatLong { width, height } => {
                latlong::centre(t % width, t / width, width, height)
            }
            Layout::Cube { size } => cube::centre(t, size),
        }
    }

    /// The texel containing direction `d` (nonzero, need not be unit).
    pub fn texel_index(&self, d: [f64; 3]) -> usize {
        match self.layout {
            Layout::LatLong { width, height } => {
                let (i, j) = latlong::texel_of(d, width, height);
                j * width + i
            }
            Layout::Cube { size } => cube::texel_of(d, size),
        }
    }

    /// Radiance of the texel containing `d` (nearest texel, no filtering).
    pub fn sample(&self, d: [f64; 3]) -> [f64; 3] {
        let px = self.texels[self.texel_index(d)];
        [px[0] as f64, px[1] as f64, px[2] as f64]
    }

    /// The per-texel rule of `order` (≥ 1) points per side, built on first use and cached.
    pub fn texel_rule(&self, order: usize) -> Arc<TexelRule> {
        let order = order.max(1);
        let mut cache = match self.rules.lock() {
            Ok(g) => g,
            Err(p) => p.into_inner(),
        };
        if let Some(r) = cache.iter().find(|r| r.order() == order) {
            return r.clone();
        }
        let inner = match self.layout {
            Layout::LatLong { width, height } => {
                RuleTables::LatLong(latlong::Tables::new(width, height, order))
            }
            Layout::Cube { size } => RuleTables::Cube(cube::Tables::new(size, order)),
        };
        let rule = Arc::new(TexelRule { inner });
        cache.push(rule.clone());
        rule
    }

    /// `b[k]` = Σ_texels L_t ∫_texel w_k(ω) dω for each colour channel: the right-hand side
    /// of a least-squares projection onto a basis of `n` functions evaluated by
    /// `eval(d, out)` (`out.len() == n`, `d` unit).
    ///
    /// Each texel's integral uses the tensor Gauss–Legendre rule of `order`² points in
    /// (θ, φ) (lat-long, weight sin φ) or (a, b) (cube faces, weight (1+a²+b²)^{-3/2}).
    /// For basis functions smooth on the sphere the integrand is analytic in those
    /// coordinates; at order ≥ 4 on a 256×128 map the error for real SH up to band 2 is
    /// below 1e-13 relative to Σ|L|·Ω (tested). Deterministic for any thread count.
    pub fn project_rhs(
        &self,
        n: usize,
        order: usize,
        eval: &(dyn Fn([f64; 3], &mut [f64]) + Sync),
    ) -> Vec<[f64; 3]> {
        let rule = self.texel_rule(order);
        let count = self.texels.len();
        let chunks = count.div_ceil(CHUNK);
        let partials: Vec<Vec<[Neumaier; 3]>> = (0..chunks)
            .into_par_iter()
            .map(|c| {
                let mut acc = vec![[Neumaier::default(); 3]; n];
                let mut vals = vec![0.0; n];
                let mut integ = vec![0.0; n];
                for t in c * CHUNK..((c + 1) * CHUNK).min(count) {
                    integ.iter_mut().for_each(|v| *v = 0.0);
                    rule.for_each_point(t, |d, w| {
                        eval(d, &mut vals);
                        for (s, v) in integ.iter_mut().zip(&vals) {
                            *s += w * v;
                        }
                    });
                    let px = self.texels[t];
                    for (a, s) in acc.iter_mut().zip(&integ) {
                        for ch in 0..3 {
                            a[ch].add(px[ch] as f64 * s);
                        }
                    }
                }
                acc
            })
            .collect();
        let mut total = vec![[Neumaier::default(); 3]; n];
        for part in &partials {
            for (tk, pk) in total.iter_mut().zip(part) {
                for ch in 0..3 {
                    tk[ch].add(pk[ch].sum());
                }
            }
        }
        total
            .iter()
            .map(|t| [t[0].sum(), t[1].sum(), t[2].sum()])
            .collect()
    }

    fn moments(&self) -> &[TexelGeom] {
        self.moments.get_or_init(|| {
            (0..self.texels.len())
                .into_par_iter()
                .map(|t| {
                    let (moment, r) = match self.layout {
                        Layout::LatLong { width, height } => (
                            latlong::moment(t % width, t / width, width, height),
                            latlong::cap_radius(t / width, width, height),
                        ),
                        Layout::Cube { size } => (cube::moment(t, size), cube::cap_radius(t, size)),
                    };
                    let r = r + CAP_MARGIN;
                    TexelGeom {
                        moment,
                        centre: self.texel_direction(t),
                        sin_radius: if r < 0.5 * std::f64::consts::PI {
                            r.sin()
                        } else {
                            2.0
                        },
                    }
                })
                .collect()
        })
    }

    /// ∫_texel max(0, n·ω) dω for texel `t` and unit `n`: the clamped-cosine weight of
    /// the texel in [`EnvMap::irradiance`].
    pub fn texel_cosine_weight(&self, t: usize, n: [f64; 3]) -> f64 {
        let n = match unit(n) {
            Some(n) => n,
            None => return 0.0,
        };
        let gl = quad::Gl::new(CLIP_GL_ORDER);
        self.cosine_weight(&gl, self.moments(), t, n)
    }

    fn cosine_weight(&self, gl: &quad::Gl, geom: &[TexelGeom], t: usize, n: [f64; 3]) -> f64 {
        let g = &geom[t];
        let c = g.centre;
        let nc = n[0] * c[0] + n[1] * c[1] + n[2] * c[2];
        if nc >= g.sin_radius {
            let m = g.moment;
            return n[0] * m[0] + n[1] * m[1] + n[2] * m[2];
        }
        if nc <= -g.sin_radius {
            return 0.0;
        }
        match self.layout {
            Layout::LatLong { width, height } => {
                latlong::clipped_weight(gl, n, t % width, t / width, width, height)
            }
            Layout::Cube { size } => cube::clipped_weight(n, t, size),
        }
    }

    /// Exact ground-truth irradiance E(n) = ∫ L(ω) max(0, n·ω) dω of the piecewise-
    /// constant map, per channel. `n` is normalised first (a zero or non-finite `n` gives
    /// 0). Texels wholly above or below the horizon use the closed-form first moment
    /// ∫_t ω dω; texels the horizon crosses are clipped exactly (cube: polygon clip;
    /// lat-long: closed-form inner φ integral, adaptive outer θ integral split where the
    /// horizon meets the texel's edges). Relative error ≲ 1e-13 (see formats docs).
    pub fn irradiance(&self, n: [f64; 3]) -> [f64; 3] {
        let n = match unit(n) {
            Some(n) => n,
            None => return [0.0; 3],
        };
        let gl = quad::Gl::new(CLIP_GL_ORDER);
        let moments = self.moments();
        if let (Some(sums), Layout::LatLong { width, height }) = (self.row_sums(), self.layout) {
            return self.irradiance_rows(&gl, moments, sums, n, width, height);
        }
        self.irradiance_texelwise(&gl, moments, n)
    }

    /// The lat-long prefix sums, built once (`None` where `rows.rs` does not apply).
    fn row_sums(&self) -> Option<&rows::RowSums> {
        self.row_sums
            .get_or_init(|| match self.layout {
                Layout::LatLong { width, .. } if self.texels.len() <= rows::MAX_ROW_SUM_TEXELS => {
                    Some(rows::RowSums::new(&self.texels, self.moments(), width))
                }
                _ => None,
            })
            .as_ref()
    }

    /// [`EnvMap::irradiance`] as a sum over every texel (cube maps, large maps, and the
    /// oracle the lat-long row sums are tested against).
    fn irradiance_texelwise(&self, gl: &quad::Gl, moments: &[TexelGeom], n: [f64; 3]) -> [f64; 3] {
        let mut acc = [Neumaier::default(); 3];
        for (t, px) in self.texels.iter().enumerate() {
            if px[0] == 0.0 && px[1] == 0.0 && px[2] == 0.0 {
                continue;
            }
            let w = self.cosine_weight(gl, moments, t, n);
            if w != 0.0 {
                for ch in 0..3 {
                    acc[ch].add(px[ch] as f64 * w);
                }
            }
        }
        [acc[0].sum(), acc[1].sum(), acc[2].sum()]
    }

    /// [`EnvMap::irradiance`] for many normals, in parallel (each value is computed by
    /// one thread in a fixed order, so results do not depend on the thread count).
    pub fn irradiance_many(&self, dirs: &[[f64; 3]]) -> Vec<[f64; 3]> {
        self.irradiance_many_with(dirs, &|_, _| {})
    }

    /// [`EnvMap::irradiance_many`], calling `tick(done, total)` (from any worker thread)
    /// each time another [`IRRADIANCE_TICK`] normals are done, so a caller can show
    /// progress through a fit that takes seconds. The values do not depend on `tick`.
    pub fn irradiance_many_with(
        &self,
        dirs: &[[f64; 3]],
        tick: &(dyn Fn(usize, usize) + Sync),
    ) -> Vec<[f64; 3]> {
        let _ = self.row_sums();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let mut out = vec![[0.0; 3]; dirs.len()];
        out.par_chunks_mut(IRRADIANCE_TICK)
            .zip(dirs.par_chunks(IRRADIANCE_TICK))
            .for_each(|(o, d)| {
                for (o, &d) in o.iter_mut().zip(d) {
                    *o = self.irradiance(d);
                }
                let n = done.fetch_add(d.len(), std::sync::atomic::Ordering::Relaxed) + d.len();
                tick(n, dirs.len());
            });
        out
    }

    /// [`EnvMap::irradiance_many_with`] at the points of the cell rule `spec`, computed
    /// once per map and rule and then shared (the fit of every encoding whose bases use
    /// that rule reads the same values).
    pub(crate) fn irradiance_at_rule(
        &self,
        spec: crate::quadrature::RuleSpec,
        points: &[[f64; 3]],
        tick: &(dyn Fn(usize, usize) + Sync),
    ) -> Arc<Vec<[f64; 3]>> {
        let lock = || self.at_rules.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, v)) = lock().iter().find(|(s, _)| *s == spec) {
            return v.clone();
        }
        let v = Arc::new(self.irradiance_many_with(points, tick));
        lock().push((spec, v.clone()));
        v
    }
}

fn unit(n: [f64; 3]) -> Option<[f64; 3]> {
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        Some([n[0] / l, n[1] / l, n[2] / l])
    } else {
        None
    }
}

/// Unit directions of the texel centres of a `width`×`height` lat-long map, row-major
/// (row 0 at +y), with the same centres as [`EnvMap::texel_direction`].
pub fn latlong_directions(width: usize, height: usize) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(width.saturating_mul(height));
    for j in 0..height {
        for i in 0..width {
            out.push(latlong::centre(i, j, width, height));
        }
    }
    out
}

fn check_image_args(path: &Path, width: usize, height: usize, len: usize) -> Result<(u32, u32)> {
    let arg = Path::new("<argument>");
    if width == 0 || height == 0 || width.checked_mul(height) != Some(len) {
        return Err(Error::input(
            arg,
            format!("image for {}", path.display()),
            format!("{width}×{height} values"),
            format!("{len}"),
        ));
    }
    match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) => Ok((w, h)),
        _ => Err(Error::input(
            arg,
            format!("image for {}", path.display()),
            "dimensions below 2³²",
            format!("{width}×{height}"),
        )),
    }
}

pub(crate) fn encode_png(path: &Path, w: u32, h: u32, rgb8: &[u8]) -> Result<()> {
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(rgb8, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))?;
    crate::fsio::write_atomic(path, &bytes)
}

/// sRGB transfer of a linear value in [0, 1] to 8 bits.
pub(crate) fn srgb8(v: f32) -> u8 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Writes linear RGB as an 8-bit sRGB PNG: each value is scaled by 2^`exposure`,
/// clamped to [0, 1] (non-finite → 0) and sRGB-encoded. Row 0 is the top row.
pub fn write_latlong_png(
    path: &Path,
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    exposure: f32,
) -> Result<()> {
    let (w, h) = check_image_args(path, width, height, rgb.len())?;
    let scale = exposure.exp2();
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|p| p.map(|v| srgb8(v * scale)))
        .collect();
    encode_png(path, w, h, &bytes)
}

/// Control points of the false-colour ramp (sRGB, evenly spaced from 0 to `max`):
/// black → blue → cyan → green → yellow → red → white.
const HEAT_RAMP: [[f32; 3]; 7] = [
    [0.0, 0.0, 0.0],
    [0.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
    [0.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 1.0],
];

/// The false colour (sRGB, 8 bits) of `value` on a ramp from 0 to `max`; values below 0
/// take the colour of 0, above `max` that of `max`; NaN is magenta.
pub fn heat_colour(value: f32, max: f32) -> [u8; 3] {
    if value.is_nan() || max.is_nan() {
        return [255, 0, 255];
    }
    let t = if max > 0.0 {
        (value / max).clamp(0.0, 1.0)
    } else if value > 0.0 {
        1.0
    } else {
        0.0
    };
    let x = t * (HEAT_RAMP.len() - 1) as f32;
    let k = (x.floor() as usize).min(HEAT_RAMP.len() - 2);
    let f = x - k as f32;
    let (a, b) = (HEAT_RAMP[k], HEAT_RAMP[k + 1]);
    [0, 1, 2].map(|c| ((a[c] + f * (b[c] - a[c])) * 255.0 + 0.5) as u8)
}

/// Writes a false-colour heat map of `values` (row-major, row 0 at the top) as a PNG,
/// using [`heat_colour`] with the ramp's top at `max`.
pub fn write_heatmap_png(
    path: &Path,
    width: usize,
    height: usize,
    values: &[f32],
    max: f32,
) -> Result<()> {
    let (w, h) = check_image_args(path, width, height, values.len())?;
    let bytes: Vec<u8> = values.iter().flat_map(|&v| heat_colour(v, max)).collect();
    encode_png(path, w, h, &bytes)
}
