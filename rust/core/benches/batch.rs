//! Criterion benches of the batch kernel: step throughput by batch size, instruction set and
//! thread count, the batched baseline rollout, and the fast math kernels.
//!
//! `cargo bench -p auv_core --bench batch` (all), or filter: `-- step/`, `-- threads/`,
//! `-- rollout`, `-- fastmath`. Throughput is reported in env-steps (elements) per second.

// A bench that cannot set itself up should stop loudly.
#![allow(clippy::expect_used)]

use std::hint::black_box;
use std::time::Duration;

use auv_core::batch::{Autoreset, BatchEnv, RolloutBuffers, SimdLevel, SoaBufs};
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::task::{TaskConfig, OBS_DIM};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// A batch of the default task (`auv_gym/Tracking-v0`) with NEXT_STEP autoreset, reset with
/// seeds `0..n` and constant mid-range actions.
fn env(n: usize, threads: usize) -> (BatchEnv, SoaBufs) {
    let mut e = BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::NextStep, ThreadSetting::Fixed(threads))
        .expect("valid config");
    let mut b = e.output_buffers();
    let seeds: Vec<u64> = (0..n as u64).collect();
    e.reset_all(Some(&seeds), &mut b.soa()).expect("sizes match");
    for (k, a) in e.actions_mut().iter_mut().enumerate() {
        *a = if k % 2 == 0 { 0.4 } else { -0.2 };
    }
    (e, b)
}

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("step");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    for &n in &[1usize, 64, 1024, 4096, 16384] {
        for level in [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512] {
            if !level.supported() {
                continue;
            }
            let (mut e, mut b) = env(n, 1);
            e.set_simd_level(level).expect("supported");
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(format!("{level:?}"), n), &n, |bench, _| {
                bench.iter(|| e.step(black_box(&mut b.soa()), None).expect("valid"))
            });
        }
    }
    g.finish();
}

fn threads(c: &mut Criterion) {
    let mut g = c.benchmark_group("threads");
    g.measurement_time(Duration::from_secs(2)).warm_up_time(Duration::from_millis(500));
    for &n in &[1024usize, 2048, 4096, 8192, 16384, 65536] {
        for t in [1usize, 2] {
            let (mut e, mut b) = env(n, t);
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(BenchmarkId::new(format!("{t}"), n), &n, |bench, _| {
                bench.iter(|| e.step(black_box(&mut b.soa()), None).expect("valid"))
            });
        }
    }
    g.finish();
}

fn rollout(c: &mut Criterion) {
    let mut g = c.benchmark_group("rollout");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let cfg = TaskConfig::default();
    let pol =
        BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s).expect("valid");
    for n in [1024usize, 4096] {
        let (mut e, _) = env(n, 1);
        let k = cfg.max_steps() as usize;
        let mut rec = RolloutBuffers::new(n, 1, k, false).expect("memory");
        let seeds: Vec<u64> = (0..n as u64).collect();
        // one episode of 600 steps per env
        g.throughput(Throughput::Elements((n * k) as u64));
        g.bench_function(format!("nftsm_{n}x1"), |bench| {
            bench.iter(|| e.rollout_baseline(&pol, 1, Some(&seeds), black_box(rec.record())).expect("valid"))
        });
    }
    g.finish();
}

/// `BaselinePolicy::act` alone (NFTSM, paper case 2) on 1024 observation rows of reset envs,
/// row by row (scalar), and the same rows through `PolicyBatch::act` (chunks of 8, vectorised).
fn policy(c: &mut Criterion) {
    let mut g = c.benchmark_group("policy");
    let cfg = TaskConfig::default();
    let pol =
        BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s).expect("valid");
    let n = 1024;
    let (_, b) = env(n, 1);
    let rows: Vec<[f32; OBS_DIM]> =
        b.obs.chunks_exact(OBS_DIM).map(|r| <[f32; OBS_DIM]>::try_from(r).expect("row")).collect();
    let mut mem = vec![auv_core::control::ControllerMemory::new(&pol.params); n];
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("nftsm_act", |bench| {
        bench.iter(|| {
            let mut acc = 0.0;
            for (m, row) in mem.iter_mut().zip(&rows) {
                acc += pol.act(m, black_box(row)).action[0];
            }
            acc
        })
    });
    // the same rows through `PolicyBatch::act` (what the Python predictors call)
    let mut batch = auv_core::policy::PolicyBatch::new(pol, n).expect("valid");
    let mut actions = vec![0f32; 2 * n];
    g.bench_function("nftsm_policy_batch", |bench| {
        bench.iter(|| batch.act(black_box(&b.obs), None, &mut actions).expect("valid"))
    });
    g.finish();
}

fn fastmath(c: &mut Criterion) {
    let mut g = c.benchmark_group("fastmath");
    let xs: Vec<f64> = (0..4096).map(|i| -50.0 + 0.0243 * i as f64).collect();
    let mut out = vec![0.0; 4096];
    g.throughput(Throughput::Elements(xs.len() as u64));
    g.bench_function("sin_cos_fast", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                let (s, c) = auv_core::fastmath::sin_cos_fast(x);
                *o = s + c;
            }
        })
    });
    g.bench_function("std_sin_cos", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                let (s, c) = x.sin_cos();
                *o = s + c;
            }
        })
    });
    // the libm calls of one NFTSM decision: 8 `powf` (sig, abs_pow), 4 `tanh`, 4 `cosh`
    g.bench_function("std_powf", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                *o = x.abs().powf(5.0 / 3.0);
            }
        })
    });
    g.bench_function("std_tanh", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                *o = (0.1 * x).tanh();
            }
        })
    });
    g.bench_function("std_cosh", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                *o = (0.1 * x).cosh();
            }
        })
    });
    // their replacements (compiled for the baseline target here: SSE2, two lanes)
    g.bench_function("pow_fast", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                *o = auv_core::fastmath::pow_fast(x.abs(), 5.0 / 3.0);
            }
        })
    });
    g.bench_function("tanh_sech2", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                let (t, s) = auv_core::fastmath::tanh_sech2(0.1 * x);
                *o = t + s;
            }
        })
    });
    g.bench_function("exp_fast", |b| {
        b.iter(|| {
            for (o, &x) in out.iter_mut().zip(black_box(&xs)) {
                *o = auv_core::fastmath::exp_fast(x * 0.1);
            }
        })
    });
    g.finish();
}

criterion_group!(benches, step, threads, rollout, policy, fastmath);
criterion_main!(benches);
