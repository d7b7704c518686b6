//! Lawnmower survey pattern: parallel legs joined by smooth U-turns, swept back and forth
//! forever.

use serde::{Deserialize, Serialize};

use super::{DerivBounds, RefPoint};
use crate::error::{check_range, check_range_open_lo, Result};

/// `max |f''(u)|` on `[0, 1]` for the along-leg blend `f(u) = u - 2 H(u)` (at `u = 1/2`).
const F2_MAX: f64 = 3.75;
/// `max |f'''(u)|` on `[0, 1]`: `20/√3` (at `u = 1/2 ± 1/(2√3)`).
const F3_MAX: f64 = 11.547_005_383_792_516;
/// `max |g'(u)|` on `[0, 1]` for the septic smoothstep `g`: `35/16` (at `u = 1/2`).
const G1_MAX: f64 = 2.1875;
/// `max |g''(u)|` on `[0, 1]`: `16.8/√5` (at `u = 1/2 ± 1/(2√5)`).
const G2_MAX: f64 = 7.513_188_404_399_293;
/// `max |g'''(u)|` on `[0, 1]` (at `u = 1/2`).
const G3_MAX: f64 = 52.5;

/// Lawnmower survey: straight legs of length `L` along the direction `e = (cos θ, sin θ)`,
/// stacked `d` apart along the cross direction `c` (`c = (-sin θ, cos θ)` when
/// `first_turn_left`, `-c` otherwise), joined by U-turns of duration `T`.
///
/// In the leg frame, position is `p = p0 + s e + n c`. Each segment `k` is one leg
/// (duration `L/V`, constant speed `V`) then one turn; with `σ = ±1` the leg's heading along
/// `e` (`+1` for even `k`), `u = (τ - L/V)/T ∈ [0, 1]` the turn's normalised time and `s_end`
/// the leg's end:
///
/// `turn: s = s_end + σ V T (u - 2 H(u)),  n = d (n_k + Δ_k g(u))`
///
/// where `h(u) = 10u³ - 15u⁴ + 6u⁵` (quintic smoothstep), `H(u) = ∫₀ᵘ h = 2.5u⁴ - 3u⁵ + u⁶`,
/// `g(u) = 35u⁴ - 84u⁵ + 70u⁶ - 20u⁷` (septic smoothstep). The along-leg velocity blends
/// `+V → -V` as `σ V (1 - 2h(u))` while the cross motion is a smooth step of `d`. Both have
/// zero second and third derivatives at `u = 0` and `u = 1`, so `p` is C³ in time: velocity,
/// acceleration and jerk are continuous everywhere (the fourth derivative jumps at the
/// junctions).
///
/// After the last leg the pattern is swept back (it never stops): the legs lie at cross
/// offsets `n_k d` with `n_k = 0, 1, …, N-1, N-2, …, 1, 0, 1, …` (a triangle wave), so the
/// motion is periodic with period `2 (N-1) (L/V + T)` ([`Lawnmower::period_s`]) and the return
/// sweep retraces the legs in the opposite direction. For `t < 0` the vehicle is on the
/// straight extension of the first leg, `p = p0 + V t e` (still C³ at `t = 0`).
///
/// Speed in a turn: `V √((1 - 2h)² + (ρ g')²)` with `ρ = d/(V T)`, never zero since
/// `1 - 2h` vanishes only at `u = 1/2`, where `g' = 35/16`. With the natural turn duration
/// `T = (35/16) d/V` ([`Lawnmower::natural_turn_duration_s`], speed `V` at mid-turn) the speed
/// stays in `[0.894 V, V]`, the peak curvature is `2.44/d` and the turn bulges `(11/32) V T =
/// 0.75 d` beyond the leg ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lawnmower {
    /// Start point x of the first leg \[m\] (`p(0)`).
    pub x0_m: f64,
    /// Start point y of the first leg \[m\].
    pub y0_m: f64,
    /// Direction θ of the first leg from the x axis \[rad\].
    pub direction_rad: f64,
    /// Leg length L \[m\].
    pub leg_length_m: f64,
    /// Spacing d between adjacent legs \[m\].
    pub spacing_m: f64,
    /// Speed V along the legs [m/s] (the turns stay within `[0.894 V, V]` at the natural turn
    /// duration).
    pub speed_m_s: f64,
    /// Number N of distinct legs (at least 2) before the pattern is swept back.
    pub num_legs: u32,
    /// Duration T of each U-turn \[s\]; [`Lawnmower::natural_turn_duration_s`] is a good choice.
    pub turn_duration_s: f64,
    /// `true`: the second leg lies to the left of the first (the first turn is
    /// counter-clockwise); `false`: to the right.
    pub first_turn_left: bool,
}

