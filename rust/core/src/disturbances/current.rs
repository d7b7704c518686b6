//! Ocean current: an irrotational, spatially uniform current `V_c` in the inertial frame {I},
//! constant or slowly varying in time.
//!
//! # Model
//!
//! The current velocity in {I} is `V_c(t) = V(t) [cos β(t), sin β(t)]` [m/s], with speed `V`
//! and direction `β` (the direction the water flows *towards*, measured in {I} from the x axis
//! with the same sign convention as the heading `ψ`). The vehicle's `u, v` are velocities
//! relative to the water, `ν_r = ν - ν_c`, and the current is added to the kinematics:
//!
//! `x' = u cos ψ - v sin ψ + V_c,x`, `y' = u sin ψ + v cos ψ + V_c,y`,
//!
//! while the kinetics (SPEC §1, paper eqs. 4-6) keep their form in `ν_r` (Fossen 2011, *Handbook
//! of Marine Craft Hydrodynamics and Motion Control*, §8.3, and 2nd ed. 2021, §10.3: for an
//! irrotational current constant in {I}, with the rigid-body Coriolis matrix parametrised
//! independently of the linear velocity, the equations of motion hold in the relative velocity).
//! [`crate::dynamics::derivative`] implements exactly this with `Medium::{vc_x, vc_y}`.
//!
//! Slow variation (Fossen 2011 §8.3 models the current speed as a first-order Gauss-Markov
//! process): `V(t) = clamp(V̄ + δV(t), 0, CURRENT_SPEED_MAX_M_S)` and `β(t) = β̄ + δβ(t)`, where
//! `V̄ ~ U[speed_m_s]` and `β̄ ~ U[direction_rad]` are drawn per episode and `δV`, `δβ` are
//! zero-mean Gauss-Markov processes (stationary std `σ`, correlation time `τ`, exact
//! discretisation, stationary start; see [`super::GaussMarkov`]). The clamp acts on the output
//! only, so the internal `δV` stays an exact Gauss-Markov process (Fossen clamps the integrator
//! state instead); it biases the mean speed upwards only when `V̄` is within a few `σ` of 0.
//! The current is held over each control step and changes between steps. For a neutrally
//! buoyant vehicle in a spatially uniform current this is still exact: the Froude-Krylov force
//! of the accelerating water, `m V_c'`, cancels the rigid-body inertia of the current, so the
//! relative velocity stays continuous while the ground velocity follows the water.

use serde::{Deserialize, Serialize};

use super::check_pair;
use super::processes::{normals, normals_fast, GaussMarkov};
use super::{TIME_CONSTANT_MAX_S, TIME_CONSTANT_MIN_S};
use crate::error::{check_range, Result};
use crate::rng::EnvRng;

/// Largest current speed accepted and produced [m/s] (about 10 knots).
pub const CURRENT_SPEED_MAX_M_S: f64 = 5.0;

/// Largest magnitude of a current direction accepted \[rad\] (`2π`).
pub const DIRECTION_MAX_RAD: f64 = std::f64::consts::TAU;

/// Default correlation time of the slow current variations \[s\].
pub const DEFAULT_CURRENT_TAU_S: f64 = 60.0;

fn default_tau() -> f64 {
    DEFAULT_CURRENT_TAU_S
}

