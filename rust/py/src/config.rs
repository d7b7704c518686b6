//! The configuration's one crossing of the boundary: a Python dict becomes a typed, validated
//! [`TaskConfig`] (or another serde type that crosses as an argument of its own, [`checked`]:
//! controller gains, a model, a trajectory), and the normalised configuration goes back as a
//! dict, with the values derived from it.
//!
//! Python → Rust: [`to_value`] reads the Python object strictly into serde's data model (a
//! `serde_json::Value` tree, no text): `bool` is no number, a number no `bool`; NumPy scalars
//! and arrays read as Python's; NaN/inf, non-string keys and nesting deeper than
//! [`MAX_DEPTH`] are refused naming the dotted path. Then `serde_path_to_error` deserialises
//! the tree, and an error names the dotted path of the field (also inside internally tagged
//! enums, which `serde_path_to_error` cannot see into: [`refine`]), the value and what is
//! allowed. Floats cross exactly (a Python float is an `f64`).
//!
//! Rust → Python: `pythonize` of the serialised value (lists for arrays, ints, floats, bools,
//! strings, dicts).
//!
//! Type errors raise `TypeError`, range errors `ValueError`.

use auv_core::batch::BatchEnv;
use auv_core::control::ControllerParams;
use auv_core::dynamics::ModelParams;
use auv_core::error::readable;
use auv_core::task::config::schema;
use auv_core::task::TaskConfig;
use auv_core::trajectories::Trajectory;
use auv_core::AuvError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PyString, PyTuple};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Number, Value};

use crate::error::PyAuvError;

/// How deep a configuration may nest (the schema itself is 5 levels deep).
pub const MAX_DEPTH: usize = 16;

/// The tags of the schema's internally tagged enums.
const TAGS: [&str; 2] = ["kind", "source"];

