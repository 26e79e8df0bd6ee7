//! Colour encodings: how a probe's RGB signal is stored on the scalar bases.
//!
//! - An RGB encoding uses one scalar basis for R, G and B; its coefficients are stored
//!   coefficient-major with RGB interleaved: `c0.r c0.g c0.b c1.r …` (`3n` values). Its
//!   name is the basis name (`sh3`, `ad-rbf`, …).
//! - `ad-ycocg` (Iwanicki & Sloan 2017) stores Y = R/4 + G/2 + B/4 on the Bézier basis
//!   (`ad-rgb`, 36 coefficients) and Co = R/2 − B/2, Cg = −R/4 + G/2 − B/4 on the linear
//!   basis (`ad-linear`, 12 each); stored channel-planar: `Y[0..36] Co[0..12]
//!   Cg[0..12]` (60 values). 15 values are fetched per lookup (9 for Y, 3 + 3).
//! - `ad-ycocg-sbb` is the same with Co and Cg on `ad-linear-sbb` (the unnormalised
//!   barycentrics), the chroma basis Probulator uses for its "Ambient Dice YCoCg".
//!
//! Conversion between any two encodings is linear: [`Converter`] holds the exact
//! least-squares map (per target channel, the cross-projection of the colour-mixed
//! source channels), built from cached [`cross_projection`] matrices.

use crate::basis::Basis;
use crate::error::{Error, Result};
use crate::linalg::Mat;
use crate::names::{YCOCG, YCOCG_SBB};
use crate::projection::cross_projection;

#[cfg(target_arch = "x86_64")]
mod avx;
pub mod loss;

/// The colour space of the stored channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColorSpace {
    /// R, G, B.
    Rgb,
    /// Y, Co, Cg (`spec/ambient-dice.md` item 6).
    YCoCg,
}

impl ColorSpace {
    /// 3×3 matrix from this space to RGB (rows R, G, B).
    pub fn to_rgb(self) -> [[f64; 3]; 3] {
        match self {
            ColorSpace::Rgb => IDENTITY,
            // R = Y + Co − Cg, G = Y + Cg, B = Y − Co − Cg
            ColorSpace::YCoCg => [[1.0, 1.0, -1.0], [1.0, 0.0, 1.0], [1.0, -1.0, -1.0]],
        }
    }

    /// 3×3 matrix from RGB to this space.
    pub fn from_rgb(self) -> [[f64; 3]; 3] {
        match self {
            ColorSpace::Rgb => IDENTITY,
            // Y = R/4 + G/2 + B/4, Co = R/2 − B/2, Cg = −R/4 + G/2 − B/4
            ColorSpace::YCoCg => [[0.25, 0.5, 0.25], [0.5, 0.0, -0.5], [-0.25, 0.5, -0.25]],
        }
    }
}

const IDENTITY: [[f64; 3]; 3] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// How the three channels' coefficients are laid out in a probe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// `c0.ch0 c0.ch1 c0.ch2 c1.ch0 …` (all channels share one basis).
    Interleaved,
    /// All of channel 0, then channel 1, then channel 2.
    Planar,
}

/// A colour encoding: a colour space, a scalar basis per channel and a layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Encoding {
    name: String,
    space: ColorSpace,
    channels: [Basis; 3],
    layout: Layout,
}

/// The encodings a report compares by default, cheapest lookups first.
pub const DEFAULT_CANDIDATES: [&str; 8] = [
    "ambient-cube",
    "sh2",
    "ad-rbf",
    "sh3",
    "ad-ycocg",
    "sg12",
    "ad-rgb",
    "ad-linear",
];

/// [`DEFAULT_CANDIDATES`] as encodings.
pub fn default_candidates() -> Vec<Encoding> {
    DEFAULT_CANDIDATES
        .iter()
        .map(|n| Encoding::from_name(n).expect("the default candidates are known names"))
        .collect()
}

