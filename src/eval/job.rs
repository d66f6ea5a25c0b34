//! The contract between `leeway eval` and its flight workers (`leeway-sitl batch`): one JSON
//! object per line each way. The leeway package cannot link the simulator (the SITL depends on
//! leeway), so the evaluation talks to it through these plain serde types, defined once here
//! and used by both sides.
//!
//! # Jobs (stdin of the worker, one per line)
//! - `{"kind":"fly", ...}` ([`FlyJob`]): fly one policy from one start in one truth wind.
//! - `{"kind":"sample", ...}` ([`SampleJob`]): the truth wind at each x-y cell centre at a
//!   height above ground (the paper's Fig. 8, sampled through the SITL's own wind code).
//!
//! # Replies (stdout of the worker, one per job, in job order)
//! - `{"kind":"flown", ...}` ([`Flown`]), `{"kind":"sampled", ...}` ([`Sampled`]);
//! - `{"kind":"error","id":ID,"field":"seed","message":"..."}` ([`JobFailed`], a
//!   [`JobError`] on the wire) for a job that cannot run: `field` names the offending field
//!   (absent when the error is about none) and `message` says why. `id` is absent when the
//!   line was not even a JSON object. A worker never panics on a job line.
//!
//! Paths are as the worker sees them (it runs in the evaluation's working directory).

use crate::fc::FcProfile;
use crate::pilot::decision::Rule;
/// How a flight ended: the pilot's one ending type, as the replies carry it.
pub use crate::pilot::ending::Ending;
use crate::pilot::settings::RateSource;
use crate::wind::truth::TruthWind;
use crate::wind::weight::AirDataUse;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::PathBuf;

/// Default simulated-time limit of a flight, s (20 min: a flight that has not ended by then is stuck).
pub const DEFAULT_MAX_TIME_S: f64 = 1200.0;
/// Default spacing of the decimated track in a reply, s of simulated time (1 Hz).
pub const DEFAULT_TRACK_PERIOD_S: f64 = 1.0;

/// One flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlyJob {
    /// Echoed in the reply.
    pub id: u64,
    /// The mission file (terrain, area, starts, cruise height).
    pub mission: PathBuf,
    /// The policy file (checked against the mission's digest).
    pub policy: PathBuf,
    /// The start point's name in the mission.
    pub start: String,
    /// Added to the start position, `[north, east]` metres (the evaluation's jitter).
    #[serde(default)]
    pub offset_m: [f64; 2],
    /// The actual wind ([`TruthWind`]), on the wire as its spec: `uniform:S[:D]`,
    /// `analytic:S[:D]`, `field:PATH`.
    pub truth: TruthWind,
    /// Seed of the simulator's random numbers (the turbulence).
    pub seed: u64,
    /// Add Dryden turbulence (seeded by `seed`) to the mean wind.
    pub turbulence: bool,
    /// The decision rule: `paper` or `expected`.
    pub rule: Rule,
    /// Where each action's starting yaw rate comes from: `target` (the previous action's final
    /// target, the default) or `measured`.
    #[serde(default)]
    pub rate_source: RateSource,
    /// Give up after this much simulated time, s.
    #[serde(default = "default_max_time")]
    pub max_time_s: f64,
    /// Spacing of the returned track, s of simulated time.
    #[serde(default = "default_track_period")]
    pub track_period_s: f64,
    /// The vehicle: a preset name of the SITL (`default`, `realistic`) or a parameter file.
    #[serde(default = "default_vehicle")]
    pub vehicle: String,
    /// Parameter overrides applied to the vehicle in order, each `KEY=VALUE` with KEY a dotted
    /// parameter path (`tail.force_max_n=0.05`); the worker checks them and names a bad one.
    #[serde(default)]
    pub vary: Vec<String>,
    /// Learn the wind in flight and replan with it ([`crate::wind::learning`]); absent:
    /// the policy flies as planned.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learn: Option<crate::wind::learning::LearnSettings>,
    /// The flight controller's interface: `leeway` (setpoints, the measured wind) or
    /// `ardupilot-blimp` (ArduPilot Blimp's RC overrides and ground-velocity hold, the
    /// designated wind; `leeway-sitl`'s `fc_interface`).
    #[serde(default)]
    pub fc_profile: FcProfile,
    /// Whether the flight controller reports the wind; `false`: the decisions fly the
    /// companion's estimate instead of the measured wind (`leeway eval --no-wind-report`).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub wind_report: bool,
    /// `ardupilot-blimp`: feed the decisions' wind forward onto the sticks (the daemon's
    /// `wind_feed_forward`, default on); `false`: the plain mapping (`leeway eval
    /// --no-wind-feed-forward`). Ignored by the `leeway` interface.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub wind_feed_forward: bool,
    /// The terrain look-ahead and clearance guard (default on); `false`: the paper's pilot
    /// (`leeway eval --no-terrain-guard`).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub terrain_guard: bool,
    /// How the measured wind reaches the decisions: `off` (default, the paper's), `calibrate`
    /// or `weigh` ([`crate::wind::weight::AirDataUse`]; `leeway eval --air-data`).
    #[serde(default, skip_serializing_if = "is_off")]
    pub air_data: AirDataUse,
    /// Fly the calibration manoeuvre before the mission (default settings,
    /// [`crate::pilot::calibration_manoeuvre`]; `leeway eval --calibrate`); its time limit is
    /// added to `max_time_s`. Needs `air_data` calibrate or weigh.
    #[serde(default, skip_serializing_if = "is_false")]
    pub calibrate: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn is_off(u: &AirDataUse) -> bool {
    *u == AirDataUse::Off
}

