//! A bad radio on loopback: a UDP proxy that drops, duplicates, reorders, delays with jitter,
//! truncates and bit-flips datagrams, and cuts the link in outage windows.
//!
//! - [`FaultModel`] is PURE: one datagram and the time it arrived in, the copies to deliver and
//!   when out. Seeded, and it draws the same random numbers for every datagram whatever the
//!   settings, so one seed is one radio: raising the loss from 10 % to 30 % drops a superset
//!   of the datagrams, and a run can be repeated.
//! - [`FaultProxy`] is the thin socket shell: a front socket where the client (the daemon, or a
//!   ground station) sends, a back socket towards the target (the SITL, or the daemon's ground
//!   link), one model per direction, delayed copies sent from timers.
//! - [`FaultProxy::start_tcp`] is the same radio on a byte stream: the client connects over
//!   TCP (the daemon's `tcpout:`), the target is still the UDP SITL. Towards the client the
//!   vehicle's datagrams become one stream, cut by a seeded [`Chunker`] into chunks of
//!   1..=[`MAX_CHUNK`] bytes wherever they fall, and each chunk goes through the model as a
//!   datagram would: a lost or truncated chunk is bytes missing mid-frame, from which the
//!   daemon's reassembler must resync. Chunks are written in order (a late one holds back those
//!   behind it, as TCP does, so reordering is a stall there). Towards the SITL the client's
//!   stream is split back into frames, each faulted as a datagram. An outage closes the
//!   connection and closes each new one at once until it ends, so the daemon's reconnect with
//!   backoff is what brings the link back.
//!
//! Times are plain seconds of the proxy's clock (wall time since it started). A test flying
//! the SITL at N× real time that means vehicle seconds scales its settings by 1/N
//! ([`Faults::scaled`]): a radio's 500 ms of jitter is 500 ms of the vehicle's world.

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::mpsc;

/// What one direction of the radio does to each datagram. Probabilities in [0, 1].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// Lost.
    pub drop: f64,
    /// Delivered twice (each copy faulted on its own).
    pub duplicate: f64,
    /// Held back [`Faults::reorder_s`] more, so later datagrams overtake it.
    pub reorder: f64,
    pub reorder_s: f64,
    /// Every datagram is late by `delay_s` plus a uniform `[0, jitter_s)`.
    pub delay_s: f64,
    pub jitter_s: f64,
    /// Cut short at a uniform length in `[1, len)`.
    pub truncate: f64,
    /// One uniformly chosen bit flipped.
    pub bit_flip: f64,
}

impl Faults {
    /// The same radio with every time multiplied by `k` (vehicle seconds to wall seconds at
    /// N× real time: `k = 1/N`).
    pub fn scaled(self, k: f64) -> Faults {
        Faults {
            reorder_s: self.reorder_s * k,
            delay_s: self.delay_s * k,
            jitter_s: self.jitter_s * k,
            ..self
        }
    }
}

/// What a model did, in datagrams.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FaultCounts {
    /// Datagrams that reached the proxy.
    pub seen: u64,
    /// Copies delivered (duplicates included).
    pub delivered: u64,
    pub dropped: u64,
    /// Lost in an outage window.
    pub cut: u64,
    pub duplicated: u64,
    pub reordered: u64,
    pub truncated: u64,
    pub flipped: u64,
}

/// The seeded fault model of one direction.
pub struct FaultModel {
    faults: Faults,
    /// `[from, to)` windows in which everything is lost.
    outages: Vec<(f64, f64)>,
    rng: StdRng,
    counts: FaultCounts,
}

/// The random numbers one copy of a datagram uses (drawn whether or not they matter).
struct Draws {
    truncate: f64,
    cut_at: f64,
    flip: f64,
    bit: f64,
    jitter: f64,
    reorder: f64,
}

impl FaultModel {
    pub fn new(faults: Faults, seed: u64) -> FaultModel {
        FaultModel {
            faults,
            outages: Vec::new(),
            rng: StdRng::seed_from_u64(seed),
            counts: FaultCounts::default(),
        }
    }

    /// Lose everything that arrives in `[from_s, to_s)`.
    pub fn add_outage(&mut self, from_s: f64, to_s: f64) {
        self.outages.push((from_s, to_s));
    }

    pub fn in_outage(&self, t_s: f64) -> bool {
        self.outages.iter().any(|&(a, b)| t_s >= a && t_s < b)
    }

