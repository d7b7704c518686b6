//! Struct-of-arrays batched stepping with autoreset. The single env is a batch of one: the
//! dynamics, reward, observation and reset below are the only implementation.
//!
//! A step runs in three passes over the batch: (1) normalised actions to clamped inputs,
//! (2) RK4 over the state arrays, (3) per env: reference, envelope and lost-track checks,
//! observation, reward, flags, info and autoreset. Buffers are allocated at construction;
//! stepping allocates nothing.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use serde::{Deserialize, Serialize};

use crate::dynamics::{rk4_step, Coeffs, Input, Medium, State};
use crate::error::{AuvError, Result};
use crate::rng::EnvRng;
use crate::task::{self, TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};
use crate::trajectories::Trajectory;

/// What happens to an env whose episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// Nothing: the caller resets (the single env).
    Disabled,
    /// Gymnasium's NEXT_STEP: the next `step` resets the env, ignores its action and returns the
    /// first observation with reward 0 and both flags false.
    NextStep,
    /// Gymnasium's SAME_STEP (and SB3's convention): the env is reset within the step that ended
    /// it; the terminal observation and info go to the `final_*` buffers.
    SameStep,
}

/// Output buffers of a step or reset, row-major with one row per env.
#[derive(Debug)]
pub struct Out<'a> {
    /// `n × OBS_DIM` observations.
    pub obs: &'a mut [f32],
    /// `n` rewards.
    pub reward: &'a mut [f64],
    /// `n × FLAG_DIM` flags: terminated, truncated, diverged, lost_track.
    pub flags: &'a mut [bool],
    /// `n × INFO_DIM` info values: tau_u, tau_r, x_e, y_e, pos_error, t.
    pub info: &'a mut [f64],
}

/// Terminal data written under [`Autoreset::SameStep`] for the envs that ended in a step.
#[derive(Debug)]
pub struct FinalOut<'a> {
    /// `n × OBS_DIM` terminal observations (rows of envs that did not end are left untouched).
    pub obs: &'a mut [f32],
    /// `n × INFO_DIM` terminal info values.
    pub info: &'a mut [f64],
    /// `n × FLAG_DIM` terminal flags.
    pub flags: &'a mut [bool],
}

/// A batch of `n` tracking envs sharing one [`TaskConfig`].
#[derive(Debug, Clone)]
pub struct BatchEnv {
    cfg: TaskConfig,
    coeffs: Coeffs,
    obs_bounds: [f64; OBS_DIM],
    max_steps: u32,
    autoreset: Autoreset,
    n: usize,
    // state, struct of arrays
    x: Vec<f64>,
    y: Vec<f64>,
    psi: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    // inputs of the current step (normalised action and newtons)
    actions: Vec<f64>,
    a_u: Vec<f64>,
    a_r: Vec<f64>,
    prev_a_u: Vec<f64>,
    prev_a_r: Vec<f64>,
    steps: Vec<u32>,
    pending_reset: Vec<bool>,
    // per-episode draws
    traj: Vec<Trajectory>,
    medium: Vec<Medium>,
    rng: Vec<EnvRng>,
}

