//! BC6H (BPTC float) encoding and decoding, unsigned (UF16) and signed (SF16), all 14
//! modes.
//!
//! Why our own encoder: no Rust crate encodes signed BC6H, and the ISPC-based encoders
//! (intel_tex_2 and its ports) return garbage, up to ~65504, for negative input; probe
//! data (SH coefficients above L0) is signed. This one is pure Rust, deterministic, and
//! minimises the error the decoder actually produces.
//!
//! Units and preconditions: texels are linear RGB `f32`. A BC6H texel decodes to half
//! floats, so the representable range is `[0, 65504]` (UF16) or `[-65504, 65504]`
//! (SF16). [`encode_surface`] enforces it and counts every change in [`Bc6hStats`];
//! [`encode_block`] expects finite, in-range input (out-of-range values are clamped and
//! non-finite ones zeroed there, uncounted). Values below the half-float range (1e-30,
//! f32 denormals) round to the nearest half (0 or a half denormal), which constant blocks
//! reproduce exactly.
//!
//! Error measure (the default, [`Bc6hMeasure::Log`]): squared difference of `±1024 · log2(1 + |v| / floor)` (computed on f32
//! bit patterns), with `floor` the block's median texel magnitude times 2^-5 (at least
//! 2^-14). Well above the floor this is the squared difference of half-float bit
//! patterns, a relative, log-like error; below it errors count by their absolute size,
//! so a few near-zero (or, SF16, tiny negative) values cannot take the block's
//! precision from its bright texels. Values far below a block's median level therefore
//! keep their absolute, not their relative, accuracy (a 0 among values of ~0.1 may
//! decode as ~0.003).
//!
//! Linear measure ([`Bc6hMeasure::Linear`], [`encode_surface_with`]): the squared
//! difference of the decoded linear values, for data whose absolute error matters
//! (probe coefficients, which a shader weights and sums). Every texel then counts by
//! its absolute error: the principal-axis fit spans all of them, and the fitting
//! weights are the squared slope of the linear value against the half bits (the
//! tangent at the target, or the secant to the block's median level where steeper),
//! re-weighted at each refinement by the secant to the candidate's decode. The default
//! ([`encode_surface`], [`encode_block`]) is unchanged, byte for byte.
//!
//! Profiles (what [`Bc6hProfile`] searches):
//! - `Fast`: one-region modes only, searched as `Default` searches them (the most
//!   precise delta mode whose deltas fit the principal-axis fit; mode 11, then a delta
//!   mode fitting its refined endpoints, only when none does); one least-squares
//!   refinement.
//! - `Default`: the most precise one-region delta mode whose deltas fit the
//!   principal-axis fit (mode 11, then the most precise delta mode that fits its
//!   refined endpoints, only when none does), plus the two partitions a cheap
//!   principal-axis estimate ranks best, each with the most precise two-region delta
//!   mode whose deltas fit (else mode 10, then the most precise delta mode that fits
//!   mode 10's refined endpoints). The two-region search is skipped when one region
//!   is already within ~32 half-ulps RMS (~0.03 stops); those blocks get one
//!   refinement. With the log measure the blocks that go on to two regions skip the
//!   one-region refinement and mode 11's follow-up, the two-region candidates are
//!   compared unrefined, and only SF16 refines the best of them (UF16 takes it
//!   unrefined: 12-18% faster for RMSLE +1.5-3.8%, `docs/bc6h-notes.md`); with the
//!   linear measure the one-region candidates and the best two-region candidate are
//!   refined once (the two-region delta modes compared unrefined).
//! - `Best`: all 14 modes, all 32 partitions, up to four refinements.
//!
//! Index search: `Fast` and `Default` choose each texel's index among the three
//! palette entries nearest its projection on the line through the palette's ends in
//! half-bit space (the nearest in the error domain among those; for UF16 with the log
//! measure, among the two either side of the projection), `Best` among all of them.
//!
//! Speed: with the log measure, `Fast` and `Default` search 16 blocks at once, one per
//! SIMD lane (`encode::batch`; the blocks that one region leaves above the threshold
//! are gathered for the two-region search); the linear measure and `Best` search block
//! by block, with the 16 texels (or 32 partitions) in lanes. Every kernel exists for
//! baseline x86-64, AVX2 + FMA and AVX-512 (chosen at run time), from the same source
//! with the same IEEE operations in the same order, so the bytes do not depend on the
//! CPU, the thread count, or which blocks share a batch (unit tests compare them).

