//! The task's configuration: the schema that crosses into the kernel ([`TaskConfig`] and the
//! small specs it is made of), its validation ([`TaskConfig::validate`]: the only range check
//! of a configuration), and the values derived from it (observation and reward bounds, the
//! episode length). The trajectory, disturbance and randomisation specs it holds live beside
//! the code that runs them and are re-exported here, so that the whole schema is reachable
//! from this module.

pub mod schema;

use serde::{Deserialize, Serialize};

pub use crate::disturbances::{ContextSpec, DisturbanceSpec, RandomizationConfig};
pub use crate::dynamics::{ActuatorLimits, ModelParams};
pub use crate::trajectories::{RandomSmoothSpec, Trajectory, TrajectorySpec};

use super::{EXT_DIM, INT_CLAMP_M_S, INT_DIM, OBS_DIM};
use crate::disturbances::CONTEXT_DIM;
use crate::dynamics::State;
use crate::error::{check_range, check_range_open_lo, AuvError, Result};
use crate::rng::EnvRng;
use crate::trajectories::{Circle, RefPoint};

/// Which observation the task produces. JSON: `"base"` (the default; the 17 components of
/// [`OBS_NAMES`](super::OBS_NAMES), the `-v0` ids), `"extended"` (those, then the 10 of
/// [`EXT_NAMES`](super::EXT_NAMES); the `-v1` and `-v2` ids) or `"integral"` (those, then the 4
/// of [`INT_NAMES`](super::INT_NAMES); the `-v3` ids).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationSpec {
    /// [`OBS_NAMES`](super::OBS_NAMES).
    #[default]
    Base,
    /// [`OBS_NAMES`](super::OBS_NAMES) then [`EXT_NAMES`](super::EXT_NAMES): the reference in the body frame, so that a policy
    /// need not learn the rotation by `psi` itself.
    Extended,
    /// [`ObservationSpec::Extended`] then [`INT_NAMES`](super::INT_NAMES): the integral of the
    /// body-frame error and the previous error, so that a memoryless policy can remove a
    /// steady offset.
    Integral,
}

impl ObservationSpec {
    /// The extended components are present ([`ObservationSpec::Extended`] and
    /// [`ObservationSpec::Integral`]).
    pub fn has_ext(self) -> bool {
        matches!(self, ObservationSpec::Extended | ObservationSpec::Integral)
    }
}

/// How the results that depend on transcendental functions at reset and in the reference are
/// computed. JSON: `"legacy"` (the default; task versions 0 and 1, the `-v0` and `-v1` ids,
/// whose results stay as they were) or `"portable"` (task version 2, the `-v2` ids).
///
/// - `Legacy`: a random smooth reference is evaluated env by env with its base direction's
///   sine and cosine from the platform's `std` ([`crate::trajectories::RandomSmooth::eval`]),
///   drawn with `std` `ln`/`exp`; the random start's disc and course use `std` `sin`, `cos`
///   and `atan2`; the randomisation is drawn env by env on `std`. Bit-identical only where
///   the platform's `libm` gives the same bits.
/// - `Portable`: every such value comes from [`crate::fastmath`] (and `atan2` from the `libm`
///   crate, a pure-Rust port of musl): the random smooth reference from a struct-of-arrays
///   bank evaluated in vectorised chunks ([`crate::trajectories::RandomBank`]), its draw
///   with `fastmath` `ln`/`exp`/`sin_cos` ([`crate::trajectories::RandomSmoothSpec::sample_portable`]),
///   the random start with [`InitSpec::sample_at_portable`]. The same bits on every platform,
///   batch size, thread count and SIMD level. The randomisation's processes gate their
///   vectorised pre-pass on this setting too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Numerics {
    /// Task versions 0 and 1.
    #[default]
    Legacy,
    /// Task version 2: platform-independent, vectorised.
    Portable,
}

/// Where the randomisation's within-episode variates come from ([`crate::rng`]). JSON:
/// `"per_env"` (the default) or `"counter"`; a configuration with the default writes no
/// `streams` key, so its JSON is what it was before the field existed.
/// - `PerEnv`: two buffered ChaCha8 streams per env (process and noise), seeded at each episode
///   start and read word by word (task versions 0 to 3).
/// - `Counter`: the ChaCha8 block function keyed per episode and evaluated at the episode's
///   step counter, the blocks of a chunk's lanes computed together, with 32-bit uniforms
///   ([`crate::disturbances::Randomizer::with_counter_streams`]; task version 4). Needs
///   `numerics = "portable"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Streams {
    /// Task versions 0 to 3.
    #[default]
    PerEnv,
    /// Task version 4: counter-based, across lanes.
    Counter,
}

