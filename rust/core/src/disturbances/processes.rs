//! The disturbance-acceleration processes of [`DisturbanceSpec`] and their exact
//! discretisations on the control grid.
//!
//! Every process is advanced once per control step of length `dt` and its value is held over
//! the step (the plant integrates with a constant [`crate::dynamics::Medium`] per step). The
//! number of random draws per step depends only on the spec's kind, never on drawn values:
//!
//! | kind | episode stream (per episode) | process stream (per episode) | process stream (per step) |
//! |---|---|---|---|
//! | none, constant | 0 | 0 | 0 |
//! | uniform_constant | 3 uniforms (u, v, r) | 0 | 0 |
//! | piecewise_constant | 0 | 3 uniforms (u, v, r) | 1 uniform (switch?) + 3 uniforms (candidates) |
//! | sinusoidal | 9 uniforms (u: A, f, φ; v: ...; r: ...) | 0 | 0 |
//! | gauss_markov | 0 | [`normals`]`::<3>` (stationary start) | [`normals`]`::<3>` |
//!
//! A uniform is one 64-bit word of the stream; [`normals`]`::<3>` is two Box-Muller pairs (4
//! words).

use serde::{Deserialize, Serialize};

use super::DisturbanceSpec;
use crate::rng::{EnvRng, Units};

/// Exact discretisation of a first-order Gauss-Markov (Ornstein-Uhlenbeck) process with
/// correlation time `τ` sampled every `dt`:
///
/// `x_{k+1} = m + (x_k - m) a + σ b n_k`, `a = e^{-dt/τ}`, `b = sqrt(1 - e^{-2dt/τ})`,
/// `n_k ~ N(0, 1)`,
///
/// which leaves `N(m, σ²)` invariant and gives the autocorrelation `a^|k| = e^{-|k| dt/τ}` at
/// lag `k` (Gillespie, Phys. Rev. E 54, 2084 (1996); no discretisation error).
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::GaussMarkov;
/// let gm = GaussMarkov::new(2.0, 0.1);
/// assert_relative_eq!(gm.a, (-0.05f64).exp(), epsilon = 1e-15);
/// assert_relative_eq!(gm.a * gm.a + gm.b * gm.b, 1.0, epsilon = 1e-15); // variance preserved
/// assert_relative_eq!(gm.step(1.0, 0.0, 0.3, 0.0), gm.a, epsilon = 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// One-step decay `a = e^{-dt/τ}` (dimensionless).
    pub a: f64,
    /// Innovation gain `b = sqrt(1 - e^{-2dt/τ})` (dimensionless; multiplies `σ n_k`).
    pub b: f64,
}

impl GaussMarkov {
    /// The discretisation for correlation time `tau_s > 0` \[s\] and step `dt_s > 0` \[s\].
    /// `b` is computed as `sqrt(-expm1(-2dt/τ))`, accurate when `dt << τ`.
    pub fn new(tau_s: f64, dt_s: f64) -> Self {
        let x = dt_s / tau_s;
        GaussMarkov { a: (-x).exp(), b: (-(-2.0 * x).exp_m1()).max(0.0).sqrt() }
    }

    /// [`GaussMarkov::new`] with the `exp` and `expm1` of the pure-Rust `libm` crate instead
    /// of the platform's (task version 2: the same bits on every platform).
    pub fn new_portable(tau_s: f64, dt_s: f64) -> Self {
        let x = dt_s / tau_s;
        GaussMarkov { a: libm::exp(-x), b: (-libm::expm1(-2.0 * x)).max(0.0).sqrt() }
    }

    /// [`GaussMarkov::new_portable`] when `portable`, else [`GaussMarkov::new`].
    pub fn new_with(tau_s: f64, dt_s: f64, portable: bool) -> Self {
        if portable {
            GaussMarkov::new_portable(tau_s, dt_s)
        } else {
            GaussMarkov::new(tau_s, dt_s)
        }
    }

    /// One step from `x` with mean `mean`, stationary std `sigma` and standard normal draw `n`
    /// (units of `x`).
    #[inline]
    pub fn step(&self, x: f64, mean: f64, sigma: f64, n: f64) -> f64 {
        mean + (x - mean) * self.a + sigma * self.b * n
    }
}

/// Per-step switching probability of a Poisson process of rate `1 / mean_dwell_s` on a grid of
/// step `dt_s`: `p = 1 - e^{-dt/T}` (the probability of at least one event in a step).
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::processes::switch_probability;
/// assert_relative_eq!(switch_probability(0.05, 2.0), 1.0 - (-0.025f64).exp(), epsilon = 1e-15);
/// ```
#[inline]
pub fn switch_probability(dt_s: f64, mean_dwell_s: f64) -> f64 {
    -(-dt_s / mean_dwell_s).exp_m1()
}

