//! Tests of the policy adaptor: the observation path against the state law, the vectorised
//! lanes and the row batch against row-by-row [`BaselinePolicy::act`], bit for bit.

use super::*;
use crate::control::{control, desired_velocity, ControllerInput, ControllerMemory, ControllerParams};
use crate::dynamics::{ActuatorLimits, ModelParams, State};
use crate::error::AuvError;
use crate::rng::EnvRng;
use crate::task::{observe, TaskConfig, OBS_DIM};
use crate::trajectories::{Line, Trajectory};

#[test]
fn acting_from_the_observation_matches_the_state_law() {
    let cfg = TaskConfig::default();
    let p = ControllerParams::PAPER_CASE1;
    let pol = BaselinePolicy::new(p, &ModelParams::PAPER, ActuatorLimits { tau_u_max_n: 1e5, tau_r_max_nm: 1e5 }, 0.05)
        .unwrap();
    let traj = Trajectory::Line(Line::PAPER);
    let rf = traj.eval(1.3);
    let s = State { x: 0.3, y: -0.2, psi: 0.4, u: 0.2, v: -0.05, r: 0.1 };
    let (sn, cs) = s.psi.sin_cos();
    let mut obs = [0f32; OBS_DIM];
    let mut bounds = cfg.obs_bounds();
    bounds.iter_mut().for_each(|b| *b = 1e9);
    observe(&s, sn, cs, &rf, [0.0, 0.0], &bounds, &mut obs);
    let mut m1 = ControllerMemory::new(&p);
    let m2 = ControllerMemory::new(&p);
    let d = pol.act(&mut m1, &obs);
    let exact = control(&ModelParams::PAPER.coeffs(), &p, &m2, &ControllerInput::from_state(&s, &rf));
    // the observation is float32: agreement to single precision
    assert!((d.raw.tau_u - exact.tau_u).abs() < 1e-4 * (1.0 + exact.tau_u.abs()));
    assert!((d.raw.tau_r - exact.tau_r).abs() < 1e-3 * (1.0 + exact.tau_r.abs()));
    assert!((m1.ue_int - (m2.ue_int + exact.u_e * 0.05)).abs() < 1e-6);
    assert_eq!(d.saturated, [false, false]);
    assert!((d.action[0] - d.raw.tau_u / 1e5).abs() < 1e-15);
}

fn batch(n: usize, limits: ActuatorLimits) -> PolicyBatch {
    let pol = BaselinePolicy::new(ControllerParams::PAPER_CASE1, &ModelParams::PAPER, limits, 0.05).unwrap();
    PolicyBatch::new(pol, n).unwrap()
}

fn some_obs(n: usize) -> Vec<f32> {
    let mut obs = vec![0f32; n * OBS_DIM];
    for (i, row) in obs.chunks_exact_mut(OBS_DIM).enumerate() {
        row[0] = -1.0 + 0.1 * i as f32;
        row[1] = 0.5;
        row[2] = 1.0;
        row[7] = 0.5;
        row[8] = 0.25;
    }
    obs
}

#[test]
fn batch_rows_equal_single_policies_and_episode_start_resets_first() {
    let lim = ActuatorLimits::DEFAULT;
    let mut b = batch(3, lim);
    let obs = some_obs(3);
    let mut act = vec![0f32; 6];
    for _ in 0..5 {
        b.act(&obs, None, &mut act).unwrap();
    }
    // row by row, the same as a single policy with its own memory
    let pol = *b.policy();
    for (i, m) in b.memories().iter().enumerate() {
        let mut mi = ControllerMemory::new(&pol.params);
        let row: &[f32; OBS_DIM] = obs[i * OBS_DIM..(i + 1) * OBS_DIM].try_into().unwrap();
        for _ in 0..5 {
            pol.act(&mut mi, row);
        }
        assert_eq!(*m, mi);
    }
    // episode_start resets row 1 before acting: its action equals a fresh memory's
    let before = b.memories().to_vec();
    b.act(&obs, Some(&[false, true, false]), &mut act).unwrap();
    let mut fresh = batch(3, lim);
    let mut act_fresh = vec![0f32; 6];
    fresh.act(&obs, None, &mut act_fresh).unwrap();
    assert_eq!(act[2..4], act_fresh[2..4]);
    assert_eq!(b.memories()[1], fresh.memories()[1]);
    assert_ne!(b.memories()[0], fresh.memories()[0]);
    assert_eq!(b.memories()[0].steps, before[0].steps + 1);
    assert_eq!(b.stats().steps, 18);
    b.reset(None).unwrap();
    assert!(b.memories().iter().all(|m| *m == ControllerMemory::new(&pol.params)));
}