//! Decoding uses `bcdec_rs`, which matches the spec bit for bit (tested against
//! [`pack::reference_decode`]).

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

mod encode;
pub mod metrics;
pub mod modes;
pub mod pack;

use crate::error::{Error, Location, Result};
use half::f16;
use half::slice::HalfFloatSliceExt;
use rayon::prelude::*;

/// Which BC6H format: `DXGI_FORMAT_BC6H_UF16` or `_SF16`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Bc6hVariant {
    /// UF16: non-negative values only.
    Unsigned,
    /// SF16: signed values.
    Signed,
}

/// How hard the encoder searches; see the module docs for what each tries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Bc6hProfile {
    /// One-region modes, quick fit.
    Fast,
    /// One-region modes and a few well-guessed two-region partitions.
    Default,
    /// Every mode and partition.
    Best,
}

/// Which error the encoder minimises (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Bc6hMeasure {
    /// Log-like, with a floor below the block's median level: for images.
    #[default]
    Log,
    /// Squared difference of the decoded linear values: for data whose absolute error
    /// matters (probe coefficients that a shader weights and sums).
    Linear,
}

/// What [`encode_surface`] does with NaN and ±Inf: [`NonFinitePolicy::Reject`] returns
/// [`Error::NonFinite`] naming the first such texel (row-major); `Zero` replaces and
/// counts.
pub use crate::error::NonFinitePolicy;

/// What [`encode_surface`] changed. Counts are per channel value, over the surface's
/// texels (not the edge padding).
#[derive(Default, Clone, Debug, PartialEq)]
pub struct Bc6hStats {
    /// Blocks written.
    pub blocks: u64,
    /// UF16 only: negative values raised to 0.
    pub negatives_clamped: u64,
    /// Values of magnitude above 65504 clamped to ±65504.
    pub above_max_clamped: u64,
    /// NaN/Inf values replaced by 0 (with [`NonFinitePolicy::Zero`]).
    pub non_finite_zeroed: u64,
}

pub use crate::texture::HALF_MAX;

fn is_signed(v: Bc6hVariant) -> bool {
    v == Bc6hVariant::Signed
}

/// Half bits of an in-range, finite `v` for `variant` (clamping silently otherwise).
fn to_half_bits(v: f32, variant: Bc6hVariant) -> u16 {
    let v = if v.is_nan() { 0.0 } else { v };
    let v = match variant {
        Bc6hVariant::Unsigned => v.clamp(0.0, HALF_MAX),
        Bc6hVariant::Signed => v.clamp(-HALF_MAX, HALF_MAX),
    };
    half_bits(f16::from_f32(v), variant)
}

/// The bits of `h` as the variant stores them (-0.0 has no meaning for UF16, which has
/// no sign bit).
fn half_bits(h: f16, variant: Bc6hVariant) -> u16 {
    let b = h.to_bits();
    if variant == Bc6hVariant::Unsigned {
        b & 0x7FFF
    } else {
        b
    }
}

/// Encodes one 4×4 block (texels row-major). `px` must be finite and in range for the
/// variant (see the module docs). The same bytes as the block gets in any surface; for
/// many blocks, [`encode_surface`] is much faster (Fast and Default search 16 blocks
/// at once, and one block alone costs what 16 do).
pub fn encode_block(px: &[[f32; 3]; 16], variant: Bc6hVariant, profile: Bc6hProfile) -> [u8; 16] {
    encode_block_with(px, variant, profile, Bc6hMeasure::Log)
}

