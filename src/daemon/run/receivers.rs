//! The receive side: one task per link, the link's sole receiver.
//!
//! - the flight controller's folds telemetry into a `watch` (latest state wins), passes its
//!   answers to our arm / mode requests on as events ([`acks::verdict`]), its `RC_CHANNELS`
//!   (every one: the stick watch counts them) on a queue of their own, and forwards every
//!   message to the ground stations;
//! - the ground stations' routes each message ([`gcs::route_from`]) to us (an `mpsc`) or on to
//!   the flight controller, and reports other hands on the vehicle ([`gcs::takeover`]).
//!
//! Both forward by MAVLink's routing rules ([`routing`]): each notes the sources its link has
//! shown, and an addressed message goes on only where its addressee has been seen; frames of
//! ids the dialect does not know go on as they came, as broadcasts, and reach nothing else
//! (neither the telemetry nor the control loop's requests).
//!
//! Neither ever waits on the control loop: a full queue drops and counts.

use super::queues::{Drops, Out, Sender};
use crate::daemon::acks;
use crate::daemon::gcs::{self, Grant, Request, Route};
use crate::daemon::origin::FcGeo;
use crate::daemon::param_push::ParamPush;
use crate::daemon::routing::{self, Seen};
use crate::link::dialect::*;
use crate::link::messages::is_autopilot;
use crate::link::telemetry::{self, RcChannels, VehicleState};
use crate::link::{Content, Link, LinkError, MavHeader};
use crate::pilot::phase::{AckVerdict, FcRequest, Takeover};
use std::convert::Infallible;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::sync::{mpsc, watch};
use tokio::task::JoinHandle;

/// Depth of the ground-station request and event queues.
const REQUEST_QUEUE: usize = 64;
/// How recent (companion clock) the vehicle's warning text must be to explain its refusal of
/// our request: ArduPilot and the SITL send it just before the `COMMAND_ACK`.
const REFUSAL_TEXT_AGE: Duration = Duration::from_secs(2);

/// The latest word from the flight controller.
#[derive(Debug, Clone, Default)]
pub(super) struct Telemetry {
    pub state: VehicleState,
    /// When the last state-changing message arrived (companion clock).
    pub last_seen: Option<Instant>,
    /// `(system, component)` of the flight controller, from its heartbeat.
    pub fc: Option<(u8, u8)>,
    /// `LOCAL_POSITION_NED`s that changed the state so far.
    pub positions: u64,
    /// What the flight controller said about its EKF origin and global position.
    pub geo: FcGeo,
}

/// The newest telemetry and when it arrived (companion clock).
pub(super) type Latest = watch::Receiver<(Telemetry, Instant)>;

/// What the link receivers tell the control loop besides telemetry and requests.
pub(super) enum Event {
    /// The flight controller answered one of our requests.
    Ack(FcRequest, AckVerdict),
    /// Someone else put their hands on the vehicle through the ground link.
    Hands(Takeover),
}

/// A receiver task: it ends only when its link fails.
pub(super) type Receiver = JoinHandle<Result<Infallible, LinkError>>;

/// Everything the control loop waits on from the links.
pub(super) struct Inbox {
    /// The flight controller's latest state (the control loop's own view: `changed` marks
    /// what it has taken up).
    pub telemetry: Latest,
    /// Ground-station requests addressed to us, with the sender's header.
    pub requests: mpsc::Receiver<(MavHeader, Request)>,
    /// Acks and takeovers.
    pub events: mpsc::Receiver<Event>,
    /// The flight controller's `RC_CHANNELS` (the sticks it flies), every one, for the stick
    /// watch: a queue of their own, so that a burst of them can never crowd an ack or a
    /// takeover out of `events` (a dropped report only costs the watch one reading).
    pub sticks: mpsc::Receiver<RcChannels>,
    /// The flight controller's receiver task.
    pub fc: Receiver,
    /// The ground stations' receiver task.
    pub gcs: Receiver,
}

/// What the receivers share with the control loop's accounting.
pub(super) struct Counters {
    /// Messages dropped on a full queue (both links, both directions), by kind.
    pub dropped: Arc<Drops>,
    /// `LOCAL_POSITION_NED`s the control loop has taken up (it stores, the receiver reads).
    pub taken: Arc<AtomicU64>,
    /// Positions superseded before the control loop took them up.
    pub superseded: Arc<AtomicU64>,
}

