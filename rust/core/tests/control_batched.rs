//! The batched evaluation (`BatchEnv::evaluate`, the vectorised controller `act_chunk`) does not
//! depend on the batch size, the position of an env in its chunk, the thread count or the
//! instruction set: per-env statistics and traces are bit-identical across all of them.

#![allow(clippy::unwrap_used)]

use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, EVAL_DIM, TRACE_DIM};
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::task::TaskConfig;

/// Per-env statistics (`EVAL_DIM × E` values) and traces of `evaluate`, as bits, for envs
/// `first..first + count` of a batch of `n` envs whose env `first + i` has seed `100 + i`.
fn run(
    cfg: &TaskConfig,
    pol: &BaselinePolicy,
    n: usize,
    first: usize,
    threads: usize,
    simd: SimdLevel,
) -> Vec<Vec<u64>> {
    let eps = 2;
    let mut e = BatchEnv::with_threads(cfg.clone(), n, Autoreset::NextStep, ThreadSetting::Fixed(threads)).unwrap();
    e.set_simd_level(simd).unwrap();
    let seeds: Vec<u64> = (0..n).map(|i| (100 + i as u64).wrapping_sub(first as u64)).collect();
    let t_max = cfg.max_steps() as usize;
    let mut stats = vec![0.0; EVAL_DIM * n * eps];
    let mut trace = vec![0.0; n * eps * t_max * TRACE_DIM];
    e.evaluate(pol, eps as u32, Some(&seeds), &mut stats, Some(&mut trace)).unwrap();
    (first..n)
        .map(|i| {
            let st = (0..EVAL_DIM).flat_map(|k| (0..eps).map(move |ep| (k * n + i) * eps + ep));
            let per_env = eps * t_max * TRACE_DIM;
            st.map(|j| stats[j].to_bits())
                .chain(trace[i * per_env..(i + 1) * per_env].iter().map(|x| x.to_bits()))
                .collect()
        })
        .collect()
}

#[test]
fn evaluation_is_independent_of_batch_size_lane_threads_and_simd() {
    // short episodes of the default task, a lost-track threshold that ends some early, the
    // paper's tight limits (saturation) and NTSMC next to NFTSM
    let cfg = TaskConfig { horizon_s: 4.0, lost_track_m: 1.5, ..TaskConfig::default() };
    for params in [ControllerParams::PAPER_CASE2, ControllerParams::PAPER_CASE1.ntsmc()] {
        let pol = BaselinePolicy::new(params, &ModelParams::PAPER, cfg.limits, cfg.dt_s).unwrap();
        // 21 envs: two full chunks and a remainder of 5 envs
        let reference = run(&cfg, &pol, 21, 0, 1, SimdLevel::Portable);
        let sat: u64 = reference.iter().map(|s| f64::from_bits(s[17 * 2]) as u64).sum();
        assert!(sat > 0, "no saturated decision exercised");
        for simd in [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512] {
            if !simd.supported() {
                continue;
            }
            assert_eq!(run(&cfg, &pol, 21, 0, 1, simd), reference, "{simd:?}");
            // the same envs three lanes later in a batch of 158 on two threads (split at 64+)
            let shifted = run(&cfg, &pol, 158, 3, 2, simd);
            assert_eq!(&shifted[..21], &reference[..], "{simd:?}, shifted");
        }
    }
}
