//! [`Snapshot`]: the complete dynamic state of a batch, its validation and its restore.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use serde::{Deserialize, Serialize};

use super::reset::episode_context;
use super::BatchEnv;
use crate::disturbances::RandomizationState;
use crate::dynamics::Medium;
use crate::error::{AuvError, Result};
use crate::fastmath;
use crate::rng::EnvRng;
use crate::trajectories::{Trajectory, TrajectorySpec};

/// Largest position magnitude [m] a restored snapshot may hold (far beyond any task: the
/// episode would end by `lost_track` anyway; the bound keeps squared errors finite).
pub const SNAPSHOT_POSITION_MAX_M: f64 = 1e9;

/// Largest heading magnitude \[rad\] a restored snapshot may hold (the heading is not wrapped;
/// this is far beyond what `r_max * horizon_s` allows).
pub const SNAPSHOT_HEADING_MAX_RAD: f64 = 1e12;

/// The complete dynamic state of a batch (for pickling and copying): everything but the
/// configuration. Restoring it reproduces the next steps bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) psi: Vec<f64>,
    pub(super) u: Vec<f64>,
    pub(super) v: Vec<f64>,
    pub(super) r: Vec<f64>,
    pub(super) prev_a_u: Vec<f64>,
    pub(super) prev_a_r: Vec<f64>,
    pub(super) steps: Vec<u32>,
    pub(super) pending_reset: Vec<bool>,
    pub(super) traj: Vec<Trajectory>,
    pub(super) medium: Vec<Medium>,
    pub(super) rng: Vec<EnvRng>,
    /// Per-env randomisation states (empty when randomisation is off).
    #[serde(default)]
    pub(super) rz: Vec<RandomizationState>,
}

impl BatchEnv {
    /// The dynamic state, see [`Snapshot`].
    pub fn snapshot(&self) -> Snapshot {
        let st = &self.st;
        Snapshot {
            x: st.x.clone(),
            y: st.y.clone(),
            psi: st.psi.clone(),
            u: st.u.clone(),
            v: st.v.clone(),
            r: st.r.clone(),
            prev_a_u: st.prev_a_u.clone(),
            prev_a_r: st.prev_a_r.clone(),
            steps: st.steps.clone(),
            pending_reset: st.pending.clone(),
            traj: st.traj.clone(),
            medium: (0..self.n).map(|i| self.medium_unchecked(i)).collect(),
            rng: st.rng.clone(),
            rz: st.rz.clone(),
        }
    }