/// [`switch_probability`] with the `libm` crate's `expm1` (task version 2).
#[inline]
pub fn switch_probability_portable(dt_s: f64, mean_dwell_s: f64) -> f64 {
    -libm::expm1(-dt_s / mean_dwell_s)
}

/// Ratio of the step average of `sin(ω t + φ)` over `[t, t + dt]` to its value at the midpoint:
/// `sinc(ω dt / 2) = sin(ω dt/2) / (ω dt/2)` (1 at `ω = 0`; Taylor series below `1e-4`).
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::processes::step_average_gain;
/// assert_relative_eq!(step_average_gain(std::f64::consts::PI, 1.0), 2.0 / std::f64::consts::PI, epsilon = 1e-15);
/// assert_relative_eq!(step_average_gain(0.0, 0.1), 1.0, epsilon = 1e-15);
/// ```
#[inline]
pub fn step_average_gain(omega_rad_s: f64, dt_s: f64) -> f64 {
    let x = 0.5 * omega_rad_s * dt_s;
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// `N` independent standard normals from `ceil(N/2)` Box-Muller pairs: each pair takes two
/// uniform words `u1, u2` of `rng` and gives `ρ cos θ, ρ sin θ` with `ρ = sqrt(-2 ln(1 - u1))`,
/// `θ = 2π u2` (Box & Muller, Ann. Math. Stat. 29, 1958). The first of a pair equals
/// [`EnvRng::normal`] on the same words; an odd `N` discards the last sine. Always
/// `2 ceil(N/2)` words, whatever the values, and half the transcendental functions of `N`
/// calls to [`EnvRng::normal`].
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::processes::normals;
/// use auv_core::rng::EnvRng;
/// let z: [f64; 3] = normals(&mut EnvRng::new(4));
/// assert_relative_eq!(z[0], EnvRng::new(4).normal(), epsilon = 0.0);
/// ```
#[inline]
pub fn normals<const N: usize, R: Units + ?Sized>(rng: &mut R) -> [f64; N] {
    let mut out = [0.0; N];
    for pair in out.chunks_mut(2) {
        let u1 = 1.0 - rng.unit(); // (0, 1]
        let u2 = rng.unit();
        let rho = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        if let Some(a) = pair.first_mut() {
            *a = rho * c;
        }
        if let Some(b) = pair.get_mut(1) {
            *b = rho * s;
        }
    }
    out
}

/// Standard normal by [`crate::fastmath::box_muller`] (the first of the pair, two words):
/// the same words as [`EnvRng::normal`], on `fastmath` instead of `std` (task version 2).
/// Here rather than on [`EnvRng`], so that `rng` stays a leaf of the crate's layers.
#[inline]
pub fn normal_fast(rng: &mut EnvRng) -> f64 {
    let (u1, u2) = rng.unit_pair();
    crate::fastmath::box_muller(u1, u2).0
}

/// [`normals`] on `fastmath` ([`crate::fastmath::box_muller`] instead of `std` `ln` and
/// `sin_cos`): the same words in the same order, values within a few ulp of [`normals`], and the
/// same bits on every machine and instruction set (task version 2). From a source whose
/// [`Units::single_words`] hands out words (a [`crate::rng::BlockUnits::single`] block, task
/// version 5), each pair is [`crate::fastmath::box_muller32`] of two words instead.
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::processes::{normals, normals_fast};
/// use auv_core::rng::EnvRng;
/// let (a, b): ([f64; 3], [f64; 3]) = (normals_fast(&mut EnvRng::new(4)), normals(&mut EnvRng::new(4)));
/// for (x, y) in a.iter().zip(b) {
///     assert_relative_eq!(*x, y, max_relative = 1e-14);
/// }
/// ```
#[inline]
pub fn normals_fast<const N: usize, R: Units + ?Sized>(rng: &mut R) -> [f64; N] {
    let mut out = [0.0; N];
    for pair in out.chunks_mut(2) {
        // task version 5's blocks: the single-precision pair of two words
        let (a, b) = match rng.single_words() {
            Some((w1, w2)) => crate::fastmath::box_muller32(w1, w2),
            None => {
                let (u1, u2) = rng.unit_pair();
                crate::fastmath::box_muller(u1, u2)
            }
        };
        if let Some(x) = pair.first_mut() {
            *x = a;
        }
        if let Some(x) = pair.get_mut(1) {
            *x = b;
        }
    }
    out
}

/// [`step_average_gain`] on `fastmath` (task version 2).
#[inline]
pub fn step_average_gain_fast(omega_rad_s: f64, dt_s: f64) -> f64 {
    let x = 0.5 * omega_rad_s * dt_s;
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        crate::fastmath::sin_cos(x).0 / x
    }
}

