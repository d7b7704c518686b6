//! No heap allocation per step (STYLE §6): a counting global allocator around
//! `begin_episode`, `medium`, `actuate`, `measure` and `context` with every process on.
//!
//! The counter is process-wide, so this test has its own `main` (`harness = false` in
//! Cargo.toml, as `batch_alloc.rs`): under libtest's harness its other threads allocated now
//! and then while the test counted, and the test failed under load.

#![allow(clippy::unwrap_used, clippy::panic)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use auv_core::disturbances::{
    ActuatorSpec, CurrentSpec, DisturbanceSpec, NoiseSpec, ParamRandomization, RandomizationConfig, RandomizationState,
    Randomizer, ScaleDist,
};
use auv_core::dynamics::{ModelParams, State};
use auv_core::rng::EnvRng;

struct Counting;

static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    stepping_allocates_nothing();
    println!("stepping_allocates_nothing: ok");
}

fn stepping_allocates_nothing() {
    let accels = [
        DisturbanceSpec::GaussMarkov {
            sigma_u: 0.1,
            sigma_v: 0.1,
            sigma_r: 0.1,
            tau_s: 1.0,
            mean_u: 0.0,
            mean_v: 0.0,
            mean_r: 0.0,
        },
        DisturbanceSpec::PiecewiseConstant { d_u: [0.0, 1.0], d_v: [0.0, 1.0], d_r: [0.0, 1.0], mean_dwell_s: 0.5 },
        DisturbanceSpec::Sinusoidal {
            amp_u: [0.1, 0.2],
            amp_v: [0.1, 0.2],
            amp_r: [0.1, 0.2],
            freq_hz: [0.1, 1.0],
            mean_u: 0.0,
            mean_v: 0.0,
            mean_r: 0.0,
        },
    ];
    let mut rzs = Vec::new();
    for accel in accels {
        let cfg = RandomizationConfig {
            accel,
            current: CurrentSpec::Random {
                speed_m_s: [0.1, 0.3],
                direction_rad: [-1.0, 1.0],
                speed_sigma_m_s: 0.02,
                speed_tau_s: 30.0,
                direction_sigma_rad: 0.1,
                direction_tau_s: 30.0,
            },
            obs_noise: NoiseSpec { pos_std_m: 0.1, heading_std_rad: 0.01, vel_std_m_s: 0.01, yaw_rate_std_rad_s: 0.01 },
            actuator: ActuatorSpec { lag_tau_s: 0.2, delay_steps: 5 },
            params: ParamRandomization {
                m_kg: ScaleDist::Uniform { lo: 0.9, hi: 1.1 },
                nr_kgm2_s: ScaleDist::Normal { std: 0.1, clip: 0.3 },
                ..ParamRandomization::default()
            },
            ..RandomizationConfig::default()
        };
        rzs.push(Randomizer::new(&cfg, 0.05, ModelParams::PAPER).unwrap());
    }
    let mut states = vec![RandomizationState::default(); 4];
    let mut rngs: Vec<EnvRng> = (0..4).map(EnvRng::new).collect();
    let s = State { x: 1.0, u: 0.5, ..State::default() };
    let mut sink = 0.0;
    let before = ALLOCS.load(Ordering::SeqCst);
    for rz in &rzs {
        for (st, rng) in states.iter_mut().zip(rngs.iter_mut()) {
            for _episode in 0..3 {
                let p = rz.begin_episode(st, rng);
                sink += p.m_kg;
                for k in 0..500 {
                    let m = rz.medium(st, k as f64 * 0.05);
                    let a = rz.actuate(st, [1.0, -1.0]);
                    let o = rz.measure(st, &s);
                    sink += m.d_u + m.vc_x + a[0] + o.x;
                }
                sink += rz.context(st)[0];
            }
        }
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(sink.is_finite());
    assert_eq!(after - before, 0, "allocations while stepping");
}
