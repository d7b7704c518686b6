//! Task version 2's randomisation: the block normals, the lane-wise pre-pass, determinism of the
//! batched rollouts across batch sizes, threads and instruction sets, the flush of tiny
//! velocities, and versions 0 and 1 left on their scalar path. Task version 4's counter-based
//! draws: their layout, their distribution and the same determinism. Task version 5's
//! single-precision normals: the same slots, their distribution and the same determinism.

#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, SoaOut};
use auv_core::disturbances::processes::{normals, normals_fast};
use auv_core::disturbances::{RandomizationConfig, RandomizationState, Randomizer};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::fastmath::{box_muller, box_muller32, box_muller_block, flush_tiny, FLUSH_TINY};
use auv_core::parallel::ThreadSetting;
use auv_core::rng::{chacha8_block, counter_key, unit32, EnvRng};
use auv_core::task::{
    HeadingTerm, InitSpec, Normals, Numerics, ObservationSpec, Streams, TaskConfig, FLAG_DIM, INFO_DIM,
};
use auv_core::trajectories::{RandomSmoothSpec, TrajectorySpec};

/// Every randomisation at once (the `dr` preset's kinds, a sinusoid elsewhere), the context in
/// the observation.
fn dr_json(accel: &str) -> String {
    format!(
        r#"{{
          "context": "observation",
          "accel": {accel},
          "current": {{"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
                      "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0, "direction_sigma_rad": 0.1, "direction_tau_s": 60.0}},
          "obs_noise": {{"pos_std_m": 0.05, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.01}},
          "actuator": {{"lag_tau_s": 0.2, "delay_steps": 1}},
          "params": {{"m_kg": {{"kind": "uniform", "lo": 0.9, "hi": 1.1}},
                     "xu_kg_s": {{"kind": "normal", "std": 0.1, "clip": 0.3}}}}
        }}"#
    )
}

const GM: &str = r#"{"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0}"#;
const PIECEWISE: &str = r#"{"kind": "piecewise_constant", "d_u": [-0.3, 0.3], "d_v": [-0.1, 0.1], "d_r": [-0.2, 0.2], "mean_dwell_s": 0.5}"#;
const SINE: &str =
    r#"{"kind": "sinusoidal", "amp_u": [0.0, 0.3], "amp_v": [0.0, 0.1], "amp_r": [0.0, 0.2], "freq_hz": [0.01, 0.5]}"#;

/// The numerics of task version `version` (`TASK_VERSIONS` in auv_gym/config.py: portable
/// from 2).
fn numerics_of(version: u32) -> Numerics {
    if version >= 2 {
        Numerics::Portable
    } else {
        Numerics::Legacy
    }
}

/// The streams of task version `version`: counter-based from 4.
fn streams_of(version: u32) -> Streams {
    if version >= 4 {
        Streams::Counter
    } else {
        Streams::PerEnv
    }
}

/// The normals of task version `version`: single precision from 5.
fn normals_of(version: u32) -> Normals {
    if version >= 5 {
        Normals::Single
    } else {
        Normals::Double
    }
}

fn task(version: u32, accel: &str) -> TaskConfig {
    let mut c = TaskConfig {
        trajectory: TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT },
        disturbance: auv_core::disturbances::DisturbanceSpec::UniformConstant {
            d_u: [-0.5, 0.5],
            d_v: [-0.1, 0.1],
            d_r: [-0.3, 0.3],
        },
        horizon_s: 1.0,
        randomization: RandomizationConfig::from_json(&dr_json(accel)).unwrap(),
        observation: ObservationSpec::Extended,
        numerics: numerics_of(version),
        streams: streams_of(version),
        normals: normals_of(version),
        ..TaskConfig::default()
    };
    c.reward.heading = HeadingTerm::Body;
    c
}

