//! Flight-controller profiles: how the pilot's setpoints reach a given flight controller. Pure:
//! the daemon, the SITL's flight-controller interface and the evaluation all build on it; only
//! reading a flight controller's parameters over a link is the daemon's
//! ([`crate::daemon::fc_params`]).
//!
//! The guidance ([`crate::pilot::guidance`]) speaks one language: a body setpoint (surge airspeed,
//! yaw rate, local z) on the vehicle's clock, a guided and a hold mode. A profile turns that
//! into what the flight controller accepts, and says which modes are which:
//!
//! | | `leeway` (default) | `ardupilot-blimp` |
//! | --- | --- | --- |
//! | setpoints | `SET_POSITION_TARGET_LOCAL_NED` ([`crate::link::setpoint`]) | `RC_CHANNELS_OVERRIDE` from system `MAV_GCS_SYSID` ([`ardupilot`]): the ground velocity the paper's airship would have in the decisions' wind ([`ardupilot::ground_velocity`], `wind_feed_forward`), height by the companion's loop on the throttle ([`height`]) |
//! | guided / hold | config (`guided_mode` / `hold_mode`) | VELOCITY 2 / LOITER 3 (fixed) |
//! | read first | nothing | the parameters of [`ardupilot::NAMES`] and the mapped channels' calibrations; refuses, naming the parameter, when they make it unusable |
//! | streams asked | 32, 30, 231, 168 | 32, 30, 231, 65 (its `WIND` is always 0 and not asked) |
//! | wind flown on | `WIND_COV`, else `WIND`; a FC that reports neither ([`companion`]): the companion's estimate, designated until it is ready | `WIND_COV` if the FC sends it, else the policy's designated wind (an estimate from the ground velocity would be the command itself) |
//! | leaving a flight | stop streaming | stop streaming and send ONE release frame (our sticks back to the radio) — except when the pilot took over by RC override: then nothing, the pilot's values are in charge |
//! | other hands | a ground station's setpoints or RC override through our ground link | the same, and the stick watch ([`stick_watch`]): `RC_CHANNELS` persistently flying pulses none of our recent frames had (a station on a link we do not hear, or our lapsed overrides) ends the flight as [`Takeover::Sticks`], no release |
//!
//! [`Wire`] is the per-run state of a profile; the daemon's [`crate::daemon::fc_params::prepare`]
//! builds it (reading the flight controller's parameters first where the profile needs them).

pub mod ardupilot;
pub mod companion;
pub mod height;
pub mod pwm;
pub mod stick_watch;

use crate::link::dialect::*;
use crate::link::setpoint::{self, BodySetpoint};
use crate::link::telemetry::{RcChannels, VehicleState};
use crate::link::MavHeader;
use crate::pilot::guidance::Modes;
use crate::pilot::phase::{Phase, Takeover};
use ardupilot::StickMap;

/// Which flight controller the daemon flies (`fc_profile`, `--fc-profile`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FcProfile {
    /// leeway's own contract (`SET_POSITION_TARGET_LOCAL_NED`), as the bundled SITL speaks it.
    #[default]
    Leeway,
    /// ArduPilot Blimp: RC overrides in VELOCITY mode.
    ArdupilotBlimp,
}

impl std::fmt::Display for FcProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FcProfile::Leeway => "leeway",
            FcProfile::ArdupilotBlimp => "ardupilot-blimp",
        })
    }
}

impl std::str::FromStr for FcProfile {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "leeway" => Ok(FcProfile::Leeway),
            "ardupilot-blimp" => Ok(FcProfile::ArdupilotBlimp),
            _ => Err(format!(
                "unknown flight-controller profile {s:?}: expected \"leeway\" or \"ardupilot-blimp\""
            )),
        }
    }
}

serde_by_name!(FcProfile);

impl FcProfile {
    /// The profile's guided and hold modes (`configured`: the config's, which only `leeway`
    /// takes; the config refuses other modes for `ardupilot-blimp`).
    pub fn modes(&self, configured: Modes) -> Modes {
        match self {
            FcProfile::Leeway => configured,
            FcProfile::ArdupilotBlimp => Modes {
                guided: ardupilot::VELOCITY,
                hold: ardupilot::LOITER,
            },
        }
    }

