//! The block encoder.
//!
//! Works where the hardware works: a texel's target is its half-float bit pattern read
//! as an integer (the magnitude with the sign applied, for SF16), which is close to
//! `1024 · log2(value)` above the denormal range. Errors are measured by [`metric`],
//! `≈ ±1024 · log2(1 + |v| / floor)` with a per-block floor 2^-[`FLOOR_STOPS`] below the
//! median texel magnitude: the half-bit (log-like) error above the floor, an absolute
//! error below it, continuous through 0. (Squared half-bit error alone has no floor: it
//! charged 0 vs 0.001 like five stops, so blocks with a few near-zero values sacrificed
//! their bright texels.) Candidate endpoints are quantised to a mode's precision,
//! unquantised, interpolated with the 3- or 4-bit weights and finish-unquantised exactly
//! as the spec decoder does; indices and the block error are chosen on those exact
//! decoded values, so the error the encoder minimises is the error the decoder gives.
//!
//! With [`Bc6hMeasure::Linear`] the error domain is instead the decoded linear value
//! (scaled by a power of two, see [`Block::linear`]); every texel sets the
//! principal-axis extremes, the fitting weights are the steeper of the tangent at the
//! target and the secant to the median level, and each least-squares refinement
//! reweights by the secant between each target and its current decode (iteratively
//! reweighted least squares). The search itself is the same for both measures.
//!
//! Fitting, per region: principal axis of the targets (mapped to the 16-bit
//! interpolation domain, weighted by the measure's slope there) → endpoints at the
//! extreme projections of the texels that weigh → quantise → exact index selection →
//! weighted least-squares endpoints for those indices → re-quantise, iterated while the
//! error drops. Delta (transformed) modes check every delta against its field
//! width after the anchor swaps; deltas that do not fit are clamped toward the base
//! endpoint and the indices re-selected, so every candidate is a valid block whose true
//! error competes with the others.
//!
//! Speed: the hot kernels (block preparation, index selection, partition ranking, the
//! principal-axis and least-squares fits) hold the 16 texels (or the 32 partitions)
//! in lanes, written as branch-free loops over fixed-size arrays that the compiler
//! vectorises. They exist because the scalar per-texel search ran at ~0.1× intel_tex_2
//! `fast`. Each is compiled three times, for baseline x86-64, with AVX2 + FMA and with
//! AVX-512 enabled (chosen at run time, see [`Isa`]); all are the same IEEE operations
//! in the same order (no contraction into FMA, no `mul_add`, reductions in a fixed
//! tree order), so the output is the same bytes on every CPU path (tested). The Fast
//! and Default profiles with the log measure run instead in [`batch`], 16 blocks in
//! lanes, which also vectorises the per-block and per-candidate steps.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::modes::{mode, ModeInfo, ANCHOR2, PARTITIONS, WEIGHTS3, WEIGHTS4};
use super::pack::{pack, unquantize, Bc6hFields};
use super::{Bc6hMeasure, Bc6hProfile};
use half::f16;

