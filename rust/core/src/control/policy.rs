//! The controllers as baseline *policies*: they act from the observation an agent sees
//! (`crate::task::OBS_NAMES`), at the env's control period, within the env's actuator limits,
//! on the nominal model. Used by the Python predictors and the batched evaluation.

use crate::dynamics::{ActuatorLimits, Coeffs, ModelParams};
use crate::error::{check_range_open_lo, AuvError, Result};
use crate::simd::{simd_dispatch, SimdLevel};
use crate::task::{OBS_DIM, OBS_NAMES};

use super::nftsm::control_with;
use super::{control, ControlOutput, ControllerInput, ControllerMemory, ControllerParams, FastPow};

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

/// The decisions of [`BaselinePolicy::act_lanes`] as a struct of arrays: lane `k` of each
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
    fn set(&mut self, k: usize, d: &Decision) {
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

/// Counters of a [`PolicyBatch`] since construction or [`PolicyBatch::reset_stats`], summed
/// over its rows: one `step` per row per [`PolicyBatch::act`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PolicyStats {
    /// Decisions taken (rows times calls).
    pub steps: u64,
    /// Decisions whose `tau_u` was clipped to `±tau_u_max_n`.
    pub saturated_u: u64,
    /// Decisions whose `tau_r` was clipped to `±tau_r_max_nm`.
    pub saturated_r: u64,
    /// Decisions with at least one channel clipped.
    pub saturated_any: u64,
    /// Decisions at which the `tau_r` denominator guard engaged (SPEC §4).
    pub guard: u64,
}

/// A [`BaselinePolicy`] acting on `n` envs at once, with one [`ControllerMemory`] per env
/// (row) and [`PolicyStats`] counters. This is what the Python predictors drive: one call per
/// batch step, observations as `n × OBS_DIM` float32 rows, normalised actions as `n × 2`.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyBatch {
    policy: BaselinePolicy,
    mem: Vec<ControllerMemory>,
    stats: PolicyStats,
}

/// Rows per chunk of the vectorised [`PolicyBatch::act`] (as `crate::batch::LANES`).
const ACT_LANES: usize = 8;

/// Largest batch a [`PolicyBatch`] accepts.
pub const MAX_POLICY_ROWS: usize = 1 << 24;

fn check_rows(n: usize) -> Result<()> {
    if n == 0 || n > MAX_POLICY_ROWS {
        return Err(AuvError::invalid("num_envs", n, format!("must be in [1, {MAX_POLICY_ROWS}]")));
    }
    Ok(())
}

fn shape(what: &str, expected: usize, got: usize) -> AuvError {
    AuvError::ShapeMismatch { what: what.into(), expected: expected.to_string(), got: got.to_string() }
}

impl PolicyBatch {
    /// `n` fresh memories ([`ControllerMemory::new`]) for `policy`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] (field `num_envs`) unless `1 <= n <= MAX_POLICY_ROWS`;
    /// [`AuvError::OutOfMemory`] when the memories cannot be allocated.
    pub fn new(policy: BaselinePolicy, n: usize) -> Result<Self> {
        check_rows(n)?;
        let mem = crate::alloc::try_vec(
            &format!("the controller memories of num_envs = {n}"),
            n,
            ControllerMemory::new(&policy.params),
        )?;
        Ok(PolicyBatch { policy, mem, stats: PolicyStats::default() })
    }

    /// The policy (parameters, nominal model, limits, period).
    pub fn policy(&self) -> &BaselinePolicy {
        &self.policy
    }

    /// Number of rows (envs).
    pub fn len(&self) -> usize {
        self.mem.len()
    }

    /// Always false (a batch has at least one row); for API symmetry with `len`.
    pub fn is_empty(&self) -> bool {
        self.mem.is_empty()
    }

    /// The memories, one per row.
    pub fn memories(&self) -> &[ControllerMemory] {
        &self.mem
    }

    /// Replaces every memory (restoring a saved batch).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] unless `mem.len() == self.len()`; [`AuvError::NonFinite`]
    /// for a non-finite integral.
    pub fn set_memories(&mut self, mem: &[ControllerMemory]) -> Result<()> {
        if mem.len() != self.mem.len() {
            return Err(shape("memories", self.mem.len(), mem.len()));
        }
        if let Some((i, m)) = mem.iter().enumerate().find(|(_, m)| !m.ue_int.is_finite()) {
            return Err(AuvError::NonFinite { quantity: "memory ue_int".into(), env_index: i, value: m.ue_int });
        }
        self.mem.copy_from_slice(mem);
        Ok(())
    }

