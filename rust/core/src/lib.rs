//! `auv_core`: the physics of the auv-gym benchmark, free of Python.
//!
//! - [`dynamics`]: the 3-DOF surge/sway/yaw model of an underactuated AUV (SPEC §1), RK4.
//! - [`trajectories`]: analytic references with three derivatives.
//! - [`disturbances`]: disturbance accelerations and ocean currents as seeded processes.
//! - [`control`]: the control laws: DVTER desired velocities and the NFTSM/NTSMC controllers
//!   (SPEC §2-5), their parameters and the SPEC §6 closed-loop simulator.
//! - [`task`]: the tracking task: observation, reward, termination, initial states.
//! - [`policy`]: the controllers as policies: the adaptor from the observation to the laws;
//!   and [`policy::Mlp`], a learned agent's network evaluated in a fixed order (the same bits
//!   on every machine).
//! - [`batch`]: struct-of-arrays batched stepping with autoreset; the single env is `n = 1`.
//! - [`parallel`]: the persistent worker threads of a large batch.
//! - [`interrupt`]: the interrupt check of long computations and how often it is polled.
//! - [`alloc`]: fallible allocation within a memory budget.
//! - [`simd`]: the instruction-set levels and the run-time dispatch of vectorised bodies.
//! - [`fastmath`]: branch-free, vectorisable `sin_cos`, `exp` (step loop), `ln`, `pow`, `tanh`
//!   and `sech²` (control law).
//! - [`rng`]: the per-env random streams.
//! - [`error`]: the one error type, [`AuvError`].
//!
//! **Layers.** Imports point one way, down this list read bottom up: the leaves (`error`,
//! `rng`, `simd`, `fastmath`, `interrupt`) import nothing of the crate (`alloc` and `parallel`
//! only `error`); `dynamics` and `trajectories` import only leaves; `disturbances` and
//! `control` the physics; `task` the physics and the processes; `policy` composes `control`
//! and `task`; `batch` composes everything. `tests/test_rust_layers.py` checks this.
#![deny(missing_docs)]
#![cfg_attr(not(test), deny(clippy::indexing_slicing))]

pub mod alloc;
pub mod batch;
pub mod control;
pub mod disturbances;
pub mod dynamics;
pub mod error;
pub mod fastmath;
pub mod interrupt;
pub mod parallel;
pub mod policy;
pub mod rng;
pub mod simd;
pub mod task;
pub mod trajectories;

pub use error::{AuvError, Result};
