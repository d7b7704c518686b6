//! The paper's controllers (SPEC §2-5; Wang & Du 2024, eqs. 15-31): the DVTER desired-velocity
//! law, the nonsingular fast terminal sliding-mode controller (NFTSM) and its baseline NTSMC,
//! plus a closed-loop simulator for reproducing the paper's cases (SPEC §6).
//!
//! - [`input`]: [`ControllerInput`], what every law reads (errors, heading, velocities,
//!   reference derivatives).
//! - [`dvter`]: desired velocities `u_d, v_d` (eq. 15) and their derivatives `u_d', v_d'`
//!   (eq. 26), `v_d'' = T - u_d r'` (eq. 27, SPEC §3).
//! - [`params`]: [`ControllerParams`] with the paper's cases and validation (SPEC §4, §6).
//! - [`nftsm`]: the sliding surfaces `S1, S2` (eqs. 28-29) and the control laws for `tau_u`,
//!   `tau_r` in the nonsingular form of SPEC §4 ([`control`]), with the controller memory
//!   `u~_e` ([`ControllerMemory`]).
//! - [`closed_loop`]: [`simulate`] (SPEC §6 protocol) and [`convergence_time`].
//!
//! The laws know no observation layout, batch or policy: the adaptor from the observation to
//! these laws is [`crate::policy`], one layer up.
//!
//! **NTSMC reading.** The paper's baseline, the NTSMC of its ref. \[21\] (Elmokadem et al. 2017),
//! is not printed in the paper. Following SPEC §5 it is defined here as the same surfaces and
//! laws with the fast terms removed, `alpha1 = alpha2 = 0` ([`ControllerParams::ntsmc`]). Every
//! surface parameter is configurable so other readings of \[21\] can be set up.
//!
//! Notation (SPEC, "Notation"): `sig^a(x) = |x|^a sign(x)` ([`sig`]) and
//! `sat(S) = clamp(S/phi, -1, 1)` ([`sat`], Remark 3), which replaces `sign(S)` everywhere.

pub mod closed_loop;
pub mod dvter;
pub mod input;
pub mod nftsm;
pub mod params;

use crate::fastmath;

pub use closed_loop::{convergence_time, simulate, simulate_interruptible, Trace};
pub use dvter::{desired_velocity, second_order_terms, v_d_ddot, DesiredVelocity, DvterGains, SecondOrderTerms};
pub use input::ControllerInput;
pub use nftsm::{control, ControlOutput, ControllerMemory};
pub use params::ControllerParams;

/// `sig^a(x) = |x|^a sign(x)` (SPEC "Notation"; the paper's `x^(p/q)` for odd `p, q`).
///
/// Defined as 0 at `x = 0` (both zeros) for every `a > 0` (`0^a = 0`), so no `0 * inf` can
/// arise; the exponents used by the controllers are `gamma1, gamma2 > 1` and
/// `2 - gamma2 in (0, 1)`. `|x|^a` is [`crate::fastmath::pow`] (within 1.5 ulp; branch-free on
/// its fast range, `std`'s `powf` beyond), the same function in the scalar and the batched
/// controller, so both take bit-identical decisions.
///
/// ```
/// use auv_core::control::sig;
/// assert_eq!(sig(-8.0, 1.0 / 3.0), -2.0);
/// assert_eq!(sig(0.0, 1.0 / 3.0), 0.0);
/// ```
#[inline(always)]
pub fn sig(x: f64, a: f64) -> f64 {
    sig_with::<CheckedPow>(x, a, &mut false)
}

/// `|x|^a` for the derivative factors `|x|^(gamma1 - 1)` of SPEC §4 (never negative; 0 at
/// `x = 0` for `a > 0`). [`crate::fastmath::pow`], as in [`sig`].
#[inline(always)]
pub fn abs_pow(x: f64, a: f64) -> f64 {
    abs_pow_with::<CheckedPow>(x, a, &mut false)
}

