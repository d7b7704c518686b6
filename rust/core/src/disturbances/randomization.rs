//! The domain-randomisation schema ([`RandomizationConfig`]), the per-env state
//! ([`RandomizationState`]) and the driver that advances it ([`Randomizer`]).

use serde::{Deserialize, Serialize};

use super::actuator::{ActuatorProcess, ActuatorState, MAX_DELAY_STEPS};
use super::current::{CurrentProcess, CurrentState};
use super::params::{apply_scales, PARAM_DIM};
use super::processes::{AccelProcess, AccelState};
use super::{ActuatorSpec, CurrentSpec, DisturbanceSpec, NoiseSpec, ParamRandomization};
use crate::dynamics::{Medium, ModelParams, State};
use crate::error::{check_range_open_lo, AuvError, Result};
use crate::rng::{chacha8_block, counter_key, BlockUnits, CounterKey, EnvRng, BLOCK_NOISE, BLOCK_PROC};

/// Where the CARL-style context vector ([`Randomizer::context`]) goes. JSON: `"off"`,
/// `"info"` or `"observation"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContextSpec {
    /// Not exposed (the default).
    #[default]
    Off,
    /// Returned in the step info.
    Info,
    /// Appended to the observation.
    Observation,
}

/// Everything that is randomised, in one validated schema. Every field is optional in JSON
/// (missing fields take their default, which is "off"), unknown fields are rejected. Example:
///
/// ```json
/// {
///   "accel": {"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0},
///   "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
///               "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0},
///   "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01},
///   "actuator": {"lag_tau_s": 0.2, "delay_steps": 1},
///   "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1},
///              "xu_kg_s": {"kind": "normal", "std": 0.1, "clip": 0.3}},
///   "context": "info"
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RandomizationConfig {
    /// Where the context vector goes. (First so that a TOML serialiser writes this plain value
    /// before the tables.)
    pub context: ContextSpec,
    /// Disturbance accelerations `d_u, d_v, d_r`.
    pub accel: DisturbanceSpec,
    /// Ocean current.
    pub current: CurrentSpec,
    /// Measurement noise on the observed state.
    pub obs_noise: NoiseSpec,
    /// Actuator lag and delay.
    pub actuator: ActuatorSpec,
    /// Per-episode scaling of the plant parameters.
    pub params: ParamRandomization,
}

impl RandomizationConfig {
    /// The prefix of every field path in errors.
    pub const PREFIX: &'static str = "randomization";

    /// Parses a JSON document.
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

    /// True when nothing is randomised (the default): no process, no noise, no actuator
    /// dynamics, nominal parameters.
    pub fn is_off(&self) -> bool {
        matches!(self.accel, DisturbanceSpec::None)
            && matches!(self.current, CurrentSpec::None)
            && !self.obs_noise.is_on()
            && !self.actuator.is_on()
            && !self.params.is_on()
    }

    /// Checks every field on its own (ranges that do not depend on the control period or on
    /// the nominal parameters; [`Randomizer::new`] checks those too). Fields are named by their
    /// dotted path, e.g. `randomization.current.speed_m_s`, `randomization.params.m_kg.lo`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field, its value and the rule.
    pub fn validate(&self) -> Result<()> {
        let p = Self::PREFIX;
        self.accel.validate_at(&format!("{p}.accel"))?;
        self.current.validate_at(&format!("{p}.current"))?;
        self.obs_noise.validate_at(&format!("{p}.obs_noise"))?;
        self.actuator.validate_at(&format!("{p}.actuator"))?;
        self.params.validate_at(&format!("{p}.params"))
    }

    /// [`RandomizationConfig::validate`] plus the checks that need the control period `dt_s`
    /// and the nominal parameters: sinusoid frequencies below the Nyquist frequency `1/(2 dt)`,
    /// and every reachable scaled parameter set physical
    /// ([`ParamRandomization::validate_for`]).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field (`dt_s` itself if it is not
    /// in `(0, 1]`).
    pub fn validate_for(&self, dt_s: f64, nominal: &ModelParams) -> Result<()> {
        self.validate()?;
        check_range_open_lo("dt_s", dt_s, 0.0, 1.0)?;
        if let DisturbanceSpec::Sinusoidal { freq_hz, .. } = self.accel {
            let nyquist = 0.5 / dt_s;
            if freq_hz[1] >= nyquist {
                return Err(AuvError::invalid(
                    format!("{}.accel.freq_hz", Self::PREFIX),
                    format!("[{}, {}]", freq_hz[0], freq_hz[1]),
                    format!("frequencies must be below the Nyquist frequency 1/(2 dt_s) = {nyquist} Hz"),
                ));
            }
        }
        self.params.validate_for(&format!("{}.params", Self::PREFIX), nominal)
    }
}

/// Length of the context vector.
pub const CONTEXT_DIM: usize = 22;

