//! Domain randomisation, observation noise, the actuator, the context and the extended observation.

use super::*;

#[test]
fn randomized_constant_acceleration_equals_the_task_disturbance() {
    // the same constant through `randomization.accel` (the randomised path) and through
    // `disturbance` (the vectorised path without randomisation): identical bits
    let plain = TaskConfig {
        disturbance: crate::disturbances::DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 },
        ..TaskConfig::default()
    };
    let mut rz = TaskConfig::default();
    rz.randomization.accel = crate::disturbances::DisturbanceSpec::Constant { d_u: 0.7, d_v: 0.0, d_r: 0.45 };
    let acts = actions(60);
    let a = run_one(&mut BatchEnv::new(plain, 1, Autoreset::Disabled).unwrap(), 3, &acts);
    let b = run_one(&mut BatchEnv::new(rz, 1, Autoreset::Disabled).unwrap(), 3, &acts);
    assert_eq!(a.0, b.0);
    assert_eq!(
        a.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.1.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert_eq!(a.2, b.2);
}

#[test]
fn scaled_plant_equals_a_task_with_those_parameters() {
    // parameter randomisation draws after the trajectory and start, so the first episode of
    // a seed has the same reference and initial state; its plant is the scaled model
    let cfg = with_rz(
        r#"{"params": {"m_kg": {"kind": "uniform", "lo": 0.7, "hi": 1.3},
                                      "nr_kgm2_s": {"kind": "uniform", "lo": 0.5, "hi": 2.0}}}"#,
    );
    let mut e = BatchEnv::new(cfg.clone(), 1, Autoreset::Disabled).unwrap();
    let acts = actions(80);
    let (obs, rew, st) = run_one(&mut e, 17, &acts);
    let z = e.randomization_state(0).unwrap().unwrap().clone();
    assert!((z.scales()[0] - 1.0).abs() > 1e-3, "a scale was drawn");
    let plant = z.plant_params(&cfg.params);
    let fixed = TaskConfig { params: plant, randomization: RandomizationConfig::default(), ..cfg };
    let (obs2, rew2, st2) = run_one(&mut BatchEnv::new(fixed, 1, Autoreset::Disabled).unwrap(), 17, &acts);
    assert_eq!(st, st2);
    assert_eq!(obs, obs2);
    assert_eq!(rew, rew2);
}

#[test]
fn noise_changes_the_observation_only() {
    let quiet = random_cfg();
    let noisy = with_rz(
        r#"{"obs_noise": {"pos_std_m": 0.1, "heading_std_rad": 0.05, "vel_std_m_s": 0.02, "yaw_rate_std_rad_s": 0.02}}"#,
    );
    let acts = actions(50);
    let a = run_one(&mut BatchEnv::new(quiet, 1, Autoreset::Disabled).unwrap(), 8, &acts);
    let b = run_one(&mut BatchEnv::new(noisy, 1, Autoreset::Disabled).unwrap(), 8, &acts);
    assert_eq!(a.2, b.2, "the dynamics do not see the noise");
    assert_eq!(a.1, b.1, "the reward is computed from the true state");
    // x_e differs by the position noise (std 0.1 m): never equal, and of that size
    let dx: Vec<f64> = a.0.iter().zip(&b.0).map(|(p, q)| f64::from(q[0] - p[0])).collect();
    assert!(dx.iter().all(|d| d.abs() > 0.0));
    let rms = (dx.iter().map(|d| d * d).sum::<f64>() / dx.len() as f64).sqrt();
    assert!((0.05..0.2).contains(&rms), "rms {rms}");
    // the previous action (exact) is not noisy
    assert_eq!(a.0.iter().map(|o| o[15]).collect::<Vec<_>>(), b.0.iter().map(|o| o[15]).collect::<Vec<_>>());
}

