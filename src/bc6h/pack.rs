//! Bit packing and unpacking of BC6H blocks, and a slow from-the-spec decoder of the
//! unpacked fields (sign extension, inverse delta transform, unquantisation,
//! interpolation, final scaling) used as the tests' independent reference.
//!
//! Block layout (128 bits, LSB of byte 0 first): mode bits (2 or 5), the header fields
//! of [`crate::bc6h::modes::ModeInfo::layout`], then the texel indices in row-major
//! order, 3 bits per texel for two-region modes (46 bits) or 4 bits for one-region
//! modes (63 bits); anchor texels drop their top bit.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::modes::{mode, ModeInfo, Seg, ANCHOR2, D, MODES, PARTITIONS, WEIGHTS3, WEIGHTS4};

/// The fields of one BC6H block, as stored (before any sign extension or transform).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Bc6hFields {
    /// Spec mode number, 1..=14.
    pub mode: u8,
    /// Partition 0..32 (two-region modes; 0 for one-region modes).
    pub partition: u8,
    /// Stored endpoint fields `[w, x, y, z][r, g, b]`, each masked to its field width
    /// (`w` has the mode's endpoint precision; the others its delta/endpoint width).
    /// One-region modes use only `w` and `x`; `y` and `z` must be 0.
    pub endpoints: [[u16; 3]; 4],
    /// Texel indices, row-major; anchors must have their top bit clear.
    pub indices: [u8; 16],
}

/// Whether texel `t` is an anchor for `mode`/`partition` (its index has one bit less).
#[inline(always)]
pub fn is_anchor(mi: &ModeInfo, partition: u8, t: usize) -> bool {
    t == 0 || (mi.two_region && t == ANCHOR2[(partition & 31) as usize] as usize)
}

struct Writer {
    bits: u128,
    pos: u32,
}

impl Writer {
    #[inline(always)]
    fn put(&mut self, value: u32, n: u32) {
        let v = (value as u128) & ((1u128 << n) - 1);
        self.bits |= v << self.pos;
        self.pos += n;
    }
}

/// The field bits of `sg`, in stream order.
#[inline(always)]
fn seg_bits(sg: &Seg) -> impl Iterator<Item = u8> {
    let (first, last) = (sg.first, sg.last);
    let n = first.abs_diff(last) + 1;
    (0..n).map(move |k| if first <= last { first + k } else { first - k })
}

#[inline(always)]
fn field_value(f: &Bc6hFields, field: u8) -> u32 {
    if field == D {
        f.partition as u32
    } else {
        f.endpoints[(field / 3) as usize][(field % 3) as usize] as u32
    }
}

/// Packs `f` into a 16-byte block. Field values are masked to their widths; an anchor
/// index's top bit is dropped (the caller must keep it clear, as [`unpack`] returns 0
/// there).
pub fn pack(f: &Bc6hFields) -> [u8; 16] {
    // One copy of the packer per mode, whose layout is then a constant: its segments
    // unroll to constant shifts and masks (the loop over a layout read at run time cost
    // ~1,000 instructions a block, a tenth of the batch search's time). Tested against
    // `pack_with` for every mode.
    PACKERS[(f.mode.clamp(1, 14) - 1) as usize](f)
}

/// [`pack_known`] for every mode, in mode order.
const PACKERS: [fn(&Bc6hFields) -> [u8; 16]; 14] = [
    pack_known::<0>,
    pack_known::<1>,
    pack_known::<2>,
    pack_known::<3>,
    pack_known::<4>,
    pack_known::<5>,
    pack_known::<6>,
    pack_known::<7>,
    pack_known::<8>,
    pack_known::<9>,
    pack_known::<10>,
    pack_known::<11>,
    pack_known::<12>,
    pack_known::<13>,
];

/// [`pack`] for `MODES[M]`, its layout's segments written out one by one (at most
/// [`MAX_SEGMENTS`]) so that each is a constant.
fn pack_known<const M: usize>(f: &Bc6hFields) -> [u8; 16] {
    let mi: &'static ModeInfo = const { &MODES[M] };
    let layout: &'static [Seg] = const {
        assert!(MODES[M].layout.len() <= MAX_SEGMENTS);
        MODES[M].layout
    };
    let mut w = Writer { bits: 0, pos: 0 };
    w.put(mi.mode_value as u32, mi.mode_len as u32);
    macro_rules! segments {
        ($($i:literal)*) => {
            $(
                if $i < layout.len() {
                    put_segment(&mut w, f, &layout[$i]);
                }
            )*
        };
    }
    segments!(0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16 17 18 19 20 21 22 23);
    put_indices(&mut w, mi, f)
}