/// The context vector's components, in order (see [`Randomizer::context`]).
pub const CONTEXT_NAMES: [&str; CONTEXT_DIM] = [
    "scale_m",              // 0  m / m_nominal
    "scale_iz",             // 1  Iz / Iz_nominal
    "scale_xu",             // 2  Xu / Xu_nominal
    "scale_yv",             // 3  Yv / Yv_nominal
    "scale_nr",             // 4  Nr / Nr_nominal
    "scale_xu_dot",         // 5  Xu_dot / Xu_dot_nominal
    "scale_yv_dot",         // 6  Yv_dot / Yv_dot_nominal
    "scale_nr_dot",         // 7  Nr_dot / Nr_dot_nominal
    "d_u_mean",             // 8  [m/s^2]
    "d_v_mean",             // 9  [m/s^2]
    "d_r_mean",             // 10 [rad/s^2]
    "d_u_amp",              // 11 [m/s^2]
    "d_v_amp",              // 12 [m/s^2]
    "d_r_amp",              // 13 [rad/s^2]
    "d_u_freq_hz",          // 14 [Hz]
    "d_v_freq_hz",          // 15 [Hz]
    "d_r_freq_hz",          // 16 [Hz]
    "current_speed_m_s",    // 17 episode mean speed [m/s]
    "current_dir_cos",      // 18 cos of the episode mean direction
    "current_dir_sin",      // 19 sin of the episode mean direction
    "actuator_lag_tau_s",   // 20 [s]
    "actuator_delay_steps", // 21 [steps]
];

/// The per-env randomisation state: everything the processes carry between steps and the
/// episode's settings. Fixed size (no heap), `Clone` and serde for snapshots; restoring it
/// (with the env's episode stream) reproduces the following steps bit for bit.
///
/// Laid out for the step (`repr(C)`, in this order; 64-byte aligned, like [`EnvRng`]): at
/// N = 4096 the states of a batch do not fit in the L2 cache, so a step costs one transfer per
/// cache line it touches. What a step reads and writes comes first (the current, the
/// acceleration's value, mean and spread, the actuator's lag, ring head and first slots: three
/// lines), the episode's scales after them, and each stream on lines of its own. The order
/// changes nothing but the addresses (and the key order of a snapshot's JSON, which is read
/// by name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct RandomizationState {
    pub(super) current: CurrentState,
    pub(super) accel: AccelState,
    pub(super) actuator: ActuatorState,
    pub(super) scales: [f64; PARAM_DIM],
    /// The episode's key of the counter-based draws (task version 4; zeros otherwise, and in
    /// a snapshot made before version 4 existed).
    #[serde(default)]
    pub(super) key: CounterKey,
    /// Control steps since the episode started: the counter of the next block (task version
    /// 4; 0 otherwise).
    #[serde(default)]
    pub(super) ctr: u64,
    /// Stream of within-episode process draws (switching, Gauss-Markov innovations).
    pub(super) proc_rng: EnvRng,
    /// Stream of observation-noise draws.
    pub(super) noise_rng: EnvRng,
}

impl Default for RandomizationState {
    fn default() -> Self {
        RandomizationState {
            scales: [1.0; PARAM_DIM],
            accel: AccelState { gain: [1.0; 3], ..AccelState::default() },
            current: CurrentState::default(),
            actuator: ActuatorState::default(),
            key: [0; 8],
            ctr: 0,
            proc_rng: EnvRng::new(0),
            noise_rng: EnvRng::new(0),
        }
    }
}

impl RandomizationState {
    /// Asks the CPU to bring the lines `lines` of this state ([`Randomizer::step_lines`])
    /// into its caches ahead of a step. A hint only: nothing the state holds changes. The
    /// batch asks a few chunks ahead of its step: these lines, a few per env at the stride of
    /// the whole state, are the step's accesses that the hardware prefetchers do not follow
    /// (`docs/performance.md`, "Prefetching the randomisation state").
    #[inline(always)]
    pub fn prefetch_step(&self, lines: u32) {
        let base = (self as *const RandomizationState).cast::<u8>();
        let mut rest = lines;
        while rest != 0 {
            let line = rest.trailing_zeros() as usize;
            crate::simd::prefetch_line::<true>(base.wrapping_add(64 * line));
            rest &= rest - 1;
        }
    }

    /// Checks a state read from outside (a snapshot): every value finite and in the range the
    /// randomiser `rz` can produce (loosely where a process is unbounded: accelerations within
    /// `10 D_MAX`, current speeds within `10 CURRENT_SPEED_MAX_M_S`), the actuator state within
    /// the limits `limits` and its delay line's head below the delay, and the episode's plant
    /// parameters valid. Fields are named `<prefix>.<field>`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field.
    pub fn validate_at(&self, prefix: &str, rz: &Randomizer, limits: &crate::dynamics::ActuatorLimits) -> Result<()> {
        let bad = |field: &str, value: String, rule: &str| {
            Err(AuvError::invalid(format!("{prefix}.{field}"), value, rule.to_string()))
        };
        let within = |field: &str, vals: &[f64], bound: f64| -> Result<()> {
            match vals.iter().find(|x| !(x.is_finite() && x.abs() <= bound)) {
                Some(x) => bad(field, x.to_string(), &format!("must be finite with magnitude <= {bound}")),
                None => Ok(()),
            }
        };
        within("scales", &self.scales, super::params::SCALE_MAX)?;
        if let Err(e) = self.plant_params(rz.nominal()).validate() {
            return bad("scales", format!("{:?}", self.scales), &format!("give invalid plant parameters: {e}"));
        }
        let d_bound = 10.0 * super::D_MAX;
        let a = &self.accel;
        within("accel.value", &a.value, d_bound)?;
        within("accel.mean", &a.mean, d_bound)?;
        within("accel.amp", &a.amp, d_bound)?;
        within("accel.omega", &a.omega, 2.0 * std::f64::consts::PI * super::FREQ_MAX_HZ)?;
        within("accel.phase", &a.phase, 1e6)?;
        within("accel.gain", &a.gain, 1.0)?;
        let c = &self.current;
        let v_bound = 10.0 * super::current::CURRENT_SPEED_MAX_M_S;
        within("current.mean_speed", &[c.mean_speed, c.vc_mean[0], c.vc_mean[1], c.d_speed], v_bound)?;
        within("current.mean_dir", &[c.mean_dir, c.d_dir], 1e6)?;
        let t = &self.actuator;
        let (lu, lr) = (limits.tau_u_max_n, limits.tau_r_max_nm);
        let cmds = std::iter::once(&t.lag).chain(t.buf.iter());
        for cmd in cmds {
            within("actuator.tau_u", &[cmd[0]], lu)?;
            within("actuator.tau_r", &[cmd[1]], lr)?;
        }
        let delay = rz.actuator.delay();
        if t.head >= delay.max(1) {
            return bad("actuator.head", t.head.to_string(), &format!("must be below the delay ({delay} steps)"));
        }
        Ok(())
    }

