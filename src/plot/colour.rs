//! Colour scales and tick steps for the figures.

use plotters::style::RGBColor;

/// Linear interpolation through colour stops spread evenly over `[0, 1]`.
fn through(stops: &[(u8, u8, u8)], t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let s = t * (stops.len() - 1) as f64;
    let i = (s.floor() as usize).min(stops.len() - 2);
    let f = s - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (stops[i], stops[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// A pale hypsometric scale (low green, mid tan, high light brown) that leaves arrows and
/// markers readable on top.
pub fn terrain(t: f64) -> RGBColor {
    through(
        &[
            (214, 234, 200),
            (236, 236, 196),
            (232, 214, 170),
            (214, 186, 150),
            (196, 170, 150),
        ],
        t,
    )
}

/// Viridis (sampled), for value heat maps.
pub fn viridis(t: f64) -> RGBColor {
    through(
        &[
            (68, 1, 84),
            (72, 40, 120),
            (62, 74, 137),
            (49, 104, 142),
            (38, 130, 142),
            (31, 158, 137),
            (53, 183, 121),
            (109, 205, 89),
            (180, 222, 44),
            (253, 231, 37),
        ],
        t,
    )
}

/// `(t - lo) / (hi - lo)`, or 0.5 for an empty range.
pub fn normalise(v: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (v - lo) / (hi - lo)
    } else {
        0.5
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) giving about `n` intervals over `span`.
pub fn nice_step(span: f64, n: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / n;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let k = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    k * p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_hit_their_ends_and_clamp() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(terrain(f64::NAN), terrain(0.0));
        assert_eq!(normalise(3.0, 1.0, 5.0), 0.5);
        assert_eq!(normalise(3.0, 1.0, 1.0), 0.5);
    }

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(40.0, 10.0), 5.0);
        assert_eq!(nice_step(70.0, 10.0), 5.0);
        assert_eq!(nice_step(1.0, 10.0), 0.1);
        assert_eq!(nice_step(25.0, 10.0), 2.0);
        assert_eq!(nice_step(0.0, 10.0), 1.0);
    }
}
