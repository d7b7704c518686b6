//! Seeded random circles: a sustained turn of random radius, rim speed and direction, the
//! reference that random smooth members never are (their course stays within ±90° of a base
//! direction, so none of them turns a full loop; issue 17).

use std::f64::consts::TAU;

use serde::{Deserialize, Serialize};

use super::{Circle, DerivBounds};
use crate::error::{check_range, check_range_open_lo, Result};
use crate::rng::EnvRng;

/// The family random circles are drawn from: radius in `[radius_min_m, radius_max_m]`, rim
/// speed in `[speed_min_m_s, speed_max_m_s]`, either direction with probability 1/2.
///
/// [`RandomCircleSpec::sample`] draws, in this order (four draws of the stream, whatever the
/// ranges): the radius `R ~ U[radius_min, radius_max)`, the rim speed
/// `V ~ U[speed_min, speed_max)`, the direction (counter-clockwise when `U[0, 1) < 1/2`,
/// so `ω = ±V/R`) and the phase `φ ~ U[0, 2π)`; the centre is then placed so that
/// `p(0) = (0, 0)`: `c = -R (cos φ, sin φ)` (the sine and cosine from
/// [`crate::fastmath::sin_cos`], the same bits on every platform), like a random smooth
/// member's start (the initial-state distribution is relative to `p(0)`).
///
/// Fields left out of a configuration take [`RandomCircleSpec::DEFAULT`]'s values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomCircleSpec {
    /// Smallest radius \[m\].
    pub radius_min_m: f64,
    /// Largest radius \[m\].
    pub radius_max_m: f64,
    /// Lowest rim speed [m/s].
    pub speed_min_m_s: f64,
    /// Highest rim speed [m/s].
    pub speed_max_m_s: f64,
}

impl RandomCircleSpec {
    /// Radii from the paper circle's 1 m to 10 m, at the default random family's speeds
    /// (0.4 to 1.2 m/s).
    pub const DEFAULT: RandomCircleSpec =
        RandomCircleSpec { radius_min_m: 1.0, radius_max_m: 10.0, speed_min_m_s: 0.4, speed_max_m_s: 1.2 };

    /// Draws one circle (see the type's docs for the draw order) with `p(0) = (0, 0)`.
    /// Assumes a validated spec; it never panics.
    pub fn sample(&self, rng: &mut EnvRng) -> Circle {
        let radius = rng.uniform(self.radius_min_m, self.radius_max_m);
        let speed = rng.uniform(self.speed_min_m_s, self.speed_max_m_s);
        let omega = if rng.unit() < 0.5 { speed / radius } else { -speed / radius };
        let phase = rng.uniform(0.0, TAU);
        let (s, c) = crate::fastmath::sin_cos(phase);
        // `Circle::eval` at t = 0 takes the same sine and cosine (ω 0 + φ = φ), so p(0) is 0 exactly
        Circle { cx_m: -(radius * c), cy_m: -(radius * s), radius_m: radius, omega_rad_s: omega, phase_rad: phase }
    }

    /// Bounds valid for every member: `|x_d'|, |y_d'| <= speed_max`,
    /// `|x_d''|, |y_d''| <= speed_max² / radius_min` and `|x_d'''|, |y_d'''| <= speed_max³ /
    /// radius_min²` (a member's are `V`, `V²/R`, `V³/R²`).
    pub fn bounds(&self) -> DerivBounds {
        let (v, r) = (self.speed_max_m_s.abs(), self.radius_min_m.abs());
        DerivBounds { vel: v, acc: v * v / r, jerk: v * v * v / (r * r) }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, `radius_min_m` outside
    /// (0, 1e4] m, `radius_max_m` outside [`radius_min_m`, 1e4], `speed_min_m_s` outside
    /// (0, 10] m/s or `speed_max_m_s` outside [`speed_min_m_s`, 10] (the ranges of
    /// [`Circle::validate`], which every member then passes).
    pub fn validate(&self) -> Result<()> {
        check_range_open_lo("trajectory.radius_min_m", self.radius_min_m, 0.0, 1e4)?;
        check_range("trajectory.radius_max_m", self.radius_max_m, self.radius_min_m, 1e4)?;
        check_range_open_lo("trajectory.speed_min_m_s", self.speed_min_m_s, 0.0, 10.0)?;
        check_range("trajectory.speed_max_m_s", self.speed_max_m_s, self.speed_min_m_s, 10.0)
    }
}

impl Default for RandomCircleSpec {
    fn default() -> Self {
        RandomCircleSpec::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory};
    use super::*;
    use crate::error::invalid_field;

