//! The rollout of a baseline policy: against a hand-written loop, rejected inputs, interrupts.

use super::*;

/// [`RolloutBuffers`] for `n` envs of `e` episodes of `t_max` steps, filled with junk: the
/// rollout must write every value.
pub(super) fn junk_buffers(n: usize, e: usize, t_max: usize, path: bool) -> RolloutBuffers {
    let mut b = RolloutBuffers::new(n, e, t_max, path).unwrap();
    for v in [&mut b.pos_error, &mut b.tau_u, &mut b.tau_r, &mut b.returns] {
        v.fill(7.0);
    }
    b.length.fill(9);
    b.flags.fill(true);
    if let Some(p) = &mut b.path {
        p.fill(7.0);
    }
    b
}

/// Every value of `b` as bits (NaN included), to compare two records exactly.
fn bits(b: &RolloutBuffers) -> Vec<u64> {
    let f = b.pos_error.iter().chain(&b.tau_u).chain(&b.tau_r).chain(&b.returns);
    let mut out: Vec<u64> = f.map(|x| x.to_bits()).collect();
    out.extend(b.length.iter().map(|&x| u64::from(x)));
    out.extend(b.flags.iter().map(|&x| u64::from(x)));
    out.extend(b.path.iter().flatten().map(|x| x.to_bits()));
    out
}

#[test]
fn the_rollout_records_what_a_hand_written_loop_plays_on_any_number_of_threads() {
    // plain, and with randomisation, the extended observation and the context (49 values
    // per row: the policy reads the first 17); one episode per env (no reset, env 0's path)
    // and two (the second starts in the step that ended the first)
    for cfg in [random_cfg(), v1_dr_cfg()] {
        for eps in [1, 2] {
            rollout_matches_a_hand_written_loop(TaskConfig { horizon_s: 3.0, lost_track_m: 1.0, ..cfg.clone() }, eps);
        }
    }
}

