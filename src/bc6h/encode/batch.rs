//! The Fast and Default profiles' search with [`L`] blocks in lanes (the log measure).
//!
//! Why: the per-block search holds a block's 16 texels in lanes, but everything that
//! is done once per block or per candidate (principal-axis power steps, mode choice,
//! endpoint quantisation, delta checks, anchor swaps, least-squares solves, partition
//! ranking) is a chain of dependent scalar operations, and those chains set its speed
//! (about a third of intel_tex_2 `fast`, which runs 16 blocks per AVX-512 vector). Here
//! every per-block quantity is an array of [`L`] lanes, one block per lane, and every
//! step is a loop over the lanes that the compiler vectorises; blocks that take
//! different modes or partitions run the same code on different per-lane parameters.
//!
//! The search is [`super::encode`]'s (the same measure, the same exact palettes and the
//! same decoder arithmetic, the same index search among the 3 entries nearest each
//! texel's projection, narrowed to the 2 either side of it for UF16), with each fit
//! ordered so that its anchor texel projects nearer the first endpoint (the delta check
//! made on the fit then holds after index selection, which otherwise swaps the
//! endpoints of about half the blocks). One region (Fast stops here): the most precise
//! one-region delta mode that fits the principal-axis fit, else mode 11 and then the
//! most precise delta mode that fits mode 11's refined fit; one least-squares round
//! (Default: only for the blocks within its `good_enough`, which stay one-region).
//! Default, when the error is above its `good_enough`: the two best-ranked partitions,
//! each with the most precise two-region delta mode that fits (else mode 10; for SF16,
//! refined, then the delta modes again), and, for SF16, one least-squares round for
//! the best two-region candidate.
//!
//! Per-lane choices are written as selects of computed values, bit blends under lane
//! masks ([`blend`]) or exclusive ors: a conditional store (`if c { a[l] = b }`)
//! compiled to a branch per lane, and a choice between two values read from memory to
//! a gather or to scalar reads through a chosen address (`docs/bc6h-notes.md`, "what the
//! compiler made of the lane search"). A running minimum or best-so-far carried through
//! a loop must stay in registers: as `if c { x } else { best }` (and, where the compiler
//! saw through the mask, as a bit blend) it became a masked store to the stack, which
//! the next iteration's read waits for (store forwarding fails on masked stores); a
//! minimum is written `if p < lo { p } else { lo }` (`vminps`). `objdump -d` of
//! `phase_wide` for `vmovups …{%k}` to the stack finds them.
//! Where `std::array::from_fn`, an array's `map` or a closure called from two places
//! was left out of line (a `call` in `objdump -d` of `phase_wide`), it ran as baseline
//! x86-64 code outside the kernels' target features; those are written as loops or
//! `#[inline(always)]` functions. [`keep_better`]'s lane mask is left out of line on
//! purpose (`docs/bc6h-notes.md`, "masked stores, calls out of line").
//!
//! A lane's result depends only on its own block (lanes never mix; padding lanes are
//! discarded), and every compilation runs the same IEEE operations in the same order
//! (sums over texels run in texel order within a lane; the distances use `mul_add`,
//! one rounding on every path), so the output is the same bytes on every CPU path and
//! for every batch (tested).

use super::{
    config, finish, gm_lane, pack, to_fields, Cand, Isa, ANCHOR2, EXTREME_WEIGHT, ONE_REGION_DELTA,
    PARTITIONS, TWO_REGION_DELTA,
};
use crate::bc6h::modes::{mode, ModeInfo};
use crate::bc6h::{Bc6hMeasure, Bc6hProfile};

/// Blocks per batch: one AVX-512 vector of f32.
pub(crate) const L: usize = 16;

type F = [f32; L];
type I = [i32; L];
type M = [bool; L];
/// Quantised endpoints in lanes: `[region][endpoint][channel]`.
type EndsL = [[[I; 3]; 2]; 2];
/// Continuous endpoints (interpolation domain) in lanes.
type FitL = [[[F; 3]; 2]; 2];

/// A block's targets, transposed: `[channel][texel][lane]`.
struct Lanes {
    /// Half-bit targets as signed integers ([`super::Block::hf`]).
    hs: [[F; 16]; 3],
    /// Interpolation-domain targets ([`super::Block::u`]).
    us: [[F; 16]; 3],
    /// Error-domain targets ([`super::Block::g`]).
    gs: [[F; 16]; 3],
    /// Per-channel fitting weights ([`super::Block::w`]).
    w: [[F; 16]; 3],
    /// Texel weights ([`super::Block::tw`]).
    tw: [F; 16],
    /// The measure's floor and its bit pattern.
    floor: F,
    fb: I,
    signed: bool,
}

/// One candidate per lane.
#[derive(Clone, Copy)]
struct CandL {
    /// Block error (sum over texels, in texel order, of the squared error-domain
    /// distance over the 3 channels).
    err: F,
    mode: I,
    partition: I,
    q: EndsL,
    /// Texel indices (at most 15), bytes to keep the candidate small to copy.
    idx: [[u8; L]; 16],
}

/// Per-lane mode parameters.
#[derive(Clone, Copy)]
struct ModeL {
    number: I,
    bits: I,
    delta_bits: [I; 3],
    transformed: M,
}

/// Mode `m` in every lane.
#[inline(always)]
fn mode_uniform(m: u8) -> ModeL {
    let mi = mode(m);
    ModeL {
        number: [m as i32; L],
        bits: [mi.ep_bits as i32; L],
        delta_bits: mi.delta_bits.map(|b| [b as i32; L]),
        transformed: [mi.transformed; L],
    }
}

fn mode_lanes(m: &I) -> ModeL {
    let mi: [&ModeInfo; L] = std::array::from_fn(|l| mode(m[l] as u8));
    ModeL {
        number: *m,
        bits: std::array::from_fn(|l| mi[l].ep_bits as i32),
        delta_bits: std::array::from_fn(|c| std::array::from_fn(|l| mi[l].delta_bits[c] as i32)),
        transformed: std::array::from_fn(|l| mi[l].transformed),
    }
}

/// Whether the batch runs here: the Default profile with the log measure (the other
/// profiles and the linear measure keep the per-block search).
pub(crate) fn applies(profile: Bc6hProfile, measure: Bc6hMeasure) -> bool {
    profile != Bc6hProfile::Best && measure == Bc6hMeasure::Log
}

/// Encodes blocks given as half bits (sanitised for the variant, as for
/// [`super::Block::from_halfs`]) with the Default profile and the log measure: one 16-byte
/// block each, in order, on the compilation `isa` names. The one-region search runs on
/// every [`L`] blocks; the blocks it leaves above the profile's `good_enough` are then
/// gathered, [`L`] at a time, for the two-region search (so that blocks a region fits
/// do not pay for it).
pub(crate) fn encode_bits(
    bits: &[[[u16; 3]; 16]],
    signed: bool,
    profile: Bc6hProfile,
    isa: Isa,
) -> Vec<[u8; 16]> {
    search_bits(bits, signed, profile, isa)
        .iter()
        .map(|c| pack(&to_fields(c)))
        .collect()
}

/// The chosen candidate of every block (see [`encode_bits`]).
fn search_bits(bits: &[[[u16; 3]; 16]], signed: bool, profile: Bc6hProfile, isa: Isa) -> Vec<Cand> {
    let good_enough = config(Bc6hProfile::Default, Bc6hMeasure::Log).good_enough;
    let two = profile == Bc6hProfile::Default;
    let all: Vec<usize> = (0..bits.len()).collect();
    let mut cands: Vec<Cand> = Vec::with_capacity(bits.len());
    // Blocks whose run went on to two regions at once (every lane needed them).
    let mut done = vec![false; bits.len()];
    for run in all.chunks(L) {
        let (best, both) = phase(&gather(bits, run), signed, None, two, isa);
        cands.extend((0..run.len()).map(|l| cand_of(&best, l)));
        for &i in run {
            done[i] = both;
        }
    }
    let need: Vec<usize> = all
        .into_iter()
        .filter(|&i| two && !done[i] && cands[i].err > good_enough)
        .collect();
    for run in need.chunks(L) {
        let one = cand_lanes(&cands, run);
        let (best, _) = phase(&gather(bits, run), signed, Some(one), two, isa);
        for (l, &i) in run.iter().enumerate() {
            cands[i] = cand_of(&best, l);
        }
    }
    cands
}

