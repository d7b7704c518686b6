//! The randomisation schema: validation names every invalid field, JSON round trips, unknown
//! fields are rejected, the legacy `DisturbanceSpec` forms still parse; seeding, snapshots and
//! the documented draw order; the context vector.

#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::disturbances::{
    ActuatorSpec, ContextSpec, CurrentSpec, DisturbanceSpec, NoiseSpec, ParamRandomization, RandomizationConfig,
    RandomizationState, Randomizer, ScaleDist, CONTEXT_DIM, CONTEXT_NAMES,
};
use auv_core::dynamics::{ModelParams, State};
use auv_core::rng::EnvRng;
use auv_core::AuvError;

const EXAMPLE: &str = r#"{
  "accel": {"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0},
  "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
              "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0},
  "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01},
  "actuator": {"lag_tau_s": 0.2, "delay_steps": 1},
  "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1},
             "xu_kg_s": {"kind": "normal", "std": 0.1, "clip": 0.3}},
  "context": "info"
}"#;

fn example() -> RandomizationConfig {
    RandomizationConfig::from_json(EXAMPLE).unwrap()
}

fn gm() -> DisturbanceSpec {
    DisturbanceSpec::GaussMarkov {
        sigma_u: 0.1,
        sigma_v: 0.1,
        sigma_r: 0.1,
        tau_s: 1.0,
        mean_u: 0.0,
        mean_v: 0.0,
        mean_r: 0.0,
    }
}

fn random_current() -> CurrentSpec {
    CurrentSpec::Random {
        speed_m_s: [0.1, 0.3],
        direction_rad: [-1.0, 1.0],
        speed_sigma_m_s: 0.02,
        speed_tau_s: 30.0,
        direction_sigma_rad: 0.1,
        direction_tau_s: 30.0,
    }
}

fn sinusoid(freq_hz: [f64; 2]) -> DisturbanceSpec {
    DisturbanceSpec::Sinusoidal {
        amp_u: [0.1, 0.2],
        amp_v: [0.0, 0.1],
        amp_r: [0.0, 0.1],
        freq_hz,
        mean_u: 0.0,
        mean_v: 0.0,
        mean_r: 0.0,
    }
}