/// [`encode_block`] minimising `measure`.
pub fn encode_block_with(
    px: &[[f32; 3]; 16],
    variant: Bc6hVariant,
    profile: Bc6hProfile,
    measure: Bc6hMeasure,
) -> [u8; 16] {
    let mut bits = [[0u16; 3]; 16];
    for t in 0..16 {
        for c in 0..3 {
            bits[t][c] = to_half_bits(px[t][c], variant);
        }
    }
    encode::encode(
        &encode::Block::from_halfs(&bits, is_signed(variant), measure),
        profile,
    )
}

/// Decodes one block to linear RGB, texels row-major (via `bcdec_rs`).
pub fn decode_block(block: &[u8; 16], variant: Bc6hVariant) -> [[f32; 3]; 16] {
    let mut out = [0f32; 48];
    bcdec_rs::bc6h_float(block, &mut out, 12, is_signed(variant));
    let mut px = [[0f32; 3]; 16];
    for t in 0..16 {
        px[t] = [out[3 * t], out[3 * t + 1], out[3 * t + 2]];
    }
    px
}

fn block_count(width: usize, height: usize) -> Option<(usize, usize, usize)> {
    let bw = width.div_ceil(4);
    let bh = height.div_ceil(4);
    let n = bw.checked_mul(bh)?;
    n.checked_mul(16)?;
    Some((bw, bh, n))
}

/// Sanitises one channel value: finite and in the variant's range (counted in `st`);
/// `Err` carries the non-finite name.
fn sanitize(
    v: f32,
    variant: Bc6hVariant,
    policy: NonFinitePolicy,
    st: &mut Bc6hStats,
) -> std::result::Result<f32, &'static str> {
    let v = if !v.is_finite() {
        if policy == NonFinitePolicy::Reject {
            return Err(if v.is_nan() {
                "NaN"
            } else if v > 0.0 {
                "inf"
            } else {
                "-inf"
            });
        }
        st.non_finite_zeroed += 1;
        0.0
    } else {
        v
    };
    let mut v = v;
    if variant == Bc6hVariant::Unsigned && v < 0.0 {
        st.negatives_clamped += 1;
        v = 0.0;
    } else if crate::texture::clamp_to_half(&mut v) {
        st.above_max_clamped += 1;
    }
    Ok(v)
}

/// Encodes a `width × height` surface of linear RGB texels (row-major) into BC6H
/// blocks in row-major block order. Any size works: edge blocks repeat the last row
/// and column. Out-of-range values are clamped and counted (see [`Bc6hStats`]);
/// NaN/Inf follow `policy`. `what` names the texture in errors. Parallel over block
/// rows; the output does not depend on the thread count. Minimises the log measure
/// ([`Bc6hMeasure::Log`]); see [`encode_surface_with`].
pub fn encode_surface(
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    variant: Bc6hVariant,
    profile: Bc6hProfile,
    policy: NonFinitePolicy,
    what: &str,
) -> Result<(Vec<u8>, Bc6hStats)> {
    let settings = Bc6hSettings {
        variant,
        profile,
        measure: Bc6hMeasure::Log,
        non_finite: policy,
    };
    encode_surface_with(width, height, rgb, &settings, what)
}

/// Settings of [`encode_surface_with`]: the variant, the search effort, the measure
/// minimised and the non-finite policy (the shape of ISPC's and bc7enc's per-format
/// settings, with presets).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Bc6hSettings {
    /// UF16 or SF16.
    pub variant: Bc6hVariant,
    /// Search effort.
    pub profile: Bc6hProfile,
    /// The error minimised.
    pub measure: Bc6hMeasure,
    /// NaN and ±Inf.
    pub non_finite: NonFinitePolicy,
}

impl Bc6hSettings {
    /// UF16, `profile`, the log measure, non-finite values refused.
    pub fn with_profile(profile: Bc6hProfile) -> Bc6hSettings {
        Bc6hSettings {
            variant: Bc6hVariant::Unsigned,
            profile,
            measure: Bc6hMeasure::Log,
            non_finite: NonFinitePolicy::Reject,
        }
    }

    /// [`Bc6hProfile::Fast`].
    pub fn fast() -> Bc6hSettings {
        Self::with_profile(Bc6hProfile::Fast)
    }

