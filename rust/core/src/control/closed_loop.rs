//! Closed-loop simulation for reproducing the paper (SPEC §6 protocol) and the convergence-time
//! metric of SPEC §6.

use std::time::Instant;

use super::input::ControllerInput;
use super::nftsm::{control, ControllerMemory};
use super::params::ControllerParams;
use crate::dynamics::{rk4_step, ActuatorLimits, Input, Medium, ModelParams, State};
use crate::error::{check_range_open_lo, AuvError, Result};
use crate::interrupt::{InterruptCheck, POLL_INTERVAL, POLL_WORK};
use crate::trajectories::Trajectory;

/// A recorded closed-loop run: one entry per recorded sample, all vectors the same length.
///
/// Sample `i` holds the state at `t[i]` and the controller output evaluated on that state (the
/// command then held over the following step). `tau_u, tau_r` are the **applied** commands
/// (after the actuator limits, when given; otherwise equal to the raw law).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Time \[s\].
    pub t: Vec<f64>,
    /// Position x \[m\].
    pub x: Vec<f64>,
    /// Position y \[m\].
    pub y: Vec<f64>,
    /// Heading psi \[rad\] (not wrapped).
    pub psi: Vec<f64>,
    /// Surge u [m/s].
    pub u: Vec<f64>,
    /// Sway v [m/s].
    pub v: Vec<f64>,
    /// Yaw rate r [rad/s].
    pub r: Vec<f64>,
    /// Reference x_d \[m\].
    pub x_d: Vec<f64>,
    /// Reference y_d \[m\].
    pub y_d: Vec<f64>,
    /// `x_e = x - x_d` \[m\].
    pub x_e: Vec<f64>,
    /// `y_e = y - y_d` \[m\].
    pub y_e: Vec<f64>,
    /// `u_e = u - u_d` [m/s].
    pub u_e: Vec<f64>,
    /// `v_e = v - v_d` [m/s].
    pub v_e: Vec<f64>,
    /// Applied surge thrust \[N\].
    pub tau_u: Vec<f64>,
    /// Applied yaw moment [N m].
    pub tau_r: Vec<f64>,
    /// Surface `S1` \[m\].
    pub s1: Vec<f64>,
    /// Surface `S2` [m/s].
    pub s2: Vec<f64>,
    /// Desired surge `u_d` [m/s].
    pub u_d: Vec<f64>,
    /// Desired sway `v_d` [m/s].
    pub v_d: Vec<f64>,
    /// `v_e'` (nominal model) [m/s²].
    pub ve_dot: Vec<f64>,
    /// Controller integral `u~_e` \[m\] at `t[i]`.
    pub ue_int: Vec<f64>,
    /// Raw `tau_r` denominator `u_d + M2 a13 u` [m/s].
    pub den: Vec<f64>,
    /// Number of integration steps (over the whole run, recorded or not) at which the
    /// denominator guard engaged.
    pub guard_count: u64,
}

impl Trace {
    /// Room for `n` samples of every field, allocated fallibly; `what` names the sizes.
    fn try_with_capacity(n: usize, what: &str) -> Result<Self> {
        let v = || crate::alloc::try_with_capacity(what, n);
        Ok(Trace {
            t: v()?,
            x: v()?,
            y: v()?,
            psi: v()?,
            u: v()?,
            v: v()?,
            r: v()?,
            x_d: v()?,
            y_d: v()?,
            x_e: v()?,
            y_e: v()?,
            u_e: v()?,
            v_e: v()?,
            tau_u: v()?,
            tau_r: v()?,
            s1: v()?,
            s2: v()?,
            u_d: v()?,
            v_d: v()?,
            ve_dot: v()?,
            ue_int: v()?,
            den: v()?,
            guard_count: 0,
        })
    }

    /// Number of recorded fields (the 22 float series).
    pub const FIELDS: usize = 22;