    fn specs() -> Vec<RandomCircleSpec> {
        let d = RandomCircleSpec::DEFAULT;
        vec![
            d,
            RandomCircleSpec { radius_min_m: 1.0, radius_max_m: 1.0, speed_min_m_s: 1.0, speed_max_m_s: 1.0 },
            RandomCircleSpec { radius_min_m: 0.01, radius_max_m: 1e4, speed_min_m_s: 1e-3, speed_max_m_s: 10.0 },
        ]
    }

    #[test]
    fn same_seed_same_circle_bit_for_bit() {
        for spec in specs() {
            for seed in 0..50 {
                let (a, b) = (spec.sample(&mut EnvRng::new(seed)), spec.sample(&mut EnvRng::new(seed)));
                let bits = |c: &Circle| [c.cx_m, c.cy_m, c.radius_m, c.omega_rad_s, c.phase_rad].map(f64::to_bits);
                assert_eq!(bits(&a), bits(&b));
            }
        }
        let d = RandomCircleSpec::DEFAULT;
        assert_ne!(d.sample(&mut EnvRng::new(1)), d.sample(&mut EnvRng::new(2)));
    }

    #[test]
    fn draw_count_is_four() {
        for spec in specs() {
            for seed in 0..20 {
                let mut a = EnvRng::new(seed);
                let _ = spec.sample(&mut a);
                let mut b = EnvRng::new(seed);
                for _ in 0..4 {
                    let _ = b.next_u64();
                }
                assert_eq!(a.next_u64(), b.next_u64());
            }
        }
    }

    #[test]
    fn members_start_at_the_origin_within_range_and_bounds() {
        let tol = 1e-9;
        for (i, spec) in specs().iter().enumerate() {
            let fam = spec.bounds();
            let mut rng = EnvRng::new(40 + i as u64);
            let (mut ccw, mut cw) = (0, 0);
            for _ in 0..400 {
                let c = spec.sample(&mut rng);
                assert!(c.validate().is_ok(), "{c:?}");
                let r = c.radius_m;
                let v = r * c.omega_rad_s.abs();
                assert!(r >= spec.radius_min_m && r <= spec.radius_max_m, "{c:?}");
                assert!(v >= spec.speed_min_m_s * (1.0 - tol) && v <= spec.speed_max_m_s * (1.0 + tol), "{c:?}");
                assert!((0.0..TAU).contains(&c.phase_rad));
                if c.omega_rad_s > 0.0 {
                    ccw += 1;
                } else {
                    cw += 1;
                }
                let t = Trajectory::Circle(c);
                assert_eq!(t.eval(0.0).p, [0.0, 0.0], "{c:?}");
                assert_eq!(t.eval_portable(0.0).p, [0.0, 0.0], "{c:?}");
                let b = t.bounds();
                assert!(b.vel <= fam.vel * (1.0 + tol) && b.acc <= fam.acc * (1.0 + tol));
                assert!(b.jerk <= fam.jerk * (1.0 + tol));
                for k in 0..200 {
                    let q = t.eval(0.37 * k as f64);
                    for a in 0..2 {
                        assert!(q.v[a].abs() <= fam.vel * (1.0 + tol) && q.a[a].abs() <= fam.acc * (1.0 + tol));
                        assert!(q.j[a].abs() <= fam.jerk * (1.0 + tol));
                    }
                }
            }
            // 400 fair coin flips: each side at least 150 (the chance of fewer is below 1e-6)
            assert!(ccw >= 150 && cw >= 150, "{ccw} counter-clockwise, {cw} clockwise");
        }
    }

