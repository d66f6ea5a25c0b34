//! `leeway-sitl batch`: the flight worker of `leeway eval`. It reads jobs as JSON lines on
//! stdin and answers each with one JSON line on stdout ([`leeway::eval::job`] is the
//! contract), flying leeway's pilot in-process against the simulator ([`crate::inprocess`]):
//! the daemon's own guidance state machine, the same plant as the UDP vehicle.
//!
//! Missions, policies and truth winds are loaded once per worker and kept (the CFD field of
//! the paper mission is 10 MB of text: parsing it per flight would cost more than the flight).
//! A job that cannot run gets an `error` reply naming the field or file; the worker goes on
//! with the next line.

use crate::dynamics::Params;
use crate::inprocess::{self, FlightConfig};
use crate::sim::{LoadedWind, SimConfig, Simulator, StartPose};
use crate::wind::TruthWind;
use leeway::eval::job::{
    self, Flown, FlyJob, Job, JobError, JobFailed, LearnedWind, ReplanDone, Reply, SampleJob,
    Sampled, TrackPoint,
};
use leeway::fc::FcProfile;
use leeway::mission::Mission;
use leeway::pilot::calibration_manoeuvre::CalibrateSettings;
use leeway::policy::Policy;
use leeway::terrain::HeightMap;
use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The worker's caches.
#[derive(Debug, Default)]
pub struct Worker {
    missions: HashMap<PathBuf, Arc<Mission>>,
    policies: HashMap<(PathBuf, PathBuf), Arc<Policy>>,
    winds: HashMap<(PathBuf, String), LoadedWind>,
}

impl Worker {
    pub fn new() -> Worker {
        Worker::default()
    }

    /// Answer one job line.
    pub fn handle_line(&mut self, line: &str) -> Reply {
        let job = match job::parse_job(line) {
            Ok(j) => j,
            Err(e) => return Reply::Error(e),
        };
        let (id, result) = match &job {
            Job::Fly(j) => (j.id, self.fly(j).map(Reply::Flown)),
            Job::Sample(j) => (j.id, self.sample(j).map(Reply::Sampled)),
        };
        result.unwrap_or_else(|e| Reply::Error(JobFailed::new(Some(id), e)))
    }

    fn mission(&mut self, path: &Path) -> Result<Arc<Mission>, JobError> {
        if let Some(m) = self.missions.get(path) {
            return Ok(m.clone());
        }
        let m = leeway::mission::load(path)
            .map_err(|e| JobError::field("mission", format!("{}: {e}", path.display())))?;
        let m = Arc::new(m);
        self.missions.insert(path.to_path_buf(), m.clone());
        Ok(m)
    }

    fn policy(&mut self, mission: &Path, path: &Path) -> Result<Arc<Policy>, JobError> {
        let key = (mission.to_path_buf(), path.to_path_buf());
        if let Some(p) = self.policies.get(&key) {
            return Ok(p.clone());
        }
        let m = self.mission(mission)?;
        let p = leeway::policy::load(path, Some(&m.canonical_digest()))
            .map_err(|e| JobError::field("policy", format!("{}: {e}", path.display())))?;
        let p = Arc::new(p);
        self.policies.insert(key, p.clone());
        Ok(p)
    }

    fn wind(&mut self, mission: &Path, truth: &TruthWind) -> Result<LoadedWind, JobError> {
        let key = (mission.to_path_buf(), truth.to_string());
        if let Some(w) = self.winds.get(&key) {
            return Ok(w.clone());
        }
        let m = self.mission(mission)?;
        let w = LoadedWind::load(truth, &m).map_err(|e| JobError::field("truth", e))?;
        self.winds.insert(key, w.clone());
        Ok(w)
    }