    /// The episode's parameter scale factors, in [`super::PARAM_NAMES`] order (dimensionless).
    pub fn scales(&self) -> [f64; PARAM_DIM] {
        self.scales
    }

    /// The episode's plant parameters for the nominal set `nominal`: `s_i p_i,nominal`.
    pub fn plant_params(&self, nominal: &ModelParams) -> ModelParams {
        apply_scales(nominal, &self.scales)
    }

    /// The actuator lag state `τ_a` at the next step boundary, `[τ_u \[N\], τ_r [N m]]`.
    pub fn lag_state(&self) -> [f64; 2] {
        self.actuator.lag
    }

    /// The accelerations `[d_u, d_v, d_r]` the next [`Randomizer::medium`] call will hold for
    /// the constant, piecewise-constant and Gauss-Markov kinds [m/s², m/s², rad/s²] (0 for
    /// sinusoids, which are evaluated from the time).
    pub fn accel_value(&self) -> [f64; 3] {
        self.accel.value
    }

    /// The episode's mean current speed `V̄` [m/s] and direction `β̄` \[rad\].
    pub fn current_mean(&self) -> (f64, f64) {
        (self.current.mean_speed, self.current.mean_dir)
    }

    /// The current's Gauss-Markov variations `(δV [m/s], δβ \[rad\])` held over the next step.
    pub fn current_variation(&self) -> (f64, f64) {
        (self.current.d_speed, self.current.d_dir)
    }

    /// The sinusoid settings per channel `u, v, r`: amplitudes `A` [m/s² or rad/s²],
    /// frequencies `f` \[Hz\] and phases `φ` \[rad\] (zeros for the other kinds).
    pub fn sinusoid(&self) -> ([f64; 3], [f64; 3], [f64; 3]) {
        (self.accel.amp, self.accel.omega.map(|w| w / std::f64::consts::TAU), self.accel.phase)
    }
}

/// A validated [`RandomizationConfig`] bound to a control period and nominal parameters, with
/// the per-step constants precomputed. One per batch (the config is shared by its envs); it
/// holds no per-env state, so `&self` methods can run for every env in any order.
#[derive(Debug, Clone, PartialEq)]
pub struct Randomizer {
    pub(super) cfg: RandomizationConfig,
    dt_s: f64,
    nominal: ModelParams,
    pub(super) accel: AccelProcess,
    pub(super) current: CurrentProcess,
    pub(super) actuator: ActuatorProcess,
    uses_proc_rng: bool,
    uses_noise_rng: bool,
    /// Task version 2 ([`Randomizer::with_portable`]).
    pub(super) fast: bool,
    /// Task version 4 ([`Randomizer::with_counter_streams`]).
    pub(super) counter: bool,
    /// Task version 5 ([`Randomizer::with_single_normals`]).
    pub(super) single: bool,
}

impl Randomizer {
    /// Validates `cfg` against the control period `dt_s` \[s\] and the nominal parameters
    /// ([`RandomizationConfig::validate_for`]) and precomputes the per-step constants.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the first invalid field.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use auv_core::disturbances::{RandomizationConfig, Randomizer, RandomizationState};
    /// use auv_core::dynamics::ModelParams;
    /// use auv_core::rng::EnvRng;
    /// let cfg = RandomizationConfig::from_json(r#"{"accel": {"kind": "constant", "d_u": 0.7, "d_v": 0.0, "d_r": 0.45}}"#)?;
    /// let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER)?;
    /// let mut st = RandomizationState::default();
    /// let plant = rz.begin_episode(&mut st, &mut EnvRng::new(1));
    /// assert_eq!(plant, ModelParams::PAPER);
    /// let m = rz.medium(&mut st, 0.0);
    /// assert_relative_eq!(m.d_u, 0.7, epsilon = 0.0);
    /// assert_relative_eq!(m.d_r, 0.45, epsilon = 0.0);
    /// # Ok::<(), auv_core::AuvError>(())
    /// ```
    pub fn new(cfg: &RandomizationConfig, dt_s: f64, nominal: ModelParams) -> Result<Self> {
        cfg.validate_for(dt_s, &nominal)?;
        let accel = AccelProcess::new(cfg.accel, dt_s, false);
        let current = CurrentProcess::new(cfg.current, dt_s, false);
        Ok(Randomizer {
            cfg: *cfg,
            dt_s,
            nominal,
            accel,
            current,
            actuator: ActuatorProcess::new(cfg.actuator, dt_s, false),
            uses_proc_rng: accel.uses_process_stream() || cfg.current.is_time_varying(),
            uses_noise_rng: cfg.obs_noise.is_on(),
            fast: false,
            counter: false,
            single: false,
        })
    }

