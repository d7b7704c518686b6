//! Fixed work for instruction counting of the batched NFTSM rollout
//! (`valgrind --tool=callgrind`, then `callgrind_annotate --inclusive=yes`: the controller is
//! `rollout_policy`'s builds, the env step `run_lanes_simd`'s): `n` envs of the default task, one
//! episode of `steps` steps each, with the given SIMD level (0 portable, 1 AVX2, 2 AVX-512;
//! valgrind runs AVX2 at most). `cargo run --release --example count_eval -- [n] [steps] [simd]`.
use auv_core::batch::{Autoreset, BatchEnv, RolloutBuffers, SimdLevel};
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::task::TaskConfig;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (n, steps) = (args.first().copied().unwrap_or(4096), args.get(1).copied().unwrap_or(50));
    let level = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512][args.get(2).copied().unwrap_or(1).min(2)];
    let cfg = TaskConfig { horizon_s: steps as f64 * TaskConfig::default().dt_s, ..TaskConfig::default() };
    let Ok(pol) = BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s) else {
        return;
    };
    let Ok(mut e) = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(1)) else {
        return;
    };
    if e.set_simd_level(level).is_err() {
        return;
    }
    let seeds: Vec<u64> = (0..n as u64).collect();
    let Ok(mut rec) = RolloutBuffers::new(n, 1, steps, false) else {
        return;
    };
    match e.rollout_baseline(&pol, 1, Some(&seeds), rec.record()) {
        Ok(d) => println!("{d} decisions, mean return {}", rec.returns.iter().sum::<f64>() / n as f64),
        Err(err) => println!("{err}"),
    }
}