    /// Changes the number of rows; every memory starts fresh (the counters are kept).
    ///
    /// # Errors
    /// As [`PolicyBatch::new`].
    pub fn resize(&mut self, n: usize) -> Result<()> {
        check_rows(n)?;
        self.mem = crate::alloc::try_vec(
            &format!("the controller memories of num_envs = {n}"),
            n,
            ControllerMemory::new(&self.policy.params),
        )?;
        Ok(())
    }

    /// Resets the memory of the rows where `mask` is true (all rows for `None`).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] unless `mask.len() == self.len()`.
    pub fn reset(&mut self, mask: Option<&[bool]>) -> Result<()> {
        let p = self.policy.params;
        match mask {
            None => self.mem.iter_mut().for_each(|m| m.reset(&p)),
            Some(mask) => {
                if mask.len() != self.mem.len() {
                    return Err(shape("mask", self.mem.len(), mask.len()));
                }
                self.mem.iter_mut().zip(mask).filter(|(_, r)| **r).for_each(|(m, _)| m.reset(&p));
            }
        }
        Ok(())
    }

    /// The counters.
    pub fn stats(&self) -> PolicyStats {
        self.stats
    }

    /// Sets the counters to zero.
    pub fn reset_stats(&mut self) {
        self.stats = PolicyStats::default();
    }

    /// Overwrites the counters (restoring a saved batch).
    pub fn set_stats(&mut self, stats: PolicyStats) {
        self.stats = stats;
    }

    /// One decision per row: where `episode_start[i]` is true, row `i`'s memory is reset
    /// **before** acting (SB3's `episode_start` convention); then [`BaselinePolicy::act`] on
    /// row `i` of `obs` writes the normalised action to row `i` of `actions` and advances the
    /// memory by one control period. Counts every decision in [`PolicyStats`].
    ///
    /// `obs`: `n × OBS_DIM` row-major float32 observations (`OBS_NAMES` order); `actions`:
    /// `n × 2` output in [-1, 1]. Does not allocate. Rows are taken in chunks of 8 through the
    /// vectorised [`BaselinePolicy::act_lanes`] (compiled for AVX2/AVX-512 where the CPU has
    /// them), the same decisions as row-by-row [`BaselinePolicy::act`], bit for bit.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers; [`AuvError::NonFinite`] (naming
    /// `observation[k]` and the row) for a NaN/inf observation. Nothing changes on error.
    pub fn act(&mut self, obs: &[f32], episode_start: Option<&[bool]>, actions: &mut [f32]) -> Result<()> {
        let n = self.mem.len();
        if obs.len() != n * OBS_DIM {
            return Err(shape("observation", n * OBS_DIM, obs.len()));
        }
        if actions.len() != n * 2 {
            return Err(shape("actions", n * 2, actions.len()));
        }
        if let Some(es) = episode_start {
            if es.len() != n {
                return Err(shape("episode_start", n, es.len()));
            }
        }
        if let Some(k) = obs.iter().position(|x| !x.is_finite()) {
            let value = obs.get(k).map_or(f64::NAN, |x| f64::from(*x));
            return Err(AuvError::NonFinite {
                quantity: format!("observation[{}] ({})", k % OBS_DIM, OBS_NAMES.get(k % OBS_DIM).unwrap_or(&"?")),
                env_index: k / OBS_DIM,
                value,
            });
        }
        if let Some(es) = episode_start {
            let p = self.policy.params;
            self.mem.iter_mut().zip(es).filter(|(_, r)| **r).for_each(|(m, _)| m.reset(&p));
        }
        let (pol, mem, st) = (&self.policy, &mut self.mem[..], &mut self.stats);
        act_rows(SimdLevel::detect(), pol, obs, mem, actions, st);
        Ok(())
    }
}

/// Counts one decision in `st` and writes its action to `a`.
#[inline(always)]
fn book(st: &mut PolicyStats, a: &mut [f32], action: [f64; 2], saturated: [bool; 2], guard: bool) {
    for (dst, src) in a.iter_mut().zip(action) {
        *dst = src as f32;
    }
    st.steps += 1;
    st.saturated_u += u64::from(saturated[0]);
    st.saturated_r += u64::from(saturated[1]);
    st.saturated_any += u64::from(saturated[0] || saturated[1]);
    st.guard += u64::from(guard);
}