    /// The telemetry streams asked for at the setpoint rate.
    pub fn streams(&self) -> &'static [u32] {
        match self {
            FcProfile::Leeway => &[32, 30, 231, 168],
            // WIND (168) from ArduPilot without an airspeed sensor is always 0: not a
            // measurement. RC_CHANNELS (65) shows whose sticks the FC flies.
            FcProfile::ArdupilotBlimp => &[32, 30, 231, 65],
        }
    }
}

/// Where the wind a decision uses comes from (`lw_wsrc`: the number).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WindSource {
    WindCov = 0,
    Wind = 1,
    Estimate = 2,
    Designated = 3,
}

impl std::fmt::Display for WindSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            WindSource::WindCov => "WIND_COV",
            WindSource::Wind => "WIND",
            WindSource::Estimate => "estimate",
            WindSource::Designated => "designated only",
        })
    }
}

/// A message the profile wants sent.
#[derive(Debug, Clone, PartialEq)]
pub enum Sent {
    /// To the flight controller, under our own header.
    Fc(MavMessage),
    /// To the flight controller, under another system's header (the override system id).
    FcAs(MavHeader, MavMessage),
    /// To the ground stations, under our header.
    Gcs(MavMessage),
}

/// A profile's state for one run of the daemon (one per run: its size does not matter).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Wire {
    Leeway(companion::Companion),
    Ardupilot(Overrides),
}

/// The `ardupilot-blimp` wire: the stick map and what has gone out.
#[derive(Debug, Clone)]
pub struct Overrides {
    pub map: StickMap,
    /// Our component id in the override header.
    component: u8,
    sequence: u8,
    /// Overrides have gone out since the last release.
    live: bool,
    /// The previous setpoint's (vehicle time s, target height up m): the target's rate.
    last_target: Option<(f64, f64)>,
    /// Whether the FC flies the sticks we sent (its `RC_CHANNELS`).
    watch: stick_watch::StickWatch,
    /// Feed the wind the decisions fly on forward onto the sticks
    /// ([`ardupilot::ground_velocity`]; `wind_feed_forward`).
    feed_forward: bool,
    /// The wind the guidance was last shown ([`Wire::state`]): what is fed forward.
    flown_wind: Option<[f64; 2]>,
    /// The ground velocity had to be held within the sticks' share in this flight (said once).
    limited: bool,
}

impl Overrides {
    pub fn new(map: StickMap, component: u8, feed_forward: bool) -> Self {
        Overrides {
            map,
            component,
            sequence: 0,
            live: false,
            last_target: None,
            watch: stick_watch::StickWatch::new(map.channels.map(|(n, _)| n)),
            feed_forward,
            flown_wind: None,
            limited: false,
        }
    }

    /// Back to the start of a flight: nothing of ours is on the sticks.
    fn reset(&mut self) {
        self.live = false;
        self.last_target = None;
        self.limited = false;
        self.watch.reset();
    }

    fn frame(&mut self, fc: (u8, u8), ch: [u16; 18]) -> Sent {
        let header = MavHeader {
            system_id: self.map.override_sysid as u32,
            component_id: self.component,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        Sent::FcAs(header, crate::link::messages::rc_override(fc, ch))
    }
}

/// The STATUSTEXT prefix that says the wind fed forward asked more than the sticks carry.
pub const FF_LIMITED: &str = "leeway: wind feed-forward limited: ";

/// The `NAMED_VALUE_FLOAT` that says which wind the decisions fly on.
pub const WIND_SOURCE_NAME: &str = "lw_wsrc";

/// The STATUSTEXT and `NAMED_VALUE_FLOAT` that say the decisions fly on `src` (vehicle ms).
fn announce(src: WindSource, ms: u32) -> [Sent; 2] {
    [
        Sent::Gcs(crate::link::messages::statustext(
            MavSeverity::MAV_SEVERITY_INFO,
            &format!("leeway: wind source: {src}"),
        )),
        Sent::Gcs(MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: ms,
            value: src as u8 as f32,
            name: WIND_SOURCE_NAME.into(),
        })),
    ]
}

