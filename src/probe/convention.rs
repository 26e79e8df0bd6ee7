//! The SH conventions engines store probes in: what the coefficients represent
//! ([`Signal`]), the world frame ([`Frame`]: handedness and up axis), the basis scaling
//! ([`BasisScale`]: orthonormal with or without the Condon–Shortley phase, or Sloan's
//! pre-scaled polynomials), the scale, and the exact conversion between any two of them
//! (`ShConverter`). The stored value of a convention is defined in the [`super`] docs
//! ("Stored value of a Convention").

use crate::error::{Error, Result};
use crate::sh;

/// What the coefficients represent.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Signal {
    /// Incident radiance `L`.
    Radiance,
    /// Irradiance `E = Â_l L` (clamped-cosine convolution).
    Irradiance,
}

/// Handedness of the world frame the SH directions live in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Handedness {
    /// Right-handed.
    Right,
    /// Left-handed: the right-handed frame mirrored in x (see the module docs).
    Left,
}

/// The up axis of the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UpAxis {
    /// y up.
    Y,
    /// z up.
    Z,
}

/// A world frame. Canonical: y-up, right-handed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Frame {
    /// The up axis.
    pub up: UpAxis,
    /// The handedness.
    pub handedness: Handedness,
}

impl Frame {
    /// y-up, right-handed (canonical; glTF, three.js, Filament without mirror, Godot).
    pub const Y_UP_RIGHT: Frame = Frame {
        up: UpAxis::Y,
        handedness: Handedness::Right,
    };
    /// y-up, left-handed (Unity, Babylon; Filament's default x mirror).
    pub const Y_UP_LEFT: Frame = Frame {
        up: UpAxis::Y,
        handedness: Handedness::Left,
    };
    /// z-up, right-handed.
    pub const Z_UP_RIGHT: Frame = Frame {
        up: UpAxis::Z,
        handedness: Handedness::Right,
    };
    /// z-up, left-handed.
    pub const Z_UP_LEFT: Frame = Frame {
        up: UpAxis::Z,
        handedness: Handedness::Left,
    };

