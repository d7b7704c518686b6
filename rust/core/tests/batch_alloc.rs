//! No heap allocation per step: a counting global allocator around the batch's step, reset
//! and autoreset paths.
//!
//! The counter is process-wide, so this test has its own `main` (`harness = false` in
//! Cargo.toml): with libtest's harness, its threads (the main thread waiting for the test
//! thread) allocate now and then and made the count flaky under load.

// Test scenarios are plain functions called from `main`.
#![allow(clippy::unwrap_used)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use auv_core::batch::{Autoreset, BatchEnv, RolloutBuffers, SoaFinalOut, SoaOut};
use auv_core::control::ControllerParams;
use auv_core::disturbances::{DisturbanceSpec, RandomizationConfig};
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::rng::EnvRng;
use auv_core::task::{Numerics, TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};
use auv_core::trajectories::{RandomSmoothSpec, TrajectorySpec};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made while running `f`.
fn count(f: impl FnOnce()) -> usize {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    f();
    COUNTING.store(false, Ordering::SeqCst);
    ALLOCS.load(Ordering::SeqCst)
}

struct Bufs {
    obs: Vec<f32>,
    reward: Vec<f64>,
    flags: Vec<bool>,
    info: Vec<f64>,
    fobs: Vec<f32>,
    fflags: Vec<bool>,
    finfo: Vec<f64>,
}

impl Bufs {
    fn new(n: usize) -> Self {
        Bufs {
            obs: vec![0.0; n * OBS_DIM],
            reward: vec![0.0; n],
            flags: vec![false; n * FLAG_DIM],
            info: vec![0.0; n * INFO_DIM],
            fobs: vec![0.0; n * OBS_DIM],
            fflags: vec![false; n * FLAG_DIM],
            finfo: vec![0.0; n * INFO_DIM],
        }
    }
}

/// Random trajectories and disturbances, short episodes and a tight lost-track distance:
/// every episode-drawing path runs many times in a few hundred steps.
fn busy_cfg() -> TaskConfig {
    TaskConfig {
        trajectory: TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT },
        disturbance: DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.5], d_v: [-0.1, 0.1], d_r: [-0.3, 0.3] },
        horizon_s: 1.0,
        lost_track_m: 1.5,
        ..TaskConfig::default()
    }
}

fn fill_actions(e: &mut BatchEnv, rng: &mut EnvRng) {
    for a in e.actions_mut() {
        *a = rng.uniform(-1.2, 1.2);
    }
}

/// [`busy_cfg`] under every randomisation at once (the per-env processes, noise, actuator
/// and parameter scaling of the randomised step path).
fn busy_dr_cfg() -> TaskConfig {
    let rz = RandomizationConfig::from_json(
        r#"{
          "context": "info",
          "accel": {"kind": "piecewise_constant", "d_u": [-0.3, 0.3], "d_v": [-0.1, 0.1], "d_r": [-0.2, 0.2],
                    "mean_dwell_s": 0.3},
          "current": {"kind": "random", "speed_m_s": [0.0, 0.3], "direction_rad": [-3.0, 3.0],
                      "speed_sigma_m_s": 0.02, "speed_tau_s": 5.0, "direction_sigma_rad": 0.1, "direction_tau_s": 5.0},
          "obs_noise": {"pos_std_m": 0.05, "heading_std_rad": 0.01, "vel_std_m_s": 0.01, "yaw_rate_std_rad_s": 0.01},
          "actuator": {"lag_tau_s": 0.2, "delay_steps": 3},
          "params": {"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1}, "nr_kgm2_s": {"kind": "normal", "std": 0.1}}
        }"#,
    )
    .unwrap();
    TaskConfig { randomization: rz, ..busy_cfg() }
}

/// The scenarios run one after the other: the counter is process-wide.
fn main() {
    stepping_resetting_and_autoresetting_allocate_nothing(busy_cfg());
    stepping_resetting_and_autoresetting_allocate_nothing(busy_dr_cfg());
    // task version 2: the random references drawn into the bank in place
    stepping_resetting_and_autoresetting_allocate_nothing(TaskConfig { numerics: Numerics::Portable, ..busy_cfg() });
    rollout_allocates_per_call_not_per_step();
    parallel_steps_allocate_nothing();
    println!("no_allocation_per_step: ok");
}