impl Streams {
    /// True for the default ([`Streams::PerEnv`]).
    pub fn is_per_env(&self) -> bool {
        *self == Streams::PerEnv
    }
}

/// The arithmetic of the randomisation's within-episode normals. JSON: `"double"` (the
/// default) or `"single"`; a configuration with the default writes no `normals` key, so its
/// JSON is what it was before the field existed.
/// - `Double`: Box-Muller in double precision on `fastmath`'s `ln` and `sin_cos`
///   ([`crate::fastmath::box_muller`]; task versions 2 to 4).
/// - `Single`: Box-Muller in single precision from the two 32-bit words of each pair's slots
///   ([`crate::fastmath::box_muller32`]; task version 5): the same slots and distribution to
///   `f32` precision (within `2e-7 (1 + |z|)` of the exact pair), at a fraction of the cost. Needs `streams = "counter"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Normals {
    /// Task versions 0 to 4.
    #[default]
    Double,
    /// Task version 5: single precision, from the counter-based blocks' words.
    Single,
}

impl Normals {
    /// True for the default ([`Normals::Double`]).
    pub fn is_double(&self) -> bool {
        *self == Normals::Double
    }
}

/// What the heading term of the reward compares with the reference course. JSON: `"course"`
/// (the default, `-v0`) or `"body"` (`-v1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadingTerm {
    /// The course of the ground velocity `atan2(y', x')`.
    #[default]
    Course,
    /// The hull's heading `psi` (a spinning vehicle pays for it; see baselines/README.md).
    Body,
}

/// Weights and scale of the per-step reward (see [`crate::task::reward`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardWeights {
    /// Weight of the tracking term `exp(-|e| / track_scale_m)`.
    pub w_track: f64,
    /// Weight of the course term `(1 + cos Δχ) / 2`.
    pub w_heading: f64,
    /// Weight of the effort penalty `(a_u² + a_r²) / 2`.
    pub w_effort: f64,
    /// Weight of the smoothness penalty `|a - a_prev|² / 8`.
    pub w_smooth: f64,
    /// Length scale of the tracking term \[m\].
    pub track_scale_m: f64,
    /// What the heading term compares with the reference course.
    #[serde(default)]
    pub heading: HeadingTerm,
    /// Weight of the fine tracking term `exp(-|e| / fine_scale_m)` (0, the default before
    /// task version 3: no such term, and the reward is the same bits as without the field).
    #[serde(default)]
    pub w_fine: f64,
    /// Length scale of the fine tracking term \[m\].
    #[serde(default = "default_fine_scale_m")]
    pub fine_scale_m: f64,
}

fn default_fine_scale_m() -> f64 {
    0.05
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            w_track: 1.0,
            w_heading: 0.2,
            w_effort: 0.05,
            w_smooth: 0.1,
            track_scale_m: 1.0,
            heading: HeadingTerm::Course,
            w_fine: 0.0,
            fine_scale_m: default_fine_scale_m(),
        }
    }
}

impl RewardWeights {
    /// The per-step reward lies in `[lo, hi]` = `[-(w_effort + w_smooth), w_track + w_heading
    /// + w_fine]`.
    pub fn bounds(&self) -> (f64, f64) {
        let hi = self.w_track + self.w_heading;
        (-(self.w_effort + self.w_smooth), if self.w_fine > 0.0 { hi + self.w_fine } else { hi })
    }

    /// # Errors
    /// [`AuvError::InvalidConfig`] unless every weight is in [0, 100] and the scale in (0, 100] m.
    pub fn validate(&self) -> Result<()> {
        check_range("reward.w_track", self.w_track, 0.0, 100.0)?;
        check_range("reward.w_heading", self.w_heading, 0.0, 100.0)?;
        check_range("reward.w_effort", self.w_effort, 0.0, 100.0)?;
        check_range("reward.w_smooth", self.w_smooth, 0.0, 100.0)?;
        check_range_open_lo("reward.track_scale_m", self.track_scale_m, 0.0, 100.0)?;
        check_range("reward.w_fine", self.w_fine, 0.0, 100.0)?;
        check_range_open_lo("reward.fine_scale_m", self.fine_scale_m, 0.0, 100.0)
    }
}