fn sub(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

/// A path as messages show it (a pathological one cut in the middle).
fn short(path: &str) -> String {
    if path.len() <= 200 {
        return path.to_owned();
    }
    let head: String = path.chars().take(120).collect();
    let tail: String = path.chars().rev().take(60).collect::<Vec<_>>().into_iter().rev().collect();
    format!("{head}...{tail}")
}

/// `repr(obj)` cut to a readable length.
fn brief(obj: &Bound<'_, PyAny>) -> String {
    let r = obj.repr().map(|r| r.to_string()).unwrap_or_else(|_| "<unprintable>".to_owned());
    if r.chars().count() > 60 {
        format!("{}...", r.chars().take(57).collect::<String>())
    } else {
        r
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_else(|_| "object".to_owned())
}

/// The Python types that [`to_value`] reads by protocol rather than by class.
struct Abc<'py> {
    integral: Bound<'py, PyAny>,
    real: Bound<'py, PyAny>,
    np_bool: Option<Bound<'py, PyAny>>,
    np_array: Option<Bound<'py, PyAny>>,
    /// The paths (and the values, as shown) of integers beyond 64 bits, read as floats.
    big: std::cell::RefCell<Vec<(String, String)>>,
}

impl<'py> Abc<'py> {
    fn new(py: Python<'py>) -> PyResult<Self> {
        let numbers = py.import("numbers")?;
        // NumPy is loaded by the extension's import (see `init_numpy`)
        let np = py.import("numpy").ok();
        Ok(Abc {
            integral: numbers.getattr("Integral")?,
            real: numbers.getattr("Real")?,
            np_bool: np.as_ref().and_then(|m| m.getattr("bool_").ok()),
            np_array: np.as_ref().and_then(|m| m.getattr("ndarray").ok()),
            big: std::cell::RefCell::new(Vec::new()),
        })
    }

    fn is(obj: &Bound<'_, PyAny>, cls: Option<&Bound<'_, PyAny>>) -> bool {
        cls.is_some_and(|c| obj.is_instance(c).unwrap_or(false))
    }
}

fn float_value(path: &str, f: f64, shown: &dyn Fn() -> String) -> PyResult<Value> {
    Number::from_f64(f)
        .map(Value::Number)
        .ok_or_else(|| PyValueError::new_err(format!("invalid {} = {}: must be finite", short(path), shown())))
}

/// A large integer as Python's `fmt_num` shows it: 6 significant digits, `1.23457e+30`.
fn big_int(digits: &str) -> String {
    let (sign, d) = digits.strip_prefix('-').map_or(("", digits), |d| ("-", d));
    if d.len() <= 16 {
        return digits.to_owned();
    }
    // rounded as Python's `f"{x:.6e}"` where a float holds it, else cut
    let x: f64 = d.parse().unwrap_or(f64::INFINITY);
    let text = if x.is_finite() {
        format!("{x:.6e}")
    } else {
        format!("{}.{}e{}", d.get(..1).unwrap_or(""), d.get(1..7).unwrap_or(""), d.len() - 1)
    };
    let (mantissa, exp) = text.split_once('e').unwrap_or((&text, "0"));
    let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
    format!("{sign}{mantissa}e+{exp}")
}

fn int_value(path: &str, i: &Bound<'_, PyInt>, abc: &Abc<'_>) -> PyResult<Value> {
    if let Ok(v) = i.extract::<i64>() {
        return Ok(Value::from(v));
    }
    if let Ok(v) = i.extract::<u64>() {
        return Ok(Value::from(v));
    }
    // beyond 64 bits: as Python's float() of it (for a float field), or too large
    let shown = || big_int(&i.to_string());
    abc.big.borrow_mut().push((path.to_owned(), shown()));
    match i.extract::<f64>() {
        Ok(f) => float_value(path, f, &shown),
        Err(_) => Err(PyValueError::new_err(format!(
            "invalid {} = {}: must be finite (it is too large for a float)",
            short(path),
            shown()
        ))),
    }
}

/// `obj` as a serde value, its types checked as the schema's scalars need them.
fn to_value(obj: &Bound<'_, PyAny>, path: &str, depth: usize, abc: &Abc<'_>) -> PyResult<Value> {
    if depth > MAX_DEPTH {
        return Err(PyValueError::new_err(format!(
            "invalid {}: the configuration nests more than {MAX_DEPTH} levels deep",
            short(path)
        )));
    }
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if obj.is_instance_of::<PyBool>() || Abc::is(obj, abc.np_bool.as_ref()) {
        return Ok(Value::Bool(obj.is_truthy()?));
    }
    if let Ok(i) = obj.cast::<PyInt>() {
        return int_value(path, i, abc);
    }
    if let Ok(f) = obj.cast::<PyFloat>() {
        return float_value(path, f.value(), &|| brief(obj));
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_cow()?.into_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = Map::new();
        for (k, v) in d.iter() {
            let Ok(key) = k.cast::<PyString>() else {
                return Err(PyTypeError::new_err(format!(
                    "{}: keys must be strings, got {}",
                    if path.is_empty() { "the configuration" } else { path },
                    brief(&k)
                )));
            };
            let key = key.to_cow()?.into_owned();
            let p = sub(path, &key);
            let val = to_value(&v, &p, depth + 1, abc)?;
            m.insert(key, val);
        }
        return Ok(Value::Object(m));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            out.push(to_value(&v?, &format!("{path}[{i}]"), depth + 1, abc)?);
        }
        return Ok(Value::Array(out));
    }
    if Abc::is(obj, abc.np_array.as_ref()) {
        return to_value(&obj.call_method0("tolist")?, path, depth, abc);
    }
    if obj.is_instance(&abc.integral)? {
        // NumPy's and other integers: by `__index__`
        let i = obj.call_method0("__index__")?;
        return int_value(path, i.cast::<PyInt>()?, abc);
    }
    if obj.is_instance(&abc.real)? {
        let x: f64 = obj.call_method0("__float__")?.extract()?;
        // shown as the float it is (`nan`, not `np.float32(nan)`)
        let f = pyo3::types::PyFloat::new(obj.py(), x);
        return float_value(path, x, &|| brief(f.as_any()));
    }
    if let Ok(m) = obj.cast::<PyMapping>() {
        let d = PyDict::new(obj.py());
        for item in m.items()?.iter() {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            d.set_item(k, v)?;
        }
        return to_value(d.as_any(), path, depth, abc);
    }
    Err(PyTypeError::new_err(format!(
        "{} must be a number, a string, a bool, a list or a dict, got {} {}",
        if path.is_empty() { "the configuration".to_owned() } else { short(path) },
        type_name(obj),
        brief(obj)
    )))
}

