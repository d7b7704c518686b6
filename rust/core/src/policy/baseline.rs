//! [`BaselinePolicy`]: the NFTSM or NTSMC law acting from the observation, at the env's control
//! period, within the env's actuator limits, on the nominal model; one env
//! ([`BaselinePolicy::act`]) or `W` envs as vectorised lanes ([`BaselinePolicy::act_lanes`]), bit
//! for bit the same.

use super::decision::{Decision, DecisionLanes};
use super::observation::input_from_obs;
use crate::control::nftsm::control_with;
use crate::control::{control, ControlOutput, ControllerInput, ControllerMemory, ControllerParams, FastPow};
use crate::dynamics::{ActuatorLimits, Coeffs, ModelParams};
use crate::error::{check_range_open_lo, Result};
use crate::task::OBS_DIM;

/// NFTSM or NTSMC (by its parameters) as a policy for a given env configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselinePolicy {
    /// Controller parameters.
    pub params: ControllerParams,
    /// Nominal model coefficients (the controller never sees the randomised plant).
    pub nominal: Coeffs,
    /// The env's actuator limits.
    pub limits: ActuatorLimits,
    /// The env's control period \[s\] (the integral `u~_e` advances by it).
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
        let (action, saturated) = self.saturate(raw.tau_u, raw.tau_r);
        mem.advance(&raw, self.dt_s);
        Decision { action, saturated, raw }
    }

    /// The normalised action and the saturation flags of [`BaselinePolicy::act`] for the raw
    /// command `(tau_u, tau_r)` (selects only, so it vectorises in
    /// [`BaselinePolicy::act_lanes`]).
    #[inline(always)]
    fn saturate(&self, tu: f64, tr: f64) -> ([f64; 2], [bool; 2]) {
        let (su, sr) = self.limits.saturate(tu, tr);
        let finite = su.is_finite() && sr.is_finite();
        let au = su / self.limits.tau_u_max_n;
        let ar = sr / self.limits.tau_r_max_nm;
        ([if finite { au } else { 0.0 }, if finite { ar } else { 0.0 }], [su != tu, sr != tr])
    }

    /// `W` decisions at once, lane `k` acting on `obs[k]` with memory `mem[k]`: bit for bit
    /// `[self.act(&mut mem[0], obs[0]), ..., self.act(&mut mem[W - 1], obs[W - 1])]`
    /// (see [`BaselinePolicy::act_lanes`], which this rearranges into an array of
    /// [`Decision`]s).
    #[inline(always)]
    pub fn act_chunk<const W: usize>(
        &self,
        mem: &mut [ControllerMemory; W],
        obs: [&[f32; OBS_DIM]; W],
    ) -> [Decision; W] {
        let d = self.act_lanes(mem, obs);
        let zero = Decision { action: [0.0; 2], saturated: [false; 2], raw: ControlOutput::default() };
        std::array::from_fn(|k| d.get(k).unwrap_or(zero))
    }

    /// [`BaselinePolicy::act_chunk`] as a struct of arrays, the form the vectorised callers
    /// use. Computed as passes of the branch-free control law over `[f64; W]` lanes (the
    /// `|x|^a` of [`crate::fastmath::pow_fast`], the guard and the saturation as selects),
    /// which the compiler vectorises (compile the caller for AVX2/AVX-512 to get wide
    /// vectors). If a power's argument falls outside the fast kernel's range, the chunk is
    /// redone lane by lane with [`BaselinePolicy::act`]'s checked law, so the result never
    /// depends on `W`, on which lanes were grouped together or on the instruction set.
    // Every index below is a lane `k < W` of a `[_; W]` array or an observation component `< OBS_DIM`.
    #[allow(clippy::indexing_slicing)]
    #[inline(always)]
    pub fn act_lanes<const W: usize>(
        &self,
        mem: &mut [ControllerMemory; W],
        obs: [&[f32; OBS_DIM]; W],
    ) -> DecisionLanes<W> {
        // observation components as lanes, in the layout of `input_from_obs` (calling it per
        // lane inside the loop below keeps LLVM from vectorising the loop: 5x slower)
        let col = |j: usize| -> [f64; W] { std::array::from_fn(|k| f64::from(obs[k][j])) };
        let (x_e, y_e, cos_psi, sin_psi) = (col(0), col(1), col(2), col(3));
        let (u, v, r) = (col(4), col(5), col(6));
        let (vx, vy, ax, ay, jx, jy) = (col(7), col(8), col(9), col(10), col(11), col(12));
        let ue_int: [f64; W] = std::array::from_fn(|k| mem[k].ue_int);
        let mut oor = false;
        let mut d = DecisionLanes {
            action: [[0.0; W]; 2],
            saturated: [[false; W]; 2],
            tau_u: [0.0; W],
            tau_r: [0.0; W],
            u_d: [0.0; W],
            v_d: [0.0; W],
            u_e: [0.0; W],
            v_e: [0.0; W],
            ve_dot: [0.0; W],
            s1: [0.0; W],
            s2: [0.0; W],
            den: [0.0; W],
            guard_active: [false; W],
        };
        // pass 1: the law
        for k in 0..W {
            let inp = ControllerInput {
                x_e: x_e[k],
                y_e: y_e[k],
                cos_psi: cos_psi[k],
                sin_psi: sin_psi[k],
                u: u[k],
                v: v[k],
                r: r[k],
                ref_v: [vx[k], vy[k]],
                ref_a: [ax[k], ay[k]],
                ref_j: [jx[k], jy[k]],
            };
            let o = control_with::<FastPow>(&self.nominal, &self.params, ue_int[k], &inp, &mut oor);
            d.tau_u[k] = o.tau_u;
            d.tau_r[k] = o.tau_r;
            d.u_d[k] = o.u_d;
            d.v_d[k] = o.v_d;
            d.u_e[k] = o.u_e;
            d.v_e[k] = o.v_e;
            d.ve_dot[k] = o.ve_dot;
            d.s1[k] = o.s1;
            d.s2[k] = o.s2;
            d.den[k] = o.den;
            d.guard_active[k] = o.guard_active;
        }
        if oor {
            // rare: a power outside the fast range somewhere in the chunk
            for k in 0..W {
                d.set(k, &self.act(&mut mem[k], obs[k]));
            }
            return d;
        }
        // pass 2: saturation and normalisation
        for k in 0..W {
            let (a, s) = self.saturate(d.tau_u[k], d.tau_r[k]);
            d.action[0][k] = a[0];
            d.action[1][k] = a[1];
            d.saturated[0][k] = s[0];
            d.saturated[1][k] = s[1];
        }
        // pass 3: the memories (`ControllerMemory::advance`)
        for ((m, &u_e), &guard_active) in mem.iter_mut().zip(&d.u_e).zip(&d.guard_active) {
            m.advance(&ControlOutput { u_e, guard_active, ..ControlOutput::default() }, self.dt_s);
        }
        d
    }
}