/// The initial-state distribution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitSpec {
    /// Random start relative to the reference at t = 0: position uniform in a disc of radius
    /// `pos_offset_max_m` around `p_d(0)`; heading = reference course `atan2(y_d'(0), x_d'(0))`
    /// plus a uniform offset in `±heading_offset_max_rad`; surge uniform in
    /// `[u_min_m_s, u_max_m_s]`; `v = r = 0`. Draw order: disc radius, disc angle, heading, surge.
    Random {
        /// Radius of the start disc \[m\].
        pos_offset_max_m: f64,
        /// Half-width of the heading offset \[rad\].
        heading_offset_max_rad: f64,
        /// Lowest initial surge [m/s].
        u_min_m_s: f64,
        /// Highest initial surge [m/s].
        u_max_m_s: f64,
    },
    /// A fixed absolute initial state (the paper starts at rest at the origin).
    Fixed {
        /// x \[m\].
        x_m: f64,
        /// y \[m\].
        y_m: f64,
        /// Heading \[rad\].
        psi_rad: f64,
        /// Surge [m/s].
        u_m_s: f64,
        /// Sway [m/s].
        v_m_s: f64,
        /// Yaw rate [rad/s].
        r_rad_s: f64,
    },
}

impl InitSpec {
    /// The paper's start: at rest at the origin, heading 0 (SPEC §6).
    pub const PAPER: InitSpec =
        InitSpec::Fixed { x_m: 0.0, y_m: 0.0, psi_rad: 0.0, u_m_s: 0.0, v_m_s: 0.0, r_rad_s: 0.0 };

    /// The default random start.
    pub const DEFAULT: InitSpec = InitSpec::Random {
        pos_offset_max_m: 1.0,
        heading_offset_max_rad: std::f64::consts::FRAC_PI_4,
        u_min_m_s: 0.0,
        u_max_m_s: 0.5,
    };

    /// # Errors
    /// [`AuvError::InvalidConfig`] for non-finite values, negative ranges or `u_min > u_max`.
    pub fn validate(&self) -> Result<()> {
        match *self {
            InitSpec::Random { pos_offset_max_m, heading_offset_max_rad, u_min_m_s, u_max_m_s } => {
                check_range("init.pos_offset_max_m", pos_offset_max_m, 0.0, 1e3)?;
                check_range("init.heading_offset_max_rad", heading_offset_max_rad, 0.0, std::f64::consts::PI)?;
                check_range("init.u_min_m_s", u_min_m_s, -5.0, 5.0)?;
                check_range("init.u_max_m_s", u_max_m_s, -5.0, 5.0)?;
                if u_min_m_s > u_max_m_s {
                    return Err(AuvError::invalid(
                        "init.u_min_m_s",
                        u_min_m_s,
                        format!("must be <= init.u_max_m_s = {u_max_m_s}"),
                    ));
                }
                Ok(())
            }
            InitSpec::Fixed { x_m, y_m, psi_rad, u_m_s, v_m_s, r_rad_s } => {
                check_range("init.x_m", x_m, -1e6, 1e6)?;
                check_range("init.y_m", y_m, -1e6, 1e6)?;
                check_range("init.psi_rad", psi_rad, -100.0, 100.0)?;
                check_range("init.u_m_s", u_m_s, -5.0, 5.0)?;
                check_range("init.v_m_s", v_m_s, -5.0, 5.0)?;
                check_range("init.r_rad_s", r_rad_s, -5.0, 5.0)
            }
        }
    }

    /// Draws an initial state for reference `traj`. `Fixed` consumes no random draws.
    pub fn sample(&self, traj: &Trajectory, rng: &mut EnvRng) -> State {
        self.sample_at(&traj.eval(0.0), rng)
    }

