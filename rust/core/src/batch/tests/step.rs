//! Stepping: the batch against single envs, threads and instruction sets, the fast path,
//! rejected inputs, autoresets, divergence, panics.

use super::*;

#[test]
fn batch_of_n_equals_n_single_envs() {
    for cfg in [TaskConfig::default(), random_cfg(), dr_cfg(), v1_dr_cfg()] {
        let od = cfg.obs_dim();
        let n = 5;
        let mut batch = BatchEnv::new(cfg.clone(), n, Autoreset::Disabled).unwrap();
        let mut singles: Vec<BatchEnv> =
            (0..n).map(|_| BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap()).collect();
        let mut bb = Bufs::new(n, od);
        let seeds: Vec<u64> = (100..100 + n as u64).collect();
        batch.reset_all(Some(&seeds), &mut bb.soa()).unwrap();
        let mut sb: Vec<Bufs> = (0..n).map(|_| Bufs::new(1, od)).collect();
        for (i, s) in singles.iter_mut().enumerate() {
            s.reset_env(0, Some(seeds[i]), None, &mut sb[i].soa()).unwrap();
        }
        let mut rng = EnvRng::new(9);
        #[allow(clippy::needless_range_loop)]
        for _ in 0..30 {
            for i in 0..n {
                let a = [rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)];
                batch.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
                singles[i].actions_mut().copy_from_slice(&a);
                singles[i].step(&mut sb[i].soa(), None).unwrap();
            }
            batch.step(&mut bb.soa(), None).unwrap();
            for i in 0..n {
                assert_eq!(&bb.obs[i * od..(i + 1) * od], &sb[i].obs[..]);
                assert_eq!(bb.reward[i].to_bits(), sb[i].reward[0].to_bits());
                for k in 0..FLAG_DIM {
                    assert_eq!(bb.flags[k * n + i], sb[i].flags[k]);
                }
                for k in 0..INFO_DIM {
                    assert_eq!(bb.info[k * n + i].to_bits(), sb[i].info[k].to_bits());
                }
            }
        }
    }
}

#[test]
fn results_do_not_depend_on_threads_simd_level_or_batch_size() {
    for mode in [Autoreset::NextStep, Autoreset::SameStep] {
        let v3 = TaskConfig { observation: ObservationSpec::Integral, ..v1_dr_cfg() };
        let v2_plain = TaskConfig { observation: ObservationSpec::Extended, ..random_cfg() };
        for cfg in [
            TaskConfig { horizon_s: 1.0, ..TaskConfig::default() },
            random_cfg(),
            dr_cfg(),
            v1_dr_cfg(),
            v3,
            v2_plain,
            v4_dr_cfg(),
        ] {
            let n = 3 * SPLIT + 7;
            let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + i).collect();
            let mut reference = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(1)).unwrap();
            reference.set_simd_level(SimdLevel::Portable).unwrap();
            let want = rollout(&mut reference, &seeds, 45);
            for level in [SimdLevel::Avx2, SimdLevel::Avx512].into_iter().filter(|l| l.supported()) {
                let mut e = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(1)).unwrap();
                e.set_simd_level(level).unwrap();
                assert!(rollout(&mut e, &seeds, 45) == want, "{level:?} differs");
            }
            for t in [2, 3] {
                let mut e = BatchEnv::with_threads(cfg.clone(), n, mode, ThreadSetting::Fixed(t)).unwrap();
                assert!(rollout(&mut e, &seeds, 45) == want, "{t} threads differ");
            }
        }
    }
}

