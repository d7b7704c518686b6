//! Snapshots: restore reproduces the next steps, tampered snapshots are rejected.

use super::*;

#[test]
fn randomized_snapshot_restore_reproduces_the_next_steps() {
    for cfg in [dr_cfg(), v4_dr_cfg()] {
        randomized_snapshot_restore_reproduces_the_next_steps_of(cfg);
    }
}

fn randomized_snapshot_restore_reproduces_the_next_steps_of(cfg: TaskConfig) {
    let mut e = BatchEnv::new(cfg.clone(), 9, Autoreset::NextStep).unwrap();
    let seeds: Vec<u64> = (0..9).collect();
    rollout(&mut e, &seeds, 13);
    let snap = e.snapshot();
    let json = serde_json::to_string(&snap).unwrap();
    let mut copy = BatchEnv::new(cfg, 9, Autoreset::NextStep).unwrap();
    copy.restore(serde_json::from_str(&json).unwrap()).unwrap();
    // continue both with the same actions and no reseeding
    let od = e.obs_dim();
    let (mut b1, mut b2) = (Bufs::new(9, od), Bufs::new(9, od));
    for k in 0..70 {
        let a: Vec<f64> = (0..18).map(|j| ((k * 18 + j) as f64 * 0.37).sin()).collect();
        e.actions_mut().copy_from_slice(&a);
        copy.actions_mut().copy_from_slice(&a);
        e.step(&mut b1.soa(), None).unwrap();
        copy.step(&mut b2.soa(), None).unwrap();
        assert_eq!(b1.obs, b2.obs);
        assert_eq!(b1.reward, b2.reward);
    }
    // a snapshot of a batch without randomisation does not fit
    let plain = BatchEnv::new(random_cfg(), 9, Autoreset::NextStep).unwrap();
    assert!(copy.restore(plain.snapshot()).is_err());
}

#[test]
fn the_snapshot_format_has_one_key_per_stored_buffer() {
    // `per_env_fields!` generates the snapshot's fields: the serialised names are a format
    // (pickles hold them), so they are spelled out here; the derived buffers are not stored
    for (cfg, rz) in [(random_cfg(), false), (dr_cfg(), true)] {
        let e = BatchEnv::new(cfg, 2, Autoreset::NextStep).unwrap();
        let j = serde_json::to_value(e.snapshot()).unwrap();
        let mut keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        let want = [
            "int_s",
            "int_w",
            "medium",
            "pending_reset",
            "prev_a_r",
            "prev_a_u",
            "prev_e_s",
            "prev_e_w",
            "psi",
            "r",
            "rng",
            "rz",
            "steps",
            "traj",
            "u",
            "v",
            "x",
            "y",
        ];
        assert_eq!(keys, want);
        assert_eq!(j["rz"].as_array().unwrap().len(), if rz { 2 } else { 0 });
        assert_eq!(j["medium"][1].as_object().unwrap().len(), 5);
        // an older snapshot without randomisation states still loads
        let mut old = j.clone();
        old.as_object_mut().unwrap().remove("rz");
        let s: Snapshot = serde_json::from_value(old).unwrap();
        assert_eq!(s.rz.len(), 0);
    }
}

#[test]
fn snapshot_restore_reproduces_the_next_steps() {
    let mut e = BatchEnv::new(random_cfg(), 4, Autoreset::NextStep).unwrap();
    let seeds = [1, 2, 3, 4];
    let _ = rollout(&mut e, &seeds, 3);
    let mut other = BatchEnv::new(random_cfg(), 4, Autoreset::NextStep).unwrap();
    other.restore(e.snapshot()).unwrap();
    let (mut a, mut b) = (Bufs::new(4, OBS_DIM), Bufs::new(4, OBS_DIM));
    for _ in 0..50 {
        e.actions_mut().fill(0.3);
        other.actions_mut().fill(0.3);
        e.step(&mut a.soa(), None).unwrap();
        other.step(&mut b.soa(), None).unwrap();
        assert_eq!(a.obs, b.obs);
        assert_eq!(a.info, b.info);
    }
}