    /// Number of recorded samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Most samples a [`simulate`] trace holds (22 floats each: 1.6 GiB); more is an error that
/// asks for a larger `record_every`.
pub const MAX_TRACE_SAMPLES: usize = 10_000_000;

/// Closed-loop simulation with the SPEC §6 protocol (continuous-time control approximated by a
/// controller evaluated at every integration step).
///
/// At each step `n` (time `t_n = n dt`): the reference `traj.eval(t_n)` and the state give the
/// [`ControllerInput`]; [`control`] with the **nominal** model `nominal` gives the command,
/// optionally saturated by `limits` (none in the paper); the **plant** `plant` is advanced by
/// one classical RK4 step of length `dt` with the command and `medium` (disturbances
/// `d_u, d_v, d_r`, current) held (zero-order hold); then the controller memory advances
/// (forward Euler on `u~_e`, [`ControllerMemory::advance`]). Steps: `round(horizon_s / dt)`;
/// samples `n = 0, record_every, 2 record_every, ...` are recorded (the final state is
/// recorded only when its index is a multiple of `record_every`).
///
/// Units: `dt`, `horizon_s` in s. The paper's cases: `plant = nominal = ModelParams::PAPER`,
/// `init = State::default()`, `dt <= 1e-3` (2e-4 for figures), `horizon_s = 20`.
///
/// # Errors
/// [`AuvError::InvalidConfig`] for invalid parameters (`plant.`/`params.`, `controller.`,
/// `trajectory.`, `limits.` fields), `dt` outside (0, 1], `horizon_s` outside [0, 1e5],
/// `record_every == 0`, more than 1e8 steps or more than [`MAX_TRACE_SAMPLES`] samples; [`AuvError::NonFinite`] (`env_index` 0) when
/// the state or command becomes non-finite; [`AuvError::OutOfMemory`] when the trace
/// (`22 × (steps / record_every + 1)` floats) does not fit, before any step.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    plant: &ModelParams,
    nominal: &ModelParams,
    p: &ControllerParams,
    traj: &Trajectory,
    medium: &Medium,
    init: State,
    dt: f64,
    horizon_s: f64,
    limits: Option<ActuatorLimits>,
    record_every: usize,
) -> Result<Trace> {
    simulate_interruptible(plant, nominal, p, traj, medium, init, dt, horizon_s, limits, record_every, None)
}

/// [`simulate`] that calls `interrupt` about every [`crate::interrupt::POLL_INTERVAL`] and stops
/// with [`AuvError::Interrupted`] when it returns true.
///
/// # Errors
/// As [`simulate`], and [`AuvError::Interrupted`].
#[allow(clippy::too_many_arguments)]
pub fn simulate_interruptible(
    plant: &ModelParams,
    nominal: &ModelParams,
    p: &ControllerParams,
    traj: &Trajectory,
    medium: &Medium,
    init: State,
    dt: f64,
    horizon_s: f64,
    limits: Option<ActuatorLimits>,
    record_every: usize,
    interrupt: Option<InterruptCheck<'_>>,
) -> Result<Trace> {
    plant.validate()?;
    nominal.validate()?;
    p.validate()?;
    traj.validate()?;
    if let Some(l) = &limits {
        l.validate()?;
    }
    check_range_open_lo("simulate.dt", dt, 0.0, 1.0)?;
    crate::error::check_range("simulate.horizon_s", horizon_s, 0.0, 1e5)?;
    if record_every == 0 {
        return Err(AuvError::invalid("simulate.record_every", record_every, "must be >= 1"));
    }
    if !init.is_finite() {
        return Err(AuvError::invalid("simulate.init", format!("{init:?}"), "must be finite"));
    }
    let steps_f = (horizon_s / dt).round();
    if steps_f > 1e8 {
        return Err(AuvError::invalid("simulate.dt", dt, "horizon_s / dt must be at most 1e8 steps"));
    }
    // in [0, 1e8] after the checks above
    let n_steps = steps_f as usize;

    let c_plant = plant.coeffs();
    let c_nom = nominal.coeffs();
    let mut mem = ControllerMemory::new(p);
    let samples = n_steps / record_every + 1;
    if samples > MAX_TRACE_SAMPLES {
        return Err(AuvError::invalid(
            "simulate.record_every",
            record_every,
            format!(
                "the trace would hold {samples} samples of {} floats ({}; horizon_s / dt = {n_steps} steps); \
                 at most {MAX_TRACE_SAMPLES}: record every {}-th step or fewer",
                Trace::FIELDS,
                crate::alloc::human_bytes(crate::alloc::bytes_of(samples as u128, Trace::FIELDS * 8)),
                n_steps.div_ceil(MAX_TRACE_SAMPLES).max(2)
            ),
        ));
    }
    let what = format!("the trace of simulate (horizon_s / dt = {n_steps} steps, record_every = {record_every})");
    crate::alloc::check_budget(&what, crate::alloc::bytes_of(samples as u128, Trace::FIELDS * 8))?;
    let mut trace = Trace::try_with_capacity(samples, &what)?;
    let mut s = init;
    let mut polled = Instant::now();
    for n in 0..=n_steps {
        if let Some(check) = interrupt {
            if n % POLL_WORK == 0 && polled.elapsed() >= POLL_INTERVAL {
                polled = Instant::now();
                if check() {
                    return Err(AuvError::Interrupted);
                }
            }
        }
        let t = n as f64 * dt;
        let rp = traj.eval(t);
        let inp = ControllerInput::from_state(&s, &rp);
        let out = control(&c_nom, p, &mem, &inp);
        let (tau_u, tau_r) = match &limits {
            Some(l) => l.saturate(out.tau_u, out.tau_r),
            None => (out.tau_u, out.tau_r),
        };
        if !(tau_u.is_finite() && tau_r.is_finite()) {
            let value = if tau_u.is_finite() { tau_r } else { tau_u };
            return Err(AuvError::NonFinite { quantity: format!("command at t = {t}"), env_index: 0, value });
        }
        if n % record_every == 0 {
            trace.t.push(t);
            trace.x.push(s.x);
            trace.y.push(s.y);
            trace.psi.push(s.psi);
            trace.u.push(s.u);
            trace.v.push(s.v);
            trace.r.push(s.r);
            trace.x_d.push(rp.p[0]);
            trace.y_d.push(rp.p[1]);
            trace.x_e.push(inp.x_e);
            trace.y_e.push(inp.y_e);
            trace.u_e.push(out.u_e);
            trace.v_e.push(out.v_e);
            trace.tau_u.push(tau_u);
            trace.tau_r.push(tau_r);
            trace.s1.push(out.s1);
            trace.s2.push(out.s2);
            trace.u_d.push(out.u_d);
            trace.v_d.push(out.v_d);
            trace.ve_dot.push(out.ve_dot);
            trace.ue_int.push(mem.ue_int);
            trace.den.push(out.den);
        }
        if n == n_steps {
            break;
        }
        s = rk4_step(&c_plant, &s, &Input { tau_u, tau_r }, medium, dt);
        mem.advance(&out, dt);
        if !s.is_finite() {
            let value = s.to_array().into_iter().find(|x| !x.is_finite()).unwrap_or(f64::NAN);
            return Err(AuvError::NonFinite { quantity: format!("state at t = {}", t + dt), env_index: 0, value });
        }
    }
    trace.guard_count = mem.guard_count;
    Ok(trace)
}

