//! The bodies of the coverage-guided fuzz targets (`fuzz/`, cargo-fuzz on nightly), kept here
//! as plain functions so the stable test `tests/fuzz_corpora.rs` replays every committed corpus
//! file through exactly the code the fuzzer ran. Each takes arbitrary bytes, must never panic,
//! hang or allocate more than the bytes justify, and checks what the parser promises (the
//! stream reassembler agrees with the datagram parser, a frame re-parses to itself).
//!
//! A fuzzer cannot guess a CRC or a SHA-256 signature, so the frame and policy targets also
//! parse a *fixed-up* copy of the input: checksums recomputed (and, with a key, signatures
//! computed with that key) wherever the bytes look like a frame, so the mutations reach the
//! payload decoders, the signature and replay checks and the policy body instead of dying at
//! the checksum. The wind-field reader lives in `leeway-sitl`; its target calls
//! `leeway_sitl::wind::vtk::parse` directly.

use crate::daemon::config::{self, FlyConfig};
use crate::daemon::gcs::{self, Request, Route};
use crate::daemon::mission_protocol::Refusal;
use crate::daemon::params::Tunables;
use crate::link::dialect::{MavMessage, MavMissionResult};
use crate::link::frame::{parse_datagram, Content, Frame, ParseCounts, StreamParser, MAX_FRAME};
use crate::link::Signing;
use crate::pilot::frames::FrameMap;
use mavlink::{MAVLinkV2MessageRaw, Message};
use std::path::Path;

/// The key of the signed frame target (and of its seed frames).
pub const KEY: [u8; 32] = [0x5a; 32];

/// MAVLink frame parser without signing: the bytes as they are, then with checksums fixed up.
pub fn frame_unsigned(data: &[u8]) {
    datagram_and_stream(data, None);
    let fixed = fix_frames(data, None);
    datagram_and_stream(&fixed, None);
}

/// MAVLink frame parser with a signing key: the bytes as they are (every frame must be
/// refused or carry a good signature), then with checksums and signatures fixed up (the
/// timestamps stay the input's, offset to lie around now, so replays and stale timestamps
/// are exercised).
pub fn frame_signed(data: &[u8]) {
    datagram_and_stream(data, Some(&KEY));
    let fixed = fix_frames(data, Some(&KEY));
    datagram_and_stream(&fixed, Some(&KEY));
}

/// Parse `data` as one datagram and, with a fresh signing state, as a stream cut into reads
/// of lengths taken from the data itself; both must find the same frames and counts.
fn datagram_and_stream(data: &[u8], key: Option<&[u8; 32]>) {
    let signing = key.map(|k| Signing::new(*k, 0));
    let (frames, counts) = parse_datagram(data, signing.as_ref());
    check_frames(&frames, &counts, data.len(), key.is_some());

    let signing = key.map(|k| Signing::new(*k, 0));
    let mut parser = StreamParser::new();
    let mut got = Vec::new();
    let mut total = ParseCounts::default();
    let mut rest = data;
    let mut k = 0usize;
    while !rest.is_empty() {
        // Read lengths 1..=64 from the bytes themselves: deterministic, and varied.
        let n = (usize::from(data[k % data.len()]) % 64 + 1).min(rest.len());
        k += 1;
        let (f, c) = parser.push(&rest[..n], signing.as_ref());
        assert!(
            parser.pending() < 2 * MAX_FRAME,
            "{} held back",
            parser.pending()
        );
        got.extend(f);
        total.add(&c);
        rest = &rest[n..];
    }
    let (f, c) = parser.finish(signing.as_ref());
    got.extend(f);
    total.add(&c);
    assert_eq!(parser.pending(), 0);
    let raw = |fs: &[Frame]| {
        fs.iter()
            .map(|f| (f.raw.clone(), f.signed))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        raw(&got),
        raw(&frames),
        "stream and datagram parsers disagree on the frames"
    );
    assert_eq!(
        total, counts,
        "stream and datagram parsers disagree on the counts"
    );
}

fn check_frames(frames: &[Frame], counts: &ParseCounts, len: usize, signed: bool) {
    assert_eq!(counts.frames, frames.len() as u64);
    assert!(frames.iter().map(|f| f.raw.len()).sum::<usize>() <= len);
    for f in frames {
        assert!(f.raw.len() <= MAX_FRAME);
        assert!(!signed || f.signed, "an unsigned frame passed with a key");
        // Without signing state, a frame's own bytes are exactly that frame again.
        let (again, _) = parse_datagram(&f.raw, None);
        assert_eq!(
            again.len(),
            1,
            "a frame's bytes do not re-parse to one frame"
        );
        // (Bytes, not contents: a float payload may hold NaN, which equals nothing.)
        assert_eq!(again[0].raw, f.raw);
        assert_eq!(again[0].header, f.header);
    }
}

