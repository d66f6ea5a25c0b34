//! MAVLink 2 signing as the specification has it (<https://mavlink.io/en/guide/message_signing.html>),
//! checked on leeway's frame parser (`link::frame`, which every link uses):
//!
//! - the signature arithmetic against frames signed by pymavlink (`tests/data/signing-vectors.json`,
//!   written by `tests/gcs/make_signing_vectors.py`): the first 48 bits of
//!   SHA-256(key ‖ header ‖ payload ‖ CRC ‖ link id ‖ timestamp), recomputed here with an
//!   independent SHA-256, so the frames these tests forge are signed exactly as a real peer signs;
//! - a replayed frame, a timestamp going backwards, a second link id (its own stream), a new
//!   stream more than a minute behind, a wrong key, a flipped bit, and a peer that signs only
//!   some of its frames.

use leeway::link::dialect::{MavMessage, HEARTBEAT_DATA};
use leeway::link::frame::{encode, parse_datagram};
use leeway::link::{parse_key_hex, MavHeader, Signing};
use sha2::{Digest, Sha256};

/// Header (10) + payload + CRC (2): the bytes the signature covers before link id and timestamp.
fn signed_part_len(frame: &[u8]) -> usize {
    10 + frame[1] as usize + 2
}

/// The spec's signature of `frame` for `key`, from its own link id and timestamp bytes.
fn signature(frame: &[u8], key: &[u8; 32]) -> [u8; 6] {
    let n = signed_part_len(frame);
    let mut h = Sha256::new();
    h.update(key);
    h.update(&frame[..n + 7]); // header, payload, CRC, link id, 6-byte timestamp
    let d = h.finalize();
    d[..6].try_into().unwrap()
}

/// `frame` with a new link id and timestamp, signed with `key` as a peer would.
fn resign(frame: &[u8], key: &[u8; 32], link_id: u8, timestamp: u64) -> Vec<u8> {
    let n = signed_part_len(frame);
    let mut f = frame[..n].to_vec();
    f.push(link_id);
    f.extend_from_slice(&timestamp.to_le_bytes()[..6]);
    let s = signature(&f, key);
    f.extend_from_slice(&s);
    f
}

/// HEARTBEAT's CRC_EXTRA (common.xml).
const HEARTBEAT_CRC_EXTRA: u8 = 50;

fn timestamp_of(frame: &[u8]) -> u64 {
    let n = signed_part_len(frame) + 1;
    let mut b = [0u8; 8];
    b[..6].copy_from_slice(&frame[n..n + 6]);
    u64::from_le_bytes(b)
}

/// Now in signing units (10 µs since 2015-01-01), as a live peer stamps its frames.
fn now_units() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_micros() as u64;
    (us - 1_420_070_400_000_000) / 10
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

fn heartbeat_from(system_id: u8, component_id: u8) -> Vec<u8> {
    let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
    let header = MavHeader {
        system_id: system_id.into(),
        component_id,
        sequence: 0,
    };
    // Signed with a throwaway key: only the layout is kept, `resign` signs it properly.
    encode(header, &hb, Some(&Signing::new([0; 32], 0)))
}

/// What the parser made of one datagram: accepted frames, bad signatures, unsigned refusals.
fn verdict(rx: &Signing, bytes: &[u8]) -> (u64, u64, u64) {
    let (_, c) = parse_datagram(bytes, Some(rx));
    (c.frames, c.bad_signature, c.unsigned)
}

#[derive(serde::Deserialize)]
struct Vectors {
    vectors: Vec<Vector>,
}

#[derive(serde::Deserialize)]
struct Vector {
    key_hex: String,
    link_id: u8,
    timestamp: u64,
    frame_hex: String,
}

#[test]
fn signatures_match_pymavlinks_and_its_frames_verify_when_fresh() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/signing-vectors.json"
    ))
    .unwrap();
    let v: Vectors = serde_json::from_str(&text).unwrap();
    assert!(v.vectors.len() >= 9);
    for (i, t) in v.vectors.iter().enumerate() {
        let key = parse_key_hex(&t.key_hex).unwrap();
        let frame = hex(&t.frame_hex);
        assert_eq!(frame[0], 0xFD, "vector {i}: a MAVLink 2 frame");
        assert_eq!(frame[2] & 1, 1, "vector {i}: the signed flag");
        let n = signed_part_len(&frame);
        assert_eq!(frame.len(), n + 13, "vector {i}: 13 signature bytes");
        assert_eq!(frame[n], t.link_id, "vector {i}: link id");
        assert_eq!(timestamp_of(&frame), t.timestamp, "vector {i}: timestamp");
        assert_eq!(
            signature(&frame, &key),
            frame[n + 7..],
            "vector {i}: pymavlink's signature is the spec's"
        );
        // pymavlink's frame as it would arrive now (its fixed timestamps are years old, and a
        // new stream more than a minute behind is refused): re-stamped and re-signed, accepted.
        let fresh = resign(&frame, &key, t.link_id, now_units() + 100 * i as u64);
        let rx = Signing::new(key, 0);
        assert_eq!(verdict(&rx, &fresh), (1, 0, 0), "vector {i}");
        // The original as it is: a years-old timestamp is refused as a stale new stream; one in
        // the future is accepted (the spec sets no upper bound: only a holder of the key can
        // sign one, and the local timestamp then follows it).
        let rx = Signing::new(key, 0);
        let want = if t.timestamp + 6_000_000 < now_units() {
            (0, 1, 0)
        } else {
            (1, 0, 0)
        };
        assert_eq!(verdict(&rx, &frame), want, "vector {i}: as signed");
    }
}