fn yes() -> bool {
    true
}

fn is_true(b: &bool) -> bool {
    *b
}

/// One replan of a learning flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplanDone {
    /// Simulated time the learner asked for it, s.
    pub asked_s: f64,
    /// The decision instant from which the new policy flew, s (absent: the flight ended
    /// first, or the replan failed).
    pub flown_from_s: Option<f64>,
    /// The rule replanned with (`terrain:0.58:27.1`).
    pub rule: String,
    /// The learned wind's 1-σ uncertainty when it asked, m/s.
    pub se_mps: f64,
    /// Why the replan failed, if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// A learning flight's last estimate of the free stream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LearnedWind {
    pub speed_mps: f64,
    /// Where the air goes, degrees from north towards east.
    pub towards_deg: f64,
    /// 1-σ radius of the mean vector, m/s.
    pub se_mps: f64,
    pub samples: u32,
}

/// The truth wind on the mission's x-y cell centres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleJob {
    pub id: u64,
    pub mission: PathBuf,
    /// The actual wind, as in [`FlyJob::truth`].
    pub truth: TruthWind,
    /// Height above the terrain below each cell centre, m (the cruise height for Fig. 8).
    pub height_agl_m: f64,
}

/// A job line.
// A fly job is large (its learning settings) but one is parsed per flight; boxing buys nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Job {
    Fly(FlyJob),
    Sample(SampleJob),
}

/// One track point of a reply: `[t_s, x_north_m, y_east_m, height_above_ground_m]`.
pub type TrackPoint = [f64; 4];

/// What one flight did. The summary numbers are computed by the worker on the full-rate track
/// (every setpoint instant, 10 Hz), not on the decimated `track`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Flown {
    pub id: u64,
    pub ending: Ending,
    /// Simulated time at the end, s.
    pub time_s: f64,
    /// Closest horizontal distance to the destination, m, and when, s.
    pub closest_m: f64,
    pub closest_at_s: f64,
    /// Lowest height of the centre of buoyancy above the ground, m.
    pub min_agl_m: f64,
    /// Horizontal distance flown over ground, m.
    pub distance_m: f64,
    pub decisions: usize,
    /// Where the flight started (start point plus offset), `[north, east]` m.
    pub start_m: [f64; 2],
    /// Decimated track, first and last point always included.
    pub track: Vec<TrackPoint>,
    /// A learning flight's replans, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub replans: Vec<ReplanDone>,
    /// A learning flight's last estimate of the free stream.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub learned: Option<LearnedWind>,
    /// A calibrating flight's last air-data estimate, beside the simulator's drawn bias.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_data: Option<AirDataFlown>,
}

