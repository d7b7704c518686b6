//! Task version 2 (`numerics: "portable"`): the random smooth reference evaluated from the
//! batch's struct-of-arrays bank in vectorised chunks equals its scalar definition
//! (`RandomSmooth::eval_portable`) bit for bit, rollouts do not depend on the batch size,
//! the thread count or the SIMD level, and the legacy numerics (versions 0 and 1) still
//! evaluate `RandomSmooth::eval`.

#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use auv_core::batch::{Autoreset, BatchEnv, SimdLevel};
use auv_core::disturbances::DisturbanceSpec;
use auv_core::parallel::ThreadSetting;
use auv_core::rng::EnvRng;
use auv_core::task::{HeadingTerm, Numerics, ObservationSpec, TaskConfig, FLAG_DIM, INFO_DIM};
use auv_core::trajectories::{Lawnmower, RandomSmoothSpec, Trajectory, TrajectorySpec};

/// `auv_gym/RandomTracking-v2` with short episodes (so that autoresets draw new members).
fn v2_cfg() -> TaskConfig {
    let mut c = TaskConfig {
        trajectory: TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT },
        disturbance: DisturbanceSpec::UniformConstant { d_u: [-0.5, 0.5], d_v: [-0.1, 0.1], d_r: [-0.3, 0.3] },
        horizon_s: 1.5,
        observation: ObservationSpec::Extended,
        numerics: Numerics::Portable,
        ..TaskConfig::default()
    };
    c.reward.heading = HeadingTerm::Body;
    c
}

/// The action of env `i` at step `k`: a function of both only, so that env `i` of any batch
/// gets the same actions.
fn action(i: usize, k: usize) -> [f64; 2] {
    let mut r = EnvRng::new((i as u64) << 20 | k as u64);
    [r.uniform(-1.3, 1.3), r.uniform(-1.3, 1.3)]
}

/// Every output of env `i` over `steps` steps, as bits, per env.
fn rollout(e: &mut BatchEnv, seeds: &[u64], steps: usize) -> Vec<Vec<u64>> {
    let (n, od) = (e.len(), e.obs_dim());
    let mut b = e.output_buffers();
    e.reset_all(Some(seeds), &mut b.soa()).unwrap();
    let mut per_env = vec![Vec::new(); n];
    let mut fb = e.output_buffers();
    for k in 0..steps {
        for i in 0..n {
            e.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&action(i, k));
        }
        let mut fin = fb.final_out();
        let same = e.autoreset() == Autoreset::SameStep;
        e.step(&mut b.soa(), if same { Some(&mut fin) } else { None }).unwrap();
        for (i, t) in per_env.iter_mut().enumerate() {
            t.extend(b.obs[i * od..(i + 1) * od].iter().map(|x| u64::from(x.to_bits())));
            t.push(b.reward[i].to_bits());
            t.extend((0..FLAG_DIM).map(|f| u64::from(b.flags[f * n + i])));
            t.extend((0..INFO_DIM).map(|f| b.info[f * n + i].to_bits()));
        }
    }
    per_env
}

#[test]
fn portable_rollouts_do_not_depend_on_batch_size_threads_or_simd_level() {
    let n = 3 * 64 + 7;
    let seeds: Vec<u64> = (0..n as u64).map(|i| 1000 + i).collect();
    for mode in [Autoreset::NextStep, Autoreset::SameStep] {
        let mut reference = BatchEnv::with_threads(v2_cfg(), n, mode, ThreadSetting::Fixed(1)).unwrap();
        reference.set_simd_level(SimdLevel::Portable).unwrap();
        let want = rollout(&mut reference, &seeds, 70);
        for level in [SimdLevel::Avx2, SimdLevel::Avx512].into_iter().filter(|l| l.supported()) {
            let mut e = BatchEnv::with_threads(v2_cfg(), n, mode, ThreadSetting::Fixed(1)).unwrap();
            e.set_simd_level(level).unwrap();
            assert!(rollout(&mut e, &seeds, 70) == want, "{level:?} differs");
        }
        for t in [2, 3] {
            let mut e = BatchEnv::with_threads(v2_cfg(), n, mode, ThreadSetting::Fixed(t)).unwrap();
            assert!(rollout(&mut e, &seeds, 70) == want, "{t} threads differ");
        }
        // smaller batches: the same seeds give the same envs, whatever chunk or tail they fall in
        for m in [1, 5, 13, 64] {
            let mut e = BatchEnv::with_threads(v2_cfg(), m, mode, ThreadSetting::Fixed(1)).unwrap();
            let got = rollout(&mut e, &seeds[..m], 70);
            assert!(got[..] == want[..m], "a batch of {m} differs");
        }
    }
}

