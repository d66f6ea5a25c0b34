//! MAVLink frames as bytes: split a datagram into frames (v1 and v2, several per datagram),
//! check checksums and signatures, and encode outgoing MAVLink 2 frames (signed when a key is
//! set). Pure: no sockets, so every byte-level case is unit-tested.
//!
//! Hostile bytes cost a bounded time per byte: every start marker is still tried (so a good
//! frame behind garbage is found), but a MAVLink 1 start only when its length fits its id
//! ([`super::msg_lengths`]) and each checksum in constant time ([`super::crc`]). The scan
//! before that ([`Resync::EXHAUSTIVE`], 43 ms for 64 KB of 0xFE) is kept as the reference.
//!
//! Frames of message ids the dialect does not know ([`Content::Unknown`]) are kept so a router
//! can forward them (MAVLink's routing rules: a message a library does not understand is
//! forwarded as a broadcast). Their checksum cannot be checked without the id's CRC_EXTRA, so
//! they are framed by their length alone, and only where that framing holds up: MAVLink 2
//! only (its incompatibility flags must be 0 or signed: 2 of 256 values of junk pass), the
//! frame must end where the data ends or where another start marker follows (about 2 in 256
//! more), and no checked frame may start inside it, so a false start never hides a good frame
//! (a stream holds such a frame until those bytes have come); on a signed link the signature
//! is still checked, which needs no CRC_EXTRA. Junk then passes for an unknown frame about as
//! rarely as a CRC-16 would let it pass for a known one (~6·10⁻⁵ against 1.5·10⁻⁵ per start
//! marker of random bytes). A MAVLink 1 frame of an unknown id is not kept: its header has no
//! flags to check. Trying such a start costs at most one constant-time try per byte it spans
//! (280), so hostile bytes still cost a bounded time per byte.

use super::crc::SpanCrc;
use super::dialect::MavMessage;
use super::msg_lengths::{is_known, v1_length_fit};
use super::signing::Signing;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message, MessageData};

const STX_V1: u8 = 0xFE;
const STX_V2: u8 = 0xFD;
const V1_HEADER: usize = 6; // stx, len, seq, sys, comp, msgid
const V2_HEADER: usize = 10; // stx, len, incompat, compat, seq, sys, comp, msgid(3)
const CHECKSUM: usize = 2;
const SIGNATURE: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;

/// What one well-formed frame holds.
// Almost every frame is a `Message`; boxing it to shrink the rare `Undecodable` would cost an
// allocation per frame for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Content {
    /// A message of the ardupilotmega dialect.
    Message(MavMessage),
    /// A MAVLink 2 frame of a message id the dialect does not know, framed by its length (see
    /// the module doc; its checksum unchecked): forwarded as it came, never decoded. Its bytes
    /// are [`Frame::raw`].
    Unknown { msg_id: u32 },
    /// A frame with a good checksum for a known message id whose payload the dialect cannot
    /// decode (e.g. a `COMMAND_LONG` with a command id the dialect does not list). Kept so a
    /// vehicle can still answer it (`MAV_RESULT_UNSUPPORTED`) instead of staying silent.
    Undecodable {
        msg_id: u32,
        payload: Vec<u8>,
        reason: String,
    },
}

/// One frame taken from a datagram.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub header: MavHeader,
    pub version: MavlinkVersion,
    /// Whether the frame carried a (verified) signature.
    pub signed: bool,
    pub content: Content,
    /// The frame's bytes exactly as received (for a `.tlog`).
    pub raw: Vec<u8>,
}

/// Counters of what the parser saw. Every byte of a datagram ends up in exactly one place:
/// a frame (`frames`), or a rejected frame or run of junk (`bad`, `unknown`, `unsigned`,
/// `bad_signature`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ParseCounts {
    /// Frames accepted (decoded, [`Content::Undecodable`] or [`Content::Unknown`]).
    pub frames: u64,
    /// Runs of bytes that are not a frame, frames with a bad checksum, truncated frames, and
    /// frames of unknown ids that could not be framed (MAVLink 1, or no frame boundary after).
    pub bad: u64,
    /// Of `frames`, those of a message id the dialect does not know ([`Content::Unknown`]).
    pub unknown: u64,
    /// Frames rejected because signing is required and they carry no signature (any MAVLink 1
    /// frame included).
    pub unsigned: u64,
    /// Signed frames whose signature or timestamp did not verify.
    pub bad_signature: u64,
}

impl ParseCounts {
    pub fn add(&mut self, other: &ParseCounts) {
        self.frames += other.frames;
        self.bad += other.bad;
        self.unknown += other.unknown;
        self.unsigned += other.unsigned;
        self.bad_signature += other.bad_signature;
    }
}

/// Split a datagram into frames. With `signing`, only frames with a valid MAVLink 2 signature
/// are returned; without, signatures are neither required nor checked (as the crate does).
/// After a bad frame the scan resumes one byte after its start marker, so a good frame that
/// follows garbage is still found; trying a start costs a constant ([`Resync::BOUNDED`]), so
/// hostile bytes cost a bounded time per byte. Never panics, whatever the bytes.
pub fn parse_datagram(data: &[u8], signing: Option<&Signing>) -> (Vec<Frame>, ParseCounts) {
    parse_datagram_with(data, signing, Resync::BOUNDED)
}