/// A calibrating flight's air-data estimate at its end against the truth the simulator drew.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AirDataFlown {
    /// The estimated surge and sway bias, m/s.
    pub bias_mps: [f64; 2],
    /// Their 1-σ, m/s.
    pub bias_sd_mps: [f64; 2],
    /// The bias the simulator drew for the flight (without its correlated noise), m/s.
    pub true_bias_mps: [f64; 2],
    /// Whether the headings flown identified the bias.
    pub identified: bool,
    /// When the calibration manoeuvre ended and the mission began, s of simulated time
    /// (absent: no manoeuvre flown).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrated_s: Option<f64>,
}

/// The sampled truth wind: `[north, east, up]` m/s per cell, layout `ix * ny + iy`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sampled {
    pub id: u64,
    pub nx: usize,
    pub ny: usize,
    pub cells: Vec<[f64; 3]>,
}

/// Why a job could not run, typed on both sides of the pipe: the worker says which field, and
/// the evaluation tells a bad truth wind (bad input) from a failed flight without reading the
/// text.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError {
    /// A field of the job that cannot be used: a bad value, or a file it names that cannot be
    /// loaded.
    #[error("field `{field}`: {why}")]
    Field { field: String, why: String },
    /// Anything else: a line that is not a job object, the simulator, the flight, the worker.
    #[error("{0}")]
    Other(String),
}

impl JobError {
    /// `field` cannot be used, because of `why`.
    pub fn field(field: &str, why: impl std::fmt::Display) -> JobError {
        JobError::Field {
            field: field.to_string(),
            why: why.to_string(),
        }
    }
}

/// A job that could not run: its [`JobError`] as the reply line carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobFailed {
    /// The job's `id` when it could be read.
    pub id: Option<u64>,
    /// [`JobError::Field`]'s field.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub field: Option<String>,
    /// Why (with `field`: why that field cannot be used).
    pub message: String,
}

impl JobFailed {
    pub fn new(id: Option<u64>, error: JobError) -> JobFailed {
        let (field, message) = match error {
            JobError::Field { field, why } => (Some(field), why),
            JobError::Other(message) => (None, message),
        };
        JobFailed { id, field, message }
    }

    pub fn error(&self) -> JobError {
        match &self.field {
            Some(field) => JobError::field(field, &self.message),
            None => JobError::Other(self.message.clone()),
        }
    }
}

/// The error's text: `field \`seed\`: missing`.
impl std::fmt::Display for JobFailed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.error().fmt(f)
    }
}

impl std::error::Error for JobFailed {}

/// A reply line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Reply {
    Flown(Flown),
    Sampled(Sampled),
    Error(JobFailed),
}

fn default_max_time() -> f64 {
    DEFAULT_MAX_TIME_S
}
fn default_track_period() -> f64 {
    DEFAULT_TRACK_PERIOD_S
}
/// The SITL's default vehicle preset.
pub const DEFAULT_VEHICLE: &str = "default";
fn default_vehicle() -> String {
    DEFAULT_VEHICLE.into()
}

/// Split a `KEY=VALUE` override; the error says what was expected.
pub fn split_override(text: &str) -> Result<(String, String), String> {
    match text.split_once('=') {
        Some((k, v)) if !k.trim().is_empty() && !v.trim().is_empty() => {
            Ok((k.trim().to_string(), v.trim().to_string()))
        }
        _ => Err(format!(
            "`{text}`: expected KEY=VALUE (a dotted parameter path, e.g. tail.force_max_n=0.05)"
        )),
    }
}

