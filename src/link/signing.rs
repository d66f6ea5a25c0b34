//! MAVLink 2 message signing with a shared 32-byte key, through the crate's `SigningData`
//! (SHA-256 over key + frame + link id + timestamp, first 48 bits; replay protection by
//! per-stream timestamps). One [`Signing`] per link: it both signs what we send and checks
//! what we receive, and then unsigned frames are refused.

use mavlink::{SigningConfig, SigningData};
use std::fmt;

/// A link's signing key and state.
pub struct Signing {
    data: SigningData,
}

/// A signing key that is not 32 bytes of hex.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    #[error("signing key: expected 64 hex digits (32 bytes), got {0} characters")]
    Length(usize),
    #[error("signing key: `{0}` is not a hex digit")]
    Digit(char),
}

impl Signing {
    /// Sign outgoing frames with `key` and `link_id`; accept only correctly signed frames.
    pub fn new(key: [u8; 32], link_id: u8) -> Self {
        Signing {
            data: SigningData::from_config(SigningConfig::new(key, link_id, true, false)),
        }
    }

    /// The crate's signing state, for the frame encoder and parser.
    pub(crate) fn data(&self) -> &SigningData {
        &self.data
    }
}

impl fmt::Debug for Signing {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Never print the key.
        f.write_str("Signing { .. }")
    }
}

/// Parse a key written as 64 hex digits (the form pymavlink and MAVProxy users pass around).
pub fn parse_key_hex(s: &str) -> Result<[u8; 32], KeyError> {
    let s = s.trim();
    if s.len() != 64 {
        return Err(KeyError::Length(s.chars().count()));
    }
    let mut key = [0u8; 32];
    let digits: Vec<char> = s.chars().collect();
    for (i, pair) in digits.chunks(2).enumerate() {
        let hi = pair[0].to_digit(16).ok_or(KeyError::Digit(pair[0]))?;
        let lo = pair[1].to_digit(16).ok_or(KeyError::Digit(pair[1]))?;
        key[i] = (hi * 16 + lo) as u8;
    }
    Ok(key)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_keys() {
        let k = parse_key_hex(&"0a".repeat(32)).unwrap();
        assert_eq!(k, [10u8; 32]);
        assert_eq!(parse_key_hex("abc"), Err(KeyError::Length(3)));
        let mut bad = "00".repeat(32);
        bad.replace_range(5..6, "g");
        assert_eq!(parse_key_hex(&bad), Err(KeyError::Digit('g')));
        assert_eq!(format!("{:?}", Signing::new(k, 0)), "Signing { .. }");
    }
}
