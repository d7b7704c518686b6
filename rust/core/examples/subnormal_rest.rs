//! The subnormal slowdown of a long rollout coming to rest, and its fix from task version 2
//! (velocities below `fastmath::FLUSH_TINY` flushed to 0): `cargo run --release --example
//! subnormal_rest -- [n] [steps]`. PaperCircle with a fixed start at `u = 0.5 m/s`,
//! `r = 0.1 rad/s`, zero actions, no autoreset: the velocities decay geometrically (time
//! constants 1 to 6 s) and, at task version 1, end in subnormal numbers where IEEE arithmetic
//! is slow on x86; at task version 2 they are flushed to 0. Prints ns per env-step over the
//! first and the last 2000 steps, and the final velocities.
use auv_core::batch::{Autoreset, BatchEnv, SoaOut};
use auv_core::task::{InitSpec, Numerics, TaskConfig, FLAG_DIM, INFO_DIM};

fn main() {
    let num: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let n = num.first().copied().unwrap_or(256);
    let steps = num.get(1).copied().unwrap_or(120_000).max(4000);
    for version in [1, 2] {
        let cfg = TaskConfig {
            init: InitSpec::Fixed { x_m: 5.0, y_m: 0.0, psi_rad: 1.5, u_m_s: 0.5, v_m_s: 0.05, r_rad_s: 0.1 },
            horizon_s: 1e5,
            lost_track_m: 1e4,
            numerics: if version >= 2 { Numerics::Portable } else { Numerics::Legacy },
            ..TaskConfig::default()
        };
        let Ok(mut e) = BatchEnv::new(cfg, n, Autoreset::Disabled) else { return };
        let od = e.obs_dim();
        let (mut obs, mut rew, mut fl, mut inf) =
            (vec![0f32; n * od], vec![0.0; n], vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
        let mut out = SoaOut { obs: &mut obs, reward: &mut rew, flags: &mut fl, info: &mut inf };
        if e.reset_all(None, &mut out).is_err() {
            return;
        }
        e.actions_mut().fill(0.0);
        let window = |e: &mut BatchEnv, out: &mut SoaOut<'_>, k: usize| {
            let t = std::time::Instant::now();
            for _ in 0..k {
                if e.step(out, None).is_err() {
                    return f64::NAN;
                }
            }
            t.elapsed().as_secs_f64() * 1e9 / (n * k) as f64
        };
        let first = window(&mut e, &mut out, 2000);
        let _ = window(&mut e, &mut out, steps - 4000);
        let last = window(&mut e, &mut out, 2000);
        let Ok(s) = e.state(0) else { return };
        println!(
            "task_version {version}: first 2000 steps {first:.1} ns/env-step, last 2000 (to step {steps}) {last:.1} \
             ns/env-step ({:.1}x); final u {:e} v {:e} r {:e}",
            last / first,
            s.u,
            s.v,
            s.r
        );
    }
}