#[test]
fn a_delay_of_k_steps_applies_each_command_k_steps_later() {
    let k = 3;
    let delayed = with_rz(&format!(r#"{{"actuator": {{"lag_tau_s": 0.0, "delay_steps": {k}}}}}"#));
    let acts = actions(40);
    let (_, _, st) = run_one(&mut BatchEnv::new(delayed, 1, Autoreset::Disabled).unwrap(), 4, &acts);
    // the plant sees zeros for k steps, then the commands shifted by k
    let mut shifted = vec![[0.0, 0.0]; k];
    shifted.extend_from_slice(&acts[..acts.len() - k]);
    let (_, _, st2) = run_one(&mut BatchEnv::new(random_cfg(), 1, Autoreset::Disabled).unwrap(), 4, &shifted);
    assert_eq!(st, st2);
}

#[test]
fn the_context_is_appended_to_the_observation_and_constant_over_an_episode() {
    let cfg = dr_cfg();
    assert_eq!(cfg.obs_dim(), OBS_DIM + CONTEXT_DIM);
    let mut e = BatchEnv::new(cfg, 2, Autoreset::NextStep).unwrap();
    assert_eq!(e.obs_bounds().len(), OBS_DIM + CONTEXT_DIM);
    let od = e.obs_dim();
    let mut b = Bufs::new(2, od);
    e.reset_all(Some(&[1, 2]), &mut b.soa()).unwrap();
    let first: Vec<f32> = b.obs[OBS_DIM..od].to_vec();
    let want = e.context(0).unwrap().unwrap().map(|c| c as f32);
    assert_eq!(first, want.to_vec());
    assert_ne!(&b.obs[OBS_DIM..od], &b.obs[od + OBS_DIM..2 * od], "each env has its own context");
    let mut all = vec![0.0; 2 * CONTEXT_DIM];
    assert!(e.contexts_into(&mut all).unwrap());
    assert_eq!(all[..CONTEXT_DIM], e.context(0).unwrap().unwrap());
    let bounds = e.obs_bounds().to_vec();
    let mut ended = false;
    for _ in 0..e.max_steps() + 2 {
        e.actions_mut().copy_from_slice(&[0.3, 0.1, -0.2, 0.4]);
        e.step(&mut b.soa(), None).unwrap();
        for (x, bd) in b.obs.iter().zip(bounds.iter().cycle()) {
            assert!(f64::from(x.abs()) <= *bd, "{x} outside {bd}");
        }
        if ended {
            // the step after the end is the reset: a new episode, a new context
            assert_ne!(&b.obs[OBS_DIM..od], &first[..]);
            return;
        }
        assert_eq!(&b.obs[OBS_DIM..od], &first[..]);
        ended = b.flags[0] || b.flags[2];
    }
    panic!("the episode never ended");
}

#[test]
fn the_extended_observation_appends_the_reference_in_the_body_frame() {
    let base = random_cfg();
    let ext = TaskConfig { observation: ObservationSpec::Extended, ..random_cfg() };
    assert_eq!(ext.obs_dim(), OBS_DIM + EXT_DIM);
    let acts = actions(40);
    let mut e = BatchEnv::new(ext, 1, Autoreset::Disabled).unwrap();
    let (a, ra, sa) = run_one(&mut BatchEnv::new(base, 1, Autoreset::Disabled).unwrap(), 6, &acts);
    let (b, rb, sb) = run_one(&mut e, 6, &acts);
    assert_eq!(sa, sb);
    assert_eq!(ra, rb, "the course heading term is unchanged");
    for (oa, ob) in a.iter().zip(&b) {
        assert_eq!(oa[..], ob[..OBS_DIM]);
        // the definitions, from the observed base components
        let f = |k: usize| f64::from(ob[k]);
        let (c, sn) = (f(2), f(3));
        let body = |x: f64, y: f64| (c * x + sn * y, -sn * x + c * y);
        let (vbx, vby) = body(f(7), f(8));
        let speed = f(7).hypot(f(8));
        let want = [
            vbx,
            vby,
            body(f(9), f(10)).0,
            body(f(9), f(10)).1,
            body(f(11), f(12)).0,
            body(f(11), f(12)).1,
            vbx / speed,
            vby / speed,
            (f(7) * f(0) + f(8) * f(1)) / speed,
            (f(7) * f(1) - f(8) * f(0)) / speed,
        ];
        for (k, w) in want.iter().enumerate() {
            assert!((f(OBS_DIM + k) - w).abs() < 1e-5 * (1.0 + w.abs()), "component {k}: {} vs {w}", f(OBS_DIM + k));
        }
        assert!((f(23).powi(2) + f(24).powi(2) - 1.0).abs() < 1e-5);
    }
}

#[test]
fn the_body_heading_term_scores_the_hull_not_the_course() {
    // a vehicle crabbing sideways along the reference: the course term pays in full, the
    // body term sees the hull at 90 degrees
    let q = RefPoint { p: [0.0, 0.0], v: [1.0, 0.0], a: [0.0; 2], j: [0.0; 2] };
    let mut w = RewardWeights { w_track: 0.0, w_effort: 0.0, w_smooth: 0.0, ..RewardWeights::default() };
    let (sn, cs) = (1.0, 0.0); // psi = 90 degrees
    let gv = [0.5, 0.0]; // moving along x (sideways for the hull)
    let r_course = task::reward(&w, 0.0, task::heading_vector(&w, gv, sn, cs), &q, [0.0; 2], [0.0; 2]);
    w.heading = task::HeadingTerm::Body;
    let r_body = task::reward(&w, 0.0, task::heading_vector(&w, gv, sn, cs), &q, [0.0; 2], [0.0; 2]);
    assert!((r_course - w.w_heading).abs() < 1e-12);
    assert!((r_body - 0.5 * w.w_heading).abs() < 1e-12);
}
