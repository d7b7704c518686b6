//! The NFTSM controller (SPEC §4; paper Theorem 3, eqs. 24-25, 28-31) and, with
//! `alpha1 = alpha2 = 0`, the NTSMC baseline (SPEC §5).

use super::dvter::{desired_velocity, second_order_terms};
use super::input::ControllerInput;
use super::params::ControllerParams;
use super::{abs_pow_with, sig_with, CheckedPow, PowMode};
use crate::dynamics::Coeffs;

/// Controller memory, explicit and reset per episode: the integral `u~_e` of SPEC §4
/// (`u~_e = u~_e(0) + integral_0^t u_e dt`) and diagnostics. Start an episode with
/// [`ControllerMemory::new`] (`u~_e = u~_e(0)`); `Default` is all zeros (`u~_e = 0`).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControllerMemory {
    /// The integral `u~_e` \[m\].
    pub ue_int: f64,
    /// Number of control evaluations (since reset) at which the denominator guard engaged.
    pub guard_count: u64,
    /// Number of control periods advanced since reset.
    pub steps: u64,
}

impl ControllerMemory {
    /// Fresh memory: `u~_e = u~_e(0) = p.ue_int0`, counters at zero.
    #[inline]
    pub fn new(p: &ControllerParams) -> Self {
        ControllerMemory { ue_int: p.ue_int0, guard_count: 0, steps: 0 }
    }

    /// Resets to [`ControllerMemory::new`] (start of an episode).
    #[inline]
    pub fn reset(&mut self, p: &ControllerParams) {
        *self = ControllerMemory::new(p);
    }

    /// Advances the memory over one control period of `dt` \[s\] after `out` was applied
    /// (zero-order hold): forward Euler on the integral, `u~_e <- u~_e + u_e dt`, with the
    /// `u_e` evaluated at the start of the period (the one in `out`); counts the period in
    /// `steps` and, when `out.guard_active`, in `guard_count`.
    #[inline]
    pub fn advance(&mut self, out: &ControlOutput, dt: f64) {
        self.ue_int += out.u_e * dt;
        self.steps += 1;
        if out.guard_active {
            self.guard_count += 1;
        }
    }
}

/// The raw (unsaturated) command and diagnostics of one evaluation of [`control`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Surge thrust `tau_u` \[N\].
    pub tau_u: f64,
    /// Yaw moment `tau_r` [N m].
    pub tau_r: f64,
    /// Desired surge `u_d` [m/s] (eq. 15).
    pub u_d: f64,
    /// Desired sway `v_d` [m/s] (eq. 15).
    pub v_d: f64,
    /// `u_e = u - u_d` [m/s] (eq. 11).
    pub u_e: f64,
    /// `v_e = v - v_d` [m/s] (eq. 12).
    pub v_e: f64,
    /// `v_e' = M2 (Yv v + a13 u r) - v_d'` [m/s²] (eq. 14, nominal model).
    pub ve_dot: f64,
    /// Surface `S1` \[m\] (eq. 28).
    pub s1: f64,
    /// Surface `S2` [m/s] (eq. 29).
    pub s2: f64,
    /// The raw `tau_r` denominator `u_d + M2 a13 u` [m/s] before the guard.
    pub den: f64,
    /// True when `|u_d + M2 a13 u| < den_min` and the guard clamped it.
    pub guard_active: bool,
}

