//! The pictures of a gridded wind, as plain data for `leeway::plot`: the vertical section
//! along the wind (the paper's Fig. 1) and the wind at a height above ground per mission cell,
//! in the form of the designated wind (to put beside the paper's Fig. 8).

use crate::wind::field::WindGrid;
use leeway::mission::Mission;
use leeway::plot::Section;
use leeway::terrain::HeightMap;
use leeway::wind::CellWind;

/// The along-north wind `u` on the vertical plane `y = east` over the field's points (no air
/// at or below the ground); `None` if `east` is outside the field.
pub fn section_at_east(
    field: &WindGrid,
    terrain: &dyn HeightMap,
    east: f64,
    title: &str,
) -> Option<Section> {
    let [x0, x1] = field.range(0);
    let [h0, _] = field.range(2);
    let (dx, dh) = (field.spacing[0], field.spacing[2]);
    let (nx, nh) = (field.dims[0], field.dims[2]);
    field.sample(x0, east, h0)?;
    let mut values = Vec::with_capacity(nx * nh);
    for k in 0..nh {
        for i in 0..nx {
            let (x, h) = (x0 + dx * i as f64, h0 + dh * k as f64);
            values.push(if h > terrain.height(x, east) {
                field.sample(x, east, h).map(|v| v[0])
            } else {
                None
            });
        }
    }
    let n_ground = ((x1 - x0) / 0.5).ceil() as usize;
    let ground = (0..=n_ground)
        .map(|k| {
            let x = x0 + (x1 - x0) * k as f64 / n_ground as f64;
            [x, terrain.height(x, east)]
        })
        .collect();
    Some(Section {
        title: title.to_string(),
        s_label: "x, north [m]".into(),
        value_label: "u north [m/s]".into(),
        s: (x0, dx, nx),
        h: (h0, dh, nh),
        values,
        ground,
    })
}

/// The horizontal wind `agl` m above the ground at each cell centre of `mission`'s grid;
/// `None` if a centre is outside the field.
pub fn cell_wind_above_ground(field: &WindGrid, mission: &Mission, agl: f64) -> Option<CellWind> {
    let g = &mission.grid;
    let mut f = Vec::with_capacity(g.x.n * g.y.n);
    for ix in 0..g.x.n {
        for iy in 0..g.y.n {
            let (x, y) = (g.x.centre(ix), g.y.centre(iy));
            let v = field.sample(x, y, mission.terrain.height(x, y) + agl)?;
            f.push([v[0], v[1]]);
        }
    }
    CellWind::from_cells(g, f)
}
