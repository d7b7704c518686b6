//! Lawnmower survey pattern (placeholder: being implemented).

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::Result;

/// Lawnmower survey: parallel legs joined by smooth turns.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lawnmower {
    /// Leg length [m].
    pub leg_length_m: f64,
    /// Spacing between legs [m].
    pub spacing_m: f64,
    /// Speed along the path [m/s].
    pub speed_m_s: f64,
}

impl Lawnmower {
    /// The reference point at `t` [s].
    pub fn eval(&self, _t: f64) -> RefPoint {
        RefPoint::default()
    }
    /// Derivative bounds.
    pub fn bounds(&self) -> DerivBounds {
        DerivBounds::default()
    }
    /// # Errors
    /// Never yet.
    pub fn validate(&self) -> Result<()> {
        Ok(())
    }
}
