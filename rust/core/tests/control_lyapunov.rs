//! Test 2: on the nominal model without saturation the NFTSM/NTSMC reaching law makes every
//! surface magnitude `|S_i|` non-increasing outside the boundary layer, so `V2 = (S1^2 + S2^2)/2`
//! never increases there (SPEC §4). This file checks the sampled-data (zero-order-hold) form of
//! that statement, which is the form a simulation can check.
//!
//! # The continuous-time identity
//!
//! On the nominal model the surfaces obey, for *any* held command `(tau_u, tau_r)` (derived from
//! SPEC §4 by substituting the law; the `G_i` terms cancel exactly):
//!
//! ```text
//! S1' = beta1 gamma2 |u_e|^(gamma2-1)  (-k1 sat(S1) - l1 S1 + e1),  e1 = M1 (tau_u - tau_u^law)
//! S2' = beta2 gamma2 |v_e'|^(gamma2-1) (-k2 sat(S2) - l2 S2 + e2),
//!       e2 = M3 den (tau_r - tau_r^law) + kappa e1,   kappa = dv_e''/du' = M2 a13 r - dT/du'
//! ```
//!
//! with `den = u_d + M2 a13 u` and `|dT/du'| = |sin psi cos psi (h_x sech^2 z_x - h_y sech^2 z_y)|
//! <= max(h_x, h_y)/2` (SPEC §3). With the law applied continuously, `e1 = e2 = 0` and
//! `S_i S_i' <= 0`: the SPEC property. Channel 1 does not involve `tau_r` at all, so it holds
//! even while the denominator guard is engaged.
//!
//! # What the sampled system satisfies
//!
//! `simulate` holds the command computed at `t_n` over `[t_n, t_n + dt]`, so inside a step
//! `e_i(t) != 0`. Outside the layer the bracket's reaching part has magnitude at least
//! `k_i + l_i phi`, hence **if `|e_i(t)| < k_i + l_i phi` throughout the step, `|S_i|` cannot grow
//! over it** (the prefactor `beta gamma |q|^(gamma2-1)` is `>= 0` and drops out, so this holds
//! uniformly, also as `q_i` crosses 0). The command at `t_{n+1}` is the law's own value there
//! (when the guard is off), so the held-command error over the step is estimated from the
//! trace, to first order in `dt`, by
//!
//! ```text
//! E1 = M1 |tau_u(n+1) - tau_u(n)|
//! E2 = M3 max(|den_n|, |den_n+1|) |tau_r(n+1) - tau_r(n)|
//!      + (|M2 a13| max(|r_n|, |r_n+1|) + max(h_x, h_y)/2) E1
//! ```
//!
//! and a step `n` is checked for channel `i` when `|S_i(n)| > phi` and `E_i <= (k_i + l_i phi)/2`
//! (the factor 2 covers the `O(dt^2)` curvature of `tau^law(t)` inside the step). It is *not*
//! checked for channel 2 when the guard is engaged at `t_n` or `t_{n+1}` (the applied `tau_r` is
//! then not the law's, SPEC §4). On checked steps the assertion is
//! `|S_i(n+1)| <= |S_i(n)| + tol_i` with
//!
//! - `tol_2 = 1e-12`: floating-point rounding of `S` (terms of magnitude `<= 10`, ~1e-14) plus
//!   the RK4 local error of the plant step (`O(dt^5)`, ~1e-20 here), rounded up;
//! - `tol_1 = 1e-12 + G1 dt |u_e(n+1) - u_e(n)| / 2`: in addition, the controller integrates
//!   `u~_e` by forward Euler, which misses `(dt/2) (u_e(n+1) - u_e(n)) + O(dt^3)` of the exact
//!   integral, and `dS1/du~_e = G1`.
//!
//! The per-channel form is what the proof gives; `V2` is its sum. The plain `V2` check is not
//! a discrete-time fact when one channel is inside the layer (there the margin is only
//! `(k/phi + l)|S_i|`, which any held-command error exceeds as `S_i -> 0`).
//!
//! # Why the former `V2(n+1) <= V2(n) + 1e-9 + 1e-6 V2(n)` check was flaky
//!
//! It excluded only steps with `|den_n| < den_min`. About 2 % of random starts (43 of 2000
//! proptest cases, all on the circle, NFTSM and NTSMC alike; ~23 % of 12-case runs) pass close
//! to the singular denominator. At `den = 0.0148` (just above `den_min = 0.01`) the law asks for
//! `tau_r = 4.7e5 N m`, changing by 19 % per step, so `E2 = 33 m/s^3` against a margin of
//! `k2 + l2 phi = 10.1`: the held command overshoots, and `S2 = -0.01016` went to `-0.01225` in
//! one step (V2 +2.3e-5) where the law predicts `+2.2e-3` towards 0. That is a zero-order-hold
//! effect, not a law error: away from that band, `S_i(n+1) - S_i(n) - dt S_i'^law(n)` is
//! `O(dt^2)` (`O(dt^(5/3))` where `q_i` crosses 0, the `|q|^(2/3)` cusp), and the band where
//! `E2` exceeds the margin shrinks with `dt` (largest `min |den|` of such steps, coupling term
//! left out: 0.021, 0.017, 0.0125, 0.0100 for `dt = 1e-4, 5e-5, 2e-5, 1e-5`) until the guard
//! covers it. The plain `V2` check also fails on mixed steps (one `S_i` inside the layer
//! growing while the other decreases outside; 1 step in a 2000-start scan).
//!
//! The criterion is conservative, not tuned: with `E_i <= 2 (k_i + l_i phi)` no checked step
//! fails either; failures start near `E_i ~ 4 (k_i + l_i phi)`. Over 15 000 fresh random starts
//! (5 random seeds) the property held and 0.16-0.20 % of the steps outside the layer were
//! skipped as unresolved: channel-2 steps near the singular band (up to `min |den| = 0.15`
//! when the vehicle spins, `|r| ~ 17 rad/s`, through the coupling term), and
//! channel-1 steps essentially only next to or inside the guard (where `r` runs away and the
//! `tau_u` feed-forward with it). As a guard against the check becoming vacuous (a coarser
//! `dt`, a stiffer law), at most 2 % of the steps outside the layer may be skipped as
//! unresolved over the random starts. The paper cases never come near the band and are
//! checked on every step outside the layer.
//!
//! The random starts use a fixed-seed `TestRunner` (environment variables such as
//! `PROPTEST_CASES` or `PROPTEST_RNG_SEED` cannot change them) and replay first the seeds stored
//! in `proptest-regressions/control_lyapunov.txt` (starts that failed the former check).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use std::cell::Cell;

