//! What a baseline policy decides: [`Decision`] for one env, [`DecisionLanes`] for `W` envs
//! as a struct of arrays (the form of the vectorised [`super::BaselinePolicy::act_lanes`]).

use crate::control::ControlOutput;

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

/// The decisions of [`super::BaselinePolicy::act_lanes`] as a struct of arrays: lane `k` of each
/// field is the corresponding field of the `k`-th [`Decision`] ([`DecisionLanes::get`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecisionLanes<const W: usize> {
    /// `action[c][k]`: channel `c` of [`Decision::action`].
    pub action: [[f64; W]; 2],
    /// `saturated[c][k]`: channel `c` of [`Decision::saturated`].
    pub saturated: [[bool; W]; 2],
    /// [`ControlOutput::tau_u`] \[N\].
    pub tau_u: [f64; W],
    /// [`ControlOutput::tau_r`] [N m].
    pub tau_r: [f64; W],
    /// [`ControlOutput::u_d`] [m/s].
    pub u_d: [f64; W],
    /// [`ControlOutput::v_d`] [m/s].
    pub v_d: [f64; W],
    /// [`ControlOutput::u_e`] [m/s].
    pub u_e: [f64; W],
    /// [`ControlOutput::v_e`] [m/s].
    pub v_e: [f64; W],
    /// [`ControlOutput::ve_dot`] [m/s²].
    pub ve_dot: [f64; W],
    /// [`ControlOutput::s1`] \[m\].
    pub s1: [f64; W],
    /// [`ControlOutput::s2`] [m/s].
    pub s2: [f64; W],
    /// [`ControlOutput::den`] [m/s].
    pub den: [f64; W],
    /// [`ControlOutput::guard_active`].
    pub guard_active: [bool; W],
}

impl<const W: usize> DecisionLanes<W> {
    /// The decision of lane `k` (`None` for `k >= W`).
    pub fn get(&self, k: usize) -> Option<Decision> {
        let f = |a: &[f64; W]| a.get(k).copied();
        let raw = ControlOutput {
            tau_u: f(&self.tau_u)?,
            tau_r: f(&self.tau_r)?,
            u_d: f(&self.u_d)?,
            v_d: f(&self.v_d)?,
            u_e: f(&self.u_e)?,
            v_e: f(&self.v_e)?,
            ve_dot: f(&self.ve_dot)?,
            s1: f(&self.s1)?,
            s2: f(&self.s2)?,
            den: f(&self.den)?,
            guard_active: *self.guard_active.get(k)?,
        };
        let [au, ar] = &self.action;
        let [su, sr] = &self.saturated;
        Some(Decision { action: [*au.get(k)?, *ar.get(k)?], saturated: [*su.get(k)?, *sr.get(k)?], raw })
    }

    /// Stores `d` as lane `k` (nothing for `k >= W`).
    #[inline(always)]
    pub(super) fn set(&mut self, k: usize, d: &Decision) {
        let r = &d.raw;
        let DecisionLanes {
            action: [au, ar],
            saturated: [su, sr],
            tau_u,
            tau_r,
            u_d,
            v_d,
            u_e,
            v_e,
            ve_dot,
            s1,
            s2,
            den,
            guard_active,
        } = self;
        let values = [
            (tau_u, r.tau_u),
            (tau_r, r.tau_r),
            (u_d, r.u_d),
            (v_d, r.v_d),
            (u_e, r.u_e),
            (v_e, r.v_e),
            (ve_dot, r.ve_dot),
            (s1, r.s1),
            (s2, r.s2),
            (den, r.den),
            (au, d.action[0]),
            (ar, d.action[1]),
        ];
        for (a, v) in values {
            if let Some(x) = a.get_mut(k) {
                *x = v;
            }
        }
        for (a, v) in [(su, d.saturated[0]), (sr, d.saturated[1]), (guard_active, r.guard_active)] {
            if let Some(x) = a.get_mut(k) {
                *x = v;
            }
        }
    }
}