/// A copy of `data` in which every place that looks like a frame start with room for its
/// length gets a correct checksum (and, with `key`, a correct signature when it is flagged
/// signed), the next frame looked for right after it.
pub fn fix_frames(data: &[u8], key: Option<&[u8; 32]>) -> Vec<u8> {
    let mut out = data.to_vec();
    let now = now_timestamp();
    let mut i = 0;
    while i + 2 <= out.len() {
        let (header, v2) = match out[i] {
            0xFD => (10, true),
            0xFE => (6, false),
            _ => {
                i += 1;
                continue;
            }
        };
        let len = usize::from(out[i + 1]);
        if i + header > out.len() {
            break;
        }
        let signed = v2 && out[i + 2] & 1 != 0;
        let crc_end = header + len;
        let total = crc_end + 2 + if signed { 13 } else { 0 };
        if i + total > out.len() {
            i += 1;
            continue;
        }
        let f = &mut out[i..i + total];
        let msg_id = if v2 {
            u32::from_le_bytes([f[7], f[8], f[9], 0])
        } else {
            u32::from(f[5])
        };
        let crc = mavlink::calculate_crc(&f[1..crc_end], MavMessage::extra_crc(msg_id));
        f[crc_end..crc_end + 2].copy_from_slice(&crc.to_le_bytes());
        if signed {
            if let Some(key) = key {
                sign_in_place(f, key, now);
            }
        }
        i += total;
    }
    out
}

/// Sign the whole signed v2 frame `f` with `key`; its timestamp's low 4 bytes, read as a
/// signed offset in ticks (10 µs) from `now`, are replaced by that time (6 bytes), so fresh,
/// stale, future and repeated timestamps all occur.
fn sign_in_place(f: &mut [u8], key: &[u8; 32], now: u64) {
    let n = f.len();
    let ts = &mut f[n - 12..n - 6];
    let mut offset = i64::from(i32::from_le_bytes([ts[0], ts[1], ts[2], ts[3]]));
    // The crate refuses a new stream's first timestamp over 60 s old against its own clock,
    // read again at each check: keep clear of that edge (older than 30 s becomes older than
    // 90 s) so the datagram and stream parses see the same verdicts.
    if offset < -3_000_000 {
        offset -= 6_000_000;
    }
    let t = now.saturating_add_signed(offset) & 0xffff_ffff_ffff;
    ts.copy_from_slice(&t.to_le_bytes()[..6]);
    let mut raw = MAVLinkV2MessageRaw::new();
    raw.as_mut_slice()[..n].copy_from_slice(f);
    let mut sig = [0u8; 6];
    raw.calculate_signature(key, &mut sig);
    f[n - 6..].copy_from_slice(&sig);
}

/// The MAVLink signing clock (10 µs ticks since 2015-01-01), as the crate reads it.
fn now_timestamp() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_micros())
        .unwrap_or(0);
    (us.saturating_sub(1_420_070_400_000_000) / 10) as u64
}

/// Mission TOML parser and checker (a relative `terrain.file` resolves under `mission/`).
pub fn mission(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let origin = Path::new(env!("CARGO_MANIFEST_DIR")).join("mission/fuzz.toml");
    if let Ok(m) = crate::mission::parse(text, &origin) {
        let _ = m.canonical_digest();
        let _ = m.goal_cell();
        // A valid mission may have 10^8 cells (planning it is the user's choice, not a bug):
        // the per-cell map only for grids a fuzzer can afford.
        if m.grid.x.n * m.grid.y.n <= 1 << 16 {
            let _ = m.obstacle_cells();
        }
    }
}

/// The memory and the loop steps the `plan_step` target lets a mission use: small, so that
/// an execution stays in milliseconds.
pub const PLAN_STEP_MEMORY: u64 = 8 << 20;
/// See [`PLAN_STEP_MEMORY`].
pub const PLAN_STEP_STEPS: u64 = 2_000_000;

