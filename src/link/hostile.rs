//! PURE: the byte patterns that cost the frame scan ([`super::frame`]) the most, for its
//! benchmark (`benches/link_frames.rs`) and the flood test of the daemon's ground link.

/// `len` bytes of each worst case, named: all 0xFE (every byte a MAVLink 1 start marker), all
/// 0xFD (every byte a MAVLink 2 one), a MAVLink 1 start every third byte whose length fits its
/// message id (0xFE, length 255, id 131 = `ENCAPSULATED_DATA` three bytes on: the worst the
/// length filter lets through, each one checksummed), and random bytes (a fixed xorshift, the
/// same every run).
pub fn worst_cases(len: usize) -> Vec<(&'static str, Vec<u8>)> {
    let mut x = 0x9E37_79B9_7F4A_7C15u64;
    let random = (0..len)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect();
    let mut crafted = [0xFE, 255, 131].repeat(len.div_ceil(3));
    crafted.truncate(len);
    vec![
        ("0xFE", vec![0xFE; len]),
        ("0xFD", vec![0xFD; len]),
        ("crafted v1 starts", crafted),
        ("random", random),
    ]
}
