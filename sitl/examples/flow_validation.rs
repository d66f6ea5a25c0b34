//! The designated winds against the OpenFOAM fields we ship (issue 33, point 4): for
//! `paper-hills` and `maunga-whau`, the RMS and worst error of the horizontal wind and of w at
//! 5 m and 10 m above the ground in every planning cell, for `uniform`, `terrain` and `flow`,
//! with the free stream the CFD cases were run with (0.4 m/s at 10 m above ground towards
//! north, z0 = 0.05 m: `mission/*-cfd.vtk.md`). Writes `errors.csv` and one figure per site and
//! rule (the designated wind beside the CFD's at 5 m, as Fig. 8) into the output directory.
//!
//! `cargo run --release -p leeway-sitl --example flow_validation -- [OUT_DIR]`
//! (default `results/flow-validation`).

use anyhow::Context;
use leeway::mission::Mission;
use leeway::terrain::HeightMap;
use leeway::wind::flow::{mesh::MeshSpec, solve_flow, FlowField, FlowSettings, ProfileDatum};
use leeway::wind::{designate_paper, CellWind, WindRule};
use leeway_sitl::wind::field::WindGrid;
use leeway_sitl::wind::vtk;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The CFD cases' inflow: speed at 10 m above the inlet's ground, towards north, roughness.
const SPEED: f64 = 0.4;
const REFERENCE_AGL: f64 = 10.0;
const ROUGHNESS_M: f64 = 0.05;

/// The heights above ground compared, metres.
const HEIGHTS: [f64; 2] = [5.0, 10.0];

/// One rule's wind `[u, v, w]` at a point and height above ground.
enum Designated {
    /// A paper rule: its cell's horizontal value at every height, w = 0.
    Paper(CellWind),
    Flow(Box<FlowField>),
}

impl Designated {
    fn at(&self, x: f64, y: f64, agl: f64) -> [f64; 3] {
        match self {
            Designated::Paper(f) => {
                let v = f.at(x, y);
                [v[0], v[1], 0.0]
            }
            Designated::Flow(f) => f.at(x, y, agl),
        }
    }
}

/// Errors of one rule at one height: (RMS, worst) of |Δ(u, v)| and of |Δw|, m/s, and the
/// cells compared.
fn errors(m: &Mission, cfd: &WindGrid, d: &Designated, agl: f64) -> ([f64; 4], usize) {
    let g = &m.grid;
    let (mut sh, mut mh, mut sw, mut mw, mut n) = (0.0, 0.0f64, 0.0, 0.0f64, 0usize);
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let (x, y) = (g.x.centre(ix), g.y.centre(iy));
            // Points under the CFD mesh's faceted ground hold 0 (the .vtk.md): skipped.
            let Some(c) = cfd.sample(x, y, m.terrain.height(x, y) + agl) else {
                continue;
            };
            if c == [0.0, 0.0, 0.0] {
                continue;
            }
            let v = d.at(x, y, agl);
            let eh = (v[0] - c[0]).hypot(v[1] - c[1]);
            let ew = (v[2] - c[2]).abs();
            sh += eh * eh;
            sw += ew * ew;
            mh = mh.max(eh);
            mw = mw.max(ew);
            n += 1;
        }
    }
    let rms = |s: f64| (s / n.max(1) as f64).sqrt();
    ([rms(sh), mh, rms(sw), mw], n)
}

/// The least and greatest horizontal speed of the flow over the planning cells at `agl`.
fn speed_range(m: &Mission, flow: &FlowField, agl: f64) -> (f64, f64) {
    let g = &m.grid;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let v = flow.at(g.x.centre(ix), g.y.centre(iy), agl);
            lo = lo.min(v[0].hypot(v[1]));
            hi = hi.max(v[0].hypot(v[1]));
        }
    }
    (lo, hi)
}

/// The CFD's horizontal wind at `agl` in every planning cell (0 where it has none).
fn cfd_cells(m: &Mission, cfd: &WindGrid, agl: f64) -> CellWind {
    let g = &m.grid;
    let mut f = Vec::with_capacity(g.xy_len());
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let (x, y) = (g.x.centre(ix), g.y.centre(iy));
            let v = cfd
                .sample(x, y, m.terrain.height(x, y) + agl)
                .unwrap_or([0.0; 3]);
            f.push([v[0], v[1]]);
        }
    }
    CellWind::from_cells(g, f).expect("one value per cell")
}

/// A rule's designated wind at `agl` in every planning cell, horizontal part.
fn designated_cells(m: &Mission, d: &Designated, agl: f64) -> CellWind {
    let g = &m.grid;
    let mut f = Vec::with_capacity(g.xy_len());
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let v = d.at(g.x.centre(ix), g.y.centre(iy), agl);
            f.push([v[0], v[1]]);
        }
    }
    CellWind::from_cells(g, f).expect("one value per cell")
}

