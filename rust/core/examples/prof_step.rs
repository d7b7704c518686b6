//! Quick step-throughput probe (median of repeats):
//! `cargo run --release --example prof_step -- [n] [threads] [simd: 0 portable, 1 avx2, 2 avx512]`.
use auv_core::batch::{Autoreset, BatchEnv, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let n = args.first().copied().unwrap_or(4096);
    let threads = args.get(1).copied().unwrap_or(1);
    let Ok(mut e) =
        BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::NextStep, ThreadSetting::Fixed(threads))
    else {
        return;
    };
    let level = match args.get(2).copied() {
        Some(0) => Some(auv_core::batch::SimdLevel::Portable),
        Some(1) => Some(auv_core::batch::SimdLevel::Avx2),
        Some(2) => Some(auv_core::batch::SimdLevel::Avx512),
        _ => None,
    };
    if let Some(l) = level {
        if e.set_simd_level(l).is_err() {
            return;
        }
    }
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * OBS_DIM], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    if e.reset_all(Some(&seeds), &mut out).is_err() {
        return;
    }
    let mut rng = auv_core::rng::EnvRng::new(1);
    let steps = (4_000_000 / n).max(20);
    let mut rates = Vec::new();
    for _ in 0..7 {
        for a in e.actions_mut().iter_mut() {
            *a = rng.uniform(-1.0, 1.0);
        }
        let t = std::time::Instant::now();
        for _ in 0..steps {
            if e.step(&mut out, None).is_err() {
                return;
            }
        }
        rates.push((n * steps) as f64 / t.elapsed().as_secs_f64() / 1e6);
    }
    rates.sort_by(f64::total_cmp);
    println!(
        "n={n} threads={threads} {:?}: median {:.1} M env-steps/s (min {:.1}, max {:.1})",
        e.simd_level(),
        rates[3],
        rates[0],
        rates[6]
    );
}
