//! The per-env state as a struct of arrays ([`Soa`]) and the mutable views of a contiguous
//! range of envs that the step and the resets work on ([`Lanes`]). The per-env fields are
//! declared once, in [`per_env_fields!`].

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use super::buffers::{columns, split_cols, ColumnOut, SoaFinalOut};
use super::params::{FastTraj, Params};
use crate::alloc::LineBuf;
use crate::disturbances::CONTEXT_DIM;
use crate::dynamics::{Coeffs, Medium, State};
use crate::error::Result;
use crate::fastmath;
use crate::task::{EXT_DIM, FLAG_DIM, INFO_DIM, OBS_DIM};
use crate::trajectories::{RandomBank, RandomBankLanes, Trajectory, TrajectorySpec};

/// Every per-env field of a batch, declared once: name, type and value at construction
/// (`c`: the [`SoaInit`] of the batch, `i`: the env's index). The list is handed to the macro
/// `$gen`, which generates from it: `soa_items!` here (the buffers of [`Soa`], the lane views
/// [`SoaLanes`], both halves of their split, the per-env save and restore [`EnvRow`], the
/// [`Medium`] accessors, the byte count) and `snapshot_items!` in `snapshot.rs` (the fields
/// of [`super::Snapshot`], their copies and their length checks).
///
/// **How to add a per-env quantity.** Add one line `name: Type = value,` to the group that
/// says how it is kept:
/// - `saved`: one per env, stored in the [`super::Snapshot`] as it is (field `name`);
/// - `medium`: one per env, a field of [`Medium`] (the group lists exactly `Medium`'s fields,
///   stored in the snapshot as `medium`);
/// - `derived`: one per env, not stored: `BatchEnv::restore` recomputes it from the others;
/// - `randomized`: one per env with randomisation on (empty buffers without), stored in the
///   snapshot (absent from an older snapshot: empty);
/// - `randomized_derived`: as `randomized`, not stored but recomputed by `BatchEnv::restore`.
///
/// Then write the code that uses it: its value at an episode start (`Lanes::draw_episode`
/// in `reset.rs`), its loads and stores in the step (`step_chunk`), its check in
/// `validate_snapshot` (a `saved` or `randomized` one) or its recomputation in
/// `BatchEnv::restore` (a `derived` one). Lane views reach it as `l.st.name`.
///
/// Not in the list: the actions (`n × 2`, row-major, owned by [`BatchEnv`](super::BatchEnv), written
/// by the caller) and the outputs (the caller's buffers); both are split with the lanes in
/// [`Lanes::split_at`]. Types and paths are written in full (`$crate::...`) because the list
/// expands in other modules.
macro_rules! per_env_fields {
    ($gen:ident) => {
        $gen! {
            init(c, i);
            saved {
                x: f64 = 0.0,
                y: f64 = 0.0,
                psi: f64 = 0.0,
                u: f64 = 0.0,
                v: f64 = 0.0,
                r: f64 = 0.0,
                /// The previous normalised action (the observation and the smoothness term).
                prev_a_u: f64 = 0.0,
                prev_a_r: f64 = 0.0,
                /// Steps taken in the current episode.
                steps: u32 = 0,
                /// The integral of the observed body-frame error and that error at the last
                /// step (the integral observation, `task::INT_NAMES`; zero otherwise).
                int_s: f64 = 0.0,
                int_w: f64 = 0.0,
                prev_e_s: f64 = 0.0,
                prev_e_w: f64 = 0.0,
                /// The episode ended and the next step resets the env
                /// ([`Autoreset::NextStep`](super::Autoreset::NextStep)).
                pending_reset: bool = false,
                /// The episode's reference (a fixed trajectory: the configured one in every env).
                traj: $crate::trajectories::Trajectory = c.traj0.clone(),
                /// The env's random stream (seeded with `i` until a reset reseeds it).
                rng: $crate::rng::EnvRng = $crate::rng::EnvRng::new(i as u64),
            }
            medium {
                d_u: f64 = 0.0,
                d_v: f64 = 0.0,
                d_r: f64 = 0.0,
                vc_x: f64 = 0.0,
                vc_y: f64 = 0.0,
            }
            derived {
                /// `fastmath::sin_cos(psi)`, kept in step with `psi` (the next step's first RK4
                /// stage and the observation need it).
                sin_psi: f64 = 0.0,
                cos_psi: f64 = 1.0,
            }
            randomized {
                /// Per-env randomisation states (empty when randomisation is off).
                rz: $crate::disturbances::RandomizationState = $crate::disturbances::RandomizationState::default(),
            }
            randomized_derived {
                /// The episode's plant coefficients (from `rz`).
                coeffs: $crate::dynamics::Coeffs = c.coeffs,
                /// The episode's context (from `rz` and the medium).
                ctx: [f64; $crate::disturbances::CONTEXT_DIM] = [0.0; $crate::disturbances::CONTEXT_DIM],
            }
        }
    };
}
pub(super) use per_env_fields;

/// What the construction of a [`Soa`] needs to know (see [`per_env_fields!`]).
pub(super) struct SoaInit<'a> {
    /// Every env's trajectory until its first reset.
    pub(super) traj0: &'a Trajectory,
    /// The nominal plant.
    pub(super) coeffs: Coeffs,
}

