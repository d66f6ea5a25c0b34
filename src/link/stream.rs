//! Stream links: TCP (`tcpout:` client, `tcpin:` server) and serial (`serial:PATH:BAUD`), with
//! the same frame parser ([`super::frame::StreamParser`]), signing, [`LinkStats`] and `.tlog`
//! recording as [`super::UdpLink`].
//!
//! Why not the crate's `connect_async`: over TCP its `recv()` returns `UnexpectedEof` forever
//! once the peer has gone, it skips bad bytes without counting them, and it cannot reconnect.
//! Here a background driver task owns the connection(s):
//! - `tcpout:` and `serial:` keep ONE connection and, when it drops (peer closed, cable pulled,
//!   read error), reopen it with exponential backoff (100 ms doubling to 2 s, back to 100 ms
//!   after a connection that lasted 5 s), counting `drops` and `reconnects`. Meanwhile nothing
//!   arrives, so the daemon's telemetry watchdog drives the failsafe exactly as for a silent
//!   UDP vehicle. A serial device that cannot be opened at START is an error naming the device
//!   (a wrong path is a configuration mistake); a TCP server that is not up yet is not (under
//!   systemd the flight controller's TCP bridge may start later), it is retried.
//! - `tcpin:` binds at start (an error if it cannot) and serves several clients at once
//!   (several ground stations); what is sent goes to all of them. The link's
//!   [`super::peers::PeerLimits`] bound it as they bound a `udpin:` ground link: at most
//!   `max_peers` connections (a newcomer beyond them is closed at once and counted in
//!   `peers_refused`; a live client is never dropped for it), and each connection's frames pass
//!   its own token bucket (over-rate frames dropped, counted in `rx_rate_limited`).
//!
//! Reads never block anyone: each connection has a reader task (async sockets, and serial
//! ports through `tokio-serial`'s non-blocking file descriptor) that parses frames and queues
//! them for [`StreamLink::recv`], and a writer task fed by a small queue, so a slow serial
//! line pushes back on the daemon's priority send queue (where own messages go first) rather
//! than on the control loop.

use super::address::Address;
use super::dialect::MavMessage;
use super::frame::{Frame, ParseCounts, RawCommandAck, StreamParser};
use super::peers::Bucket;
use super::shared::{lock, LinkConfig, LinkCore, LinkError, LinkStats};
use super::tlog::TlogWriter;
use mavlink::MavHeader;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};
use tokio::sync::{mpsc, oneshot};

/// First wait before reopening a dropped link.
pub const MIN_BACKOFF: Duration = Duration::from_millis(100);
/// Longest wait between reopening attempts.
pub const MAX_BACKOFF: Duration = Duration::from_secs(2);
/// A connection that lasted this long resets the backoff.
const STABLE: Duration = Duration::from_secs(5);
/// Frames waiting for one connection's writer (small: back-pressure belongs upstream).
const WRITE_QUEUE: usize = 16;
/// Batches of received frames waiting for [`StreamLink::recv`].
const INBOUND_QUEUE: usize = 256;
/// How long a send waits for a connection's writer before the frame is dropped (counted in
/// `tx_errors`): a stalled ground station cannot hold up the others for longer.
const SEND_WAIT: Duration = Duration::from_millis(250);
const READ_BUF: usize = 4096;

enum Write {
    Bytes(Vec<u8>),
    Flush(oneshot::Sender<()>),
}

struct Conn {
    id: u64,
    tx: mpsc::Sender<Write>,
}

/// What the link and its tasks share.
struct Shared {
    /// Ids, sequence, signing, counters, tlog.
    core: LinkCore,
    /// The live connections' writers.
    conns: Mutex<Vec<Conn>>,
    next_id: AtomicU64,
}

impl Shared {
    /// Take the counters and frames of one parse; queue the frames. False once the link is
    /// gone (nobody will receive again).
    async fn deliver(
        &self,
        (frames, counts): (Vec<Frame>, ParseCounts),
        reads: u64,
        inbound: &mpsc::Sender<Vec<Frame>>,
    ) -> bool {
        self.core.count_rx(&counts, reads);
        if frames.is_empty() {
            return true;
        }
        for f in &frames {
            self.core.record(&f.raw);
        }
        inbound.send(frames).await.is_ok()
    }
}

