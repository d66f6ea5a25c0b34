//! PURE: the stick watch of the `ardupilot-blimp` profile: does the flight controller fly OUR
//! sticks?
//!
//! ArduPilot takes RC overrides from every sender with the system id `MAV_GCS_SYSID`, per
//! channel, last writer wins. A pilot's ground station (or a second companion) with its own
//! link to the FC, which the daemon never hears, therefore shares the sticks with us: its
//! frames replace ours until our next one. What the daemon does see is the FC's
//! `RC_CHANNELS` (stream 65): the pulses it flies, overrides included. This watch remembers
//! the mapped channels of our recent override frames and reads every `RC_CHANNELS` while
//! our overrides are live; pulses that are none of ours, persistently, are someone else's
//! hands: [`Takeover::Sticks`], handled like an RC override through our ground link (the
//! flight ends, no release frame: a release would cancel the pilot's override too).
//!
//! What it must not mistake for hands:
//! - latency and lost frames: the FC flies the newest of our frames that has REACHED it,
//!   which may be any frame since the last one it was seen flying (frames only supersede
//!   each other), so every frame from that one on is a candidate, however late the link
//!   (no time window to outrun) — [`REORDER_SLACK`] frames before it too, for an uplink
//!   that reorders;
//! - rounding: a pulse within [`TOLERANCE_US`] of ours is ours;
//! - channels we do not fly (the mode switch) and channels reported as 0 or `UINT16_MAX`
//!   ("no data" in `RC_CHANNELS`) are not compared;
//! - the start: until the FC has been seen flying one of our frames, readings within
//!   [`GRACE_MS`] of vehicle time after our first frame show the radio, not yet us;
//! - not live (before our first frame, after a release, in a hold): nothing is judged.
//!
//! Persistence: a takeover is declared after [`FOREIGN_READINGS`] foreign readings, the first
//! and the last at least [`FOREIGN_SPAN_MS`] apart, all within [`FOREIGN_WINDOW_MS`] (the
//! `RC_CHANNELS` stamps, vehicle time). Readings of our sticks in between do not reset the
//! count: a pilot's station at a lower rate than ours is overwritten by our next frame, so
//! its pulses show only now and then, interleaved with ours. A station streaming at the
//! usual 10 Hz or more is declared within the span plus one `RC_CHANNELS` period (at
//! 10 Hz: the third foreign reading, 0.2-0.3 s after the first); one repeating slower is
//! declared once three of its pulses have been seen within 3 s (a station that sends one
//! frame every few seconds may never be); one isolated odd reading never is.
//!
//! Our overrides lapsing (the uplink lost for longer than `RC_OVERRIDE_TIME` while the
//! downlink still works) shows the same way: the FC flies the radio's pulses, not ours.
//! That also ends the flight, as a takeover naming the radio's pulse: the daemon's commands
//! no longer reach the vehicle, and whoever flies it now (the radio, the FC's failsafe)
//! is in charge. While the FC still flies our last frame that arrived, that frame is a
//! candidate and nothing is declared.

use crate::pilot::phase::Takeover;
use crate::pilot::vehicle::RcChannels;
use std::collections::VecDeque;

/// A reported pulse within this many µs of ours is ours (the FC reports what it took, but a
/// radio's or a bridge's rounding must not be a takeover; a pilot within 5 µs of our stick
/// flies as we do).
pub const TOLERANCE_US: u16 = 5;
/// Frames older than the last one seen flown that may still show (an uplink that reorders).
pub const REORDER_SLACK: u64 = 3;
/// The frames remembered at most (25 s at 10 Hz): the watch stays small whatever happens.
pub const MAX_FRAMES: usize = 256;
/// Vehicle time after our first frame during which, until one of our frames is seen flown,
/// the FC may still show the radio's pulses (the round trip, on a slow radio link).
pub const GRACE_MS: u32 = 2000;
/// Foreign readings that make a takeover.
pub const FOREIGN_READINGS: usize = 3;
/// The first and the last of them at least this far apart (vehicle time): one burst of
/// duplicated or bunched reports is one moment, not persistence.
pub const FOREIGN_SPAN_MS: u32 = 200;
/// All of them within this much vehicle time.
pub const FOREIGN_WINDOW_MS: u32 = 3000;

/// One of our override frames: its number, its vehicle time, the mapped channels' pulses.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    index: u64,
    ms: u32,
    pulses: [u16; 4],
}

