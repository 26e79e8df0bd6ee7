//! Probe data model ([`ProbeSet`], [`ProbeVolume`]); the SH conventions engines store
//! probes in are in `convention.rs`, re-exported here.
//!
//! A [`ProbeSet`] is a list of probes, each `coeffs_per_probe` `f32` values of one
//! encoding (probe-major; for RGB bases coefficient-major with rgb interleaved:
//! `c0.r c0.g c0.b c1.r ...`). A [`ProbeVolume`] is a probe set on a regular grid.
//!
//! # Canonical SH
//! Radiance `L_k` on the real orthonormal SH of [`crate::sh`] (Condon–Shortley phase,
//! index `k = l*l + l + m`, polar axis z of the formula), in a right-handed, y-up world
//! frame, unscaled. Units are those of the source data (radiance of the HDR map, baked
//! exposure units, ...): no unit conversion happens here.
//!
//! # Stored value of a [`Convention`]
//! Starting from canonical `L` (one colour channel, one probe):
//! 1. frame: `L_F = D(Mᵀ) L`, where `M` = [`Frame::to_canonical`] maps a direction in
//!    the frame to canonical (`d_c = M d_F`) and `D` is [`crate::sh::rotation`], so
//!    `f_F(d_F) = f(M d_F)`;
//! 2. signal: irradiance stores `E_k = Â_l L_k` ([`crate::sh::irradiance_factor`]);
//! 3. basis: [`BasisScale::Orthonormal`] with `cs_phase == false` stores `s_k x_k`,
//!    `s_k = (−1)^m` (the spec's SH3 pattern `(+,−,+,−,+,−,+,−,+)`: the CS phase of
//!    the real SH is `(−1)^m` on both the `cos mφ` (m > 0) and `sin |m|φ` (m < 0)
//!    functions, and nothing for m = 0); [`BasisScale::Polynomial`] stores the
//!    coefficients `x_k K_k` of the monomials `P_k = Y_k / K_k` (Sloan's "pre-scaled"
//!    packing; SH order ≤ 3 only; independent of the CS phase because `P_k` carries
//!    no sign convention);
//! 4. scale: the stored value is `scale ×` the above (e.g. `1/π`).
//!
//! Reading inverts each step exactly (irradiance → radiance divides by `Â_l`, and fails
//! for bands with `Â_l = 0` that hold non-zero data).
//!
//! # Frames
//! [`Handedness::Left`] means the right-handed frame with the same up axis, mirrored in
//! x (`d_c = (−x, y, z)` for y-up). This is the mirror Filament's `cmgen` applies by
//! default and the one glTF importers use for left-handed engines (UnityGLTF, FBX into
//! Unity, Babylon's glTF loader root node); a mirror in z differs from it by a rotation
//! of 180° about y. [`UpAxis::Z`] right-handed maps `(x, y, z)` to `(x, z, −y)` (a
//! rotation of −90° about x, as Blender → glTF); z-up left-handed is that rotation after
//! the x mirror: `(−x, z, −y)`. Every change is applied as an exact SH rotation
//! ([`crate::sh::rotation`], which handles reflections); a test checks that the x
//! mirror equals the spec's sign rule (negate k = 3, 4, 7).

use crate::encoding::Encoding;
use crate::error::{Error, Location, Result};
use std::path::Path;

mod convention;

#[cfg(test)]
use convention::mat_vec;
pub use convention::{
    cs_sign, polynomial_basis, polynomial_constants, AxisOrder, BasisScale, Convention, Frame,
    Handedness, Signal, UpAxis,
};
pub(crate) use convention::{mat_mul, transpose, ShConverter};

pub use crate::error::NonFinitePolicy;

/// A list of probes of one encoding.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeSet {
    /// The encoding (`sh3`, `ambient-cube`, `ad-rbf`, ...); SH up to order
    /// [`crate::names::MAX_STORED_SH_ORDER`].
    pub encoding: Encoding,
    /// How the coefficients are stored.
    pub convention: Convention,
    /// Probe-major coefficients, `coeffs_per_probe` per probe.
    pub coeffs: Vec<f32>,
    /// Values per probe (`3 n²` for RGB SH of order n).
    pub coeffs_per_probe: usize,
    /// World positions of the probes, in `convention.frame`, if known.
    pub positions: Option<Vec<[f32; 3]>>,
}

