//! Parameter randomisation: the drawn scales follow their distributions (`Z = 5` standard
//! errors: iid mean `SE = σ/√N`; variance about the known mean `SE = sqrt((μ4 - σ⁴)/N)`, with
//! `μ4 = (hi - lo)⁴/80` for a uniform and `3σ⁴` for a normal), the plant parameters are the
//! scaled nominal ones and always valid, and reachable unphysical parameters are rejected at
//! configuration time.

#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::disturbances::{
    ParamRandomization, RandomizationConfig, RandomizationState, Randomizer, ScaleDist, PARAM_DIM,
};
use auv_core::dynamics::ModelParams;
use auv_core::rng::EnvRng;
use auv_core::AuvError;

const Z: f64 = 5.0;

fn check(what: &str, got: f64, want: f64, se: f64) {
    let z = (got - want) / se;
    eprintln!("{what:<44} got {got:>12.6}  want {want:>12.6}  SE {se:>10.3e}  z {z:>+6.2}");
    assert!(z.abs() < Z, "{what}: got {got}, want {want}, |z| = {} >= {Z}", z.abs());
}

fn draws(params: ParamRandomization, n: u64) -> Vec<([f64; PARAM_DIM], ModelParams)> {
    let rz =
        Randomizer::new(&RandomizationConfig { params, ..RandomizationConfig::default() }, 0.05, ModelParams::PAPER)
            .unwrap();
    let mut st = RandomizationState::default();
    (0..n)
        .map(|s| {
            let p = rz.begin_episode(&mut st, &mut EnvRng::new(s));
            assert_eq!(*rz.nominal(), ModelParams::PAPER, "the controllers' nominal model never changes");
            (st.scales(), p)
        })
        .collect()
}

#[test]
fn uniform_and_normal_scales_have_their_moments_and_scale_the_plant() {
    let params = ParamRandomization {
        m_kg: ScaleDist::Uniform { lo: 0.8, hi: 1.2 },
        xu_kg_s: ScaleDist::Normal { std: 0.1, clip: 0.6 }, // clip at 6 std: moments unaffected
        yv_dot_kg: ScaleDist::Uniform { lo: 0.5, hi: 1.5 },
        nr_dot_kgm2: ScaleDist::Fixed { scale: 0.137 },
        ..ParamRandomization::default()
    };
    let n = 20_000;
    let d = draws(params, n);
    let nf = n as f64;
    for (s, p) in &d {
        assert!((0.8..1.2).contains(&s[0]) && (0.5..1.5).contains(&s[6]) && s[7] == 0.137);
        assert!(s[1] == 1.0 && s[3] == 1.0 && s[4] == 1.0 && s[5] == 1.0);
        assert_eq!(p.m_kg, ModelParams::PAPER.m_kg * s[0]);
        assert_eq!(p.xu_kg_s, ModelParams::PAPER.xu_kg_s * s[2]);
        assert_eq!(p.yv_dot_kg, ModelParams::PAPER.yv_dot_kg * s[6]);
        assert_eq!(p.iz_kgm2, ModelParams::PAPER.iz_kgm2);
        p.validate().unwrap();
    }
    for (i, lo, hi) in [(0usize, 0.8, 1.2), (6, 0.5, 1.5)] {
        let w: f64 = hi - lo;
        let (mu, var) = (0.5 * (lo + hi), w * w / 12.0);
        let m = d.iter().map(|x| x.0[i]).sum::<f64>() / nf;
        let v = d.iter().map(|x| (x.0[i] - mu).powi(2)).sum::<f64>() / nf;
        check(&format!("uniform scale {i} mean"), m, mu, (var / nf).sqrt());
        check(&format!("uniform scale {i} variance"), v, var, ((w.powi(4) / 80.0 - var * var) / nf).sqrt());
    }
    let m = d.iter().map(|x| x.0[2]).sum::<f64>() / nf;
    let v = d.iter().map(|x| (x.0[2] - 1.0).powi(2)).sum::<f64>() / nf;
    check("normal scale mean", m, 1.0, 0.1 / nf.sqrt());
    check("normal scale variance", v, 0.01, (2.0 * 1e-4 / nf).sqrt());
}

#[test]
fn normal_scales_are_clamped_to_the_clip() {
    let (std, clip) = (0.2, 0.2); // clip at 1 std: P(clamped) = 2 (1 - Phi(1)) = 0.317311
    let params = ParamRandomization { nr_kgm2_s: ScaleDist::Normal { std, clip }, ..ParamRandomization::default() };
    let n = 20_000;
    let d = draws(params, n);
    let mut clamped = 0usize;
    for (s, _) in &d {
        assert!(s[4] >= 1.0 - clip && s[4] <= 1.0 + clip);
        if s[4] == 1.0 - clip || s[4] == 1.0 + clip {
            clamped += 1;
        }
    }
    let q = 0.317_310_507_862_914;
    check("normal clamped fraction (def 2 Q(1))", clamped as f64 / n as f64, q, (q * (1.0 - q) / n as f64).sqrt());
}

#[test]
fn unphysical_reachable_parameters_are_rejected_naming_the_parameter() {
    // a nominal set with a positive surge added mass: m - Xu_dot = 10.48 kg > 0 at the nominal,
    // but scaling m down to 0.5 reaches 15.24 - 20 < 0
    let nominal = ModelParams { xu_dot_kg: 20.0, ..ModelParams::PAPER };
    nominal.validate().unwrap();
    let cfg = RandomizationConfig {
        params: ParamRandomization { m_kg: ScaleDist::Uniform { lo: 0.5, hi: 1.0 }, ..ParamRandomization::default() },
        ..RandomizationConfig::default()
    };
    cfg.validate().unwrap();
    match Randomizer::new(&cfg, 0.05, nominal) {
        Err(AuvError::InvalidConfig { field, reason, .. }) => {
            assert_eq!(field, "randomization.params.xu_dot_kg");
            assert!(reason.contains("m_kg - xu_dot_kg"), "{reason}");
        }
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
    // the same ranges around the paper's parameters are fine
    Randomizer::new(&cfg, 0.05, ModelParams::PAPER).unwrap();
    // an invalid nominal set is reported as such
    let bad = ModelParams { xu_kg_s: 1.0, ..ModelParams::PAPER };
    assert!(matches!(
        Randomizer::new(&RandomizationConfig::default(), 0.05, bad),
        Err(AuvError::InvalidConfig { field, .. }) if field == "params.xu_kg_s"
    ));
}