/// Per env, every output of `steps` steps of random actions (env `i` seeded `1000 + i`, its
/// actions from its own stream), bit for bit.
fn rollout(e: &mut BatchEnv, steps: usize) -> Vec<Vec<u64>> {
    let n = e.len();
    let od = e.obs_dim();
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * od], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + i).collect();
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    e.reset_all(Some(&seeds), &mut out).unwrap();
    let mut act: Vec<EnvRng> = (0..n as u64).map(|i| EnvRng::new(77 + i)).collect();
    let mut trace = vec![Vec::new(); n];
    for _ in 0..steps {
        for (i, r) in act.iter_mut().enumerate() {
            let a = [r.uniform(-1.3, 1.3), r.uniform(-1.3, 1.3)];
            e.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
        }
        let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
        e.step(&mut out, None).unwrap();
        for (i, t) in trace.iter_mut().enumerate() {
            t.extend(obs[i * od..(i + 1) * od].iter().map(|x| u64::from(x.to_bits())));
            t.push(rew[i].to_bits());
            t.extend((0..FLAG_DIM).map(|k| u64::from(fl[k * n + i])));
            t.extend((0..INFO_DIM).map(|k| inf[k * n + i].to_bits()));
        }
    }
    trace
}

#[test]
fn v2_v4_and_v5_rollouts_do_not_depend_on_batch_size_threads_or_instruction_set() {
    // 30 steps of 0.05 s with a 1 s horizon: every env autoresets at least once
    // every randomisation field on, with each time-varying acceleration kind
    for (version, accel) in [2, 4, 5].into_iter().flat_map(|v| [GM, PIECEWISE, SINE].map(|a| (v, a))) {
        let cfg = task(version, accel);
        let mut reference =
            BatchEnv::with_threads(cfg.clone(), 1000, Autoreset::NextStep, ThreadSetting::Fixed(1)).unwrap();
        reference.set_simd_level(SimdLevel::Portable).unwrap();
        let want = rollout(&mut reference, 30);
        for n in [1, 7, 64, 1000] {
            for threads in [1, 2] {
                let levels = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512];
                for level in levels.into_iter().filter(|l| l.supported()) {
                    let mut e =
                        BatchEnv::with_threads(cfg.clone(), n, Autoreset::NextStep, ThreadSetting::Fixed(threads))
                            .unwrap();
                    e.set_simd_level(level).unwrap();
                    let got = rollout(&mut e, 30);
                    for i in 0..n {
                        assert!(got[i] == want[i], "env {i} of n = {n}, {threads} threads, {level:?} differs");
                    }
                }
            }
        }
    }
}

#[test]
fn v2_rollouts_follow_v1_to_rounding() {
    // the same words in the same order: v2 follows v1 to rounding over the first steps (before
    // the closed loop amplifies differences of an ulp), observation noise and all
    let steps = 15;
    let mut v1 = BatchEnv::new(task(1, GM), 64, Autoreset::Disabled).unwrap();
    let mut v2 = BatchEnv::new(task(2, GM), 64, Autoreset::Disabled).unwrap();
    let (a, b) = (rollout(&mut v1, steps), rollout(&mut v2, steps));
    assert_eq!(a.len(), b.len());
    for i in 0..64 {
        let (s1, s2) = (v1.state(i).unwrap(), v2.state(i).unwrap());
        for (p, q) in [(s1.x, s2.x), (s1.y, s2.y), (s1.psi, s2.psi), (s1.u, s2.u), (s1.v, s2.v), (s1.r, s2.r)] {
            assert!((p - q).abs() <= 1e-10 * (1.0 + p.abs()), "env {i}: {p} vs {q}");
        }
    }
}

/// A randomiser of `version` and `n` env states begun from seeds `500 + i`.
fn begun(version: u32, accel: &str, n: usize) -> (Randomizer, Vec<RandomizationState>) {
    let cfg = RandomizationConfig::from_json(&dr_json(accel)).unwrap();
    let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER)
        .unwrap()
        .with_portable(version >= 2)
        .with_counter_streams(version >= 4)
        .with_single_normals(version >= 5);
    let mut st = vec![RandomizationState::default(); n];
    for (i, z) in st.iter_mut().enumerate() {
        rz.begin_episode(z, &mut EnvRng::new(500 + i as u64));
    }
    (rz, st)
}

