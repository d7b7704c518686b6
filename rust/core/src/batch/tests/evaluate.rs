//! The controller evaluation: against a hand-written loop, rejected inputs, interrupts.

use super::*;

#[test]
fn evaluation_matches_a_hand_written_loop_and_does_not_depend_on_threads() {
    // plain, and with randomisation, the extended observation and the context (49 values
    // per row: the policy reads the first 17)
    for cfg in [random_cfg(), v1_dr_cfg()] {
        evaluation_matches_a_hand_written_loop(TaskConfig { horizon_s: 3.0, lost_track_m: 1.0, ..cfg });
    }
}

fn evaluation_matches_a_hand_written_loop(cfg: TaskConfig) {
    let pol = policy(&cfg);
    let (n, eps) = (SPLIT + 3, 2usize);
    let seeds: Vec<u64> = (0..n as u64).map(|i| 50 + i).collect();
    let t_max = cfg.max_steps() as usize;
    let mut stats = vec![0.0; EVAL_DIM * n * eps];
    let mut trace = vec![0.0; n * eps * t_max * TRACE_DIM];
    let mut e = BatchEnv::with_threads(cfg.clone(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
    let decisions = e.evaluate(&pol, eps as u32, Some(&seeds), &mut stats, Some(&mut trace)).unwrap();
    let col = |k: usize, i: usize, ep: usize| stats[(k * n + i) * eps + ep];
    let total_len: f64 = (0..n).flat_map(|i| (0..eps).map(move |ep| (i, ep))).map(|(i, ep)| col(1, i, ep)).sum();
    assert_eq!(decisions as f64, total_len);
    // env 2 by hand: a single env, policy on the observation, memory reset per episode
    let i = 2;
    let mut single = BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(1, cfg.obs_dim());
    single.reset_env(0, Some(seeds[i]), None, &mut b.soa()).unwrap();
    for ep in 0..eps {
        if ep > 0 {
            single.reset_env(0, None, None, &mut b.soa()).unwrap();
        }
        let mut mem = ControllerMemory::new(&pol.params);
        let (mut ret, mut len, mut max_e) = (0.0, 0usize, 0.0f64);
        loop {
            let obs: [f32; OBS_DIM] = b.obs[..OBS_DIM].try_into().unwrap();
            let d = pol.act(&mut mem, &obs);
            single.actions_mut().copy_from_slice(&d.action);
            single.step(&mut b.soa(), None).unwrap();
            let base = ((i * eps + ep) * t_max + len) * TRACE_DIM;
            assert_eq!(&trace[base..base + TRACE_DIM], &[b.info[2], b.info[3], b.info[0], b.info[1]]);
            ret += b.reward[0];
            max_e = max_e.max(b.info[4]);
            len += 1;
            if b.flags[0] || b.flags[1] {
                break;
            }
        }
        assert_eq!(col(0, i, ep).to_bits(), ret.to_bits());
        assert_eq!(col(1, i, ep), len as f64);
        assert_eq!(col(7, i, ep), max_e);
        assert_eq!(col(2, i, ep), if b.flags[0] { 1.0 } else { 0.0 });
        if len < t_max {
            assert!(trace[((i * eps + ep) * t_max + len) * TRACE_DIM].is_nan());
        }
    }
    let mut e2 = BatchEnv::with_threads(cfg, n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
    let mut stats2 = vec![0.0; EVAL_DIM * n * eps];
    e2.evaluate(&pol, eps as u32, Some(&seeds), &mut stats2, None).unwrap();
    assert_eq!(
        stats.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        stats2.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
}

#[test]
fn evaluation_rejects_mismatched_policies_and_buffers() {
    let cfg = TaskConfig::default();
    let mut e = BatchEnv::new(cfg.clone(), 2, Autoreset::Disabled).unwrap();
    let mut stats = vec![0.0; EVAL_DIM * 2];
    let p = policy(&cfg);
    assert!(e.evaluate(&p, 0, None, &mut stats, None).is_err());
    assert!(matches!(e.evaluate(&p, 1, None, &mut stats[1..], None), Err(AuvError::ShapeMismatch { .. })));
    let other = BaselinePolicy { dt_s: 0.1, ..p };
    assert!(matches!(e.evaluate(&other, 1, None, &mut stats, None), Err(AuvError::InvalidConfig { .. })));
}

#[test]
fn an_interrupt_stops_the_evaluation_and_reports_it() {
    for threads in [1, 2] {
        let cfg = TaskConfig::default();
        let pol = policy(&cfg);
        let n = 2 * SPLIT;
        let mut e = BatchEnv::with_threads(cfg, n, Autoreset::Disabled, ThreadSetting::Fixed(threads)).unwrap();
        let calls = AtomicUsize::new(0);
        let check = || calls.fetch_add(1, Ordering::SeqCst) >= 1;
        let episodes = 1000;
        let mut stats = vec![0.0; EVAL_DIM * n * episodes as usize];
        let t0 = std::time::Instant::now();
        let r = e.evaluate_interruptible(&pol, episodes, None, &mut stats, None, Some(&check));
        assert_eq!(r, Err(AuvError::Interrupted));
        // stopped at the second check, about 2 POLL_INTERVAL in (the whole run takes minutes)
        assert_eq!(calls.load(Ordering::SeqCst), 2);
        assert!(t0.elapsed() < std::time::Duration::from_secs(5), "{:?}", t0.elapsed());
        // the batch stays usable
        let mut stats = vec![0.0; EVAL_DIM * n];
        e.evaluate(&pol, 1, None, &mut stats, None).unwrap();
    }
}

#[test]
fn the_calling_thread_keeps_checking_for_an_interrupt_after_its_own_part() {
    // the worker's part waits (10 s without an interrupt), the caller's
    // part (one episode of its envs) finishes first; the caller must then go on calling the
    // check while it waits, and stop the worker
    let cfg = TaskConfig::default();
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
    let mut stats = vec![0.0; EVAL_DIM * n];
    let r = e.evaluate_interruptible(&pol, 1, None, &mut stats, None, Some(&check));
    let took = t0.elapsed();
    assert_eq!(r, Err(AuvError::Interrupted));
    assert!(took < std::time::Duration::from_secs(3), "{took:?}");
    // about every POLL_INTERVAL during the half second
    let calls = calls.load(Ordering::SeqCst);
    assert!((5..=40).contains(&calls), "{calls} checks in {took:?}");
    // the caller's envs finished their episode; the worker's never started one
    assert!(stats[n..n + SPLIT].iter().all(|&len| len > 0.0), "lengths {:?}", &stats[n..n + SPLIT]);
    assert!(stats[n + SPLIT..2 * n].iter().all(|&len| len == 0.0));
    // without a check, the same split runs to the end and gives the one-thread results
    e.stall_workers(false);
    let mut two = vec![0.0; EVAL_DIM * n];
    e.evaluate_interruptible(&pol, 1, Some(&[7; 2 * SPLIT]), &mut two, None, Some(&|| false)).unwrap();
    let mut one_env =
        BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::Disabled, ThreadSetting::Fixed(1)).unwrap();
    let mut one = vec![0.0; EVAL_DIM * n];
    one_env.evaluate(&pol, 1, Some(&[7; 2 * SPLIT]), &mut one, None).unwrap();
    assert_eq!(two, one);
}
