//! Measurement noise on the observation.
//!
//! The noise acts on the *measured state* from which the observation is assembled, as a
//! navigation sensor would (position fix, compass, DVL/gyro): `x̃ = x + σ_p n_1`,
//! `ỹ = y + σ_p n_2`, `ψ̃ = ψ + σ_ψ n_3`, `ũ = u + σ_v n_4`, `ṽ = v + σ_v n_5`, `r̃ = r + σ_r n_6`,
//! with `n_i ~ N(0, 1)` independent and white (redrawn for every observation). The observation
//! is then computed from the measured state, so `cos ψ̃, sin ψ̃` stay on the unit circle and the
//! body-frame errors rotate with the measured heading. Position noise on `x, y` is the same as
//! noise on the errors `x_e, y_e` (the reference is known exactly). The reward and the dynamics
//! use the true state.

use serde::{Deserialize, Serialize};

use super::processes::{normals, normals_fast};
use crate::dynamics::State;
use crate::error::{check_range, Result};
use crate::rng::EnvRng;

/// Largest position noise std accepted \[m\].
pub const POS_STD_MAX_M: f64 = 100.0;
/// Largest velocity / yaw-rate noise std accepted [m/s or rad/s].
pub const RATE_STD_MAX: f64 = 10.0;

/// Standard deviations of white Gaussian measurement noise per observation group. All zero
/// (the default) means no noise and no random draws; otherwise every observation draws six
/// normals (three Box-Muller pairs, [`super::processes::normals`]) from the noise stream, in the
/// order `x, y, ψ, u, v, r`, whatever the stds (so
/// changing one group's std does not change the others' realisation). Every field is optional
/// in JSON, e.g. `{"pos_std_m": 0.1, "heading_std_rad": 0.02}`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseSpec {
    /// Std of the position noise on `x` and `y` (hence on `x_e, y_e`) \[m\], in `[0, 100]`.
    pub pos_std_m: f64,
    /// Std of the heading noise on `ψ` \[rad\], in `[0, π]`.
    pub heading_std_rad: f64,
    /// Std of the noise on the body velocities `u` and `v` [m/s], in `[0, 10]`.
    pub vel_std_m_s: f64,
    /// Std of the noise on the yaw rate `r` [rad/s], in `[0, 10]`.
    pub yaw_rate_std_rad_s: f64,
}

impl NoiseSpec {
    /// Checks every field, naming it as `<prefix>.<field>` (e.g. `randomization.obs_noise.pos_std_m`).
    ///
    /// # Errors
    /// [`crate::AuvError::InvalidConfig`] for a negative, non-finite or too large std.
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        let f = |name: &str| format!("{prefix}.{name}");
        check_range(&f("pos_std_m"), self.pos_std_m, 0.0, POS_STD_MAX_M)?;
        check_range(&f("heading_std_rad"), self.heading_std_rad, 0.0, std::f64::consts::PI)?;
        check_range(&f("vel_std_m_s"), self.vel_std_m_s, 0.0, RATE_STD_MAX)?;
        check_range(&f("yaw_rate_std_rad_s"), self.yaw_rate_std_rad_s, 0.0, RATE_STD_MAX)
    }

    /// True when any std is non-zero.
    pub fn is_on(&self) -> bool {
        self.pos_std_m != 0.0
            || self.heading_std_rad != 0.0
            || self.vel_std_m_s != 0.0
            || self.yaw_rate_std_rad_s != 0.0
    }

    /// The measured state `s + noise` (see the [module docs](self)); draws six normals (12 words)
    /// from `rng` when [`NoiseSpec::is_on`], none otherwise (then it returns `*s`). Units are those of
    /// [`State`]; `ψ̃` is not wrapped.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use auv_core::disturbances::NoiseSpec;
    /// use auv_core::dynamics::State;
    /// use auv_core::rng::EnvRng;
    /// let s = State { x: 1.0, u: 0.5, ..State::default() };
    /// let quiet = NoiseSpec::default().measure(&s, &mut EnvRng::new(1));
    /// assert_relative_eq!(quiet.x, 1.0, epsilon = 0.0);
    /// let noisy = NoiseSpec { pos_std_m: 0.1, ..NoiseSpec::default() }.measure(&s, &mut EnvRng::new(1));
    /// assert_relative_eq!(noisy.u, 0.5, epsilon = 0.0); // only the position is noisy
    /// assert!((noisy.x - 1.0).abs() < 1.0);
    /// ```
    #[inline]
    pub fn measure(&self, s: &State, rng: &mut EnvRng) -> State {
        if !self.is_on() {
            return *s;
        }
        self.measure_with(s, &normals(rng))
    }

    /// [`NoiseSpec::measure`] with the normals on `fastmath` ([`normals_fast`], the same
    /// words; task version 2).
    #[inline]
    pub fn measure_fast(&self, s: &State, rng: &mut EnvRng) -> State {
        if !self.is_on() {
            return *s;
        }
        self.measure_with(s, &normals_fast(rng))
    }

    /// The measured state for the standard normals `n` (order `x, y, ψ, u, v, r`), whether
    /// or not the noise is on (all stds 0 give `*s`). No draws.
    #[inline]
    pub fn measure_with(&self, s: &State, n: &[f64; 6]) -> State {
        let [n_x, n_y, n_psi, n_u, n_v, n_r] = *n;
        State {
            x: s.x + self.pos_std_m * n_x,
            y: s.y + self.pos_std_m * n_y,
            psi: s.psi + self.heading_std_rad * n_psi,
            u: s.u + self.vel_std_m_s * n_u,
            v: s.v + self.vel_std_m_s * n_v,
            r: s.r + self.yaw_rate_std_rad_s * n_r,
        }
    }
}
