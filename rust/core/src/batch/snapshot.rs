//! [`Snapshot`]: the complete dynamic state of a batch, its validation and its restore.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use serde::{Deserialize, Serialize};

use super::params::FastTraj;
use super::reset::episode_context;
use super::soa::{per_env_fields, Soa};
use super::BatchEnv;
use crate::dynamics::Medium;
use crate::error::{AuvError, Result};
use crate::fastmath;
use crate::trajectories::{Trajectory, TrajectorySpec};

/// Largest position magnitude \[m\] a restored snapshot may hold (far beyond any task: the
/// episode would end by `lost_track` anyway; the bound keeps squared errors finite).
pub const SNAPSHOT_POSITION_MAX_M: f64 = 1e9;

/// Largest heading magnitude \[rad\] a restored snapshot may hold (the heading is not wrapped;
/// this is far beyond what `r_max * horizon_s` allows).
pub const SNAPSHOT_HEADING_MAX_RAD: f64 = 1e12;

/// Generates [`Snapshot`] from the list of [`per_env_fields!`]: a field per `saved` and
/// `randomized` buffer, `medium` for the `medium` group; the `derived` ones are left out.
macro_rules! snapshot_items {
    (
        init($c:ident, $i:ident);
        saved { $( $(#[$sm:meta])* $s:ident : $st:ty = $sv:expr, )* }
        medium { $( $(#[$mm:meta])* $m:ident : $mt:ty = $mv:expr, )* }
        derived { $($derived:tt)* }
        randomized { $( $(#[$rm:meta])* $r:ident : $rt:ty = $rv:expr, )* }
        randomized_derived { $($rz_derived:tt)* }
    ) => {
        /// The complete dynamic state of a batch (for pickling and copying): everything but the
        /// configuration. Restoring it reproduces the next steps bit for bit.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub struct Snapshot {
            $( $(#[$sm])* pub(super) $s: Vec<$st>, )*
            /// The disturbance medium of each env.
            pub(super) medium: Vec<Medium>,
            $( $(#[$rm])* #[serde(default)] pub(super) $r: Vec<$rt>, )*
        }

        impl Snapshot {
            /// Copies of the stored buffers of `st` (`n` envs).
            fn of(st: &Soa, n: usize) -> Self {
                Snapshot {
                    $( $s: st.$s.to_vec(), )*
                    medium: (0..n).map(|i| st.medium(i)).collect(),
                    $( $r: st.$r.to_vec(), )*
                }
            }

            /// The first buffer whose length is not `n` (`m` for those of randomisation), as
            /// an error.
            fn check_lens(&self, n: usize, m: usize) -> Result<()> {
                let every = [$( self.$s.len(), )* self.medium.len()];
                let randomized = [$( self.$r.len(), )*];
                let bad = |what: &str, want: usize, got: usize| AuvError::ShapeMismatch {
                    what: what.into(),
                    expected: want.to_string(),
                    got: got.to_string(),
                };
                if let Some(&got) = every.iter().find(|&&l| l != n) {
                    return Err(bad("snapshot", n, got));
                }
                if let Some(&got) = randomized.iter().find(|&&l| l != m) {
                    return Err(bad("snapshot randomisation states", m, got));
                }
                Ok(())
            }

            /// Moves the stored values into the buffers of `st` (lengths checked: they are
            /// `st`'s); the derived ones are left for the caller to recompute.
            fn load_into(self, st: &mut Soa) {
                $( for (d, v) in st.$s.iter_mut().zip(self.$s) { *d = v; } )*
                for (i, w) in self.medium.iter().enumerate() {
                    st.set_medium(i, w);
                }
                $( for (d, v) in st.$r.iter_mut().zip(self.$r) { *d = v; } )*
            }
        }
    };
}

per_env_fields!(snapshot_items);

impl BatchEnv {
    /// The dynamic state, see [`Snapshot`].
    pub fn snapshot(&self) -> Snapshot {
        Snapshot::of(&self.st, self.n)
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
        let e_max = self.cfg.int_bounds()[2];
        let checks: [(&str, &[f64], f64); 12] = [
            ("x", &s.x, SNAPSHOT_POSITION_MAX_M),
            ("y", &s.y, SNAPSHOT_POSITION_MAX_M),
            ("psi", &s.psi, SNAPSHOT_HEADING_MAX_RAD),
            ("u", &s.u, env.u_max_m_s),
            ("v", &s.v, env.v_max_m_s),
            ("r", &s.r, env.r_max_rad_s),
            ("prev_a_u", &s.prev_a_u, 1.0),
            ("prev_a_r", &s.prev_a_r, 1.0),
            ("int_s", &s.int_s, crate::task::INT_CLAMP_M_S),
            ("int_w", &s.int_w, crate::task::INT_CLAMP_M_S),
            ("prev_e_s", &s.prev_e_s, e_max),
            ("prev_e_w", &s.prev_e_w, e_max),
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
            if self.p.fast == FastTraj::Bank {
                let fits = matches!(t, Trajectory::RandomSmooth(r) if self.st.bank.fits(r));
                if !fits {
                    return Err(AuvError::invalid(
                        field("traj", i),
                        "(a trajectory)",
                        "must be a random_smooth trajectory with the family's num_harmonics (numerics 'portable')",
                    ));
                }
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
        s.check_lens(n, self.st.rz.len())?;
        self.validate_snapshot(&s)?;
        self.poisoned = None;
        let st = &mut self.st;
        s.load_into(st);
        for i in 0..n {
            if let Trajectory::RandomSmooth(r) = &st.traj[i] {
                // validate_snapshot checked that it fits (no-op when the bank is off)
                let _ = st.bank.set(i, r);
            }
        }
        // the derived buffers
        if let Some(rz) = &self.p.rz {
            for (i, z) in st.rz.iter().enumerate() {
                st.coeffs[i] = z.plant_params(rz.nominal()).coeffs();
                st.ctx[i] = episode_context(rz, z, [st.d_u[i], st.d_v[i], st.d_r[i]]);
            }
        }
        for i in 0..n {
            let (sn, cs) = fastmath::sin_cos(st.psi[i]);
            st.sin_psi[i] = sn;
            st.cos_psi[i] = cs;
        }
        Ok(())
    }
}
