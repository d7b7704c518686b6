//! The field names of the configuration schema, as serde writes them: what the Python side's
//! `TypedDict`s are compared with (`auv_gym._core.config_fields`, tests/test_config_schema.py),
//! so that the two cannot drift apart.
//!
//! The names are not written here: every variant of every tagged enum of the schema is put,
//! one sample at a time, into the default configuration, and the keys of each serialised
//! sample are collected by dotted path. A test checks that the samples cover every variant
//! serde knows of (it reads serde's own list from an "unknown variant" error), so a new
//! variant without a sample fails it, and a new field shows up by itself.

use std::collections::{BTreeMap, BTreeSet};

use serde_json::Value;

use super::{InitSpec, TaskConfig};
use crate::disturbances::{CurrentSpec, DisturbanceSpec, ScaleDist, PARAM_NAMES};
use crate::error::{AuvError, Result};
use crate::rng::EnvRng;
use crate::trajectories::{
    Circle, Lawnmower, Lemniscate, Line, MixtureMember, MixtureSpec, RandomCircleSpec, RandomSmoothSpec, Trajectory,
    TrajectorySpec,
};

/// Dotted path -> the field names found there in any sample (the tag included).
pub type FieldMap = BTreeMap<String, BTreeSet<String>>;

fn to_value<T: serde::Serialize>(v: &T) -> Result<Value> {
    serde_json::to_value(v).map_err(|e| AuvError::Parse(e.to_string()))
}

/// One value of each variant of each tagged enum, with the dotted path it goes to.
fn variant_samples() -> Result<Vec<(String, Value)>> {
    let mut out: Vec<(String, Value)> = Vec::new();
    let fixed = |t: Trajectory| TrajectorySpec::Fixed { trajectory: t };
    let random_path = RandomSmoothSpec::DEFAULT.sample(&mut EnvRng::new(0));
    let lemniscate =
        Lemniscate { cx_m: 0.0, cy_m: 0.0, half_width_m: 10.0, height_m: 8.0, omega_rad_s: 0.06, phase_rad: 0.0 };
    let sources = [
        fixed(Trajectory::Line(Line::PAPER)),
        fixed(Trajectory::Circle(Circle::PAPER)),
        fixed(Trajectory::Lemniscate(lemniscate)),
        fixed(Trajectory::Lawnmower(Lawnmower::EXAMPLE)),
        fixed(Trajectory::RandomSmooth(random_path)),
        TrajectorySpec::Random { family: RandomSmoothSpec::DEFAULT },
        TrajectorySpec::RandomCircle { family: RandomCircleSpec::DEFAULT },
    ];
    // a mixture of every other source: its members' fields are the union of theirs
    let members = sources.iter().map(|s| MixtureMember { weight: 1.0, spec: s.clone() }).collect();
    for spec in sources.iter().chain([&TrajectorySpec::Mixture(MixtureSpec { members })]) {
        out.push(("trajectory".into(), to_value(spec)?));
    }
    let pair = [0.0, 1.0];
    let disturbances = [
        DisturbanceSpec::None,
        DisturbanceSpec::Constant { d_u: 0.0, d_v: 0.0, d_r: 0.0 },
        DisturbanceSpec::UniformConstant { d_u: pair, d_v: pair, d_r: pair },
        DisturbanceSpec::PiecewiseConstant { d_u: pair, d_v: pair, d_r: pair, mean_dwell_s: 1.0 },
        DisturbanceSpec::Sinusoidal {
            amp_u: pair,
            amp_v: pair,
            amp_r: pair,
            freq_hz: pair,
            mean_u: 0.0,
            mean_v: 0.0,
            mean_r: 0.0,
        },
        DisturbanceSpec::GaussMarkov {
            sigma_u: 0.0,
            sigma_v: 0.0,
            sigma_r: 0.0,
            tau_s: 1.0,
            mean_u: 0.0,
            mean_v: 0.0,
            mean_r: 0.0,
        },
    ];
    for d in disturbances {
        // the task's own disturbance and the randomisation's process are the same type
        out.push(("disturbance".into(), to_value(&d)?));
        out.push(("randomization.accel".into(), to_value(&d)?));
    }
    for c in [
        CurrentSpec::None,
        CurrentSpec::Constant { speed_m_s: 0.0, direction_rad: 0.0 },
        CurrentSpec::Random {
            speed_m_s: pair,
            direction_rad: pair,
            speed_sigma_m_s: 0.0,
            speed_tau_s: 1.0,
            direction_sigma_rad: 0.0,
            direction_tau_s: 1.0,
        },
    ] {
        out.push(("randomization.current".into(), to_value(&c)?));
    }
    for name in PARAM_NAMES {
        for s in [
            ScaleDist::Fixed { scale: 1.0 },
            ScaleDist::Uniform { lo: 1.0, hi: 1.0 },
            ScaleDist::Normal { std: 0.0, clip: 0.5 },
        ] {
            out.push((format!("randomization.params.{name}"), to_value(&s)?));
        }
    }
    for i in [InitSpec::PAPER, InitSpec::DEFAULT] {
        out.push(("init".into(), to_value(&i)?));
    }
    Ok(out)
}

/// `root` with the value at dotted `path` replaced by `v`; `None` if the path is not there.
fn replaced(root: &Value, path: &str, v: Value) -> Option<Value> {
    let mut out = root.clone();
    let mut at = &mut out;
    for key in path.split('.') {
        at = at.get_mut(key)?;
    }
    *at = v;
    Some(out)
}