/// [`parse_datagram`] with another [`Resync`] policy (the exhaustive reference, for tests and
/// benchmarks).
pub fn parse_datagram_with(
    data: &[u8],
    signing: Option<&Signing>,
    resync: Resync,
) -> (Vec<Frame>, ParseCounts) {
    let mut frames = Vec::new();
    let mut counts = ParseCounts::default();
    let mut in_junk = false;
    scan(
        data,
        signing,
        true,
        resync,
        &mut in_junk,
        &mut frames,
        &mut counts,
    );
    (frames, counts)
}

/// The longest MAVLink frame: a signed v2 frame with a 255-byte payload.
pub const MAX_FRAME: usize = V2_HEADER + 255 + CHECKSUM + SIGNATURE;

/// Frames from a byte stream (TCP, serial), where a read may end mid-frame: the bytes of a
/// frame that has not fully arrived are kept for the next [`StreamParser::push`] (at most
/// 2 · [`MAX_FRAME`] − 1 of them: a whole frame of an unknown id waits for the byte after it
/// and for every frame that may start inside it), everything else is scanned exactly as
/// [`parse_datagram`] scans a datagram, with the same counters.
#[derive(Debug, Default)]
pub struct StreamParser {
    pending: Vec<u8>,
    in_junk: bool,
}

impl StreamParser {
    pub fn new() -> Self {
        Self::default()
    }

    /// Feed the bytes of one read; returns the frames they complete.
    pub fn push(&mut self, bytes: &[u8], signing: Option<&Signing>) -> (Vec<Frame>, ParseCounts) {
        let mut frames = Vec::new();
        let mut counts = ParseCounts::default();
        self.pending.extend_from_slice(bytes);
        let used = scan(
            &self.pending,
            signing,
            false,
            Resync::BOUNDED,
            &mut self.in_junk,
            &mut frames,
            &mut counts,
        );
        self.pending.drain(..used);
        (frames, counts)
    }

    /// Bytes held back waiting for the rest of a frame.
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    /// The stream ended (disconnect): the held-back bytes are scanned as a complete datagram
    /// (a frame cut short there is truncated, counted as bad; a whole frame behind a false
    /// start marker is still returned), and the parser starts afresh for the next connection.
    pub fn finish(&mut self, signing: Option<&Signing>) -> (Vec<Frame>, ParseCounts) {
        let mut counts = ParseCounts::default();
        let mut frames = Vec::new();
        scan(
            &self.pending,
            signing,
            true,
            Resync::BOUNDED,
            &mut self.in_junk,
            &mut frames,
            &mut counts,
        );
        self.pending.clear();
        self.in_junk = false;
        (frames, counts)
    }
}

/// How a scan tries frame starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Resync {
    /// Try a MAVLink 1 start only when its length fits its message id
    /// ([`super::msg_lengths`]).
    pub v1_length_filter: bool,
    /// Checksum candidates in constant time from prefix states ([`super::crc`]).
    pub span_crc: bool,
}

impl Resync {
    /// The parser's: a bounded cost per byte whatever the bytes.
    pub const BOUNDED: Resync = Resync {
        v1_length_filter: true,
        span_crc: true,
    };
    /// The parser's first design, the reference the bounded scan is tested and benchmarked
    /// against: every start marker checksummed from scratch (up to 264 CRC steps each).
    pub const EXHAUSTIVE: Resync = Resync {
        v1_length_filter: false,
        span_crc: false,
    };
}

/// Scan `data` for frames into `frames` / `counts`. With `at_end`, a frame cut short by the
/// end of `data` is bad (a datagram is complete); without, the scan stops at it. Returns how
/// many bytes were consumed. `in_junk` is true while inside a run of bytes already counted as
/// bad (so a run counts once), carried across calls on a stream.
fn scan(
    data: &[u8],
    signing: Option<&Signing>,
    at_end: bool,
    resync: Resync,
    in_junk: &mut bool,
    frames: &mut Vec<Frame>,
    counts: &mut ParseCounts,
) -> usize {
    let mut spans = SpanCrc::new(data.len());
    let mut i = 0;
    while i < data.len() {
        let stx = data[i];
        if stx != STX_V1 && stx != STX_V2 {
            junk(counts, in_junk);
            i += 1;
            continue;
        }
        let mut crc = |a: usize, b: usize, extra: u8| {
            if resync.span_crc {
                spans.crc(data, a, b, extra)
            } else {
                mavlink::calculate_crc(&data[a..b], extra)
            }
        };
        match parse_one(data, i, signing, resync, at_end, &mut crc) {
            One::Frame(frame, len) => {
                counts.frames += 1;
                if let Content::Unknown { .. } = frame.content {
                    counts.unknown += 1;
                }
                frames.push(*frame);
                i += len;
                *in_junk = false;
            }
            One::Skip(len, reason) => {
                // A whole, checksummed frame we refuse: skip it entirely.
                match reason {
                    Reject::Unsigned => counts.unsigned += 1,
                    Reject::BadSignature => counts.bad_signature += 1,
                }
                i += len;
                *in_junk = false;
            }
            One::Incomplete if !at_end => return i,
            One::Bad | One::Incomplete => {
                junk(counts, in_junk);
                i += 1;
            }
        }
    }
    i
}

/// Count a run of bad bytes once.
fn junk(counts: &mut ParseCounts, in_junk: &mut bool) {
    if !*in_junk {
        counts.bad += 1;
        *in_junk = true;
    }
}

enum Reject {
    Unsigned,
    BadSignature,
}

