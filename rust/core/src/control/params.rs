//! Controller parameters (SPEC §2, §4, §6) and their validation.

use serde::{Deserialize, Serialize};

use super::dvter::DvterGains;
use crate::error::{check_range, check_range_open_lo, AuvError, Result};

/// Parameters of the DVTER law and the NFTSM/NTSMC controller, in the paper's symbols.
///
/// - DVTER (SPEC §2, eq. 15): `g_x, g_y` [m/s] (saturation of the position correction speed),
///   `h_x, h_y` [1/s] (its slope near zero error).
/// - Surfaces (SPEC §4, eqs. 28-29): `S1 = u~_e + alpha1 sig^gamma1(u~_e) + beta1 sig^gamma2(u_e)`,
///   `S2 = v_e + alpha2 sig^gamma1(v_e) + beta2 sig^gamma2(v_e')`.
/// - Reaching law: switching gains `k1, k2`, linear gains `l1, l2`, boundary layer `phi`
///   (Remark 3; the same `phi` for both surfaces).
/// - `ue_int0`: initial value of the integral `u~_e(0)` \[m\] (paper: 0.05).
/// - `den_min`: the denominator guard of SPEC §4 on `u_d + M2 a13 u` [m/s].
///
/// NTSMC (\[21\]) is read as `alpha1 = alpha2 = 0` (SPEC §5), see [`ControllerParams::ntsmc`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// DVTER saturation level `g_x` [m/s] (> 0).
    pub g_x: f64,
    /// DVTER saturation level `g_y` [m/s] (> 0).
    pub g_y: f64,
    /// DVTER slope `h_x` [1/s] (> 0).
    pub h_x: f64,
    /// DVTER slope `h_y` [1/s] (> 0).
    pub h_y: f64,
    /// Fast-term gain `alpha1` of `S1` (>= 0; 0 is NTSMC).
    pub alpha1: f64,
    /// Fast-term gain `alpha2` of `S2` (>= 0; 0 is NTSMC).
    pub alpha2: f64,
    /// Terminal-term gain `beta1` of `S1` (> 0).
    pub beta1: f64,
    /// Terminal-term gain `beta2` of `S2` (> 0).
    pub beta2: f64,
    /// Fast-term exponent `gamma1` (> `gamma2`).
    pub gamma1: f64,
    /// Terminal-term exponent `gamma2` (in (1, 2)).
    pub gamma2: f64,
    /// Switching gain `k1` of the surge reaching law (> 0).
    pub k1: f64,
    /// Switching gain `k2` of the sway/yaw reaching law (> 0).
    pub k2: f64,
    /// Linear gain `l1` of the surge reaching law (>= 0).
    pub l1: f64,
    /// Linear gain `l2` of the sway/yaw reaching law (>= 0).
    pub l2: f64,
    /// Boundary-layer thickness `phi` of `sat` (> 0).
    pub phi: f64,
    /// Initial integral `u~_e(0)` \[m\].
    pub ue_int0: f64,
    /// Minimum magnitude of the `tau_r` denominator `u_d + M2 a13 u` [m/s] (> 0).
    pub den_min: f64,
}

impl ControllerParams {
    /// Paper case 1 (line; SPEC §6; paper §4): `g = 2, h = 0.5, u~_e(0) = 0.05, phi = 0.01,
    /// alpha1 = alpha2 = 1, beta1 = beta2 = 1.3, gamma1 = 7/3, gamma2 = 5/3`, plus SPEC §6's
    /// defaults for what the paper omits: `k1 = k2 = l1 = l2 = 10`, and the guard
    /// `den_min = 0.01` (SPEC §4). Also used for case 3 (SPEC §6: case-3 gains not stated).
    pub const PAPER_CASE1: ControllerParams = ControllerParams {
        g_x: 2.0,
        g_y: 2.0,
        h_x: 0.5,
        h_y: 0.5,
        alpha1: 1.0,
        alpha2: 1.0,
        beta1: 1.3,
        beta2: 1.3,
        gamma1: 7.0 / 3.0,
        gamma2: 5.0 / 3.0,
        k1: 10.0,
        k2: 10.0,
        l1: 10.0,
        l2: 10.0,
        phi: 0.01,
        ue_int0: 0.05,
        den_min: 0.01,
    };

