//! PURE: the clearance guard, judged at every tick of a flight. When the hull's centre is
//! lower above the ground than `min_agl` (now, or predicted along the look-ahead track) it
//! gives up ground speed along the track (the surge that holds position against the
//! measured wind) and climbs with full authority (a height target far above); it resumes
//! the plan once the clearance is back near the cruise height; and when the clearance falls
//! below the hard floor anyway, the flight holds before contact. It never arms, never
//! changes a mode (the hold is commanded by the guidance, as its other holds are) and never
//! stands between a pilot and the vehicle: a takeover is judged before it.

use super::settings::GuardSettings;

/// The height target while climbing, m above the vehicle's height now: far enough that any
/// height loop saturates (the SITL's asks `height_kp` 0.2 m/s per metre up to 0.5 m/s, the
/// `ardupilot-blimp` loop 0.3 m/s per metre up to 0.8 `MAX_VEL_Z`), so the flight controller
/// climbs at its limit.
pub const CLIMB_TARGET_ABOVE_M: f64 = 10.0;
/// The plan resumes once the clearance is back above `cruise_agl` less this, m (and at least
/// [`RESUME_ABOVE_MIN_M`] above `min_agl`): the gap to the trigger keeps the guard from
/// switching on and off.
pub const RESUME_BELOW_CRUISE_M: f64 = 1.0;
/// The least gap between the guard's trigger (`min_agl`) and its resume level, m.
pub const RESUME_ABOVE_MIN_M: f64 = 1.0;

/// Whether the guard has the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GuardState {
    /// The plan flies.
    #[default]
    Clear,
    /// The guard slows the vehicle and climbs.
    Climbing,
}

/// The clearances the guard judges, m above the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// The hull's centre above the ground under it now.
    pub now_m: f64,
    /// The lowest clearance along the look-ahead track at the measured ground velocity,
    /// climbing at `climb_mps` ([`super::terrain_lookahead::Track::lowest_clearance`]): below
    /// `min_agl`, the plan's own climb is not enough.
    pub ahead_m: f64,
    /// The same along the track the plan would fly (its surge along the heading plus the
    /// wind): what a resume would meet. Judged apart from `ahead_m` because the guard's own
    /// slowing shortens that track, which would otherwise hand back at once and take over
    /// again a moment later.
    pub plan_ahead_m: f64,
}

/// What changed at this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// Nothing: the state stands.
    None,
    /// The guard took over: slow down and climb.
    Climb,
    /// Clear again: the plan flies on.
    Resume,
    /// Below the hard floor: hold, `agl_m` above the ground.
    Hold { agl_m: f64 },
}

/// The clearance at which a climb hands back to the plan, m.
pub fn resume_agl(s: &GuardSettings, cruise_agl_m: f64) -> f64 {
    (cruise_agl_m - RESUME_BELOW_CRUISE_M).max(s.min_agl_m + RESUME_ABOVE_MIN_M)
}

/// One judgement: the state after this tick and what changed. A clearance that is not a
/// number is taken as none at all (hold): a vehicle whose height cannot be judged is not
/// flown on over terrain. The hard floor holds only once it is `floor_live`, i.e. once the
/// vehicle has been at `min_agl` or above in this flight: a flight that starts lower (a
/// launch from the ground) is climbed out, not held on the ground.
pub fn judge(
    state: GuardState,
    c: Clearance,
    s: &GuardSettings,
    cruise_agl_m: f64,
    floor_live: bool,
) -> (GuardState, Event) {
    let now = if c.now_m.is_nan() {
        f64::NEG_INFINITY
    } else {
        c.now_m
    };
    let ahead = if c.ahead_m.is_nan() { now } else { c.ahead_m };
    let plan_ahead = if c.plan_ahead_m.is_nan() {
        now
    } else {
        c.plan_ahead_m
    };
    if now < s.hard_floor_m && floor_live {
        return (state, Event::Hold { agl_m: now });
    }
    match state {
        GuardState::Clear if now < s.min_agl_m || ahead < s.min_agl_m => {
            (GuardState::Climbing, Event::Climb)
        }
        GuardState::Climbing => {
            let back = resume_agl(s, cruise_agl_m);
            if now >= back && plan_ahead >= back {
                (GuardState::Clear, Event::Resume)
            } else {
                (GuardState::Climbing, Event::None)
            }
        }
        GuardState::Clear => (GuardState::Clear, Event::None),
    }
}