/// Per-env state of the acceleration process (part of
/// [`RandomizationState`](super::RandomizationState)). Channels are ordered `u, v, r`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub(crate) struct AccelState {
    /// The value held over the next step (constant kinds, piecewise, Gauss-Markov state).
    pub(crate) value: [f64; 3],
    /// Episode mean level (context): constant value, range midpoint, offset or GM mean.
    pub(crate) mean: [f64; 3],
    /// Episode spread (context): sinusoid amplitude, GM σ, piecewise half-range.
    pub(crate) amp: [f64; 3],
    /// Sinusoid angular frequency `ω = 2π f` [rad/s].
    pub(crate) omega: [f64; 3],
    /// Sinusoid phase `φ` \[rad\].
    pub(crate) phase: [f64; 3],
    /// Sinusoid step-average gain `sinc(ω dt / 2)`.
    pub(crate) gain: [f64; 3],
}

/// The per-config constants of the acceleration process for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct AccelProcess {
    pub(crate) spec: DisturbanceSpec,
    pub(crate) dt_s: f64,
    /// Gauss-Markov discretisation (Gauss-Markov kind only).
    pub(crate) gm: GaussMarkov,
    /// Per-step switching probability (piecewise kind only).
    pub(crate) p_switch: f64,
    /// Task version 2: transcendentals on `fastmath` (see [`normals_fast`]).
    pub(crate) fast: bool,
}

fn mid(r: [f64; 2]) -> f64 {
    0.5 * (r[0] + r[1])
}

fn half(r: [f64; 2]) -> f64 {
    0.5 * (r[1] - r[0])
}

impl AccelProcess {
    /// The constants for `spec` at the period `dt_s`; with `portable` (task version 2) on
    /// `libm` and with the transcendentals of the episodes on `fastmath`.
    pub(crate) fn new(spec: DisturbanceSpec, dt_s: f64, portable: bool) -> Self {
        let (gm, p_switch) = match spec {
            DisturbanceSpec::GaussMarkov { tau_s, .. } => (GaussMarkov::new_with(tau_s, dt_s, portable), 0.0),
            DisturbanceSpec::PiecewiseConstant { mean_dwell_s, .. } => {
                let p = if portable {
                    switch_probability_portable(dt_s, mean_dwell_s)
                } else {
                    switch_probability(dt_s, mean_dwell_s)
                };
                (GaussMarkov { a: 1.0, b: 0.0 }, p)
            }
            _ => (GaussMarkov { a: 1.0, b: 0.0 }, 0.0),
        };
        AccelProcess { spec, dt_s, gm, p_switch, fast: portable }
    }

    /// Whether the process consumes the process stream.
    pub(crate) fn uses_process_stream(&self) -> bool {
        matches!(self.spec, DisturbanceSpec::PiecewiseConstant { .. } | DisturbanceSpec::GaussMarkov { .. })
    }

