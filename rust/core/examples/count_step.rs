//! Fixed work for instruction counting (`valgrind --tool=callgrind`): `n` envs, `steps` steps,
//! with the given SIMD level (0 portable, 1 AVX2, 2 AVX-512).
use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (n, steps) = (args.first().copied().unwrap_or(4096), args.get(1).copied().unwrap_or(100));
    let level = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512][args.get(2).copied().unwrap_or(1).min(2)];
    let Ok(mut e) = BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::NextStep, ThreadSetting::Fixed(1))
    else {
        return;
    };
    if e.set_simd_level(level).is_err() {
        return;
    }
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * OBS_DIM], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    let seeds: Vec<u64> = (0..n as u64).collect();
    let _ = e.reset_all(Some(&seeds), &mut out);
    let mut rng = auv_core::rng::EnvRng::new(1);
    for a in e.actions_mut().iter_mut() {
        *a = rng.uniform(-1.0, 1.0);
    }
    for _ in 0..steps {
        let _ = e.step(&mut out, None);
    }
    println!("{}", out.reward.iter().sum::<f64>());
}