    /// Fly one job: its mission, policy and truth wind from the caches, the simulator and
    /// the pilot's settings from the job, the flight by the interface the job names, the
    /// answer from the flight. The steps check the job in this order, so a job with several
    /// faults is told the first of them in the same order as ever.
    pub fn fly(&mut self, j: &FlyJob) -> Result<Flown, JobError> {
        let m = self.mission(&j.mission)?;
        let policy = self.policy(&j.mission, &j.policy)?;
        let wind = self.wind(&j.mission, &j.truth)?;
        let start = start_of(&m, &j.start)?;
        // The decision problem as the daemon builds it (the policy's designated wind and
        // obstacle cells, the mission's terrain).
        let problem = policy
            .problem(&m)
            .map_err(|e| JobError::field("policy", e))?;
        let mut pose = StartPose::from(start);
        pose.x += j.offset_m[0];
        pose.y += j.offset_m[1];
        let (vary, oracle_air_data_bias) = oracle_of(&j.vary, j.air_data)?;
        let mut sim = simulator(j, &m, &wind, pose, &vary)?;
        let fc = flight_config(j, &problem, oracle_air_data_bias)?;
        let blimp = blimp_link(j, &m, &policy, &fc)?;
        let f = match (&j.learn, blimp) {
            (_, Some(mut link)) => {
                inprocess::fly_blimp(&mut sim, &problem, &policy.values, &fc, &mut link)
            }
            (None, None) => inprocess::fly(&mut sim, &problem, &policy.values, &fc),
            (Some(settings), None) => fly_learning(&mut sim, &fc, &m, &policy, *settings)?,
        };
        flown(j, &f, &m, [pose.x, pose.y], &sim)
    }

    /// Sample the truth wind at every cell centre, `height_agl_m` above the terrain.
    pub fn sample(&mut self, j: &SampleJob) -> Result<Sampled, JobError> {
        let m = self.mission(&j.mission)?;
        let wind = self.wind(&j.mission, &j.truth)?;
        let g = &m.grid;
        let mut cells = Vec::with_capacity(g.xy_len());
        for ix in 0..g.x.n {
            for iy in 0..g.y.n {
                let (x, y) = (g.x.centre(ix), g.y.centre(iy));
                let z = -(m.terrain.height(x, y) + j.height_agl_m);
                let v = wind.wind_ned(x, y, z);
                cells.push([v[0], v[1], -v[2]]);
            }
        }
        Ok(Sampled {
            id: j.id,
            nx: g.x.n,
            ny: g.y.n,
            cells,
        })
    }
}

/// The job's start by name, or an error listing the mission's starts.
fn start_of<'m>(m: &'m Mission, name: &str) -> Result<&'m leeway::mission::Start, JobError> {
    m.start(name).ok_or_else(|| {
        let known: Vec<&str> = m.starts.iter().map(|s| s.name.as_str()).collect();
        JobError::field(
            "start",
            format!(
                "the mission has no start `{name}` (it has: {})",
                known.join(", ")
            ),
        )
    })
}

/// The simulator of a job: its vehicle with the `vary` overrides (the oracle's key taken
/// out), its truth wind and turbulence, its seed, from `pose`.
fn simulator(
    j: &FlyJob,
    m: &Mission,
    wind: &LoadedWind,
    pose: StartPose,
    vary: &[String],
) -> Result<Simulator, JobError> {
    let mut cfg = SimConfig::new(m.clone(), pose);
    cfg.params = vehicle_params(&j.vehicle, vary)?;
    cfg.wind = j.truth.clone();
    cfg.turbulence = j.turbulence;
    cfg.seed = j.seed;
    Simulator::with_wind(cfg, wind).map_err(|e| JobError::Other(format!("simulator: {e}")))
}

/// The pilot's settings of a job; a calibration is checked against the problem's vehicle
/// and rate grid before it flies.
fn flight_config(
    j: &FlyJob,
    problem: &leeway::mdp::Problem,
    oracle_air_data_bias: bool,
) -> Result<FlightConfig, JobError> {
    let calibrate = j.calibrate.then(CalibrateSettings::default);
    if let Some(c) = &calibrate {
        c.check(&problem.vehicle, &problem.grid.rate)
            .map_err(|e| JobError::field("calibrate", e))?;
    }
    Ok(FlightConfig {
        rule: j.rule,
        max_time_s: j.max_time_s,
        rate_source: j.rate_source,
        wind_report: j.wind_report,
        air_data: j.air_data,
        calibrate,
        oracle_air_data_bias,
        guard: leeway::pilot::settings::GuardSettings {
            enabled: j.terrain_guard,
            ..Default::default()
        },
        ..FlightConfig::default()
    })
}

