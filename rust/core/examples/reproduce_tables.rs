//! Prints the convergence times of `u_e` and `v_e` (SPEC §6) for NFTSM and NTSMC
//! (alpha1 = alpha2 = 0, SPEC §5) in the paper's cases 1-3, eps = 0.05 and 0.01, next to the
//! paper's Tables 1-2, plus the position-error settling (eps 0.01 m on `|x_e|`, `|y_e|`) and the
//! largest position error from 15 s on.
//!
//! Run: `cargo run --release --example reproduce_tables [-- DT]` (default `DT = 2e-4` s).

use auv_core::control::{convergence_time, simulate, ControllerParams};
use auv_core::dynamics::{Medium, ModelParams, State};
use auv_core::trajectories::{Circle, Line, Trajectory};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dt: f64 = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 2e-4,
    };
    let line = Trajectory::Line(Line::PAPER);
    let circle = Trajectory::Circle(Circle::PAPER);
    let dist = Medium { d_u: 0.7, d_r: 0.45, ..Medium::default() };
    let cases = [
        ("case 1 (line)", ControllerParams::PAPER_CASE1, &line, Medium::default(), Some((0.25, 3.6, 1.5, 4.5))),
        ("case 2 (circle)", ControllerParams::PAPER_CASE2, &circle, Medium::default(), Some((0.4, 2.5, 1.58, 3.3))),
        ("case 3 (line, d_u 0.7, d_r 0.45)", ControllerParams::PAPER_CASE1, &line, dist, None),
    ];
    let fmt = |x: Option<f64>| x.map_or_else(|| "never".to_string(), |v| format!("{v:.3}"));
    println!("dt = {dt:e} s, horizon 20 s, RK4, controller at every step, no actuator limits");
    println!(
        "| case | controller | u_e eps 0.05 | u_e eps 0.01 | v_e eps 0.05 | v_e eps 0.01 | paper u_e | paper v_e | x_e, y_e eps 0.01 m | max(abs x_e, abs y_e), t >= 15 s | guard steps |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, p, traj, medium, paper) in cases {
        for (cname, params) in [("NFTSM", p), ("NTSMC", p.ntsmc())] {
            let m = ModelParams::PAPER;
            let tr = simulate(&m, &m, &params, traj, &medium, State::default(), dt, 20.0, None, 1)?;
            let tail: f64 =
                tr.t.iter()
                    .zip(tr.x_e.iter().zip(&tr.y_e))
                    .filter(|(t, _)| **t >= 15.0)
                    .map(|(_, (x, y))| x.abs().max(y.abs()))
                    .fold(0.0, f64::max);
            let (pu, pv) = match paper {
                Some((a, b, c, d)) => {
                    if cname == "NFTSM" {
                        (format!("{a}"), format!("{b}"))
                    } else {
                        (format!("{c}"), format!("{d}"))
                    }
                }
                None => ("-".into(), "-".into()),
            };
            let pos = format!(
                "{}, {}",
                fmt(convergence_time(&tr.t, &tr.x_e, 0.01)),
                fmt(convergence_time(&tr.t, &tr.y_e, 0.01))
            );
            println!(
                "| {name} | {cname} | {} | {} | {} | {} | {pu} | {pv} | {pos} | {tail:.2e} | {} |",
                fmt(convergence_time(&tr.t, &tr.u_e, 0.05)),
                fmt(convergence_time(&tr.t, &tr.u_e, 0.01)),
                fmt(convergence_time(&tr.t, &tr.v_e, 0.05)),
                fmt(convergence_time(&tr.t, &tr.v_e, 0.01)),
                tr.guard_count
            );
        }
    }
    Ok(())
}
