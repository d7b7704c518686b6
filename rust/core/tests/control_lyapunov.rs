//! Test 2: on the nominal model without saturation, `V2 = (S1^2 + S2^2)/2` never increases
//! outside the boundary layer (SPEC §4: `S_i' = beta_i gamma2 |q_i|^(gamma2-1)(-k_i sat(S_i)
//! - l_i S_i)`).
//!
//! Discrete check, step to step, on runs with the SPEC §6 protocol at `dt = 1e-4` (the
//! zero-order hold makes the sampled `S` dynamics explicit-Euler-like, with per-step factor
//! `1 - dt beta gamma2 |q|^(gamma2-1) (k/phi + l)`; at `dt = 1e-4` that stays in (0, 1) for
//! `|q| < 2.8`, so no step overshoots the surface and no inter-sample chattering can leave the
//! layer). For every step `n` at which `|S1| > phi` or `|S2| > phi` (outside the boundary
//! layer), we require `V2(n+1) <= V2(n) + tol` with `tol = 1e-9 + 1e-6 V2(n)` (the size of the
//! ZOH/RK4 and forward-Euler integration errors, `O(dt^2)` per step; measured increases are
//! printed; all are negative). At `dt = 1e-3` the ZOH overshoot is visible: `|S2|` just
//! outside the layer (~0.0103-0.0106) grows by up to ~9e-6 in `V2` over a step in case 1, so
//! this test uses `dt = 1e-4`. Steps at which the denominator guard is engaged (`|u_d + M2 a13 u| < den_min`)
//! are excluded: there the applied `tau_r` is not the law's, so `S2'` is not the reaching law
//! (this happens in some random starts; the paper cases never engage the guard).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::control::{simulate, ControllerParams, Trace};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};
use proptest::prelude::*;

const DT: f64 = 1e-4;

/// Returns (number of steps checked, number skipped for the guard, largest increase of V2
/// seen outside the layer).
fn check_v2(tr: &Trace, phi: f64, den_min: f64) -> (usize, usize, f64) {
    let v2 = |i: usize| 0.5 * (tr.s1[i] * tr.s1[i] + tr.s2[i] * tr.s2[i]);
    let (mut checked, mut guarded) = (0, 0);
    let mut worst_inc = f64::NEG_INFINITY;
    for n in 0..tr.len() - 1 {
        if tr.den[n].abs() < den_min {
            guarded += 1;
            continue;
        }
        if tr.s1[n].abs() > phi || tr.s2[n].abs() > phi {
            checked += 1;
            let inc = v2(n + 1) - v2(n);
            worst_inc = worst_inc.max(inc);
            let tol = 1e-9 + 1e-6 * v2(n);
            assert!(
                inc <= tol,
                "V2 increased by {inc:e} at t = {} (S1 = {}, S2 = {}, V2 = {})",
                tr.t[n],
                tr.s1[n],
                tr.s2[n],
                v2(n)
            );
        }
    }
    (checked, guarded, worst_inc)
}

fn run(p: &ControllerParams, traj: &Trajectory, init: State, horizon: f64) -> Trace {
    let m = ModelParams::PAPER;
    simulate(&m, &m, p, traj, &Medium::default(), init, DT, horizon, None, 1).unwrap()
}

#[test]
fn v2_never_increases_outside_the_layer_in_the_paper_cases() {
    let line = Trajectory::Line(Line::PAPER);
    let circle = Trajectory::Circle(Circle::PAPER);
    for (p, traj) in [(ControllerParams::PAPER_CASE1, &line), (ControllerParams::PAPER_CASE2, &circle)] {
        for params in [p, p.ntsmc()] {
            let tr = run(&params, traj, State::default(), 4.0);
            let (checked, guarded, worst) = check_v2(&tr, params.phi, params.den_min);
            println!("paper case: {checked} steps outside the layer, largest V2 increase {worst:e}");
            assert!(checked > 300 && guarded == 0);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn v2_never_increases_outside_the_layer_from_random_states(
        x in -1.5f64..1.5, y in -1.5f64..1.5, dpsi in -0.6f64..0.6,
        u in 0.0f64..1.0, v in -0.3f64..0.3, r in -0.3f64..0.3, on_circle in any::<bool>(), fast in any::<bool>(),
    ) {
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
        let (checked, guarded, worst) = check_v2(&tr, p.phi, p.den_min);
        println!("random start: {checked} steps outside the layer ({guarded} guarded skipped), largest V2 increase {worst:e}");
        prop_assert!(checked > 10);
    }
}