/// Read one job line. Unlike a plain `serde_json::from_str`, every error names the field it is
/// about (`field \`max_time_s\`: expected a positive number of seconds, got -1`), unknown fields
/// are refused, and the values are range-checked, so a worker can answer with a useful error.
pub fn parse_job(line: &str) -> Result<Job, JobFailed> {
    let v: Value = serde_json::from_str(line)
        .map_err(|e| JobFailed::new(None, JobError::Other(format!("job line is not JSON: {e}"))))?;
    let Value::Object(obj) = v else {
        return Err(JobFailed::new(
            None,
            JobError::Other("job line is not a JSON object".into()),
        ));
    };
    let id = obj.get("id").and_then(Value::as_u64);
    let mut f = Fields { obj, id };
    let kind: String = f.req("kind")?;
    let job = match kind.as_str() {
        "fly" => Job::Fly(fly_job(&mut f)?),
        "sample" => Job::Sample(sample_job(&mut f)?),
        other => {
            return Err(f.bad(
                "kind",
                &format!("expected `fly` or `sample`, got `{other}`"),
            ))
        }
    };
    f.finish()?;
    Ok(job)
}

/// A fly job's fields read, then checked together ([`check_fly_job`]).
fn fly_job(f: &mut Fields) -> Result<FlyJob, JobFailed> {
    let job = FlyJob {
        id: f.req("id")?,
        mission: f.req("mission")?,
        policy: f.req("policy")?,
        start: f.req("start")?,
        offset_m: f.opt("offset_m", [0.0, 0.0])?,
        truth: f.req("truth")?,
        seed: f.req("seed")?,
        turbulence: f.req("turbulence")?,
        rule: f.req("rule")?,
        rate_source: f.opt("rate_source", RateSource::default())?,
        max_time_s: f.opt("max_time_s", DEFAULT_MAX_TIME_S)?,
        track_period_s: f.opt("track_period_s", DEFAULT_TRACK_PERIOD_S)?,
        vehicle: f.opt("vehicle", default_vehicle())?,
        vary: f.opt("vary", Vec::new())?,
        learn: f.opt("learn", None)?,
        fc_profile: f.opt("fc_profile", FcProfile::default())?,
        wind_report: f.opt("wind_report", true)?,
        wind_feed_forward: f.opt("wind_feed_forward", true)?,
        terrain_guard: f.opt("terrain_guard", true)?,
        air_data: f.opt("air_data", AirDataUse::Off)?,
        calibrate: f.opt("calibrate", false)?,
    };
    check_fly_job(f, &job)?;
    Ok(job)
}

/// The rules on a fly job's values, in the order they have always been told: the
/// calibration's air data, the learning settings, the vehicle, the overrides, the offset,
/// then the times.
fn check_fly_job(f: &Fields, job: &FlyJob) -> Result<(), JobFailed> {
    if job.calibrate && !job.air_data.calibrates() {
        return Err(f.bad(
            "calibrate",
            "the manoeuvre feeds the air-data calibration: air_data must be calibrate or weigh",
        ));
    }
    if let Some(l) = &job.learn {
        l.check().map_err(|e| f.bad("learn", &e))?;
    }
    if job.vehicle.trim().is_empty() {
        return Err(f.bad("vehicle", "expected a preset name or a parameter file"));
    }
    for v in &job.vary {
        split_override(v).map_err(|e| f.bad("vary", &e))?;
    }
    if !job.offset_m.iter().all(|v| v.is_finite()) {
        return Err(f.bad("offset_m", "expected two finite numbers of metres"));
    }
    for (name, v) in [
        ("max_time_s", job.max_time_s),
        ("track_period_s", job.track_period_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(f.bad(
                name,
                &format!("expected a positive number of seconds, got {v}"),
            ));
        }
    }
    Ok(())
}