impl Lawnmower {
    /// An example survey: four 50 m legs 10 m apart along x at 1 m/s, natural turns
    /// (21.875 s each), stacked to the left (towards +y).
    pub const EXAMPLE: Lawnmower = Lawnmower {
        x0_m: 0.0,
        y0_m: 0.0,
        direction_rad: 0.0,
        leg_length_m: 50.0,
        spacing_m: 10.0,
        speed_m_s: 1.0,
        num_legs: 4,
        turn_duration_s: 21.875,
        first_turn_left: true,
    };

    /// The natural turn duration `T = (35/16) d/V` \[s\] for spacing `d` \[m\] and speed `V`
    /// [m/s]: the speed at mid-turn equals `V`, and stays in `[0.894 V, V]` over the turn.
    pub fn natural_turn_duration_s(spacing_m: f64, speed_m_s: f64) -> f64 {
        G1_MAX * spacing_m / speed_m_s
    }

    /// Period of the motion, `2 (N-1) (L/V + T)` \[s\] (sweep out and back).
    pub fn period_s(&self) -> f64 {
        2.0 * f64::from(self.num_legs.max(2) - 1) * (self.leg_length_m / self.speed_m_s + self.turn_duration_s)
    }

    /// The reference point at `t` \[s\]; `t < 0` lies on the straight extension of the first
    /// leg.
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        self.eval_dir(t, self.direction_rad.sin_cos())
    }

    /// [`Lawnmower::eval`] with the direction's sine and cosine from
    /// [`crate::fastmath::sin_cos`] instead of the platform's `std` (task version 2,
    /// [`crate::task::Numerics::Portable`]).
    #[inline]
    pub fn eval_portable(&self, t: f64) -> RefPoint {
        self.eval_dir(t, crate::fastmath::sin_cos(self.direction_rad))
    }

    /// The reference point at `t` with `(sin θ, cos θ)` of the direction given.
    #[inline(always)]
    fn eval_dir(&self, t: f64, (sn, cs): (f64, f64)) -> RefPoint {
        let side = if self.first_turn_left { 1.0 } else { -1.0 };
        let (ex, ey, cx, cy) = (cs, sn, -side * sn, side * cs);
        let ([s0, s1, s2, s3], [n0, n1, n2, n3]) = self.leg_frame(t);
        RefPoint {
            p: [self.x0_m + s0 * ex + n0 * cx, self.y0_m + s0 * ey + n0 * cy],
            v: [s1 * ex + n1 * cx, s1 * ey + n1 * cy],
            a: [s2 * ex + n2 * cx, s2 * ey + n2 * cy],
            j: [s3 * ex + n3 * cx, s3 * ey + n3 * cy],
        }
    }

    /// `(s, n)` in the leg frame, each as (value, first, second, third derivative). Always
    /// inlined: with two callers (the legacy and the portable evaluation) LLVM would otherwise
    /// call it out of line from the step's loop.
    #[inline(always)]
    fn leg_frame(&self, t: f64) -> ([f64; 4], [f64; 4]) {
        let (v, l, d, tt) = (self.speed_m_s, self.leg_length_m, self.spacing_m, self.turn_duration_s);
        if t < 0.0 {
            return ([v * t, v, 0.0, 0.0], [0.0; 4]);
        }
        let t_leg = l / v;
        let seg = t_leg + tt;
        let legs = u64::from(self.num_legs.max(2));
        let per_period = 2 * (legs - 1);
        let tr = t.rem_euclid(seg * per_period as f64);
        let k = ((tr / seg).floor() as u64).min(per_period - 1);
        let tau = tr - k as f64 * seg;
        let (sigma, s_start) = if k.is_multiple_of(2) { (1.0, 0.0) } else { (-1.0, l) };
        let (offset, dir) = if k < legs - 1 { (k as f64, 1.0) } else { ((per_period - k) as f64, -1.0) };
        if tau < t_leg {
            return ([s_start + sigma * v * tau, sigma * v, 0.0, 0.0], [d * offset, 0.0, 0.0, 0.0]);
        }
        let u = (tau - t_leg) / tt;
        let q = u * (1.0 - u);
        let w = 1.0 - 2.0 * u;
        // along: f = u - 2H, f' = 1 - 2h, f'' = -2h' = -60 q², f''' = -2h'' = -120 q (1 - 2u)
        let h = u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
        let big_h = u * u * u * u * (2.5 + u * (-3.0 + u));
        let f = [u - 2.0 * big_h, 1.0 - 2.0 * h, -60.0 * q * q, -120.0 * q * w];
        // cross: g' = 140 q³, g'' = 420 q² (1 - 2u), g''' = 840 q (1 - 5q)
        let g0 = u * u * u * u * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
        let g = [g0, 140.0 * q * q * q, 420.0 * q * q * w, 840.0 * q * (1.0 - 5.0 * q)];
        let [f0, f1, f2, f3] = f;
        let [g0, g1, g2, g3] = g;
        (
            [s_start + sigma * (l + v * tt * f0), sigma * v * f1, sigma * v * f2 / tt, sigma * v * f3 / (tt * tt)],
            [d * (offset + dir * g0), d * dir * g1 / tt, d * dir * g2 / (tt * tt), d * dir * g3 / (tt * tt * tt)],
        )
    }

    /// Derivative bounds. Along the legs `|s'| <= A1 = V`, `|s''| <= A2 = 3.75 V/T`,
    /// `|s'''| <= A3 = (20/√3) V/T²`; across them `|n'| <= B1 = (35/16) d/T`,
    /// `|n''| <= B2 = (16.8/√5) d/T²`, `|n'''| <= B3 = 52.5 d/T³` (exact maxima of the blend
    /// polynomials). Each inertial component is bounded by the smaller of the triangle
    /// inequality through the rotation, `|e_i| A + |c_i| B` (exact for legs along an axis),
    /// and the exact maximum of the norm `|(s^(k), n^(k))|` over a turn, in closed form (with
    /// `x = 1 - 2u`): speed `<= max(A1, B1)`, since `|v|² = A1² P(x)² + B1² (1 - x²)⁶` with
    /// `P(x)² + (1 - x²)⁶ <= 1`; `|a|² = (1 - x²)⁴ (A2² + (26.25 d/T²)² x²)`;
    /// `|j|² = (1 - x²)² ((30 V/T²)² x² + (52.5 d/T³)² (5x² - 1)²)`, maximised over `z = x²`
    /// at the roots of its derivative.
    pub fn bounds(&self) -> DerivBounds {
        let (v, d, tt) = (self.speed_m_s.abs(), self.spacing_m.abs(), self.turn_duration_s.abs());
        let (sn, cs) = libm::sincos(self.direction_rad);
        let tri = |a: f64, b: f64| (cs.abs() * a + sn.abs() * b).max(sn.abs() * a + cs.abs() * b);
        let (a1, b1) = (v, G1_MAX * d / tt);
        let (a2, b2) = (F2_MAX * v / tt, G2_MAX * d / (tt * tt));
        let (a3, b3) = (F3_MAX * v / (tt * tt), G3_MAX * d / (tt * tt * tt));
        DerivBounds {
            vel: tri(a1, b1).min(a1.max(b1)),
            acc: tri(a2, b2).min(max_acc_norm(a2, 26.25 * d / (tt * tt))),
            jerk: tri(a3, b3).min(max_jerk_norm(30.0 * v / (tt * tt), b3)),
        }
    }

    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] on non-finite values, a non-positive leg
    /// length, spacing or speed, a speed above 10 m/s, fewer than 2 legs, or a turn so short
    /// that the peak cross speed `(35/16) d/T` exceeds 10 m/s.
    pub fn validate(&self) -> Result<()> {
        check_range("trajectory.x0_m", self.x0_m, -1e6, 1e6)?;
        check_range("trajectory.y0_m", self.y0_m, -1e6, 1e6)?;
        check_range("trajectory.direction_rad", self.direction_rad, -100.0, 100.0)?;
        check_range_open_lo("trajectory.leg_length_m", self.leg_length_m, 0.0, 1e5)?;
        check_range_open_lo("trajectory.spacing_m", self.spacing_m, 0.0, 1e4)?;
        check_range_open_lo("trajectory.speed_m_s", self.speed_m_s, 0.0, 10.0)?;
        check_range("trajectory.num_legs", f64::from(self.num_legs), 2.0, 1e6)?;
        check_range("trajectory.turn_duration_s", self.turn_duration_s, G1_MAX * self.spacing_m / 10.0, 1e5)
    }
}

