//! Actuator lag and delay (exact, deterministic checks) and observation noise (statistics
//! with `Z = 5` standard errors: for iid normal samples the variance estimate about the known
//! zero mean has `SE = σ² sqrt(2/N)`, the mean `σ/√N`, a correlation coefficient `1/√N`).

#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::disturbances::{
    ActuatorSpec, DisturbanceSpec, NoiseSpec, RandomizationConfig, RandomizationState, Randomizer, MAX_DELAY_STEPS,
};
use auv_core::dynamics::{ModelParams, State};
use auv_core::rng::EnvRng;

const Z: f64 = 5.0;

fn check(what: &str, got: f64, want: f64, se: f64) {
    let z = (got - want) / se;
    eprintln!("{what:<44} got {got:>12.6}  want {want:>12.6}  SE {se:>10.3e}  z {z:>+6.2}");
    assert!(z.abs() < Z, "{what}: got {got}, want {want}, |z| = {} >= {Z}", z.abs());
}

fn with(cfg: RandomizationConfig, dt: f64) -> (Randomizer, RandomizationState) {
    let rz = Randomizer::new(&cfg, dt, ModelParams::PAPER).unwrap();
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(1));
    (rz, st)
}

fn actuator(lag_tau_s: f64, delay_steps: u32, dt: f64) -> (Randomizer, RandomizationState) {
    with(
        RandomizationConfig { actuator: ActuatorSpec { lag_tau_s, delay_steps }, ..RandomizationConfig::default() },
        dt,
    )
}

