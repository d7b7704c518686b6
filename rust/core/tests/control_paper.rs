//! Tests 4-6: the circle drift of SPEC §4 ("Test facts"), the denominator guard of SPEC §4, and
//! the SPEC §6 reproduction outcomes (defaults of SPEC §6 with `dt = 1e-3`, eps = 0.05). The
//! measured numbers are printed (`cargo test --test control_paper -- --nocapture`).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::control::{convergence_time, simulate, ControllerParams, Trace};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};
use auv_core::AuvError;

const DT: f64 = 1e-3;

fn run(p: &ControllerParams, traj: &Trajectory, medium: Medium, init: State, horizon: f64) -> Trace {
    let m = ModelParams::PAPER;
    simulate(&m, &m, p, traj, &medium, init, DT, horizon, None, 1).unwrap()
}

/// Largest `max(|x_e|, |y_e|)` over samples with `t >= t0`.
fn max_pos_err_after(tr: &Trace, t0: f64) -> f64 {
    (0..tr.len()).filter(|&i| tr.t[i] >= t0).map(|i| tr.x_e[i].abs().max(tr.y_e[i].abs())).fold(0.0, f64::max)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |a, b| a.max(b.abs()))
}

fn all_finite(tr: &Trace) -> bool {
    [&tr.x, &tr.y, &tr.psi, &tr.u, &tr.v, &tr.r, &tr.tau_u, &tr.tau_r, &tr.s1, &tr.s2]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
}

/// SPEC §4: on x_d = cos t, y_d = sin t the yaw zero-dynamics settle at a constant drift,
/// tan(delta) = a13/Yv = 0.479: u -> 0.902, v -> -0.432, r -> 1 rad/s. Tolerance 1e-2 on every
/// sample with t >= 15 s of a 20 s run.
#[test]
fn circle_steady_state_has_the_predicted_drift() {
    let c = ModelParams::PAPER.coeffs();
    let tan_delta = c.a13 / c.yv;
    assert!((tan_delta - 0.479).abs() < 1e-3);
    let u_inf = 1.0 / (1.0 + tan_delta * tan_delta).sqrt();
    let v_inf = -tan_delta * u_inf;
    assert!((u_inf - 0.902).abs() < 1e-3 && (v_inf + 0.432).abs() < 1e-3);
    let tr = run(
        &ControllerParams::PAPER_CASE2,
        &Trajectory::Circle(Circle::PAPER),
        Medium::default(),
        State::default(),
        20.0,
    );
    let n = tr.len() - 1;
    println!("circle at t = 20: u = {:.4}, v = {:.4}, r = {:.4}", tr.u[n], tr.v[n], tr.r[n]);
    for i in (0..tr.len()).filter(|&i| tr.t[i] >= 15.0) {
        assert!((tr.u[i] - u_inf).abs() < 1e-2, "u = {} at t = {}", tr.u[i], tr.t[i]);
        assert!((tr.v[i] - v_inf).abs() < 1e-2, "v = {} at t = {}", tr.v[i], tr.t[i]);
        assert!((tr.r[i] - 1.0).abs() < 1e-2, "r = {} at t = {}", tr.r[i], tr.t[i]);
    }
}

/// SPEC §4 guard. The denominator `u_d + M2 a13 u = u_d - 0.476 u` vanishes when `u_d`
/// changes sign with `u` near 0, i.e. when the heading is perpendicular to the desired
/// inertial velocity `w = (w_x, w_y)`. Start at rest on the paper line with
/// `psi0 = atan2(w_y, w_x) + pi/2`, so `u_d(0) = 0`: the guard engages, the run stays finite,
/// `|tau_r| <= 1e6 N m`, and the vehicle still tracks (position errors < 0.01 m for t >= 15 s).
/// With the guard effectively off (`den_min = 1e-12`) the same run either diverges to a
/// non-finite state or needs `|tau_r| > 1e6 N m`.
#[test]
fn guard_engages_when_the_heading_is_perpendicular_to_the_desired_velocity() {
    let line = Trajectory::Line(Line::PAPER);
    let p = ControllerParams::PAPER_CASE1;
    // w at t = 0 from rest at the origin (psi does not enter w)
    let w = auv_core::control::desired_velocity(
        &p.dvter_gains(),
        &auv_core::control::ControllerInput::from_state(&State::default(), &line.eval(0.0)),
    );
    for side in [1.0, -1.0] {
        let init = State { psi: w.w_y.atan2(w.w_x) + side * std::f64::consts::FRAC_PI_2, ..State::default() };
        let tr = run(&p, &line, Medium::default(), init, 20.0);
        let min_den = tr.den.iter().fold(f64::INFINITY, |a, b| a.min(b.abs()));
        let max_tau_r = max_abs(&tr.tau_r);
        println!(
            "perpendicular start ({side:+}): guard steps {}, min |den| {min_den:.2e}, max |tau_r| {max_tau_r:.3e}, final max(|x_e|,|y_e|) {:.2e}",
            tr.guard_count,
            max_pos_err_after(&tr, 15.0)
        );
        assert!(tr.guard_count > 0);
        assert!(min_den < p.den_min);
        assert!(all_finite(&tr));
        assert!(max_tau_r <= 1e6);
        assert!(max_pos_err_after(&tr, 15.0) < 0.01);

        let unguarded = ControllerParams { den_min: 1e-12, ..p };
        let m = ModelParams::PAPER;
        match simulate(&m, &m, &unguarded, &line, &Medium::default(), init, DT, 20.0, None, 1) {
            Err(AuvError::NonFinite { quantity, .. }) => println!("  without the guard: non-finite {quantity}"),
            Err(e) => panic!("unexpected error {e}"),
            Ok(tr) => {
                println!("  without the guard: max |tau_r| {:.3e}", max_abs(&tr.tau_r));
                assert!(max_abs(&tr.tau_r) > 1e6);
            }
        }
    }
}

