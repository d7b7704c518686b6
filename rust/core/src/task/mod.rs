//! The tracking task: observation, reward and termination; its configuration (the schema,
//! its validation and the values derived from it) is [`config`].
//!
//! One definition serves the single env and the batch (`crate::batch`); nothing here allocates.

pub mod config;

use crate::dynamics::{Medium, State};
use crate::trajectories::RefPoint;

// the configuration's types keep their historical paths (`auv_core::task::TaskConfig`, ...)
pub use config::{
    Envelope, HeadingTerm, InitSpec, Normals, Numerics, ObservationSpec, RewardWeights, Streams, TaskConfig,
};

/// Number of observation components.
pub const OBS_DIM: usize = 17;

/// Observation components, in order, with their units. The README's table is generated from
/// the same list (`auv_gym.OBS_NAMES`).
pub const OBS_NAMES: [&str; OBS_DIM] = [
    "x_e_m",         // 0  x - x_d, inertial [m]
    "y_e_m",         // 1  y - y_d, inertial [m]
    "cos_psi",       // 2  cos of heading
    "sin_psi",       // 3  sin of heading
    "u_m_s",         // 4  surge velocity [m/s]
    "v_m_s",         // 5  sway velocity [m/s]
    "r_rad_s",       // 6  yaw rate [rad/s]
    "xd_dot_m_s",    // 7  x_d' [m/s]
    "yd_dot_m_s",    // 8  y_d' [m/s]
    "xd_ddot_m_s2",  // 9  x_d'' [m/s^2]
    "yd_ddot_m_s2",  // 10 y_d'' [m/s^2]
    "xd_dddot_m_s3", // 11 x_d''' [m/s^3]
    "yd_dddot_m_s3", // 12 y_d''' [m/s^3]
    "e_surge_m",     // 13 position error along the body x axis [m]
    "e_sway_m",      // 14 position error along the body y axis [m]
    "prev_action_u", // 15 previous normalised surge action [-1, 1]
    "prev_action_r", // 16 previous normalised yaw action [-1, 1]
];

/// Number of components the extended observation ([`ObservationSpec::Extended`]) appends.
pub const EXT_DIM: usize = 10;

/// The extended observation's extra components, in order (after [`OBS_NAMES`]): the
/// reference's velocity, acceleration and jerk in the body frame, the reference course relative
/// to the heading, and the position error in the reference's tangent frame.
pub const EXT_NAMES: [&str; EXT_DIM] = [
    "xd_dot_body_m_s",    // 17 reference velocity along the body x axis [m/s]
    "yd_dot_body_m_s",    // 18 reference velocity along the body y axis [m/s]
    "xd_ddot_body_m_s2",  // 19 reference acceleration, body x [m/s^2]
    "yd_ddot_body_m_s2",  // 20 reference acceleration, body y [m/s^2]
    "xd_dddot_body_m_s3", // 21 reference jerk, body x [m/s^3]
    "yd_dddot_body_m_s3", // 22 reference jerk, body y [m/s^3]
    "cos_course_err",     // 23 cos(chi_d - psi), chi_d the reference course (0 if |p_d'| < 1e-6)
    "sin_course_err",     // 24 sin(chi_d - psi)
    "e_along_m",          // 25 position error along the reference velocity [m]
    "e_cross_m",          // 26 position error across it (left positive) [m]
];

/// Number of components the integral observation ([`ObservationSpec::Integral`], task version
/// 3) appends after the extended ones.
pub const INT_DIM: usize = 4;

/// The integral observation's extra components, in order (after [`EXT_NAMES`]): the integral
/// of the body-frame position error (with anti-windup, [`integral_step`]) and that error one
/// control step earlier. The error they integrate is the observation's own `e_surge_m`,
/// `e_sway_m` (components 13 and 14, as observed: clipped, rounded to f32 and, under
/// observation noise, of the measured state), so a policy could rebuild them from its inputs.
pub const INT_NAMES: [&str; INT_DIM] = [
    "i_surge_m_s",    // 27 integral of e_surge_m over the episode [m s]
    "i_sway_m_s",     // 28 integral of e_sway_m [m s]
    "e_surge_prev_m", // 29 e_surge_m one control step earlier (at reset: the current one) [m]
    "e_sway_prev_m",  // 30 e_sway_m one control step earlier [m]
];

/// Where the observed body-frame error lies in an observation row (`e_surge_m`, `e_sway_m`).
pub const OBS_E_BODY: [usize; 2] = [13, 14];

/// Anti-windup clamp of each integral component \[m s\]: `|i| <= INT_CLAMP_M_S`.
pub const INT_CLAMP_M_S: f64 = 2.0;