/// Convergence time of a signal (SPEC §6): the first time after which `|e| < eps` holds for
/// the rest of the record.
///
/// Let `i` be the last sample with `|e_i| >= eps` (NaN counts as not below). Returns `None`
/// when `i` is the last sample (the signal has not settled), `Some(t[0])` when there is no such
/// sample (always below; `0.0` for a [`simulate`] trace), and otherwise the time where `|e|`
/// crosses `eps` between samples `i` and `i + 1`, by linear interpolation of `|e|` (within
/// `[t_i, t_{i+1}]`). Only the first `min(t.len(), e.len())` samples are used; an empty record
/// gives `None`. Units of `t` (s) are returned.
///
/// ```
/// use auv_core::control::convergence_time;
/// let t = [0.0, 1.0, 2.0, 3.0];
/// assert_eq!(convergence_time(&t, &[1.0, 0.5, 0.0, 0.0], 0.25), Some(1.5));
/// assert_eq!(convergence_time(&t, &[0.0, 0.0, 0.0, 0.0], 0.25), Some(0.0));
/// assert_eq!(convergence_time(&t, &[0.0, 0.0, 0.0, 1.0], 0.25), None);
/// ```
pub fn convergence_time(t: &[f64], e: &[f64], eps: f64) -> Option<f64> {
    let n = t.len().min(e.len());
    let (t, e) = (t.get(..n)?, e.get(..n)?);
    let first = *t.first()?;
    let Some(i) = e.iter().rposition(|x| x.is_nan() || x.abs() >= eps) else {
        return Some(first);
    };
    let (t0, t1) = (*t.get(i)?, *t.get(i + 1)?);
    let (a0, a1) = (e.get(i)?.abs(), e.get(i + 1)?.abs());
    let frac = if a0.is_finite() && a0 > a1 { ((a0 - eps) / (a0 - a1)).clamp(0.0, 1.0) } else { 1.0 };
    Some(t0 + frac * (t1 - t0))
}