use auv_core::control::{simulate, ControllerParams, Trace};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngAlgorithm, RngSeed, TestCaseError, TestRunner};

const DT: f64 = 1e-4;
/// Rounding of `S` plus the RK4 local error of one plant step (see the module docs).
const ROUNDING: f64 = 1e-12;
/// A step is checked when the held-command error bound is at most this fraction of the
/// reaching margin `k_i + l_i phi`.
const MARGIN_FRACTION: f64 = 0.5;
/// At most this fraction of the steps outside the layer may be skipped as unresolved over the
/// random starts (non-vacuity guard; measured: 0.16-0.20 % over 15 000 fresh starts, 0.53 %
/// over the 48 here plus the replayed near-singular seeds).
const MAX_UNRESOLVED_FRACTION: f64 = 0.02;

#[derive(Debug, Default)]
struct Stats {
    /// Steps outside the layer checked, per channel.
    checked: [usize; 2],
    /// Channel-2 steps outside the layer skipped because the guard is engaged at either end.
    guarded: usize,
    /// Steps outside the layer skipped because `E_i > MARGIN_FRACTION (k_i + l_i phi)`.
    unresolved: [usize; 2],
    /// Largest `|S_i(n+1)| - |S_i(n)|` on checked steps.
    worst_growth: [f64; 2],
    /// Largest `|S_i(n+1)| - |S_i(n)|` on skipped steps (for the record).
    worst_skipped_growth: f64,
    /// Largest `min(|den_n|, |den_n+1|)` over skipped steps [m/s].
    max_skipped_den: f64,
}

impl Stats {
    fn skipped(&self) -> usize {
        self.guarded + self.unresolved[0] + self.unresolved[1]
    }
}