#[test]
fn step_lanes_equals_the_scalar_methods_env_by_env() {
    for (version, accel) in [(2, GM), (2, SINE), (4, GM), (4, SINE), (4, PIECEWISE), (5, GM), (5, SINE), (5, PIECEWISE)]
    {
        let (rz, mut block) = begun(version, accel, 8);
        assert_eq!(rz.is_counter(), version >= 4);
        assert_eq!(rz.is_single_normals(), version >= 5);
        let mut scalar = block.clone();
        let zero = State::default();
        for k in 0..50 {
            let t = [0.05 * f64::from(k); 8];
            let cmd: [[f64; 2]; 8] = std::array::from_fn(|i| [10.0 * (i as f64 - 3.5), f64::from(k % 7) - 3.0]);
            let (mut medium, mut tau, mut noise) = ([Medium::default(); 8], [[0.0; 2]; 8], [[0.0; 6]; 8]);
            rz.step_lanes(&mut block, &t, &cmd, &mut medium, &mut tau, &mut noise);
            for i in 0..8 {
                let m = rz.medium(&mut scalar[i], t[i]);
                let a = rz.actuate(&mut scalar[i], cmd[i]);
                let sm = rz.measure(&mut scalar[i], &zero);
                assert_eq!(format!("{m:?}"), format!("{:?}", medium[i]), "step {k}, env {i}");
                assert_eq!(a.map(f64::to_bits), tau[i].map(f64::to_bits));
                let want = rz.config().obs_noise.measure_with(&zero, &noise[i]);
                assert_eq!(format!("{sm:?}"), format!("{want:?}"));
            }
            assert!(block == scalar, "states differ after step {k}");
        }
    }
}

#[test]
fn v2_processes_are_v1_processes_up_to_rounding() {
    // and not bit for bit: versions 0 and 1 keep `std`'s functions (their results are those
    // committed), version 2 takes `fastmath`'s
    let (r1, mut a) = begun(1, GM, 4);
    let (r2, mut b) = begun(2, GM, 4);
    assert!(!r1.is_fast() && r2.is_fast());
    let mut differ = 0;
    for k in 0..200 {
        for i in 0..4 {
            let t = 0.05 * f64::from(k);
            let (m1, m2) = (r1.medium(&mut a[i], t), r2.medium(&mut b[i], t));
            let (n1, n2) = (r1.measure(&mut a[i], &State::default()), r2.measure(&mut b[i], &State::default()));
            let pairs = [(m1.d_u, m2.d_u), (m1.d_v, m2.d_v), (m1.d_r, m2.d_r), (m1.vc_x, m2.vc_x), (m1.vc_y, m2.vc_y)];
            let noise = [(n1.x, n2.x), (n1.y, n2.y), (n1.psi, n2.psi), (n1.u, n2.u), (n1.v, n2.v), (n1.r, n2.r)];
            for (p, q) in pairs.into_iter().chain(noise) {
                assert!((p - q).abs() <= 1e-12, "step {k}: {p} vs {q}");
                differ += usize::from(p.to_bits() != q.to_bits());
            }
        }
    }
    assert!(differ > 0, "v2 gave v1's bits: the fastmath path is not in use");
}

#[test]
fn block_normals_equal_the_scalar_kernel_lane_by_lane_and_track_std() {
    let mut rng = EnvRng::new(3);
    let mut u1 = [0.0; 8];
    let mut u2 = [0.0; 8];
    for _ in 0..20_000 {
        for k in 0..8 {
            (u1[k], u2[k]) = rng.unit_pair();
        }
        let (mut z0, mut z1) = ([0.0; 8], [0.0; 8]);
        box_muller_block(&u1, &u2, &mut z0, &mut z1);
        let (mut w0, mut w1) = ([0.0; 3], [0.0; 3]);
        box_muller_block(&[u1[0], u1[1], u1[2]], &[u2[0], u2[1], u2[2]], &mut w0, &mut w1);
        for k in 0..8 {
            let (a, b) = box_muller(u1[k], u2[k]);
            assert_eq!((a.to_bits(), b.to_bits()), (z0[k].to_bits(), z1[k].to_bits()));
            let rho = (-2.0 * u1[k].ln()).sqrt();
            let (s, c) = (std::f64::consts::TAU * u2[k]).sin_cos();
            assert!((a - rho * c).abs() <= 4e-16 * rho.max(1.0) && (b - rho * s).abs() <= 4e-16 * rho.max(1.0));
        }
        for k in 0..3 {
            assert_eq!((w0[k].to_bits(), w1[k].to_bits()), (z0[k].to_bits(), z1[k].to_bits()));
        }
    }
    // the ends of the uniforms' range: u1 = 1 gives 0, the smallest u1 the largest radius
    assert_eq!(box_muller(1.0, 0.3).0.abs(), 0.0);
    let (a, b) = box_muller(f64::EPSILON / 2.0, 0.125);
    let r = (a * a + b * b).sqrt();
    assert!((r - (2.0 * 53.0 * std::f64::consts::LN_2).sqrt()).abs() < 1e-12, "{r}");
    // the pairs of `normals_fast` are those of `normals` to rounding
    for seed in 0..1000 {
        let (x, y): ([f64; 5], [f64; 5]) = (normals_fast(&mut EnvRng::new(seed)), normals(&mut EnvRng::new(seed)));
        for (p, q) in x.iter().zip(y) {
            assert!((p - q).abs() <= 4e-15, "{p} vs {q}");
        }
    }
}