    pub fn counts(&self) -> FaultCounts {
        self.counts
    }

    fn draws(&mut self) -> Draws {
        Draws {
            truncate: self.rng.random(),
            cut_at: self.rng.random(),
            flip: self.rng.random(),
            bit: self.rng.random(),
            jitter: self.rng.random(),
            reorder: self.rng.random(),
        }
    }

    /// The copies of `bytes` (arrived at `now_s`) to deliver, each with its delivery time.
    pub fn on_datagram(&mut self, now_s: f64, bytes: &[u8]) -> Vec<(f64, Vec<u8>)> {
        let f = self.faults;
        self.counts.seen += 1;
        let (u_drop, u_dup): (f64, f64) = (self.rng.random(), self.rng.random());
        let copies = [self.draws(), self.draws()];
        if self.in_outage(now_s) {
            self.counts.cut += 1;
            return Vec::new();
        }
        if u_drop < f.drop {
            self.counts.dropped += 1;
            return Vec::new();
        }
        let n = if u_dup < f.duplicate {
            self.counts.duplicated += 1;
            2
        } else {
            1
        };
        let mut out = Vec::with_capacity(n);
        for d in &copies[..n] {
            let mut b = bytes.to_vec();
            if d.truncate < f.truncate && b.len() > 1 {
                let keep = 1 + ((d.cut_at * (b.len() - 1) as f64) as usize).min(b.len() - 2);
                b.truncate(keep);
                self.counts.truncated += 1;
            }
            if d.flip < f.bit_flip && !b.is_empty() {
                let bit = ((d.bit * (b.len() * 8) as f64) as usize).min(b.len() * 8 - 1);
                b[bit / 8] ^= 1 << (bit % 8);
                self.counts.flipped += 1;
            }
            let mut at = now_s + f.delay_s + f.jitter_s * d.jitter;
            if d.reorder < f.reorder {
                at += f.reorder_s;
                self.counts.reordered += 1;
            }
            out.push((at, b));
        }
        self.counts.delivered += out.len() as u64;
        out
    }
}

/// A UDP proxy with a [`FaultModel`] each way: `up` (client → target) and `down`.
pub struct FaultProxy {
    /// Where the client sends (a `udpout:` address for it).
    pub front: SocketAddr,
    up: Arc<Mutex<FaultModel>>,
    down: Arc<Mutex<FaultModel>>,
    target: Arc<Mutex<SocketAddr>>,
    t0: Instant,
    task: tokio::task::JoinHandle<()>,
}

/// Send `bytes` to `to` at `t0 + at_s`: at once when due, else from a timer task.
fn deliver(sock: &Arc<UdpSocket>, t0: Instant, at_s: f64, bytes: Vec<u8>, to: SocketAddr) {
    let when = t0 + Duration::from_secs_f64(at_s.max(0.0));
    let sock = sock.clone();
    if when <= Instant::now() {
        // Loopback sends do not block; a full buffer loses the datagram, as a radio would.
        let _ = sock.try_send_to(&bytes, to);
    } else {
        tokio::spawn(async move {
            tokio::time::sleep_until(when.into()).await;
            let _ = sock.send_to(&bytes, to).await;
        });
    }
}