    /// [`InitSpec::sample`] with the reference point at `t = 0`, `r0`, given (the batch
    /// evaluates it once per reset, or once per batch for a fixed trajectory).
    pub fn sample_at(&self, r0: &RefPoint, rng: &mut EnvRng) -> State {
        match *self {
            InitSpec::Random { pos_offset_max_m, heading_offset_max_rad, u_min_m_s, u_max_m_s } => {
                let (dx, dy) = rng.in_disc(pos_offset_max_m);
                let course = r0.v[1].atan2(r0.v[0]);
                let psi = course + rng.uniform(-heading_offset_max_rad, heading_offset_max_rad);
                let u = rng.uniform(u_min_m_s, u_max_m_s);
                State { x: r0.p[0] + dx, y: r0.p[1] + dy, psi, u, v: 0.0, r: 0.0 }
            }
            InitSpec::Fixed { x_m, y_m, psi_rad, u_m_s, v_m_s, r_rad_s } => {
                State { x: x_m, y: y_m, psi: psi_rad, u: u_m_s, v: v_m_s, r: r_rad_s }
            }
        }
    }

    /// [`InitSpec::sample_at`] with the portable numerics ([`Numerics::Portable`]): the same
    /// draws, the disc's sine and cosine from [`crate::fastmath::sin_cos`]
    /// (`in_disc_portable`) and the reference course from `libm::atan2`, so the
    /// start is the same bits on every platform.
    pub fn sample_at_portable(&self, r0: &RefPoint, rng: &mut EnvRng) -> State {
        match *self {
            InitSpec::Random { pos_offset_max_m, heading_offset_max_rad, u_min_m_s, u_max_m_s } => {
                let (dx, dy) = in_disc_portable(rng, pos_offset_max_m);
                let course = libm::atan2(r0.v[1], r0.v[0]);
                let psi = course + rng.uniform(-heading_offset_max_rad, heading_offset_max_rad);
                let u = rng.uniform(u_min_m_s, u_max_m_s);
                State { x: r0.p[0] + dx, y: r0.p[1] + dy, psi, u, v: 0.0, r: 0.0 }
            }
            InitSpec::Fixed { .. } => self.sample_at(r0, rng),
        }
    }

    /// [`InitSpec::sample_at`] or [`InitSpec::sample_at_portable`], as `numerics` says.
    #[inline]
    pub fn sample_with(&self, numerics: Numerics, r0: &RefPoint, rng: &mut EnvRng) -> State {
        match numerics {
            Numerics::Legacy => self.sample_at(r0, rng),
            Numerics::Portable => self.sample_at_portable(r0, rng),
        }
    }
}

/// [`EnvRng::in_disc`] with the angle's cosine and sine from [`crate::fastmath::sin_cos`]
/// (the same draws; the same bits on every platform). Here rather than in [`crate::rng`],
/// which stays a leaf of the crate's layers.
#[inline]
fn in_disc_portable(rng: &mut EnvRng, radius: f64) -> (f64, f64) {
    let rho = radius * rng.unit().sqrt();
    let th = std::f64::consts::TAU * rng.unit();
    let (s, c) = crate::fastmath::sin_cos(th);
    (rho * c, rho * s)
}

/// The operating envelope of the body velocities. Leaving it ends the episode as a blow-up
/// (`diverged`); it is also the observation bound of `u, v, r`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Envelope {
    /// Largest `|u|` [m/s].
    pub u_max_m_s: f64,
    /// Largest `|v|` [m/s].
    pub v_max_m_s: f64,
    /// Largest `|r|` [rad/s].
    pub r_max_rad_s: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope { u_max_m_s: 10.0, v_max_m_s: 10.0, r_max_rad_s: 10.0 }
    }
}

impl Envelope {
    /// True when `s` is finite and inside the envelope.
    #[inline(always)]
    pub fn contains(&self, s: &State) -> bool {
        s.is_finite() && s.u.abs() <= self.u_max_m_s && s.v.abs() <= self.v_max_m_s && s.r.abs() <= self.r_max_rad_s
    }
}

