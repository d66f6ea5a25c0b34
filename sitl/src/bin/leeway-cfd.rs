//! `leeway-cfd`: the CFD wind of a mission's scenario with OpenFOAM, in one command.
//!
//! ```text
//! leeway-cfd --mission mission/paper-hills.toml --out mission/paper-hills-cfd.vtk
//! ```
//! writes the case (`--case`, default a directory under the system temp dir), runs blockMesh,
//! moves the points onto the terrain, runs simpleFoam (under `nice -n 19`, one process) to
//! convergence, samples `U` on the SITL's grid and writes the VTK field plus a note
//! (`<out>.md`) of how it was made. `apt-get install -y openfoam` runs first when `simpleFoam`
//! is missing. `--write-only` stops after writing the case; `--smoke` makes it tiny.

use anyhow::{bail, Context};
use clap::Parser;
use leeway::plot;
use leeway_sitl::cfd::case::{write_atomic, write_case, CaseSpec, Resolution};
use leeway_sitl::cfd::{figures, points, residuals, sample, wide};
use leeway_sitl::wind::vtk;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// The Debian package's etc/ (its bashrc is broken; the solvers only need this variable).
const WM_PROJECT_DIR: &str = "/usr/share/openfoam";

#[derive(Parser, Debug)]
#[command(about = "Compute a mission's wind by CFD (OpenFOAM simpleFoam) for the SITL")]
struct Args {
    /// The mission file.
    #[arg(long, default_value = "mission/paper-hills.toml")]
    mission: PathBuf,
    /// The VTK field to write (default `mission/<name>-cfd.vtk`); its note goes to `<out>.md`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// The OpenFOAM case directory (default `<tmp>/leeway-cfd-<name>`); an earlier case of
    /// this tool there is replaced, any other existing directory is refused.
    #[arg(long)]
    case: Option<PathBuf>,
    /// A tiny case (25 m columns, 5 iterations) to check the tool chain quickly.
    #[arg(long)]
    smoke: bool,
    /// Only write the case files.
    #[arg(long)]
    write_only: bool,
    /// Horizontal mesh column size, m (default: the resolution's, 4 m). A coarser column
    /// suits a DEM whose pixels are coarser than 4 m (the cells stay finer than its pixels).
    #[arg(long)]
    column: Option<f64>,
    /// Maximum simpleFoam iterations (default: the resolution's).
    #[arg(long)]
    iterations: Option<usize>,
    /// Write the figures (section at y = 15 m or the area's middle, CFD and designated wind at
    /// 5 m above ground)
    /// as PNG into this directory.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Skip the CFD: only draw the figures of the existing field `--out`.
    #[arg(long, requires = "plots")]
    plot_only: bool,
}

/// The steps in the order a case needs them: the mission and its case, the case written,
/// the mesh moved onto the terrain and solved, the field sampled and written with its note.
fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let started = Instant::now();
    let mission = leeway::mission::load(&args.mission)
        .with_context(|| format!("loading mission {}", args.mission.display()))?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("mission/{}-cfd.vtk", mission.name)));
    if args.plot_only {
        return plots(
            &mission,
            &out,
            args.plots.as_deref().expect("clap requires it"),
        );
    }
    let (mission, spec) = case_spec(&args, mission)?;
    let case = fresh_case_dir(&args, &mission.name)?;
    write_case(&case, &spec, &mission.terrain)?;
    let n_points = spec.sample.points(&mission.terrain).len();
    eprintln!(
        "case {}: {} x {} x {} cells, {} sample points",
        case.display(),
        spec.cells[0],
        spec.cells[1],
        spec.cells[2],
        n_points
    );
    if args.write_only {
        return Ok(());
    }
    ensure_openfoam()?;
    let (conv, solve_s) = mesh_and_solve(&case, &spec, &mission)?;
    let (grid, n_samples) = sampled_field(&case, &spec, &mission)?;
    vtk::write(&grid, &out, vtk::Encoding::BinaryFloat)?;
    let note = note(
        &args,
        &mission.name,
        &spec,
        &conv,
        n_points,
        n_samples,
        solve_s,
        started.elapsed().as_secs_f64(),
    );
    let note_path = PathBuf::from(format!("{}.md", out.display()));
    write_atomic(&note_path, note.as_bytes())?;
    eprintln!("wrote {} and {}", out.display(), note_path.display());
    if let Some(dir) = &args.plots {
        plots(&mission, &out, dir)?;
    }
    Ok(())
}