/// A mission through `check`, its budget and the first step of `plan`: parsed and checked
/// within [`PLAN_STEP_MEMORY`], its budget computed and checked (and [`PLAN_STEP_STEPS`]),
/// then, when it fits, the problem built, the model built and one sweep of value iteration
/// run; the model must hold no more than the budget said. Not only the syntax: what the
/// values imply (nodes, sub-steps, samples, transitions) is exercised too.
pub fn plan_step(data: &[u8]) {
    use crate::mission::budget::{Budget, Plan};
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let origin = Path::new(env!("CARGO_MANIFEST_DIR")).join("mission/fuzz.toml");
    let Ok(m) = crate::mission::parse_within(text, &origin, PLAN_STEP_MEMORY) else {
        return;
    };
    let settings = crate::mdp::SolverSettings::new(m.rewards.epsilon);
    let budget = Budget::of_mission(&m, None, &settings);
    let _ = budget.table(PLAN_STEP_MEMORY);
    let plan = Plan::of(&m, None, &settings);
    if budget
        .check_within(PLAN_STEP_MEMORY, PLAN_STEP_STEPS, Some(&plan))
        .is_err()
    {
        return;
    }
    let _ = crate::cli::check::summary(&m, &origin, None);
    // A flow wind whose mesh is too large or whose solve does not converge is refused.
    let Ok(tables) = crate::mdp::MissionTables::new(&m, None) else {
        return;
    };
    let problem = crate::mdp::Problem::from_mission(&m, &tables)
        .expect("a checked mission within its budget makes a problem");
    let model = crate::mdp::Model::build(&problem);
    assert!(
        model.heap_bytes() as u64 <= budget.bytes(),
        "the model holds {} bytes, the budget said {}",
        model.heap_bytes(),
        budget.bytes()
    );
    let mut vi = crate::mdp::ValueIteration::init(&model, settings);
    let _ = vi.step();
}

/// Policy-file loader: the bytes as they are, then with the stated length and CRC-32 fixed up
/// (so the body parser is reached); a policy that loads re-encodes to the same bytes, or, read
/// from an older format version, to current bytes that load as the same policy.
pub fn policy(data: &[u8]) {
    let _ = crate::policy::from_bytes(data, None);
    if data.len() >= 24 {
        let mut fixed = data.to_vec();
        let n = fixed.len();
        fixed[12..20].copy_from_slice(&(n as u64).to_le_bytes());
        let crc = crc32fast::hash(&fixed[..n - 4]);
        fixed[n - 4..].copy_from_slice(&crc.to_le_bytes());
        if let Ok(p) = crate::policy::from_bytes(&fixed, None) {
            let current = crate::policy::format::VERSION;
            if p.meta.format_version == current {
                assert_eq!(
                    p.to_bytes(),
                    fixed,
                    "a loaded policy re-encodes differently"
                );
            } else {
                let q = crate::policy::from_bytes(&p.to_bytes(), None)
                    .expect("an upgraded policy loads");
                assert_eq!(q.meta.format_version, current);
                let mut old = p;
                old.meta.format_version = current;
                assert_eq!(q, old, "an upgraded policy loads as another policy");
            }
        }
    }
}

/// The daemon's config file: TOML, then the checks and defaults of [`FlyConfig::from_raw`].
pub fn fly_config(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(raw) = config::parse_toml(text, Path::new("fuzz.toml")) {
        let _ = FlyConfig::from_raw(raw);
    }
}

/// `PARAM_SET`, `PARAM_REQUEST_READ`, `COMMAND_LONG` and the rest through the pure
/// ground-station side: the first byte picks who the sender is, whether a flight is under
/// way, which frames the mission protocol can place points in (a site or none, the flight
/// controller's frame checked or not) and whether the daemon's check accepts an uploaded
/// point; the rest is parsed as a datagram (checksums fixed up) and each message routed, its
/// parameter set or read answered, as the daemon does. A refused `PARAM_SET` changes nothing.
pub fn gcs(data: &[u8]) {
    let Some((&sel, rest)) = data.split_first() else {
        return;
    };
    let may_change = sel & 1 != 0;
    let flying = sel & 2 != 0;
    let system_id = 1 + (sel >> 2 & 3);
    let mut t = fuzz_tunables();
    let (frames, _) = parse_datagram(&fix_frames(rest, None), None);
    // The mission protocol sees every mission message routed to us, on a clock that moves.
    let mut proto = crate::daemon::mission_protocol::MissionProtocol::default();
    let accept = sel & 0x40 == 0;
    let current = fuzz_current(sel);
    for (k, f) in frames.into_iter().enumerate() {
        let Content::Message(msg) = &f.content else {
            continue;
        };
        let _ = gcs::takeover(msg, &f.header, system_id);
        let _ = gcs::is_read_only(msg);
        let request = match gcs::route_from(msg, system_id, may_change) {
            Route::Ours(r) | Route::Both(r) => r,
            Route::Forward | Route::Dropped => continue,
        };
        // A destination addressed to the vehicle, as the daemon takes it while it flies.
        let request = match request {
            Request::Vehicle(m) => gcs::claimed(&m),
            r => r,
        };
        match request {
            Request::ParamSet(name, value) => {
                let before = t;
                match t.set(&name, value, flying) {
                    Ok(i) => {
                        assert!(gcs::param_value(&t, i).is_some());
                    }
                    Err(_) => assert_eq!(t, before, "a refused PARAM_SET changed a value"),
                }
            }
            Request::ParamRead(Ok(i)) => {
                let _ = gcs::param_value(&t, i);
            }
            Request::ParamRead(Err(name)) => {
                if let Some(i) = Tunables::index(&name) {
                    assert!(gcs::param_value(&t, i).is_some());
                }
            }
            Request::ParamList => {
                for i in 0..crate::daemon::params::NAMES.len() {
                    assert!(gcs::param_value(&t, i).is_some());
                }
            }
            Request::Mission(m) => {
                let peer = (f.header.system_id as u8, f.header.component_id);
                mission_message(&mut proto, k as f64 * 0.5, peer, &m, &current, accept);
            }
            Request::Reposition(m) => {
                let _ = crate::daemon::mission_protocol::reposition_point(
                    &m,
                    current.site.as_ref(),
                    current.fc_frame.as_ref(),
                );
            }
            Request::Ftp(req) => {
                let _ = crate::daemon::ftp::answer(&req, (1, 1));
            }
            Request::Command(..)
            | Request::UnknownCommand(_)
            | Request::Invalid(_)
            | Request::Ping(_)
            | Request::Timesync(_)
            | Request::Unsupported(_)
            | Request::Denied(_)
            | Request::ParamSetDenied(_)
            | Request::MissionDenied
            | Request::Vehicle(_) => {}
        }
    }
}