/// Everything that defines a tracking task. `TaskConfig::default()` is `auv_gym/Tracking-v0`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskConfig {
    /// The reference of each episode.
    pub trajectory: TrajectorySpec,
    /// The disturbance of each episode.
    pub disturbance: DisturbanceSpec,
    /// The simulated plant's parameters.
    pub params: ModelParams,
    /// Actuator limits; the normalised action `a ∈ [-1, 1]²` maps to `(a_u τu_max, a_r τr_max)`.
    pub limits: ActuatorLimits,
    /// Control period \[s\]: the action is held for `dt_s` (zero-order hold).
    pub dt_s: f64,
    /// RK4 sub-steps per control period.
    pub substeps: u32,
    /// Episode length \[s\]; the episode is truncated after `round(horizon_s / dt_s)` steps.
    pub horizon_s: f64,
    /// Termination distance: the episode ends when `|p - p_d| > lost_track_m`.
    pub lost_track_m: f64,
    /// Operating envelope of the body velocities.
    pub envelope: Envelope,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Initial-state distribution.
    pub init: InitSpec,
    /// Domain randomisation: disturbance processes, ocean current, observation noise,
    /// actuator dynamics, plant-parameter scaling and the context (all off by default). Its
    /// medium adds to that of `disturbance`; the controllers keep `params` (the nominal model).
    #[serde(default)]
    pub randomization: RandomizationConfig,
    /// Which observation the task produces.
    #[serde(default)]
    pub observation: ObservationSpec,
    /// The numerics of the reference, the random start and the randomisation ([`Numerics`];
    /// `"portable"` from task version 2).
    #[serde(default)]
    pub numerics: Numerics,
    /// Where the randomisation's within-episode variates come from ([`Streams`]; `"counter"`
    /// from task version 4).
    #[serde(default, skip_serializing_if = "Streams::is_per_env")]
    pub streams: Streams,
    /// The arithmetic of the randomisation's within-episode normals ([`Normals`];
    /// `"single"` from task version 5).
    #[serde(default, skip_serializing_if = "Normals::is_double")]
    pub normals: Normals,
}

impl Default for TaskConfig {
    fn default() -> Self {
        TaskConfig {
            trajectory: TrajectorySpec::Fixed {
                trajectory: Trajectory::Circle(Circle {
                    cx_m: 0.0,
                    cy_m: 0.0,
                    radius_m: 5.0,
                    omega_rad_s: 0.15,
                    phase_rad: 0.0,
                }),
            },
            disturbance: DisturbanceSpec::None,
            params: ModelParams::PAPER,
            limits: ActuatorLimits::DEFAULT,
            dt_s: 0.05,
            substeps: 1,
            horizon_s: 30.0,
            lost_track_m: 5.0,
            envelope: Envelope::default(),
            reward: RewardWeights::default(),
            init: InitSpec::DEFAULT,
            randomization: RandomizationConfig::default(),
            observation: ObservationSpec::Base,
            numerics: Numerics::Legacy,
            streams: Streams::PerEnv,
            normals: Normals::Double,
        }
    }
}

impl TaskConfig {
    /// Parses a JSON document (the Python layer's serialised configuration).
    ///
    /// # Errors
    /// [`AuvError::Parse`] on malformed JSON, unknown fields or wrong types.
    pub fn from_json(s: &str) -> Result<Self> {
        serde_json::from_str(s).map_err(|e| AuvError::Parse(e.to_string()))
    }

    /// The configuration as JSON.
    pub fn to_json(&self) -> String {
        // Serialising plain structs of numbers cannot fail.
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        self.trajectory.validate()?;
        self.disturbance.validate()?;
        let process = match self.disturbance {
            DisturbanceSpec::PiecewiseConstant { .. } => Some("piecewise_constant"),
            DisturbanceSpec::Sinusoidal { .. } => Some("sinusoidal"),
            DisturbanceSpec::GaussMarkov { .. } => Some("gauss_markov"),
            _ => None,
        };
        if let Some(kind) = process {
            return Err(AuvError::invalid(
                "disturbance.kind",
                kind,
                "must be none, constant or uniform_constant (constant over an episode); the time-varying \
                 kinds go in randomization.accel",
            ));
        }
        self.params.validate()?;
        self.limits.validate()?;
        check_range_open_lo("dt_s", self.dt_s, 0.0, 1.0)?;
        if !(1..=1000).contains(&self.substeps) {
            return Err(AuvError::invalid("substeps", self.substeps, "must be an integer in [1, 1000]"));
        }
        check_range_open_lo("horizon_s", self.horizon_s, 0.0, 1e5)?;
        let steps = (self.horizon_s / self.dt_s).round();
        if steps > f64::from(u32::MAX) {
            return Err(AuvError::invalid(
                "horizon_s",
                self.horizon_s,
                format!(
                    "with dt_s = {} an episode would be {steps:e} control steps, more than the 2^32 - 1 = {} \
                     allowed; raise dt_s or shorten horizon_s",
                    self.dt_s,
                    u32::MAX
                ),
            ));
        }
        if self.max_steps() < 1 {
            return Err(AuvError::invalid(
                "horizon_s",
                self.horizon_s,
                format!("must be at least one control period dt_s = {}", self.dt_s),
            ));
        }
        check_range_open_lo("lost_track_m", self.lost_track_m, 0.0, 1e4)?;
        check_range_open_lo("envelope.u_max_m_s", self.envelope.u_max_m_s, 0.0, 100.0)?;
        check_range_open_lo("envelope.v_max_m_s", self.envelope.v_max_m_s, 0.0, 100.0)?;
        check_range_open_lo("envelope.r_max_rad_s", self.envelope.r_max_rad_s, 0.0, 100.0)?;
        self.reward.validate()?;
        self.init.validate()?;
        if self.streams == Streams::Counter && self.numerics != Numerics::Portable {
            return Err(AuvError::invalid(
                "streams",
                "counter",
                "needs numerics = 'portable' (task version 2 and later); with the legacy numerics use 'per_env'",
            ));
        }
        if self.normals == Normals::Single && self.streams != Streams::Counter {
            return Err(AuvError::invalid(
                "normals",
                "single",
                "needs streams = 'counter' (task version 4 and later); with the per-env streams use 'double'",
            ));
        }
        self.randomization.validate_for(self.dt_s, &self.params)
    }

