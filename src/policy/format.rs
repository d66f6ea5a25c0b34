//! The policy file's byte layout, version 4. All numbers little-endian; `f64` is IEEE 754
//! binary64, `u32`/`u64` unsigned.
//!
//! ```text
//! offset  size      field
//! 0       8         magic "LEEWAYPL"
//! 8       4         format version u32 (= 4)
//! 12      8         total file length u64, checksum included
//! 20      32        SHA-256 digest of the canonical mission
//! 52      80        grid: x, y, ψ (°), ψ̇ (°/s) axes, each lo f64, hi f64, n u32
//! 132     40        vehicle: alpha_deg_s2, a_h, period_s, v_x0, cruise_agl (f64)
//! 172     48        rewards: goal, out, obstacle, steep, gamma, epsilon (f64)
//! 220     17        wind rule: kind u8 (0 given per-cell field, 1 uniform, 2 terrain, 3 flow),
//!                   speed f64 (m/s), towards_deg f64 (0 for kind 0)
//! 237     29        solver: scheme u8 (0 Jacobi, 1 Gauss-Seidel), blocks u32 (0 for Jacobi),
//!                   epsilon f64, max_sweeps u32, sweeps u32, final residual f64
//! 266     8         goal x-y cell: ix u32, iy u32
//! 274     9         steepness: vehicle.climb_mps f64 (m/s), rewards.steep_rule u8
//!                   (0 paper, 1 climb, 2 both)
//! 283     1         vertical wind: u8, 0 none (a horizontal wind), 1 the w section follows
//! 284     2         solver values u8 (0 f64, 1 f32: the number type the sweeps stored the
//!                   values in), sweep order u8 (0 alternating, 1 from the goal)
//! 286     16·nx·ny  designated wind per x-y cell [fx, fy] f64, order ix*ny + iy
//! ...     8·nx·ny   only with vertical wind 1: its vertical part w (m/s, up) per x-y cell
//!                   f64, same order
//! ...     nx·ny     obstacle mask per x-y cell, u8 0 or 1
//! ...     8·N       V(s) f64, state-index order, N = nx·ny·nψ·nψ̇
//! ...     N         action i8 (-1, 0, +1), state-index order
//! end-4   4         CRC-32 (IEEE) of every byte before it
//! ```
//!
//! The vertical wind is what the flight needs to judge the climb check as the plan did: the
//! daemon's decisions, its replans for a new destination and the eval's flights read it from
//! here (they have the policy, not the wind rule's inputs). The paper's rules (kinds 1 and 2)
//! are horizontal and are written with vertical wind 0, so their files grow by one byte and
//! nothing else; a flow policy (kind 3) carries its w. The section is absent rather than zero
//! so that "no vertical wind" and "a vertical wind that happens to be 0" stay two things, each
//! with one encoding.
//!
//! The solver's record (scheme, blocks, ε, sweep limit, values, order) is what a replan in
//! flight plans with ([`crate::replan`] reuses `PolicyMeta::solver`), so a policy planned
//! with `f32` values or another order is replanned the same way; the checksum covers it like
//! every other byte.
//!
//! Older versions are read, and written back as version 4:
//! - Version 3 is version 4 without the solver's values and order bytes (the per-cell
//!   sections start at 284). Every version-3 policy was planned with `f64` values in the
//!   alternating order (the only ones then), and is read so.
//! - Version 2 is version 3 without the vertical-wind byte and section (the per-cell sections
//!   start at 283). It is read as a horizontal wind. For kinds 0-2 that is what it was
//!   planned with. A version-2 flow policy (kind 3, written after the flow rule landed and
//!   before this version) was planned with a w it did not store: it is read with w = 0, as it
//!   was flown then, and [`super::info`] says so (re-plan it to carry its w).
//! - Version 1 is version 2 without the steepness block (the per-cell sections start at 274).
//!   It was written before the climb check existed, so every version-1 policy was planned with
//!   the paper's rule; it is read with `steep_rule` paper and `climb_mps` at its default
//!   ([`crate::mission::Vehicle::DEFAULT_CLIMB_MPS`], which the paper's rule does not read).
//!
//! [`PolicyMeta::format_version`] says which version a policy was read in. Any other version
//! is refused naming it and the versions this build reads (bytes 8-11).
//!
//! CRC-32 detects every error of up to three bits in files up to 11 KiB and any burst up to 32
//! bits; beyond that a random corruption passes with probability 2⁻³². The checksum guards
//! against storage and transfer damage, not against tampering (the digest binds the policy to
//! its mission).