impl FaultProxy {
    /// Proxy to `target`; the two models are seeded from `seed` (down with `seed + 1`).
    pub async fn start(target: SocketAddr, up: Faults, down: Faults, seed: u64) -> FaultProxy {
        let front = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
        let back = Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap());
        let up = Arc::new(Mutex::new(FaultModel::new(up, seed)));
        let down = Arc::new(Mutex::new(FaultModel::new(down, seed.wrapping_add(1))));
        let target = Arc::new(Mutex::new(target));
        let t0 = Instant::now();
        let (f, b, um, dm, tg) = (
            front.clone(),
            back.clone(),
            up.clone(),
            down.clone(),
            target.clone(),
        );
        let task = tokio::spawn(async move {
            let mut client: Option<SocketAddr> = None;
            let mut fb = vec![0u8; 65536];
            let mut bb = vec![0u8; 65536];
            loop {
                tokio::select! {
                    r = f.recv_from(&mut fb) => {
                        let Ok((n, from)) = r else { continue };
                        client = Some(from);
                        let now = t0.elapsed().as_secs_f64();
                        let to = *tg.lock().unwrap();
                        for (at, bytes) in um.lock().unwrap().on_datagram(now, &fb[..n]) {
                            deliver(&b, t0, at, bytes, to);
                        }
                    }
                    r = b.recv_from(&mut bb) => {
                        let Ok((n, _)) = r else { continue };
                        let Some(to) = client else { continue };
                        let now = t0.elapsed().as_secs_f64();
                        for (at, bytes) in dm.lock().unwrap().on_datagram(now, &bb[..n]) {
                            deliver(&f, t0, at, bytes, to);
                        }
                    }
                }
            }
        });
        FaultProxy {
            front: front.local_addr().unwrap(),
            up,
            down,
            target,
            t0,
            task,
        }
    }

    /// Cut both directions from `after` from now, for `length`.
    pub fn outage(&self, after: Duration, length: Duration) {
        let a = self.t0.elapsed().as_secs_f64() + after.as_secs_f64();
        let b = a + length.as_secs_f64();
        self.up.lock().unwrap().add_outage(a, b);
        self.down.lock().unwrap().add_outage(a, b);
    }

    /// What each direction did so far: (up, down).
    pub fn counts(&self) -> (FaultCounts, FaultCounts) {
        (
            self.up.lock().unwrap().counts(),
            self.down.lock().unwrap().counts(),
        )
    }

    /// Send on to another target from now on (the client keeps its address).
    pub fn retarget(&self, to: SocketAddr) {
        *self.target.lock().unwrap() = to;
    }
}

/// The longest chunk a TCP proxy cuts the vehicle's stream into: shorter than most frames, so
/// faults land inside frames as often as between them.
pub const MAX_CHUNK: usize = 64;

/// Cuts a byte stream into seeded chunks of 1..=`max` bytes, the boundaries falling anywhere
/// (inside frames too), so a fault on one chunk is a fault on part of a frame.
pub struct Chunker {
    rng: StdRng,
    max: usize,
}

impl Chunker {
    pub fn new(seed: u64, max: usize) -> Chunker {
        Chunker {
            rng: StdRng::seed_from_u64(seed),
            max: max.max(1),
        }
    }

    /// `bytes` cut into chunks; their concatenation is `bytes`.
    pub fn cut<'a>(&mut self, mut bytes: &'a [u8]) -> Vec<&'a [u8]> {
        let mut out = Vec::new();
        while !bytes.is_empty() {
            let n = self.rng.random_range(1..=self.max).min(bytes.len());
            let (chunk, rest) = bytes.split_at(n);
            out.push(chunk);
            bytes = rest;
        }
        out
    }
}

/// Write each `(time, chunk)` to the stream in the order given, no earlier than its time.
async fn write_in_order(
    mut wr: tokio::net::tcp::OwnedWriteHalf,
    mut chunks: mpsc::UnboundedReceiver<(f64, Vec<u8>)>,
    t0: Instant,
) {
    while let Some((at, bytes)) = chunks.recv().await {
        tokio::time::sleep_until((t0 + Duration::from_secs_f64(at.max(0.0))).into()).await;
        if wr.write_all(&bytes).await.is_err() {
            return;
        }
    }
}

/// The sockets and models one TCP connection of [`FaultProxy::start_tcp`] is served with.
struct TcpSide {
    back: Arc<UdpSocket>,
    target: Arc<Mutex<SocketAddr>>,
    up: Arc<Mutex<FaultModel>>,
    down: Arc<Mutex<FaultModel>>,
    chunker: Chunker,
    t0: Instant,
}

impl TcpSide {
    fn now(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }

    fn in_outage(&self) -> bool {
        let now = self.now();
        self.up.lock().unwrap().in_outage(now)
    }

