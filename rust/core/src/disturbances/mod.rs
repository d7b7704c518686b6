//! Disturbances acting on the vehicle and domain randomisation, as seeded per-env processes.
//!
//! # What is modelled
//!
//! - Disturbance accelerations `d_u, d_v, d_r` added to `u', v', r'` (SPEC §1), chosen by a
//!   [`DisturbanceSpec`]: none, constant (the paper's `d_u = 0.7, d_r = 0.45`), constants drawn
//!   per episode, piecewise-constant with Poisson switching, sinusoids with random amplitude,
//!   frequency and phase, or first-order Gauss-Markov processes ([`processes`]).
//! - An irrotational ocean current `V_c` in {I} that enters the kinematics through the relative
//!   velocity, constant or slowly varying ([`current`], Fossen 2011 §8.3 / Fossen 2021 §10.3).
//! - White measurement noise on the observed state ([`noise`]).
//! - Actuator first-order lag and an input delay of `k` control steps ([`actuator`]).
//! - Per-episode scaling of every model parameter ([`params`]); the controllers keep the
//!   nominal model.
//! - An optional CARL-style context vector of the episode's settings ([`randomization`]).
//!
//! One validated, serde-serialisable schema holds all of it: [`RandomizationConfig`]. A
//! [`Randomizer`] (config + control period + nominal parameters, validated once, with the
//! per-step constants precomputed) drives a per-env [`RandomizationState`].
//!
//! # Random streams
//!
//! Episode-level settings (parameter scales, constant and sinusoid settings, mean current) are
//! drawn from the env's episode stream (the `EnvRng` that also draws the trajectory and the
//! initial state), a fixed number of draws per episode. Within-episode randomness comes from two
//! streams held in the [`RandomizationState`] and seeded from the episode stream at the start of
//! each episode: the *process* stream (switching, Gauss-Markov innovations) and the *noise*
//! stream (observation noise). So the episode stream never advances per step (the next episode's
//! trajectory does not depend on how long this one lasted), and switching observation noise on or
//! off does not change the disturbance realisation. See [`Randomizer::begin_episode`] for the
//! exact draw order.
//!
//! # Integration into a stepping loop
//!
//! Per reset: `plant = rz.begin_episode(&mut st, &mut rng)`, at the place where the episode's
//! disturbance used to be drawn; the plant uses `plant.coeffs()` for this episode. Per control
//! step `k` (time `t = k dt`): `medium = rz.medium(&mut st, t)`, `tau = rz.actuate(&mut st,
//! tau_cmd)`, integrate over `dt` with `(tau, medium)`, then observe `rz.measure(&mut st, &s)`.

pub mod actuator;
pub mod current;
pub mod lanes;
pub mod noise;
pub mod params;
pub mod processes;
pub mod randomization;

pub use actuator::{ActuatorSpec, MAX_DELAY_STEPS};
pub use current::{CurrentSpec, CURRENT_SPEED_MAX_M_S};
pub use noise::NoiseSpec;
pub use params::{ParamRandomization, ScaleDist, PARAM_DIM, PARAM_NAMES};
pub use processes::GaussMarkov;
pub use randomization::{ContextSpec, RandomizationConfig, RandomizationState, Randomizer, CONTEXT_DIM, CONTEXT_NAMES};

use serde::{Deserialize, Serialize};

use crate::dynamics::Medium;
use crate::error::{check_range, AuvError, Result};
use crate::rng::EnvRng;

/// Largest disturbance acceleration magnitude accepted [m/s² or rad/s²].
pub const D_MAX: f64 = 100.0;

/// Largest frequency of a sinusoidal disturbance accepted by [`DisturbanceSpec::validate`]
/// \[Hz\]. [`Randomizer::new`] further requires `f < 1 / (2 dt)` (Nyquist).
pub const FREQ_MAX_HZ: f64 = 100.0;