/// [`PolicyBatch::act`] after the checks and resets: chunks of [`ACT_LANES`] rows through
/// [`BaselinePolicy::act_lanes`], the remainder row by row through [`BaselinePolicy::act`]
/// (the same decisions bit for bit).
#[inline(always)]
fn act_rows_impl(
    pol: &BaselinePolicy,
    obs: &[f32],
    mem: &mut [ControllerMemory],
    actions: &mut [f32],
    st: &mut PolicyStats,
) {
    const W: usize = ACT_LANES;
    let mut chunks = obs.chunks_exact(W * OBS_DIM).zip(actions.chunks_exact_mut(2 * W)).zip(mem.chunks_exact_mut(W));
    for ((o, a), m) in chunks.by_ref() {
        let (Ok(m), Ok(rows)) =
            (<&mut [ControllerMemory; W]>::try_from(m), <&[[f32; OBS_DIM]; W]>::try_from(o.as_chunks::<OBS_DIM>().0))
        else {
            continue;
        };
        let d = pol.act_lanes(m, rows.each_ref());
        for (k, a) in a.chunks_exact_mut(2).enumerate() {
            let get = |x: &[f64; W]| x.get(k).copied().unwrap_or(0.0);
            let flag = |x: &[bool; W]| x.get(k).copied().unwrap_or(false);
            let (action, sat) =
                ([get(&d.action[0]), get(&d.action[1])], [flag(&d.saturated[0]), flag(&d.saturated[1])]);
            book(st, a, action, sat, flag(&d.guard_active));
        }
    }
    let tail = obs.len() / (W * OBS_DIM) * W;
    let rows = obs.chunks_exact(OBS_DIM).zip(actions.chunks_exact_mut(2)).zip(mem.iter_mut()).skip(tail);
    for ((o, a), m) in rows {
        let Ok(o) = <&[f32; OBS_DIM]>::try_from(o) else { continue };
        let d = pol.act(m, o);
        book(st, a, d.action, d.saturated, d.raw.guard_active);
    }
}