/// `fn $name(blk, …) -> R` running `$body` (an `#[inline(always)]` lane kernel) in the
/// compilation [`Block::isa`] names (or the `isa = …` expression given after the
/// signature): AVX-512, AVX2+FMA, or the portable (SSE2) one. The same source, so the
/// same IEEE operations (see [`Isa`]).
macro_rules! lane_kernel {
    ($(#[$m:meta])* fn $name:ident / $avx:ident = $body:ident(
        $blk:ident: $bt:ty $(, $a:ident: $t:ty)* $(,)?
    ) -> $r:ty) => {
        lane_kernel! {
            $(#[$m])* fn $name / $avx = $body($blk: $bt $(, $a: $t)*) -> $r; isa = $blk.isa
        }
    };
    ($(#[$m:meta])* fn $name:ident / $avx:ident = $body:ident(
        $($a:ident: $t:ty),* $(,)?
    ) -> $r:ty; isa = $isa:expr) => {
        $(#[$m])*
        fn $name($($a: $t),*) -> $r {
            #[cfg(target_arch = "x86_64")]
            match $isa {
                // SAFETY: an `Isa` names an instruction set only where it was detected
                // at run time.
                Isa::Avx512 => return unsafe { $avx::wide($($a),*) },
                Isa::Avx2 => return unsafe { $avx::avx2($($a),*) },
                Isa::Portable => {}
            }
            $body($($a),*)
        }

        /// The AVX2+FMA and AVX-512 compilations of the kernel (see [`lane_kernel`]).
        #[cfg(target_arch = "x86_64")]
        mod $avx {
            #[allow(unused_imports)]
            use super::*;
            $(#[$m])*
            #[target_feature(enable = "avx2,fma")]
            pub(super) unsafe fn avx2($($a: $t),*) -> $r {
                $body($($a),*)
            }
            $(#[$m])*
            #[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
            pub(super) unsafe fn wide($($a: $t),*) -> $r {
                $body($($a),*)
            }
        }
    };
}

pub(crate) mod batch;

/// Which compilation of the lane kernels a block runs ([`Block::isa`]). The kernels
/// hold the 16 texels (or 32 partitions) in lanes and gain from wide vectors, but the
/// crate is built for baseline x86-64 (SSE2); so each is compiled three times and the
/// widest the CPU has is chosen at run time. All three are the same source with the
/// same IEEE operations in the same order (Rust does not contract `a * b + c` into an
/// FMA, and the kernels use no `mul_add`), so the output does not depend on the CPU
/// path (tested).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Isa {
    /// Baseline x86-64 (SSE2), or another architecture.
    Portable,
    /// AVX2 and FMA: 8 lanes of f32.
    Avx2,
    /// AVX-512 (F, BW, DQ, VL): 16 lanes, one vector per channel of a block.
    Avx512,
}

/// How far below the block's median texel magnitude the error measure stops being
/// log-like (see [`Block::floor`]): 2^-5, so that a texel 5 stops below the block's
/// typical level weighs half as much per stop, and values much smaller count by their
/// absolute size. Chosen on the tests' data: 5 gives the reproducer's SF16 block and
/// grace's RMSLE the most without grace's RMSE log2 (6 and 7 keep more log accuracy
/// and fix less of the reproducer; 4 and 3 wreck some of grace's dark blocks in log2).
const FLOOR_STOPS: i32 = 5;
/// The floor's least value: the smallest normal half (2^-14), so that half denormals
/// count linearly, as their bit patterns do.
const MIN_FLOOR: f32 = 1.0 / 16384.0;

/// A block prepared for encoding.
pub(crate) struct Block {
    /// Target half bits as signed integers (UF16: `0..=0x7BFF`; SF16: ±magnitude),
    /// held exactly in `f32`.
    hf: [[f32; 3]; 16],
    /// Targets in the interpolation domain (the value whose finish-unquantisation
    /// lands in the middle of the target's half-float bin).
    u: [[f32; 3]; 16],
    /// Targets in the error domain: [`metric`] of `hf`.
    g: [[f32; 3]; 16],
    /// `g` by channel (`gs[c][t]`), for the kernels that hold the 16 texels in lanes.
    gs: [[f32; 16]; 3],
    /// `u` by channel (`us[c][t]`), likewise.
    us: [[f32; 16]; 3],
    /// `hf` by channel (`hs[c][t]`), likewise.
    hs: [[f32; 16]; 3],
    /// Fitting weights: the squared slope of the error measure against the half bits
    /// between each target and the block's median level (about 1 far above the
    /// floor, less below it).
    w: [[f32; 3]; 16],
    /// Each texel's fitting weight, the mean of its channels' `w` ([`texel_weight`]).
    tw: [f32; 16],
    /// Each texel's importance: its squared error counts `iw` times in the block error
    /// and the fits (1 unless [`Block::with_importance`] set it; mean 1 otherwise).
    iw: [f32; 16],
    /// The error measure's floor (linear value): the block's median texel magnitude
    /// (largest channel) times 2^-[`FLOOR_STOPS`], at least [`MIN_FLOOR`].
    floor: f32,
    /// [`Bc6hMeasure::Linear`]: `Some(s)`, the error domain is the linear value times
    /// `s`, a power of two (exact): one over the half ulp at the block's largest
    /// magnitude, so that one half-bit step there weighs about 1, as in the log measure
    /// (the profiles' thresholds keep their meaning). `None`: [`metric`].
    linear: Option<f32>,
    signed: bool,
    /// The compilation of the lane kernels ([`select`], ...) this block runs: the
    /// widest the CPU has (the output is the same on every one, see [`Isa`]).
    isa: Isa,
}

/// The widest compilation of the lane kernels this CPU runs ([`Isa`]).
pub(crate) fn isa_available() -> Isa {
    #[cfg(test)]
    if let Some(isa) = FORCE_ISA.with(|f| f.get()) {
        return isa.min(detect_isa());
    }
    detect_isa()
}

fn detect_isa() -> Isa {
    let f = crate::isa::features();
    match (f.avx2 && f.fma, f.avx512) {
        (true, true) => Isa::Avx512,
        (true, false) => Isa::Avx2,
        (false, _) => Isa::Portable,
    }
}

#[cfg(test)]
thread_local! {
    /// Tests: blocks prepared on this thread run at most this compilation.
    static FORCE_ISA: std::cell::Cell<Option<Isa>> = const { std::cell::Cell::new(None) };
}

/// The error measure's value for signed half bits `h` (magnitude at most 0x7BFF) with
/// `floor` > 0: `±(bits(|v| + floor) - bits(floor)) / 2^13` on the f32 bit patterns,
/// i.e. about `1024 · log2(1 + |v| / floor)`. Far above the floor this is the half-bit
/// pattern up to a constant (f32 and half bits are the same piecewise-linear log2),
/// so errors are relative there; below it, errors count by their absolute size, and
/// the measure is continuous through 0 (a tiny value of the wrong sign costs little).
#[inline]
pub(crate) fn metric(h: i32, floor: f32) -> f32 {
    let mag = half_mag(h.unsigned_abs().min(0x7BFF));
    let g = ((mag + floor).to_bits() - floor.to_bits()) as f32 * (1.0 / 8192.0);
    if h < 0 {
        -g
    } else {
        g
    }
}

/// The value of half-float magnitude bits `m` (at most 0x7BFF), exactly: normal halves
/// by moving the exponent and mantissa into f32 position, denormals as `m · 2^-24`.
#[inline(always)]
fn half_mag(m: u32) -> f32 {
    if m >= 0x400 {
        f32::from_bits((m << 13) + (112 << 23))
    } else {
        m as f32 * (1.0 / 16_777_216.0)
    }
}

/// Linear error domain: the value of signed half bits `h` (magnitude at most 0x7BFF)
/// times `scale`.
#[inline]
fn linear_value(h: i32, scale: f32) -> f32 {
    let g = half_mag(h.unsigned_abs().min(0x7BFF)) * scale;
    if h < 0 {
        -g
    } else {
        g
    }
}

impl Block {
    /// The error domain's value of signed half bits `h`: [`metric`] (log measure) or
    /// the scaled linear value (linear measure).
    #[inline]
    pub(crate) fn gm(&self, h: i32) -> f32 {
        match self.linear {
            Some(s) => linear_value(h, s),
            None => metric(h, self.floor),
        }
    }

    /// The measure the block was prepared for.
    fn measure(&self) -> Bc6hMeasure {
        if self.linear.is_some() {
            Bc6hMeasure::Linear
        } else {
            Bc6hMeasure::Log
        }
    }

    /// Texels lighter than this do not set the principal-axis fit's extremes:
    /// [`EXTREME_WEIGHT`] for the log measure; none for the linear one, where every
    /// texel's absolute error counts alike, so a texel left outside the palette costs
    /// its full distance to it.
    #[inline]
    fn extreme_weight(&self) -> f32 {
        if self.linear.is_some() {
            0.0
        } else {
            EXTREME_WEIGHT
        }
    }

    /// From half-float bit patterns already sanitised for the variant (UF16: no sign
    /// bit, at most 0x7BFF; SF16: magnitude at most 0x7BFF).
    pub(crate) fn from_halfs(bits: &[[u16; 3]; 16], signed: bool, measure: Bc6hMeasure) -> Block {
        prepare(bits, signed, measure, isa_available())
    }

    /// The block with per-texel importance `iw` (finite, ≥ 0): texel t's squared error
    /// counts `iw[t] / mean(iw)` times in the block error and in every fit (normalised
    /// to mean 1 so that the profiles' error thresholds keep their scale). An
    /// all-zero or non-finite `iw` leaves the block as it is. Each texel's index is
    /// the nearest palette entry either way (a positive factor does not move it).
    pub(crate) fn with_importance(mut self, iw: &[f32; 16]) -> Block {
        let mean = iw.iter().sum::<f32>() / 16.0;
        if !(mean > 0.0 && mean.is_finite()) {
            return self;
        }
        for t in 0..16 {
            let k = iw[t] / mean;
            self.iw[t] = k;
            for c in 0..3 {
                self.w[t][c] *= k;
            }
            self.tw[t] *= k;
        }
        self
    }

    /// The half bits the block was prepared from (magnitudes at most 0x7BFF; a
    /// negative zero comes back as +0, which prepares the same).
    fn bits(&self) -> [[u16; 3]; 16] {
        self.hf.map(|t| {
            t.map(|h| {
                let v = h as i32;
                if v < 0 {
                    0x8000 | (-v) as u16
                } else {
                    v as u16
                }
            })
        })
    }
}

lane_kernel! {
    /// [`from_halfs_body`] in the compilation `isa` names.
    fn prepare / prepare_isa = from_halfs_body(
        bits: &[[u16; 3]; 16],
        signed: bool,
        measure: Bc6hMeasure,
        isa: Isa,
    ) -> Block; isa = isa
}

/// The error domain's value of signed half bits `h` (magnitude at most 0x7BFF) without
/// branches, so that it runs in lanes: `scale · value` when `lin`, else [`metric`] with
/// `floor` (whose bits are `fb`). The same IEEE operations as [`metric`] and
/// [`linear_value`], so the same values (tested through [`Block::gm`]).
#[inline(always)]
fn gm_lane(h: i32, lin: bool, scale: f32, floor: f32, fb: i32) -> f32 {
    let a = h.abs().min(0x7BFF);
    let norm = f32::from_bits(((a << 13) + (112 << 23)) as u32);
    let den = a as f32 * (1.0 / 16_777_216.0);
    let mag = if a >= 0x400 { norm } else { den };
    let g = if lin {
        mag * scale
    } else {
        ((mag + floor).to_bits() as i32 - fb) as f32 * (1.0 / 8192.0)
    };
    if h < 0 {
        -g
    } else {
        g
    }
}

#[inline(always)]
fn from_halfs_body(bits: &[[u16; 3]; 16], signed: bool, measure: Bc6hMeasure, isa: Isa) -> Block {
    let scale = if signed { 32.0 / 31.0 } else { 64.0 / 31.0 };
    let mut u = [[0f32; 3]; 16];
    let mut hf = [[0f32; 3]; 16];
    let mut hi = [[0i32; 3]; 16];
    // Each texel's largest magnitude, as half bits (ordered as the values are).
    let mut mags = [0u16; 16];
    for t in 0..16 {
        for c in 0..3 {
            let b = bits[t][c];
            let mag = (b & 0x7FFF).min(0x7BFF);
            mags[t] = mags[t].max(mag);
            let mag = mag as i32;
            let v = if signed && b & 0x8000 != 0 { -mag } else { mag };
            hi[t][c] = v;
            hf[t][c] = v as f32;
            let uv = (mag as f32 + 0.5) * scale;
            u[t][c] = if v == 0 {
                0.0
            } else if v < 0 {
                -uv
            } else {
                uv
            };
        }
    }
    let max_bits = mags.iter().copied().max().unwrap_or(0);
    mags.sort_unstable();
    let median_bits = mags[7];
    let median = half_mag(median_bits as u32);
    let floor = (median * (-FLOOR_STOPS as f32).exp2()).max(MIN_FLOOR);
    let linear = match measure {
        Bc6hMeasure::Log => None,
        Bc6hMeasure::Linear => {
            // Half ulp at the largest magnitude: 2^(e - 25) for biased exponent
            // e ≥ 1, 2^-24 for denormals (and 0).
            let e = ((max_bits >> 10) as i32).max(1);
            Some(f32::from_bits(((127 + 25 - e) as u32) << 23))
        }
    };
    let (lin, lscale, lfloor) = match linear {
        Some(s) => (true, s, 0.0f32),
        None => (false, 1.0, floor),
    };
    let fb = lfloor.to_bits() as i32;
    let gm = |h: i32| gm_lane(h, lin, lscale, lfloor, fb);
    let mut g = [[0f32; 3]; 16];
    let mut w = [[0f32; 3]; 16];
    // The median texel's level as half bits: each weight is the squared slope of
    // the measure between the target and that level (a secant: a target far below
    // the floor still weighs what moving it to the block's level would cost).
    // The level keeps the target's sign when the target is at least the floor;
    // a smaller target is measured against the level of the block's dominant sign
    // (so a tiny value of the other sign weighs as little as it costs).
    let h_med = median_bits as f32;
    let g_med = gm(median_bits as i32);
    let h_floor = f16::from_f32(floor).to_bits() as f32;
    let dominant: f32 = hf.iter().flatten().sum();
    for t in 0..16 {
        for c in 0..3 {
            let h = hf[t][c];
            g[t][c] = gm(hi[t][c]);
            let neg = if h.abs() >= h_floor {
                h < 0.0
            } else {
                dominant < 0.0
            };
            // The measure is odd: its value at -h_med is -g_med.
            let (r, gr) = if neg {
                (-h_med, -g_med)
            } else {
                (h_med, g_med)
            };
            // At the median level itself: the tangent, 1 above the floor (the
            // linear measure takes its tangent below).
            let d = h - r;
            let s = if d.abs() >= 1.0 {
                (g[t][c] - gr) / if d.abs() >= 1.0 { d } else { 1.0 }
            } else if lin {
                0.0
            } else {
                1.0
            };
            // Linear measure: the tangent at the target when steeper (targets above
            // the median level, where one half step costs the most).
            let s = if lin {
                let m = hi[t][c].abs();
                s.abs().max(gm(m + 1) - gm(m))
            } else {
                s
            };
            w[t][c] = s * s;
        }
    }
    let mut gs = [[0f32; 16]; 3];
    let mut us = [[0f32; 16]; 3];
    let mut hs = [[0f32; 16]; 3];
    let mut tw = [0f32; 16];
    for t in 0..16 {
        for c in 0..3 {
            gs[c][t] = g[t][c];
            us[c][t] = u[t][c];
            hs[c][t] = hf[t][c];
        }
        tw[t] = (w[t][0] + w[t][1] + w[t][2]) * (1.0 / 3.0);
    }
    Block {
        hf,
        u,
        g,
        gs,
        us,
        hs,
        w,
        tw,
        iw: [1.0; 16],
        floor,
        linear,
        signed,
        isa,
    }
}

/// Quantised endpoints of one candidate: `[region][endpoint][channel]`, at the mode's
/// endpoint precision, after the inverse transform (what the decoder unquantises).
type Ends = [[[i32; 3]; 2]; 2];
/// Continuous endpoints in the interpolation domain.
type Fit = [[[f32; 3]; 2]; 2];

#[derive(Clone, Copy)]
struct Cand {
    /// Block error: sum over the 16 texels (f64) of each texel's squared distance to
    /// its decode in the error domain ([`Block::gm`]; f32, over its 3 channels).
    err: f64,
    mode: u8,
    partition: u8,
    q: Ends,
    idx: [u8; 16],
}

/// Search settings of a profile.
#[derive(Clone, Copy)]
struct Config {
    /// Try every one-region mode (else 11 and the most precise delta mode that fits).
    all_one_region: bool,
    /// Two-region partitions to try fully: 0, a few best guesses, or all 32.
    partitions: usize,
    /// Try every two-region mode (else the most precise delta mode that fits, and 10).
    all_two_region: bool,
    /// Least-squares refinement rounds.
    refine: u32,
    /// Exhaustive index search (else the 3 entries nearest the projection).
    exhaustive: bool,
    /// Refinement rounds of each two-region delta-mode candidate during the search;
    /// when fewer than `refine`, the best two-region candidate gets `refine` rounds
    /// at the end.
    refine_two_delta: u32,
    /// When a one-region delta mode fits the principal-axis fit, try the most precise
    /// such mode alone (not mode 11, whose endpoints are less precise).
    delta_first: bool,
    /// Skip the two-region search when the best one-region error is at most this
    /// (sum over the block's 48 values of squared half-bit error).
    good_enough: f64,
    /// Refine the one-region candidate (and look for a delta mode fitting mode 11's
    /// refined endpoints) only where its error before refinement is within
    /// `good_enough` (the blocks that stay one-region); the others go on to the
    /// two-region search unrefined.
    refine_one_within: bool,
    /// Refine the best two-region candidate of UF16 blocks (where `refine_two_delta <
    /// refine`); SF16 blocks always are.
    refine_two_unsigned: bool,
}

/// The settings of profile `p` with `measure` (the batch search, [`batch`], reads
/// those of the log measure).
fn config(p: Bc6hProfile, measure: Bc6hMeasure) -> Config {
    let log = measure == Bc6hMeasure::Log;
    match p {
        Bc6hProfile::Fast => Config {
            all_one_region: false,
            partitions: 0,
            all_two_region: false,
            refine: 1,
            exhaustive: false,
            refine_two_delta: 1,
            delta_first: true,
            good_enough: 0.0,
            refine_one_within: false,
            refine_two_unsigned: true,
        },
        Bc6hProfile::Default => Config {
            all_one_region: false,
            partitions: 2,
            all_two_region: false,
            refine: 1,
            exhaustive: false,
            refine_two_delta: 0,
            delta_first: true,
            // 32 half-ulps RMS (~0.03 stops, ~2%): a second region would gain little
            // (measured on grace, pisa, uffizi, volume64: RMSLE +0.1..0.6% against
            // 2 half-ulps, for 15% fewer instructions).
            good_enough: 48.0 * 1024.0,
            // Log measure: the blocks that go on to two regions skip the one-region
            // refinement and mode 11's follow-up: 13.6% fewer instructions on
            // volume64 (1.9% on grace, where more blocks then go on to two regions),
            // RMSLE -0.1% (volume64) to +2.4% (grace), still 12% under intel_tex_2
            // basic's on grace (docs/bc6h-notes.md). (With the linear measure, skipping
            // it left an SF16 block of `tests/pack.rs` 1.5× the error.)
            refine_one_within: log,
            // Log measure: UF16 takes its best two-region candidate unrefined: 15%
            // fewer instructions on volume64 and 10% on grace, Default 12-18% faster,
            // RMSLE +1.5% (pisa) to +3.8% (grace), still under intel_tex_2 basic's on
            // every image of the bench (docs/bc6h-notes.md, "work cut where it bought nothing"). SF16 keeps the
            // round (the zero-crossing blocks of the tests need it).
            refine_two_unsigned: !log,
        },
        Bc6hProfile::Best => Config {
            all_one_region: true,
            partitions: 32,
            all_two_region: true,
            refine: 4,
            exhaustive: true,
            refine_two_delta: 4,
            delta_first: false,
            good_enough: 0.0,
            refine_one_within: false,
            refine_two_unsigned: true,
        },
    }
}

/// Two-region delta modes from the most to the least endpoint precision.
const TWO_REGION_DELTA: [u8; 9] = [3, 4, 5, 1, 6, 7, 8, 9, 2];
/// One-region delta modes from the most to the least endpoint precision.
const ONE_REGION_DELTA: [u8; 3] = [14, 13, 12];

/// The endpoint `q` of `bits` precision whose unquantised value is nearest `u` (one
/// lane of [`quantize_lanes`]).
#[cfg(test)]
fn quantize(u: f32, bits: u32, signed: bool) -> i32 {
    quantize_lanes(&[u; 12], bits, signed)[0]
}

/// Round half away from zero, without a libm call.
#[inline(always)]
fn round(x: f32) -> f32 {
    let t = x.abs() + 0.5;
    (t as i32 as f32).copysign(x)
}

/// Decoded value (half bits as a signed integer) of an interpolated value (without
/// branches, so that it runs in lanes: UF16 values are never negative).
#[inline(always)]
fn finish(v: i32, signed: bool) -> i32 {
    let m = (v.abs() * 31) >> if signed { 5 } else { 6 };
    if v < 0 {
        -m
    } else {
        m
    }
}

/// The palette of one region: decoded values (half bits as signed integers) for
/// every index (the first `weights.len()`; the rest repeat the last endpoint).
#[inline(always)]
fn palette(q: &[[i32; 3]; 2], bits: u32, signed: bool, weights: &[i32]) -> [[i32; 3]; 16] {
    if weights.len() == 16 {
        return palette_n(q, bits, signed, &WEIGHTS4);
    }
    let p8 = palette_n(q, bits, signed, &WEIGHTS3);
    // Weight 64 is the last entry's: the second endpoint.
    std::array::from_fn(|k| p8[k.min(7)])
}

lane_kernel! {
    /// Chooses every texel's index on the exact palettes (the nearest entry in the error
    /// domain, ties to the lower index); anchors limited to the lower half when
    /// `restrict`. Returns the indices and the exact block error.
    ///
    /// Exhaustive over the `n` entries, with the 16 texels in lanes: see [`Isa`]
    /// for why there are two compilations of the same code.
    #[allow(clippy::too_many_arguments)]
    fn select / select_avx2 = select_body(
        blk: &Block,
        region: &[u8; 16],
        anchors: [usize; 2],
        q: &Ends,
        bits: u32,
        weights: &[i32],
        restrict: bool,
        exhaustive: bool,
    ) -> ([u8; 16], f64)
}

/// The palette of one region with `N` entries, for the lane kernels (as [`palette`]).
#[inline(always)]
fn palette_n<const N: usize>(
    q: &[[i32; 3]; 2],
    bits: u32,
    signed: bool,
    weights: &[i32; N],
) -> [[i32; 3]; N] {
    let (mut a, mut b) = ([0i32; 3], [0i32; 3]);
    for c in 0..3 {
        a[c] = unquantize(q[0][c], bits, signed);
        b[c] = unquantize(q[1][c], bits, signed);
    }
    let mut pal = [[0i32; 3]; N];
    for k in 0..N {
        for c in 0..3 {
            pal[k][c] = finish(
                (a[c] * (64 - weights[k]) + b[c] * weights[k] + 32) >> 6,
                signed,
            );
        }
    }
    pal
}

/// The error domain's values ([`Block::gm`]) of the palette values `pal`, lane by
/// lane without branches (the same IEEE operations as [`metric`] and
/// [`linear_value`], so the same values).
#[inline(always)]
fn gm_palette<const N: usize>(blk: &Block, pal: &[[i32; 3]; N]) -> [[f32; 3]; N] {
    let (lin, scale, floor) = match blk.linear {
        Some(s) => (true, s, 0.0f32),
        None => (false, 1.0, blk.floor),
    };
    let fb = floor.to_bits() as i32;
    let mut out = [[0f32; 3]; N];
    for k in 0..N {
        for c in 0..3 {
            out[k][c] = gm_lane(pal[k][c], lin, scale, floor, fb);
        }
    }
    out
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn select_body(
    blk: &Block,
    region: &[u8; 16],
    anchors: [usize; 2],
    q: &Ends,
    bits: u32,
    weights: &[i32],
    restrict: bool,
    exhaustive: bool,
) -> ([u8; 16], f64) {
    if weights.len() == 16 {
        select_n(
            blk, region, anchors, q, bits, &WEIGHTS4, restrict, exhaustive,
        )
    } else {
        select_n(
            blk, region, anchors, q, bits, &WEIGHTS3, restrict, exhaustive,
        )
    }
}

/// [`select`] with `N` palette entries: 16 (one region) or 8 (two regions).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn select_n<const N: usize>(
    blk: &Block,
    region: &[u8; 16],
    anchors: [usize; 2],
    q: &Ends,
    bits: u32,
    weights: &[i32; N],
    restrict: bool,
    exhaustive: bool,
) -> ([u8; 16], f64) {
    let two = N < 16;
    let pal0 = palette_n(&q[0], bits, blk.signed, weights);
    let pal1 = if two {
        palette_n(&q[1], bits, blk.signed, weights)
    } else {
        pal0
    };
    let gp0 = gm_palette(blk, &pal0);
    let gp1 = if two { gm_palette(blk, &pal1) } else { gp0 };
    let mut lim = [N as u32; 16];
    if restrict {
        for r in 0..2 {
            if anchors[r] < 16 {
                lim[anchors[r]] = (N / 2) as u32;
            }
        }
    }
    let r1: [bool; 16] = region.map(|x| x & 1 != 0);
    // Not exhaustive: only the 3 entries nearest each texel's projection on the line
    // through its palette's ends in half-bit space (`lo[t]..=hi[t]`).
    let (mut lo, mut hi) = ([0u32; 16], [N as u32; 16]);
    if !exhaustive {
        let line = |pal: &[[i32; 3]; N]| {
            let p0 = pal[0].map(|v| v as f32);
            let p1 = pal[N - 1].map(|v| v as f32);
            let d = [p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]];
            let l2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            let s = if l2 > 0.0 { (N - 1) as f32 / l2 } else { 0.0 };
            (p0, [d[0] * s, d[1] * s, d[2] * s])
        };
        let (l0, l1) = (line(&pal0), line(&pal1));
        let [h0, h1, h2] = &blk.hs;
        for t in 0..16 {
            let (o, d) = if two && r1[t] { l1 } else { l0 };
            let proj = (h0[t] - o[0]) * d[0] + (h1[t] - o[1]) * d[1] + (h2[t] - o[2]) * d[2];
            let k = (proj + 0.5).clamp(0.0, (lim[t] - 1) as f32) as u32;
            lo[t] = k.saturating_sub(1);
            hi[t] = k + 1;
        }
    }
    let [g0, g1, g2] = &blk.gs;
    let mut bd = [f32::MAX; 16];
    let mut bk = [0u32; 16];
    for k in 0..N {
        let (a, b) = (&gp0[k], &gp1[k]);
        for t in 0..16 {
            let (p0, p1, p2) = if two && r1[t] {
                (b[0], b[1], b[2])
            } else {
                (a[0], a[1], a[2])
            };
            let d = (p0 - g0[t]) * (p0 - g0[t])
                + (p1 - g1[t]) * (p1 - g1[t])
                + (p2 - g2[t]) * (p2 - g2[t]);
            let k = k as u32;
            let better = d < bd[t] && k < lim[t] && k >= lo[t] && k <= hi[t];
            bd[t] = if better { d } else { bd[t] };
            bk[t] = if better { k } else { bk[t] };
        }
    }
    let mut idx = [0u8; 16];
    let mut err = 0f64;
    for t in 0..16 {
        idx[t] = bk[t] as u8;
        err += bd[t] as f64 * blk.iw[t] as f64;
    }
    (idx, err)
}

/// Reduces `diff` modulo `2^bits` into the signed range `[-2^(bits-1), 2^(bits-1))`.
fn wrap(diff: i32, bits: u32) -> i32 {
    let m = 1i32 << bits;
    // `rem_euclid(m)` for a power of two `m`, in two's complement.
    ((diff + (m >> 1)) & (m - 1)) - (m >> 1)
}

/// Whether every delta of `q` fits its field (modes with the transform only).
fn deltas_fit(mi: &ModeInfo, q: &Ends) -> bool {
    let wb = mi.ep_bits as u32;
    let base = q[0][0];
    let regions = if mi.two_region { 2 } else { 1 };
    for c in 0..3 {
        let half = 1i32 << (mi.delta_bits[c] - 1);
        for (i, r) in q.iter().enumerate().take(regions) {
            for (e, ep) in r.iter().enumerate() {
                if i == 0 && e == 0 {
                    continue;
                }
                let d = wrap(ep[c] - base[c], wb);
                if d < -half || d >= half {
                    return false;
                }
            }
        }
    }
    true
}

/// Moves every endpoint whose delta does not fit toward the base endpoint until it does.
fn clamp_deltas(mi: &ModeInfo, q: &mut Ends) {
    let wb = mi.ep_bits as u32;
    let base = q[0][0];
    for c in 0..3 {
        let half = 1i32 << (mi.delta_bits[c] - 1);
        for (i, r) in q.iter_mut().enumerate() {
            for (e, ep) in r.iter_mut().enumerate() {
                if i == 0 && e == 0 {
                    continue;
                }
                let d = wrap(ep[c] - base[c], wb);
                if d < -half || d >= half {
                    ep[c] = base[c] + (ep[c] - base[c]).clamp(-half, half - 1);
                }
            }
        }
    }
}

/// Full evaluation of quantised endpoints `q` in mode `mi` / `partition`: index
/// selection, anchor swaps, delta check (clamp and re-select when needed), exact error.
fn evaluate(blk: &Block, mi: &ModeInfo, partition: u8, mut q: Ends, exhaustive: bool) -> Cand {
    let bits = mi.ep_bits as u32;
    let (region, weights, anchors): (&[u8; 16], &[i32], [usize; 2]) = if mi.two_region {
        (
            &PARTITIONS[partition as usize],
            &WEIGHTS3,
            [0, ANCHOR2[partition as usize] as usize],
        )
    } else {
        (&[0u8; 16], &WEIGHTS4, [0, 16])
    };
    let n = weights.len();
    let regions = if mi.two_region { 2 } else { 1 };
    let (mut idx, mut err) = select(blk, region, anchors, &q, bits, weights, false, exhaustive);
    for r in 0..regions {
        if idx[anchors[r]] as usize >= n / 2 {
            q[r].swap(0, 1);
            for t in 0..16 {
                if region[t] as usize == r {
                    idx[t] = (n - 1) as u8 - idx[t];
                }
            }
        }
    }
    if mi.transformed && !deltas_fit(mi, &q) {
        clamp_deltas(mi, &mut q);
        (idx, err) = select(blk, region, anchors, &q, bits, weights, true, exhaustive);
    }
    Cand {
        err,
        mode: mi.number,
        partition,
        q,
        idx,
    }
}

/// A texel's fitting weight: the mean of its channels' [`Block::w`] (precomputed in
/// [`Block::tw`]).
#[inline(always)]
fn texel_weight(blk: &Block, t: usize) -> f32 {
    blk.tw[t]
}

/// Texels lighter than this (about a third of the floor and below) do not set the
/// principal-axis fit's extreme endpoints (they still count in every error).
const EXTREME_WEIGHT: f32 = 1.0 / 16.0;

lane_kernel! {
    /// Principal-axis endpoints of the texels of region `r` (weighted by
    /// [`texel_weight`]; the extremes over the texels of weight at least
    /// [`EXTREME_WEIGHT`], or over all when none is).
    fn pca_fit / pca_fit_avx2 = pca_fit_body(blk: &Block, region: &[u8; 16], r: u8) -> [[f32; 3]; 2]
}

#[inline(always)]
fn pca_fit_body(blk: &Block, region: &[u8; 16], r: u8) -> [[f32; 3]; 2] {
    // Without branches on the region: texels outside it weigh 0 (adding 0 leaves every
    // sum as it was).
    let ew = blk.extreme_weight();
    let mut inr = [0f32; 16];
    let mut any = false;
    let mut heavy = false;
    for t in 0..16 {
        let i = region[t] == r;
        inr[t] = if i { 1.0 } else { 0.0 };
    }
    for t in 0..16 {
        let i = inr[t] > 0.0;
        any |= i;
        heavy |= i && blk.tw[t] >= ew;
    }
    if !any {
        return [[0.0; 3]; 2];
    }
    let mut wts = [0f32; 16];
    for t in 0..16 {
        wts[t] = blk.tw[t] * inr[t];
    }
    // Sums over the texels in lanes, each reduced in a fixed tree order ([`hsum16`]).
    let us = &blk.us;
    let n = hsum16(&wts);
    let mut mean = [0f32; 3];
    for c in 0..3 {
        let mut x = [0f32; 16];
        for t in 0..16 {
            x[t] = wts[t] * us[c][t];
        }
        mean[c] = hsum16(&x);
    }
    if n > 0.0 {
        for m in &mut mean {
            *m /= n;
        }
    } else {
        // All weights 0 (every texel of the region is 0): the plain mean.
        let k = hsum16(&inr);
        for c in 0..3 {
            let mut x = [0f32; 16];
            for t in 0..16 {
                x[t] = inr[t] * us[c][t];
            }
            mean[c] = hsum16(&x) / k;
        }
    }
    let mut d = [[0f32; 16]; 3];
    for c in 0..3 {
        for t in 0..16 {
            d[c][t] = us[c][t] - mean[c];
        }
    }
    let mut cov = [[0f32; 3]; 3];
    for i in 0..3 {
        for j in i..3 {
            let mut x = [0f32; 16];
            for t in 0..16 {
                x[t] = wts[t] * d[i][t] * d[j][t];
            }
            cov[i][j] = hsum16(&x);
            cov[j][i] = cov[i][j];
        }
    }
    let k = (0..3)
        .max_by(|&a, &b| cov[a][a].total_cmp(&cov[b][b]))
        .unwrap_or(0);
    let mut v = cov[k];
    for _ in 0..4 {
        let w = [
            cov[0][0] * v[0] + cov[0][1] * v[1] + cov[0][2] * v[2],
            cov[1][0] * v[0] + cov[1][1] * v[1] + cov[1][2] * v[2],
            cov[2][0] * v[0] + cov[2][1] * v[1] + cov[2][2] * v[2],
        ];
        let norm = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        if norm <= 1e-20 || !norm.is_finite() {
            break;
        }
        v = [w[0] / norm, w[1] / norm, w[2] / norm];
    }
    let norm = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if norm <= 1e-20 || !norm.is_finite() {
        return [mean, mean];
    }
    let v = [v[0] / norm, v[1] / norm, v[2] / norm];
    let (mut lo, mut hi) = ([f32::MAX; 16], [f32::MIN; 16]);
    for t in 0..16 {
        let p = d[0][t] * v[0] + d[1][t] * v[1] + d[2][t] * v[2];
        let counts = inr[t] > 0.0 && (!heavy || blk.tw[t] >= ew);
        lo[t] = if counts { p } else { f32::MAX };
        hi[t] = if counts { p } else { f32::MIN };
    }
    // Minimum and maximum are exact in any order.
    for h in [8, 4, 2, 1] {
        for t in 0..h {
            lo[t] = if lo[t + h] < lo[t] { lo[t + h] } else { lo[t] };
            hi[t] = if hi[t + h] > hi[t] { hi[t + h] } else { hi[t] };
        }
    }
    let (lo, hi) = (lo[0], hi[0]);
    let at = |s: f32| [mean[0] + v[0] * s, mean[1] + v[1] * s, mean[2] + v[2] * s];
    [at(lo), at(hi)]
}

/// The sum of 16 lanes in a fixed order (halves added lane by lane, 8 + 8, 4 + 4, ...),
/// so that it vectorises and every compilation gives the same value.
#[inline(always)]
fn hsum16(x: &[f32; 16]) -> f32 {
    let mut s = *x;
    for h in [8, 4, 2, 1] {
        for t in 0..h {
            s[t] += s[t + h];
        }
    }
    s[0]
}

lane_kernel! {
    /// Least-squares endpoints of every region given the indices of `c` (f64 solve, per
    /// channel, weighted by [`Block::w`]); a region and channel whose system is singular
    /// (all indices equal, or no weight) keeps its endpoints.
    fn ls_fit / ls_fit_avx2 = ls_fit_body(blk: &Block, c: &Cand, mi: &ModeInfo) -> Fit
}

#[inline(always)]
fn ls_fit_body(blk: &Block, c: &Cand, mi: &ModeInfo) -> Fit {
    let (region, weights): (&[u8; 16], &[i32]) = if mi.two_region {
        (&PARTITIONS[c.partition as usize], &WEIGHTS3)
    } else {
        (&[0u8; 16], &WEIGHTS4)
    };
    let bits = mi.ep_bits as u32;
    let mut fit: Fit = [[[0.0; 3]; 2]; 2];
    for r in 0..2 {
        for e in 0..2 {
            for ch in 0..3 {
                fit[r][e][ch] = unquantize(c.q[r][e][ch], bits, blk.signed) as f32;
            }
        }
    }
    let regions = if mi.two_region { 2 } else { 1 };
    // Linear measure: reweight by the candidate's own decode (iteratively reweighted
    // least squares): the squared secant of the measure between each target and its
    // decoded value, so the fit weighs each error by what it costs at that distance.
    let mut wts = blk.w;
    if blk.linear.is_some() {
        let mut pals = [[[0i32; 3]; 16]; 2];
        for r in 0..regions {
            pals[r] = palette(&c.q[r], bits, blk.signed, weights);
        }
        for t in 0..16 {
            let p = &pals[(region[t] & 1) as usize][c.idx[t] as usize];
            for ch in 0..3 {
                let (d, h) = (p[ch] as f32, blk.hf[t][ch]);
                if (d - h).abs() >= 1.0 {
                    let s = (blk.gm(d as i32) - blk.g[t][ch]) / (d - h);
                    wts[t][ch] = s * s * blk.iw[t];
                }
            }
        }
    }
    // The sums of both regions at once, each channel in a lane of 4 (the 4th unused):
    // the same operations in the same texel order as one channel at a time.
    let mut sums = [[[0f64; 4]; 5]; 2];
    for t in 0..16 {
        let b = weights[c.idx[t] as usize] as f64 / 64.0;
        let a = 1.0 - b;
        let mut wt = [0f64; 4];
        let mut x = [0f64; 4];
        for ch in 0..3 {
            wt[ch] = wts[t][ch] as f64;
            x[ch] = blk.u[t][ch] as f64;
        }
        let [aa, ab, bb, ax, bx] = &mut sums[(region[t] & 1) as usize];
        for ch in 0..4 {
            aa[ch] += wt[ch] * a * a;
            ab[ch] += wt[ch] * a * b;
            bb[ch] += wt[ch] * b * b;
            ax[ch] += wt[ch] * a * x[ch];
            bx[ch] += wt[ch] * b * x[ch];
        }
    }
    for (r, fr) in fit.iter_mut().enumerate().take(regions) {
        let [aa, ab, bb, ax, bx] = &sums[r];
        for ch in 0..3 {
            let det = aa[ch] * bb[ch] - ab[ch] * ab[ch];
            if det.is_nan() || det <= 1e-9 * (aa[ch] * bb[ch]).max(1e-30) {
                continue;
            }
            fr[0][ch] = ((bb[ch] * ax[ch] - ab[ch] * bx[ch]) / det) as f32;
            fr[1][ch] = ((aa[ch] * bx[ch] - ab[ch] * ax[ch]) / det) as f32;
        }
    }
    fit
}

/// Quick endpoint quantisation (the bin index, no search) of every endpoint the mode
/// has: only to test whether a mode's deltas fit.
fn quantize_fit_rough(fit: &Fit, mi: &ModeInfo, signed: bool) -> Ends {
    let bits = mi.ep_bits as u32;
    let mut q: Ends = [[[0; 3]; 2]; 2];
    let (lo, hi, scale) = if !signed {
        (0, (1i32 << bits) - 1, (1 << bits) as f32 * (1.0 / 65536.0))
    } else {
        let max = (1i32 << (bits - 1)) - 1;
        (-max, max, (1 << (bits - 1)) as f32 * (1.0 / 32768.0))
    };
    for r in 0..2 {
        for e in 0..2 {
            for c in 0..3 {
                q[r][e][c] = ((fit[r][e][c] * scale) as i32).clamp(lo, hi);
            }
        }
    }
    if !mi.two_region {
        q[1] = [[0; 3]; 2];
    }
    q
}

/// The nearest quantisation ([`quantize_lanes`]) of every endpoint of `fit` the mode has (the others 0).
fn quantize_fit(fit: &Fit, mi: &ModeInfo, signed: bool) -> Ends {
    let bits = mi.ep_bits as u32;
    let flat: [f32; 12] = [
        fit[0][0][0],
        fit[0][0][1],
        fit[0][0][2],
        fit[0][1][0],
        fit[0][1][1],
        fit[0][1][2],
        fit[1][0][0],
        fit[1][0][1],
        fit[1][0][2],
        fit[1][1][0],
        fit[1][1][1],
        fit[1][1][2],
    ];
    let qs = quantize_lanes(&flat, bits, signed);
    let mut q: Ends = [[[0; 3]; 2]; 2];
    let regions = if mi.two_region { 2 } else { 1 };
    for r in 0..regions {
        for e in 0..2 {
            for c in 0..3 {
                q[r][e][c] = qs[r * 6 + e * 3 + c];
            }
        }
    }
    q
}

/// The endpoint of `bits` precision whose unquantised value is nearest each of 12
/// values, in lanes without branches (the bin, then the neighbour below, then above,
/// when strictly nearer).
#[inline(always)]
fn quantize_lanes(u: &[f32; 12], bits: u32, signed: bool) -> [i32; 12] {
    let mut out = [0i32; 12];
    if !signed {
        let max = (1i32 << bits) - 1;
        if bits >= 15 {
            for i in 0..12 {
                out[i] = (round(u[i]) as i32).clamp(0, max);
            }
            return out;
        }
        let unq = |q: i32| {
            let v = ((q << 16) + 0x8000) >> bits;
            let v = if q == max { 0xFFFF } else { v };
            if q == 0 {
                0
            } else {
                v
            }
        };
        for i in 0..12 {
            let x = u[i];
            let q0 = ((x * (1 << bits) as f32 / 65536.0) as i32).clamp(0, max);
            out[i] = best_of_lane(q0, max, |q| (unq(q) as f32 - x).abs());
        }
    } else {
        let max = (1i32 << (bits - 1)) - 1;
        if bits >= 16 {
            for i in 0..12 {
                out[i] = (round(u[i]) as i32).clamp(-0x7FFF, 0x7FFF);
            }
            return out;
        }
        let unq = |q: i32| {
            let v = ((q << 15) + 0x4000) >> (bits - 1);
            let v = if q >= max { 0x7FFF } else { v };
            if q == 0 {
                0
            } else {
                v
            }
        };
        for i in 0..12 {
            let mag = u[i].abs();
            let m0 = ((mag * (1 << (bits - 1)) as f32 / 32768.0) as i32).clamp(0, max);
            let m = best_of_lane(m0, max, |q| (unq(q) as f32 - mag).abs());
            out[i] = if u[i] < 0.0 { -m } else { m };
        }
    }
    out
}

/// The best of `q0` and its two neighbours by `cost`, without branches (a neighbour out of range costs infinity).
#[inline(always)]
fn best_of_lane(q0: i32, max: i32, cost: impl Fn(i32) -> f32) -> i32 {
    let c0 = cost(q0);
    let cm = if q0 > 0 { cost(q0 - 1) } else { f32::INFINITY };
    let cp = if q0 < max {
        cost(q0 + 1)
    } else {
        f32::INFINITY
    };
    let (best, bc) = if cm < c0 { (q0 - 1, cm) } else { (q0, c0) };
    if cp < bc {
        q0 + 1
    } else {
        best
    }
}

/// Fits mode `m` on `partition` from the continuous endpoints `fit`, refining.
fn try_mode(blk: &Block, m: u8, partition: u8, fit: &Fit, cfg: &Config) -> Cand {
    let mi = mode(m);
    let best = evaluate(
        blk,
        mi,
        partition,
        quantize_fit(fit, mi, blk.signed),
        cfg.exhaustive,
    );
    refined(blk, best, partition, cfg)
}

/// `best` after up to `cfg.refine` least-squares rounds (each kept while it lowers the
/// error).
fn refined(blk: &Block, mut best: Cand, partition: u8, cfg: &Config) -> Cand {
    let mi = mode(best.mode);
    for _ in 0..cfg.refine {
        if best.err == 0.0 {
            break;
        }
        let f = ls_fit(blk, &best, mi);
        let c = evaluate(
            blk,
            mi,
            partition,
            quantize_fit(&f, mi, blk.signed),
            cfg.exhaustive,
        );
        if c.err < best.err {
            best = c;
        } else {
            break;
        }
    }
    best
}

/// Region-0 membership of every texel in every partition, as lane factors:
/// `IN0[t][p]` is 1 when texel `t` is in region 0 of partition `p`, else 0.
const IN0: [[f32; 32]; 16] = {
    let mut m = [[0f32; 32]; 16];
    let mut p = 0;
    while p < 32 {
        let mut t = 0;
        while t < 16 {
            if PARTITIONS[p][t] == 0 {
                m[t][p] = 1.0;
            }
            t += 1;
        }
        p += 1;
    }
    m
};

lane_kernel! {
    /// Cheap estimate of how well each of the 32 partitions splits the block: per region,
    /// the weighted squared spread off the principal axis plus 1/49 of the spread along it
    /// (the error of 8 evenly spaced levels over a uniform spread), from the weighted
    /// moments of the targets (weighted by [`texel_weight`]; centred on the block's mean
    /// so that f32 holds the covariances).
    ///
    /// The 32 partitions are in lanes (see [`Isa`]).
    fn partition_scores / partition_scores_avx2 = partition_scores_body(blk: &Block) -> [f32; 32]
}

#[inline(always)]
fn partition_scores_body(blk: &Block) -> [f32; 32] {
    let mut mean = [0f32; 3];
    for t in 0..16 {
        for c in 0..3 {
            mean[c] += blk.u[t][c];
        }
    }
    let mean = mean.map(|m| m * (1.0 / 16.0));
    // Per texel: `w·u`, the 6 distinct `w·u·u`, and `w`.
    let mut mom = [[0f32; 10]; 16];
    let mut total = [0f32; 10];
    for t in 0..16 {
        let w = texel_weight(blk, t);
        let u = [
            blk.u[t][0] - mean[0],
            blk.u[t][1] - mean[1],
            blk.u[t][2] - mean[2],
        ];
        mom[t] = moments(w, u);
        for k in 0..10 {
            total[k] += mom[t][k];
        }
    }
    // Each lane's sum over the texels stays in a register (the texel loop unrolls).
    let mut s0 = [[0f32; 32]; 10];
    for k in 0..10 {
        for p in 0..32 {
            let mut acc = 0f32;
            for t in 0..16 {
                acc += mom[t][k] * IN0[t][p];
            }
            s0[k][p] = acc;
        }
    }
    let mut s1 = [[0f32; 32]; 10];
    for k in 0..10 {
        for p in 0..32 {
            s1[k][p] = total[k] - s0[k][p];
        }
    }
    let a = region_scores(&s0);
    let b = region_scores(&s1);
    let mut out = [0f32; 32];
    for p in 0..32 {
        out[p] = a[p] + b[p];
    }
    out
}

/// One texel's weighted moments for the partition ranking: `w·u` (3), the 6 distinct
/// `w·u·u`, and `w` (`u` centred on the block's mean).
#[inline(always)]
pub(crate) fn moments(w: f32, u: [f32; 3]) -> [f32; 10] {
    [
        w * u[0],
        w * u[1],
        w * u[2],
        w * u[0] * u[0],
        w * u[0] * u[1],
        w * u[0] * u[2],
        w * u[1] * u[1],
        w * u[1] * u[2],
        w * u[2] * u[2],
        w,
    ]
}

/// Weighted moments `s[k][p]` (sums, the weight sum last) of one region of each
/// partition `p` → residual estimate. The covariance is scaled by the power of two
/// nearest its trace, then two power steps from the row of the largest diagonal entry
/// and the Rayleigh quotient give a lower bound on the largest eigenvalue, close for
/// these 3×3 matrices.
#[inline(always)]
fn region_scores(s: &[[f32; 32]; 10]) -> [f32; 32] {
    let mut out = [0f32; 32];
    for p in 0..32 {
        out[p] = region_residual(|k| s[k][p]);
    }
    out
}

/// One region's residual estimate (see [`region_scores`]) from its weighted moments
/// `s(k)` (sums of `w·u` (3), the 6 distinct `w·u·u`, and `w`), without branches, so
/// that it runs in the lanes of its caller's loop.
#[inline(always)]
pub(crate) fn region_residual(s: impl Fn(usize) -> f32) -> f32 {
    let n = s(9);
    let some = n > 1e-12;
    let inv = 1.0 / if some { n } else { 1.0 };
    let (s0, s1, s2) = (s(0), s(1), s(2));
    let c00 = s(3) - s0 * s0 * inv;
    let c01 = s(4) - s0 * s1 * inv;
    let c02 = s(5) - s0 * s2 * inv;
    let c11 = s(6) - s1 * s1 * inv;
    let c12 = s(7) - s1 * s2 * inv;
    let c22 = s(8) - s2 * s2 * inv;
    let trace = c00 + c11 + c22;
    let spread = some && trace > 0.0;
    // Scaled by 2^-e for the trace's binary exponent e (kept in the normal range), so
    // that the scaled trace `trace · it` lies in [1, 2): exact, and no division (as
    // `1 / trace`, a third division per region: Default 1-2% faster on volume64 and
    // grace, measured in one process against the division, in alternating order).
    let e = ((trace.to_bits() >> 23) & 0xFF).clamp(1, 253);
    let it = f32::from_bits((254 - e) << 23);
    let (c00, c01, c02) = (c00 * it, c01 * it, c02 * it);
    let (c11, c12, c22) = (c11 * it, c12 * it, c22 * it);
    let (v0, v1, v2) = if c00 >= c11 && c00 >= c22 {
        (c00, c01, c02)
    } else if c11 >= c22 {
        (c01, c11, c12)
    } else {
        (c02, c12, c22)
    };
    let w0 = c00 * v0 + c01 * v1 + c02 * v2;
    let w1 = c01 * v0 + c11 * v1 + c12 * v2;
    let w2 = c02 * v0 + c12 * v1 + c22 * v2;
    let x0 = c00 * w0 + c01 * w1 + c02 * w2;
    let x1 = c01 * w0 + c11 * w1 + c12 * w2;
    let x2 = c02 * w0 + c12 * w1 + c22 * w2;
    let ww = w0 * w0 + w1 * w1 + w2 * w2;
    let wx = w0 * x0 + w1 * x1 + w2 * x2;
    // The largest eigenvalue's share of the trace.
    let lambda = if ww > 0.0 {
        (wx / if ww > 0.0 { ww * (trace * it) } else { 1.0 }).clamp(0.0, 1.0)
    } else {
        0.0
    };
    if spread {
        trace * ((1.0 - lambda) + lambda * (1.0 / 49.0))
    } else {
        0.0
    }
}

/// Blocks per task of a surface's encoding ([`encode_run`]): enough for the two-region
/// search to gather full batches of the blocks that need it, few enough to spread over
/// threads.
pub(crate) const RUN: usize = 16 * batch::L;

/// Encodes a run of prepared blocks (one variant and measure) with `profile`, in
/// order: Fast and Default with the log measure in lanes ([`batch`]), the others block
/// by block. A block's bytes do not depend on the run it is in.
pub(crate) fn encode_run(blks: &[Block], profile: Bc6hProfile) -> Vec<[u8; 16]> {
    match blks.first() {
        Some(b) if batch::applies(profile, b.measure()) => {
            let bits: Vec<[[u16; 3]; 16]> = blks.iter().map(Block::bits).collect();
            batch::encode_bits(&bits, b.signed, profile, b.isa)
        }
        _ => blks.iter().map(|b| encode_one(b, profile)).collect(),
    }
}

/// Encodes one prepared block with `profile` (as [`encode_run`]: the same bytes as in
/// any run).
pub(crate) fn encode(blk: &Block, profile: Bc6hProfile) -> [u8; 16] {
    encode_run(std::slice::from_ref(blk), profile)[0]
}

/// The per-block search.
pub(crate) fn encode_one(blk: &Block, profile: Bc6hProfile) -> [u8; 16] {
    let cfg = config(profile, blk.measure());
    // The two-region delta modes' search: `refine_two_delta` rounds.
    let cfg2 = Config {
        refine: cfg.refine_two_delta,
        ..cfg
    };
    let one = [0u8; 16];
    let e1 = pca_fit(blk, &one, 0);
    let fit1: Fit = [e1, [[0.0; 3]; 2]];
    let fits1 = |&&m: &&u8| deltas_fit(mode(m), &quantize_fit_rough(&fit1, mode(m), blk.signed));
    let first_delta = if cfg.delta_first {
        ONE_REGION_DELTA.iter().find(fits1)
    } else {
        None
    };
    // Refinement of the one-region candidates, or (`refine_one_within`) none until the
    // one-region search is done.
    let within = cfg.refine_one_within;
    let cfg1 = Config {
        refine: if within { 0 } else { cfg.refine },
        ..cfg
    };
    let mut best;
    let mut tried = false;
    if let Some(&m) = first_delta {
        best = try_mode(blk, m, 0, &fit1, &cfg1);
        tried = true;
    } else {
        best = try_mode(blk, 11, 0, &fit1, &cfg1);
    }
    for &m in &ONE_REGION_DELTA {
        if tried {
            break;
        }
        if best.err == 0.0 {
            break;
        }
        let mi = mode(m);
        if cfg.all_one_region || deltas_fit(mi, &quantize_fit_rough(&fit1, mi, blk.signed)) {
            let c = try_mode(blk, m, 0, &fit1, &cfg1);
            tried = true;
            if c.err < best.err {
                best = c;
            }
            if !cfg.all_one_region {
                break;
            }
        }
    }
    if !tried && best.err > 0.0 && (!within || best.err <= cfg.good_enough) {
        // No delta mode fits the principal-axis fit, whose extremes can span much more
        // than the fit the error measure wants (texels below the floor weigh little):
        // the most precise one that fits mode 11's refined endpoints, if any (with
        // `refine_one_within`, only for the blocks that stay one-region).
        let fit11 = ls_fit(blk, &best, mode(11));
        let fits =
            |&&m: &&u8| deltas_fit(mode(m), &quantize_fit_rough(&fit11, mode(m), blk.signed));
        if let Some(&m) = ONE_REGION_DELTA.iter().find(fits) {
            let c = try_mode(blk, m, 0, &fit11, &cfg1);
            if c.err < best.err {
                best = c;
            }
        }
    }
    if within && best.err <= cfg.good_enough {
        best = refined(blk, best, 0, &cfg);
    }
    if cfg.partitions > 0 && best.err > cfg.good_enough {
        let mut order = [(0f32, 0u8); 32];
        if cfg.partitions < 32 {
            let scores = partition_scores(blk);
            for (p, o) in order.iter_mut().enumerate() {
                *o = (scores[p], p as u8);
            }
            // The best `partitions` first; ties go to the lower partition number.
            for k in 0..cfg.partitions {
                let mut m = k;
                for j in k + 1..32 {
                    if order[j].0 < order[m].0 {
                        m = j;
                    }
                }
                // Keep the rest in partition order so ties stay deterministic.
                let chosen = order[m];
                order.copy_within(k..m, k + 1);
                order[k] = chosen;
            }
        } else {
            for (p, o) in order.iter_mut().enumerate() {
                o.1 = p as u8;
            }
        }
        for &(_, p) in &order[..cfg.partitions] {
            let region = &PARTITIONS[p as usize];
            let fit: Fit = [pca_fit(blk, region, 0), pca_fit(blk, region, 1)];
            // The most precise delta mode that fits (all of them for Best), else mode 10.
            let mut direct = true;
            for &m in &TWO_REGION_DELTA {
                let mi = mode(m);
                if cfg.all_two_region || deltas_fit(mi, &quantize_fit_rough(&fit, mi, blk.signed)) {
                    let c = try_mode(blk, m, p, &fit, &cfg2);
                    if c.err < best.err {
                        best = c;
                    }
                    if !cfg.all_two_region {
                        direct = false;
                        break;
                    }
                }
            }
            if direct {
                let c10 = try_mode(blk, 10, p, &fit, &cfg);
                // As for one region: the most precise delta mode that fits mode 10's
                // refined endpoints.
                let fit10 = ls_fit(blk, &c10, mode(10));
                if c10.err < best.err {
                    best = c10;
                }
                if !cfg.all_two_region {
                    for &m in &TWO_REGION_DELTA {
                        let mi = mode(m);
                        if deltas_fit(mi, &quantize_fit_rough(&fit10, mi, blk.signed)) {
                            let c = try_mode(blk, m, p, &fit10, &cfg2);
                            if c.err < best.err {
                                best = c;
                            }
                            break;
                        }
                    }
                }
            }
        }
        // When the search refined the delta modes less: `refine` rounds for the best
        // two-region candidate.
        let refine_best = cfg.refine_two_unsigned || blk.signed;
        if cfg.refine_two_delta < cfg.refine && mode(best.mode).two_region && refine_best {
            best = refined(blk, best, best.partition, &cfg);
        }
    }
    pack(&to_fields(&best))
}

/// The stored fields of a candidate.
fn to_fields(c: &Cand) -> Bc6hFields {
    let mi = mode(c.mode);
    let wb = mi.ep_bits as u32;
    let e = [c.q[0][0], c.q[0][1], c.q[1][0], c.q[1][1]];
    let mut f = Bc6hFields {
        mode: c.mode,
        partition: if mi.two_region { c.partition } else { 0 },
        indices: c.idx,
        ..Default::default()
    };
    for ch in 0..3 {
        f.endpoints[0][ch] = (e[0][ch] & ((1 << wb) - 1)) as u16;
        let db = mi.delta_bits[ch] as u32;
        for i in 1..mi.endpoints() {
            let v = if mi.transformed {
                wrap(e[i][ch] - e[0][ch], wb)
            } else {
                e[i][ch]
            };
            f.endpoints[i][ch] = (v & ((1 << db) - 1)) as u16;
        }
    }
    f
}

/// The error the encoder predicts for `block` against `blk` (exact decode through the
/// encoder's own palette code), for the tests' consistency check.
#[cfg(test)]
fn predicted_decode(f: &Bc6hFields, signed: bool) -> [[u16; 3]; 16] {
    let mi = mode(f.mode);
    let e = super::pack::endpoints_of(f, signed);
    let q: Ends = [[e[0], e[1]], [e[2], e[3]]];
    let (region, weights): (&[u8; 16], &[i32]) = if mi.two_region {
        (&PARTITIONS[f.partition as usize], &WEIGHTS3)
    } else {
        (&[0u8; 16], &WEIGHTS4)
    };
    let pals = [
        palette(&q[0], mi.ep_bits as u32, signed, weights),
        palette(&q[1], mi.ep_bits as u32, signed, weights),
    ];
    let mut out = [[0u16; 3]; 16];
    for t in 0..16 {
        for c in 0..3 {
            let v = pals[region[t] as usize][f.indices[t] as usize][c];
            out[t][c] = if v < 0 {
                0x8000 | (-v) as u16
            } else {
                v as u16
            };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bc6h::pack::{finish_unquantize, reference_decode, unpack};

    /// `region_residual` against the exact value from the covariance's eigenvalues
    /// (f64, nalgebra): `trace − (48/49) λ_max`. Power steps give a lower bound on
    /// `λ_max`, so the estimate is never below the exact residual (within f32
    /// rounding), and is close above it for the regions a block gives (points along a
    /// line with scatter).
    #[test]
    fn region_residual_is_the_eigenvalue_residual() {
        // f32 moments about the block mean and f32 covariances: relative to the trace.
        const ROUNDING: f64 = 1e-4;
        // Two power steps from the largest diagonal row converge slowly where the two
        // largest eigenvalues are close (a region with as much scatter as spread,
        // where the estimate matters least). Measured above the exact value, as
        // fractions of the trace: median 1e-5, 90th percentile 0.0056, worst 0.15.
        const TYPICAL: f64 = 0.01;
        const WORST: f64 = 0.2;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut worst = 0f64;
        let mut gaps = Vec::new();
        for case in 0..2000 {
            let n = 2 + case % 15;
            let scale = 10f64.powf(rnd() * 6.0 - 2.0);
            let dir = [rnd() - 0.5, rnd() - 0.5, rnd() - 0.5];
            let scatter = rnd() * rnd();
            let mut m = [0f32; 10];
            let mut exact = [[0f64; 3]; 3];
            let mut pts = Vec::new();
            for _ in 0..n {
                let t = rnd() - 0.5;
                let u: [f64; 3] =
                    std::array::from_fn(|c| scale * (t * dir[c] + scatter * (rnd() - 0.5)));
                let w = 0.1 + rnd();
                pts.push((w, u));
                let mm = moments(w as f32, u.map(|v| v as f32));
                for k in 0..10 {
                    m[k] += mm[k];
                }
            }
            let wsum: f64 = pts.iter().map(|p| p.0).sum();
            let mean: [f64; 3] =
                std::array::from_fn(|c| pts.iter().map(|p| p.0 * p.1[c]).sum::<f64>() / wsum);
            for (w, u) in &pts {
                for i in 0..3 {
                    for j in 0..3 {
                        exact[i][j] += w * (u[i] - mean[i]) * (u[j] - mean[j]);
                    }
                }
            }
            let mat = nalgebra::Matrix3::from_fn(|i, j| exact[i][j]);
            let eig = nalgebra::SymmetricEigen::new(mat).eigenvalues;
            let trace = mat.trace();
            let want = trace - 48.0 / 49.0 * eig.max();
            let got = region_residual(|k| m[k]) as f64;
            assert!(
                got >= want - ROUNDING * trace,
                "case {case}: {got} below the exact {want} (trace {trace})"
            );
            worst = worst.max((got - want) / trace);
            gaps.push((got - want) / trace);
        }
        gaps.sort_by(f64::total_cmp);
        let p90 = gaps[gaps.len() * 9 / 10];
        eprintln!("region_residual above the exact value: 90th percentile {p90:.5}, worst {worst:.5} of the trace");
        assert!(p90 <= TYPICAL, "90th percentile {p90}");
        assert!(worst <= WORST, "worst {worst}");
    }

    /// The AVX2 and AVX-512 compilations of the lane kernels (those this CPU has) and
    /// the portable one give the same bytes (each path forced on this thread), on a crop of grace.hdr (UF16,
    /// and SF16 with a bias that makes about half the values negative) and on random
    /// bit patterns, for every profile and both measures.
    #[test]
    fn simd_and_portable_paths_give_the_same_bytes() {
        let wide: Vec<Isa> = [Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|&i| i <= detect_isa())
            .collect();
        if wide.is_empty() {
            eprintln!("no AVX2 and FMA here: only the portable path runs");
            return;
        }
        let path = format!(
            "{}/../shared/data/probes/grace.hdr",
            env!("CARGO_MANIFEST_DIR")
        );
        let (map, _) = crate::envmap::EnvMap::read(std::path::Path::new(&path), Default::default())
            .unwrap_or_else(|e| panic!("{e}"));
        let crate::envmap::Layout::LatLong { width: w, .. } = map.layout() else {
            panic!("{path}: not a lat-long map");
        };
        let px = map.texels();
        let mut blocks: Vec<([[u16; 3]; 16], bool)> = Vec::new();
        // A 64×64 crop through the bright middle of the map (Best is slow).
        let (x0, y0) = (96, 32);
        for by in 0..16 {
            for bx in 0..16 {
                for signed in [false, true] {
                    let mut bits = [[0u16; 3]; 16];
                    for t in 0..16 {
                        let (x, y) = (x0 + bx * 4 + t % 4, y0 + by * 4 + t / 4);
                        for c in 0..3 {
                            let v = px[y * w + x][c];
                            let v = if signed { v - 0.5 } else { v };
                            bits[t][c] = f16::from_f32(v.min(65504.0)).to_bits();
                        }
                    }
                    blocks.push((bits, signed));
                }
            }
        }
        let mut s = 99u64;
        for i in 0..64 {
            let mut bits = [[0u16; 3]; 16];
            for tb in bits.iter_mut() {
                for v in tb.iter_mut() {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    *v = (s % 0x7BFF) as u16
                        | if i % 2 == 1 {
                            (s >> 40) as u16 & 0x8000
                        } else {
                            0
                        };
                }
            }
            blocks.push((bits, i % 2 == 1));
        }
        let run = |bits: &[[u16; 3]; 16], signed, measure, profile, isa: Isa| {
            FORCE_ISA.with(|f| f.set(Some(isa)));
            let blk = Block::from_halfs(bits, signed, measure);
            FORCE_ISA.with(|f| f.set(None));
            assert_eq!(blk.isa, isa);
            encode(&blk, profile)
        };
        for (bits, signed) in &blocks {
            let bits = bits.map(|t| t.map(|v| if *signed { v } else { v & 0x7FFF }));
            for measure in [Bc6hMeasure::Log, Bc6hMeasure::Linear] {
                for profile in [Bc6hProfile::Fast, Bc6hProfile::Default, Bc6hProfile::Best] {
                    let portable = run(&bits, *signed, measure, profile, Isa::Portable);
                    for &isa in &wide {
                        assert_eq!(
                            run(&bits, *signed, measure, profile, isa),
                            portable,
                            "{bits:?} signed {signed} {measure:?} {profile:?} {isa:?}"
                        );
                    }
                }
            }
        }
    }

    /// `finish` (signed-integer form) agrees with the spec's `finish_unquantize`.
    #[test]
    fn finish_matches_spec() {
        for v in (-0x7FFF..=0xFFFF).step_by(7) {
            if v >= 0 {
                assert_eq!(finish(v, false) as u16, finish_unquantize(v, false));
            }
            if v <= 0x7FFF {
                let s = finish(v, true);
                let bits = if s < 0 {
                    0x8000 | (-s) as u16
                } else {
                    s as u16
                };
                assert_eq!(bits, finish_unquantize(v, true), "v = {v}");
            }
        }
    }

    /// `metric` against its closed form `±1024 · log2(1 + |v| / floor)` (f64): the f32
    /// bit pattern is a piecewise-linear log2, off the true one by at most
    /// `log2(1 + m) - m` ≤ 0.0861 (at m = 1/ln 2 - 1) per term, so the difference of two
    /// such terms is within 1024 · 0.0861; also odd, monotone, and 0 at 0.
    #[test]
    fn metric_matches_log_closed_form() {
        const PL_LOG_ERR: f64 = 1024.0 * 0.0861;
        for floor in [MIN_FLOOR, 1e-3, 0.37, 12.5, 900.0] {
            let mut prev = f32::MIN;
            for h in (-0x7BFF..=0x7BFF).step_by(3) {
                let g = metric(h, floor);
                let v = f16::from_bits(h.unsigned_abs() as u16).to_f64();
                let want = (1024.0 * (1.0 + v / floor as f64).log2()).copysign(h as f64);
                assert!(
                    (g as f64 - want).abs() <= PL_LOG_ERR,
                    "h {h} floor {floor}: {g} vs {want}"
                );
                assert!(g >= prev, "not monotone at h {h}");
                assert_eq!(metric(-h, floor), -g);
                prev = g;
            }
            assert_eq!(metric(0, floor), 0.0);
        }
    }

    /// `half_mag` equals the `half` crate's conversion for every magnitude.
    #[test]
    fn half_mag_matches_half_crate() {
        for m in 0..=0x7BFFu16 {
            assert_eq!(half_mag(m as u32), f16::from_bits(m).to_f32(), "m {m:#x}");
        }
    }

    /// The linear error domain is the `half` crate's value times the scale, exactly
    /// (the scale is a power of two), odd, for every magnitude.
    #[test]
    fn linear_value_matches_half_crate() {
        for scale in [1.0f32, 1024.0, 16_777_216.0, 1.0 / 32.0] {
            for m in 0..=0x7BFFi32 {
                let want = f16::from_bits(m as u16).to_f32() * scale;
                assert_eq!(linear_value(m, scale), want, "m {m:#x}");
                assert_eq!(linear_value(-m, scale), -want, "m {m:#x}");
            }
        }
    }

    /// The linear scale is one over the half ulp at the block's largest magnitude.
    #[test]
    fn linear_scale_is_inverse_ulp_of_max() {
        for top in [0u16, 0x0123, 0x03FF, 0x0400, 0x3C00, 0x3FFF, 0x4400, 0x7BFF] {
            let mut bits = [[0u16; 3]; 16];
            bits[5][1] = top;
            let blk = Block::from_halfs(&bits, false, Bc6hMeasure::Linear);
            // The step between consecutive halves of `top`'s binade (the denormal
            // step below 0x0400).
            let ulp = if top < 0x0400 {
                f16::from_bits(1).to_f32()
            } else {
                let e = top & 0x7C00;
                f16::from_bits(e + 1).to_f32() - f16::from_bits(e).to_f32()
            };
            assert_eq!(blk.linear, Some(1.0 / ulp), "top {top:#x}");
        }
    }

    /// `quantize` returns the endpoint whose unquantised value is nearest (brute force).
    #[test]
    fn quantize_is_nearest() {
        for &signed in &[false, true] {
            for bits in [6u32, 7, 8, 9, 10, 11, 12, 16] {
                let lim = if signed { 1 << (bits - 1) } else { 1 << bits };
                for k in 0..400 {
                    let u = if signed {
                        -32767.0 + 65534.0 * k as f32 / 399.0
                    } else {
                        65535.0 * k as f32 / 399.0
                    };
                    let q = quantize(u, bits, signed);
                    let d = (unquantize(q, bits, signed) as f32 - u).abs();
                    let lo = if signed { -(lim - 1) } else { 0 };
                    let best = (lo..lim)
                        .map(|q| (unquantize(q, bits, signed) as f32 - u).abs())
                        .fold(f32::MAX, f32::min);
                    assert!(d <= best, "bits {bits} signed {signed} u {u}: {d} > {best}");
                }
            }
        }
    }

    /// The encoder's palette decode of its own output equals the spec decode, for every
    /// mode and both variants, on random data (so the error it minimises is the real one).
    #[test]
    fn encoder_palette_matches_reference_decode() {
        let mut s = 12345u64;
        let mut rnd = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        // The 8×8 surface of examples/bc6dbg.rs (tests/bc6h.rs, `reproducer_surface`):
        // its four blocks come first.
        let mut ls = 3u64;
        let surface: Vec<[f32; 3]> = (0..64)
            .map(|p| {
                let base = (p as f32 * 0.05).sin() * 2.0;
                [0, 1, 2].map(|_| {
                    ls = ls
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    base + (((ls >> 11) as f64 / (1u64 << 53) as f64) as f32 - 0.5) * 0.1
                })
            })
            .collect();
        for &signed in &[false, true] {
            for i in 0..200 {
                let mut bits = [[0u16; 3]; 16];
                for (t, tb) in bits.iter_mut().enumerate() {
                    for (c, v) in tb.iter_mut().enumerate() {
                        let r = rnd();
                        *v = if i < 4 {
                            let (bx, by) = (i % 2, i / 2);
                            let x = surface[(by * 4 + t / 4) * 8 + bx * 4 + t % 4][c];
                            f16::from_f32(if signed { x } else { x.max(0.0) }).to_bits()
                        } else {
                            (r % 0x7BFF) as u16
                                | if signed && r & (1 << 40) != 0 {
                                    0x8000
                                } else {
                                    0
                                }
                        };
                    }
                }
                let measure = if i % 2 == 0 {
                    Bc6hMeasure::Log
                } else {
                    Bc6hMeasure::Linear
                };
                let blk = Block::from_halfs(&bits, signed, measure);
                let cfg = config(Bc6hProfile::Default, measure);
                for m in 1..=14u8 {
                    let mi = mode(m);
                    let p = (rnd() % 32) as u8;
                    let region = if mi.two_region {
                        PARTITIONS[p as usize]
                    } else {
                        [0; 16]
                    };
                    let fit: Fit = [pca_fit(&blk, &region, 0), pca_fit(&blk, &region, 1)];
                    let c = try_mode(&blk, m, p, &fit, &cfg);
                    let f = to_fields(&c);
                    let packed = pack(&f);
                    assert_eq!(unpack(&packed), Some(f));
                    let refd = reference_decode(&f, signed);
                    assert_eq!(predicted_decode(&f, signed), refd, "mode {m}");
                    // The candidate's error is the measure of the spec decode (same
                    // summation order, so equal to the bit).
                    let mut e = 0f64;
                    for t in 0..16 {
                        let mut et = 0f32;
                        for ch in 0..3 {
                            let b = refd[t][ch];
                            let v = if b & 0x8000 != 0 {
                                -((b & 0x7FFF) as i32)
                            } else {
                                b as i32
                            };
                            let d = blk.gm(v) - blk.g[t][ch];
                            et += d * d;
                        }
                        e += et as f64;
                    }
                    assert_eq!(e, c.err, "mode {m} signed {signed} {measure:?}");
                }
            }
        }
    }
}
