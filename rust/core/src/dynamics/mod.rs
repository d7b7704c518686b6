//! The 3-DOF surge/sway/yaw model of SPEC §1 (paper eqs. 1-6), its parameters, a fixed-step
//! RK4 integrator and actuator saturation.

mod integrator;
mod model;
mod params;

pub use integrator::{integrate, rk4_step, rk4_step_with};
pub use model::{derivative, Input, Medium, State};
pub use params::{ActuatorLimits, Coeffs, ModelParams};