/// The error's field for a snapshot of `e` changed by `tamper`, and that nothing changed.
fn restore_error(e: &mut BatchEnv, tamper: impl Fn(&mut Snapshot)) -> String {
    let before = e.snapshot();
    let mut s = before.clone();
    tamper(&mut s);
    let err = e.restore(s).unwrap_err();
    assert_eq!(e.snapshot(), before, "a rejected restore changed the batch");
    match err {
        AuvError::InvalidConfig { field, .. } => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn tampered_snapshots_are_rejected_naming_the_field() {
    let mut e = BatchEnv::new(TaskConfig::default(), 3, Autoreset::NextStep).unwrap();
    let _ = rollout(&mut e, &[1, 2, 3], 5);
    assert_eq!(restore_error(&mut e, |s| s.x[1] = f64::NAN), "snapshot.x[1]");
    assert_eq!(restore_error(&mut e, |s| s.y[0] = f64::INFINITY), "snapshot.y[0]");
    assert_eq!(restore_error(&mut e, |s| s.psi[2] = f64::NEG_INFINITY), "snapshot.psi[2]");
    assert_eq!(restore_error(&mut e, |s| s.u[0] = 1e308), "snapshot.u[0]");
    assert_eq!(restore_error(&mut e, |s| s.r[0] = -1e3), "snapshot.r[0]");
    assert_eq!(restore_error(&mut e, |s| s.prev_a_u[2] = 1e308), "snapshot.prev_a_u[2]");
    assert_eq!(restore_error(&mut e, |s| s.prev_a_r[0] = -1.5), "snapshot.prev_a_r[0]");
    assert_eq!(restore_error(&mut e, |s| s.steps[1] = u32::MAX), "snapshot.steps[1]");
    assert_eq!(restore_error(&mut e, |s| s.medium[0].d_u = f64::NAN), "snapshot.medium[0].d_u");
    assert_eq!(restore_error(&mut e, |s| s.medium[2].vc_y = 1e9), "snapshot.medium[2].vc_y");
    // a fixed trajectory cannot be swapped for another one
    assert_eq!(
        restore_error(&mut e, |s| s.traj[0] =
            Trajectory::Line(Line { x0_m: 0.0, y0_m: 0.0, speed_m_s: 1.0, direction_rad: 0.0 })),
        "snapshot.traj[0]"
    );
    // a valid snapshot still restores
    let s = e.snapshot();
    e.restore(s).unwrap();

    let mut d = BatchEnv::new(dr_cfg(), 2, Autoreset::NextStep).unwrap();
    let _ = rollout(&mut d, &[4, 5], 5);
    // the randomisation states' fields are private to their module: tamper through JSON
    fn via_json(path: &'static [&'static str], v: serde_json::Value) -> impl Fn(&mut Snapshot) {
        move |s: &mut Snapshot| {
            let mut j = serde_json::to_value(&*s).unwrap();
            let mut at = &mut j;
            for k in path {
                at = match k.parse::<usize>() {
                    Ok(i) => &mut at[i],
                    Err(_) => &mut at[*k],
                };
            }
            *at = v.clone();
            *s = serde_json::from_value(j).unwrap();
        }
    }
    let big = serde_json::json!(1e308);
    assert_eq!(restore_error(&mut d, via_json(&["rz", "1", "scales", "0"], big.clone())), "snapshot.rz[1].scales");
    assert_eq!(
        restore_error(&mut d, via_json(&["rz", "0", "actuator", "lag", "0"], big.clone())),
        "snapshot.rz[0].actuator.tau_u"
    );
    assert_eq!(
        restore_error(&mut d, via_json(&["rz", "0", "actuator", "head"], serde_json::json!(7))),
        "snapshot.rz[0].actuator.head"
    );
    assert_eq!(restore_error(&mut d, via_json(&["rz", "0", "accel", "value", "2"], big)), "snapshot.rz[0].accel.value");
    let s = d.snapshot();
    d.restore(s).unwrap();
}
