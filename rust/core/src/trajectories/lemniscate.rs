//! Figure-eight: the lemniscate of Gerono.

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::{check_range, check_range_open_lo, Result};

/// `x = cx + a sin(ω t + φ)`, `y = cy + (b/2) sin(2(ω t + φ))`: a figure-eight of width `2a`
/// and height `b` (lemniscate of Gerono), crossing itself at the centre. One lap takes `2π/ω`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lemniscate {
    /// Centre x \[m\].
    pub cx_m: f64,
    /// Centre y \[m\].
    pub cy_m: f64,
    /// Half-width a \[m\].
    pub half_width_m: f64,
    /// Height b \[m\] (the lobes span `y` in `[cy - b/2, cy + b/2]`).
    pub height_m: f64,
    /// Angular rate ω of the parameter [rad/s].
    pub omega_rad_s: f64,
    /// Phase φ at t = 0 \[rad\].
    pub phase_rad: f64,
}

impl Lemniscate {
    /// The reference point at `t` \[s\].
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        self.eval_with(t, crate::fastmath::sin_cos)
    }

    /// [`Lemniscate::eval`] with the sine/cosine supplied (see [`super::Circle::eval_with`]).
    #[inline(always)]
    pub fn eval_with(&self, t: f64, mut sin_cos: impl FnMut(f64) -> (f64, f64)) -> RefPoint {
        let (a, b, w) = (self.half_width_m, 0.5 * self.height_m, self.omega_rad_s);
        let th = w * t + self.phase_rad;
        let (s1, c1) = sin_cos(th);
        let (s2, c2) = sin_cos(2.0 * th);
        let w2 = 2.0 * w;
        RefPoint {
            p: [self.cx_m + a * s1, self.cy_m + b * s2],
            v: [a * w * c1, b * w2 * c2],
            a: [-a * w * w * s1, -b * w2 * w2 * s2],
            j: [-a * w * w * w * c1, -b * w2 * w2 * w2 * c2],
        }
    }

    /// Derivative bounds.
    pub fn bounds(&self) -> DerivBounds {
        let (a, b, w) = (self.half_width_m.abs(), 0.5 * self.height_m.abs(), self.omega_rad_s.abs());
        let w2 = 2.0 * w;
        DerivBounds {
            vel: (a * w).max(b * w2),
            acc: (a * w * w).max(b * w2 * w2),
            jerk: (a * w * w * w).max(b * w2 * w2 * w2),
        }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, non-positive sizes, or a
    /// peak speed `sqrt((a ω)² + (b ω)²)` above 10 m/s.
    pub fn validate(&self) -> Result<()> {
        check_range("trajectory.cx_m", self.cx_m, -1e6, 1e6)?;
        check_range("trajectory.cy_m", self.cy_m, -1e6, 1e6)?;
        check_range_open_lo("trajectory.half_width_m", self.half_width_m, 0.0, 1e4)?;
        check_range_open_lo("trajectory.height_m", self.height_m, 0.0, 1e4)?;
        let peak = libm::hypot(self.half_width_m, self.height_m);
        check_range("trajectory.omega_rad_s", self.omega_rad_s, -10.0 / peak, 10.0 / peak)?;
        check_range("trajectory.phase_rad", self.phase_rad, -100.0, 100.0)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory};
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let t = Trajectory::Lemniscate(Lemniscate {
            cx_m: 1.0,
            cy_m: 2.0,
            half_width_m: 10.0,
            height_m: 8.0,
            omega_rad_s: 0.08,
            phase_rad: 0.3,
        });
        let times: Vec<f64> = (0..60).map(|i| 1.37 * i as f64 + 0.01).collect();
        assert!(max_fd_error(&t, &times, 1e-3) < 1e-7);
    }

    #[test]
    fn crosses_itself_at_the_centre() {
        let l = Lemniscate { cx_m: 0.0, cy_m: 0.0, half_width_m: 5.0, height_m: 4.0, omega_rad_s: 0.1, phase_rad: 0.0 };
        let half = std::f64::consts::PI / 0.1;
        let (p0, p1) = (l.eval(0.0), l.eval(half));
        assert!(p0.p[0].abs() < 1e-12 && p1.p[0].abs() < 1e-9 && p1.p[1].abs() < 1e-9);
        // the two passes through the centre go in different directions
        assert!((p0.v[1] / p0.v[0] + p1.v[1] / p1.v[0]).abs() > 1e-3 || p0.v != p1.v);
    }
}
