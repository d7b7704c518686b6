//! Reference trajectories: pure functions of time returning the position and its first three
//! time-derivatives analytically (the controllers of SPEC §3 need the third, `A = x_d'''`,
//! `B = y_d'''`).

mod circle;
mod lawnmower;
mod lemniscate;
mod line;
mod mixture;
mod random_bank;
mod random_circle;
mod random_smooth;

pub use circle::Circle;
pub use lawnmower::Lawnmower;
pub use lemniscate::Lemniscate;
pub use line::Line;
pub use mixture::{MixtureMember, MixtureSpec, MAX_MEMBERS as MAX_MIXTURE_MEMBERS};
pub use random_bank::{RandomBank, RandomBankLanes, BLOCK as RANDOM_BANK_BLOCK};
pub use random_circle::RandomCircleSpec;
pub use random_smooth::{RandomSmooth, RandomSmoothSpec};

use serde::{Deserialize, Serialize};

use crate::error::{AuvError, Result};
use crate::rng::EnvRng;

/// A reference point at time `t` in the inertial frame {I}: position `p` \[m\] and its first
/// three derivatives `v` [m/s], `a` [m/s²], `j` [m/s³]; index 0 is x, index 1 is y.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint {
    /// Position `(x_d, y_d)` \[m\].
    pub p: [f64; 2],
    /// Velocity `(x_d', y_d')` [m/s].
    pub v: [f64; 2],
    /// Acceleration `(x_d'', y_d'')` [m/s²].
    pub a: [f64; 2],
    /// Jerk `(x_d''', y_d''')` [m/s³].
    pub j: [f64; 2],
}

/// Upper bounds on the magnitude of each component of the reference derivatives over all
/// `t >= 0`: `|x_d'|, |y_d'| <= vel`, and so on. Used to give the observation finite bounds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DerivBounds {
    /// Bound on `|x_d'|` and `|y_d'|` [m/s].
    pub vel: f64,
    /// Bound on `|x_d''|` and `|y_d''|` [m/s²].
    pub acc: f64,
    /// Bound on `|x_d'''|` and `|y_d'''|` [m/s³].
    pub jerk: f64,
}

impl DerivBounds {
    /// Component-wise maximum.
    pub fn max(self, o: DerivBounds) -> DerivBounds {
        DerivBounds { vel: self.vel.max(o.vel), acc: self.acc.max(o.acc), jerk: self.jerk.max(o.jerk) }
    }
}

/// A concrete reference trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Trajectory {
    /// Straight line at constant velocity (paper cases 1 and 3).
    Line(Line),
    /// Circle at constant angular speed (paper case 2).
    Circle(Circle),
    /// Figure-eight (lemniscate of Gerono).
    Lemniscate(Lemniscate),
    /// Lawnmower survey: parallel legs joined by smooth turns.
    Lawnmower(Lawnmower),
    /// A sum-of-harmonics smooth random path (sampled by [`RandomSmoothSpec`]).
    RandomSmooth(RandomSmooth),
}

impl Trajectory {
    /// The reference point at time `t` \[s\].
    #[inline]
    pub fn eval(&self, t: f64) -> RefPoint {
        match self {
            Trajectory::Line(l) => l.eval(t),
            Trajectory::Circle(c) => c.eval(t),
            Trajectory::Lemniscate(l) => l.eval(t),
            Trajectory::Lawnmower(l) => l.eval(t),
            Trajectory::RandomSmooth(r) => r.eval(t),
        }
    }

    /// [`Trajectory::eval`] with the portable numerics of task version 2
    /// ([`crate::task::Numerics::Portable`]): every sine and cosine from
    /// [`crate::fastmath::sin_cos`], none from the platform's `std` (the lawnmower's and the
    /// random smooth path's direction; the others are [`Trajectory::eval`] already).
    #[inline]
    pub fn eval_portable(&self, t: f64) -> RefPoint {
        match self {
            Trajectory::Lawnmower(l) => l.eval_portable(t),
            Trajectory::RandomSmooth(r) => r.eval_portable(t),
            other => other.eval(t),
        }
    }

    /// [`Trajectory::eval_portable`] when `portable`, else [`Trajectory::eval`].
    #[inline]
    pub fn eval_with(&self, t: f64, portable: bool) -> RefPoint {
        if portable {
            self.eval_portable(t)
        } else {
            self.eval(t)
        }
    }

    /// Bounds on the derivative components over `t >= 0`.
    pub fn bounds(&self) -> DerivBounds {
        match self {
            Trajectory::Line(l) => l.bounds(),
            Trajectory::Circle(c) => c.bounds(),
            Trajectory::Lemniscate(l) => l.bounds(),
            Trajectory::Lawnmower(l) => l.bounds(),
            Trajectory::RandomSmooth(r) => r.bounds(),
        }
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] naming the offending field (prefixed
    /// `trajectory.`).
    pub fn validate(&self) -> Result<()> {
        match self {
            Trajectory::Line(l) => l.validate(),
            Trajectory::Circle(c) => c.validate(),
            Trajectory::Lemniscate(l) => l.validate(),
            Trajectory::Lawnmower(l) => l.validate(),
            Trajectory::RandomSmooth(r) => r.validate(),
        }
    }
}

/// How an env obtains its reference each episode: a fixed trajectory, a fresh random one
/// drawn from a family at every reset, or a weighted mixture of those.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectorySpec {
    /// The same trajectory every episode.
    Fixed {
        /// The trajectory.
        trajectory: Trajectory,
    },
    /// A random smooth trajectory drawn per episode.
    Random {
        /// The family it is drawn from.
        family: RandomSmoothSpec,
    },
    /// A random circle ([`Trajectory::Circle`]) drawn per episode.
    RandomCircle {
        /// The family it is drawn from.
        family: RandomCircleSpec,
    },
    /// Per episode one member picked by weight, which then samples the reference
    /// (`{"source": "mixture", "members": [...]}`).
    Mixture(MixtureSpec),
}

