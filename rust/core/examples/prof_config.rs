//! Step-throughput probe of any task configuration (median of repeats), e.g. to compare the
//! randomisation paths: `cargo run --release --example prof_config -- CONFIG.json [n] [threads]
//! [steps] [zero]` (`zero`: zero actions instead of random ones). The JSON is a full `TaskConfig`
//! (Python: `json.dumps(auv_gym.build_config(**kwargs))`).
use auv_core::batch::{Autoreset, BatchEnv, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM};

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let Some(Ok(text)) = argv.first().map(std::fs::read_to_string) else {
        eprintln!("usage: prof_config CONFIG.json [n] [threads] [steps] [zero]");
        return;
    };
    let cfg = match TaskConfig::from_json(&text).and_then(|c| c.validate().map(|()| c)) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}");
            return;
        }
    };
    let num: Vec<usize> = argv.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let zero = argv.iter().any(|a| a == "zero");
    let n = num.first().copied().unwrap_or(4096);
    let threads = num.get(1).copied().unwrap_or(1);
    let Ok(mut e) = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(threads)) else {
        return;
    };
    let od = e.obs_dim();
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * od], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    if e.reset_all(Some(&seeds), &mut out).is_err() {
        return;
    }
    let mut rng = auv_core::rng::EnvRng::new(1);
    let steps = num.get(2).copied().unwrap_or((2_000_000 / n).max(20));
    let mut ns = Vec::new();
    for _ in 0..7 {
        for a in e.actions_mut().iter_mut() {
            *a = if zero { 0.0 } else { rng.uniform(-1.0, 1.0) };
        }
        let t = std::time::Instant::now();
        for _ in 0..steps {
            if e.step(&mut out, None).is_err() {
                return;
            }
        }
        ns.push(t.elapsed().as_secs_f64() * 1e9 / (n * steps) as f64);
    }
    ns.sort_by(f64::total_cmp);
    println!("n={n} threads={threads}: median {:.1} ns/env-step (min {:.1}, max {:.1})", ns[3], ns[0], ns[6]);
}
