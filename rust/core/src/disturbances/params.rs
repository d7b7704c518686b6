//! Per-episode randomisation of the plant's model parameters (SPEC §1) by relative scale
//! factors: `p_i = s_i p_i,nominal` with `s_i` drawn from a [`ScaleDist`] around 1.
//!
//! All scales are positive, so every parameter keeps its sign (masses positive, damping and
//! added masses negative for the paper's vehicle). [`ParamRandomization::validate_for`] checks
//! at configuration time that *every* combination of scales within the ranges gives parameters
//! that pass [`ModelParams::validate`]: each rule of that check is monotone in one scale or
//! linear in two (`m - Xu_dot > 0` and the like), so it suffices to check the `2^8` corners of
//! the box of scale ranges. Hence no draw is ever rejected, redrawn or clamped, and the number
//! of draws per episode is fixed. The controllers always keep the nominal parameters.

use serde::{Deserialize, Serialize};

use super::processes::normal_fast;
use crate::dynamics::ModelParams;
use crate::error::{check_range, check_range_open_lo, AuvError, Result};
use crate::rng::EnvRng;

/// Number of scaled parameters.
pub const PARAM_DIM: usize = 8;

/// The scaled parameters, in draw order (the field order of [`ModelParams`]).
pub const PARAM_NAMES: [&str; PARAM_DIM] =
    ["m_kg", "iz_kgm2", "xu_kg_s", "yv_kg_s", "nr_kgm2_s", "xu_dot_kg", "yv_dot_kg", "nr_dot_kgm2"];

/// Largest scale factor accepted.
pub const SCALE_MAX: f64 = 10.0;
/// Largest relative clip of a normal scale (`1 - clip` stays positive).
pub const CLIP_MAX: f64 = 0.99;
/// Default relative clip of a normal scale: `s ∈ [0.5, 1.5]`.
pub const DEFAULT_CLIP: f64 = 0.5;

fn one() -> f64 {
    1.0
}

fn default_clip() -> f64 {
    DEFAULT_CLIP
}

/// Distribution of a relative scale factor `s` (dimensionless). JSON: `{"kind": "fixed"}`
/// (the default, `s = 1`), `{"kind": "fixed", "scale": 1.2}`, `{"kind": "uniform", "lo": 0.8,
/// "hi": 1.2}`, `{"kind": "normal", "std": 0.1, "clip": 0.3}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ScaleDist {
    /// A fixed scale (no draw); `scale` defaults to 1 and must be in `(0, SCALE_MAX]`.
    Fixed {
        /// The scale factor.
        #[serde(default = "one")]
        scale: f64,
    },
    /// `s ~ U[lo, hi)` (one uniform draw), `0 < lo <= hi <= SCALE_MAX`.
    Uniform {
        /// Lowest scale.
        lo: f64,
        /// Highest scale.
        hi: f64,
    },
    /// `s = clamp(1 + std n, 1 - clip, 1 + clip)` with `n ~ N(0, 1)` (one normal draw).
    /// Clamping (not redrawing) keeps the draw count fixed; with `clip >= 4 std` it changes the
    /// moments by less than `1e-3` relative.
    Normal {
        /// Standard deviation of the scale, in `[0, 1]`.
        std: f64,
        /// Relative clip, in `[0, CLIP_MAX]` (default [`DEFAULT_CLIP`]).
        #[serde(default = "default_clip")]
        clip: f64,
    },
}

impl Default for ScaleDist {
    fn default() -> Self {
        ScaleDist::Fixed { scale: 1.0 }
    }
}