#[test]
fn lag_step_response_reaches_one_minus_e_inverse_at_t_equals_tau() {
    let (tau, dt) = (0.5, 0.01);
    let (rz, mut st) = actuator(tau, 0, dt);
    let cmd = [1.0, -2.0];
    let n_tau = (tau / dt).round() as usize;
    let mut impulse = [0.0; 2];
    for n in 0..4 * n_tau {
        let applied = rz.actuate(&mut st, cmd);
        let (t0, t1) = (n as f64 * dt, (n + 1) as f64 * dt);
        // applied = exact average of the continuous response c (1 - e^{-t/T}) over the step
        let avg = 1.0 - tau * ((-t0 / tau).exp() - (-t1 / tau).exp()) / dt;
        for c in 0..2 {
            assert!((applied[c] - cmd[c] * avg).abs() < 1e-12, "step {n}: {applied:?}");
            impulse[c] += applied[c] * dt;
        }
        // the lag state at the step boundary is the continuous response
        let x = st.lag_state();
        assert!((x[0] - (1.0 - (-t1 / tau).exp())).abs() < 1e-12);
        if n + 1 == n_tau {
            eprintln!("lag state at t = T: {:.15} (def 1 - e^-1 = {:.15})", x[0], 1.0 - (-1.0f64).exp());
            assert!((x[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-12);
            assert!((x[1] + 2.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-12);
        }
    }
    // total impulse = integral of c (1 - e^{-t/T}) dt
    let t = 4.0 * tau;
    let want = t - tau * (1.0 - (-t / tau).exp());
    assert!((impulse[0] - want).abs() < 1e-12 && (impulse[1] + 2.0 * want).abs() < 1e-12);
}

#[test]
fn delay_shifts_the_command_by_exactly_k_steps() {
    let mut gen = EnvRng::new(5);
    let cmds: Vec<[f64; 2]> = (0..500).map(|_| [gen.uniform(-80.0, 80.0), gen.uniform(-50.0, 50.0)]).collect();
    for k in [1u32, 2, 3, 7, MAX_DELAY_STEPS] {
        let (rz, mut st) = actuator(0.0, k, 0.05);
        for (n, c) in cmds.iter().enumerate() {
            let applied = rz.actuate(&mut st, *c);
            let want = if n >= k as usize { cmds[n - k as usize] } else { [0.0, 0.0] };
            assert_eq!(applied, want, "k = {k}, step {n}");
        }
        // a new episode clears the delay line
        rz.begin_episode(&mut st, &mut EnvRng::new(2));
        assert_eq!(rz.actuate(&mut st, [1.0, 1.0]), [0.0, 0.0]);
    }
}

#[test]
fn delay_then_lag_composes_and_off_is_identity() {
    let (rz, mut st) = actuator(0.3, 4, 0.05);
    let (lag_only, mut st_lag) = actuator(0.3, 0, 0.05);
    let (off, mut st_off) = actuator(0.0, 0, 0.05);
    let mut gen = EnvRng::new(8);
    let cmds: Vec<[f64; 2]> = (0..300).map(|_| [gen.uniform(-1.0, 1.0), gen.uniform(-1.0, 1.0)]).collect();
    for (n, c) in cmds.iter().enumerate() {
        let delayed = if n >= 4 { cmds[n - 4] } else { [0.0, 0.0] };
        assert_eq!(rz.actuate(&mut st, *c), lag_only.actuate(&mut st_lag, delayed));
        assert_eq!(off.actuate(&mut st_off, *c), *c);
    }
}

#[test]
fn observation_noise_has_the_configured_std_per_group() {
    let spec = NoiseSpec { pos_std_m: 0.1, heading_std_rad: 0.02, vel_std_m_s: 0.05, yaw_rate_std_rad_s: 0.01 };
    let (rz, mut st) = with(RandomizationConfig { obs_noise: spec, ..RandomizationConfig::default() }, 0.05);
    let s = State { x: 3.0, y: -1.0, psi: 0.7, u: 0.8, v: -0.1, r: 0.05 };
    let n = 100_000;
    let mut sum = [0.0f64; 6];
    let mut sq = [0.0f64; 6];
    let mut xy = 0.0;
    for _ in 0..n {
        let m = rz.measure(&mut st, &s);
        let d = [m.x - s.x, m.y - s.y, m.psi - s.psi, m.u - s.u, m.v - s.v, m.r - s.r];
        for i in 0..6 {
            sum[i] += d[i];
            sq[i] += d[i] * d[i];
        }
        xy += d[0] * d[1];
    }
    let nf = n as f64;
    let sig = [
        spec.pos_std_m,
        spec.pos_std_m,
        spec.heading_std_rad,
        spec.vel_std_m_s,
        spec.vel_std_m_s,
        spec.yaw_rate_std_rad_s,
    ];
    for (i, name) in ["x", "y", "psi", "u", "v", "r"].iter().enumerate() {
        check(&format!("noise {name} mean"), sum[i] / nf, 0.0, sig[i] / nf.sqrt());
        check(&format!("noise {name} std^2"), sq[i] / nf, sig[i] * sig[i], sig[i] * sig[i] * (2.0 / nf).sqrt());
    }
    check("noise corr(x, y)", xy / nf / (sig[0] * sig[1]), 0.0, 1.0 / nf.sqrt());
}

#[test]
fn noise_off_returns_the_true_state_and_noise_does_not_change_the_processes() {
    let s = State { x: 1.0, y: 2.0, psi: 3.0, u: 0.1, v: 0.2, r: 0.3 };
    let (rz, mut st) = with(RandomizationConfig::default(), 0.05);
    assert_eq!(rz.measure(&mut st, &s), s);
    // the same Gauss-Markov realisation with and without observation noise
    let accel = DisturbanceSpec::GaussMarkov {
        sigma_u: 0.2,
        sigma_v: 0.1,
        sigma_r: 0.1,
        tau_s: 2.0,
        mean_u: 0.0,
        mean_v: 0.0,
        mean_r: 0.0,
    };
    let quiet = RandomizationConfig { accel, ..RandomizationConfig::default() };
    let noisy = RandomizationConfig { obs_noise: NoiseSpec { pos_std_m: 0.5, ..NoiseSpec::default() }, ..quiet };
    let (rq, mut sq) = with(quiet, 0.05);
    let (rn, mut sn) = with(noisy, 0.05);
    for k in 0..1000 {
        let t = k as f64 * 0.05;
        assert_eq!(rq.medium(&mut sq, t), rn.medium(&mut sn, t));
        let m = rn.measure(&mut sn, &s);
        assert!(m.x != s.x && m.psi == s.psi);
    }
}