impl BatchEnv {
    /// A batch of `n >= 1` envs, each seeded with `seed = i` and reset once so that every env
    /// holds a valid state (callers reset again with their own seeds).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `cfg` is invalid or `n` is 0 or above 2^24.
    pub fn new(cfg: TaskConfig, n: usize, autoreset: Autoreset) -> Result<Self> {
        cfg.validate()?;
        if n == 0 || n > (1 << 24) {
            return Err(AuvError::invalid("num_envs", n, "must be in [1, 16777216]"));
        }
        let rng: Vec<EnvRng> = (0..n as u64).map(EnvRng::new).collect();
        let traj0 = match &cfg.trajectory {
            crate::trajectories::TrajectorySpec::Fixed { trajectory } => trajectory.clone(),
            spec => spec.sample(&mut EnvRng::new(0)),
        };
        let mut env = BatchEnv {
            coeffs: cfg.params.coeffs(),
            obs_bounds: cfg.obs_bounds(),
            max_steps: cfg.max_steps(),
            autoreset,
            n,
            x: vec![0.0; n],
            y: vec![0.0; n],
            psi: vec![0.0; n],
            u: vec![0.0; n],
            v: vec![0.0; n],
            r: vec![0.0; n],
            actions: vec![0.0; 2 * n],
            a_u: vec![0.0; n],
            a_r: vec![0.0; n],
            prev_a_u: vec![0.0; n],
            prev_a_r: vec![0.0; n],
            steps: vec![0; n],
            pending_reset: vec![false; n],
            traj: vec![traj0; n],
            medium: vec![Medium::default(); n],
            rng,
            cfg,
        };
        for i in 0..n {
            env.draw_episode(i);
        }
        Ok(env)
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Always false: a batch holds at least one env.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The task configuration.
    pub fn config(&self) -> &TaskConfig {
        &self.cfg
    }

    /// Observation bounds (symmetric: the space is `[-b, b]`), index by index.
    pub fn obs_bounds(&self) -> &[f64; OBS_DIM] {
        &self.obs_bounds
    }

    /// Steps before truncation.
    pub fn max_steps(&self) -> u32 {
        self.max_steps
    }

    /// The autoreset mode.
    pub fn autoreset(&self) -> Autoreset {
        self.autoreset
    }

    /// The normalised action buffer (`n × 2`, row-major: `a_u, a_r` per env) read by the next
    /// [`BatchEnv::step`]. Callers copy their actions here.
    pub fn actions_mut(&mut self) -> &mut [f64] {
        &mut self.actions
    }

    /// The state of env `i`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn state(&self, i: usize) -> Result<State> {
        self.check_index(i)?;
        Ok(State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] })
    }

    /// The reference trajectory of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn trajectory(&self, i: usize) -> Result<&Trajectory> {
        self.check_index(i)?;
        Ok(&self.traj[i])
    }

    /// The disturbance medium of env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn medium(&self, i: usize) -> Result<Medium> {
        self.check_index(i)?;
        Ok(self.medium[i])
    }

    /// Steps taken in env `i`'s current episode.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn elapsed_steps(&self, i: usize) -> Result<u32> {
        self.check_index(i)?;
        Ok(self.steps[i])
    }

    /// The whole random stream of env `i` (for pickling); see [`BatchEnv::set_rng`].
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn rng(&self, i: usize) -> Result<&EnvRng> {
        self.check_index(i)?;
        Ok(&self.rng[i])
    }

    fn check_index(&self, i: usize) -> Result<()> {
        if i < self.n {
            Ok(())
        } else {
            Err(AuvError::invalid("env_index", i, format!("must be < num_envs = {}", self.n)))
        }
    }

    fn check_out(&self, out: &Out<'_>) -> Result<()> {
        let n = self.n;
        for (what, got, want) in [
            ("obs", out.obs.len(), n * OBS_DIM),
            ("reward", out.reward.len(), n),
            ("flags", out.flags.len(), n * FLAG_DIM),
            ("info", out.info.len(), n * INFO_DIM),
        ] {
            if got != want {
                return Err(AuvError::ShapeMismatch {
                    what: what.into(),
                    expected: want.to_string(),
                    got: got.to_string(),
                });
            }
        }
        Ok(())
    }

    /// Draws the next episode of env `i` from its stream: trajectory, disturbance, initial state.
    fn draw_episode(&mut self, i: usize) {
        let rng = &mut self.rng[i];
        self.traj[i] = self.cfg.trajectory.sample(rng);
        self.medium[i] = self.cfg.disturbance.sample(rng);
        let s = self.cfg.init.sample(&self.traj[i], rng);
        self.set_state_unchecked(i, s);
        self.steps[i] = 0;
        self.prev_a_u[i] = 0.0;
        self.prev_a_r[i] = 0.0;
        self.pending_reset[i] = false;
    }

    fn set_state_unchecked(&mut self, i: usize, s: State) {
        self.x[i] = s.x;
        self.y[i] = s.y;
        self.psi[i] = s.psi;
        self.u[i] = s.u;
        self.v[i] = s.v;
        self.r[i] = s.r;
    }

    /// Resets env `i`: reseeds its stream if `seed` is given (otherwise continues it), draws the
    /// episode, optionally pins the initial state, and writes row `i` of `out` (reward 0, flags
    /// false, `tau = 0`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for a bad index or an invalid pinned state (nothing changes
    /// then); [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn reset_env(&mut self, i: usize, seed: Option<u64>, pinned: Option<State>, out: &mut Out<'_>) -> Result<()> {
        self.check_index(i)?;
        self.check_out(out)?;
        let saved = if pinned.is_some() { Some(self.clone_env(i)) } else { None };
        if let Some(s) = seed {
            self.rng[i] = EnvRng::new(s);
        }
        self.draw_episode(i);
        if let Some(p) = pinned {
            if let Err(e) = self.cfg.validate_pinned(&p, &self.traj[i]) {
                if let Some(saved) = saved {
                    self.restore_env(i, saved);
                }
                return Err(e);
            }
            self.set_state_unchecked(i, p);
        }
        self.write_reset_row(i, out);
        Ok(())
    }

    fn clone_env(&self, i: usize) -> (State, [f64; 2], u32, bool, Trajectory, Medium, EnvRng) {
        (
            State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] },
            [self.prev_a_u[i], self.prev_a_r[i]],
            self.steps[i],
            self.pending_reset[i],
            self.traj[i].clone(),
            self.medium[i],
            self.rng[i].clone(),
        )
    }

    fn restore_env(&mut self, i: usize, saved: (State, [f64; 2], u32, bool, Trajectory, Medium, EnvRng)) {
        let (s, pa, steps, pending, traj, medium, rng) = saved;
        self.set_state_unchecked(i, s);
        self.prev_a_u[i] = pa[0];
        self.prev_a_r[i] = pa[1];
        self.steps[i] = steps;
        self.pending_reset[i] = pending;
        self.traj[i] = traj;
        self.medium[i] = medium;
        self.rng[i] = rng;
    }

    /// Resets every env (`seeds[i]` reseeds env `i`; `None` continues each stream).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers or seeds.
    pub fn reset_all(&mut self, seeds: Option<&[u64]>, out: &mut Out<'_>) -> Result<()> {
        self.check_out(out)?;
        if let Some(s) = seeds {
            if s.len() != self.n {
                return Err(AuvError::ShapeMismatch {
                    what: "seeds".into(),
                    expected: self.n.to_string(),
                    got: s.len().to_string(),
                });
            }
        }
        for i in 0..self.n {
            if let Some(s) = seeds {
                self.rng[i] = EnvRng::new(s[i]);
            }
            self.draw_episode(i);
            self.write_reset_row(i, out);
        }
        Ok(())
    }

    fn write_reset_row(&self, i: usize, out: &mut Out<'_>) {
        let t = 0.0;
        let rf = self.traj[i].eval(t);
        let s = State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] };
        let (sn, cs) = s.psi.sin_cos();
        let obs: &mut [f32; OBS_DIM] = row_mut(out.obs, i);
        task::observe(&s, sn, cs, &rf, [0.0, 0.0], &self.obs_bounds, obs);
        out.reward[i] = 0.0;
        let flags: &mut [bool; FLAG_DIM] = row_mut(out.flags, i);
        *flags = [false; FLAG_DIM];
        let (x_e, y_e) = (s.x - rf.p[0], s.y - rf.p[1]);
        let info: &mut [f64; INFO_DIM] = row_mut(out.info, i);
        *info = [0.0, 0.0, x_e, y_e, x_e.hypot(y_e), t];
    }

    /// Steps every env with the actions in [`BatchEnv::actions_mut`] and writes `out`. Actions
    /// are clipped to `[-1, 1]`. With [`Autoreset::SameStep`], `fin` receives the terminal rows
    /// of the envs that ended (it is required in that mode and ignored otherwise).
    ///
    /// # Errors
    /// [`AuvError::NonFinite`] if an action is NaN or infinite (nothing is stepped then);
    /// [`AuvError::ShapeMismatch`] for wrongly sized buffers.
    pub fn step(&mut self, out: &mut Out<'_>, mut fin: Option<&mut FinalOut<'_>>) -> Result<()> {
        self.check_out(out)?;
        if let Some(f) = fin.as_deref() {
            let n = self.n;
            if f.obs.len() != n * OBS_DIM || f.info.len() != n * INFO_DIM || f.flags.len() != n * FLAG_DIM {
                return Err(AuvError::ShapeMismatch {
                    what: "final buffers".into(),
                    expected: format!("{}/{}/{}", n * OBS_DIM, n * INFO_DIM, n * FLAG_DIM),
                    got: format!("{}/{}/{}", f.obs.len(), f.info.len(), f.flags.len()),
                });
            }
        } else if self.autoreset == Autoreset::SameStep {
            return Err(AuvError::ShapeMismatch {
                what: "final buffers".into(),
                expected: "present".into(),
                got: "none".into(),
            });
        }
        // pass 1: validate and clamp actions
        for (k, a) in self.actions.iter().enumerate() {
            if !a.is_finite() {
                return Err(AuvError::NonFinite {
                    quantity: format!("action[{}]", k % 2),
                    env_index: k / 2,
                    value: *a,
                });
            }
        }
        for i in 0..self.n {
            self.a_u[i] = self.actions[2 * i].clamp(-1.0, 1.0);
            self.a_r[i] = self.actions[2 * i + 1].clamp(-1.0, 1.0);
        }
        // pass 2 and 3 per env
        for i in 0..self.n {
            if self.pending_reset[i] {
                self.draw_episode(i);
                self.write_reset_row(i, out);
                continue;
            }
            let ended = self.step_env(i, out);
            if ended && self.autoreset != Autoreset::Disabled {
                match (self.autoreset, fin.as_deref_mut()) {
                    (Autoreset::SameStep, Some(f)) => {
                        *row_mut::<f32, OBS_DIM>(f.obs, i) = *row_mut::<f32, OBS_DIM>(out.obs, i);
                        *row_mut::<f64, INFO_DIM>(f.info, i) = *row_mut::<f64, INFO_DIM>(out.info, i);
                        *row_mut::<bool, FLAG_DIM>(f.flags, i) = *row_mut::<bool, FLAG_DIM>(out.flags, i);
                        let flags = *row_mut::<bool, FLAG_DIM>(out.flags, i);
                        let reward = out.reward[i];
                        self.draw_episode(i);
                        self.write_reset_row(i, out);
                        // SAME_STEP keeps the step's reward and flags with the new observation
                        out.reward[i] = reward;
                        *row_mut::<bool, FLAG_DIM>(out.flags, i) = flags;
                    }
                    _ => self.pending_reset[i] = true,
                }
            }
        }
        Ok(())
    }

    /// Steps env `i` (its clamped action is in `a_u, a_r`). Returns whether the episode ended.
    #[inline]
    fn step_env(&mut self, i: usize, out: &mut Out<'_>) -> bool {
        let cfg = &self.cfg;
        let lim = cfg.limits;
        let (au, ar) = (self.a_u[i], self.a_r[i]);
        let tau = Input { tau_u: au * lim.tau_u_max_n, tau_r: ar * lim.tau_r_max_nm };
        let s0 = State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] };
        let m = self.medium[i];
        let h = cfg.dt_s / f64::from(cfg.substeps);
        let mut s1 = s0;
        for _ in 0..cfg.substeps {
            s1 = rk4_step(&self.coeffs, &s1, &tau, &m, h);
        }
        let steps = self.steps[i] + 1;
        self.steps[i] = steps;
        let t = f64::from(steps) * cfg.dt_s;
        let diverged = !cfg.envelope.contains(&s1);
        let (s, t_obs) = if diverged { (s0, f64::from(steps - 1) * cfg.dt_s) } else { (s1, t) };
        let rf = self.traj[i].eval(t_obs);
        let (sn, cs) = s.psi.sin_cos();
        let (x_e, y_e) = (s.x - rf.p[0], s.y - rf.p[1]);
        let pos_err = x_e.hypot(y_e);
        let lost = !diverged && pos_err > cfg.lost_track_m;
        let prev = [self.prev_a_u[i], self.prev_a_r[i]];
        out.reward[i] = if diverged {
            cfg.reward.bounds().0
        } else {
            task::reward(&cfg.reward, pos_err, task::ground_velocity(&s, sn, cs, &m), &rf, [au, ar], prev)
        };
        task::observe(&s, sn, cs, &rf, [au, ar], &self.obs_bounds, row_mut(out.obs, i));
        let terminated = diverged || lost;
        let truncated = steps >= self.max_steps;
        *row_mut::<bool, FLAG_DIM>(out.flags, i) = [terminated, truncated, diverged, lost];
        *row_mut::<f64, INFO_DIM>(out.info, i) = [tau.tau_u, tau.tau_r, x_e, y_e, pos_err, t];
        if !diverged {
            self.set_state_unchecked(i, s1);
        }
        self.prev_a_u[i] = au;
        self.prev_a_r[i] = ar;
        terminated || truncated
    }
}