    /// Length of an observation row: [`OBS_DIM`], plus [`EXT_DIM`] for the extended
    /// observation (and [`INT_DIM`] more for the integral one), plus [`CONTEXT_DIM`] when the context is appended to the observation
    /// ([`ContextSpec::Observation`]).
    pub fn obs_dim(&self) -> usize {
        self.context_offset() + if self.randomization.context == ContextSpec::Observation { CONTEXT_DIM } else { 0 }
    }

    /// Where the context starts in an observation row: [`OBS_DIM`], [`OBS_DIM`] +
    /// [`EXT_DIM`] for the extended observation, and [`INT_DIM`] more for the integral one.
    pub fn context_offset(&self) -> usize {
        match self.observation {
            ObservationSpec::Base => OBS_DIM,
            ObservationSpec::Extended => OBS_DIM + EXT_DIM,
            ObservationSpec::Integral => OBS_DIM + EXT_DIM + INT_DIM,
        }
    }

    /// Bounds of the integral components ([`INT_NAMES`](super::INT_NAMES)): the clamp, then the
    /// bound of the body-frame error they repeat.
    pub fn int_bounds(&self) -> [f64; INT_DIM] {
        let e = self.error_bound() * std::f64::consts::SQRT_2;
        [INT_CLAMP_M_S, INT_CLAMP_M_S, e, e]
    }

    /// Bounds of the extended components ([`EXT_NAMES`](super::EXT_NAMES); they are clipped to them).
    pub fn ext_bounds(&self) -> [f64; EXT_DIM] {
        let b = self.trajectory.bounds();
        let e = self.error_bound() * std::f64::consts::SQRT_2;
        let pad = |x: f64| x * (1.0 + 1e-6) + 1e-6;
        [pad(b.vel), pad(b.vel), pad(b.acc), pad(b.acc), pad(b.jerk), pad(b.jerk), 1.0, 1.0, e, e]
    }

    /// Steps before truncation: `round(horizon_s / dt_s)`.
    pub fn max_steps(&self) -> u32 {
        let n = (self.horizon_s / self.dt_s).round();
        if n.is_finite() && n >= 0.0 && n <= f64::from(u32::MAX) {
            n as u32
        } else {
            0
        }
    }

    /// Bound used for the inertial position-error observations (they are clipped to it):
    /// `2 lost_track_m`. Only a terminal observation can come near it.
    pub fn error_bound(&self) -> f64 {
        2.0 * self.lost_track_m
    }