/// What one `RC_CHANNELS` says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reading {
    /// Our overrides are not live: nothing to judge.
    NotLive,
    /// No mapped channel carries a value.
    NoData,
    /// Too early to tell (the FC may not have our first frame yet).
    Early,
    /// The FC flies one of our frames.
    Ours,
    /// None of our frames: `channel` flies `pulse_us`.
    Foreign { channel: u8, pulse_us: u16 },
}

/// The watch (see the module doc). One per run, inside the profile's wire.
#[derive(Debug, Clone)]
pub struct StickWatch {
    /// The mapped channels (1-8), roll, pitch, throttle, yaw.
    channels: [u8; 4],
    /// Our frames still candidates, oldest first.
    frames: VecDeque<Frame>,
    next_index: u64,
    /// Vehicle time of our first frame since the last release (None: not live).
    live_since_ms: Option<u32>,
    /// The oldest frame the last reading of our sticks could have shown.
    seen: Option<u64>,
    /// Recent foreign readings: (vehicle ms, channel, pulse), oldest first.
    foreign: VecDeque<(u32, u8, u16)>,
    /// The newest reading's stamp (a clock that goes back restarts the evidence).
    last_ms: Option<u32>,
}

/// Whether a reported pulse carries a value (`RC_CHANNELS`: 0 and `UINT16_MAX` are none).
fn has_value(pulse: u16) -> bool {
    pulse != 0 && pulse != u16::MAX
}

fn near(a: u16, b: u16) -> bool {
    a.abs_diff(b) <= TOLERANCE_US
}

impl StickWatch {
    /// A watch over the mapped channels `channels` (1-8: roll, pitch, throttle, yaw).
    pub fn new(channels: [u8; 4]) -> Self {
        StickWatch {
            channels: channels.map(|n| n.clamp(1, 18)),
            frames: VecDeque::new(),
            next_index: 0,
            live_since_ms: None,
            seen: None,
            foreign: VecDeque::new(),
            last_ms: None,
        }
    }

    /// Whether our overrides are live (a frame since the last release).
    pub fn live(&self) -> bool {
        self.live_since_ms.is_some()
    }

    /// An override frame `ch` (channels 1-18) went out at vehicle time `ms`.
    pub fn sent(&mut self, ms: u32, ch: &[u16; 18]) {
        let pulses = self.channels.map(|n| ch[n as usize - 1]);
        self.live_since_ms.get_or_insert(ms);
        self.frames.push_back(Frame {
            index: self.next_index,
            ms,
            pulses,
        });
        self.next_index += 1;
        while self.frames.len() > MAX_FRAMES {
            self.frames.pop_front();
        }
    }

    /// Our sticks went back to the radio (or are no longer ours): nothing is live, all is
    /// forgotten.
    pub fn reset(&mut self) {
        *self = StickWatch::new(self.channels);
    }

    /// Read one `RC_CHANNELS`: the takeover when the foreign readings have become
    /// persistent (see the module doc).
    pub fn on_rc_channels(&mut self, rc: &RcChannels) -> Option<Takeover> {
        let reading = self.classify(rc);
        let Reading::Foreign { channel, pulse_us } = reading else {
            return None;
        };
        let t = rc.time_ms;
        if self.foreign.back().is_some_and(|f| f.0 == t) {
            // The same report again: no new evidence.
            return None;
        }
        self.foreign.push_back((t, channel, pulse_us));
        while self
            .foreign
            .front()
            .is_some_and(|f| t.saturating_sub(f.0) > FOREIGN_WINDOW_MS)
        {
            self.foreign.pop_front();
        }
        let first = self.foreign.front().map_or(t, |f| f.0);
        (self.foreign.len() >= FOREIGN_READINGS && t.saturating_sub(first) >= FOREIGN_SPAN_MS)
            .then_some(Takeover::Sticks { channel, pulse_us })
    }

    /// What one `RC_CHANNELS` says about our sticks (and what the watch learns from it).
    pub fn classify(&mut self, rc: &RcChannels) -> Reading {
        let Some(since) = self.live_since_ms else {
            return Reading::NotLive;
        };
        // A clock that went back (a restart, reordered reports): the evidence restarts.
        if self.last_ms.is_some_and(|l| rc.time_ms < l) {
            self.foreign.clear();
        }
        self.last_ms = Some(rc.time_ms);
        let got = self.channels.map(|n| rc.pulses[n as usize - 1]);
        if !got.iter().any(|&p| has_value(p)) {
            return Reading::NoData;
        }
        let matches = |f: &Frame| {
            got.iter()
                .zip(f.pulses)
                .all(|(&g, ours)| !has_value(g) || near(g, ours))
        };
        if let Some(f) = self.frames.iter().find(|f| matches(f)) {
            let oldest = f.index;
            let seen = self.seen.map_or(oldest, |s| s.max(oldest));
            self.seen = Some(seen);
            let keep = seen.saturating_sub(REORDER_SLACK);
            while self.frames.front().is_some_and(|f| f.index < keep) {
                self.frames.pop_front();
            }
            return Reading::Ours;
        }
        if self.seen.is_none() && (rc.time_ms as i64) - (since as i64) < GRACE_MS as i64 {
            return Reading::Early;
        }
        let (channel, pulse_us) = self.culprit(&got);
        Reading::Foreign { channel, pulse_us }
    }