/// The complete dynamic state of a batch (for pickling and copying): everything but the
/// configuration. Restoring it reproduces the next steps bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    x: Vec<f64>,
    y: Vec<f64>,
    psi: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    prev_a_u: Vec<f64>,
    prev_a_r: Vec<f64>,
    steps: Vec<u32>,
    pending_reset: Vec<bool>,
    traj: Vec<Trajectory>,
    medium: Vec<Medium>,
    rng: Vec<EnvRng>,
}

impl BatchEnv {
    /// The dynamic state, see [`Snapshot`].
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            x: self.x.clone(),
            y: self.y.clone(),
            psi: self.psi.clone(),
            u: self.u.clone(),
            v: self.v.clone(),
            r: self.r.clone(),
            prev_a_u: self.prev_a_u.clone(),
            prev_a_r: self.prev_a_r.clone(),
            steps: self.steps.clone(),
            pending_reset: self.pending_reset.clone(),
            traj: self.traj.clone(),
            medium: self.medium.clone(),
            rng: self.rng.clone(),
        }
    }

    /// Restores a [`Snapshot`] taken from a batch of the same size.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] if the snapshot holds a different number of envs.
    pub fn restore(&mut self, s: Snapshot) -> Result<()> {
        let n = self.n;
        let lens = [
            s.x.len(),
            s.y.len(),
            s.psi.len(),
            s.u.len(),
            s.v.len(),
            s.r.len(),
            s.prev_a_u.len(),
            s.prev_a_r.len(),
            s.steps.len(),
            s.pending_reset.len(),
            s.traj.len(),
            s.medium.len(),
            s.rng.len(),
        ];
        if let Some(bad) = lens.iter().find(|&&l| l != n) {
            return Err(AuvError::ShapeMismatch {
                what: "snapshot".into(),
                expected: n.to_string(),
                got: bad.to_string(),
            });
        }
        self.x = s.x;
        self.y = s.y;
        self.psi = s.psi;
        self.u = s.u;
        self.v = s.v;
        self.r = s.r;
        self.prev_a_u = s.prev_a_u;
        self.prev_a_r = s.prev_a_r;
        self.steps = s.steps;
        self.pending_reset = s.pending_reset;
        self.traj = s.traj;
        self.medium = s.medium;
        self.rng = s.rng;
        Ok(())
    }

    /// Overwrites the state of env `i` without any check (tests and reproduction tooling).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] if `i >= n`.
    pub fn set_state(&mut self, i: usize, s: State) -> Result<()> {
        self.check_index(i)?;
        self.set_state_unchecked(i, s);
        Ok(())
    }
}