/// Steps `e` (no autoreset) and checks that the step's reference is `eval(t)` of each env's
/// trajectory: the info's tracking error `x_e = x - x_d`, `y_e = y - y_d` to the bit.
fn check_step_reference(e: &mut BatchEnv, eval: impl Fn(&Trajectory, f64) -> [f64; 2]) {
    let n = e.len();
    let mut b = e.output_buffers();
    let seeds: Vec<u64> = (0..n as u64).map(|i| 7 + i).collect();
    e.reset_all(Some(&seeds), &mut b.soa()).unwrap();
    for k in 0..25 {
        for i in 0..n {
            // gentle actions: no env leaves the envelope, so the state is the step's
            let a = action(i, k);
            e.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&[0.3 * a[0], 0.3 * a[1]]);
        }
        e.step(&mut b.soa(), None).unwrap();
        for i in 0..n {
            let s = e.state(i).unwrap();
            let t = b.info[5 * n + i];
            let [xd, yd] = eval(e.trajectory(i).unwrap(), t);
            assert_eq!(b.info[2 * n + i].to_bits(), (s.x - xd).to_bits(), "env {i} step {k}");
            assert_eq!(b.info[3 * n + i].to_bits(), (s.y - yd).to_bits(), "env {i} step {k}");
            // the kernel's own reference accessor agrees with the step
            let q = e.reference(i, t).unwrap();
            assert_eq!([q.p[0].to_bits(), q.p[1].to_bits()], [xd.to_bits(), yd.to_bits()]);
        }
    }
}

fn random_smooth(t: &Trajectory) -> &auv_core::trajectories::RandomSmooth {
    match t {
        Trajectory::RandomSmooth(r) => r,
        other => panic!("expected a random smooth trajectory, got {other:?}"),
    }
}

#[test]
fn the_vectorised_reference_is_the_scalar_definition_bit_for_bit() {
    // 21 envs: two full chunks and a tail of 5 stepped one at a time
    let cfg = TaskConfig { horizon_s: 30.0, lost_track_m: 100.0, ..v2_cfg() };
    for level in [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512].into_iter().filter(|l| l.supported()) {
        let mut e = BatchEnv::new(cfg.clone(), 21, Autoreset::Disabled).unwrap();
        e.set_simd_level(level).unwrap();
        check_step_reference(&mut e, |t, time| random_smooth(t).eval_portable(time).p);
    }
}

#[test]
fn legacy_numerics_evaluate_the_platform_definition() {
    let cfg = TaskConfig { horizon_s: 30.0, lost_track_m: 100.0, numerics: Numerics::Legacy, ..v2_cfg() };
    let mut e = BatchEnv::new(cfg, 21, Autoreset::Disabled).unwrap();
    check_step_reference(&mut e, |t, time| t.eval(time).p);
}

#[test]
fn fixed_paths_with_a_direction_evaluate_it_on_fastmath_at_version_2_and_on_std_before() {
    // the lawnmower and a fixed random smooth path take the sine and cosine of their direction
    // from fastmath with the portable numerics (`Trajectory::eval_portable`), from std before
    let mut member = RandomSmoothSpec::DEFAULT.sample(&mut EnvRng::new(3));
    member.direction_rad = 0.7;
    let paths = [
        Trajectory::Lawnmower(Lawnmower { direction_rad: 0.7, ..Lawnmower::EXAMPLE }),
        Trajectory::RandomSmooth(member),
    ];
    for traj in paths {
        for numerics in [Numerics::Portable, Numerics::Legacy] {
            let cfg = TaskConfig {
                trajectory: TrajectorySpec::Fixed { trajectory: traj.clone() },
                horizon_s: 30.0,
                lost_track_m: 100.0,
                numerics,
                ..v2_cfg()
            };
            let mut e = BatchEnv::new(cfg, 3, Autoreset::Disabled).unwrap();
            if numerics == Numerics::Portable {
                check_step_reference(&mut e, |t, time| t.eval_portable(time).p);
            } else {
                check_step_reference(&mut e, |t, time| t.eval(time).p);
            }
        }
        // the same path to rounding
        for k in 0..50 {
            let t = 0.37 * f64::from(k);
            let (a, b) = (traj.eval(t).p, traj.eval_portable(t).p);
            assert!((a[0] - b[0]).abs() <= 1e-12 && (a[1] - b[1]).abs() <= 1e-12, "{a:?} vs {b:?}");
        }
    }
}

