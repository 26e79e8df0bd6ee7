//! The BC6H mode tables: the 14 modes' mode bits, precisions and bit layouts, the 32
//! two-region partitions, their anchor (fix-up) texels and the interpolation weights.
//!
//! Everything here is transcribed from the Microsoft "BC6H Format" page (section
//! "BC6H Compressed Endpoint Format", the same table as the Khronos Data Format
//! Specification's BC6H section). Modes are numbered 1..=14 as in the spec. The tests
//! check every layout bit for bit against `bcdec_rs`.

// Texel (0..16) and channel (0..3) loops index several arrays at once; indices read
// closer to the spec than zipped iterators.
#![allow(clippy::needless_range_loop)]

/// Endpoint fields, in the spec's names: `w`, `x` are region 0's two endpoints,
/// `y`, `z` region 1's; `r`, `g`, `b` the channel. Field index = endpoint * 3 + channel.
pub const RW: u8 = 0;
/// See [`RW`].
pub const GW: u8 = 1;
/// See [`RW`].
pub const BW: u8 = 2;
/// See [`RW`].
pub const RX: u8 = 3;
/// See [`RW`].
pub const GX: u8 = 4;
/// See [`RW`].
pub const BX: u8 = 5;
/// See [`RW`].
pub const RY: u8 = 6;
/// See [`RW`].
pub const GY: u8 = 7;
/// See [`RW`].
pub const BY: u8 = 8;
/// See [`RW`].
pub const RZ: u8 = 9;
/// See [`RW`].
pub const GZ: u8 = 10;
/// See [`RW`].
pub const BZ: u8 = 11;
/// The partition number `d[4:0]`.
pub const D: u8 = 12;

/// A run of bits of one field, in stream order: bits `first`, `first ± 1`, ..., `last`
/// of `field` are stored one after another (LSB of the stream first). The spec's
/// `rw[9:0]` is `first = 0, last = 9`; its reversed notation `rw[10:15]` is
/// `first = 15, last = 10`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Seg {
    /// Field index ([`RW`] .. [`D`]).
    pub field: u8,
    /// First bit stored.
    pub first: u8,
    /// Last bit stored.
    pub last: u8,
}

const fn s(field: u8, first: u8, last: u8) -> Seg {
    Seg { field, first, last }
}
/// A single bit.
const fn b(field: u8, bit: u8) -> Seg {
    Seg {
        field,
        first: bit,
        last: bit,
    }
}

/// One BC6H mode.
#[derive(Clone, Copy, Debug)]
pub struct ModeInfo {
    /// Spec mode number, 1..=14.
    pub number: u8,
    /// The mode bits' value (read LSB first).
    pub mode_value: u8,
    /// 2 (modes 1, 2) or 5.
    pub mode_len: u8,
    /// Two regions (modes 1..=10, with a 5-bit partition) or one (11..=14).
    pub two_region: bool,
    /// Endpoints after the first are stored as deltas from it.
    pub transformed: bool,
    /// Precision of endpoint `w` (and of every endpoint after the inverse transform).
    pub ep_bits: u8,
    /// Stored width of the other endpoints (deltas when `transformed`), per channel.
    pub delta_bits: [u8; 3],
    /// Header layout after the mode bits (endpoints and partition), in stream order.
    pub layout: &'static [Seg],
}

impl ModeInfo {
    /// Number of endpoints stored (4 or 2).
    pub fn endpoints(&self) -> usize {
        if self.two_region {
            4
        } else {
            2
        }
    }
    /// Index bits per texel (3 or 4).
    pub fn index_bits(&self) -> u32 {
        if self.two_region {
            3
        } else {
            4
        }
    }
    /// Stored width of field `f` (endpoint `f / 3`, channel `f % 3`).
    pub fn field_width(&self, f: u8) -> u8 {
        if f == D {
            5
        } else if f < 3 {
            self.ep_bits
        } else {
            self.delta_bits[(f % 3) as usize]
        }
    }
}