    /// Paper case 2 (circle; SPEC §6): as case 1 but `alpha2 = 1.5, beta1 = 1.5, beta2 = 2`.
    pub const PAPER_CASE2: ControllerParams =
        ControllerParams { alpha1: 1.0, alpha2: 1.5, beta1: 1.5, beta2: 2.0, ..ControllerParams::PAPER_CASE1 };

    /// The NTSMC baseline of the paper's ref. \[21\] under SPEC §5's reading: the same surfaces
    /// and laws without the fast terms, `alpha1 = alpha2 = 0`; every other parameter unchanged.
    #[must_use]
    pub fn ntsmc(self) -> Self {
        ControllerParams { alpha1: 0.0, alpha2: 0.0, ..self }
    }

    /// Names accepted by [`ControllerParams::preset`].
    pub const PRESET_NAMES: [&'static str; 2] = ["paper_case1", "paper_case2"];

    /// A named parameter set: `"paper_case1"` ([`ControllerParams::PAPER_CASE1`], lines and
    /// case 3) or `"paper_case2"` ([`ControllerParams::PAPER_CASE2`], circles). These are the
    /// NFTSM sets; apply [`ControllerParams::ntsmc`] for the baseline.
    ///
    /// ```
    /// use auv_core::control::ControllerParams;
    /// assert_eq!(ControllerParams::preset("paper_case2").unwrap(), ControllerParams::PAPER_CASE2);
    /// assert!(ControllerParams::preset("paper").is_err());
    /// ```
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `controller.preset`) for an unknown name, listing the
    /// known ones.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper_case1" => Ok(ControllerParams::PAPER_CASE1),
            "paper_case2" => Ok(ControllerParams::PAPER_CASE2),
            other => Err(AuvError::invalid(
                "controller.preset",
                format!("{other:?}"),
                format!("expected one of {:?}", ControllerParams::PRESET_NAMES),
            )),
        }
    }

    /// Parses a JSON object holding every field (unknown fields are rejected) and validates it.
    ///
    /// # Errors
    /// [`AuvError::Parse`] for malformed JSON, a missing or unknown field or a wrong type;
    /// [`AuvError::InvalidConfig`] from [`ControllerParams::validate`].
    pub fn from_json(s: &str) -> Result<Self> {
        let p: ControllerParams = serde_json::from_str(s).map_err(|e| AuvError::Parse(e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// The parameters as a JSON object (field names as in the struct).
    pub fn to_json(&self) -> String {
        // Serialising a flat struct of numbers cannot fail (non-finite values become null).
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The DVTER gains `(g_x, g_y, h_x, h_y)`.
    #[inline]
    pub fn dvter_gains(&self) -> DvterGains {
        DvterGains { g_x: self.g_x, g_y: self.g_y, h_x: self.h_x, h_y: self.h_y }
    }

    /// Checks the ranges of SPEC §2 and §4.
    ///
    /// `g_x, g_y, h_x, h_y` in (0, 1e3]; `alpha1, alpha2` in [0, 1e3] (0 allowed: NTSMC,
    /// SPEC §5); `beta1, beta2` in (0, 1e3]; `1 < gamma2 < 2`; `gamma2 < gamma1 <= 10`;
    /// `k1, k2` in (0, 1e6]; `l1, l2` in [0, 1e6]; `phi` in (0, 1e3]; `ue_int0` in [-1e3, 1e3];
    /// `den_min` in (0, 1e3]. All values must be finite.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first offending field, prefixed `controller.`.
    pub fn validate(&self) -> Result<()> {
        check_range_open_lo("controller.g_x", self.g_x, 0.0, 1e3)?;
        check_range_open_lo("controller.g_y", self.g_y, 0.0, 1e3)?;
        check_range_open_lo("controller.h_x", self.h_x, 0.0, 1e3)?;
        check_range_open_lo("controller.h_y", self.h_y, 0.0, 1e3)?;
        check_range("controller.alpha1", self.alpha1, 0.0, 1e3)?;
        check_range("controller.alpha2", self.alpha2, 0.0, 1e3)?;
        check_range_open_lo("controller.beta1", self.beta1, 0.0, 1e3)?;
        check_range_open_lo("controller.beta2", self.beta2, 0.0, 1e3)?;
        if !(self.gamma2.is_finite() && self.gamma2 > 1.0 && self.gamma2 < 2.0) {
            return Err(AuvError::invalid("controller.gamma2", self.gamma2, "must be finite and in (1, 2)"));
        }
        if !(self.gamma1.is_finite() && self.gamma1 > self.gamma2 && self.gamma1 <= 10.0) {
            return Err(AuvError::invalid(
                "controller.gamma1",
                self.gamma1,
                format!("must be finite and in (gamma2, 10] = ({}, 10]", self.gamma2),
            ));
        }
        check_range_open_lo("controller.k1", self.k1, 0.0, 1e6)?;
        check_range_open_lo("controller.k2", self.k2, 0.0, 1e6)?;
        check_range("controller.l1", self.l1, 0.0, 1e6)?;
        check_range("controller.l2", self.l2, 0.0, 1e6)?;
        check_range_open_lo("controller.phi", self.phi, 0.0, 1e3)?;
        check_range("controller.ue_int0", self.ue_int0, -1e3, 1e3)?;
        check_range_open_lo("controller.den_min", self.den_min, 0.0, 1e3)
    }
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams::PAPER_CASE1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_cases_validate_and_ntsmc_zeroes_alpha() {
        for p in [ControllerParams::PAPER_CASE1, ControllerParams::PAPER_CASE2] {
            assert!(p.validate().is_ok());
            let n = p.ntsmc();
            assert!(n.validate().is_ok());
            assert_eq!((n.alpha1, n.alpha2), (0.0, 0.0));
            assert_eq!(ControllerParams { alpha1: p.alpha1, alpha2: p.alpha2, ..n }, p);
        }
        let c2 = ControllerParams::PAPER_CASE2;
        assert_eq!((c2.alpha1, c2.alpha2, c2.beta1, c2.beta2), (1.0, 1.5, 1.5, 2.0));
    }

    #[test]
    fn presets_and_json_helpers() {
        for name in ControllerParams::PRESET_NAMES {
            let p = ControllerParams::preset(name).unwrap();
            assert_eq!(ControllerParams::from_json(&p.to_json()).unwrap(), p);
        }
        assert!(matches!(
            ControllerParams::preset("case3"),
            Err(AuvError::InvalidConfig { field, .. }) if field == "controller.preset"
        ));
        let bad = ControllerParams { k1: -1.0, ..ControllerParams::PAPER_CASE1 }.to_json();
        assert!(matches!(
            ControllerParams::from_json(&bad),
            Err(AuvError::InvalidConfig { field, .. }) if field == "controller.k1"
        ));
        assert!(matches!(ControllerParams::from_json("{\"k1\": 1.0}"), Err(AuvError::Parse(_))));
    }

    #[test]
    fn serde_round_trip_and_unknown_fields() {
        let p = ControllerParams::PAPER_CASE2;
        let s = serde_json::to_string(&p).unwrap();
        let q: ControllerParams = serde_json::from_str(&s).unwrap();
        assert_eq!(p, q);
        let bad = s.replacen('{', "{\"kappa\":1.0,", 1);
        assert!(serde_json::from_str::<ControllerParams>(&bad).is_err());
    }
}
