//! What the daemon says about the flight controller's frame, and how a long text fits in
//! `STATUSTEXT`s. Pure.

use crate::daemon::origin;
use crate::link::dialect::{MavMessage, MavSeverity};
use crate::link::messages;
use crate::pilot::frames::{FrameFault, FrameMap};

/// Which kind of verdict (said once per change of kind, not per centimetre).
pub(super) fn verdict_kind(v: &Result<FrameMap, FrameFault>) -> u8 {
    match v {
        Ok(_) => 0,
        Err(FrameFault::NoOrigin) => 1,
        Err(FrameFault::NoGlobal) => 2,
        Err(FrameFault::Disagree { .. }) => 3,
    }
}

/// What to say when the frame's verdict changes kind (a mission without a site: nothing).
pub(super) fn frame_change_text(
    v: &Result<FrameMap, FrameFault>,
    site: bool,
) -> Option<(MavSeverity, String)> {
    match v {
        _ if !site => None,
        Ok(m) => origin::origin_text(m).map(|t| (MavSeverity::MAV_SEVERITY_INFO, t)),
        Err(why) => Some((
            MavSeverity::MAV_SEVERITY_WARNING,
            format!("leeway: frame: {why}"),
        )),
    }
}

/// What a start says about the frame it flies on.
pub(super) fn frame_in_use_text(m: &FrameMap, site: bool) -> Option<String> {
    if site {
        origin::origin_text(m)
    } else {
        Some(origin::start_text(None, None))
    }
}

/// What the daemon says (at start, and at each start or resume command) when a restart
/// flies the destination a replan in flight left ([`crate::daemon::resume`]), not the
/// mission file's: the point (and its latitude, longitude on a mission with a site) and how
/// to go back.
pub(super) fn resumed_text(
    goal: [f64; 2],
    site: Option<&crate::mission::Site>,
    record: &std::path::Path,
) -> String {
    let at = site.map_or_else(String::new, |s| {
        let (lat, lon) = s.to_geodetic(goal);
        format!(" = {lat:.6}, {lon:.6}")
    });
    let name = record.file_name().map_or_else(
        || record.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    format!(
        "leeway: restart flies the replanned goal ({:.0}, {:.0}){at}; delete {name} for the \
         mission's",
        goal[0], goal[1]
    )
}

/// The id of the next chunked text after `prev`: MAVLink's `STATUSTEXT.id` is non-zero for
/// a text in chunks (0 says "the only chunk"), so it counts 1, 2, … 65535, 1.
pub(super) fn next_text_id(prev: u16) -> u16 {
    prev.checked_add(1).unwrap_or(1)
}

/// `text` as `STATUSTEXT`s of severity `sev`: one with id 0 when it fits, else pieces of 50
/// bytes sharing the non-zero `id`, numbered by `chunk_seq`, which QGroundControl and MAVProxy
/// join into one line. MAVLink reads a NUL in the field (a piece shorter than 50 bytes) as
/// the last chunk, so every piece but the last is full (cut mid-word: the receiver joins them;
/// only a multi-byte character at the 50th byte shortens one), and a last piece of exactly 50
/// bytes is followed by an empty one.
pub(super) fn statustexts(sev: MavSeverity, text: &str, id: u16) -> Vec<MavMessage> {
    let text = text.trim();
    if text.len() <= 50 {
        return vec![messages::statustext(sev, text)];
    }
    let mut lines = Vec::new();
    let mut rest = text;
    while !rest.is_empty() {
        let mut end = rest.len().min(50);
        while !rest.is_char_boundary(end) {
            end -= 1;
        }
        lines.push(&rest[..end]);
        rest = &rest[end..];
    }
    if lines.last().is_some_and(|l| l.len() == 50) {
        lines.push("");
    }
    lines
        .iter()
        .enumerate()
        .map(|(i, line)| {
            let mut m = messages::statustext(sev, line);
            if let MavMessage::STATUSTEXT(s) = &mut m {
                s.id = id;
                s.chunk_seq = i.min(255) as u8;
            }
            m
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::{next_text_id, resumed_text, statustexts};
    use crate::link::dialect::{MavMessage, MavSeverity};

    #[test]
    fn a_resumed_destination_names_the_point_and_the_way_back() {
        let site = crate::mission::Site {
            lat_deg: 35.0,
            lon_deg: 136.0,
        };
        let record = std::path::Path::new("/var/lib/leeway/terrain.policy.replan.toml");
        let t = resumed_text([-95.0, 45.0], Some(&site), record);
        assert!(
            t.starts_with("leeway: restart flies the replanned goal (-95, 45) = 34.99914")
                && t.ends_with("delete terrain.policy.replan.toml for the mission's"),
            "{t}"
        );
        assert!(!resumed_text([-95.0, 45.0], None, record).contains(" = "));
        assert!(statustexts(MavSeverity::MAV_SEVERITY_NOTICE, &t, 1)
            .iter()
            .all(
                |m| matches!(m, MavMessage::STATUSTEXT(s) if s.text.to_str().unwrap().len() <= 50)
            ));
    }

    /// The texts of `statustexts`, in order.
    fn texts(ms: &[MavMessage]) -> Vec<String> {
        ms.iter()
            .map(|m| match m {
                MavMessage::STATUSTEXT(s) => s.text.to_str().unwrap().to_string(),
                _ => panic!(),
            })
            .collect()
    }

    #[test]
    fn long_texts_are_cut_into_full_statustexts_that_join_back() {
        let sev = MavSeverity::MAV_SEVERITY_WARNING;
        let t = "arming refused: FAILED (PreArm: Compass not calibrated)";
        let lines = texts(&statustexts(sev, t, 3));
        assert_eq!(
            lines,
            vec![
                "arming refused: FAILED (PreArm: Compass not calibr",
                "ated)"
            ]
        );
        assert_eq!(texts(&statustexts(sev, "  flying ", 3)), vec!["flying"]);
        let solid = "é".repeat(40);
        let lines = texts(&statustexts(sev, &solid, 3));
        assert!(lines.iter().all(|l| l.len() <= 50));
        assert_eq!(lines.concat(), solid);
    }

    #[test]
    fn a_long_text_goes_out_in_chunks_that_share_a_non_zero_id() {
        let sev = MavSeverity::MAV_SEVERITY_WARNING;
        let t = "arming refused: FAILED (PreArm: Compass not calibrated)";
        let parts: Vec<_> = statustexts(sev, t, 7)
            .into_iter()
            .map(|m| match m {
                MavMessage::STATUSTEXT(s) => {
                    (s.id, s.chunk_seq, s.text.to_str().unwrap().to_string())
                }
                _ => panic!(),
            })
            .collect();
        assert_eq!(parts.len(), 2);
        assert!(parts.iter().all(|p| p.0 == 7));
        assert_eq!((parts[0].1, parts[1].1), (0, 1));
        assert_eq!(format!("{}{}", parts[0].2, parts[1].2), t);
        let MavMessage::STATUSTEXT(one) = &statustexts(sev, "flying", 7)[0] else {
            panic!()
        };
        assert_eq!(
            (one.id, one.chunk_seq),
            (0, 0),
            "a text that fits is the only chunk"
        );
        // A last piece of exactly 50 bytes is followed by an empty one (no NUL otherwise).
        let full = format!("{} {}", "a".repeat(49), "b".repeat(50));
        let chunks = statustexts(sev, &full, 1);
        assert_eq!(chunks.len(), 3);
        assert_eq!(next_text_id(65535), 1);
        assert_eq!(next_text_id(1), 2);
    }
}
