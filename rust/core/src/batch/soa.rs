//! The per-env state as a struct of arrays ([`Soa`]) and the mutable views of a contiguous
//! range of envs that the step and the resets work on ([`Lanes`]).

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use super::buffers::{columns, split_cols, ColumnOut, SoaFinalOut};
use super::params::Params;
use crate::alloc;
use crate::disturbances::{RandomizationState, CONTEXT_DIM};
use crate::dynamics::{Coeffs, State};
use crate::error::Result;
use crate::fastmath;
use crate::rng::EnvRng;
use crate::task::{EXT_DIM, FLAG_DIM, INFO_DIM, OBS_DIM};
use crate::trajectories::Trajectory;

/// The per-env state, struct of arrays.
#[derive(Debug, Clone)]
pub(super) struct Soa {
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) psi: Vec<f64>,
    pub(super) u: Vec<f64>,
    pub(super) v: Vec<f64>,
    pub(super) r: Vec<f64>,
    /// `fastmath::sin_cos(psi)`, kept in step with `psi` (the next step's first RK4 stage and
    /// the observation need it).
    pub(super) sin_psi: Vec<f64>,
    pub(super) cos_psi: Vec<f64>,
    pub(super) prev_a_u: Vec<f64>,
    pub(super) prev_a_r: Vec<f64>,
    pub(super) steps: Vec<u32>,
    pub(super) pending: Vec<bool>,
    pub(super) d_u: Vec<f64>,
    pub(super) d_v: Vec<f64>,
    pub(super) d_r: Vec<f64>,
    pub(super) vc_x: Vec<f64>,
    pub(super) vc_y: Vec<f64>,
    pub(super) traj: Vec<Trajectory>,
    pub(super) rng: Vec<EnvRng>,
    /// Per-env randomisation state, the episode's plant coefficients and context (empty when
    /// randomisation is off).
    pub(super) rz: Vec<RandomizationState>,
    pub(super) coeffs: Vec<Coeffs>,
    pub(super) ctx: Vec<[f64; CONTEXT_DIM]>,
}

impl Soa {
    /// Bytes per env of the state (with randomisation: `rz`), of the action buffer and of the
    /// evaluation's per-call buffers, for the budget check of [`BatchEnv::with_threads`].
    pub(super) fn bytes_per_env(rz: bool, od: usize) -> usize {
        use std::mem::size_of;
        let base = 15 * size_of::<f64>()
            + size_of::<u32>()
            + size_of::<bool>()
            + size_of::<Trajectory>()
            + size_of::<EnvRng>()
            + 2 * size_of::<f64>();
        let randomized = if rz {
            size_of::<RandomizationState>() + size_of::<Coeffs>() + size_of::<[f64; CONTEXT_DIM]>()
        } else {
            0
        };
        base + randomized + od * size_of::<f32>()
    }

    /// The state of `n` envs, allocated fallibly (see [`crate::alloc`]).
    pub(super) fn try_new(n: usize, traj0: Trajectory, p: &Params) -> Result<Self> {
        let m = if p.rz.is_some() { n } else { 0 };
        let what = format!("the state of num_envs = {n} envs");
        let f = |v: f64| alloc::try_vec(&what, n, v);
        Ok(Soa {
            x: f(0.0)?,
            y: f(0.0)?,
            psi: f(0.0)?,
            u: f(0.0)?,
            v: f(0.0)?,
            r: f(0.0)?,
            sin_psi: f(0.0)?,
            cos_psi: f(1.0)?,
            prev_a_u: f(0.0)?,
            prev_a_r: f(0.0)?,
            steps: alloc::try_vec(&what, n, 0)?,
            pending: alloc::try_vec(&what, n, false)?,
            d_u: f(0.0)?,
            d_v: f(0.0)?,
            d_r: f(0.0)?,
            vc_x: f(0.0)?,
            vc_y: f(0.0)?,
            traj: alloc::try_vec(&what, n, traj0)?,
            rng: alloc::try_from_fn(&what, n, |i| EnvRng::new(i as u64))?,
            rz: alloc::try_vec(&what, m, RandomizationState::default())?,
            coeffs: alloc::try_vec(&what, m, p.coeffs)?,
            ctx: alloc::try_vec(&what, m, [0.0; CONTEXT_DIM])?,
        })
    }
}

