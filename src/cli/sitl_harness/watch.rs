//! What a ground station sees of a harness flight: the track, the decisions and the ending,
//! watched over MAVLink until the flight ends.

use crate::link::dialect::*;
use crate::link::{Content, UdpLink};
use crate::mission::Mission;
use crate::pilot::frames::{FrameMap, Geodetic};
use crate::terrain::HeightMap;
use std::time::Duration;

/// How a watched flight ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// The flight's vehicle-time limit passed first.
    TimeLimit,
    /// The wall-clock bound passed first ([`WALL_LIMIT`]): the flight barely ran.
    WallClockLimit,
    /// The vehicle's heartbeat turned to emergency: it crashed (the crash STATUSTEXT is said
    /// once, and a ground station that falls behind may miss it).
    Emergency,
    /// A STATUSTEXT that ends the flight: what it says and its words.
    Said(Said, String),
}

/// What an ending STATUSTEXT says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Said {
    /// `goal reached`, from anyone.
    Goal,
    /// Anything about a crash, from anyone; and the daemon's `pilot override: vehicle
    /// emergency`, which relays the vehicle's emergency heartbeat (its crash, in the SITL).
    Crash,
    /// The daemon's (component 191) `hold: …`.
    Hold,
    /// The daemon's `failsafe: …`: it lost the vehicle's telemetry.
    Failsafe,
    /// The daemon's `pilot override: …`.
    PilotOverride,
    /// The daemon's `refused: …`: the vehicle would not arm or go guided.
    Refused,
}

impl Said {
    /// PURE: what a STATUSTEXT from `component` says, if it ends the flight: the goal or a
    /// crash from anyone; from the daemon also a hold, a failsafe, a pilot's takeover and a
    /// refused arm (each waits for a resume that nobody here sends).
    pub fn of(component: u8, text: &str) -> Option<Said> {
        let lower = text.to_lowercase();
        if lower.contains("goal reached") {
            return Some(Said::Goal);
        }
        if lower.contains("crash") {
            return Some(Said::Crash);
        }
        if component != crate::daemon::gcs::COMPONENT_ID {
            return None;
        }
        // The daemon's own texts overtake the telemetry it forwards, so its word on the
        // vehicle's emergency can come before the vehicle's CRASH and heartbeat: the same
        // fact as the heartbeat the watcher reads as a crash (`Ending::Emergency`).
        use crate::pilot::phase::{Phase, Takeover};
        if text == Phase::PilotOverride(Takeover::VehicleEmergency).to_string() {
            return Some(Said::Crash);
        }
        [
            ("hold", Said::Hold),
            ("failsafe", Said::Failsafe),
            ("pilot override", Said::PilotOverride),
            ("refused:", Said::Refused),
        ]
        .into_iter()
        .find(|(p, _)| lower.starts_with(p))
        .map(|(_, s)| s)
    }
}

impl Said {
    /// PURE: the ending the daemon's `lw_phase` number gives, for when its STATUSTEXT never
    /// arrived (a flooded ground-station socket drops datagrams, and the text is said once;
    /// `lw_phase` comes every second). A hold with the vehicle's last reported position in the
    /// goal cell is the goal (the daemon's own rule); idle, engaging and flying are no ending.
    pub fn of_phase(code: f32, in_goal: bool) -> Option<Said> {
        Some(match code as u8 {
            3 if in_goal => Said::Goal,
            3 => Said::Hold,
            4 => Said::Failsafe,
            5 => Said::PilotOverride,
            6 => Said::Refused,
            _ => return None,
        })
    }

    /// PURE: the words of an ending read from `lw_phase` `code` (its STATUSTEXT lost): what
    /// the text would have begun with, and where the ending came from.
    pub fn lost_text(self, code: u8) -> String {
        let word = match self {
            Said::Goal => "goal reached",
            Said::Crash => "crash",
            Said::Hold => "hold",
            Said::Failsafe => "failsafe",
            Said::PilotOverride => "pilot override",
            Said::Refused => "refused",
        };
        format!("{word} (lw_phase {code}; its STATUSTEXT was lost)")
    }
}

