//! What the daemon says about the flight controller's frame, and how a long text fits in
//! `STATUSTEXT`s. Pure.

use crate::daemon::origin;
use crate::link::dialect::MavSeverity;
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

/// `text` in pieces of at most 50 bytes (a `STATUSTEXT`'s field), cut at spaces where it can
/// be, so a long reason (the vehicle's own words) reaches the ground station whole.
pub(super) fn statustext_lines(text: &str) -> Vec<&str> {
    const MAX: usize = 50;
    let mut lines = Vec::new();
    let mut rest = text.trim();
    while rest.len() > MAX {
        let mut end = MAX;
        while !rest.is_char_boundary(end) {
            end -= 1;
        }
        let cut = rest[..end].rfind(' ').filter(|&i| i > 0).unwrap_or(end);
        lines.push(rest[..cut].trim_end());
        rest = rest[cut..].trim_start();
    }
    lines.push(rest);
    lines
}

#[cfg(test)]
mod tests {
    use super::{resumed_text, statustext_lines};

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
        assert!(statustext_lines(&t).iter().all(|l| l.len() <= 50));
    }

    #[test]
    fn long_texts_are_cut_at_spaces_into_statustexts() {
        let t = "arming refused: FAILED (PreArm: Compass not calibrated)";
        let lines = statustext_lines(t);
        assert_eq!(
            lines,
            vec!["arming refused: FAILED (PreArm: Compass not", "calibrated)"]
        );
        assert_eq!(statustext_lines("flying"), vec!["flying"]);
        let solid = "é".repeat(40);
        let lines = statustext_lines(&solid);
        assert!(lines.iter().all(|l| l.len() <= 50));
        assert_eq!(lines.concat(), solid);
    }
}