    /// This randomiser with the portable numerics of task version 2 when `portable`
    /// (`TaskConfig.numerics = "portable"`; false: as built by [`Randomizer::new`], versions 0
    /// and 1). Then every transcendental function of the processes,
    /// of the normals and of the episode settings is `fastmath`'s (Box-Muller by
    /// [`crate::fastmath::box_muller`], the same words in the same order as before, so values
    /// move in the last bits only), the batch draws them in blocks over lanes
    /// ([`Randomizer::step_lanes`]), and the actuator's lag state is flushed to 0 below
    /// [`crate::fastmath::FLUSH_TINY`]. The constants computed once per configuration (the
    /// `exp` and `expm1` of the Gauss-Markov, switching and lag coefficients) come from the
    /// pure-Rust `libm` crate ([`super::GaussMarkov::new_portable`],
    /// [`super::processes::switch_probability_portable`],
    /// [`super::actuator::lag_coefficients_portable`]). Results then no longer depend on the
    /// platform's maths library.
    pub fn with_portable(mut self, portable: bool) -> Self {
        self.fast = portable;
        self.accel = AccelProcess::new(self.cfg.accel, self.dt_s, portable);
        self.current = CurrentProcess::new(self.cfg.current, self.dt_s, portable);
        self.actuator = ActuatorProcess::new(self.cfg.actuator, self.dt_s, portable);
        self
    }

    /// This randomiser with the counter-based draws of task version 4 when `counter`
    /// (`TaskConfig.streams = "counter"`; false: the buffered per-env streams of versions 0
    /// to 3). Needs the portable numerics ([`Randomizer::with_portable`]`(true)`, which
    /// [`crate::task::TaskConfig::validate`] checks; without them this is a no-op).
    ///
    /// Then an episode draws one [`CounterKey`] (four words of the episode stream) instead of
    /// seeding a process and a noise stream, and every within-episode variate comes from the
    /// ChaCha8 block of that key at the counter `c`, the number of control steps since the
    /// episode start ([`crate::rng::chacha8_block`]): block 0 gives the processes' initial
    /// values and the reset's observation noise, block `c + 1` the advance of the processes
    /// over step `c` and the noise of the observation that ends it, each from its fixed slots
    /// ([`BLOCK_PROC`], [`BLOCK_NOISE`]) as 32-bit uniforms ([`crate::rng::unit32`]). Nothing
    /// is buffered per env, and the batch computes the blocks of its lanes together.
    pub fn with_counter_streams(mut self, counter: bool) -> Self {
        self.counter = counter && self.fast;
        self.single &= self.counter;
        self
    }

    /// True with the counter-based draws of task version 4.
    pub fn is_counter(&self) -> bool {
        self.counter
    }

    /// This randomiser with the single-precision normals of task version 5 when `single`
    /// (`TaskConfig.normals = "single"`; false: the double-precision Box-Muller of versions 2
    /// to 4). Needs the counter-based draws ([`Randomizer::with_counter_streams`]`(true)`,
    /// which [`crate::task::TaskConfig::validate`] checks; without them this is a no-op).
    ///
    /// Then every within-episode normal (the processes' stationary starts and innovations, the
    /// observation noise) is [`crate::fastmath::box_muller32`] of the two words of its pair's
    /// slots, where version 4 takes [`crate::fastmath::box_muller`] of their 32-bit uniforms:
    /// the same slots, the same pairs in the same order, the same distribution to `f32`
    /// precision (within `2e-7 (1 + |z|)` of the exact pair), at a fraction of the cost, and
    /// `|z| <= 6.56` instead of `6.66`. The episode settings (the parameter scales) are drawn
    /// as in version 4.
    pub fn with_single_normals(mut self, single: bool) -> Self {
        self.single = single && self.counter;
        self
    }

    /// True with the single-precision normals of task version 5.
    pub fn is_single_normals(&self) -> bool {
        self.single
    }

    /// True when observation noise is on (the noise stream is drawn from).
    pub(super) fn uses_noise_rng(&self) -> bool {
        self.uses_noise_rng
    }

    /// True when a process draws within the episode (the process stream is drawn from).
    pub(super) fn uses_proc_rng(&self) -> bool {
        self.uses_proc_rng
    }

    /// True with the portable numerics of task version 2 (see [`Randomizer::with_portable`]).
    pub fn is_fast(&self) -> bool {
        self.fast
    }

    /// The configuration.
    pub fn config(&self) -> &RandomizationConfig {
        &self.cfg
    }

    /// The cache lines of a [`RandomizationState`] that a step of this randomiser reads or
    /// writes, as a mask (bit `l`: bytes `64 l` to `64 l + 63` of the state, which is
    /// 64-byte aligned): the current; the acceleration's value, mean and spread (and a
    /// sinusoid's frequency, phase and gain); the actuator's lag, ring head and the ring slots
    /// of its delay; with the counter-based streams of task version 4 the key and the counter.
    /// For [`RandomizationState::prefetch_step`].
    pub fn step_lines(&self) -> u32 {
        use std::mem::{offset_of, size_of};
        type Rs = RandomizationState;
        let mut mask = 0u32;
        let mut add = |offset: usize, len: usize| {
            for line in offset / 64..(offset + len).div_ceil(64) {
                mask |= 1u32.checked_shl(line as u32).unwrap_or(0);
            }
        };
        add(offset_of!(Rs, current), size_of::<CurrentState>());
        let accel = match self.cfg.accel {
            DisturbanceSpec::Sinusoidal { .. } => size_of::<AccelState>(),
            _ => offset_of!(AccelState, omega),
        };
        add(offset_of!(Rs, accel), accel);
        let slots = self.actuator.delay().clamp(1, MAX_DELAY_STEPS) as usize;
        add(offset_of!(Rs, actuator), offset_of!(ActuatorState, buf) + slots * size_of::<[f64; 2]>());
        if self.counter {
            add(offset_of!(Rs, key), size_of::<CounterKey>());
            add(offset_of!(Rs, ctr), size_of::<u64>());
        }
        mask
    }

