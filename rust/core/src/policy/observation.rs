//! The observation layout as the control law's input: [`input_from_obs`] reads the first 13
//! components of an observation row (`crate::task::OBS_NAMES`) into a [`ControllerInput`].

use crate::control::ControllerInput;
use crate::task::OBS_DIM;

/// Builds the controller input from one observation row (indices of `OBS_NAMES`): errors
/// 0-1, heading as (cos, sin) 2-3, body velocities 4-6, reference derivatives 7-12.
#[inline]
pub fn input_from_obs(obs: &[f32; OBS_DIM]) -> ControllerInput {
    let o = |k: usize| obs.get(k).map_or(0.0, |x| f64::from(*x));
    ControllerInput {
        x_e: o(0),
        y_e: o(1),
        cos_psi: o(2),
        sin_psi: o(3),
        u: o(4),
        v: o(5),
        r: o(6),
        ref_v: [o(7), o(8)],
        ref_a: [o(9), o(10)],
        ref_j: [o(11), o(12)],
    }
}