/// The case of `mission` at the arguments' resolution, iterations and column; a
/// georeferenced raster puts the case on the real ground of the whole box (`cfd::wide`), so
/// the mission comes back with that terrain.
fn case_spec(
    args: &Args,
    mission: leeway::mission::Mission,
) -> anyhow::Result<(leeway::mission::Mission, CaseSpec)> {
    let resolution = if args.smoke {
        Resolution::Smoke
    } else {
        Resolution::Full
    };
    let mut spec = CaseSpec::for_mission(&mission, resolution)?;
    let mission = match wide::over_box(&mission, &spec).context("the raster over the mesh box")? {
        Some(terrain) => {
            eprintln!("terrain: the georeferenced raster resampled over the whole mesh box");
            let m = leeway::mission::Mission { terrain, ..mission };
            spec = CaseSpec::for_mission(&m, resolution)?;
            m
        }
        None => mission,
    };
    if let Some(n) = args.iterations {
        spec.iterations = n;
    }
    if let Some(c) = args.column {
        if !(c.is_finite() && c > 0.0) {
            bail!("--column {c}: expected a size in metres > 0");
        }
        let [a_lo, a_hi, c_lo, c_hi] = spec.domain;
        spec.cells[0] = ((a_hi - a_lo) / c).ceil() as usize;
        spec.cells[1] = ((c_hi - c_lo) / c).ceil() as usize;
    }
    Ok((mission, spec))
}

/// The case directory, emptied: only a case this tool wrote is replaced, never an
/// arbitrary directory.
fn fresh_case_dir(args: &Args, name: &str) -> anyhow::Result<PathBuf> {
    let case = args
        .case
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("leeway-cfd-{name}")));
    if case.exists() {
        let ours = std::fs::read_to_string(case.join("system/controlDict"))
            .is_ok_and(|t| t.contains("Generated by leeway-cfd"));
        if !ours {
            bail!(
                "--case {} exists and is not a case written by leeway-cfd; choose another directory",
                case.display()
            );
        }
        std::fs::remove_dir_all(&case)
            .with_context(|| format!("removing the old case {}", case.display()))?;
    }
    Ok(case)
}

/// blockMesh, its points moved onto the terrain, checkMesh, then simpleFoam: its
/// convergence and how long it solved, s.
fn mesh_and_solve(
    case: &Path,
    spec: &CaseSpec,
    mission: &leeway::mission::Mission,
) -> anyhow::Result<(residuals::Convergence, f64)> {
    run(case, "blockMesh", &[])?;
    let pts_path = case.join("constant/polyMesh/points");
    let text = std::fs::read_to_string(&pts_path)
        .with_context(|| format!("reading {}", pts_path.display()))?;
    let mut pts = points::parse(&text, &pts_path.display().to_string())?;
    points::follow_terrain(&mut pts.points, &mission.terrain, spec.top);
    write_atomic(&pts_path, points::format(&pts).as_bytes())?;
    run(case, "checkMesh", &[])?;
    let t_solve = Instant::now();
    run(case, "simpleFoam", &[])?;
    let solve_s = t_solve.elapsed().as_secs_f64();
    let log = std::fs::read_to_string(case.join("log.simpleFoam"))?;
    let conv = residuals::parse_log(&log).context("simpleFoam's log has no iteration")?;
    Ok((conv, solve_s))
}

