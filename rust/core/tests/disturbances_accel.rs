//! Statistics of the disturbance-acceleration processes over long runs, against their
//! definitions (issue 7, item 6).
//!
//! Tolerances are `Z = 5` standard errors of the estimator, computed from the process's own
//! definition (not tuned): for a stationary AR(1) sequence `x_{k+1} = a x_k + ...` of `N`
//! samples with std `σ` (Bartlett's formula for the autocorrelation, e.g. Box, Jenkins &
//! Reinsel, *Time Series Analysis*, ch. 2; Madras & Sokal, J. Stat. Phys. 50, 1988, for the
//! integrated autocorrelation time):
//!
//! - sample mean: `SE = σ sqrt((1 + a) / ((1 - a) N))`;
//! - sample variance about the known mean: `SE = σ² sqrt(2 (1 + a²) / ((1 - a²) N))`;
//! - lag-`k` autocorrelation: `SE² = [(1 + a²)(1 - a^{2k}) / (1 - a²) - 2k a^{2k}] / N`;
//! - integrated autocorrelation time `τ_int = dt (1/2 + Σ_{k=1}^{K} ρ_k)`:
//!   `SE = τ_int sqrt(2 (2K + 1) / N)`.
//!
//! For iid samples (a = 0) these reduce to the usual `σ/√N` and `σ² sqrt(2/N)`; for binomial
//! counts `SE = sqrt(p (1 - p) / n)`. Results are printed (`--nocapture`) for the record.

#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::disturbances::{DisturbanceSpec, RandomizationConfig, RandomizationState, Randomizer};
use auv_core::dynamics::ModelParams;
use auv_core::rng::EnvRng;

const Z: f64 = 5.0;

fn randomizer(accel: DisturbanceSpec, dt: f64) -> Randomizer {
    Randomizer::new(&RandomizationConfig { accel, ..RandomizationConfig::default() }, dt, ModelParams::PAPER).unwrap()
}

/// `[d_u, d_v, d_r]` series of one episode of `n` steps.
fn run(rz: &Randomizer, seed: u64, n: usize) -> [Vec<f64>; 3] {
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(seed));
    let mut out = [Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n)];
    for k in 0..n {
        let m = rz.medium(&mut st, k as f64 * rz.dt_s());
        out[0].push(m.d_u);
        out[1].push(m.d_v);
        out[2].push(m.d_r);
    }
    out
}

/// Autocovariance at lag `k` about the known mean `m`.
fn autocov(x: &[f64], m: f64, k: usize) -> f64 {
    let n = x.len() - k;
    x[..n].iter().zip(&x[k..]).map(|(a, b)| (a - m) * (b - m)).sum::<f64>() / n as f64
}

fn check(what: &str, got: f64, want: f64, se: f64) {
    let z = (got - want) / se;
    eprintln!("{what:<44} got {got:>12.6}  want {want:>12.6}  SE {se:>10.3e}  z {z:>+6.2}");
    assert!(z.abs() < Z, "{what}: got {got}, want {want}, |z| = {} >= {Z}", z.abs());
}