const L1: &[Seg] = &[
    b(GY, 4),
    b(BY, 4),
    b(BZ, 4),
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 4),
    b(GZ, 4),
    s(GY, 0, 3),
    s(GX, 0, 4),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 4),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 4),
    b(BZ, 2),
    s(RZ, 0, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L2: &[Seg] = &[
    b(GY, 5),
    b(GZ, 4),
    b(GZ, 5),
    s(RW, 0, 6),
    b(BZ, 0),
    b(BZ, 1),
    b(BY, 4),
    s(GW, 0, 6),
    b(BY, 5),
    b(BZ, 2),
    b(GY, 4),
    s(BW, 0, 6),
    b(BZ, 3),
    b(BZ, 5),
    b(BZ, 4),
    s(RX, 0, 5),
    s(GY, 0, 3),
    s(GX, 0, 5),
    s(GZ, 0, 3),
    s(BX, 0, 5),
    s(BY, 0, 3),
    s(RY, 0, 5),
    s(RZ, 0, 5),
    s(D, 0, 4),
];
const L3: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 4),
    b(RW, 10),
    s(GY, 0, 3),
    s(GX, 0, 3),
    b(GW, 10),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 3),
    b(BW, 10),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 4),
    b(BZ, 2),
    s(RZ, 0, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L4: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 3),
    b(RW, 10),
    b(GZ, 4),
    s(GY, 0, 3),
    s(GX, 0, 4),
    b(GW, 10),
    s(GZ, 0, 3),
    s(BX, 0, 3),
    b(BW, 10),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 3),
    b(BZ, 0),
    b(BZ, 2),
    s(RZ, 0, 3),
    b(GY, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L5: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 3),
    b(RW, 10),
    b(BY, 4),
    s(GY, 0, 3),
    s(GX, 0, 3),
    b(GW, 10),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 4),
    b(BW, 10),
    s(BY, 0, 3),
    s(RY, 0, 3),
    b(BZ, 1),
    b(BZ, 2),
    s(RZ, 0, 3),
    b(BZ, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L6: &[Seg] = &[
    s(RW, 0, 8),
    b(BY, 4),
    s(GW, 0, 8),
    b(GY, 4),
    s(BW, 0, 8),
    b(BZ, 4),
    s(RX, 0, 4),
    b(GZ, 4),
    s(GY, 0, 3),
    s(GX, 0, 4),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 4),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 4),
    b(BZ, 2),
    s(RZ, 0, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L7: &[Seg] = &[
    s(RW, 0, 7),
    b(GZ, 4),
    b(BY, 4),
    s(GW, 0, 7),
    b(BZ, 2),
    b(GY, 4),
    s(BW, 0, 7),
    b(BZ, 3),
    b(BZ, 4),
    s(RX, 0, 5),
    s(GY, 0, 3),
    s(GX, 0, 4),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 4),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 5),
    s(RZ, 0, 5),
    s(D, 0, 4),
];
const L8: &[Seg] = &[
    s(RW, 0, 7),
    b(BZ, 0),
    b(BY, 4),
    s(GW, 0, 7),
    b(GY, 5),
    b(GY, 4),
    s(BW, 0, 7),
    b(GZ, 5),
    b(BZ, 4),
    s(RX, 0, 4),
    b(GZ, 4),
    s(GY, 0, 3),
    s(GX, 0, 5),
    s(GZ, 0, 3),
    s(BX, 0, 4),
    b(BZ, 1),
    s(BY, 0, 3),
    s(RY, 0, 4),
    b(BZ, 2),
    s(RZ, 0, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L9: &[Seg] = &[
    s(RW, 0, 7),
    b(BZ, 1),
    b(BY, 4),
    s(GW, 0, 7),
    b(BY, 5),
    b(GY, 4),
    s(BW, 0, 7),
    b(BZ, 5),
    b(BZ, 4),
    s(RX, 0, 4),
    b(GZ, 4),
    s(GY, 0, 3),
    s(GX, 0, 4),
    b(BZ, 0),
    s(GZ, 0, 3),
    s(BX, 0, 5),
    s(BY, 0, 3),
    s(RY, 0, 4),
    b(BZ, 2),
    s(RZ, 0, 4),
    b(BZ, 3),
    s(D, 0, 4),
];
const L10: &[Seg] = &[
    s(RW, 0, 5),
    b(GZ, 4),
    b(BZ, 0),
    b(BZ, 1),
    b(BY, 4),
    s(GW, 0, 5),
    b(GY, 5),
    b(BY, 5),
    b(BZ, 2),
    b(GY, 4),
    s(BW, 0, 5),
    b(GZ, 5),
    b(BZ, 3),
    b(BZ, 5),
    b(BZ, 4),
    s(RX, 0, 5),
    s(GY, 0, 3),
    s(GX, 0, 5),
    s(GZ, 0, 3),
    s(BX, 0, 5),
    s(BY, 0, 3),
    s(RY, 0, 5),
    s(RZ, 0, 5),
    s(D, 0, 4),
];
const L11: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 9),
    s(GX, 0, 9),
    s(BX, 0, 9),
];
const L12: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 8),
    b(RW, 10),
    s(GX, 0, 8),
    b(GW, 10),
    s(BX, 0, 8),
    b(BW, 10),
];
const L13: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 7),
    s(RW, 11, 10),
    s(GX, 0, 7),
    s(GW, 11, 10),
    s(BX, 0, 7),
    s(BW, 11, 10),
];
const L14: &[Seg] = &[
    s(RW, 0, 9),
    s(GW, 0, 9),
    s(BW, 0, 9),
    s(RX, 0, 3),
    s(RW, 15, 10),
    s(GX, 0, 3),
    s(GW, 15, 10),
    s(BX, 0, 3),
    s(BW, 15, 10),
];

const fn m(
    number: u8,
    mode_value: u8,
    mode_len: u8,
    transformed: bool,
    ep_bits: u8,
    delta_bits: [u8; 3],
    layout: &'static [Seg],
) -> ModeInfo {
    ModeInfo {
        number,
        mode_value,
        mode_len,
        two_region: number <= 10,
        transformed,
        ep_bits,
        delta_bits,
        layout,
    }
}

