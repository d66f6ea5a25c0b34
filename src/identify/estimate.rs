//! A fitted value with its 95 % interval.

/// The two-sided 95 % quantile of the normal distribution: the fits here have hundreds of
/// samples, where Student's t differs from it by well under 1 %.
pub const Z95: f64 = 1.959_963_984_540_054;

/// A fitted value and its standard error; the interval is `value ± 1.96 se`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub value: f64,
    /// Standard error (one sigma).
    pub se: f64,
}

impl Estimate {
    /// The 95 % interval `(lo, hi)`.
    pub fn ci95(&self) -> (f64, f64) {
        (self.value - Z95 * self.se, self.value + Z95 * self.se)
    }

    /// Whether `truth` lies in the 95 % interval.
    pub fn covers(&self, truth: f64) -> bool {
        let (lo, hi) = self.ci95();
        (lo..=hi).contains(&truth)
    }

    /// The interval's half-width relative to the value (infinite at a zero value).
    pub fn relative_half_width(&self) -> f64 {
        Z95 * self.se / self.value.abs()
    }
}

impl std::fmt::Display for Estimate {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (lo, hi) = self.ci95();
        write!(f, "{:.4} (95 % {:.4} .. {:.4})", self.value, lo, hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_is_symmetric_and_covers_what_is_inside() {
        let e = Estimate {
            value: 2.0,
            se: 0.5,
        };
        let (lo, hi) = e.ci95();
        assert!((lo - (2.0 - 0.98)).abs() < 1e-3 && (hi - (2.0 + 0.98)).abs() < 1e-3);
        assert!(e.covers(2.9) && !e.covers(3.0) && !e.covers(1.0));
        assert!((e.relative_half_width() - 0.49).abs() < 1e-3);
    }
}