fn field_of(r: auv_core::Result<()>) -> String {
    match r {
        Err(AuvError::InvalidConfig { field, value, reason }) => {
            assert!(!value.is_empty() && !reason.is_empty());
            field
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn default_is_off_and_the_example_round_trips() {
    let d = RandomizationConfig::default();
    assert!(d.is_off() && d.context == ContextSpec::Off);
    assert_eq!(RandomizationConfig::from_json("{}").unwrap(), d);
    d.validate().unwrap();
    let e = example();
    e.validate_for(0.05, &ModelParams::PAPER).unwrap();
    assert!(!e.is_off());
    assert_eq!(e.context, ContextSpec::Info);
    assert_eq!(e.obs_noise.vel_std_m_s, 0.0); // omitted fields take their defaults
    assert_eq!(e.params.iz_kgm2, ScaleDist::Fixed { scale: 1.0 });
    assert!(matches!(e.current, CurrentSpec::Random { direction_sigma_rad, direction_tau_s, .. }
        if direction_sigma_rad == 0.0 && direction_tau_s == 60.0));
    assert_eq!(RandomizationConfig::from_json(&e.to_json()).unwrap(), e);
    for accel in [DisturbanceSpec::PAPER, sinusoid([0.1, 0.2]), gm(), DisturbanceSpec::None] {
        let c = RandomizationConfig { accel, current: random_current(), ..e };
        assert_eq!(RandomizationConfig::from_json(&c.to_json()).unwrap(), c);
    }
    let pw = RandomizationConfig::from_json(
        r#"{"accel": {"kind": "piecewise_constant", "d_u": [-1, 1], "d_v": [0, 0], "d_r": [-0.2, 0.2], "mean_dwell_s": 4}}"#,
    )
    .unwrap();
    assert_eq!(RandomizationConfig::from_json(&pw.to_json()).unwrap(), pw);
    let ctx: RandomizationConfig = RandomizationConfig::from_json(r#"{"context": "observation"}"#).unwrap();
    assert_eq!(ctx.context, ContextSpec::Observation);
}

#[test]
fn legacy_disturbance_forms_still_parse_and_serialise_the_same() {
    let cases = [
        (r#"{"kind": "none"}"#, DisturbanceSpec::None),
        (r#"{"kind": "constant", "d_u": 0.7, "d_v": 0.0, "d_r": 0.45}"#, DisturbanceSpec::PAPER),
        (
            r#"{"kind": "uniform_constant", "d_u": [-0.5, 0.5], "d_v": [-0.1, 0.1], "d_r": [-0.3, 0.3]}"#,
            DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.5], d_v: [-0.1, 0.1], d_r: [-0.3, 0.3] },
        ),
    ];
    for (json, spec) in cases {
        let parsed: DisturbanceSpec = serde_json::from_str(json).unwrap();
        assert_eq!(parsed, spec);
        let a: serde_json::Value = serde_json::from_str(json).unwrap();
        assert_eq!(serde_json::to_value(spec).unwrap(), a);
        let cfg = RandomizationConfig::from_json(&format!(r#"{{"accel": {json}}}"#)).unwrap();
        assert_eq!(cfg.accel, spec);
        spec.validate().unwrap();
    }
    // and the legacy validation keeps its field names
    let bad = DisturbanceSpec::Constant { d_u: 0.0, d_v: f64::NAN, d_r: 0.0 };
    assert_eq!(field_of(bad.validate()), "disturbance.d_v");
}

#[test]
fn unknown_fields_and_kinds_are_rejected() {
    for json in [
        r#"{"bogus": 1}"#,
        r#"{"accel": {"kind": "constant", "d_u": 0, "d_v": 0, "d_r": 0, "d_w": 1}}"#,
        r#"{"accel": {"kind": "gauss_markov", "sigma_u": 0, "sigma_v": 0, "sigma_r": 0, "tau_s": 1, "sigma": 1}}"#,
        r#"{"accel": {"kind": "wavy"}}"#,
        r#"{"current": {"kind": "constant", "speed_m_s": 0.1, "direction_rad": 0, "depth_m": 3}}"#,
        r#"{"obs_noise": {"pos_std": 0.1}}"#,
        r#"{"actuator": {"delay": 1}}"#,
        r#"{"actuator": {"delay_steps": 1.5}}"#,
        r#"{"params": {"mass": {"kind": "fixed"}}}"#,
        r#"{"params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1, "mid": 1.0}}}"#,
        r#"{"context": "sometimes"}"#,
    ] {
        assert!(matches!(RandomizationConfig::from_json(json), Err(AuvError::Parse(_))), "accepted {json}");
    }
}

#[test]
fn validation_names_every_invalid_field() {
    let nan = f64::NAN;
    let base = RandomizationConfig::default();
    let accel = |a: DisturbanceSpec| RandomizationConfig { accel: a, ..base };
    let current = |c: CurrentSpec| RandomizationConfig { current: c, ..base };
    let noise = |n: NoiseSpec| RandomizationConfig { obs_noise: n, ..base };
    let act = |lag_tau_s: f64, delay_steps: u32| RandomizationConfig {
        actuator: ActuatorSpec { lag_tau_s, delay_steps },
        ..base
    };
    let par = |p: ParamRandomization| RandomizationConfig { params: p, ..base };
    let pw = |d_r: [f64; 2], mean_dwell_s: f64| DisturbanceSpec::PiecewiseConstant {
        d_u: [0.0, 1.0],
        d_v: [0.0, 0.0],
        d_r,
        mean_dwell_s,
    };
    let gm_with = |sigma_u: f64, tau_s: f64, mean_r: f64| DisturbanceSpec::GaussMarkov {
        sigma_u,
        sigma_v: 0.0,
        sigma_r: 0.0,
        tau_s,
        mean_u: 0.0,
        mean_v: 0.0,
        mean_r,
    };
    let sin_with = |amp_u: [f64; 2], freq_hz: [f64; 2], mean_v: f64| DisturbanceSpec::Sinusoidal {
        amp_u,
        amp_v: [0.0, 0.0],
        amp_r: [0.0, 0.0],
        freq_hz,
        mean_u: 0.0,
        mean_v,
        mean_r: 0.0,
    };
    let rc = |speed: [f64; 2], s_sig: f64, s_tau: f64, d_sig: f64, d_tau: f64| CurrentSpec::Random {
        speed_m_s: speed,
        direction_rad: [0.0, 1.0],
        speed_sigma_m_s: s_sig,
        speed_tau_s: s_tau,
        direction_sigma_rad: d_sig,
        direction_tau_s: d_tau,
    };
    let p = ParamRandomization::default();
    let cases: Vec<(RandomizationConfig, &str)> = vec![
        (accel(DisturbanceSpec::Constant { d_u: nan, d_v: 0.0, d_r: 0.0 }), "randomization.accel.d_u"),
        (
            accel(DisturbanceSpec::UniformConstant { d_u: [0.0, 0.0], d_v: [1.0, 0.0], d_r: [0.0, 0.0] }),
            "randomization.accel.d_v",
        ),
        (accel(pw([0.0, 200.0], 1.0)), "randomization.accel.d_r"),
        (accel(pw([0.0, 0.0], 0.0)), "randomization.accel.mean_dwell_s"),
        (accel(pw([0.0, 0.0], nan)), "randomization.accel.mean_dwell_s"),
        (accel(sin_with([-0.1, 0.2], [0.1, 0.2], 0.0)), "randomization.accel.amp_u"),
        (accel(sin_with([0.1, 0.2], [0.1, nan], 0.0)), "randomization.accel.freq_hz"),
        (accel(sin_with([0.1, 0.2], [0.3, 0.2], 0.0)), "randomization.accel.freq_hz"),
        (accel(sin_with([0.1, 0.2], [0.1, 0.2], f64::INFINITY)), "randomization.accel.mean_v"),
        (accel(gm_with(-0.1, 1.0, 0.0)), "randomization.accel.sigma_u"),
        (accel(gm_with(0.1, 0.0, 0.0)), "randomization.accel.tau_s"),
        (accel(gm_with(0.1, -1.0, 0.0)), "randomization.accel.tau_s"),
        (accel(gm_with(0.1, 1.0, 1e3)), "randomization.accel.mean_r"),
        (current(CurrentSpec::Constant { speed_m_s: -0.1, direction_rad: 0.0 }), "randomization.current.speed_m_s"),
        (current(CurrentSpec::Constant { speed_m_s: 0.1, direction_rad: 10.0 }), "randomization.current.direction_rad"),
        (current(rc([0.5, 0.2], 0.0, 1.0, 0.0, 1.0)), "randomization.current.speed_m_s"),
        (current(rc([0.0, 6.0], 0.0, 1.0, 0.0, 1.0)), "randomization.current.speed_m_s"),
        (current(rc([0.0, 1.0], -0.01, 1.0, 0.0, 1.0)), "randomization.current.speed_sigma_m_s"),
        (current(rc([0.0, 1.0], 0.01, 0.0, 0.0, 1.0)), "randomization.current.speed_tau_s"),
        (current(rc([0.0, 1.0], 0.01, 1.0, 4.0, 1.0)), "randomization.current.direction_sigma_rad"),
        (current(rc([0.0, 1.0], 0.01, 1.0, 0.1, nan)), "randomization.current.direction_tau_s"),
        (noise(NoiseSpec { pos_std_m: -0.1, ..NoiseSpec::default() }), "randomization.obs_noise.pos_std_m"),
        (noise(NoiseSpec { heading_std_rad: nan, ..NoiseSpec::default() }), "randomization.obs_noise.heading_std_rad"),
        (noise(NoiseSpec { vel_std_m_s: 11.0, ..NoiseSpec::default() }), "randomization.obs_noise.vel_std_m_s"),
        (
            noise(NoiseSpec { yaw_rate_std_rad_s: -1.0, ..NoiseSpec::default() }),
            "randomization.obs_noise.yaw_rate_std_rad_s",
        ),
        (act(-0.1, 0), "randomization.actuator.lag_tau_s"),
        (act(nan, 0), "randomization.actuator.lag_tau_s"),
        (act(0.1, 17), "randomization.actuator.delay_steps"),
        (
            par(ParamRandomization { m_kg: ScaleDist::Uniform { lo: 0.0, hi: 1.0 }, ..p }),
            "randomization.params.m_kg.lo",
        ),
        (
            par(ParamRandomization { iz_kgm2: ScaleDist::Uniform { lo: 1.2, hi: 1.1 }, ..p }),
            "randomization.params.iz_kgm2.lo",
        ),
        (
            par(ParamRandomization { xu_kg_s: ScaleDist::Uniform { lo: 0.9, hi: 11.0 }, ..p }),
            "randomization.params.xu_kg_s.hi",
        ),
        (
            par(ParamRandomization { yv_kg_s: ScaleDist::Normal { std: -0.1, clip: 0.5 }, ..p }),
            "randomization.params.yv_kg_s.std",
        ),
        (
            par(ParamRandomization { nr_kgm2_s: ScaleDist::Normal { std: 0.1, clip: 1.0 }, ..p }),
            "randomization.params.nr_kgm2_s.clip",
        ),
        (
            par(ParamRandomization { xu_dot_kg: ScaleDist::Fixed { scale: 0.0 }, ..p }),
            "randomization.params.xu_dot_kg.scale",
        ),
        (
            par(ParamRandomization { yv_dot_kg: ScaleDist::Fixed { scale: nan }, ..p }),
            "randomization.params.yv_dot_kg.scale",
        ),
        (
            par(ParamRandomization { nr_dot_kgm2: ScaleDist::Normal { std: nan, clip: 0.5 }, ..p }),
            "randomization.params.nr_dot_kgm2.std",
        ),
    ];
    for (cfg, want) in cases {
        assert_eq!(field_of(cfg.validate()), want, "{cfg:?}");
        // Randomizer::new runs the same checks first
        assert_eq!(field_of(Randomizer::new(&cfg, 0.05, ModelParams::PAPER).map(|_| ())), want);
    }
    // checks that need the control period
    let fast = accel(sinusoid([0.1, 10.0]));
    fast.validate().unwrap();
    assert_eq!(field_of(Randomizer::new(&fast, 0.05, ModelParams::PAPER).map(|_| ())), "randomization.accel.freq_hz");
    Randomizer::new(&fast, 0.01, ModelParams::PAPER).unwrap();
    assert_eq!(field_of(Randomizer::new(&base, 0.0, ModelParams::PAPER).map(|_| ())), "dt_s");
    // the message names the field, the value and the range
    let msg = act(0.1, 17).validate().unwrap_err().to_string();
    assert!(
        msg.contains("randomization.actuator.delay_steps") && msg.contains("17") && msg.contains("[0, 16]"),
        "{msg}"
    );
}

/// Everything a stepping loop would read over `episodes` episodes of `steps` steps.
fn rollout(rz: &Randomizer, seed: u64, episodes: usize, steps: usize) -> Vec<f64> {
    let mut rng = EnvRng::new(seed);
    let mut st = RandomizationState::default();
    let mut out = Vec::new();
    let s = State { x: 1.0, y: 2.0, psi: 0.5, u: 0.7, v: 0.0, r: 0.1 };
    for _ in 0..episodes {
        let p = rz.begin_episode(&mut st, &mut rng);
        out.extend([p.m_kg, p.xu_kg_s]);
        out.extend(rz.context(&st));
        let m0 = rz.measure(&mut st, &s);
        out.extend(m0.to_array());
        for k in 0..steps {
            let m = rz.medium(&mut st, k as f64 * rz.dt_s());
            out.extend([m.d_u, m.d_v, m.d_r, m.vc_x, m.vc_y]);
            out.extend(rz.actuate(&mut st, [(k as f64).sin(), 1.0]));
            out.extend(rz.measure(&mut st, &s).to_array());
        }
    }
    out
}

#[test]
fn a_seed_reproduces_everything_exactly_and_different_seeds_differ() {
    for accel in [
        example().accel,
        sinusoid([0.1, 0.5]),
        DisturbanceSpec::PiecewiseConstant { d_u: [-1.0, 1.0], d_v: [0.0, 0.1], d_r: [0.0, 0.1], mean_dwell_s: 0.5 },
    ] {
        let rz = Randomizer::new(&RandomizationConfig { accel, ..example() }, 0.05, ModelParams::PAPER).unwrap();
        let a = rollout(&rz, 42, 3, 200);
        let b = rollout(&rz, 42, 3, 200);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&b));
        let c = rollout(&rz, 43, 3, 200);
        assert_eq!(a.len(), c.len());
        assert_ne!(bits(&a), bits(&c));
    }
}

#[test]
fn a_snapshot_of_the_state_continues_bit_for_bit() {
    let rz = Randomizer::new(&example(), 0.05, ModelParams::PAPER).unwrap();
    let mut rng = EnvRng::new(7);
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut rng);
    let s = State { x: 1.0, ..State::default() };
    for k in 0..123 {
        rz.medium(&mut st, k as f64 * 0.05);
        rz.actuate(&mut st, [1.0, -1.0]);
        rz.measure(&mut st, &s);
    }
    let json = serde_json::to_string(&(&st, &rng)).unwrap();
    let (mut st2, mut rng2): (RandomizationState, EnvRng) = serde_json::from_str(&json).unwrap();
    assert_eq!(st2, st);
    for k in 123..400 {
        let t = k as f64 * 0.05;
        assert_eq!(rz.medium(&mut st, t), rz.medium(&mut st2, t));
        assert_eq!(rz.actuate(&mut st, [0.5, 0.5]), rz.actuate(&mut st2, [0.5, 0.5]));
        assert_eq!(rz.measure(&mut st, &s), rz.measure(&mut st2, &s));
    }
    assert_eq!(rz.begin_episode(&mut st, &mut rng), rz.begin_episode(&mut st2, &mut rng2));
    assert_eq!(rz.context(&st), rz.context(&st2));
}

/// `rng` advanced by `n` raw draws.
fn advanced(seed: u64, n: usize) -> EnvRng {
    let mut r = EnvRng::new(seed);
    for _ in 0..n {
        r.next_u64();
    }
    r
}

#[test]
fn the_episode_stream_draws_follow_the_documented_order_and_count() {
    let mut st = RandomizationState::default();
    // 1 (m uniform) + 2 (xu normal) + 9 (sinusoid) + 2 (current) + 1 (process seed) + 1 (noise seed)
    let cfg = RandomizationConfig { accel: sinusoid([0.1, 0.5]), current: random_current(), ..example() };
    let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER).unwrap();
    for seed in 0..20 {
        let mut rng = EnvRng::new(seed);
        rz.begin_episode(&mut st, &mut rng);
        assert_eq!(rng, advanced(seed, 16));
    }
    // the first draw is the mass scale: U[0.9, 1.1) from the first word
    let mut rng = EnvRng::new(3);
    rz.begin_episode(&mut st, &mut rng);
    assert_eq!(st.scales()[0], EnvRng::new(3).uniform(0.9, 1.1));
    // only constant kinds: exactly the legacy DisturbanceSpec::sample draws
    for (accel, n) in [
        (DisturbanceSpec::None, 0),
        (DisturbanceSpec::PAPER, 0),
        (DisturbanceSpec::UniformConstant { d_u: [0.0, 1.0], d_v: [0.0, 1.0], d_r: [0.0, 1.0] }, 3),
    ] {
        let rz =
            Randomizer::new(&RandomizationConfig { accel, ..RandomizationConfig::default() }, 0.05, ModelParams::PAPER)
                .unwrap();
        let mut rng = EnvRng::new(9);
        rz.begin_episode(&mut st, &mut rng);
        assert_eq!(rng, advanced(9, n));
        // steps never touch the episode stream
        for k in 0..10 {
            rz.medium(&mut st, k as f64 * 0.05);
        }
        assert_eq!(rng, advanced(9, n));
    }
}

#[test]
fn the_next_episode_does_not_depend_on_the_length_of_this_one() {
    let rz = Randomizer::new(&example(), 0.05, ModelParams::PAPER).unwrap();
    let next = |steps: usize| {
        let mut rng = EnvRng::new(11);
        let mut st = RandomizationState::default();
        rz.begin_episode(&mut st, &mut rng);
        for k in 0..steps {
            rz.medium(&mut st, k as f64 * 0.05);
            rz.measure(&mut st, &State::default());
        }
        let p = rz.begin_episode(&mut st, &mut rng);
        (p, rz.medium(&mut st, 0.0), rng)
    };
    let a = next(0);
    assert_eq!(next(10), a);
    assert_eq!(next(1000), a);
}

#[test]
fn the_context_has_the_documented_layout_and_is_constant_over_an_episode() {
    assert_eq!(CONTEXT_NAMES.len(), CONTEXT_DIM);
    let mut names = CONTEXT_NAMES.to_vec();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), CONTEXT_DIM, "names are unique");
    let idx = |n: &str| CONTEXT_NAMES.iter().position(|x| *x == n).unwrap();

    let e = example();
    let rz = Randomizer::new(&e, 0.05, ModelParams::PAPER).unwrap();
    let mut st = RandomizationState::default();
    rz.begin_episode(&mut st, &mut EnvRng::new(5));
    let c = rz.context(&st);
    assert_eq!(&c[..8], &st.scales()[..]);
    assert_eq!([c[idx("d_u_mean")], c[idx("d_u_amp")], c[idx("d_v_amp")], c[idx("d_r_amp")]], [0.0, 0.2, 0.05, 0.1]);
    assert!((c[idx("d_u_freq_hz")] - 1.0 / (std::f64::consts::TAU * 5.0)).abs() < 1e-15);
    let (v, b) = st.current_mean();
    assert_eq!(
        [c[idx("current_speed_m_s")], c[idx("current_dir_cos")], c[idx("current_dir_sin")]],
        [v, b.cos(), b.sin()]
    );
    assert_eq!([c[idx("actuator_lag_tau_s")], c[idx("actuator_delay_steps")]], [0.2, 1.0]);
    for k in 0..500 {
        rz.medium(&mut st, k as f64 * 0.05);
        rz.actuate(&mut st, [1.0, 1.0]);
    }
    assert_eq!(rz.context(&st), c);

    // sinusoid: amplitude and frequency as drawn; constant kinds: the value
    let rz = Randomizer::new(
        &RandomizationConfig { accel: sinusoid([0.1, 0.5]), ..RandomizationConfig::default() },
        0.05,
        ModelParams::PAPER,
    )
    .unwrap();
    rz.begin_episode(&mut st, &mut EnvRng::new(6));
    let (amp, freq, _) = st.sinusoid();
    let c = rz.context(&st);
    assert_eq!([c[11], c[12], c[13]], amp);
    for i in 0..3 {
        assert!((c[14 + i] - freq[i]).abs() < 1e-15);
    }
    let rz = Randomizer::new(
        &RandomizationConfig { accel: DisturbanceSpec::PAPER, ..RandomizationConfig::default() },
        0.05,
        ModelParams::PAPER,
    )
    .unwrap();
    rz.begin_episode(&mut st, &mut EnvRng::new(6));
    let c = rz.context(&st);
    assert_eq!(&c[8..11], &[0.7, 0.0, 0.45]);
    assert_eq!(&c[11..], &[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    assert_eq!(&c[..8], &[1.0; 8]);
}

#[test]
fn the_context_stays_within_its_bounds() {
    let accels = [
        DisturbanceSpec::None,
        DisturbanceSpec::PAPER,
        DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.7], d_v: [-0.1, 0.1], d_r: [0.0, 0.3] },
        DisturbanceSpec::PiecewiseConstant { d_u: [-1.0, 0.5], d_v: [0.0, 0.1], d_r: [0.1, 0.2], mean_dwell_s: 2.0 },
        sinusoid([0.1, 0.5]),
        example().accel,
    ];
    let currents = [CurrentSpec::None, CurrentSpec::Constant { speed_m_s: 0.2, direction_rad: 2.0 }, random_current()];
    for accel in accels {
        for current in currents {
            let cfg = RandomizationConfig { accel, current, ..example() };
            let rz = Randomizer::new(&cfg, 0.05, ModelParams::PAPER).unwrap();
            let b = rz.context_bounds();
            let mut st = RandomizationState::default();
            let mut rng = EnvRng::new(1);
            let mut reached = [0.0f64; CONTEXT_DIM];
            for _ in 0..2000 {
                rz.begin_episode(&mut st, &mut rng);
                for (i, c) in rz.context(&st).iter().enumerate() {
                    assert!(c.abs() <= b[i], "{} = {c} outside +-{} for {cfg:?}", CONTEXT_NAMES[i], b[i]);
                    reached[i] = reached[i].max(c.abs());
                }
            }
            // the bounds are tight: 2000 episodes come within 1 % of each (but the direction's
            // cos and sin, bounded by 1 whatever the directions)
            for i in (0..CONTEXT_DIM).filter(|i| !CONTEXT_NAMES[*i].starts_with("current_dir")) {
                assert!(reached[i] >= 0.99 * b[i], "{}: reached {} of {}", CONTEXT_NAMES[i], reached[i], b[i]);
            }
        }
    }
}