/// Generates the state's buffers and views from the list of [`per_env_fields!`]: groups
/// first merged into the buffers of every env and those of randomisation only.
macro_rules! soa_items {
    (
        init($c:ident, $i:ident);
        saved { $($saved:tt)* }
        medium { $($medium:tt)* }
        derived { $($derived:tt)* }
        randomized { $($rz:tt)* }
        randomized_derived { $($rz_derived:tt)* }
    ) => {
        soa_items! {
            @emit $c $i;
            every { $($saved)* $($medium)* $($derived)* }
            randomized { $($rz)* $($rz_derived)* }
            medium { $($medium)* }
        }
    };
    (
        @emit $c:ident $i:ident;
        every { $( $(#[$fm:meta])* $f:ident : $ft:ty = $fv:expr, )* }
        randomized { $( $(#[$rm:meta])* $r:ident : $rt:ty = $rv:expr, )* }
        medium { $( $(#[$mm:meta])* $m:ident : $mt:ty = $mv:expr, )* }
    ) => {
        /// The per-env state, struct of arrays: one buffer per field of [`per_env_fields!`],
        /// `n` long (those of randomisation: empty when it is off).
        #[derive(Debug, Clone)]
        pub(super) struct Soa {
            $( $(#[$fm])* pub(super) $f: LineBuf<$ft>, )*
            $( $(#[$rm])* pub(super) $r: LineBuf<$rt>, )*
            /// The random smooth references laid out for the vectorised step (holds nothing
            /// unless [`FastTraj::Bank`](super::params::FastTraj::Bank)); kept equal to `traj`
            /// wherever that is written. Not one of [`per_env_fields!`]: blocks of lanes, not
            /// one value per env.
            pub(super) bank: RandomBank,
        }

        /// Mutable views of the per-env buffers of a contiguous range of envs.
        pub(super) struct SoaLanes<'a> {
            $( $(#[$fm])* pub(super) $f: &'a mut [$ft], )*
            $( $(#[$rm])* pub(super) $r: &'a mut [$rt], )*
            /// The lanes of [`Soa::bank`].
            pub(super) bank: RandomBankLanes<'a>,
        }

        /// Every per-env value of one env (for restoring it after a rejected reset); `None`
        /// for a buffer of randomisation when it is off.
        pub(super) struct EnvRow {
            $( $f: $ft, )*
            $( $r: Option<$rt>, )*
        }

        impl Soa {
            /// Bytes per env of the buffers (with randomisation: `rz`).
            fn bytes_per_env_of_buffers(rz: bool) -> usize {
                let every = 0 $( + std::mem::size_of::<$ft>() )*;
                let randomized = 0 $( + std::mem::size_of::<$rt>() )*;
                every + if rz { randomized } else { 0 }
            }

            /// The buffers of `n` envs (those of randomisation `m` long), allocated fallibly
            /// (see [`crate::alloc`]) and filled with the values of [`per_env_fields!`].
            #[allow(unused_variables)]
            fn try_alloc($c: &SoaInit<'_>, n: usize, m: usize, what: &str) -> Result<Self> {
                Ok(Soa {
                    $( $f: LineBuf::try_from_fn(what, n, |$i| $fv)?, )*
                    $( $r: LineBuf::try_from_fn(what, m, |$i| $rv)?, )*
                    bank: RandomBank::off(),
                })
            }

            /// Views of every env's buffers.
            pub(super) fn lanes(&mut self) -> SoaLanes<'_> {
                SoaLanes { $( $f: &mut self.$f, )* $( $r: &mut self.$r, )* bank: self.bank.lanes() }
            }

            /// Every per-env value of env `i < n`.
            pub(super) fn save_env(&self, i: usize) -> EnvRow {
                EnvRow { $( $f: self.$f[i].clone(), )* $( $r: self.$r.get(i).cloned(), )* }
            }

            /// Puts back what [`Soa::save_env`] saved of env `i` (and its lane of the bank,
            /// from `traj`).
            pub(super) fn restore_env(&mut self, i: usize, row: EnvRow) {
                $( self.$f[i] = row.$f; )*
                if let $crate::trajectories::Trajectory::RandomSmooth(r) = &self.traj[i] {
                    // it came from the bank: it fits (no-op when the bank is off)
                    let _ = self.bank.set(i, r);
                }
                $(
                    if let (Some(v), Some(dst)) = (row.$r, self.$r.get_mut(i)) {
                        *dst = v;
                    }
                )*
            }

            /// The disturbance medium of env `i`.
            #[inline]
            pub(super) fn medium(&self, i: usize) -> Medium {
                Medium { $( $m: self.$m[i], )* }
            }

            /// Sets the disturbance medium of env `i`.
            #[inline]
            pub(super) fn set_medium(&mut self, i: usize, w: &Medium) {
                $( self.$m[i] = w.$m; )*
            }
        }

        impl SoaLanes<'_> {
            /// The envs `[0, mid)` and `[mid, len)`.
            pub(super) fn split_at(self, mid: usize) -> (Self, Self) {
                $(
                    let $f = {
                        let whole = self.$f;
                        whole.split_at_mut(mid)
                    };
                )*
                $( let $r = split_maybe(self.$r, mid); )*
                let bank = self.bank.split_at(mid);
                (
                    SoaLanes { $( $f: $f.0, )* $( $r: $r.0, )* bank: bank.0 },
                    SoaLanes { $( $f: $f.1, )* $( $r: $r.1, )* bank: bank.1 },
                )
            }

            /// Sets the disturbance medium of env `i`.
            #[inline]
            pub(super) fn set_medium(&mut self, i: usize, w: &Medium) {
                $( self.$m[i] = w.$m; )*
            }
        }
    };
}

per_env_fields!(soa_items);

impl Soa {
    /// Bytes per env of the state (with randomisation: `rz`; with the bank of random
    /// references: `bank`), of the action buffer and of the evaluation's per-call buffers, for
    /// the budget check of [`BatchEnv::with_threads`](super::BatchEnv::with_threads).
    pub(super) fn bytes_per_env(rz: bool, bank: bool, od: usize) -> usize {
        Self::bytes_per_env_of_buffers(rz)
            + if bank { RandomBank::BYTES_PER_ENV } else { 0 }
            + 2 * std::mem::size_of::<f64>()
            + od * std::mem::size_of::<f32>()
    }

    /// The state of `n` envs, allocated fallibly (see [`crate::alloc`]); the bank of random
    /// references for the family of `cfg_traj` with [`FastTraj::Bank`].
    pub(super) fn try_new(n: usize, traj0: Trajectory, cfg_traj: &TrajectorySpec, p: &Params) -> Result<Self> {
        let m = if p.rz.is_some() { n } else { 0 };
        let what = format!("the state of num_envs = {n} envs");
        let mut st = Self::try_alloc(&SoaInit { traj0: &traj0, coeffs: p.coeffs }, n, m, &what)?;
        if let (FastTraj::Bank, TrajectorySpec::Random { family }) = (&p.fast, cfg_traj) {
            st.bank = RandomBank::try_new(n, family)?;
        }
        Ok(st)
    }

    /// The state of env `i`.
    pub(super) fn state(&self, i: usize) -> State {
        State { x: self.x[i], y: self.y[i], psi: self.psi[i], u: self.u[i], v: self.v[i], r: self.r[i] }
    }

    /// Sets the state of env `i` and its cached `sin_cos(psi)`.
    pub(super) fn set_state(&mut self, i: usize, s: State) {
        self.lanes().set_state(i, s);
    }
}

impl SoaLanes<'_> {
    /// Number of envs.
    #[inline]
    pub(super) fn len(&self) -> usize {
        self.x.len()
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
        self.sin_psi[i] = sn;
        self.cos_psi[i] = cs;
    }
}

/// Mutable views of a contiguous range of envs: state, actions and outputs.
pub(super) struct Lanes<'a> {
    /// The per-env state.
    pub(super) st: SoaLanes<'a>,
    pub(super) actions: &'a mut [f64],
    /// Observation rows of `od` values.
    pub(super) obs: &'a mut [f32],
    pub(super) od: usize,
    pub(super) reward: &'a mut [f64],
    pub(super) flags: [&'a mut [bool]; FLAG_DIM],
    pub(super) info: [&'a mut [f64]; INFO_DIM],
    pub(super) fin: Option<FinLanes<'a>>,
}

/// Views of the terminal outputs of [`Autoreset::SameStep`](super::Autoreset::SameStep).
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
        Lanes { st: st.lanes(), actions, obs: out.obs, od, reward: out.reward, flags: out.flags, info: out.info, fin }
    }

    /// Number of envs.
    pub(super) fn len(&self) -> usize {
        self.st.len()
    }

    /// The envs `[0, mid)` and `[mid, len)`.
    pub(super) fn split_at(self, mid: usize) -> (Self, Self) {
        let (st, st2) = self.st.split_at(mid);
        let (actions, actions2) = {
            let whole = self.actions;
            whole.split_at_mut(2 * mid)
        };
        let od = self.od;
        let (obs, obs2) = {
            let whole = self.obs;
            whole.split_at_mut(mid * od)
        };
        let (reward, reward2) = {
            let whole = self.reward;
            whole.split_at_mut(mid)
        };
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
            Lanes { st, actions, obs, od, reward, flags, info, fin },
            Lanes { st: st2, actions: actions2, obs: obs2, od, reward: reward2, flags: flags2, info: info2, fin: fin2 },
        )
    }

    /// Writes env `i`'s context into the last [`CONTEXT_DIM`] values of its observation row
    /// (nothing when the context is not part of the observation).
    #[inline]
    pub(super) fn write_context(&mut self, i: usize) {
        // rows hold 17 or 27 values without the context, 39 or 49 with it
        if self.od >= OBS_DIM + CONTEXT_DIM {
            let row = &mut self.obs[(i + 1) * self.od - CONTEXT_DIM..(i + 1) * self.od];
            for (o, c) in row.iter_mut().zip(&self.st.ctx[i]) {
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