/// A TCP or serial MAVLink endpoint. All methods take `&self` (one task receives while others
/// send through an `Arc`); dropping it stops its tasks and closes its connections.
pub struct StreamLink {
    address: Address,
    shared: Arc<Shared>,
    inbound: tokio::sync::Mutex<mpsc::Receiver<Vec<Frame>>>,
    local: Option<SocketAddr>,
    driver: tokio::task::JoinHandle<()>,
}

impl Drop for StreamLink {
    fn drop(&mut self) {
        self.driver.abort();
    }
}

/// Open a serial device for MAVLink: 8 data bits, no parity, one stop bit, no flow control,
/// raw mode, exclusive (a second opener is refused).
fn open_serial(path: &str, baud: u32) -> Result<tokio_serial::SerialStream, tokio_serial::Error> {
    use tokio_serial::SerialPortBuilderExt;
    tokio_serial::new(path, baud)
        .data_bits(tokio_serial::DataBits::Eight)
        .parity(tokio_serial::Parity::None)
        .stop_bits(tokio_serial::StopBits::One)
        .flow_control(tokio_serial::FlowControl::None)
        .open_native_async()
}

impl StreamLink {
    /// Open `tcpin:`, `tcpout:` or `serial:`. Must be called inside a tokio runtime.
    pub async fn open(address: &Address, config: LinkConfig) -> Result<Self, LinkError> {
        let shared = Arc::new(Shared {
            core: LinkCore::new(config),
            conns: Mutex::new(Vec::new()),
            next_id: AtomicU64::new(0),
        });
        let (in_tx, in_rx) = mpsc::channel(INBOUND_QUEUE);
        let (driver, local) = match address {
            Address::TcpIn(addr) => {
                let listener = tokio::net::TcpListener::bind(addr)
                    .await
                    .map_err(|source| LinkError::Listen {
                        addr: *addr,
                        source,
                    })?;
                let local = listener.local_addr().map_err(LinkError::Recv)?;
                let d = tokio::spawn(serve_tcp(listener, shared.clone(), in_tx));
                (d, Some(local))
            }
            Address::TcpOut(peer) => {
                let peer = *peer;
                let d = tokio::spawn(keep_connected(
                    shared.clone(),
                    in_tx,
                    None,
                    address.to_string(),
                    move || async move {
                        let s = tokio::net::TcpStream::connect(peer).await?;
                        s.set_nodelay(true)?;
                        Ok(s)
                    },
                ));
                (d, None)
            }
            Address::Serial { path, baud } => {
                let first = open_serial(path, *baud).map_err(|e| LinkError::Serial {
                    path: path.clone(),
                    baud: *baud,
                    reason: e.to_string(),
                })?;
                let (p, b) = (path.clone(), *baud);
                let d = tokio::spawn(keep_connected(
                    shared.clone(),
                    in_tx,
                    Some(first),
                    address.to_string(),
                    move || {
                        let r = open_serial(&p, b).map_err(std::io::Error::from);
                        async move { r }
                    },
                ));
                (d, None)
            }
            other => return Err(LinkError::NotStream(other.clone())),
        };
        Ok(StreamLink {
            address: address.clone(),
            shared,
            inbound: tokio::sync::Mutex::new(in_rx),
            local,
            driver,
        })
    }

    pub fn address(&self) -> &Address {
        &self.address
    }

