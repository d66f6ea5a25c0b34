//! The MAVLink layer: addresses, transports, frames, signing and the message builders. Both
//! the SITL and the daemon talk through it, and the rest of leeway names messages through
//! its re-exported [`dialect`] (a few places also use the `mavlink` crate's own helpers: its
//! fixed-size text type for parameter and device names, and the raw frames of the fuzzing
//! bodies).
//!
//! - [`address`]: `udpin:` / `udpout:` / `tcpin:` / `tcpout:` / `serial:` strings → [`Address`].
//! - [`frame`]: PURE: datagram bytes → frames (v1 and v2, several per datagram, checksums,
//!   signatures) and messages → MAVLink 2 frames.
//! - [`signing`]: MAVLink 2 signing with a 32-byte key.
//! - [`peers`]: PURE: the peer table of a `udpin` endpoint, with expiry.
//! - [`crc`]: PURE: the MAVLink checksum of any span of a buffer in constant time.
//! - [`hostile`]: PURE: the byte patterns that cost the frame scan the most.
//! - [`msg_lengths`]: PURE: which payload lengths fit a MAVLink 1 message id.
//! - [`shared`]: what every transport shares: [`LinkConfig`], [`LinkStats`], [`LinkError`]
//!   and [`LinkCore`] (ids, sequence, signing, counters, tlog).
//! - [`udp`]: [`UdpLink`], a multi-peer UDP endpoint.
//! - [`burst`]: PURE: a burst of frames packed into as few datagrams as fit.
//! - [`stream`]: [`StreamLink`], TCP (`tcpin:` multi-client, `tcpout:`) and serial links that
//!   reconnect with backoff, on [`frame::StreamParser`].
//! - [`endpoint`]: [`Link`], any of them behind one type (what the daemon flies on).
//! - [`messages`]: PURE: command, status-text and heartbeat builders.
//! - [`setpoint`]: PURE: the `SET_POSITION_TARGET_LOCAL_NED` contract (frame 8, mask 1523).
//! - [`telemetry`]: PURE: telemetry messages → a plain [`telemetry::VehicleState`].
//! - [`tlog`]: `.tlog` recording (8-byte big-endian epoch µs + frame).
//! - [`tlog_files`]: where each run's `.tlog` goes (numbered in a directory, rotated).
//! - [`listening`]: PURE: the line `leeway-sitl` announces its listening address with.
//!
//! # A companion's loop, in outline
//! ```no_run
//! use leeway::link::{dialect::MavMessage, messages, setpoint, telemetry::VehicleState};
//! use leeway::link::{Address, Content, LinkConfig, UdpLink};
//! # async fn fly() -> Result<(), leeway::link::LinkError> {
//! let vehicle: Address = "udpout:127.0.0.1:14550".parse().expect("address");
//! let link = UdpLink::open(&vehicle, LinkConfig::new(2, 191)).await?;
//! let to = link.peers()[0];
//! link.send_to(to, &messages::companion_heartbeat()).await?;
//! let mut state = VehicleState::default();
//! loop {
//!     for frame in link.recv().await?.frames {
//!         if let Content::Message(m) = &frame.content {
//!             state.apply(m);
//!         }
//!     }
//!     if let Some(t) = state.time_s {
//!         let sp = setpoint::BodySetpoint { surge_mps: 1.0, yaw_rate_rad_s: 0.0, z_ned_m: -5.0 };
//!         let msg = setpoint::encode(&sp, (t * 1000.0) as u32, 1, 1);
//!         link.send_to(to, &MavMessage::SET_POSITION_TARGET_LOCAL_NED(msg)).await?;
//!     }
//! }
//! # }
//! ```

pub mod address;
pub mod burst;
pub mod crc;
pub mod endpoint;
pub mod frame;
pub mod hostile;
pub mod listening;
pub mod messages;
pub mod msg_lengths;
pub mod peers;
pub mod setpoint;
pub mod shared;
pub mod signing;
pub mod stream;
pub mod telemetry;
pub mod tlog;
pub mod tlog_files;
pub mod udp;

/// The MAVLink dialect leeway speaks (ardupilotmega, which includes common).
pub use mavlink::dialects::ardupilotmega as dialect;
pub use mavlink::{MavHeader, MavlinkVersion};

pub use address::{Address, AddressError};
pub use endpoint::Link;
pub use frame::{Content, Frame, RawCommandAck};
pub use setpoint::{BodySetpoint, SetpointError};
pub use shared::{LinkConfig, LinkCore, LinkError, LinkStats};
pub use signing::{parse_key_hex, KeyError, Signing};
pub use stream::StreamLink;
pub use tlog::{TlogError, TlogHealth, TlogTap, TlogWriter};
pub use udp::{Datagram, UdpLink};
