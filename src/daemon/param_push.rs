//! PURE: when the daemon sends its parameters to a ground station that did not ask it for
//! them: once per new station, when the station starts loading the vehicle's parameters.
//!
//! Why: QGroundControl loads an ArduPilot vehicle's parameters by MAVFTP from the autopilot
//! (`@PARAM/param.pck` from `MAV_COMP_ID_AUTOPILOT1`) and sends no `PARAM_REQUEST_LIST` when
//! that succeeds (`ParameterManager::refreshAllParameters` and `_ftpDownloadComplete`,
//! `src/FactSystem/ParameterManager.cc`), so nothing would ever ask component 191; it takes a
//! `PARAM_VALUE` of a component it has not seen as that component's first (its count opens
//! the component's list, `_handleParamValue`). MAVProxy keeps parameters per source component
//! (`MAVProxy/modules/mavproxy_param.py`, `mavlink_packet`: a `ParamState` per
//! `(system, component)`), so pushed values make `set target_component 191` then `param set
//! LW_…` work at once. Why not at the station's first datagram: a station creates its vehicle
//! (and the parameter manager that keeps values) on the vehicle's heartbeat, which the daemon
//! only starts sending it then; a station that asks the vehicle for its parameters has one.
//!
//! So: a station's `PARAM_REQUEST_LIST` or MAVFTP request to another component of our system
//! (the autopilot; MAVFTP to component 0 too) makes the daemon send its `PARAM_VALUE`s too,
//! once; a list asked of us or of everyone is answered as it comes and counts as the once. A
//! station silent for the link's peer expiry is a new station again.

use crate::link::dialect::MavMessage;
use std::collections::HashMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant};

/// Who the stations are (an address, or none on a serial link) and whether each had our
/// parameters since it was last new.
#[derive(Debug)]
pub struct ParamPush {
    expiry: Duration,
    /// Last heard, and whether pushed to since.
    peers: HashMap<Option<SocketAddr>, (Instant, bool)>,
}

/// Whether `msg` starts a load of parameters from our system `system_id`: `None` if not,
/// `Some(true)` when it asks another component (ours go out with it), `Some(false)` when it
/// asks us or everyone, which the daemon answers as it comes (a `PARAM_REQUEST_LIST` to
/// component 0 or 191, MAVFTP to 191).
pub fn loads_parameters(msg: &MavMessage, system_id: u8) -> Option<bool> {
    use super::gcs::COMPONENT_ID;
    let (sys, comp, broadcast_answered) = match msg {
        MavMessage::PARAM_REQUEST_LIST(p) => (p.target_system, p.target_component, true),
        MavMessage::FILE_TRANSFER_PROTOCOL(f) => (f.target_system, f.target_component, false),
        _ => return None,
    };
    if sys != system_id && sys != 0 {
        return None;
    }
    Some(!(comp == COMPONENT_ID || (comp == 0 && broadcast_answered)))
}

impl ParamPush {
    /// Stations silent for `expiry` are forgotten (new again when they return).
    pub fn new(expiry: Duration) -> Self {
        ParamPush {
            expiry,
            peers: HashMap::new(),
        }
    }

    /// A message from `from` at `now`: whether the daemon should push its parameters now.
    pub fn on_message(
        &mut self,
        from: Option<SocketAddr>,
        msg: &MavMessage,
        system_id: u8,
        now: Instant,
    ) -> bool {
        let expiry = self.expiry;
        self.peers
            .retain(|_, (seen, _)| now.saturating_duration_since(*seen) < expiry);
        let entry = self.peers.entry(from).or_insert((now, false));
        entry.0 = now;
        if entry.1 {
            return false;
        }
        match loads_parameters(msg, system_id) {
            None => false,
            Some(push) => {
                entry.1 = true;
                push
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::dialect::*;

    fn list(component: u8) -> MavMessage {
        MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: component,
        })
    }

    #[test]
    fn a_new_station_loading_the_vehicles_parameters_gets_ours_once() {
        let mut p = ParamPush::new(Duration::from_secs(10));
        let t0 = Instant::now();
        let a = Some("127.0.0.1:14550".parse().unwrap());
        let hb = crate::link::messages::gcs_heartbeat();
        assert!(!p.on_message(a, &hb, 1, t0), "a heartbeat loads nothing");
        let ftp = MavMessage::FILE_TRANSFER_PROTOCOL(FILE_TRANSFER_PROTOCOL_DATA {
            target_network: 0,
            target_system: 1,
            target_component: 1,
            payload: [0; 251],
        });
        assert!(p.on_message(a, &ftp, 1, t0), "QGroundControl's MAVFTP load");
        assert!(!p.on_message(a, &list(1), 1, t0), "once");
        let b = Some("127.0.0.1:14551".parse().unwrap());
        assert!(!p.on_message(b, &list(1), 2, t0), "another system's");
        assert!(
            !p.on_message(b, &list(0), 1, t0),
            "to everyone: answered as it comes"
        );
        assert!(!p.on_message(b, &list(1), 1, t0), "and so had ours");
        let c = Some("127.0.0.1:14552".parse().unwrap());
        assert!(p.on_message(c, &list(1), 1, t0), "another station");
        // Silent past the expiry: a new station again (and forgotten meanwhile).
        let later = t0 + Duration::from_secs(11);
        assert!(!p.on_message(None, &hb, 1, later));
        assert_eq!(p.peers.len(), 1, "the silent ones are forgotten");
        assert!(p.on_message(a, &list(1), 1, later));
    }
}