    /// The bound address of a `tcpin:` link (port 0 resolved); `None` for clients and serial.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.local
    }

    /// Ids, sequence, signing, counters, tlog.
    pub fn core(&self) -> &LinkCore {
        &self.shared.core
    }

    pub fn stats(&self) -> LinkStats {
        self.shared.core.stats()
    }

    /// Live connections (0 or 1 for `tcpout:` and `serial:`, any number for `tcpin:`).
    pub fn connections(&self) -> usize {
        lock(&self.shared.conns).len()
    }

    /// Record every accepted and every sent frame into `writer` from now on.
    pub fn set_tlog(&self, writer: TlogWriter) {
        self.shared.core.set_tlog(writer);
    }

    /// Stop recording and move the log into place.
    pub fn finish_tlog(&self) -> Result<Option<std::path::PathBuf>, LinkError> {
        self.shared.core.finish_tlog()
    }

    /// Wait for the next batch of accepted frames (one read's worth). Junk, truncated and
    /// refused frames are counted in [`LinkStats`] and skipped. Cancel-safe.
    pub async fn recv(&self) -> Result<Vec<Frame>, LinkError> {
        self.inbound
            .lock()
            .await
            .recv()
            .await
            .ok_or(LinkError::Closed)
    }

    /// Encode `msg` as a MAVLink 2 frame with our ids and the next sequence number.
    pub fn encode(&self, msg: &MavMessage) -> Vec<u8> {
        self.shared.core.encode(msg)
    }

    /// Encode `msg` under another sender's `header` (a router's forward), signed with our key.
    pub fn encode_as(&self, header: MavHeader, msg: &MavMessage) -> Vec<u8> {
        self.shared.core.encode_as(header, msg)
    }

    /// Encode a [`RawCommandAck`].
    pub fn encode_raw_ack(&self, ack: &RawCommandAck) -> Vec<u8> {
        self.shared.core.encode_raw_ack(ack)
    }

    /// Send `msg` on every live connection; returns how many took it.
    pub async fn broadcast(&self, msg: &MavMessage) -> usize {
        let bytes = self.encode(msg);
        self.broadcast_frame(&bytes).await
    }

    /// Hand an encoded frame to every live connection's writer, waiting at most 250 ms per
    /// connection (then it is dropped and counted in `tx_errors`). With no connection (a
    /// dropped `tcpout:`/`serial:` link being reopened) nothing is sent: stale setpoints are
    /// worthless, and the daemon's watchdog already knows the vehicle is silent.
    pub async fn broadcast_frame(&self, bytes: &[u8]) -> usize {
        let txs: Vec<mpsc::Sender<Write>> = lock(&self.shared.conns)
            .iter()
            .map(|c| c.tx.clone())
            .collect();
        let mut sent = 0;
        for tx in txs {
            let ok = matches!(
                tokio::time::timeout(SEND_WAIT, tx.send(Write::Bytes(bytes.to_vec()))).await,
                Ok(Ok(()))
            );
            if ok {
                sent += 1;
                self.shared.core.sent(bytes);
            } else {
                self.shared.core.count(|s| s.tx_errors += 1);
            }
        }
        sent
    }

    /// Wait (at most `limit`) until every frame handed to the writers so far has been written
    /// to the socket or device and flushed.
    pub async fn flush(&self, limit: Duration) {
        let txs: Vec<mpsc::Sender<Write>> = lock(&self.shared.conns)
            .iter()
            .map(|c| c.tx.clone())
            .collect();
        let all = async {
            for tx in txs {
                let (ack, done) = oneshot::channel();
                if tx.send(Write::Flush(ack)).await.is_ok() {
                    let _ = done.await;
                }
            }
        };
        let _ = tokio::time::timeout(limit, all).await;
    }
}

/// `tcpin:`: accept clients for ever, each served on its own task.
async fn serve_tcp(
    listener: tokio::net::TcpListener,
    shared: Arc<Shared>,
    inbound: mpsc::Sender<Vec<Frame>>,
) {
    let mut clients = tokio::task::JoinSet::new();
    loop {
        tokio::select! {
            r = listener.accept() => match r {
                Ok((stream, peer)) => {
                    // Count the clients still served (a connection registers itself only
                    // once its task runs, so the task set is the exact count).
                    while clients.try_join_next().is_some() {}
                    if clients.len() >= shared.core.config().peer_limits.max_peers {
                        // Full of live clients: the newcomer waits, no one is evicted for it.
                        shared.core.count(|s| s.peers_refused += 1);
                        tracing::debug!(%peer, "tcp client refused: connection limit reached");
                        drop(stream);
                        continue;
                    }
                    let _ = stream.set_nodelay(true);
                    shared.core.count(|s| s.connects += 1);
                    tracing::info!(%peer, "tcp client connected");
                    let (sh, tx) = (shared.clone(), inbound.clone());
                    clients.spawn(async move {
                        serve_connection(stream, &sh, &tx).await;
                        tracing::info!(%peer, "tcp client disconnected");
                    });
                }
                Err(e) => {
                    // Out of file descriptors and the like: survive, a little later.
                    shared.core.count(|s| s.rx_errors += 1);
                    tracing::warn!("tcp accept failed: {e}");
                    tokio::time::sleep(MIN_BACKOFF).await;
                }
            },
            Some(_) = clients.join_next() => {}
        }
        if inbound.is_closed() {
            return;
        }
    }
}

