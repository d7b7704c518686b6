//! Circle at constant angular speed.

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::{check_range, Result};

/// `p(t) = c + R (cos(ω t + φ), sin(ω t + φ))`; `ω < 0` runs clockwise. The paper's case 2
/// (`x_d = cos t`, `y_d = sin t`) is [`Circle::PAPER`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre x \[m\].
    pub cx_m: f64,
    /// Centre y \[m\].
    pub cy_m: f64,
    /// Radius R \[m\].
    pub radius_m: f64,
    /// Angular speed ω [rad/s] (sign gives the direction).
    pub omega_rad_s: f64,
    /// Phase φ at t = 0 \[rad\].
    pub phase_rad: f64,
}

impl Circle {
    /// Paper case 2: `x_d = cos t`, `y_d = sin t`.
    pub const PAPER: Circle = Circle { cx_m: 0.0, cy_m: 0.0, radius_m: 1.0, omega_rad_s: 1.0, phase_rad: 0.0 };

    /// The reference point at `t` \[s\].
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        self.eval_with(t, crate::fastmath::sin_cos)
    }

    /// [`Circle::eval`] with the sine/cosine supplied, so the batch can pass a vectorised,
    /// range-recording evaluation of the same function.
    #[inline(always)]
    pub fn eval_with(&self, t: f64, mut sin_cos: impl FnMut(f64) -> (f64, f64)) -> RefPoint {
        let (r, w) = (self.radius_m, self.omega_rad_s);
        let (s, c) = sin_cos(w * t + self.phase_rad);
        RefPoint {
            p: [self.cx_m + r * c, self.cy_m + r * s],
            v: [-r * w * s, r * w * c],
            a: [-r * w * w * c, -r * w * w * s],
            j: [r * w * w * w * s, -r * w * w * w * c],
        }
    }

    /// Derivative bounds.
    pub fn bounds(&self) -> DerivBounds {
        let (r, w) = (self.radius_m.abs(), self.omega_rad_s.abs());
        DerivBounds { vel: r * w, acc: r * w * w, jerk: r * w * w * w }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, a radius outside
    /// (0, 1e4] m, or a rim speed `|R ω|` above 10 m/s.
    pub fn validate(&self) -> Result<()> {
        check_range("trajectory.cx_m", self.cx_m, -1e6, 1e6)?;
        check_range("trajectory.cy_m", self.cy_m, -1e6, 1e6)?;
        crate::error::check_range_open_lo("trajectory.radius_m", self.radius_m, 0.0, 1e4)?;
        check_range("trajectory.omega_rad_s", self.omega_rad_s, -10.0 / self.radius_m, 10.0 / self.radius_m)?;
        check_range("trajectory.phase_rad", self.phase_rad, -100.0, 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory};
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_circle_matches_the_paper() {
        let p = Circle::PAPER.eval(0.7);
        assert_relative_eq!(p.p[0], 0.7f64.cos(), epsilon = 1e-12);
        assert_relative_eq!(p.p[1], 0.7f64.sin(), epsilon = 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let t = Trajectory::Circle(Circle { cx_m: 1.0, cy_m: -2.0, radius_m: 7.0, omega_rad_s: -0.3, phase_rad: 0.4 });
        let times: Vec<f64> = (0..50).map(|i| 0.37 * i as f64 + 0.01).collect();
        assert!(max_fd_error(&t, &times, 1e-4) < 1e-7);
    }
}