enum One {
    Frame(Box<Frame>, usize),
    Skip(usize, Reject),
    /// Not a frame: bad flags, a MAVLink 1 length that does not fit the id, a bad checksum,
    /// an unknown id that cannot be framed.
    Bad,
    /// Could be the start of a frame that `data` cuts short.
    Incomplete,
}

/// What a frame's header says, once it is all there.
struct Head {
    v2: bool,
    header_len: usize,
    payload_len: usize,
    signed: bool,
    /// The whole frame, signature included.
    total: usize,
    seq: u8,
    sys: u8,
    comp: u8,
    msg_id: u32,
    /// Whether the dialect knows `msg_id` (and, MAVLink 1, the length fits it).
    known: bool,
}

/// Read the header of a frame at `all[at..]` and check what can be checked without the
/// checksum: the flags, a MAVLink 1 length against its id. `Err(Incomplete)` while the frame
/// is not all there.
fn head(all: &[u8], at: usize, resync: Resync) -> Result<Head, One> {
    let data = &all[at..];
    if data.len() < 2 {
        return Err(One::Incomplete);
    }
    let payload_len = data[1] as usize;
    let v2 = data[0] == STX_V2;
    let header_len = if v2 { V2_HEADER } else { V1_HEADER };
    if data.len() < header_len {
        return Err(One::Incomplete);
    }
    let incompat = if v2 { data[2] } else { 0 };
    // Only the signing flag is defined for frames with 8-bit system ids; anything else
    // (including 32-bit system ids) we cannot route, so it is not a frame for us.
    if v2 && incompat & !IFLAG_SIGNED != 0 {
        return Err(One::Bad);
    }
    let signed = v2 && incompat & IFLAG_SIGNED != 0;
    let total = header_len + payload_len + CHECKSUM + if signed { SIGNATURE } else { 0 };
    if data.len() < total {
        return Err(One::Incomplete);
    }
    let (seq, sys, comp, msg_id) = if v2 {
        (
            data[4],
            data[5],
            data[6],
            u32::from_le_bytes([data[7], data[8], data[9], 0]),
        )
    } else {
        (data[2], data[3], data[4], data[5] as u32)
    };
    let known = if !v2 && resync.v1_length_filter {
        match v1_length_fit(msg_id as u8, payload_len as u8) {
            None => false,
            Some(false) => return Err(One::Bad),
            Some(true) => true,
        }
    } else {
        is_known(msg_id)
    };
    Ok(Head {
        v2,
        header_len,
        payload_len,
        signed,
        total,
        seq,
        sys,
        comp,
        msg_id,
        known,
    })
}

/// Whether the known id's checksum of the frame `h` at `at` is good.
fn checksum_ok(
    all: &[u8],
    at: usize,
    h: &Head,
    crc: &mut dyn FnMut(usize, usize, u8) -> u16,
) -> bool {
    let crc_end = at + h.header_len + h.payload_len;
    let got = u16::from_le_bytes([all[crc_end], all[crc_end + 1]]);
    got == crc(at + 1, crc_end, MavMessage::extra_crc(h.msg_id))
}

/// Whether a frame of an unknown id at `at` (its header `h`) is framed consistently by its
/// length (see the module doc): a frame boundary right after it, and no checked frame
/// starting inside it (a good frame is never hidden behind a false start). `Err(Incomplete)`
/// while the bytes that decide have not all come.
fn unknown_framed(
    all: &[u8],
    at: usize,
    h: &Head,
    resync: Resync,
    at_end: bool,
    crc: &mut dyn FnMut(usize, usize, u8) -> u16,
) -> Result<bool, One> {
    if !h.v2 {
        return Ok(false);
    }
    let end = at + h.total;
    match all.get(end) {
        None if !at_end => return Err(One::Incomplete),
        None => {}
        Some(&b) if b == STX_V1 || b == STX_V2 => {}
        Some(_) => return Ok(false),
    }
    for j in at + 1..end {
        if all[j] != STX_V1 && all[j] != STX_V2 {
            continue;
        }
        match head(all, j, resync) {
            Ok(inner) if inner.known && checksum_ok(all, j, &inner, crc) => return Ok(false),
            Err(One::Incomplete) if !at_end => return Err(One::Incomplete),
            _ => {}
        }
    }
    Ok(true)
}

/// Try a frame at `all[at..]`; `crc(a, b, extra)` is the checksum of `all[a..b)` and `extra`.
/// `at_end`: nothing follows `all` (a datagram's end, a stream's last bytes).
fn parse_one(
    all: &[u8],
    at: usize,
    signing: Option<&Signing>,
    resync: Resync,
    at_end: bool,
    crc: &mut dyn FnMut(usize, usize, u8) -> u16,
) -> One {
    let h = match head(all, at, resync) {
        Ok(h) => h,
        Err(one) => return one,
    };
    if h.known {
        if !checksum_ok(all, at, &h, crc) {
            return One::Bad;
        }
    } else {
        match unknown_framed(all, at, &h, resync, at_end, crc) {
            Ok(true) => {}
            Ok(false) => return One::Bad,
            Err(one) => return one,
        }
    }
    let data = &all[at..];
    let total = h.total;
    if let Some(signing) = signing {
        if !h.signed {
            return One::Skip(total, Reject::Unsigned);
        }
        let mut raw = MAVLinkV2MessageRaw::new();
        raw.as_mut_slice()[..total].copy_from_slice(&data[..total]);
        if !signing.data().verify_signature(&raw) {
            return One::Skip(total, Reject::BadSignature);
        }
    }
    let version = if h.v2 {
        MavlinkVersion::V2
    } else {
        MavlinkVersion::V1
    };
    let payload = &data[h.header_len..h.header_len + h.payload_len];
    let content = match MavMessage::parse(version, h.msg_id, payload) {
        _ if !h.known => Content::Unknown { msg_id: h.msg_id },
        Ok(msg) => Content::Message(msg),
        Err(e) => Content::Undecodable {
            msg_id: h.msg_id,
            payload: payload.to_vec(),
            reason: e.to_string(),
        },
    };
    One::Frame(
        Box::new(Frame {
            header: MavHeader {
                system_id: h.sys as u32,
                component_id: h.comp,
                sequence: h.seq,
            },
            version,
            signed: h.signed,
            content,
            raw: data[..total].to_vec(),
        }),
        total,
    )
}

