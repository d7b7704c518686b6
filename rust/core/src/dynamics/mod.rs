//! The 3-DOF surge/sway/yaw model of SPEC §1 (paper eqs. 1-6), its parameters, a fixed-step
//! RK4 integrator and actuator saturation.
//!
//! The step loop runs the model in its coefficient form ([`derivative`], [`rk4_step_with`]).
//! [`FossenModel`] writes the same plant once in Fossen's matrix form (`M`, `C(ν)`, `D` as
//! `nalgebra` matrices, `M⁻¹` precomputed; [`fossen`] relates each matrix to SPEC §1). It is
//! the tested reference: the coefficient form, scalar and batched, is checked against it on
//! random states, parameters and inputs to 1e-12 (`rust/core/tests/dynamics_fossen.rs`).

pub mod fossen;
mod integrator;
mod model;
mod params;

pub use fossen::FossenModel;
pub use integrator::{integrate, rk4_step, rk4_step_with};
pub use model::{derivative, Input, Medium, State};
pub use params::{ActuatorLimits, Coeffs, ModelParams};