    /// The control period \[s\].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The nominal parameters (what the controllers use).
    pub fn nominal(&self) -> &ModelParams {
        &self.nominal
    }

    /// Starts a new episode: draws its settings from the env's episode stream `rng`, reseeds
    /// the state's process and noise streams, draws the processes' initial values, clears the
    /// actuator (lag 0, delay line full of zero commands), and returns the plant parameters of
    /// the episode (`s_i p_i,nominal`; always valid, see [`ParamRandomization::validate_for`]).
    ///
    /// Draw order from `rng` (fixed; the count depends on the config only; a uniform is one
    /// 64-bit word):
    /// 1. parameter scales, in [`super::PARAM_NAMES`] order (0 / 1 / 2 words each for fixed /
    ///    uniform / normal, the normal by [`EnvRng::normal`]);
    /// 2. acceleration settings: `uniform_constant` d_u, d_v, d_r; `sinusoidal` u: A, f, φ,
    ///    v: A, f, φ, r: A, f, φ (others none);
    /// 3. current settings: `random` mean speed, then mean direction;
    /// 4. one `u64` seeding the process stream, only if a process uses it
    ///    (`piecewise_constant`, `gauss_markov`, or a `random` current with a non-zero std);
    /// 5. one `u64` seeding the noise stream, only if observation noise is on.
    ///
    /// With the counter-based draws of task version 4 ([`Randomizer::with_counter_streams`]),
    /// 4 and 5 are replaced by four words, the episode's [`CounterKey`], if either stream is
    /// used, and the process values below come from block 0 instead: the acceleration's from
    /// its slots 0-3 (`piecewise_constant` 3 uniforms, `gauss_markov` two pairs), the
    /// current's pair from slots 4 and 5, as in every later block ([`BLOCK_PROC`]).
    ///
    /// Then from the process stream: `piecewise_constant` initial values (3 uniforms) or
    /// `gauss_markov` stationary initial values (3 normals, 4 words), then the current's
    /// stationary initial `δV`, `δβ` (one Box-Muller pair, 2 words). With only constant kinds (`none`, `constant`,
    /// `uniform_constant`) this consumes exactly what [`DisturbanceSpec::sample`] does.
    pub fn begin_episode(&self, st: &mut RandomizationState, rng: &mut EnvRng) -> ModelParams {
        st.scales = self.cfg.params.sample_with(rng, self.fast);
        self.accel.begin_settings(&mut st.accel, rng);
        self.current.begin_settings(&mut st.current, rng);
        st.actuator = ActuatorState::default();
        if self.counter {
            st.ctr = 0;
            if self.uses_proc_rng || self.uses_noise_rng {
                st.key = counter_key(rng);
            }
            if self.uses_proc_rng {
                // each process from its own slots, as in every later block
                let b = chacha8_block(&st.key, 0);
                let w = proc_slots(&b);
                let mut accel = BlockUnits::new([w[0], w[1], w[2], w[3]]).single(self.single);
                self.accel.begin_process(&mut st.accel, &mut accel);
                let mut current = BlockUnits::new([w[4], w[5]]).single(self.single);
                self.current.begin_process(&mut st.current, &mut current);
            }
            return apply_scales(&self.nominal, &st.scales);
        }
        if self.uses_proc_rng {
            st.proc_rng = EnvRng::new(rng.next_u64());
        }
        if self.uses_noise_rng {
            st.noise_rng = EnvRng::new(rng.next_u64());
        }
        self.accel.begin_process(&mut st.accel, &mut st.proc_rng);
        self.current.begin_process(&mut st.current, &mut st.proc_rng);
        apply_scales(&self.nominal, &st.scales)
    }

    /// The medium to hold over the control step `[t_s, t_s + dt]` (`t_s = k dt` \[s\], the time
    /// at the start of step `k`), then the advance of the processes to step `k + 1`. Call it
    /// exactly once per control step, in order, starting with `t_s = 0` after
    /// [`Randomizer::begin_episode`]. Per step it draws from the process stream: 4 uniforms (4
    /// words) for `piecewise_constant`, 3 normals (4 words) for `gauss_markov`, then 2 normals
    /// (2 words) for a time-varying current; nothing else. `d_u, d_v` in [m/s²], `d_r` in [rad/s²], `vc_x, vc_y` in {I} [m/s].
    #[inline]
    pub fn medium(&self, st: &mut RandomizationState, t_s: f64) -> Medium {
        if self.fast {
            let mut m = [Medium::default()];
            self.medium_lanes::<1>(std::slice::from_mut(st), &[t_s], &mut m);
            return m[0];
        }
        let [d_u, d_v, d_r] = self.accel.step(&mut st.accel, t_s, &mut st.proc_rng);
        let [vc_x, vc_y] = self.current.step(&mut st.current, &mut st.proc_rng);
        Medium { d_u, d_v, d_r, vc_x, vc_y }
    }

    /// The input applied to the plant over this step for the commanded (already saturated)
    /// input `tau_cmd = [τ_u \[N\], τ_r [N m]]`: delay by `delay_steps`, then the first-order lag
    /// (step average; see [`super::actuator`]). Call exactly once per control step. Identity
    /// when the actuator model is off. No random draws.
    #[inline]
    pub fn actuate(&self, st: &mut RandomizationState, tau_cmd: [f64; 2]) -> [f64; 2] {
        self.actuator.apply(&mut st.actuator, tau_cmd)
    }