#[test]
fn batch_rejects_bad_shapes_and_non_finite_observations_without_changes() {
    let mut b = batch(2, ActuatorLimits::DEFAULT);
    let mut obs = some_obs(2);
    let mut act = vec![0f32; 4];
    assert!(matches!(b.act(&obs[..OBS_DIM], None, &mut act), Err(AuvError::ShapeMismatch { .. })));
    assert!(matches!(b.act(&obs, None, &mut act[..2]), Err(AuvError::ShapeMismatch { .. })));
    assert!(matches!(b.act(&obs, Some(&[true]), &mut act), Err(AuvError::ShapeMismatch { .. })));
    assert!(matches!(b.reset(Some(&[true])), Err(AuvError::ShapeMismatch { .. })));
    obs[OBS_DIM + 4] = f32::NAN;
    match b.act(&obs, None, &mut act) {
        Err(AuvError::NonFinite { quantity, env_index, .. }) => {
            assert_eq!(env_index, 1);
            assert!(quantity.contains("u_m_s"), "{quantity}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(b.stats(), PolicyStats::default());
    assert_eq!(act, vec![0f32; 4]);
    assert!(PolicyBatch::new(*b.policy(), 0).is_err());
}

#[test]
fn saturation_is_reported_and_actions_stay_in_range() {
    let p = ControllerParams::PAPER_CASE1;
    let pol = BaselinePolicy::new(p, &ModelParams::PAPER, ActuatorLimits { tau_u_max_n: 1.0, tau_r_max_nm: 1.0 }, 0.05)
        .unwrap();
    let mut mem = ControllerMemory::new(&p);
    let mut obs = [0f32; OBS_DIM];
    obs[0] = 3.0;
    obs[2] = 1.0;
    obs[7] = 1.0;
    let d = pol.act(&mut mem, &obs);
    assert!(d.saturated[0]);
    assert!(d.action.iter().all(|a| a.abs() <= 1.0));
    let mut b = PolicyBatch::new(pol, 1).unwrap();
    let mut act = [0f32; 2];
    b.act(&obs, None, &mut act).unwrap();
    let st = b.stats();
    assert_eq!((st.steps, st.saturated_u, st.saturated_any), (1, 1, 1));
    assert_eq!(st.saturated_r, u64::from(d.saturated[1]));
    assert!(act.iter().all(|a| a.abs() <= 1.0));
    b.reset_stats();
    assert_eq!(b.stats(), PolicyStats::default());
}

/// Every number of a decision as bits (NaN-safe bitwise comparison), and the flags.
fn bits(d: &Decision) -> (Vec<u64>, [bool; 3]) {
    let r = &d.raw;
    let v = [d.action[0], d.action[1], r.tau_u, r.tau_r, r.u_d, r.v_d, r.u_e, r.v_e, r.ve_dot, r.s1, r.s2, r.den];
    (v.iter().map(|x| x.to_bits()).collect(), [d.saturated[0], d.saturated[1], r.guard_active])
}

/// A random observation row of physical magnitude (errors up to 4 m, any heading, speeds
/// up to 2 m/s), a tenth of the components exactly zero; with `guard`, the surge speed is
/// placed where the `tau_r` denominator `u_d + M2 a13 u` nearly vanishes.
fn random_obs(rng: &mut EnvRng, pol: &BaselinePolicy, guard: bool) -> [f32; OBS_DIM] {
    let mut o = [0f32; OBS_DIM];
    let scale = [4.0, 4.0, 1.0, 1.0, 2.0, 1.0, 1.5, 1.0, 1.0, 0.5, 0.5, 0.3, 0.3, 1.0, 1.0, 1.0, 1.0];
    for (x, sc) in o.iter_mut().zip(scale) {
        *x = rng.uniform(-sc, sc) as f32;
    }
    let psi = rng.uniform(-4.0, 4.0);
    o[2] = psi.cos() as f32;
    o[3] = psi.sin() as f32;
    for x in o.iter_mut() {
        if rng.uniform(0.0, 1.0) < 0.1 {
            *x = 0.0;
        }
    }
    if guard {
        let c = &pol.nominal;
        let dv = desired_velocity(&pol.params.dvter_gains(), &input_from_obs(&o));
        o[4] = (-dv.u_d / (c.m2 * c.a13) + rng.uniform(-0.003, 0.003)) as f32;
    }
    o
}

fn random_memory(rng: &mut EnvRng, p: &ControllerParams) -> ControllerMemory {
    let ue_int = if rng.uniform(0.0, 1.0) < 0.1 { 0.0 } else { rng.uniform(-0.6, 0.6) };
    ControllerMemory { ue_int, ..ControllerMemory::new(p) }
}

/// `act_chunk::<W>` against `act` lane by lane, bit for bit, over `steps` decisions with
/// evolving memories; returns how many lanes were guarded, saturated, out of the fast range.
fn chunk_equals_scalar<const W: usize>(pol: &BaselinePolicy, seed: u64, steps: usize) -> [usize; 3] {
    let mut rng = EnvRng::new(seed);
    let p = pol.params;
    let mut mc: [ControllerMemory; W] = std::array::from_fn(|_| random_memory(&mut rng, &p));
    let mut ms = mc;
    let mut seen = [0; 3];
    for step in 0..steps {
        let rows: [[f32; OBS_DIM]; W] = std::array::from_fn(|k| random_obs(&mut rng, pol, (step + k) % 3 == 0));
        // now and then a base outside the fast range of `pow` (tiny or huge)
        let mut far = false;
        if step % 7 == 3 {
            let k = step % W;
            mc[k].ue_int = if step % 2 == 0 { 1e-200 } else { -3e200 };
            ms[k].ue_int = mc[k].ue_int;
            far = true;
        }
        let d = pol.act_chunk(&mut mc, std::array::from_fn(|k| &rows[k]));
        for k in 0..W {
            let want = pol.act(&mut ms[k], &rows[k]);
            assert_eq!(bits(&d[k]), bits(&want), "step {step} lane {k}");
            assert_eq!(mc[k].ue_int.to_bits(), ms[k].ue_int.to_bits());
            assert_eq!(mc[k], ms[k]);
            seen[0] += usize::from(want.raw.guard_active);
            seen[1] += usize::from(want.saturated[0] || want.saturated[1]);
        }
        seen[2] += usize::from(far);
        // keep the integrals of physical size after an excursion
        for (a, b) in mc.iter_mut().zip(ms.iter_mut()) {
            if a.ue_int.is_nan() || a.ue_int.abs() >= 10.0 {
                a.ue_int = 0.05;
                b.ue_int = 0.05;
            }
        }
    }
    seen
}

#[test]
fn act_chunk_equals_act_bit_for_bit() {
    let lim = [
        ActuatorLimits::DEFAULT,
        ActuatorLimits { tau_u_max_n: 1.0, tau_r_max_nm: 0.5 },
        ActuatorLimits { tau_u_max_n: 1e5, tau_r_max_nm: 1e5 },
    ];
    let mut seen = [0; 3];
    for (i, limits) in lim.into_iter().enumerate() {
        for p in [ControllerParams::PAPER_CASE1, ControllerParams::PAPER_CASE2, ControllerParams::PAPER_CASE2.ntsmc()] {
            let pol = BaselinePolicy::new(p, &ModelParams::PAPER, limits, 0.05).unwrap();
            let s = 100 * i as u64;
            for (a, b) in seen.iter_mut().zip(chunk_equals_scalar::<8>(&pol, s + 1, 300)) {
                *a += b;
            }
            chunk_equals_scalar::<4>(&pol, s + 2, 100);
            chunk_equals_scalar::<3>(&pol, s + 3, 100);
            chunk_equals_scalar::<1>(&pol, s + 4, 100);
        }
    }
    // the cases that need selects were all exercised
    assert!(seen.iter().all(|&c| c > 50), "guarded, saturated, out of range: {seen:?}");
}

#[test]
fn chunked_policy_batch_equals_row_by_row_act() {
    let lim = ActuatorLimits { tau_u_max_n: 2.0, tau_r_max_nm: 1.0 };
    let pol = BaselinePolicy::new(ControllerParams::PAPER_CASE2, &ModelParams::PAPER, lim, 0.05).unwrap();
    let n = 21; // two chunks of 8 and 5 rows one by one
    let mut rng = EnvRng::new(77);
    let mut b = PolicyBatch::new(pol, n).unwrap();
    let mut mem: Vec<ControllerMemory> = (0..n).map(|_| random_memory(&mut rng, &pol.params)).collect();
    mem[3].ue_int = 1e-200; // outside the fast range of `pow`: that chunk is redone checked
    b.set_memories(&mem).unwrap();
    let mut want = PolicyStats::default();
    for step in 0..40 {
        let obs: Vec<f32> = (0..n).flat_map(|i| random_obs(&mut rng, &pol, (i + step) % 4 == 0)).collect();
        let es: Vec<bool> = (0..n).map(|i| (i * 7 + step) % 13 == 0).collect();
        let mut act = vec![0f32; 2 * n];
        b.act(&obs, Some(&es), &mut act).unwrap();
        for i in 0..n {
            if es[i] {
                mem[i].reset(&pol.params);
            }
            let d = pol.act(&mut mem[i], obs[i * OBS_DIM..(i + 1) * OBS_DIM].try_into().unwrap());
            assert_eq!(act[2 * i].to_bits(), (d.action[0] as f32).to_bits(), "step {step} row {i}");
            assert_eq!(act[2 * i + 1].to_bits(), (d.action[1] as f32).to_bits(), "step {step} row {i}");
            want.steps += 1;
            want.saturated_u += u64::from(d.saturated[0]);
            want.saturated_r += u64::from(d.saturated[1]);
            want.saturated_any += u64::from(d.saturated[0] || d.saturated[1]);
            want.guard += u64::from(d.raw.guard_active);
        }
        assert_eq!(b.memories(), &mem[..]);
    }
    assert_eq!(b.stats(), want);
    assert!(want.guard > 0 && want.saturated_any > 0);
}
