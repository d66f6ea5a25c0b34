//! PURE: the local-frame rectangle a raster covers, as the readers, the resampler and the
//! mission's checks state it.

/// The local-frame rectangle a raster covers, corner to corner: `[x_lo, x_hi] x [y_lo, y_hi]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    pub x_lo: f64,
    pub x_hi: f64,
    pub y_lo: f64,
    pub y_hi: f64,
}

impl std::fmt::Display for Extent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "x [{}, {}] m, y [{}, {}] m",
            self.x_lo, self.x_hi, self.y_lo, self.y_hi
        )
    }
}