    /// Episode-level settings, from the episode stream (see the module table).
    pub(crate) fn begin_settings(&self, st: &mut AccelState, rng: &mut EnvRng) {
        *st = AccelState { gain: [1.0; 3], ..AccelState::default() };
        match self.spec {
            DisturbanceSpec::None => {}
            DisturbanceSpec::Constant { d_u, d_v, d_r } => {
                st.value = [d_u, d_v, d_r];
                st.mean = st.value;
            }
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => {
                st.value = [rng.uniform(d_u[0], d_u[1]), rng.uniform(d_v[0], d_v[1]), rng.uniform(d_r[0], d_r[1])];
                st.mean = st.value;
            }
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, .. } => {
                st.mean = [mid(d_u), mid(d_v), mid(d_r)];
                st.amp = [half(d_u), half(d_v), half(d_r)];
            }
            DisturbanceSpec::Sinusoidal { amp_u, amp_v, amp_r, freq_hz, mean_u, mean_v, mean_r } => {
                st.mean = [mean_u, mean_v, mean_r];
                let chans = st.amp.iter_mut().zip(st.omega.iter_mut()).zip(st.phase.iter_mut()).zip(st.gain.iter_mut());
                for ((((a, w), ph), g), range) in chans.zip([amp_u, amp_v, amp_r]) {
                    *a = rng.uniform(range[0], range[1]);
                    *w = std::f64::consts::TAU * rng.uniform(freq_hz[0], freq_hz[1]);
                    *ph = rng.uniform(0.0, std::f64::consts::TAU);
                    *g = if self.fast {
                        step_average_gain_fast(*w, self.dt_s)
                    } else {
                        step_average_gain(*w, self.dt_s)
                    };
                }
            }
            DisturbanceSpec::GaussMarkov { sigma_u, sigma_v, sigma_r, mean_u, mean_v, mean_r, .. } => {
                st.mean = [mean_u, mean_v, mean_r];
                st.amp = [sigma_u, sigma_v, sigma_r];
            }
        }
    }

    /// Initial process values, from the process stream (see the module table).
    pub(crate) fn begin_process<R: Units>(&self, st: &mut AccelState, rng: &mut R) {
        match self.spec {
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, .. } => {
                st.value = [rng.uniform(d_u[0], d_u[1]), rng.uniform(d_v[0], d_v[1]), rng.uniform(d_r[0], d_r[1])];
            }
            DisturbanceSpec::GaussMarkov { .. } => {
                let n: [f64; 3] = if self.fast { normals_fast(rng) } else { normals(rng) };
                for (((x, m), s), n) in st.value.iter_mut().zip(st.mean).zip(st.amp).zip(n) {
                    *x = m + s * n;
                }
            }
            _ => {}
        }
    }

    /// The accelerations `[d_u, d_v, d_r]` held over the step that starts at `t_s`, then the
    /// advance of the process to the next step.
    #[inline]
    pub(crate) fn step<R: Units>(&self, st: &mut AccelState, t_s: f64, rng: &mut R) -> [f64; 3] {
        match self.spec {
            DisturbanceSpec::None | DisturbanceSpec::Constant { .. } | DisturbanceSpec::UniformConstant { .. } => {
                st.value
            }
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, .. } => {
                let out = st.value;
                let switch = rng.unit() < self.p_switch;
                let cand = [rng.uniform(d_u[0], d_u[1]), rng.uniform(d_v[0], d_v[1]), rng.uniform(d_r[0], d_r[1])];
                if switch {
                    st.value = cand;
                }
                out
            }
            DisturbanceSpec::Sinusoidal { .. } => {
                let tm = t_s + 0.5 * self.dt_s;
                let mut out = [0.0; 3];
                let chans = st.mean.iter().zip(st.amp).zip(st.omega).zip(st.phase).zip(st.gain);
                for (o, ((((m, a), w), ph), g)) in out.iter_mut().zip(chans) {
                    *o = m + a * g * (w * tm + ph).sin();
                }
                out
            }
            DisturbanceSpec::GaussMarkov { .. } => {
                let out = st.value;
                let n: [f64; 3] = normals(rng);
                for (((x, m), s), n) in st.value.iter_mut().zip(st.mean).zip(st.amp).zip(n) {
                    *x = self.gm.step(*x, m, s, n);
                }
                out
            }
        }
    }

    /// Upper bounds of the context's `|d_*_mean|`, `d_*_amp`, `d_*_freq_hz` over all episodes.
    pub(crate) fn context_bounds(&self) -> [[f64; 3]; 3] {
        let m = |r: [f64; 2]| r[0].abs().max(r[1].abs());
        match self.spec {
            DisturbanceSpec::None => [[0.0; 3]; 3],
            DisturbanceSpec::Constant { d_u, d_v, d_r } => [[d_u.abs(), d_v.abs(), d_r.abs()], [0.0; 3], [0.0; 3]],
            DisturbanceSpec::UniformConstant { d_u, d_v, d_r } => [[m(d_u), m(d_v), m(d_r)], [0.0; 3], [0.0; 3]],
            DisturbanceSpec::PiecewiseConstant { d_u, d_v, d_r, mean_dwell_s } => [
                [mid(d_u).abs(), mid(d_v).abs(), mid(d_r).abs()],
                [half(d_u), half(d_v), half(d_r)],
                [1.0 / mean_dwell_s; 3],
            ],
            DisturbanceSpec::Sinusoidal { amp_u, amp_v, amp_r, freq_hz, mean_u, mean_v, mean_r } => {
                [[mean_u.abs(), mean_v.abs(), mean_r.abs()], [amp_u[1], amp_v[1], amp_r[1]], [freq_hz[1]; 3]]
            }
            DisturbanceSpec::GaussMarkov { sigma_u, sigma_v, sigma_r, tau_s, mean_u, mean_v, mean_r } => [
                [mean_u.abs(), mean_v.abs(), mean_r.abs()],
                [sigma_u, sigma_v, sigma_r],
                [1.0 / (std::f64::consts::TAU * tau_s); 3],
            ],
        }
    }

    /// Context frequencies `[f_u, f_v, f_r]` \[Hz\]: sinusoid frequency, Gauss-Markov corner
    /// frequency `1/(2π τ)`, piecewise switching rate `1/mean_dwell_s`; 0 otherwise.
    pub(crate) fn context_freq(&self, st: &AccelState) -> [f64; 3] {
        match self.spec {
            DisturbanceSpec::Sinusoidal { .. } => st.omega.map(|w| w / std::f64::consts::TAU),
            DisturbanceSpec::GaussMarkov { tau_s, .. } => [1.0 / (std::f64::consts::TAU * tau_s); 3],
            DisturbanceSpec::PiecewiseConstant { mean_dwell_s, .. } => [1.0 / mean_dwell_s; 3],
            _ => [0.0; 3],
        }
    }
}
