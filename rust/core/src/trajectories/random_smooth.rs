//! Seeded random smooth trajectories: a straight run plus random harmonics, with speed,
//! acceleration and curvature limits guaranteed by construction.

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::{check_range, check_range_open_lo, AuvError, Result};
use crate::rng::EnvRng;

/// Harmonics per axis that a [`RandomSmooth`] can hold. Four (eight sinusoids in all) keeps
/// the struct at 232 bytes, inline and without heap allocation, and keeps the
/// [`super::Trajectory`] enum within clippy's `large_enum_variant` threshold.
const MAX_HARMONICS: usize = 4;

/// Shrinks the sampled amplitude scale by 1e-9 so that the guaranteed limits also hold after
/// rounding.
const SAFETY: f64 = 1.0 - 1e-9;

/// A smooth trajectory: straight motion at speed `V` along `e = (cos θ, sin θ)` plus
/// harmonics along `e` (`X`, along-track) and along `n = (-sin θ, cos θ)` (`Y`, lateral):
///
/// `p(t) = p0 + (V t + X(t)) e + Y(t) n`,  `X(t) = Σ_k a_k sin(ω_k t + φ_k)` (same for `Y`),
///
/// so `X' = Σ a ω cos(·)`, `X'' = -Σ a ω² sin(·)`, `X''' = -Σ a ω³ cos(·)`. Only the first
/// `num_harmonics` entries of each array are used. Defined for all `t`, negative included.
///
/// With `S_m = Σ |a_k| |ω_k|^m` per axis (`x` along-track, `y` lateral), every member
/// satisfies (see [`RandomSmooth::speed_range_m_s`], [`RandomSmooth::accel_bound_m_s2`],
/// [`RandomSmooth::curvature_bound_1_m`]): `V - S1x <= |v| <= √((V + S1x)² + S1y²)` (the
/// speed is at least the along-track component `V + X'`), `|a| <= √(S2x² + S2y²)` and
/// `κ = |v × a| / |v|³ <= |a|_max / |v|_min²`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSmooth {
    /// Offset p0 x \[m\] (sampled trajectories have `p(0) = (0, 0)`, see
    /// [`RandomSmooth::with_start`]).
    pub x0_m: f64,
    /// Offset p0 y \[m\].
    pub y0_m: f64,
    /// Base direction θ from the x axis \[rad\].
    pub direction_rad: f64,
    /// Base (mean) speed V [m/s].
    pub speed_m_s: f64,
    /// Number of harmonics used per axis, at most 4.
    pub num_harmonics: u32,
    /// Along-track amplitudes `a_k` \[m\].
    pub along_amp_m: [f64; MAX_HARMONICS],
    /// Along-track angular frequencies `ω_k` [rad/s].
    pub along_omega_rad_s: [f64; MAX_HARMONICS],
    /// Along-track phases `φ_k` \[rad\].
    pub along_phase_rad: [f64; MAX_HARMONICS],
    /// Lateral amplitudes \[m\].
    pub lateral_amp_m: [f64; MAX_HARMONICS],
    /// Lateral angular frequencies [rad/s].
    pub lateral_omega_rad_s: [f64; MAX_HARMONICS],
    /// Lateral phases \[rad\].
    pub lateral_phase_rad: [f64; MAX_HARMONICS],
}

/// `(Σ a sin, Σ a ω cos, -Σ a ω² sin, -Σ a ω³ cos)` at `t` over the first `n` harmonics.
#[inline]
fn harmonics(
    amp: &[f64; MAX_HARMONICS],
    omega: &[f64; MAX_HARMONICS],
    phase: &[f64; MAX_HARMONICS],
    n: usize,
    t: f64,
) -> [f64; 4] {
    let (mut p, mut v, mut a, mut j) = (0.0, 0.0, 0.0, 0.0);
    for ((&ak, &wk), &pk) in amp.iter().zip(omega).zip(phase).take(n) {
        let (s, c) = crate::fastmath::sin_cos(wk * t + pk);
        let aw = ak * wk;
        let aw2 = aw * wk;
        p += ak * s;
        v += aw * c;
        a -= aw2 * s;
        j -= aw2 * wk * c;
    }
    [p, v, a, j]
}

/// The reference point from the harmonic sums `hx` (along-track) and `hy` (lateral) at `t`,
/// the offset `(x0, y0)`, the speed `v` and the base direction's `(sn, cs)`: one lane of
/// [`combine_lanes`], which is the one definition of this arithmetic.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn combine(x0: f64, y0: f64, v: f64, sn: f64, cs: f64, t: f64, hx: [f64; 4], hy: [f64; 4]) -> RefPoint {
    let mut out = [[0.0; 1]; 8];
    combine_lanes(&[x0], &[y0], &[v], &[sn], &[cs], &[t], &hx.map(|h| [h]), &hy.map(|h| [h]), &mut out);
    let [[px], [py], [vx], [vy], [ax], [ay], [jx], [jy]] = out;
    RefPoint { p: [px, py], v: [vx, vy], a: [ax, ay], j: [jx, jy] }
}

