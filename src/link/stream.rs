//! Stream transports (TCP and serial) through the crate's `connect_async`: a first version for
//! links with a single peer. Over TCP the crate's `recv()` returns `UnexpectedEof` forever once
//! the peer has gone, so [`recv_or_closed`] turns that into `None`: the caller breaks out and
//! reconnects instead of spinning.

use super::address::Address;
use super::dialect::MavMessage;
use mavlink::error::MessageReadError;
use mavlink::{AsyncMavConnection, MavHeader};

/// A connected stream link.
pub type StreamConnection = mavlink::AsyncConnection<MavMessage>;

/// Why a stream link failed.
#[derive(Debug, thiserror::Error)]
pub enum StreamError {
    #[error("`{0}` is not a stream address (expected tcpin:, tcpout: or serial:)")]
    NotStream(Address),
    #[error("cannot open {address}: {source}")]
    Open {
        address: Address,
        source: std::io::Error,
    },
    #[error("receive failed: {0}")]
    Recv(String),
}

/// Open `tcpin:`, `tcpout:` or `serial:` as a MAVLink 2 connection.
pub async fn connect(address: &Address) -> Result<StreamConnection, StreamError> {
    match address {
        Address::TcpIn(_) | Address::TcpOut(_) | Address::Serial { .. } => {}
        other => return Err(StreamError::NotStream(other.clone())),
    }
    let mut conn = mavlink::connect_async::<MavMessage>(&address.to_string())
        .await
        .map_err(|source| StreamError::Open {
            address: address.clone(),
            source,
        })?;
    conn.set_protocol_version(mavlink::MavlinkVersion::V2);
    Ok(conn)
}

/// [`connect`], then sign outgoing frames with `key` / `link_id` and accept only correctly
/// signed ones (the crate's signing, the same scheme as [`super::Signing`]).
pub async fn connect_signed(
    address: &Address,
    key: [u8; 32],
    link_id: u8,
) -> Result<StreamConnection, StreamError> {
    let mut conn = connect(address).await?;
    conn.setup_signing(Some(mavlink::SigningConfig::new(key, link_id, true, false)));
    Ok(conn)
}

/// Receive one message; `Ok(None)` when the stream has closed (reconnect then).
pub async fn recv_or_closed(
    conn: &StreamConnection,
) -> Result<Option<(MavHeader, MavMessage)>, StreamError> {
    loop {
        match conn.recv().await {
            Ok(x) => return Ok(Some(x)),
            Err(MessageReadError::Io(e)) if e.kind() == std::io::ErrorKind::UnexpectedEof => {
                return Ok(None)
            }
            // A frame the dialect cannot parse is skipped, as over UDP.
            Err(MessageReadError::Parse(_)) => continue,
            Err(e) => return Err(StreamError::Recv(e.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::dialect::*;
    use super::*;
    use std::time::Duration;

    #[tokio::test]
    async fn tcp_round_trip_and_eof_is_reported_once() {
        // Find a free port, then let the crate's tcpin listen on it.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let server_addr: Address = format!("tcpin:127.0.0.1:{port}").parse().unwrap();
        let server = tokio::spawn(async move { connect(&server_addr).await });
        let client_addr: Address = format!("tcpout:127.0.0.1:{port}").parse().unwrap();
        let mut client = None;
        for _ in 0..100 {
            match connect(&client_addr).await {
                Ok(c) => {
                    client = Some(c);
                    break;
                }
                Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            }
        }
        let client = client.expect("client connects within 2 s");
        let server = tokio::time::timeout(Duration::from_secs(5), server)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        client.send(&MavHeader::default(), &msg).await.unwrap();
        let got = tokio::time::timeout(Duration::from_secs(5), recv_or_closed(&server))
            .await
            .unwrap()
            .unwrap();
        assert!(matches!(got, Some((_, MavMessage::HEARTBEAT(_)))));
        drop(client);
        let closed = tokio::time::timeout(Duration::from_secs(5), recv_or_closed(&server))
            .await
            .unwrap()
            .unwrap();
        assert!(closed.is_none());
    }

    #[tokio::test]
    async fn signed_tcp_round_trip() {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let key = [6u8; 32];
        let server_addr: Address = format!("tcpin:127.0.0.1:{port}").parse().unwrap();
        let server = tokio::spawn(async move { connect_signed(&server_addr, key, 0).await });
        let client_addr: Address = format!("tcpout:127.0.0.1:{port}").parse().unwrap();
        let mut client = None;
        for _ in 0..100 {
            match connect_signed(&client_addr, key, 1).await {
                Ok(c) => {
                    client = Some(c);
                    break;
                }
                Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            }
        }
        let client = client.expect("client connects within 2 s");
        let server = tokio::time::timeout(Duration::from_secs(5), server)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        client.send(&MavHeader::default(), &msg).await.unwrap();
        let got = tokio::time::timeout(Duration::from_secs(5), recv_or_closed(&server))
            .await
            .unwrap()
            .unwrap();
        assert!(matches!(got, Some((_, MavMessage::HEARTBEAT(_)))));
    }

    #[tokio::test]
    async fn udp_is_not_a_stream() {
        let a: Address = "udpin:127.0.0.1:0".parse().unwrap();
        assert!(matches!(connect(&a).await, Err(StreamError::NotStream(_))));
    }
}
