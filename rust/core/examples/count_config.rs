//! Fixed work of any task configuration for instruction counting and cache simulation
//! (`valgrind --tool=callgrind --cache-sim=yes`) and for `perf stat`:
//! `count_config CONFIG.json [n] [steps] [simd]` resets `n` envs (seeds `0..n`), sets random
//! actions uniform in [-1, 1] (fixed seed), and steps `steps` times on one thread with
//! `NextStep` autoreset (`simd`: 0 portable, 1 AVX2, 2 AVX-512; default: the detected level).
//! Two runs with different `steps` give the per-env-step cost by difference (set-up and the
//! first reset cancel), e.g. `docs/performance.md`, "Where the time goes". Also prints the
//! wall time of the steps per env-step (meaningful outside valgrind: with `simd` = 1 it times
//! the AVX2 code whose instructions callgrind counts). The JSON is a full
//! `TaskConfig` (Python: `json.dumps(auv_gym.build_config(**kwargs))`).
use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM};

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let Some(Ok(text)) = argv.first().map(std::fs::read_to_string) else {
        eprintln!("usage: count_config CONFIG.json [n] [steps] [simd]");
        std::process::exit(2);
    };
    let cfg = match TaskConfig::from_json(&text).and_then(|c| c.validate().map(|()| c)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let num: Vec<usize> = argv.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let n = num.first().copied().unwrap_or(4096);
    let steps = num.get(1).copied().unwrap_or(40);
    let Ok(mut e) = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(1)) else {
        std::process::exit(1);
    };
    if let Some(&lv) = num.get(2) {
        let level = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512][lv.min(2)];
        if e.set_simd_level(level).is_err() {
            eprintln!("SIMD level {lv} is not available here");
            std::process::exit(1);
        }
    }
    let od = e.obs_dim();
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * od], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    if e.reset_all(Some(&seeds), &mut out).is_err() {
        std::process::exit(1);
    }
    let mut rng = auv_core::rng::EnvRng::new(1);
    for a in e.actions_mut().iter_mut() {
        *a = rng.uniform(-1.0, 1.0);
    }
    let t = std::time::Instant::now();
    for _ in 0..steps {
        if e.step(&mut out, None).is_err() {
            std::process::exit(1);
        }
    }
    let ns = t.elapsed().as_secs_f64() * 1e9 / (n * steps.max(1)) as f64;
    // the outputs are used, so no step is optimised away
    println!("{} ({ns:.1} ns/env-step over the {steps} steps)", out.reward.iter().sum::<f64>());
}