/// The encoding argument of [`ProbeSet::new`]: an [`Encoding`], or its name (text is
/// parsed once, here, by [`Encoding::from_name`]).
pub trait IntoEncoding {
    /// The encoding, or the error naming the known ones.
    fn into_encoding(self) -> Result<Encoding>;
}

impl IntoEncoding for Encoding {
    fn into_encoding(self) -> Result<Encoding> {
        Ok(self)
    }
}

impl IntoEncoding for &Encoding {
    fn into_encoding(self) -> Result<Encoding> {
        Ok(self.clone())
    }
}

impl IntoEncoding for &str {
    fn into_encoding(self) -> Result<Encoding> {
        Encoding::from_name(self)
    }
}

impl IntoEncoding for &String {
    fn into_encoding(self) -> Result<Encoding> {
        Encoding::from_name(self)
    }
}

impl IntoEncoding for String {
    fn into_encoding(self) -> Result<Encoding> {
        Encoding::from_name(&self)
    }
}

/// The error naming the encodings probe data may be stored in.
fn not_stored(name: &str) -> Error {
    Error::UnknownName {
        kind: "encoding",
        name: name.to_string(),
        known: crate::names::stored_encoding_names(),
    }
}

/// Values per probe of `encoding` if probe data may be stored in it (SH up to order
/// [`crate::names::MAX_STORED_SH_ORDER`], every other encoding), else the error naming
/// the encodings that may.
pub(crate) fn stored_coeffs(encoding: &Encoding) -> Result<usize> {
    match encoding.sh_order() {
        Some(o) if o > crate::names::MAX_STORED_SH_ORDER => Err(not_stored(encoding.name())),
        _ => Ok(encoding.coeffs_per_probe()),
    }
}

/// The SH order of an `shN` encoding name (`sh1`..`sh9`), if it is one.
pub fn sh_order(encoding: &str) -> Option<usize> {
    let n = encoding.strip_prefix("sh")?;
    if n.len() != 1 {
        return None;
    }
    let d = n.as_bytes()[0];
    (b'1'..=b'9').contains(&d).then_some((d - b'0') as usize)
}

/// The SH encoding of order `order` (`sh3` for 3), `1..=`[`crate::names::MAX_SH_ORDER`].
pub fn sh_encoding(order: usize) -> Encoding {
    Encoding::rgb(crate::basis::Basis::sh(order))
}

/// Checks `v` for NaN/Inf: rejects naming `source`, probe and coefficient, or zeroes
/// and counts, per `policy`.
pub(crate) fn sanitize(
    v: &mut [f32],
    per_probe: usize,
    source: &Path,
    what: &str,
    policy: NonFinitePolicy,
) -> Result<usize> {
    match policy.apply(v) {
        Ok(replaced) => Ok(replaced as usize),
        Err((i, x)) => {
            let (p, c) = (i / per_probe.max(1), i % per_probe.max(1));
            Err(Error::NonFinite {
                at: Location::new(source, format!("probe {p}, {what} {c}")),
                found: format!("{x}"),
            })
        }
    }
}

impl ProbeSet {
    /// A validated probe set (non-finite values rejected; errors name `<memory>`).
    pub fn new(
        encoding: impl IntoEncoding,
        convention: Convention,
        coeffs: Vec<f32>,
        coeffs_per_probe: usize,
        positions: Option<Vec<[f32; 3]>>,
    ) -> Result<Self> {
        Self::new_checked(
            encoding,
            convention,
            coeffs,
            coeffs_per_probe,
            positions,
            Path::new("<memory>"),
            NonFinitePolicy::Reject,
        )
        .map(|(s, _)| s)
    }