impl Wire {
    /// The wind source the decisions use with this telemetry.
    pub fn wind_source(&self, st: &VehicleState) -> Option<WindSource> {
        match (self, st.wind_from_cov(), st.wind_ne.is_some()) {
            (_, true, _) => Some(WindSource::WindCov),
            (Wire::Leeway(c), false, _) if c.active() && !c.measured(st) => Some(if c.ready() {
                WindSource::Estimate
            } else {
                WindSource::Designated
            }),
            (Wire::Leeway(_), false, true) => Some(WindSource::Wind),
            (Wire::Leeway(_), false, false) => None,
            (Wire::Ardupilot(_), false, _) => Some(WindSource::Designated),
        }
    }

    /// The telemetry as the guidance should see it: for `ardupilot-blimp` without a
    /// `WIND_COV`, the wind is the policy's designated wind at the vehicle (so the decision's
    /// wind correction is zero: the plan is flown as planned), never a `WIND` of zeros; for
    /// `leeway` with a flight controller that reports no wind, the companion's estimate
    /// ([`companion`]).
    pub fn state(
        &mut self,
        st: &VehicleState,
        designated: impl Fn(f64, f64) -> [f64; 2],
    ) -> VehicleState {
        let source = self.wind_source(st);
        let o = match self {
            Wire::Leeway(c) => return c.state(st, designated),
            Wire::Ardupilot(o) => o,
        };
        let mut s = *st;
        if let (Some(WindSource::Designated), Some([x, y, _])) = (source, st.position_ned) {
            s.wind_ne = Some(designated(x, y));
            s.wind_time_s = s.time_s;
        }
        o.flown_wind = s.wind_ne;
        s
    }

    /// The messages that carry setpoint `sp` (vehicle time `ms`) to the flight controller
    /// `fc`, the vehicle in state `st`.
    pub fn setpoint(
        &mut self,
        sp: &BodySetpoint,
        ms: u32,
        st: &VehicleState,
        fc: (u8, u8),
    ) -> Vec<Sent> {
        match self {
            Wire::Leeway(c) => {
                c.hold_surge(Some(sp.surge_mps));
                let msg = setpoint::encode(sp, ms, fc.0, fc.1);
                let mut out = vec![Sent::Fc(MavMessage::SET_POSITION_TARGET_LOCAL_NED(msg))];
                // The companion's estimate has become ready: the source changed.
                if c.newly_ready(st) {
                    out.extend(announce(WindSource::Estimate, ms));
                }
                out
            }
            Wire::Ardupilot(o) => {
                let t = ms as f64 / 1000.0;
                let target_up = -sp.z_ned_m;
                let rate = match o.last_target {
                    Some((t0, h0)) if t - t0 > 1e-3 && t - t0 < 2.0 => (target_up - h0) / (t - t0),
                    _ => 0.0,
                };
                o.last_target = Some((t, target_up));
                let wind = o.flown_wind.filter(|_| o.feed_forward);
                let yaw = st.yaw_rad.unwrap_or(f64::NAN);
                let wanted = ardupilot::ground_velocity(sp.surge_mps, wind, yaw);
                let (ground, limited) = o.map.limit(wanted);
                let ch = o.map.frame(sp, ground, st.position_ned.map(|p| p[2]), rate);
                o.live = true;
                o.watch.sent(ms, &ch);
                let mut out = vec![o.frame(fc, ch)];
                if limited && !o.limited {
                    o.limited = true;
                    let lim = ardupilot::XY_SHARE * o.map.max_vel_xy;
                    let asked = wanted[0].abs().max(wanted[1].abs());
                    tracing::warn!(
                        forward = wanted[0],
                        right = wanted[1],
                        max_vel_xy = o.map.max_vel_xy,
                        "wind feed-forward limited: the ground velocity asked is beyond {} of MAX_VEL_XY",
                        ardupilot::XY_SHARE
                    );
                    // One STATUSTEXT (50 bytes): what was asked against what is flown.
                    let text = format!("{FF_LIMITED}{asked:.2}>{lim:.2} m/s");
                    out.push(Sent::Gcs(crate::link::messages::statustext(
                        MavSeverity::MAV_SEVERITY_WARNING,
                        &text,
                    )));
                }
                out
            }
        }
    }

