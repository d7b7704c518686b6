//! The controllers as baseline *policies*: they act from the observation an agent sees
//! (`crate::task::OBS_NAMES`), at the env's control period, within the env's actuator limits,
//! on the nominal model. Used by the Python predictors and the batched evaluation.

use crate::dynamics::{ActuatorLimits, Coeffs, ModelParams};
use crate::error::{check_range_open_lo, Result};
use crate::task::OBS_DIM;

use super::{control, ControlOutput, ControllerInput, ControllerMemory, ControllerParams};

/// Builds the controller input from one observation row (indices of `OBS_NAMES`): errors
/// 0-1, heading as (cos, sin) 2-3, body velocities 4-6, reference derivatives 7-12.
#[inline]
pub fn input_from_obs(obs: &[f32; OBS_DIM]) -> ControllerInput {
    let o = |k: usize| obs.get(k).map_or(0.0, |x| f64::from(*x));
    ControllerInput {
        x_e: o(0),
        y_e: o(1),
        cos_psi: o(2),
        sin_psi: o(3),
        u: o(4),
        v: o(5),
        r: o(6),
        ref_v: [o(7), o(8)],
        ref_a: [o(9), o(10)],
        ref_j: [o(11), o(12)],
    }
}

/// One policy decision: the normalised action, which channels saturated, and the raw law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// Normalised action `(tau_u / tau_u_max, tau_r / tau_r_max)` after saturation, in [-1, 1].
    pub action: [f64; 2],
    /// Whether `tau_u`, `tau_r` were clipped by the actuator limits.
    pub saturated: [bool; 2],
    /// The unsaturated law and its diagnostics.
    pub raw: ControlOutput,
}

/// NFTSM or NTSMC (by its parameters) as a policy for a given env configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselinePolicy {
    /// Controller parameters.
    pub params: ControllerParams,
    /// Nominal model coefficients (the controller never sees the randomised plant).
    pub nominal: Coeffs,
    /// The env's actuator limits.
    pub limits: ActuatorLimits,
    /// The env's control period [s] (the integral `u~_e` advances by it).
    pub dt_s: f64,
}

impl BaselinePolicy {
    /// # Errors
    /// [`crate::AuvError::InvalidConfig`] for invalid parameters, limits or period.
    pub fn new(params: ControllerParams, nominal: &ModelParams, limits: ActuatorLimits, dt_s: f64) -> Result<Self> {
        params.validate()?;
        nominal.validate()?;
        limits.validate()?;
        check_range_open_lo("dt_s", dt_s, 0.0, 1.0)?;
        Ok(BaselinePolicy { params, nominal: nominal.coeffs(), limits, dt_s })
    }

    /// Computes the action for `obs` and advances the controller memory by one period.
    /// A non-finite raw command (impossible for finite observations, see the control tests)
    /// falls back to a zero action rather than propagating NaN.
    #[inline]
    pub fn act(&self, mem: &mut ControllerMemory, obs: &[f32; OBS_DIM]) -> Decision {
        let inp = input_from_obs(obs);
        let raw = control(&self.nominal, &self.params, mem, &inp);
        let (tu, tr) = (raw.tau_u, raw.tau_r);
        let (su, sr) = self.limits.saturate(tu, tr);
        let finite = su.is_finite() && sr.is_finite();
        let action = if finite { [su / self.limits.tau_u_max_n, sr / self.limits.tau_r_max_nm] } else { [0.0, 0.0] };
        mem.advance(&raw, self.dt_s);
        Decision { action, saturated: [su != tu, sr != tr], raw }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::State;
    use crate::task::{observe, TaskConfig};
    use crate::trajectories::{Line, Trajectory};

    #[test]
    fn acting_from_the_observation_matches_the_state_law() {
        let cfg = TaskConfig::default();
        let p = ControllerParams::PAPER_CASE1;
        let pol =
            BaselinePolicy::new(p, &ModelParams::PAPER, ActuatorLimits { tau_u_max_n: 1e5, tau_r_max_nm: 1e5 }, 0.05)
                .unwrap();
        let traj = Trajectory::Line(Line::PAPER);
        let rf = traj.eval(1.3);
        let s = State { x: 0.3, y: -0.2, psi: 0.4, u: 0.2, v: -0.05, r: 0.1 };
        let (sn, cs) = s.psi.sin_cos();
        let mut obs = [0f32; OBS_DIM];
        let mut bounds = cfg.obs_bounds();
        bounds.iter_mut().for_each(|b| *b = 1e9);
        observe(&s, sn, cs, &rf, [0.0, 0.0], &bounds, &mut obs);
        let mut m1 = ControllerMemory::new(&p);
        let m2 = ControllerMemory::new(&p);
        let d = pol.act(&mut m1, &obs);
        let exact = control(&ModelParams::PAPER.coeffs(), &p, &m2, &ControllerInput::from_state(&s, &rf));
        // the observation is float32: agreement to single precision
        assert!((d.raw.tau_u - exact.tau_u).abs() < 1e-4 * (1.0 + exact.tau_u.abs()));
        assert!((d.raw.tau_r - exact.tau_r).abs() < 1e-3 * (1.0 + exact.tau_r.abs()));
        assert!((m1.ue_int - (m2.ue_int + exact.u_e * 0.05)).abs() < 1e-6);
        assert_eq!(d.saturated, [false, false]);
        assert!((d.action[0] - d.raw.tau_u / 1e5).abs() < 1e-15);
    }

    #[test]
    fn saturation_is_reported_and_actions_stay_in_range() {
        let p = ControllerParams::PAPER_CASE1;
        let pol =
            BaselinePolicy::new(p, &ModelParams::PAPER, ActuatorLimits { tau_u_max_n: 1.0, tau_r_max_nm: 1.0 }, 0.05)
                .unwrap();
        let mut mem = ControllerMemory::new(&p);
        let mut obs = [0f32; OBS_DIM];
        obs[0] = 3.0;
        obs[2] = 1.0;
        obs[7] = 1.0;
        let d = pol.act(&mut mem, &obs);
        assert!(d.saturated[0]);
        assert!(d.action.iter().all(|a| a.abs() <= 1.0));
    }
}