impl Encoding {
    /// Looks an encoding up by name (the families of [`crate::names::FAMILIES`]): the
    /// only place encoding text becomes an [`Encoding`] (readers and the command line call
    /// it where text enters).
    pub fn from_name(name: &str) -> Result<Encoding> {
        if name == YCOCG || name == YCOCG_SBB {
            let bez = Basis::from_name("ad-rgb")?;
            let chroma = if name == YCOCG {
                "ad-linear"
            } else {
                "ad-linear-sbb"
            };
            let lin = Basis::from_name(chroma)?;
            return Ok(Encoding {
                name: name.into(),
                space: ColorSpace::YCoCg,
                channels: [bez, lin.clone(), lin],
                layout: Layout::Planar,
            });
        }
        let b = Basis::from_name(name).map_err(|e| match e {
            Error::UnknownName { name, .. } => Error::UnknownName {
                kind: "encoding",
                name,
                known: crate::names::encoding_names(),
            },
            e => e,
        })?;
        Ok(Encoding::rgb(b))
    }

    /// The SH order of an `shN` encoding, if it is one.
    pub fn sh_order(&self) -> Option<usize> {
        match self.channels[0].kind() {
            crate::basis::Kind::Sh(o) if self.space == ColorSpace::Rgb => Some(*o),
            _ => None,
        }
    }

    /// The RGB encoding on basis `b`.
    pub fn rgb(b: Basis) -> Encoding {
        Encoding {
            name: b.name().to_string(),
            space: ColorSpace::Rgb,
            channels: [b.clone(), b.clone(), b],
            layout: Layout::Interleaved,
        }
    }

    /// Stable name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Colour space.
    pub fn space(&self) -> ColorSpace {
        self.space
    }

    /// Basis of channel `c`.
    pub fn channel(&self, c: usize) -> &Basis {
        &self.channels[c]
    }

    /// Layout.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Values per probe.
    pub fn coeffs_per_probe(&self) -> usize {
        self.channels.iter().map(|b| b.len()).sum()
    }

    /// Values fetched from memory per RGB lookup (the non-zero weights of each channel).
    pub fn fetches_per_lookup(&self) -> usize {
        self.channels.iter().map(|b| b.max_nonzero()).sum()
    }

    /// Position of channel `c`, coefficient `i` in a probe.
    #[inline]
    pub fn offset(&self, c: usize, i: usize) -> usize {
        match self.layout {
            Layout::Interleaved => 3 * i + c,
            Layout::Planar => self.channels[..c].iter().map(|b| b.len()).sum::<usize>() + i,
        }
    }

    /// Channel `c`'s coefficients of `probe` as f64.
    pub fn channel_coeffs<T: Copy + Into<f64>>(&self, probe: &[T], c: usize) -> Vec<f64> {
        (0..self.channels[c].len())
            .map(|i| probe[self.offset(c, i)].into())
            .collect()
    }

    /// The RGB signal of `probe` (f64 path; the reference for fast lookups).
    pub fn eval_rgb<T: Copy + Into<f64>>(&self, probe: &[T], d: [f64; 3]) -> [f64; 3] {
        let mut ch = [0.0; 3];
        for (c, v) in ch.iter_mut().enumerate() {
            *v = self.channels[c].eval(&self.channel_coeffs(probe, c), d);
        }
        mix(self.space.to_rgb(), ch)
    }
}

impl Encoding {
    /// [`Encoding::from_name`] restricted to the encodings probe data may be stored in
    /// (what `convert --to` and `pack --encoding` accept): an unknown name, or SH above
    /// order [`crate::names::MAX_STORED_SH_ORDER`], is an error listing exactly those
    /// ([`crate::names::stored_encoding_names`]).
    pub fn from_stored_name(name: &str) -> Result<Encoding> {
        let e = Encoding::from_name(name).map_err(|e| match e {
            Error::UnknownName { kind, name, .. } => Error::UnknownName {
                kind,
                name,
                known: crate::names::stored_encoding_names(),
            },
            e => e,
        })?;
        crate::probe::stored_coeffs(&e)?;
        Ok(e)
    }
}

impl std::str::FromStr for Encoding {
    type Err = Error;
    fn from_str(s: &str) -> Result<Encoding> {
        Encoding::from_name(s)
    }
}

