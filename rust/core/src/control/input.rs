//! [`ControllerInput`]: what a control law reads (tracking errors, heading, body velocities,
//! reference derivatives), shared by the DVTER law ([`super::dvter`]) and NFTSM/NTSMC
//! ([`super::nftsm`]) so that neither imports the other for it.

use crate::dynamics::State;
use crate::trajectories::RefPoint;

/// What the control law needs, all of it available in the env's observation: tracking errors,
/// heading as `(sin psi, cos psi)`, body velocities and the reference derivatives. The
/// controller never sees the absolute position.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerInput {
    /// `x_e = x - x_d` \[m\] (eq. 7).
    pub x_e: f64,
    /// `y_e = y - y_d` \[m\] (eq. 8).
    pub y_e: f64,
    /// `sin psi` [-].
    pub sin_psi: f64,
    /// `cos psi` [-].
    pub cos_psi: f64,
    /// Surge `u` [m/s].
    pub u: f64,
    /// Sway `v` [m/s].
    pub v: f64,
    /// Yaw rate `r` [rad/s].
    pub r: f64,
    /// Reference velocity `(x_d', y_d')` [m/s].
    pub ref_v: [f64; 2],
    /// Reference acceleration `(x_d'', y_d'')` [m/s²].
    pub ref_a: [f64; 2],
    /// Reference jerk `(x_d''', y_d''') = (A, B)` [m/s³].
    pub ref_j: [f64; 2],
}

impl ControllerInput {
    /// Builds the input from a vehicle state and the reference point at the same time
    /// (`x_e = x - x_d`, `y_e = y - y_d`, eqs. 7-8).
    #[inline]
    pub fn from_state(s: &State, r: &RefPoint) -> Self {
        let (sin_psi, cos_psi) = crate::fastmath::sin_cos(s.psi);
        ControllerInput {
            x_e: s.x - r.p[0],
            y_e: s.y - r.p[1],
            sin_psi,
            cos_psi,
            u: s.u,
            v: s.v,
            r: s.r,
            ref_v: r.v,
            ref_a: r.a,
            ref_j: r.j,
        }
    }
}