/// The flow over the site with the CFD case's inflow and the profile counted from `datum`,
/// its speed and w at each start printed beside the CFD's.
fn solve_site_flow(m: &Mission, cfd: &WindGrid, datum: ProfileDatum) -> anyhow::Result<FlowField> {
    let settings = FlowSettings {
        roughness_m: ROUGHNESS_M,
        reference_agl: REFERENCE_AGL,
        cruise_agl: m.vehicle.cruise_agl,
        profile_datum: datum,
    };
    let spec = MeshSpec::for_area(&m.grid, &m.terrain, settings.cruise_agl);
    let t = std::time::Instant::now();
    let flow = solve_flow(spec, &m.terrain, [SPEED, 0.0], &settings)?;
    eprintln!(
        "{} ({}): flow solved in {:.2} s, {} iterations",
        m.name,
        datum.key(),
        t.elapsed().as_secs_f64(),
        flow.iterations
    );
    for st in &m.starts {
        let z = m.terrain.height(st.x, st.y) + HEIGHTS[0];
        let c = cfd.sample(st.x, st.y, z).unwrap_or([f64::NAN; 3]);
        let f = flow.at(st.x, st.y, HEIGHTS[0]);
        eprintln!(
            "{} ({}) start {} at {} m agl: flow speed {:.2} w {:+.3}, CFD speed {:.2} w {:+.3}",
            m.name,
            datum.key(),
            st.name,
            HEIGHTS[0],
            f[0].hypot(f[1]),
            f[2],
            c[0].hypot(c[1]),
            c[2]
        );
    }
    Ok(flow)
}

fn main() -> anyhow::Result<()> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("results/flow-validation"));
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut csv = String::from(
        "site,rule,agl_m,cells,rms_horizontal_mps,worst_horizontal_mps,rms_w_mps,worst_w_mps\n",
    );
    let mut table = String::new();
    for site in ["paper-hills", "maunga-whau"] {
        let m = leeway::mission::load(Path::new(&format!("mission/{site}.toml")))?;
        let cfd = vtk::read(Path::new(&format!("mission/{site}-cfd.vtk")))?;
        let mut rules: Vec<(String, String, Designated)> = Vec::new();
        for rule in [
            WindRule::Uniform {
                speed: SPEED,
                towards_deg: 0.0,
            },
            WindRule::Terrain {
                speed: SPEED,
                towards_deg: 0.0,
            },
        ] {
            let cells = designate_paper(&rule, &m.grid, &m.terrain);
            rules.push((rule.to_string(), rule.slug(), Designated::Paper(cells)));
        }
        let flow_rule = WindRule::Flow {
            speed: SPEED,
            towards_deg: 0.0,
        };
        for datum in [ProfileDatum::Local, ProfileDatum::Inflow] {
            let flow = solve_site_flow(&m, &cfd, datum)?;
            let (label, slug) = match datum {
                ProfileDatum::Local => (flow_rule.to_string(), flow_rule.slug()),
                ProfileDatum::Inflow => (
                    format!("{flow_rule} (inflow datum)"),
                    format!("{}-inflow", flow_rule.slug()),
                ),
            };
            let (lo, hi) = speed_range(&m, &flow, HEIGHTS[0]);
            eprintln!("{site} {label}: flow speed {lo:.2}-{hi:.2} m/s over the cells at 5 m");
            rules.push((label, slug, Designated::Flow(Box::new(flow))));
        }
        let cfd5 = cfd_cells(&m, &cfd, HEIGHTS[0]);
        let cfd_title = format!("OpenFOAM wind {} m above ground", HEIGHTS[0]);
        for (rule, slug, d) in &rules {
            for agl in HEIGHTS {
                let ([rh, wh, rw, ww], n) = errors(&m, &cfd, d, agl);
                let _ = writeln!(
                    csv,
                    "{site},{rule},{agl},{n},{rh:.4},{wh:.4},{rw:.4},{ww:.4}"
                );
                let _ = writeln!(
                    table,
                    "| {site} | `{rule}` | {agl} | {rh:.2} | {wh:.2} | {rw:.3} | {ww:.3} |"
                );
            }
            let left = designated_cells(&m, d, HEIGHTS[0]);
            let title = format!("{rule} {} m above ground", HEIGHTS[0]);
            let path = out.join(format!("{site}-{slug}-vs-cfd.png"));
            leeway::plot::plot_wind_pair(&m, (&left, &title), (&cfd5, &cfd_title), &path)?;
            eprintln!("wrote {}", path.display());
        }
    }
    let csv_path = out.join("errors.csv");
    std::fs::write(&csv_path, csv).with_context(|| format!("writing {}", csv_path.display()))?;
    println!("| site | rule | m agl | RMS \\|Δ(u,v)\\| | worst | RMS \\|Δw\\| | worst |");
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    print!("{table}");
    Ok(())
}
