//! The canonical digest of a validated mission: SHA-256 over a documented byte encoding of
//! everything value iteration reads, so a policy can tell whether it was planned for this
//! mission.
//!
//! # Encoding (version 1)
//! Numbers are little-endian; an `f64` is its IEEE-754 bits with `-0.0` written as `+0.0`; a
//! count is a `u64`. In order:
//!
//! 1. the 24 bytes `leeway-mission-digest-v1`;
//! 2. grid: for the axes x, y, ψ, ψ̇: `lo`, `hi` (f64), `n` (u64);
//! 3. vehicle: `alpha_deg_s2`, `a_h`, `period_s`, `v_x0` (f64);
//! 4. terrain: tag `0u8` analytic: `base`, `slope_x`, `slope_y`, `x0`, `y0`, hill count, and
//!    per hill `x`, `y`, `radius`, `height`; or tag `1u8` raster: rows, columns (u64), cell
//!    size, local `x`, `y` of the south-west centre, then every height in local order (row
//!    0 the southernmost). The raster's *values* count, not its file name;
//! 5. destination `x`, `y`;
//! 6. obstacle count, and per obstacle tag `0u8` circle `x`, `y`, `radius`, or tag `1u8`
//!    polygon: vertex count and the vertices `x`, `y`, in file order;
//! 7. rewards `goal`, `out`, `obstacle`, `steep`, then `gamma`, `epsilon`;
//! 8. only when `rewards.steep_rule` is not `"paper"`: tag `1u8` climb or `2u8` both, then
//!    `vehicle.climb_mps` (f64);
//! 9. only when the plan's displacement model has a yaw-rate lag (`vehicle.yaw_lag_s`: the
//!    mission's `[vehicle] yaw_lag_s`, or the identified lag selected with `leeway plan
//!    --yaw-lag`, which encode alike): tag `b'L'`, then the lag (f64).
//!    Without it the encoding is the paper's model's, as before the lag existed.
//! 10. only when the displacement model has a sway gain (`vehicle.sway_per_yaw_rate`: the
//!     mission's key, or the identified one selected with `leeway plan --sway`): tag `b'S'`,
//!     then the gain (f64). Without it the encoding is as before the gain existed.
//!
//! Left out on purpose: the wind rule (one mission serves every planning wind; a policy
//! stores its own rule), the mission name, hill labels, the start points and the cruise
//! height (none of them changes the plan). Section 8 follows the same reading: under the
//! paper's rule (eqs. 12-13, the default) value iteration reads neither the rule nor the
//! climb rate, so a paper-rule mission's encoding is exactly what it was before the two keys
//! existed, and every digest a policy already holds stays valid; a climb-rule mission has
//! the section, so its digest differs from the same mission under the paper's rule. Because
//! the encoding is of validated values, the TOML's formatting, key order and comments do not
//! matter.

use super::{Mission, Obstacle, SteepRule};
use crate::terrain::Terrain;
use sha2::{Digest, Sha256};

/// Version tag at the head of the encoding.
pub const DIGEST_TAG: &[u8; 24] = b"leeway-mission-digest-v1";

struct Enc(Sha256);

impl Enc {
    fn f(&mut self, v: f64) {
        let v = if v == 0.0 { 0.0 } else { v };
        self.0.update(v.to_bits().to_le_bytes());
    }
    fn n(&mut self, v: usize) {
        self.0.update((v as u64).to_le_bytes());
    }
    fn tag(&mut self, t: u8) {
        self.0.update([t]);
    }
}

/// SHA-256 of the encoding in the module doc.
pub fn canonical_digest(m: &Mission) -> [u8; 32] {
    let mut e = Enc(Sha256::new());
    e.0.update(DIGEST_TAG);
    for a in [m.grid.x, m.grid.y, m.grid.psi, m.grid.rate] {
        e.f(a.lo);
        e.f(a.hi);
        e.n(a.n);
    }
    let v = &m.vehicle;
    for x in [v.alpha_deg_s2, v.a_h, v.period_s, v.v_x0] {
        e.f(x);
    }
    match &m.terrain {
        Terrain::Analytic(t) => {
            e.tag(0);
            for x in [t.base, t.slope_x, t.slope_y, t.x0, t.y0] {
                e.f(x);
            }
            e.n(t.hills.len());
            for h in &t.hills {
                for x in [h.x, h.y, h.radius, h.height] {
                    e.f(x);
                }
            }
        }
        Terrain::Raster(r) => {
            e.tag(1);
            let (rows, cols) = r.shape();
            e.n(rows);
            e.n(cols);
            e.f(r.cell_size());
            let [x0, y0] = r.first_centre();
            e.f(x0);
            e.f(y0);
            for z in r.values() {
                e.f(*z);
            }
        }
    }
    e.f(m.destination[0]);
    e.f(m.destination[1]);
    e.n(m.obstacles.len());
    for o in &m.obstacles {
        match o {
            Obstacle::Circle { x, y, radius } => {
                e.tag(0);
                e.f(*x);
                e.f(*y);
                e.f(*radius);
            }
            Obstacle::Polygon { vertices } => {
                e.tag(1);
                e.n(vertices.len());
                for [x, y] in vertices {
                    e.f(*x);
                    e.f(*y);
                }
            }
        }
    }
    let r = &m.rewards;
    for x in [r.goal, r.out, r.obstacle, r.steep, r.gamma, r.epsilon] {
        e.f(x);
    }
    match r.steep_rule {
        SteepRule::Paper => {}
        SteepRule::Climb => e.tag(1),
        SteepRule::Both => e.tag(2),
    }
    if r.steep_rule.uses_climb() {
        e.f(m.vehicle.climb_mps);
    }
    displacement_model(&mut e, &m.vehicle);
    e.0.finalize().into()
}

/// Sections 9 and 10: the displacement model's options, each only when selected.
fn displacement_model(e: &mut Enc, v: &super::Vehicle) {
    if let Some(tau) = v.yaw_lag_s {
        e.tag(b'L');
        e.f(tau);
    }
    if let Some(gain) = v.sway_per_yaw_rate {
        e.tag(b'S');
        e.f(gain);
    }
}

impl Mission {
    /// SHA-256 of the plan-relevant content (see this module for the exact encoding):
    /// excludes the wind rule, the name and the starts; includes the terrain's values.
    pub fn canonical_digest(&self) -> [u8; 32] {
        canonical_digest(self)
    }
}

/// A digest as 64 lower-case hex digits.
pub fn hex(d: &[u8; 32]) -> String {
    d.iter().map(|b| format!("{b:02x}")).collect()
}