/// The ocean current of each episode (see the [module docs](self) for the model). Serialised
/// with a `kind` tag, e.g. `{"kind": "constant", "speed_m_s": 0.2, "direction_rad": 1.57}`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CurrentSpec {
    /// Still water.
    #[default]
    None,
    /// The same constant current every episode.
    Constant {
        /// Speed `V` [m/s], in `[0, CURRENT_SPEED_MAX_M_S]`.
        speed_m_s: f64,
        /// Direction `β` the water flows towards, in {I} \[rad\], in `[-2π, 2π]`.
        direction_rad: f64,
    },
    /// Mean speed and direction drawn per episode (uniformly, speed first), plus optional slow
    /// Gauss-Markov variations of both.
    Random {
        /// Range of the episode's mean speed `V̄` [m/s], within `[0, CURRENT_SPEED_MAX_M_S]`.
        speed_m_s: [f64; 2],
        /// Range of the episode's mean direction `β̄` \[rad\], within `[-2π, 2π]`.
        direction_rad: [f64; 2],
        /// Stationary std of the speed variation `δV` [m/s] (default 0: constant speed).
        #[serde(default)]
        speed_sigma_m_s: f64,
        /// Correlation time of `δV` \[s\] (default [`DEFAULT_CURRENT_TAU_S`]).
        #[serde(default = "default_tau")]
        speed_tau_s: f64,
        /// Stationary std of the direction variation `δβ` \[rad\] (default 0: constant direction).
        #[serde(default)]
        direction_sigma_rad: f64,
        /// Correlation time of `δβ` \[s\] (default [`DEFAULT_CURRENT_TAU_S`]).
        #[serde(default = "default_tau")]
        direction_tau_s: f64,
    },
}

impl CurrentSpec {
    /// Checks every field, naming it as `<prefix>.<field>` (e.g.
    /// `randomization.current.speed_m_s`).
    ///
    /// # Errors
    /// [`crate::AuvError::InvalidConfig`] naming the first invalid field: speeds outside
    /// `[0, CURRENT_SPEED_MAX_M_S]`, directions outside `[-2π, 2π]`, `lo > hi`, a negative or
    /// non-finite std (speed std at most `CURRENT_SPEED_MAX_M_S`, direction std at most `π`), or
    /// a correlation time outside `(0, 1e6]` s.
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        match *self {
            CurrentSpec::None => Ok(()),
            CurrentSpec::Constant { speed_m_s, direction_rad } => {
                check_range(&f("speed_m_s"), speed_m_s, 0.0, CURRENT_SPEED_MAX_M_S)?;
                check_range(&f("direction_rad"), direction_rad, -DIRECTION_MAX_RAD, DIRECTION_MAX_RAD)
            }
            CurrentSpec::Random {
                speed_m_s,
                direction_rad,
                speed_sigma_m_s,
                speed_tau_s,
                direction_sigma_rad,
                direction_tau_s,
            } => {
                check_pair(&f("speed_m_s"), speed_m_s, 0.0, CURRENT_SPEED_MAX_M_S)?;
                check_pair(&f("direction_rad"), direction_rad, -DIRECTION_MAX_RAD, DIRECTION_MAX_RAD)?;
                check_range(&f("speed_sigma_m_s"), speed_sigma_m_s, 0.0, CURRENT_SPEED_MAX_M_S)?;
                check_range(&f("speed_tau_s"), speed_tau_s, TIME_CONSTANT_MIN_S, TIME_CONSTANT_MAX_S)?;
                check_range(&f("direction_sigma_rad"), direction_sigma_rad, 0.0, std::f64::consts::PI)?;
                check_range(&f("direction_tau_s"), direction_tau_s, TIME_CONSTANT_MIN_S, TIME_CONSTANT_MAX_S)
            }
        }
    }

    /// True for `Random` with a non-zero speed or direction std: the current then changes
    /// within an episode and consumes one Box-Muller pair (2 words) of the process stream per
    /// step.
    pub fn is_time_varying(&self) -> bool {
        matches!(*self, CurrentSpec::Random { speed_sigma_m_s, direction_sigma_rad, .. }
            if speed_sigma_m_s > 0.0 || direction_sigma_rad > 0.0)
    }
}

/// Per-env state of the current (part of [`RandomizationState`](super::RandomizationState)).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub(crate) struct CurrentState {
    /// Episode mean speed `V̄` [m/s].
    pub(crate) mean_speed: f64,
    /// Episode mean direction `β̄` \[rad\].
    pub(crate) mean_dir: f64,
    /// `V̄ (cos β̄, sin β̄)` [m/s], the current when it does not vary within the episode.
    pub(crate) vc_mean: [f64; 2],
    /// Speed variation `δV` [m/s] held over the next step.
    pub(crate) d_speed: f64,
    /// Direction variation `δβ` \[rad\] held over the next step.
    pub(crate) d_dir: f64,
}

