//! Speed of one datagram through `UdpLink::recv` on loopback: a plain socket sends a
//! telemetry datagram (three frames) and the link receives and parses it, on a current-thread
//! runtime as the lockstep eval runs it. A lockstep flight moves a few such datagrams every
//! simulated 0.1 s period, so their cost bounds how far above real time the daemon-in-the-loop
//! eval can go (docs/performance.md). What this measures beyond the kernel's two system calls:
//! the receive buffer (read into spare capacity, never zeroed) and the frame parser.

use criterion::{criterion_group, criterion_main, Criterion};
use leeway::link::frame::encode;
use leeway::link::{Address, LinkConfig, UdpLink};
use std::hint::black_box;
use std::net::UdpSocket;

#[path = "fixtures/telemetry.rs"]
mod telemetry;

/// One datagram of the three telemetry frames.
fn datagram() -> Vec<u8> {
    telemetry::messages()
        .iter()
        .flat_map(|m| encode(telemetry::header(), m, None))
        .collect()
}

fn bench(c: &mut Criterion) {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .expect("runtime");
    let address: Address = "udpin:127.0.0.1:0".parse().expect("address");
    let link = rt
        .block_on(UdpLink::open(&address, LinkConfig::new(255, 190)))
        .expect("bind the link on loopback");
    let to = link.local_addr().expect("local address");
    let sender = UdpSocket::bind("127.0.0.1:0").expect("bind the sender on loopback");
    let datagram = datagram();
    c.bench_function("udp recv of a 3-frame datagram", |b| {
        b.iter(|| {
            sender.send_to(&datagram, to).expect("send on loopback");
            let got = rt.block_on(link.recv()).expect("receive");
            black_box(got.frames.len())
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
