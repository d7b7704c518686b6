//! Fixed-step classical Runge-Kutta (RK4) with the input and the medium held over the step.

use super::{derivative, Coeffs, Input, Medium, State};

/// One classical RK4 step of length `h` \[s\] (Hairer, Nørsett & Wanner, *Solving ODEs I*,
/// §II.1, eq. 1.8), inputs held constant (zero-order hold). The heading's sine and cosine
/// are [`crate::fastmath::sin_cos`] (< 1 ulp), as in the env's step.
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::dynamics::{rk4_step, Input, Medium, ModelParams, State};
/// let c = ModelParams::PAPER.coeffs();
/// let s0 = State { u: 1.0, ..State::default() };
/// let s1 = rk4_step(&c, &s0, &Input::default(), &Medium::default(), 0.01);
/// // free surge decay u(t) = exp(Xu M1 t)
/// assert_relative_eq!(s1.u, (c.xu * c.m1 * 0.01).exp(), epsilon = 1e-12);
/// ```
#[inline(always)]
pub fn rk4_step(c: &Coeffs, s: &State, tau: &Input, w: &Medium, h: f64) -> State {
    let (sn, cs) = crate::fastmath::sin_cos(s.psi);
    rk4_step_with(c, s, sn, cs, tau, w, h, crate::fastmath::sin_cos).0
}

/// [`rk4_step`] with `(sin psi, cos psi)` of the initial state given and the sine/cosine of
/// the stages supplied by the caller, which also gets `(sin, cos)` of the final heading back:
/// `(s(t + h), sin psi(t + h), cos psi(t + h))`. The batch passes a vectorised evaluation of
/// the same function (`crate::fastmath`) and reuses the returned pair for the observation and
/// for the next step's first stage. This is the only implementation of the integrator.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn rk4_step_with(
    c: &Coeffs,
    s: &State,
    sin_psi: f64,
    cos_psi: f64,
    tau: &Input,
    w: &Medium,
    h: f64,
    mut sin_cos: impl FnMut(f64) -> (f64, f64),
) -> (State, f64, f64) {
    let k1 = derivative(c, s, sin_psi, cos_psi, tau, w);
    let s2 = s.add_scaled(&k1, 0.5 * h);
    let (sn2, cs2) = sin_cos(s2.psi);
    let k2 = derivative(c, &s2, sn2, cs2, tau, w);
    let s3 = s.add_scaled(&k2, 0.5 * h);
    let (sn3, cs3) = sin_cos(s3.psi);
    let k3 = derivative(c, &s3, sn3, cs3, tau, w);
    let s4 = s.add_scaled(&k3, h);
    let (sn4, cs4) = sin_cos(s4.psi);
    let k4 = derivative(c, &s4, sn4, cs4, tau, w);
    let h6 = h / 6.0;
    let out = State {
        x: s.x + h6 * (k1.x + 2.0 * k2.x + 2.0 * k3.x + k4.x),
        y: s.y + h6 * (k1.y + 2.0 * k2.y + 2.0 * k3.y + k4.y),
        psi: s.psi + h6 * (k1.psi + 2.0 * k2.psi + 2.0 * k3.psi + k4.psi),
        u: s.u + h6 * (k1.u + 2.0 * k2.u + 2.0 * k3.u + k4.u),
        v: s.v + h6 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v),
        r: s.r + h6 * (k1.r + 2.0 * k2.r + 2.0 * k3.r + k4.r),
    };
    let (sn, cs) = sin_cos(out.psi);
    (out, sn, cs)
}

/// Advances `s` by `dt` \[s\] in `substeps` equal RK4 steps, inputs held (zero-order hold over
/// the control period). `substeps == 0` is treated as 1.
#[inline]
pub fn integrate(c: &Coeffs, s: &State, tau: &Input, w: &Medium, dt: f64, substeps: u32) -> State {
    let n = substeps.max(1);
    let h = dt / f64::from(n);
    let mut out = *s;
    for _ in 0..n {
        out = rk4_step(c, &out, tau, w, h);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::ModelParams;

    fn kinetic_energy(p: &ModelParams, s: &State) -> f64 {
        0.5 * ((p.m_kg - p.xu_dot_kg) * s.u * s.u
            + (p.m_kg - p.yv_dot_kg) * s.v * s.v
            + (p.iz_kgm2 - p.nr_dot_kgm2) * s.r * s.r)
    }

    #[test]
    fn rk4_is_fourth_order() {
        let c = ModelParams::PAPER.coeffs();
        let s0 = State { x: 0.0, y: 0.0, psi: 0.3, u: 1.0, v: -0.2, r: 0.5 };
        let tau = Input { tau_u: 20.0, tau_r: 3.0 };
        let w = Medium { d_u: 0.7, d_r: 0.45, ..Medium::default() };
        let reference = integrate(&c, &s0, &tau, &w, 2.0, 4096);
        let err = |n: u32| {
            let s = integrate(&c, &s0, &tau, &w, 2.0, n);
            (s.x - reference.x).abs() + (s.y - reference.y).abs() + (s.psi - reference.psi).abs()
        };
        let (e1, e2) = (err(20), err(40));
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.3, "observed order {order} (errors {e1:e} {e2:e})");
    }

    #[test]
    fn unforced_motion_loses_kinetic_energy() {
        // Without input the only non-conservative term is linear damping: dE/dt = Xu u² + Yv v²
        // + Nr r² <= 0 (the Coriolis terms a23, a13, a12 do no work).
        let p = ModelParams::PAPER;
        let c = p.coeffs();
        let mut s = State { x: 0.0, y: 0.0, psi: 0.0, u: 1.5, v: 0.8, r: -1.2 };
        let mut e = kinetic_energy(&p, &s);
        for _ in 0..2000 {
            s = rk4_step(&c, &s, &Input::default(), &Medium::default(), 0.01);
            let e_next = kinetic_energy(&p, &s);
            assert!(e_next <= e * (1.0 + 1e-12), "energy grew from {e} to {e_next}");
            e = e_next;
        }
    }

    #[test]
    fn current_drifts_the_vehicle() {
        let c = ModelParams::PAPER.coeffs();
        let w = Medium { vc_x: 0.3, vc_y: -0.1, ..Medium::default() };
        let s = integrate(&c, &State::default(), &Input::default(), &w, 10.0, 100);
        assert!((s.x - 3.0).abs() < 1e-9 && (s.y + 1.0).abs() < 1e-9);
    }
}
