//! PURE: points and extents in a raster's own map coordinates, as messages print them
//! (metres east/north, or degrees of longitude/latitude).

use super::crs::Crs;

/// `E 123.45 N 678.90` (metres) or `lon -84.1234567 lat 36.1234567` (degrees).
pub fn map_point(crs: &Crs, p: [f64; 2]) -> String {
    let (a, b) = crs.axes();
    let d = if crs.is_geographic() { 7 } else { 2 };
    format!("{a} {:.d$} {b} {:.d$}", p[0], p[1])
}

/// `E [lo, hi] N [lo, hi] m` or `lon [..] lat [..] deg`.
pub fn map_extent(crs: &Crs, e: &[f64; 4]) -> String {
    let (a, b) = crs.axes();
    let d = if crs.is_geographic() { 7 } else { 2 };
    format!(
        "{a} [{:.d$}, {:.d$}] {b} [{:.d$}, {:.d$}] {}",
        e[0],
        e[1],
        e[2],
        e[3],
        crs.unit()
    )
}