impl ScaleDist {
    /// Checks the fields, naming them as `<prefix>.<field>` (e.g. `randomization.params.m_kg.lo`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] for a non-finite value, a scale outside `(0, SCALE_MAX]`,
    /// `lo > hi`, `std` outside `[0, 1]` or `clip` outside `[0, CLIP_MAX]`.
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        match *self {
            ScaleDist::Fixed { scale } => check_range_open_lo(&format!("{prefix}.scale"), scale, 0.0, SCALE_MAX),
            ScaleDist::Uniform { lo, hi } => {
                check_range_open_lo(&format!("{prefix}.lo"), lo, 0.0, SCALE_MAX)?;
                check_range_open_lo(&format!("{prefix}.hi"), hi, 0.0, SCALE_MAX)?;
                if lo > hi {
                    return Err(AuvError::invalid(format!("{prefix}.lo"), lo, format!("must be <= hi = {hi}")));
                }
                Ok(())
            }
            ScaleDist::Normal { std, clip } => {
                check_range(&format!("{prefix}.std"), std, 0.0, 1.0)?;
                check_range(&format!("{prefix}.clip"), clip, 0.0, CLIP_MAX)
            }
        }
    }

    /// The smallest and largest scale this distribution can produce.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            ScaleDist::Fixed { scale } => (scale, scale),
            ScaleDist::Uniform { lo, hi } => (lo, hi),
            ScaleDist::Normal { clip, .. } => (1.0 - clip, 1.0 + clip),
        }
    }

    /// Draws a scale: `Fixed` no draw, `Uniform` one uniform, `Normal` one normal.
    #[inline]
    pub fn sample(&self, rng: &mut EnvRng) -> f64 {
        match *self {
            ScaleDist::Fixed { scale } => scale,
            ScaleDist::Uniform { lo, hi } => rng.uniform(lo, hi),
            ScaleDist::Normal { std, clip } => (1.0 + std * rng.normal()).clamp(1.0 - clip, 1.0 + clip),
        }
    }

    /// [`ScaleDist::sample`], with the normal on `fastmath` when `fast` ([`normal_fast`],
    /// the same words; task version 2).
    #[inline]
    pub fn sample_with(&self, rng: &mut EnvRng, fast: bool) -> f64 {
        match *self {
            ScaleDist::Normal { std, clip } if fast => (1.0 + std * normal_fast(rng)).clamp(1.0 - clip, 1.0 + clip),
            _ => self.sample(rng),
        }
    }
}

/// Scale distributions of the eight model parameters. Every field defaults to
/// `{"kind": "fixed"}` (scale 1), so JSON gives only the randomised ones, e.g.
/// `{"m_kg": {"kind": "uniform", "lo": 0.9, "hi": 1.1}, "xu_kg_s": {"kind": "normal", "std": 0.2}}`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParamRandomization {
    /// Scale of the mass `m` \[kg\].
    pub m_kg: ScaleDist,
    /// Scale of the yaw inertia `Iz` [kg m²].
    pub iz_kgm2: ScaleDist,
    /// Scale of the surge damping `Xu` [kg/s].
    pub xu_kg_s: ScaleDist,
    /// Scale of the sway damping `Yv` [kg/s].
    pub yv_kg_s: ScaleDist,
    /// Scale of the yaw damping `Nr` [kg m²/s].
    pub nr_kgm2_s: ScaleDist,
    /// Scale of the surge added mass `Xu_dot` \[kg\].
    pub xu_dot_kg: ScaleDist,
    /// Scale of the sway added mass `Yv_dot` \[kg\].
    pub yv_dot_kg: ScaleDist,
    /// Scale of the yaw added inertia `Nr_dot` [kg m²].
    pub nr_dot_kgm2: ScaleDist,
}

impl ParamRandomization {
    /// The eight distributions in [`PARAM_NAMES`] order.
    pub fn dists(&self) -> [ScaleDist; PARAM_DIM] {
        [
            self.m_kg,
            self.iz_kgm2,
            self.xu_kg_s,
            self.yv_kg_s,
            self.nr_kgm2_s,
            self.xu_dot_kg,
            self.yv_dot_kg,
            self.nr_dot_kgm2,
        ]
    }

