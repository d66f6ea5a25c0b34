//! A PI loop with output limits and anti-windup, as a pure struct.

/// `output = clamp(kp e + ki ∫e, lo, hi)`. Anti-windup by conditional integration: the
/// integral does not grow while the output is saturated in the direction of the error, and
/// its contribution alone never exceeds the output limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi {
    pub kp: f64,
    pub ki: f64,
    pub lo: f64,
    pub hi: f64,
    integral: f64,
}

impl Pi {
    /// A loop with gains `kp`, `ki` and output limits `[lo, hi]` (`lo <= 0 <= hi`).
    pub fn new(kp: f64, ki: f64, lo: f64, hi: f64) -> Pi {
        debug_assert!(lo <= hi);
        Pi {
            kp,
            ki,
            lo,
            hi,
            integral: 0.0,
        }
    }

    /// Advance by `dt` seconds with `error` (target − measured); returns the limited output.
    /// A non-finite error gives the integral-only output and leaves the integral untouched.
    pub fn update(&mut self, error: f64, dt: f64) -> f64 {
        self.update_within(error, dt, self.lo, self.hi)
    }

    /// [`Pi::update`] with this step's output limits `[lo, hi]` (`lo <= hi`, finite) in place
    /// of the loop's own: for a caller whose output shares an actuator with a feed-forward
    /// that moves, so the room left for the loop moves with it. The integral stays within the
    /// loop's own limits (its `ki ∫e` never beyond `[self.lo, self.hi]`), and it does not grow
    /// while this step's output is saturated in the direction of the error.
    pub fn update_within(&mut self, error: f64, dt: f64, lo: f64, hi: f64) -> f64 {
        debug_assert!(lo <= hi, "{lo} > {hi}");
        if !error.is_finite() || !dt.is_finite() || dt < 0.0 {
            return (self.ki * self.integral).clamp(lo, hi);
        }
        let unclamped = self.kp * error + self.ki * (self.integral + error * dt);
        let saturated_high = unclamped > hi && error > 0.0;
        let saturated_low = unclamped < lo && error < 0.0;
        if !(saturated_high || saturated_low) {
            self.integral += error * dt;
        }
        if self.ki > 0.0 {
            self.integral = self.integral.clamp(self.lo / self.ki, self.hi / self.ki);
        }
        (self.kp * error + self.ki * self.integral).clamp(lo, hi)
    }

    /// Forget the integral (on disarm or mode change).
    pub fn reset(&mut self) {
        self.integral = 0.0;
    }

    /// Take `fraction` (0 to 1) of the integral term out of the loop and return it (the same
    /// units as the output): for a caller that carries a steady offset outside the limits.
    pub fn take_integral(&mut self, fraction: f64) -> f64 {
        let taken = fraction.clamp(0.0, 1.0) * self.integral;
        self.integral -= taken;
        self.ki * taken
    }

    /// The integral term's current contribution `ki ∫e`.
    pub fn integral_term(&self) -> f64 {
        self.ki * self.integral
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn proportional_and_integral_by_hand() {
        let mut pi = Pi::new(2.0, 0.5, -10.0, 10.0);
        assert!((pi.update(1.0, 0.1) - (2.0 + 0.5 * 0.1)).abs() < 1e-12);
        assert!((pi.update(1.0, 0.1) - (2.0 + 0.5 * 0.2)).abs() < 1e-12);
        assert!((pi.update(-1.0, 0.1) - (-2.0 + 0.5 * 0.1)).abs() < 1e-12);
    }

    #[test]
    fn output_is_limited_and_does_not_wind_up() {
        let mut pi = Pi::new(1.0, 1.0, -1.0, 1.0);
        for _ in 0..10_000 {
            assert!(pi.update(5.0, 0.01) <= 1.0);
        }
        // After a long saturation the integral is bounded, so a reversed error acts at once.
        assert!(pi.integral_term() <= 1.0 + 1e-12);
        let out = pi.update(-0.5, 0.01);
        assert!(out < 0.6, "{out}");
    }

    #[test]
    fn integral_removes_a_steady_offset() {
        // Plant: y' = u - 0.3 (a constant disturbance); P alone leaves an offset, PI does not.
        let mut pi = Pi::new(1.0, 0.5, -2.0, 2.0);
        let mut y = 0.0;
        for _ in 0..20_000 {
            let u = pi.update(1.0 - y, 0.01);
            y += (u - 0.3) * 0.01;
        }
        assert!((y - 1.0).abs() < 1e-6, "{y}");
    }

    #[test]
    fn taking_the_integral_leaves_the_rest() {
        let mut pi = Pi::new(1.0, 0.5, -2.0, 2.0);
        pi.update(1.0, 1.0);
        let before = pi.integral_term();
        let taken = pi.take_integral(0.25);
        assert!((taken - 0.25 * before).abs() < 1e-12);
        assert!((pi.integral_term() + taken - before).abs() < 1e-12);
        // More than all of it is all of it.
        let rest = pi.integral_term();
        assert!((pi.take_integral(7.0) - rest).abs() < 1e-12);
        assert_eq!(pi.integral_term(), 0.0);
    }

    #[test]
    fn a_step_range_limits_the_output_and_the_windup_but_not_the_integral_range() {
        // The loop's own range is ±2; this step leaves it only [-0.5, 0.25].
        let mut pi = Pi::new(1.0, 1.0, -2.0, 2.0);
        assert_eq!(pi.update_within(5.0, 0.01, -0.5, 0.25), 0.25);
        // Saturated high with a positive error: the integral did not grow.
        assert_eq!(pi.integral_term(), 0.0);
        // Below the step's limit the integral grows, up to the loop's own range (not the
        // step's), so it can carry an offset larger than one step's room.
        for _ in 0..1_000 {
            pi.update_within(0.1, 0.1, -3.0, 3.0);
        }
        assert!(
            (pi.integral_term() - 2.0).abs() < 1e-12,
            "{}",
            pi.integral_term()
        );
        // The same limits as the loop's: exactly `update`.
        let (mut a, mut b) = (Pi::new(0.8, 0.1, -1.0, 1.0), Pi::new(0.8, 0.1, -1.0, 1.0));
        for k in 0..500 {
            let e = ((k as f64) * 0.37).sin() * 3.0;
            assert_eq!(a.update(e, 0.02), b.update_within(e, 0.02, -1.0, 1.0));
        }
    }

    #[test]
    fn nan_error_is_ignored() {
        let mut pi = Pi::new(1.0, 1.0, -1.0, 1.0);
        pi.update(0.2, 1.0);
        let before = pi.integral_term();
        let out = pi.update(f64::NAN, 0.01);
        assert!(out.is_finite());
        assert_eq!(pi.integral_term(), before);
    }
}
