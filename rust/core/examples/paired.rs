//! Side-by-side timing of task configurations in one process, for ratios on a shared, noisy
//! machine: `paired A.json B.json [C.json ...] -- [n] [steps] [rounds] [threads]` builds one
//! batch of `n` envs per configuration (seeds `0..n`, random actions uniform in [-1, 1],
//! `NextStep` autoreset, `threads` threads), steps each 200 times to reach a steady state of
//! resets, then for `rounds` rounds steps each batch `steps` times in turn (the order reversed
//! every other round) and prints, per configuration, the median ns per env-step with its
//! quartiles and the median of the per-round ratios to the first configuration.
//!
//! The slices of one round follow each other within milliseconds, so a busy spell of the
//! machine (other tenants, frequency changes) hits every configuration of that round alike,
//! and the per-round ratios spread far less than timings taken in separate processes
//! (`docs/performance.md`, "Prefetching the randomisation state"). The batches share the
//! caches, as batches of one trainer would not: compare configurations of one run, not runs.
//! The JSON is a full `TaskConfig` (Python: `json.dumps(auv_gym.build_config(**kwargs))`).
use auv_core::batch::{Autoreset, BatchEnv, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM};

/// One configuration's batch and its output buffers.
struct Run {
    env: BatchEnv,
    obs: Vec<f32>,
    reward: Vec<f64>,
    flags: Vec<bool>,
    info: Vec<f64>,
}

impl Run {
    fn new(path: &str, n: usize, threads: usize) -> Result<Run, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
        let cfg =
            TaskConfig::from_json(&text).and_then(|c| c.validate().map(|()| c)).map_err(|e| format!("{path}: {e}"))?;
        let mut env = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(threads))
            .map_err(|e| format!("{path}: {e}"))?;
        let od = env.obs_dim();
        let (mut obs, mut reward, mut flags, mut info) =
            (vec![0f32; n * od], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
        let seeds: Vec<u64> = (0..n as u64).collect();
        let mut out = SoaOut { obs: &mut obs, reward: &mut reward, flags: &mut flags, info: &mut info };
        env.reset_all(Some(&seeds), &mut out).map_err(|e| format!("{path}: {e}"))?;
        let mut rng = auv_core::rng::EnvRng::new(1);
        for a in env.actions_mut().iter_mut() {
            *a = rng.uniform(-1.0, 1.0);
        }
        Ok(Run { env, obs, reward, flags, info })
    }

    /// Steps `steps` times; ns per env-step.
    fn time(&mut self, steps: usize) -> Result<f64, String> {
        let n = self.reward.len();
        let mut out =
            SoaOut { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info };
        let t = std::time::Instant::now();
        for _ in 0..steps {
            self.env.step(&mut out, None).map_err(|e| e.to_string())?;
        }
        Ok(t.elapsed().as_secs_f64() * 1e9 / (n * steps.max(1)) as f64)
    }
}

/// The `q`-quantile of `v` (nearest rank below).
fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    // the index is a rank in [0, len)
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss, clippy::cast_precision_loss)]
    let k = ((s.len().saturating_sub(1)) as f64 * q) as usize;
    s.get(k).copied().unwrap_or(f64::NAN)
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let split = argv.iter().position(|a| a == "--").unwrap_or(argv.len());
    let (paths, rest) = argv.split_at(split);
    let num: Vec<usize> = rest.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let arg = |k: usize, default: usize| num.get(k).copied().unwrap_or(default);
    let (n, steps, rounds, threads) = (arg(0, 4096), arg(1, 20), arg(2, 41), arg(3, 1));
    if paths.is_empty() {
        eprintln!("usage: paired A.json [B.json ...] -- [n] [steps] [rounds] [threads]");
        std::process::exit(2);
    }
    let mut runs = Vec::new();
    for p in paths {
        match Run::new(p, n, threads) {
            Ok(r) => runs.push(r),
            Err(e) => {
                eprintln!("{e}");
                std::process::exit(2);
            }
        }
    }
    let mut times = vec![Vec::new(); runs.len()];
    let mut order: Vec<usize> = (0..runs.len()).collect();
    for round in 0..=rounds {
        for &j in &order {
            // round 0 is the warm-up (200 steps each), not recorded
            let Some(run) = runs.get_mut(j) else { continue };
            match run.time(if round == 0 { 200 } else { steps }) {
                Ok(ns) if round > 0 => times[j].push(ns),
                Ok(_) => {}
                Err(e) => {
                    eprintln!("{e}");
                    std::process::exit(1);
                }
            }
        }
        order.reverse();
    }
    println!("N = {n}, {threads} thread(s), {rounds} rounds of {steps} steps; ns/env-step median (quartiles), per-round ratio to the first: median (quartiles)");
    for (p, t) in paths.iter().zip(&times) {
        let ratio: Vec<f64> = t.iter().zip(&times[0]).map(|(a, b)| a / b).collect();
        println!(
            "{:44} {:8.1} ({:.1}-{:.1})  {:.3} ({:.3}-{:.3})",
            p.rsplit('/').next().unwrap_or(p),
            quantile(t, 0.5),
            quantile(t, 0.25),
            quantile(t, 0.75),
            quantile(&ratio, 0.5),
            quantile(&ratio, 0.25),
            quantile(&ratio, 0.75)
        );
    }
}