fn stepping_resetting_and_autoresetting_allocate_nothing(cfg: TaskConfig) {
    let mut rng = EnvRng::new(1);
    let steps = 400;
    for (n, mode, threads) in [
        (1, Autoreset::Disabled, 1),
        (1000, Autoreset::NextStep, 1),
        (1000, Autoreset::SameStep, 1),
        (9, Autoreset::NextStep, 1),
    ] {
        let mut e = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(threads)).unwrap();
        let mut b = Bufs::new(n);
        let seeds: Vec<u64> = (0..n as u64).collect();
        let mut ended = 0usize;
        let allocs = count(|| {
            let mut out = SoaOut { obs: &mut b.obs, reward: &mut b.reward, flags: &mut b.flags, info: &mut b.info };
            e.reset_all(Some(&seeds), &mut out).unwrap();
            for _ in 0..steps {
                fill_actions(&mut e, &mut rng);
                let mut fin = SoaFinalOut { obs: &mut b.fobs, flags: &mut b.fflags, info: &mut b.finfo };
                let fin = if mode == Autoreset::SameStep { Some(&mut fin) } else { None };
                e.step(&mut out, fin).unwrap();
                for i in 0..n {
                    if out.flags[i] || out.flags[n + i] {
                        ended += 1;
                        if mode == Autoreset::Disabled {
                            e.reset_env(i, None, None, &mut out).unwrap();
                        }
                    }
                }
            }
        });
        assert!(ended > n, "only {ended} episodes ended (n = {n}, {mode:?})");
        assert_eq!(allocs, 0, "{allocs} allocations in {steps} steps (n = {n}, {mode:?})");
    }
}

fn rollout_allocates_per_call_not_per_step() {
    // the rollout allocates its buffers once per call, however many steps it runs (the record
    // is the caller's)
    let n = 64;
    let policy = |cfg: &TaskConfig| {
        BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s).unwrap()
    };
    let mut per_call = Vec::new();
    for horizon_s in [1.0, 10.0] {
        let cfg = TaskConfig { horizon_s, lost_track_m: 100.0, ..TaskConfig::default() };
        let pol = policy(&cfg);
        let k = cfg.max_steps() as usize;
        let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
        let mut rec = RolloutBuffers::new(n, 2, k, false).unwrap();
        per_call.push(count(|| {
            e.rollout_baseline(&pol, 2, None, rec.record()).unwrap();
        }));
    }
    assert_eq!(per_call[0], per_call[1], "allocations grow with the number of steps: {per_call:?}");
}

fn parallel_steps_allocate_nothing() {
    // the hand-off to the workers is a sequence number and a borrowed job: no allocation
    let n = 4096;
    for mode in [Autoreset::NextStep, Autoreset::SameStep] {
        let mut e = BatchEnv::with_threads(busy_cfg(), n, mode, ThreadSetting::Fixed(2)).unwrap();
        let mut b = Bufs::new(n);
        let mut rng = EnvRng::new(3);
        let allocs = count(|| {
            let mut out = SoaOut { obs: &mut b.obs, reward: &mut b.reward, flags: &mut b.flags, info: &mut b.info };
            e.reset_all(None, &mut out).unwrap();
            for k in 0..300 {
                if k % 100 == 0 {
                    std::thread::sleep(std::time::Duration::from_millis(1)); // the workers park
                }
                fill_actions(&mut e, &mut rng);
                let mut fin = SoaFinalOut { obs: &mut b.fobs, flags: &mut b.fflags, info: &mut b.finfo };
                let fin = if mode == Autoreset::SameStep { Some(&mut fin) } else { None };
                e.step(&mut out, fin).unwrap();
            }
        });
        assert_eq!(allocs, 0, "{allocs} allocations in 300 parallel steps ({mode:?})");
    }
}