/// [`combine`] for `W` lanes at once (lane `k` of every argument), written column by column
/// into `out`, the columns `x_d, y_d` and their first, second and third derivatives: the same
/// operations in the same order for every lane, so a lane's bits do not depend on `W`.
/// [`RandomSmooth::eval`] (through [`combine`]) and the vectorised [`super::RandomBank`] both
/// call it, so that their results are the same bits. As columns the compiler vectorises it
/// across lanes, where a [`RefPoint`] per lane left it scalar.
#[inline(always)]
// `k < W` indexes arrays of length `W`
#[allow(clippy::too_many_arguments, clippy::indexing_slicing)]
pub(super) fn combine_lanes<const W: usize>(
    x0: &[f64; W],
    y0: &[f64; W],
    v: &[f64; W],
    sn: &[f64; W],
    cs: &[f64; W],
    t: &[f64; W],
    hx: &[[f64; W]; 4],
    hy: &[[f64; W]; 4],
    out: &mut [[f64; W]; 8],
) {
    let [x0h, x1, x2, x3] = hx;
    let [y0h, y1, y2, y3] = hy;
    let [px, py, vx, vy, ax, ay, jx, jy] = out;
    for k in 0..W {
        let (s0, s1) = (v[k] * t[k] + x0h[k], v[k] + x1[k]);
        let (sn, cs) = (sn[k], cs[k]);
        px[k] = x0[k] + s0 * cs - y0h[k] * sn;
        py[k] = y0[k] + s0 * sn + y0h[k] * cs;
        vx[k] = s1 * cs - y1[k] * sn;
        vy[k] = s1 * sn + y1[k] * cs;
        ax[k] = x2[k] * cs - y2[k] * sn;
        ay[k] = x2[k] * sn + y2[k] * cs;
        jx[k] = x3[k] * cs - y3[k] * sn;
        jy[k] = x3[k] * sn + y3[k] * cs;
    }
}

/// `(S1, S2, S3)` with `S_m = Σ |a_k| |ω_k|^m` over the first `n` harmonics.
fn abs_sums(amp: &[f64; MAX_HARMONICS], omega: &[f64; MAX_HARMONICS], n: usize) -> [f64; 3] {
    let mut s = [0.0; 3];
    for (&ak, &wk) in amp.iter().zip(omega).take(n) {
        let (a, w) = (ak.abs(), wk.abs());
        let [s1, s2, s3] = &mut s;
        *s1 += a * w;
        *s2 += a * w * w;
        *s3 += a * w * w * w;
    }
    s
}

impl RandomSmooth {
    /// Harmonics per axis that the arrays hold.
    pub const MAX_HARMONICS: usize = MAX_HARMONICS;

    fn count(&self) -> usize {
        (self.num_harmonics as usize).min(MAX_HARMONICS)
    }

    /// `(S1, S2, S3)` along-track and lateral.
    fn sums(&self) -> ([f64; 3], [f64; 3]) {
        let n = self.count();
        (
            abs_sums(&self.along_amp_m, &self.along_omega_rad_s, n),
            abs_sums(&self.lateral_amp_m, &self.lateral_omega_rad_s, n),
        )
    }

