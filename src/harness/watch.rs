//! What a ground station sees of a harness flight: the track, the decisions and the ending,
//! watched over MAVLink until the flight ends.

use crate::link::dialect::*;
use crate::link::{Content, UdpLink};
use crate::mission::Mission;
use crate::pilot::ending::Ending;
use crate::pilot::frames::{FrameMap, Geodetic};
use crate::pilot::phase::{Phase, Takeover, TERRAIN_HOLD_TEXT};
use crate::terrain::HeightMap;
use std::time::Duration;

/// PURE: what a STATUSTEXT from `component` says of the flight's end, if it ends the watch:
/// `Some(ending)` (the flight's [`Ending`], or `None` for an end that is no ending of a flight).
/// The goal or a crash from anyone; from the daemon (its texts are the guidance's [`Phase`]s)
/// also its holds (the terrain hold its own ending, every other one leaving the area: the
/// flight stopped short of the goal), a pilot's takeover and a refused arm (stopped short too),
/// and its failsafe (no ending: it lost the vehicle's telemetry). Each waits for a resume that
/// nobody here sends.
pub fn said(component: u8, text: &str) -> Option<Option<Ending>> {
    let lower = text.to_lowercase();
    if lower.contains("goal reached") {
        return Some(Some(Ending::Goal));
    }
    if lower.contains("crash") {
        return Some(Some(Ending::Crash));
    }
    if component != crate::daemon::gcs::COMPONENT_ID {
        return None;
    }
    // The daemon's own texts overtake the telemetry it forwards, so its word on the vehicle's
    // emergency can come before the vehicle's CRASH and heartbeat: the same fact as the
    // heartbeat the watcher reads as a crash ([`EMERGENCY_WORDS`]).
    let emergency = Phase::PilotOverride(Takeover::VehicleEmergency);
    if text == emergency.to_string() {
        return Ending::of_phase(&emergency).map(Some);
    }
    if lower.starts_with("hold") {
        return Some(Some(if text.starts_with(TERRAIN_HOLD_TEXT) {
            Ending::TerrainHold
        } else {
            Ending::LeftArea
        }));
    }
    if lower.starts_with("failsafe") {
        return Some(None);
    }
    ["pilot override", "refused:"]
        .iter()
        .any(|p| lower.starts_with(p))
        .then_some(Some(Ending::LeftArea))
}

/// PURE: the end the daemon's `lw_phase` number gives, for when its STATUSTEXT never arrived (a
/// flooded ground-station socket drops datagrams, and the text is said once; `lw_phase` comes
/// every second): as [`said`] counts it, and in words (what the text would have begun with,
/// and where the end came from). A hold with the vehicle's last reported position in the goal
/// cell is the goal (the daemon's own rule); idle, engaging and flying are no end.
pub fn lost(code: f32, in_goal: bool) -> Option<(Option<Ending>, String)> {
    let (ending, word) = match code as u8 {
        3 if in_goal => (Some(Ending::Goal), "goal reached"),
        3 => (Some(Ending::LeftArea), "hold"),
        4 => (None, "failsafe"),
        5 => (Some(Ending::LeftArea), "pilot override"),
        6 => (Some(Ending::LeftArea), "refused"),
        _ => return None,
    };
    let code = code as u8;
    Some((
        ending,
        format!("{word} (lw_phase {code}; its STATUSTEXT was lost)"),
    ))
}

/// The words of a watch that ran to the flight's vehicle-time limit.
pub const TIME_LIMIT_WORDS: &str = "time limit";

/// The words of a watch that saw the vehicle's heartbeat turn to emergency: it crashed (the
/// crash STATUSTEXT is said once, and a ground station that falls behind may miss it).
pub const EMERGENCY_WORDS: &str = "vehicle emergency (crashed)";

/// The words of a watch that gave up at the wall-clock bound ([`WALL_LIMIT`]): the flight
/// barely ran.
pub fn wall_clock_words() -> String {
    format!("wall-clock limit ({} s) reached", WALL_LIMIT.as_secs())
}

/// A watch gives up after this much wall time, whatever the vehicle's clock says.
pub const WALL_LIMIT: Duration = Duration::from_secs(600);