simd_dispatch! {
    /// [`act_rows_impl`] compiled for `level` (see `crate::simd::simd_dispatch`).
    fn act_rows(
        pol: &BaselinePolicy,
        obs: &[f32],
        mem: &mut [ControllerMemory],
        actions: &mut [f32],
        st: &mut PolicyStats,
    ) => act_rows_impl
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::State;
    use crate::rng::EnvRng;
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

    fn batch(n: usize, limits: ActuatorLimits) -> PolicyBatch {
        let pol = BaselinePolicy::new(ControllerParams::PAPER_CASE1, &ModelParams::PAPER, limits, 0.05).unwrap();
        PolicyBatch::new(pol, n).unwrap()
    }

    fn some_obs(n: usize) -> Vec<f32> {
        let mut obs = vec![0f32; n * OBS_DIM];
        for (i, row) in obs.chunks_exact_mut(OBS_DIM).enumerate() {
            row[0] = -1.0 + 0.1 * i as f32;
            row[1] = 0.5;
            row[2] = 1.0;
            row[7] = 0.5;
            row[8] = 0.25;
        }
        obs
    }

    #[test]
    fn batch_rows_equal_single_policies_and_episode_start_resets_first() {
        let lim = ActuatorLimits::DEFAULT;
        let mut b = batch(3, lim);
        let obs = some_obs(3);
        let mut act = vec![0f32; 6];
        for _ in 0..5 {
            b.act(&obs, None, &mut act).unwrap();
        }
        // row by row, the same as a single policy with its own memory
        let pol = *b.policy();
        for (i, m) in b.memories().iter().enumerate() {
            let mut mi = ControllerMemory::new(&pol.params);
            let row: &[f32; OBS_DIM] = obs[i * OBS_DIM..(i + 1) * OBS_DIM].try_into().unwrap();
            for _ in 0..5 {
                pol.act(&mut mi, row);
            }
            assert_eq!(*m, mi);
        }
        // episode_start resets row 1 before acting: its action equals a fresh memory's
        let before = b.memories().to_vec();
        b.act(&obs, Some(&[false, true, false]), &mut act).unwrap();
        let mut fresh = batch(3, lim);
        let mut act_fresh = vec![0f32; 6];
        fresh.act(&obs, None, &mut act_fresh).unwrap();
        assert_eq!(act[2..4], act_fresh[2..4]);
        assert_eq!(b.memories()[1], fresh.memories()[1]);
        assert_ne!(b.memories()[0], fresh.memories()[0]);
        assert_eq!(b.memories()[0].steps, before[0].steps + 1);
        assert_eq!(b.stats().steps, 18);
        b.reset(None).unwrap();
        assert!(b.memories().iter().all(|m| *m == ControllerMemory::new(&pol.params)));
    }

    #[test]
    fn batch_rejects_bad_shapes_and_non_finite_observations_without_changes() {
        let mut b = batch(2, ActuatorLimits::DEFAULT);
        let mut obs = some_obs(2);
        let mut act = vec![0f32; 4];
        assert!(matches!(b.act(&obs[..OBS_DIM], None, &mut act), Err(AuvError::ShapeMismatch { .. })));
        assert!(matches!(b.act(&obs, None, &mut act[..2]), Err(AuvError::ShapeMismatch { .. })));
        assert!(matches!(b.act(&obs, Some(&[true]), &mut act), Err(AuvError::ShapeMismatch { .. })));
        assert!(matches!(b.reset(Some(&[true])), Err(AuvError::ShapeMismatch { .. })));
        obs[OBS_DIM + 4] = f32::NAN;
        match b.act(&obs, None, &mut act) {
            Err(AuvError::NonFinite { quantity, env_index, .. }) => {
                assert_eq!(env_index, 1);
                assert!(quantity.contains("u_m_s"), "{quantity}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(b.stats(), PolicyStats::default());
        assert_eq!(act, vec![0f32; 4]);
        assert!(PolicyBatch::new(*b.policy(), 0).is_err());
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
        let mut b = PolicyBatch::new(pol, 1).unwrap();
        let mut act = [0f32; 2];
        b.act(&obs, None, &mut act).unwrap();
        let st = b.stats();
        assert_eq!((st.steps, st.saturated_u, st.saturated_any), (1, 1, 1));
        assert_eq!(st.saturated_r, u64::from(d.saturated[1]));
        assert!(act.iter().all(|a| a.abs() <= 1.0));
        b.reset_stats();
        assert_eq!(b.stats(), PolicyStats::default());
    }

    /// Every number of a decision as bits (NaN-safe bitwise comparison), and the flags.
    fn bits(d: &Decision) -> (Vec<u64>, [bool; 3]) {
        let r = &d.raw;
        let v = [d.action[0], d.action[1], r.tau_u, r.tau_r, r.u_d, r.v_d, r.u_e, r.v_e, r.ve_dot, r.s1, r.s2, r.den];
        (v.iter().map(|x| x.to_bits()).collect(), [d.saturated[0], d.saturated[1], r.guard_active])
    }

    /// A random observation row of physical magnitude (errors up to 4 m, any heading, speeds
    /// up to 2 m/s), a tenth of the components exactly zero; with `guard`, the surge speed is
    /// placed where the `tau_r` denominator `u_d + M2 a13 u` nearly vanishes.
    fn random_obs(rng: &mut EnvRng, pol: &BaselinePolicy, guard: bool) -> [f32; OBS_DIM] {
        let mut o = [0f32; OBS_DIM];
        let scale = [4.0, 4.0, 1.0, 1.0, 2.0, 1.0, 1.5, 1.0, 1.0, 0.5, 0.5, 0.3, 0.3, 1.0, 1.0, 1.0, 1.0];
        for (x, sc) in o.iter_mut().zip(scale) {
            *x = rng.uniform(-sc, sc) as f32;
        }
        let psi = rng.uniform(-4.0, 4.0);
        o[2] = psi.cos() as f32;
        o[3] = psi.sin() as f32;
        for x in o.iter_mut() {
            if rng.uniform(0.0, 1.0) < 0.1 {
                *x = 0.0;
            }
        }
        if guard {
            let c = &pol.nominal;
            let dv = super::super::desired_velocity(&pol.params.dvter_gains(), &input_from_obs(&o));
            o[4] = (-dv.u_d / (c.m2 * c.a13) + rng.uniform(-0.003, 0.003)) as f32;
        }
        o
    }

    fn random_memory(rng: &mut EnvRng, p: &ControllerParams) -> ControllerMemory {
        let ue_int = if rng.uniform(0.0, 1.0) < 0.1 { 0.0 } else { rng.uniform(-0.6, 0.6) };
        ControllerMemory { ue_int, ..ControllerMemory::new(p) }
    }

    /// `act_chunk::<W>` against `act` lane by lane, bit for bit, over `steps` decisions with
    /// evolving memories; returns how many lanes were guarded, saturated, out of the fast range.
    fn chunk_equals_scalar<const W: usize>(pol: &BaselinePolicy, seed: u64, steps: usize) -> [usize; 3] {
        let mut rng = EnvRng::new(seed);
        let p = pol.params;
        let mut mc: [ControllerMemory; W] = std::array::from_fn(|_| random_memory(&mut rng, &p));
        let mut ms = mc;
        let mut seen = [0; 3];
        for step in 0..steps {
            let rows: [[f32; OBS_DIM]; W] = std::array::from_fn(|k| random_obs(&mut rng, pol, (step + k) % 3 == 0));
            // now and then a base outside the fast range of `pow` (tiny or huge)
            let mut far = false;
            if step % 7 == 3 {
                let k = step % W;
                mc[k].ue_int = if step % 2 == 0 { 1e-200 } else { -3e200 };
                ms[k].ue_int = mc[k].ue_int;
                far = true;
            }
            let d = pol.act_chunk(&mut mc, std::array::from_fn(|k| &rows[k]));
            for k in 0..W {
                let want = pol.act(&mut ms[k], &rows[k]);
                assert_eq!(bits(&d[k]), bits(&want), "step {step} lane {k}");
                assert_eq!(mc[k].ue_int.to_bits(), ms[k].ue_int.to_bits());
                assert_eq!(mc[k], ms[k]);
                seen[0] += usize::from(want.raw.guard_active);
                seen[1] += usize::from(want.saturated[0] || want.saturated[1]);
            }
            seen[2] += usize::from(far);
            // keep the integrals of physical size after an excursion
            for (a, b) in mc.iter_mut().zip(ms.iter_mut()) {
                if a.ue_int.is_nan() || a.ue_int.abs() >= 10.0 {
                    a.ue_int = 0.05;
                    b.ue_int = 0.05;
                }
            }
        }
        seen
    }

    #[test]
    fn act_chunk_equals_act_bit_for_bit() {
        let lim = [
            ActuatorLimits::DEFAULT,
            ActuatorLimits { tau_u_max_n: 1.0, tau_r_max_nm: 0.5 },
            ActuatorLimits { tau_u_max_n: 1e5, tau_r_max_nm: 1e5 },
        ];
        let mut seen = [0; 3];
        for (i, limits) in lim.into_iter().enumerate() {
            for p in
                [ControllerParams::PAPER_CASE1, ControllerParams::PAPER_CASE2, ControllerParams::PAPER_CASE2.ntsmc()]
            {
                let pol = BaselinePolicy::new(p, &ModelParams::PAPER, limits, 0.05).unwrap();
                let s = 100 * i as u64;
                for (a, b) in seen.iter_mut().zip(chunk_equals_scalar::<8>(&pol, s + 1, 300)) {
                    *a += b;
                }
                chunk_equals_scalar::<4>(&pol, s + 2, 100);
                chunk_equals_scalar::<3>(&pol, s + 3, 100);
                chunk_equals_scalar::<1>(&pol, s + 4, 100);
            }
        }
        // the cases that need selects were all exercised
        assert!(seen.iter().all(|&c| c > 50), "guarded, saturated, out of range: {seen:?}");
    }

    #[test]
    fn chunked_policy_batch_equals_row_by_row_act() {
        let lim = ActuatorLimits { tau_u_max_n: 2.0, tau_r_max_nm: 1.0 };
        let pol = BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, lim, 0.05).unwrap();
        let n = 21; // two chunks of 8 and 5 rows one by one
        let mut rng = EnvRng::new(77);
        let mut b = PolicyBatch::new(pol, n).unwrap();
        let mut mem: Vec<ControllerMemory> = (0..n).map(|_| random_memory(&mut rng, &pol.params)).collect();
        mem[3].ue_int = 1e-200; // outside the fast range of `pow`: that chunk is redone checked
        b.set_memories(&mem).unwrap();
        let mut want = PolicyStats::default();
        for step in 0..40 {
            let obs: Vec<f32> = (0..n).flat_map(|i| random_obs(&mut rng, &pol, (i + step) % 4 == 0)).collect();
            let es: Vec<bool> = (0..n).map(|i| (i * 7 + step) % 13 == 0).collect();
            let mut act = vec![0f32; 2 * n];
            b.act(&obs, Some(&es), &mut act).unwrap();
            for i in 0..n {
                if es[i] {
                    mem[i].reset(&pol.params);
                }
                let d = pol.act(&mut mem[i], obs[i * OBS_DIM..(i + 1) * OBS_DIM].try_into().unwrap());
                assert_eq!(act[2 * i].to_bits(), (d.action[0] as f32).to_bits(), "step {step} row {i}");
                assert_eq!(act[2 * i + 1].to_bits(), (d.action[1] as f32).to_bits(), "step {step} row {i}");
                want.steps += 1;
                want.saturated_u += u64::from(d.saturated[0]);
                want.saturated_r += u64::from(d.saturated[1]);
                want.saturated_any += u64::from(d.saturated[0] || d.saturated[1]);
                want.guard += u64::from(d.raw.guard_active);
            }
            assert_eq!(b.memories(), &mem[..]);
        }
        assert_eq!(b.stats(), want);
        assert!(want.guard > 0 && want.saturated_any > 0);
    }
}