    /// The channel to name for pulses `got` that match no frame: the first whose pulse is
    /// none of ours on that channel, else (a mix of ours) the first that differs from our
    /// newest frame.
    fn culprit(&self, got: &[u16; 4]) -> (u8, u16) {
        let valid = |i: &usize| has_value(got[*i]);
        let alien = (0..4)
            .filter(valid)
            .find(|&i| !self.frames.iter().any(|f| near(got[i], f.pulses[i])));
        let newest = self.frames.back();
        let differs = (0..4)
            .filter(valid)
            .find(|&i| newest.is_some_and(|f| !near(got[i], f.pulses[i])));
        let i = alien.or(differs).unwrap_or(0);
        (self.channels[i], got[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SITL's map: roll 1, pitch 2, throttle 3, yaw 4.
    const MAP: [u8; 4] = [1, 2, 3, 4];
    const LEAVE: u16 = u16::MAX;

    fn frame(pitch: u16, throttle: u16, yaw: u16) -> [u16; 18] {
        let mut ch = [0u16; 18];
        ch[..8].fill(LEAVE);
        ch[..4].copy_from_slice(&[1500, pitch, throttle, yaw]);
        ch
    }

    fn rc(ms: u32, first4: [u16; 4]) -> RcChannels {
        let mut pulses = [u16::MAX; 18];
        pulses[..8].fill(1500);
        pulses[..4].copy_from_slice(&first4);
        RcChannels {
            time_ms: ms,
            pulses,
        }
    }

    /// Our frame number `k` (10 Hz from 10 s): the throttle moves by 7 µs every frame (as
    /// the height loop's does), round every 5 s.
    fn ours(k: u32) -> (u32, [u16; 18]) {
        (
            10_000 + 100 * k,
            frame(1920, 1540 + 7 * (k % 50) as u16, 1583),
        )
    }

    /// Our frame `k`'s pulses with channel `i` (0-3) replaced by a station's `pulse`.
    fn with(k: u32, i: usize, pulse: u16) -> [u16; 4] {
        let mut p = pulses_of(&ours(k).1);
        p[i] = pulse;
        p
    }

    fn sticks(channel: u8, pulse_us: u16) -> Takeover {
        Takeover::Sticks { channel, pulse_us }
    }

    fn pulses_of(ch: &[u16; 18]) -> [u16; 4] {
        [ch[0], ch[1], ch[2], ch[3]]
    }

    /// A watch that has sent frames 0..n and seen frame `seen_k` flown.
    fn flying(n: u32, seen_k: u32) -> StickWatch {
        let mut w = StickWatch::new(MAP);
        for k in 0..n {
            let (ms, ch) = ours(k);
            w.sent(ms, &ch);
        }
        let (ms, ch) = ours(seen_k);
        assert_eq!(w.classify(&rc(ms + 50, pulses_of(&ch))), Reading::Ours);
        w
    }

    #[test]
    fn any_frame_since_the_last_one_flown_is_ours_however_late() {
        // 30 frames out; the FC was seen flying frame 5. A link 2.4 s late shows frame 6
        // stamped 3 s after it; lost frames mean the FC still shows frame 6 much later.
        let mut w = flying(30, 5);
        let (_, f6) = ours(6);
        for late_ms in [13_000, 14_000, 20_000] {
            assert_eq!(w.on_rc_channels(&rc(late_ms, pulses_of(&f6))), None);
            assert_eq!(w.classify(&rc(late_ms, pulses_of(&f6))), Reading::Ours);
        }
        // Frames far behind the one flown are no longer ours (the FC has superseded them)
        // beyond the reorder slack.
        let mut w = flying(30, 20);
        let (_, f18) = ours(18);
        assert_eq!(w.classify(&rc(12_100, pulses_of(&f18))), Reading::Ours);
        let (_, f10) = ours(10);
        assert!(matches!(
            w.classify(&rc(12_200, pulses_of(&f10))),
            Reading::Foreign { channel: 3, .. }
        ));
    }

    #[test]
    fn rounding_unmapped_channels_and_no_data_are_not_foreign() {
        let mut w = flying(10, 9);
        let (ms, f9) = ours(9);
        let mut p = pulses_of(&f9);
        p[1] += TOLERANCE_US;
        p[3] -= TOLERANCE_US;
        assert_eq!(w.classify(&rc(ms + 100, p)), Reading::Ours);
        // The mode switch and channels 9-18 move: not ours to judge.
        let mut r = rc(ms + 200, pulses_of(&f9));
        r.pulses[4] = 1900;
        r.pulses[12] = 1234;
        assert_eq!(w.classify(&r), Reading::Ours);
        // No data on a mapped channel: the others are judged; none at all: nothing.
        let mut q = pulses_of(&f9);
        q[1] = 0;
        q[2] = u16::MAX;
        assert_eq!(w.classify(&rc(ms + 300, q)), Reading::Ours);
        assert_eq!(
            w.classify(&rc(ms + 400, [0, 0, u16::MAX, 0])),
            Reading::NoData
        );
        let mut q = pulses_of(&f9);
        q[0] = 0;
        q[1] = 1700;
        assert_eq!(
            w.classify(&rc(ms + 500, q)),
            Reading::Foreign {
                channel: 2,
                pulse_us: 1700
            }
        );
        // One more microsecond than the tolerance is not ours.
        let mut p = pulses_of(&f9);
        p[3] += TOLERANCE_US + 1;
        assert_eq!(
            w.classify(&rc(ms + 600, p)),
            Reading::Foreign {
                channel: 4,
                pulse_us: 1583 + TOLERANCE_US + 1
            }
        );
    }

    #[test]
    fn the_radio_before_our_first_frame_arrives_is_not_a_takeover() {
        let mut w = StickWatch::new(MAP);
        let radio = [1500, 1500, 1500, 1500];
        assert_eq!(w.on_rc_channels(&rc(9_900, radio)), None);
        assert_eq!(w.classify(&rc(9_950, radio)), Reading::NotLive);
        // Frames go out from 10 s; the radio shows for 1.9 s (a slow link's round trip).
        for k in 0..19 {
            let (ms, ch) = ours(k);
            w.sent(ms, &ch);
            assert_eq!(w.on_rc_channels(&rc(ms + 50, radio)), None, "{k}");
        }
        let (ms, ch) = ours(19);
        w.sent(ms, &ch);
        let (_, f3) = ours(3);
        assert_eq!(w.on_rc_channels(&rc(ms + 50, pulses_of(&f3))), None);
        assert_eq!(w.classify(&rc(ms + 60, pulses_of(&f3))), Reading::Ours);
    }

    #[test]
    fn a_fc_that_never_flies_our_frames_is_declared_after_the_grace() {
        let mut w = StickWatch::new(MAP);
        let radio = [1500, 1500, 1500, 1500];
        let mut declared = None;
        for k in 0..40 {
            let (ms, ch) = ours(k);
            w.sent(ms, &ch);
            if let Some(t) = w.on_rc_channels(&rc(ms + 50, radio)) {
                declared = Some((ms + 50, t));
                break;
            }
        }
        let (at, t) = declared.expect("declared");
        // Grace 2 s from 10 s, then three readings spanning 0.2 s.
        assert_eq!(at, 10_000 + GRACE_MS + 50 + FOREIGN_SPAN_MS);
        assert_eq!(t, sticks(2, 1500));
    }

    /// Fly `n` frames at 10 Hz with RC_CHANNELS at 10 Hz echoing each frame `lag` frames
    /// late, except those `foreign(k)` replaces; the frame number of the declaration.
    fn fly(n: u32, lag: u32, foreign: impl Fn(u32) -> Option<[u16; 4]>) -> Option<(u32, Takeover)> {
        let mut w = StickWatch::new(MAP);
        for k in 0..n {
            let (ms, ch) = ours(k);
            w.sent(ms, &ch);
            let shown = foreign(k).unwrap_or_else(|| pulses_of(&ours(k.saturating_sub(lag)).1));
            if let Some(t) = w.on_rc_channels(&rc(ms + 50, shown)) {
                return Some((k, t));
            }
        }
        None
    }

    #[test]
    fn latency_jitter_and_lost_frames_never_alarm() {
        for lag in [0, 1, 5, 15, 40] {
            assert_eq!(fly(300, lag, |_| None), None, "lag {lag}");
        }
        // Jitter: the echo lags 0-7 frames, varying (never behind the one seen before).
        let mut w = StickWatch::new(MAP);
        let mut shown = 0u32;
        for k in 0..300u32 {
            let (ms, ch) = ours(k);
            w.sent(ms, &ch);
            shown = shown.max(k.saturating_sub((k * 7919) % 8));
            let (_, f) = ours(shown);
            assert_eq!(w.on_rc_channels(&rc(ms + 50, pulses_of(&f))), None, "{k}");
        }
        // Lost frames: every third frame never arrives, the FC holds the one before.
        let lost = |k: u32| {
            let held = if k % 3 == 2 { k - 1 } else { k };
            Some(pulses_of(&ours(held).1))
        };
        assert_eq!(fly(300, 0, lost), None);
        // Reports bunched or duplicated (the same stamp twice) are no burst of evidence.
        let mut w = flying(40, 39);
        let odd = [1500, 1700, 1550, 1583];
        for _ in 0..5 {
            assert_eq!(w.on_rc_channels(&rc(20_000, odd)), None);
        }
        // Two odd readings in 3 s, however far apart, are not persistence.
        assert_eq!(w.on_rc_channels(&rc(21_000, odd)), None);
        assert_eq!(w.on_rc_channels(&rc(24_500, odd)), None);
        assert_eq!(w.on_rc_channels(&rc(28_000, odd)), None);
    }

    #[test]
    fn a_station_on_another_link_is_declared_within_the_bound() {
        // From frame 100 a station streams pitch 1700 at least as fast as we do: the FC
        // shows it in every report. Declared at the third, 0.2 s after the first.
        let station = |k: u32| (k >= 100).then(|| with(k - 2, 1, 1700));
        let (k, t) = fly(300, 2, station).expect("declared");
        assert_eq!(k, 102);
        assert_eq!(t, sticks(2, 1700));
        assert_eq!(t.to_string(), "channel 2 flies 1700 us, not ours");
        // A slower station (its pulse shows in one report in three, ours in between) is
        // declared at its third showing, 0.6 s after the first.
        let slow = |k: u32| (k >= 100 && k % 3 == 1).then(|| with(k - 1, 3, 1400));
        let (k, t) = fly(300, 1, slow).expect("declared");
        assert_eq!(k, 106);
        assert_eq!(t, sticks(4, 1400));
    }

    #[test]
    fn our_lapsed_overrides_show_the_radio_and_end_the_flight() {
        // The uplink is lost after frame 49: the FC holds frame 49 for RC_OVERRIDE_TIME
        // (3 s) while our frames go on into the void, then flies the radio's centred sticks.
        let held = pulses_of(&ours(49).1);
        let (k, t) = fly(200, 0, |k| match k {
            0..=49 => None,
            50..=79 => Some(held),
            _ => Some([1500; 4]),
        })
        .expect("declared");
        assert_eq!(k, 82);
        assert_eq!(t, sticks(2, 1500));
    }

    #[test]
    fn nothing_is_judged_after_a_release_or_in_a_hold() {
        let mut w = flying(20, 19);
        w.reset();
        assert!(!w.live());
        // The hold: LOITER flies the radio's (centred) sticks; nothing is judged for as
        // long as it lasts.
        for k in 0..100 {
            let r = rc(30_000 + 100 * k, [1500; 4]);
            assert_eq!(w.on_rc_channels(&r), None);
            assert_eq!(w.classify(&r), Reading::NotLive);
        }
        // A new flight starts afresh: its own grace.
        let (_, ch) = ours(0);
        w.sent(40_000, &ch);
        assert!(w.live());
        assert_eq!(w.classify(&rc(40_050, [1500; 4])), Reading::Early);
    }

    #[test]
    fn a_clock_that_goes_back_restarts_the_evidence_and_memory_is_bounded() {
        let mut w = flying(40, 39);
        let odd = [1500, 1700, 1550, 1583];
        assert_eq!(w.on_rc_channels(&rc(20_000, odd)), None);
        assert_eq!(w.on_rc_channels(&rc(20_100, odd)), None);
        // A restart: the two are forgotten.
        assert_eq!(w.on_rc_channels(&rc(1_000, odd)), None);
        assert_eq!(w.on_rc_channels(&rc(1_100, odd)), None);
        assert!(w.on_rc_channels(&rc(1_200, odd)).is_some());
        // Constant sticks for hours: the remembered frames stay bounded.
        let mut w = StickWatch::new(MAP);
        for k in 0..10_000u32 {
            w.sent(k * 100, &frame(1920, 1540, 1500));
            let _ = w.classify(&rc(k * 100 + 50, [1500, 1920, 1540, 1500]));
        }
        assert!(w.frames.len() <= MAX_FRAMES);
    }
}