/// `max over x in [0, 1] of √((1 - x²)⁴ (α² + β² x²))`: with `z = x²`, the derivative of
/// `(1 - z)⁴ (α² + β² z)` vanishes at `z* = (β² - 4α²)/(5β²)`, where the value is
/// `256 (α² + β²)⁵ / (3125 β⁸)`; when `β² <= 4α²` the maximum is `α²` at `z = 0`.
fn max_acc_norm(alpha: f64, beta: f64) -> f64 {
    let (a2, b2) = (alpha * alpha, beta * beta);
    if b2 > 4.0 * a2 {
        let s = a2 + b2;
        (256.0 * s.powi(5) / (3125.0 * b2.powi(4))).sqrt()
    } else {
        alpha
    }
}

/// `max over x in [0, 1] of √((1 - x²)² (α² x² + β² (5x² - 1)²))`: with `z = x²`, the
/// function `ψ(z) = (1 - z)² (α² z + β² (5z - 1)²)` has `ψ'(z) = (1 - z) Q(z)`,
/// `Q(z) = -100 β² z² + (80 β² - 3 α²) z + (α² - 12 β²)`; the maximum is at `z = 0` or a root
/// of `Q` in `[0, 1]` (`ψ(1) = 0`).
fn max_jerk_norm(alpha: f64, beta: f64) -> f64 {
    let (a2, b2) = (alpha * alpha, beta * beta);
    let psi = |z: f64| {
        let w = 5.0 * z - 1.0;
        (1.0 - z) * (1.0 - z) * (a2 * z + b2 * w * w)
    };
    let (q2, q1, q0) = (-100.0 * b2, 80.0 * b2 - 3.0 * a2, a2 - 12.0 * b2);
    let disc = q1 * q1 - 4.0 * q2 * q0;
    let roots = if q2 != 0.0 && disc >= 0.0 {
        let r = disc.sqrt();
        [(-q1 + r) / (2.0 * q2), (-q1 - r) / (2.0 * q2)]
    } else if q1 != 0.0 {
        [-q0 / q1, -q0 / q1]
    } else {
        [0.0, 0.0]
    };
    let mut best = psi(0.0);
    for z in roots {
        if (0.0..=1.0).contains(&z) {
            best = best.max(psi(z));
        }
    }
    best.sqrt()
}