/// The words of the ending: the vehicle's or the daemon's own where it said one.
impl std::fmt::Display for Ending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Ending::TimeLimit => f.write_str("time limit"),
            Ending::WallClockLimit => {
                write!(f, "wall-clock limit ({} s) reached", WALL_LIMIT.as_secs())
            }
            Ending::Emergency => f.write_str("vehicle emergency (crashed)"),
            Ending::Said(_, text) => f.write_str(text),
        }
    }
}

/// A watch gives up after this much wall time, whatever the vehicle's clock says.
pub const WALL_LIMIT: Duration = Duration::from_secs(600);

/// What the ground station saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// How the flight ended.
    pub ending: Ending,
    /// Vehicle time from the start of the flight to its end, s.
    pub flight_time_s: f64,
    /// Closest horizontal distance to the destination, m.
    pub closest_m: f64,
    /// Lowest height above the ground (centre of buoyancy), m.
    pub min_agl_m: f64,
    /// Horizontal distance flown over ground, m.
    pub distance_m: f64,
    /// Decisions published (`NAMED_VALUE_FLOAT` `lw_action`).
    pub decisions: usize,
    /// The track `(x, y)` from `LOCAL_POSITION_NED`.
    pub track: Vec<[f64; 2]>,
    /// Vehicle time (`time_boot_ms`, s) and height above ground (m) of each track point.
    pub track_time_s: Vec<f64>,
    pub track_agl_m: Vec<f64>,
}

impl Report {
    /// The flight reached the destination.
    pub fn reached(&self) -> bool {
        matches!(self.ending, Ending::Said(Said::Goal, _))
    }

    /// The vehicle crashed.
    pub fn crashed(&self) -> bool {
        matches!(
            self.ending,
            Ending::Emergency | Ending::Said(Said::Crash, _)
        )
    }
}

impl std::fmt::Display for Report {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "result       {}",
            if self.reached() {
                "REACHED the destination"
            } else {
                "did NOT reach the destination"
            }
        )?;
        writeln!(f, "ending       {}", self.ending)?;
        writeln!(f, "flight time  {:.0} s (vehicle time)", self.flight_time_s)?;
        writeln!(
            f,
            "closest      {:.1} m from the destination",
            self.closest_m
        )?;
        writeln!(f, "min height   {:.2} m above ground", self.min_agl_m)?;
        writeln!(
            f,
            "flown        {:.0} m over ground, {} decisions",
            self.distance_m, self.decisions
        )
    }
}