    /// The measured state to build an observation from (true state plus measurement noise;
    /// see [`super::noise`]). Call once per observation, including the first one after a
    /// reset; draws 6 normals (12 words) from the noise stream when noise is on, nothing
    /// otherwise.
    #[inline]
    pub fn measure(&self, st: &mut RandomizationState, s: &State) -> State {
        if self.counter {
            if !self.uses_noise_rng {
                return *s;
            }
            let b = chacha8_block(&st.key, st.ctr);
            return self.cfg.obs_noise.measure_with(s, &noise_normals(&b, self.single));
        }
        if self.fast {
            self.cfg.obs_noise.measure_fast(s, &mut st.noise_rng)
        } else {
            self.cfg.obs_noise.measure(s, &mut st.noise_rng)
        }
    }

    /// Bounds `b` of the context, `|context_i| <= b_i` for every episode this configuration can
    /// draw (an observation space for [`ContextSpec::Observation`] is `[-b, b]`, padded by the
    /// caller where a bound is 0): the largest scale of each distribution, the largest
    /// `|mean|`, amplitude and frequency the acceleration spec allows, the largest current
    /// speed, 1 for the direction's cos and sin, and the actuator's lag and delay.
    pub fn context_bounds(&self) -> [f64; CONTEXT_DIM] {
        let mut b = [0.0; CONTEXT_DIM];
        let scales = self.cfg.params.dists().map(|d| d.bounds().1);
        let [mean, amp, freq] = self.accel.context_bounds();
        let speed = match self.cfg.current {
            CurrentSpec::None => 0.0,
            CurrentSpec::Constant { speed_m_s, .. } => speed_m_s,
            CurrentSpec::Random { speed_m_s, .. } => speed_m_s[1],
        };
        let tail = [speed, 1.0, 1.0, self.cfg.actuator.lag_tau_s, f64::from(self.cfg.actuator.delay_steps)];
        let all = scales.iter().chain(&mean).chain(&amp).chain(&freq).chain(&tail);
        for (o, v) in b.iter_mut().zip(all) {
            *o = *v;
        }
        b
    }

    /// The CARL-style context of the episode (layout [`CONTEXT_NAMES`]), whatever
    /// [`RandomizationConfig::context`] says (that field only tells the caller where to put it):
    ///
    /// - 0..8: the parameter scale factors;
    /// - 8..11 `d_*_mean`: the constant value (`constant`, `uniform_constant`), the range
    ///   midpoint (`piecewise_constant`), the offset (`sinusoidal`) or the mean (`gauss_markov`);
    /// - 11..14 `d_*_amp`: the amplitude `A` (`sinusoidal`), the stationary std `σ`
    ///   (`gauss_markov`), the half-range (`piecewise_constant`), else 0;
    /// - 14..17 `d_*_freq_hz`: `f` (`sinusoidal`), `1/(2π τ)` (`gauss_markov`),
    ///   `1/mean_dwell_s` (`piecewise_constant`), else 0;
    /// - 17..20: the episode's mean current speed and the cos, sin of its mean direction
    ///   (0, 1, 0 without current);
    /// - 20, 21: the actuator lag time constant \[s\] and delay \[steps\].
    ///
    /// Episode-level settings only (no within-episode realisation), so it is constant over an
    /// episode. No random draws. Every component `c_i` satisfies `|c_i| <= b_i` with `b` from
    /// [`Randomizer::context_bounds`].
    pub fn context(&self, st: &RandomizationState) -> [f64; CONTEXT_DIM] {
        let s = st.scales;
        let a = &st.accel;
        let f = self.accel.context_freq(a);
        let (sn, cs) =
            if self.fast { crate::fastmath::sin_cos(st.current.mean_dir) } else { st.current.mean_dir.sin_cos() };
        let (speed, cs, sn) = if matches!(self.cfg.current, CurrentSpec::None) {
            (0.0, 1.0, 0.0)
        } else {
            (st.current.mean_speed, cs, sn)
        };
        [
            s[0],
            s[1],
            s[2],
            s[3],
            s[4],
            s[5],
            s[6],
            s[7],
            a.mean[0],
            a.mean[1],
            a.mean[2],
            a.amp[0],
            a.amp[1],
            a.amp[2],
            f[0],
            f[1],
            f[2],
            speed,
            cs,
            sn,
            self.cfg.actuator.lag_tau_s,
            f64::from(self.cfg.actuator.delay_steps),
        ]
    }
}

/// The process slots of a counter-based block ([`BLOCK_PROC`]).
#[inline(always)]
pub(super) fn proc_slots(b: &[u32; crate::rng::BLOCK_WORDS]) -> [u32; 6] {
    let mut w = [0u32; 6];
    for (o, i) in w.iter_mut().zip(BLOCK_PROC) {
        *o = b.get(i).copied().unwrap_or(0);
    }
    w
}