/// A sample job's fields, its height checked.
fn sample_job(f: &mut Fields) -> Result<SampleJob, JobFailed> {
    let job = SampleJob {
        id: f.req("id")?,
        mission: f.req("mission")?,
        truth: f.req("truth")?,
        height_agl_m: f.req("height_agl_m")?,
    };
    if !(job.height_agl_m.is_finite() && job.height_agl_m >= 0.0) {
        return Err(f.bad(
            "height_agl_m",
            &format!(
                "expected a non-negative number of metres, got {}",
                job.height_agl_m
            ),
        ));
    }
    Ok(job)
}

/// The fields of a job object, taken one by one so errors can name them.
struct Fields {
    obj: Map<String, Value>,
    id: Option<u64>,
}

impl Fields {
    fn bad(&self, name: &str, why: &str) -> JobFailed {
        JobFailed::new(self.id, JobError::field(name, why))
    }

    fn req<T: serde::de::DeserializeOwned>(&mut self, name: &str) -> Result<T, JobFailed> {
        match self.obj.remove(name) {
            None => Err(self.bad(name, "missing")),
            Some(v) => serde_json::from_value(v).map_err(|e| self.bad(name, &e.to_string())),
        }
    }

    fn opt<T: serde::de::DeserializeOwned>(
        &mut self,
        name: &str,
        default: T,
    ) -> Result<T, JobFailed> {
        match self.obj.remove(name) {
            None => Ok(default),
            Some(v) => serde_json::from_value(v).map_err(|e| self.bad(name, &e.to_string())),
        }
    }