    /// The phase changed to `p`: what the profile must send. `ardupilot-blimp` leaving a
    /// flight (hold, failsafe, refusal, a takeover) sends exactly one release frame so that
    /// its last sticks do not keep driving the vehicle (they would, in the pilot's MANUAL,
    /// for up to `RC_OVERRIDE_TIME`), except after a pilot's RC override (the pilot's values
    /// are in charge; a release would snap the pilot's channel to the radio). On engaging
    /// it says which wind it flies on.
    pub fn on_phase(&mut self, p: &Phase, st: &VehicleState, fc: (u8, u8)) -> Vec<Sent> {
        let mut out = Vec::new();
        if *p == Phase::Engaging {
            if let Some(src) = self.wind_source(st) {
                let ms = st.time_s.map_or(0, |t| (t * 1000.0).round() as u32);
                out.extend(announce(src, ms));
            }
        }
        let streaming = matches!(p, Phase::Engaging | Phase::Flying);
        if let Wire::Leeway(c) = self {
            if !streaming {
                c.hold_surge(None);
            }
        }
        if matches!(
            p,
            Phase::PilotOverride(Takeover::RcOverride(..) | Takeover::Sticks { .. })
        ) {
            self.forget();
        } else if !streaming {
            out.extend(self.release(fc));
        }
        out
    }

    /// The flight controller's `RC_CHANNELS`: a takeover when, while our overrides are
    /// live, it persistently flies sticks that are not ours ([`stick_watch`]).
    pub fn on_rc_channels(&mut self, rc: &RcChannels) -> Option<Takeover> {
        match self {
            Wire::Ardupilot(o) => o.watch.on_rc_channels(rc),
            Wire::Leeway(_) => None,
        }
    }

    /// Hand our sticks back to the radio: one release frame if overrides have gone out
    /// since the last one, else nothing.
    pub fn release(&mut self, fc: (u8, u8)) -> Vec<Sent> {
        match self {
            Wire::Ardupilot(o) if o.live => {
                o.reset();
                let ch = o.map.release();
                vec![o.frame(fc, ch)]
            }
            _ => Vec::new(),
        }
    }

    /// Our overrides are no longer ours to release (the pilot's override replaced them).
    fn forget(&mut self) {
        if let Wire::Ardupilot(o) = self {
            o.reset();
        }
    }
}