/// The half bits of `bits[run[l]]` in lane `l`, `[texel][channel][lane]` (1..=L
/// blocks; padding lanes repeat the last one, and their results are dropped).
fn gather(bits: &[[[u16; 3]; 16]], run: &[usize]) -> [[[u16; L]; 3]; 16] {
    let mut out = [[[0u16; L]; 3]; 16];
    for l in 0..L {
        let b = &bits[run[l.min(run.len() - 1)]];
        for t in 0..16 {
            for c in 0..3 {
                out[t][c][l] = b[t][c];
            }
        }
    }
    out
}

/// The targets of every lane's block, as [`super::Block::from_halfs`] prepares them for the
/// log measure (the same operations, one block per lane; tested against it).
#[inline(always)]
fn lanes_from_bits(bits: &[[[u16; L]; 3]; 16], signed: bool) -> Lanes {
    let scale = if signed { 32.0 / 31.0 } else { 64.0 / 31.0 };
    let mut us = [[[0f32; L]; 16]; 3];
    let mut hi = [[[0i32; L]; 16]; 3];
    let mut hs = [[[0f32; L]; 16]; 3];
    let mut mags = [[0i32; L]; 16];
    for t in 0..16 {
        for c in 0..3 {
            for l in 0..L {
                let b = bits[t][c][l] as i32;
                let mag = (b & 0x7FFF).min(0x7BFF);
                mags[t][l] = mags[t][l].max(mag);
                let v = if signed && b & 0x8000 != 0 { -mag } else { mag };
                hi[c][t][l] = v;
                hs[c][t][l] = v as f32;
                let uv = (mag as f32 + 0.5) * scale;
                us[c][t][l] = if v == 0 {
                    0.0
                } else if v < 0 {
                    -uv
                } else {
                    uv
                };
            }
        }
    }
    // The median texel magnitude, the 8th smallest: element 7 of the magnitudes sorted
    // by a bitonic network (80 compare-exchanges, each a lane min and max; counting,
    // for every texel, the texels below it took 512 compares).
    let mut sorted = mags;
    let mut k = 2;
    while k <= 16 {
        let mut j = k / 2;
        while j > 0 {
            for i in 0..16 {
                let p = i ^ j;
                if p > i {
                    let up = i & k == 0;
                    for l in 0..L {
                        let (a, b) = (sorted[i][l], sorted[p][l]);
                        let (lo, hi) = (a.min(b), a.max(b));
                        sorted[i][l] = if up { lo } else { hi };
                        sorted[p][l] = if up { hi } else { lo };
                    }
                }
            }
            j /= 2;
        }
        k *= 2;
    }
    let median_bits = sorted[7];
    let mut floor = [0f32; L];
    let mut fb = [0i32; L];
    let mut h_floor = [0f32; L];
    let stops = (-super::FLOOR_STOPS as f32).exp2();
    for l in 0..L {
        let m = median_bits[l];
        let median = if m >= 0x400 {
            f32::from_bits(((m << 13) + (112 << 23)) as u32)
        } else {
            m as f32 * (1.0 / 16_777_216.0)
        };
        floor[l] = (median * stops).max(super::MIN_FLOOR);
        fb[l] = floor[l].to_bits() as i32;
        // The floor's half bits: the median's exponent lowered by FLOOR_STOPS when
        // that stays normal, else the least normal half (`MIN_FLOOR`).
        let stop_bits = super::FLOOR_STOPS << 10;
        h_floor[l] = if m >= 0x400 + stop_bits {
            (m - stop_bits) as f32
        } else {
            0x400 as f32
        };
    }
    let mut gs = [[[0f32; L]; 16]; 3];
    let mut dominant = [0f32; L];
    for t in 0..16 {
        for c in 0..3 {
            for l in 0..L {
                gs[c][t][l] = gm_lane(hi[c][t][l], false, 1.0, floor[l], fb[l]);
                dominant[l] += hi[c][t][l] as f32;
            }
        }
    }
    let h_med: F = std::array::from_fn(|l| median_bits[l] as f32);
    let g_med: F = std::array::from_fn(|l| gm_lane(median_bits[l], false, 1.0, floor[l], fb[l]));
    let mut w = [[[0f32; L]; 16]; 3];
    let mut tw = [[0f32; L]; 16];
    for t in 0..16 {
        for c in 0..3 {
            for l in 0..L {
                // As `from_halfs_body`: the squared secant of the measure between the
                // target and the median level (of the target's sign, or the block's
                // dominant sign below the floor).
                let h = hi[c][t][l] as f32;
                let neg = if h.abs() >= h_floor[l] {
                    h < 0.0
                } else {
                    dominant[l] < 0.0
                };
                let (r, gr) = if neg {
                    (-h_med[l], -g_med[l])
                } else {
                    (h_med[l], g_med[l])
                };
                let d = h - r;
                let sl = if d.abs() >= 1.0 {
                    (gs[c][t][l] - gr) / if d.abs() >= 1.0 { d } else { 1.0 }
                } else {
                    1.0
                };
                w[c][t][l] = sl * sl;
            }
        }
        for l in 0..L {
            tw[t][l] = (w[0][t][l] + w[1][t][l] + w[2][t][l]) * (1.0 / 3.0);
        }
    }
    Lanes {
        hs,
        us,
        gs,
        w,
        tw,
        floor,
        fb,
        signed,
    }
}

/// Lane `l` of `c`.
fn cand_of(c: &CandL, l: usize) -> Cand {
    Cand {
        err: c.err[l] as f64,
        mode: c.mode[l] as u8,
        partition: c.partition[l] as u8,
        q: std::array::from_fn(|r| {
            std::array::from_fn(|e| std::array::from_fn(|ch| c.q[r][e][ch][l]))
        }),
        idx: std::array::from_fn(|t| c.idx[t][l]),
    }
}

/// `cands[run[l]]` in lane `l` (padding as [`gather`]).
fn cand_lanes(cands: &[Cand], run: &[usize]) -> CandL {
    let pick = |l: usize| &cands[run[l.min(run.len() - 1)]];
    CandL {
        err: std::array::from_fn(|l| pick(l).err as f32),
        mode: std::array::from_fn(|l| pick(l).mode as i32),
        partition: std::array::from_fn(|l| pick(l).partition as i32),
        q: std::array::from_fn(|r| {
            std::array::from_fn(|e| {
                std::array::from_fn(|ch| std::array::from_fn(|l| pick(l).q[r][e][ch]))
            })
        }),
        idx: std::array::from_fn(|t| std::array::from_fn(|l| pick(l).idx[t])),
    }
}

/// A phase's candidates, and whether the two-region search ran on every lane.
type Phase = (CandL, bool);

/// On the blocks `bits`, in the compilation `isa` names: [`two_regions`] over `prev`;
/// or, `prev` none, [`one_region`], followed at once by [`two_regions`] (and `true`)
/// when `two` and every lane is above the Default profile's `good_enough`.
fn phase(
    bits: &[[[u16; L]; 3]; 16],
    signed: bool,
    prev: Option<CandL>,
    two: bool,
    isa: Isa,
) -> Phase {
    #[cfg(target_arch = "x86_64")]
    match isa {
        // SAFETY: `isa` names an instruction set only where it was detected at run time.
        Isa::Avx512 => return unsafe { phase_wide(bits, signed, prev, two) },
        Isa::Avx2 => return unsafe { phase_avx2(bits, signed, prev, two) },
        Isa::Portable => {}
    }
    let _ = isa;
    phase_body(bits, signed, prev, two)
}