/// Start both receivers. `to_gcs` / `to_fc` carry what each forwards to the other side.
pub(super) fn spawn(
    fc_link: Arc<Link>,
    gcs_link: Arc<Link>,
    to_fc: Sender,
    to_gcs: Sender,
    system_id: u8,
    allow: Vec<Grant>,
    counters: &Counters,
) -> Inbox {
    let (telem_tx, telemetry) = watch::channel((Telemetry::default(), Instant::now()));
    let (req_tx, requests) = mpsc::channel(REQUEST_QUEUE);
    let (event_tx, events) = mpsc::channel(REQUEST_QUEUE);
    let (sticks_tx, sticks) = mpsc::channel(REQUEST_QUEUE);
    let fc_seen = Arc::new(Mutex::new(Seen::default()));
    let gcs_seen = Arc::new(Mutex::new(Seen::default()));
    let fc = tokio::spawn(flight_controller(FcReceiver {
        link: fc_link,
        forward: to_gcs,
        telemetry: telem_tx,
        events: event_tx.clone(),
        sticks: sticks_tx,
        system_id,
        routes: Routes {
            here: fc_seen.clone(),
            there: gcs_seen.clone(),
        },
        dropped: counters.dropped.clone(),
        taken: counters.taken.clone(),
        superseded: counters.superseded.clone(),
    }));
    let gcs = tokio::spawn(ground_stations(GcsReceiver {
        link: gcs_link,
        forward: to_fc,
        requests: req_tx,
        events: event_tx,
        system_id,
        routes: Routes {
            here: gcs_seen,
            there: fc_seen,
        },
        allow,
        dropped: counters.dropped.clone(),
    }));
    Inbox {
        telemetry,
        requests,
        events,
        sticks,
        fc,
        gcs,
    }
}

/// What a receiver knows of where messages go: the sources its own link has shown (it notes
/// them) and those the other link has (the other receiver notes them).
struct Routes {
    here: Arc<Mutex<Seen>>,
    there: Arc<Mutex<Seen>>,
}

impl Routes {
    /// Note the source of a frame from this link.
    fn saw(&self, h: &MavHeader) {
        let (s, c) = (h.system_id as u8, h.component_id);
        let mut seen = lock(&self.here);
        if !seen.component(s, c) {
            seen.saw(s, c);
        }
    }

    /// Whether `m` goes on to the other link ([`routing::passes`]).
    fn onward(&self, m: &MavMessage, own_system: u8) -> bool {
        routing::passes(routing::target_of(m), own_system, &lock(&self.there))
    }
}

/// A routing table, whatever a panic elsewhere left in it (plain bits: keep routing).
fn lock(m: &Mutex<Seen>) -> std::sync::MutexGuard<'_, Seen> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// The flight controller's receiver and what it writes to.
struct FcReceiver {
    link: Arc<Link>,
    /// Every message goes on to the ground stations.
    forward: Sender,
    telemetry: watch::Sender<(Telemetry, Instant)>,
    events: mpsc::Sender<Event>,
    sticks: mpsc::Sender<RcChannels>,
    /// Ours: acks addressed to us are our requests' answers.
    system_id: u8,
    routes: Routes,
    dropped: Arc<Drops>,
    taken: Arc<AtomicU64>,
    superseded: Arc<AtomicU64>,
}

