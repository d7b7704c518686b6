//! The desired velocity-tracking error relation, DVTER (SPEC §2, paper Theorem 2, eq. 15), and
//! the derivatives the controller needs (SPEC §3, paper eqs. 26-27 with their `T`).
//!
//! Everything is a function of the controller's observation ([`ControllerInput`]): tracking
//! errors `x_e, y_e`, heading `(sin psi, cos psi)`, body velocities `u, v, r` and the reference
//! derivatives. The vehicle velocity in {I} is the model kinematics `x' = u cos psi - v sin psi`,
//! `y' = u sin psi + v cos psi` (SPEC §1; an ocean current is not known to the controller).

use super::input::ControllerInput;
use crate::fastmath::tanh_sech2;

/// The DVTER gains of eq. (15): `g_x, g_y` [m/s], `h_x, h_y` [1/s], all > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DvterGains {
    /// Saturation level `g_x` [m/s].
    pub g_x: f64,
    /// Saturation level `g_y` [m/s].
    pub g_y: f64,
    /// Slope `h_x` [1/s].
    pub h_x: f64,
    /// Slope `h_y` [1/s].
    pub h_y: f64,
}

/// DVTER quantities at one instant (SPEC §2-3, eqs. 15, 26).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DesiredVelocity {
    /// Vehicle velocity `x' = u cos psi - v sin psi` [m/s] (eq. 1).
    pub x_dot: f64,
    /// Vehicle velocity `y' = u sin psi + v cos psi` [m/s] (eq. 2).
    pub y_dot: f64,
    /// `x_e' = x' - x_d'` [m/s] (eq. 9).
    pub x_e_dot: f64,
    /// `y_e' = y' - y_d'` [m/s] (eq. 10).
    pub y_e_dot: f64,
    /// `z_x = (h_x / g_x) x_e` [-].
    pub z_x: f64,
    /// `z_y = (h_y / g_y) y_e` [-].
    pub z_y: f64,
    /// `tanh(z_x)` [-].
    pub tanh_zx: f64,
    /// `tanh(z_y)` [-].
    pub tanh_zy: f64,
    /// `sech^2(z_x)` [-].
    pub sech2_zx: f64,
    /// `sech^2(z_y)` [-].
    pub sech2_zy: f64,
    /// `w_x = x_d' - g_x tanh(z_x)` [m/s]: desired inertial x-velocity.
    pub w_x: f64,
    /// `w_y = y_d' - g_y tanh(z_y)` [m/s]: desired inertial y-velocity.
    pub w_y: f64,
    /// `chi1 = h_x x_e' sech^2(z_x)` [m/s²] (eq. 27's definition).
    pub chi1: f64,
    /// `chi2 = h_y y_e' sech^2(z_y)` [m/s²].
    pub chi2: f64,
    /// Desired surge `u_d = cos psi w_x + sin psi w_y` [m/s] (eq. 15).
    pub u_d: f64,
    /// Desired sway `v_d = -sin psi w_x + cos psi w_y` [m/s] (eq. 15).
    pub v_d: f64,
    /// `u_d' = r v_d + cos psi (x_d'' - chi1) + sin psi (y_d'' - chi2)` [m/s²] (eq. 26).
    pub u_d_dot: f64,
    /// `v_d' = -r u_d - sin psi (x_d'' - chi1) + cos psi (y_d'' - chi2)` [m/s²] (eq. 26).
    pub v_d_dot: f64,
}

/// Desired velocities and their first derivatives (SPEC §2-3; paper eqs. 15 and 26):
///
/// ```text
/// w_x = x_d' - g_x tanh(h_x x_e / g_x),   w_y = y_d' - g_y tanh(h_y y_e / g_y)
/// u_d =  cos psi w_x + sin psi w_y,        v_d = -sin psi w_x + cos psi w_y
/// chi1 = h_x x_e' sech^2(z_x),             chi2 = h_y y_e' sech^2(z_y)
/// u_d' =  r v_d + cos psi (x_d'' - chi1) + sin psi (y_d'' - chi2)
/// v_d' = -r u_d - sin psi (x_d'' - chi1) + cos psi (y_d'' - chi2)
/// ```
///
/// `tanh` and `sech^2` are [`crate::fastmath::tanh_sech2`] (branch-free, within 2.5 and 4 ulp;
/// `sech^2` is 0, not NaN, for huge `|z|`). Units: m/s for `u_d, v_d`, m/s² for their
/// derivatives. Pure, no allocation.
///
/// ```
/// use auv_core::control::{desired_velocity, ControllerInput, ControllerParams};
/// use auv_core::dynamics::State;
/// use auv_core::trajectories::Line;
/// // paper case 1 at t = 0 from rest: x_e = -1, y_e = -0.5, psi = 0
/// let inp = ControllerInput::from_state(&State::default(), &Line::PAPER.eval(0.0));
/// let dv = desired_velocity(&ControllerParams::PAPER_CASE1.dvter_gains(), &inp);
/// assert!((dv.u_d - (0.5 + 2.0 * 0.25f64.tanh())).abs() < 1e-12);
/// assert!((dv.v_d - (0.25 + 2.0 * 0.125f64.tanh())).abs() < 1e-12);
/// ```
#[inline(always)]
pub fn desired_velocity(k: &DvterGains, inp: &ControllerInput) -> DesiredVelocity {
    let (s, c) = (inp.sin_psi, inp.cos_psi);
    let (u, v, r) = (inp.u, inp.v, inp.r);
    let [x_d_dot, y_d_dot] = inp.ref_v;
    let [x_d_ddot, y_d_ddot] = inp.ref_a;
    // kinematics (1)-(2) and error rates (9)-(10)
    let x_dot = u * c - v * s;
    let y_dot = u * s + v * c;
    let x_e_dot = x_dot - x_d_dot;
    let y_e_dot = y_dot - y_d_dot;
    // DVTER (15)
    let z_x = (k.h_x / k.g_x) * inp.x_e;
    let z_y = (k.h_y / k.g_y) * inp.y_e;
    let (tanh_zx, sech2_zx) = tanh_sech2(z_x);
    let (tanh_zy, sech2_zy) = tanh_sech2(z_y);
    let w_x = x_d_dot - k.g_x * tanh_zx;
    let w_y = y_d_dot - k.g_y * tanh_zy;
    let u_d = c * w_x + s * w_y;
    let v_d = -s * w_x + c * w_y;
    // (26)
    let chi1 = k.h_x * x_e_dot * sech2_zx;
    let chi2 = k.h_y * y_e_dot * sech2_zy;
    let u_d_dot = r * v_d + c * (x_d_ddot - chi1) + s * (y_d_ddot - chi2);
    let v_d_dot = -r * u_d - s * (x_d_ddot - chi1) + c * (y_d_ddot - chi2);
    DesiredVelocity {
        x_dot,
        y_dot,
        x_e_dot,
        y_e_dot,
        z_x,
        z_y,
        tanh_zx,
        tanh_zy,
        sech2_zx,
        sech2_zy,
        w_x,
        w_y,
        chi1,
        chi2,
        u_d,
        v_d,
        u_d_dot,
        v_d_dot,
    }
}