/// A path segment: a map key, or `[i]` for a list index.
fn index(seg: &str) -> Option<usize> {
    seg.strip_prefix('[')?.strip_suffix(']')?.parse().ok()
}

fn get<'a>(root: &'a Value, path: &[String]) -> Option<&'a Value> {
    path.iter().try_fold(root, |v, k| match index(k) {
        Some(i) => v.get(i),
        None => v.get(k.as_str()),
    })
}

/// `name.a.b[0]` from the name and the segments.
fn join(name: &str, path: &[String]) -> String {
    let mut out = name.to_owned();
    for seg in path {
        if !(out.is_empty() || index(seg).is_some()) {
            out.push('.');
        }
        out.push_str(seg);
    }
    out
}

fn removed(root: &Value, path: &[String], key: &str) -> Value {
    let mut out = root.clone();
    let mut at = Some(&mut out);
    for k in path {
        at = at.and_then(|v| match index(k) {
            Some(i) => v.get_mut(i),
            None => v.get_mut(k.as_str()),
        });
    }
    if let Some(Value::Object(m)) = at {
        m.remove(key);
    }
    out
}

fn message<T: DeserializeOwned>(root: &Value) -> Option<String> {
    serde_json::from_value::<T>(root.clone()).err().map(|e| e.to_string())
}

fn inserted(root: &Value, path: &[String], key: &str) -> Value {
    let mut out = root.clone();
    let mut at = Some(&mut out);
    for k in path {
        at = at.and_then(|v| match index(k) {
            Some(i) => v.get_mut(i),
            None => v.get_mut(k.as_str()),
        });
    }
    if let Some(Value::Object(m)) = at {
        m.insert(key.to_owned(), Value::Null);
    }
    out
}

/// The name inside the first pair of backticks of `msg` after `prefix`.
fn quoted<'a>(msg: &'a str, prefix: &str) -> Option<&'a str> {
    msg.strip_prefix(prefix)?.strip_prefix('`')?.split('`').next()
}

/// The paths of the objects at and below `path`, depth first (the node itself first).
fn objects(root: &Value, path: &[String], out: &mut Vec<Vec<String>>) {
    if let Some(Value::Object(m)) = get(root, path) {
        out.push(path.to_vec());
        for k in m.keys() {
            let mut p = path.to_vec();
            p.push(k.clone());
            objects(root, &p, out);
        }
    }
}