    /// The orthogonal matrix `M` (row-major, acting on column vectors) with
    /// `d_canonical = M d_frame`. Its entries are 0 or ±1.
    pub fn to_canonical(&self) -> [[f64; 3]; 3] {
        match (self.up, self.handedness) {
            (UpAxis::Y, Handedness::Right) => [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            (UpAxis::Y, Handedness::Left) => [[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            (UpAxis::Z, Handedness::Right) => [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
            (UpAxis::Z, Handedness::Left) => [[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],
        }
    }

    /// Whether this is the canonical frame.
    pub fn is_canonical(&self) -> bool {
        *self == Frame::Y_UP_RIGHT
    }

    /// Maps a position (or direction) given in this frame to canonical.
    pub fn point_to_canonical(&self, p: [f32; 3]) -> [f32; 3] {
        let m = self.to_canonical();
        let v = [p[0] as f64, p[1] as f64, p[2] as f64];
        let r = mat_vec(&m, v);
        [r[0] as f32, r[1] as f32, r[2] as f32]
    }

    /// Maps a canonical position (or direction) into this frame.
    pub fn point_from_canonical(&self, p: [f32; 3]) -> [f32; 3] {
        let m = transpose(&self.to_canonical());
        let v = [p[0] as f64, p[1] as f64, p[2] as f64];
        let r = mat_vec(&m, v);
        [r[0] as f32, r[1] as f32, r[2] as f32]
    }
}

/// How the stored coefficients are normalised (step 3 of the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BasisScale {
    /// Coefficients of the orthonormal real SH.
    Orthonormal,
    /// Coefficients of the monomials `P_k = Y_k / K_k` = (1, y, z, x, xy, yz, 3z²−1, xz,
    /// x²−y²) (Sloan's "pre-scaled" packing used by Unity and Filament). SH order ≤ 3.
    Polynomial,
}

/// How an engine stores SH: see the module docs for the exact meaning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convention {
    /// Radiance or irradiance.
    pub signal: Signal,
    /// Stored = `scale ×` quantity (e.g. `1/π`). Finite and non-zero.
    pub scale: f64,
    /// Condon–Shortley phase (ignored for [`BasisScale::Polynomial`]).
    pub cs_phase: bool,
    /// World frame of the directions.
    pub frame: Frame,
    /// Orthonormal SH or pre-scaled monomial coefficients.
    pub basis: BasisScale,
}

impl Convention {
    /// Radiance, scale 1, CS phase, y-up right-handed, orthonormal.
    pub const fn canonical() -> Self {
        Convention {
            signal: Signal::Radiance,
            scale: 1.0,
            cs_phase: true,
            frame: Frame::Y_UP_RIGHT,
            basis: BasisScale::Orthonormal,
        }
    }

    /// Sloan's pre-scaled `u_k = L_k Â_l K_k / π` (E/π = Σ u_k P_k) in `frame`.
    pub const fn prescaled(frame: Frame) -> Self {
        Convention {
            signal: Signal::Irradiance,
            scale: 1.0 / std::f64::consts::PI,
            cs_phase: true,
            frame,
            basis: BasisScale::Polynomial,
        }
    }

    /// Whether converting with this convention is the identity.
    pub fn is_canonical(&self) -> bool {
        self.signal == Signal::Radiance
            && self.scale == 1.0
            && self.cs_phase
            && self.frame.is_canonical()
            && self.basis == BasisScale::Orthonormal
    }

    pub(crate) fn check(&self) -> Result<()> {
        if !self.scale.is_finite() || self.scale == 0.0 {
            return Err(Error::input(
                "<convention>",
                "scale",
                "a finite, non-zero scale",
                format!("{}", self.scale),
            ));
        }
        Ok(())
    }
}

impl Default for Convention {
    fn default() -> Self {
        Convention::canonical()
    }
}

/// Order of probes in a volume's flat arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AxisOrder {
    /// x fastest: `index = x + dims[0]·(y + dims[1]·z)`.
    Xyz,
    /// z fastest: `index = z + dims[2]·(y + dims[1]·x)`.
    Zyx,
}

impl AxisOrder {
    /// Flat index of grid cell `(x, y, z)` in a grid of `dims`.
    pub fn index(&self, dims: [u32; 3], x: u32, y: u32, z: u32) -> usize {
        let [nx, ny, nz] = dims.map(|d| d as usize);
        let (x, y, z) = (x as usize, y as usize, z as usize);
        match self {
            AxisOrder::Xyz => x + nx * (y + ny * z),
            AxisOrder::Zyx => z + nz * (y + ny * x),
        }
    }
}

/// `K_k = Y_k / P_k` for SH order ≤ 3 (CS-signed), from closed forms:
/// `1/(2√π)`, `√(3/4π)`, `√(15/4π)`, `√(5/16π)`, `√(15/16π)`.
pub fn polynomial_constants() -> [f64; 9] {
    use std::f64::consts::PI;
    let c0 = 0.5 / PI.sqrt();
    let c1 = (3.0 / (4.0 * PI)).sqrt();
    let c2 = (15.0 / (4.0 * PI)).sqrt();
    let c20 = (5.0 / (16.0 * PI)).sqrt();
    let c22 = (15.0 / (16.0 * PI)).sqrt();
    [c0, -c1, c1, -c1, c2, -c2, c20, -c2, c22]
}

/// The monomials `P_k(d)` = (1, y, z, x, xy, yz, 3z²−1, xz, x²−y²) for order ≤ 3.
pub fn polynomial_basis(d: [f64; 3]) -> [f64; 9] {
    let [x, y, z] = d;
    [
        1.0,
        y,
        z,
        x,
        x * y,
        y * z,
        3.0 * z * z - 1.0,
        x * z,
        x * x - y * y,
    ]
}

/// `s_k = (−1)^m`: the factor between CS and no-CS real SH coefficients.
pub fn cs_sign(k: usize) -> f64 {
    let (_, m) = sh::band_of(k);
    if m.rem_euclid(2) == 0 {
        1.0
    } else {
        -1.0
    }
}

/// Per-coefficient step from stored values (one channel) to "pre-frame" CS orthonormal
/// values: `x_k = stored_k · mul_k` for each basis/scale/signal step, band by band.
fn stored_to_cs_factors(order: usize, c: &Convention) -> Vec<f64> {
    let n = sh::len(order);
    let kc = polynomial_constants();
    (0..n)
        .map(|k| {
            let basis = match c.basis {
                BasisScale::Polynomial => 1.0 / kc[k],
                BasisScale::Orthonormal if c.cs_phase => 1.0,
                BasisScale::Orthonormal => cs_sign(k),
            };
            basis / c.scale
        })
        .collect()
}

pub(crate) fn transpose(m: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut t = [[0.0; 3]; 3];
    for (i, row) in m.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            t[j][i] = *v;
        }
    }
    t
}