/// `Φ(x)` from `erfc` (Numerical Recipes' Chebyshev fit `erfcc`, fractional error < 1.2e-7).
fn phi(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98 + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    let erfc = t * poly.exp();
    if x >= 0.0 {
        1.0 - 0.5 * erfc
    } else {
        0.5 * erfc
    }
}

#[test]
fn block_normals_are_standard_normal() {
    // 1e6 draws in blocks of 8 lanes, each lane its own stream (as the batch draws them)
    let mut lanes: Vec<EnvRng> = (0..8).map(|i| EnvRng::new(4242 + i)).collect();
    let mut z = Vec::with_capacity(1_000_000);
    while z.len() < 1_000_000 {
        let (mut u1, mut u2) = ([0.0; 8], [0.0; 8]);
        for (k, r) in lanes.iter_mut().enumerate() {
            (u1[k], u2[k]) = r.unit_pair();
        }
        let (mut z0, mut z1) = ([0.0; 8], [0.0; 8]);
        box_muller_block(&u1, &u2, &mut z0, &mut z1);
        z.extend(z0);
        z.extend(z1);
    }
    assert_standard_normal(&mut z, 8.58);
}

/// Holds the draws `z` to a standard normal: mean, variance and kurtosis within 5 standard
/// errors, the counts beyond 3 and 4 within 5 binomial standard deviations, every draw at most
/// `r_max` in magnitude (the largest radius of the uniforms' resolution), and the
/// Kolmogorov-Smirnov distance below its 0.1 % critical value. Sorts `z`.
fn assert_standard_normal(z: &mut [f64], r_max: f64) {
    let n = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n;
    let var = z.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    let kurt = z.iter().map(|x| (x - mean).powi(4)).sum::<f64>() / n / (var * var);
    // 5 standard errors: mean 1/sqrt(n), variance sqrt(2/n), kurtosis sqrt(24/n)
    assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
    assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "variance {var}");
    assert!((kurt - 3.0).abs() < 5.0 * (24.0 / n).sqrt(), "kurtosis {kurt}");
    // tails: counts beyond 3 and 4 within 5 binomial standard deviations of 2 (1 - Φ(c)) n
    for (c, p) in [(3.0, 2.699_796e-3), (4.0, 6.334_248e-5)] {
        let k = z.iter().filter(|x| x.abs() > c).count() as f64;
        let sd = (n * p * (1.0 - p)).sqrt();
        assert!((k - n * p).abs() < 5.0 * sd, "|z| > {c}: {k} vs {}", n * p);
    }
    assert!(z.iter().all(|x| x.abs() <= r_max), "beyond the largest radius {r_max}");
    // Kolmogorov-Smirnov: sup |F_n - Φ| below the 0.1 % critical value 1.95 / sqrt(n)
    z.sort_by(f64::total_cmp);
    let mut d: f64 = 0.0;
    for (i, x) in z.iter().enumerate() {
        let f = phi(*x);
        d = d.max((f - i as f64 / n).abs()).max(((i + 1) as f64 / n - f).abs());
    }
    assert!(d < 1.95 / n.sqrt(), "KS distance {d}");
}

