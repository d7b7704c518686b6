//! Model parameters (SPEC §1) and actuator limits.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, AuvError, Result};

/// Rigid-body and hydrodynamic parameters of the vehicle, SI units.
///
/// Fossen's 3-DOF model `M ν' + C(ν) ν + D ν = τ` with `M = diag(m - Xu_dot, m - Yv_dot,
/// Iz - Nr_dot)` and linear damping `D = -diag(Xu, Yv, Nr)` (Fossen, *Handbook of Marine Craft
/// Hydrodynamics and Motion Control*, 2nd ed., §6.3). All hydrodynamic coefficients are negative.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelParams {
    /// Mass `m` \[kg\].
    pub m_kg: f64,
    /// Yaw moment of inertia `Iz` [kg m²].
    pub iz_kgm2: f64,
    /// Linear surge damping `Xu` [kg/s] (negative).
    pub xu_kg_s: f64,
    /// Linear sway damping `Yv` [kg/s] (negative).
    pub yv_kg_s: f64,
    /// Linear yaw damping `Nr` [kg m²/s] (negative).
    pub nr_kgm2_s: f64,
    /// Surge added mass `Xu_dot` \[kg\] (negative).
    pub xu_dot_kg: f64,
    /// Sway added mass `Yv_dot` \[kg\] (negative).
    pub yv_dot_kg: f64,
    /// Yaw added inertia `Nr_dot` [kg m²] (negative).
    pub nr_dot_kgm2: f64,
}

impl ModelParams {
    /// The paper's nominal REMUS-class parameters (SPEC §1 table; paper §4, from its ref. \[14\]).
    pub const PAPER: ModelParams = ModelParams {
        m_kg: 30.48,
        iz_kgm2: 3.45,
        xu_kg_s: -8.8065,
        yv_kg_s: -65.5457,
        nr_kgm2_s: -6.7352,
        xu_dot_kg: -0.93,
        yv_dot_kg: -35.5,
        nr_dot_kgm2: -35.5,
    };

    /// The paper's parameters with Prestero's REMUS yaw added inertia `Nr_dot = -4.88 kg m²`
    /// (Prestero, MIT MSc thesis 2001, Table 4.x). SPEC §1 notes that -35.5 is probably a copy
    /// of `Yv_dot` in the paper's source; this documented variant is offered for studies.
    pub const PRESTERO_NR_DOT: ModelParams = ModelParams { nr_dot_kgm2: -4.88, ..ModelParams::PAPER };

    /// Checks physical signs and positive effective masses.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the field when a value is non-finite, when `m`, `Iz`
    /// are not positive, when a damping coefficient is positive (energy injection), or when an
    /// effective mass `m - Xu_dot`, `m - Yv_dot`, `Iz - Nr_dot` is not positive.
    pub fn validate(&self) -> Result<()> {
        check_range("params.m_kg", self.m_kg, 1e-3, 1e6)?;
        check_range("params.iz_kgm2", self.iz_kgm2, 1e-4, 1e6)?;
        check_range("params.xu_kg_s", self.xu_kg_s, -1e6, 0.0)?;
        check_range("params.yv_kg_s", self.yv_kg_s, -1e6, 0.0)?;
        check_range("params.nr_kgm2_s", self.nr_kgm2_s, -1e6, 0.0)?;
        check_range("params.xu_dot_kg", self.xu_dot_kg, -1e6, 1e6)?;
        check_range("params.yv_dot_kg", self.yv_dot_kg, -1e6, 1e6)?;
        check_range("params.nr_dot_kgm2", self.nr_dot_kgm2, -1e6, 1e6)?;
        let eff = [
            ("params.xu_dot_kg", self.m_kg - self.xu_dot_kg, "m_kg - xu_dot_kg"),
            ("params.yv_dot_kg", self.m_kg - self.yv_dot_kg, "m_kg - yv_dot_kg"),
            ("params.nr_dot_kgm2", self.iz_kgm2 - self.nr_dot_kgm2, "iz_kgm2 - nr_dot_kgm2"),
        ];
        for (field, value, name) in eff {
            if value <= 1e-6 {
                return Err(AuvError::invalid(field, value, format!("effective mass {name} must be > 0")));
            }
        }
        Ok(())
    }

    /// The derived coefficients of SPEC §1 used by the derivative and the controllers.
    pub fn coeffs(&self) -> Coeffs {
        Coeffs {
            m1: 1.0 / (self.m_kg - self.xu_dot_kg),
            m2: 1.0 / (self.m_kg - self.yv_dot_kg),
            m3: 1.0 / (self.iz_kgm2 - self.nr_dot_kgm2),
            a23: self.m_kg - self.yv_dot_kg,
            a13: self.xu_dot_kg - self.m_kg,
            a12: self.yv_dot_kg - self.xu_dot_kg,
            xu: self.xu_kg_s,
            yv: self.yv_kg_s,
            nr: self.nr_kgm2_s,
        }
    }
}

