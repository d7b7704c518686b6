//! Property tests of the parsers a user or a file feeds (issue 14, item 13): the task
//! configuration (`TaskConfig::from_json` + `validate`, then a batch built from it), the
//! randomisation schema and the snapshot (`serde_json` into `Snapshot`, then
//! `BatchEnv::restore`). Arbitrary text and structured mutations of valid documents must only
//! ever give `Err` or a value that works: never a panic, and a restored snapshot steps with
//! finite outputs. Case counts are bounded so the file runs in seconds.

#![allow(clippy::unwrap_used, clippy::panic, clippy::indexing_slicing)]

use auv_core::batch::{Autoreset, BatchEnv, Snapshot, SoaBufs};
use auv_core::disturbances::RandomizationConfig;
use auv_core::task::TaskConfig;
use proptest::prelude::*;
use serde_json::Value;

const DR: &str = r#"{
  "accel": {"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0},
  "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
              "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0},
  "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01},
  "actuator": {"lag_tau_s": 0.2, "delay_steps": 2},
  "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1}},
  "context": "observation"
}"#;

fn dr_config() -> TaskConfig {
    TaskConfig { randomization: RandomizationConfig::from_json(DR).unwrap(), ..TaskConfig::default() }
}

/// Every leaf path of a JSON document.
fn leaves(v: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                path.push(Value::String(k.clone()));
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(Value::from(i));
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn at<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match k {
        Value::String(s) => &mut v[s.as_str()],
        Value::Number(n) => &mut v[n.as_u64().unwrap() as usize],
        _ => unreachable!(),
    })
}

/// A JSON number, the extremes and the edges of the types' ranges weighted up.
fn any_number() -> impl Strategy<Value = Value> {
    prop_oneof![
        any::<i64>().prop_map(Value::from),
        any::<u64>().prop_map(Value::from),
        prop::num::f64::NORMAL.prop_map(Value::from),
        prop::sample::select(vec![
            0.0,
            -0.0,
            1e308,
            -1e308,
            1e-308,
            5e-324,
            1e6,
            -1e6,
            4294967295.0,
            4294967296.0,
            -1.0,
            1.5,
            100.0
        ])
        .prop_map(Value::from),
        prop::sample::select(vec![u64::from(u32::MAX), u64::from(u32::MAX) + 1, u64::MAX, 16, 17])
            .prop_map(Value::from),
    ]
}

/// A JSON value of any kind, mostly numbers (the mutations that parse).
fn any_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        1 => Just(Value::Null),
        1 => any::<bool>().prop_map(Value::from),
        8 => any_number(),
        1 => "[a-z_]{0,12}".prop_map(Value::from),
    ];
    leaf.prop_recursive(3, 16, 4, |inner| {
        prop_oneof![
            6 => inner.clone(),
            1 => prop::collection::vec(inner.clone(), 0..4).prop_map(Value::Array),
            1 => prop::collection::btree_map("[a-z_]{1,8}", inner, 0..4)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

/// Whether every observation, reward and info is finite.
fn finite(b: &SoaBufs) -> bool {
    b.obs.iter().all(|x| x.is_finite())
        && b.reward.iter().all(|x| x.is_finite())
        && b.info.iter().all(|x| x.is_finite())
}

/// Steps a batch a few times (actions in and beyond [-1, 1]); every output must be finite.
fn steps_soundly(env: &mut BatchEnv, steps: usize) {
    let mut b = env.output_buffers();
    for k in 0..steps {
        let a = if k % 2 == 0 { 0.7 } else { -1.4 };
        env.actions_mut().fill(a);
        env.step(&mut b.soa(), None).unwrap();
        assert!(finite(&b), "non-finite output at step {k}");
    }
}

/// A batch stepped a little, so its snapshot holds non-trivial values.
fn stepped(cfg: TaskConfig) -> BatchEnv {
    let mut env = BatchEnv::new(cfg, 2, Autoreset::NextStep).unwrap();
    let mut b = env.output_buffers();
    env.reset_all(Some(&[3, 4]), &mut b.soa()).unwrap();
    steps_soundly(&mut env, 3);
    env
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text_is_never_a_panic(s in ".{0,200}") {
        let _ = TaskConfig::from_json(&s).map(|c| c.validate());
        let _ = RandomizationConfig::from_json(&s).map(|c| c.validate());
        let _ = serde_json::from_str::<Snapshot>(&s);
    }

    #[test]
    fn a_mutated_config_is_an_error_or_a_working_batch(pick in any::<prop::sample::Index>(), v in any_json(), dr in any::<bool>()) {
        let base = if dr { dr_config() } else { TaskConfig::default() };
        let mut doc = serde_json::to_value(&base).unwrap();
        let mut paths = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut paths);
        let path = pick.get(&paths).clone();
        *at(&mut doc, &path) = v;
        let text = doc.to_string();
        if let Ok(cfg) = TaskConfig::from_json(&text) {
            if cfg.validate().is_ok() {
                // a valid configuration builds and steps (one env: sizes stay small)
                if let Ok(mut env) = BatchEnv::new(cfg, 1, Autoreset::NextStep) {
                    steps_soundly(&mut env, 2);
                }
            }
        }
    }

    #[test]
    fn a_mutated_snapshot_is_an_error_or_restores_to_a_sound_batch(
        pick in any::<prop::sample::Index>(),
        v in any_json(),
        dr in any::<bool>(),
    ) {
        let cfg = if dr { dr_config() } else { TaskConfig::default() };
        let mut env = stepped(cfg);
        let good = env.snapshot();
        let mut doc = serde_json::to_value(&good).unwrap();
        let mut paths = Vec::new();
        leaves(&doc, &mut Vec::new(), &mut paths);
        // the random streams' words are any value by construction and would take most picks
        paths.retain(|p| !p.iter().any(|k| k.as_str().is_some_and(|k| k.ends_with("rng"))));
        let path = pick.get(&paths).clone();
        *at(&mut doc, &path) = v;
        if let Ok(s) = serde_json::from_value::<Snapshot>(doc) {
            match env.restore(s) {
                Ok(()) => steps_soundly(&mut env, 8),
                // a rejected snapshot leaves the batch as it was
                Err(_) => prop_assert_eq!(env.snapshot(), good),
            }
        }
    }
}

/// Found by `a_mutated_config_is_an_error_or_a_working_batch`: a Gauss-Markov `tau_s` of
/// 7.8e-96 s passed validation and put `1 / (2 π τ) = inf` into the context observation.
#[test]
fn a_time_constant_whose_rate_overflows_is_rejected() {
    let mut doc = serde_json::to_value(dr_config()).unwrap();
    doc["randomization"]["accel"]["tau_s"] = Value::from(7.828845508261954e-96);
    let err = TaskConfig::from_json(&doc.to_string()).and_then(|c| c.validate()).unwrap_err();
    assert!(err.to_string().contains("randomization.accel.tau_s"), "{err}");
    doc["randomization"]["accel"]["tau_s"] = Value::from(auv_core::disturbances::TIME_CONSTANT_MIN_S);
    let cfg = TaskConfig::from_json(&doc.to_string()).unwrap();
    cfg.validate().unwrap();
    steps_soundly(&mut BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap(), 3);
}
