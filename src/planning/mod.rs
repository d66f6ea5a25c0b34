//! Planning a mission (`leeway plan`, the demo, the evaluation and the daemon's replans):
//! build the MDP, solve it by value iteration and write the policy file atomically; and its
//! cost checked before it starts ([`budget`]). A progress bar shows the sweep and the residual when
//! stderr is a terminal; otherwise each sweep is a `tracing` event (info every 10th sweep and
//! the last, debug for the others).

use crate::mdp::solve::{solve_reporting, SolverSettings, Termination};
use crate::mdp::{Model, Problem};
use crate::policy::{self, Policy, PolicyError};
use crate::wind::gridded::PlanningWind;
use crate::wind::WindRule;
use std::io::IsTerminal;
use std::path::Path;
use std::time::{Duration, Instant};
use thiserror::Error;

pub mod budget;
pub use budget::budget;

/// Why planning failed.
#[derive(Debug, Error)]
pub enum PlanError {
    #[error("value iteration did not converge in {sweeps} sweeps (residual {residual:.3e}, epsilon {epsilon:e})")]
    NotConverged {
        sweeps: u32,
        residual: f64,
        epsilon: f64,
    },
    #[error(transparent)]
    Policy(#[from] PolicyError),
    #[error(transparent)]
    Problem(#[from] crate::mdp::ProblemError),
    #[error(transparent)]
    Flow(#[from] crate::wind::FlowError),
    #[error(transparent)]
    Field(#[from] crate::wind::gridded::WindError),
}

/// The policy at `path` if it was planned for `mission` (its digest) under `wind`: the
/// evaluation and the demo reuse it instead of planning again.
///
/// The mission digest leaves out what only the flow rule reads (the roughness, the reference
/// and cruise heights), so a `flow` policy is reused only when its wind, the vertical part
/// included, is the one the mission designates now (one flow solve, well under a second for
/// the shipped missions): a version-2 flow policy, which lost its `w`, is planned again. A
/// field policy (no rule recorded) is reused when it holds the field's wind as the file gives
/// it now, `w` included.
pub fn cached(
    path: &Path,
    mission: &crate::mission::Mission,
    wind: &PlanningWind,
) -> Option<Policy> {
    let same_cells = |f: crate::wind::CellWind, p: &Policy| {
        f.cells() == p.wind.as_slice() && f.vertical() == p.vertical.as_slice()
    };
    let p = policy::load(path, Some(&mission.canonical_digest())).ok()?;
    let reusable = match wind {
        PlanningWind::Rule(rule) => {
            p.meta.wind_rule == Some(*rule)
                && match rule {
                    WindRule::Flow { .. } => mission
                        .designated_wind(Some(rule))
                        .is_ok_and(|f| same_cells(f, &p)),
                    WindRule::Uniform { .. } | WindRule::Terrain { .. } => true,
                }
        }
        PlanningWind::Field(file) => {
            p.meta.wind_rule.is_none()
                && read_field_wind(file, mission).is_ok_and(|f| same_cells(f, &p))
        }
    };
    reusable.then_some(p)
}

/// The per-cell planning wind of `wind` over `mission`: a rule designated
/// ([`crate::mission::Mission::designated_wind`]) or a field file read and sampled
/// ([`read_field_wind`]).
pub fn planning_cells(
    mission: &crate::mission::Mission,
    wind: &PlanningWind,
) -> Result<crate::wind::CellWind, PlanError> {
    match wind {
        PlanningWind::Rule(rule) => Ok(mission.designated_wind(Some(rule))?),
        PlanningWind::Field(file) => read_field_wind(file, mission),
    }
}

/// How `plan` reports progress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// A progress bar on a terminal, tracing events otherwise.
    Auto,
    /// Tracing events only.
    Log,
}

/// What planning took and produced.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanReport {
    pub states: usize,
    /// Tables: per-cell climb angles and limits, yaw moves, sub-step headings.
    pub tables: Duration,
    /// Displacements, transitions and expected rewards of every (state, action).
    pub moves: Duration,
    pub sweeps: u32,
    pub sweep_time: Duration,
    pub residual: f64,
    pub write: Duration,
    pub model_bytes: usize,
}

impl std::fmt::Display for PlanReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} states: tables {:.1} ms, displacements+transitions+rewards {:.1} ms, {} sweeps in {:.1} ms ({:.2} ms/sweep), residual {:.3e}, write {:.1} ms, model {:.1} MB",
            self.states,
            ms(self.tables),
            ms(self.moves),
            self.sweeps,
            ms(self.sweep_time),
            ms(self.sweep_time) / f64::from(self.sweeps.max(1)),
            self.residual,
            ms(self.write),
            self.model_bytes as f64 / 1e6
        )
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// Build, solve and write. The model is dropped before the file is encoded, to keep the peak
/// memory at the model plus the values.
pub fn run(
    problem: &Problem,
    mission_digest: [u8; 32],
    wind_rule: Option<WindRule>,
    settings: SolverSettings,
    output: &Path,
    progress: Progress,
) -> Result<(Policy, PlanReport), PlanError> {
    let model = Model::build(problem);
    tracing::info!(
        states = problem.grid.len(),
        tables_ms = ms(model.timings.tables),
        moves_ms = ms(model.timings.moves),
        "model built"
    );
    let model_bytes = model.heap_bytes();
    let bar = (progress == Progress::Auto && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} value iteration: {msg} [{elapsed}]")
                .expect("static template"),
        );
        b
    });
    let solution = solve_reporting(&model, settings, |sweep, residual| match &bar {
        Some(b) => {
            b.set_message(format!(
                "sweep {sweep}, residual {residual:.3e} (stop below {:e})",
                settings.epsilon
            ));
            b.tick();
        }
        None if sweep % 10 == 0 => tracing::info!(sweep, residual, "sweep"),
        None => tracing::debug!(sweep, residual, "sweep"),
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    tracing::info!(
        sweeps = solution.sweeps,
        residual = solution.residual,
        "value iteration done"
    );
    if solution.termination == Termination::MaxSweeps {
        return Err(PlanError::NotConverged {
            sweeps: solution.sweeps,
            residual: solution.residual,
            epsilon: settings.epsilon,
        });
    }
    let timings = model.timings;
    drop(model);
    let mut report = PlanReport {
        states: problem.grid.len(),
        tables: timings.tables,
        moves: timings.moves,
        sweeps: solution.sweeps,
        sweep_time: solution.sweep_time,
        residual: solution.residual,
        write: Duration::ZERO,
        model_bytes,
    };
    let t = Instant::now();
    let policy = Policy::new(problem, mission_digest, wind_rule, settings, solution);
    policy::write_atomic(output, &policy)?;
    report.write = t.elapsed();
    Ok((policy, report))
}

/// Plan a mission under `rule` (its own planning wind when `None`: its rule, or the field
/// file of `[wind] rule = "field"`) with `settings` and write the policy to `output`: the
/// mission → tables → problem → [`run`] glue that `leeway plan`, the demo and the tests share.
pub fn plan_mission(
    mission: &crate::mission::Mission,
    rule: Option<&WindRule>,
    settings: SolverSettings,
    output: &Path,
    progress: Progress,
) -> Result<(Policy, PlanReport), PlanError> {
    match rule {
        Some(rule) => plan_mission_with_rule(mission, rule, settings, output, progress),
        None => plan_wind(
            mission,
            &mission.planning_wind(),
            settings,
            output,
            progress,
        ),
    }
}

/// [`plan_mission`] under a planning wind, a rule or a field file (`leeway eval --winds`).
pub fn plan_wind(
    mission: &crate::mission::Mission,
    wind: &PlanningWind,
    settings: SolverSettings,
    output: &Path,
    progress: Progress,
) -> Result<(Policy, PlanReport), PlanError> {
    match wind {
        PlanningWind::Rule(rule) => {
            plan_mission_with_rule(mission, rule, settings, output, progress)
        }
        PlanningWind::Field(file) => {
            let cells = read_field_wind(file, mission)?;
            plan_mission_with_field(mission, &cells, settings, output, progress)
        }
    }
}

/// [`plan_mission`] under a designation rule: the policy records it (a replan after the wind
/// learning re-designates it with the measured free stream).
pub fn plan_mission_with_rule(
    mission: &crate::mission::Mission,
    rule: &WindRule,
    settings: SolverSettings,
    output: &Path,
    progress: Progress,
) -> Result<(Policy, PlanReport), PlanError> {
    let tables = crate::mdp::MissionTables::new(mission, Some(rule))?;
    let problem = Problem::from_mission(mission, &tables)?;
    run(
        &problem,
        mission.canonical_digest(),
        Some(tables.wind_rule),
        settings,
        output,
        progress,
    )
}

/// The planning wind `field:FILE` of `mission`: the VTK wind field at `path` sampled at cruise
/// height above the ground in every cell ([`crate::wind::gridded::cell_wind_from_field`]);
/// a file that does not cover the area at that height is refused naming the point.
pub fn read_field_wind(
    path: &Path,
    mission: &crate::mission::Mission,
) -> Result<crate::wind::CellWind, PlanError> {
    let grid = crate::wind::gridded::vtk::read(path)?;
    Ok(crate::wind::gridded::cell_wind_from_field(
        grid,
        &path.display().to_string(),
        &mission.grid,
        &mission.terrain,
        mission.vehicle.cruise_agl,
    )?)
}

/// [`plan_mission`] with a given per-cell wind (`field:FILE`, [`read_field_wind`]), its
/// vertical part included: the policy records a given per-cell field (wind kind 0) and
/// carries the field's `w` for the flight's climb check.
pub fn plan_mission_with_field(
    mission: &crate::mission::Mission,
    wind: &crate::wind::CellWind,
    settings: SolverSettings,
    output: &Path,
    progress: Progress,
) -> Result<(Policy, PlanReport), PlanError> {
    let blocked = mission.obstacle_cells();
    let problem = field_problem(mission, wind, &blocked)?;
    run(
        &problem,
        mission.canonical_digest(),
        None,
        settings,
        output,
        progress,
    )
}

/// The decision problem of `mission` under a given per-cell wind (a field file), its
/// vertical part included, with the obstacle cells `blocked`.
pub fn field_problem<'a>(
    mission: &'a crate::mission::Mission,
    wind: &'a crate::wind::CellWind,
    blocked: &'a [bool],
) -> Result<Problem<'a>, crate::mdp::ProblemError> {
    Problem::new(
        mission.grid,
        mission.vehicle,
        mission.rewards,
        &mission.terrain,
        wind.cells(),
        mission.goal_cell(),
        blocked,
    )?
    .with_vertical_wind(wind.vertical())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::{Axis, Grid};
    use crate::mission::{Rewards, Vehicle};
    use crate::terrain::AnalyticTerrain;

    /// A cached flow policy is reused only with the vertical wind the mission designates now:
    /// one without it (as a version-2 file is read) is planned again.
    #[test]
    fn a_cached_flow_policy_without_its_vertical_wind_is_not_reused() {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let rule: WindRule = "flow:0.4".parse().unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("flow.policy");
        let settings = SolverSettings::new(m.rewards.epsilon);
        let (p, _) = plan_mission(&m, Some(&rule), settings, &path, Progress::Log).unwrap();
        assert!(!p.vertical.is_empty());
        let rule = PlanningWind::Rule(rule);
        assert_eq!(cached(&path, &m, &rule), Some(p.clone()));
        let mut level = p;
        level.vertical.clear();
        policy::write_atomic(&path, &level).unwrap();
        assert_eq!(cached(&path, &m, &rule), None);
    }

    /// `field:` with the shipped OpenFOAM run of paper-hills: the policy records a given
    /// per-cell field and carries the CFD's `w`; a field that does not cover the mission area
    /// (paper-hills' over maunga-whau, which lies east of it) is refused naming the point.
    #[test]
    fn a_cfd_field_plans_with_its_vertical_wind_and_one_that_does_not_cover_is_refused() {
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let cfd = Path::new("mission/paper-hills-cfd.vtk");
        let wind = read_field_wind(cfd, &m).unwrap();
        assert!(wind.vertical().iter().any(|w| *w < -0.01), "no sinking air");
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("field.policy");
        let settings = SolverSettings::new(m.rewards.epsilon);
        plan_mission_with_field(&m, &wind, settings, &out, Progress::Log).unwrap();
        let back = policy::load(&out, Some(&m.canonical_digest())).unwrap();
        assert_eq!(back.meta.wind_rule, None);
        assert_eq!(back.wind, wind.cells());
        assert_eq!(back.vertical, wind.vertical());
        assert!(back.values.iter().any(|v| *v > 0.0));
        // The eval's cache reuses it for the same file, not for a rule.
        let field = PlanningWind::Field(cfd.to_path_buf());
        assert_eq!(cached(&out, &m, &field), Some(back));
        assert_eq!(cached(&out, &m, &PlanningWind::Rule(m.wind)), None);
        let mw = crate::mission::load(Path::new("mission/maunga-whau.toml")).unwrap();
        let e = read_field_wind(cfd, &mw).unwrap_err().to_string();
        assert!(
            e.starts_with("wind field mission/paper-hills-cfd.vtk does not cover"),
            "{e}"
        );
    }

    #[test]
    fn plan_writes_a_loadable_policy_and_reports_timings() {
        let grid = Grid {
            x: Axis::new(-50.0, 50.0, 5),
            y: Axis::new(-50.0, 50.0, 5),
            psi: Axis::new(0.0, 360.0, 8),
            rate: Axis::new(-3.0, 3.0, 3),
        };
        let vehicle = Vehicle::PAPER;
        let t = AnalyticTerrain {
            base: 0.0,
            slope_x: 0.03,
            slope_y: 0.0,
            x0: -50.0,
            y0: 0.0,
            hills: vec![],
        };
        let wind = vec![[0.2, 0.0]; 25];
        let blocked = vec![false; 25];
        let p = Problem::new(
            grid,
            vehicle,
            Rewards::default(),
            &t,
            &wind,
            (0, 2),
            &blocked,
        )
        .unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("plan.policy");
        let settings = SolverSettings::new(1e-6);
        let rule = Some(WindRule::Uniform {
            speed: 0.2,
            towards_deg: 0.0,
        });
        let (policy, report) = run(&p, [1; 32], rule, settings, &out, Progress::Log).unwrap();
        let loaded = policy::load(&out, Some(&[1; 32])).unwrap();
        assert_eq!(loaded, policy);
        assert_eq!(loaded.meta.wind_rule, rule);
        assert_eq!(report.sweeps, loaded.meta.sweeps);
        assert!(report.residual < 1e-6 && report.states == 600);
        assert!(report.to_string().contains("600 states"));
        // A sweep limit that cannot be met is an error, and nothing is written.
        let tight = SolverSettings {
            max_sweeps: 2,
            ..settings
        };
        let out2 = dir.path().join("never.policy");
        let e = run(&p, [1; 32], rule, tight, &out2, Progress::Log).unwrap_err();
        assert!(
            matches!(e, PlanError::NotConverged { sweeps: 2, .. }),
            "{e}"
        );
        assert!(!out2.exists());
    }

    /// `leeway plan --values f32` on the paper mission: the file records f32 (and the
    /// default's f64), the values are within the reference agreement of the f64 plan's, and
    /// the header is all that tells the two files' solvers apart.
    #[test]
    fn the_paper_mission_planned_with_f32_values_agrees_and_the_file_says_f32() {
        use crate::mdp::solve::Values;
        let m = crate::mission::load(Path::new("mission/paper-hills.toml")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let plan = |values, name: &str| {
            let settings = SolverSettings {
                values,
                ..SolverSettings::new(m.rewards.epsilon)
            };
            let out = dir.path().join(name);
            plan_mission(&m, None, settings, &out, Progress::Log).unwrap();
            policy::load(&out, Some(&m.canonical_digest())).unwrap()
        };
        let (wide, narrow) = (
            plan(Values::F64, "f64.policy"),
            plan(Values::F32, "f32.policy"),
        );
        assert_eq!(wide.meta.solver.values, Values::F64);
        assert_eq!(narrow.meta.solver.values, Values::F32);
        assert!(policy::info(&narrow, &[]).contains("values f32"));
        let worst = wide
            .values
            .iter()
            .zip(&narrow.values)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst <= 1e-4, "max |dV| {worst}");
        assert!(worst > 0.0, "the f32 plan's values are not the f64 plan's");
        let mut same = narrow.clone();
        same.meta.solver.values = Values::F64;
        same.meta.sweeps = wide.meta.sweeps;
        same.meta.residual = wide.meta.residual;
        same.values.clone_from(&wide.values);
        same.actions.clone_from(&wide.actions);
        assert_eq!(
            same, wide,
            "only the solver's record and its results differ"
        );
    }
}