/// The per-config constants of the current process for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CurrentProcess {
    pub(crate) spec: CurrentSpec,
    pub(crate) gm_speed: GaussMarkov,
    pub(crate) gm_dir: GaussMarkov,
    pub(crate) sigma_speed: f64,
    pub(crate) sigma_dir: f64,
    pub(crate) time_varying: bool,
    /// Task version 2: transcendentals on `fastmath`.
    pub(crate) fast: bool,
}

impl CurrentProcess {
    /// The constants for `spec` at the period `dt_s`; with `portable` (task version 2) on
    /// `libm`, and the transcendentals of the episodes on `fastmath`.
    pub(crate) fn new(spec: CurrentSpec, dt_s: f64, portable: bool) -> Self {
        let none = GaussMarkov { a: 1.0, b: 0.0 };
        match spec {
            CurrentSpec::Random { speed_sigma_m_s, speed_tau_s, direction_sigma_rad, direction_tau_s, .. } => {
                CurrentProcess {
                    spec,
                    gm_speed: GaussMarkov::new_with(speed_tau_s, dt_s, portable),
                    gm_dir: GaussMarkov::new_with(direction_tau_s, dt_s, portable),
                    sigma_speed: speed_sigma_m_s,
                    sigma_dir: direction_sigma_rad,
                    time_varying: spec.is_time_varying(),
                    fast: portable,
                }
            }
            _ => CurrentProcess {
                spec,
                gm_speed: none,
                gm_dir: none,
                sigma_speed: 0.0,
                sigma_dir: 0.0,
                time_varying: false,
                fast: portable,
            },
        }
    }

    /// Episode settings from the episode stream: `Random` draws `V̄` then `β̄` (2 uniforms).
    pub(crate) fn begin_settings(&self, st: &mut CurrentState, rng: &mut EnvRng) {
        *st = CurrentState::default();
        match self.spec {
            CurrentSpec::None => {}
            CurrentSpec::Constant { speed_m_s, direction_rad } => {
                st.mean_speed = speed_m_s;
                st.mean_dir = direction_rad;
            }
            CurrentSpec::Random { speed_m_s, direction_rad, .. } => {
                st.mean_speed = rng.uniform(speed_m_s[0], speed_m_s[1]);
                st.mean_dir = rng.uniform(direction_rad[0], direction_rad[1]);
            }
        }
        let (s, c) = if self.fast { crate::fastmath::sin_cos(st.mean_dir) } else { st.mean_dir.sin_cos() };
        st.vc_mean = [st.mean_speed * c, st.mean_speed * s];
    }

    /// Stationary initial variations from the process stream (one Box-Muller pair, `δV` then
    /// `δβ`) when the current is time-varying.
    pub(crate) fn begin_process<R: crate::rng::Units>(&self, st: &mut CurrentState, rng: &mut R) {
        if self.time_varying {
            let [n_v, n_b] = if self.fast { normals_fast(rng) } else { normals(rng) };
            st.d_speed = self.sigma_speed * n_v;
            st.d_dir = self.sigma_dir * n_b;
        }
    }

    /// The current `[V_c,x, V_c,y]` in {I} [m/s] held over the next step, then the advance of
    /// the variations (one Box-Muller pair of the process stream when time-varying).
    #[inline]
    pub(crate) fn step<R: crate::rng::Units>(&self, st: &mut CurrentState, rng: &mut R) -> [f64; 2] {
        if !self.time_varying {
            return st.vc_mean;
        }
        let speed = (st.mean_speed + st.d_speed).clamp(0.0, CURRENT_SPEED_MAX_M_S);
        let (s, c) = (st.mean_dir + st.d_dir).sin_cos();
        let [n_v, n_b] = normals(rng);
        st.d_speed = self.gm_speed.step(st.d_speed, 0.0, self.sigma_speed, n_v);
        st.d_dir = self.gm_dir.step(st.d_dir, 0.0, self.sigma_dir, n_b);
        [speed * c, speed * s]
    }
}