    /// The reference point at `t` \[s\] (the numerics of task versions 0 and 1: the base
    /// direction's sine and cosine from the platform's `std`, the harmonics from
    /// [`crate::fastmath::sin_cos`]).
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        self.eval_dir(t, self.direction_rad.sin_cos())
    }

    /// The reference point at `t` \[s\] with every sine and cosine from
    /// [`crate::fastmath::sin_cos`] (task version 2, [`crate::task::Numerics::Portable`]):
    /// the same bits on every platform. This is the scalar definition that the vectorised
    /// [`super::RandomBank`] equals exactly.
    #[inline]
    pub fn eval_portable(&self, t: f64) -> RefPoint {
        self.eval_dir(t, crate::fastmath::sin_cos(self.direction_rad))
    }

    /// The harmonic sums along-track and lateral at `t`.
    #[inline(always)]
    fn sums_at(&self, t: f64) -> ([f64; 4], [f64; 4]) {
        let n = self.count();
        (
            harmonics(&self.along_amp_m, &self.along_omega_rad_s, &self.along_phase_rad, n, t),
            harmonics(&self.lateral_amp_m, &self.lateral_omega_rad_s, &self.lateral_phase_rad, n, t),
        )
    }

    /// [`RandomSmooth::eval`] with `(sin θ, cos θ)` given.
    #[inline(always)]
    fn eval_dir(&self, t: f64, (sn, cs): (f64, f64)) -> RefPoint {
        let (hx, hy) = self.sums_at(t);
        combine(self.x0_m, self.y0_m, self.speed_m_s, sn, cs, t, hx, hy)
    }

    /// The same trajectory translated so that `p(0) = (x_m, y_m)` \[m\].
    pub fn with_start(self, x_m: f64, y_m: f64) -> RandomSmooth {
        let p = RandomSmooth { x0_m: 0.0, y0_m: 0.0, ..self }.eval(0.0).p;
        let [px, py] = p;
        RandomSmooth { x0_m: x_m - px, y0_m: y_m - py, ..self }
    }

    /// [`RandomSmooth::with_start`]`(0, 0)` with the portable numerics, and the reference at
    /// `t = 0` of the result: bit for bit `(r, r.eval_portable(0.0))`, with the harmonics
    /// evaluated once instead of twice (a reset needs both).
    pub fn portable_start(self) -> (RandomSmooth, RefPoint) {
        let (sn, cs) = crate::fastmath::sin_cos(self.direction_rad);
        let (hx, hy) = self.sums_at(0.0);
        let [px, py] = combine(0.0, 0.0, self.speed_m_s, sn, cs, 0.0, hx, hy).p;
        let r = RandomSmooth { x0_m: 0.0 - px, y0_m: 0.0 - py, ..self };
        (r, combine(r.x0_m, r.y0_m, r.speed_m_s, sn, cs, 0.0, hx, hy))
    }

    /// Guaranteed speed range `(V - S1x, √((V + S1x)² + S1y²))` [m/s], with
    /// `S1 = Σ |a_k ω_k|` along-track (`x`) and lateral (`y`).
    pub fn speed_range_m_s(&self) -> (f64, f64) {
        let ([x1, ..], [y1, ..]) = self.sums();
        let v = self.speed_m_s;
        (v - x1, libm::hypot(v.abs() + x1, y1))
    }

    /// Guaranteed bound on the acceleration norm, `|a| <= √(S2x² + S2y²)` [m/s²], with
    /// `S2 = Σ |a_k| ω_k²` per axis.
    pub fn accel_bound_m_s2(&self) -> f64 {
        let ([_, x2, _], [_, y2, _]) = self.sums();
        libm::hypot(x2, y2)
    }

    /// Guaranteed bound on the curvature, `κ = |v × a| / |v|³ <= |a|_max / |v|_min²` [1/m];
    /// infinite when the speed range reaches zero.
    pub fn curvature_bound_1_m(&self) -> f64 {
        let (lo, _) = self.speed_range_m_s();
        if lo > 0.0 {
            self.accel_bound_m_s2() / (lo * lo)
        } else {
            f64::INFINITY
        }
    }

    /// Derivative bounds: with `A`, `B` the bounds along-track (`V + S1x`, `S2x`, `S3x`) and
    /// lateral (`S1y`, `S2y`, `S3y`), each component is bounded by the smaller of
    /// `max_i(|e_i| A + |n_i| B)` and `√(A² + B²)`.
    pub fn bounds(&self) -> DerivBounds {
        let ([x1, x2, x3], [y1, y2, y3]) = self.sums();
        let (sn, cs) = libm::sincos(self.direction_rad);
        let comp =
            |a: f64, b: f64| (cs.abs() * a + sn.abs() * b).max(sn.abs() * a + cs.abs() * b).min(libm::hypot(a, b));
        DerivBounds { vel: comp(self.speed_m_s.abs() + x1, y1), acc: comp(x2, y2), jerk: comp(x3, y3) }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, a speed outside
    /// (0, 10] m/s, more than 4 harmonics, amplitudes above 1e6 m, frequencies above
    /// 100 rad/s, or harmonics fast enough to stop the vehicle (`speed_m_s` must exceed the
    /// along-track `S1x`) or to push its speed past 10 m/s.
    pub fn validate(&self) -> Result<()> {
        check_range("trajectory.x0_m", self.x0_m, -1e6, 1e6)?;
        check_range("trajectory.y0_m", self.y0_m, -1e6, 1e6)?;
        check_range("trajectory.direction_rad", self.direction_rad, -100.0, 100.0)?;
        check_range_open_lo("trajectory.speed_m_s", self.speed_m_s, 0.0, 10.0)?;
        check_range("trajectory.num_harmonics", f64::from(self.num_harmonics), 0.0, MAX_HARMONICS as f64)?;
        let arrays = [
            ("along_amp_m", &self.along_amp_m, 1e6),
            ("along_omega_rad_s", &self.along_omega_rad_s, 100.0),
            ("along_phase_rad", &self.along_phase_rad, 100.0),
            ("lateral_amp_m", &self.lateral_amp_m, 1e6),
            ("lateral_omega_rad_s", &self.lateral_omega_rad_s, 100.0),
            ("lateral_phase_rad", &self.lateral_phase_rad, 100.0),
        ];
        for (name, values, max) in arrays {
            for (i, &x) in values.iter().enumerate() {
                check_range(&format!("trajectory.{name}[{i}]"), x, -max, max)?;
            }
        }
        let (lo, hi) = self.speed_range_m_s();
        if lo.is_nan() || lo <= 0.0 {
            return Err(AuvError::invalid(
                "trajectory.speed_m_s",
                self.speed_m_s,
                format!(
                    "must exceed the along-track harmonics' velocity bound {} m/s, or the speed can reach zero",
                    self.speed_m_s - lo
                ),
            ));
        }
        if hi.is_nan() || hi > 10.0 {
            return Err(AuvError::invalid(
                "trajectory.speed_m_s",
                self.speed_m_s,
                format!("with the harmonics gives a peak speed of {hi} m/s, above 10 m/s"),
            ));
        }
        Ok(())
    }
}