async fn flight_controller(rx: FcReceiver) -> Result<Infallible, LinkError> {
    // The vehicle's latest warning text: the reason of a refusal that follows it.
    let mut warning: Option<(String, Instant)> = None;
    loop {
        let frames = rx.link.recv().await?;
        let arrived = Instant::now();
        for f in frames {
            rx.routes.saw(&f.header);
            let m = match &f.content {
                Content::Message(m) => m,
                // Not understood: its target cannot be read, so it goes on as a broadcast.
                Content::Undecodable { .. } | Content::Unknown { .. } => {
                    rx.forward.send(Out::Raw(f.raw.clone()));
                    continue;
                }
            };
            // Forward first: whatever the control loop publishes about this state then
            // reaches the ground stations after the message itself. What is addressed to us
            // alone (the answers to our own requests) stays here, and what is addressed to a
            // station never seen goes nowhere.
            if !gcs::fc_message_for_us_only(m, rx.system_id) && rx.routes.onward(m, rx.system_id) {
                rx.forward.send(Out::Forward(f.header, m.clone()));
            }
            match m {
                MavMessage::STATUSTEXT(s) if acks::is_warning(s.severity) => {
                    let text = s.text.to_str().unwrap_or("");
                    warning = Some((text.trim_end_matches('\0').into(), arrived));
                }
                MavMessage::RC_CHANNELS(r) => {
                    // Only the flight controller's own report (once its heartbeat is known).
                    let own = rx.telemetry.borrow().0.fc
                        == Some((f.header.system_id as u8, f.header.component_id));
                    if own && rx.sticks.try_send(telemetry::rc_channels(r)).is_err() {
                        Drops::count(&rx.dropped.inbound);
                    }
                }
                MavMessage::COMMAND_ACK(a) => {
                    let recent = warning
                        .as_ref()
                        .filter(|(_, at)| arrived - *at <= REFUSAL_TEXT_AGE)
                        .map(|(w, _)| w.as_str());
                    let us = (rx.system_id, gcs::COMPONENT_ID);
                    if let Some((req, v)) = acks::verdict(a, us, recent) {
                        warning = None;
                        if rx.events.try_send(Event::Ack(req, v)).is_err() {
                            Drops::count(&rx.dropped.inbound);
                        }
                    }
                }
                _ => {}
            }
            // Only the flight controller's heartbeat says armed and mode: a ground station's
            // or a companion's on this link says nothing.
            if matches!(m, MavMessage::HEARTBEAT(h) if !is_autopilot(h)) {
                continue;
            }
            rx.telemetry.send_if_modified(|(t, at)| {
                if let MavMessage::HEARTBEAT(_) = m {
                    t.fc = Some((f.header.system_id as u8, f.header.component_id));
                }
                let changed = t.state.apply(m) | t.geo.apply(m);
                if changed {
                    t.last_seen = Some(arrived);
                    *at = arrived;
                    if let MavMessage::LOCAL_POSITION_NED(_) = m {
                        if rx.taken.load(Ordering::Relaxed) < t.positions {
                            rx.superseded.fetch_add(1, Ordering::Relaxed);
                        }
                        t.positions += 1;
                    }
                }
                changed
            });
        }
    }
}

/// The ground stations' receiver and what it writes to.
struct GcsReceiver {
    link: Arc<Link>,
    /// What is not ours (or both ours and the vehicle's) goes on to the flight controller.
    forward: Sender,
    requests: mpsc::Sender<(MavHeader, Request)>,
    events: mpsc::Sender<Event>,
    system_id: u8,
    routes: Routes,
    /// Who may change things (the config's `gcs_allow`; empty: everyone).
    allow: Vec<Grant>,
    dropped: Arc<Drops>,
}

impl GcsReceiver {
    fn request(&self, header: MavHeader, r: Request) {
        if self.requests.try_send((header, r)).is_err() {
            Drops::count(&self.dropped.inbound);
        }
    }
}

async fn ground_stations(rx: GcsReceiver) -> Result<Infallible, LinkError> {
    let mut push = ParamPush::new(rx.link.core().config().peer_expiry);
    loop {
        let (from, frames) = rx.link.recv_from().await?;
        let now = Instant::now();
        for f in frames {
            rx.routes.saw(&f.header);
            let writer = gcs::may_change(&rx.allow, from, f.header.system_id as u8);
            let m = match &f.content {
                Content::Message(m) => m,
                // Not understood: a broadcast, from a peer that may change things (what it
                // asks of the vehicle is unknown, so a read-only peer's is not passed).
                Content::Unknown { .. } => {
                    if writer {
                        rx.forward.send(Out::Raw(f.raw.clone()));
                    }
                    continue;
                }
                Content::Undecodable {
                    msg_id, payload, ..
                } => {
                    match gcs::raw_command_for_us(*msg_id, payload, rx.system_id) {
                        Some(id) => rx.request(f.header, Request::UnknownCommand(id)),
                        None if writer => rx.forward.send(Out::Raw(f.raw.clone())),
                        None => {}
                    }
                    continue;
                }
            };
            if push.on_message(from, m, rx.system_id, now) {
                rx.request(f.header, Request::ParamList);
            }
            if let Some(t) = gcs::takeover(m, &f.header, rx.system_id) {
                if rx.events.try_send(Event::Hands(t)).is_err() {
                    Drops::count(&rx.dropped.inbound);
                }
            }
            let onward = || rx.routes.onward(m, rx.system_id);
            match gcs::route_from(m, rx.system_id, writer) {
                Route::Ours(r) => rx.request(f.header, r),
                Route::Both(r) => {
                    rx.request(f.header, r);
                    if onward() {
                        rx.forward.send(Out::Forward(f.header, m.clone()));
                    }
                }
                Route::Forward if onward() => rx.forward.send(Out::Forward(f.header, m.clone())),
                Route::Forward | Route::Dropped => {}
            }
        }
    }
}