/// Conditional integration: the integral grows only while the error's magnitude is at most
/// this \[m\] (an episode's start, up to a metre and more away, does not wind it up).
pub const INT_ACTIVE_M: f64 = 1.0;

/// One control step of the error integral: `i + dt e`, each component clamped to
/// `[-INT_CLAMP_M_S, INT_CLAMP_M_S]`, while `|e| <= INT_ACTIVE_M`; otherwise `i` unchanged.
/// The only definition of the integral (the batch's step and reset, the tests).
#[inline(always)]
pub fn integral_step(i: [f64; 2], e: [f64; 2], dt: f64) -> [f64; 2] {
    if e[0] * e[0] + e[1] * e[1] <= INT_ACTIVE_M * INT_ACTIVE_M {
        let c = |x: f64| {
            let x = if x < -INT_CLAMP_M_S { -INT_CLAMP_M_S } else { x };
            if x > INT_CLAMP_M_S {
                INT_CLAMP_M_S
            } else {
                x
            }
        };
        [c(i[0] + dt * e[0]), c(i[1] + dt * e[1])]
    } else {
        i
    }
}

/// Number of float info components written per step.
pub const INFO_DIM: usize = 6;
/// Names of the float info components: unscaled (saturated) inputs, errors, time.
pub const INFO_NAMES: [&str; INFO_DIM] = ["tau_u", "tau_r", "x_e", "y_e", "pos_error", "t"];

/// Number of boolean flags written per step.
pub const FLAG_DIM: usize = 4;
/// Names of the boolean flags.
pub const FLAG_NAMES: [&str; FLAG_DIM] = ["terminated", "truncated", "diverged", "lost_track"];

/// Writes the observation of state `s` against reference `rf` into `out` (f32), clipped to the
/// bounds `ob` (only position errors of a terminal step can reach them); see
/// [`observation`].
#[inline(always)]
pub fn observe(
    s: &State,
    sin_psi: f64,
    cos_psi: f64,
    rf: &RefPoint,
    prev_a: [f64; 2],
    ob: &[f64; OBS_DIM],
    out: &mut [f32; OBS_DIM],
) {
    *out = observation(s, sin_psi, cos_psi, rf, prev_a, ob);
}

/// The observation of state `s` against reference `rf` ([`OBS_NAMES`]), each component
/// clipped to `[-ob_k, ob_k]` and rounded to f32. The only definition of the observation.
#[inline(always)]
pub fn observation(
    s: &State,
    sin_psi: f64,
    cos_psi: f64,
    rf: &RefPoint,
    prev_a: [f64; 2],
    ob: &[f64; OBS_DIM],
) -> [f32; OBS_DIM] {
    let x_e = s.x - rf.p[0];
    let y_e = s.y - rf.p[1];
    let vals = [
        x_e,
        y_e,
        cos_psi,
        sin_psi,
        s.u,
        s.v,
        s.r,
        rf.v[0],
        rf.v[1],
        rf.a[0],
        rf.a[1],
        rf.j[0],
        rf.j[1],
        cos_psi * x_e + sin_psi * y_e,
        -sin_psi * x_e + cos_psi * y_e,
        prev_a[0],
        prev_a[1],
    ];
    let mut out = [0f32; OBS_DIM];
    for ((o, v), b) in out.iter_mut().zip(vals).zip(ob) {
        // `clamp` without its `min <= max` assertion (the bounds are positive by
        // construction), so batched loops over envs stay branch-free
        let lo = -*b;
        let v = if v < lo { lo } else { v };
        *o = (if v > *b { *b } else { v }) as f32;
    }
    out
}

/// The per-step reward:
///
/// `R = w_track exp(-|e| / track_scale_m) + w_heading (1 + cos Δχ)/2
///      - w_effort (a_u² + a_r²)/2 - w_smooth |a - a_prev|²/8 [+ w_fine exp(-|e| / fine_scale_m)]`,
///
/// where `e = p - p_d`, `Δχ` is the angle between `heading_dir` and the reference velocity
/// `p_d'` (`cos Δχ = 0` when either is below 1e-6 in norm), and `a` the normalised action.
/// `heading_dir` is [`heading_vector`]: the ground velocity `p'` ([`HeadingTerm::Course`]) or
/// the hull's axis ([`HeadingTerm::Body`]). The fine tracking term (task version 3: a sharper
/// second tracking term near zero error, beside the broad one that guides a start a metre or
/// more away) is added only when `w_fine > 0`, so that the reward of a configuration without
/// it is the same bits as before the term existed.
/// Bounded in [`RewardWeights::bounds`]. The exponential is [`crate::fastmath::exp`].
#[inline]
pub fn reward(
    w: &RewardWeights,
    pos_err: f64,
    heading_dir: [f64; 2],
    rf: &RefPoint,
    a: [f64; 2],
    prev_a: [f64; 2],
) -> f64 {
    reward_with(w, pos_err, heading_dir, rf, a, prev_a, crate::fastmath::exp)
}