/// The family random trajectories are drawn from, with limits that every member satisfies
/// by construction: speed in `[speed_min_m_s, speed_max_m_s]`, acceleration norm at most
/// `accel_max_m_s2`, curvature at most `curvature_max_1_m`.
///
/// [`RandomSmoothSpec::sample`] draws, in this order: the base speed
/// `V ~ U[speed_min, speed_max)`, the direction `θ ~ U[-π, π)`, the intensities
/// `λx, λy ~ U[intensity_min, 1)` (along-track, then lateral); then for each of the
/// `num_harmonics` along-track harmonics and then each lateral one: a log-uniform period
/// `P_k = exp(U[ln period_min, ln period_max))` (`ω_k = 2π/P_k`), a phase `φ_k ~ U[0, 2π)` and
/// a weight `β_k ~ U[0, 1)`. That is `4 + 6 num_harmonics` draws of one `u64` each, whatever
/// the values.
///
/// Each harmonic gets velocity amplitude `s β_k` (`a_k = s β_k / ω_k`), with one scale `sx`
/// along-track and one `sy` lateral. With `Bx = Σ β`, `Cx = Σ β ω` along-track (`By`, `Cy`
/// lateral), the member has `S1x = sx Bx`, `S2x = sx Cx`, `S1y = sy By`, `S2y = sy Cy`, and
/// the limits are kept by construction (`κ = |v × a|/|v|³ <= |a|/|v|²`), the lateral scale
/// first (it turns the path), then the along-track one with what is left:
/// - `sy = λy min(√(speed_max² - V²) / By, min(accel_max, κ_max V²) / Cy)`, so that with
///   `sx = 0` the speed `√(V² + S1y²)`, `|a| <= S2y` and `κ <= S2y/V²` are within limits;
/// - `sx = λx min(sx_lo, sx_hi, sx_a, sx_κ)`: `sx_lo = (V - speed_min)/Bx` (speed
///   `>= V - S1x`); `sx_hi = (√(speed_max² - S1y²) - V)/Bx` (speed `<= √((V + S1x)² + S1y²)`);
///   `sx_a = √(accel_max² - S2y²)/Cx` (`|a| <= √(S2x² + S2y²)`); `sx_κ`, the smaller root of
///   `κ_max (V - sx Bx)² = sx Cx + S2y`, i.e. `sx_κ = 2 (κ_max V² - S2y) / (2 κ_max V Bx + Cx
///   + √(Cx² + 4 κ_max V Bx Cx + 4 κ_max Bx² S2y))` (`κ <= (S2x + S2y)/(V - S1x)²`).
///
/// Both scales are shrunk by 1e-9 so that the limits survive rounding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSmoothSpec {
    /// Guaranteed minimum speed [m/s].
    pub speed_min_m_s: f64,
    /// Guaranteed maximum speed [m/s].
    pub speed_max_m_s: f64,
    /// Guaranteed bound on the acceleration norm [m/s²].
    pub accel_max_m_s2: f64,
    /// Guaranteed bound on the path curvature [1/m].
    pub curvature_max_1_m: f64,
    /// Harmonics per axis, 0 to 4 (0 gives straight lines).
    pub num_harmonics: u32,
    /// Shortest harmonic period \[s\].
    pub period_min_s: f64,
    /// Longest harmonic period \[s\].
    pub period_max_s: f64,
    /// Lower end of the intensity `λ ∈ [intensity_min, 1)`, the fraction of the largest
    /// admissible amplitude scale that a member uses (dimensionless, in [0, 1]).
    pub intensity_min: f64,
}

impl RandomSmoothSpec {
    /// A training distribution for a REMUS-class AUV: speed in [0.4, 1.2] m/s, acceleration
    /// at most 0.15 m/s², curvature at most 0.5 1/m (turning radius at least 2 m), three
    /// harmonics per axis with periods of 15-90 s, intensities in [0.5, 1). Over 300 s, a
    /// typical member (median of 300) peaks at |a| ≈ 0.09 m/s² and κ ≈ 0.19 1/m and sweeps
    /// its heading over ≈ 60° (90th percentile: 0.13 m/s², 0.40 1/m, 95°).
    pub const DEFAULT: RandomSmoothSpec = RandomSmoothSpec {
        speed_min_m_s: 0.4,
        speed_max_m_s: 1.2,
        accel_max_m_s2: 0.15,
        curvature_max_1_m: 0.5,
        num_harmonics: 3,
        period_min_s: 15.0,
        period_max_s: 90.0,
        intensity_min: 0.5,
    };