/// Encode a message as one MAVLink 2 frame, signed when `signing` is given.
pub fn encode(header: MavHeader, msg: &MavMessage, signing: Option<&Signing>) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    match signing {
        Some(s) => {
            raw.serialize_message_for_signing(header, msg);
            s.data().sign_message(&mut raw);
        }
        None => raw.serialize_message(header, msg),
    }
    raw.raw_bytes().to_vec()
}

/// A MAVLink 1 frame of `msg_id` (below 256) with `payload` (the base fields: MAVLink 1 has
/// no extensions) and the id's CRC_EXTRA.
fn v1_frame(header: MavHeader, msg_id: u8, payload: &[u8], extra: u8) -> Vec<u8> {
    let mut b = Vec::with_capacity(V1_HEADER + payload.len() + CHECKSUM);
    b.extend([
        STX_V1,
        payload.len() as u8,
        header.sequence,
        header.system_id as u8,
        header.component_id,
        msg_id,
    ]);
    b.extend(payload);
    let crc = mavlink::calculate_crc(&b[1..], extra);
    b.extend(crc.to_le_bytes());
    b
}

/// Encode a message as one MAVLink 1 frame, for a ground station that speaks only MAVLink 1:
/// its base fields (extensions dropped, as MAVLink 1 carries none). `None` for a message of
/// id 256 or more, which MAVLink 1 cannot carry. Never signed (MAVLink 1 has no signature).
pub fn encode_v1(header: MavHeader, msg: &MavMessage) -> Option<Vec<u8>> {
    let id = u8::try_from(msg.message_id()).ok()?;
    let mut payload = [0u8; 255];
    let len = msg.ser(MavlinkVersion::V1, &mut payload);
    Some(v1_frame(
        header,
        id,
        &payload[..len],
        MavMessage::extra_crc(msg.message_id()),
    ))
}

/// [`encode_v1`] of a [`RawCommandAck`]: `command` and `result`, the base fields.
pub fn encode_raw_ack_v1(header: MavHeader, ack: &RawCommandAck) -> Vec<u8> {
    let c = ack.command.to_le_bytes();
    v1_frame(
        header,
        RawCommandAck::ID as u8,
        &[c[0], c[1], ack.result],
        RawCommandAck::EXTRA_CRC,
    )
}

/// A `COMMAND_ACK` for a command id that the dialect's `MavCmd` may not list (so it cannot be
/// built as a [`MavMessage`]): the reply a vehicle owes to a command it does not know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RawCommandAck {
    pub command: u16,
    pub result: u8,
    pub target_system: u8,
    pub target_component: u8,
}

impl MessageData for RawCommandAck {
    type Message = MavMessage;
    const ID: u32 = 77;
    const NAME: &'static str = "COMMAND_ACK";
    const EXTRA_CRC: u8 = 143;
    const ENCODED_LEN: usize = 10;

    fn ser(&self, _version: MavlinkVersion, payload: &mut [u8]) -> usize {
        // command u16, result u8, then the extensions progress u8, result_param2 i32,
        // target_system u8, target_component u8.
        let c = self.command.to_le_bytes();
        let bytes = [
            c[0],
            c[1],
            self.result,
            0,
            0,
            0,
            0,
            0,
            self.target_system,
            self.target_component,
        ];
        payload[..bytes.len()].copy_from_slice(&bytes);
        // MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays).
        let mut len = bytes.len();
        while len > 1 && bytes[len - 1] == 0 {
            len -= 1;
        }
        len
    }

    fn deser(
        _version: MavlinkVersion,
        payload: &[u8],
    ) -> Result<Self, mavlink::error::ParserError> {
        let mut b = [0u8; 10];
        let n = payload.len().min(10);
        b[..n].copy_from_slice(&payload[..n]);
        Ok(RawCommandAck {
            command: u16::from_le_bytes([b[0], b[1]]),
            result: b[2],
            target_system: b[8],
            target_component: b[9],
        })
    }
}

/// Encode a [`RawCommandAck`] as one MAVLink 2 frame, signed when `signing` is given.
pub fn encode_raw_ack(
    header: MavHeader,
    ack: &RawCommandAck,
    signing: Option<&Signing>,
) -> Vec<u8> {
    let mut raw = MAVLinkV2MessageRaw::new();
    if let Some(s) = signing {
        *raw.incompatibility_flags_mut() = IFLAG_SIGNED;
        raw.serialize_message_data(header, ack);
        s.data().sign_message(&mut raw);
    } else {
        raw.serialize_message_data(header, ack);
    }
    raw.raw_bytes().to_vec()
}