/// The solved `U` sampled on the SITL's grid (postProcess), and how many samples it read.
fn sampled_field(
    case: &Path,
    spec: &CaseSpec,
    mission: &leeway::mission::Mission,
) -> anyhow::Result<(leeway_sitl::wind::field::WindGrid, usize)> {
    run(
        case,
        "postProcess",
        &[
            "-dict",
            "system/sampleDict",
            "-latestTime",
            "-fields",
            "(U)",
        ],
    )?;
    let raw = find_sample(&case.join("postProcessing"))?;
    let raw_text =
        std::fs::read_to_string(&raw).with_context(|| format!("reading {}", raw.display()))?;
    let samples = sample::parse_raw(&raw_text, &raw.display().to_string())?;
    // OpenFOAM's ground is faceted at the column spacing: allow that much of a sliver.
    let column = (spec.domain[1] - spec.domain[0]) / spec.cells[0] as f64;
    let grid = sample::assemble(
        &spec.sample,
        &mission.terrain,
        &samples,
        0.5 * column,
        &raw.display().to_string(),
    )?;
    Ok((grid, samples.len()))
}

/// The figures of the field at `field`: `section-y15.png` (or the area's middle y), `cfd-5m-agl.png`,
/// `designated.png` under `dir`.
fn plots(mission: &leeway::mission::Mission, field: &Path, dir: &Path) -> anyhow::Result<()> {
    let w = vtk::read(field)?;
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    // The paper's Fig. 1 is at y = 15 m; an area that does not reach it gets its middle.
    let gy = &mission.grid.y;
    let y = if gy.lo <= 15.0 && 15.0 < gy.hi {
        15.0
    } else {
        ((gy.lo + gy.hi) / 2.0).round()
    };
    let title = format!("{}: CFD wind along north at y = {y} m", mission.name);
    let sec = figures::section_at_east(&w, &mission.terrain, y, &title)
        .with_context(|| format!("the field does not reach y = {y} m"))?;
    plot::plot_section(&sec, &dir.join(format!("section-y{y}.png")))?;
    let cfd = figures::cell_wind_above_ground(&w, mission, 5.0)
        .context("the field does not cover the mission cells 5 m above ground")?;
    let title = format!("{}: CFD wind 5 m above ground (OpenFOAM)", mission.name);
    plot::plot_wind_titled(mission, &cfd, Some(&title), &dir.join("cfd-5m-agl.png"))?;
    plot::plot_wind(
        mission,
        &mission.designated_wind(None)?,
        &dir.join("designated.png"),
    )?;
    eprintln!("wrote the figures under {}", dir.display());
    Ok(())
}