#[cfg(test)]
mod tests {
    use super::super::{max_fd_error, Trajectory};
    use super::*;

    fn cases() -> Vec<Lawnmower> {
        let natural = Lawnmower::natural_turn_duration_s;
        vec![
            Lawnmower::EXAMPLE,
            Lawnmower {
                x0_m: 3.0,
                y0_m: -7.0,
                direction_rad: 0.7,
                leg_length_m: 30.0,
                spacing_m: 6.0,
                speed_m_s: 0.8,
                num_legs: 2,
                turn_duration_s: natural(6.0, 0.8),
                first_turn_left: false,
            },
            Lawnmower {
                x0_m: -1.0,
                y0_m: 2.0,
                direction_rad: -2.3,
                leg_length_m: 12.0,
                spacing_m: 4.0,
                speed_m_s: 1.5,
                num_legs: 5,
                turn_duration_s: 9.0,
                first_turn_left: true,
            },
        ]
    }

    /// Times of every leg/turn junction over `periods` periods.
    fn junctions(l: &Lawnmower, periods: usize) -> Vec<f64> {
        let t_leg = l.leg_length_m / l.speed_m_s;
        let seg = t_leg + l.turn_duration_s;
        let n = periods * 2 * (l.num_legs as usize - 1);
        (0..n).flat_map(|k| [k as f64 * seg + t_leg, (k + 1) as f64 * seg]).collect()
    }