#[test]
fn flush_tiny_threshold() {
    assert_eq!(FLUSH_TINY, 2f64.powi(-450));
    let below = f64::from_bits(FLUSH_TINY.to_bits() - 1);
    for x in [below, -below, 1e-300, -1e-310, f64::MIN_POSITIVE / 4.0, 0.0, -0.0] {
        assert_eq!(flush_tiny(x).to_bits(), 0, "{x:e}");
    }
    for x in [FLUSH_TINY, -FLUSH_TINY, 1e-100, 0.3, -7.0, f64::INFINITY] {
        assert_eq!(flush_tiny(x).to_bits(), x.to_bits(), "{x:e}");
    }
    assert!(flush_tiny(f64::NAN).is_nan());
    // products of two values at the threshold, times factors down to 2^-120, stay normal
    assert!((FLUSH_TINY * FLUSH_TINY * 2f64.powi(-120)).is_normal());
}

#[test]
fn a_vehicle_coming_to_rest_reaches_zero_at_v2_and_subnormals_at_v1() {
    // zero actions from u = 0.5 m/s: the velocities decay geometrically (time constants 1 to
    // 6 s); after 6000 s v1 sits on subnormal numbers, v2 on exact zeros
    let start = InitSpec::Fixed { x_m: 5.0, y_m: 0.0, psi_rad: 1.5, u_m_s: 0.5, v_m_s: 0.05, r_rad_s: 0.1 };
    let mut finals = Vec::new();
    for version in [1, 2] {
        let mut cfg = TaskConfig {
            init: start,
            horizon_s: 1e5,
            lost_track_m: 1e4,
            numerics: numerics_of(version),
            ..TaskConfig::default()
        };
        cfg.randomization.actuator.lag_tau_s = 0.5; // a lag state decaying with zero commands too
        let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
        let od = e.obs_dim();
        let (mut obs, mut rew, mut fl, mut inf) =
            (vec![0f32; od], vec![0.0; 1], vec![false; FLAG_DIM], vec![0.0; INFO_DIM]);
        let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
        e.reset_all(None, &mut out).unwrap();
        e.actions_mut().fill(0.0);
        for _ in 0..120_000 {
            e.step(&mut out, None).unwrap();
        }
        let s = e.state(0).unwrap();
        let lag = e.randomization_state(0).unwrap().unwrap().lag_state();
        finals.push(([s.u, s.v, s.r], lag));
    }
    let ([u1, v1, r1], lag1) = finals[0];
    assert!(u1.is_subnormal() && r1.is_subnormal(), "v1: {u1:e} {v1:e} {r1:e}");
    assert!(lag1.iter().any(|x| x.is_subnormal()) || lag1 == [0.0; 2], "v1 lag {lag1:?}");
    let ([u2, v2, r2], lag2) = finals[1];
    assert_eq!([u2, v2, r2].map(f64::to_bits), [0; 3], "v2: {u2:e} {v2:e} {r2:e}");
    assert_eq!(lag2.map(f64::to_bits), [0; 2]);
}

#[test]
fn numerics_round_trips_and_an_unknown_value_is_rejected() {
    let mut c = TaskConfig::default();
    assert!(c.to_json().contains("\"numerics\":\"legacy\""));
    c.numerics = Numerics::Portable;
    assert!(c.to_json().contains("\"numerics\":\"portable\""));
    assert_eq!(TaskConfig::from_json(&c.to_json()).unwrap(), c);
    let e = TaskConfig::from_json(&c.to_json().replace("\"portable\"", "\"fast\"")).unwrap_err().to_string();
    assert!(e.contains("fast") && e.contains("portable"), "{e}");
}

/// The Box-Muller pair of version `version` from a block's two words.
fn pair_of(version: u32, w1: u32, w2: u32) -> (f64, f64) {
    if version >= 5 {
        box_muller32(w1, w2)
    } else {
        box_muller(1.0 - unit32(w1), unit32(w2))
    }
}

#[test]
fn v4_and_v5_draws_come_from_the_documented_block_slots() {
    // an independent reading of the layout (Randomizer::begin_episode, rng::BLOCK_PROC,
    // rng::BLOCK_NOISE): the episode stream gives the parameter scales (m_kg uniform: 1 word;
    // xu_kg_s normal: 2 words), the current's mean speed and direction (2 words), then the
    // four words of the key; block 0 the Gauss-Markov initial values and the reset's noise,
    // block c + 1 the noise of the observation after step c. Version 5 reads the same slots,
    // each pair in single precision from its two words
    for version in [4, 5] {
        draws_come_from_the_documented_block_slots(version);
    }
}

