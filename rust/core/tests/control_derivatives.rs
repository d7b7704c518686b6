//! Test 1: the analytic DVTER derivatives of SPEC §3 (paper eqs. 26-27) against central finite
//! differences along simulated closed-loop runs.
//!
//! Two checks:
//! - *local*: at states sampled from closed-loop runs, the plant (nominal, undisturbed) is
//!   propagated by `±h` with the controller's command held (exactly the zero-order hold of the
//!   simulator), and `u_d, v_d, v_d'` evaluated there are differenced centrally. This isolates
//!   the identities from the input jumps at the sample instants, so the tolerance is tight
//!   (`1e-6 (1 + |analytic|)`, with `h = 1e-5`: truncation `O(h^2) ~ 1e-10` times the third
//!   derivative, which reaches ~1e2 at t = 0; rounding `~1e-11`).
//! - *recorded*: central differences of `u_d, v_d` over a recorded run at `dt = 1e-4`
//!   (the inputs jump at each sample, so `u_d''` jumps: error `O(dt)`, tolerance
//!   `2e-3 (1 + |analytic|)`).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::control::{
    control, desired_velocity, second_order_terms, simulate, v_d_ddot, ControllerInput, ControllerMemory,
    ControllerParams,
};
use auv_core::dynamics::{derivative, rk4_step, Input, Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};

fn check_local(p: &ControllerParams, traj: &Trajectory, init: State, horizon: f64) -> usize {
    let m = ModelParams::PAPER;
    let c = m.coeffs();
    let w = Medium::default();
    let k = p.dvter_gains();
    let tr = simulate(&m, &m, p, traj, &w, init, 1e-3, horizon, None, 37).unwrap();
    let h = 1e-5;
    let mut worst: f64 = 0.0;
    for i in 0..tr.len() {
        let t = tr.t[i];
        let s = State { x: tr.x[i], y: tr.y[i], psi: tr.psi[i], u: tr.u[i], v: tr.v[i], r: tr.r[i] };
        let mem = ControllerMemory { ue_int: tr.ue_int[i], ..ControllerMemory::new(p) };
        let inp = ControllerInput::from_state(&s, &traj.eval(t));
        let out = control(&c, p, &mem, &inp);
        let tau = Input { tau_u: out.tau_u, tau_r: out.tau_r };
        let dv = desired_velocity(&k, &inp);
        // true accelerations of the nominal undisturbed plant under the held command
        let d = derivative(&c, &s, inp.sin_psi, inp.cos_psi, &tau, &w);
        // the controller's model prediction of u', v' coincides with the plant here
        let u_dot_model = c.m1 * (c.xu * s.u + c.a23 * s.v * s.r + out.tau_u);
        let v_dot_model = c.m2 * (c.yv * s.v + c.a13 * s.u * s.r);
        assert!((u_dot_model - d.u).abs() < 1e-12 && (v_dot_model - d.v).abs() < 1e-12);
        let sot = second_order_terms(&k, &inp, &dv, d.u, d.v);
        let vdd = v_d_ddot(sot.t, dv.u_d, d.r);
        let at = |hh: f64| {
            let sh = rk4_step(&c, &s, &tau, &w, hh);
            desired_velocity(&k, &ControllerInput::from_state(&sh, &traj.eval(t + hh)))
        };
        let (fp, fm) = (at(h), at(-h));
        let checks = [
            ("u_d'", (fp.u_d - fm.u_d) / (2.0 * h), dv.u_d_dot),
            ("v_d'", (fp.v_d - fm.v_d) / (2.0 * h), dv.v_d_dot),
            ("v_d''", (fp.v_d_dot - fm.v_d_dot) / (2.0 * h), vdd),
            ("chi1'", (fp.chi1 - fm.chi1) / (2.0 * h), sot.chi1_dot),
            ("chi2'", (fp.chi2 - fm.chi2) / (2.0 * h), sot.chi2_dot),
            ("x_e''", (fp.x_e_dot - fm.x_e_dot) / (2.0 * h), sot.x_e_ddot),
            ("y_e''", (fp.y_e_dot - fm.y_e_dot) / (2.0 * h), sot.y_e_ddot),
        ];
        for (name, fd, an) in checks {
            let err = (fd - an).abs() / (1.0 + an.abs());
            worst = worst.max(err);
            assert!(err < 1e-6, "{name} at t = {t}: finite difference {fd} vs analytic {an}");
        }
    }
    println!("local check: {} samples, worst relative error {worst:.2e}", tr.len());
    tr.len()
}

#[test]
fn analytic_derivatives_match_local_finite_differences_case1() {
    let n = check_local(&ControllerParams::PAPER_CASE1, &Trajectory::Line(Line::PAPER), State::default(), 10.0);
    assert!(n > 200);
}

#[test]
fn analytic_derivatives_match_local_finite_differences_case2() {
    let n = check_local(&ControllerParams::PAPER_CASE2, &Trajectory::Circle(Circle::PAPER), State::default(), 10.0);
    assert!(n > 200);
}

#[test]
fn analytic_derivatives_match_local_finite_differences_off_nominal_start() {
    // a start with large errors and a rotating vehicle, NTSMC
    let init = State { x: -1.5, y: 2.0, psi: 0.6, u: 0.3, v: -0.2, r: 0.4 };
    let p = ControllerParams::PAPER_CASE2.ntsmc();
    check_local(&p, &Trajectory::Circle(Circle { radius_m: 3.0, omega_rad_s: 0.3, ..Circle::PAPER }), init, 6.0);
}

#[test]
fn analytic_first_derivatives_match_recorded_signals() {
    let m = ModelParams::PAPER;
    let p = ControllerParams::PAPER_CASE2;
    let traj = Trajectory::Circle(Circle::PAPER);
    let k = p.dvter_gains();
    let dt = 1e-4;
    let tr = simulate(&m, &m, &p, &traj, &Medium::default(), State::default(), dt, 3.0, None, 1).unwrap();
    let mut worst: f64 = 0.0;
    for i in (1..tr.len() - 1).step_by(7) {
        let s = State { x: tr.x[i], y: tr.y[i], psi: tr.psi[i], u: tr.u[i], v: tr.v[i], r: tr.r[i] };
        let dv = desired_velocity(&k, &ControllerInput::from_state(&s, &traj.eval(tr.t[i])));
        let fd_u = (tr.u_d[i + 1] - tr.u_d[i - 1]) / (2.0 * dt);
        let fd_v = (tr.v_d[i + 1] - tr.v_d[i - 1]) / (2.0 * dt);
        for (name, fd, an) in [("u_d'", fd_u, dv.u_d_dot), ("v_d'", fd_v, dv.v_d_dot)] {
            let err = (fd - an).abs() / (1.0 + an.abs());
            worst = worst.max(err);
            assert!(err < 2e-3, "{name} at t = {}: finite difference {fd} vs analytic {an}", tr.t[i]);
        }
    }
    println!("recorded check: worst relative error {worst:.2e}");
}