/// What the mission asks of a flight controller (for the `ardupilot-blimp` checks); `wind_ff`:
/// the designated wind per cell when it is fed forward onto the sticks (its largest speed
/// must fit beside the surge), else empty.
pub fn demands(
    mission: &crate::mission::Mission,
    setpoint_hz: f64,
    system_id: u8,
    wind_ff: &[[f64; 2]],
) -> ardupilot::Demands {
    use crate::terrain::{gradient, HeightMap};
    let g = &mission.grid;
    let terrain: &dyn HeightMap = &mission.terrain;
    let mut steepest: f64 = 0.0;
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            for (x, y) in [
                (g.x.centre(ix), g.y.centre(iy)),
                (g.x.cell_lo(ix), g.y.cell_lo(iy)),
            ] {
                let [gx, gy] = gradient(terrain, x, y);
                steepest = steepest.max(gx.hypot(gy));
            }
        }
    }
    let v = mission.vehicle.v_x0;
    ardupilot::Demands {
        surge_mps: v,
        wind_ff_mps: wind_ff.iter().map(|w| w[0].hypot(w[1])).fold(0.0, f64::max),
        yaw_rate_rad_s: g.rate.lo.abs().max(g.rate.hi.abs()).to_radians(),
        climb_mps: steepest * v,
        setpoint_hz,
        system_id,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pilot::phase::HoldReason;

    fn ardupilot() -> Wire {
        let p = ardupilot::tests::sitl_params();
        let map = ardupilot::check(&p, &ardupilot::tests::INTEROP).unwrap();
        Wire::Ardupilot(Overrides::new(map, 191, true))
    }

    fn state() -> VehicleState {
        let mut s = VehicleState::default();
        s.apply(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: 50_000,
            x: 1.0,
            y: 2.0,
            z: -2.0,
            ..Default::default()
        }));
        s
    }

    const SP: BodySetpoint = BodySetpoint {
        surge_mps: 0.15,
        yaw_rate_rad_s: 0.0,
        z_ned_m: -2.0,
    };

    fn overrides(sent: &[Sent]) -> Vec<(u32, [u16; 4])> {
        sent.iter()
            .filter_map(|s| match s {
                Sent::FcAs(h, MavMessage::RC_CHANNELS_OVERRIDE(r)) => Some((
                    h.system_id,
                    [r.chan1_raw, r.chan2_raw, r.chan3_raw, r.chan4_raw],
                )),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn setpoints_go_out_as_overrides_from_the_gcs_sysid() {
        let mut w = ardupilot();
        let sent = w.setpoint(&SP, 50_000, &state(), (1, 1));
        assert_eq!(overrides(&sent), vec![(255, [1500, 1880, 1500, 1500])]);
        let Sent::FcAs(h, MavMessage::RC_CHANNELS_OVERRIDE(r)) = &sent[0] else {
            panic!()
        };
        assert_eq!(
            (h.component_id, r.target_system, r.target_component),
            (191, 1, 1)
        );
        assert_eq!(
            (r.chan5_raw, r.chan8_raw, r.chan9_raw),
            (u16::MAX, u16::MAX, 0)
        );
        let mut l = Wire::Leeway(Default::default());
        let sent = l.setpoint(&SP, 50_000, &state(), (1, 1));
        assert!(matches!(
            &sent[..],
            [Sent::Fc(MavMessage::SET_POSITION_TARGET_LOCAL_NED(_))]
        ));
    }

    #[test]
    fn the_wind_shown_to_the_decisions_is_fed_forward_and_a_limit_is_said_once() {
        let mut st = state();
        st.apply(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: 50_000,
            yaw: std::f32::consts::FRAC_PI_2,
            ..Default::default()
        }));
        let texts = |sent: &[Sent]| {
            sent.iter()
                .filter(|s| matches!(s, Sent::Gcs(MavMessage::STATUSTEXT(_))))
                .count()
        };
        // Heading east in 0.05 m/s towards north (no WIND_COV: the designated wind): the
        // airship would drift left at 0.05 m/s, a quarter of MAX_VEL_XY 0.2 on the roll
        // stick (1480 − 0.25 × 480 = 1360); forward the surge alone (1880).
        let mut w = ardupilot();
        let seen = w.state(&st, |_, _| [0.05, 0.0]);
        assert_eq!(seen.wind_ne, Some([0.05, 0.0]));
        let sent = w.setpoint(&SP, 50_000, &st, (1, 1));
        assert_eq!(overrides(&sent), vec![(255, [1360, 1880, 1500, 1500])]);
        assert_eq!(texts(&sent), 0);
        // Switched off: the plain mapping in the same wind.
        let Wire::Ardupilot(o) = ardupilot() else {
            unreachable!()
        };
        let mut plain = Wire::Ardupilot(Overrides::new(o.map, 191, false));
        plain.state(&st, |_, _| [0.05, 0.0]);
        let sent = plain.setpoint(&SP, 50_000, &st, (1, 1));
        assert_eq!(overrides(&sent), vec![(255, [1500, 1880, 1500, 1500])]);
        // A tailwind beyond what the sticks can carry: held to 0.9 × 0.2 forward (1952 µs),
        // said once per flight.
        w.state(&st, |_, _| [0.0, 0.3]);
        let sent = w.setpoint(&SP, 50_100, &st, (1, 1));
        assert_eq!(overrides(&sent), vec![(255, [1500, 1952, 1500, 1500])]);
        assert_eq!(texts(&sent), 1);
        let said = sent.iter().find_map(|s| match s {
            Sent::Gcs(MavMessage::STATUSTEXT(t)) => Some(t.text.to_str().unwrap().to_string()),
            _ => None,
        });
        // 0.45 m/s asked forward, 0.18 flown (0.9 × MAX_VEL_XY 0.2), within one STATUSTEXT.
        assert_eq!(
            said.as_deref(),
            Some("leeway: wind feed-forward limited: 0.45>0.18 m/s")
        );
        assert_eq!(texts(&w.setpoint(&SP, 50_200, &st, (1, 1))), 0);
        w.release((1, 1));
        assert_eq!(texts(&w.setpoint(&SP, 60_000, &st, (1, 1))), 1);
    }

    #[test]
    fn leaving_a_flight_releases_once_except_after_a_pilot_override() {
        let st = state();
        for (p, releases) in [
            (Phase::PilotOverride(Takeover::ModeChanged(1)), 1),
            (Phase::PilotOverride(Takeover::Disarmed), 1),
            (Phase::Hold(HoldReason::GoalReached), 1),
            (Phase::Failsafe, 1),
            (Phase::PilotOverride(Takeover::RcOverride(255, 190)), 0),
            (
                Phase::PilotOverride(Takeover::Sticks {
                    channel: 2,
                    pulse_us: 1700,
                }),
                0,
            ),
        ] {
            let mut w = ardupilot();
            assert!(overrides(&w.on_phase(&Phase::Engaging, &st, (1, 1))).is_empty());
            w.setpoint(&SP, 50_000, &st, (1, 1));
            let sent = w.on_phase(&p, &st, (1, 1));
            let o = overrides(&sent);
            assert_eq!(o.len(), releases, "{p}");
            if releases == 1 {
                assert_eq!(o[0], (255, [0, 0, 0, 0]), "{p}");
            }
            // Exactly one: nothing more on a later phase change or a stop.
            assert!(
                overrides(&w.on_phase(&Phase::Idle, &st, (1, 1))).is_empty(),
                "{p}"
            );
            assert!(w.release((1, 1)).is_empty(), "{p}");
        }
        // Nothing to release when no override went out.
        let mut w = ardupilot();
        assert!(w.on_phase(&Phase::Failsafe, &st, (1, 1)).is_empty());
        let mut l = Wire::Leeway(Default::default());
        assert!(l.on_phase(&Phase::Failsafe, &st, (1, 1)).is_empty());
    }

    /// An `RC_CHANNELS` at `ms` with channels 1-4 `first4`, the rest "no data".
    fn rc(ms: u32, first4: [u16; 4]) -> RcChannels {
        let mut pulses = [u16::MAX; 18];
        pulses[..4].copy_from_slice(&first4);
        RcChannels {
            time_ms: ms,
            pulses,
        }
    }

    #[test]
    fn the_stick_watch_reads_what_the_wire_sent_and_forgets_it_on_leaving() {
        let st = state();
        let mut w = ardupilot();
        // Not live yet: the radio's pulses are nobody's business.
        for k in 0..10 {
            assert_eq!(w.on_rc_channels(&rc(49_000 + 100 * k, [1500; 4])), None);
        }
        let mut ours = Vec::new();
        for k in 0..30u32 {
            let ms = 50_000 + 100 * k;
            ours.extend(overrides(&w.setpoint(&SP, ms, &st, (1, 1))));
            // The FC flies our frame of 0.2 s before.
            let (_, ch) = ours[k.saturating_sub(2) as usize];
            assert_eq!(w.on_rc_channels(&rc(ms + 50, ch)), None, "{k}");
        }
        // Another station's pitch 1700 from then on: declared on the third report.
        let found: Vec<_> = (0..5u32)
            .map(|k| w.on_rc_channels(&rc(53_050 + 100 * k, [1500, 1700, 1500, 1500])))
            .collect();
        let t = Takeover::Sticks {
            channel: 2,
            pulse_us: 1700,
        };
        assert_eq!(found[..3], [None, None, Some(t)]);
        // The flight ends on it without a release; nothing is judged after it.
        let p = Phase::PilotOverride(t);
        assert!(overrides(&w.on_phase(&p, &st, (1, 1))).is_empty());
        for k in 0..10 {
            assert_eq!(w.on_rc_channels(&rc(54_000 + 100 * k, [1500; 4])), None);
        }
        // Our own hold releases and stops the watch: LOITER's radio sticks are no takeover.
        let mut w = ardupilot();
        w.setpoint(&SP, 50_000, &st, (1, 1));
        let sent = w.on_phase(&Phase::Hold(HoldReason::Abort), &st, (1, 1));
        assert_eq!(overrides(&sent).len(), 1);
        for k in 0..50 {
            assert_eq!(w.on_rc_channels(&rc(53_000 + 100 * k, [1500; 4])), None);
        }
        let mut l = Wire::Leeway(Default::default());
        l.setpoint(&SP, 50_000, &st, (1, 1));
        for k in 0..50 {
            assert_eq!(l.on_rc_channels(&rc(53_000 + 100 * k, [1500; 4])), None);
        }
    }

    #[test]
    fn the_blimp_flies_on_the_designated_wind_and_says_so() {
        let mut st = state();
        st.apply(&MavMessage::WIND(WIND_DATA {
            direction: -180.0,
            speed: 0.0,
            speed_z: 0.0,
        }));
        let mut w = ardupilot();
        assert_eq!(w.wind_source(&st), Some(WindSource::Designated));
        let seen = w.state(&st, |x, y| [x * 0.1, y * 0.1]);
        assert_eq!(seen.wind_ne, Some([0.1, 0.2]), "not WIND's zeros");
        let mut l = Wire::Leeway(Default::default());
        assert_eq!(l.state(&st, |_, _| [9.0, 9.0]).wind_ne, st.wind_ne);
        assert_eq!(l.wind_source(&st), Some(WindSource::Wind));
        let mut w = ardupilot();
        let sent = w.on_phase(&Phase::Engaging, &st, (1, 1));
        let texts: Vec<_> = sent
            .iter()
            .filter_map(|s| match s {
                Sent::Gcs(MavMessage::STATUSTEXT(t)) => Some(t.text.to_str().unwrap().to_string()),
                Sent::Gcs(MavMessage::NAMED_VALUE_FLOAT(n)) => Some(format!("{}", n.value)),
                _ => None,
            })
            .collect();
        assert_eq!(
            texts,
            vec![
                "leeway: wind source: designated only".to_string(),
                "3".into()
            ]
        );
        st.apply(&MavMessage::WIND_COV(WIND_COV_DATA {
            wind_x: 0.3,
            wind_y: 0.0,
            ..Default::default()
        }));
        assert_eq!(w.wind_source(&st), Some(WindSource::WindCov));
        assert_eq!(
            w.state(&st, |_, _| [9.0, 9.0]).wind_ne,
            Some([0.3f32 as f64, 0.0])
        );
    }

    #[test]
    fn profiles_parse_and_fix_their_modes() {
        assert_eq!("ardupilot-blimp".parse(), Ok(FcProfile::ArdupilotBlimp));
        assert_eq!("leeway".parse(), Ok(FcProfile::Leeway));
        assert!("px4"
            .parse::<FcProfile>()
            .unwrap_err()
            .contains("ardupilot-blimp"));
        let any = Modes { guided: 4, hold: 5 };
        assert_eq!(FcProfile::Leeway.modes(any), any);
        assert_eq!(
            FcProfile::ArdupilotBlimp.modes(any),
            Modes { guided: 2, hold: 3 }
        );
        assert!(!FcProfile::ArdupilotBlimp.streams().contains(&168));
    }

    #[test]
    fn demands_follow_the_mission() {
        let m = crate::mission::load(std::path::Path::new("mission/paper-hills.toml")).unwrap();
        let d = demands(&m, 10.0, 1, &[]);
        assert_eq!((d.surge_mps, d.wind_ff_mps), (1.0, 0.0));
        // The wind fed forward: its strongest cell.
        let ff = demands(&m, 10.0, 1, &[[0.3, 0.4], [0.0, 0.0], [-0.1, 0.0]]);
        assert!((ff.wind_ff_mps - 0.5).abs() < 1e-12);
        assert!((d.yaw_rate_rad_s - 3f64.to_radians()).abs() < 1e-12);
        // Hill B's flank is the steepest ground: far above the 3 % plane.
        assert!(d.climb_mps > 0.5 && d.climb_mps < 10.0, "{}", d.climb_mps);
    }
}