fn draws_come_from_the_documented_block_slots(version: u32) {
    let (rz, mut st) = begun(version, GM, 3);
    let sd = [0.05, 0.05, 0.01, 0.01, 0.01, 0.01];
    let pairs = |b: &[u32; 16], first: usize| -> Vec<f64> {
        (0..3)
            .flat_map(|j| {
                let (a, c) = pair_of(version, b[first + 2 * j], b[first + 2 * j + 1]);
                [a, c]
            })
            .collect()
    };
    for (i, z) in st.iter_mut().enumerate() {
        let mut episode = EnvRng::new(500 + i as u64);
        for _ in 0..5 {
            episode.next_u64();
        }
        let key = counter_key(&mut episode);
        // the stationary start of the acceleration: mean + sigma n, n from block 0's slots 0-3
        let n0 = pairs(&chacha8_block(&key, 0), 0);
        let m = rz.medium(z, 0.0);
        let want = [0.2 * n0[0], 0.05 * n0[1], 0.1 * n0[2]];
        assert_eq!([m.d_u, m.d_v, m.d_r].map(f64::to_bits), want.map(f64::to_bits), "env {i}");
        for c in 1..20u64 {
            if c > 1 {
                rz.medium(z, 0.05 * (c - 1) as f64);
            }
            let s = rz.measure(z, &State::default());
            let n = pairs(&chacha8_block(&key, c), 6);
            let got = [s.x, s.y, s.psi, s.u, s.v, s.r];
            for j in 0..6 {
                assert_eq!(got[j].to_bits(), (sd[j] * n[j]).to_bits(), "v{version} env {i}, block {c}, normal {j}");
            }
        }
    }
}

#[test]
fn v4_processes_read_their_own_slots_of_block_0_whatever_the_acceleration() {
    // piecewise_constant's three initial values from slots 0-2, the current's initial pair
    // from slots 4 and 5 (the slots it reads at every later block), not from slot 3
    let (rz, st) = begun(4, PIECEWISE, 6);
    for (i, z) in st.iter().enumerate() {
        let mut episode = EnvRng::new(500 + i as u64);
        for _ in 0..5 {
            episode.next_u64();
        }
        let b = chacha8_block(&counter_key(&mut episode), 0);
        let want = [-0.3 + 0.6 * unit32(b[0]), -0.1 + 0.2 * unit32(b[1]), -0.2 + 0.4 * unit32(b[2])];
        assert_eq!(z.accel_value().map(f64::to_bits), want.map(f64::to_bits), "env {i}");
        let (n_v, n_b) = box_muller(1.0 - unit32(b[4]), unit32(b[5]));
        let (dv, db) = z.current_variation();
        assert_eq!([dv, db].map(f64::to_bits), [0.02 * n_v, 0.1 * n_b].map(f64::to_bits), "env {i}");
    }
    assert!(rz.is_counter());
}

#[test]
fn v4_and_v5_normals_are_standard_normal_and_the_process_keeps_its_spread() {
    // the 32-bit uniforms' normals (version 4) and their single-precision pairs (version 5):
    // moments, tails and the KS distance over 1.2e6 draws of 20,000 episodes each
    let cfg = RandomizationConfig::from_json(&dr_json(GM)).unwrap();
    // the largest radius of the first uniform: sqrt(-2 ln 2^-32), and 2^-31 for version 5
    for (single, bits) in [(false, 32.0), (true, 31.0)] {
        let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER)
            .unwrap()
            .with_portable(true)
            .with_counter_streams(true)
            .with_single_normals(single);
        assert_eq!(rz.is_single_normals(), single);
        let mut z = Vec::with_capacity(1_200_000);
        let mut du = Vec::new();
        let mut st = RandomizationState::default();
        let unit = State::default();
        for e in 0..20_000u64 {
            rz.begin_episode(&mut st, &mut EnvRng::new(e));
            for k in 0..10 {
                let s = rz.measure(&mut st, &unit);
                z.extend([s.x / 0.05, s.y / 0.05, s.psi / 0.01, s.u / 0.01, s.v / 0.01, s.r / 0.01]);
                du.push(rz.medium(&mut st, 0.05 * f64::from(k)).d_u);
            }
        }
        assert_standard_normal(&mut z, (2.0 * bits * std::f64::consts::LN_2).sqrt() * (1.0 + 1e-6));
        // the Gauss-Markov acceleration is stationary: every step's d_u has the std sigma_u = 0.2
        // (the values of one episode are correlated: 20,000 episodes, std error about 0.2 / 200)
        let m = du.len() as f64;
        let s2 = du.iter().map(|x| x * x).sum::<f64>() / m;
        assert!((s2.sqrt() - 0.2).abs() < 0.006, "single {single}: std of d_u {}", s2.sqrt());
    }
}