/// One evaluation of the NFTSM law (SPEC §4; paper eqs. 24-25 in the nonsingular form derived
/// from eqs. 30-31, erratum 1 of SPEC §7), or NTSMC when `alpha1 = alpha2 = 0` (SPEC §5).
///
/// `c`: the **nominal** model coefficients (the controller always uses the nominal model),
/// `p`: parameters, `mem`: memory holding `u~_e`, `inp`: the observation. Returns the raw
/// (unsaturated) `tau_u` \[N\], `tau_r` [N m] and diagnostics. Pure; does not allocate.
///
/// ```text
/// u_e = u - u_d,  v_e = v - v_d,  v_e' = M2 (Yv v + a13 u r) - v_d'
/// S1 = u~_e + alpha1 sig^gamma1(u~_e) + beta1 sig^gamma2(u_e)                        (28)
/// S2 = v_e  + alpha2 sig^gamma1(v_e)  + beta2 sig^gamma2(v_e')                       (29)
/// G1 = 1 + alpha1 gamma1 |u~_e|^(gamma1-1),   G2 = 1 + alpha2 gamma1 |v_e|^(gamma1-1)
/// tau_u = (1/M1)[u_d' - (G1/(beta1 gamma2)) sig^(2-gamma2)(u_e) - k1 sat(S1) - l1 S1]
///         - Xu u - a23 v r
/// u' = M1 (Xu u + a23 v r + tau_u),  v' = M2 (Yv v + a13 u r)      (model predictions)
/// T from u', v' (SPEC §3)
/// tau_r = [-(G2/(beta2 gamma2)) sig^(2-gamma2)(v_e') - k2 sat(S2) - l2 S2
///          - M2 (Yv v' + a13 u' r) + T] / [M3 den] - Nr r - a12 u v
/// ```
///
/// Denominator guard (SPEC §4): `den = u_d + M2 a13 u`; when `|den| < den_min` it is replaced
/// by `den_min` with the sign of `den` (`+` for `den = 0`) and `guard_active` is set.
///
/// All exponents applied to signals are positive (`gamma1, gamma2 > 1`, `gamma1 - 1 > 0`,
/// `2 - gamma2 in (0, 1)`) and [`super::sig`], [`super::abs_pow`] return 0 at 0, so the output is finite
/// for finite inputs of physical magnitude (no negative power, no division by a signal other
/// than the guarded `den`).
///
/// Evaluation: `|x|^a`, `tanh` and `sech^2` are [`crate::fastmath`]'s `pow` and `tanh_sech2`
/// (within 1.5, 2.5 and 4 ulp); the fast terms share their power with `G1, G2`
/// (`sig^gamma1(x) = x |x|^(gamma1 - 1)`), and the divisions by constants (`beta gamma2`,
/// `phi`, `M1`, `g_x`, `g_y`) are products with their reciprocals, so the only division by a
/// signal is the guarded one. The batched controller ([`crate::policy::BaselinePolicy::act_lanes`])
/// runs this same law, vectorised, and takes bit-identical decisions.
#[inline]
pub fn control(c: &Coeffs, p: &ControllerParams, mem: &ControllerMemory, inp: &ControllerInput) -> ControlOutput {
    control_with::<CheckedPow>(c, p, mem.ue_int, inp, &mut false)
}