/// The path of an error inside an internally tagged enum, below `path` (where
/// `serde_path_to_error` stops: serde reads such an enum through a buffer it does not see).
///
/// serde reads a map's entries in order, an entry's error stopping it, and reports a missing
/// field after the entries. So: an entry's error is in the entry whose removal changes the
/// error (the tags, read first, are no candidates); a missing field `f` is missing from the
/// first object where inserting `f` changes the error into another than "unknown field";
/// an unknown field `f` is the first one whose removal changes the error.
fn refine<T: DeserializeOwned>(root: &Value, mut path: Vec<String>, msg: &str) -> Vec<String> {
    let changes = |doc: Value| message::<T>(&doc).as_deref() != Some(msg);
    if let Some(f) = quoted(msg, "missing field ") {
        let mut nodes = Vec::new();
        objects(root, &path, &mut nodes);
        let unknown = format!("unknown field `{f}`");
        for n in nodes {
            let after = message::<T>(&inserted(root, &n, f));
            if after.as_deref() != Some(msg) && !after.is_some_and(|m| m.starts_with(&unknown)) {
                return n;
            }
        }
        return path;
    }
    if let Some(f) = quoted(msg, "unknown field ") {
        let mut nodes = Vec::new();
        objects(root, &path, &mut nodes);
        for mut n in nodes {
            let has = get(root, &n).is_some_and(|v| v.get(f).is_some());
            if has && changes(removed(root, &n, f)) {
                n.push(f.to_owned());
                return n;
            }
        }
        return path;
    }
    'down: while let Some(Value::Object(m)) = get(root, &path) {
        for k in m.keys() {
            if TAGS.contains(&k.as_str()) && m.get(k).is_some_and(Value::is_string) {
                continue;
            }
            if changes(removed(root, &path, k)) {
                path.push(k.clone());
                continue 'down;
            }
        }
        break;
    }
    path
}

/// What serde expects, in the words of the Python side.
fn expected(e: &str) -> String {
    match e.trim() {
        "f64" | "f32" => "a real number".to_owned(),
        "u32" => format!("an integer in [0, {}]", u32::MAX),
        "u64" => format!("an integer in [0, {}]", u64::MAX),
        "a boolean" => "a bool".to_owned(),
        "an array of length 2" | "a tuple of size 2" | "2 elements in sequence" => {
            "a list [lo, hi] of 2 real numbers".to_owned()
        }
        "string or map" => "a string".to_owned(),
        other => match other.strip_suffix(" elements in sequence") {
            Some(n) => format!("a list of {n} real numbers"),
            None => other.to_owned(),
        },
    }
}

/// The value at `path`, as a message shows it.
fn shown(root: &Value, path: &[String]) -> String {
    let s = get(root, path).map(Value::to_string).unwrap_or_default();
    readable(&if s.chars().count() > 60 { format!("{}...", s.chars().take(57).collect::<String>()) } else { s })
}

/// The Python exception of a deserialisation error `msg` at `path` of `root` (whose own
/// name, `""` for the task configuration, leads the dotted path shown).
fn error(root: &Value, name: &str, path: &[String], msg: &str, big: &[(String, String)]) -> PyErr {
    let full = join(name, path);
    let dotted = short(&full);
    let at = if dotted.is_empty() { "the configuration".to_owned() } else { dotted };
    if let Some(rest) = msg.strip_prefix("invalid type: ") {
        let want = rest.rsplit_once(", expected ").map_or(rest, |(_, e)| e);
        if let Some((_, shown)) = big.iter().find(|(p, _)| *p == full) {
            // an integer beyond 64 bits where an integer goes: out of range, not a float
            return PyValueError::new_err(format!("invalid {at} = {shown}: must be {}", expected(want)));
        }
        return PyTypeError::new_err(format!("{at} must be {}, got {}", expected(want), shown(root, path)));
    }
    if let Some(rest) = msg.strip_prefix("invalid value: ") {
        let want = rest.rsplit_once(", expected ").map_or(rest, |(_, e)| e);
        return PyValueError::new_err(format!("invalid {at} = {}: must be {}", shown(root, path), expected(want)));
    }
    if let Some(rest) = msg.strip_prefix("invalid length ") {
        let want = rest.rsplit_once(", expected ").map_or(rest, |(_, e)| e);
        return PyValueError::new_err(format!("invalid {at} = {}: must be {}", shown(root, path), expected(want)));
    }
    if msg.starts_with("unknown variant") {
        return PyValueError::new_err(format!("invalid {at}: {}", readable(msg)));
    }
    // missing and unknown fields: serde names the field, the path says where
    PyValueError::new_err(format!("{} (in {at})", readable(msg)))
}

