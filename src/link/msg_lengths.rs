//! PURE: the payload lengths a MAVLink 1 frame of each message id may carry, so the frame scan
//! tries a MAVLink 1 start only when its length fits its id. MAVLink 1 carries the base fields
//! (extension fields are MAVLink 2's): the length lies between the base length and the length
//! with the extensions. A run of 0xFE bytes (length 254, id 254 = `DEBUG`, 9 bytes) is then no
//! frame start at all.

use super::dialect::MavMessage;
use mavlink::{MavlinkVersion, Message};
use std::sync::OnceLock;

/// `(base length, length with extensions)` of every MAVLink 1 message id, `(0, 0)` for ids
/// the dialect does not know. The base length is what the dialect writes for MAVLink 1; the
/// full length a MAVLink 2 encoding of the message with every field non-zero (decoded from a
/// payload of 0x01 bytes; where the dialect cannot decode that, 255: no upper bound).
fn v1_lengths() -> &'static [(u8, u8); 256] {
    static T: OnceLock<[(u8, u8); 256]> = OnceLock::new();
    T.get_or_init(|| {
        let mut t = [(0u8, 0u8); 256];
        let mut buf = [0u8; 255];
        for (id, slot) in t.iter_mut().enumerate() {
            let Some(m) = MavMessage::default_message_from_id(id as u32) else {
                continue;
            };
            let base = m.ser(MavlinkVersion::V1, &mut buf).min(255) as u8;
            let full = match MavMessage::parse(MavlinkVersion::V2, id as u32, &[0x01; 255]) {
                Ok(full) => full.ser(MavlinkVersion::V2, &mut buf).min(255) as u8,
                Err(_) => 255,
            };
            *slot = (base, full.max(base));
        }
        t
    })
}

/// Whether a MAVLink 1 frame of message `msg_id` may carry a `len`-byte payload.
pub fn v1_length_fits(msg_id: u8, len: u8) -> bool {
    v1_length_fit(msg_id, len) == Some(true)
}

/// [`v1_length_fits`], or `None` when the dialect does not know `msg_id` (one table look-up
/// answers both, which is what the scan asks of every MAVLink 1 start).
pub fn v1_length_fit(msg_id: u8, len: u8) -> Option<bool> {
    let (base, full) = v1_lengths()[msg_id as usize];
    (full > 0).then(|| (base..=full).contains(&len))
}

/// Whether the dialect knows message `msg_id`: a bit table for the 16-bit ids (every id the
/// dialect lists today), the dialect itself above.
pub fn is_known(msg_id: u32) -> bool {
    static T: OnceLock<Vec<u64>> = OnceLock::new();
    let bits = T.get_or_init(|| {
        let mut b = vec![0u64; 1 << 10];
        for id in 0..1u32 << 16 {
            if MavMessage::default_message_from_id(id).is_some() {
                b[(id >> 6) as usize] |= 1 << (id & 63);
            }
        }
        b
    });
    match bits.get((msg_id >> 6) as usize) {
        Some(w) => w & (1 << (msg_id & 63)) != 0,
        None => MavMessage::default_message_from_id(msg_id).is_some(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn v1_lengths_of_known_messages() {
        // HEARTBEAT: 9 bytes, no extensions; DEBUG (254): 9 bytes; SYS_STATUS: 31 base bytes
        // plus extensions; ENCAPSULATED_DATA (131): 255.
        assert!(v1_length_fits(0, 9));
        assert!(!v1_length_fits(0, 8) && !v1_length_fits(0, 10));
        assert!(v1_length_fits(254, 9));
        assert!(!v1_length_fits(254, 254));
        assert!(v1_length_fits(1, 31));
        assert!(v1_lengths()[1].1 > 31);
        assert!(v1_length_fits(1, v1_lengths()[1].1));
        assert!(!v1_length_fits(1, 30));
        assert!(v1_length_fits(131, 255));
        assert_eq!(v1_length_fit(0, 8), Some(false));
        for id in [
            0u32,
            1,
            76,
            131,
            254,
            11_000,
            42_000,
            65_535,
            70_000,
            1 << 23,
        ] {
            assert_eq!(
                is_known(id),
                MavMessage::default_message_from_id(id).is_some(),
                "{id}"
            );
            if id < 256 {
                assert_eq!(v1_length_fit(id as u8, 9).is_some(), is_known(id), "{id}");
            }
        }
    }
}