/// [`reward`] with the exponential supplied (the batch passes a vectorised evaluation of
/// [`crate::fastmath::exp`]); the only implementation of the reward.
#[inline(always)]
pub fn reward_with(
    w: &RewardWeights,
    pos_err: f64,
    heading_dir: [f64; 2],
    rf: &RefPoint,
    a: [f64; 2],
    prev_a: [f64; 2],
    mut exp: impl FnMut(f64) -> f64,
) -> f64 {
    let r = reward_base_with(w, pos_err, heading_dir, rf, a, prev_a, &mut exp);
    if w.w_fine > 0.0 {
        reward_add_fine(w, r, pos_err, exp)
    } else {
        r
    }
}

/// [`reward_with`] without the fine tracking term: the whole reward when `w_fine` is 0. The
/// batch computes it lane by lane and adds the fine term ([`reward_add_fine`]) in a second
/// loop only when `w_fine > 0`, so that a chunk of the common case has no conditional
/// exponential in its loop (the same operations in the same order: the same bits).
#[inline(always)]
pub fn reward_base_with(
    w: &RewardWeights,
    pos_err: f64,
    heading_dir: [f64; 2],
    rf: &RefPoint,
    a: [f64; 2],
    prev_a: [f64; 2],
    mut exp: impl FnMut(f64) -> f64,
) -> f64 {
    let track = exp(-pos_err / w.track_scale_m);
    let g = heading_dir;
    let dot = g[0] * rf.v[0] + g[1] * rf.v[1];
    let n2 = (g[0] * g[0] + g[1] * g[1]) * (rf.v[0] * rf.v[0] + rf.v[1] * rf.v[1]);
    let cos_dchi = if n2 > 1e-24 { (dot / n2.sqrt()).clamp(-1.0, 1.0) } else { 0.0 };
    let effort = 0.5 * (a[0] * a[0] + a[1] * a[1]);
    let (du, dr) = (a[0] - prev_a[0], a[1] - prev_a[1]);
    let smooth = 0.125 * (du * du + dr * dr);
    w.w_track * track + w.w_heading * 0.5 * (1.0 + cos_dchi) - w.w_effort * effort - w.w_smooth * smooth
}

/// The fine tracking term added to the reward `r` of [`reward_base_with`]:
/// `r + w_fine exp(-|e| / fine_scale_m)`.
#[inline(always)]
pub fn reward_add_fine(w: &RewardWeights, r: f64, pos_err: f64, mut exp: impl FnMut(f64) -> f64) -> f64 {
    r + w.w_fine * exp(-pos_err / w.fine_scale_m)
}

/// The extended observation's components ([`EXT_NAMES`]) for position error `(x_e, y_e)`,
/// heading `(sin psi, cos psi)` and reference `rf`, each clipped to `[-b_k, b_k]`.
#[inline(always)]
pub fn observation_ext(
    x_e: f64,
    y_e: f64,
    sin_psi: f64,
    cos_psi: f64,
    rf: &RefPoint,
    b: &[f64; EXT_DIM],
) -> [f32; EXT_DIM] {
    let body = |v: [f64; 2]| (cos_psi * v[0] + sin_psi * v[1], -sin_psi * v[0] + cos_psi * v[1]);
    let (vbx, vby) = body(rf.v);
    let (abx, aby) = body(rf.a);
    let (jbx, jby) = body(rf.j);
    let speed = (rf.v[0] * rf.v[0] + rf.v[1] * rf.v[1]).sqrt();
    let (cx, sx, tx, ty) =
        if speed > 1e-6 { (vbx / speed, vby / speed, rf.v[0] / speed, rf.v[1] / speed) } else { (0.0, 0.0, 0.0, 0.0) };
    let vals = [vbx, vby, abx, aby, jbx, jby, cx, sx, tx * x_e + ty * y_e, tx * y_e - ty * x_e];
    let mut out = [0f32; EXT_DIM];
    for ((o, v), bk) in out.iter_mut().zip(vals).zip(b) {
        let lo = -*bk;
        let v = if v < lo { lo } else { v };
        *o = (if v > *bk { *bk } else { v }) as f32;
    }
    out
}