/// Largest time constant (correlation time, mean dwell time) accepted \[s\].
pub const TIME_CONSTANT_MAX_S: f64 = 1e6;

/// Smallest time constant accepted \[s\]: its rate (`1 / (2 π τ)`, `1 / dwell`) is part of the
/// context vector and must stay finite (a smaller one is white noise at any control period).
pub const TIME_CONSTANT_MIN_S: f64 = 1e-6;

/// How the disturbance accelerations `d_u` [m/s²], `d_v` [m/s²], `d_r` [rad/s²] of an episode
/// are produced. They are added to `u', v', r'` (SPEC §1) and held constant over each control
/// step. Serialised with a `kind` tag, e.g. `{"kind": "constant", "d_u": 0.7, "d_v": 0.0,
/// "d_r": 0.45}`.
///
/// The first three kinds are constant within an episode; the last three are processes that a
/// [`Randomizer`] advances once per control step.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum DisturbanceSpec {
    /// Calm water.
    #[default]
    None,
    /// The same constant accelerations every episode.
    Constant {
        /// Surge disturbance acceleration `d_u` [m/s²].
        d_u: f64,
        /// Sway disturbance acceleration `d_v` [m/s²].
        d_v: f64,
        /// Yaw disturbance acceleration `d_r` [rad/s²].
        d_r: f64,
    },
    /// Constants drawn per episode, each uniformly from `[lo, hi]`, in the order d_u, d_v, d_r.
    UniformConstant {
        /// Range of `d_u` [m/s²].
        d_u: [f64; 2],
        /// Range of `d_v` [m/s²].
        d_v: [f64; 2],
        /// Range of `d_r` [rad/s²].
        d_r: [f64; 2],
    },
    /// Piecewise-constant accelerations with Poisson switching: at switching times of a Poisson
    /// process of rate `1 / mean_dwell_s` (common to the three channels) all three values are
    /// redrawn, each uniformly and independently from its `[lo, hi]`. The first values are drawn
    /// at the start of the episode.
    ///
    /// On the control grid this is exact in distribution: a switch takes effect at the start of
    /// step `k + 1` with probability `p = 1 - exp(-dt / mean_dwell_s)` per step (the Poisson
    /// process's switching times rounded up to the grid), so a value is held for a geometric
    /// number of steps, `P(dwell > n dt) = exp(-n dt / mean_dwell_s)`, with mean
    /// `dt / p = mean_dwell_s + dt/2 + O(dt²)`.
    PiecewiseConstant {
        /// Range of `d_u` [m/s²].
        d_u: [f64; 2],
        /// Range of `d_v` [m/s²].
        d_v: [f64; 2],
        /// Range of `d_r` [rad/s²].
        d_r: [f64; 2],
        /// Mean time between switches `1 / rate` \[s\], in (0, 1e6].
        mean_dwell_s: f64,
    },
    /// Sinusoids `d_c(t) = mean_c + A_c sin(2π f_c t + φ_c)` per channel `c ∈ {u, v, r}`, with
    /// `A_c ~ U[amp_c]`, `f_c ~ U[freq_hz]` and `φ_c ~ U[0, 2π)` drawn per episode (in the order
    /// u: A, f, φ; v: A, f, φ; r: A, f, φ).
    ///
    /// The value held over a step `[t, t + dt]` is the exact step average,
    /// `mean_c + A_c sinc(π f_c dt) sin(2π f_c (t + dt/2) + φ_c)` with `sinc(x) = sin(x)/x`, so
    /// the velocity change it causes over the step is the continuous-time one.
    Sinusoidal {
        /// Range of the surge amplitude `A_u` [m/s²], `0 <= lo <= hi`.
        amp_u: [f64; 2],
        /// Range of the sway amplitude `A_v` [m/s²].
        amp_v: [f64; 2],
        /// Range of the yaw amplitude `A_r` [rad/s²].
        amp_r: [f64; 2],
        /// Range of the frequency `f` \[Hz\] shared by the three channels (each draws its own).
        freq_hz: [f64; 2],
        /// Constant offset of `d_u` [m/s²] (default 0).
        #[serde(default)]
        mean_u: f64,
        /// Constant offset of `d_v` [m/s²] (default 0).
        #[serde(default)]
        mean_v: f64,
        /// Constant offset of `d_r` [rad/s²] (default 0).
        #[serde(default)]
        mean_r: f64,
    },
    /// Independent first-order Gauss-Markov (Ornstein-Uhlenbeck) processes per channel,
    /// `x' = -(x - m)/τ + w` with stationary standard deviation `σ` and correlation time `τ`:
    /// mean `m`, variance `σ²`, autocorrelation `exp(-|Δt|/τ)`. Sampled exactly on the control
    /// grid (no discretisation error): `x_{k+1} = m + (x_k - m) e^{-dt/τ} + σ sqrt(1 - e^{-2dt/τ})
    /// n_k` with `n_k ~ N(0, 1)`, and `x_0 ~ N(m, σ²)` (stationary from the start). `x_k` is held
    /// over step `k`. Exact discretisation: Gillespie, "Exact numerical simulation of the
    /// Ornstein-Uhlenbeck process and its integral", Phys. Rev. E 54, 2084 (1996); Fossen 2021,
    /// §10.3 uses the same process for slowly-varying current speeds.
    GaussMarkov {
        /// Stationary standard deviation of `d_u` [m/s²].
        sigma_u: f64,
        /// Stationary standard deviation of `d_v` [m/s²].
        sigma_v: f64,
        /// Stationary standard deviation of `d_r` [rad/s²].
        sigma_r: f64,
        /// Correlation time `τ` \[s\] shared by the three channels, in (0, 1e6].
        tau_s: f64,
        /// Mean of `d_u` [m/s²] (default 0).
        #[serde(default)]
        mean_u: f64,
        /// Mean of `d_v` [m/s²] (default 0).
        #[serde(default)]
        mean_v: f64,
        /// Mean of `d_r` [rad/s²] (default 0).
        #[serde(default)]
        mean_r: f64,
    },
}

