//! PURE: the MAVLink checksum (CRC-16/MCRF4XX, with the message's CRC_EXTRA byte) of any span
//! of a buffer in constant time, so that trying a frame start costs the same whatever its
//! length.
//!
//! The checksum's step `crc' = step(crc, byte)` is linear over GF(2) in `(crc, byte)`:
//! `step(crc, b) = A·crc ⊕ B·b`. With the prefix states `P[0] = 0`,
//! `P[j+1] = step(P[j], data[j])`, the state after the bytes `data[a..b)` from any start `S` is
//! `A^(b-a)·(S ⊕ P[a]) ⊕ P[b]`, one product with a precomputed power of `A` (16 columns per
//! power, powers up to the longest checksummed span of a frame). A scan that tries every start
//! marker of a datagram (as [`super::frame`] does, to find a good frame behind garbage) then
//! pays one CRC step per byte for the prefix plus a constant per candidate, instead of up to
//! 264 steps per candidate: 64 KB of 0xFE cost 43 ms before.

use std::sync::OnceLock;

/// One step of the MAVLink checksum (the C library's `crc_accumulate`).
pub fn step(crc: u16, byte: u8) -> u16 {
    let mut tmp = byte ^ (crc as u8);
    tmp ^= tmp << 4;
    let t = u16::from(tmp);
    (crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)
}

/// The longest span a frame's checksum covers: a MAVLink 2 header after the start marker
/// (9 bytes) and a 255-byte payload.
pub const MAX_SPAN: usize = 9 + 255;

/// `POWERS[n][k] = A^n · (1 << k)`: the columns of the n-th power of the step's state matrix.
fn powers() -> &'static [[u16; 16]; MAX_SPAN + 1] {
    static T: OnceLock<Box<[[u16; 16]; MAX_SPAN + 1]>> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = Box::new([[0u16; 16]; MAX_SPAN + 1]);
        for k in 0..16 {
            t[0][k] = 1 << k;
        }
        for n in 1..=MAX_SPAN {
            for k in 0..16 {
                t[n][k] = step(t[n - 1][k], 0);
            }
        }
        t
    })
}

/// `A^n · v`.
fn apply(n: usize, v: u16) -> u16 {
    let cols = &powers()[n];
    let mut out = 0u16;
    for (k, c) in cols.iter().enumerate() {
        out ^= (((v >> k) & 1).wrapping_neg()) & c;
    }
    out
}

/// Checksums of spans of one buffer: the first ones directly, as long as they add up to at
/// most the buffer's length (a few candidates, e.g. frames and line noise, cost no more than
/// that), then from prefix states computed as far as a span asks for. Either way at most two
/// CRC steps per byte of the buffer, plus a constant per span.
#[derive(Debug, Default)]
pub struct SpanCrc {
    prefix: Vec<u16>,
    direct_left: usize,
}

impl SpanCrc {
    /// For a buffer of `len` bytes.
    pub fn new(len: usize) -> Self {
        SpanCrc {
            prefix: vec![0],
            direct_left: len,
        }
    }

    /// The MAVLink checksum of `data[a..b)` followed by `extra` (what a frame's two checksum
    /// bytes hold). `b - a` must be at most [`MAX_SPAN`]; `data` must be the same buffer on
    /// every call.
    pub fn crc(&mut self, data: &[u8], a: usize, b: usize, extra: u8) -> u16 {
        debug_assert!(a <= b && b - a <= MAX_SPAN && b <= data.len());
        if self.prefix.len() <= b && b - a <= self.direct_left {
            self.direct_left -= b - a;
            let mut crc = 0xFFFF;
            for &byte in &data[a..b] {
                crc = step(crc, byte);
            }
            return step(crc, extra);
        }
        if self.prefix.is_empty() {
            self.prefix.push(0);
        }
        while self.prefix.len() <= b {
            let j = self.prefix.len() - 1;
            let next = step(self.prefix[j], data[j]);
            self.prefix.push(next);
        }
        let state = apply(b - a, 0xFFFF ^ self.prefix[a]) ^ self.prefix[b];
        step(state, extra)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Every span's checksum equals the crate's direct computation.
        #[test]
        fn span_crc_equals_the_direct_checksum(
            data in proptest::collection::vec(any::<u8>(), 1..700),
            spans in proptest::collection::vec((any::<usize>(), 0usize..=MAX_SPAN, any::<u8>()), 1..20),
        ) {
            let mut s = SpanCrc::new(data.len() / 2);
            for (a, len, extra) in spans {
                let a = a % data.len();
                let b = (a + len).min(data.len());
                prop_assert_eq!(
                    s.crc(&data, a, b, extra),
                    mavlink::calculate_crc(&data[a..b], extra)
                );
            }
        }
    }
}
