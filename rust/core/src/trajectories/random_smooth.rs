//! Seeded random smooth trajectories (placeholder: being implemented).

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::Result;
use crate::rng::EnvRng;

/// A smooth random trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSmooth {
    /// Base speed [m/s].
    pub speed_m_s: f64,
}

impl RandomSmooth {
    /// The reference point at `t` [s].
    pub fn eval(&self, t: f64) -> RefPoint {
        RefPoint { p: [self.speed_m_s * t, 0.0], v: [self.speed_m_s, 0.0], ..RefPoint::default() }
    }
    /// Derivative bounds.
    pub fn bounds(&self) -> DerivBounds {
        DerivBounds { vel: self.speed_m_s, ..DerivBounds::default() }
    }
    /// # Errors
    /// Never yet.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}

/// The family random trajectories are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSmoothSpec {
    /// Minimum speed [m/s].
    pub speed_min_m_s: f64,
    /// Maximum speed [m/s].
    pub speed_max_m_s: f64,
}

impl RandomSmoothSpec {
    /// Draws one trajectory.
    pub fn sample(&self, rng: &mut EnvRng) -> RandomSmooth {
        RandomSmooth { speed_m_s: rng.uniform(self.speed_min_m_s, self.speed_max_m_s) }
    }
    /// Bounds for every trajectory of the family.
    pub fn bounds(&self) -> DerivBounds {
        DerivBounds { vel: self.speed_max_m_s, ..DerivBounds::default() }
    }
    /// # Errors
    /// Never yet.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}