#[test]
fn gauss_markov_mean_variance_autocorrelation_and_correlation_time() {
    let (dt, tau) = (0.05, 1.0);
    let sigma = [0.3, 0.1, 0.2];
    let mean = [0.5, 0.0, -0.2];
    let rz = randomizer(
        DisturbanceSpec::GaussMarkov {
            sigma_u: sigma[0],
            sigma_v: sigma[1],
            sigma_r: sigma[2],
            tau_s: tau,
            mean_u: mean[0],
            mean_v: mean[1],
            mean_r: mean[2],
        },
        dt,
    );
    let a: f64 = (-dt / tau).exp();
    let (runs, n) = (8usize, 100_000usize);
    let lag = (tau / dt).round() as usize; // lag tau = 20 steps
    let kmax = 5 * lag; // integrate the ACF up to 5 tau
    let mut est = [[0.0f64; 3]; 3]; // [channel][mean, var, rho(tau)]
    let mut tau_int = 0.0;
    for run_i in 0..runs {
        let xs = run(&rz, 1000 + run_i as u64, n);
        for c in 0..3 {
            let x = &xs[c];
            est[c][0] += x.iter().sum::<f64>() / n as f64 / runs as f64;
            let v = autocov(x, mean[c], 0);
            est[c][1] += v / runs as f64;
            est[c][2] += autocov(x, mean[c], lag) / v / runs as f64;
            if c == 0 {
                let s: f64 = (1..=kmax).map(|k| autocov(x, mean[c], k) / v).sum();
                tau_int += dt * (0.5 + s) / runs as f64;
            }
        }
    }
    let nn = (runs * n) as f64;
    for c in 0..3 {
        let s = sigma[c];
        check(&format!("GM ch{c} mean"), est[c][0], mean[c], s * ((1.0 + a) / ((1.0 - a) * nn)).sqrt());
        check(
            &format!("GM ch{c} variance"),
            est[c][1],
            s * s,
            s * s * (2.0 * (1.0 + a * a) / ((1.0 - a * a) * nn)).sqrt(),
        );
        let k = lag as f64;
        let a2k = a.powf(2.0 * k);
        let se_rho = (((1.0 + a * a) * (1.0 - a2k) / (1.0 - a * a) - 2.0 * k * a2k) / nn).sqrt();
        check(&format!("GM ch{c} ACF at lag tau (def e^-1)"), est[c][2], (-1.0f64).exp(), se_rho);
    }
    // expected truncated trapezoid sum of the exact ACF a^k, and its continuous limit tau
    let want = dt * (0.5 + a * (1.0 - a.powi(kmax as i32)) / (1.0 - a));
    let se = want * (2.0 * (2.0 * kmax as f64 + 1.0) / nn).sqrt();
    eprintln!("GM correlation time: definition tau = {tau} s, truncated (5 tau) discrete value {want:.6} s");
    check("GM ch0 integrated ACF time [s]", tau_int, want, se);
}

#[test]
fn gauss_markov_starts_stationary() {
    let (sigma, mean) = (0.4, -0.3);
    let rz = randomizer(
        DisturbanceSpec::GaussMarkov {
            sigma_u: sigma,
            sigma_v: 0.0,
            sigma_r: 0.0,
            tau_s: 3.0,
            mean_u: mean,
            mean_v: 0.0,
            mean_r: 0.0,
        },
        0.1,
    );
    let n = 20_000;
    let x0: Vec<f64> = (0..n)
        .map(|s| {
            let mut st = RandomizationState::default();
            rz.begin_episode(&mut st, &mut EnvRng::new(s));
            rz.medium(&mut st, 0.0).d_u
        })
        .collect();
    let m = x0.iter().sum::<f64>() / n as f64;
    let v = x0.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n as f64;
    check("GM x0 mean over episodes", m, mean, sigma / (n as f64).sqrt());
    check("GM x0 variance over episodes", v, sigma * sigma, sigma * sigma * (2.0 / n as f64).sqrt());
}