fn rollout_matches_a_hand_written_loop(cfg: TaskConfig, eps: usize) {
    let pol = policy(&cfg);
    let n = SPLIT + 3;
    let seeds: Vec<u64> = (0..n as u64).map(|i| 50 + i).collect();
    let t_max = cfg.max_steps() as usize;
    let mut rec = junk_buffers(n, eps, t_max, eps == 1);
    let mut e = BatchEnv::with_threads(cfg.clone(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
    let decisions = e.rollout_baseline(&pol, eps as u32, Some(&seeds), rec.record()).unwrap();
    assert_eq!(decisions, rec.length.iter().map(|&l| u64::from(l)).sum::<u64>());
    // envs 0 and 2 by hand: a single env, the policy on the observation, its action rounded
    // to f32, memory reset per episode
    for i in [0, 2] {
        let mut single = BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap();
        let mut b = Bufs::new(1, cfg.obs_dim());
        single.reset_env(0, Some(seeds[i]), None, &mut b.soa()).unwrap();
        for ep in 0..eps {
            if ep > 0 {
                single.reset_env(0, None, None, &mut b.soa()).unwrap();
            }
            let j = i * eps + ep;
            let errs = &rec.pos_error[j * (t_max + 1)..(j + 1) * (t_max + 1)];
            assert_eq!(errs[0].to_bits(), b.info[4].to_bits());
            let mut mem = ControllerMemory::new(&pol.params);
            let (mut ret, mut len) = (0.0, 0usize);
            let mut xy = vec![[single.state(0).unwrap().x, single.state(0).unwrap().y]];
            loop {
                let obs: [f32; OBS_DIM] = b.obs[..OBS_DIM].try_into().unwrap();
                let d = pol.act(&mut mem, &obs);
                single.actions_mut().copy_from_slice(&d.action.map(|a| f64::from(a as f32)));
                single.step(&mut b.soa(), None).unwrap();
                assert_eq!(errs[len + 1].to_bits(), b.info[4].to_bits());
                assert_eq!(rec.tau_u[j * t_max + len].to_bits(), b.info[0].to_bits());
                assert_eq!(rec.tau_r[j * t_max + len].to_bits(), b.info[1].to_bits());
                ret += b.reward[0];
                len += 1;
                let s = single.state(0).unwrap();
                xy.push([s.x, s.y]);
                if b.flags[0] || b.flags[1] {
                    break;
                }
            }
            assert_eq!(rec.returns[j].to_bits(), ret.to_bits());
            assert_eq!(rec.length[j] as usize, len);
            for k in 0..FLAG_DIM {
                assert_eq!(rec.flags[k * n * eps + j], b.flags[k], "flag {k}");
            }
            assert!(errs[len + 1..].iter().all(|x| x.is_nan()));
            assert!(rec.tau_u[j * t_max + len..(j + 1) * t_max].iter().all(|&x| x == 0.0));
            assert!(rec.tau_r[j * t_max + len..(j + 1) * t_max].iter().all(|&x| x == 0.0));
            if let (Some(path), 0) = (&rec.path, i) {
                let got: Vec<u64> = path[..2 * (len + 1)].iter().map(|x| x.to_bits()).collect();
                let want: Vec<u64> = xy.iter().flatten().map(|x| x.to_bits()).collect();
                assert_eq!(got, want);
                assert!(path[2 * (len + 1)..].iter().all(|x| x.is_nan()));
            }
        }
    }
    // lost_track_m = 1 m ends some episodes early: the end of the record is checked on both
    assert!(rec.length.iter().any(|&l| (l as usize) < t_max), "no episode ended early");
    let mut e2 = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
    let mut rec2 = junk_buffers(n, eps, t_max, eps == 1);
    e2.rollout_baseline(&pol, eps as u32, Some(&seeds), rec2.record()).unwrap();
    assert!(bits(&rec) == bits(&rec2), "two threads differ from one");
}

#[test]
fn the_rollout_rejects_mismatched_policies_and_buffers() {
    let cfg = TaskConfig::default();
    let t_max = cfg.max_steps() as usize;
    let mut e = BatchEnv::new(cfg.clone(), 2, Autoreset::Disabled).unwrap();
    let p = policy(&cfg);
    let mut rec = junk_buffers(2, 1, t_max, false);
    assert!(matches!(e.rollout_baseline(&p, 0, None, rec.record()), Err(AuvError::InvalidConfig { .. })));
    let mut short = [0.0];
    let mut v = rec.record();
    v.returns = &mut short;
    assert!(matches!(e.rollout_baseline(&p, 1, None, v), Err(AuvError::ShapeMismatch { .. })));
    let other = BaselinePolicy { dt_s: 0.1, ..p };
    assert!(matches!(e.rollout_baseline(&other, 1, None, rec.record()), Err(AuvError::InvalidConfig { .. })));
    // a path needs one episode per env
    let mut two = junk_buffers(2, 2, t_max, true);
    let err = e.rollout_baseline(&p, 2, None, two.record()).unwrap_err();
    assert!(err.to_string().contains("episodes_per_env"), "{err}");
}

#[test]
fn an_interrupt_stops_the_rollout_and_reports_it() {
    for threads in [1, 2] {
        let cfg = TaskConfig::default();
        let t_max = cfg.max_steps() as usize;
        let pol = policy(&cfg);
        let n = 2 * SPLIT;
        let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(threads)).unwrap();
        let calls = AtomicUsize::new(0);
        let check = || calls.fetch_add(1, Ordering::SeqCst) >= 1;
        let episodes = 20;
        let mut rec = junk_buffers(n, episodes as usize, t_max, false);
        let t0 = std::time::Instant::now();
        let r = e.rollout_baseline_interruptible(&pol, episodes, None, rec.record(), Some(&check));
        assert_eq!(r, Err(AuvError::Interrupted));
        // stopped at the second check, about 2 POLL_INTERVAL in (the whole run takes seconds)
        assert_eq!(calls.load(Ordering::SeqCst), 2);
        assert!(t0.elapsed() < std::time::Duration::from_secs(5), "{:?}", t0.elapsed());
        // the batch stays usable
        let mut rec = junk_buffers(n, 1, t_max, false);
        e.rollout_baseline(&pol, 1, None, rec.record()).unwrap();
    }
}

#[test]
fn the_calling_thread_keeps_checking_for_an_interrupt_after_its_own_part() {
    // the worker's part waits (10 s without an interrupt), the caller's
    // part (one episode of its envs) finishes first; the caller must then go on calling the
    // check while it waits, and stop the worker
    let cfg = TaskConfig::default();
    let t_max = cfg.max_steps() as usize;
    let pol = policy(&cfg);
    let n = 2 * SPLIT;
    let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(2)).unwrap();
    e.stall_workers(true);
    let t0 = std::time::Instant::now();
    let calls = AtomicUsize::new(0);
    // false for the first half second (far longer than the caller's part takes), then true
    let check = || {
        calls.fetch_add(1, Ordering::SeqCst);
        t0.elapsed() > std::time::Duration::from_millis(500)
    };
    let mut rec = junk_buffers(n, 1, t_max, false);
    let r = e.rollout_baseline_interruptible(&pol, 1, None, rec.record(), Some(&check));
    let took = t0.elapsed();
    assert_eq!(r, Err(AuvError::Interrupted));
    assert!(took < std::time::Duration::from_secs(3), "{took:?}");
    // about every POLL_INTERVAL during the half second
    let calls = calls.load(Ordering::SeqCst);
    assert!((5..=40).contains(&calls), "{calls} checks in {took:?}");
    // the caller's envs finished their episode; the worker's never started one
    assert!(rec.length[..SPLIT].iter().all(|&len| len > 0), "lengths {:?}", &rec.length[..SPLIT]);
    assert!(rec.length[SPLIT..].iter().all(|&len| len == 0));
    assert!(rec.returns[SPLIT..].iter().all(|&r| r == 0.0));
    // without a check, the same split runs to the end and gives the one-thread results
    e.stall_workers(false);
    let mut two = junk_buffers(n, 1, t_max, true);
    e.rollout_baseline_interruptible(&pol, 1, Some(&[7; 2 * SPLIT]), two.record(), Some(&|| false)).unwrap();
    let mut one_env =
        BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
    let mut one = junk_buffers(n, 1, t_max, true);
    one_env.rollout_baseline(&pol, 1, Some(&[7; 2 * SPLIT]), one.record()).unwrap();
    assert!(bits(&two) == bits(&one));
}