/// Checks `|S_i(n+1)| <= |S_i(n)| + tol_i` on every step outside the layer where the ZOH
/// resolves the law (module docs); `Err` describes the first violation.
fn check_surfaces(tr: &Trace, p: &ControllerParams) -> Result<Stats, String> {
    let c = ModelParams::PAPER.coeffs();
    let dt_du = 0.5 * p.h_x.max(p.h_y);
    let mut st = Stats { worst_growth: [f64::NEG_INFINITY; 2], ..Stats::default() };
    for n in 0..tr.len() - 1 {
        let den_lo = tr.den[n].abs().min(tr.den[n + 1].abs());
        let den_hi = tr.den[n].abs().max(tr.den[n + 1].abs());
        let e1 = c.m1 * (tr.tau_u[n + 1] - tr.tau_u[n]).abs();
        let kappa = (c.m2 * c.a13).abs() * tr.r[n].abs().max(tr.r[n + 1].abs()) + dt_du;
        let e2 = c.m3 * den_hi * (tr.tau_r[n + 1] - tr.tau_r[n]).abs() + kappa * e1;
        let g1 = 1.0 + p.alpha1 * p.gamma1 * tr.ue_int[n].abs().powf(p.gamma1 - 1.0);
        let channels = [
            (&tr.s1, e1, p.k1 + p.l1 * p.phi, false, ROUNDING + g1 * DT * (tr.u_e[n + 1] - tr.u_e[n]).abs() / 2.0),
            (&tr.s2, e2, p.k2 + p.l2 * p.phi, den_lo < p.den_min, ROUNDING),
        ];
        for (i, (s, e, margin, guarded, tol)) in channels.into_iter().enumerate() {
            if s[n].abs() <= p.phi {
                continue;
            }
            let growth = s[n + 1].abs() - s[n].abs();
            let unresolved = e > MARGIN_FRACTION * margin;
            if guarded || unresolved {
                if guarded {
                    st.guarded += 1;
                } else {
                    st.unresolved[i] += 1;
                }
                st.worst_skipped_growth = st.worst_skipped_growth.max(growth);
                st.max_skipped_den = st.max_skipped_den.max(den_lo);
                continue;
            }
            st.checked[i] += 1;
            st.worst_growth[i] = st.worst_growth[i].max(growth);
            if growth > tol {
                return Err(format!(
                    "|S{}| grew by {growth:e} > tol {tol:e} at t = {} (S{} = {} -> {}, E = {e:e}, margin {margin}, \
                     den = {}, S1 = {}, S2 = {})",
                    i + 1,
                    tr.t[n],
                    i + 1,
                    s[n],
                    s[n + 1],
                    tr.den[n],
                    tr.s1[n],
                    tr.s2[n]
                ));
            }
        }
    }
    Ok(st)
}

fn run(p: &ControllerParams, traj: &Trajectory, init: State, horizon: f64) -> Trace {
    let m = ModelParams::PAPER;
    simulate(&m, &m, p, traj, &Medium::default(), init, DT, horizon, None, 1).unwrap()
}

/// A random start as drawn below: position, heading offset from the reference velocity at
/// `t = 0`, body velocities, circle (case 2) or line (case 1), NFTSM or NTSMC.
type Start = (f64, f64, f64, f64, f64, f64, bool, bool);

fn run_start(&(x, y, dpsi, u, v, r, on_circle, fast): &Start) -> (ControllerParams, Trace) {
    let (base, traj) = if on_circle {
        (ControllerParams::PAPER_CASE2, Trajectory::Circle(Circle::PAPER))
    } else {
        (ControllerParams::PAPER_CASE1, Trajectory::Line(Line::PAPER))
    };
    let p = if fast { base } else { base.ntsmc() };
    // heading of the reference velocity at t = 0 plus a perturbation
    let rv = traj.eval(0.0).v;
    let psi = rv[1].atan2(rv[0]) + dpsi;
    let tr = run(&p, &traj, State { x, y, psi, u, v, r }, 3.0);
    (p, tr)
}

