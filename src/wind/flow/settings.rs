//! What the flow wind is asked for and held to: the mission's settings (roughness, heights,
//! the profile's datum), the solve's constants and limits, and why it fails. Plain data, in
//! its own file below the mesh, the initial profile and the solve, which all read it.

/// The roughness length of the ground when the mission does not set `wind.roughness_m`:
/// WindNinja's `grass` vegetation, 0.01 m (short grass; its `brush` is 0.43 m, `trees` 1 m).
pub const DEFAULT_ROUGHNESS_M: f64 = 0.01;

/// The stability weighting `α = α_h / α_v` of the adjustment: 1, a neutral atmosphere
/// (WindNinja's default), where horizontal and vertical changes cost the same. `α > 1`
/// (stable air) makes vertical changes dearer and the flow goes round hills; `α < 1` over.
pub const STABILITY_ALPHA: f64 = 1.0;

/// The conjugate-gradient stop: `‖D Q0 - A λ‖₂ ≤ TOLERANCE ‖D Q0‖₂`, the adjusted field's
/// net outflow a millionth of the initial field's.
pub const TOLERANCE: f64 = 1e-6;

/// The most conjugate-gradient iterations before the solve is declared not converged.
pub const MAX_ITERATIONS: usize = 5000;

/// The largest mesh the flow wind builds: 512 MiB, a quarter of a 2 GB Raspberry Pi-class
/// companion computer, which also holds the planner's model.
pub const MEMORY_LIMIT_BYTES: usize = 512 << 20;

/// Which ground the initial log profile's height is counted from (`wind.profile_datum`).
///
/// WindNinja starts from the profile over the LOCAL ground everywhere, so a site high on a
/// hill's flank starts as slow as the flat ground upwind and gains only the speed-up that
/// mass conservation forces. A CFD case's inflow (ours: OpenFOAM's `atmBoundaryLayerInlet`)
/// is the profile over the lowest ground along the inlet, so air high on the flank comes from
/// higher, faster layers of the incoming boundary layer; [`ProfileDatum::Inflow`] starts the
/// adjustment from that.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProfileDatum {
    /// Height above the local ground (WindNinja's initialisation): `"local"`, the default.
    #[default]
    Local,
    /// Height above the lowest ground of the mesh's upwind edges (where the free stream comes
    /// in), never less than above the local ground: `"inflow"`.
    Inflow,
}

impl ProfileDatum {
    /// The mission file's spelling.
    pub fn key(self) -> &'static str {
        match self {
            ProfileDatum::Local => "local",
            ProfileDatum::Inflow => "inflow",
        }
    }

    /// Parses the mission file's spelling.
    pub fn parse(s: &str) -> Option<ProfileDatum> {
        match s {
            "local" => Some(ProfileDatum::Local),
            "inflow" => Some(ProfileDatum::Inflow),
            _ => None,
        }
    }
}

/// What the flow wind needs beyond the free stream: the ground's roughness and the heights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowSettings {
    /// Roughness length `z0` of the log profile, metres (`wind.roughness_m`).
    pub roughness_m: f64,
    /// Height above ground at which the free stream has the rule's speed, metres
    /// (`wind.reference_agl`, default the cruise height: the speed the blimp feels there on
    /// flat ground, which is what the in-flight wind learning measures).
    pub reference_agl: f64,
    /// Height above ground at which the planning wind is sampled (`vehicle.cruise_agl`).
    pub cruise_agl: f64,
    /// The ground the initial profile's height is counted from (`wind.profile_datum`).
    pub profile_datum: ProfileDatum,
}

/// Why a flow wind cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FlowError {
    #[error(
        "flow wind: a {nx} x {ny} x {nz} mesh of {h} m columns needs {mib:.0} MiB, more than \
         the {limit_mib} MiB limit; the mesh follows from the area and cell width of grid.x \
         and grid.y (columns of half a planning cell) and the terrain's relief (the margin): \
         plan a smaller area or coarser cells",
        mib = *bytes as f64 / (1u64 << 20) as f64,
        limit_mib = MEMORY_LIMIT_BYTES >> 20
    )]
    TooLarge {
        nx: usize,
        ny: usize,
        nz: usize,
        h: f64,
        bytes: usize,
    },
    #[error(
        "flow wind: the mass-consistent solve did not converge: relative residual {residual:.3e} \
         after {iterations} conjugate-gradient iterations (tolerance {TOLERANCE:e})"
    )]
    NotConverged { iterations: usize, residual: f64 },
    #[error("flow wind: ground {z} m at ({x}, {y}) is not below the mesh's top {top} m")]
    Ground { x: f64, y: f64, z: f64, top: f64 },
    #[error("flow wind: {name} must be {expected}, found {found}")]
    Setting {
        name: &'static str,
        expected: &'static str,
        found: f64,
    },
}
