//! A weighted mixture of trajectory sources: per episode one member is picked by weight and
//! samples the episode's reference (e.g. mostly random smooth paths, sometimes a circle).

use serde::{Deserialize, Serialize};

use super::{DerivBounds, TrajectorySpec};
use crate::error::{check_range_open_lo, AuvError, Result};
use crate::rng::EnvRng;

/// Members a mixture may hold.
pub const MAX_MEMBERS: usize = 8;

/// Largest weight of a member (the weights are relative; this keeps their sum finite).
const MAX_WEIGHT: f64 = 1e6;

/// One member of a mixture: a source that is not itself a mixture, and its relative weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixtureMember {
    /// Relative weight, in (0, 1e6]: the member is picked with probability `weight / Σ weight`.
    pub weight: f64,
    /// The source the member samples from (fixed, random or random circle).
    pub spec: TrajectorySpec,
}

/// The members of a [`TrajectorySpec::Mixture`]: per episode one is picked by weight, and
/// it samples the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MixtureSpec {
    /// The members (1 to [`MAX_MEMBERS`], none of them a mixture).
    pub members: Vec<MixtureMember>,
}

impl MixtureSpec {
    /// The member an episode samples from: one draw `u ~ U[0, 1)`, then the first member
    /// whose cumulative weight exceeds `u Σ weight` (the last one if rounding leaves none).
    /// Assumes validated members (at least one); with none it returns `None`.
    pub fn pick(&self, rng: &mut EnvRng) -> Option<&TrajectorySpec> {
        let total: f64 = self.members.iter().map(|m| m.weight).sum();
        let x = rng.unit() * total;
        let mut acc = 0.0;
        for m in &self.members {
            acc += m.weight;
            if x < acc {
                return Some(&m.spec);
            }
        }
        self.members.last().map(|m| &m.spec)
    }

    /// Bounds valid for every member's every trajectory: the component-wise maximum.
    pub fn bounds(&self) -> DerivBounds {
        self.members.iter().fold(DerivBounds::default(), |b, m| b.max(m.spec.bounds()))
    }

    /// Checks the members, naming fields under `root` (`trajectory.members[1].weight`,
    /// `trajectory.members[0].spec.family.radius_min_m`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for no members or more than [`MAX_MEMBERS`], a weight that
    /// is not finite and in (0, 1e6], a member that is itself a mixture, or an invalid member.
    pub fn validate_at(&self, root: &str) -> Result<()> {
        let n = self.members.len();
        if n == 0 || n > MAX_MEMBERS {
            return Err(AuvError::invalid(
                format!("{root}.members"),
                format!("(a list of {n} members)"),
                format!("must hold 1 to {MAX_MEMBERS} members"),
            ));
        }
        for (i, m) in self.members.iter().enumerate() {
            let at = format!("{root}.members[{i}]");
            check_range_open_lo(&format!("{at}.weight"), m.weight, 0.0, MAX_WEIGHT)?;
            if let TrajectorySpec::Mixture(_) = m.spec {
                return Err(AuvError::invalid(
                    format!("{at}.spec.source"),
                    "mixture",
                    "must be 'fixed', 'random' or 'random_circle' (a member cannot be a mixture)",
                ));
            }
            m.spec.validate_at(&format!("{at}.spec"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Circle, RandomCircleSpec, RandomSmoothSpec, Trajectory};
    use super::*;
    use crate::error::invalid_field;

    fn two() -> Vec<MixtureMember> {
        vec![
            MixtureMember { weight: 0.75, spec: TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT } },
            MixtureMember { weight: 0.25, spec: TrajectorySpec::RandomCircle { family: RandomCircleSpec::DEFAULT } },
        ]
    }

    #[test]
    fn members_are_picked_by_weight() {
        let spec = TrajectorySpec::Mixture(MixtureSpec { members: two() });
        let mut rng = EnvRng::new(11);
        let n = 4000;
        let circles = (0..n).filter(|_| matches!(spec.sample(&mut rng), Trajectory::Circle(_))).count();
        // binomial(4000, 0.25): mean 1000, standard deviation 27.4; 5 of them
        assert!((circles as f64 - 1000.0).abs() < 5.0 * 27.4, "{circles} circles of {n}");
    }

    #[test]
    fn the_draw_is_one_uniform_then_the_member() {
        let members = two();
        for seed in 0..30 {
            let mut a = EnvRng::new(seed);
            let t = TrajectorySpec::Mixture(MixtureSpec { members: members.clone() }).sample(&mut a);
            let mut b = EnvRng::new(seed);
            let u = b.unit();
            let member = if u < 0.75 { &members[0].spec } else { &members[1].spec };
            assert_eq!(t, member.sample(&mut b));
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn bounds_are_the_members_maximum() {
        let b = MixtureSpec { members: two() }.bounds();
        let (r, c) = (RandomSmoothSpec::DEFAULT.bounds(), RandomCircleSpec::DEFAULT.bounds());
        assert_eq!(b, r.max(c));
        assert!(b.acc == c.acc && b.acc > r.acc);
    }

    #[test]
    fn validate_names_the_member() {
        let v = |members: Vec<MixtureMember>| MixtureSpec { members }.validate_at("trajectory");
        assert!(v(two()).is_ok());
        let f = |m: Vec<MixtureMember>| invalid_field(v(m));
        assert_eq!(f(vec![]), "trajectory.members");
        assert_eq!(f(vec![two()[0].clone(); 9]), "trajectory.members");
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY, 2e6] {
            let mut m = two();
            m[1].weight = w;
            assert_eq!(f(m), "trajectory.members[1].weight", "{w}");
        }
        let mut m = two();
        m[1].spec =
            TrajectorySpec::RandomCircle { family: RandomCircleSpec { radius_min_m: 0.0, ..Default::default() } };
        assert_eq!(f(m), "trajectory.members[1].spec.family.radius_min_m");
        let mut m = two();
        m[0].spec =
            TrajectorySpec::Fixed { trajectory: Trajectory::Circle(Circle { radius_m: -1.0, ..Circle::PAPER }) };
        assert_eq!(f(m), "trajectory.members[0].spec.trajectory.radius_m");
        let mut m = two();
        m[0].spec = TrajectorySpec::Mixture(MixtureSpec { members: two() });
        assert_eq!(f(m), "trajectory.members[0].spec.source");
    }
}