/// `tcpout:` and `serial:`: keep one connection up, reopening it with backoff.
async fn keep_connected<S, F, Fut>(
    shared: Arc<Shared>,
    inbound: mpsc::Sender<Vec<Frame>>,
    mut first: Option<S>,
    name: String,
    open: F,
) where
    S: AsyncRead + AsyncWrite + Send + 'static,
    F: Fn() -> Fut + Send,
    Fut: std::future::Future<Output = std::io::Result<S>> + Send,
{
    let mut backoff = MIN_BACKOFF;
    let mut ever = false;
    let mut failures = 0u64;
    loop {
        let io = match first.take() {
            Some(io) => io,
            None => match open().await {
                Ok(io) => io,
                Err(e) => {
                    // Say it once per outage, not every attempt.
                    if failures == 0 {
                        tracing::warn!(link = %name, "cannot open: {e}; retrying with backoff");
                    }
                    failures += 1;
                    tokio::time::sleep(backoff).await;
                    backoff = (backoff * 2).min(MAX_BACKOFF);
                    continue;
                }
            },
        };
        shared.core.count(|s| {
            s.connects += 1;
            if ever {
                s.reconnects += 1;
            }
        });
        if ever {
            tracing::info!(link = %name, attempts = failures + 1, "link reconnected");
        } else {
            tracing::info!(link = %name, "link connected");
        }
        ever = true;
        failures = 0;
        let up = Instant::now();
        serve_connection(io, &shared, &inbound).await;
        if inbound.is_closed() {
            return;
        }
        tracing::warn!(link = %name, "link lost; reconnecting");
        if up.elapsed() >= STABLE {
            backoff = MIN_BACKOFF;
        }
        tokio::time::sleep(backoff).await;
        backoff = (backoff * 2).min(MAX_BACKOFF);
    }
}

/// Serve one connection until it ends (end of stream, read or write error): a writer task fed
/// by the connection's queue, reads parsed here.
async fn serve_connection<S>(io: S, shared: &Arc<Shared>, inbound: &mpsc::Sender<Vec<Frame>>)
where
    S: AsyncRead + AsyncWrite + Send + 'static,
{
    let (mut rd, mut wr) = tokio::io::split(io);
    let (tx, mut rx) = mpsc::channel::<Write>(WRITE_QUEUE);
    let id = shared.next_id.fetch_add(1, Ordering::Relaxed);
    lock(&shared.conns).push(Conn { id, tx });
    let mut writer = tokio::spawn(async move {
        while let Some(w) = rx.recv().await {
            match w {
                Write::Bytes(b) => {
                    wr.write_all(&b).await?;
                }
                Write::Flush(ack) => {
                    let r = wr.flush().await;
                    let _ = ack.send(());
                    r?;
                }
            }
        }
        Ok::<(), std::io::Error>(())
    });
    let signing = shared.core.config().signing.as_ref();
    let limits = shared.core.config().peer_limits;
    let mut bucket = Bucket::full(limits.burst, Instant::now());
    let mut parser = StreamParser::new();
    let mut buf = vec![0u8; READ_BUF];
    loop {
        let n = tokio::select! {
            r = rd.read(&mut buf) => match r {
                Ok(0) => break,
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => {
                    shared.core.count(|s| s.rx_errors += 1);
                    tracing::debug!("read failed: {e}");
                    break;
                }
            },
            w = &mut writer => {
                if let Ok(Err(e)) = w {
                    shared.core.count(|s| s.tx_errors += 1);
                    tracing::debug!("write failed: {e}");
                }
                break;
            }
        };
        let mut parsed = parser.push(&buf[..n], signing);
        if let Some(rate) = limits.rate {
            let frames = &mut parsed.0;
            let kept = bucket.admit(rate, limits.burst, frames.len(), Instant::now());
            if kept < frames.len() {
                shared
                    .core
                    .count(|s| s.rx_rate_limited += (frames.len() - kept) as u64);
                frames.truncate(kept);
            }
        }
        if !shared.deliver(parsed, 1, inbound).await {
            break;
        }
    }
    lock(&shared.conns).retain(|c| c.id != id);
    writer.abort();
    let rest = parser.finish(signing);
    let _ = shared.deliver(rest, 0, inbound).await;
    shared.core.count(|s| s.drops += 1);
}