/// Watch the flight as a ground station: heartbeats out, track and status in, until the goal,
/// a crash, a hold, or the time limit (all in vehicle time, bounded in wall time too).
pub(super) async fn watch(gcs: &UdpLink, mission: &Mission, max_time_s: f64) -> Report {
    let hb = crate::link::messages::gcs_heartbeat();
    let mut r = Report {
        ending: Ending::TimeLimit,
        flight_time_s: 0.0,
        closest_m: f64::INFINITY,
        min_agl_m: f64::INFINITY,
        distance_m: 0.0,
        decisions: 0,
        track: Vec::new(),
        track_time_s: Vec::new(),
        track_agl_m: Vec::new(),
    };
    let dest = mission.destination;
    // The vehicle's local frame in the mission's: on a mission with a site, the SITL the
    // harness starts (without `--origin`) has its EKF origin at the site's anchor, at the
    // terrain's height there; its LOCAL_POSITION_NED is about that origin.
    let frame = mission.site.map_or(FrameMap::Same, |site| FrameMap::Site {
        site,
        origin: Geodetic {
            lat_deg: site.lat_deg,
            lon_deg: site.lon_deg,
            alt_m: mission.terrain.height(0.0, 0.0),
        },
    });
    let mut t_first: Option<f64> = None;
    let mut t_last = 0.0;
    let g = &mission.grid;
    let goal = (Some(mission.goal_cell().0), Some(mission.goal_cell().1));
    let in_goal = |x: f64, y: f64| (g.x.index_of(x), g.y.index_of(y)) == goal;
    let wall_limit = tokio::time::Instant::now() + WALL_LIMIT;
    let mut next_hb = tokio::time::Instant::now();
    // The daemon sends its own messages ahead of forwarded telemetry, so the position report
    // that entered the goal may arrive just after "goal reached": after the ending, keep
    // reading briefly, and keep positions only until the track has entered the goal.
    let mut ended: Option<tokio::time::Instant> = None;
    let mut entered_goal = false;
    // The daemon's lw_phase said flying, then an ending: its STATUSTEXT is waited for until
    // the instant here, then the phase's word stands in (the text was lost).
    let mut flew = false;
    let mut phase_end: Option<(tokio::time::Instant, Said, u8)> = None;
    loop {
        let now = tokio::time::Instant::now();
        if ended.is_some_and(|e| now > e) {
            break;
        }
        if let (None, Some((at, said, code))) = (ended, phase_end) {
            if now > at {
                r.ending = Ending::Said(said, said.lost_text(code));
                ended = Some(now + AFTER_ENDING);
            }
        }
        if now > wall_limit {
            // An ending heard just before keeps its word.
            if ended.is_none() {
                r.ending = Ending::WallClockLimit;
            }
            break;
        }
        if now >= next_hb {
            let _ = gcs.broadcast(&hb).await;
            next_hb = now + Duration::from_millis(500);
        }
        let Ok(Ok(dgram)) = tokio::time::timeout(Duration::from_millis(100), gcs.recv()).await
        else {
            continue;
        };
        for f in dgram.frames {
            let Content::Message(m) = &f.content else {
                continue;
            };
            match m {
                MavMessage::LOCAL_POSITION_NED(p) if f.header.component_id == 1 => {
                    let t = p.time_boot_ms as f64 / 1000.0;
                    let [x, y, z] = frame.to_mission([p.x as f64, p.y as f64, p.z as f64]);
                    if entered_goal || (ended.is_some() && !r.reached()) {
                        continue;
                    }
                    entered_goal = in_goal(x, y);
                    if let Some(last) = r.track.last() {
                        r.distance_m += (x - last[0]).hypot(y - last[1]);
                    }
                    r.track.push([x, y]);
                    r.closest_m = r.closest_m.min((x - dest[0]).hypot(y - dest[1]));
                    let agl = -z - mission.terrain.height(x, y);
                    r.min_agl_m = r.min_agl_m.min(agl);
                    r.track_time_s.push(t);
                    r.track_agl_m.push(agl);
                    t_first.get_or_insert(t);
                    t_last = t;
                }
                // The vehicle reports a crash in every heartbeat (the crash STATUSTEXT is
                // said once, and a ground station that falls behind may miss it).
                MavMessage::HEARTBEAT(h)
                    if f.header.component_id == 1
                        && h.system_status == MavState::MAV_STATE_EMERGENCY
                        && ended.is_none() =>
                {
                    r.ending = Ending::Emergency;
                    ended = Some(tokio::time::Instant::now() + AFTER_ENDING);
                }
                MavMessage::NAMED_VALUE_FLOAT(v)
                    if v.name.to_str().unwrap_or("") == crate::daemon::gcs::DECISION_NAMES[0] =>
                {
                    r.decisions += 1;
                }
                MavMessage::NAMED_VALUE_FLOAT(v)
                    if f.header.component_id == crate::daemon::gcs::COMPONENT_ID
                        && v.name.to_str().unwrap_or("") == crate::daemon::gcs::PHASE_NAME =>
                {
                    flew |= v.value == 2.0;
                    let at_goal = r.track.last().is_some_and(|p| in_goal(p[0], p[1]));
                    if let (true, None, Some(said)) =
                        (flew, phase_end, Said::of_phase(v.value, at_goal))
                    {
                        let wait = tokio::time::Instant::now() + PHASE_TEXT_WAIT;
                        phase_end = Some((wait, said, v.value as u8));
                    }
                }
                MavMessage::STATUSTEXT(s) if ended.is_none() => {
                    let text = s.text.to_str().unwrap_or("");
                    let Some(said) = Said::of(f.header.component_id, text) else {
                        continue;
                    };
                    r.ending = Ending::Said(said, text.to_string());
                    ended = Some(tokio::time::Instant::now() + AFTER_ENDING);
                }
                _ => {}
            }
        }
        if t_first.is_some_and(|t0| t_last - t0 > max_time_s) {
            break;
        }
    }
    r.flight_time_s = t_last - t_first.unwrap_or(t_last);
    r
}

