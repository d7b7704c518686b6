//! The reset path: drawing an episode, writing the reset outputs, and the resets of [`BatchEnv`].

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use super::buffers::{obs_row, ColumnOut, SoaOut};
use super::params::{Params, CTX_D_MEAN};
use super::soa::Lanes;
use super::step::pos_error;
use super::BatchEnv;
use crate::disturbances::{RandomizationState, Randomizer, CONTEXT_DIM};
use crate::dynamics::State;
use crate::error::Result;
use crate::fastmath;
use crate::rng::EnvRng;
use crate::task::{self, TaskConfig, EXT_DIM, INT_DIM, OBS_DIM};
use crate::trajectories::{RefPoint, Trajectory};

impl Lanes<'_> {
    /// Draws the next episode of env `i` from its stream: trajectory, disturbance, initial
    /// state, then the randomisation's episode settings (none when it is off, so the first
    /// three do not depend on it).
    /// Returns the episode's reference at `t = 0` (for [`Lanes::write_reset`]).
    pub(super) fn draw_episode(&mut self, p: &Params, cfg: &TaskConfig, i: usize) -> RefPoint {
        let rng = &mut self.st.rng[i];
        // a fixed trajectory is already in place (it consumes no draws): skip the copy, and
        // take its point at t = 0 from `p` (a reset neither reads the env's copy nor evaluates it)
        let r0 = match (p.ref0, self.st.bank.draw(i, rng)) {
            (Some(r0), _) => r0,
            // the portable numerics: drawn into the bank in place (no allocation, no `std`)
            (None, Some((r, r0))) => {
                self.st.traj[i] = Trajectory::RandomSmooth(r);
                r0
            }
            (None, None) => cfg.trajectory.sample_start(rng, p.v2, &mut self.st.traj[i]),
        };
        let m = cfg.disturbance.sample(rng);
        let s = cfg.init.sample_with(cfg.numerics, &r0, rng);
        self.st.set_medium(i, &m);
        self.st.set_state(i, s);
        self.st.steps[i] = 0;
        self.st.prev_a_u[i] = 0.0;
        self.st.prev_a_r[i] = 0.0;
        self.st.pending_reset[i] = false;
        if let Some(rz) = &p.rz {
            let plant = rz.begin_episode(&mut self.st.rz[i], &mut self.st.rng[i]);
            self.st.coeffs[i] = plant.coeffs();
            self.st.ctx[i] = episode_context(rz, &self.st.rz[i], [m.d_u, m.d_v, m.d_r]);
        }
        r0
    }

    /// Writes the reset outputs of env `i`: the observation at `t = 0` with no previous action,
    /// reward 0, flags false, `tau = 0`, the errors and `t = 0`.
    /// `rf`: the episode's reference at `t = 0` ([`Lanes::draw_episode`] returns it).
    pub(super) fn write_reset(&mut self, p: &Params, i: usize, rf: &RefPoint) {
        let s = self.st.state(i);
        let row = obs_row(self.obs, self.od, i);
        let (so, sn, cs) = match &p.rz {
            Some(rz) if p.noise => {
                let sm = rz.measure(&mut self.st.rz[i], &s);
                let (sn, cs) = fastmath::sin_cos(sm.psi);
                (sm, sn, cs)
            }
            _ => (s, self.st.sin_psi[i], self.st.cos_psi[i]),
        };
        task::observe(&so, sn, cs, rf, [0.0, 0.0], &p.ob, row);
        if p.ext {
            let ev = task::observation_ext(so.x - rf.p[0], so.y - rf.p[1], sn, cs, rf, &p.ob_ext);
            let o = i * self.od + OBS_DIM;
            for (x, v) in self.obs[o..o + EXT_DIM].iter_mut().zip(ev) {
                *x = v;
            }
        }
        if p.int {
            // the integral starts at zero; the previous error is the current one
            let o = i * self.od;
            let [es, ew] = task::OBS_E_BODY.map(|c| f64::from(self.obs[o + c]));
            (self.st.int_s[i], self.st.int_w[i], self.st.prev_e_s[i], self.st.prev_e_w[i]) = (0.0, 0.0, es, ew);
            let o = o + OBS_DIM + EXT_DIM;
            for (x, v) in self.obs[o..o + INT_DIM].iter_mut().zip([0.0, 0.0, es, ew]) {
                *x = v as f32;
            }
        }
        self.write_context(i);
        self.reward[i] = 0.0;
        for f in self.flags.iter_mut() {
            f[i] = false;
        }
        let (x_e, y_e) = (s.x - rf.p[0], s.y - rf.p[1]);
        let vals = [0.0, 0.0, x_e, y_e, pos_error(x_e, y_e), 0.0];
        for (col, v) in self.info.iter_mut().zip(vals) {
            col[i] = v;
        }
    }
}