/// The daemon's parameters as it starts: the config's defaults, the pin off at 0.4 m/s
/// towards north.
fn fuzz_tunables() -> Tunables {
    let raw = config::RawFlyConfig::with_required(
        Path::new("m.toml"),
        Path::new("p.policy"),
        "udpout:127.0.0.1:14550",
        "udpin:127.0.0.1:14551",
    );
    let config = FlyConfig::from_raw(raw).expect("the defaults check");
    config.tunables_at_start(crate::daemon::params::WindPin {
        on: false,
        speed_mps: 0.4,
        towards_deg: 0.0,
    })
}

/// What the mission protocol knows of the plan, in the daemon's four cases that the
/// selector's bits 4 and 5 pick: a site with the FC frame not (yet) checked, no site, no
/// site with the frames one, a site with the FC's EKF origin read.
fn fuzz_current(sel: u8) -> crate::daemon::mission_protocol::Current {
    let site = crate::mission::Site {
        lat_deg: 47.0,
        lon_deg: 8.0,
    };
    let origin = crate::pilot::frames::Geodetic {
        lat_deg: 47.001,
        lon_deg: 8.002,
        alt_m: 430.0,
    };
    let (site, fc_frame) = match sel >> 4 & 3 {
        0 => (Some(site), None),
        1 => (None, None),
        2 => (None, Some(FrameMap::Same)),
        _ => (Some(site), Some(FrameMap::Site { site, origin })),
    };
    crate::daemon::mission_protocol::Current {
        destination: [0.0, 0.0],
        site,
        cruise_agl: 5.0,
        fc_frame,
    }
}

/// A mission message through the protocol at `now` s, the daemon's check accepting an
/// uploaded point or refusing it; then the protocol's clock moves to `now`.
fn mission_message(
    proto: &mut crate::daemon::mission_protocol::MissionProtocol,
    now: f64,
    peer: (u8, u8),
    m: &MavMessage,
    current: &crate::daemon::mission_protocol::Current,
    accept: bool,
) {
    let _ = proto.on_message(now, peer, m, current, |_| {
        if accept {
            Ok(())
        } else {
            Err(Refusal {
                result: MavMissionResult::MAV_MISSION_DENIED,
                reason: "fuzz: refused".into(),
            })
        }
    });
    let _ = proto.tick(now);
}

/// The ESRI ASCII grid reader.
pub fn esri_ascii(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = crate::terrain::raster::Raster::parse_asc(text, Path::new("fuzz.asc"), [0.0, 0.0]);
}

/// The GeoTIFF height-raster reader.
pub fn geotiff(data: &[u8]) {
    let _ = crate::terrain::geotiff::read_geotiff_from(
        std::io::Cursor::new(data),
        Path::new("fuzz.tif"),
        [0.0, 0.0],
    );
}

/// The GeoTIFF GeoKey directory reader and the CRS it names (bytes read as little-endian
/// SHORTs, as a TIFF holds them).
pub fn geokeys(data: &[u8]) {
    let dir: Vec<u16> = data
        .chunks_exact(2)
        .map(|c| u16::from_le_bytes([c[0], c[1]]))
        .collect();
    if let Ok(keys) = crate::terrain::geokeys::GeoKeys::parse(&dir) {
        let _ = keys.crs();
    }
}

/// The `.prj` (WKT 1) reader.
pub fn prj(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = crate::terrain::prj::parse_prj(text);
    }
}