    /// Refuse fields nobody read (a typo would otherwise be silently ignored).
    fn finish(self) -> Result<(), JobFailed> {
        match self.obj.keys().next() {
            None => Ok(()),
            Some(k) => Err(self.bad(k, "unknown field")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fly() -> FlyJob {
        FlyJob {
            id: 7,
            mission: "mission/paper-hills.toml".into(),
            policy: "p.policy".into(),
            start: "I".into(),
            offset_m: [1.5, -0.5],
            truth: "field:mission/paper-hills-cfd.vtk".parse().unwrap(),
            seed: 3,
            turbulence: true,
            rule: Rule::Expected,
            rate_source: RateSource::Target,
            max_time_s: 1200.0,
            track_period_s: 1.0,
            vehicle: "realistic".into(),
            vary: vec!["tail.force_max_n=0.05".into()],
            learn: Some(crate::wind::learning::LearnSettings::default()),
            fc_profile: FcProfile::ArdupilotBlimp,
            wind_report: false,
            wind_feed_forward: false,
            terrain_guard: false,
            air_data: AirDataUse::Weigh,
            calibrate: true,
        }
    }

    #[test]
    fn jobs_round_trip_through_their_json_line() {
        for job in [
            Job::Fly(fly()),
            Job::Sample(SampleJob {
                id: 0,
                mission: "m.toml".into(),
                truth: "uniform:0.4".parse().unwrap(),
                height_agl_m: 5.0,
            }),
        ] {
            let line = serde_json::to_string(&job).unwrap();
            assert!(!line.contains('\n'));
            assert_eq!(parse_job(&line).unwrap(), job);
        }
        // The settings travel typed but spelled as on the command line.
        let line = serde_json::to_string(&Job::Fly(fly())).unwrap();
        for spelled in [
            r#""rule":"expected""#,
            r#""rate_source":"target""#,
            r#""fc_profile":"ardupilot-blimp""#,
        ] {
            assert!(line.contains(spelled), "{line}");
        }
    }

    #[test]
    fn defaults_fill_the_optional_fields() {
        let line = r#"{"kind":"fly","id":1,"mission":"m","policy":"p","start":"I","truth":"uniform:0","seed":0,"turbulence":false,"rule":"paper"}"#;
        let Job::Fly(j) = parse_job(line).unwrap() else {
            panic!()
        };
        assert_eq!(j.offset_m, [0.0, 0.0]);
        assert_eq!(j.rate_source, RateSource::Target);
        assert_eq!(j.fc_profile, FcProfile::Leeway);
        assert_eq!(j.max_time_s, DEFAULT_MAX_TIME_S);
        assert_eq!(j.track_period_s, DEFAULT_TRACK_PERIOD_S);
        assert_eq!(j.vehicle, DEFAULT_VEHICLE);
        assert!(j.vary.is_empty());
        assert!(
            j.wind_report,
            "a job without the field flies the measured wind"
        );
        assert!(
            j.wind_feed_forward,
            "and feeds the wind forward on the blimp"
        );
        assert!(j.terrain_guard, "and flies the terrain guard");
        // And a job that flies it does not say so (older workers read its line unchanged).
        let again = serde_json::to_string(&Job::Fly(j)).unwrap();
        assert!(!again.contains("wind_report"), "{again}");
        assert!(!again.contains("wind_feed_forward"), "{again}");
        assert!(!again.contains("terrain_guard"), "{again}");
    }

    #[test]
    fn errors_name_the_field() {
        let good = serde_json::to_value(Job::Fly(fly())).unwrap();
        let with = |k: &str, v: Value| {
            let mut o = good.clone();
            o[k] = v;
            o.to_string()
        };
        let without = |k: &str| {
            let mut o = good.clone();
            o.as_object_mut().unwrap().remove(k);
            o.to_string()
        };
        for (line, needle) in [
            (with("seed", "three".into()), "field `seed`"),
            (with("seed", (-1).into()), "field `seed`"),
            (
                with("rule", "greedy".into()),
                "field `rule`: unknown decision rule \"greedy\": expected \"paper\" or \"expected\"",
            ),
            (with("max_time_s", (-1.0).into()), "field `max_time_s`"),
            (
                with("rate_source", "gyro".into()),
                "field `rate_source`: unknown yaw-rate source \"gyro\": expected \"target\"",
            ),
            (
                with("fc_profile", "px4".into()),
                "field `fc_profile`: unknown flight-controller profile \"px4\"",
            ),
            (
                with("offset_m", serde_json::json!([1.0])),
                "field `offset_m`",
            ),
            (with("kind", "hover".into()), "field `kind`"),
            (
                with("colour", "red".into()),
                "field `colour`: unknown field",
            ),
            (without("start"), "field `start`: missing"),
            (
                with("vary", serde_json::json!(["tail.force_max_n"])),
                "field `vary`: `tail.force_max_n`: expected KEY=VALUE",
            ),
            (with("vehicle", " ".into()), "field `vehicle`"),
            (without("truth"), "field `truth`: missing"),
        ] {
            let e = parse_job(&line).unwrap_err();
            assert!(e.to_string().contains(needle), "{line}: {e}");
            assert_eq!(e.id, Some(7), "{line}");
        }
        let e = parse_job("not json").unwrap_err();
        assert!(e.to_string().contains("not JSON") && e.id.is_none(), "{e}");
        let e = parse_job("[1, 2]").unwrap_err();
        assert!(e.to_string().contains("not a JSON object"), "{e}");
    }

    #[test]
    fn replies_are_tagged_by_kind() {
        let r = Reply::Error(JobFailed::new(Some(2), JobError::field("seed", "missing")));
        let line = serde_json::to_string(&r).unwrap();
        assert_eq!(
            line,
            r#"{"kind":"error","id":2,"field":"seed","message":"missing"}"#
        );
        assert_eq!(serde_json::from_str::<Reply>(&line).unwrap(), r);
        let Reply::Error(e) = r else { unreachable!() };
        assert_eq!(e.to_string(), "field `seed`: missing");
        let other = JobFailed::new(None, JobError::Other("simulator: no".into()));
        let line = serde_json::to_string(&other).unwrap();
        assert_eq!(line, r#"{"id":null,"message":"simulator: no"}"#);
        assert_eq!(
            serde_json::from_str::<JobFailed>(&line).unwrap().error(),
            other.error()
        );
    }
}
