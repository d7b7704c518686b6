//! State, inputs and the derivative function of SPEC §1.

use serde::{Deserialize, Serialize};

use super::Coeffs;

/// Vehicle state. Inertial frame {I}: `x, y` \[m\], heading `psi` \[rad\] (not wrapped).
/// Body frame {B}: surge `u` and sway `v` [m/s] (velocities relative to the water when a
/// current is present), yaw rate `r` [rad/s].
///
/// The same struct holds a state derivative (each field then in units per second).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// North-like inertial position `x` \[m\].
    pub x: f64,
    /// East-like inertial position `y` \[m\].
    pub y: f64,
    /// Heading `psi` \[rad\].
    pub psi: f64,
    /// Surge velocity `u` [m/s].
    pub u: f64,
    /// Sway velocity `v` [m/s].
    pub v: f64,
    /// Yaw rate `r` [rad/s].
    pub r: f64,
}

impl State {
    /// The state as `[x, y, psi, u, v, r]`.
    #[inline]
    pub fn to_array(&self) -> [f64; 6] {
        [self.x, self.y, self.psi, self.u, self.v, self.r]
    }

    /// Builds a state from `[x, y, psi, u, v, r]`.
    #[inline]
    pub fn from_array(a: [f64; 6]) -> Self {
        let [x, y, psi, u, v, r] = a;
        State { x, y, psi, u, v, r }
    }

    /// `self + h * d`, component-wise.
    #[inline]
    pub fn add_scaled(&self, d: &State, h: f64) -> State {
        State {
            x: self.x + h * d.x,
            y: self.y + h * d.y,
            psi: self.psi + h * d.psi,
            u: self.u + h * d.u,
            v: self.v + h * d.v,
            r: self.r + h * d.r,
        }
    }

    /// True when every component is finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.x.is_finite()
            && self.y.is_finite()
            && self.psi.is_finite()
            && self.u.is_finite()
            && self.v.is_finite()
            && self.r.is_finite()
    }
}

/// Control input: surge thrust `tau_u` \[N\] and yaw moment `tau_r` [N m]. No sway input.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Input {
    /// Surge thrust \[N\].
    pub tau_u: f64,
    /// Yaw moment [N m].
    pub tau_r: f64,
}

/// What the surrounding water does to the vehicle during one integration step.
///
/// `d_u, d_v, d_r` are disturbance accelerations added to `u', v', r'` (SPEC §1; the paper's
/// robustness case is `d_u = 0.7, d_r = 0.45`). `vc_x, vc_y` is an irrotational ocean current
/// in {I} [m/s]: `u, v` are then velocities relative to the water and the current is added to
/// the kinematics, `x' = u cos ψ - v sin ψ + Vc_x` (Fossen 2021, §10.3, constant irrotational
/// current; the relative-velocity dynamics keep the form of eqs. 4-6).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Medium {
    /// Surge disturbance acceleration [m/s²].
    pub d_u: f64,
    /// Sway disturbance acceleration [m/s²].
    pub d_v: f64,
    /// Yaw disturbance acceleration [rad/s²].
    pub d_r: f64,
    /// Current velocity along inertial x [m/s].
    pub vc_x: f64,
    /// Current velocity along inertial y [m/s].
    pub vc_y: f64,
}

/// The state derivative of SPEC §1 (paper eqs. 1-6 with disturbances):
///
/// `x' = u cos ψ - v sin ψ + Vc_x`, `y' = u sin ψ + v cos ψ + Vc_y`, `ψ' = r`,
/// `u' = M1 (Xu u + a23 v r + τu) + d_u`, `v' = M2 (Yv v + a13 u r) + d_v`,
/// `r' = M3 (Nr r + a12 u v + τr) + d_r`.
///
/// `(sin ψ, cos ψ)` is passed in so batched callers can supply a vectorised evaluation.
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::dynamics::{derivative, Input, Medium, ModelParams, State};
/// let c = ModelParams::PAPER.coeffs();
/// let s = State { u: 1.0, ..State::default() };
/// let d = derivative(&c, &s, 0.0, 1.0, &Input { tau_u: 8.8065, tau_r: 0.0 }, &Medium::default());
/// assert_relative_eq!(d.u, 0.0, epsilon = 1e-12); // thrust balances damping
/// assert_relative_eq!(d.x, 1.0, epsilon = 1e-12);
/// ```
#[inline(always)]
pub fn derivative(c: &Coeffs, s: &State, sin_psi: f64, cos_psi: f64, tau: &Input, w: &Medium) -> State {
    State {
        x: s.u * cos_psi - s.v * sin_psi + w.vc_x,
        y: s.u * sin_psi + s.v * cos_psi + w.vc_y,
        psi: s.r,
        u: c.m1 * (c.xu * s.u + c.a23 * s.v * s.r + tau.tau_u) + w.d_u,
        v: c.m2 * (c.yv * s.v + c.a13 * s.u * s.r) + w.d_v,
        r: c.m3 * (c.nr * s.r + c.a12 * s.u * s.v + tau.tau_r) + w.d_r,
    }
}