    /// Checks what [`BatchEnv::restore`] would load: a snapshot may come from a file, so every
    /// value is checked against what a step can produce (the state inside the envelope with
    /// positions within [`SNAPSHOT_POSITION_MAX_M`], previous actions in `[-1, 1]`, step
    /// counters at most `max_steps`, the trajectory valid and, for a fixed one, the
    /// configured one, the medium's accelerations within `10 D_MAX` and currents within
    /// `10 CURRENT_SPEED_MAX_M_S`, the randomisation states valid). Fields are named
    /// `snapshot.<field>[<env>]`.
    fn validate_snapshot(&self, s: &Snapshot) -> Result<()> {
        let field = |name: &str, i: usize| format!("snapshot.{name}[{i}]");
        let env = &self.cfg.envelope;
        let checks: [(&str, &[f64], f64); 8] = [
            ("x", &s.x, SNAPSHOT_POSITION_MAX_M),
            ("y", &s.y, SNAPSHOT_POSITION_MAX_M),
            ("psi", &s.psi, SNAPSHOT_HEADING_MAX_RAD),
            ("u", &s.u, env.u_max_m_s),
            ("v", &s.v, env.v_max_m_s),
            ("r", &s.r, env.r_max_rad_s),
            ("prev_a_u", &s.prev_a_u, 1.0),
            ("prev_a_r", &s.prev_a_r, 1.0),
        ];
        for (name, vals, bound) in checks {
            if let Some((i, x)) = vals.iter().enumerate().find(|(_, x)| !(x.is_finite() && x.abs() <= bound)) {
                return Err(AuvError::invalid(field(name, i), x, format!("must be finite with magnitude <= {bound}")));
            }
        }
        let max_steps = self.p.max_steps;
        if let Some((i, k)) = s.steps.iter().enumerate().find(|(_, &k)| k > max_steps) {
            return Err(AuvError::invalid(field("steps", i), k, format!("must be at most max_steps = {max_steps}")));
        }
        for (i, t) in s.traj.iter().enumerate() {
            if let Err(e) = t.validate() {
                return Err(AuvError::invalid(field("traj", i), "(a trajectory)", e.to_string()));
            }
            if let TrajectorySpec::Fixed { trajectory } = &self.cfg.trajectory {
                if t != trajectory {
                    return Err(AuvError::invalid(
                        field("traj", i),
                        "(a trajectory)",
                        "must be the configured fixed trajectory",
                    ));
                }
            }
        }
        let d_max = 10.0 * crate::disturbances::D_MAX;
        let v_max = 10.0 * crate::disturbances::CURRENT_SPEED_MAX_M_S;
        for (i, m) in s.medium.iter().enumerate() {
            let vals = [("d_u", m.d_u, d_max), ("d_v", m.d_v, d_max), ("d_r", m.d_r, d_max)];
            for (name, x, bound) in vals.into_iter().chain([("vc_x", m.vc_x, v_max), ("vc_y", m.vc_y, v_max)]) {
                if !(x.is_finite() && x.abs() <= bound) {
                    return Err(AuvError::invalid(
                        format!("snapshot.medium[{i}].{name}"),
                        x,
                        format!("must be finite with magnitude <= {bound}"),
                    ));
                }
            }
        }
        if let Some(rz) = &self.p.rz {
            for (i, z) in s.rz.iter().enumerate() {
                z.validate_at(&format!("snapshot.rz[{i}]"), rz, &self.cfg.limits)?;
            }
        }
        Ok(())
    }

    /// Restores a [`Snapshot`] taken from a batch of the same size. Every value is checked
    /// first (see `validate_snapshot`); nothing changes when one is invalid. A valid snapshot
    /// replaces the whole dynamic state, so it also makes a batch poisoned by a panic usable
    /// again.
    ///
    /// # Errors
    /// [`AuvError::ShapeMismatch`] if the snapshot holds a different number of envs;
    /// [`AuvError::InvalidConfig`] naming the first invalid value (`snapshot.<field>[<env>]`).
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
        if s.rz.len() != self.st.rz.len() {
            return Err(AuvError::ShapeMismatch {
                what: "snapshot randomisation states".into(),
                expected: self.st.rz.len().to_string(),
                got: s.rz.len().to_string(),
            });
        }
        self.validate_snapshot(&s)?;
        self.poisoned = None;
        let st = &mut self.st;
        st.x = s.x;
        st.y = s.y;
        st.psi = s.psi;
        st.u = s.u;
        st.v = s.v;
        st.r = s.r;
        st.prev_a_u = s.prev_a_u;
        st.prev_a_r = s.prev_a_r;
        st.steps = s.steps;
        st.pending = s.pending_reset;
        st.traj = s.traj;
        st.rng = s.rng;
        for (i, m) in s.medium.iter().enumerate() {
            st.d_u[i] = m.d_u;
            st.d_v[i] = m.d_v;
            st.d_r[i] = m.d_r;
            st.vc_x[i] = m.vc_x;
            st.vc_y[i] = m.vc_y;
        }
        if let Some(rz) = &self.p.rz {
            for (i, z) in s.rz.iter().enumerate() {
                st.coeffs[i] = z.plant_params(rz.nominal()).coeffs();
                st.ctx[i] = episode_context(rz, z, [st.d_u[i], st.d_v[i], st.d_r[i]]);
            }
        }
        st.rz = s.rz;
        for i in 0..n {
            let (sn, cs) = fastmath::sin_cos(st.psi[i]);
            st.sin_psi[i] = sn;
            st.cos_psi[i] = cs;
        }
        Ok(())
    }
}
