//! Actuator dynamics between the commanded and the applied inputs: an input delay of `k`
//! control steps followed by a first-order lag, per channel (`τ_u` \[N\], `τ_r` [N m]).
//!
//! - Delay: the command issued at step `n` reaches the lag at step `n + k`; before that the lag
//!   sees the zero commands "issued" before the episode. A ring buffer of fixed size
//!   [`MAX_DELAY_STEPS`] lives in the per-env state, so nothing is allocated per step.
//! - Lag: `T τ_a' = τ_d - τ_a` with the delayed command `τ_d` held over the step, discretised
//!   exactly: at the step boundaries `τ_a(t_{k+1}) = τ_d + (τ_a(t_k) - τ_d) e^{-dt/T}`, and the
//!   input applied to the plant over the step is the exact step average
//!   `τ_d + (τ_a(t_k) - τ_d) (T/dt)(1 - e^{-dt/T})`, so the impulse delivered per step is the
//!   continuous-time one. The lag starts at 0 (thrusters off). Both stay within the actuator
//!   limits when the commands do (convex combinations).
//!
//! A first-order lag is the simplest model of thruster response (Healey, Rock, Cody, Miles and
//! Brown, "Toward an improved understanding of thruster dynamics for underwater vehicles", IEEE
//! J. Oceanic Eng. 20(4), 1995, describe the richer dynamics it approximates); the delay of `k`
//! steps models communication and computation latency.

use serde::{Deserialize, Serialize};

use crate::error::{check_range, AuvError, Result};

/// Largest input delay accepted [control steps]. The ring buffer has this many slots.
pub const MAX_DELAY_STEPS: u32 = 16;

/// Largest lag time constant accepted \[s\].
pub const LAG_TAU_MAX_S: f64 = 100.0;

/// Actuator lag and delay. The default (both 0) applies the command unchanged. JSON:
/// `{"lag_tau_s": 0.2, "delay_steps": 2}`, each field optional.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuatorSpec {
    /// First-order lag time constant `T` \[s\] in `[0, 100]`; 0 = no lag.
    pub lag_tau_s: f64,
    /// Input delay `k` [control steps] in `[0, MAX_DELAY_STEPS]`; 0 = no delay.
    pub delay_steps: u32,
}

impl ActuatorSpec {
    /// Checks every field, naming it as `<prefix>.<field>` (e.g. `randomization.actuator.delay_steps`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] when `lag_tau_s` is outside `[0, 100]` or non-finite, or
    /// `delay_steps > MAX_DELAY_STEPS`.
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        check_range(&format!("{prefix}.lag_tau_s"), self.lag_tau_s, 0.0, LAG_TAU_MAX_S)?;
        if self.delay_steps > MAX_DELAY_STEPS {
            return Err(AuvError::invalid(
                format!("{prefix}.delay_steps"),
                self.delay_steps,
                format!("must be an integer in [0, {MAX_DELAY_STEPS}]"),
            ));
        }
        Ok(())
    }

    /// True when a lag or a delay is configured.
    pub fn is_on(&self) -> bool {
        self.lag_tau_s > 0.0 || self.delay_steps > 0
    }
}

/// Exact ZOH coefficients of the first-order lag with time constant `lag_tau_s > 0` \[s\] over a
/// step `dt_s` \[s\]: `(e, g) = (e^{-dt/T}, (T/dt)(1 - e^{-dt/T}))`; `e` propagates the lag state
/// between step boundaries, `g` gives the step average (see the [module docs](self)).
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::actuator::lag_coefficients;
/// let (e, g) = lag_coefficients(0.5, 0.05);
/// assert_relative_eq!(e, (-0.1f64).exp(), epsilon = 1e-15);
/// assert_relative_eq!(g, 10.0 * (1.0 - (-0.1f64).exp()), epsilon = 1e-14);
/// ```
pub fn lag_coefficients(lag_tau_s: f64, dt_s: f64) -> (f64, f64) {
    let x = dt_s / lag_tau_s;
    let one_minus_e = -(-x).exp_m1();
    ((-x).exp(), one_minus_e / x)
}

/// [`lag_coefficients`] with the `exp` and `expm1` of the pure-Rust `libm` crate (task
/// version 2: the same bits on every platform).
pub fn lag_coefficients_portable(lag_tau_s: f64, dt_s: f64) -> (f64, f64) {
    let x = dt_s / lag_tau_s;
    let one_minus_e = -libm::expm1(-x);
    (libm::exp(-x), one_minus_e / x)
}

/// Per-env actuator state (part of [`RandomizationState`](super::RandomizationState)).
/// `repr(C)` in this order, so that the lag, the head and the first slots of the ring share
/// a cache line (what a step with a short delay touches; see
/// [`RandomizationState`](super::RandomizationState)).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[repr(C)]
pub(crate) struct ActuatorState {
    /// Lag state `τ_a` at the next step boundary `[τ_u, τ_r]`.
    pub(crate) lag: [f64; 2],
    /// Index of the oldest command in `buf`, in `[0, k)`.
    pub(crate) head: u32,
    /// Ring buffer of the last `k` commands; slot `head` holds the oldest.
    pub(crate) buf: [[f64; 2]; MAX_DELAY_STEPS as usize],
}

/// The per-config constants of the actuator model for one control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ActuatorProcess {
    delay: u32,
    lag_on: bool,
    pub(crate) e: f64,
    pub(crate) g: f64,
    /// Task version 2: the lag state is flushed to 0 below [`crate::fastmath::FLUSH_TINY`]
    /// (with zero commands it decays geometrically and would become subnormal).
    pub(crate) flush: bool,
}

impl ActuatorProcess {
    /// The constants for `spec` at the period `dt_s`; with `portable` (task version 2) on
    /// `libm`, and the lag state flushed below [`crate::fastmath::FLUSH_TINY`].
    pub(crate) fn new(spec: ActuatorSpec, dt_s: f64, portable: bool) -> Self {
        let lag_on = spec.lag_tau_s > 0.0;
        let (e, g) = match (lag_on, portable) {
            (false, _) => (0.0, 0.0),
            (true, false) => lag_coefficients(spec.lag_tau_s, dt_s),
            (true, true) => lag_coefficients_portable(spec.lag_tau_s, dt_s),
        };
        ActuatorProcess { delay: spec.delay_steps.min(MAX_DELAY_STEPS), lag_on, e, g, flush: portable }
    }

    /// The delay in steps (0: none).
    pub(crate) fn delay(&self) -> u32 {
        self.delay
    }

    /// The applied input over this step for the command `cmd`, then the advance of the delay
    /// line and the lag.
    #[inline]
    pub(crate) fn apply(&self, st: &mut ActuatorState, cmd: [f64; 2]) -> [f64; 2] {
        let delayed = if self.delay == 0 {
            cmd
        } else {
            let head = st.head;
            match st.buf.get_mut(head as usize) {
                Some(slot) => {
                    let out = *slot;
                    *slot = cmd;
                    st.head = if head + 1 >= self.delay { 0 } else { head + 1 };
                    out
                }
                // unreachable: head < delay <= MAX_DELAY_STEPS = buf.len()
                None => cmd,
            }
        };
        if !self.lag_on {
            return delayed;
        }
        let mut applied = [0.0; 2];
        for ((a, x), d) in applied.iter_mut().zip(st.lag.iter_mut()).zip(delayed) {
            *a = d + (*x - d) * self.g;
            *x = d + (*x - d) * self.e;
            if self.flush {
                *x = crate::fastmath::flush_tiny(*x);
            }
        }
        applied
    }
}