pub(crate) fn mat_vec(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
        m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
        m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
    ]
}

pub(crate) fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for (i, row) in r.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// Exact conversion of SH coefficient vectors (per RGB channel) between two conventions,
/// precomputed for one order.
pub(crate) struct ShConverter {
    n: usize,
    /// stored(from) → CS orthonormal in from's frame (before the irradiance step).
    pre: Vec<f64>,
    from_irr: bool,
    /// D such that c_to_frame = D c_from_frame, or None for the identity.
    rot: Option<Vec<f64>>,
    to_irr: bool,
    /// CS orthonormal (to's frame, after the irradiance step) → stored(to).
    post: Vec<f64>,
    ahat: Vec<f64>,
}

impl ShConverter {
    pub(crate) fn new(order: usize, from: &Convention, to: &Convention) -> Result<Self> {
        from.check()?;
        to.check()?;
        let n = sh::len(order);
        let pre = stored_to_cs_factors(order, from);
        let post = stored_to_cs_factors(order, to)
            .into_iter()
            .map(|f| 1.0 / f)
            .collect();
        // f_to(d_to) = f_from(d_from) with d_from = M_fromᵀ M_to d_to, i.e. Rᵀ =
        // M_fromᵀ M_to, R = M_toᵀ M_from.
        let r = mat_mul(
            &transpose(&to.frame.to_canonical()),
            &from.frame.to_canonical(),
        );
        let identity = r == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let rot = (!identity).then(|| sh::rotation(order, r));
        let ahat = (0..n)
            .map(|k| sh::irradiance_factor(sh::band_of(k).0))
            .collect();
        // Irradiance to irradiance needs no Â_l step: the rotation is block-diagonal by
        // band, so it commutes with Â_l, and bands with Â_l = 0 pass through unrefused.
        let both_irr = from.signal == Signal::Irradiance && to.signal == Signal::Irradiance;
        Ok(ShConverter {
            n,
            pre,
            from_irr: from.signal == Signal::Irradiance && !both_irr,
            rot,
            to_irr: to.signal == Signal::Irradiance && !both_irr,
            post,
            ahat,
        })
    }

    /// Converts one probe (`3·n` interleaved rgb values, or `n` for one channel) in place.
    pub(crate) fn apply(&self, probe: &mut [f32], probe_index: usize) -> Result<()> {
        let n = self.n;
        let channels = probe.len() / n.max(1);
        let mut x = vec![0.0f64; n];
        let mut y = vec![0.0f64; n];
        for ch in 0..channels {
            for k in 0..n {
                x[k] = probe[k * channels + ch] as f64 * self.pre[k];
            }
            if self.from_irr {
                for (k, (xk, &a)) in x.iter_mut().zip(&self.ahat).enumerate() {
                    if a == 0.0 {
                        if *xk != 0.0 {
                            return Err(Error::input(
                                "<irradiance SH>",
                                format!("probe {probe_index}, coefficient {}", k * channels + ch),
                                format!(
                                    "0 (band {} has Â_l = 0: irradiance cannot hold it)",
                                    sh::band_of(k).0
                                ),
                                format!("{xk}"),
                            ));
                        }
                    } else {
                        *xk /= a;
                    }
                }
            }
            match &self.rot {
                Some(d) => {
                    for (a, ya) in y.iter_mut().enumerate() {
                        *ya = (0..n).map(|b| d[a * n + b] * x[b]).sum();
                    }
                }
                None => y.copy_from_slice(&x),
            }
            if self.to_irr {
                for (yk, a) in y.iter_mut().zip(&self.ahat) {
                    *yk *= a;
                }
            }
            for k in 0..n {
                probe[k * channels + ch] = (y[k] * self.post[k]) as f32;
            }
        }
        Ok(())
    }
}
