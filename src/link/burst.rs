//! PURE: packing a burst of encoded frames into datagrams: several MAVLink frames may share
//! one UDP datagram (the receiver parses them in order, as pymavlink, MAVProxy and leeway's own
//! [`super::frame::parse_datagram`] do), so a vehicle's telemetry burst costs its companion one
//! wake-up instead of one per message.
//!
//! Only the SITL sends bursts (what it says to its companions and ground stations); leeway
//! sends a flight controller one frame per datagram, as ArduPilot's own links expect.

use std::ops::Range;

/// The most bytes one packed datagram holds: under an Ethernet MTU of 1500 with its IPv6 and
/// UDP headers (48 bytes), so no packed datagram is ever fragmented. A single frame longer
/// than this (none is: MAVLink 2's longest is 280 bytes) goes alone.
pub const BURST_DATAGRAM_BYTES: usize = 1400;

/// The frames of `lengths` (in order, one destination's) grouped into datagrams of at most
/// `max_bytes` each: consecutive ranges of frame indices covering all of them, in order, none
/// empty. A frame longer than `max_bytes` gets a datagram of its own.
pub fn pack(lengths: &[usize], max_bytes: usize) -> Vec<Range<usize>> {
    let mut out = Vec::new();
    let (mut start, mut bytes) = (0, 0);
    for (i, &n) in lengths.iter().enumerate() {
        if i > start && bytes + n > max_bytes {
            out.push(start..i);
            (start, bytes) = (i, 0);
        }
        bytes += n;
    }
    if start < lengths.len() {
        out.push(start..lengths.len());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_burst_that_fits_is_one_datagram() {
        assert_eq!(pack(&[40, 60, 52, 33], BURST_DATAGRAM_BYTES), vec![0..4]);
        assert_eq!(pack(&[], BURST_DATAGRAM_BYTES), Vec::<Range<usize>>::new());
        assert_eq!(
            pack(&[100, 100], 200),
            vec![0..2],
            "exactly full still fits"
        );
    }

    #[test]
    fn a_longer_burst_is_split_in_order_and_a_long_frame_goes_alone() {
        assert_eq!(pack(&[100, 100, 100, 50, 120], 250), vec![0..2, 2..4, 4..5]);
        assert_eq!(pack(&[10, 300, 10], 250), vec![0..1, 1..2, 2..3]);
        assert_eq!(pack(&[300], 250), vec![0..1]);
        // Every frame in exactly one datagram, in order, none over the limit but a lone one.
        let lengths: Vec<usize> = (0..200).map(|i| 20 + (i * 37) % 260).collect();
        let groups = pack(&lengths, BURST_DATAGRAM_BYTES);
        let mut next = 0;
        for g in &groups {
            assert_eq!(g.start, next);
            assert!(g.end > g.start);
            let bytes: usize = lengths[g.clone()].iter().sum();
            assert!(bytes <= BURST_DATAGRAM_BYTES || g.len() == 1);
            next = g.end;
        }
        assert_eq!(next, lengths.len());
    }
}