/// The second-order DVTER terms of SPEC §3 (paper eq. 27).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SecondOrderTerms {
    /// `x_e'' = u' cos psi - v' sin psi - r y' - x_d''` [m/s²].
    pub x_e_ddot: f64,
    /// `y_e'' = u' sin psi + v' cos psi + r x' - y_d''` [m/s²].
    pub y_e_ddot: f64,
    /// `chi1' = h_x sech^2(z_x) [x_e'' - (2 h_x / g_x) tanh(z_x) (x_e')^2]` [m/s³].
    pub chi1_dot: f64,
    /// `chi2' = h_y sech^2(z_y) [y_e'' - (2 h_y / g_y) tanh(z_y) (y_e')^2]` [m/s³].
    pub chi2_dot: f64,
    /// `T` of eq. (27) [m/s³]: `v_d'' = T - u_d r'`.
    pub t: f64,
}

/// `chi1', chi2'` and `T` of SPEC §3 (paper eq. 27) for given body accelerations `u_dot = u'`,
/// `v_dot = v'` [m/s²] (the controller passes its nominal-model predictions, `u'` with the
/// `tau_u` just chosen):
///
/// ```text
/// x_e'' = u' cos psi - v' sin psi - r y' - x_d''
/// y_e'' = u' sin psi + v' cos psi + r x' - y_d''
/// chi1' = h_x sech^2(z_x) [x_e'' - (2 h_x/g_x) tanh(z_x) (x_e')^2]     (same in y)
/// T = -A sin psi + B cos psi - x_d'' r cos psi - y_d'' r sin psi - u_d' r
///     + chi1 r cos psi + chi2 r sin psi + chi1' sin psi - chi2' cos psi
/// ```
///
/// with `A = x_d'''`, `B = y_d'''`. `dv` must come from [`desired_velocity`] on the same input
/// (its `tanh`, `sech^2` of `z_x, z_y` are reused).
/// Units m/s³. Pure, no allocation.
#[inline(always)]
pub fn second_order_terms(
    k: &DvterGains,
    inp: &ControllerInput,
    dv: &DesiredVelocity,
    u_dot: f64,
    v_dot: f64,
) -> SecondOrderTerms {
    let (s, c, r) = (inp.sin_psi, inp.cos_psi, inp.r);
    let [x_d_ddot, y_d_ddot] = inp.ref_a;
    let [a, b] = inp.ref_j; // A = x_d''', B = y_d'''
    let x_e_ddot = u_dot * c - v_dot * s - r * dv.y_dot - x_d_ddot;
    let y_e_ddot = u_dot * s + v_dot * c + r * dv.x_dot - y_d_ddot;
    let chi1_dot = k.h_x * dv.sech2_zx * (x_e_ddot - (2.0 * k.h_x / k.g_x) * dv.tanh_zx * dv.x_e_dot * dv.x_e_dot);
    let chi2_dot = k.h_y * dv.sech2_zy * (y_e_ddot - (2.0 * k.h_y / k.g_y) * dv.tanh_zy * dv.y_e_dot * dv.y_e_dot);
    let t = -a * s + b * c - x_d_ddot * r * c - y_d_ddot * r * s - dv.u_d_dot * r
        + dv.chi1 * r * c
        + dv.chi2 * r * s
        + chi1_dot * s
        - chi2_dot * c;
    SecondOrderTerms { x_e_ddot, y_e_ddot, chi1_dot, chi2_dot, t }
}

/// `v_d'' = T - u_d r'` (SPEC §3, paper eq. 27) [m/s²·1/s]: `t` from [`second_order_terms`],
/// `u_d` [m/s], yaw acceleration `r_dot = r'` [rad/s²].
#[inline(always)]
pub fn v_d_ddot(t: f64, u_d: f64, r_dot: f64) -> f64 {
    t - u_d * r_dot
}