/// The context of an episode: [`Randomizer::context`] with the task's constant disturbance
/// `d` added to the mean accelerations (so the context holds the total mean disturbance).
pub(super) fn episode_context(rz: &Randomizer, z: &RandomizationState, d: [f64; 3]) -> [f64; CONTEXT_DIM] {
    let mut c = rz.context(z);
    for (ck, dk) in c[CTX_D_MEAN..CTX_D_MEAN + 3].iter_mut().zip(d) {
        *ck += dk;
    }
    c
}

impl BatchEnv {
    /// Resets env `i` into column `i` of `out`: reseeds its stream if `seed` is given
    /// (otherwise continues it), draws the episode, optionally pins the initial state, and
    /// writes the reset outputs (reward 0, flags false, `tau = 0`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`](crate::AuvError::InvalidConfig) for a bad index or an invalid
    /// pinned state (nothing changes then);
    /// [`AuvError::ShapeMismatch`](crate::AuvError::ShapeMismatch) for wrongly sized buffers.
    pub fn reset_env(
        &mut self,
        i: usize,
        seed: Option<u64>,
        pinned: Option<State>,
        out: &mut SoaOut<'_>,
    ) -> Result<()> {
        self.check_usable()?;
        self.check_index(i)?;
        let out = out.columns(self.n);
        self.check_out(&out)?;
        let saved = if pinned.is_some() { Some(self.st.save_env(i)) } else { None };
        if let Some(s) = seed {
            self.st.rng[i] = EnvRng::new(s);
        }
        let r0 = {
            let BatchEnv { cfg, p, st, actions, .. } = self;
            Lanes::new(st, p.od, actions, ColumnOut::empty(), None).draw_episode(p, cfg, i)
        };
        if let Some(pin) = pinned {
            if let Err(e) = self.cfg.validate_pinned(&pin, &self.st.traj[i]) {
                if let Some(saved) = saved {
                    self.st.restore_env(i, saved);
                }
                return Err(e);
            }
            self.st.set_state(i, pin);
        }
        let BatchEnv { p, st, actions, .. } = self;
        Lanes::new(st, p.od, actions, out, None).write_reset(p, i, &r0);
        Ok(())
    }

    /// Resets every env into `out` (`seeds[i]` reseeds env `i`; `None` continues each stream).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`](crate::AuvError::ShapeMismatch) for wrongly sized buffers or seeds.
    pub fn reset_all(&mut self, seeds: Option<&[u64]>, out: &mut SoaOut<'_>) -> Result<()> {
        if let Some(s) = seeds {
            self.check_lens(&[("seeds", s.len(), self.n)])?;
        }
        self.reset_every(out, |i| seeds.map(|s| s[i]))
    }

    /// Resets every env into `out`, each with its own optional seed (`seeds[i] = None`
    /// continues env `i`'s stream).
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`](crate::AuvError::ShapeMismatch) for wrongly sized buffers or seeds.
    pub fn reset_each(&mut self, seeds: &[Option<u64>], out: &mut SoaOut<'_>) -> Result<()> {
        self.check_lens(&[("seeds", seeds.len(), self.n)])?;
        self.reset_every(out, |i| seeds[i])
    }

    /// Resets every env `i` into `out`, reseeding it with `seed(i)` if that is given.
    pub(super) fn reset_every(&mut self, out: &mut SoaOut<'_>, seed: impl Fn(usize) -> Option<u64>) -> Result<()> {
        self.check_usable()?;
        let out = out.columns(self.n);
        self.check_out(&out)?;
        let BatchEnv { cfg, p, st, actions, .. } = self;
        let mut l = Lanes::new(st, p.od, actions, out, None);
        for i in 0..l.len() {
            if let Some(s) = seed(i) {
                l.st.rng[i] = EnvRng::new(s);
            }
            let r0 = l.draw_episode(p, cfg, i);
            l.write_reset(p, i, &r0);
        }
        Ok(())
    }
}
