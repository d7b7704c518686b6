//! The controllers as baseline *policies*: the adaptor from the observation an agent sees
//! (`crate::task::OBS_NAMES`) to the control laws of [`crate::control`], at the env's control
//! period, within the env's actuator limits, on the nominal model. Used by the Python
//! predictors and the batched evaluation ([`crate::batch`]).
//!
//! This layer sits above [`crate::control`] (the laws, which know no observation) and
//! [`crate::task`] (the observation layout), and below [`crate::batch`].
//!
//! - [`observation`]: [`input_from_obs`], an observation row as the law's [`crate::control::ControllerInput`].
//! - [`decision`]: [`Decision`] (one env) and [`DecisionLanes`] (`W` envs as a struct of arrays).
//! - [`baseline`]: [`BaselinePolicy`], the law as a policy, scalar and vectorised.
//! - [`rows`]: [`PolicyBatch`], `n` envs with their memories and [`PolicyStats`] counters.
//! - [`mlp`]: [`Mlp`], a learned agent's network evaluated in a fixed order, so that its
//!   actions are the same bits on every machine.

pub mod baseline;
pub mod decision;
pub mod mlp;
pub mod observation;
pub mod rows;
#[cfg(test)]
mod tests;

pub use baseline::BaselinePolicy;
pub use decision::{Decision, DecisionLanes};
pub use mlp::{Activation, Dense, Mlp, Normalizer, Squash};
pub use observation::input_from_obs;
pub use rows::{PolicyBatch, PolicyStats, MAX_POLICY_ROWS};