/// [`control`] with the integral `u~_e = ue_int` and `|x|^a` through `P`: with
/// [`super::FastPow`], branch-free (the guard and every `x = 0` case are selects), so a loop
/// over envs vectorises; `out_of_range` is set when a power fell outside the fast kernel's
/// range (the caller then redoes the evaluation with [`CheckedPow`], i.e. [`control`]).
#[inline(always)]
pub(crate) fn control_with<P: PowMode>(
    c: &Coeffs,
    p: &ControllerParams,
    ue_int: f64,
    inp: &ControllerInput,
    out_of_range: &mut bool,
) -> ControlOutput {
    let oor = out_of_range;
    let sig = |x: f64, a: f64, oor: &mut bool| sig_with::<P>(x, a, oor);
    let abs_pow = |x: f64, a: f64, oor: &mut bool| abs_pow_with::<P>(x, a, oor);
    let (u, v, r) = (inp.u, inp.v, inp.r);
    let (gamma1, gamma2) = (p.gamma1, p.gamma2);
    let k = p.dvter_gains();
    let dv = desired_velocity(&k, inp);
    let (u_d, v_d) = (dv.u_d, dv.v_d);

    // errors (11)-(12), (14)
    let u_e = u - u_d;
    let v_e = v - v_d;
    let v_dot_model = c.m2 * (c.yv * v + c.a13 * u * r);
    let ve_dot = v_dot_model - dv.v_d_dot;

    // surfaces (28)-(29)
    // the fast terms share their power with G1, G2: sig^gamma1(x) = x |x|^(gamma1 - 1)
    let pu = abs_pow(ue_int, gamma1 - 1.0, oor);
    let pv = abs_pow(v_e, gamma1 - 1.0, oor);
    let sig_gamma1 = |x: f64, pow_m1: f64| if x == 0.0 { 0.0 } else { x * pow_m1 };
    let s1 = ue_int + p.alpha1 * sig_gamma1(ue_int, pu) + p.beta1 * sig(u_e, gamma2, oor);
    let s2 = v_e + p.alpha2 * sig_gamma1(v_e, pv) + p.beta2 * sig(ve_dot, gamma2, oor);
    let g1 = 1.0 + p.alpha1 * gamma1 * pu;
    let g2 = 1.0 + p.alpha2 * gamma1 * pv;

    // surge law: u_e' = -(G1/(beta1 gamma2)) sig^(2-gamma2)(u_e) - k1 sat(S1) - l1 S1; the
    // divisions by constants are products with their reciprocals (the vectorised law then
    // needs only the divider for `den`)
    let (inv_b1g2, inv_b2g2, inv_phi, inv_m1) =
        (1.0 / (p.beta1 * gamma2), 1.0 / (p.beta2 * gamma2), 1.0 / p.phi, 1.0 / c.m1);
    let sat = |s: f64| (s * inv_phi).clamp(-1.0, 1.0);
    let ue_dot_cmd = -(g1 * inv_b1g2) * sig(u_e, 2.0 - gamma2, oor) - p.k1 * sat(s1) - p.l1 * s1;
    let tau_u = (dv.u_d_dot + ue_dot_cmd) * inv_m1 - c.xu * u - c.a23 * v * r;

    // model predictions u', v' with this tau_u, then T (order of SPEC §3)
    let u_dot = c.m1 * (c.xu * u + c.a23 * v * r + tau_u);
    let v_dot = v_dot_model;
    let sot = second_order_terms(&k, inp, &dv, u_dot, v_dot);

    // yaw law: v_e'' = -(G2/(beta2 gamma2)) sig^(2-gamma2)(v_e') - k2 sat(S2) - l2 S2
    let ve_ddot_cmd = -(g2 * inv_b2g2) * sig(ve_dot, 2.0 - gamma2, oor) - p.k2 * sat(s2) - p.l2 * s2;
    let den = u_d + c.m2 * c.a13 * u;
    let guard_active = den.abs() < p.den_min;
    let den_used = if guard_active { p.den_min.copysign(if den == 0.0 { 1.0 } else { den }) } else { den };
    let tau_r = (ve_ddot_cmd - c.m2 * (c.yv * v_dot + c.a13 * u_dot * r) + sot.t) / (c.m3 * den_used)
        - c.nr * r
        - c.a12 * u * v;

    ControlOutput { tau_u, tau_r, u_d, v_d, u_e, v_e, ve_dot, s1, s2, den, guard_active }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{abs_pow, sat, sig};
    use crate::dynamics::{derivative, Input, Medium, ModelParams, State};
    use crate::trajectories::{Circle, Line};

    /// On the nominal model the commanded `u_e'` and `v_e''` are realised exactly: check
    /// `S1' = beta1 gamma2 |u_e|^(gamma2-1) (-k1 sat(S1) - l1 S1)` through `u'` and `v_e''`
    /// against the law via a direct evaluation of the model accelerations.
    #[test]
    fn laws_realise_the_reaching_dynamics_on_the_nominal_model() {
        let c = ModelParams::PAPER.coeffs();
        let p = ControllerParams::PAPER_CASE2;
        let mem = ControllerMemory { ue_int: 0.03, ..ControllerMemory::new(&p) };
        let s = State { x: 0.2, y: -0.4, psi: 0.7, u: 0.6, v: -0.1, r: 0.3 };
        let rp = Circle::PAPER.eval(1.3);
        let inp = ControllerInput::from_state(&s, &rp);
        let out = control(&c, &p, &mem, &inp);
        let d = derivative(
            &c,
            &s,
            inp.sin_psi,
            inp.cos_psi,
            &Input { tau_u: out.tau_u, tau_r: out.tau_r },
            &Medium::default(),
        );
        let dv = desired_velocity(&p.dvter_gains(), &inp);
        let g1 = 1.0 + p.alpha1 * p.gamma1 * abs_pow(mem.ue_int, p.gamma1 - 1.0);
        let want = dv.u_d_dot
            - (g1 / (p.beta1 * p.gamma2)) * sig(out.u_e, 2.0 - p.gamma2)
            - p.k1 * sat(out.s1, p.phi)
            - p.l1 * out.s1;
        assert!((d.u - want).abs() < 1e-12, "u' = {} want {}", d.u, want);
        assert!(!out.guard_active);
    }

    #[test]
    fn guard_clamps_and_keeps_sign() {
        let c = ModelParams::PAPER.coeffs();
        let p = ControllerParams::PAPER_CASE1;
        // facing away from the line: u_d < 0
        let s = State { psi: std::f64::consts::PI, ..State::default() };
        let inp = ControllerInput::from_state(&s, &Line::PAPER.eval(0.0));
        let out = control(&c, &p, &ControllerMemory::new(&p), &inp);
        assert!(out.u_d < 0.0 && out.tau_r.is_finite() && out.tau_u.is_finite());
        // exactly zero denominator
        let mut inp0 = inp;
        inp0.u = -out.u_d / (c.m2 * c.a13);
        let out0 = control(&c, &p, &ControllerMemory::new(&p), &inp0);
        assert!(out0.den.abs() < 1e-12 && out0.guard_active && out0.tau_r.is_finite());
    }
}