/// What the ground station saw.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// How the flight ended; `None`: it did not fly to an ending (the wall-clock bound passed
    /// first, or the daemon's failsafe: it lost the vehicle's telemetry).
    pub ending: Option<Ending>,
    /// What ended it: the vehicle's or the daemon's own words where one said it.
    pub said: String,
    /// Vehicle time from the launch (the last position reported before the vehicle first
    /// moves) to the end, s: the time on the mast while the daemon checks the vehicle (the
    /// EKF origin, the arming) is not flight.
    pub flight_time_s: f64,
    /// The vehicle time of the launch (see `flight_time_s`), s; the last position's when the
    /// daemon never flew.
    pub launch_time_s: f64,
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
        self.ending == Some(Ending::Goal)
    }

    /// The vehicle crashed.
    pub fn crashed(&self) -> bool {
        self.ending == Some(Ending::Crash)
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
        writeln!(f, "ending       {}", self.said)?;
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
    let mut w = Watcher::new(mission);
    let wall_limit = tokio::time::Instant::now() + WALL_LIMIT;
    let mut next_hb = tokio::time::Instant::now();
    loop {
        let now = tokio::time::Instant::now();
        if w.ended.is_some_and(|e| now > e) {
            break;
        }
        if let (None, Some((at, ending, words))) = (w.ended, &w.phase_end) {
            if now > *at {
                (w.r.ending, w.r.said) = (*ending, words.clone());
                w.ended = Some(now + AFTER_ENDING);
            }
        }
        if now > wall_limit {
            // An ending heard just before keeps its word.
            if w.ended.is_none() {
                (w.r.ending, w.r.said) = (None, wall_clock_words());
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
            w.on_message(f.header.component_id, m);
        }
        if w.t_first.is_some_and(|t0| w.t_last - t0 > max_time_s) {
            break;
        }
    }
    w.finish()
}

/// What a watch has seen so far: the report it fills, and what it needs to know across
/// messages to tell the launch, the goal's entry and the ending.
struct Watcher<'a> {
    mission: &'a Mission,
    /// The vehicle's local frame in the mission's: on a mission with a site, the SITL the
    /// harness starts (without `--origin`) has its EKF origin at the site's anchor, at the
    /// terrain's height there; its LOCAL_POSITION_NED is about that origin.
    frame: FrameMap,
    r: Report,
    t_first: Option<f64>,
    t_launch: Option<f64>,
    launch_candidate: f64,
    t_last: f64,
    /// The daemon sends its own messages ahead of forwarded telemetry, so the position report
    /// that entered the goal may arrive just after "goal reached": after the ending, keep
    /// reading briefly (until this instant), and keep positions only until the track has
    /// entered the goal.
    ended: Option<tokio::time::Instant>,
    entered_goal: bool,
    /// The daemon's lw_phase said flying, then an ending: its STATUSTEXT is waited for until
    /// the instant here, then the phase's word stands in (the text was lost).
    flew: bool,
    phase_end: Option<(tokio::time::Instant, Option<Ending>, String)>,
}

impl<'a> Watcher<'a> {
    fn new(mission: &'a Mission) -> Self {
        let r = Report {
            ending: Some(Ending::TimeLimit),
            said: TIME_LIMIT_WORDS.to_string(),
            flight_time_s: 0.0,
            launch_time_s: 0.0,
            closest_m: f64::INFINITY,
            min_agl_m: f64::INFINITY,
            distance_m: 0.0,
            decisions: 0,
            track: Vec::new(),
            track_time_s: Vec::new(),
            track_agl_m: Vec::new(),
        };
        let frame = mission.site.map_or(FrameMap::Same, |site| FrameMap::Site {
            site,
            origin: Geodetic {
                lat_deg: site.lat_deg,
                lon_deg: site.lon_deg,
                alt_m: mission.terrain.height(0.0, 0.0),
            },
        });
        Watcher {
            mission,
            frame,
            r,
            t_first: None,
            t_launch: None,
            launch_candidate: 0.0,
            t_last: 0.0,
            ended: None,
            entered_goal: false,
            flew: false,
            phase_end: None,
        }
    }

    /// Whether `(x, y)` is in the destination's cell.
    fn in_goal(&self, x: f64, y: f64) -> bool {
        let g = &self.mission.grid;
        let goal = (
            Some(self.mission.goal_cell().0),
            Some(self.mission.goal_cell().1),
        );
        (g.x.index_of(x), g.y.index_of(y)) == goal
    }

    /// One message from `component`: the vehicle's position, its crash, a decision, the
    /// daemon's phase or a STATUSTEXT that ends the flight.
    fn on_message(&mut self, component: u8, m: &MavMessage) {
        match m {
            MavMessage::LOCAL_POSITION_NED(p) if component == 1 => self.on_position(p),
            // The vehicle reports a crash in every heartbeat (the crash STATUSTEXT is
            // said once, and a ground station that falls behind may miss it).
            MavMessage::HEARTBEAT(h)
                if component == 1
                    && h.system_status == MavState::MAV_STATE_EMERGENCY
                    && self.ended.is_none() =>
            {
                (self.r.ending, self.r.said) = (Some(Ending::Crash), EMERGENCY_WORDS.to_string());
                self.ended = Some(tokio::time::Instant::now() + AFTER_ENDING);
            }
            MavMessage::NAMED_VALUE_FLOAT(v)
                if v.name.to_str().unwrap_or("") == crate::daemon::gcs::DECISION_NAMES[0] =>
            {
                self.r.decisions += 1;
            }
            MavMessage::NAMED_VALUE_FLOAT(v)
                if component == crate::daemon::gcs::COMPONENT_ID
                    && v.name.to_str().unwrap_or("") == crate::daemon::gcs::PHASE_NAME =>
            {
                self.flew |= v.value == 2.0;
                let at_goal = self
                    .r
                    .track
                    .last()
                    .is_some_and(|p| self.in_goal(p[0], p[1]));
                if let (true, None, Some((ending, words))) =
                    (self.flew, &self.phase_end, lost(v.value, at_goal))
                {
                    let wait = tokio::time::Instant::now() + PHASE_TEXT_WAIT;
                    self.phase_end = Some((wait, ending, words));
                }
            }
            MavMessage::STATUSTEXT(s) if self.ended.is_none() => {
                let text = s.text.to_str().unwrap_or("");
                let Some(ending) = said(component, text) else {
                    return;
                };
                (self.r.ending, self.r.said) = (ending, text.to_string());
                self.ended = Some(tokio::time::Instant::now() + AFTER_ENDING);
            }
            _ => {}
        }
    }

