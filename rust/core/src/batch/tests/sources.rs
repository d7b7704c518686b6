//! The random circle and mixture sources through the batch: each env holds its own sampled
//! member (`FastTraj::PerEnv`) with either numerics; rollouts do not depend on the number of
//! envs or threads, and a snapshot carries the members.

use super::*;
use crate::task::Numerics;
use crate::trajectories::{MixtureMember, MixtureSpec, RandomCircleSpec, RandomSmoothSpec};

fn circle_spec() -> TrajectorySpec {
    TrajectorySpec::RandomCircle { family: RandomCircleSpec::DEFAULT }
}

fn mixture_spec() -> TrajectorySpec {
    TrajectorySpec::Mixture(MixtureSpec {
        members: vec![
            MixtureMember { weight: 0.5, spec: TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT } },
            MixtureMember { weight: 0.5, spec: circle_spec() },
        ],
    })
}

fn cfg(trajectory: TrajectorySpec, numerics: Numerics) -> TaskConfig {
    TaskConfig { trajectory, numerics, horizon_s: 4.0, ..random_cfg() }
}

fn all_cfgs() -> Vec<TaskConfig> {
    let mut out = Vec::new();
    for numerics in [Numerics::Legacy, Numerics::Portable] {
        out.push(cfg(circle_spec(), numerics));
        out.push(cfg(mixture_spec(), numerics));
    }
    out
}

/// The bits of every output of env `i` over `steps` steps, each env with its own seed
/// `100 + i` and action (so the trace of env `i` does not depend on the others).
fn traces(cfg: &TaskConfig, n: usize, threads: usize, steps: usize) -> Vec<Vec<u64>> {
    let mut e = BatchEnv::with_threads(cfg.clone(), n, Autoreset::NextStep, ThreadSetting::Fixed(threads)).unwrap();
    let od = e.obs_dim();
    let mut b = e.output_buffers();
    let seeds: Vec<u64> = (0..n as u64).map(|i| 100 + i).collect();
    e.reset_all(Some(&seeds), &mut b.soa()).unwrap();
    let mut out = vec![Vec::new(); n];
    for k in 0..steps {
        for i in 0..n {
            let a = [((i + k) % 7) as f64 / 3.5 - 1.0, ((3 * i + k) % 5) as f64 / 2.5 - 1.0];
            e.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&a);
        }
        e.step(&mut b.soa(), None).unwrap();
        for (i, t) in out.iter_mut().enumerate() {
            t.extend(b.obs[i * od..(i + 1) * od].iter().map(|x| u64::from(x.to_bits())));
            t.push(b.reward[i].to_bits());
        }
    }
    out
}

#[test]
fn rollouts_do_not_depend_on_the_number_of_envs_or_threads() {
    for c in all_cfgs() {
        let n = 2 * SPLIT + 3;
        let one = traces(&c, n, 1, 60);
        assert_eq!(one, traces(&c, n, 2, 60), "{:?}: two threads differ from one", c.trajectory);
        let few = traces(&c, 5, 1, 60);
        assert_eq!(few[..], one[..5], "{:?}: 5 envs differ from {n}", c.trajectory);
        // not all envs the same
        assert_ne!(one[0], one[1]);
    }
}

#[test]
fn each_env_holds_a_member_starting_at_the_origin_within_the_observation_bounds() {
    for c in all_cfgs() {
        let n = 200;
        let mut e = BatchEnv::new(c.clone(), n, Autoreset::NextStep).unwrap();
        let mut b = e.output_buffers();
        let seeds: Vec<u64> = (0..n as u64).collect();
        e.reset_all(Some(&seeds), &mut b.soa()).unwrap();
        let (mut circles, mut smooth) = (0, 0);
        for i in 0..n {
            let t = e.trajectory(i).unwrap();
            match t {
                Trajectory::Circle(_) => circles += 1,
                Trajectory::RandomSmooth(_) => smooth += 1,
                other => panic!("{other:?}"),
            }
            let p0 = t.eval_with(0.0, c.numerics == Numerics::Portable).p;
            assert!(p0[0].abs() < 1e-9 && p0[1].abs() < 1e-9, "{t:?}: p(0) = {p0:?}");
        }
        match c.trajectory {
            TrajectorySpec::RandomCircle { .. } => assert_eq!(circles, n),
            // 200 fair coin flips: at least 60 of each (the chance of fewer is below 1e-8)
            _ => assert!(circles >= 60 && smooth >= 60, "{circles} circles, {smooth} smooth"),
        }
        let bounds = e.obs_bounds().to_vec();
        let od = e.obs_dim();
        for k in 0..100 {
            e.actions_mut().fill(if k % 2 == 0 { 0.4 } else { -0.2 });
            e.step(&mut b.soa(), None).unwrap();
            for (j, x) in b.obs.iter().enumerate() {
                let hi = bounds[j % od];
                assert!(x.is_finite() && f64::from(x.abs()) <= hi * (1.0 + 1e-6), "obs[{j}] = {x} above {hi}");
            }
        }
    }
}

#[test]
fn the_portable_start_is_the_members_portable_reference() {
    // a random smooth member of a portable mixture is drawn and started with fastmath only:
    // the observation at reset is that of eval_portable(0), as the bank's is
    let c = cfg(mixture_spec(), Numerics::Portable);
    let mut e = BatchEnv::new(c.clone(), 64, Autoreset::NextStep).unwrap();
    let mut b = e.output_buffers();
    let seeds: Vec<u64> = (0..64).collect();
    e.reset_all(Some(&seeds), &mut b.soa()).unwrap();
    for (i, &seed) in seeds.iter().enumerate() {
        let mut rng = EnvRng::new(seed);
        let mut t = Trajectory::Circle(Circle::PAPER);
        let r0 = c.trajectory.sample_start(&mut rng, true, &mut t);
        assert_eq!(&t, e.trajectory(i).unwrap());
        assert_eq!(r0, t.eval_portable(0.0));
        assert_eq!(e.reference(i, 0.0).unwrap(), r0);
    }
}

#[test]
fn a_snapshot_carries_the_members_through_json() {
    for c in all_cfgs() {
        let n = 6;
        let mut e = BatchEnv::new(c.clone(), n, Autoreset::NextStep).unwrap();
        let mut a = e.output_buffers();
        let seeds: Vec<u64> = (0..n as u64).map(|i| 7 + i).collect();
        e.reset_all(Some(&seeds), &mut a.soa()).unwrap();
        for _ in 0..20 {
            e.actions_mut().fill(0.3);
            e.step(&mut a.soa(), None).unwrap();
        }
        let text = serde_json::to_string(&e.snapshot()).unwrap();
        let mut other = BatchEnv::new(c.clone(), n, Autoreset::NextStep).unwrap();
        other.restore(serde_json::from_str(&text).unwrap()).unwrap();
        for i in 0..n {
            assert_eq!(other.trajectory(i).unwrap(), e.trajectory(i).unwrap());
        }
        let mut b = other.output_buffers();
        // past the horizon, so the autoreset draws new members from the restored streams too
        for _ in 0..120 {
            e.actions_mut().fill(-0.2);
            other.actions_mut().fill(-0.2);
            e.step(&mut a.soa(), None).unwrap();
            other.step(&mut b.soa(), None).unwrap();
            assert_eq!(a.obs, b.obs);
            assert_eq!(a.info, b.info);
        }
    }
}