/// `obj` (a dict) as a `T`, with `root` as the path of its top level (`""` for the task
/// configuration, `"params"` for an argument). No range check: that is `T`'s own.
pub fn from_py<T: DeserializeOwned>(obj: &Bound<'_, PyAny>, root: &str) -> PyResult<T> {
    let abc = Abc::new(obj.py())?;
    let value = to_value(obj, root, 0, &abc)?;
    match serde_path_to_error::deserialize::<_, T>(&value) {
        Ok(t) => Ok(t),
        Err(e) => {
            let msg = e.inner().to_string();
            let mut path: Vec<String> = Vec::new();
            for seg in e.path().iter() {
                match seg {
                    serde_path_to_error::Segment::Map { key } => path.push(key.clone()),
                    serde_path_to_error::Segment::Seq { index } => path.push(format!("[{index}]")),
                    _ => {}
                }
            }
            let path = refine::<T>(&value, path, &msg);
            Err(error(&value, root, &path, &msg, &abc.big.borrow()))
        }
    }
}

/// `root`'s refusal of JSON text (every argument that crosses is Python objects).
fn not_text(obj: &Bound<'_, PyAny>, root: &str, what: &str) -> PyResult<()> {
    if obj.is_instance_of::<PyString>() {
        return Err(PyTypeError::new_err(format!("{root} is {what}, not JSON text")));
    }
    Ok(())
}

/// `e` with a field named under `own` (the prefix of `T`'s own validation, e.g. `controller`
/// in `controller.k1`) named under `root` instead (`params.k1`), so that the type errors of
/// [`from_py`] and the range errors of one argument name the same path.
fn rerooted(e: AuvError, own: &str, root: &str) -> AuvError {
    match e {
        AuvError::InvalidConfig { field, value, reason } => {
            let field = match field.strip_prefix(own) {
                Some(rest) if rest.is_empty() || rest.starts_with('.') || rest.starts_with('[') => {
                    if root.is_empty() {
                        rest.trim_start_matches('.').to_owned()
                    } else {
                        format!("{root}{rest}")
                    }
                }
                _ => field,
            };
            AuvError::InvalidConfig { field, value, reason }
        }
        other => other,
    }
}

/// A type that crosses as an argument of its own (controller gains, a model, a trajectory):
/// the prefix its validation names its fields under, and the validation.
pub trait Checked: DeserializeOwned {
    /// What the argument is, for the refusal of JSON text.
    const WHAT: &'static str;
    /// The prefix of the fields that [`Checked::check`] names.
    const OWN: &'static str;
    /// The range checks.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming the field under [`Checked::OWN`].
    fn check(&self) -> auv_core::Result<()>;
}

impl Checked for ControllerParams {
    const WHAT: &'static str = "a dict of controller parameters";
    const OWN: &'static str = "controller";
    fn check(&self) -> auv_core::Result<()> {
        self.validate()
    }
}

impl Checked for ModelParams {
    const WHAT: &'static str = "a dict of model parameters";
    const OWN: &'static str = "params";
    fn check(&self) -> auv_core::Result<()> {
        self.validate()
    }
}

impl Checked for Trajectory {
    const WHAT: &'static str = "a trajectory dict";
    const OWN: &'static str = "trajectory";
    fn check(&self) -> auv_core::Result<()> {
        self.validate()
    }
}

/// The argument `obj` named `root` as a validated `T`: read strictly by [`from_py`] (types;
/// NaN and inf refused), then range-checked, every error naming `root.<field>`, the value and
/// what is allowed (`TypeError` for a type, `ValueError` for a range).
pub fn checked<T: Checked>(obj: &Bound<'_, PyAny>, root: &str) -> PyResult<T> {
    not_text(obj, root, T::WHAT)?;
    let t: T = from_py(obj, root)?;
    t.check().map_err(|e| PyAuvError(rerooted(e, T::OWN, root)))?;
    Ok(t)
}