    /// Draws one trajectory (see the type's docs for the draw order), translated so that
    /// `p(0) = (0, 0)`. Assumes a validated spec; it never panics, but an invalid one gives
    /// meaningless (possibly NaN) members.
    pub fn sample(&self, rng: &mut EnvRng) -> RandomSmooth {
        self.draw(rng, [self.period_min_s.ln(), self.period_max_s.ln()], f64::exp).with_start(0.0, 0.0)
    }

    /// `ln` of the shortest and the longest period, with [`crate::fastmath::ln`] (what
    /// [`RandomSmoothSpec::sample_portable`] takes; computed once per batch).
    pub fn ln_periods_portable(&self) -> [f64; 2] {
        [crate::fastmath::ln(self.period_min_s), crate::fastmath::ln(self.period_max_s)]
    }

    /// [`RandomSmoothSpec::sample`] with the portable numerics of task version 2: the same
    /// draws from the stream, every transcendental from [`crate::fastmath`] (`exp` of the log
    /// periods here, `ln_periods` from [`RandomSmoothSpec::ln_periods_portable`], and the
    /// sines and cosines of [`RandomSmooth::portable_start`]), so the member is the same bits
    /// on every platform. Returns the member and its reference at `t = 0`, which equals
    /// `member.eval_portable(0.0)` bit for bit.
    pub fn sample_portable(&self, rng: &mut EnvRng, ln_periods: [f64; 2]) -> (RandomSmooth, RefPoint) {
        self.draw(rng, ln_periods, crate::fastmath::exp).portable_start()
    }

    /// The draws and amplitude scales of a member, before it is translated to start at the
    /// origin; `exp` and the log periods are the caller's.
    #[inline]
    fn draw(&self, rng: &mut EnvRng, ln_periods: [f64; 2], exp: impl Fn(f64) -> f64) -> RandomSmooth {
        let (v_lo, v_hi) = (self.speed_min_m_s, self.speed_max_m_s);
        let v = rng.uniform(v_lo, v_hi);
        let theta = rng.uniform(-PI, PI);
        let lambda_x = rng.uniform(self.intensity_min, 1.0);
        let lambda_y = rng.uniform(self.intensity_min, 1.0);
        let n = (self.num_harmonics as usize).min(MAX_HARMONICS);
        let [ln_lo, ln_hi] = ln_periods;
        let mut draw = |omega: &mut [f64; MAX_HARMONICS], phase: &mut [f64; MAX_HARMONICS]| {
            let mut weight = [0.0; MAX_HARMONICS];
            for ((w, p), b) in omega.iter_mut().zip(phase.iter_mut()).zip(weight.iter_mut()).take(n) {
                *w = TAU / exp(rng.uniform(ln_lo, ln_hi));
                *p = rng.uniform(0.0, TAU);
                *b = rng.unit();
            }
            weight
        };
        let mut r = RandomSmooth {
            x0_m: 0.0,
            y0_m: 0.0,
            direction_rad: theta,
            speed_m_s: v,
            num_harmonics: n as u32,
            along_amp_m: [0.0; MAX_HARMONICS],
            along_omega_rad_s: [0.0; MAX_HARMONICS],
            along_phase_rad: [0.0; MAX_HARMONICS],
            lateral_amp_m: [0.0; MAX_HARMONICS],
            lateral_omega_rad_s: [0.0; MAX_HARMONICS],
            lateral_phase_rad: [0.0; MAX_HARMONICS],
        };
        let beta_x = draw(&mut r.along_omega_rad_s, &mut r.along_phase_rad);
        let beta_y = draw(&mut r.lateral_omega_rad_s, &mut r.lateral_phase_rad);
        // B and C of the type's docs
        let sum = |b: &[f64; MAX_HARMONICS], w: &[f64; MAX_HARMONICS]| -> (f64, f64) {
            b.iter().zip(w).take(n).fold((0.0, 0.0), |(s1, s2), (&bk, &wk)| (s1 + bk, s2 + bk * wk))
        };
        let (bx, cx) = sum(&beta_x, &r.along_omega_rad_s);
        let (by, cy) = sum(&beta_y, &r.lateral_omega_rad_s);
        let (a_max, kappa) = (self.accel_max_m_s2, self.curvature_max_1_m);
        let ratio = |num: f64, den: f64| if den > 0.0 { num.max(0.0) / den } else { f64::INFINITY };
        let scale = |lambda: f64, s_max: f64| if s_max.is_finite() { SAFETY * lambda * s_max } else { 0.0 };
        let sy =
            scale(lambda_y, ratio((v_hi * v_hi - v * v).max(0.0).sqrt(), by).min(ratio(a_max.min(kappa * v * v), cy)));
        let (s1y, s2y) = (sy * by, sy * cy);
        let sx_lo = ratio(v - v_lo, bx);
        let sx_hi = ratio((v_hi * v_hi - s1y * s1y).max(0.0).sqrt() - v, bx);
        let sx_a = ratio((a_max * a_max - s2y * s2y).max(0.0).sqrt(), cx);
        let disc = cx * cx + 4.0 * kappa * v * bx * cx + 4.0 * kappa * bx * bx * s2y;
        let sx_k = ratio(2.0 * (kappa * v * v - s2y), 2.0 * kappa * v * bx + cx + disc.max(0.0).sqrt());
        let sx = scale(lambda_x, sx_lo.min(sx_hi).min(sx_a).min(sx_k));
        for ((a, &bk), &wk) in r.along_amp_m.iter_mut().zip(&beta_x).zip(&r.along_omega_rad_s).take(n) {
            *a = sx * bk / wk;
        }
        for ((a, &bk), &wk) in r.lateral_amp_m.iter_mut().zip(&beta_y).zip(&r.lateral_omega_rad_s).take(n) {
            *a = sy * bk / wk;
        }
        r
    }