/// Row `i` of a row-major buffer with `N` columns, as a fixed-size array.
#[inline(always)]
fn row_mut<T, const N: usize>(buf: &mut [T], i: usize) -> &mut [T; N] {
    let row = &mut buf[i * N..(i + 1) * N];
    // The slice has exactly N elements.
    match <&mut [T; N]>::try_from(row) {
        Ok(r) => r,
        Err(_) => unreachable!(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Bufs {
        obs: Vec<f32>,
        reward: Vec<f64>,
        flags: Vec<bool>,
        info: Vec<f64>,
    }

    impl Bufs {
        fn new(n: usize) -> Self {
            Bufs {
                obs: vec![0.0; n * OBS_DIM],
                reward: vec![0.0; n],
                flags: vec![false; n * FLAG_DIM],
                info: vec![0.0; n * INFO_DIM],
            }
        }
        fn out(&mut self) -> Out<'_> {
            Out { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info }
        }
    }

    #[test]
    fn batch_of_n_equals_n_single_envs() {
        let cfg = TaskConfig::default();
        let n = 5;
        let mut batch = BatchEnv::new(cfg.clone(), n, Autoreset::Disabled).unwrap();
        let mut singles: Vec<BatchEnv> =
            (0..n).map(|_| BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap()).collect();
        let mut bb = Bufs::new(n);
        let seeds: Vec<u64> = (100..100 + n as u64).collect();
        batch.reset_all(Some(&seeds), &mut bb.out()).unwrap();
        let mut sb: Vec<Bufs> = (0..n).map(|_| Bufs::new(1)).collect();
        for (i, s) in singles.iter_mut().enumerate() {
            s.reset_env(0, Some(seeds[i]), None, &mut sb[i].out()).unwrap();
        }
        let mut rng = EnvRng::new(9);
        #[allow(clippy::needless_range_loop)]
        for _ in 0..200 {
            for i in 0..n {
                let a = [rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)];
                batch.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
                singles[i].actions_mut().copy_from_slice(&a);
                singles[i].step(&mut sb[i].out(), None).unwrap();
            }
            batch.step(&mut bb.out(), None).unwrap();
            for i in 0..n {
                assert_eq!(&bb.obs[i * OBS_DIM..(i + 1) * OBS_DIM], &sb[i].obs[..]);
                assert_eq!(bb.reward[i].to_bits(), sb[i].reward[0].to_bits());
                assert_eq!(&bb.flags[i * FLAG_DIM..(i + 1) * FLAG_DIM], &sb[i].flags[..]);
                assert_eq!(&bb.info[i * INFO_DIM..(i + 1) * INFO_DIM], &sb[i].info[..]);
            }
        }
    }

    #[test]
    fn nan_action_is_rejected_and_nothing_moves() {
        let mut e = BatchEnv::new(TaskConfig::default(), 2, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(2);
        e.reset_all(Some(&[1, 2]), &mut b.out()).unwrap();
        let before = e.state(0).unwrap();
        e.actions_mut().copy_from_slice(&[0.1, 0.2, f64::NAN, 0.0]);
        let err = e.step(&mut b.out(), None).unwrap_err();
        assert!(matches!(err, AuvError::NonFinite { env_index: 1, .. }));
        assert_eq!(e.state(0).unwrap(), before);
        assert_eq!(e.elapsed_steps(0).unwrap(), 0);
    }

    #[test]
    fn truncates_at_the_horizon_and_next_step_autoresets() {
        let cfg = TaskConfig { horizon_s: 0.25, ..TaskConfig::default() };
        let mut e = BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap();
        let mut b = Bufs::new(1);
        e.reset_all(Some(&[3]), &mut b.out()).unwrap();
        for k in 1..=5 {
            e.step(&mut b.out(), None).unwrap();
            assert_eq!(b.flags[1], k == 5, "step {k}");
        }
        e.step(&mut b.out(), None).unwrap();
        assert_eq!(b.reward[0], 0.0);
        assert_eq!(&b.flags[..], &[false; FLAG_DIM]);
        assert_eq!(e.elapsed_steps(0).unwrap(), 0);
        assert_eq!(b.info[5], 0.0);
    }

    #[test]
    fn blow_up_ends_the_episode_cleanly() {
        // Pin a state at the envelope edge and push hard: the step leaves the envelope, the env
        // terminates with `diverged`, the state is rolled back and every output stays finite.
        let cfg = TaskConfig { dt_s: 1.0, ..TaskConfig::default() };
        let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(1);
        let r0 = e.trajectory(0).unwrap().eval(0.0);
        let pinned = State { x: r0.p[0], y: r0.p[1], psi: 0.0, u: 9.9, v: 9.9, r: 9.9 };
        e.reset_env(0, Some(1), Some(pinned), &mut b.out()).unwrap();
        e.actions_mut().copy_from_slice(&[1.0, 1.0]);
        e.step(&mut b.out(), None).unwrap();
        assert!(b.flags[0] && b.flags[2], "flags {:?}", b.flags);
        assert!(b.obs.iter().all(|x| x.is_finite()) && b.reward[0].is_finite());
        assert_eq!(e.state(0).unwrap(), pinned);
    }

    #[test]
    fn invalid_pinned_state_changes_nothing() {
        let mut e = BatchEnv::new(TaskConfig::default(), 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(1);
        e.reset_env(0, Some(5), None, &mut b.out()).unwrap();
        let before = (e.state(0).unwrap(), e.rng(0).unwrap().clone());
        let bad = State { x: f64::NAN, ..State::default() };
        assert!(e.reset_env(0, Some(6), Some(bad), &mut b.out()).is_err());
        assert_eq!((e.state(0).unwrap(), e.rng(0).unwrap().clone()), before);
    }
}