    #[test]
    fn derivatives_match_finite_differences_including_junctions() {
        for l in cases() {
            let traj = Trajectory::Lawnmower(l);
            let mut times: Vec<f64> = (0..400).map(|i| -5.0 + 0.003_7 * l.period_s() * i as f64).collect();
            for tj in junctions(&l, 2) {
                times.extend([tj - 1e-3, tj, tj + 1e-3, tj + 0.5]);
            }
            times.extend([-1e-4, 0.0, 1e-4]);
            let err = max_fd_error(&traj, &times, 1e-6);
            assert!(err < 1e-6, "{l:?}: fd error {err}");
        }
    }

    #[test]
    fn derivatives_are_continuous_at_junctions() {
        for l in cases() {
            let mut times = junctions(&l, 1);
            times.push(0.0);
            for tj in times {
                let (m, p) = (l.eval(tj - 1e-9), l.eval(tj + 1e-9));
                for k in 0..2 {
                    for (x, y) in [(m.p[k], p.p[k]), (m.v[k], p.v[k]), (m.a[k], p.a[k]), (m.j[k], p.j[k])] {
                        assert!((x - y).abs() < 1e-6, "{l:?} at t = {tj}: {x} vs {y}");
                    }
                }
            }
        }
    }

    #[test]
    fn bounds_hold_and_are_tight_for_axis_aligned_legs() {
        let mut cs = cases();
        cs.push(Lawnmower { direction_rad: 0.0, turn_duration_s: 7.0, ..cs[2] });
        for l in cs {
            let b = l.bounds();
            let mut seen = DerivBounds::default();
            let n = 200_000;
            for i in 0..n {
                let r = l.eval(2.0 * l.period_s() * i as f64 / n as f64);
                seen = seen.max(DerivBounds {
                    vel: r.v[0].abs().max(r.v[1].abs()),
                    acc: r.a[0].abs().max(r.a[1].abs()),
                    jerk: r.j[0].abs().max(r.j[1].abs()),
                });
            }
            for (s, bb) in [(seen.vel, b.vel), (seen.acc, b.acc), (seen.jerk, b.jerk)] {
                assert!(s <= bb * (1.0 + 1e-12), "{l:?}: seen {s} > bound {bb}");
                // oblique legs: within 25% (the speed dips in a slow turn, so the rotated
                // components peak below the norm bound)
                assert!(s >= 0.75 * bb, "{l:?}: seen {s}, bound {bb} too loose");
                if l.direction_rad == 0.0 {
                    assert!(s >= 0.999 * bb, "{l:?}: seen {s}, bound {bb} not tight");
                }
            }
        }
    }

