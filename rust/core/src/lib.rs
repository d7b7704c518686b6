//! `auv_core`: the physics of the auv-gym benchmark, free of Python.
//!
//! - [`dynamics`]: the 3-DOF surge/sway/yaw model of an underactuated AUV (SPEC §1), RK4.
//! - [`trajectories`]: analytic references with three derivatives.
//! - [`disturbances`]: disturbance accelerations and ocean currents as seeded processes.
//! - [`control`]: the DVTER desired-velocity law and the NFTSM/NTSMC controllers (SPEC §2-5).
//! - [`task`]: the tracking task: observation, reward, termination, initial states.
//! - [`batch`]: struct-of-arrays batched stepping with autoreset; the single env is `n = 1`.
//! - [`simd`]: the instruction-set levels and the run-time dispatch of vectorised bodies.
//! - [`fastmath`]: branch-free, vectorisable `sin_cos`, `exp` (step loop), `ln`, `pow`, `tanh`
//!   and `sech²` (control law).
#![deny(missing_docs)]
#![cfg_attr(not(test), deny(clippy::indexing_slicing))]

pub mod alloc;
pub mod batch;
pub mod control;
pub mod disturbances;
pub mod dynamics;
pub mod error;
pub mod fastmath;
pub mod parallel;
pub mod rng;
pub mod simd;
pub mod task;
pub mod trajectories;

pub use error::{AuvError, Result};