/// The Blimp firmware's link when the job flies that profile (`None`: leeway's own
/// interface); the combinations the in-process flight cannot fly are refused by field.
fn blimp_link(
    j: &FlyJob,
    m: &Mission,
    policy: &Policy,
    fc: &FlightConfig,
) -> Result<Option<crate::fc_interface::BlimpLink>, JobError> {
    if !j.wind_report && (j.learn.is_some() || j.fc_profile != FcProfile::Leeway) {
        return Err(JobError::field(
            "wind_report",
            "false is flown only by the leeway interface without learning (the \
             companion's estimate)",
        ));
    }
    match j.fc_profile {
        FcProfile::Leeway => Ok(None),
        FcProfile::ArdupilotBlimp if j.learn.is_some() => Err(JobError::field(
            "learn",
            "learning flights fly only the leeway interface",
        )),
        FcProfile::ArdupilotBlimp => crate::fc_interface::BlimpLink::new(
            m,
            1.0 / fc.setpoint_period_s,
            j.wind_feed_forward.then(|| policy.wind()),
        )
        .map(Some)
        .map_err(|e| JobError::field("fc_profile", e)),
    }
}

/// A learning flight: the policy replanned from the free stream it learns, which needs a
/// policy planned from a designation rule.
fn fly_learning(
    sim: &mut Simulator,
    fc: &FlightConfig,
    m: &Mission,
    policy: &Policy,
    settings: leeway::wind::learning::LearnSettings,
) -> Result<inprocess::Flight, JobError> {
    let plan_rule = policy.meta.wind_rule.ok_or_else(|| {
        JobError::field(
            "learn",
            "the policy was planned from a given wind field, not a designation \
             rule: there is no free stream to learn",
        )
    })?;
    let mut replan = |rule: &leeway::wind::WindRule| replan_wind(m, policy, rule);
    Ok(inprocess::fly_learning(
        sim,
        fc,
        inprocess::Learning {
            mission: m,
            policy: policy.clone(),
            plan_rule,
            settings,
            replan: &mut replan,
        },
    ))
}

/// The job's answer from its flight (`start_m` where it started, after the offset).
fn flown(
    j: &FlyJob,
    f: &inprocess::Flight,
    m: &Mission,
    start_m: [f64; 2],
    sim: &Simulator,
) -> Result<Flown, JobError> {
    let ending = f
        .ending
        .ok_or_else(|| JobError::Other(format!("the in-process flight stopped: {}", f.phase)))?;
    let (closest_m, closest_at_s) = f.closest_approach(m.destination);
    Ok(Flown {
        id: j.id,
        ending,
        time_s: f.time_s,
        closest_m,
        closest_at_s,
        min_agl_m: f.min_agl(),
        distance_m: f.distance(),
        decisions: f.decisions.len(),
        start_m,
        track: decimate(&f.track, j.track_period_s),
        replans: f
            .replans
            .iter()
            .map(|r| ReplanDone {
                asked_s: r.asked_s,
                flown_from_s: r.flown_from_s,
                rule: r.rule.to_string(),
                se_mps: r.estimate.se_mps,
                error: r.error.clone(),
            })
            .collect(),
        learned: f.learned.as_ref().map(|e| LearnedWind {
            speed_mps: e.speed(),
            towards_deg: e.towards_deg(),
            se_mps: e.se_mps,
            samples: e.samples,
        }),
        air_data: f
            .air_data
            .as_ref()
            .map(|e| leeway::eval::job::AirDataFlown {
                bias_mps: e.bias,
                bias_sd_mps: e.bias_sd_mps,
                true_bias_mps: sim.air_data_bias(),
                identified: e.identified(&leeway::pilot::air_data::CalibrationSettings::default()),
                calibrated_s: f.calibrated_s,
            }),
    })
}

/// `mission` flown with `policy`, replanned with `rule`'s free stream (the replan core,
/// [`leeway::replan::replan`], synchronously: the in-process flight runs on simulation time).
pub fn replan_wind(
    mission: &Mission,
    policy: &Policy,
    rule: &leeway::wind::WindRule,
) -> Result<Policy, leeway::replan::ReplanError> {
    let request = leeway::replan::ReplanRequest {
        wind: Some(leeway::replan::FreeStream {
            speed: rule.speed(),
            towards_deg: rule.towards_deg(),
        }),
        ..Default::default()
    };
    leeway::replan::replan(mission, policy, &request).map(|r| r.policy)
}

