//! PURE: the daemon's answer to MAVFTP (`FILE_TRANSFER_PROTOCOL`, <https://mavlink.io/en/services/ftp.html>)
//! requests addressed to it: it has no file system, and says so at once.
//!
//! Why answer at all: MAVProxy's `param fetch` to a component first asks MAVFTP for
//! `@PARAM/param.pck` (`MAVProxy/modules/mavproxy_param.py`, `ParamState.fetch_check` and
//! `ftp_start`; `MAVProxy/modules/mavproxy_ftp.py`, `handle_open_RO_reply`): a NAK of the open
//! ends the transfer (`terminate_session`, the callback gets `None`, `ftp_failed`) and the next
//! check sends `PARAM_REQUEST_LIST`; silence costs its retries, about 10 s. QGroundControl treats
//! "File Not Found" as "this component has no parameter file" and goes to the parameter
//! protocol at once (`ParameterManager::_ftpDownloadComplete`, `src/FactSystem/ParameterManager.cc`).
//!
//! So every request is answered as a file system with no files would answer it: an open, a
//! listing or a checksum of a path `ERR_FileNotFound`; a read or write `ERR_InvalidSession`
//! (no session was ever opened); anything that would create `ERR_FileProtected`; an unknown
//! opcode `ERR_UnknownCommand`; ending or resetting sessions (there are none) an ACK.

use crate::link::dialect::*;

/// Byte offsets of the MAVFTP header inside `FILE_TRANSFER_PROTOCOL.payload`.
const SEQ: usize = 0; // u16
const SESSION: usize = 2;
const OPCODE: usize = 3;
const SIZE: usize = 4;
const REQ_OPCODE: usize = 5;
const DATA: usize = 12;

/// Opcodes (MAVLink's `MAV_FTP_OPCODE`).
pub const OP_TERMINATE_SESSION: u8 = 1;
pub const OP_RESET_SESSIONS: u8 = 2;
pub const OP_LIST_DIRECTORY: u8 = 3;
pub const OP_OPEN_FILE_RO: u8 = 4;
pub const OP_READ_FILE: u8 = 5;
pub const OP_CREATE_FILE: u8 = 6;
pub const OP_WRITE_FILE: u8 = 7;
pub const OP_REMOVE_FILE: u8 = 8;
pub const OP_CREATE_DIRECTORY: u8 = 9;
pub const OP_REMOVE_DIRECTORY: u8 = 10;
pub const OP_OPEN_FILE_WO: u8 = 11;
pub const OP_TRUNCATE_FILE: u8 = 12;
pub const OP_RENAME: u8 = 13;
pub const OP_CALC_FILE_CRC32: u8 = 14;
pub const OP_BURST_READ_FILE: u8 = 15;
pub const OP_ACK: u8 = 128;
pub const OP_NAK: u8 = 129;

/// Error codes (MAVLink's `MAV_FTP_ERR`).
pub const ERR_INVALID_SESSION: u8 = 4;
pub const ERR_UNKNOWN_COMMAND: u8 = 7;
pub const ERR_FILE_PROTECTED: u8 = 9;
pub const ERR_FILE_NOT_FOUND: u8 = 10;

/// What a file system without files answers to `opcode`: `None` for an ACK, else the NAK's
/// error code (module doc). Replies themselves (`ACK`, `NAK`) are answered with nothing: see
/// [`answer`].
pub fn verdict(opcode: u8) -> Option<u8> {
    match opcode {
        OP_TERMINATE_SESSION | OP_RESET_SESSIONS => None,
        OP_LIST_DIRECTORY | OP_OPEN_FILE_RO | OP_OPEN_FILE_WO | OP_REMOVE_FILE
        | OP_REMOVE_DIRECTORY | OP_TRUNCATE_FILE | OP_RENAME | OP_CALC_FILE_CRC32 => {
            Some(ERR_FILE_NOT_FOUND)
        }
        OP_READ_FILE | OP_BURST_READ_FILE | OP_WRITE_FILE => Some(ERR_INVALID_SESSION),
        OP_CREATE_FILE | OP_CREATE_DIRECTORY => Some(ERR_FILE_PROTECTED),
        _ => Some(ERR_UNKNOWN_COMMAND),
    }
}