/// How long a watch reads on after the ending, for the position report that entered the goal.
const AFTER_ENDING: Duration = Duration::from_millis(200);

/// How long an ending `lw_phase` waits for its STATUSTEXT (sent just before it) to arrive.
const PHASE_TEXT_WAIT: Duration = Duration::from_millis(1000);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::daemon::gcs::COMPONENT_ID;

    #[test]
    fn the_goal_and_a_crash_end_the_flight_whoever_says_them() {
        for c in [1, COMPONENT_ID] {
            assert_eq!(Said::of(c, "goal reached"), Some(Said::Goal));
            assert_eq!(Said::of(c, "CRASH at x=1.0 y=2.0 z=3.0"), Some(Said::Crash));
            assert_eq!(Said::of(c, "hold: vehicle crashed"), Some(Said::Crash));
        }
        // The daemon relaying the vehicle's emergency heartbeat, ahead of it.
        let relayed = "pilot override: vehicle emergency";
        assert_eq!(Said::of(COMPONENT_ID, relayed), Some(Said::Crash));
        assert_eq!(Said::of(1, relayed), None);
    }

    #[test]
    fn the_daemons_holds_failsafes_takeovers_and_refusals_end_it_and_nobody_elses() {
        for (text, said) in [
            ("hold: ground station abort", Said::Hold),
            ("failsafe: telemetry lost, holding", Said::Failsafe),
            ("pilot override: RC", Said::PilotOverride),
            ("refused: vehicle denied arm", Said::Refused),
        ] {
            assert_eq!(Said::of(COMPONENT_ID, text), Some(said), "{text}");
            assert_eq!(Said::of(1, text), None, "{text}");
        }
        assert_eq!(Said::of(COMPONENT_ID, "decision 3: turn left"), None);
        assert_eq!(Said::of(1, "setpoint timeout: holding"), None);
    }

    #[test]
    fn the_daemons_phase_ends_the_flight_when_its_text_was_lost() {
        assert_eq!(Said::of_phase(3.0, true), Some(Said::Goal));
        assert_eq!(Said::of_phase(3.0, false), Some(Said::Hold));
        assert_eq!(Said::of_phase(4.0, true), Some(Said::Failsafe));
        assert_eq!(Said::of_phase(5.0, false), Some(Said::PilotOverride));
        assert_eq!(Said::of_phase(6.0, false), Some(Said::Refused));
        for flying in [0.0, 1.0, 2.0] {
            assert_eq!(Said::of_phase(flying, true), None);
        }
    }

    #[test]
    fn an_ending_reads_as_its_words() {
        assert_eq!(Ending::TimeLimit.to_string(), "time limit");
        assert_eq!(
            Ending::WallClockLimit.to_string(),
            "wall-clock limit (600 s) reached"
        );
        assert_eq!(Ending::Emergency.to_string(), "vehicle emergency (crashed)");
        let said = Ending::Said(Said::Hold, "hold: ground station abort".into());
        assert_eq!(said.to_string(), "hold: ground station abort");
    }
}