    /// Serve one client until it goes or an outage starts (then the connection is dropped).
    async fn serve(&mut self, stream: TcpStream) {
        // Without it, Nagle's algorithm holds small telemetry chunks back for tens of ms of
        // wall time, seconds of vehicle time at the tests' speed-up.
        let _ = stream.set_nodelay(true);
        let (mut rd, wr) = stream.into_split();
        let (tx, rx) = mpsc::unbounded_channel();
        let writer = tokio::spawn(write_in_order(wr, rx, self.t0));
        let mut frames = leeway::link::frame::StreamParser::new();
        let mut buf = vec![0u8; 4096];
        let mut vb = vec![0u8; 65536];
        // An outage must cut the connection even while nothing flows.
        let mut tick = tokio::time::interval(Duration::from_millis(10));
        loop {
            tokio::select! {
                r = rd.read(&mut buf) => {
                    let n = match r {
                        Ok(n) if n > 0 => n,
                        _ => break,
                    };
                    let (got, _) = frames.push(&buf[..n], None);
                    let (now, to) = (self.now(), *self.target.lock().unwrap());
                    let mut up = self.up.lock().unwrap();
                    for f in got {
                        for (at, bytes) in up.on_datagram(now, &f.raw) {
                            deliver(&self.back, self.t0, at, bytes, to);
                        }
                    }
                }
                r = self.back.recv_from(&mut vb) => {
                    let Ok((n, _)) = r else { continue };
                    let now = self.now();
                    let mut down = self.down.lock().unwrap();
                    for chunk in self.chunker.cut(&vb[..n]) {
                        for d in down.on_datagram(now, chunk) {
                            let _ = tx.send(d);
                        }
                    }
                }
                _ = tick.tick() => {}
            }
            if self.in_outage() {
                break;
            }
        }
        writer.abort();
    }
}

impl FaultProxy {
    /// The radio on a TCP link: `front` is a TCP server for the client (one connection at a
    /// time), `target` the UDP SITL; the models as in [`FaultProxy::start`], the stream's
    /// chunk boundaries seeded from `seed + 2`. What the vehicle sends while no client is
    /// connected goes nowhere and is not counted (there is no link to lose it on).
    pub async fn start_tcp(target: SocketAddr, up: Faults, down: Faults, seed: u64) -> FaultProxy {
        let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
        let front = listener.local_addr().unwrap();
        let t0 = Instant::now();
        let mut side = TcpSide {
            back: Arc::new(UdpSocket::bind("127.0.0.1:0").await.unwrap()),
            target: Arc::new(Mutex::new(target)),
            up: Arc::new(Mutex::new(FaultModel::new(up, seed))),
            down: Arc::new(Mutex::new(FaultModel::new(down, seed.wrapping_add(1)))),
            chunker: Chunker::new(seed.wrapping_add(2), MAX_CHUNK),
            t0,
        };
        let (up, down, target) = (side.up.clone(), side.down.clone(), side.target.clone());
        let task = tokio::spawn(async move {
            let mut vb = vec![0u8; 65536];
            loop {
                let stream = tokio::select! {
                    r = listener.accept() => match r {
                        Ok((s, _)) => s,
                        Err(_) => continue,
                    },
                    _ = side.back.recv_from(&mut vb) => continue,
                };
                // Dropped unserved in an outage: the client sees its connection closed.
                if !side.in_outage() {
                    side.serve(stream).await;
                }
            }
        });
        FaultProxy {
            front,
            up,
            down,
            target,
            t0,
            task,
        }
    }
}