#[cfg(test)]
mod tests {
    use super::super::frame;
    use super::*;

    fn hb() -> MavMessage {
        super::super::messages::gcs_heartbeat()
    }

    async fn recv(link: &StreamLink) -> Vec<Frame> {
        tokio::time::timeout(Duration::from_secs(5), link.recv())
            .await
            .expect("frames within 5 s")
            .expect("link open")
    }

    /// Poll `cond` every 10 ms for at most 5 s.
    async fn eventually(mut cond: impl FnMut() -> bool) -> bool {
        for _ in 0..500 {
            if cond() {
                return true;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        false
    }

    #[tokio::test]
    async fn tcp_client_and_server_round_trip_with_signing() {
        let key = [6u8; 32];
        let mut scfg = LinkConfig::new(1, 191);
        scfg.signing = Some(super::super::Signing::new(key, 0));
        let server = StreamLink::open(&"tcpin:127.0.0.1:0".parse().unwrap(), scfg)
            .await
            .unwrap();
        let port = server.local_addr().unwrap().port();
        let mut ccfg = LinkConfig::new(255, 190);
        ccfg.signing = Some(super::super::Signing::new(key, 1));
        let client = StreamLink::open(&format!("tcpout:127.0.0.1:{port}").parse().unwrap(), ccfg)
            .await
            .unwrap();
        assert!(eventually(|| client.connections() == 1 && server.connections() == 1).await);
        assert_eq!(client.broadcast(&hb()).await, 1);
        let got = recv(&server).await;
        assert_eq!(got[0].header.system_id, 255);
        assert!(got[0].signed);
        assert_eq!(server.broadcast(&hb()).await, 1);
        assert_eq!(recv(&client).await[0].header.system_id, 1);
        // An unsigned frame on the signed server is refused and counted.
        let plain = StreamLink::open(
            &format!("tcpout:127.0.0.1:{port}").parse().unwrap(),
            LinkConfig::new(254, 190),
        )
        .await
        .unwrap();
        assert!(eventually(|| plain.connections() == 1 && server.connections() == 2).await);
        plain.broadcast(&hb()).await;
        assert!(eventually(|| server.stats().rx_unsigned == 1).await);
        assert_eq!(server.stats().connects, 2);
    }

    #[tokio::test]
    async fn tcp_client_reconnects_after_the_server_drops_it() {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let port = listener.local_addr().unwrap().port();
        let client = StreamLink::open(
            &format!("tcpout:127.0.0.1:{port}").parse().unwrap(),
            LinkConfig::new(255, 190),
        )
        .await
        .unwrap();
        let vehicle = |seq| {
            frame::encode(
                MavHeader {
                    system_id: 1,
                    component_id: 1,
                    sequence: seq,
                },
                &hb(),
                None,
            )
        };
        let (mut s, _) = tokio::time::timeout(Duration::from_secs(5), listener.accept())
            .await
            .unwrap()
            .unwrap();
        // Junk, a frame, then half of one, then the server drops the connection: the junk
        // and the half are counted as bad.
        let f = vehicle(1);
        s.write_all(b"line noise").await.unwrap();
        s.write_all(&f).await.unwrap();
        s.write_all(&f[..5]).await.unwrap();
        assert_eq!(recv(&client).await.len(), 1);
        drop(s);
        assert!(eventually(|| client.stats().drops == 1).await);
        assert_eq!(client.stats().rx_bad, 2, "{:?}", client.stats());
        // Nothing to send to while it is down.
        assert_eq!(client.broadcast(&hb()).await, 0);
        let (mut s, _) = tokio::time::timeout(Duration::from_secs(5), listener.accept())
            .await
            .unwrap()
            .unwrap();
        s.write_all(&vehicle(2)).await.unwrap();
        assert_eq!(recv(&client).await[0].header.sequence, 2);
        let st = client.stats();
        assert_eq!((st.connects, st.reconnects, st.drops), (2, 1, 1), "{st:?}");
        // And it sends again.
        assert_eq!(client.broadcast(&hb()).await, 1);
        client.flush(Duration::from_secs(5)).await;
        let mut buf = [0u8; 64];
        let n = tokio::time::timeout(Duration::from_secs(5), s.read(&mut buf))
            .await
            .unwrap()
            .unwrap();
        assert!(n > 0 && buf[0] == 0xFD);
    }

    /// A `tcpin:` ground link is bounded like a `udpin:` one: newcomers beyond `max_peers`
    /// are closed at once (the live clients keep being served), and a client sending over its
    /// rate has the excess dropped and counted.
    #[tokio::test]
    async fn tcp_server_caps_its_clients_and_rate_limits_each() {
        use super::super::peers::PeerLimits;
        let mut cfg = LinkConfig::new(1, 191);
        cfg.peer_limits = PeerLimits {
            max_peers: 2,
            rate: Some(10),
            burst: 20,
        };
        let server = StreamLink::open(&"tcpin:127.0.0.1:0".parse().unwrap(), cfg)
            .await
            .unwrap();
        let at = server.local_addr().unwrap();
        let connect = || async {
            tokio::time::timeout(Duration::from_secs(5), tokio::net::TcpStream::connect(at))
                .await
                .unwrap()
                .unwrap()
        };
        let mut a = connect().await;
        let _b = connect().await;
        assert!(eventually(|| server.connections() == 2).await);
        let mut c = connect().await;
        // The third is closed by the server without a byte.
        let mut buf = [0u8; 16];
        let n = tokio::time::timeout(Duration::from_secs(5), c.read(&mut buf))
            .await
            .expect("closed within 5 s")
            .unwrap_or(0);
        assert_eq!(n, 0);
        assert!(eventually(|| server.stats().peers_refused == 1).await);
        assert_eq!(server.connections(), 2);
        // 200 heartbeats at once from a live client: its burst of 20 (plus what 10/s earns
        // meanwhile) gets through, the rest is dropped and counted.
        let mut burst = Vec::new();
        for k in 0..200u8 {
            let h = MavHeader {
                system_id: 255,
                component_id: 190,
                sequence: k,
            };
            burst.extend(frame::encode(h, &hb(), None));
        }
        a.write_all(&burst).await.unwrap();
        assert!(eventually(|| server.stats().rx_frames == 200).await);
        let mut got = 0;
        while let Ok(Ok(f)) = tokio::time::timeout(Duration::from_millis(200), server.recv()).await
        {
            got += f.len();
        }
        let limited = server.stats().rx_rate_limited as usize;
        assert_eq!(got + limited, 200);
        assert!((20..40).contains(&got), "{got} frames passed");
        // After a drop, a newcomer is served again.
        drop(a);
        assert!(eventually(|| server.connections() == 1).await);
        let _d = connect().await;
        assert!(eventually(|| server.connections() == 2).await);
        assert_eq!(server.stats().peers_refused, 1);
    }

    #[tokio::test]
    async fn a_missing_serial_device_is_named() {
        let e = StreamLink::open(
            &"serial:/dev/leeway-no-such-tty:921600".parse().unwrap(),
            LinkConfig::new(1, 191),
        )
        .await
        .err()
        .expect("no such device");
        let msg = e.to_string();
        assert!(msg.contains("/dev/leeway-no-such-tty"), "{msg}");
        assert!(msg.contains("921600"), "{msg}");
    }

    #[tokio::test]
    async fn udp_is_not_a_stream() {
        let a: Address = "udpin:127.0.0.1:0".parse().unwrap();
        assert!(matches!(
            StreamLink::open(&a, LinkConfig::new(1, 1)).await,
            Err(LinkError::NotStream(_))
        ));
    }
}