    #[test]
    fn the_radius_and_speed_fill_their_ranges() {
        let d = RandomCircleSpec::DEFAULT;
        let mut rng = EnvRng::new(3);
        let cs: Vec<Circle> = (0..2000).map(|_| d.sample(&mut rng)).collect();
        let r_lo = cs.iter().map(|c| c.radius_m).fold(f64::INFINITY, f64::min);
        let r_hi = cs.iter().map(|c| c.radius_m).fold(0.0, f64::max);
        let v = |c: &Circle| c.radius_m * c.omega_rad_s.abs();
        let v_lo = cs.iter().map(v).fold(f64::INFINITY, f64::min);
        let v_hi = cs.iter().map(v).fold(0.0, f64::max);
        assert!(r_lo < 1.05 && r_hi > 9.95, "{r_lo}..{r_hi}");
        assert!(v_lo < 0.41 && v_hi > 1.19, "{v_lo}..{v_hi}");
        // the mean radius of U[1, 10) is 5.5; its standard error over 2000 draws is 0.06
        let mean = cs.iter().map(|c| c.radius_m).sum::<f64>() / cs.len() as f64;
        assert!((mean - 5.5).abs() < 0.3, "{mean}");
    }

    #[test]
    fn members_match_finite_differences() {
        let mut rng = EnvRng::new(8);
        let times: Vec<f64> = (0..50).map(|i| 0.41 * i as f64 + 0.01).collect();
        for _ in 0..20 {
            let t = Trajectory::Circle(RandomCircleSpec::DEFAULT.sample(&mut rng));
            assert!(max_fd_error(&t, &times, 1e-4) < 1e-6, "{t:?}");
        }
    }

    #[test]
    fn validate_names_the_field() {
        for s in specs() {
            assert!(s.validate().is_ok(), "{s:?}");
        }
        let d = RandomCircleSpec::DEFAULT;
        let f = |s: RandomCircleSpec| invalid_field(s.validate());
        assert_eq!(f(RandomCircleSpec { radius_min_m: 0.0, ..d }), "trajectory.radius_min_m");
        assert_eq!(f(RandomCircleSpec { radius_min_m: f64::NAN, ..d }), "trajectory.radius_min_m");
        assert_eq!(f(RandomCircleSpec { radius_min_m: 20.0, ..d }), "trajectory.radius_max_m");
        assert_eq!(f(RandomCircleSpec { radius_max_m: 2e4, ..d }), "trajectory.radius_max_m");
        assert_eq!(f(RandomCircleSpec { speed_min_m_s: -1.0, ..d }), "trajectory.speed_min_m_s");
        assert_eq!(f(RandomCircleSpec { speed_max_m_s: 0.3, ..d }), "trajectory.speed_max_m_s");
        assert_eq!(f(RandomCircleSpec { speed_max_m_s: f64::INFINITY, ..d }), "trajectory.speed_max_m_s");
        assert_eq!(f(RandomCircleSpec { speed_min_m_s: 11.0, speed_max_m_s: 12.0, ..d }), "trajectory.speed_min_m_s");
    }

    #[test]
    fn serde_fills_defaults_and_refuses_unknown_fields() {
        let s: RandomCircleSpec = serde_json::from_str(r#"{"radius_max_m": 3.0}"#).unwrap();
        assert_eq!(s, RandomCircleSpec { radius_max_m: 3.0, ..RandomCircleSpec::DEFAULT });
        assert!(serde_json::from_str::<RandomCircleSpec>(r#"{"radius_m": 3.0}"#).is_err());
    }
}
