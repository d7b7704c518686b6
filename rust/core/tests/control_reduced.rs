//! Test 3: the reduced, decoupled error dynamics of SPEC §4 ("Test facts") match the full
//! closed loop. For `(p, q) = (u~_e, u_e)` with `(alpha, beta) = (alpha1, beta1)` and for
//! `(p, q) = (v_e, v_e')` with `(alpha2, beta2)`:
//!
//! ```text
//! p' = q
//! q' = -(1/(beta gamma2)) (1 + alpha gamma1 |p|^(gamma1-1)) sig^(2-gamma2)(q) - k sat(S) - l S
//! S  = p + alpha sig^gamma1(p) + beta sig^gamma2(q)
//! ```
//!
//! The 2-D systems are integrated by RK4 at `h = 1e-5` from the full run's initial `(p, q)` and
//! compared with the full simulation (SPEC §6 protocol, nominal model, `dt = 1e-4`) over 3 s.
//! Tolerances: `|p_full - p_red| <= 2e-4`, `|q_full - q_red| <= 3e-3 max(1, |q(0)|)` (the full
//! loop is a sampled-data system with zero-order hold and forward-Euler `u~_e`, so it differs
//! from the continuous reduced system by `O(dt)` around the surface crossing, where `sig^(1/3)`
//! has an infinite slope).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::control::{sat, sig, simulate, ControllerParams};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};

#[derive(Clone, Copy)]
struct Channel {
    alpha: f64,
    beta: f64,
    gamma1: f64,
    gamma2: f64,
    k: f64,
    l: f64,
    phi: f64,
}

impl Channel {
    fn rhs(&self, p: f64, q: f64) -> (f64, f64) {
        let s = p + self.alpha * sig(p, self.gamma1) + self.beta * sig(q, self.gamma2);
        let g = 1.0 + self.alpha * self.gamma1 * p.abs().powf(self.gamma1 - 1.0);
        let qd = -(g / (self.beta * self.gamma2)) * sig(q, 2.0 - self.gamma2) - self.k * sat(s, self.phi) - self.l * s;
        (q, qd)
    }

    /// RK4 of the reduced system, sampled at `times` (ascending, from 0).
    fn integrate(&self, p0: f64, q0: f64, times: &[f64], h: f64) -> Vec<(f64, f64)> {
        let (mut p, mut q, mut t) = (p0, q0, 0.0);
        let mut out = Vec::with_capacity(times.len());
        for &ts in times {
            while t < ts - 1e-12 {
                let hh = h.min(ts - t);
                let (a1, b1) = self.rhs(p, q);
                let (a2, b2) = self.rhs(p + 0.5 * hh * a1, q + 0.5 * hh * b1);
                let (a3, b3) = self.rhs(p + 0.5 * hh * a2, q + 0.5 * hh * b2);
                let (a4, b4) = self.rhs(p + hh * a3, q + hh * b3);
                p += hh / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
                q += hh / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
                t += hh;
            }
            out.push((p, q));
        }
        out
    }
}

fn compare(p: &ControllerParams, traj: &Trajectory, init: State) {
    let m = ModelParams::PAPER;
    let tr = simulate(&m, &m, p, traj, &Medium::default(), init, 1e-4, 3.0, None, 10).unwrap();
    assert_eq!(tr.guard_count, 0);
    let ch1 =
        Channel { alpha: p.alpha1, beta: p.beta1, gamma1: p.gamma1, gamma2: p.gamma2, k: p.k1, l: p.l1, phi: p.phi };
    let ch2 = Channel { alpha: p.alpha2, beta: p.beta2, ..ch1 };
    let ch2 = Channel { k: p.k2, l: p.l2, ..ch2 };
    let channels = [("u", ch1, &tr.ue_int, &tr.u_e), ("v", ch2, &tr.v_e, &tr.ve_dot)];
    for (name, ch, pf, qf) in channels {
        let red = ch.integrate(pf[0], qf[0], &tr.t, 1e-5);
        let q_scale = qf[0].abs().max(1.0);
        let (mut ep, mut eq): (f64, f64) = (0.0, 0.0);
        for (i, &(pr, qr)) in red.iter().enumerate() {
            ep = ep.max((pf[i] - pr).abs());
            eq = eq.max((qf[i] - qr).abs() / q_scale);
            assert!((pf[i] - pr).abs() <= 2e-4, "{name}: p at t = {}: full {} reduced {pr}", tr.t[i], pf[i]);
            assert!((qf[i] - qr).abs() <= 3e-3 * q_scale, "{name}: q at t = {}: full {} reduced {qr}", tr.t[i], qf[i]);
        }
        println!(
            "channel {name}: (p0, q0) = ({:.4}, {:.4}), max |dp| = {ep:.2e}, max |dq|/scale = {eq:.2e}",
            pf[0], qf[0]
        );
    }
}

#[test]
fn reduced_dynamics_match_case1_nftsm_and_ntsmc() {
    let traj = Trajectory::Line(Line::PAPER);
    compare(&ControllerParams::PAPER_CASE1, &traj, State::default());
    compare(&ControllerParams::PAPER_CASE1.ntsmc(), &traj, State::default());
}

#[test]
fn reduced_dynamics_match_case2_nftsm_and_ntsmc() {
    let traj = Trajectory::Circle(Circle::PAPER);
    compare(&ControllerParams::PAPER_CASE2, &traj, State::default());
    compare(&ControllerParams::PAPER_CASE2.ntsmc(), &traj, State::default());
}

#[test]
fn reduced_dynamics_do_not_depend_on_the_trajectory() {
    // SPEC §4: the channel dynamics depend on gains and initial errors only. A different start
    // and a different reference still follow the same 2-D systems.
    let init = State { x: 0.5, y: 1.5, psi: 0.3, u: 0.2, v: 0.1, r: -0.1 };
    let traj = Trajectory::Circle(Circle { cx_m: 1.0, cy_m: 0.5, radius_m: 2.0, omega_rad_s: 0.4, phase_rad: 0.2 });
    compare(&ControllerParams::PAPER_CASE2, &traj, init);
}
