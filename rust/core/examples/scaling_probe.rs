//! Do two cores scale? Steps independent batches on 1 and 2 OS threads (no shared data, no
//! pool), and runs a scalar integer loop the same way.
use auv_core::batch::{Autoreset, BatchEnv, SoaOut};
use auv_core::parallel::ThreadSetting;
use auv_core::task::{TaskConfig, FLAG_DIM, INFO_DIM, OBS_DIM};
use std::time::Instant;

fn batch_work(n: usize, steps: usize) {
    let Ok(mut e) = BatchEnv::with_threads(TaskConfig::default(), n, Autoreset::NextStep, ThreadSetting::Fixed(1))
    else {
        return;
    };
    let (mut obs, mut rew, mut fl, mut inf) =
        (vec![0f32; n * OBS_DIM], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
    let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
    let _ = e.reset_all(None, &mut out);
    let mut rng = auv_core::rng::EnvRng::new(1);
    for a in e.actions_mut().iter_mut() {
        *a = rng.uniform(-1.0, 1.0);
    }
    for _ in 0..steps {
        let _ = e.step(&mut out, None);
    }
}

fn int_work(iters: u64) -> u64 {
    let mut x = 1u64;
    for i in 0..iters {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(i);
    }
    x
}

fn main() {
    for _ in 0..3 {
        let t = Instant::now();
        batch_work(8192, 200);
        let one = t.elapsed().as_secs_f64();
        let t = Instant::now();
        std::thread::scope(|s| {
            s.spawn(|| batch_work(8192, 200));
            s.spawn(|| batch_work(8192, 200));
        });
        let two = t.elapsed().as_secs_f64();
        let t = Instant::now();
        std::hint::black_box(int_work(300_000_000));
        let i1 = t.elapsed().as_secs_f64();
        let t = Instant::now();
        std::thread::scope(|s| {
            s.spawn(|| std::hint::black_box(int_work(300_000_000)));
            s.spawn(|| std::hint::black_box(int_work(300_000_000)));
        });
        let i2 = t.elapsed().as_secs_f64();
        println!(
            "batch: 2 threads do 2x the work at {:.2}x the speed; integer loop: {:.2}x",
            2.0 * one / two,
            2.0 * i1 / i2
        );
    }
}