/// How the control law evaluates `|x|^a`: the vectorised controller runs [`FastPow`] and, if
/// an argument fell outside the fast range, redoes its chunk with [`CheckedPow`] (the
/// reference; equal to `FastPow` wherever that is in range).
pub(crate) trait PowMode {
    /// `x^a` for `x >= 0`, `a > 0`; sets `out_of_range` when the fast kernel is not valid.
    fn pow(x: f64, a: f64, out_of_range: &mut bool) -> f64;
}

/// [`crate::fastmath::pow_fast`], recording arguments outside [`crate::fastmath::pow_in_range`].
pub(crate) struct FastPow;
/// [`crate::fastmath::pow`].
pub(crate) struct CheckedPow;

impl PowMode for FastPow {
    #[inline(always)]
    fn pow(x: f64, a: f64, out_of_range: &mut bool) -> f64 {
        *out_of_range |= !fastmath::pow_in_range(x, a);
        fastmath::pow_fast(x, a)
    }
}

impl PowMode for CheckedPow {
    #[inline(always)]
    fn pow(x: f64, a: f64, _: &mut bool) -> f64 {
        fastmath::pow(x, a)
    }
}

/// [`sig`] through `P` (a select, not a branch, at `x = 0`).
#[inline(always)]
pub(crate) fn sig_with<P: PowMode>(x: f64, a: f64, out_of_range: &mut bool) -> f64 {
    let v = P::pow(x.abs(), a, out_of_range).copysign(x);
    if x == 0.0 {
        0.0
    } else {
        v
    }
}

/// [`abs_pow`] through `P` (`P::pow(0, a) = 0`).
#[inline(always)]
pub(crate) fn abs_pow_with<P: PowMode>(x: f64, a: f64, out_of_range: &mut bool) -> f64 {
    P::pow(x.abs(), a, out_of_range)
}

/// Boundary-layer saturation `sat(S) = clamp(S/phi, -1, 1)` (paper Remark 3, SPEC "Notation"),
/// `phi > 0` [same units as `S`]. A NaN `S` gives NaN.
///
/// ```
/// use auv_core::control::sat;
/// assert_eq!(sat(0.005, 0.01), 0.5);
/// assert_eq!(sat(-3.0, 0.01), -1.0);
/// ```
#[inline(always)]
pub fn sat(s: f64, phi: f64) -> f64 {
    (s / phi).clamp(-1.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_and_abs_pow_are_finite_at_zero() {
        for a in [1.0 / 3.0, 4.0 / 3.0, 5.0 / 3.0, 7.0 / 3.0] {
            assert_eq!(sig(0.0, a), 0.0);
            assert_eq!(sig(-0.0, a), 0.0);
            assert_eq!(abs_pow(0.0, a), 0.0);
            assert!((sig(-2.0, a) + 2f64.powf(a)).abs() < 1e-15);
            assert!((abs_pow(-2.0, a) - 2f64.powf(a)).abs() < 1e-15);
        }
        // NaN in, NaN out (as with `powf`); infinities through `powf`
        assert!(sig(f64::NAN, 1.0 / 3.0).is_nan() && abs_pow(f64::NAN, 4.0 / 3.0).is_nan());
        assert_eq!(sig(f64::NEG_INFINITY, 5.0 / 3.0), f64::NEG_INFINITY);
        assert_eq!(abs_pow(f64::NEG_INFINITY, 4.0 / 3.0), f64::INFINITY);
        // odd roots of negative numbers and subnormals
        assert_eq!(sig(-5e-324, 1.0 / 3.0), -(5e-324f64.powf(1.0 / 3.0)));
        assert_eq!(sig(-1e-310, 5.0 / 3.0), -(1e-310f64.powf(5.0 / 3.0)));
        assert_eq!(sat(0.0, 0.01), 0.0);
        assert_eq!(sat(1.0, 0.01), 1.0);
    }
}