/// The most segments of any mode's layout (mode 2's and mode 10's).
const MAX_SEGMENTS: usize = 24;

/// Appends segment `sg` of its field's value.
#[inline(always)]
fn put_segment(w: &mut Writer, f: &Bc6hFields, sg: &Seg) {
    let v = field_value(f, sg.field);
    if sg.first <= sg.last {
        // Ascending: the run of bits in one step.
        w.put(v >> sg.first, (sg.last - sg.first + 1) as u32);
    } else {
        for bit in seg_bits(sg) {
            w.put(v >> bit, 1);
        }
    }
}

/// Appends the texel indices and returns the block's bytes.
#[inline(always)]
fn put_indices(w: &mut Writer, mi: &ModeInfo, f: &Bc6hFields) -> [u8; 16] {
    // The indices, gathered in one word (at most 63 bits) and stored at once.
    let ib = mi.index_bits();
    let mut word = 0u64;
    let mut n = 0;
    for (t, &ix) in f.indices.iter().enumerate() {
        let b = if is_anchor(mi, f.partition, t) {
            ib - 1
        } else {
            ib
        };
        word |= (ix as u64 & ((1 << b) - 1)) << n;
        n += b;
    }
    w.bits |= (word as u128) << w.pos;
    w.pos += n;
    debug_assert_eq!(w.pos, 128);
    w.bits.to_le_bytes()
}

/// [`pack`] with the mode's layout `mi` (`mode(f.mode)`), read at run time: the
/// reference for the per-mode copies.
#[cfg(test)]
fn pack_with(mi: &ModeInfo, f: &Bc6hFields) -> [u8; 16] {
    let mut w = Writer { bits: 0, pos: 0 };
    w.put(mi.mode_value as u32, mi.mode_len as u32);
    for sg in mi.layout {
        put_segment(&mut w, f, sg);
    }
    put_indices(&mut w, mi, f)
}

/// Unpacks a block; `None` for the four reserved mode values.
pub fn unpack(block: &[u8; 16]) -> Option<Bc6hFields> {
    let bits = u128::from_le_bytes(*block);
    let mut pos = 0u32;
    let mut get = |n: u32| -> u32 {
        let v = ((bits >> pos) & ((1u128 << n) - 1)) as u32;
        pos += n;
        v
    };
    let m2 = get(2);
    let value = if m2 < 2 { m2 } else { m2 | (get(3) << 2) };
    let mi = MODES
        .iter()
        .find(|mi| mi.mode_value as u32 == value && (mi.mode_len == 2) == (value < 2))?;
    let mut f = Bc6hFields {
        mode: mi.number,
        ..Default::default()
    };
    for sg in mi.layout {
        for bit in seg_bits(sg) {
            let v = (get(1) << bit) as u16;
            if sg.field == D {
                f.partition |= v as u8;
            } else {
                f.endpoints[(sg.field / 3) as usize][(sg.field % 3) as usize] |= v;
            }
        }
    }
    let ib = mi.index_bits();
    for t in 0..16 {
        let n = if is_anchor(mi, f.partition, t) {
            ib - 1
        } else {
            ib
        };
        f.indices[t] = get(n) as u8;
    }
    Some(f)
}

/// Sign-extends the low `bits` bits of `v`.
#[inline]
pub fn sign_extend(v: i32, bits: u32) -> i32 {
    let sh = 32 - bits;
    (v << sh) >> sh
}