#[test]
fn piecewise_constant_dwell_times_and_values() {
    let (dt, dwell) = (0.05, 2.0);
    let (ru, rv) = ([-1.0, 1.0], [0.0, 0.5]);
    let rz =
        randomizer(DisturbanceSpec::PiecewiseConstant { d_u: ru, d_v: rv, d_r: [0.2, 0.2], mean_dwell_s: dwell }, dt);
    let n = 400_000;
    let xs = run(&rz, 7, n);
    let p = 1.0 - (-dt / dwell).exp();
    // dwell lengths (steps) of the completed segments, and the values drawn at each switch
    let mut dwells = Vec::new();
    let (mut vals_u, mut vals_v) = (Vec::new(), Vec::new());
    let mut start = 0;
    for k in 1..n {
        let changed_u = xs[0][k] != xs[0][k - 1];
        let changed_v = xs[1][k] != xs[1][k - 1];
        assert_eq!(changed_u, changed_v, "channels switch together (step {k})");
        assert_eq!(xs[2][k], 0.2);
        if changed_u {
            dwells.push((k - start) as f64);
            vals_u.push(xs[0][k]);
            vals_v.push(xs[1][k]);
            start = k;
        }
        assert!((ru[0]..ru[1]).contains(&xs[0][k]) && (rv[0]..rv[1]).contains(&xs[1][k]));
    }
    let nd = dwells.len() as f64;
    // number of switches ~ Binomial(n - 1, p)
    let n1 = (n - 1) as f64;
    check("PWC switch count", nd, n1 * p, (n1 * p * (1.0 - p)).sqrt());
    // geometric dwell: mean dt/p (= T + dt/2 + O(dt^2)), sd sqrt(1-p)/p steps
    let mean_dwell = dwells.iter().sum::<f64>() / nd * dt;
    eprintln!("PWC mean dwell definition: T = {dwell} s, on the grid dt/p = {:.6} s", dt / p);
    check("PWC mean dwell [s]", mean_dwell, dt / p, dt * (1.0 - p).sqrt() / p / nd.sqrt());
    // P(dwell > T) = exp(-1) exactly on this grid (T/dt = 40 steps)
    let q = (-1.0f64).exp();
    let frac = dwells.iter().filter(|&&d| d > dwell / dt).count() as f64 / nd;
    check("PWC P(dwell > T) (def e^-1)", frac, q, (q * (1.0 - q) / nd).sqrt());
    // values redrawn uniformly: mean (lo+hi)/2, variance (hi-lo)^2/12
    for (name, vals, r) in [("u", &vals_u, ru), ("v", &vals_v, rv)] {
        let nv = vals.len() as f64;
        let (mu, var) = (0.5 * (r[0] + r[1]), (r[1] - r[0]).powi(2) / 12.0);
        let m = vals.iter().sum::<f64>() / nv;
        let v = vals.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>() / nv;
        check(&format!("PWC {name} value mean"), m, mu, (var / nv).sqrt());
        // var of (x - mu)^2 for a uniform: (hi-lo)^4/180
        check(&format!("PWC {name} value variance"), v, var, ((r[1] - r[0]).powi(4) / 180.0 / nv).sqrt());
    }
}

#[test]
fn sinusoid_is_the_exact_step_average_with_the_drawn_amplitude_and_frequency() {
    let dt = 0.05;
    let spec = DisturbanceSpec::Sinusoidal {
        amp_u: [0.2, 0.6],
        amp_v: [0.0, 0.1],
        amp_r: [0.1, 0.3],
        freq_hz: [0.05, 0.5],
        mean_u: 0.1,
        mean_v: 0.0,
        mean_r: -0.05,
    };
    let rz = randomizer(spec, dt);
    let mean = [0.1, 0.0, -0.05];
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(11));
    let (amp, freq, phase) = st.sinusoid();
    let n = 40_000; // 2000 s
    let mut prev = [0.0; 3];
    let mut up_crossings = [0usize; 3];
    let mut peak = [0.0f64; 3];
    for k in 0..n {
        let t = k as f64 * dt;
        let m = rz.medium(&mut st, t);
        let d = [m.d_u, m.d_v, m.d_r];
        for c in 0..3 {
            let w = std::f64::consts::TAU * freq[c];
            // exact average of mean + A sin(w s + phi) over [t, t + dt]
            let avg = mean[c] + amp[c] * ((w * t + phase[c]).cos() - (w * (t + dt) + phase[c]).cos()) / (w * dt);
            assert!((d[c] - avg).abs() < 1e-9, "ch{c} step {k}: {} vs {avg}", d[c]);
            let x = d[c] - mean[c];
            if k > 0 && prev[c] < 0.0 && x >= 0.0 {
                up_crossings[c] += 1;
            }
            prev[c] = x;
            peak[c] = peak[c].max(x.abs());
        }
    }
    let t_total = n as f64 * dt;
    for c in 0..3 {
        let w = std::f64::consts::TAU * freq[c];
        let gain = (0.5 * w * dt).sin() / (0.5 * w * dt);
        eprintln!(
            "sinusoid ch{c}: A {:.4} f {:.4} Hz; crossings {} vs f T = {:.1}; peak {:.5} vs A sinc = {:.5}",
            amp[c],
            freq[c],
            up_crossings[c],
            freq[c] * t_total,
            peak[c],
            amp[c] * gain
        );
        // one upward zero crossing per period: the count is f T within 1
        assert!((up_crossings[c] as f64 - freq[c] * t_total).abs() <= 1.0);
        // sampled peak of a sinusoid: within A sinc (1 - cos(w dt / 2)) of the true peak
        let true_peak = amp[c] * gain;
        assert!(peak[c] <= true_peak + 1e-12 && peak[c] >= true_peak * (0.5 * w * dt).cos() - 1e-12);
    }
}