    /// A validated probe set read from `source`: the encoding is known and
    /// `coeffs_per_probe` matches it, the coefficient count is a whole number of probes,
    /// positions (if any) are one per probe, and values are finite unless `policy`
    /// replaces them. Returns the set and the number of replaced values.
    pub fn new_checked(
        encoding: impl IntoEncoding,
        convention: Convention,
        mut coeffs: Vec<f32>,
        coeffs_per_probe: usize,
        mut positions: Option<Vec<[f32; 3]>>,
        source: &Path,
        policy: NonFinitePolicy,
    ) -> Result<(Self, usize)> {
        let encoding = encoding.into_encoding().map_err(|e| match e {
            Error::UnknownName { name, .. } => not_stored(&name),
            e => e,
        })?;
        let n = stored_coeffs(&encoding)?;
        if n != coeffs_per_probe {
            return Err(Error::input(
                source,
                "coefficients per probe",
                format!("{n} values per probe for encoding {}", encoding.name()),
                format!("{coeffs_per_probe}"),
            ));
        }
        if convention.basis == BasisScale::Polynomial && encoding.sh_order().is_none_or(|o| o > 3) {
            return Err(Error::input(
                source,
                "convention",
                "pre-scaled (polynomial) coefficients only for sh1..sh3",
                encoding.name(),
            ));
        }
        let check_scale = convention.check();
        check_scale.map_err(|_| {
            Error::input(
                source,
                "convention scale",
                "a finite, non-zero scale",
                format!("{}", convention.scale),
            )
        })?;
        if !coeffs.len().is_multiple_of(coeffs_per_probe) {
            return Err(Error::input(
                source,
                format!("value {}", coeffs.len()),
                format!("a multiple of {coeffs_per_probe} coefficients (whole probes)"),
                format!("{} values", coeffs.len()),
            ));
        }
        let count = coeffs.len() / coeffs_per_probe;
        let mut replaced = sanitize(&mut coeffs, coeffs_per_probe, source, "coefficient", policy)?;
        if let Some(p) = positions.as_mut() {
            if p.len() != count {
                return Err(Error::input(
                    source,
                    "positions",
                    format!("{count} positions (one per probe)"),
                    format!("{}", p.len()),
                ));
            }
            let flat = p.as_flattened_mut();
            replaced += sanitize(flat, 3, source, "position component", policy)?;
        }
        Ok((
            ProbeSet {
                encoding,
                convention,
                coeffs,
                coeffs_per_probe,
                positions,
            },
            replaced,
        ))
    }

    /// Number of probes.
    pub fn probe_count(&self) -> usize {
        self.coeffs
            .len()
            .checked_div(self.coeffs_per_probe)
            .unwrap_or(0)
    }

    /// The coefficients of probe `i` (panics if out of range, like slice indexing).
    pub fn probe(&self, i: usize) -> &[f32] {
        &self.coeffs[i * self.coeffs_per_probe..(i + 1) * self.coeffs_per_probe]
    }

    /// SH order of the encoding, if it is `shN`.
    pub fn sh_order(&self) -> Option<usize> {
        self.encoding.sh_order()
    }

    /// This set in canonical SH (radiance, CS, y-up right-handed, scale 1), exactly;
    /// positions are mapped into the canonical frame. Errors for non-SH encodings and
    /// for irradiance data in bands with `Â_l = 0`.
    pub fn to_canonical_sh(&self) -> Result<ProbeSet> {
        self.convert(&Convention::canonical())
    }

    /// This set (canonical or not) re-expressed in `convention`, exactly; positions are
    /// mapped into `convention.frame`.
    pub fn from_canonical_sh(&self, convention: &Convention) -> Result<ProbeSet> {
        self.convert(convention)
    }

    /// Re-expresses SH coefficients stored in `self.convention` in `to`.
    pub fn convert(&self, to: &Convention) -> Result<ProbeSet> {
        let order = self.sh_order().ok_or_else(|| {
            Error::Unsupported(format!(
                "SH convention conversion of non-SH encoding {}",
                self.encoding.name()
            ))
        })?;
        to.check()?;
        if to.basis == BasisScale::Polynomial && order > 3 {
            return Err(Error::Unsupported(format!(
                "pre-scaled (polynomial) coefficients of SH order {order} (only up to 3)"
            )));
        }
        let conv = ShConverter::new(order, &self.convention, to)?;
        let mut out = self.coeffs.clone();
        for (p, probe) in out.chunks_exact_mut(self.coeffs_per_probe).enumerate() {
            conv.apply(probe, p)?;
        }
        let positions = self.positions.as_ref().map(|ps| {
            ps.iter()
                .map(|&q| {
                    to.frame
                        .point_from_canonical(self.convention.frame.point_to_canonical(q))
                })
                .collect()
        });
        Ok(ProbeSet {
            encoding: self.encoding.clone(),
            convention: *to,
            coeffs: out,
            coeffs_per_probe: self.coeffs_per_probe,
            positions,
        })
    }
}