/// Install OpenFOAM with apt-get when `simpleFoam` is not on the PATH.
fn ensure_openfoam() -> anyhow::Result<()> {
    if which("simpleFoam") {
        return Ok(());
    }
    eprintln!("simpleFoam not found: apt-get install -y openfoam");
    let ok = Command::new("apt-get")
        .args(["install", "-y", "openfoam"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if !ok || !which("simpleFoam") {
        bail!("cannot install OpenFOAM (`apt-get install -y openfoam` failed; try `apt-get update` first, as root)");
    }
    Ok(())
}

fn which(tool: &str) -> bool {
    std::env::var_os("PATH")
        .map(|p| std::env::split_paths(&p).any(|d| d.join(tool).is_file()))
        .unwrap_or(false)
}

/// Run an OpenFOAM tool in `case` at the lowest priority, its output in `log.<tool>`; a
/// failure shows the end of the log.
fn run(case: &Path, tool: &str, extra: &[&str]) -> anyhow::Result<()> {
    let log_path = case.join(format!("log.{tool}"));
    let log = std::fs::File::create(&log_path)?;
    let t = Instant::now();
    eprintln!("running {tool} {}", extra.join(" "));
    let status = Command::new("nice")
        .args(["-n", "19", tool, "-case"])
        .arg(case)
        .args(extra)
        .env("WM_PROJECT_DIR", WM_PROJECT_DIR)
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()
        .with_context(|| format!("starting {tool}"))?;
    let text = std::fs::read_to_string(&log_path).unwrap_or_default();
    if !status.success() || text.contains("FOAM FATAL") {
        let tail: Vec<&str> = text.lines().rev().take(30).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        bail!(
            "{tool} failed ({status}); end of {}:\n{}",
            log_path.display(),
            tail.join("\n")
        );
    }
    eprintln!("  {tool}: {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}

/// The `U` samples of the cloud set: the newest `cloud*` file under `postProcessing`.
fn find_sample(dir: &Path) -> anyhow::Result<PathBuf> {
    let mut found: Vec<PathBuf> = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).with_context(|| format!("reading {}", d.display()))? {
            let p = e?.path();
            if p.is_dir() {
                stack.push(p);
            } else if p
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("cloud") && n.contains('U'))
            {
                found.push(p);
            }
        }
    }
    found.sort();
    found
        .pop()
        .with_context(|| format!("no cloud_U sample file under {}", dir.display()))
}

#[allow(clippy::too_many_arguments)]
fn note(
    args: &Args,
    name: &str,
    spec: &CaseSpec,
    conv: &residuals::Convergence,
    n_points: usize,
    n_samples: usize,
    solve_s: f64,
    total_s: f64,
) -> String {
    let res: Vec<String> = conv
        .residuals
        .iter()
        .map(|(f, r)| format!("{f} {r:.2e}"))
        .collect();
    let s = &spec.sample;
    format!(
        "# CFD wind of `{name}` (made by `leeway-cfd`)\n\n\
         Command: `cargo run --release -p leeway-sitl --bin leeway-cfd -- --mission {mission}{smoke}`\n\
         (OpenFOAM 1912, Debian package; one process under `nice -n 19`).\n\n\
         - Mesh: blockMesh box {x0}..{x1} m along the wind and {y0}..{y1} m across it, moved to follow the terrain, \
         flat top at {top} m; {nx} x {ny} x {nz} = {cells} cells, vertical expansion ratio {zg:.2} \
         (first layer about 0.8 m on flat ground).\n\
         - Inflow: atmBoundaryLayerInletVelocity/K/Epsilon (Richards-Hoxey), {u} m/s at {zr} m above \
         ground towards {dir}° (0 = north, +x), z0 = {z0} m, zGround = {zgr:.2} m; nutkAtmRoughWallFunction on the \
         terrain; slip sides and top; outlet p = 0.\n\
         - Solver: simpleFoam, k-epsilon (sigmaEps 1.11), first-order upwind, GAMG for p, relaxation \
         p 0.3 / U, k, epsilon 0.7, {no} non-orthogonal corrector(s), stop when the initial residuals are p < {pr:e} and \
         U, k, epsilon < {ur:e}, or after {it} iterations.\n\
         - Result: {conv} after {iter} iterations; initial residuals of the last one: {res}.\n\
         - Wall time: simpleFoam {solve_s:.0} s, whole run {total_s:.0} s.\n\
         - Sampling: cellPoint interpolation at {n_samples} of {n_points} grid points above the ground \
         (the rest are in a sliver under the mesh's faceted ground and hold 0); grid origin \
         (north, east, height) = ({ox}, {oy}, {oz}) m, spacing {dx} x {dy} x {dz} m, {gi} x {gj} x {gk} \
         points; heights are absolute (the terrain's datum), points at or below the ground hold 0.\n",
        mission = args.mission.display(),
        smoke = if args.smoke { " --smoke" } else { "" }.to_string()
            + &args.column.map_or(String::new(), |c| format!(" --column {c}")),
        x0 = spec.domain[0],
        x1 = spec.domain[1],
        y0 = spec.domain[2],
        y1 = spec.domain[3],
        top = spec.top,
        nx = spec.cells[0],
        ny = spec.cells[1],
        nz = spec.cells[2],
        cells = spec.cells[0] * spec.cells[1] * spec.cells[2],
        zg = spec.z_grading,
        u = spec.u_ref,
        zr = spec.z_ref,
        z0 = spec.z0,
        zgr = spec.z_ground_inlet,
        dir = spec.frame.towards_deg,
        no = spec.non_orth,
        pr = spec.p_residual,
        ur = spec.uk_residual,
        it = spec.iterations,
        conv = if conv.converged {
            "converged"
        } else {
            "NOT converged (iteration limit)"
        },
        iter = conv.iteration,
        res = res.join(", "),
        ox = s.origin[0],
        oy = s.origin[1],
        oz = s.origin[2],
        dx = s.spacing[0],
        dy = s.spacing[1],
        dz = s.spacing[2],
        gi = s.dims[0],
        gj = s.dims[1],
        gk = s.dims[2],
    )
}