    /// True when some scale is not fixed at 1.
    pub fn is_on(&self) -> bool {
        self.dists().iter().any(|d| *d != ScaleDist::Fixed { scale: 1.0 })
    }

    /// Checks every distribution, naming fields as `<prefix>.<param>.<field>`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] as in [`ScaleDist::validate_at`].
    pub fn validate_at(&self, prefix: &str) -> Result<()> {
        for (d, name) in self.dists().iter().zip(PARAM_NAMES) {
            d.validate_at(&format!("{prefix}.{name}"))?;
        }
        Ok(())
    }

    /// Checks the distributions ([`ParamRandomization::validate_at`]), the nominal set itself
    /// ([`ModelParams::validate`]), and that every scaled parameter set reachable from `nominal`
    /// passes [`ModelParams::validate`] (checked at the `2^8` corners of the scale box, which is
    /// exhaustive; see the [module docs](self)).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`]: the nominal set's own error (`params.<param>`) if it is
    /// invalid; otherwise `<prefix>.<param>` of the first rule violated at a corner, with the
    /// offending scaled value and the corner's scales in the reason.
    pub fn validate_for(&self, prefix: &str, nominal: &ModelParams) -> Result<()> {
        self.validate_at(prefix)?;
        nominal.validate()?;
        let bounds = self.dists().map(|d| d.bounds());
        for mask in 0u32..(1 << PARAM_DIM) {
            let mut corner = [1.0; PARAM_DIM];
            for (k, (c, (lo, hi))) in corner.iter_mut().zip(bounds).enumerate() {
                *c = if mask & (1 << k) != 0 { hi } else { lo };
            }
            if let Err(AuvError::InvalidConfig { field, value, reason }) = apply_scales(nominal, &corner).validate() {
                let name = field.strip_prefix("params.").unwrap_or(&field);
                return Err(AuvError::InvalidConfig {
                    field: format!("{prefix}.{name}"),
                    value,
                    reason: format!(
                        "the scale ranges reach unphysical parameters (scales {corner:?} of {PARAM_NAMES:?}): {reason}"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Draws the eight scales in [`PARAM_NAMES`] order (draws per [`ScaleDist::sample`]).
    #[inline]
    pub fn sample(&self, rng: &mut EnvRng) -> [f64; PARAM_DIM] {
        self.dists().map(|d| d.sample(rng))
    }

    /// [`ParamRandomization::sample`] with [`ScaleDist::sample_with`].
    #[inline]
    pub fn sample_with(&self, rng: &mut EnvRng, fast: bool) -> [f64; PARAM_DIM] {
        self.dists().map(|d| d.sample_with(rng, fast))
    }
}

/// The plant parameters `p_i = s_i p_i,nominal` for scales `s` in [`PARAM_NAMES`] order.
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::disturbances::params::apply_scales;
/// use auv_core::dynamics::ModelParams;
/// let p = apply_scales(&ModelParams::PAPER, &[2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5]);
/// assert_relative_eq!(p.m_kg, 60.96, epsilon = 1e-12);
/// assert_relative_eq!(p.nr_dot_kgm2, -17.75, epsilon = 1e-12);
/// ```
pub fn apply_scales(nominal: &ModelParams, s: &[f64; PARAM_DIM]) -> ModelParams {
    let [sm, siz, sxu, syv, snr, sxud, syvd, snrd] = *s;
    ModelParams {
        m_kg: nominal.m_kg * sm,
        iz_kgm2: nominal.iz_kgm2 * siz,
        xu_kg_s: nominal.xu_kg_s * sxu,
        yv_kg_s: nominal.yv_kg_s * syv,
        nr_kgm2_s: nominal.nr_kgm2_s * snr,
        xu_dot_kg: nominal.xu_dot_kg * sxud,
        yv_dot_kg: nominal.yv_dot_kg * syvd,
        nr_dot_kgm2: nominal.nr_dot_kgm2 * snrd,
    }
}