/// Checks a `[lo, hi]` range: both ends finite and in `[min, max]`, and `lo <= hi`.
pub(crate) fn check_pair(field: &str, pair: [f64; 2], min: f64, max: f64) -> Result<()> {
    let [lo, hi] = pair;
    if !(lo.is_finite() && hi.is_finite() && lo >= min && hi <= max && lo <= hi) {
        return Err(AuvError::invalid(
            field,
            format!("[{lo}, {hi}]"),
            format!("must be a range [lo, hi] of finite values with {min} <= lo <= hi <= {max}"),
        ));
    }
    Ok(())
}

impl DisturbanceSpec {
    /// The paper's robustness case (SPEC §6 case 3): `d_u = 0.7, d_v = 0, d_r = 0.45`.
    pub const PAPER: DisturbanceSpec = DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 };

    /// Checks every field, naming it as `disturbance.<field>` (see [`DisturbanceSpec::validate_at`]).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] when a value is non-finite, above [`D_MAX`] in magnitude, or a
    /// range has `lo > hi` (details in [`DisturbanceSpec::validate_at`]).
    pub fn validate(&self) -> Result<()> {
        self.validate_at("disturbance")
    }

    /// Checks every field, naming it as `<prefix>.<field>` (e.g. `randomization.accel.tau_s`).
    ///
    /// Rules: accelerations, offsets and range ends finite with magnitude `<= D_MAX`; ranges
    /// `lo <= hi`; amplitudes and standard deviations `>= 0`; `freq_hz` in `[0, FREQ_MAX_HZ]`;
    /// `mean_dwell_s`, `tau_s` in `[TIME_CONSTANT_MIN_S, TIME_CONSTANT_MAX_S]`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field, its value and the rule.
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        match *self {
            DisturbanceSpec::None => Ok(()),
            DisturbanceSpec::Constant { d_u, d_v, d_r } => {
                check_range(&f("d_u"), d_u, -D_MAX, D_MAX)?;
                check_range(&f("d_v"), d_v, -D_MAX, D_MAX)?;
                check_range(&f("d_r"), d_r, -D_MAX, D_MAX)
            }
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => {
                check_pair(&f("d_u"), d_u, -D_MAX, D_MAX)?;
                check_pair(&f("d_v"), d_v, -D_MAX, D_MAX)?;
                check_pair(&f("d_r"), d_r, -D_MAX, D_MAX)
            }
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, mean_dwell_s } => {
                check_pair(&f("d_u"), d_u, -D_MAX, D_MAX)?;
                check_pair(&f("d_v"), d_v, -D_MAX, D_MAX)?;
                check_pair(&f("d_r"), d_r, -D_MAX, D_MAX)?;
                check_range(&f("mean_dwell_s"), mean_dwell_s, TIME_CONSTANT_MIN_S, TIME_CONSTANT_MAX_S)
            }
            DisturbanceSpec::Sinusoidal { amp_u, amp_v, amp_r, freq_hz, mean_u, mean_v, mean_r } => {
                check_pair(&f("amp_u"), amp_u, 0.0, D_MAX)?;
                check_pair(&f("amp_v"), amp_v, 0.0, D_MAX)?;
                check_pair(&f("amp_r"), amp_r, 0.0, D_MAX)?;
                check_pair(&f("freq_hz"), freq_hz, 0.0, FREQ_MAX_HZ)?;
                check_range(&f("mean_u"), mean_u, -D_MAX, D_MAX)?;
                check_range(&f("mean_v"), mean_v, -D_MAX, D_MAX)?;
                check_range(&f("mean_r"), mean_r, -D_MAX, D_MAX)
            }
            DisturbanceSpec::GaussMarkov { sigma_u, sigma_v, sigma_r, tau_s, mean_u, mean_v, mean_r } => {
                check_range(&f("sigma_u"), sigma_u, 0.0, D_MAX)?;
                check_range(&f("sigma_v"), sigma_v, 0.0, D_MAX)?;
                check_range(&f("sigma_r"), sigma_r, 0.0, D_MAX)?;
                check_range(&f("tau_s"), tau_s, TIME_CONSTANT_MIN_S, TIME_CONSTANT_MAX_S)?;
                check_range(&f("mean_u"), mean_u, -D_MAX, D_MAX)?;
                check_range(&f("mean_v"), mean_v, -D_MAX, D_MAX)?;
                check_range(&f("mean_r"), mean_r, -D_MAX, D_MAX)
            }
        }
    }

    /// True for the kinds whose value changes within an episode (piecewise-constant,
    /// sinusoidal, Gauss-Markov): those need a [`Randomizer`] to advance them every step.
    pub fn is_time_varying(&self) -> bool {
        matches!(
            self,
            DisturbanceSpec::PiecewiseConstant { .. }
                | DisturbanceSpec::Sinusoidal { .. }
                | DisturbanceSpec::GaussMarkov { .. }
        )
    }

    /// The medium of a new episode for the constant kinds: `None` and `Constant` consume no
    /// random draws, `UniformConstant` three (d_u, d_v, d_r). For the time-varying kinds
    /// (see [`DisturbanceSpec::is_time_varying`]) this is only their constant part (the offsets
    /// `mean_*` of sinusoids and Gauss-Markov processes, the range midpoints of piecewise-constant
    /// values), with no draws: a stepping loop must use [`Randomizer::medium`] for those.
    pub fn sample(&self, rng: &mut EnvRng) -> Medium {
        let [d_u, d_v, d_r] = match *self {
            DisturbanceSpec::None => [0.0; 3],
            DisturbanceSpec::Constant { d_u, d_v, d_r } => [d_u, d_v, d_r],
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => {
                [rng.uniform(d_u[0], d_u[1]), rng.uniform(d_v[0], d_v[1]), rng.uniform(d_r[0], d_r[1])]
            }
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, .. } => {
                [0.5 * (d_u[0] + d_u[1]), 0.5 * (d_v[0] + d_v[1]), 0.5 * (d_r[0] + d_r[1])]
            }
            DisturbanceSpec::Sinusoidal { mean_u, mean_v, mean_r, .. }
            | DisturbanceSpec::GaussMarkov { mean_u, mean_v, mean_r, .. } => [mean_u, mean_v, mean_r],
        };
        Medium { d_u, d_v, d_r, ..Medium::default() }
    }

    /// The largest `|d_u|, |d_v|, |d_r|` this spec can produce: range ends for the constant and
    /// piecewise kinds, `|mean| + max amplitude` for sinusoids, and for a Gauss-Markov channel
    /// `|mean|` when `σ = 0` and `f64::INFINITY` otherwise (a Gaussian is unbounded).
    pub fn max_abs(&self) -> [f64; 3] {
        let m = |r: [f64; 2]| r[0].abs().max(r[1].abs());
        match *self {
            DisturbanceSpec::None => [0.0; 3],
            DisturbanceSpec::Constant { d_u, d_v, d_r } => [d_u.abs(), d_v.abs(), d_r.abs()],
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r }
            | DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, .. } => [m(d_u), m(d_v), m(d_r)],
            DisturbanceSpec::Sinusoidal { amp_u, amp_v, amp_r, mean_u, mean_v, mean_r, .. } => {
                [mean_u.abs() + amp_u[1], mean_v.abs() + amp_v[1], mean_r.abs() + amp_r[1]]
            }
            DisturbanceSpec::GaussMarkov { sigma_u, sigma_v, sigma_r, mean_u, mean_v, mean_r, .. } => {
                let g = |mean: f64, s: f64| if s > 0.0 { f64::INFINITY } else { mean.abs() };
                [g(mean_u, sigma_u), g(mean_v, sigma_v), g(mean_r, sigma_r)]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniform_constants_stay_in_range_and_are_seeded() {
        let spec = DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.7], d_v: [0.0, 0.0], d_r: [0.1, 0.45] };
        spec.validate().unwrap();
        let mut a = EnvRng::new(3);
        let mut b = EnvRng::new(3);
        for _ in 0..1000 {
            let m = spec.sample(&mut a);
            assert_eq!(m, spec.sample(&mut b));
            assert!((-0.5..0.7).contains(&m.d_u) && m.d_v == 0.0 && (0.1..0.45).contains(&m.d_r));
        }
    }

    #[test]
    fn invalid_ranges_are_rejected_with_the_field() {
        let bad = DisturbanceSpec::UniformConstant { d_u: [1.0, 0.0], d_v: [0.0, 0.0], d_r: [0.0, 0.0] };
        assert!(matches!(bad.validate(), Err(AuvError::InvalidConfig { field, .. }) if field == "disturbance.d_u"));
        let bad = DisturbanceSpec::Constant { d_u: f64::NAN, d_v: 0.0, d_r: 0.0 };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn time_varying_kinds_sample_their_constant_part_without_draws() {
        let mut a = EnvRng::new(1);
        let b = a.clone();
        let gm = DisturbanceSpec::GaussMarkov {
            sigma_u: 0.1,
            sigma_v: 0.0,
            sigma_r: 0.2,
            tau_s: 2.0,
            mean_u: 0.3,
            mean_v: 0.0,
            mean_r: -0.1,
        };
        assert!(gm.is_time_varying() && !DisturbanceSpec::PAPER.is_time_varying());
        let m = gm.sample(&mut a);
        assert_eq!((m.d_u, m.d_v, m.d_r), (0.3, 0.0, -0.1));
        assert_eq!(a, b);
        assert_eq!(gm.max_abs(), [f64::INFINITY, 0.0, f64::INFINITY]);
    }
}
