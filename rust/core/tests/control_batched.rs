//! The batched rollout (`BatchEnv::rollout_baseline`, the vectorised controller `act_chunk`)
//! does not depend on the batch size, the position of an env in its chunk, the thread count or
//! the instruction set: each env's record is bit-identical across all of them.

#![allow(clippy::unwrap_used)]

use auv_core::batch::{Autoreset, BatchEnv, RolloutBuffers, SimdLevel};
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::parallel::ThreadSetting;
use auv_core::policy::BaselinePolicy;
use auv_core::task::{TaskConfig, FLAG_DIM};

/// Each env's record (errors, inputs, length, return, flags of its `E` episodes), as bits, for
/// envs `first..first + count` of a batch of `n` envs whose env `first + i` has seed `100 + i`.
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
    let k = cfg.max_steps() as usize;
    let mut rec = RolloutBuffers::new(n, eps, k, false).unwrap();
    e.rollout_baseline(pol, eps as u32, Some(&seeds), rec.record()).unwrap();
    let rows = n * eps;
    (first..n)
        .map(|i| {
            let (a, b) = (i * eps, (i + 1) * eps);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let mut out = bits(&rec.pos_error[a * (k + 1)..b * (k + 1)]);
            out.extend(bits(&rec.tau_u[a * k..b * k]));
            out.extend(bits(&rec.tau_r[a * k..b * k]));
            out.extend(bits(&rec.returns[a..b]));
            out.extend(rec.length[a..b].iter().map(|&l| u64::from(l)));
            out.extend((0..FLAG_DIM).flat_map(|f| (a..b).map(move |j| f * rows + j)).map(|j| u64::from(rec.flags[j])));
            out
        })
        .collect()
}

#[test]
fn evaluation_is_independent_of_batch_size_lane_threads_and_simd() {
    // short episodes of the default task, a lost-track threshold that ends some early, the
    // paper's tight limits (saturation) and NTSMC next to NFTSM
    let cfg = TaskConfig { horizon_s: 4.0, lost_track_m: 1.0, ..TaskConfig::default() };
    for params in [ControllerParams::PAPER_CASE2, ControllerParams::PAPER_CASE1.ntsmc()] {
        let pol = BaselinePolicy::new(params, &ModelParams::PAPER, cfg.limits, cfg.dt_s).unwrap();
        // 21 envs: two full chunks and a remainder of 5 envs
        let reference = run(&cfg, &pol, 21, 0, 1, SimdLevel::Portable);
        // saturated inputs (at the 80 N limit) and early ends are exercised
        let k = cfg.max_steps() as usize;
        let sat = reference
            .iter()
            .flat_map(|s| &s[2 * (k + 1)..2 * (k + 1) + 2 * k])
            .filter(|&&b| f64::from_bits(b).abs() == 80.0);
        assert!(sat.count() > 0, "no saturated decision exercised");
        let short = reference.iter().filter(|s| s[6 * k + 4..6 * k + 6].iter().any(|&l| (l as usize) < k)).count();
        assert!(short > 0, "no episode ended early: {:?}", reference.iter().map(|s| s[6 * k + 4]).collect::<Vec<_>>());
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