/// A probe set on a regular grid.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeVolume {
    /// The probes, in `axis_order`.
    pub set: ProbeSet,
    /// Grid size (x, y, z).
    pub dims: [u32; 3],
    /// World position of probe (0, 0, 0), in `set.convention.frame`.
    pub origin: [f32; 3],
    /// Distance between neighbouring probes along x, y, z.
    pub spacing: [f32; 3],
    /// Order of probes in the flat arrays.
    pub axis_order: AxisOrder,
    /// Validity per probe (same order).
    pub valid: Vec<bool>,
}

/// `dims[0]·dims[1]·dims[2]` if it fits in `usize`, else `None`.
pub fn grid_count(dims: [u32; 3]) -> Option<usize> {
    (dims[0] as usize)
        .checked_mul(dims[1] as usize)?
        .checked_mul(dims[2] as usize)
}

impl ProbeVolume {
    /// A validated volume: dims multiply to the probe count and the validity count,
    /// origin and spacing are finite, spacing positive. Errors name `source`.
    pub fn new(
        set: ProbeSet,
        dims: [u32; 3],
        origin: [f32; 3],
        spacing: [f32; 3],
        axis_order: AxisOrder,
        valid: Vec<bool>,
        source: &Path,
    ) -> Result<Self> {
        let count = grid_count(dims).ok_or_else(|| {
            Error::input(
                source,
                "dims",
                "a grid that fits in memory",
                format!("{dims:?}"),
            )
        })?;
        if count != set.probe_count() {
            return Err(Error::input(
                source,
                "dims",
                format!(
                    "dims {dims:?} = {count} probes, matching the payload's {} probes",
                    set.probe_count()
                ),
                format!("{count} probes"),
            ));
        }
        if valid.len() != count {
            return Err(Error::input(
                source,
                "validity",
                format!("{count} validity flags"),
                format!("{}", valid.len()),
            ));
        }
        if origin.iter().any(|v| !v.is_finite()) {
            return Err(Error::input(
                source,
                "origin",
                "finite numbers",
                format!("{origin:?}"),
            ));
        }
        if spacing.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(Error::input(
                source,
                "spacing",
                "finite positive numbers",
                format!("{spacing:?}"),
            ));
        }
        Ok(ProbeVolume {
            set,
            dims,
            origin,
            spacing,
            axis_order,
            valid,
        })
    }

    /// Number of probes.
    pub fn probe_count(&self) -> usize {
        self.valid.len()
    }

    /// Number of valid probes.
    pub fn valid_count(&self) -> usize {
        self.valid.iter().filter(|v| **v).count()
    }

    /// The volume in canonical SH and the canonical frame (see [`ProbeVolume::convert`]).
    pub fn to_canonical_sh(&self) -> Result<ProbeVolume> {
        self.convert(&Convention::canonical())
    }

    /// The volume re-expressed in `convention` (see [`ProbeVolume::convert`]).
    pub fn from_canonical_sh(&self, convention: &Convention) -> Result<ProbeVolume> {
        self.convert(convention)
    }

    /// Re-expresses the volume in `to`: the coefficients exactly ([`ProbeSet::convert`]),
    /// and, when the frame changes, the grid too. Frame changes are signed axis
    /// permutations, so the grid stays a grid: new axis `a` is old axis `σ(a)` (its
    /// dims and spacing), reversed when the sign is negative (origin moved to the far
    /// end, mapped); probes are reordered to keep `axis_order` and validity follows.
    pub fn convert(&self, to: &Convention) -> Result<ProbeVolume> {
        let set = self.set.convert(to)?;
        let from_frame = self.set.convention.frame;
        if from_frame == to.frame {
            return Ok(ProbeVolume {
                set,
                ..self.clone()
            });
        }
        // p_to = R p_from with R = M_toᵀ M_from (a signed permutation).
        let r = mat_mul(
            &transpose(&to.frame.to_canonical()),
            &from_frame.to_canonical(),
        );
        let mut sigma = [0usize; 3];
        let mut sign = [1i8; 3];
        for a in 0..3 {
            let col = (0..3).find(|&b| r[a][b] != 0.0).unwrap_or(a);
            sigma[a] = col;
            sign[a] = if r[a][col] < 0.0 { -1 } else { 1 };
        }
        let dims = [0, 1, 2].map(|a| self.dims[sigma[a]]);
        let spacing = [0, 1, 2].map(|a| self.spacing[sigma[a]]);
        let origin = [0, 1, 2].map(|a| {
            let b = sigma[a];
            let o = self.origin[b] as f64;
            if sign[a] > 0 {
                o as f32
            } else {
                let far = o + (self.dims[b].saturating_sub(1)) as f64 * self.spacing[b] as f64;
                (-far) as f32
            }
        });
        let cpp = set.coeffs_per_probe;
        let mut coeffs = vec![0f32; set.coeffs.len()];
        let mut valid = vec![false; self.valid.len()];
        let mut positions = set.positions.as_ref().map(|p| vec![[0f32; 3]; p.len()]);
        for z in 0..self.dims[2] {
            for y in 0..self.dims[1] {
                for x in 0..self.dims[0] {
                    let old = [x, y, z];
                    let i = self.axis_order.index(self.dims, x, y, z);
                    let new = [0, 1, 2].map(|a| {
                        let b = sigma[a];
                        if sign[a] > 0 {
                            old[b]
                        } else {
                            self.dims[b] - 1 - old[b]
                        }
                    });
                    let j = self.axis_order.index(dims, new[0], new[1], new[2]);
                    coeffs[j * cpp..(j + 1) * cpp].copy_from_slice(set.probe(i));
                    valid[j] = self.valid[i];
                    if let (Some(np), Some(op)) = (positions.as_mut(), set.positions.as_ref()) {
                        np[j] = op[i];
                    }
                }
            }
        }
        Ok(ProbeVolume {
            set: ProbeSet {
                coeffs,
                positions,
                ..set
            },
            dims,
            origin,
            spacing,
            axis_order: self.axis_order,
            valid,
        })
    }

    /// World position of grid cell `(x, y, z)` in the volume's frame.
    pub fn position(&self, x: u32, y: u32, z: u32) -> [f32; 3] {
        let g = [x, y, z];
        [0, 1, 2].map(|a| (self.origin[a] as f64 + g[a] as f64 * self.spacing[a] as f64) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sh;
    use std::f64::consts::PI;

    /// f32 storage of O(1) values, after a handful of f64 operations.
    const F32_TOL: f64 = 1e-5;

    fn dirs() -> Vec<[f64; 3]> {
        (0..40)
            .map(|i| {
                let t = i as f64 * 0.61 + 0.2;
                let z = (t * 1.7).sin() * 0.98;
                let r = (1.0 - z * z).sqrt();
                [r * (t * 2.3).cos(), r * (t * 2.3).sin(), z]
            })
            .collect()
    }

    fn sample_l(order: usize) -> Vec<f32> {
        (0..3 * sh::len(order))
            .map(|i| ((i as f64 * 0.77).sin() * 0.8 + if i < 3 { 2.0 } else { 0.0 }) as f32)
            .collect()
    }

    /// Radiance of canonical coefficients at canonical direction d, channel ch.
    fn radiance(order: usize, c: &[f32], d: [f64; 3], ch: usize) -> f64 {
        let mut y = vec![0.0; sh::len(order)];
        sh::eval(order, d, &mut y);
        (0..y.len()).map(|k| c[3 * k + ch] as f64 * y[k]).sum()
    }

    #[test]
    fn polynomial_constants_match_sh_eval() {
        let k = polynomial_constants();
        for d in dirs() {
            let mut y = [0.0; 9];
            sh::eval(3, d, &mut y);
            let p = polynomial_basis(d);
            for i in 0..9 {
                assert!((y[i] - k[i] * p[i]).abs() < 1e-12, "k={i}");
            }
        }
    }

    #[test]
    fn cs_sign_matches_spec_pattern_and_sh_definition() {
        let spec = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0];
        for (k, s) in spec.iter().enumerate() {
            assert_eq!(cs_sign(k), *s, "k={k}");
        }
        // sign(K_k) is the CS sign for order 3.
        for (k, kc) in polynomial_constants().iter().enumerate() {
            assert_eq!(kc.signum(), cs_sign(k));
        }
        // Higher orders: no-CS Y_lm for m > 0 is N P_l^m cos(mφ) with positive P_l^m,
        // so at φ = 0, θ small (x > 0 small, z > 0) the no-CS cos functions are positive;
        // the CS function times s_k must be positive too.
        let order = 6;
        let mut y = vec![0.0; sh::len(order)];
        let d = [0.3f64, 0.0, (1.0f64 - 0.09).sqrt()];
        sh::eval(order, d, &mut y);
        for l in 1..order {
            for m in 1..=l as i64 {
                let k = sh::index(l, m);
                assert!(
                    y[k] * cs_sign(k) > 0.0,
                    "l={l} m={m}: {} * {}",
                    y[k],
                    cs_sign(k)
                );
            }
        }
    }

    #[test]
    fn x_mirror_rotation_equals_spec_sign_flips() {
        // The spec: mirroring x negates k = 3, 4, 7; y negates 1, 4, 5; z negates 2, 5, 7.
        let cases: [([f64; 3], [usize; 3]); 3] = [
            ([-1.0, 1.0, 1.0], [3, 4, 7]),
            ([1.0, -1.0, 1.0], [1, 4, 5]),
            ([1.0, 1.0, -1.0], [2, 5, 7]),
        ];
        for (diag, neg) in cases {
            let m = [
                [diag[0], 0.0, 0.0],
                [0.0, diag[1], 0.0],
                [0.0, 0.0, diag[2]],
            ];
            let d = sh::rotation(3, m);
            for a in 0..9 {
                for b in 0..9 {
                    let want = if a != b {
                        0.0
                    } else if neg.contains(&a) {
                        -1.0
                    } else {
                        1.0
                    };
                    assert!((d[a * 9 + b] - want).abs() < 1e-12, "{diag:?} {a} {b}");
                }
            }
        }
        // And the Y_UP_LEFT frame uses exactly the x mirror.
        let from = Convention {
            frame: Frame::Y_UP_LEFT,
            ..Convention::canonical()
        };
        let l = sample_l(3);
        let set = ProbeSet::new("sh3", from, l.clone(), 27, None).unwrap();
        let c = set.to_canonical_sh().unwrap();
        for k in 0..9 {
            let s = if [3, 4, 7].contains(&k) { -1.0 } else { 1.0 };
            for ch in 0..3 {
                let i = 3 * k + ch;
                assert!((c.coeffs[i] as f64 - s * l[i] as f64).abs() < F32_TOL);
            }
        }
    }

    #[test]
    fn frame_change_matches_direct_evaluation() {
        for frame in [
            Frame::Y_UP_LEFT,
            Frame::Z_UP_RIGHT,
            Frame::Z_UP_LEFT,
            Frame::Y_UP_RIGHT,
        ] {
            let m = frame.to_canonical();
            // M is orthogonal.
            let mtm = mat_mul(&transpose(&m), &m);
            for (i, row) in mtm.iter().enumerate() {
                for (j, v) in row.iter().enumerate() {
                    assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-15);
                }
            }
            let order = 4;
            let stored = sample_l(order);
            let conv = Convention {
                frame,
                ..Convention::canonical()
            };
            let set = ProbeSet::new("sh4", conv, stored.clone(), 48, None).unwrap();
            let c = set.to_canonical_sh().unwrap();
            for d in dirs() {
                // f_c(d) = f_F(Mᵀ d).
                let df = mat_vec(&transpose(&m), d);
                for ch in 0..3 {
                    let want = radiance(order, &stored, df, ch);
                    let got = radiance(order, &c.coeffs, d, ch);
                    assert!((want - got).abs() < F32_TOL * 10.0, "{frame:?}");
                }
            }
        }
        // z-up right-handed: the z-up up vector maps to canonical +y.
        let up = Frame::Z_UP_RIGHT.point_to_canonical([0.0, 0.0, 1.0]);
        assert_eq!(up, [0.0, 1.0, 0.0]);
    }

    #[test]
    fn prescaled_matches_definition() {
        // u_k = L_k Â_l K_k / π, and E/π = Σ u_k P_k equals Σ Â L Y / π.
        let l = sample_l(3);
        let set = ProbeSet::new("sh3", Convention::canonical(), l.clone(), 27, None).unwrap();
        let u = set
            .from_canonical_sh(&Convention::prescaled(Frame::Y_UP_RIGHT))
            .unwrap();
        let kc = polynomial_constants();
        for k in 0..9 {
            let a = sh::irradiance_factor(sh::band_of(k).0);
            for ch in 0..3 {
                let want = l[3 * k + ch] as f64 * a * kc[k] / PI;
                assert!((u.coeffs[3 * k + ch] as f64 - want).abs() < F32_TOL);
            }
        }
        for d in dirs() {
            let p = polynomial_basis(d);
            let mut y = [0.0; 9];
            sh::eval(3, d, &mut y);
            let e: f64 = (0..9)
                .map(|k| sh::irradiance_factor(sh::band_of(k).0) * l[3 * k] as f64 * y[k])
                .sum();
            let f: f64 = (0..9).map(|k| u.coeffs[3 * k] as f64 * p[k]).sum();
            assert!((e / PI - f).abs() < F32_TOL);
        }
        let back = u.to_canonical_sh().unwrap();
        for (a, b) in back.coeffs.iter().zip(&l) {
            assert!((a - b).abs() < F32_TOL as f32);
        }
    }

    #[test]
    fn round_trip_every_convention() {
        let l = sample_l(3);
        let set = ProbeSet::new("sh3", Convention::canonical(), l.clone(), 27, None).unwrap();
        for signal in [Signal::Radiance, Signal::Irradiance] {
            for cs_phase in [true, false] {
                for frame in [
                    Frame::Y_UP_RIGHT,
                    Frame::Y_UP_LEFT,
                    Frame::Z_UP_RIGHT,
                    Frame::Z_UP_LEFT,
                ] {
                    for basis in [BasisScale::Orthonormal, BasisScale::Polynomial] {
                        let c = Convention {
                            signal,
                            scale: 0.25,
                            cs_phase,
                            frame,
                            basis,
                        };
                        let there = set.from_canonical_sh(&c).unwrap();
                        let back = there.to_canonical_sh().unwrap();
                        for (a, b) in back.coeffs.iter().zip(&l) {
                            assert!((a - b).abs() < F32_TOL as f32, "{c:?}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn no_cs_flips_odd_m() {
        let l = sample_l(3);
        let set = ProbeSet::new("sh3", Convention::canonical(), l.clone(), 27, None).unwrap();
        let c = Convention {
            cs_phase: false,
            ..Convention::canonical()
        };
        let t = set.from_canonical_sh(&c).unwrap();
        for k in 0..9 {
            let s = if [1, 3, 5, 7].contains(&k) { -1.0 } else { 1.0 };
            assert_eq!(t.coeffs[3 * k], s * l[3 * k]);
        }
    }

    #[test]
    fn irradiance_with_data_in_null_band_fails() {
        // Order 4: band 3 has Â_3 = 0.
        let mut v = vec![0.0f32; 48];
        v[0] = 1.0;
        let c = Convention {
            signal: Signal::Irradiance,
            ..Convention::canonical()
        };
        let ok = ProbeSet::new("sh4", c, v.clone(), 48, None).unwrap();
        assert!(ok.to_canonical_sh().is_ok());
        v[3 * 10 + 1] = 0.5;
        let bad = ProbeSet::new("sh4", c, v, 48, None).unwrap();
        let e = bad.to_canonical_sh().unwrap_err().to_string();
        assert!(e.contains("band 3"), "{e}");
    }

    #[test]
    fn validation() {
        let c = Convention::canonical();
        assert!(ProbeSet::new("sh3", c, vec![0.0; 26], 27, None).is_err());
        assert!(ProbeSet::new("sh3", c, vec![0.0; 27], 26, None).is_err());
        assert!(ProbeSet::new("sh10", c, vec![0.0; 300], 300, None).is_err());
        assert!(ProbeSet::new("sg12", c, vec![0.0; 36], 36, None).is_ok());
        assert!(ProbeSet::new("ad-ycocg", c, vec![0.0; 60], 60, None).is_ok());
        // Every non-SH encoding the converter writes can be stored, at its own size.
        for (name, n) in [
            ("ad-linear-sbb", 36),
            ("sg12:8", 36),
            ("sg5", 15),
            ("ad-rbf-talk", 36),
            ("ad-rgb", 108),
            ("ad-ycocg-sbb", 60),
        ] {
            assert_eq!(
                crate::encoding::Encoding::from_name(name)
                    .unwrap()
                    .coeffs_per_probe(),
                n
            );
            assert!(
                ProbeSet::new(name, c, vec![0.0; n], n, None).is_ok(),
                "{name}"
            );
            assert!(ProbeSet::new(name, c, vec![0.0; n + 3], n + 3, None).is_err());
        }
        for name in ["sg0", "sg", "sg12:", "bogus", "sh0"] {
            assert!(
                ProbeSet::new(name, c, vec![0.0; 36], 36, None).is_err(),
                "{name}"
            );
        }
        assert!(ProbeSet::new("sh3", c, vec![0.0; 54], 27, Some(vec![[0.0; 3]])).is_err());
        let mut v = vec![0.0f32; 54];
        v[30] = f32::NAN;
        let e = ProbeSet::new("sh3", c, v.clone(), 27, None).unwrap_err();
        assert!(e.to_string().contains("probe 1, coefficient 3"), "{e}");
        let (s, n) =
            ProbeSet::new_checked("sh3", c, v, 27, None, Path::new("x"), NonFinitePolicy::Zero)
                .unwrap();
        assert_eq!(n, 1);
        assert_eq!(s.coeffs[30], 0.0);
        let set = ProbeSet::new("sh3", c, vec![0.0; 54], 27, None).unwrap();
        let p = Path::new("v");
        assert!(ProbeVolume::new(
            set.clone(),
            [2, 1, 1],
            [0.0; 3],
            [1.0; 3],
            AxisOrder::Xyz,
            vec![true; 2],
            p
        )
        .is_ok());
        assert!(ProbeVolume::new(
            set.clone(),
            [3, 1, 1],
            [0.0; 3],
            [1.0; 3],
            AxisOrder::Xyz,
            vec![true; 3],
            p
        )
        .is_err());
        assert!(ProbeVolume::new(
            set,
            [1 << 20; 3],
            [0.0; 3],
            [1.0; 3],
            AxisOrder::Xyz,
            vec![],
            p
        )
        .is_err());
    }

    #[test]
    fn volume_frame_change_remaps_grid() {
        let dims = [3u32, 4, 2];
        let n = 24;
        let coeffs: Vec<f32> = (0..n * 27)
            .map(|i| ((i as f64) * 0.31).sin() as f32)
            .collect();
        let valid: Vec<bool> = (0..n).map(|i| i % 4 != 1).collect();
        for frame in [Frame::Z_UP_RIGHT, Frame::Y_UP_LEFT, Frame::Z_UP_LEFT] {
            let conv = Convention {
                frame,
                ..Convention::canonical()
            };
            let set = ProbeSet::new("sh3", conv, coeffs.clone(), 27, None).unwrap();
            for order in [AxisOrder::Xyz, AxisOrder::Zyx] {
                let vol = ProbeVolume::new(
                    set.clone(),
                    dims,
                    [1.0, -2.0, 0.5],
                    [0.5, 0.25, 2.0],
                    order,
                    valid.clone(),
                    Path::new("v"),
                )
                .unwrap();
                let c = vol.to_canonical_sh().unwrap();
                assert_eq!(c.valid_count(), vol.valid_count());
                let m = frame.to_canonical();
                // Every old probe appears at its mapped position with the rotated function.
                for z in 0..dims[2] {
                    for y in 0..dims[1] {
                        for x in 0..dims[0] {
                            let i = order.index(dims, x, y, z);
                            let p = vol.position(x, y, z).map(|v| v as f64);
                            let pc = mat_vec(&m, p);
                            // Find the canonical grid cell at pc.
                            let g: Vec<u32> = (0..3)
                                .map(|a| {
                                    let t = (pc[a] - c.origin[a] as f64) / c.spacing[a] as f64;
                                    assert!((t - t.round()).abs() < 1e-5, "{frame:?} off-grid {t}");
                                    t.round() as u32
                                })
                                .collect();
                            let j = order.index(c.dims, g[0], g[1], g[2]);
                            assert_eq!(c.valid[j], vol.valid[i]);
                            for d in dirs() {
                                let df = mat_vec(&transpose(&m), d);
                                for ch in 0..3 {
                                    let want = radiance(3, vol.set.probe(i), df, ch);
                                    let got = radiance(3, c.set.probe(j), d, ch);
                                    assert!((want - got).abs() < F32_TOL * 10.0);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