/// The six normals of the observation noise from a counter-based block ([`BLOCK_NOISE`]):
/// three Box-Muller pairs by [`crate::fastmath::box_muller`] (by
/// [`crate::fastmath::box_muller32`] of the words when `single`, task version 5), in the order
/// `x, y, ψ, u, v, r` of [`super::NoiseSpec::measure_with`].
#[inline]
pub(super) fn noise_normals(b: &[u32; crate::rng::BLOCK_WORDS], single: bool) -> [f64; 6] {
    let mut u = [0u32; 6];
    for (o, i) in u.iter_mut().zip(BLOCK_NOISE) {
        *o = b.get(i).copied().unwrap_or(0);
    }
    let mut n = [0.0; 6];
    for (pair, w) in n.chunks_exact_mut(2).zip(u.chunks_exact(2)) {
        if let ([a, b], [w1, w2]) = (pair, w) {
            (*a, *b) = if single {
                crate::fastmath::box_muller32(*w1, *w2)
            } else {
                crate::fastmath::box_muller(1.0 - crate::rng::unit32(*w1), crate::rng::unit32(*w2))
            };
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::disturbances::actuator::{lag_coefficients, lag_coefficients_portable};
    use crate::disturbances::processes::{switch_probability, switch_probability_portable};
    use crate::disturbances::GaussMarkov;

    const DT: f64 = 0.05;

    /// The `dr` preset's processes (auv_gym/randomization.py), with the acceleration `accel`.
    fn dr(accel: &str) -> RandomizationConfig {
        RandomizationConfig::from_json(&format!(
            r#"{{"accel": {accel},
                "current": {{"kind": "random", "speed_m_s": [0.0, 0.2], "direction_rad": [-3.14, 3.14],
                            "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0, "direction_sigma_rad": 0.1,
                            "direction_tau_s": 45.0}},
                "actuator": {{"lag_tau_s": 0.1, "delay_steps": 1}}}}"#
        ))
        .unwrap()
    }

    const GM: &str = r#"{"kind": "gauss_markov", "sigma_u": 0.1, "sigma_v": 0.03, "sigma_r": 0.1, "tau_s": 5.0}"#;
    const PIECEWISE: &str = r#"{"kind": "piecewise_constant", "d_u": [-0.3, 0.3], "d_v": [-0.1, 0.1], "d_r": [-0.2, 0.2], "mean_dwell_s": 2.0}"#;

    /// The fields a step may change, as (name, byte offset in the state, size).
    fn fields(z: &RandomizationState) -> Vec<(String, usize, usize, Vec<u64>)> {
        use std::mem::{offset_of, size_of, size_of_val};
        type Rs = RandomizationState;
        let f = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
        let c = &z.current;
        let (a, acc) = (offset_of!(Rs, accel), &z.accel);
        let t = offset_of!(Rs, actuator);
        let mut out = vec![
            (
                "current".to_string(),
                offset_of!(Rs, current),
                size_of::<CurrentState>(),
                f(&[c.mean_speed, c.mean_dir, c.vc_mean[0], c.vc_mean[1], c.d_speed, c.d_dir]),
            ),
            ("accel.value".into(), a + offset_of!(AccelState, value), 24, f(&acc.value)),
            ("accel.mean".into(), a + offset_of!(AccelState, mean), 24, f(&acc.mean)),
            ("accel.amp".into(), a + offset_of!(AccelState, amp), 24, f(&acc.amp)),
            ("accel.omega".into(), a + offset_of!(AccelState, omega), 24, f(&acc.omega)),
            ("accel.phase".into(), a + offset_of!(AccelState, phase), 24, f(&acc.phase)),
            ("accel.gain".into(), a + offset_of!(AccelState, gain), 24, f(&acc.gain)),
            ("actuator.lag".into(), t + offset_of!(ActuatorState, lag), 16, f(&z.actuator.lag)),
            ("actuator.head".into(), t + offset_of!(ActuatorState, head), 4, vec![u64::from(z.actuator.head)]),
            ("scales".into(), offset_of!(Rs, scales), size_of_val(&z.scales), f(&z.scales)),
            ("key".into(), offset_of!(Rs, key), size_of::<CounterKey>(), z.key.iter().map(|&w| u64::from(w)).collect()),
            ("ctr".into(), offset_of!(Rs, ctr), 8, vec![z.ctr]),
        ];
        for (k, slot) in z.actuator.buf.iter().enumerate() {
            out.push((format!("actuator.buf[{k}]"), t + offset_of!(ActuatorState, buf) + 16 * k, 16, f(slot)));
        }
        out
    }

    #[test]
    fn every_field_a_step_writes_is_on_the_lines_it_prefetches() {
        // writes are what a test can see; the reads of a step are of the same fields. The
        // mask counts lines from the state's start, which is a line boundary:
        assert_eq!(std::mem::align_of::<RandomizationState>(), 64);
        let sinusoid = r#"{"kind": "sinusoidal", "amp_u": [0.1, 0.2], "amp_v": [0.0, 0.05], "amp_r": [0.0, 0.1], "freq_hz": [0.05, 0.2]}"#;
        let delayed = r#"{"accel": {"kind": "gauss_markov", "sigma_u": 0.1, "sigma_v": 0.03, "sigma_r": 0.1, "tau_s": 5.0},
                          "actuator": {"lag_tau_s": 0.1, "delay_steps": 5}, "obs_noise": {"pos_std_m": 0.1}}"#;
        let configs = [dr(GM), dr(PIECEWISE), dr(sinusoid), RandomizationConfig::from_json(delayed).unwrap()];
        for (c, cfg) in configs.iter().enumerate() {
            for counter in [false, true] {
                let rz = Randomizer::new(cfg, DT, ModelParams::PAPER)
                    .unwrap()
                    .with_portable(true)
                    .with_counter_streams(counter);
                let lines = rz.step_lines();
                let on = |off: usize, len: usize| (off / 64..(off + len).div_ceil(64)).all(|l| lines & (1 << l) != 0);
                let mut z = RandomizationState::default();
                rz.begin_episode(&mut z, &mut EnvRng::new(7 + c as u64));
                let mut written = std::collections::BTreeSet::new();
                for k in 0..200u32 {
                    let before = fields(&z);
                    rz.medium(&mut z, DT * f64::from(k));
                    rz.actuate(&mut z, [10.0 * f64::from(k % 7), -3.0]);
                    rz.measure(&mut z, &State::default());
                    for ((name, off, len, old), (_, _, _, new)) in before.iter().zip(fields(&z)) {
                        if *old != new {
                            assert!(
                                on(*off, *len),
                                "config {c} counter {counter}: {name} is written but not in {lines:#b}"
                            );
                            written.insert(name.clone());
                        }
                    }
                }
                // the check saw the step's state change, and the mask is not every line
                assert!(
                    written.contains("actuator.lag") && (c == 2 || written.contains("accel.value")),
                    "config {c}: {written:?}"
                );
                if c == 3 {
                    assert!(written.contains("actuator.head") && written.contains("actuator.buf[4]"), "{written:?}");
                }
                assert_eq!(written.contains("ctr"), counter);
                assert!(
                    !on(std::mem::offset_of!(RandomizationState, proc_rng), 64)
                        && !on(std::mem::offset_of!(RandomizationState, scales), 8)
                );
            }
        }
    }

    fn bits(gm: GaussMarkov) -> [u64; 2] {
        [gm.a.to_bits(), gm.b.to_bits()]
    }

    #[test]
    fn portable_constants_are_the_libm_crate_s_and_legacy_ones_std_s() {
        let legacy = Randomizer::new(&dr(GM), DT, ModelParams::PAPER).unwrap();
        let portable = legacy.clone().with_portable(true);
        let gm = |tau: f64| {
            let x = DT / tau;
            [libm::exp(-x).to_bits(), (-libm::expm1(-2.0 * x)).max(0.0).sqrt().to_bits()]
        };
        // task version 2: libm, written out here rather than through the functions under test
        assert_eq!(bits(portable.accel.gm), gm(5.0));
        assert_eq!(bits(portable.current.gm_speed), gm(60.0));
        assert_eq!(bits(portable.current.gm_dir), gm(45.0));
        let x = DT / 0.1;
        assert_eq!(portable.actuator.e.to_bits(), libm::exp(-x).to_bits());
        assert_eq!(portable.actuator.g.to_bits(), (-libm::expm1(-x) / x).to_bits());
        // versions 0 and 1: std, as before
        assert_eq!(legacy.accel.gm, GaussMarkov::new(5.0, DT));
        assert_eq!(legacy.current.gm_speed, GaussMarkov::new(60.0, DT));
        assert_eq!(legacy.current.gm_dir, GaussMarkov::new(45.0, DT));
        assert_eq!((legacy.actuator.e, legacy.actuator.g), lag_coefficients(0.1, DT));
        assert_eq!((portable.actuator.e, portable.actuator.g), lag_coefficients_portable(0.1, DT));
        // and with_portable(false) is the legacy randomiser itself
        assert_eq!(portable.clone().with_portable(false), legacy);
        assert!(portable.is_fast() && portable.accel.fast && portable.current.fast);

        let legacy = Randomizer::new(&dr(PIECEWISE), DT, ModelParams::PAPER).unwrap();
        let portable = legacy.clone().with_portable(true);
        assert_eq!(portable.accel.p_switch.to_bits(), (-libm::expm1(-DT / 2.0)).to_bits());
        assert_eq!(portable.accel.p_switch, switch_probability_portable(DT, 2.0));
        assert_eq!(legacy.accel.p_switch, switch_probability(DT, 2.0));
    }

    #[test]
    fn the_libm_constants_of_the_dr_preset_are_pinned() {
        // what task version 2's `dr` randomisation is built on, at the benchmark's dt = 0.05 s:
        // a libm release that moved one of them would move v2's results (bump the task version)
        let p = Randomizer::new(&dr(GM), DT, ModelParams::PAPER).unwrap().with_portable(true);
        let got = [
            bits(p.accel.gm),
            bits(p.current.gm_speed),
            bits(p.current.gm_dir),
            [p.actuator.e.to_bits(), p.actuator.g.to_bits()],
        ];
        let want = PINNED;
        assert_eq!(got, want, "{:#018x?}", got);
        // each within an ulp of std's (the same function, another implementation)
        let legacy = Randomizer::new(&dr(GM), DT, ModelParams::PAPER).unwrap();
        let std = [
            bits(legacy.accel.gm),
            bits(legacy.current.gm_speed),
            bits(legacy.current.gm_dir),
            [legacy.actuator.e.to_bits(), legacy.actuator.g.to_bits()],
        ];
        for (g, s) in got.iter().flatten().zip(std.iter().flatten()) {
            assert!(g.abs_diff(*s) <= 1, "{g:#x} vs std {s:#x}");
        }
    }

    /// libm 0.2.16's values (`a, b` of the acceleration, the current's speed and direction,
    /// `e, g` of the lag); glibc's `exp`/`expm1` (Python's `math`) give the same bits here.
    const PINNED: [[u64; 2]; 4] = [
        [0x3fef_ae7c_fd2b_9cfe, 0x3fc2_0305_51e4_6f26], // 0.9900498337491681, 0.14071718691490637
        [0x3fef_f92d_19ef_60fd, 0x3fa4_e4c3_6034_bce9], // 0.9991670137924583, 0.04080782460584393
        [0x3fef_f6e7_200b_2516, 0x3fa8_1f5c_bd1c_9445], // 0.9988895059442793, 0.04711427505962055
        [0x3fe3_68b2_fc6f_960a, 0x3fe9_2e9a_0720_d3ec], // 0.6065306597126334, 0.7869386805747332
    ];
}