/// The 14 modes, `MODES[n - 1]` is mode `n`.
pub const MODES: [ModeInfo; 14] = [
    m(1, 0b00, 2, true, 10, [5, 5, 5], L1),
    m(2, 0b01, 2, true, 7, [6, 6, 6], L2),
    m(3, 0b00010, 5, true, 11, [5, 4, 4], L3),
    m(4, 0b00110, 5, true, 11, [4, 5, 4], L4),
    m(5, 0b01010, 5, true, 11, [4, 4, 5], L5),
    m(6, 0b01110, 5, true, 9, [5, 5, 5], L6),
    m(7, 0b10010, 5, true, 8, [6, 5, 5], L7),
    m(8, 0b10110, 5, true, 8, [5, 6, 5], L8),
    m(9, 0b11010, 5, true, 8, [5, 5, 6], L9),
    m(10, 0b11110, 5, false, 6, [6, 6, 6], L10),
    m(11, 0b00011, 5, false, 10, [10, 10, 10], L11),
    m(12, 0b00111, 5, true, 11, [9, 9, 9], L12),
    m(13, 0b01011, 5, true, 12, [8, 8, 8], L13),
    m(14, 0b01111, 5, true, 16, [4, 4, 4], L14),
];

/// Mode info for spec mode number `n` (1..=14).
pub fn mode(n: u8) -> &'static ModeInfo {
    &MODES[(n.clamp(1, 14) - 1) as usize]
}

/// The 32 two-region partitions: region (0 or 1) of texel `row * 4 + col`.
pub const PARTITIONS: [[u8; 16]; 32] = [
    [0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1],
    [0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
    [0, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1],
    [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 1],
    [0, 0, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 1, 0, 0, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 1, 0, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 1, 1],
    [0, 0, 1, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 1, 1],
    [0, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
    [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1],
    [0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0, 1, 1, 1, 1],
    [0, 1, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0],
    [0, 1, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0],
    [0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0],
    [0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0, 1, 1, 1, 0],
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0],
    [0, 1, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 0, 1],
    [0, 0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0],
    [0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 0],
    [0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 0],
    [0, 0, 1, 1, 0, 1, 1, 0, 0, 1, 1, 0, 1, 1, 0, 0],
    [0, 0, 0, 1, 0, 1, 1, 1, 1, 1, 1, 0, 1, 0, 0, 0],
    [0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0],
    [0, 1, 1, 1, 0, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1, 0],
    [0, 0, 1, 1, 1, 0, 0, 1, 1, 0, 0, 1, 1, 1, 0, 0],
];

/// Anchor (fix-up) texel of region 1 for each partition; region 0's anchor is texel 0.
/// An anchor's index is stored with one bit less (its top bit is implicitly 0).
pub const ANCHOR2: [u8; 32] = [
    15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 15, 2, 8, 2, 2, 8, 8, 15, 2, 8,
    2, 2, 8, 8, 2, 2,
];

/// Interpolation weights (out of 64) for 3-bit indices.
pub const WEIGHTS3: [i32; 8] = [0, 9, 18, 27, 37, 46, 55, 64];
/// Interpolation weights (out of 64) for 4-bit indices.
pub const WEIGHTS4: [i32; 16] = [0, 4, 9, 13, 17, 21, 26, 30, 34, 38, 43, 47, 51, 55, 60, 64];

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field bit of every mode is stored exactly once, and the header has the
    /// spec's size (82 bits with 2-region, 65 bits with 1-region, mode bits included).
    #[test]
    fn layouts_cover_each_field_bit_once() {
        for mi in &MODES {
            let mut seen = [0u32; 13];
            let mut total = mi.mode_len as u32;
            for sg in mi.layout {
                let (lo, hi) = (sg.first.min(sg.last), sg.first.max(sg.last));
                for bit in lo..=hi {
                    assert_eq!(
                        seen[sg.field as usize] & (1 << bit),
                        0,
                        "mode {}",
                        mi.number
                    );
                    seen[sg.field as usize] |= 1 << bit;
                    total += 1;
                }
            }
            let fields = if mi.two_region { 12 } else { 6 };
            for f in 0..fields {
                let w = mi.field_width(f as u8) as u32;
                assert_eq!(seen[f], (1u32 << w) - 1, "mode {} field {f}", mi.number);
            }
            if mi.two_region {
                assert_eq!(seen[D as usize], 31, "mode {}", mi.number);
                assert_eq!(total, 82, "mode {}", mi.number);
            } else {
                assert_eq!(total, 65, "mode {}", mi.number);
            }
        }
    }

    /// The anchor of region 1 is the first texel of region 1 that the spec fixes up, and
    /// it lies in region 1; texel 0 is always region 0; weights are symmetric.
    #[test]
    fn partitions_and_weights_are_consistent() {
        for (p, part) in PARTITIONS.iter().enumerate() {
            assert_eq!(part[0], 0);
            assert_eq!(part[ANCHOR2[p] as usize], 1, "partition {p}");
        }
        for i in 0..8 {
            assert_eq!(WEIGHTS3[i] + WEIGHTS3[7 - i], 64);
        }
        for i in 0..16 {
            assert_eq!(WEIGHTS4[i] + WEIGHTS4[15 - i], 64);
        }
    }
}