#[test]
fn v5_draws_are_v4_s_to_single_precision_from_the_same_episode_settings() {
    // the slots are version 4's (above); the episode's settings and key as well, and the
    // values are version 4's to single precision
    let (rz, mut st) = begun(5, GM, 3);
    let (r4, mut st4) = begun(4, GM, 3);
    for (i, (z, z4)) in st.iter_mut().zip(st4.iter_mut()).enumerate() {
        assert_eq!(z.scales(), z4.scales(), "env {i}");
        assert_eq!(z.current_mean(), z4.current_mean(), "env {i}");
        for k in 0..20u32 {
            let (m, m4) = (rz.medium(z, 0.05 * f64::from(k)), r4.medium(z4, 0.05 * f64::from(k)));
            for (a, b) in [m.d_u, m.d_v, m.d_r].into_iter().zip([m4.d_u, m4.d_v, m4.d_r]) {
                assert!((a - b).abs() < 1e-6 && (k > 0 || a != b), "env {i}, step {k}: {a} against {b}");
            }
        }
    }
    // the current's stationary start: slots 4 and 5 of block 0
    let (_, st) = begun(5, PIECEWISE, 4);
    for (i, z) in st.iter().enumerate() {
        let mut episode = EnvRng::new(500 + i as u64);
        for _ in 0..5 {
            episode.next_u64();
        }
        let b = chacha8_block(&counter_key(&mut episode), 0);
        let (n_v, n_b) = box_muller32(b[4], b[5]);
        let (dv, db) = z.current_variation();
        assert_eq!([dv, db].map(f64::to_bits), [0.02 * n_v, 0.1 * n_b].map(f64::to_bits), "env {i}");
    }
}

#[test]
fn counter_streams_and_single_normals_need_their_prerequisite_and_round_trip() {
    // (version, the field's JSON, its name, the version before it, how to break its
    // prerequisite, the words of that error, an unknown value and a word of its error)
    type Break = fn(&mut TaskConfig);
    type Case<'a> = (u32, &'a str, &'a str, u32, Break, [&'a str; 2], (&'a str, &'a str), &'a str);
    let cases: [Case; 2] = [
        (
            4,
            "\"streams\":\"counter\"",
            "streams",
            3,
            |c| c.numerics = Numerics::Legacy,
            ["counter", "portable"],
            ("\"counter\"", "\"ctr\""),
            "per_env",
        ),
        (
            5,
            "\"normals\":\"single\"",
            "normals",
            4,
            |c| c.streams = Streams::PerEnv,
            ["single", "counter"],
            ("\"single\"", "\"half\""),
            "double",
        ),
    ];
    for (version, json, field, before, prerequisite, words, (from, to), allowed) in cases {
        let mut c = task(version, GM);
        assert!(c.to_json().contains(json), "{field}");
        assert_eq!(TaskConfig::from_json(&c.to_json()).unwrap(), c);
        c.validate().unwrap();
        // the default writes no key: the JSON of older configurations is unchanged
        let old = task(before, GM);
        assert!(!old.to_json().contains(field));
        assert_eq!(TaskConfig::from_json(&old.to_json()).unwrap(), old);
        prerequisite(&mut c);
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains(field) && words.iter().all(|w| e.contains(w)), "{e}");
        let e = TaskConfig::from_json(&task(version, GM).to_json().replace(from, to)).unwrap_err().to_string();
        assert!(e.contains(to.trim_matches('"')) && e.contains(allowed), "{e}");
    }
    assert_eq!(task(3, GM).streams, Streams::PerEnv);
    assert_eq!(task(4, GM).normals, Normals::Double);
    // without the counter streams the randomiser ignores the single normals (validation
    // refuses such a configuration before a batch is built)
    let cfg = RandomizationConfig::from_json(&dr_json(GM)).unwrap();
    let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER).unwrap().with_portable(true).with_single_normals(true);
    assert!(!rz.is_single_normals());
}