/// The brief's suggested scenario, psi0 = pi on the paper line, does **not** engage the guard:
/// facing away, `u_d < 0` and the surge loop drives `u -> u_d < 0`, so the denominator stays
/// near `0.524 u_d < 0`; the vehicle tracks the line backwards (`u -> -0.559 m/s`).
#[test]
fn facing_away_tracks_backwards_without_the_guard() {
    let line = Trajectory::Line(Line::PAPER);
    let p = ControllerParams::PAPER_CASE1;
    let init = State { psi: std::f64::consts::PI, ..State::default() };
    let tr = run(&p, &line, Medium::default(), init, 20.0);
    let n = tr.len() - 1;
    let min_den = tr.den.iter().fold(f64::INFINITY, |a, b| a.min(b.abs()));
    println!(
        "psi0 = pi: guard steps {}, min |den| {min_den:.3}, final u {:.4}, max |tau_r| {:.3e}",
        tr.guard_count,
        tr.u[n],
        max_abs(&tr.tau_r)
    );
    assert!(all_finite(&tr));
    assert!(tr.den.iter().all(|d| *d < 0.0));
    assert!((tr.u[n] + Line::PAPER.speed_m_s).abs() < 1e-2);
    assert!(max_pos_err_after(&tr, 15.0) < 0.01);
}

struct Times {
    u_e: Option<f64>,
    v_e: Option<f64>,
}

fn times(tr: &Trace, eps: f64) -> Times {
    Times { u_e: convergence_time(&tr.t, &tr.u_e, eps), v_e: convergence_time(&tr.t, &tr.v_e, eps) }
}

/// SPEC §6 outcomes, eps = 0.05, dt = 1e-3, 20 s, rest start, no limits:
/// NFTSM u_e within 0.1 s of the paper (0.25 s case 1, 0.4 s case 2); case 2 NFTSM v_e within
/// 20 % of 2.5 s; NFTSM v_e faster than NTSMC in both cases; |x_e|, |y_e| < 0.01 m from 15 s
/// on; case 3 (d_u = 0.7, d_r = 0.45) tracks as case 1 (|x_e|, |y_e| < 0.01 m from 15 s on).
#[test]
fn paper_outcomes_hold() {
    let line = Trajectory::Line(Line::PAPER);
    let circle = Trajectory::Circle(Circle::PAPER);
    let eps = 0.05;
    let c1 = ControllerParams::PAPER_CASE1;
    let c2 = ControllerParams::PAPER_CASE2;
    let rest = State::default();
    let none = Medium::default();
    let r1 = run(&c1, &line, none, rest, 20.0);
    let r1n = run(&c1.ntsmc(), &line, none, rest, 20.0);
    let r2 = run(&c2, &circle, none, rest, 20.0);
    let r2n = run(&c2.ntsmc(), &circle, none, rest, 20.0);
    let r3 = run(&c1, &line, Medium { d_u: 0.7, d_r: 0.45, ..none }, rest, 20.0);
    let (t1, t1n, t2, t2n, t3) =
        (times(&r1, eps), times(&r1n, eps), times(&r2, eps), times(&r2n, eps), times(&r3, eps));
    for (name, t) in
        [("case1 NFTSM", &t1), ("case1 NTSMC", &t1n), ("case2 NFTSM", &t2), ("case2 NTSMC", &t2n), ("case3 NFTSM", &t3)]
    {
        println!("{name}: u_e {:?} s, v_e {:?} s", t.u_e, t.v_e);
    }
    let (u1, u2) = (t1.u_e.unwrap(), t2.u_e.unwrap());
    assert!((u1 - 0.25).abs() <= 0.1, "case 1 NFTSM u_e {u1}");
    assert!((u2 - 0.4).abs() <= 0.1, "case 2 NFTSM u_e {u2}");
    let v2 = t2.v_e.unwrap();
    assert!((v2 - 2.5).abs() <= 0.2 * 2.5, "case 2 NFTSM v_e {v2}");
    assert!(t1.v_e.unwrap() < t1n.v_e.unwrap());
    assert!(t2.v_e.unwrap() < t2n.v_e.unwrap());
    for (name, tr) in
        [("case1 NFTSM", &r1), ("case1 NTSMC", &r1n), ("case2 NFTSM", &r2), ("case2 NTSMC", &r2n), ("case3", &r3)]
    {
        let e = max_pos_err_after(tr, 15.0);
        println!("{name}: max(|x_e|,|y_e|) for t >= 15 s: {e:.2e}, guard steps {}", tr.guard_count);
        assert!(e < 0.01, "{name}: {e}");
        assert_eq!(tr.guard_count, 0);
    }
    // case 3 tracks as case 1 does: same settling of the velocity errors (within 0.1 s) and
    // end errors of the same size
    assert!((t3.u_e.unwrap() - u1).abs() < 0.1 && (t3.v_e.unwrap() - t1.v_e.unwrap()).abs() < 0.1);
    // SPEC §6 (a): with the alpha = 0 reading, the u_e times are (nearly) equal
    assert!((t1n.u_e.unwrap() - u1).abs() < 0.05 && (t2n.u_e.unwrap() - u2).abs() < 0.05);
}