/// The parameters of a job's vehicle: the preset or file `vehicle` with the `vary` overrides
/// applied in order; errors name the field. The pseudo-key `vehicle=NAME` in `vary` starts
/// again from another preset or file (so one sensitivity study can fly the realistic preset as
/// a whole beside the default vehicle's one-factor variants).
/// The `--vary` key of a study's oracle, not a vehicle parameter: `oracle.air_data_bias=known`
/// hands the simulator's drawn air-data bias to the calibration as known
/// ([`FlightConfig::oracle_air_data_bias`]). Only this in-process worker reads it; the daemon
/// has no such setting.
pub const ORACLE_AIR_DATA_BIAS: &str = "oracle.air_data_bias";

/// `vary` without the oracle's key, and whether it asked for the known bias. The oracle
/// tells the calibration, so it needs `air_data` calibrate or weigh.
fn oracle_of(
    vary: &[String],
    air_data: leeway::wind::weight::AirDataUse,
) -> Result<(Vec<String>, bool), JobError> {
    let mut rest = Vec::new();
    let mut known = false;
    for v in vary {
        let (k, value) = job::split_override(v).map_err(|e| JobError::field("vary", e))?;
        if k != ORACLE_AIR_DATA_BIAS {
            rest.push(v.clone());
        } else if value == "known" {
            known = true;
        } else {
            return Err(JobError::field(
                "vary",
                format!("{ORACLE_AIR_DATA_BIAS}={value}: expected \"known\""),
            ));
        }
    }
    if known && !air_data.calibrates() {
        return Err(JobError::field(
            "vary",
            format!(
                "{ORACLE_AIR_DATA_BIAS} tells the calibration: air_data must be calibrate or weigh"
            ),
        ));
    }
    Ok((rest, known))
}

pub fn vehicle_params(vehicle: &str, vary: &[String]) -> Result<Params, JobError> {
    let mut base = Params::vehicle(vehicle).map_err(|e| JobError::field("vehicle", e))?;
    let mut overrides = Vec::new();
    for v in vary {
        let (k, value) = job::split_override(v).map_err(|e| JobError::field("vary", e))?;
        if k == "vehicle" {
            base = Params::vehicle(&value).map_err(|e| JobError::field("vary", e))?;
            overrides.clear();
        } else {
            overrides.push((k, value));
        }
    }
    base.with_overrides(&overrides)
        .map_err(|e| JobError::field("vary", e))
}

/// Every `period_s` of the track, plus its last point.
pub fn decimate(track: &[crate::sim::Observation], period_s: f64) -> Vec<TrackPoint> {
    let mut out: Vec<TrackPoint> = Vec::new();
    let mut next = f64::NEG_INFINITY;
    let point = |o: &crate::sim::Observation| {
        [o.time_s, o.position_ned[0], o.position_ned[1], o.height_agl]
    };
    for o in track {
        if o.time_s >= next - 1e-9 {
            out.push(point(o));
            next = o.time_s + period_s;
        }
    }
    if let Some(last) = track.last() {
        if out.last().map(|p| p[0]) != Some(last.time_s) {
            out.push(point(last));
        }
    }
    out
}

/// Serve jobs from `input` until it ends, one reply line per job line (blank lines skipped),
/// flushed after each so the caller can pipeline.
pub fn serve(input: impl BufRead, mut output: impl Write) -> std::io::Result<()> {
    let mut worker = Worker::new();
    for line in input.lines() {
        let line = line?;
        if line.trim().is_empty() {
            continue;
        }
        let reply = worker.handle_line(&line);
        let text = serde_json::to_string(&reply).unwrap_or_else(|e| {
            // Only non-finite numbers could fail to encode; say so instead of dying.
            format!(r#"{{"kind":"error","id":null,"message":"cannot encode the reply: {e}"}}"#)
        });
        writeln!(output, "{text}")?;
        output.flush()?;
    }
    Ok(())
}