#[test]
fn portable_members_are_the_legacy_members_to_rounding() {
    // the same seed draws the same member from the same stream; the numerics change its
    // last bits only, and the start too
    let n = 16;
    let seeds: Vec<u64> = (0..n as u64).collect();
    let legacy = TaskConfig { numerics: Numerics::Legacy, ..v2_cfg() };
    let (mut a, mut b) = (
        BatchEnv::new(legacy, n, Autoreset::Disabled).unwrap(),
        BatchEnv::new(v2_cfg(), n, Autoreset::Disabled).unwrap(),
    );
    let (mut ba, mut bb) = (a.output_buffers(), b.output_buffers());
    a.reset_all(Some(&seeds), &mut ba.soa()).unwrap();
    b.reset_all(Some(&seeds), &mut bb.soa()).unwrap();
    let mut differ = 0;
    for i in 0..n {
        let (ra, rb) = (random_smooth(a.trajectory(i).unwrap()), random_smooth(b.trajectory(i).unwrap()));
        for t in [0.0, 0.05, 12.5, 30.0] {
            let (qa, qb) = (ra.eval(t), rb.eval_portable(t));
            for (x, y) in [qa.p, qa.v, qa.a, qa.j].iter().flatten().zip([qb.p, qb.v, qb.a, qb.j].iter().flatten()) {
                assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "env {i} t {t}: {x} vs {y}");
                differ += usize::from(x.to_bits() != y.to_bits());
            }
        }
        let (sa, sb) = (a.state(i).unwrap(), b.state(i).unwrap());
        for (x, y) in sa.to_array().iter().zip(sb.to_array()) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + x.abs()), "env {i} start: {x} vs {y}");
        }
    }
    // not a copy of the legacy path: some values do differ in their last bits
    assert!(differ > 0);
}

#[test]
fn snapshots_and_pinned_resets_keep_the_bank_in_step() {
    let cfg = TaskConfig { horizon_s: 30.0, lost_track_m: 100.0, ..v2_cfg() };
    let n = 9;
    let mut e = BatchEnv::new(cfg.clone(), n, Autoreset::Disabled).unwrap();
    let mut b = e.output_buffers();
    e.reset_all(Some(&(0..n as u64).collect::<Vec<_>>()), &mut b.soa()).unwrap();
    let snap = e.snapshot();
    let mut other = BatchEnv::new(cfg.clone(), n, Autoreset::Disabled).unwrap();
    other.restore(e.snapshot()).unwrap();
    for i in 0..n {
        for t in [0.0, 3.3] {
            assert_eq!(other.reference(i, t).unwrap(), random_smooth(e.trajectory(i).unwrap()).eval_portable(t));
        }
    }
    // a pinned reset that is refused puts the env back as it was: its member in the bank too
    let before = other.reference(4, 2.0).unwrap();
    let bad_pin = auv_core::dynamics::State { x: 0.0, y: 0.0, psi: 0.0, u: 1e3, v: 0.0, r: 0.0 };
    assert!(other.reset_env(4, Some(99), Some(bad_pin), &mut other.output_buffers().soa()).is_err());
    assert_eq!(other.reference(4, 2.0).unwrap(), before);
    assert_eq!(before, random_smooth(other.trajectory(4).unwrap()).eval_portable(2.0));
    // a snapshot whose member cannot live in the bank is refused, naming the field
    let mut bad = serde_json::to_value(&snap).unwrap();
    let member = RandomSmoothSpec { num_harmonics: 2, ..RandomSmoothSpec::DEFAULT }.sample(&mut EnvRng::new(1));
    bad["traj"][4] = serde_json::to_value(Trajectory::RandomSmooth(member)).unwrap();
    let bad: auv_core::batch::Snapshot = serde_json::from_value(bad).unwrap();
    let err = other.restore(bad).unwrap_err().to_string();
    assert!(err.contains("snapshot.traj[4]"), "{err}");
}