    /// Bounds valid for every member: `|x_d'|, |y_d'| <= speed_max`,
    /// `|x_d''|, |y_d''| <= A = min(accel_max, curvature_max speed_max²)` (the sampled
    /// scales keep `√(S2x² + S2y²) <= κ_max V²`), `|x_d'''|, |y_d'''| <= A 2π/period_min`
    /// (since `Σ |a| ω³ <= ω_max Σ |a| ω²`).
    pub fn bounds(&self) -> DerivBounds {
        let v = self.speed_max_m_s.abs();
        let acc = self.accel_max_m_s2.abs().min(self.curvature_max_1_m.abs() * v * v);
        DerivBounds { vel: v, acc, jerk: acc * TAU / self.period_min_s.abs() }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, `speed_min_m_s` outside
    /// (0, 10] m/s, `speed_max_m_s` outside [`speed_min_m_s`, 10], a negative acceleration or
    /// curvature limit, more than 4 harmonics, `period_min_s` outside [0.1, 1e5] s,
    /// `period_max_s` outside [`period_min_s`, 1e5], or `intensity_min` outside [0, 1].
    pub fn validate(&self) -> Result<()> {
        check_range_open_lo("trajectory.speed_min_m_s", self.speed_min_m_s, 0.0, 10.0)?;
        check_range("trajectory.speed_max_m_s", self.speed_max_m_s, self.speed_min_m_s, 10.0)?;
        check_range("trajectory.accel_max_m_s2", self.accel_max_m_s2, 0.0, 100.0)?;
        check_range("trajectory.curvature_max_1_m", self.curvature_max_1_m, 0.0, 1e3)?;
        check_range("trajectory.num_harmonics", f64::from(self.num_harmonics), 0.0, MAX_HARMONICS as f64)?;
        check_range("trajectory.period_min_s", self.period_min_s, 0.1, 1e5)?;
        check_range("trajectory.period_max_s", self.period_max_s, self.period_min_s, 1e5)?;
        check_range("trajectory.intensity_min", self.intensity_min, 0.0, 1.0)
    }
}

impl Default for RandomSmoothSpec {
    fn default() -> Self {
        RandomSmoothSpec::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory, TrajectorySpec};
    use super::*;
    use crate::error::invalid_field;

    fn specs() -> Vec<RandomSmoothSpec> {
        let d = RandomSmoothSpec::DEFAULT;
        vec![
            d,
            RandomSmoothSpec { num_harmonics: 4, period_min_s: 5.0, period_max_s: 60.0, intensity_min: 1.0, ..d },
            RandomSmoothSpec {
                speed_min_m_s: 0.2,
                speed_max_m_s: 2.0,
                accel_max_m_s2: 1.0,
                curvature_max_1_m: 2.0,
                ..d
            },
            RandomSmoothSpec { num_harmonics: 1, accel_max_m_s2: 0.5, curvature_max_1_m: 0.05, ..d },
        ]
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let times: Vec<f64> = (0..300).map(|i| -20.0 + 1.37 * i as f64).collect();
        for (i, spec) in specs().iter().enumerate() {
            let mut rng = EnvRng::new(100 + i as u64);
            for _ in 0..10 {
                let t = Trajectory::RandomSmooth(spec.sample(&mut rng));
                let err = max_fd_error(&t, &times, 1e-3);
                assert!(err < 1e-7, "{t:?}: fd error {err}");
            }
        }
    }

    #[test]
    fn same_seed_same_trajectory_different_seeds_differ() {
        let spec = RandomSmoothSpec::DEFAULT;
        let (a, b) = (spec.sample(&mut EnvRng::new(5)), spec.sample(&mut EnvRng::new(5)));
        assert_eq!(a, b);
        let c = spec.sample(&mut EnvRng::new(6));
        assert_ne!(a, c);
        assert!((a.eval(30.0).p[0] - c.eval(30.0).p[0]).abs() > 1e-6);
        // through the TrajectorySpec too
        let ts = TrajectorySpec::Random { family: spec };
        assert_eq!(ts.sample(&mut EnvRng::new(5)), Trajectory::RandomSmooth(a));
    }