impl TrajectorySpec {
    /// Checks the parameters, naming fields by their full path in a configuration
    /// (`trajectory.trajectory.radius_m`, `trajectory.family.speed_min_m_s`,
    /// `trajectory.members[1].weight`).
    ///
    /// # Errors
    /// [`crate::error::AuvError::InvalidConfig`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        self.validate_at("trajectory")
    }

    /// [`TrajectorySpec::validate`] with the spec at the dotted path `root`.
    fn validate_at(&self, root: &str) -> Result<()> {
        // a trajectory and a family name their fields `trajectory.<field>` (they are validated
        // on their own too); here they sit under `<root>.trajectory` or `<root>.family`
        let (under, checked) = match self {
            TrajectorySpec::Fixed { trajectory } => ("trajectory", trajectory.validate()),
            TrajectorySpec::Random { family } => ("family", family.validate()),
            TrajectorySpec::RandomCircle { family } => ("family", family.validate()),
            TrajectorySpec::Mixture(mixture) => return mixture.validate_at(root),
        };
        checked.map_err(|e| match e {
            AuvError::InvalidConfig { field, value, reason } => {
                let field = match field.strip_prefix("trajectory.") {
                    Some(rest) => format!("{root}.{under}.{rest}"),
                    None => field,
                };
                AuvError::InvalidConfig { field, value, reason }
            }
            other => other,
        })
    }

    /// The trajectory of a new episode. A fixed spec consumes no random draws.
    #[inline]
    pub fn sample(&self, rng: &mut EnvRng) -> Trajectory {
        match self {
            TrajectorySpec::Mixture(mixture) => match mixture.pick(rng) {
                Some(member) => member.sample_source(rng),
                // an empty mixture does not validate; never reached
                None => Trajectory::Circle(Circle::PAPER),
            },
            source => source.sample_source(rng),
        }
    }

    /// [`TrajectorySpec::sample`] of a source that is not a mixture (a mixture's member).
    /// Not recursive, so that it inlines into the reset; a mixture here, which validation
    /// refuses as a member, gives the paper's circle.
    #[inline]
    fn sample_source(&self, rng: &mut EnvRng) -> Trajectory {
        match self {
            TrajectorySpec::Fixed { trajectory } => trajectory.clone(),
            TrajectorySpec::Random { family } => Trajectory::RandomSmooth(family.sample(rng)),
            TrajectorySpec::RandomCircle { family } => Trajectory::Circle(family.sample(rng)),
            TrajectorySpec::Mixture(_) => Trajectory::Circle(Circle::PAPER),
        }
    }

    /// Draws the trajectory of a new episode into `slot` and returns its reference at
    /// `t = 0`, with the numerics of the task ([`crate::task::Numerics::Portable`] when
    /// `portable`): with the legacy numerics `*slot = sample(rng)` and `slot.eval(0.0)`; with
    /// the portable ones a random smooth member is drawn by
    /// [`RandomSmoothSpec::sample_portable`] (the draws of [`RandomSmoothSpec::sample`], every
    /// transcendental from [`crate::fastmath`]) and the reference is
    /// [`Trajectory::eval_portable`]'s, so it is the same bits on every platform.
    #[inline]
    pub fn sample_start(&self, rng: &mut EnvRng, portable: bool, slot: &mut Trajectory) -> RefPoint {
        let source = match self {
            TrajectorySpec::Mixture(mixture) => match mixture.pick(rng) {
                Some(member) => member,
                None => {
                    *slot = Trajectory::Circle(Circle::PAPER);
                    return slot.eval(0.0);
                }
            },
            source => source,
        };
        match source {
            TrajectorySpec::Random { family } if portable => {
                let (r, r0) = family.sample_portable(rng, family.ln_periods_portable());
                *slot = Trajectory::RandomSmooth(r);
                r0
            }
            source => {
                *slot = source.sample_source(rng);
                slot.eval_with(0.0, portable)
            }
        }
    }

    /// Bounds valid for every trajectory this spec can produce.
    pub fn bounds(&self) -> DerivBounds {
        match self {
            TrajectorySpec::Fixed { trajectory } => trajectory.bounds(),
            TrajectorySpec::Random { family } => family.bounds(),
            TrajectorySpec::RandomCircle { family } => family.bounds(),
            TrajectorySpec::Mixture(mixture) => mixture.bounds(),
        }
    }
}

/// Test helper: checks every derivative of `traj` against central finite differences of the
/// next-lower derivative at the given times, with relative-plus-absolute tolerance `tol`.
/// Returns the largest discrepancy found.
#[cfg(test)]
pub(crate) fn max_fd_error(traj: &Trajectory, times: &[f64], h: f64) -> f64 {
    let mut worst: f64 = 0.0;
    for &t in times {
        let (m, c, p) = (traj.eval(t - h), traj.eval(t), traj.eval(t + h));
        for k in 0..2 {
            let checks = [
                ((p.p[k] - m.p[k]) / (2.0 * h), c.v[k]),
                ((p.v[k] - m.v[k]) / (2.0 * h), c.a[k]),
                ((p.a[k] - m.a[k]) / (2.0 * h), c.j[k]),
            ];
            for (fd, an) in checks {
                worst = worst.max((fd - an).abs() / (1.0 + an.abs()));
            }
        }
    }
    worst
}
