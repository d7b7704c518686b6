//! Where the time of the batched NFTSM evaluation goes (medians of repeats, one thread, the
//! default task): `BatchEnv::rollout_baseline` (one 600-step episode per env, recorded), the
//! env step alone (`step`, same `n` and instruction set) and the controller alone
//! (`BaselinePolicy::act_lanes` over the observation rows, compiled for that set), in
//! million env-steps (decisions) per second:
//! `cargo run --release --example prof_eval -- [n] [simd: 0 portable, 1 avx2, 2 avx512] [repeats]`.
use std::time::Instant;

use auv_core::batch::{Autoreset, BatchEnv, RolloutBuffers, SimdLevel, SoaOut, LANES};
use auv_core::control::{ControllerMemory, ControllerParams};
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};

/// One decision per row (chunks of `LANES`), `reps` times; returns a checksum.
#[inline(always)]
fn policy_pass(pol: &BaselinePolicy, mem: &mut [ControllerMemory], obs: &[[f32; OBS_DIM]], reps: usize) -> f64 {
    let mut acc = 0.0;
    for _ in 0..reps {
        for (m, o) in mem.chunks_exact_mut(LANES).zip(obs.chunks_exact(LANES)) {
            let (Ok(m), Ok(o)) =
                (<&mut [ControllerMemory; LANES]>::try_from(m), <&[[f32; OBS_DIM]; LANES]>::try_from(o))
            else {
                continue;
            };
            let d = pol.act_lanes(m, std::array::from_fn(|k| &o[k]));
            acc += d.action[0].iter().sum::<f64>();
        }
    }
    acc
}

#[target_feature(enable = "avx512f,avx512dq")]
fn policy_pass_avx512(pol: &BaselinePolicy, mem: &mut [ControllerMemory], obs: &[[f32; OBS_DIM]], reps: usize) -> f64 {
    policy_pass(pol, mem, obs, reps)
}

#[target_feature(enable = "avx2")]
fn policy_pass_avx2(pol: &BaselinePolicy, mem: &mut [ControllerMemory], obs: &[[f32; OBS_DIM]], reps: usize) -> f64 {
    policy_pass(pol, mem, obs, reps)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let n = args.first().copied().unwrap_or(4096);
    let level = [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512][args.get(1).copied().unwrap_or(2).min(2)];
    let repeats = args.get(2).copied().unwrap_or(5).max(1);
    let cfg = TaskConfig::default();
    let t_max = cfg.max_steps() as usize;
    let Ok(pol) = BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, cfg.limits, cfg.dt_s) else {
        return;
    };
    let Ok(mut e) = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(1)) else {
        return;
    };
    if !level.supported() || e.set_simd_level(level).is_err() {
        println!("{level:?} not supported");
        return;
    }
    let seeds: Vec<u64> = (0..n as u64).collect();
    let Ok(mut rec) = RolloutBuffers::new(n, 1, t_max, false) else {
        return;
    };
    let (mut ev, mut st, mut ct) = (Vec::new(), Vec::new(), Vec::new());
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * OBS_DIM], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let mut sum = 0.0;
    for _ in 0..repeats {
        // the rollout: n envs x 600 decisions and steps, recorded
        let t = Instant::now();
        if e.rollout_baseline(&pol, 1, Some(&seeds), rec.record()).is_err() {
            return;
        }
        ev.push((n * t_max) as f64 / t.elapsed().as_secs_f64() / 1e6);
        // the env step alone, with the actions the rollout left
        let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
        if e.reset_all(Some(&seeds), &mut out).is_err() {
            return;
        }
        let t = Instant::now();
        for _ in 0..t_max {
            if e.step(&mut out, None).is_err() {
                return;
            }
        }
        st.push((n * t_max) as f64 / t.elapsed().as_secs_f64() / 1e6);
        // the controller alone on the (last) observation rows
        let rows: Vec<[f32; OBS_DIM]> =
            obs.chunks_exact(OBS_DIM).filter_map(|r| <[f32; OBS_DIM]>::try_from(r).ok()).collect();
        let mut mem = vec![ControllerMemory::new(&pol.params); n];
        let reps = t_max / 4;
        let t = Instant::now();
        sum += match level {
            // SAFETY: `level.supported()` was checked above.
            SimdLevel::Avx512 => unsafe { policy_pass_avx512(&pol, &mut mem, &rows, reps) },
            // SAFETY: as above.
            SimdLevel::Avx2 => unsafe { policy_pass_avx2(&pol, &mut mem, &rows, reps) },
            SimdLevel::Portable => policy_pass(&pol, &mut mem, &rows, reps),
        };
        ct.push((n / LANES * LANES * reps) as f64 / t.elapsed().as_secs_f64() / 1e6);
    }
    let (ev, st, ct) = (median(ev), median(st), median(ct));
    println!("n = {n}, {level:?}, median of {repeats} (M/s; ns per env-step):");
    println!("  rollout      {ev:7.2}  {:6.1} ns", 1e3 / ev);
    println!("  step alone   {st:7.2}  {:6.1} ns", 1e3 / st);
    println!("  act_lanes    {ct:7.2}  {:6.1} ns", 1e3 / ct);
    println!("  rollout - step - act_lanes: {:6.1} ns (bookkeeping and record)", 1e3 / ev - 1e3 / st - 1e3 / ct);
    println!("  (checksum {sum:e})");
}
