//! The tests of the batch: helpers here, the tests by subject in the files below.

mod randomization;
mod rollout;
mod snapshot;
mod sources;
mod step;

use super::buffers::columns;
use super::threads::SPLIT;
use super::*;
use crate::control::{ControllerMemory, ControllerParams};
use crate::disturbances::{RandomizationConfig, CONTEXT_DIM};
use crate::dynamics::{ModelParams, State};
use crate::error::{AuvError, Result};
use crate::parallel::ThreadSetting;
use crate::policy::BaselinePolicy;
use crate::rng::EnvRng;
use crate::task::{self, ObservationSpec, RewardWeights, TaskConfig, EXT_DIM, FLAG_DIM, INFO_DIM, OBS_DIM};
use crate::trajectories::{Circle, Line, RefPoint, Trajectory, TrajectorySpec};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Column-layout buffers (`Bufs::new(n, obs_dim)`), the batch's own.
use super::SoaBufs as Bufs;

fn random_cfg() -> TaskConfig {
    TaskConfig {
        trajectory: TrajectorySpec::Random { family: crate::trajectories::RandomSmoothSpec::DEFAULT },
        disturbance: crate::disturbances::DisturbanceSpec::UniformConstant {
            d_u: [-0.5, 0.5],
            d_v: [-0.1, 0.1],
            d_r: [-0.3, 0.3],
        },
        horizon_s: 2.0,
        ..TaskConfig::default()
    }
}

/// Runs `steps` steps of random actions (seeded by `seed`) and returns every output, bit
/// for bit.
fn rollout(env: &mut BatchEnv, seeds: &[u64], steps: usize) -> Vec<u64> {
    let n = env.len();
    let mut b = env.output_buffers();
    let mut fb = env.output_buffers();
    env.reset_all(Some(seeds), &mut b.soa()).unwrap();
    let mut rng = EnvRng::new(99);
    let mut trace = Vec::new();
    for _ in 0..steps {
        for i in 0..n {
            let a = [rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3)];
            env.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
        }
        let mut fin = fb.final_out();
        let same = env.autoreset() == Autoreset::SameStep;
        env.step(&mut b.soa(), if same { Some(&mut fin) } else { None }).unwrap();
        trace.extend(b.obs.iter().map(|x| u64::from(x.to_bits())));
        trace.extend(b.reward.iter().map(|x| x.to_bits()));
        trace.extend(b.flags.iter().map(|&x| u64::from(x)));
        trace.extend(b.info.iter().map(|x| x.to_bits()));
    }
    trace
}

/// Every randomisation at once: processes, time-varying current, noise, actuator lag and
/// delay, parameter scaling, the context in the observation.
fn dr_cfg() -> TaskConfig {
    let rz = RandomizationConfig::from_json(
        r#"{
          "context": "observation",
          "accel": {"kind": "gauss_markov", "sigma_u": 0.2, "sigma_v": 0.05, "sigma_r": 0.1, "tau_s": 5.0},
          "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.14159, 3.14159],
                      "speed_sigma_m_s": 0.02, "speed_tau_s": 60.0},
          "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.01},
          "actuator": {"lag_tau_s": 0.2, "delay_steps": 1},
          "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1},
                     "xu_kg_s": {"kind": "normal", "std": 0.1, "clip": 0.3}}
        }"#,
    )
    .unwrap();
    TaskConfig { randomization: rz, ..random_cfg() }
}

/// The `-v1` task: extended observation and body heading term, here with the context too.
fn v1_dr_cfg() -> TaskConfig {
    let mut c = TaskConfig { observation: ObservationSpec::Extended, ..dr_cfg() };
    c.reward.heading = task::HeadingTerm::Body;
    c
}

/// Task version 4 with every randomisation: [`v1_dr_cfg`] with the portable numerics, the
/// integral observation and the counter-based draws.
fn v4_dr_cfg() -> TaskConfig {
    TaskConfig {
        observation: ObservationSpec::Integral,
        numerics: task::Numerics::Portable,
        streams: task::Streams::Counter,
        ..v1_dr_cfg()
    }
}

/// Steps `env` (one env) with `actions` and returns (observations, rewards, states).
fn run_one(env: &mut BatchEnv, seed: u64, actions: &[[f64; 2]]) -> (Vec<Vec<f32>>, Vec<f64>, Vec<State>) {
    let mut b = env.output_buffers();
    env.reset_all(Some(&[seed]), &mut b.soa()).unwrap();
    let (mut obs, mut rew, mut st) = (vec![b.obs.clone()], Vec::new(), vec![env.state(0).unwrap()]);
    for a in actions {
        env.actions_mut().copy_from_slice(a);
        env.step(&mut b.soa(), None).unwrap();
        obs.push(b.obs.clone());
        rew.push(b.reward[0]);
        st.push(env.state(0).unwrap());
    }
    (obs, rew, st)
}

fn actions(k: usize) -> Vec<[f64; 2]> {
    let mut rng = EnvRng::new(5);
    (0..k).map(|_| [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)]).collect()
}

fn with_rz(json: &str) -> TaskConfig {
    TaskConfig { randomization: RandomizationConfig::from_json(json).unwrap(), ..random_cfg() }
}

fn policy(cfg: &TaskConfig) -> BaselinePolicy {
    BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s).unwrap()
}
