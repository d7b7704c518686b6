//! Straight line at constant velocity.

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::{check_range, Result};

/// `p(t) = p0 + V (cos θ, sin θ) t`. The paper's cases 1 and 3 (`x_d = 0.5 t + 1`,
/// `y_d = 0.25 t + 0.5`) are [`Line::PAPER`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Line {
    /// Start point x \[m\].
    pub x0_m: f64,
    /// Start point y \[m\].
    pub y0_m: f64,
    /// Speed along the line [m/s].
    pub speed_m_s: f64,
    /// Direction θ of travel from the x axis \[rad\].
    pub direction_rad: f64,
}

impl Line {
    /// Paper case 1/3: `x_d = 0.5 t + 1`, `y_d = 0.25 t + 0.5`.
    pub const PAPER: Line = Line {
        x0_m: 1.0,
        y0_m: 0.5,
        // sqrt(0.5^2 + 0.25^2)
        speed_m_s: 0.559_016_994_374_947_4,
        // atan2(0.25, 0.5)
        direction_rad: 0.463_647_609_000_806_1,
    };

    /// The reference point at `t` \[s\].
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        self.eval_with(t, crate::fastmath::sin_cos)
    }

    /// [`Line::eval`] with the sine/cosine supplied (see [`super::Circle::eval_with`]).
    #[inline(always)]
    pub fn eval_with(&self, t: f64, mut sin_cos: impl FnMut(f64) -> (f64, f64)) -> RefPoint {
        let (s, c) = sin_cos(self.direction_rad);
        let (vx, vy) = (self.speed_m_s * c, self.speed_m_s * s);
        RefPoint { p: [self.x0_m + vx * t, self.y0_m + vy * t], v: [vx, vy], a: [0.0; 2], j: [0.0; 2] }
    }

    /// Derivative bounds.
    pub fn bounds(&self) -> DerivBounds {
        DerivBounds { vel: self.speed_m_s.abs(), acc: 0.0, jerk: 0.0 }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values or a speed outside [0, 10] m/s.
    pub fn validate(&self) -> Result<()> {
        check_range("trajectory.x0_m", self.x0_m, -1e6, 1e6)?;
        check_range("trajectory.y0_m", self.y0_m, -1e6, 1e6)?;
        check_range("trajectory.speed_m_s", self.speed_m_s, 0.0, 10.0)?;
        check_range("trajectory.direction_rad", self.direction_rad, -100.0, 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory};
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn paper_line_matches_the_paper() {
        let l = Line::PAPER;
        let p = l.eval(4.0);
        assert_relative_eq!(p.p[0], 0.5 * 4.0 + 1.0, epsilon = 1e-12);
        assert_relative_eq!(p.p[1], 0.25 * 4.0 + 0.5, epsilon = 1e-12);
        assert_relative_eq!(p.v[0], 0.5, epsilon = 1e-12);
        assert_relative_eq!(p.v[1], 0.25, epsilon = 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let t = Trajectory::Line(Line { x0_m: -2.0, y0_m: 3.0, speed_m_s: 1.3, direction_rad: 2.0 });
        let times: Vec<f64> = (0..50).map(|i| 0.37 * i as f64 + 0.01).collect();
        assert!(max_fd_error(&t, &times, 1e-4) < 1e-7);
    }
}
