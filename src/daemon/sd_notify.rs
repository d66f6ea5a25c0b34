//! systemd's service notifications (`sd_notify(3)`), written as the datagram itself: one
//! `KEY=VALUE` line per datagram to the unix socket named by `$NOTIFY_SOCKET` (a path, or
//! `@name` in the abstract namespace). `READY=1` tells a `Type=notify` unit that the daemon's
//! links are open; `WATCHDOG=1`, sent from the control loop's 1 Hz tick, tells a unit with
//! `WatchdogSec=` that the loop still turns: a daemon whose loop hangs without dying stops
//! sending it and systemd kills and restarts it (the restarted daemon then waits for a start
//! command, [`super::flight_state`]).
//!
//! Without `$NOTIFY_SOCKET` (a terminal, a test, another init) nothing is sent. The socket is
//! non-blocking: a send that fails (a receiver whose queue is full, a socket gone) is said once
//! in the log and never holds up or stops the flight.

use std::os::unix::net::UnixDatagram;
use std::path::PathBuf;
use std::time::Duration;

/// Where the notifications go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// A socket file.
    Path(PathBuf),
    /// A name in Linux's abstract namespace (`@name` in `$NOTIFY_SOCKET`).
    Abstract(Vec<u8>),
}

/// PURE: the target named by a `$NOTIFY_SOCKET` value (`None` for an empty one).
pub fn target(value: &str) -> Option<Target> {
    if value.is_empty() {
        None
    } else if let Some(name) = value.strip_prefix('@') {
        Some(Target::Abstract(name.as_bytes().to_vec()))
    } else {
        Some(Target::Path(PathBuf::from(value)))
    }
}

/// PURE: how often to send `WATCHDOG=1` for a `$WATCHDOG_USEC` value: half the interval
/// (sd_watchdog_enabled(3) recommends it), `None` when the watchdog is off or the value is not
/// a number. `$WATCHDOG_PID`, when set, must be our own pid.
pub fn watchdog_every(usec: Option<&str>, pid: Option<&str>, own_pid: u32) -> Option<Duration> {
    if let Some(p) = pid {
        if p.trim().parse::<u32>().ok() != Some(own_pid) {
            return None;
        }
    }
    let us: u64 = usec?.trim().parse().ok().filter(|&u| u > 0)?;
    Some(Duration::from_micros(us / 2))
}

/// The sending side; does nothing without a target.
#[derive(Debug)]
pub struct Notifier {
    to: Option<(UnixDatagram, Target)>,
    /// Send `WATCHDOG=1` this often (`None`: the unit has no watchdog).
    pub watchdog_every: Option<Duration>,
    failed: bool,
}

impl Notifier {
    /// From the environment systemd gives the service.
    pub fn from_env() -> Notifier {
        let to = std::env::var("NOTIFY_SOCKET")
            .ok()
            .as_deref()
            .and_then(target)
            .and_then(|t| match unbound() {
                Ok(s) => Some((s, t)),
                Err(e) => {
                    tracing::warn!("sd_notify: cannot make a socket: {e}");
                    None
                }
            });
        let watchdog_every = watchdog_every(
            std::env::var("WATCHDOG_USEC").ok().as_deref(),
            std::env::var("WATCHDOG_PID").ok().as_deref(),
            std::process::id(),
        );
        Notifier {
            to,
            watchdog_every,
            failed: false,
        }
    }

    /// Whether anything is sent at all.
    pub fn active(&self) -> bool {
        self.to.is_some()
    }

    /// Send `state` (e.g. `"READY=1"`); a failure is logged once.
    pub fn notify(&mut self, state: &str) {
        let Some((sock, to)) = &self.to else { return };
        let sent = match to {
            Target::Path(p) => sock.send_to(state.as_bytes(), p).map(|_| ()),
            Target::Abstract(name) => send_abstract(sock, name, state.as_bytes()),
        };
        if let Err(e) = sent {
            if !self.failed {
                tracing::warn!("sd_notify {state}: {e} (said once)");
                self.failed = true;
            }
        }
    }

    /// The watchdog's keep-alive, when the unit has a watchdog.
    pub fn alive(&mut self) {
        if self.watchdog_every.is_some() {
            self.notify("WATCHDOG=1");
        }
    }
}

/// The sending socket, non-blocking: a receiver that does not read (its queue full) must
/// never hold up the control loop that sends; the send fails instead, said once.
fn unbound() -> std::io::Result<UnixDatagram> {
    let s = UnixDatagram::unbound()?;
    s.set_nonblocking(true)?;
    Ok(s)
}

#[cfg(target_os = "linux")]
fn send_abstract(sock: &UnixDatagram, name: &[u8], bytes: &[u8]) -> std::io::Result<()> {
    use std::os::linux::net::SocketAddrExt;
    let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
    sock.send_to_addr(bytes, &addr).map(|_| ())
}

#[cfg(not(target_os = "linux"))]
fn send_abstract(_: &UnixDatagram, _: &[u8], _: &[u8]) -> std::io::Result<()> {
    Err(std::io::Error::other(
        "abstract sockets exist on Linux only",
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_socket_and_the_watchdog_period_come_from_the_environment_values() {
        assert_eq!(target(""), None);
        assert_eq!(
            target("/run/systemd/notify"),
            Some(Target::Path("/run/systemd/notify".into()))
        );
        assert_eq!(target("@sd"), Some(Target::Abstract(b"sd".to_vec())));
        assert_eq!(
            watchdog_every(Some("10000000"), None, 5),
            Some(Duration::from_secs(5))
        );
        assert_eq!(
            watchdog_every(Some("10000000"), Some("5"), 5),
            Some(Duration::from_secs(5))
        );
        // Another process's watchdog, none, or nonsense: no keep-alives.
        assert_eq!(watchdog_every(Some("10000000"), Some("6"), 5), None);
        assert_eq!(watchdog_every(None, None, 5), None);
        assert_eq!(watchdog_every(Some("0"), None, 5), None);
        assert_eq!(watchdog_every(Some("soon"), None, 5), None);
    }

    #[test]
    fn notifications_arrive_as_datagrams_on_the_socket() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("notify");
        let rx = UnixDatagram::bind(&path).unwrap();
        rx.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        let mut n = Notifier {
            to: Some((unbound().unwrap(), Target::Path(path))),
            watchdog_every: Some(Duration::from_secs(1)),
            failed: false,
        };
        n.notify("READY=1");
        n.alive();
        let mut buf = [0u8; 64];
        let k = rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"READY=1");
        let k = rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..k], b"WATCHDOG=1");
        // A receiver that stops reading: its queue fills, and sending neither blocks nor
        // panics (a blocking send here once hung the daemon's control loop).
        for _ in 0..1000 {
            n.notify("WATCHDOG=1");
        }
        assert!(n.failed);
        // A socket gone: said once, no panic.
        n.failed = false;
        drop(rx);
        n.notify("WATCHDOG=1");
        assert!(n.failed);
    }
}