    #[test]
    fn draw_count_is_fixed() {
        for spec in specs() {
            for seed in 0..20 {
                let mut a = EnvRng::new(seed);
                let _ = spec.sample(&mut a);
                let mut b = EnvRng::new(seed);
                for _ in 0..4 + 6 * spec.num_harmonics {
                    let _ = b.next_u64();
                }
                assert_eq!(a.next_u64(), b.next_u64());
            }
        }
    }

    #[test]
    fn guaranteed_limits_and_bounds_hold_over_a_dense_grid() {
        let tol = 1e-9;
        for (i, spec) in specs().iter().enumerate() {
            let fam = spec.bounds();
            let mut rng = EnvRng::new(7 + i as u64);
            let n_traj = if i == 0 { 200 } else { 50 };
            let (mut v_lo, mut v_hi, mut a_max, mut k_max) = (f64::INFINITY, 0.0_f64, 0.0_f64, 0.0_f64);
            for _ in 0..n_traj {
                let r = spec.sample(&mut rng);
                assert!(r.validate().is_ok(), "{r:?}");
                let (lo, hi) = r.speed_range_m_s();
                assert!(lo >= spec.speed_min_m_s * (1.0 - tol) && hi <= spec.speed_max_m_s * (1.0 + tol));
                assert!(r.accel_bound_m_s2() <= spec.accel_max_m_s2 * (1.0 + tol));
                assert!(r.curvature_bound_1_m() <= spec.curvature_max_1_m * (1.0 + tol));
                let b = r.bounds();
                assert!(
                    b.vel <= fam.vel * (1.0 + tol)
                        && b.acc <= fam.acc * (1.0 + tol)
                        && b.jerk <= fam.jerk * (1.0 + tol)
                );
                let p0 = r.eval(0.0).p;
                assert!(p0[0].abs() < 1e-9 && p0[1].abs() < 1e-9, "p(0) = {p0:?}");
                for k in 0..3000 {
                    let q = r.eval(0.2 * k as f64);
                    let sp = q.v[0].hypot(q.v[1]);
                    let acc = q.a[0].hypot(q.a[1]);
                    let kappa = (q.v[0] * q.a[1] - q.v[1] * q.a[0]).abs() / (sp * sp * sp);
                    assert!(sp >= lo - tol && sp <= hi + tol, "speed {sp} outside [{lo}, {hi}]");
                    assert!(acc <= r.accel_bound_m_s2() + tol);
                    assert!(kappa <= r.curvature_bound_1_m() * (1.0 + tol));
                    for c in 0..2 {
                        assert!(q.v[c].abs() <= b.vel * (1.0 + tol) && q.a[c].abs() <= b.acc * (1.0 + tol));
                        assert!(q.j[c].abs() <= b.jerk * (1.0 + tol));
                    }
                    v_lo = v_lo.min(sp);
                    v_hi = v_hi.max(sp);
                    a_max = a_max.max(acc);
                    k_max = k_max.max(kappa);
                }
            }
            assert!(v_lo >= spec.speed_min_m_s * (1.0 - tol) && v_hi <= spec.speed_max_m_s * (1.0 + tol));
            assert!(a_max <= spec.accel_max_m_s2 * (1.0 + tol) && k_max <= spec.curvature_max_1_m * (1.0 + tol));
            if i == 0 {
                // the default family is not trivially tame: it uses a good part of its limits
                assert!(a_max >= 0.5 * spec.accel_max_m_s2, "a_max {a_max}");
                assert!(k_max >= 0.2 * spec.curvature_max_1_m, "k_max {k_max}");
                assert!(v_hi - v_lo >= 0.8 * (spec.speed_max_m_s - spec.speed_min_m_s), "{v_lo}..{v_hi}");
            }
        }
    }

    #[test]
    fn combine_lanes_is_combine_in_every_lane() {
        // the lanes of one call are the scalar definition's bits, whatever the other lanes hold
        let mut rng = EnvRng::new(41);
        let mut x = || rng.uniform(-3.0, 3.0);
        for _ in 0..200 {
            let cols: [[f64; 8]; 6] = std::array::from_fn(|_| std::array::from_fn(|_| x()));
            let hx: [[f64; 8]; 4] = std::array::from_fn(|_| std::array::from_fn(|_| x()));
            let hy: [[f64; 8]; 4] = std::array::from_fn(|_| std::array::from_fn(|_| x()));
            let [x0, y0, v, sn, cs, t] = &cols;
            let mut out = [[0.0; 8]; 8];
            combine_lanes(x0, y0, v, sn, cs, t, &hx, &hy, &mut out);
            for k in 0..8 {
                let q = combine(x0[k], y0[k], v[k], sn[k], cs[k], t[k], hx.map(|h| h[k]), hy.map(|h| h[k]));
                let want = [q.p[0], q.p[1], q.v[0], q.v[1], q.a[0], q.a[1], q.j[0], q.j[1]];
                for (c, w) in want.iter().enumerate() {
                    assert_eq!(out[c][k].to_bits(), w.to_bits(), "lane {k} column {c}");
                }
            }
            // and the columns are the formula of the type's docs
            let k = 5;
            let s0 = v[k] * t[k] + hx[0][k];
            assert_eq!(out[0][k], x0[k] + s0 * cs[k] - hy[0][k] * sn[k]);
            assert_eq!(out[7][k], hx[3][k] * sn[k] + hy[3][k] * cs[k]);
        }
    }