    /// Lower and upper observation bounds, index by index (see [`OBS_NAMES`](super::OBS_NAMES)).
    pub fn obs_bounds(&self) -> [f64; OBS_DIM] {
        let b = self.trajectory.bounds();
        let e = self.error_bound();
        let env = self.envelope;
        let pad = |x: f64| x * (1.0 + 1e-6) + 1e-6;
        [
            e,
            e,
            1.0,
            1.0,
            env.u_max_m_s,
            env.v_max_m_s,
            env.r_max_rad_s,
            pad(b.vel),
            pad(b.vel),
            pad(b.acc),
            pad(b.acc),
            pad(b.jerk),
            pad(b.jerk),
            e * std::f64::consts::SQRT_2,
            e * std::f64::consts::SQRT_2,
            1.0,
            1.0,
        ]
    }

    /// Checks a pinned initial state (`options["state"]` in Python).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `options.state` when a component is non-finite, the
    /// velocities are outside the envelope, or the start is already lost (`|e| > lost_track_m`).
    pub fn validate_pinned(&self, s: &State, traj: &Trajectory) -> Result<()> {
        if !s.is_finite() {
            return Err(AuvError::invalid("options.state", format!("{:?}", s.to_array()), "must be finite"));
        }
        if !self.envelope.contains(s) {
            return Err(AuvError::invalid(
                "options.state",
                format!("{:?}", s.to_array()),
                format!(
                    "velocities must satisfy |u| <= {}, |v| <= {}, |r| <= {}",
                    self.envelope.u_max_m_s, self.envelope.v_max_m_s, self.envelope.r_max_rad_s
                ),
            ));
        }
        let r0 = traj.eval_with(0.0, self.numerics == Numerics::Portable);
        let e = (s.x - r0.p[0]).hypot(s.y - r0.p[1]);
        if e > self.lost_track_m {
            return Err(AuvError::invalid(
                "options.state",
                format!("{:?}", s.to_array()),
                format!("start is {e:.3} m from the reference, more than lost_track_m = {}", self.lost_track_m),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_config_is_valid_and_round_trips_json() {
        let c = TaskConfig::default();
        c.validate().unwrap();
        let back = TaskConfig::from_json(&c.to_json()).unwrap();
        assert_eq!(c, back);
        assert_eq!(c.max_steps(), 600);
    }

    #[test]
    fn unknown_fields_and_bad_values_are_rejected() {
        let mut v: serde_json::Value = serde_json::from_str(&TaskConfig::default().to_json()).unwrap();
        v["bogus"] = serde_json::json!(1);
        assert!(matches!(TaskConfig::from_json(&v.to_string()), Err(AuvError::Parse(_))));
        let c = TaskConfig { dt_s: -0.1, ..TaskConfig::default() };
        assert!(matches!(c.validate(), Err(AuvError::InvalidConfig { field, .. }) if field == "dt_s"));
        let c = TaskConfig { substeps: 0, ..TaskConfig::default() };
        assert!(matches!(c.validate(), Err(AuvError::InvalidConfig { field, .. }) if field == "substeps"));
    }

    #[test]
    fn trajectory_errors_name_their_full_path() {
        let mut c = TaskConfig::default();
        if let TrajectorySpec::Fixed { trajectory: Trajectory::Circle(circle) } = &mut c.trajectory {
            circle.radius_m = -1.0;
        }
        let e = c.validate().unwrap_err();
        assert!(
            matches!(&e, AuvError::InvalidConfig { field, .. } if field == "trajectory.trajectory.radius_m"),
            "{e}"
        );
        let family = RandomSmoothSpec { speed_min_m_s: -1.0, ..RandomSmoothSpec::DEFAULT };
        let c = TaskConfig { trajectory: TrajectorySpec::Random { family }, ..TaskConfig::default() };
        let e = c.validate().unwrap_err();
        assert!(
            matches!(&e, AuvError::InvalidConfig { field, .. } if field == "trajectory.family.speed_min_m_s"),
            "{e}"
        );
    }

    #[test]
    fn too_many_steps_is_named_as_such_and_tiny_numbers_print_readably() {
        let c = TaskConfig { dt_s: 1e-7, horizon_s: 1e5, ..TaskConfig::default() };
        let msg = c.validate().unwrap_err().to_string();
        assert!(msg.contains("1e12 control steps") && msg.contains("2^32 - 1"), "{msg}");
        assert!(msg.contains("dt_s = 1e-7"), "{msg}");
        let c = TaskConfig { dt_s: 1e-300, ..TaskConfig::default() };
        let msg = c.validate().unwrap_err().to_string();
        assert!(msg.contains("1e-300") && msg.len() < 200, "{msg}");
    }
}