fn mix(m: [[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

fn mat3_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

/// The exact linear map from one encoding's probes to another's.
///
/// Target channel t's signal is `Σ_s K[t][s] f_s` with `K = from_rgb(to) · to_rgb(from)`;
/// its coefficients are the least-squares projection `Σ_s K[t][s] · P(Q_t ← P_s) · a_s`.
/// Stored as sparse rows (most entries of an RGB → RGB map are zero), in f64 and f32.
#[derive(Debug, Clone)]
pub struct Converter {
    from: Encoding,
    to: Encoding,
    /// Per target value: (source index, weight) pairs.
    rows: Vec<Vec<(u32, f64)>>,
    rows32: Vec<Vec<(u32, f32)>>,
    /// RGB → RGB maps are one `n_to × n_from` matrix applied to every channel: kept dense
    /// in f32, column-major (`[k * n_to + i]`), for the bulk kernel.
    rgb_block: Option<Vec<f32>>,
    /// Largest condition number among the target channels' Gram solves.
    pub condition: f64,
    /// Smallest numerical rank deficit flag: true when any target Gram was rank deficient.
    pub rank_deficient: bool,
}

impl Converter {
    /// Builds the map from `from` to `to`.
    pub fn new(from: &Encoding, to: &Encoding) -> Converter {
        let k = mat3_mul(to.space.from_rgb(), from.space.to_rgb());
        let mut dense = Mat::zeros(to.coeffs_per_probe(), from.coeffs_per_probe());
        let mut condition: f64 = 1.0;
        let mut rank_deficient = false;
        for t in 0..3 {
            for s in 0..3 {
                let w = k[t][s];
                if w == 0.0 {
                    continue;
                }
                let p = cross_projection(&to.channels[t], &from.channels[s]);
                condition = condition.max(p.info.condition);
                rank_deficient |= p.info.rank < to.channels[t].len();
                for i in 0..p.matrix.rows {
                    for j in 0..p.matrix.cols {
                        *dense.at(to.offset(t, i), from.offset(s, j)) += w * p.matrix.get(i, j);
                    }
                }
            }
        }
        if from == to {
            // The same encoding: exactly the identity (not the quadrature's 1e-16
            // rounding of it), so a no-op conversion changes no bit.
            dense = Mat::identity(from.coeffs_per_probe());
        }
        // Entries below SNAP are the integration's rounding residue of exact zeros
        // (matrix entries are O(1)); keep them out so structural zeros stay zero.
        const SNAP: f64 = 1e-14;
        for v in dense.data.iter_mut() {
            if v.abs() < SNAP {
                *v = 0.0;
            }
        }
        let rows: Vec<Vec<(u32, f64)>> = (0..dense.rows)
            .map(|i| {
                dense
                    .row(i)
                    .iter()
                    .enumerate()
                    .filter(|(_, &v)| v != 0.0)
                    .map(|(j, &v)| (j as u32, v))
                    .collect()
            })
            .collect();
        let rows32 = rows
            .iter()
            .map(|r| r.iter().map(|&(j, v)| (j, v as f32)).collect())
            .collect();
        let same_basis =
            |e: &Encoding| e.channels[1] == e.channels[0] && e.channels[2] == e.channels[0];
        let rgb_block = (from.space == ColorSpace::Rgb
            && to.space == ColorSpace::Rgb
            && from.layout == Layout::Interleaved
            && to.layout == Layout::Interleaved
            && same_basis(from)
            && same_basis(to))
        .then(|| {
            let (nt, nf) = (to.channels[0].len(), from.channels[0].len());
            let mut m = vec![0.0f32; nt * nf];
            for i in 0..nt {
                for j in 0..nf {
                    m[j * nt + i] = dense.get(3 * i, 3 * j) as f32;
                }
            }
            m
        });
        Converter {
            from: from.clone(),
            to: to.clone(),
            rows,
            rows32,
            rgb_block,
            condition,
            rank_deficient,
        }
    }

    /// Source encoding.
    pub fn from(&self) -> &Encoding {
        &self.from
    }

    /// Target encoding.
    pub fn to(&self) -> &Encoding {
        &self.to
    }

    /// The dense matrix (target values × source values).
    pub fn matrix(&self) -> Mat {
        let mut m = Mat::zeros(self.to.coeffs_per_probe(), self.from.coeffs_per_probe());
        for (i, r) in self.rows.iter().enumerate() {
            for &(j, v) in r {
                *m.at(i, j as usize) = v;
            }
        }
        m
    }

    /// Converts one probe in f64. `src.len()` = source values, `dst.len()` = target.
    pub fn apply(&self, src: &[f64], dst: &mut [f64]) {
        for (o, r) in dst.iter_mut().zip(&self.rows) {
            *o = r.iter().map(|&(j, v)| v * src[j as usize]).sum();
        }
    }

    /// Converts many probes in f32 (f32 storage, f32 arithmetic: the bulk path).
    /// `src` holds whole source probes back to back; `dst` receives whole target probes.
    /// RGB → RGB maps of the common sizes run an AVX kernel (8 probes at a time) where
    /// the CPU has it, with non-temporal stores for outputs of 64 MiB or more; every
    /// kernel does the same IEEE operations in the same order, so the bytes are the same
    /// whichever runs.
    pub fn apply_many_f32(&self, src: &[f32], dst: &mut [f32]) {
        let kernel = Kernel::for_output(dst.len());
        self.apply_many_f32_with(src, dst, kernel);
    }

    /// [`Converter::apply_many_f32`] with the kernel chosen (the same bytes whichever;
    /// the tests compare them).
    fn apply_many_f32_with(&self, src: &[f32], dst: &mut [f32], kernel: Kernel) {
        let (ns, nt) = (self.from.coeffs_per_probe(), self.to.coeffs_per_probe());
        if let Some(mt) = &self.rgb_block {
            let (bt, bf) = (nt / 3, ns / 3);
            macro_rules! fixed {
                ($($t:literal x $f:literal),*) => {
                    match (bt, bf) {
                        $(($t, $f) => return rgb_fixed::<$t, $f>(mt, src, dst, kernel),)*
                        _ => {}
                    }
                };
            }
            // Keep `tests::simd_and_scalar_kernels_give_the_same_bytes` on the same list.
            fixed!(4 x 9, 6 x 9, 9 x 9, 12 x 9, 16 x 9, 36 x 9, 9 x 4, 12 x 4, 36 x 4, 9 x 16, 12 x 16, 36 x 16, 9 x 12, 9 x 36, 12 x 12, 36 x 36, 4 x 4, 6 x 6);
            // Column-major (k-major) matrix: for each source coefficient k, the column
            // of weights of all target coefficients is contiguous, so the inner loop over
            // targets vectorises. Accumulation order is fixed per probe.
            let (bt, bf) = (nt / 3, ns / 3);
            let mut acc_c = [vec![0.0f32; bt], vec![0.0f32; bt], vec![0.0f32; bt]];
            for (s, d) in src.chunks_exact(ns).zip(dst.chunks_exact_mut(nt)) {
                for a in acc_c.iter_mut() {
                    a.fill(0.0);
                }
                for k in 0..bf {
                    let col = &mt[k * bt..(k + 1) * bt];
                    for (c, a) in acc_c.iter_mut().enumerate() {
                        let v = s[3 * k + c];
                        for (o, &w) in a.iter_mut().zip(col) {
                            *o += w * v;
                        }
                    }
                }
                for i in 0..bt {
                    d[3 * i] = acc_c[0][i];
                    d[3 * i + 1] = acc_c[1][i];
                    d[3 * i + 2] = acc_c[2][i];
                }
            }
            return;
        }
        for (s, d) in src.chunks_exact(ns).zip(dst.chunks_exact_mut(nt)) {
            for (o, r) in d.iter_mut().zip(&self.rows32) {
                let mut acc = 0.0f32;
                for &(j, v) in r {
                    acc += v * s[j as usize];
                }
                *o = acc;
            }
        }
    }
}

/// Which bulk kernel [`Converter::apply_many_f32`] runs (the same bytes whichever).
#[derive(Debug, Clone, Copy)]
struct Kernel {
    /// The SIMD kernel where the CPU has it (else the scalar one).
    simd: bool,
    /// Non-temporal stores for the output (SIMD kernel only).
    stream: bool,
}

/// Output size (bytes) from which the bulk kernel writes with non-temporal stores: well
/// beyond the caches, where reading each destination line in before writing it (as
/// ordinary stores do) is wasted memory traffic, and the data would not stay cached for
/// its next user anyway.
const STREAM_BYTES: usize = 64 << 20;

impl Kernel {
    /// The fastest kernel for `len` output values in total.
    fn for_output(len: usize) -> Kernel {
        Kernel {
            simd: simd_available(),
            stream: len * 4 >= STREAM_BYTES,
        }
    }
}

/// Whether the SIMD bulk kernel can run on this CPU.
fn simd_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        avx::available()
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// [`rgb_kernel_fixed`], with whole blocks of 8 probes done by the AVX kernel when
/// `kernel.simd` (the same bytes).
fn rgb_fixed<const NT: usize, const NF: usize>(
    mt: &[f32],
    src: &[f32],
    dst: &mut [f32],
    kernel: Kernel,
) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if kernel.simd
        && avx::available()
        && 3 * NF >= 4
        && 3 * NT >= 4
        && NF <= avx::MAX
        && NT <= avx::MAX
    {
        // SAFETY: AVX was found on this CPU just above (a cached flag); the sizes are
        // checked there too.
        done = unsafe { avx::rgb_kernel::<NT, NF>(mt, src, dst, kernel.stream) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = kernel;
    rgb_kernel_fixed::<NT, NF>(mt, &src[done * 3 * NF..], &mut dst[done * 3 * NT..]);
}

/// The RGB → RGB kernel for fixed sizes (`NT` target, `NF` source coefficients per
/// channel), so the compiler unrolls and vectorises it; same arithmetic order as the
/// general path.
fn rgb_kernel_fixed<const NT: usize, const NF: usize>(mt: &[f32], src: &[f32], dst: &mut [f32]) {
    let mt: &[f32] = &mt[..NT * NF];
    for (s, d) in src.chunks_exact(3 * NF).zip(dst.chunks_exact_mut(3 * NT)) {
        let mut acc = [[0.0f32; NT]; 3];
        for k in 0..NF {
            let col = &mt[k * NT..(k + 1) * NT];
            for c in 0..3 {
                let v = s[3 * k + c];
                for i in 0..NT {
                    acc[c][i] += col[i] * v;
                }
            }
        }
        for i in 0..NT {
            d[3 * i] = acc[0][i];
            d[3 * i + 1] = acc[1][i];
            d[3 * i + 2] = acc[2][i];
        }
    }
}

/// Probes per parallel work item of [`Converter::apply_par`].
pub const PAR_CHUNK_PROBES: usize = 4096;

impl Converter {
    /// [`Converter::apply_many_f32`] over all cores (rayon), in chunks of
    /// [`PAR_CHUNK_PROBES`]; each probe is converted independently, so the output is the
    /// same bytes for any thread count. `progress` is called with the number of probes
    /// finished in each chunk (from worker threads).
    pub fn apply_par(&self, src: &[f32], dst: &mut [f32], progress: &(dyn Fn(usize) + Sync)) {
        self.apply_par_with(src, dst, progress, Kernel::for_output(dst.len()));
    }

    fn apply_par_with(
        &self,
        src: &[f32],
        dst: &mut [f32],
        progress: &(dyn Fn(usize) + Sync),
        kernel: Kernel,
    ) {
        use rayon::prelude::*;
        let (ns, nt) = (self.from.coeffs_per_probe(), self.to.coeffs_per_probe());
        src.par_chunks(ns * PAR_CHUNK_PROBES)
            .zip(dst.par_chunks_mut(nt * PAR_CHUNK_PROBES))
            .for_each(|(s, d)| {
                self.apply_many_f32_with(s, d, kernel);
                progress(s.len() / ns);
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_matrices_are_inverse() {
        let a = ColorSpace::YCoCg.to_rgb();
        let b = ColorSpace::YCoCg.from_rgb();
        let p = mat3_mul(a, b);
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(p[i][j], if i == j { 1.0 } else { 0.0 });
            }
        }
    }

    /// Small deterministic generator (xorshift64*) of values in [-2, 2).
    fn values(seed: u64, n: usize) -> Vec<f32> {
        crate::testutil::unit_f32(seed, n)
            .into_iter()
            .map(|u| u * 4.0 - 2.0)
            .collect()
    }

    const SCALAR: Kernel = Kernel {
        simd: false,
        stream: false,
    };
    /// Every kernel variant (all the scalar kernel where the CPU has no SIMD).
    const KERNELS: [Kernel; 3] = [
        SCALAR,
        Kernel {
            simd: true,
            stream: false,
        },
        Kernel {
            simd: true,
            stream: true,
        },
    ];

    #[test]
    fn simd_and_scalar_kernels_give_the_same_bytes() {
        // On a CPU without AVX both sides are the scalar kernel (still the same bytes).
        eprintln!("SIMD kernel available: {}", simd_available());
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // Probe counts that are not multiples of the 8 lanes, and a few that are.
        let counts = [0usize, 1, 3, 7, 8, 9, 15, 16, 17, 31, 100, 1003];
        macro_rules! each {
            ($($t:literal x $f:literal),*) => {$({
                let m = values(($t * 100 + $f) as u64, $t * $f);
                for &n in &counts {
                    let src = values(n as u64 + 7, 3 * $f * n);
                    let mut scalar = vec![0.0f32; 3 * $t * n];
                    rgb_kernel_fixed::<$t, $f>(&m, &src, &mut scalar);
                    for kernel in KERNELS {
                        // Output at an aligned and a misaligned start (streaming needs
                        // 16 bytes), prefilled with garbage: every value must be written.
                        for skew in [0, 1] {
                            let mut out = values(1, 3 * $t * n + 4);
                            let start = skew + (4 - out.as_ptr() as usize / 4 % 4) % 4;
                            let out = &mut out[start..start + 3 * $t * n];
                            rgb_fixed::<$t, $f>(&m, &src, out, kernel);
                            assert_eq!(bits(out), bits(&scalar), "{}x{} n={n} {kernel:?} skew {skew}", $t, $f);
                        }
                    }
                }
            })*};
        }
        each!(4 x 9, 6 x 9, 9 x 9, 12 x 9, 16 x 9, 36 x 9, 9 x 4, 12 x 4, 36 x 4, 9 x 16, 12 x 16, 36 x 16, 9 x 12, 9 x 36, 12 x 12, 36 x 36, 4 x 4, 6 x 6);
    }

    #[test]
    fn bulk_conversion_is_the_same_bytes_for_every_kernel_and_thread_count() {
        // sh3 -> ad-rbf (the bulk benchmark's pair) and a pair on the general path, with
        // signed zeros and large and tiny magnitudes in the input; probe counts spanning
        // several parallel chunks with a ragged end.
        let pool1 = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let pool3 = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (a, b) in [("sh3", "ad-rbf"), ("sh3", "ad-ycocg")] {
            let from = Encoding::from_name(a).unwrap();
            let to = Encoding::from_name(b).unwrap();
            let conv = Converter::new(&from, &to);
            let n = 2 * PAR_CHUNK_PROBES + 13;
            let mut src = values(42, from.coeffs_per_probe() * n);
            for (i, v) in src.iter_mut().enumerate() {
                match i % 11 {
                    0 => *v = -0.0,
                    1 => *v *= 1e30,
                    2 => *v *= 1e-30,
                    _ => {}
                }
            }
            let mut want = vec![0.0f32; to.coeffs_per_probe() * n];
            conv.apply_many_f32_with(&src, &mut want, SCALAR);
            for kernel in KERNELS {
                let mut got = vec![0.0f32; want.len()];
                conv.apply_many_f32_with(&src, &mut got, kernel);
                assert_eq!(bits(&got), bits(&want), "{a}->{b} {kernel:?}");
                for pool in [&pool1, &pool3] {
                    let mut got = vec![0.0f32; want.len()];
                    pool.install(|| conv.apply_par_with(&src, &mut got, &|_| {}, kernel));
                    assert_eq!(bits(&got), bits(&want), "{a}->{b} {kernel:?} par");
                }
            }
        }
    }

    #[test]
    fn ycocg_layout_and_counts() {
        let e = Encoding::from_name("ad-ycocg").unwrap();
        assert_eq!(e.coeffs_per_probe(), 60);
        assert_eq!(e.fetches_per_lookup(), 15);
        assert_eq!(e.offset(1, 0), 36);
        assert_eq!(e.offset(2, 11), 59);
        let b = Encoding::from_name("ad-ycocg-sbb").unwrap();
        assert_eq!(b.coeffs_per_probe(), 60);
        assert_eq!(b.fetches_per_lookup(), 15);
        assert_eq!(b.space(), ColorSpace::YCoCg);
        assert_eq!(b.channel(0), e.channel(0));
        assert_eq!(b.channel(1).name(), "ad-linear-sbb");
        assert_eq!(b.channel(2).name(), "ad-linear-sbb");
        let s = Encoding::from_name("sh3").unwrap();
        assert_eq!(s.coeffs_per_probe(), 27);
        assert_eq!(s.offset(2, 1), 5);
    }
}