#[inline(always)]
fn phase_body(bits: &[[[u16; L]; 3]; 16], signed: bool, prev: Option<CandL>, two: bool) -> Phase {
    let ln = lanes_from_bits(bits, signed);
    // One call site of `two_regions`: it is inlined, and two call sites doubled the
    // compiled search (64k instructions to 32k in the AVX-512 compilation).
    let (best, at_once) = match prev {
        None => {
            let best = one_region(&ln, two);
            let good_enough = config(Bc6hProfile::Default, Bc6hMeasure::Log).good_enough;
            if !(two && best.err.iter().all(|&e| e as f64 > good_enough)) {
                return (best, false);
            }
            (best, true)
        }
        Some(best) => (best, false),
    };
    (two_regions(&ln, best), at_once)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn phase_avx2(
    bits: &[[[u16; L]; 3]; 16],
    signed: bool,
    prev: Option<CandL>,
    two: bool,
) -> Phase {
    phase_body(bits, signed, prev, two)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512bw,avx512dq,avx512vl")]
unsafe fn phase_wide(
    bits: &[[[u16; L]; 3]; 16],
    signed: bool,
    prev: Option<CandL>,
    two: bool,
) -> Phase {
    phase_body(bits, signed, prev, two)
}

/// The one-region search (see the module docs). With `two` (Default), the
/// least-squares round and mode 11's follow-up run only on the blocks whose
/// principal-axis candidate is within the profile's `good_enough`, those that stay
/// one-region: the others go on to the two-region search unrefined
/// (`Config::refine_one_within`).
#[inline(always)]
fn one_region(ln: &Lanes, two: bool) -> CandL {
    let signed = ln.signed;
    let all = [[1f32; L]; 16];
    let zero_r1 = [[false; L]; 16];
    let no_anchor = [16i32; L];
    // One region.
    let e = orient(ln, pca(ln, &all), &[0; L]);
    let fit1: FitL = [e, [[[0.0; L]; 3]; 2]];
    let mut m = [11i32; L];
    for &d in ONE_REGION_DELTA.iter().rev() {
        let mp = mode_uniform(d);
        let ok = deltas_fit(&quantize_rough(&fit1, &mp, signed), &mp, false);
        for l in 0..L {
            if ok[l] {
                m[l] = d as i32;
            }
        }
    }
    let mp = mode_lanes(&m);
    let mut best = evaluate::<16, false>(
        ln,
        &mp,
        &[0; L],
        &zero_r1,
        &no_anchor,
        &quantize(&fit1, &mp, signed),
    );
    let cfg = config(Bc6hProfile::Default, Bc6hMeasure::Log);
    let within = two && cfg.refine_one_within;
    let stays: M = std::array::from_fn(|l| !within || best.err[l] as f64 <= cfg.good_enough);
    if !stays.iter().any(|&b| b) {
        return best;
    }
    let was11: M = std::array::from_fn(|l| m[l] == 11 && stays[l]);
    let refined = ls_fit::<16, false>(ln, &best, &zero_r1, &mp);
    let c = evaluate::<16, false>(
        ln,
        &mp,
        &[0; L],
        &zero_r1,
        &no_anchor,
        &quantize(&refined, &mp, signed),
    );
    keep_better(&mut best, &c, &stays);
    // No delta mode fitted the principal-axis fit: the most precise one that fits mode
    // 11's least-squares endpoints (those of its refinement round).
    if was11.iter().any(|&b| b) {
        let refined1 = refined;
        let mut m2 = [0i32; L];
        for &d in ONE_REGION_DELTA.iter().rev() {
            let mp = mode_uniform(d);
            let ok = deltas_fit(&quantize_rough(&refined1, &mp, signed), &mp, false);
            for l in 0..L {
                if ok[l] {
                    m2[l] = d as i32;
                }
            }
        }
        let try2: M = std::array::from_fn(|l| was11[l] && m2[l] != 0);
        if try2.iter().any(|&b| b) {
            let m2 = std::array::from_fn(|l| if try2[l] { m2[l] } else { 14 });
            let mp = mode_lanes(&m2);
            let c = evaluate::<16, false>(
                ln,
                &mp,
                &[0; L],
                &zero_r1,
                &no_anchor,
                &quantize(&refined1, &mp, signed),
            );
            keep_better(&mut best, &c, &try2);
        }
    }
    best
}

/// The two-region search for every lane, which then keeps what is better than `best`.
#[inline(always)]
fn two_regions(ln: &Lanes, mut best: CandL) -> CandL {
    let signed = ln.signed;
    let ranked = best_partitions(ln);
    let mut best2: Option<CandL> = None;
    for p in ranked {
        let (r1, anchor) = regions_of(&p);
        let in0: [F; 16] =
            std::array::from_fn(|t| std::array::from_fn(|l| if r1[t][l] { 0.0 } else { 1.0 }));
        let in1: [F; 16] =
            std::array::from_fn(|t| std::array::from_fn(|l| if r1[t][l] { 1.0 } else { 0.0 }));
        let fit: FitL = [
            orient(ln, pca(ln, &in0), &[0; L]),
            orient(ln, pca(ln, &in1), &anchor),
        ];
        let m = first_fit_two(&fit, signed);
        let direct: M = std::array::from_fn(|l| m[l] == 10);
        let mp = mode_lanes(&m);
        let mut c = evaluate::<8, true>(ln, &mp, &p, &r1, &anchor, &quantize(&fit, &mp, signed));
        // Signed blocks: mode 10 refined, then the most precise delta mode that fits its
        // refined endpoints (a block crossing zero, whose fit spans more than the
        // measure wants). Unsigned blocks leave mode 10 to the refinement of the best
        // candidate below: the follow-up cost 8% of grace's instructions for no better
        // RMSLE on any of the bench's images.
        if signed && direct.iter().any(|&b| b) {
            let f10 = ls_fit::<8, true>(ln, &c, &r1, &mp);
            let c10 = evaluate::<8, true>(ln, &mp, &p, &r1, &anchor, &quantize(&f10, &mp, signed));
            keep_better(&mut c, &c10, &direct);
            let f10b = ls_fit::<8, true>(ln, &c, &r1, &mp);
            let m2 = first_fit_two(&f10b, signed);
            let again: M = std::array::from_fn(|l| direct[l] && m2[l] != 10);
            if again.iter().any(|&b| b) {
                let mp2 = mode_lanes(&m2);
                let c2 =
                    evaluate::<8, true>(ln, &mp2, &p, &r1, &anchor, &quantize(&f10b, &mp2, signed));
                keep_better(&mut c, &c2, &again);
            }
        }
        match &mut best2 {
            None => best2 = Some(c),
            Some(b) => keep_better(b, &c, &[true; L]),
        }
    }
    let mut b2 = best2.expect("two partitions ranked");
    // One least-squares round for the best two-region candidate: SF16 always, UF16
    // only with `Config::refine_two_unsigned` (not Default's with the log measure).
    if signed || config(Bc6hProfile::Default, Bc6hMeasure::Log).refine_two_unsigned {
        let (r1, anchor) = regions_of(&b2.partition);
        let mp = mode_lanes(&b2.mode);
        let f = ls_fit::<8, true>(ln, &b2, &r1, &mp);
        let c = evaluate::<8, true>(
            ln,
            &mp,
            &b2.partition,
            &r1,
            &anchor,
            &quantize(&f, &mp, signed),
        );
        keep_better(&mut b2, &c, &[true; L]);
    }
    keep_better(&mut best, &b2, &[true; L]);
    best
}

/// Every lane's partition `p` as region 1's texels (`r1[t][l]`) and region 1's anchor
/// texel. Loops, not `std::array::from_fn`: that was not inlined here, and ran as
/// baseline x86-64 code behind a call, outside the kernels' target features.
#[inline(always)]
fn regions_of(p: &I) -> ([M; 16], I) {
    let mut bits = [0i32; L];
    let mut anchor = [0i32; L];
    for l in 0..L {
        bits[l] = PARTITION_BITS[p[l] as usize & 31] as i32;
        anchor[l] = ANCHOR2[p[l] as usize & 31] as i32;
    }
    let mut r1 = [[false; L]; 16];
    for t in 0..16 {
        for l in 0..L {
            r1[t][l] = (bits[l] >> t) & 1 != 0;
        }
    }
    (r1, anchor)
}

/// [`PARTITIONS`] as bit masks of region 1's texels (bit `t` for texel `t`).
const PARTITION_BITS: [u16; 32] = {
    let mut out = [0u16; 32];
    let mut p = 0;
    while p < 32 {
        let mut t = 0;
        while t < 16 {
            if PARTITIONS[p][t] == 1 {
                out[p] |= 1 << t;
            }
            t += 1;
        }
        p += 1;
    }
    out
};

/// The most precise two-region delta mode whose deltas fit `fit`, else mode 10.
#[inline(always)]
fn first_fit_two(fit: &FitL, signed: bool) -> I {
    let mut m = [10i32; L];
    for &d in TWO_REGION_DELTA.iter().rev() {
        let mp = mode_uniform(d);
        let ok = deltas_fit(&quantize_rough(fit, &mp, signed), &mp, true);
        for l in 0..L {
            if ok[l] {
                m[l] = d as i32;
            }
        }
    }
    m
}

/// `best` takes `c` in the lanes of `mask` where `c` is strictly better.
#[inline(always)]
fn keep_better(best: &mut CandL, c: &CandL, mask: &M) {
    // Built by `std::array::from_fn`, which the compiler leaves out of line here: with
    // `take` opaque the blends below stay full stores (inlined, they became masked
    // stores, which the next candidate's reads cannot be forwarded from; 0.97x).
    let take: M = std::array::from_fn(|l| mask[l] && c.err[l] < best.err[l]);
    if !take.iter().any(|&b| b) {
        return;
    }
    // Bit blends under lane masks: as `if take { c } else { best }` the compiler
    // merged the two reads into one through a chosen address, lane by lane (scalar
    // code); as `if take { best = c }`, a branch per lane.
    let m: I = std::array::from_fn(|l| -(take[l] as i32));
    for l in 0..L {
        best.err[l] = blend_f(best.err[l], c.err[l], m[l]);
        best.mode[l] = blend(best.mode[l], c.mode[l], m[l]);
        best.partition[l] = blend(best.partition[l], c.partition[l], m[l]);
    }
    for r in 0..2 {
        for e in 0..2 {
            for ch in 0..3 {
                for l in 0..L {
                    best.q[r][e][ch][l] = blend(best.q[r][e][ch][l], c.q[r][e][ch][l], m[l]);
                }
            }
        }
    }
    for t in 0..16 {
        for l in 0..L {
            let (b, n) = (best.idx[t][l], c.idx[t][l]);
            best.idx[t][l] = b ^ ((b ^ n) & m[l] as u8);
        }
    }
}

/// `n` where the lane mask `m` is all ones, `b` where it is zero.
#[inline(always)]
fn blend(b: i32, n: i32, m: i32) -> i32 {
    b ^ ((b ^ n) & m)
}

/// [`blend`] on the bits of an `f32`.
#[inline(always)]
fn blend_f(b: f32, n: f32, m: i32) -> f32 {
    f32::from_bits(blend(b.to_bits() as i32, n.to_bits() as i32, m) as u32)
}

/// Principal-axis endpoints of the texels with `inr` 1 (as [`super::pca_fit`], one
/// block per lane).
#[inline(always)]
fn pca(ln: &Lanes, inr: &[F; 16]) -> [[F; 3]; 2] {
    let ew = EXTREME_WEIGHT;
    let mut any = [false; L];
    let mut heavy = [false; L];
    let mut wts = [[0f32; L]; 16];
    let mut n = [0f32; L];
    let mut k = [0f32; L];
    let mut mean = [[0f32; L]; 3];
    let mut plain = [[0f32; L]; 3];
    for t in 0..16 {
        for l in 0..L {
            let i = inr[t][l] > 0.0;
            any[l] |= i;
            heavy[l] |= i && ln.tw[t][l] >= ew;
            wts[t][l] = ln.tw[t][l] * inr[t][l];
            n[l] += wts[t][l];
            k[l] += inr[t][l];
        }
        for c in 0..3 {
            for l in 0..L {
                mean[c][l] += wts[t][l] * ln.us[c][t][l];
            }
        }
    }
    if n.iter().any(|&v| v <= 0.0) {
        for t in 0..16 {
            for c in 0..3 {
                for l in 0..L {
                    plain[c][l] += inr[t][l] * ln.us[c][t][l];
                }
            }
        }
    }
    for c in 0..3 {
        for l in 0..L {
            // All weights 0 (every texel of the region is 0): the plain mean.
            mean[c][l] = if n[l] > 0.0 {
                mean[c][l] / n[l]
            } else {
                plain[c][l] / k[l].max(1.0)
            };
        }
    }
    // The texels about the mean, `ln.us[c][t][l] - mean[c][l]`, computed where used (as
    // an array built by nested `std::array::from_fn` it was not inlined; as a loop nest
    // the compiler ran it across texels with gathers).
    let d = |c: usize, t: usize, l: usize| ln.us[c][t][l] - mean[c][l];
    // Covariance: c00 c01 c02 c11 c12 c22.
    let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
    let mut cov = [[0f32; L]; 6];
    for t in 0..16 {
        for (s, &(i, j)) in pairs.iter().enumerate() {
            for l in 0..L {
                cov[s][l] += wts[t][l] * d(i, t, l) * d(j, t, l);
            }
        }
    }
    // The covariance scaled by its trace (eigenvalues in [0, 1]), so that four power
    // steps need no normalisation between them (a square root and a division each
    // had been a chain of latencies through the steps).
    let mut cs = cov;
    for l in 0..L {
        let tr = cov[0][l] + cov[3][l] + cov[5][l];
        let it = 1.0 / if tr > 0.0 && tr.is_finite() { tr } else { 1.0 };
        for s in 0..6 {
            cs[s][l] = cov[s][l] * it;
        }
    }
    let [c00, c01, c02, c11, c12, c22] = cs;
    let mut v = [[0f32; L]; 3];
    for l in 0..L {
        let (a, b, c) = if c00[l] >= c11[l] && c00[l] >= c22[l] {
            (c00[l], c01[l], c02[l])
        } else if c11[l] >= c22[l] {
            (c01[l], c11[l], c12[l])
        } else {
            (c02[l], c12[l], c22[l])
        };
        v[0][l] = a;
        v[1][l] = b;
        v[2][l] = c;
    }
    for _ in 0..4 {
        for l in 0..L {
            let w0 = c00[l] * v[0][l] + c01[l] * v[1][l] + c02[l] * v[2][l];
            let w1 = c01[l] * v[0][l] + c11[l] * v[1][l] + c12[l] * v[2][l];
            let w2 = c02[l] * v[0][l] + c12[l] * v[1][l] + c22[l] * v[2][l];
            v[0][l] = w0;
            v[1][l] = w1;
            v[2][l] = w2;
        }
    }
    let mut ok = [false; L];
    for l in 0..L {
        let norm = (v[0][l] * v[0][l] + v[1][l] * v[1][l] + v[2][l] * v[2][l]).sqrt();
        ok[l] = norm > 1e-20 && norm.is_finite();
        let inv = 1.0 / if ok[l] { norm } else { 1.0 };
        for c in 0..3 {
            v[c][l] = if ok[l] { v[c][l] * inv } else { 0.0 };
        }
    }
    let mut lo = [f32::MAX; L];
    let mut hi = [f32::MIN; L];
    for t in 0..16 {
        for l in 0..L {
            let p = d(0, t, l) * v[0][l] + d(1, t, l) * v[1][l] + d(2, t, l) * v[2][l];
            let counts = inr[t][l] > 0.0 && (!heavy[l] || ln.tw[t][l] >= ew);
            // As `if counts && p < lo { lo = p }`, written so that it compiles to
            // `vminps`/`vmaxps` (a short dependency chain through the texels).
            let pl = if counts { p } else { f32::MAX };
            let ph = if counts { p } else { f32::MIN };
            lo[l] = if pl < lo[l] { pl } else { lo[l] };
            hi[l] = if ph > hi[l] { ph } else { hi[l] };
        }
    }
    let mut out = [[[0f32; L]; 3]; 2];
    for c in 0..3 {
        for l in 0..L {
            let (a, b) = if ok[l] { (lo[l], hi[l]) } else { (0.0, 0.0) };
            out[0][c][l] = if any[l] {
                mean[c][l] + v[c][l] * a
            } else {
                0.0
            };
            out[1][c][l] = if any[l] {
                mean[c][l] + v[c][l] * b
            } else {
                0.0
            };
        }
    }
    out
}

/// `ends` ordered so that the texel `anchor` projects nearer the first: its index
/// will then be in the palette's lower half, so the decoder's anchor rule rarely swaps
/// the quantised endpoints after index selection, and the delta check made on the fit
/// (against the first endpoint of region 0, the base) holds for the block as stored.
#[inline(always)]
fn orient(ln: &Lanes, ends: [[F; 3]; 2], anchor: &I) -> [[F; 3]; 2] {
    // The anchor texel's value, read at its index (`anchor` < 16; a scan over the
    // texels compiled to a chain of scalar reads through chosen addresses).
    let mut x = [[0f32; L]; 3];
    for c in 0..3 {
        for l in 0..L {
            x[c][l] = ln.us[c][anchor[l] as usize & 15][l];
        }
    }
    let mut out = ends;
    for l in 0..L {
        let mut dd = 0f32;
        let mut dx = 0f32;
        for c in 0..3 {
            let d = ends[1][c][l] - ends[0][c][l];
            dd += d * d;
            dx += d * (x[c][l] - ends[0][c][l]);
        }
        let swap = dx + dx > dd;
        for c in 0..3 {
            out[0][c][l] = if swap { ends[1][c][l] } else { ends[0][c][l] };
            out[1][c][l] = if swap { ends[0][c][l] } else { ends[1][c][l] };
        }
    }
    out
}

/// The interpolation-domain value of endpoint `q` at `bits` (as
/// [`crate::bc6h::pack::unquantize`], without branches).
#[inline(always)]
fn unq(q: i32, bits: i32, signed: bool) -> i32 {
    if !signed {
        let v = (q.wrapping_shl(16).wrapping_add(0x8000)) >> bits;
        let v = if q == (1 << bits) - 1 { 0xFFFF } else { v };
        let v = if q == 0 { 0 } else { v };
        if bits >= 15 {
            q
        } else {
            v
        }
    } else {
        let mag = q.abs();
        let max = (1 << (bits - 1)) - 1;
        let u = ((mag << 15) + 0x4000) >> (bits - 1);
        let u = if mag >= max { 0x7FFF } else { u };
        let u = if mag == 0 { 0 } else { u };
        let u = if q < 0 { -u } else { u };
        if bits >= 16 {
            q
        } else {
            u
        }
    }
}

/// [`unq`] of every lane, as `f32`.
#[inline(always)]
fn unq_f32(q: &I, bits: &I, signed: bool) -> F {
    let mut out = [0f32; L];
    for l in 0..L {
        out[l] = unq(q[l], bits[l], signed) as f32;
    }
    out
}

/// `x` limited to `[lo, hi]` (integers within ±2^31; NaN counts as 0), then truncated
/// toward zero: `(x as i32).clamp(lo, hi)`, in a form that vectorises (Rust's
/// saturating `as` does not: LLVM runs it lane by lane).
#[inline(always)]
fn trunc_clamped(x: f32, lo: f32, hi: f32) -> i32 {
    let x = if x.is_nan() { 0.0 } else { x };
    let x = if x >= lo { x } else { lo };
    let x = if x <= hi { x } else { hi };
    // SAFETY: `x` is finite and within `[lo, hi]`, which i32 holds.
    unsafe { x.to_int_unchecked::<i32>() }
}

/// Round half away from zero (as [`super::round`], for |x| < 2^31).
#[inline(always)]
fn round(x: f32) -> f32 {
    let t = x.abs() + 0.5;
    // Above 2^23 every f32 is an integer.
    let r = if t >= 8_388_608.0 {
        x.abs()
    } else {
        trunc_clamped(t, 0.0, 8_388_608.0) as f32
    };
    r.copysign(x)
}

/// The endpoint of `bits` precision whose unquantised value is nearest `u` (as
/// [`super::quantize_lanes`]: the bin, then the neighbour below, then above, when
/// strictly nearer).
#[inline(always)]
fn quant_one(u: f32, bits: i32, signed: bool) -> i32 {
    if !signed {
        let max = (1i32 << bits) - 1;
        let scale = (1i32 << bits) as f32 * (1.0 / 65536.0);
        let q0 = trunc_clamped(u * scale, 0.0, max as f32);
        let near = best3(q0, max, u, bits, signed);
        let direct = trunc_clamped(round(u), 0.0, max as f32);
        if bits >= 15 {
            direct
        } else {
            near
        }
    } else {
        let max = (1i32 << (bits - 1)) - 1;
        let scale = (1i32 << (bits - 1)) as f32 * (1.0 / 32768.0);
        let mag = u.abs();
        let m0 = trunc_clamped(mag * scale, 0.0, max as f32);
        // `best3` compares unsigned magnitudes: the signed unquantisation of a
        // non-negative value is its magnitude's.
        let m = best3(m0, max, mag, bits, signed);
        let near = if u < 0.0 { -m } else { m };
        let direct = trunc_clamped(round(u), -32767.0, 32767.0);
        if bits >= 16 {
            direct
        } else {
            near
        }
    }
}

/// Of `q0 - 1`, `q0`, `q0 + 1` (within `0..=max`), the endpoint whose unquantised value
/// is nearest `x` ([`super::best_of_lane`]: `q0` unless a neighbour is strictly nearer).
/// A function, not a closure in [`quant_one`]: a closure called from both of its
/// branches was not always inlined, and then ran behind a call outside the kernels'
/// target features.
#[inline(always)]
fn best3(q0: i32, max: i32, x: f32, bits: i32, signed: bool) -> i32 {
    super::best_of_lane(q0, max, |q| (unq(q, bits, signed) as f32 - x).abs())
}

/// Nearest quantisation of every endpoint (the second region's zero when one region
/// is used: its values are ignored).
#[inline(always)]
fn quantize(fit: &FitL, mp: &ModeL, signed: bool) -> EndsL {
    let mut q = [[[[0i32; L]; 3]; 2]; 2];
    for r in 0..2 {
        for e in 0..2 {
            for c in 0..3 {
                for l in 0..L {
                    q[r][e][c][l] = quant_one(fit[r][e][c][l], mp.bits[l], signed);
                }
            }
        }
    }
    q
}

/// The bin of every endpoint (as [`super::quantize_fit_rough`]): only to test whether
/// a mode's deltas fit.
#[inline(always)]
fn quantize_rough(fit: &FitL, mp: &ModeL, signed: bool) -> EndsL {
    let mut q = [[[[0i32; L]; 3]; 2]; 2];
    for r in 0..2 {
        for e in 0..2 {
            for c in 0..3 {
                for l in 0..L {
                    let bits = mp.bits[l];
                    let (lo, hi, scale) = if !signed {
                        (
                            0,
                            (1i32 << bits) - 1,
                            (1i32 << bits) as f32 * (1.0 / 65536.0),
                        )
                    } else {
                        let max = (1i32 << (bits - 1)) - 1;
                        (-max, max, (1i32 << (bits - 1)) as f32 * (1.0 / 32768.0))
                    };
                    q[r][e][c][l] = trunc_clamped(fit[r][e][c][l] * scale, lo as f32, hi as f32);
                }
            }
        }
    }
    q
}

/// `diff` reduced modulo `2^bits` into `[-2^(bits-1), 2^(bits-1))`.
#[inline(always)]
fn wrap(diff: i32, bits: i32) -> i32 {
    let m = 1i32 << bits;
    ((diff + (m >> 1)) & (m - 1)) - (m >> 1)
}

/// Per lane: every delta fits its field, or the mode stores no deltas.
#[inline(always)]
fn deltas_fit(q: &EndsL, mp: &ModeL, two: bool) -> M {
    let mut ok = [true; L];
    let others: &[(usize, usize)] = if two {
        &[(0, 1), (1, 0), (1, 1)]
    } else {
        &[(0, 1)]
    };
    for c in 0..3 {
        for &(r, e) in others {
            for l in 0..L {
                let half = 1i32 << (mp.delta_bits[c][l] - 1);
                let d = wrap(q[r][e][c][l] - q[0][0][c][l], mp.bits[l]);
                ok[l] &= d >= -half && d < half;
            }
        }
    }
    std::array::from_fn(|l| ok[l] || !mp.transformed[l])
}

/// Moves every endpoint whose delta does not fit toward the base endpoint until it does
/// (as [`super::clamp_deltas`]), in the transformed lanes.
#[inline(always)]
fn clamp_deltas(q: &mut EndsL, mp: &ModeL, two: bool) {
    let others: &[(usize, usize)] = if two {
        &[(0, 1), (1, 0), (1, 1)]
    } else {
        &[(0, 1)]
    };
    for c in 0..3 {
        for &(r, e) in others {
            for l in 0..L {
                let half = 1i32 << (mp.delta_bits[c][l] - 1);
                let base = q[0][0][c][l];
                let v = q[r][e][c][l];
                let d = wrap(v - base, mp.bits[l]);
                let bad = mp.transformed[l] && (d < -half || d >= half);
                q[r][e][c][l] = blend(v, base + (v - base).clamp(-half, half - 1), -(bad as i32));
            }
        }
    }
}

/// The palette's interpolation weight of index `k` of `N` (`round(64 k / (N - 1))`,
/// the spec's tables).
#[inline(always)]
fn weight_of<const N: usize>(k: i32) -> i32 {
    // `(64 k + (N - 1) / 2) / (N - 1)` without an integer division: the exact quotient
    // of `64 k + (N - 1) / 2 + 1/2` lies at least `1 / (2 (N - 1))` from an integer,
    // far more than the product's rounding error, so truncating it is exact (tested).
    let n1 = (N - 1) as f32;
    let x = (64 * k) as f32 + ((N as i32 - 1) / 2) as f32 + 0.5;
    trunc_clamped(x * (1.0 / n1), 0.0, 64.0)
}

/// The error-domain values of every palette entry of region `r`'s endpoints.
#[inline(always)]
fn palette_g<const N: usize>(ln: &Lanes, q: &[[I; 3]; 2], bits: &I) -> [[F; 3]; N] {
    let signed = ln.signed;
    let mut out = [[[0f32; L]; 3]; N];
    for c in 0..3 {
        let mut a = [0i32; L];
        let mut b = [0i32; L];
        for l in 0..L {
            a[l] = unq(q[0][c][l], bits[l], signed);
            b[l] = unq(q[1][c][l], bits[l], signed);
        }
        for k in 0..N {
            let w = weight_of::<N>(k as i32);
            for l in 0..L {
                let v = finish((a[l] * (64 - w) + b[l] * w + 32) >> 6, signed);
                out[k][c][l] = gm_lane(v, false, 1.0, ln.floor[l], ln.fb[l]);
            }
        }
    }
    out
}

/// A palette's line in half-bit space: the first entry, and the direction to the last
/// scaled so that projections step by 1 per index.
type Line = ([F; 3], [F; 3]);

/// [`Line`] of the palette of endpoints `q` (as the per-block search's `select_n`).
#[inline(always)]
fn palette_line<const N: usize>(q: &[[I; 3]; 2], bits: &I, signed: bool) -> Line {
    let mut o = [[0f32; L]; 3];
    let mut d = [[0f32; L]; 3];
    let mut l2 = [0f32; L];
    for c in 0..3 {
        for l in 0..L {
            // Weight 0 and 64: the endpoints themselves.
            let p0 = finish(unq(q[0][c][l], bits[l], signed), signed) as f32;
            let p1 = finish(unq(q[1][c][l], bits[l], signed), signed) as f32;
            o[c][l] = p0;
            d[c][l] = p1 - p0;
            l2[l] += d[c][l] * d[c][l];
        }
    }
    for l in 0..L {
        let s = if l2[l] > 0.0 {
            (N - 1) as f32 / l2[l]
        } else {
            0.0
        };
        for c in 0..3 {
            d[c][l] *= s;
        }
    }
    (o, d)
}

/// Every texel's nearest palette entry (in the error domain, ties to the lower index)
/// among those nearest its projection on the palette's [`Line`] (the 2 either side
/// of it for UF16, the 3 nearest for SF16; the per-block search takes 3: a texel far
/// below its block's level may not take an entry far from its own level in half-bit
/// space, which the floored measure would allow), and the block error; with
/// `RESTRICT`, the anchors (texel 0, and `anchor1` for region 1) only in the palette's
/// lower half. The distance uses fused multiply-adds (`mul_add`: one rounding, the
/// same value on every path).
#[inline(always)]
fn select<const N: usize, const TWO: bool, const RESTRICT: bool>(
    ln: &Lanes,
    pg: [&[[F; 3]; N]; 2],
    line: [&Line; 2],
    r1: &[M; 16],
    anchor1: &I,
) -> ([[u8; L]; 16], F) {
    let [pg0, pg1] = pg;
    // UF16: the two entries either side of the projection; SF16: the three nearest it
    // (about zero, where the measure is linear and half bits are not, the nearest in
    // the error domain can be two steps from the projection; two entries cost SF16
    // 3.9% more total error on `no_worse_than_the_per_block_search`'s blocks).
    let (round_up, below) = if ln.signed { (0.5, 1) } else { (0.0, 0) };
    let mut idx = [[0u8; L]; 16];
    let mut err = [0f32; L];
    for t in 0..16 {
        let mut lim = [N as i32; L];
        if RESTRICT {
            for l in 0..L {
                lim[l] = if t == 0 || (TWO && anchor1[l] == t as i32) {
                    (N / 2) as i32
                } else {
                    N as i32
                };
            }
        }
        // Only the entries nearest the texel's projection on its palette's line.
        let mut lo = [0i32; L];
        let mut hi = [0i32; L];
        // Both regions' values are computed and one is selected: choosing the region's
        // table first compiled to gathers (a load through a selected address).
        for l in 0..L {
            let on = |(o, d): &Line| {
                (ln.hs[0][t][l] - o[0][l]) * d[0][l]
                    + (ln.hs[1][t][l] - o[1][l]) * d[1][l]
                    + (ln.hs[2][t][l] - o[2][l]) * d[2][l]
            };
            let p0 = on(line[0]);
            let proj = if TWO {
                let p1 = on(line[1]);
                if r1[t][l] {
                    p1
                } else {
                    p0
                }
            } else {
                p0
            };
            let k0 = trunc_clamped(proj + round_up, 0.0, (lim[l] - 1) as f32);
            lo[l] = k0 - below;
            hi[l] = k0 + 1;
        }
        // The entries any lane's window reaches (the others cannot be chosen).
        let k_lo = lo.iter().fold(N as i32, |m, &v| m.min(v)).max(0) as usize;
        let k_hi = hi.iter().fold(0, |m, &v| m.max(v)).min(N as i32 - 1) as usize;
        let mut bd = [f32::MAX; L];
        let mut bk = [0i32; L];
        // Region 1's entries where the texel is in region 1, by a bit blend (as a
        // select, reading one of the two tables compiled to gathers).
        let m: I = std::array::from_fn(|l| -((TWO && r1[t][l]) as i32));
        for k in k_lo..k_hi + 1 {
            for l in 0..L {
                let pick = |c: usize| {
                    if TWO {
                        blend_f(pg0[k][c][l], pg1[k][c][l], m[l])
                    } else {
                        pg0[k][c][l]
                    }
                };
                let d0 = pick(0) - ln.gs[0][t][l];
                let d1 = pick(1) - ln.gs[1][t][l];
                let d2 = pick(2) - ln.gs[2][t][l];
                let d = d0.mul_add(d0, d1.mul_add(d1, d2 * d2));
                let k = k as i32;
                let better = d < bd[l] && (!RESTRICT || k < lim[l]) && k >= lo[l] && k <= hi[l];
                let mk = -(better as i32);
                bd[l] = blend_f(bd[l], d, mk);
                bk[l] = blend(bk[l], k, mk);
            }
        }
        idx[t] = bk.map(|k| k as u8);
        for l in 0..L {
            err[l] += bd[l];
        }
    }
    (idx, err)
}

/// [`select`] on the palettes of `q` (region 1's only with `TWO`).
#[inline(always)]
fn palettes_select<const N: usize, const TWO: bool, const RESTRICT: bool>(
    ln: &Lanes,
    q: &EndsL,
    bits: &I,
    r1: &[M; 16],
    anchor1: &I,
) -> ([[u8; L]; 16], F) {
    let pg0 = palette_g::<N>(ln, &q[0], bits);
    let l0 = palette_line::<N>(&q[0], bits, ln.signed);
    if TWO {
        let pg1 = palette_g::<N>(ln, &q[1], bits);
        let l1 = palette_line::<N>(&q[1], bits, ln.signed);
        select::<N, TWO, RESTRICT>(ln, [&pg0, &pg1], [&l0, &l1], r1, anchor1)
    } else {
        select::<N, TWO, RESTRICT>(ln, [&pg0, &pg0], [&l0, &l0], r1, anchor1)
    }
}

/// Full evaluation of quantised endpoints `q`: index selection, anchor swaps, delta
/// check (clamp and re-select with the anchors in the lower half where needed), exact
/// error (as [`super::evaluate`]). `N`: 16 (one region) or 8 (two).
#[inline(always)]
fn evaluate<const N: usize, const TWO: bool>(
    ln: &Lanes,
    mp: &ModeL,
    partition: &I,
    r1: &[M; 16],
    anchor1: &I,
    q: &EndsL,
) -> CandL {
    let mut q = *q;
    let (mut idx, mut err) = palettes_select::<N, TWO, false>(ln, &q, &mp.bits, r1, anchor1);
    // Anchor swaps: region 0's anchor is texel 0; region 1's is `anchor1`.
    let half = (N / 2) as i32;
    let mut at1 = [0i32; L];
    if TWO {
        // Region 1's anchor index, `idx[anchor1][·]`, as a sum of masked terms (a
        // select here compiled to a branch per lane).
        for t in 0..16 {
            for l in 0..L {
                at1[l] |= idx[t][l] as i32 & -((anchor1[l] == t as i32) as i32);
            }
        }
    }
    let swap0: M = std::array::from_fn(|l| idx[0][l] as i32 >= half);
    let swap1: M = std::array::from_fn(|l| TWO && at1[l] >= half);
    for c in 0..3 {
        // A masked exclusive-or swap: no per-lane branch (as `if swap { swap }`), and
        // not the pair of selects `q0 = if s { q1 } else { q0 }; q1 = if s { q0 } else
        // { q1 }`, which the AVX2 compilation got wrong (rustc 1.95: channels 1 and 2 of
        // the second endpoint took the first's; caught by
        // `simd_and_portable_paths_give_the_same_bytes`).
        for l in 0..L {
            let d = (q[0][0][c][l] ^ q[0][1][c][l]) & -(swap0[l] as i32);
            q[0][0][c][l] ^= d;
            q[0][1][c][l] ^= d;
            let d = (q[1][0][c][l] ^ q[1][1][c][l]) & -(swap1[l] as i32);
            q[1][0][c][l] ^= d;
            q[1][1][c][l] ^= d;
        }
    }
    // `N - 1 - i` is `i ^ (N - 1)` for `i < N`: an exclusive or, kept in vectors.
    for t in 0..16 {
        for l in 0..L {
            let s = if TWO && r1[t][l] { swap1[l] } else { swap0[l] };
            idx[t][l] ^= if s { (N - 1) as u8 } else { 0 };
        }
    }
    let fits = deltas_fit(&q, mp, TWO);
    if fits.iter().any(|&f| !f) {
        clamp_deltas(&mut q, mp, TWO);
        let (i2, e2) = palettes_select::<N, TWO, true>(ln, &q, &mp.bits, r1, anchor1);
        for l in 0..L {
            err[l] = if fits[l] { err[l] } else { e2[l] };
        }
        for t in 0..16 {
            for l in 0..L {
                idx[t][l] = if fits[l] { idx[t][l] } else { i2[t][l] };
            }
        }
    }
    CandL {
        err,
        mode: mp.number,
        partition: if TWO { *partition } else { [0; L] },
        q,
        idx,
    }
}

/// Weighted least-squares endpoints of every region for the indices of `c` (f64 sums
/// in texel order, per channel, weighted by [`super::Block::w`]); a region and channel whose
/// system is singular keeps its endpoints (as [`super::ls_fit`]).
#[inline(always)]
fn ls_fit<const N: usize, const TWO: bool>(
    ln: &Lanes,
    c: &CandL,
    r1: &[M; 16],
    mp: &ModeL,
) -> FitL {
    let signed = ln.signed;
    // One lane array at a time (as a nest of loops over the lanes innermost, the
    // compiler ran it across regions and channels with gathers; as the arrays' `map`,
    // it was not inlined).
    let mut fit: FitL = [[[[0f32; L]; 3]; 2]; 2];
    for r in 0..2 {
        for e in 0..2 {
            for ch in 0..3 {
                fit[r][e][ch] = unq_f32(&c.q[r][e][ch], &mp.bits, signed);
            }
        }
    }
    let regions = if TWO { 2 } else { 1 };
    for ch in 0..3 {
        // aa, ab, bb, ax, bx per region.
        let mut s = [[[0f64; L]; 5]; 2];
        for t in 0..16 {
            for l in 0..L {
                let b = weight_of::<N>(c.idx[t][l] as i32) as f64 / 64.0;
                let a = 1.0 - b;
                let wt = ln.w[ch][t][l] as f64;
                let x = ln.us[ch][t][l] as f64;
                let in1 = TWO && r1[t][l];
                let (w0, w1) = if in1 { (0.0, wt) } else { (wt, 0.0) };
                s[0][0][l] += w0 * a * a;
                s[0][1][l] += w0 * a * b;
                s[0][2][l] += w0 * b * b;
                s[0][3][l] += w0 * a * x;
                s[0][4][l] += w0 * b * x;
                if TWO {
                    s[1][0][l] += w1 * a * a;
                    s[1][1][l] += w1 * a * b;
                    s[1][2][l] += w1 * b * b;
                    s[1][3][l] += w1 * a * x;
                    s[1][4][l] += w1 * b * x;
                }
            }
        }
        for r in 0..regions {
            for l in 0..L {
                let [aa, ab, bb, ax, bx] =
                    [s[r][0][l], s[r][1][l], s[r][2][l], s[r][3][l], s[r][4][l]];
                let det = aa * bb - ab * ab;
                let singular = det.is_nan() || det <= 1e-9 * (aa * bb).max(1e-30);
                let inv = 1.0 / if singular { 1.0 } else { det };
                let ok = -(!singular as i32);
                fit[r][0][ch][l] =
                    blend_f(fit[r][0][ch][l], ((bb * ax - ab * bx) * inv) as f32, ok);
                fit[r][1][ch][l] =
                    blend_f(fit[r][1][ch][l], ((aa * bx - ab * ax) * inv) as f32, ok);
            }
        }
    }
    fit
}

/// The two partitions ranked best per lane by [`super::partition_scores`]'s estimate
/// (ties to the lower partition number).
#[inline(always)]
fn best_partitions(ln: &Lanes) -> [I; 2] {
    let mut mean = [[0f32; L]; 3];
    for c in 0..3 {
        for t in 0..16 {
            for l in 0..L {
                mean[c][l] += ln.us[c][t][l];
            }
        }
        for l in 0..L {
            mean[c][l] *= 1.0 / 16.0;
        }
    }
    // Per texel: w·u (3), the 6 distinct w·u·u, w.
    let mut mom = [[[0f32; L]; 10]; 16];
    let mut total = [[0f32; L]; 10];
    for t in 0..16 {
        for l in 0..L {
            let w = ln.tw[t][l];
            let u = [
                ln.us[0][t][l] - mean[0][l],
                ln.us[1][t][l] - mean[1][l],
                ln.us[2][t][l] - mean[2][l],
            ];
            let m = super::moments(w, u);
            for k in 0..10 {
                mom[t][k][l] = m[k];
                total[k][l] += m[k];
            }
        }
    }
    let mut best = [[0i32; L]; 2];
    let mut bs = [[f32::MAX; L]; 2];
    for p in 0..32 {
        // Region 0's sums, in texel order (its texels only: the others add 0).
        let mut s0 = [[0f32; L]; 10];
        for t in 0..16 {
            if PARTITIONS[p][t] != 0 {
                continue;
            }
            for k in 0..10 {
                for l in 0..L {
                    s0[k][l] += mom[t][k][l];
                }
            }
        }
        let mut s1 = [[0f32; L]; 10];
        for k in 0..10 {
            for l in 0..L {
                s1[k][l] = total[k][l] - s0[k][l];
            }
        }
        let a = region_score(&s0);
        let b = region_score(&s1);
        for l in 0..L {
            let sc = a[l] + b[l];
            let first = sc < bs[0][l];
            let second = !first && sc < bs[1][l];
            let (m0, m1) = (-(first as i32), -(second as i32));
            // Where `first`, entry 0 moves down to 1; where `second`, `sc` enters at 1.
            bs[1][l] = blend_f(blend_f(bs[1][l], bs[0][l], m0), sc, m1);
            best[1][l] = blend(blend(best[1][l], best[0][l], m0), p as i32, m1);
            bs[0][l] = blend_f(bs[0][l], sc, m0);
            best[0][l] = blend(best[0][l], p as i32, m0);
        }
    }
    best
}

/// One region's residual estimate per lane from its weighted moments (as
/// [`super::region_scores`]).
#[inline(always)]
fn region_score(s: &[F; 10]) -> F {
    let mut out = [0f32; L];
    for l in 0..L {
        out[l] = super::region_residual(|k| s[k][l]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::{detect_isa, Block};
    use super::*;
    use crate::bc6h::modes::{WEIGHTS3, WEIGHTS4};

    #[test]
    fn weight_formula_is_the_spec_tables() {
        for k in 0..16 {
            assert_eq!(weight_of::<16>(k), WEIGHTS4[k as usize]);
        }
        for k in 0..8 {
            assert_eq!(weight_of::<8>(k), WEIGHTS3[k as usize]);
        }
    }

    #[test]
    fn unquantize_matches_the_decoder() {
        for signed in [false, true] {
            for bits in [6, 7, 8, 9, 10, 11, 12, 16] {
                let (lo, hi) = if signed {
                    (-(1 << (bits - 1)) + 1, (1 << (bits - 1)) - 1)
                } else {
                    (0, (1 << bits) - 1)
                };
                for q in lo..=hi {
                    assert_eq!(
                        unq(q, bits, signed),
                        crate::bc6h::pack::unquantize(q, bits as u32, signed),
                        "q {q} bits {bits} signed {signed}"
                    );
                }
            }
        }
    }

    #[test]
    fn quantize_matches_the_per_block_search() {
        let mut s = 7u64;
        for signed in [false, true] {
            for bits in [6, 7, 8, 9, 10, 11, 12, 16] {
                for _ in 0..2000 {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    let u = if signed {
                        (s % 65535) as f32 - 32767.0
                    } else {
                        (s % 65536) as f32
                    } + ((s >> 20) % 1000) as f32 / 1000.0;
                    assert_eq!(
                        quant_one(u, bits, signed),
                        super::super::quantize(u, bits as u32, signed),
                        "u {u} bits {bits} signed {signed}"
                    );
                }
            }
        }
    }

    /// Test blocks: slices of the bench's smooth synthetic volume (log10 of each
    /// channel a smooth function spanning -3..3), `n` blocks of half bits, UF16 or SF16
    /// (shifted so that about a third of the values are negative).
    fn volume_bits(n: usize, signed: bool) -> Vec<[[u16; 3]; 16]> {
        let mut out = Vec::with_capacity(n);
        for b in 0..n {
            let (bx, by, z) = (b % 16, (b / 16) % 16, b / 256);
            let mut bits = [[0u16; 3]; 16];
            for t in 0..16 {
                let (x, y) = (bx * 4 + t % 4, by * 4 + t / 4);
                let (fx, fy, fz) = (x as f64 / 63.0, y as f64 / 63.0, z as f64 / 63.0);
                for c in 0..3 {
                    let ph = c as f64 * 2.1;
                    let s = ((fx * 2.0 + fy * 1.3 + fz * 0.7 + 0.2 * c as f64)
                        * std::f64::consts::PI
                        + ph)
                        .sin()
                        * ((fy * 1.1 - fz * 1.7) * std::f64::consts::PI + ph).cos();
                    let v = 10f64.powf(3.0 * s) as f32;
                    let v = if signed { v - 0.5 } else { v };
                    let h = half::f16::from_f32(v).to_bits();
                    bits[t][c] = if signed { h } else { h & 0x7FFF };
                }
            }
            out.push(bits);
        }
        out
    }

    fn prepared(bits: &[[[u16; 3]; 16]], signed: bool) -> Vec<Block> {
        bits.iter()
            .map(|b| Block::from_halfs(b, signed, crate::bc6h::Bc6hMeasure::Log))
            .collect()
    }

    /// The lanes' targets, weights and floors are exactly what the per-block
    /// preparation computes, block by block (volume blocks, random bit patterns).
    #[test]
    fn lanes_match_the_block_preparation() {
        let mut s = 3u64;
        for signed in [false, true] {
            let mut bits = volume_bits(32, signed);
            for _ in 0..32 {
                let mut b = [[0u16; 3]; 16];
                for v in b.iter_mut().flatten() {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    *v = (s % 0x7C00) as u16 | if signed { (s >> 40) as u16 & 0x8000 } else { 0 };
                }
                bits.push(b);
            }
            let blks = prepared(&bits, signed);
            for run in (0..bits.len()).collect::<Vec<_>>().chunks(L) {
                let ln = lanes_from_bits(&gather(&bits, run), signed);
                for (l, &i) in run.iter().enumerate() {
                    let b = &blks[i];
                    assert_eq!(ln.floor[l].to_bits(), b.floor.to_bits(), "block {i} floor");
                    for t in 0..16 {
                        assert_eq!(ln.tw[t][l].to_bits(), b.tw[t].to_bits(), "block {i} tw {t}");
                        for c in 0..3 {
                            assert_eq!(
                                ln.us[c][t][l].to_bits(),
                                b.u[t][c].to_bits(),
                                "block {i} u"
                            );
                            assert_eq!(
                                ln.gs[c][t][l].to_bits(),
                                b.g[t][c].to_bits(),
                                "block {i} g"
                            );
                            assert_eq!(ln.w[c][t][l].to_bits(), b.w[t][c].to_bits(), "block {i} w");
                        }
                    }
                }
            }
        }
    }

    /// The block's error in the encoder's measure, from the reference decode of `enc`.
    fn decoded_error(blk: &Block, enc: &[u8; 16]) -> f64 {
        let f = crate::bc6h::pack::unpack(enc).expect("a valid block");
        let d = crate::bc6h::pack::reference_decode(&f, blk.signed);
        let mut e = 0f64;
        for t in 0..16 {
            for c in 0..3 {
                let v = d[t][c];
                let h = if blk.signed && v & 0x8000 != 0 {
                    -((v & 0x7FFF) as i32)
                } else {
                    v as i32
                };
                let x = (blk.gm(h) - blk.g[t][c]) as f64;
                e += x * x;
            }
        }
        e
    }

    /// Relative difference allowed between the search's own block error (f32 sums) and
    /// the error recomputed from the decoded block (f64 sums of the same f32 terms).
    const SUM_ROUNDING: f64 = 1e-5;

    /// The error the search believes it chose is the error the decoder gives: every
    /// palette, anchor swap, delta clamp and mode's fields agree with the reference
    /// decoder (UF16 and SF16).
    #[test]
    fn predicted_error_is_the_decoded_error() {
        for signed in [false, true] {
            let bits = volume_bits(512, signed);
            let blks = prepared(&bits, signed);
            let cands = search_bits(&bits, signed, Bc6hProfile::Default, detect_isa());
            for (i, (b, c)) in blks.iter().zip(&cands).enumerate() {
                let e = decoded_error(b, &pack(&to_fields(c)));
                assert!(
                    (e - c.err).abs() <= SUM_ROUNDING * e.max(1.0),
                    "block {i} signed {signed} mode {}: predicted {} decoded {e}",
                    c.mode,
                    c.err
                );
            }
        }
    }

    /// A block's bytes do not depend on the blocks it is searched with: alone, in runs
    /// of other sizes and offsets.
    #[test]
    fn bytes_do_not_depend_on_the_run() {
        let bits = volume_bits(200, false);
        let isa = detect_isa();
        let whole = encode_bits(&bits, false, Bc6hProfile::Default, isa);
        for i in [0, 17, 99, 199] {
            assert_eq!(
                encode_bits(&bits[i..=i], false, Bc6hProfile::Default, isa)[0],
                whole[i],
                "block {i} alone"
            );
        }
        let tail = encode_bits(&bits[37..], false, Bc6hProfile::Default, isa);
        assert_eq!(&tail[..], &whole[37..]);
    }

    /// Allowed excess of the batch search's total error over the per-block Default
    /// search's: the two orient their fits differently, and neither may be much worse
    /// (measured: the batch 5.4% lower UF16, 0.2% lower SF16).
    const VS_PER_BLOCK: f64 = 1.01;

    /// The search in lanes is at least as good, in the encoder's own measure, as the
    /// per-block Default search it replaces (an independent implementation of the
    /// same search), UF16 and SF16.
    #[test]
    fn no_worse_than_the_per_block_search() {
        for signed in [false, true] {
            let bits = volume_bits(768, signed);
            let blks = prepared(&bits, signed);
            let ours = encode_bits(&bits, signed, Bc6hProfile::Default, detect_isa());
            let (mut a, mut b) = (0f64, 0f64);
            for (blk, enc) in blks.iter().zip(&ours) {
                a += decoded_error(blk, enc);
                b += decoded_error(blk, &super::super::encode_one(blk, Bc6hProfile::Default));
            }
            eprintln!(
                "signed {signed}: batch / per-block total error {:.4}",
                a / b
            );
            assert!(
                a <= b * VS_PER_BLOCK,
                "signed {signed}: batch {a} per-block {b}"
            );
        }
    }
}
