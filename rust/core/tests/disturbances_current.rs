//! The ocean current: per-episode settings, the statistics of its slow Gauss-Markov
//! variations, the speed clamp, and that it drifts the vehicle through the kinematics only
//! (relative-velocity model, Fossen 2011 §8.3 / 2021 §10.3).
//!
//! Tolerances: `Z = 5` standard errors from the definitions (see `disturbances_accel.rs` for
//! the AR(1) formulas); the kinematic checks are exact up to floating-point round-off.

#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::disturbances::{CurrentSpec, RandomizationConfig, RandomizationState, Randomizer};
use auv_core::dynamics::{rk4_step, Input, Medium, ModelParams, State};
use auv_core::rng::EnvRng;

const Z: f64 = 5.0;

fn randomizer(current: CurrentSpec, dt: f64) -> Randomizer {
    Randomizer::new(&RandomizationConfig { current, ..RandomizationConfig::default() }, dt, ModelParams::PAPER).unwrap()
}

fn check(what: &str, got: f64, want: f64, se: f64) {
    let z = (got - want) / se;
    eprintln!("{what:<44} got {got:>12.6}  want {want:>12.6}  SE {se:>10.3e}  z {z:>+6.2}");
    assert!(z.abs() < Z, "{what}: got {got}, want {want}, |z| = {} >= {Z}", z.abs());
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

#[test]
fn random_current_settings_are_uniform_per_episode() {
    let spec = CurrentSpec::Random {
        speed_m_s: [0.1, 0.5],
        direction_rad: [-1.0, 2.0],
        speed_sigma_m_s: 0.0,
        speed_tau_s: 60.0,
        direction_sigma_rad: 0.0,
        direction_tau_s: 60.0,
    };
    let rz = randomizer(spec, 0.05);
    let n = 20_000;
    let (mut sp, mut dir) = (0.0, 0.0);
    for s in 0..n {
        let mut st = RandomizationState::default();
        rz.begin_episode(&mut st, &mut EnvRng::new(s));
        let (v, b) = st.current_mean();
        assert!((0.1..0.5).contains(&v) && (-1.0..2.0).contains(&b));
        let m = rz.medium(&mut st, 0.0);
        // without variation the current is exactly V (cos b, sin b), every step
        assert!((m.vc_x - v * b.cos()).abs() < 1e-15 && (m.vc_y - v * b.sin()).abs() < 1e-15);
        assert_eq!(rz.medium(&mut st, 0.05), m);
        sp += v / n as f64;
        dir += b / n as f64;
    }
    let nf = n as f64;
    check("current mean speed over episodes", sp, 0.3, (0.4f64.powi(2) / 12.0 / nf).sqrt());
    check("current mean direction over episodes", dir, 0.5, (3.0f64.powi(2) / 12.0 / nf).sqrt());
}

#[test]
fn slow_variations_are_gauss_markov_in_speed_and_direction() {
    let dt = 0.1;
    let (s_v, tau_v, s_b, tau_b) = (0.05, 20.0, 0.2, 30.0);
    let spec = CurrentSpec::Random {
        speed_m_s: [0.4, 0.6], // >= 8 sigma above 0: the clamp never acts
        direction_rad: [-1.0, 1.0],
        speed_sigma_m_s: s_v,
        speed_tau_s: tau_v,
        direction_sigma_rad: s_b,
        direction_tau_s: tau_b,
    };
    let rz = randomizer(spec, dt);
    let (runs, n) = (8usize, 200_000usize);
    let (lag_v, lag_b) = ((tau_v / dt) as usize, (tau_b / dt) as usize);
    let mut acc = [0.0f64; 6]; // mean_v, var_v, rho_v, mean_b, var_b, rho_b
    for r in 0..runs {
        let mut st = RandomizationState::default();
        rz.begin_episode(&mut st, &mut EnvRng::new(500 + r as u64));
        let (v_bar, b_bar) = st.current_mean();
        let (mut dv, mut db) = (Vec::with_capacity(n), Vec::with_capacity(n));
        for k in 0..n {
            let m = rz.medium(&mut st, k as f64 * dt);
            // recover the variations from the current vector itself
            dv.push(m.vc_x.hypot(m.vc_y) - v_bar);
            db.push(wrap(m.vc_y.atan2(m.vc_x) - b_bar));
        }
        for (o, x, lag) in [(0, &dv, lag_v), (3, &db, lag_b)] {
            let nf = n as f64;
            acc[o] += x.iter().sum::<f64>() / nf / runs as f64;
            let var = x.iter().map(|a| a * a).sum::<f64>() / nf;
            acc[o + 1] += var / runs as f64;
            let c = x[..n - lag].iter().zip(&x[lag..]).map(|(a, b)| a * b).sum::<f64>() / (n - lag) as f64;
            acc[o + 2] += c / var / runs as f64;
        }
    }
    let nn = (runs * n) as f64;
    for (o, name, s, tau, lag) in [(0, "speed", s_v, tau_v, lag_v), (3, "direction", s_b, tau_b, lag_b)] {
        let a: f64 = (-dt / tau).exp();
        check(&format!("current {name} variation mean"), acc[o], 0.0, s * ((1.0 + a) / ((1.0 - a) * nn)).sqrt());
        check(
            &format!("current {name} variation variance"),
            acc[o + 1],
            s * s,
            s * s * (2.0 * (1.0 + a * a) / ((1.0 - a * a) * nn)).sqrt(),
        );
        let k = lag as f64;
        let a2k = a.powf(2.0 * k);
        let se = (((1.0 + a * a) * (1.0 - a2k) / (1.0 - a * a) - 2.0 * k * a2k) / nn).sqrt();
        check(&format!("current {name} ACF at lag tau (def e^-1)"), acc[o + 2], (-1.0f64).exp(), se);
    }
}

#[test]
fn speed_is_clamped_at_zero() {
    // mean speed 0 with sigma 0.1: the output speed is max(0, dV), zero about half the time
    let spec = CurrentSpec::Random {
        speed_m_s: [0.0, 0.0],
        direction_rad: [0.5, 0.5],
        speed_sigma_m_s: 0.1,
        speed_tau_s: 1.0,
        direction_sigma_rad: 0.0,
        direction_tau_s: 10.0,
    };
    let rz = randomizer(spec, 0.05);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(3));
    let n = 200_000;
    let mut zeros = 0usize;
    for k in 0..n {
        let m = rz.medium(&mut st, k as f64 * 0.05);
        let speed = m.vc_x.hypot(m.vc_y);
        assert!(speed.is_finite() && speed <= auv_core::disturbances::CURRENT_SPEED_MAX_M_S);
        if speed == 0.0 {
            zeros += 1;
        } else {
            assert!((m.vc_y.atan2(m.vc_x) - 0.5).abs() < 1e-12);
        }
    }
    let a: f64 = (-0.05f64).exp();
    // fraction below 0: mean 1/2; for an AR(1) indicator, SE <= sqrt(0.25 (1+a)/((1-a) n))
    let frac = zeros as f64 / n as f64;
    check("clamped fraction (def 1/2)", frac, 0.5, (0.25 * (1.0 + a) / ((1.0 - a) * n as f64)).sqrt());
}