/// The reply to the request `req` from `to` (its sender's system, component): the request's
/// sequence number plus one, its session and opcode echoed, an ACK with no data or a NAK with
/// one byte of error code ([`verdict`]). `None` for a message that is itself a reply.
pub fn answer(req: &FILE_TRANSFER_PROTOCOL_DATA, to: (u8, u8)) -> Option<MavMessage> {
    let p = &req.payload;
    let opcode = p[OPCODE];
    if opcode == OP_ACK || opcode == OP_NAK {
        return None;
    }
    let seq = u16::from_le_bytes([p[SEQ], p[SEQ + 1]]).wrapping_add(1);
    let mut payload = [0u8; 251];
    payload[SEQ..SEQ + 2].copy_from_slice(&seq.to_le_bytes());
    payload[SESSION] = p[SESSION];
    payload[REQ_OPCODE] = opcode;
    match verdict(opcode) {
        None => payload[OPCODE] = OP_ACK,
        Some(err) => {
            payload[OPCODE] = OP_NAK;
            payload[SIZE] = 1;
            payload[DATA] = err;
        }
    }
    Some(MavMessage::FILE_TRANSFER_PROTOCOL(
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: req.target_network,
            target_system: to.0,
            target_component: to.1,
            payload,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MAVProxy's open of `@PARAM/param.pck` as `mavproxy_ftp.py` packs it
    /// (`struct.pack("<HBBBBBBI", seq, session, opcode, size, req_opcode, burst_complete, 0,
    /// offset)` then the path).
    fn open_ro(seq: u16) -> FILE_TRANSFER_PROTOCOL_DATA {
        let path = b"@PARAM/param.pck?withdefaults=1";
        let mut payload = [0u8; 251];
        payload[0..2].copy_from_slice(&seq.to_le_bytes());
        payload[3] = OP_OPEN_FILE_RO;
        payload[4] = path.len() as u8;
        payload[12..12 + path.len()].copy_from_slice(path);
        FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 191,
            payload,
        }
    }

    #[test]
    fn an_open_is_refused_file_not_found_with_the_next_sequence_number() {
        let Some(MavMessage::FILE_TRANSFER_PROTOCOL(r)) = answer(&open_ro(65535), (255, 230))
        else {
            panic!("no answer")
        };
        assert_eq!((r.target_system, r.target_component), (255, 230));
        let p = r.payload;
        assert_eq!(u16::from_le_bytes([p[0], p[1]]), 0, "65535 + 1 wraps");
        assert_eq!(
            (p[3], p[4], p[5], p[12]),
            (OP_NAK, 1, OP_OPEN_FILE_RO, ERR_FILE_NOT_FOUND)
        );
    }

    #[test]
    fn every_request_gets_an_answer_and_replies_get_none() {
        let mut req = open_ro(7);
        for op in 0..=255u8 {
            req.payload[3] = op;
            let a = answer(&req, (255, 190));
            if op == OP_ACK || op == OP_NAK {
                assert!(a.is_none(), "a reply is not answered: {op}");
                continue;
            }
            let Some(MavMessage::FILE_TRANSFER_PROTOCOL(r)) = a else {
                panic!("opcode {op} unanswered")
            };
            assert_eq!(r.payload[5], op);
            assert_eq!(u16::from_le_bytes([r.payload[0], r.payload[1]]), 8);
        }
        assert_eq!(verdict(OP_TERMINATE_SESSION), None);
        assert_eq!(verdict(OP_BURST_READ_FILE), Some(ERR_INVALID_SESSION));
        assert_eq!(verdict(OP_CREATE_FILE), Some(ERR_FILE_PROTECTED));
        assert_eq!(verdict(200), Some(ERR_UNKNOWN_COMMAND));
    }
}