/// Mutable views of a contiguous range of envs: state, actions and outputs.
pub(super) struct Lanes<'a> {
    pub(super) x: &'a mut [f64],
    pub(super) y: &'a mut [f64],
    pub(super) psi: &'a mut [f64],
    pub(super) u: &'a mut [f64],
    pub(super) v: &'a mut [f64],
    pub(super) r: &'a mut [f64],
    pub(super) sn: &'a mut [f64],
    pub(super) cs: &'a mut [f64],
    pub(super) pau: &'a mut [f64],
    pub(super) par: &'a mut [f64],
    pub(super) steps: &'a mut [u32],
    pub(super) pending: &'a mut [bool],
    pub(super) d_u: &'a mut [f64],
    pub(super) d_v: &'a mut [f64],
    pub(super) d_r: &'a mut [f64],
    pub(super) vc_x: &'a mut [f64],
    pub(super) vc_y: &'a mut [f64],
    pub(super) traj: &'a mut [Trajectory],
    pub(super) rng: &'a mut [EnvRng],
    pub(super) rz: &'a mut [RandomizationState],
    pub(super) coeffs: &'a mut [Coeffs],
    pub(super) ctx: &'a mut [[f64; CONTEXT_DIM]],
    pub(super) actions: &'a mut [f64],
    /// Observation rows of `od` values.
    pub(super) obs: &'a mut [f32],
    pub(super) od: usize,
    pub(super) reward: &'a mut [f64],
    pub(super) flags: [&'a mut [bool]; FLAG_DIM],
    pub(super) info: [&'a mut [f64]; INFO_DIM],
    pub(super) fin: Option<FinLanes<'a>>,
}

pub(super) struct FinLanes<'a> {
    pub(super) obs: &'a mut [f32],
    pub(super) od: usize,
    pub(super) flags: [&'a mut [bool]; FLAG_DIM],
    pub(super) info: [&'a mut [f64]; INFO_DIM],
}

impl<'a> FinLanes<'a> {
    pub(super) fn new(f: &'a mut SoaFinalOut<'_>, n: usize, od: usize) -> Self {
        FinLanes { obs: &mut *f.obs, od, flags: columns(&mut *f.flags, n), info: columns(&mut *f.info, n) }
    }

    pub(super) fn split_at(self, mid: usize) -> (Self, Self) {
        let (oa, ob) = {
            let whole = self.obs;
            whole.split_at_mut(mid * self.od)
        };
        let od = self.od;
        let (fa, fb) = split_cols(self.flags, mid);
        let (ia, ib) = split_cols(self.info, mid);
        (FinLanes { obs: oa, od, flags: fa, info: ia }, FinLanes { obs: ob, od, flags: fb, info: ib })
    }
}

impl<'a> Lanes<'a> {
    /// Views of the whole batch writing into the column slices of `out`; an empty `out`
    /// ([`ColumnOut::empty`]) gives a view for operations that write no outputs (drawing
    /// episodes).
    pub(super) fn new(
        st: &'a mut Soa,
        od: usize,
        actions: &'a mut [f64],
        out: ColumnOut<'a>,
        fin: Option<FinLanes<'a>>,
    ) -> Self {
        Lanes {
            x: &mut st.x,
            y: &mut st.y,
            psi: &mut st.psi,
            u: &mut st.u,
            v: &mut st.v,
            r: &mut st.r,
            sn: &mut st.sin_psi,
            cs: &mut st.cos_psi,
            pau: &mut st.prev_a_u,
            par: &mut st.prev_a_r,
            steps: &mut st.steps,
            pending: &mut st.pending,
            d_u: &mut st.d_u,
            d_v: &mut st.d_v,
            d_r: &mut st.d_r,
            vc_x: &mut st.vc_x,
            vc_y: &mut st.vc_y,
            traj: &mut st.traj,
            rng: &mut st.rng,
            rz: &mut st.rz,
            coeffs: &mut st.coeffs,
            ctx: &mut st.ctx,
            actions,
            obs: out.obs,
            od,
            reward: out.reward,
            flags: out.flags,
            info: out.info,
            fin,
        }
    }

    pub(super) fn len(&self) -> usize {
        self.x.len()
    }

    pub(super) fn split_at(self, mid: usize) -> (Self, Self) {
        macro_rules! sp {
            ($($f:ident),*) => {{
                $(let $f = { let whole = self.$f; whole.split_at_mut(mid) };)*
                (($($f.0,)*), ($($f.1,)*))
            }};
        }
        let (
            (x, y, psi, u, v, r, sn, cs, pau, par, steps, pending),
            (x2, y2, psi2, u2, v2, r2, sn2, cs2, pau2, par2, steps2, pending2),
        ) = sp!(x, y, psi, u, v, r, sn, cs, pau, par, steps, pending);
        let ((d_u, d_v, d_r, vc_x, vc_y, traj, rng, reward), (d_u2, d_v2, d_r2, vc_x2, vc_y2, traj2, rng2, reward2)) =
            sp!(d_u, d_v, d_r, vc_x, vc_y, traj, rng, reward);
        let (actions, actions2) = {
            let whole = self.actions;
            whole.split_at_mut(2 * mid)
        };
        let od = self.od;
        let (obs, obs2) = {
            let whole = self.obs;
            whole.split_at_mut(mid * od)
        };
        let (rz, rz2) = split_maybe(self.rz, mid);
        let (coeffs, coeffs2) = split_maybe(self.coeffs, mid);
        let (ctx, ctx2) = split_maybe(self.ctx, mid);
        let (flags, flags2) = split_cols(self.flags, mid);
        let (info, info2) = split_cols(self.info, mid);
        let (fin, fin2) = match self.fin {
            Some(f) => {
                let (a, b) = f.split_at(mid);
                (Some(a), Some(b))
            }
            None => (None, None),
        };
        (
            Lanes {
                x,
                y,
                psi,
                u,
                v,
                r,
                sn,
                cs,
                pau,
                par,
                steps,
                pending,
                d_u,
                d_v,
                d_r,
                vc_x,
                vc_y,
                traj,
                rng,
                rz,
                coeffs,
                ctx,
                actions,
                obs,
                od,
                reward,
                flags,
                info,
                fin,
            },
            Lanes {
                x: x2,
                y: y2,
                psi: psi2,
                u: u2,
                v: v2,
                r: r2,
                sn: sn2,
                cs: cs2,
                pau: pau2,
                par: par2,
                steps: steps2,
                pending: pending2,
                d_u: d_u2,
                d_v: d_v2,
                d_r: d_r2,
                vc_x: vc_x2,
                vc_y: vc_y2,
                traj: traj2,
                rng: rng2,
                rz: rz2,
                coeffs: coeffs2,
                ctx: ctx2,
                actions: actions2,
                obs: obs2,
                od,
                reward: reward2,
                flags: flags2,
                info: info2,
                fin: fin2,
            },
        )
    }

    #[inline(always)]
    pub(super) fn state(&self, i: usize) -> State {
        State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] }
    }

    /// Sets the state of env `i` and its cached `sin_cos(psi)`.
    #[inline]
    pub(super) fn set_state(&mut self, i: usize, s: State) {
        self.x[i] = s.x;
        self.y[i] = s.y;
        self.psi[i] = s.psi;
        self.u[i] = s.u;
        self.v[i] = s.v;
        self.r[i] = s.r;
        let (sn, cs) = fastmath::sin_cos(s.psi);
        self.sn[i] = sn;
        self.cs[i] = cs;
    }
}

impl Lanes<'_> {
    /// Writes env `i`'s context into the last [`CONTEXT_DIM`] values of its observation row
    /// (nothing when the context is not part of the observation).
    #[inline]
    pub(super) fn write_context(&mut self, i: usize) {
        // rows hold 17 or 27 values without the context, 39 or 49 with it
        if self.od >= OBS_DIM + CONTEXT_DIM {
            let row = &mut self.obs[(i + 1) * self.od - CONTEXT_DIM..(i + 1) * self.od];
            for (o, c) in row.iter_mut().zip(&self.ctx[i]) {
                *o = *c as f32;
            }
        }
    }
}

// an observation row is told apart by its length: 17, 27 (extended), 39, 49 (with the context)
const _: () = assert!(OBS_DIM + EXT_DIM < OBS_DIM + CONTEXT_DIM);

/// `s.split_at_mut(mid)`, or two empty slices for an empty `s` (per-env buffers that are only
/// allocated when a feature is on).
#[allow(clippy::type_complexity)]
pub(super) fn split_maybe<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (s, &mut [])
    } else {
        s.split_at_mut(mid)
    }
}