#[test]
fn surfaces_never_grow_outside_the_layer_in_the_paper_cases() {
    let line = Trajectory::Line(Line::PAPER);
    let circle = Trajectory::Circle(Circle::PAPER);
    for (p, traj) in [(ControllerParams::PAPER_CASE1, &line), (ControllerParams::PAPER_CASE2, &circle)] {
        for params in [p, p.ntsmc()] {
            let tr = run(&params, traj, State::default(), 4.0);
            let st = check_surfaces(&tr, &params).unwrap_or_else(|e| panic!("{e}"));
            println!("paper case: {st:?}");
            // the SPEC property on every step outside the layer: nothing skipped
            assert!(tr.guard_count == 0 && st.skipped() == 0, "{st:?}");
            assert!(st.checked[0] > 200 && st.checked[1] > 200, "{st:?}");
        }
    }
}

/// Shrunk counterexamples of the former `V2` check (circle; NTSMC and NFTSM): each passes near the
/// singular denominator, where `V2` does grow over ZOH-unresolved steps; the property holds on
/// every other step outside the layer.
#[test]
fn surfaces_never_grow_outside_the_layer_on_former_counterexamples() {
    let starts: [Start; 4] = [
        (-1.4202499305611807, 1.4429116436012257, -0.33690562344084846, 0.0, 0.0, 0.0, true, false),
        (-1.0019877691985513, 1.450223586542929, 0.29314970482222175, 0.3992047160715477, 0.0, 0.0, true, false),
        (
            -1.4730511401040907,
            -0.592771629982021,
            0.3290868802241329,
            0.871719444035861,
            0.14090293124230924,
            0.06636729336120722,
            true,
            false,
        ),
        // NFTSM (from the regression file)
        (-1.4716886722973113, 1.2076053393955761, 0.0, 0.0, 0.0, 0.0, true, true),
    ];
    for start in &starts {
        let (p, tr) = run_start(start);
        let st = check_surfaces(&tr, &p).unwrap_or_else(|e| panic!("{start:?}: {e}"));
        println!("former counterexample {start:?}: {st:?}");
        assert!(
            st.unresolved[1] > 0 && st.worst_skipped_growth > 0.0,
            "{start:?} no longer reaches the ZOH-unresolved band, so it no longer exercises the \
             exclusion; pick new starts: {st:?}"
        );
        assert!(st.checked[0] + st.checked[1] > 100, "{st:?}");
    }
}

#[test]
fn surfaces_never_grow_outside_the_layer_from_random_states() {
    let config = ProptestConfig {
        cases: 48,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x6c79_6170_756e_6f76),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/control_lyapunov.txt",
        ))),
        source_file: Some(file!()),
        test_name: Some("control_lyapunov::surfaces_never_grow_outside_the_layer_from_random_states"),
        max_shrink_iters: 256,
        ..ProptestConfig::default()
    };
    // `TestRunner::new` (unlike the `proptest!` macro) does not read `PROPTEST_*` variables
    let mut runner = TestRunner::new(config);
    let strategy = (
        -1.5f64..1.5,
        -1.5f64..1.5,
        -0.6f64..0.6,
        0.0f64..1.0,
        -0.3f64..0.3,
        -0.3f64..0.3,
        any::<bool>(),
        any::<bool>(),
    );
    // totals over the run (replays included) for the non-vacuity checks below
    let (runs, checked, unresolved) = (Cell::new(0usize), Cell::new(0usize), Cell::new(0usize));
    let result = runner.run(&strategy, |start| {
        let (p, tr) = run_start(&start);
        let st = check_surfaces(&tr, &p).map_err(TestCaseError::fail)?;
        println!("random start {start:?}: {st:?}");
        runs.set(runs.get() + 1);
        checked.set(checked.get() + st.checked[0] + st.checked[1]);
        unresolved.set(unresolved.get() + st.unresolved[0] + st.unresolved[1]);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let frac = unresolved.get() as f64 / (checked.get() + unresolved.get()) as f64;
    println!(
        "random starts: {} runs, {} steps checked, {} unresolved ({frac:e})",
        runs.get(),
        checked.get(),
        unresolved.get()
    );
    // ~880 checked steps per start (a start that begins near both surfaces may have < 10)
    assert!(checked.get() >= 200 * runs.get(), "too few steps outside the layer were checked");
    assert!(frac <= MAX_UNRESOLVED_FRACTION, "the check became vacuous: {frac} of the steps skipped");
}