/// A serde value as Python objects (lists for arrays).
pub fn to_py<'py, T: Serialize>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(|e| PyValueError::new_err(e.to_string()))?;
    pythonize::pythonize(py, &value).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// A configuration dict as a [`TaskConfig`] (types checked; ranges are checked where a batch
/// is built from it).
pub fn task_config(obj: &Bound<'_, PyAny>) -> PyResult<TaskConfig> {
    not_text(obj, "the configuration", "a dict (auv_gym.build_config() or auv_gym.default_config())")?;
    from_py(obj, "")
}

/// The values derived from a batch's validated configuration, as a dict: `max_steps`,
/// `obs_dim`, `obs_bounds` (one per observation component), `reward_bounds` (`(lo, hi)`),
/// `render_fps` (`round(1 / dt_s)`, ties to even as Python rounds) and `dt_s`.
pub fn derived<'py>(py: Python<'py>, env: &BatchEnv) -> PyResult<Bound<'py, PyDict>> {
    let cfg = env.config();
    let d = PyDict::new(py);
    d.set_item("max_steps", env.max_steps())?;
    d.set_item("obs_dim", env.obs_dim())?;
    d.set_item("obs_bounds", env.obs_bounds().to_vec())?;
    d.set_item("reward_bounds", cfg.reward.bounds())?;
    // dt_s is in (0, 1] and an episode at most 2^32 - 1 steps of it: 1 / dt_s fits an i64
    d.set_item("render_fps", (1.0 / cfg.dt_s).round_ties_even() as i64)?;
    d.set_item("dt_s", cfg.dt_s)?;
    Ok(d)
}

/// `check_config(config)`: the configuration dict parsed, validated once, and returned
/// normalised (every field, defaults filled in) with the values derived from it. Raises
/// `TypeError` for a value of the wrong type and `ValueError` for one out of range, each
/// naming the dotted path of the field, the value and what is allowed.
#[pyfunction]
pub fn check_config<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let cfg = task_config(config)?;
    // a batch of one env validates and derives exactly as every kernel does
    let env = BatchEnv::with_threads(
        cfg,
        1,
        auv_core::batch::Autoreset::Disabled,
        auv_core::parallel::ThreadSetting::Fixed(1),
    )
    .map_err(PyAuvError)?;
    Ok((to_py(py, env.config())?, derived(py, &env)?))
}

/// The default task configuration (`auv_gym/Tracking-v0`) as a dict.
#[pyfunction]
pub fn default_config(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py(py, &TaskConfig::default())
}

/// The default random-trajectory family (`auv_gym/RandomTracking-v0`) as a dict.
#[pyfunction]
pub fn default_random_family(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    to_py(py, &auv_core::trajectories::RandomSmoothSpec::DEFAULT)
}

/// The schema's fields by dotted path (`""` is the top level; a tagged enum's are the union
/// over its variants, with the tag), read from serde: what the Python `TypedDict`s must match.
#[pyfunction]
pub fn config_fields() -> PyResult<std::collections::BTreeMap<String, Vec<String>>> {
    let f = schema::field_paths().map_err(PyAuvError)?;
    Ok(f.into_iter().map(|(k, v)| (k, v.into_iter().collect())).collect())
}

/// Adds the configuration functions to the module.
pub fn register(m: &Bound<'_, pyo3::types::PyModule>) -> PyResult<()> {
    m.add("CONFIG_MAX_DEPTH", MAX_DEPTH)?;
    m.add_function(wrap_pyfunction!(check_config, m)?)?;
    m.add_function(wrap_pyfunction!(default_config, m)?)?;
    m.add_function(wrap_pyfunction!(default_random_family, m)?)?;
    m.add_function(wrap_pyfunction!(config_fields, m)?)?;
    Ok(())
}