/// The command id of a `COMMAND_LONG` payload, read from its bytes (offset 28, u16 LE;
/// MAVLink 2 may have dropped trailing zero bytes).
pub fn command_long_id(payload: &[u8]) -> u16 {
    let lo = payload.get(28).copied().unwrap_or(0);
    let hi = payload.get(29).copied().unwrap_or(0);
    u16::from_le_bytes([lo, hi])
}

#[cfg(test)]
mod tests {
    use super::super::dialect::*;
    use super::*;

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 3,
            mavtype: MavType::MAV_TYPE_AIRSHIP,
            autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    fn header(seq: u8) -> MavHeader {
        MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: seq,
        }
    }

    #[test]
    fn round_trip_and_several_frames_per_datagram() {
        let mut d = encode(header(1), &hb(), None);
        d.extend(encode(header(2), &hb(), None));
        let (frames, counts) = parse_datagram(&d, None);
        assert_eq!(counts.frames, 2);
        assert_eq!(counts.bad, 0);
        assert_eq!(frames[0].header.sequence, 1);
        assert_eq!(frames[1].header.sequence, 2);
        assert_eq!(frames[0].content, Content::Message(hb()));
        assert_eq!(frames[0].version, MavlinkVersion::V2);
        assert_eq!(frames[0].raw.len() + frames[1].raw.len(), d.len());
    }

    #[test]
    fn garbage_and_truncation_are_counted_not_fatal() {
        let good = encode(header(7), &hb(), None);
        let mut d = b"hello world".to_vec();
        d.extend(&good);
        d.extend(&good[..good.len() - 3]); // truncated
        let (frames, counts) = parse_datagram(&d, None);
        assert_eq!(frames.len(), 1);
        assert_eq!(counts.frames, 1);
        assert!(counts.bad >= 2, "{counts:?}");
        // Every prefix and a flipped byte anywhere: no panic, never a wrong frame.
        for n in 0..good.len() {
            let (f, _) = parse_datagram(&good[..n], None);
            assert!(f.is_empty());
        }
        // A flip in the id's upper bytes makes an id the dialect does not know: that frame is
        // kept as unknown, for a router to forward (see the module doc); no flip makes a
        // message.
        for k in 1..good.len() {
            let mut bad = good.clone();
            bad[k] ^= 0x55;
            let (f, c) = parse_datagram(&bad, None);
            match f.as_slice() {
                [] => assert!(c.bad >= 1, "byte {k}: {c:?}"),
                [one] if (8..=9).contains(&k) => {
                    assert!(matches!(one.content, Content::Unknown { .. }), "byte {k}");
                    assert_eq!(c.unknown, 1, "byte {k}: {c:?}");
                }
                _ => panic!("byte {k} flipped still parsed: {f:?}"),
            }
        }
    }

    #[test]
    fn stream_parser_joins_frames_split_across_reads() {
        let a = encode(header(1), &hb(), None);
        let b = encode(header(2), &hb(), None);
        let mut data = a.clone();
        data.extend(b"\x00junk");
        data.extend(&b);
        let mut p = StreamParser::new();
        let mut frames = Vec::new();
        let mut counts = ParseCounts::default();
        // One byte per read: the worst a serial port can do.
        for byte in &data {
            let (f, c) = p.push(std::slice::from_ref(byte), None);
            frames.extend(f);
            counts.add(&c);
        }
        assert_eq!(frames.len(), 2);
        assert_eq!(frames[0].raw, a);
        assert_eq!(frames[1].raw, b);
        assert_eq!((counts.frames, counts.bad), (2, 1), "{counts:?}");
        assert_eq!(p.pending(), 0);
        // A frame cut by a disconnect is counted as truncated (bad) once the stream ends.
        let (f, c) = p.push(&a[..a.len() - 4], None);
        assert!(f.is_empty() && c == ParseCounts::default(), "{c:?}");
        assert_eq!(p.pending(), a.len() - 4);
        let (f, c) = p.finish(None);
        assert!(f.is_empty());
        assert_eq!(c.bad, 1, "{c:?}");
        assert_eq!(p.pending(), 0);
        // The next connection starts clean.
        let (f, _) = p.push(&b, None);
        assert_eq!(f.len(), 1);
    }

    #[test]
    fn mavlink1_frames_are_accepted_when_unsigned() {
        let mut buf = Vec::new();
        mavlink::write_v1_msg(&mut buf, header(3), &hb()).unwrap();
        let (frames, counts) = parse_datagram(&buf, None);
        assert_eq!(counts.frames, 1);
        assert_eq!(frames[0].version, MavlinkVersion::V1);
        assert_eq!(frames[0].content, Content::Message(hb()));
    }

    #[test]
    fn signing_accepts_good_and_rejects_unsigned_and_forged() {
        let key = [7u8; 32];
        let tx = Signing::new(key, 0);
        let rx = Signing::new(key, 0);
        let signed = encode(header(1), &hb(), Some(&tx));
        let (frames, counts) = parse_datagram(&signed, Some(&rx));
        assert_eq!(counts.frames, 1, "{counts:?}");
        assert!(frames[0].signed);

        let unsigned = encode(header(2), &hb(), None);
        let (frames, counts) = parse_datagram(&unsigned, Some(&rx));
        assert!(frames.is_empty());
        assert_eq!(counts.unsigned, 1);

        let other = Signing::new([8u8; 32], 0);
        let forged = encode(header(3), &hb(), Some(&other));
        let (frames, counts) = parse_datagram(&forged, Some(&rx));
        assert!(frames.is_empty());
        assert_eq!(counts.bad_signature, 1);

        // A replay of an accepted frame has a stale timestamp.
        let (frames, counts) = parse_datagram(&signed, Some(&rx));
        assert!(frames.is_empty());
        assert_eq!(counts.bad_signature, 1);
    }

    #[test]
    fn unknown_command_is_kept_undecodable_and_acked_raw() {
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            target_system: 1,
            target_component: 1,
            ..Default::default()
        });
        let mut bytes = encode(header(1), &msg, None);
        // Patch the command id to one no dialect lists, and fix the checksum.
        let payload_len = bytes[1] as usize;
        bytes[V2_HEADER + 28] = 0xE8;
        bytes[V2_HEADER + 29] = 0xFD; // 65000
        let crc = mavlink::calculate_crc(&bytes[1..V2_HEADER + payload_len], 152);
        bytes[V2_HEADER + payload_len..V2_HEADER + payload_len + 2]
            .copy_from_slice(&crc.to_le_bytes());
        let (frames, _) = parse_datagram(&bytes, None);
        let Content::Undecodable {
            msg_id, payload, ..
        } = &frames[0].content
        else {
            panic!("expected undecodable, got {:?}", frames[0].content);
        };
        assert_eq!(*msg_id, 76);
        assert_eq!(command_long_id(payload), 65000);

        let ack = RawCommandAck {
            command: 65000,
            result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
            target_system: 255,
            target_component: 0,
        };
        let out = encode_raw_ack(header(2), &ack, None);
        let (frames, counts) = parse_datagram(&out, None);
        assert_eq!(counts.frames, 1);
        match &frames[0].content {
            Content::Undecodable {
                msg_id: 77,
                payload,
                ..
            } => {
                let back = RawCommandAck::deser(MavlinkVersion::V2, payload).unwrap();
                assert_eq!(back, ack);
            }
            Content::Message(MavMessage::COMMAND_ACK(a)) => {
                panic!("65000 should not decode as MavCmd: {a:?}")
            }
            other => panic!("unexpected {other:?}"),
        }
    }

    #[test]
    fn raw_ack_of_a_known_command_decodes_as_command_ack() {
        let ack = RawCommandAck {
            command: MavCmd::MAV_CMD_COMPONENT_ARM_DISARM as u16,
            result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
            target_system: 255,
            target_component: 190,
        };
        let signing = Signing::new([1u8; 32], 2);
        let out = encode_raw_ack(header(2), &ack, Some(&signing));
        let (frames, counts) = parse_datagram(&out, Some(&Signing::new([1u8; 32], 2)));
        assert_eq!(counts.frames, 1, "{counts:?}");
        let Content::Message(MavMessage::COMMAND_ACK(a)) = &frames[0].content else {
            panic!("{:?}", frames[0].content)
        };
        assert_eq!(a.command, MavCmd::MAV_CMD_COMPONENT_ARM_DISARM);
        assert_eq!(a.result, MavResult::MAV_RESULT_UNSUPPORTED);
        assert_eq!(a.target_component, 190);
    }

    /// Our messages in MAVLink 1 parse back as MAVLink 1 frames of the same message, the
    /// extensions dropped (0 again); ids from 256 have no MAVLink 1 form.
    #[test]
    fn mavlink1_encoding_drops_extensions_and_ids_from_256() {
        let ack = MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command: MavCmd::MAV_CMD_MISSION_START,
            result: MavResult::MAV_RESULT_ACCEPTED,
            target_system: 255,
            target_component: 190,
            ..Default::default()
        });
        let bytes = encode_v1(header(9), &ack).expect("COMMAND_ACK fits MAVLink 1");
        assert_eq!((bytes[0], bytes[1]), (STX_V1, 3));
        let (f, c) = parse_datagram(&bytes, None);
        assert_eq!(c.frames, 1, "{c:?}");
        assert_eq!(f[0].version, MavlinkVersion::V1);
        assert_eq!(f[0].header, header(9));
        let Content::Message(MavMessage::COMMAND_ACK(back)) = &f[0].content else {
            panic!("{:?}", f[0].content)
        };
        assert_eq!(back.command, MavCmd::MAV_CMD_MISSION_START);
        assert_eq!((back.target_system, back.target_component), (0, 0));
        let hb1 = encode_v1(header(1), &hb()).unwrap();
        assert_eq!(
            parse_datagram(&hb1, None).0[0].content,
            Content::Message(hb())
        );
        let v2_only = MavMessage::SETUP_SIGNING(SETUP_SIGNING_DATA::default());
        assert!(encode_v1(header(1), &v2_only).is_none());

        let raw = RawCommandAck {
            command: 31337,
            result: MavResult::MAV_RESULT_UNSUPPORTED as u8,
            target_system: 255,
            target_component: 190,
        };
        let bytes = encode_raw_ack_v1(header(3), &raw);
        let (f, c) = parse_datagram(&bytes, None);
        assert_eq!(c.frames, 1, "{c:?}");
        assert_eq!(f[0].version, MavlinkVersion::V1);
        let Content::Undecodable {
            msg_id: 77,
            payload,
            ..
        } = &f[0].content
        else {
            panic!("31337 should not decode: {:?}", f[0].content)
        };
        assert_eq!(crate::link::frame::command_long_id(&[0; 28]), 0);
        assert_eq!(u16::from_le_bytes([payload[0], payload[1]]), 31337);
    }

    /// A MAVLink 2 frame of message id `msg_id` whatever the dialect knows, with a checksum
    /// nobody can check (0xBEEF), signed when `signing` is given.
    fn unknown_frame(msg_id: u32, payload: &[u8], seq: u8, signing: Option<&Signing>) -> Vec<u8> {
        let id = msg_id.to_le_bytes();
        let flags = if signing.is_some() { IFLAG_SIGNED } else { 0 };
        let mut b = vec![
            STX_V2,
            payload.len() as u8,
            flags,
            0,
            seq,
            1,
            1,
            id[0],
            id[1],
            id[2],
        ];
        b.extend(payload);
        b.extend([0xEF, 0xBE]);
        if let Some(s) = signing {
            let mut raw = MAVLinkV2MessageRaw::new();
            let total = b.len() + SIGNATURE;
            raw.as_mut_slice()[..b.len()].copy_from_slice(&b);
            s.data().sign_message(&mut raw);
            b = raw.as_mut_slice()[..total].to_vec();
        }
        b
    }

    /// An unknown id's frame is kept, by its length, where a frame boundary follows it (the
    /// end of the data, another start marker); junk after it, or MAVLink 1, is no frame. A
    /// stream holds it until the byte after it has come.
    #[test]
    fn unknown_ids_are_framed_by_length_at_a_boundary() {
        const ID: u32 = 0x0A_BCDE;
        assert!(!is_known(ID));
        let unknown = unknown_frame(ID, &[1, 2, 3, 4, 5], 4, None);
        let good = encode(header(5), &hb(), None);
        let (f, c) = parse_datagram(&unknown, None);
        assert_eq!((f.len(), c.frames, c.unknown, c.bad), (1, 1, 1, 0), "{c:?}");
        assert_eq!(f[0].content, Content::Unknown { msg_id: ID });
        assert_eq!(f[0].raw, unknown);
        assert_eq!((f[0].header.system_id, f[0].header.sequence), (1, 4));

        let mut d = unknown.clone();
        d.extend(&good);
        let (f, c) = parse_datagram(&d, None);
        assert_eq!(f.len(), 2, "{c:?}");
        assert_eq!(
            (f[0].raw.as_slice(), f[1].raw.as_slice()),
            (&unknown[..], &good[..])
        );

        // Junk after it: no boundary, no frame (the good frame behind is still found).
        let mut d = unknown.clone();
        d.push(0x00);
        d.extend(&good);
        let (f, c) = parse_datagram(&d, None);
        assert_eq!((f.len(), c.unknown, c.bad), (1, 0, 1), "{c:?}");
        assert_eq!(f[0].raw, good);

        // A false start whose length would swallow a good frame: the good frame wins.
        let mut d = vec![
            STX_V2,
            good.len() as u8 + 2,
            0,
            0,
            1,
            1,
            1,
            0xDE,
            0xBC,
            0x0A,
            7,
        ];
        d.extend(&good);
        d.extend([0, 0, 0]);
        let (f, c) = parse_datagram(&d, None);
        assert_eq!((f.len(), c.unknown), (1, 0), "{c:?}");
        assert_eq!(f[0].raw, good);

        // MAVLink 1 with an id the dialect leaves free is not framed without a checksum.
        let free = (0u8..=255)
            .find(|&i| !is_known(u32::from(i)))
            .expect("a free MAVLink 1 id");
        let v1 = [STX_V1, 2, 0, 1, 1, free, 9, 9, 0xEF, 0xBE];
        let (f, c) = parse_datagram(&v1, None);
        assert!(f.is_empty() && c.bad == 1, "{c:?}");

        // A stream waits for the byte after it, then keeps it.
        let mut p = StreamParser::new();
        let (f, _) = p.push(&unknown, None);
        assert!(f.is_empty());
        assert_eq!(p.pending(), unknown.len());
        let (f, c) = p.push(&good, None);
        assert_eq!((f.len(), c.unknown), (2, 1), "{c:?}");
        assert_eq!(
            (f[0].raw.as_slice(), f[1].raw.as_slice()),
            (&unknown[..], &good[..])
        );
        assert!(p.finish(None).0.is_empty());
        // At a stream's end the end is the boundary, as at a datagram's.
        p.push(&unknown, None);
        assert_eq!(p.finish(None).0.len(), 1);
    }

    /// On a signed link an unknown id's frame must carry a good signature (checking it needs
    /// no CRC_EXTRA); unsigned or forged, it is refused and counted as any other.
    #[test]
    fn unknown_ids_on_a_signed_link_are_signature_checked() {
        let tx = Signing::new([3u8; 32], 1);
        let rx = Signing::new([3u8; 32], 1);
        let signed = unknown_frame(0x0A_BCDE, &[7; 40], 1, Some(&tx));
        let (f, c) = parse_datagram(&signed, Some(&rx));
        assert_eq!((f.len(), c.unknown), (1, 1), "{c:?}");
        assert!(f[0].signed);
        let (f, c) = parse_datagram(&unknown_frame(0x0A_BCDE, &[7; 40], 2, None), Some(&rx));
        assert!(f.is_empty() && c.unsigned == 1, "{c:?}");
        let forged = unknown_frame(0x0A_BCDE, &[7; 40], 3, Some(&Signing::new([4u8; 32], 1)));
        let (f, c) = parse_datagram(&forged, Some(&rx));
        assert!(f.is_empty() && c.bad_signature == 1, "{c:?}");
    }

    /// A false MAVLink 1 start every third byte, each with a length that fits its id
    /// (`ENCAPSULATED_DATA`, 255 bytes) and a bad checksum: the worst the length filter lets
    /// through, each start checksummed. Both scans find the good frame behind the run; runs of
    /// one start marker are no frame starts at all.
    #[test]
    fn crafted_false_starts_hide_no_frame() {
        assert!(super::super::msg_lengths::v1_length_fits(131, 255));
        let good = encode(header(9), &hb(), None);
        let mut d: Vec<u8> = [STX_V1, 255, 131].repeat(3000);
        d.extend(&good);
        for r in [Resync::BOUNDED, Resync::EXHAUSTIVE] {
            let (frames, _) = parse_datagram_with(&d, None, r);
            assert_eq!(frames.len(), 1, "{r:?}");
            assert_eq!(frames[0].raw, good);
        }
        for stx in [STX_V1, STX_V2] {
            let mut d = vec![stx; 5000];
            d.extend(&good);
            let (frames, counts) = parse_datagram(&d, None);
            assert_eq!((frames.len(), counts.bad), (1, 1), "{stx:#x}: {counts:?}");
        }
    }

    mod fuzz {
        use super::*;
        use proptest::prelude::*;

        proptest! {
            // A fixed seed: the same 2000 cases every run, so the test cannot flake (a random
            // junk prefix can, with tiny probability, hold a fake frame with a valid checksum).
            #![proptest_config(ProptestConfig {
                cases: 2000,
                rng_seed: proptest::test_runner::RngSeed::Fixed(0x0001_eea7),
                ..ProptestConfig::default()
            })]

            /// Arbitrary bytes never panic and never yield a frame that is not in them.
            #[test]
            fn arbitrary_bytes_never_panic(data in proptest::collection::vec(any::<u8>(), 0..600)) {
                let (frames, counts) = parse_datagram(&data, None);
                prop_assert_eq!(frames.len() as u64, counts.frames);
                for f in &frames {
                    prop_assert!(data.windows(f.raw.len()).any(|w| w == f.raw.as_slice()));
                }
                let key = Signing::new([1u8; 32], 0);
                let _ = parse_datagram(&data, Some(&key));
            }

            /// A stream cut into arbitrary reads parses exactly as the whole as one datagram:
            /// the same frames, the same counters.
            #[test]
            fn stream_reads_parse_as_the_whole(
                pre in proptest::collection::vec(any::<u8>(), 0..60),
                seqs in proptest::collection::vec(any::<u8>(), 1..5),
                junk in proptest::collection::vec(any::<u8>(), 0..60),
                cuts in proptest::collection::vec(0usize..400, 0..8),
            ) {
                let mut data = pre.clone();
                for (k, s) in seqs.iter().enumerate() {
                    data.extend(encode(header(*s), &hb(), None));
                    if k == 0 {
                        data.extend(&junk);
                    }
                }
                let (want, want_counts) = parse_datagram(&data, None);
                let mut cuts: Vec<usize> = cuts.into_iter().map(|c| c % (data.len() + 1)).collect();
                cuts.push(0);
                cuts.push(data.len());
                cuts.sort_unstable();
                let mut parser = StreamParser::new();
                let mut got = Vec::new();
                let mut counts = ParseCounts::default();
                for w in cuts.windows(2) {
                    let (f, c) = parser.push(&data[w[0]..w[1]], None);
                    prop_assert!(parser.pending() < 2 * MAX_FRAME);
                    got.extend(f);
                    counts.add(&c);
                }
                let (f, c) = parser.finish(None);
                got.extend(f);
                counts.add(&c);
                prop_assert_eq!(got, want);
                prop_assert_eq!(counts, want_counts);
            }

            /// The bounded scan accepts exactly the frames (and counts exactly what) the
            /// exhaustive scan does, on sequences of MAVLink 2 and 1 frames of several
            /// messages with junk between them that is rich in start markers.
            #[test]
            fn bounded_scan_accepts_what_the_exhaustive_scan_accepts(
                parts in proptest::collection::vec(
                    (0u8..4, any::<u8>(), proptest::collection::vec(
                        prop_oneof![Just(STX_V1), Just(STX_V2), Just(0u8), any::<u8>()], 0..40)),
                    1..8),
            ) {
                let mut data = Vec::new();
                for (kind, seq, junk) in &parts {
                    let msg = match kind % 2 {
                        0 => hb(),
                        _ => MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                            command: MavCmd::MAV_CMD_MISSION_START,
                            target_system: 1,
                            target_component: 191,
                            param1: f32::from(*seq),
                            ..Default::default()
                        }),
                    };
                    if *kind < 2 {
                        data.extend(encode(header(*seq), &msg, None));
                    } else {
                        mavlink::write_v1_msg(&mut data, header(*seq), &msg).unwrap();
                    }
                    data.extend(junk);
                }
                let bounded = parse_datagram_with(&data, None, Resync::BOUNDED);
                let exhaustive = parse_datagram_with(&data, None, Resync::EXHAUSTIVE);
                prop_assert!(bounded.0.len() >= parts.len());
                prop_assert_eq!(bounded, exhaustive);
            }

            /// A good frame surrounded by junk is still found.
            #[test]
            fn good_frame_found_among_junk(
                pre in proptest::collection::vec(any::<u8>(), 0..100),
                post in proptest::collection::vec(any::<u8>(), 0..100),
                seq in any::<u8>(),
            ) {
                let good = encode(header(seq), &hb(), None);
                let mut d = pre.clone();
                d.extend(&good);
                d.extend(&post);
                let (frames, _) = parse_datagram(&d, None);
                prop_assert!(frames.iter().any(|f| f.raw == good));
            }
        }
    }
}