/// The surge (air-relative, along the heading) that holds the vehicle's position against
/// the measured wind: the wind's component against the heading, never below 0 (the guard
/// does not fly backwards) and never above the plan's `v_x0` (nor faster than the plan).
/// `wind_ne` is the air's velocity (towards), north and east; `yaw_rad` from north.
pub fn holding_surge(wind_ne: [f64; 2], yaw_rad: f64, v_x0: f64) -> f64 {
    let against = -(wind_ne[0] * yaw_rad.cos() + wind_ne[1] * yaw_rad.sin());
    if against.is_finite() {
        against.clamp(0.0, v_x0.max(0.0))
    } else {
        0.0
    }
}

/// A height for a text, short enough for one `STATUSTEXT` whatever it is.
fn short(m: f64) -> String {
    if m.is_finite() {
        format!("{:.1}", m.clamp(-999.0, 9999.0))
    } else {
        "no".to_string()
    }
}

/// What the operator reads when the guard takes over (fits a 50-byte `STATUSTEXT`).
pub fn climb_text(c: Clearance, s: &GuardSettings) -> String {
    if c.now_m < s.min_agl_m {
        format!("terrain guard: {} m above ground, climbing", short(c.now_m))
    } else {
        format!("terrain guard: {} m ahead, climbing", short(c.ahead_m))
    }
}

/// What the operator reads when the plan resumes.
pub fn resume_text(c: Clearance) -> String {
    format!("terrain guard: {} m above ground, resumed", short(c.now_m))
}