    #[test]
    fn bounds_hold_for_random_parameters() {
        let mut rng = crate::rng::EnvRng::new(11);
        for _ in 0..60 {
            let (d, v) = (rng.uniform(0.5, 30.0), rng.uniform(0.2, 3.0));
            let l = Lawnmower {
                x0_m: rng.uniform(-10.0, 10.0),
                y0_m: rng.uniform(-10.0, 10.0),
                direction_rad: rng.uniform(-4.0, 4.0),
                leg_length_m: rng.uniform(1.0, 40.0),
                spacing_m: d,
                speed_m_s: v,
                num_legs: 2 + (rng.unit() * 4.0) as u32,
                turn_duration_s: Lawnmower::natural_turn_duration_s(d, v) * rng.uniform(0.3, 3.0),
                first_turn_left: rng.unit() < 0.5,
            };
            assert!(l.validate().is_ok(), "{l:?}");
            let b = l.bounds();
            let times: Vec<f64> = (0..20_000).map(|i| l.period_s() * i as f64 / 2e4).collect();
            for &t in &times {
                let r = l.eval(t);
                for k in 0..2 {
                    assert!(r.v[k].abs() <= b.vel * (1.0 + 1e-12), "{l:?} t = {t}");
                    assert!(r.a[k].abs() <= b.acc * (1.0 + 1e-12), "{l:?} t = {t}");
                    assert!(r.j[k].abs() <= b.jerk * (1.0 + 1e-12), "{l:?} t = {t}");
                }
            }
            // away from the junctions, where the snap jumps and central differences of the
            // acceleration err by |jump| h / 4 (checked with moderate jumps above)
            let js = junctions(&l, 1);
            let smooth: Vec<f64> =
                times.iter().copied().filter(|t| js.iter().all(|tj| (t - tj).abs() > 1e-4)).collect();
            let err = max_fd_error(&Trajectory::Lawnmower(l), &smooth, 1e-6);
            assert!(err < 1e-6, "{l:?}: fd error {err}");
        }
    }

    #[test]
    fn speed_stays_bounded_away_from_zero() {
        for l in cases() {
            let natural =
                (l.turn_duration_s - Lawnmower::natural_turn_duration_s(l.spacing_m, l.speed_m_s)).abs() < 1e-9;
            let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
            for i in 0..100_000 {
                let r = l.eval(l.period_s() * i as f64 / 1e5);
                let sp = r.v[0].hypot(r.v[1]);
                lo = lo.min(sp);
                hi = hi.max(sp);
            }
            assert!(lo > 0.3 * l.speed_m_s, "{l:?}: min speed {lo}");
            if natural {
                assert!(lo >= 0.894 * l.speed_m_s && hi <= l.speed_m_s * (1.0 + 1e-12), "{l:?}: {lo}..{hi}");
            }
        }
    }

    #[test]
    fn legs_sweep_out_and_back_periodically() {
        let l = Lawnmower::EXAMPLE;
        let seg = l.leg_length_m / l.speed_m_s + l.turn_duration_s;
        // leg starts: (x, y) of legs 0..=6 with 4 legs: offsets 0,1,2,3,2,1,0 (×10 m)
        let expect = [(0.0, 0.0), (50.0, 10.0), (0.0, 20.0), (50.0, 30.0), (0.0, 20.0), (50.0, 10.0), (0.0, 0.0)];
        for (k, (x, y)) in expect.iter().enumerate() {
            let r = l.eval(k as f64 * seg);
            assert!((r.p[0] - x).abs() < 1e-9 && (r.p[1] - y).abs() < 1e-9, "leg {k}: {:?}", r.p);
            let vx = if k % 2 == 0 { 1.0 } else { -1.0 };
            assert!((r.v[0] - vx).abs() < 1e-12 && r.v[1].abs() < 1e-12);
        }
        assert!((l.period_s() - 6.0 * seg).abs() < 1e-12);
        for t in [0.3, 17.0, 60.0, 123.4] {
            let (a, b) = (l.eval(t), l.eval(t + 3.0 * l.period_s()));
            for k in 0..2 {
                assert!((a.p[k] - b.p[k]).abs() < 1e-9 && (a.j[k] - b.j[k]).abs() < 1e-12);
            }
        }
        // before the start: on the extension of the first leg
        let r = l.eval(-4.0);
        assert!((r.p[0] + 4.0).abs() < 1e-12 && r.p[1] == 0.0 && r.v == [1.0, 0.0]);
        // turning right instead stacks legs towards -y
        let right = Lawnmower { first_turn_left: false, ..l }.eval(seg);
        assert!((right.p[1] + 10.0).abs() < 1e-9);
    }