impl Drop for FaultProxy {
    fn drop(&mut self) {
        self.task.abort();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each datagram's deliveries.
    type Deliveries = Vec<Vec<(f64, Vec<u8>)>>;

    fn run(f: Faults, seed: u64, n: usize) -> (Deliveries, FaultCounts) {
        let mut m = FaultModel::new(f, seed);
        let out = (0..n)
            .map(|i| m.on_datagram(i as f64 * 0.1, &[i as u8; 40]))
            .collect();
        (out, m.counts())
    }

    #[test]
    fn a_clean_radio_delivers_every_datagram_at_once_unchanged() {
        let (out, c) = run(Faults::default(), 1, 100);
        for (i, o) in out.iter().enumerate() {
            assert_eq!(o, &vec![(i as f64 * 0.1, vec![i as u8; 40])]);
        }
        assert_eq!((c.seen, c.delivered, c.dropped), (100, 100, 0));
    }

    #[test]
    fn the_same_seed_is_the_same_radio_and_more_loss_drops_a_superset() {
        let f = |drop| Faults {
            drop,
            duplicate: 0.05,
            jitter_s: 0.2,
            truncate: 0.02,
            bit_flip: 0.02,
            ..Faults::default()
        };
        assert_eq!(run(f(0.1), 7, 500).0, run(f(0.1), 7, 500).0);
        assert_ne!(run(f(0.1), 7, 500).0, run(f(0.1), 8, 500).0);
        let (low, cl) = run(f(0.1), 7, 2000);
        let (high, ch) = run(f(0.3), 7, 2000);
        for (l, h) in low.iter().zip(&high) {
            // Every datagram lost at 10 % is lost at 30 %; the others are untouched.
            assert!(!l.is_empty() || h.is_empty());
            assert!(h.is_empty() || h == l);
        }
        // The rates come out near their settings (2000 datagrams: ±3 standard deviations).
        let rate = |k: u64| k as f64 / 2000.0;
        assert!((rate(cl.dropped) - 0.1).abs() < 0.02, "{cl:?}");
        assert!((rate(ch.dropped) - 0.3).abs() < 0.031, "{ch:?}");
        let kept = 2000 - ch.dropped;
        assert!(
            (ch.duplicated as f64 / kept as f64 - 0.05).abs() < 0.02,
            "{ch:?}"
        );
        assert_eq!(ch.delivered, kept + ch.duplicated);
    }

    #[test]
    fn jitter_delays_within_its_bound_and_reordering_lets_later_datagrams_overtake() {
        let f = Faults {
            delay_s: 0.05,
            jitter_s: 0.5,
            reorder: 0.1,
            reorder_s: 1.0,
            ..Faults::default()
        };
        let (out, c) = run(f, 3, 1000);
        let mut late = Vec::new();
        for (i, o) in out.iter().enumerate() {
            let sent = i as f64 * 0.1;
            let (at, _) = o[0];
            let d = at - sent;
            assert!((0.05..0.05 + 0.5 + 1.0).contains(&d), "{d}");
            late.push(at);
        }
        assert!(c.reordered > 50 && c.reordered < 150, "{c:?}");
        // Delivered out of order: some datagram is delivered after one sent later.
        assert!(late.windows(2).any(|w| w[1] < w[0]));
    }

    #[test]
    fn truncation_and_bit_flips_change_each_copy_as_stated() {
        let f = Faults {
            truncate: 0.5,
            bit_flip: 0.5,
            ..Faults::default()
        };
        let (out, c) = run(f, 11, 1000);
        let (mut short, mut one_bit) = (0, 0);
        for (i, o) in out.iter().enumerate() {
            let (_, b) = &o[0];
            let orig = vec![i as u8; 40];
            assert!(!b.is_empty() && b.len() <= 40);
            if b.len() < 40 {
                short += 1;
            }
            let diff: u32 = b.iter().zip(&orig).map(|(x, y)| (x ^ y).count_ones()).sum();
            assert!(diff <= 1, "more than one bit flipped");
            one_bit += diff;
        }
        assert_eq!(short, c.truncated);
        // A flip of a bit that truncation cut off afterwards cannot happen (flip after cut).
        assert_eq!(u64::from(one_bit), c.flipped);
        assert!(c.truncated > 400 && c.flipped > 400, "{c:?}");
    }

    #[test]
    fn a_chunker_cuts_a_stream_anywhere_into_pieces_that_add_up_to_it() {
        let bytes: Vec<u8> = (0..5000u32).map(|i| i as u8).collect();
        let cuts = |seed| {
            let mut c = Chunker::new(seed, MAX_CHUNK);
            bytes
                .chunks(280)
                .flat_map(|d| c.cut(d).into_iter().map(<[u8]>::to_vec).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        let a = cuts(9);
        assert_eq!(a.concat(), bytes);
        assert!(a.iter().all(|c| (1..=MAX_CHUNK).contains(&c.len())));
        // Lengths vary over the whole range, and the same seed cuts the same way.
        assert!(a.iter().any(|c| c.len() == 1) && a.iter().any(|c| c.len() > MAX_CHUNK - 8));
        assert_eq!(a, cuts(9));
        assert_ne!(a, cuts(10));
    }

    #[test]
    fn outage_windows_lose_everything_inside_and_nothing_outside() {
        let mut m = FaultModel::new(Faults::default(), 5);
        m.add_outage(1.0, 2.0);
        m.add_outage(5.0, 5.5);
        for i in 0..100 {
            let t = i as f64 * 0.1 + 0.05;
            let out = m.on_datagram(t, b"x");
            let cut = (1.0..2.0).contains(&t) || (5.0..5.5).contains(&t);
            assert_eq!(out.is_empty(), cut, "t {t}");
        }
        // 10 instants in [1, 2) (1.05 .. 1.95) and 5 in [5, 5.5) (5.05 .. 5.45).
        assert_eq!(m.counts().cut, 15);
    }
}