/// The hold's clearance in whole centimetres (as the hold reason carries it).
pub fn centimetres(agl_m: f64) -> i32 {
    if agl_m.is_finite() {
        (agl_m * 100.0).round().clamp(-99_900.0, 999_900.0) as i32
    } else {
        -99_900
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s() -> GuardSettings {
        GuardSettings::default()
    }

    /// The plan's track ahead as the vehicle's own (hovering: both are where it is).
    fn c(now_m: f64, ahead_m: f64) -> Clearance {
        Clearance {
            now_m,
            ahead_m,
            plan_ahead_m: ahead_m,
        }
    }

    #[test]
    fn the_defaults_sit_above_contact() {
        let s = s();
        assert_eq!((s.hard_floor_m, s.min_agl_m, s.climb_mps), (2.0, 3.0, None));
        assert!(s.hard_floor_m > super::super::settings::CONTACT_AGL_M);
        assert!(s.enabled);
        // The vehicle's climb unless one is set.
        let v = |cruise_agl, climb_mps| crate::mission::Vehicle {
            cruise_agl,
            climb_mps,
            ..crate::mission::Vehicle::PAPER
        };
        assert_eq!(s.climb_mps(&v(5.0, 0.25)), 0.25);
        let set = GuardSettings {
            climb_mps: Some(0.5),
            ..s
        };
        assert_eq!(set.climb_mps(&v(5.0, 0.25)), 0.5);
        assert_eq!(set.lookahead_s(&v(5.0, 0.25)), 10.0);
        // At 5 m cruise, a 20 s horizon (5 m of climb at 0.25 m/s); bounded both ways.
        assert_eq!(s.lookahead_s(&v(5.0, 0.25)), 20.0);
        assert_eq!(s.lookahead_s(&v(10.0, 0.25)), 40.0);
        assert_eq!(s.lookahead_s(&v(0.5, 0.25)), 5.0);
        assert_eq!(s.lookahead_s(&v(100.0, 0.25)), 120.0);
        let fixed = GuardSettings {
            lookahead_s: Some(7.0),
            ..s
        };
        assert_eq!(fixed.lookahead_s(&v(5.0, 0.25)), 7.0);
    }

    #[test]
    fn low_now_or_low_ahead_climbs_and_the_hard_floor_holds() {
        let s = s();
        use GuardState::*;
        assert_eq!(
            judge(Clear, c(5.0, 4.0), &s, 5.0, true),
            (Clear, Event::None)
        );
        assert_eq!(
            judge(Clear, c(2.9, 4.0), &s, 5.0, true),
            (Climbing, Event::Climb)
        );
        assert_eq!(
            judge(Clear, c(5.0, 2.5), &s, 5.0, true),
            (Climbing, Event::Climb)
        );
        // A prediction below the hard floor climbs; only the clearance now holds.
        assert_eq!(
            judge(Clear, c(5.0, -3.0), &s, 5.0, true),
            (Climbing, Event::Climb)
        );
        assert_eq!(
            judge(Climbing, c(1.9, 4.0), &s, 5.0, true),
            (Climbing, Event::Hold { agl_m: 1.9 })
        );
        assert_eq!(
            judge(Clear, c(1.5, 4.0), &s, 5.0, true).1,
            Event::Hold { agl_m: 1.5 }
        );
        assert!(matches!(
            judge(Clear, c(f64::NAN, 4.0), &s, 5.0, true).1,
            Event::Hold { .. }
        ));
        // Before the vehicle has been up at min_agl (a launch), low ground climbs, never holds.
        assert_eq!(
            judge(Clear, c(1.0, 1.0), &s, 5.0, false),
            (Climbing, Event::Climb)
        );
        assert_eq!(
            judge(Climbing, c(1.2, 1.2), &s, 5.0, false),
            (Climbing, Event::None)
        );
    }

    #[test]
    fn it_resumes_near_cruise_only_with_hysteresis() {
        let s = s();
        use GuardState::*;
        // At 5 m cruise the plan resumes at 4 m, now and ahead.
        assert_eq!(resume_agl(&s, 5.0), 4.0);
        assert_eq!(
            judge(Climbing, c(3.5, 5.0), &s, 5.0, true),
            (Climbing, Event::None)
        );
        assert_eq!(
            judge(Climbing, c(4.5, 3.5), &s, 5.0, true),
            (Climbing, Event::None)
        );
        assert_eq!(
            judge(Climbing, c(4.0, 4.0), &s, 5.0, true),
            (Clear, Event::Resume)
        );
        // Hovering, the track ahead is short and clear; the plan's is not: it climbs on.
        let hovering = Clearance {
            now_m: 4.5,
            ahead_m: 4.5,
            plan_ahead_m: 3.2,
        };
        assert_eq!(
            judge(Climbing, hovering, &s, 5.0, true),
            (Climbing, Event::None)
        );
        // A low cruise height still keeps a metre between trigger and resume.
        assert_eq!(resume_agl(&s, 3.0), 4.0);
        // Hovering at the trigger level does not chatter: once in, it stays in.
        let mut st = Clear;
        let mut events = Vec::new();
        for k in 0..100 {
            let now = 3.0 + 0.05 * ((k as f64) * 0.7).sin();
            let (next, e) = judge(st, c(now, now), &s, 5.0, true);
            st = next;
            if e != Event::None {
                events.push(e);
            }
        }
        assert_eq!(events, vec![Event::Climb]);
    }

    #[test]
    fn the_holding_surge_meets_the_headwind_and_no_more() {
        let north = 0.0_f64;
        // A 0.6 m/s wind towards the south, heading north: 0.6 m/s holds.
        assert!((holding_surge([-0.6, 0.0], north, 1.0) - 0.6).abs() < 1e-12);
        // Stronger than the plan's airspeed: the plan's, no more.
        assert_eq!(holding_surge([-1.6, 0.0], north, 1.0), 1.0);
        // A tailwind: zero, never backwards.
        assert_eq!(holding_surge([0.6, 0.0], north, 1.0), 0.0);
        // Heading east into a wind towards the west.
        let east = 90f64.to_radians();
        assert!((holding_surge([0.0, -0.3], east, 1.0) - 0.3).abs() < 1e-12);
        assert_eq!(holding_surge([f64::NAN, 0.0], north, 1.0), 0.0);
    }

    #[test]
    fn the_texts_fit_a_statustext() {
        let s = s();
        assert_eq!(
            climb_text(c(2.1, 1.0), &s),
            "terrain guard: 2.1 m above ground, climbing"
        );
        assert_eq!(
            climb_text(c(4.0, 2.6), &s),
            "terrain guard: 2.6 m ahead, climbing"
        );
        assert_eq!(
            resume_text(c(4.2, 4.4)),
            "terrain guard: 4.2 m above ground, resumed"
        );
        for v in [f64::NAN, -1e300, 1e300, -0.04] {
            assert!(climb_text(c(v, v), &s).len() <= 50);
            assert!(climb_text(c(9.0, v), &s).len() <= 50);
            assert!(resume_text(c(v, v)).len() <= 50);
        }
        assert_eq!(centimetres(1.6049), 160);
        assert_eq!(centimetres(f64::NAN), -99_900);
    }
}