/// Spec unquantisation of an endpoint of `bits` precision to the 16-bit interpolation
/// domain (unsigned: 0..=0xFFFF; signed: -0x7FFF..=0x7FFF except the spec's
/// 16-bit signed case, which passes the value through).
#[inline]
pub fn unquantize(q: i32, bits: u32, signed: bool) -> i32 {
    if !signed {
        if bits >= 15 || q == 0 {
            q
        } else if q == (1 << bits) - 1 {
            0xFFFF
        } else {
            ((q << 16) + 0x8000) >> bits
        }
    } else if bits >= 16 {
        q
    } else {
        let (neg, mag) = (q < 0, q.abs());
        let u = if mag == 0 {
            0
        } else if mag >= (1 << (bits - 1)) - 1 {
            0x7FFF
        } else {
            ((mag << 15) + 0x4000) >> (bits - 1)
        };
        if neg {
            -u
        } else {
            u
        }
    }
}

/// Spec final scaling of an interpolated value to half-float bits: ×31/64 unsigned;
/// ×31/32 of the magnitude with the sign moved to bit 15 signed.
pub fn finish_unquantize(v: i32, signed: bool) -> u16 {
    if !signed {
        ((v * 31) >> 6) as u16
    } else if v < 0 {
        // The sign is set only on a non-zero magnitude: -0 decodes as +0.
        let mag = (((-v) * 31) >> 5) as u16;
        if mag == 0 {
            0
        } else {
            0x8000 | mag
        }
    } else {
        ((v * 31) >> 5) as u16
    }
}

/// The decoded endpoints (after sign extension and the inverse transform, still at the
/// mode's endpoint precision) `[w, x, y, z][r, g, b]` of `f`.
pub fn endpoints_of(f: &Bc6hFields, signed: bool) -> [[i32; 3]; 4] {
    let mi = mode(f.mode);
    let wb = mi.ep_bits as u32;
    let mut e = [[0i32; 3]; 4];
    for c in 0..3 {
        let w = f.endpoints[0][c] as i32;
        e[0][c] = if signed { sign_extend(w, wb) } else { w };
        for (i, ei) in e.iter_mut().enumerate().take(mi.endpoints()).skip(1) {
            let raw = f.endpoints[i][c] as i32;
            let db = mi.delta_bits[c] as u32;
            ei[c] = if mi.transformed {
                let v = (w + sign_extend(raw, db)) & ((1 << wb) - 1);
                if signed {
                    sign_extend(v, wb)
                } else {
                    v
                }
            } else if signed {
                sign_extend(raw, db)
            } else {
                raw
            };
        }
    }
    e
}

/// Slow from-the-spec decode of `f` to half-float bits, texel-major `[t][channel]`.
pub fn reference_decode(f: &Bc6hFields, signed: bool) -> [[u16; 3]; 16] {
    let mi = mode(f.mode);
    let e = endpoints_of(f, signed);
    let wb = mi.ep_bits as u32;
    let mut out = [[0u16; 3]; 16];
    for t in 0..16 {
        let region = if mi.two_region {
            PARTITIONS[(f.partition & 31) as usize][t] as usize
        } else {
            0
        };
        let ix = f.indices[t] as usize;
        let wgt = if mi.two_region {
            WEIGHTS3[ix & 7]
        } else {
            WEIGHTS4[ix & 15]
        };
        for c in 0..3 {
            let a = unquantize(e[2 * region][c], wb, signed);
            let b = unquantize(e[2 * region + 1][c], wb, signed);
            let v = (a * (64 - wgt) + b * wgt + 32) >> 6;
            out[t][c] = finish_unquantize(v, signed);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-mode copies of the packer (constant layouts) against the packer reading
    /// the layout at run time, on random fields of every mode.
    #[test]
    fn per_mode_packers_match_the_general_one() {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        for m in 1..=14u8 {
            let mi = mode(m);
            for _ in 0..200 {
                let mut f = Bc6hFields {
                    mode: m,
                    partition: if mi.two_region { (rnd() % 32) as u8 } else { 0 },
                    ..Default::default()
                };
                for e in 0..mi.endpoints() {
                    for c in 0..3 {
                        let width = mi.field_width((e * 3 + c) as u8);
                        f.endpoints[e][c] = (rnd() & ((1 << width) - 1)) as u16;
                    }
                }
                for t in 0..16 {
                    let b = mi.index_bits() - is_anchor(mi, f.partition, t) as u32;
                    f.indices[t] = (rnd() & ((1 << b) - 1)) as u8;
                }
                assert_eq!(pack(&f), pack_with(mi, &f), "mode {m}");
                assert_eq!(unpack(&pack(&f)), Some(f), "mode {m}");
            }
        }
    }
}