    /// A position report: the track, its distance, height above ground and closest approach,
    /// and the launch (until the track has entered the goal, or the flight ended elsewhere).
    fn on_position(&mut self, p: &LOCAL_POSITION_NED_DATA) {
        let t = p.time_boot_ms as f64 / 1000.0;
        let [x, y, z] = self.frame.to_mission([p.x as f64, p.y as f64, p.z as f64]);
        if self.entered_goal || (self.ended.is_some() && !self.r.reached()) {
            return;
        }
        self.entered_goal = self.in_goal(x, y);
        let dest = self.mission.destination;
        let r = &mut self.r;
        if let Some(last) = r.track.last() {
            r.distance_m += (x - last[0]).hypot(y - last[1]);
        }
        r.track.push([x, y]);
        r.closest_m = r.closest_m.min((x - dest[0]).hypot(y - dest[1]));
        let agl = -z - self.mission.terrain.height(x, y);
        r.min_agl_m = r.min_agl_m.min(agl);
        r.track_time_s.push(t);
        r.track_agl_m.push(agl);
        self.t_first.get_or_insert(t);
        // The launch: the last report before the vehicle first moves (a vehicle
        // on its mast does not move at all; one with no mast, from its first).
        if self.t_launch.is_none() {
            let first = r.track[0];
            if (x - first[0]).hypot(y - first[1]) > 0.0 {
                self.t_launch = Some(self.launch_candidate);
            }
            self.launch_candidate = t;
        }
        self.t_last = t;
    }

    /// The report, with the flight's time from the launch (the last position's when the
    /// vehicle never moved).
    fn finish(mut self) -> Report {
        self.r.launch_time_s = self.t_launch.unwrap_or(self.t_last);
        self.r.flight_time_s = self.t_last - self.r.launch_time_s;
        self.r
    }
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
        let (goal, crash) = (Some(Some(Ending::Goal)), Some(Some(Ending::Crash)));
        for c in [1, COMPONENT_ID] {
            assert_eq!(said(c, "goal reached"), goal);
            assert_eq!(said(c, "CRASH at x=1.0 y=2.0 z=3.0"), crash);
            assert_eq!(said(c, "hold: vehicle crashed"), crash);
        }
        // The daemon relaying the vehicle's emergency heartbeat, ahead of it.
        let relayed = "pilot override: vehicle emergency";
        assert_eq!(said(COMPONENT_ID, relayed), crash);
        assert_eq!(said(1, relayed), None);
    }

    #[test]
    fn the_daemons_holds_failsafes_takeovers_and_refusals_end_it_and_nobody_elses() {
        let left = Some(Ending::LeftArea);
        for (text, ending) in [
            ("hold: ground station abort", left),
            ("hold: position outside the grid area", left),
            (
                "hold: terrain 0.8 m above ground",
                Some(Ending::TerrainHold),
            ),
            ("failsafe: telemetry lost, holding", None),
            ("pilot override: RC", left),
            ("refused: vehicle denied arm", left),
        ] {
            assert_eq!(said(COMPONENT_ID, text), Some(ending), "{text}");
            assert_eq!(said(1, text), None, "{text}");
        }
        assert_eq!(said(COMPONENT_ID, "decision 3: turn left"), None);
        assert_eq!(said(1, "setpoint timeout: holding"), None);
    }

    #[test]
    fn the_daemons_phase_ends_the_flight_when_its_text_was_lost() {
        let ending = |code, in_goal| lost(code, in_goal).map(|(e, _)| e);
        assert_eq!(ending(3.0, true), Some(Some(Ending::Goal)));
        assert_eq!(ending(3.0, false), Some(Some(Ending::LeftArea)));
        assert_eq!(ending(4.0, true), Some(None));
        assert_eq!(ending(5.0, false), Some(Some(Ending::LeftArea)));
        assert_eq!(ending(6.0, false), Some(Some(Ending::LeftArea)));
        for flying in [0.0, 1.0, 2.0] {
            assert_eq!(lost(flying, true), None);
        }
        assert_eq!(
            lost(3.0, false).unwrap().1,
            "hold (lw_phase 3; its STATUSTEXT was lost)"
        );
        assert_eq!(
            lost(3.0, true).unwrap().1,
            "goal reached (lw_phase 3; its STATUSTEXT was lost)"
        );
    }

    #[test]
    fn an_ending_reads_as_its_words() {
        assert_eq!(TIME_LIMIT_WORDS, "time limit");
        assert_eq!(wall_clock_words(), "wall-clock limit (600 s) reached");
        assert_eq!(EMERGENCY_WORDS, "vehicle emergency (crashed)");
    }
}