    #[test]
    fn zero_harmonics_or_limits_give_straight_lines() {
        let d = RandomSmoothSpec::DEFAULT;
        for spec in [
            RandomSmoothSpec { num_harmonics: 0, ..d },
            RandomSmoothSpec { accel_max_m_s2: 0.0, ..d },
            RandomSmoothSpec { curvature_max_1_m: 0.0, ..d },
        ] {
            assert!(spec.validate().is_ok());
            let r = spec.sample(&mut EnvRng::new(3));
            assert!(r.validate().is_ok());
            let q = r.eval(17.0);
            assert!(q.a[0].abs() < 1e-15 && q.a[1].abs() < 1e-15, "{spec:?}: {q:?}");
        }
    }

    #[test]
    fn with_start_moves_p0() {
        let r = RandomSmoothSpec::DEFAULT.sample(&mut EnvRng::new(9)).with_start(3.0, -4.0);
        let p = r.eval(0.0).p;
        assert!((p[0] - 3.0).abs() < 1e-12 && (p[1] + 4.0).abs() < 1e-12);
    }

    #[test]
    fn validate_names_the_field() {
        let d = RandomSmoothSpec::DEFAULT;
        assert!(d.validate().is_ok());
        for s in specs() {
            assert!(s.validate().is_ok(), "{s:?}");
        }
        let f = |s: RandomSmoothSpec| invalid_field(s.validate());
        assert_eq!(f(RandomSmoothSpec { speed_min_m_s: 1.3, ..d }), "trajectory.speed_max_m_s");
        assert_eq!(f(RandomSmoothSpec { speed_min_m_s: 0.0, ..d }), "trajectory.speed_min_m_s");
        assert_eq!(f(RandomSmoothSpec { speed_max_m_s: f64::NAN, ..d }), "trajectory.speed_max_m_s");
        assert_eq!(f(RandomSmoothSpec { accel_max_m_s2: -0.1, ..d }), "trajectory.accel_max_m_s2");
        assert_eq!(f(RandomSmoothSpec { curvature_max_1_m: f64::NAN, ..d }), "trajectory.curvature_max_1_m");
        assert_eq!(f(RandomSmoothSpec { num_harmonics: 5, ..d }), "trajectory.num_harmonics");
        assert_eq!(f(RandomSmoothSpec { period_min_s: 0.0, ..d }), "trajectory.period_min_s");
        assert_eq!(f(RandomSmoothSpec { period_max_s: 10.0, ..d }), "trajectory.period_max_s");
        assert_eq!(f(RandomSmoothSpec { intensity_min: 1.5, ..d }), "trajectory.intensity_min");

        let r = d.sample(&mut EnvRng::new(1));
        assert!(r.validate().is_ok());
        let g = |r: RandomSmooth| invalid_field(r.validate());
        assert_eq!(g(RandomSmooth { speed_m_s: -1.0, ..r }), "trajectory.speed_m_s");
        assert_eq!(g(RandomSmooth { num_harmonics: 9, ..r }), "trajectory.num_harmonics");
        let mut bad = r;
        bad.lateral_omega_rad_s[1] = f64::NAN;
        assert_eq!(g(bad), "trajectory.lateral_omega_rad_s[1]");
        // harmonics that could stop the vehicle
        let mut slow = r;
        slow.along_amp_m = [100.0; 4];
        slow.along_omega_rad_s = [1.0; 4];
        assert_eq!(g(slow), "trajectory.speed_m_s");
    }

    #[test]
    fn serde_round_trip() {
        let r = RandomSmoothSpec::DEFAULT.sample(&mut EnvRng::new(2));
        let t = Trajectory::RandomSmooth(r);
        let s = serde_json::to_string(&t).unwrap();
        let back: Trajectory = serde_json::from_str(&s).unwrap();
        assert_eq!(back, t);
        let ts = TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT };
        let s = serde_json::to_string(&ts).unwrap();
        assert_eq!(serde_json::from_str::<TrajectorySpec>(&s).unwrap(), ts);
        assert!(serde_json::from_str::<TrajectorySpec>(&s.replace("intensity_min", "intensity")).is_err());
    }
}