impl Default for ModelParams {
    fn default() -> Self {
        ModelParams::PAPER
    }
}

/// Derived coefficients (SPEC §1): `M1 = 1/(m - Xu_dot)`, `M2 = 1/(m - Yv_dot)`,
/// `M3 = 1/(Iz - Nr_dot)`, `a23 = m - Yv_dot`, `a13 = Xu_dot - m`, `a12 = Yv_dot - Xu_dot`,
/// plus the damping coefficients `Xu, Yv, Nr`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coeffs {
    /// `M1 = 1/(m - Xu_dot)` [1/kg].
    pub m1: f64,
    /// `M2 = 1/(m - Yv_dot)` [1/kg].
    pub m2: f64,
    /// `M3 = 1/(Iz - Nr_dot)` [1/(kg m²)].
    pub m3: f64,
    /// `a23 = m - Yv_dot` \[kg\].
    pub a23: f64,
    /// `a13 = Xu_dot - m` \[kg\].
    pub a13: f64,
    /// `a12 = Yv_dot - Xu_dot` \[kg\].
    pub a12: f64,
    /// `Xu` [kg/s].
    pub xu: f64,
    /// `Yv` [kg/s].
    pub yv: f64,
    /// `Nr` [kg m²/s].
    pub nr: f64,
}

/// Symmetric actuator limits: `|tau_u| <= tau_u_max_n`, `|tau_r| <= tau_r_max_nm`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLimits {
    /// Maximum surge thrust magnitude \[N\].
    pub tau_u_max_n: f64,
    /// Maximum yaw moment magnitude [N m].
    pub tau_r_max_nm: f64,
}

impl ActuatorLimits {
    /// The benchmark default (see README, "Defaults and why"): 80 N, 50 N m. The steady demand
    /// of every preset with the paper's disturbance stays under half of each limit (the paper
    /// circle needs 36.5 N; cancelling d_r = 0.45 on it needs 24.3 N m).
    pub const DEFAULT: ActuatorLimits = ActuatorLimits { tau_u_max_n: 80.0, tau_r_max_nm: 50.0 };

    /// # Errors
    /// [`AuvError::InvalidConfig`] unless both limits are finite and in (0, 1e5].
    pub fn validate(&self) -> Result<()> {
        crate::error::check_range_open_lo("limits.tau_u_max_n", self.tau_u_max_n, 0.0, 1e5)?;
        crate::error::check_range_open_lo("limits.tau_r_max_nm", self.tau_r_max_nm, 0.0, 1e5)
    }

    /// Clamps `(tau_u, tau_r)` to the limits. Returns the saturated pair.
    #[inline]
    pub fn saturate(&self, tau_u: f64, tau_r: f64) -> (f64, f64) {
        (tau_u.clamp(-self.tau_u_max_n, self.tau_u_max_n), tau_r.clamp(-self.tau_r_max_nm, self.tau_r_max_nm))
    }
}

impl Default for ActuatorLimits {
    fn default() -> Self {
        ActuatorLimits::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn derived_coefficients_match_spec() {
        let c = ModelParams::PAPER.coeffs();
        assert_relative_eq!(1.0 / c.m1, 31.41, epsilon = 1e-12);
        assert_relative_eq!(1.0 / c.m2, 65.98, epsilon = 1e-12);
        assert_relative_eq!(1.0 / c.m3, 38.95, epsilon = 1e-12);
        assert_relative_eq!(c.a23, 65.98, epsilon = 1e-12);
        assert_relative_eq!(c.a13, -31.41, epsilon = 1e-12);
        assert_relative_eq!(c.a12, -34.57, epsilon = 1e-12);
    }

    #[test]
    fn validation_rejects_unphysical_parameters() {
        assert!(ModelParams::PAPER.validate().is_ok());
        assert!(ModelParams::PRESTERO_NR_DOT.validate().is_ok());
        let bad = ModelParams { xu_kg_s: 1.0, ..ModelParams::PAPER };
        match bad.validate() {
            Err(AuvError::InvalidConfig { field, .. }) => assert_eq!(field, "params.xu_kg_s"),
            other => panic!("expected InvalidConfig, got {other:?}"),
        }
        let bad = ModelParams { yv_dot_kg: 40.0, ..ModelParams::PAPER };
        assert!(matches!(bad.validate(), Err(AuvError::InvalidConfig { field, .. }) if field == "params.yv_dot_kg"));
        let bad = ModelParams { m_kg: f64::NAN, ..ModelParams::PAPER };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn saturation_clamps_symmetrically() {
        let l = ActuatorLimits { tau_u_max_n: 10.0, tau_r_max_nm: 2.0 };
        assert_eq!(l.saturate(12.0, -3.0), (10.0, -2.0));
        assert_eq!(l.saturate(-1.0, 1.0), (-1.0, 1.0));
        assert!(ActuatorLimits { tau_u_max_n: 0.0, tau_r_max_nm: 1.0 }.validate().is_err());
    }
}
