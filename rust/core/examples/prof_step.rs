//! Step-throughput probe (median of 7 repeats) of the default task or of any task
//! configuration, e.g. to compare the randomisation paths:
//! `cargo run --release --example prof_step -- [CONFIG.json] [n] [threads] [steps] [zero]
//! [portable|avx2|avx512]`. `CONFIG.json` is a full `TaskConfig` (Python:
//! `json.dumps(auv_gym.build_config(**kwargs))`; default: `auv_gym/Tracking-v0`'s), `zero` steps
//! with zero actions instead of random ones, and the instruction set defaults to the best one
//! the CPU has.
use auv_core::batch::{Autoreset, BatchEnv, SimdLevel};
use auv_core::parallel::ThreadSetting;
use auv_core::task::TaskConfig;

const USAGE: &str = "usage: prof_step [CONFIG.json] [n] [threads] [steps] [zero] [portable|avx2|avx512]";

fn config(path: Option<&String>) -> Result<TaskConfig, String> {
    let Some(path) = path else { return Ok(TaskConfig::default()) };
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let cfg = TaskConfig::from_json(&text).map_err(|e| e.to_string())?;
    cfg.validate().map_err(|e| e.to_string())?;
    Ok(cfg)
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let num: Vec<usize> = argv.iter().filter_map(|a| a.parse().ok()).collect();
    let zero = argv.iter().any(|a| a == "zero");
    let level = argv.iter().find_map(|a| match a.as_str() {
        "portable" => Some(SimdLevel::Portable),
        "avx2" => Some(SimdLevel::Avx2),
        "avx512" => Some(SimdLevel::Avx512),
        _ => None,
    });
    let path = argv.iter().find(|a| a.ends_with(".json"));
    let known = |a: &String| {
        a.parse::<usize>().is_ok()
            || a.ends_with(".json")
            || ["zero", "portable", "avx2", "avx512"].contains(&a.as_str())
    };
    if let Some(a) = argv.iter().find(|a| !known(a)) {
        eprintln!("unknown argument {a:?}; {USAGE}");
        return;
    }
    let cfg = match config(path) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("{e}; {USAGE}");
            return;
        }
    };
    let n = num.first().copied().unwrap_or(4096);
    let threads = num.get(1).copied().unwrap_or(1);
    let Ok(mut e) = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(threads)) else {
        eprintln!("invalid n = {n} or threads = {threads}");
        return;
    };
    if let Some(l) = level {
        if e.set_simd_level(l).is_err() {
            eprintln!("{l:?} is not supported by this CPU");
            return;
        }
    }
    let mut out = e.output_buffers();
    let seeds: Vec<u64> = (0..n as u64).collect();
    if e.reset_all(Some(&seeds), &mut out.soa()).is_err() {
        return;
    }
    let mut rng = auv_core::rng::EnvRng::new(1);
    let steps = num.get(2).copied().unwrap_or((4_000_000 / n).max(20));
    let mut ns = Vec::new();
    for _ in 0..7 {
        for a in e.actions_mut().iter_mut() {
            *a = if zero { 0.0 } else { rng.uniform(-1.0, 1.0) };
        }
        let t = std::time::Instant::now();
        for _ in 0..steps {
            if e.step(&mut out.soa(), None).is_err() {
                return;
            }
        }
        ns.push(t.elapsed().as_secs_f64() * 1e9 / (n * steps) as f64);
    }
    ns.sort_by(f64::total_cmp);
    println!(
        "n={n} threads={threads} {:?}: median {:.1} ns/env-step = {:.1} M env-steps/s (min {:.1}, max {:.1} ns)",
        e.simd_level(),
        ns[3],
        1e3 / ns[3],
        ns[0],
        ns[6]
    );
}
