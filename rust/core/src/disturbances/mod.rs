//! Disturbances acting on the vehicle, as seeded per-episode processes.
//!
//! First version: none, constant (the paper's `d_u = 0.7, d_r = 0.45`), and constants drawn per
//! episode from configurable ranges. The accelerations enter the model as in SPEC §1.

use serde::{Deserialize, Serialize};

use crate::dynamics::Medium;
use crate::error::{check_range, AuvError, Result};
use crate::rng::EnvRng;

/// Largest disturbance acceleration magnitude accepted [m/s² or rad/s²].
pub const D_MAX: f64 = 100.0;

/// How the disturbance of an episode is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// Calm water.
    #[default]
    None,
    /// The same constant accelerations every episode.
    Constant {
        /// Surge disturbance acceleration `d_u` [m/s²].
        d_u: f64,
        /// Sway disturbance acceleration `d_v` [m/s²].
        d_v: f64,
        /// Yaw disturbance acceleration `d_r` [rad/s²].
        d_r: f64,
    },
    /// Constants drawn per episode, each uniformly from `[lo, hi]`, in the order d_u, d_v, d_r.
    UniformConstant {
        /// Range of `d_u` [m/s²].
        d_u: [f64; 2],
        /// Range of `d_v` [m/s²].
        d_v: [f64; 2],
        /// Range of `d_r` [rad/s²].
        d_r: [f64; 2],
    },
}

impl DisturbanceSpec {
    /// The paper's robustness case (SPEC §6 case 3): `d_u = 0.7, d_v = 0, d_r = 0.45`.
    pub const PAPER: DisturbanceSpec = DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 };

    /// # Errors
    /// [`AuvError::InvalidConfig`] when a value is non-finite, above [`D_MAX`] in magnitude, or a
    /// range has `lo > hi`.
    pub fn validate(&self) -> Result<()> {
        match *self {
            DisturbanceSpec::None => Ok(()),
            DisturbanceSpec::Constant { d_u, d_v, d_r } => {
                check_range("disturbance.d_u", d_u, -D_MAX, D_MAX)?;
                check_range("disturbance.d_v", d_v, -D_MAX, D_MAX)?;
                check_range("disturbance.d_r", d_r, -D_MAX, D_MAX)
            }
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => {
                for (name, [lo, hi]) in [("disturbance.d_u", d_u), ("disturbance.d_v", d_v), ("disturbance.d_r", d_r)] {
                    check_range(name, lo, -D_MAX, D_MAX)?;
                    check_range(name, hi, -D_MAX, D_MAX)?;
                    if lo > hi {
                        return Err(AuvError::invalid(name, format!("[{lo}, {hi}]"), "range needs lo <= hi"));
                    }
                }
                Ok(())
            }
        }
    }

    /// The medium of a new episode. `None` and `Constant` consume no random draws.
    pub fn sample(&self, rng: &mut EnvRng) -> Medium {
        match *self {
            DisturbanceSpec::None => Medium::default(),
            DisturbanceSpec::Constant { d_u, d_v, d_r } => Medium { d_u, d_v, d_r, ..Medium::default() },
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => Medium {
                d_u: rng.uniform(d_u[0], d_u[1]),
                d_v: rng.uniform(d_v[0], d_v[1]),
                d_r: rng.uniform(d_r[0], d_r[1]),
                ..Medium::default()
            },
        }
    }

    /// The largest `|d_u|, |d_v|, |d_r|` this spec can produce.
    pub fn max_abs(&self) -> [f64; 3] {
        match *self {
            DisturbanceSpec::None => [0.0; 3],
            DisturbanceSpec::Constant { d_u, d_v, d_r } => [d_u.abs(), d_v.abs(), d_r.abs()],
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => {
                let m = |r: [f64; 2]| r[0].abs().max(r[1].abs());
                [m(d_u), m(d_v), m(d_r)]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_constants_stay_in_range_and_are_seeded() {
        let spec = DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.7], d_v: [0.0, 0.0], d_r: [0.1, 0.45] };
        spec.validate().unwrap();
        let mut a = EnvRng::new(3);
        let mut b = EnvRng::new(3);
        for _ in 0..1000 {
            let m = spec.sample(&mut a);
            assert_eq!(m, spec.sample(&mut b));
            assert!((-0.5..0.7).contains(&m.d_u) && m.d_v == 0.0 && (0.1..0.45).contains(&m.d_r));
        }
    }

    #[test]
    fn invalid_ranges_are_rejected_with_the_field() {
        let bad = DisturbanceSpec::UniformConstant { d_u: [1.0, 0.0], d_v: [0.0, 0.0], d_r: [0.0, 0.0] };
        assert!(matches!(bad.validate(), Err(AuvError::InvalidConfig { field, .. }) if field == "disturbance.d_u"));
        let bad = DisturbanceSpec::Constant { d_u: f64::NAN, d_v: 0.0, d_r: 0.0 };
        assert!(bad.validate().is_err());
    }
}