#[test]
fn constant_current_drifts_a_vehicle_at_rest_by_vc_t() {
    let (speed, dir) = (0.3, 1.0);
    let rz = randomizer(CurrentSpec::Constant { speed_m_s: speed, direction_rad: dir }, 0.05);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(1));
    let c = ModelParams::PAPER.coeffs();
    let mut s = State { x: 1.0, y: -2.0, psi: 0.3, ..State::default() };
    let n = 2000; // 100 s
    for k in 0..n {
        let m = rz.medium(&mut st, k as f64 * 0.05);
        s = rk4_step(&c, &s, &Input::default(), &m, 0.05);
    }
    let t = n as f64 * 0.05;
    assert!((s.x - (1.0 + speed * dir.cos() * t)).abs() < 1e-9, "x = {}", s.x);
    assert!((s.y - (-2.0 + speed * dir.sin() * t)).abs() < 1e-9, "y = {}", s.y);
    // the water carries the vehicle: no relative motion, no rotation
    assert_eq!((s.u, s.v, s.r, s.psi), (0.0, 0.0, 0.0, 0.3));
}

#[test]
fn a_varying_current_shifts_a_manoeuvring_vehicle_by_its_integral_only() {
    // Same thrust with and without the current: body velocities and heading are identical
    // (the kinetics are in the relative velocity), positions differ by the integral of V_c.
    let dt = 0.05;
    let spec = CurrentSpec::Random {
        speed_m_s: [0.2, 0.4],
        direction_rad: [-3.0, 3.0],
        speed_sigma_m_s: 0.05,
        speed_tau_s: 5.0,
        direction_sigma_rad: 0.3,
        direction_tau_s: 5.0,
    };
    let rz = randomizer(spec, dt);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(9));
    let c = ModelParams::PAPER.coeffs();
    let mut with = State { u: 0.5, ..State::default() };
    let mut without = with;
    let (mut ix, mut iy) = (0.0, 0.0);
    for k in 0..4000 {
        let t = k as f64 * dt;
        let tau = Input { tau_u: 10.0, tau_r: 2.0 * (0.3 * t).sin() };
        let m = rz.medium(&mut st, t);
        with = rk4_step(&c, &with, &tau, &m, dt);
        without = rk4_step(&c, &without, &tau, &Medium::default(), dt);
        ix += m.vc_x * dt;
        iy += m.vc_y * dt;
    }
    assert_eq!((with.u, with.v, with.r, with.psi), (without.u, without.v, without.r, without.psi));
    assert!(((with.x - without.x) - ix).abs() < 1e-9 && ((with.y - without.y) - iy).abs() < 1e-9);
    assert!(ix.hypot(iy) > 10.0, "the current moved the vehicle by {} m", ix.hypot(iy));
}