#[test]
fn fast_path_equals_checked_functions_for_huge_headings_and_phases() {
    // psi beyond the fast sin/cos range and a circle whose phase leaves it: the block is
    // redone with the checked functions, so the env equals a portable rollout and the
    // outputs stay finite.
    let mut cfg = TaskConfig { lost_track_m: 1e4, ..TaskConfig::default() };
    cfg.trajectory = TrajectorySpec::Fixed {
        trajectory: Trajectory::Circle(Circle {
            cx_m: 0.0,
            cy_m: 0.0,
            radius_m: 5.0,
            omega_rad_s: 0.15,
            phase_rad: 99.0,
        }),
    };
    let mut e = BatchEnv::new(cfg, 3, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(3, OBS_DIM);
    e.reset_all(Some(&[1, 2, 3]), &mut b.soa()).unwrap();
    e.set_state(1, State { x: 0.0, y: 5.0, psi: 3.0e6, u: 0.5, v: 0.0, r: 0.1 }).unwrap();
    let mut reference = e.clone();
    reference.set_simd_level(SimdLevel::Portable).unwrap();
    let mut rb = Bufs::new(3, OBS_DIM);
    for _ in 0..5 {
        e.actions_mut().copy_from_slice(&[0.2, 0.1, 0.3, -0.4, 1.0, 1.0]);
        reference.actions_mut().copy_from_slice(&[0.2, 0.1, 0.3, -0.4, 1.0, 1.0]);
        e.step(&mut b.soa(), None).unwrap();
        reference.step(&mut rb.soa(), None).unwrap();
        assert_eq!(b.obs, rb.obs);
        assert_eq!(
            b.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            rb.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        assert!(b.obs.iter().all(|x| x.is_finite()));
    }
    let s = e.state(1).unwrap();
    let (sn, cs) = s.psi.sin_cos();
    assert!((f64::from(b.obs[OBS_DIM + 2]) - cs).abs() < 1e-6 && (f64::from(b.obs[OBS_DIM + 3]) - sn).abs() < 1e-6);
}

#[test]
fn nan_action_is_rejected_and_nothing_moves() {
    let mut e = BatchEnv::new(TaskConfig::default(), 2, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(2, OBS_DIM);
    e.reset_all(Some(&[1, 2]), &mut b.soa()).unwrap();
    let before = e.state(0).unwrap();
    e.actions_mut().copy_from_slice(&[0.1, 0.2, f64::NAN, 0.0]);
    let err = e.step(&mut b.soa(), None).unwrap_err();
    assert!(matches!(err, AuvError::NonFinite { env_index: 1, .. }));
    assert_eq!(e.state(0).unwrap(), before);
    assert_eq!(e.elapsed_steps(0).unwrap(), 0);
}

#[test]
fn wrongly_sized_outputs_are_rejected_and_nothing_moves() {
    let n = 3;
    let mut e = BatchEnv::new(TaskConfig::default(), n, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(n, OBS_DIM);
    e.reset_all(Some(&[1, 2, 3]), &mut b.soa()).unwrap();
    let before = e.snapshot();
    for (flags, info) in [(FLAG_DIM * n - 1, INFO_DIM * n), (FLAG_DIM * n + 1, INFO_DIM * n), (FLAG_DIM * n, 2)] {
        let (mut fl, mut inf) = (vec![false; flags], vec![0.0; info]);
        let mut out = SoaOut { obs: &mut b.obs, reward: &mut b.reward, flags: &mut fl, info: &mut inf };
        let shape = |r: Result<()>| matches!(r, Err(AuvError::ShapeMismatch { .. }));
        assert!(shape(e.step(&mut out, None)), "step, {flags} flags, {info} infos");
        assert!(shape(e.reset_all(Some(&[4, 5, 6]), &mut out)), "reset_all");
        assert!(shape(e.reset_each(&[None; 3], &mut out)), "reset_each");
        assert!(shape(e.reset_env(1, Some(7), None, &mut out)), "reset_env");
    }
    let mut short = vec![0.0; n - 1];
    let cols = ColumnOut {
        obs: &mut b.obs,
        reward: &mut b.reward,
        flags: columns(&mut b.flags, n),
        info: [&mut short, &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3], &mut [0.0; 3]],
    };
    assert!(matches!(e.step_columns(cols, None), Err(AuvError::ShapeMismatch { .. })));
    assert_eq!(e.snapshot(), before);
}

#[test]
fn truncates_at_the_horizon_and_next_step_autoresets() {
    let cfg = TaskConfig { horizon_s: 0.25, ..TaskConfig::default() };
    let mut e = BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap();
    let mut b = Bufs::new(1, OBS_DIM);
    e.reset_all(Some(&[3]), &mut b.soa()).unwrap();
    for k in 1..=5 {
        e.step(&mut b.soa(), None).unwrap();
        assert_eq!(b.flags[1], k == 5, "step {k}");
    }
    assert!(e.pending_reset(0).unwrap());
    e.step(&mut b.soa(), None).unwrap();
    assert_eq!(b.reward[0], 0.0);
    assert_eq!(&b.flags[..], &[false; FLAG_DIM]);
    assert_eq!(e.elapsed_steps(0).unwrap(), 0);
    assert_eq!(b.info[5], 0.0);
}

#[test]
fn same_step_returns_the_reset_row_with_the_step_reward_and_flags() {
    let cfg = TaskConfig { horizon_s: 0.1, ..TaskConfig::default() };
    let mut same = BatchEnv::new(cfg.clone(), 1, Autoreset::SameStep).unwrap();
    let mut next = BatchEnv::new(cfg, 1, Autoreset::NextStep).unwrap();
    let (mut bs, mut bn) = (Bufs::new(1, OBS_DIM), Bufs::new(1, OBS_DIM));
    same.reset_all(Some(&[4]), &mut bs.soa()).unwrap();
    next.reset_all(Some(&[4]), &mut bn.soa()).unwrap();
    let (mut fo, mut ff, mut fi) = (vec![0f32; OBS_DIM], vec![false; FLAG_DIM], vec![0.0; INFO_DIM]);
    for _ in 0..2 {
        same.actions_mut().copy_from_slice(&[0.5, -0.5]);
        next.actions_mut().copy_from_slice(&[0.5, -0.5]);
        same.step(&mut bs.soa(), Some(&mut SoaFinalOut { obs: &mut fo, flags: &mut ff, info: &mut fi })).unwrap();
        next.step(&mut bn.soa(), None).unwrap();
    }
    // the terminal step of NEXT_STEP is SAME_STEP's final data
    assert_eq!(fo, bn.obs);
    assert_eq!(ff, bn.flags);
    assert_eq!(fi, bn.info);
    assert_eq!(bs.reward, bn.reward);
    assert_eq!(&bs.flags[..], &[false, true, false, false]);
    // and NEXT_STEP's reset step is SAME_STEP's observation and info
    next.step(&mut bn.soa(), None).unwrap();
    assert_eq!(bs.obs, bn.obs);
    assert_eq!(bs.info, bn.info);
    assert_eq!(same.elapsed_steps(0).unwrap(), 0);
}

#[test]
fn blow_up_ends_the_episode_cleanly() {
    // Pin a state at the envelope edge and push hard: the step leaves the envelope, the env
    // terminates with `diverged`, the state is rolled back and every output stays finite.
    let cfg = TaskConfig { dt_s: 1.0, ..TaskConfig::default() };
    let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(1, OBS_DIM);
    let r0 = e.trajectory(0).unwrap().eval(0.0);
    let pinned = State { x: r0.p[0], y: r0.p[1], psi: 0.0, u: 9.9, v: 9.9, r: 9.9 };
    e.reset_env(0, Some(1), Some(pinned), &mut b.soa()).unwrap();
    e.actions_mut().copy_from_slice(&[1.0, 1.0]);
    e.step(&mut b.soa(), None).unwrap();
    assert!(b.flags[0] && b.flags[2], "flags {:?}", b.flags);
    assert!(b.obs.iter().all(|x| x.is_finite()) && b.reward[0].is_finite());
    assert_eq!(e.state(0).unwrap(), pinned);
}

#[test]
fn invalid_pinned_state_changes_nothing() {
    let mut e = BatchEnv::new(TaskConfig::default(), 1, Autoreset::Disabled).unwrap();
    let mut b = Bufs::new(1, OBS_DIM);
    e.reset_env(0, Some(5), None, &mut b.soa()).unwrap();
    let before = (e.state(0).unwrap(), e.rng(0).unwrap().clone());
    let bad = State { x: f64::NAN, ..State::default() };
    assert!(e.reset_env(0, Some(6), Some(bad), &mut b.soa()).is_err());
    assert_eq!((e.state(0).unwrap(), e.rng(0).unwrap().clone()), before);
}

#[test]
fn a_rejected_pinned_reset_restores_every_per_env_buffer() {
    // with randomisation (its buffers and the derived context and plant) and mid-episode: a
    // copy taken before the rejected reset and the batch step on identically, bit for bit
    let mut e = BatchEnv::new(v1_dr_cfg(), 3, Autoreset::NextStep).unwrap();
    let _ = rollout(&mut e, &[7, 8, 9], 4);
    let mut copy = e.clone();
    let od = e.obs_dim();
    let mut b = Bufs::new(3, od);
    let bad = State { u: f64::INFINITY, ..e.state(1).unwrap() };
    assert!(e.reset_env(1, Some(60), Some(bad), &mut b.soa()).is_err());
    assert_eq!(e.snapshot(), copy.snapshot());
    assert_eq!(e.context(1).unwrap(), copy.context(1).unwrap());
    let mut c = Bufs::new(3, od);
    for k in 0..20 {
        let a: Vec<f64> = (0..6).map(|j| ((k * 6 + j) as f64 * 0.71).sin()).collect();
        e.actions_mut().copy_from_slice(&a);
        copy.actions_mut().copy_from_slice(&a);
        e.step(&mut b.soa(), None).unwrap();
        copy.step(&mut c.soa(), None).unwrap();
        assert_eq!(b.obs, c.obs, "step {k}");
        assert_eq!(
            b.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            c.info.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }
}

#[test]
fn the_step_counter_saturates_instead_of_wrapping() {
    let cfg = TaskConfig::default();
    let max = cfg.max_steps();
    let mut e = BatchEnv::new(cfg, 1, Autoreset::Disabled).unwrap();
    let mut s = e.snapshot();
    s.steps[0] = max;
    e.restore(s).unwrap();
    let mut b = Bufs::new(1, OBS_DIM);
    e.step(&mut b.soa(), None).unwrap();
    // truncated, with the time past the horizon (not back at t = 0)
    assert!(b.flags[1]);
    assert!(b.info[5] > 0.0);
    // and at u32::MAX itself the counter stays there
    let st = &mut e.st;
    st.steps[0] = u32::MAX;
    e.step(&mut b.soa(), None).unwrap();
    assert_eq!(e.elapsed_steps(0).unwrap(), u32::MAX);
}

#[test]
fn a_panic_mid_step_poisons_the_batch_until_a_restore() {
    let n = 4 * SPLIT;
    let mut e = BatchEnv::with_threads(random_cfg(), n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
    let seeds: Vec<u64> = (0..n as u64).collect();
    let _ = rollout(&mut e, &seeds, 2);
    let saved = e.snapshot();
    let mut b = Bufs::new(n, OBS_DIM);
    e.inject_panic(true);
    assert_eq!(e.step(&mut b.soa(), None), Err(AuvError::Poisoned("a step".into())));
    e.inject_panic(false);
    assert!(e.is_poisoned());
    // every later use reports it, with the message the bindings show
    let err = e.step(&mut b.soa(), None).unwrap_err();
    assert!(err.to_string().contains("unusable"), "{err}");
    assert!(matches!(e.reset_all(None, &mut b.soa()), Err(AuvError::Poisoned(_))));
    assert!(matches!(e.reset_env(0, None, None, &mut b.soa()), Err(AuvError::Poisoned(_))));
    let pol = policy(e.config());
    let mut rec = super::rollout::junk_buffers(n, 1, e.max_steps() as usize, false);
    assert!(matches!(e.rollout_baseline(&pol, 1, None, rec.record()), Err(AuvError::Poisoned(_))));
    // a restore replaces the torn state; the batch then steps as an untouched copy does
    e.restore(saved.clone()).unwrap();
    let mut clean = BatchEnv::with_threads(random_cfg(), n, Autoreset::NextStep, ThreadSetting::Fixed(2)).unwrap();
    clean.restore(saved).unwrap();
    let mut c = Bufs::new(n, OBS_DIM);
    e.actions_mut().fill(0.2);
    clean.actions_mut().fill(0.2);
    e.step(&mut b.soa(), None).unwrap();
    clean.step(&mut c.soa(), None).unwrap();
    assert_eq!(b.obs, c.obs);
}

#[test]
fn observation_rows_are_the_same_from_every_writer() {
    use super::super::step::write_obs_rows;
    // rows of every width a task has (base, with or without the context after it; extended,
    // with the integral or the context after it), a full chunk and a partial one, every
    // instruction set
    let mut rng = EnvRng::new(17);
    let obs: [[f32; 8]; OBS_DIM] = std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(-9.0, 9.0) as f32));
    let ext: [[f32; 8]; EXT_DIM] = std::array::from_fn(|_| std::array::from_fn(|_| rng.uniform(-9.0, 9.0) as f32));
    let cases = [
        (OBS_DIM, false),
        (OBS_DIM + 13, false),
        (OBS_DIM + EXT_DIM, true),
        (OBS_DIM + EXT_DIM + 4, true),
        (OBS_DIM + EXT_DIM + 13, true),
    ];
    for (od, with_ext) in cases {
        for m in [8, 5] {
            let want: Vec<f32> = (0..m * od)
                .map(|j| {
                    let (k, c) = (j / od, j % od);
                    match c {
                        c if c < OBS_DIM => obs[c][k],
                        c if with_ext && c < OBS_DIM + EXT_DIM => ext[c - OBS_DIM][k],
                        _ => -1.0,
                    }
                })
                .collect();
            for level in [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512].into_iter().filter(|l| l.supported())
            {
                let mut dst = vec![-1.0f32; m * od];
                write_obs_rows(level, &obs, with_ext.then_some(&ext), &mut dst, od);
                assert!(
                    dst.iter().zip(&want).all(|(a, b)| a.to_bits() == b.to_bits()),
                    "od = {od}, m = {m}, {level:?}"
                );
            }
        }
    }
}