/// The keys of the objects in `v` by dotted path; the objects in a list (a mixture's members)
/// are listed under the list's own path, as the Python side's `list[SomeDict]` is.
fn collect(v: &Value, path: &str, out: &mut FieldMap) {
    match v {
        Value::Object(m) => {
            let keys = out.entry(path.to_owned()).or_default();
            keys.extend(m.keys().cloned());
            for (k, sub) in m {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                collect(sub, &p, out);
            }
        }
        Value::Array(items) => {
            for item in items {
                collect(item, path, out);
            }
        }
        _ => {}
    }
}

/// The samples: the default configuration, then one per variant sample (each parsed back
/// into a [`TaskConfig`], so a sample is a configuration serde accepts).
fn sample_configs() -> Result<Vec<TaskConfig>> {
    let base = to_value(&TaskConfig::default())?;
    // the streams and normals fields are not written at their defaults: one sample with the
    // other values
    let counter = TaskConfig {
        numerics: super::Numerics::Portable,
        streams: super::Streams::Counter,
        normals: super::Normals::Single,
        ..TaskConfig::default()
    };
    let mut out = vec![TaskConfig::default(), counter];
    for (path, v) in variant_samples()? {
        let doc = replaced(&base, &path, v)
            .ok_or_else(|| AuvError::Parse(format!("schema sample: no field {path} in the default configuration")))?;
        let cfg: TaskConfig = serde_json::from_value(doc)
            .map_err(|e| AuvError::Parse(format!("schema sample at {path} does not parse: {e}")))?;
        out.push(cfg);
    }
    Ok(out)
}

/// Every field of the schema by dotted path (`""` is the top level): for a tagged enum, the
/// union over its variants, with the tag (`kind`, `source`).
///
/// # Errors
/// [`AuvError::Parse`] if a sample does not parse (a bug of this module, caught by its tests).
pub fn field_paths() -> Result<FieldMap> {
    let mut out = FieldMap::new();
    for cfg in sample_configs()? {
        collect(&to_value(&cfg)?, "", &mut out);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// serde's own list of the variants of the tagged enum at `path` (read from the error of
    /// an unknown tag), and the tag's name.
    fn serde_variants(path: &str, tag: &str) -> Vec<String> {
        let base = to_value(&TaskConfig::default()).unwrap();
        let doc = replaced(&base, path, serde_json::json!({ tag: "\u{1}" })).unwrap();
        let msg = serde_json::from_value::<TaskConfig>(doc).unwrap_err().to_string();
        // "unknown variant `\u{1}`, expected `a` or `b`" / "expected one of `a`, `b`, `c`"
        let list = msg.rsplit("expected").next().unwrap_or_else(|| panic!("{path}: {msg}"));
        list.split('`').skip(1).step_by(2).map(str::to_owned).collect()
    }

    #[test]
    fn the_samples_cover_every_variant_serde_knows() {
        let samples = variant_samples().unwrap();
        let mut tagged = vec![
            ("trajectory".to_owned(), "source"),
            ("trajectory.trajectory".to_owned(), "kind"),
            ("disturbance".to_owned(), "kind"),
            ("randomization.accel".to_owned(), "kind"),
            ("randomization.current".to_owned(), "kind"),
            ("init".to_owned(), "kind"),
        ];
        tagged.extend(PARAM_NAMES.iter().map(|n| (format!("randomization.params.{n}"), "kind")));
        for (path, tag) in &tagged {
            let variants = serde_variants(path, tag);
            assert!(variants.len() >= 2, "{path}: {variants:?}");
            for v in &variants {
                let covered = samples.iter().any(|(p, s)| {
                    if path == "trajectory.trajectory" {
                        p == "trajectory" && s["trajectory"]["kind"] == v.as_str()
                    } else {
                        p == path && s[*tag] == v.as_str()
                    }
                });
                assert!(covered, "variant {v:?} of {path} has no sample in variant_samples()");
            }
        }
    }

    #[test]
    fn field_paths_hold_every_kind_and_the_defaults() {
        let f = field_paths().unwrap();
        let top: Vec<&str> = f[""].iter().map(String::as_str).collect();
        assert!(top.contains(&"trajectory") && top.contains(&"randomization") && top.contains(&"observation"));
        // union over the variants: a line's and a lawnmower's fields, a random source's family
        assert!(f["trajectory.trajectory"].contains("num_legs") && f["trajectory.trajectory"].contains("speed_m_s"));
        assert!(f["trajectory"].contains("family") && f["trajectory"].contains("source"));
        assert!(f["trajectory.family"].contains("intensity_min") && f["trajectory.family"].contains("radius_min_m"));
        // a mixture's members, listed under the list's path
        assert!(f["trajectory"].contains("members"));
        assert!(f["trajectory.members"].contains("weight") && f["trajectory.members"].contains("spec"));
        assert!(f["trajectory.members.spec.trajectory"].contains("num_legs"));
        assert!(f["trajectory.members.spec.family"].contains("radius_max_m"));
        assert!(!f["trajectory.members.spec"].contains("members"));
        assert!(f["randomization.accel"].contains("mean_dwell_s"));
        assert!(f["randomization.params.m_kg"].contains("clip"));
        assert!(f["init"].contains("x_m") && f["init"].contains("pos_offset_max_m"));
    }
}