#[test]
fn sinusoid_settings_are_uniform_over_episodes() {
    let spec = DisturbanceSpec::Sinusoidal {
        amp_u: [0.2, 0.6],
        amp_v: [0.0, 0.1],
        amp_r: [0.1, 0.3],
        freq_hz: [0.05, 0.5],
        mean_u: 0.0,
        mean_v: 0.0,
        mean_r: 0.0,
    };
    let rz = randomizer(spec, 0.05);
    let n = 20_000;
    let (mut a_u, mut f_u, mut cos_phi, mut sin_phi) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for s in 0..n {
        let mut st = RandomizationState::default();
        rz.begin_episode(&mut st, &mut EnvRng::new(s));
        let (amp, freq, phase) = st.sinusoid();
        assert!((0.2..0.6).contains(&amp[0]) && (0.0..0.1).contains(&amp[1]) && (0.1..0.3).contains(&amp[2]));
        assert!(freq.iter().all(|f| (0.05..0.5).contains(f)));
        assert!(phase.iter().all(|p| (0.0..std::f64::consts::TAU).contains(p)));
        a_u.push(amp[0]);
        f_u.push(freq[2]);
        cos_phi.push(phase[1].cos());
        sin_phi.push(phase[1].sin());
    }
    let nf = n as f64;
    let mean = |x: &[f64]| x.iter().sum::<f64>() / nf;
    check("sinusoid A_u mean", mean(&a_u), 0.4, (0.4f64.powi(2) / 12.0 / nf).sqrt());
    check("sinusoid f_r mean [Hz]", mean(&f_u), 0.275, (0.45f64.powi(2) / 12.0 / nf).sqrt());
    // uniform phase: E cos = E sin = 0, Var = 1/2
    check("sinusoid cos(phi_v) mean", mean(&cos_phi), 0.0, (0.5 / nf).sqrt());
    check("sinusoid sin(phi_v) mean", mean(&sin_phi), 0.0, (0.5 / nf).sqrt());
}

#[test]
fn constant_kinds_hold_their_values() {
    let rz = randomizer(DisturbanceSpec::PAPER, 0.05);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(1));
    for k in 0..100 {
        let m = rz.medium(&mut st, k as f64 * 0.05);
        assert_eq!((m.d_u, m.d_v, m.d_r, m.vc_x, m.vc_y), (0.7, 0.0, 0.45, 0.0, 0.0));
    }
    let spec = DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.5], d_v: [-0.1, 0.1], d_r: [-0.3, 0.3] };
    let rz = randomizer(spec, 0.05);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(2));
    let first = rz.medium(&mut st, 0.0);
    // the same three draws as the legacy DisturbanceSpec::sample
    assert_eq!(first, spec.sample(&mut EnvRng::new(2)));
    for k in 1..100 {
        assert_eq!(rz.medium(&mut st, k as f64 * 0.05), first);
    }
}