use super::error::PolicyError;
use super::table::{Policy, PolicyMeta};
use crate::grid::{Axis, Grid};
use crate::mdp::solve::{Scheme, SolverSettings, SweepOrder, Values};
use crate::mission::{Rewards, SteepRule, Vehicle};
use crate::wind::WindRule;

pub const MAGIC: [u8; 8] = *b"LEEWAYPL";
/// The version this build writes.
pub use super::table::VERSION;
/// The oldest version this build reads.
pub const OLDEST_VERSION: u32 = 1;
/// Bytes before the per-cell sections (version 4).
pub const HEADER_LEN: usize = 286;
/// Bytes before the per-cell sections in version 3 (no solver values and order bytes).
pub const HEADER_LEN_V3: usize = 284;
/// Bytes before the per-cell sections in version 2 (no vertical-wind byte).
pub const HEADER_LEN_V2: usize = 283;
/// Bytes before the per-cell sections in version 1 (no steepness block).
pub const HEADER_LEN_V1: usize = 274;
/// Magic, version and length: what must be readable to say anything about a file.
pub const PREAMBLE_LEN: usize = 20;
pub const CHECKSUM_LEN: usize = 4;

/// File length for a grid with `xy` x-y cells and `n` states, with or without the vertical
/// wind section.
pub fn file_len(xy: usize, n: usize, vertical: bool) -> usize {
    HEADER_LEN + (17 + if vertical { 8 } else { 0 }) * xy + 9 * n + CHECKSUM_LEN
}

/// The header length of a version this build reads.
fn header_len(version: u32) -> usize {
    match version {
        1 => HEADER_LEN_V1,
        2 => HEADER_LEN_V2,
        3 => HEADER_LEN_V3,
        _ => HEADER_LEN,
    }
}

/// Serialise a policy into its file bytes.
pub fn encode(p: &Policy) -> Vec<u8> {
    let g = &p.meta.grid;
    let vertical = !p.vertical.is_empty();
    let len = file_len(g.xy_len(), g.len(), vertical);
    let mut b = Vec::with_capacity(len);
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(len as u64).to_le_bytes());
    b.extend_from_slice(&p.meta.mission_digest);
    for a in [g.x, g.y, g.psi, g.rate] {
        b.extend_from_slice(&a.lo.to_le_bytes());
        b.extend_from_slice(&a.hi.to_le_bytes());
        b.extend_from_slice(&(a.n as u32).to_le_bytes());
    }
    let v = &p.meta.vehicle;
    for x in [v.alpha_deg_s2, v.a_h, v.period_s, v.v_x0, v.cruise_agl] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    let r = &p.meta.rewards;
    for x in [r.goal, r.out, r.obstacle, r.steep, r.gamma, r.epsilon] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    let (kind, speed, towards) = match p.meta.wind_rule {
        None => (0u8, 0.0, 0.0),
        Some(WindRule::Uniform { speed, towards_deg }) => (1, speed, towards_deg),
        Some(WindRule::Terrain { speed, towards_deg }) => (2, speed, towards_deg),
        Some(WindRule::Flow { speed, towards_deg }) => (3, speed, towards_deg),
    };
    b.push(kind);
    b.extend_from_slice(&f64::to_le_bytes(speed));
    b.extend_from_slice(&f64::to_le_bytes(towards));
    let s = &p.meta.solver;
    let (scheme, blocks) = match s.scheme {
        Scheme::Jacobi => (0u8, 0u32),
        Scheme::GaussSeidel { blocks } => (1, blocks),
    };
    b.push(scheme);
    b.extend_from_slice(&blocks.to_le_bytes());
    b.extend_from_slice(&s.epsilon.to_le_bytes());
    b.extend_from_slice(&s.max_sweeps.to_le_bytes());
    b.extend_from_slice(&p.meta.sweeps.to_le_bytes());
    b.extend_from_slice(&p.meta.residual.to_le_bytes());
    b.extend_from_slice(&(p.meta.goal_xy.0 as u32).to_le_bytes());
    b.extend_from_slice(&(p.meta.goal_xy.1 as u32).to_le_bytes());
    b.extend_from_slice(&v.climb_mps.to_le_bytes());
    b.push(match r.steep_rule {
        SteepRule::Paper => 0,
        SteepRule::Climb => 1,
        SteepRule::Both => 2,
    });
    b.push(u8::from(vertical));
    b.push(match s.values {
        Values::F64 => 0,
        Values::F32 => 1,
    });
    b.push(match s.order {
        SweepOrder::Alternating => 0,
        SweepOrder::FromGoal => 1,
    });
    debug_assert_eq!(b.len(), HEADER_LEN);
    for f in &p.wind {
        b.extend_from_slice(&f[0].to_le_bytes());
        b.extend_from_slice(&f[1].to_le_bytes());
    }
    for w in &p.vertical {
        b.extend_from_slice(&w.to_le_bytes());
    }
    b.extend(p.blocked.iter().map(|&x| x as u8));
    for v in &p.values {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend(p.actions.iter().map(|&a| a as u8));
    let crc = crc32fast::hash(&b);
    b.extend_from_slice(&crc.to_le_bytes());
    debug_assert_eq!(b.len(), len);
    b
}