/// The direction the reward's heading term compares with the reference velocity: the ground
/// velocity `gv` ([`HeadingTerm::Course`]) or the hull's axis `(cos psi, sin psi)`
/// ([`HeadingTerm::Body`]).
#[inline(always)]
pub fn heading_vector(w: &RewardWeights, gv: [f64; 2], sin_psi: f64, cos_psi: f64) -> [f64; 2] {
    match w.heading {
        HeadingTerm::Course => gv,
        HeadingTerm::Body => [cos_psi, sin_psi],
    }
}

/// Ground velocity `p'` of state `s` in {I} (includes the current).
#[inline(always)]
pub fn ground_velocity(s: &State, sin_psi: f64, cos_psi: f64, m: &Medium) -> [f64; 2] {
    [s.u * cos_psi - s.v * sin_psi + m.vc_x, s.u * sin_psi + s.v * cos_psi + m.vc_y]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::EnvRng;

    #[test]
    fn integral_step_clamps_and_holds_far_from_the_reference() {
        // integrates near the reference
        assert_eq!(integral_step([0.0, 0.0], [0.5, -0.25], 0.1), [0.05, -0.025]);
        // clamped on each side (anti-windup)
        assert_eq!(integral_step([1.99, -1.99], [0.6, -0.6], 0.1), [INT_CLAMP_M_S, -INT_CLAMP_M_S]);
        // beyond INT_ACTIVE_M it holds
        assert_eq!(integral_step([0.3, -0.2], [0.8, 0.7], 0.1), [0.3, -0.2]);
        // exactly at the radius it still integrates
        assert_eq!(integral_step([0.0, 0.0], [INT_ACTIVE_M, 0.0], 0.5), [0.5, 0.0]);
        assert_eq!(OBS_NAMES[OBS_E_BODY[0]], "e_surge_m");
        assert_eq!(OBS_NAMES[OBS_E_BODY[1]], "e_sway_m");
    }

    #[test]
    fn the_fine_term_adds_a_sharp_peak_and_nothing_when_off() {
        let rf = RefPoint { v: [0.3, -0.4], ..RefPoint::default() };
        let off = RewardWeights::default();
        let on = RewardWeights { w_fine: 0.5, fine_scale_m: 0.05, ..off };
        for e in [0.0, 0.01, 0.05, 0.3, 2.0] {
            let (a, b) = (
                reward(&off, e, [0.3, -0.4], &rf, [0.1, 0.2], [0.0, 0.0]),
                reward(&on, e, [0.3, -0.4], &rf, [0.1, 0.2], [0.0, 0.0]),
            );
            let want = 0.5 * crate::fastmath::exp(-e / 0.05);
            assert!((b - a - want).abs() <= 1e-15, "e = {e}: {} vs {want}", b - a);
        }
        assert_eq!(on.bounds().1, off.bounds().1 + 0.5);
    }

    #[test]
    fn the_batch_split_of_the_reward_is_the_reward_bit_for_bit() {
        // the batch computes reward_base_with lane by lane and adds the fine term in a loop of
        // its own: the same bits as reward_with for either setting of w_fine
        let mut rng = EnvRng::new(3);
        let exp = crate::fastmath::exp;
        for w in [RewardWeights::default(), RewardWeights { w_fine: 0.5, fine_scale_m: 0.05, ..Default::default() }] {
            for _ in 0..200 {
                let e = rng.uniform(0.0, 0.3);
                let rf = RefPoint { v: [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)], ..RefPoint::default() };
                let (g, a, pa) = ([rng.uniform(-1.0, 1.0), 0.2], [rng.uniform(-1.0, 1.0), 0.3], [0.1, -0.4]);
                let base = reward_base_with(&w, e, g, &rf, a, pa, exp);
                let split = if w.w_fine > 0.0 { reward_add_fine(&w, base, e, exp) } else { base };
                assert_eq!(split.to_bits(), reward_with(&w, e, g, &rf, a, pa, exp).to_bits());
                assert_eq!(w.w_fine > 0.0, split != base);
            }
        }
    }

    #[test]
    fn reward_stays_in_its_bounds() {
        let w = RewardWeights::default();
        let (lo, hi) = w.bounds();
        let mut rng = EnvRng::new(1);
        let rf = RefPoint { v: [0.3, -0.4], ..RefPoint::default() };
        for _ in 0..10_000 {
            let a = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let pa = [rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)];
            let gv = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            let r = reward(&w, rng.uniform(0.0, 10.0), gv, &rf, a, pa);
            assert!(r >= lo && r <= hi, "{r} outside [{lo}, {hi}]");
        }
        // perfect tracking at rest-free motion gives the maximum
        let r = reward(&w, 0.0, [0.3, -0.4], &rf, [0.0, 0.0], [0.0, 0.0]);
        assert!((r - hi).abs() < 1e-12);
    }
}