#[test]
fn our_own_signatures_are_the_specs() {
    let key = [0x5Au8; 32];
    let frame = encode(
        MavHeader {
            system_id: 1,
            component_id: 191,
            sequence: 9,
        },
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        Some(&Signing::new(key, 3)),
    );
    let n = signed_part_len(&frame);
    assert_eq!(frame[n], 3, "our link id");
    assert_eq!(signature(&frame, &key), frame[n + 7..]);
    let age = now_units().abs_diff(timestamp_of(&frame));
    assert!(age < 6_000_000, "stamped with the clock: {age} units off");
}

#[test]
fn replays_and_timestamps_going_backwards_are_refused_per_stream() {
    let key = [0x11u8; 32];
    let rx = Signing::new(key, 0);
    let base = heartbeat_from(255, 190);
    let t0 = now_units();
    let first = resign(&base, &key, 1, t0);
    assert_eq!(verdict(&rx, &first), (1, 0, 0));
    // The same frame again: a replay (its timestamp is not newer than the stream's).
    assert_eq!(verdict(&rx, &first), (0, 1, 0), "replay");
    // Going backwards on the same stream (link id 1 of 255/190).
    assert_eq!(verdict(&rx, &resign(&base, &key, 1, t0 - 5)), (0, 1, 0));
    // Forwards again is fine.
    assert_eq!(verdict(&rx, &resign(&base, &key, 1, t0 + 1)), (1, 0, 0));
    // A second link id of the same peer is its own stream: an older timestamp (within a
    // minute) is accepted once, then that stream's order applies.
    let second = resign(&base, &key, 2, t0 - 1_000);
    assert_eq!(verdict(&rx, &second), (1, 0, 0), "second link id");
    assert_eq!(verdict(&rx, &second), (0, 1, 0), "its replay");
    // So is another component of the same system.
    let other = resign(&heartbeat_from(255, 191), &key, 1, t0 - 1_000);
    assert_eq!(verdict(&rx, &other), (1, 0, 0), "other component");
    // A new stream more than a minute behind the newest timestamp seen is refused.
    let stale = resign(&heartbeat_from(250, 1), &key, 1, t0 - 6_100_000);
    assert_eq!(verdict(&rx, &stale), (0, 1, 0), "stale new stream");
    // A replay refused does not advance the stream: the next genuine frame still passes.
    assert_eq!(verdict(&rx, &resign(&base, &key, 1, t0 + 2)), (1, 0, 0));
}

#[test]
fn wrong_keys_flipped_bits_and_partly_signing_peers_are_refused() {
    let key = [0x22u8; 32];
    let rx = Signing::new(key, 0);
    let base = heartbeat_from(255, 190);
    let t = now_units();
    // A wrong key.
    assert_eq!(verdict(&rx, &resign(&base, &[0x23; 32], 0, t)), (0, 1, 0));
    // Any flipped bit of the signed bytes or of the signature (the CRC re-computed where the
    // flip is inside the checksummed part, so only the signature can catch it).
    let good = resign(&base, &key, 0, t + 10);
    let n = signed_part_len(&good);
    for byte in [3usize, 5, 10, 12, n, n + 1, n + 6, n + 7, n + 12] {
        let mut f = good.clone();
        f[byte] ^= 0x04;
        if (1..n - 2).contains(&byte) {
            let c = mavlink::calculate_crc(&f[1..n - 2], HEARTBEAT_CRC_EXTRA);
            f[n - 2..n].copy_from_slice(&c.to_le_bytes());
        }
        let (accepted, _, _) = verdict(&rx, &f);
        assert_eq!(accepted, 0, "flipped bit in byte {byte} accepted");
    }
    // The genuine frame still passes after all that.
    assert_eq!(verdict(&rx, &good), (1, 0, 0));
    // A peer that signs only some frames: its signed ones pass, its unsigned ones are counted
    // and dropped, in one datagram.
    let unsigned = encode(
        MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 1,
        },
        &MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        None,
    );
    let mut datagram = resign(&base, &key, 0, t + 20);
    datagram.extend_from_slice(&unsigned);
    datagram.extend_from_slice(&resign(&base, &key, 0, t + 21));
    assert_eq!(verdict(&rx, &datagram), (2, 0, 1));
}