/// A cursor over the checked bytes that names the field it fails on.
struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take(&mut self, n: usize, field: &'static str) -> Result<&[u8], PolicyError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or(PolicyError::Malformed {
            field,
            offset: self.at,
            reason: "the file ends inside this field".into(),
        })?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u8(&mut self, field: &'static str) -> Result<u8, PolicyError> {
        Ok(self.take(1, field)?[0])
    }
    fn u32(&mut self, field: &'static str) -> Result<u32, PolicyError> {
        Ok(u32::from_le_bytes(
            self.take(4, field)?.try_into().expect("4 bytes"),
        ))
    }
    fn f64(&mut self, field: &'static str) -> Result<f64, PolicyError> {
        let at = self.at;
        let v = f64::from_le_bytes(self.take(8, field)?.try_into().expect("8 bytes"));
        if v.is_finite() {
            Ok(v)
        } else {
            Err(malformed(
                field,
                at,
                format!("expected a finite number, found {v}"),
            ))
        }
    }
}

fn malformed(field: &'static str, offset: usize, reason: String) -> PolicyError {
    PolicyError::Malformed {
        field,
        offset,
        reason,
    }
}

/// Check the preamble, the length and the checksum, then parse. `bytes` is the whole file.
pub fn decode(bytes: &[u8]) -> Result<Policy, PolicyError> {
    if bytes.len() < PREAMBLE_LEN {
        if !MAGIC.starts_with(&bytes[..bytes.len().min(8)]) {
            return Err(PolicyError::BadMagic);
        }
        return Err(PolicyError::Truncated {
            expected: PREAMBLE_LEN as u64,
            found: bytes.len() as u64,
        });
    }
    if bytes[..8] != MAGIC {
        return Err(PolicyError::BadMagic);
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if !(OLDEST_VERSION..=VERSION).contains(&version) {
        return Err(PolicyError::UnsupportedVersion {
            found: version,
            oldest: OLDEST_VERSION,
            newest: VERSION,
        });
    }
    let header_len = header_len(version);
    let stated = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
    let found = bytes.len() as u64;
    if found < stated {
        return Err(PolicyError::Truncated {
            expected: stated,
            found,
        });
    }
    if found > stated {
        return Err(PolicyError::TrailingBytes {
            expected: stated,
            found,
        });
    }
    if bytes.len() < header_len + CHECKSUM_LEN {
        return Err(malformed(
            "length",
            12,
            format!("{stated} bytes is shorter than the {header_len}-byte header"),
        ));
    }
    let (body, tail) = bytes.split_at(bytes.len() - CHECKSUM_LEN);
    let stored = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
    let computed = crc32fast::hash(body);
    if stored != computed {
        return Err(PolicyError::ChecksumMismatch { stored, computed });
    }
    parse(body, version, header_len)
}

/// The solver's values and order bytes (version 4).
fn solver_choice(r: &mut Reader) -> Result<(Values, SweepOrder), PolicyError> {
    let at = r.at;
    let values = match r.u8("solver values")? {
        0 => Values::F64,
        1 => Values::F32,
        k => {
            return Err(malformed(
                "solver values",
                at,
                format!("expected 0 (f64) or 1 (f32), found {k}"),
            ))
        }
    };
    let at = r.at;
    let order = match r.u8("sweep order")? {
        0 => SweepOrder::Alternating,
        1 => SweepOrder::FromGoal,
        k => {
            return Err(malformed(
                "sweep order",
                at,
                format!("expected 0 (alternating) or 1 (from the goal), found {k}"),
            ))
        }
    };
    Ok((values, order))
}

fn parse(body: &[u8], version: u32, header_len: usize) -> Result<Policy, PolicyError> {
    let mut r = Reader { b: body, at: 20 };
    let mut mission_digest = [0u8; 32];
    mission_digest.copy_from_slice(r.take(32, "mission digest")?);
    let mut axes = [Axis {
        lo: 0.0,
        hi: 1.0,
        n: 1,
    }; 4];
    for (a, name) in axes
        .iter_mut()
        .zip(["grid.x", "grid.y", "grid.psi", "grid.rate"])
    {
        let at = r.at;
        let lo = r.f64(name)?;
        let hi = r.f64(name)?;
        let n = r.u32(name)? as usize;
        if !(lo < hi && n > 0) {
            return Err(malformed(
                name,
                at,
                format!("expected lo < hi and n > 0, found lo = {lo}, hi = {hi}, n = {n}"),
            ));
        }
        *a = Axis { lo, hi, n };
    }
    let grid = Grid {
        x: axes[0],
        y: axes[1],
        psi: axes[2],
        rate: axes[3],
    };
    // Four u32 counts: their product fits a u128, nine times it may not (checked; an
    // overflowing grid needs more bytes than any file has).
    let states =
        (grid.x.n as u128) * (grid.y.n as u128) * (grid.psi.n as u128) * (grid.rate.n as u128);
    let xy = (grid.x.n as u128) * (grid.y.n as u128);
    // Version 3's vertical-wind byte says whether the w section is there; it is read before
    // the length check it sizes (the header is known to be in the file).
    let vertical = match version {
        1 | 2 => false,
        _ => match body[HEADER_LEN_V2] {
            0 => false,
            1 => true,
            k => {
                return Err(malformed(
                    "vertical wind",
                    HEADER_LEN_V2,
                    format!("expected 0 (none) or 1 (a w section follows), found {k}"),
                ))
            }
        },
    };
    let per_xy = if vertical { 25 } else { 17 };
    let expected = states
        .checked_mul(9)
        .and_then(|v| v.checked_add(header_len as u128 + per_xy * xy))
        .unwrap_or(u128::MAX);
    if expected != body.len() as u128 {
        return Err(malformed(
            "grid",
            52,
            format!(
                "a {} x {} x {} x {} grid needs {} bytes before the checksum, the file has {}",
                grid.x.n,
                grid.y.n,
                grid.psi.n,
                grid.rate.n,
                expected,
                body.len()
            ),
        ));
    }
    // The length check above bounds the grid by the file: this fits a usize.
    let xy = grid.x.n * grid.y.n;
    let mut vehicle = Vehicle {
        alpha_deg_s2: r.f64("vehicle.alpha_deg_s2")?,
        a_h: r.f64("vehicle.a_h")?,
        period_s: r.f64("vehicle.period_s")?,
        v_x0: r.f64("vehicle.v_x0")?,
        cruise_agl: r.f64("vehicle.cruise_agl")?,
        // Read from the steepness block below (version 2); version 1 keeps the default.
        climb_mps: Vehicle::DEFAULT_CLIMB_MPS,
        // A policy file holds the paper's displacement model's vehicle (a lagged plan's τ
        // and a swaying plan's gain are in its mission digest, not in the file).
        yaw_lag_s: None,
        sway_per_yaw_rate: None,
    };
    let mut rewards = Rewards {
        goal: r.f64("rewards.goal")?,
        out: r.f64("rewards.out")?,
        obstacle: r.f64("rewards.obstacle")?,
        steep: r.f64("rewards.steep")?,
        gamma: r.f64("rewards.gamma")?,
        epsilon: r.f64("rewards.epsilon")?,
        steep_rule: SteepRule::Paper,
    };
    let at = r.at;
    let kind = r.u8("wind rule")?;
    let speed = r.f64("wind rule speed")?;
    let towards_deg = r.f64("wind rule direction")?;
    let wind_rule = match kind {
        // What `encode` writes for a per-cell field. Anything else would load as the same
        // policy as this and re-encode to other bytes (found by the `policy` fuzz target).
        0 if speed.to_bits() != 0 || towards_deg.to_bits() != 0 => {
            return Err(malformed(
                "wind rule",
                at,
                format!(
                    "kind 0 (a given per-cell field) has no speed or direction, found \
                     {speed} m/s towards {towards_deg} deg"
                ),
            ))
        }
        0 => None,
        1 => Some(WindRule::Uniform { speed, towards_deg }),
        2 => Some(WindRule::Terrain { speed, towards_deg }),
        3 => Some(WindRule::Flow { speed, towards_deg }),
        k => {
            return Err(malformed(
                "wind rule",
                at,
                format!("expected kind 0, 1, 2 or 3, found {k}"),
            ))
        }
    };
    let at = r.at;
    let scheme = r.u8("solver scheme")?;
    let blocks = r.u32("solver blocks")?;
    let scheme = match scheme {
        // Jacobi has no blocks: `encode` writes 0, and a file with others would load as the
        // same policy and re-encode differently (found by the `policy` fuzz target).
        0 if blocks != 0 => {
            return Err(malformed(
                "solver blocks",
                at + 1,
                format!("expected 0 for the Jacobi scheme, found {blocks}"),
            ))
        }
        0 => Scheme::Jacobi,
        1 => Scheme::GaussSeidel { blocks },
        k => {
            return Err(malformed(
                "solver scheme",
                at,
                format!("expected 0 or 1, found {k}"),
            ))
        }
    };
    let mut solver = SolverSettings {
        scheme,
        epsilon: r.f64("solver epsilon")?,
        max_sweeps: r.u32("solver max_sweeps")?,
        // Read from the solver's values and order bytes below (version 4); older versions
        // keep these, the only ones before.
        values: Values::F64,
        order: SweepOrder::Alternating,
    };
    let sweeps = r.u32("sweeps")?;
    let residual = r.f64("residual")?;
    let at = r.at;
    let goal_xy = (r.u32("goal cell")? as usize, r.u32("goal cell")? as usize);
    if goal_xy.0 >= grid.x.n || goal_xy.1 >= grid.y.n {
        return Err(malformed(
            "goal cell",
            at,
            format!("({}, {}) is outside the grid", goal_xy.0, goal_xy.1),
        ));
    }
    if version >= 2 {
        let at = r.at;
        vehicle.climb_mps = r.f64("vehicle.climb_mps")?;
        if vehicle.climb_mps <= 0.0 {
            return Err(malformed(
                "vehicle.climb_mps",
                at,
                format!("expected a climb rate > 0 m/s, found {}", vehicle.climb_mps),
            ));
        }
        let at = r.at;
        rewards.steep_rule = match r.u8("rewards.steep_rule")? {
            0 => SteepRule::Paper,
            1 => SteepRule::Climb,
            2 => SteepRule::Both,
            k => {
                return Err(malformed(
                    "rewards.steep_rule",
                    at,
                    format!("expected 0 (paper), 1 (climb) or 2 (both), found {k}"),
                ))
            }
        };
    }
    if version >= 3 {
        r.u8("vertical wind")?; // checked above
    }
    if version >= 4 {
        (solver.values, solver.order) = solver_choice(&mut r)?;
    }
    let mut wind = Vec::with_capacity(xy);
    for _ in 0..xy {
        wind.push([r.f64("wind")?, r.f64("wind")?]);
    }
    let mut vertical_wind = Vec::with_capacity(if vertical { xy } else { 0 });
    if vertical {
        for _ in 0..xy {
            vertical_wind.push(r.f64("vertical wind w")?);
        }
    }
    let at = r.at;
    let mask = r.take(xy, "obstacle mask")?;
    if let Some(i) = mask.iter().position(|&m| m > 1) {
        return Err(malformed(
            "obstacle mask",
            at + i,
            format!("expected 0 or 1, found {}", mask[i]),
        ));
    }
    let blocked = mask.iter().map(|&m| m == 1).collect();
    let at = r.at;
    let raw = r.take(8 * states as usize, "values")?;
    let mut values = Vec::with_capacity(states as usize);
    for (i, c) in raw.chunks_exact(8).enumerate() {
        let v = f64::from_le_bytes(c.try_into().expect("8 bytes"));
        if !v.is_finite() {
            return Err(malformed(
                "values",
                at + 8 * i,
                format!("expected a finite value, found {v}"),
            ));
        }
        values.push(v);
    }
    let at = r.at;
    let raw = r.take(states as usize, "actions")?;
    if let Some(i) = raw.iter().position(|&a| !matches!(a as i8, -1..=1)) {
        return Err(malformed(
            "actions",
            at + i,
            format!("expected -1, 0 or 1, found {}", raw[i] as i8),
        ));
    }
    let actions = raw.iter().map(|&a| a as i8).collect();
    Ok(Policy {
        meta: PolicyMeta {
            format_version: version,
            mission_digest,
            grid,
            vehicle,
            rewards,
            wind_rule,
            solver,
            sweeps,
            residual,
            goal_xy,
        },
        wind,
        vertical: vertical_wind,
        blocked,
        values,
        actions,
    })
}