    /// [`Bc6hProfile::Best`].
    pub fn best() -> Bc6hSettings {
        Self::with_profile(Bc6hProfile::Best)
    }
}

impl Default for Bc6hSettings {
    /// [`Bc6hProfile::Default`].
    fn default() -> Bc6hSettings {
        Self::with_profile(Bc6hProfile::Default)
    }
}

/// [`encode_surface`] with every setting given.
pub fn encode_surface_with(
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    settings: &Bc6hSettings,
    what: &str,
) -> Result<(Vec<u8>, Bc6hStats)> {
    encode_surface_weighted(width, height, rgb, None, settings, what)
}

/// [`encode_surface_with`] with a per-texel importance (`importance[i]` for texel i,
/// row-major, finite and ≥ 0): each texel's squared error counts in proportion to it
/// within its block (so `1/level²` minimises the relative error of texels of
/// different levels). Weighted blocks take the per-block search. `None`: the same
/// bytes as [`encode_surface_with`].
pub fn encode_surface_weighted(
    width: usize,
    height: usize,
    rgb: &[[f32; 3]],
    importance: Option<&[f32]>,
    settings: &Bc6hSettings,
    what: &str,
) -> Result<(Vec<u8>, Bc6hStats)> {
    let Bc6hSettings {
        variant,
        profile,
        measure,
        non_finite: policy,
    } = *settings;
    let (bw, bh, n) = block_count(width, height).ok_or_else(|| {
        Error::input(
            what,
            "size",
            "a surface size that fits in memory",
            format!("{width}×{height}"),
        )
    })?;
    let texels = width.checked_mul(height);
    if texels != Some(rgb.len()) {
        return Err(Error::input(
            what,
            "texel data",
            format!("{width}×{height} texels"),
            format!("{} texels", rgb.len()),
        ));
    }
    if let Some(iw) = importance {
        if iw.len() != rgb.len() {
            return Err(Error::input(
                what,
                "importance",
                format!("{} weights", rgb.len()),
                format!("{} weights", iw.len()),
            ));
        }
        if let Some(i) = iw.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            return Err(Error::input(
                what,
                format!("importance of texel {i}"),
                "a finite weight ≥ 0",
                iw[i].to_string(),
            ));
        }
    }
    let signed = is_signed(variant);
    let rows: Vec<(Vec<[[u16; 3]; 16]>, Bc6hStats)> = (0..bh)
        .into_par_iter()
        .map(|by| -> Result<(Vec<[[u16; 3]; 16]>, Bc6hStats)> {
            let mut st = Bc6hStats::default();
            // Sanitise this block row's texels once (each texel counted once).
            let y0 = by * 4;
            let rows_here = (height - y0).min(4);
            let mut vals = vec![0f32; rows_here * width * 3];
            for dy in 0..rows_here {
                let y = y0 + dy;
                let dst = &mut vals[dy * width * 3..(dy + 1) * width * 3];
                dst.copy_from_slice(rgb[y * width..(y + 1) * width].as_flattened());
                // A row that needs nothing (finite, in range; the usual case) is kept as it
                // is, checked in one vectorisable pass; `sanitize` leaves such values alone.
                let clean = dst.iter().fold(true, |ok, &v| {
                    ok & (v.abs() <= HALF_MAX) & (signed | (v >= 0.0))
                });
                if clean {
                    continue;
                }
                for x in 0..width {
                    let src = &rgb[y * width + x];
                    for c in 0..3 {
                        vals[(dy * width + x) * 3 + c] = sanitize(src[c], variant, policy, &mut st)
                            .map_err(|found| Error::NonFinite {
                                at: Location::new(
                                    what,
                                    format!("texel (x {x}, y {y}), channel {c}"),
                                ),
                                found: found.to_string(),
                            })?;
                    }
                }
            }
            // The whole rows at once (vector conversions where the CPU has them; the
            // same correctly rounded values as `f16::from_f32`).
            let mut hv = vec![f16::ZERO; vals.len()];
            hv.convert_from_f32_slice(&vals);
            let halfs: Vec<[u16; 3]> = hv
                .chunks_exact(3)
                .map(|t| [0, 1, 2].map(|c| half_bits(t[c], variant)))
                .collect();
            let mut out = Vec::with_capacity(bw);
            for bx in 0..bw {
                let mut bits = [[0u16; 3]; 16];
                for t in 0..16 {
                    let x = (bx * 4 + t % 4).min(width - 1);
                    let dy = (t / 4).min(rows_here - 1);
                    bits[t] = halfs[dy * width + x];
                }
                out.push(bits);
            }
            st.blocks = bw as u64;
            Ok((out, st))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut all = Vec::with_capacity(n);
    let mut stats = Bc6hStats::default();
    for (b, s) in rows {
        all.extend_from_slice(&b);
        stats.blocks += s.blocks;
        stats.negatives_clamped += s.negatives_clamped;
        stats.above_max_clamped += s.above_max_clamped;
        stats.non_finite_zeroed += s.non_finite_zeroed;
    }
    // Runs of blocks in raster order (a block's bytes do not depend on its run).
    let isa = encode::isa_available();
    // Block i's importance (edge texels repeated as the texels are).
    let block_iw = |i: usize, iw: &[f32]| -> [f32; 16] {
        let (bx, by) = (i % bw, i / bw);
        std::array::from_fn(|t| {
            let x = (bx * 4 + t % 4).min(width - 1);
            let y = (by * 4 + t / 4).min(height - 1);
            iw[y * width + x]
        })
    };
    let encoded: Vec<Vec<[u8; 16]>> = all
        .par_chunks(encode::RUN)
        .enumerate()
        .map(|(r, run)| {
            if importance.is_none() && encode::batch::applies(profile, measure) {
                return encode::batch::encode_bits(run, signed, profile, isa);
            }
            let blks: Vec<encode::Block> = run
                .iter()
                .enumerate()
                .map(|(k, bits)| {
                    let b = encode::Block::from_halfs(bits, signed, measure);
                    match importance {
                        Some(iw) => b.with_importance(&block_iw(r * encode::RUN + k, iw)),
                        None => b,
                    }
                })
                .collect();
            if importance.is_some() {
                // The per-block search (the lanes search has no weights).
                return blks
                    .iter()
                    .map(|b| encode::encode_one(b, profile))
                    .collect();
            }
            encode::encode_run(&blks, profile)
        })
        .collect();
    let mut blocks = Vec::with_capacity(n * 16);
    for run in &encoded {
        for b in run {
            blocks.extend_from_slice(b);
        }
    }
    debug_assert_eq!(blocks.len(), n * 16);
    Ok((blocks, stats))
}

/// Decodes `blocks` (row-major block order) of a `width × height` surface to linear RGB
/// texels, row-major. `Err` if the data is not exactly the surface's block count.
pub fn decode_surface(
    width: usize,
    height: usize,
    blocks: &[u8],
    variant: Bc6hVariant,
) -> Result<Vec<[f32; 3]>> {
    let (bw, _bh, n) = block_count(width, height).ok_or_else(|| {
        Error::input(
            "<bc6h data>",
            "size",
            "a surface size that fits in memory",
            format!("{width}×{height}"),
        )
    })?;
    if blocks.len() != n * 16 {
        return Err(Error::input(
            "<bc6h data>",
            format!("byte {}", blocks.len()),
            format!("{} bytes ({n} blocks of 16 for {width}×{height})", n * 16),
            format!("{} bytes", blocks.len()),
        ));
    }
    let mut out = vec![[0f32; 3]; width * height];
    for (i, chunk) in blocks.chunks_exact(16).enumerate() {
        let mut b = [0u8; 16];
        b.copy_from_slice(chunk);
        let px = decode_block(&b, variant);
        let (bx, by) = (i % bw, i / bw);
        for t in 0..16 {
            let (x, y) = (bx * 4 + t % 4, by * 4 + t / 4);
            if x < width && y < height {
                out[y * width + x] = px[t];
            }
        }
    }
    Ok(out)
}