    #[test]
    fn blend_constants_are_the_maxima() {
        assert!((F3_MAX - 20.0 / 3f64.sqrt()).abs() < 1e-14);
        assert!((G2_MAX - 16.8 / 5f64.sqrt()).abs() < 1e-14);
        // P(x)² + (1 - x²)⁶ <= 1 on [0, 1], used by the speed bound (P = 1 - 2h at u = (1 - x)/2)
        for i in 0..=100_000 {
            let x = i as f64 / 1e5;
            let p = x * (15.0 - 10.0 * x * x + 3.0 * x.powi(4)) / 8.0;
            assert!(p * p + (1.0 - x * x).powi(6) <= 1.0 + 1e-15, "x = {x}");
        }
        // the closed-form norm maxima match a dense search
        for (a, b) in [(1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.3, 2.0), (2.0, 0.3), (1.0, 5.0)] {
            let (mut acc, mut jerk) = (0.0_f64, 0.0_f64);
            for i in 0..=200_000 {
                let x = i as f64 / 2e5;
                let y = 1.0 - x * x;
                acc = acc.max((y.powi(4) * (a * a + b * b * x * x)).sqrt());
                jerk = jerk.max((y * y * (a * a * x * x + b * b * (5.0 * x * x - 1.0).powi(2))).sqrt());
            }
            assert!((max_acc_norm(a, b) - acc).abs() < 1e-9 * (1.0 + acc), "{a} {b}: {acc}");
            assert!((max_jerk_norm(a, b) - jerk).abs() < 1e-9 * (1.0 + jerk), "{a} {b}: {jerk}");
        }
    }

    #[test]
    fn validate_names_the_field() {
        assert!(Lawnmower::EXAMPLE.validate().is_ok());
        for l in cases() {
            assert!(l.validate().is_ok(), "{l:?}");
        }
        let bad = |l: Lawnmower, field: &str| match l.validate() {
            Err(crate::error::AuvError::InvalidConfig { field: f, .. }) => assert_eq!(f, field),
            other => panic!("expected an error on {field}, got {other:?}"),
        };
        let e = Lawnmower::EXAMPLE;
        bad(Lawnmower { spacing_m: -1.0, ..e }, "trajectory.spacing_m");
        bad(Lawnmower { speed_m_s: f64::NAN, ..e }, "trajectory.speed_m_s");
        bad(Lawnmower { speed_m_s: 0.0, ..e }, "trajectory.speed_m_s");
        bad(Lawnmower { leg_length_m: 0.0, ..e }, "trajectory.leg_length_m");
        bad(Lawnmower { num_legs: 1, ..e }, "trajectory.num_legs");
        bad(Lawnmower { turn_duration_s: 0.0, ..e }, "trajectory.turn_duration_s");
        bad(Lawnmower { turn_duration_s: 1.0, ..e }, "trajectory.turn_duration_s");
        bad(Lawnmower { x0_m: f64::INFINITY, ..e }, "trajectory.x0_m");
    }

    #[test]
    fn serde_round_trip() {
        let t = Trajectory::Lawnmower(cases()[1]);
        let s = serde_json::to_string(&t).unwrap();
        assert!(s.contains("\"kind\":\"lawnmower\""));
        let back: Trajectory = serde_json::from_str(&s).unwrap();
        assert_eq!(back, t);
        let plain = serde_json::to_string(&cases()[1]).unwrap();
        assert!(serde_json::from_str::<Lawnmower>(&plain).is_ok());
        assert!(serde_json::from_str::<Lawnmower>(&plain.replace("\"spacing_m\"", "\"spacing\"")).is_err());
    }
}
